//! The pictures of a build: contact sheet of every layer, projected and
//! secure area, components, the 3D view and (on request) one picture per
//! layer. All north up, row 0 at the bottom, with the workspace outline, the
//! landmarks and a colour key.
//!
//! Colours mean the same in every picture: grey = the cell is not wholly in
//! W, white = free but not localizable, colour = localizable (by count,
//! number of layers or component, as the key says).

use super::OutputOptions;
use super::draw::{BLACK, BLUE, Canvas, Color, DARK_GREY, GREY, WHITE, palette, ramp, text_width};
use crate::engine::{Build, Engine};
use crate::error::Result;
use crate::grid::Grid;
use crate::measures::NO_COMPONENT;
use crate::scene::Scene;
use glam::DVec2;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Cells not wholly in W.
pub const NOT_FREE: Color = GREY;
/// Free cells that are not localizable.
pub const NOT_LOCALIZABLE: Color = WHITE;

/// Colour of component of rank `r` (0 = largest). Rank 0 skips palette(0),
/// a red too close to the landmark dots.
pub fn component_colour(rank: usize) -> Color {
    palette(rank + 1)
}

/// Colour of a localizable voxel's count, from `l` (dark) to `max` (bright).
pub fn count_colour(c: u8, l: u32, max: u8) -> Color {
    let (l, max) = (l as f64, max.max(1) as f64);
    if max <= l {
        return ramp(0.6);
    }
    // The darkest end of the ramp would hide the outline and labels.
    ramp(0.12 + 0.88 * (c as f64 - l) / (max - l))
}

/// One entry of a colour key.
pub enum Legend {
    /// A line of bold-ish text.
    Heading(String),
    Text(String),
    Swatch(Color, String),
    /// A horizontal colour bar over [0, 1] with tick labels at positions.
    Bar(fn(f64) -> Color, Vec<(f64, String)>),
    Gap,
    /// Empty room of this many pixels (for an inset drawn afterwards).
    Space(i64),
}

impl Legend {
    fn height(&self) -> i64 {
        match self {
            Legend::Heading(_) => 18,
            Legend::Text(_) | Legend::Swatch(..) => 16,
            Legend::Bar(..) => 36,
            Legend::Gap => 8,
            Legend::Space(h) => *h,
        }
    }

    fn width(&self) -> i64 {
        match self {
            Legend::Heading(t) | Legend::Text(t) => text_width(t, 1),
            Legend::Swatch(_, t) => 20 + text_width(t, 1),
            Legend::Bar(..) => 220,
            Legend::Gap | Legend::Space(_) => 0,
        }
    }
}

/// Draws a colour key with its top-left corner at (x, y); returns its height.
pub fn draw_legend(c: &mut Canvas, x: i64, y: i64, items: &[Legend]) -> i64 {
    let mut yy = y;
    for item in items {
        match item {
            Legend::Heading(t) => {
                c.text_px(x, yy + 4, t, 1, BLACK);
                c.text_px(x + 1, yy + 4, t, 1, BLACK);
            }
            Legend::Text(t) => c.text_px(x, yy + 2, t, 1, BLACK),
            Legend::Swatch(col, t) => {
                c.swatch(x, yy, *col, t);
            }
            Legend::Bar(f, ticks) => {
                let w = 200;
                for px in 0..w {
                    let col = f(px as f64 / (w - 1) as f64);
                    c.fill_px(x + px, yy, x + px, yy + 13, col);
                }
                c.rect_px(x, yy, x + w - 1, yy + 13, DARK_GREY);
                for (t, label) in ticks {
                    let tx = x + (t * (w - 1) as f64).round() as i64;
                    c.fill_px(tx, yy + 14, tx, yy + 18, BLACK);
                    let lw = text_width(label, 1);
                    let lx = (tx - lw / 2).clamp(x - 4, x + w + 16 - lw);
                    c.text_px(lx, yy + 21, label, 1, BLACK);
                }
            }
            Legend::Gap | Legend::Space(_) => {}
        }
        yy += item.height();
    }
    yy - y
}

fn legend_size(items: &[Legend]) -> (i64, i64) {
    (
        items.iter().map(Legend::width).max().unwrap_or(0),
        items.iter().map(Legend::height).sum(),
    )
}

/// A figure: a title and subtitle lines on top, a map on the left and a
/// colour key on the right.
pub fn figure(
    title: &str,
    subtitle: &[String],
    map: &image::RgbImage,
    legend: &[Legend],
) -> Canvas {
    let top = 34 + 12 * subtitle.len() as i64;
    let (lw, lh) = legend_size(legend);
    let text_w = subtitle
        .iter()
        .map(|s| text_width(s, 1))
        .chain([text_width(title, 2)])
        .max()
        .unwrap_or(0);
    let w = (map.width() as i64 + lw + 30).max(text_w + 24);
    let h = top + (map.height() as i64).max(lh + 20);
    let mut f = Canvas::blank(w as u32, h as u32);
    f.text_px(12, 8, title, 2, BLACK);
    for (n, line) in subtitle.iter().enumerate() {
        f.text_px(12, 30 + 12 * n as i64, line, 1, DARK_GREY);
    }
    f.blit(map, 0, top);
    draw_legend(&mut f, map.width() as i64 + 10, top + 10, legend);
    f
}

/// A percentage for the keys: small shares stay visible as "<0.1%".
pub fn pct(x: f64) -> String {
    if x > 0.0 && x < 0.001 {
        "<0.1%".into()
    } else {
        format!("{:.1}%", 100.0 * x)
    }
}

/// Formats degrees without a useless ".0".
pub fn fmt_deg(d: f64) -> String {
    if (d - d.round()).abs() < 1e-9 {
        format!("{}", d.round() as i64)
    } else {
        format!("{d:.1}")
    }
}

/// Everything the pictures share.
pub struct Ctx<'a> {
    pub scene: &'a Scene,
    pub grid: Grid,
    pub free: &'a [u8],
    pub counts: &'a [u8],
    pub l: u32,
    /// Largest count anywhere.
    pub max_count: u8,
    pub points: Vec<DVec2>,
    pub labels: Vec<String>,
    /// Per cell: layers in which it is localizable.
    pub loc_layers: Vec<u16>,
    /// Per cell: rank (0 = largest) of the smallest component it belongs
    /// to in any layer, or [`NO_COMPONENT`].
    pub smallest_rank: Vec<u32>,
    /// Per voxel: component rank, or [`NO_COMPONENT`].
    pub ranks: Vec<u32>,
    pub build: &'a Build,
    pub step_deg: f64,
}

impl<'a> Ctx<'a> {
    pub fn new(scene: &'a Scene, engine: &'a Engine, build: &'a Build) -> Ctx<'a> {
        let grid = engine.env.grid;
        let comps = &build.components;
        let mut rank_of = vec![NO_COMPONENT; comps.count];
        for (r, id) in comps.by_size().into_iter().enumerate() {
            rank_of[id] = r as u32;
        }
        let mut ranks = comps.labels(&grid);
        ranks.par_iter_mut().for_each(|x| {
            if *x != NO_COMPONENT {
                *x = rank_of[*x as usize];
            }
        });
        let (nx, cells) = (grid.nx, grid.cells());
        let per_row: Vec<(Vec<u16>, Vec<u32>)> = (0..grid.ny)
            .into_par_iter()
            .map(|i| {
                let mut n = vec![0u16; nx];
                let mut best = vec![NO_COMPONENT; nx];
                for k in 0..grid.layers {
                    let base = k * cells + i * nx;
                    for j in 0..nx {
                        let r = ranks[base + j];
                        if r != NO_COMPONENT {
                            n[j] += 1;
                            best[j] = if best[j] == NO_COMPONENT {
                                r
                            } else {
                                best[j].max(r)
                            };
                        }
                    }
                }
                (n, best)
            })
            .collect();
        let mut loc_layers = Vec::with_capacity(cells);
        let mut smallest_rank = Vec::with_capacity(cells);
        for (n, b) in per_row {
            loc_layers.extend(n);
            smallest_rank.extend(b);
        }
        Ctx {
            scene,
            grid,
            free: &engine.env.free,
            counts: &build.layers.counts,
            l: scene.sensor.min_landmarks,
            max_count: build.layers.counts.par_iter().copied().max().unwrap_or(0),
            points: scene.landmark_positions(),
            labels: (0..scene.landmarks.len())
                .map(|b| scene.landmark_label(b))
                .collect(),
            loc_layers,
            smallest_rank,
            ranks,
            build,
            step_deg: scene.grid.theta_step_deg,
        }
    }

    /// A map canvas over the grid's extent.
    pub fn map(&self, pixels: u32, margin: u32) -> Canvas {
        let g = &self.grid;
        let hi = g.origin + DVec2::new(g.nx as f64, g.ny as f64) * g.h;
        Canvas::new(g.origin, hi, pixels, margin)
    }

    /// Outline and landmarks: with their labels, or with their indices
    /// (small tiles, the key says which is which).
    pub fn decorate(&self, c: &mut Canvas, full_labels: bool) {
        c.workspace(&self.scene.workspace, if full_labels { 2.0 } else { 1.0 });
        if full_labels {
            c.landmarks(&self.points, &self.labels);
        } else {
            for (b, p) in self.points.iter().enumerate() {
                c.disk(*p, 2.5, BLACK);
                c.disk(*p, 1.5, super::draw::RED);
                c.label(*p, &b.to_string(), BLACK);
            }
        }
    }

    /// Colour of cell `c` of layer `k` by count.
    pub fn count_cell(&self, k: usize, c: usize) -> Color {
        if self.free[c] == 0 {
            return NOT_FREE;
        }
        let n = self.counts[k * self.grid.cells() + c];
        if (n as u32) < self.l {
            NOT_LOCALIZABLE
        } else {
            count_colour(n, self.l, self.max_count)
        }
    }

    /// Key of the count colours.
    pub fn count_legend(&self) -> Vec<Legend> {
        let mut v = vec![Legend::Heading("Landmarks counted".into())];
        let lo = self.l.min(255) as u8;
        if self.max_count < lo {
            v.push(Legend::Text("(no voxel is localizable)".into()));
        } else if self.max_count - lo < 16 {
            for n in lo..=self.max_count {
                let what = if n == lo && lo == 1 {
                    "1 landmark".to_string()
                } else {
                    format!("{n} landmarks")
                };
                v.push(Legend::Swatch(
                    count_colour(n, self.l, self.max_count),
                    what,
                ));
            }
        } else {
            v.push(Legend::Bar(
                ramp,
                vec![(0.0, lo.to_string()), (1.0, self.max_count.to_string())],
            ));
        }
        v.push(Legend::Swatch(
            NOT_LOCALIZABLE,
            format!("fewer than l = {}: not localizable", self.l),
        ));
        v.push(Legend::Swatch(NOT_FREE, "cell not wholly in W".into()));
        v
    }

    /// Key of the landmarks (index, label, position).
    pub fn landmark_legend(&self, with_index: bool) -> Vec<Legend> {
        let mut v = vec![Legend::Gap, Legend::Heading("Landmarks (red dots)".into())];
        for (b, p) in self.points.iter().enumerate() {
            let name = if with_index {
                format!("{b}: {} ({:.2}, {:.2})", self.labels[b], p.x, p.y)
            } else {
                format!("{} ({:.2}, {:.2})", self.labels[b], p.x, p.y)
            };
            v.push(Legend::Text(name));
        }
        if self.points.is_empty() {
            v.push(Legend::Text("(none)".into()));
        }
        v
    }

    /// The subtitle lines: scene, sensor, grid.
    pub fn sensor_text(&self) -> Vec<String> {
        let s = &self.scene.sensor;
        let range = s.range.map_or("infinite".into(), |r| format!("{r}"));
        vec![
            format!(
                "{}: sensor opening {} deg (voxels counted with {} deg), range {}, l = {} landmarks needed, {} landmarks",
                self.scene.name,
                fmt_deg(s.fov.to_degrees()),
                fmt_deg(s.fov.to_degrees() - self.step_deg),
                range,
                s.min_landmarks,
                self.points.len(),
            ),
            format!(
                "grid {} x {} cells of {:.4} x {} layers of {} deg; north up",
                self.grid.nx,
                self.grid.ny,
                self.grid.h,
                self.grid.layers,
                fmt_deg(self.step_deg),
            ),
        ]
    }

    /// The subtitle lines after a line of its own.
    pub fn subtitle(&self, first: String) -> Vec<String> {
        let mut v = vec![first];
        v.extend(self.sensor_text());
        v
    }
}

/// Size of the map pictures (pixels along the longer side).
const MAP_PIXELS: u32 = 720;
const MAP_MARGIN: u32 = 24;

/// All T layers as tiles, titled with theta_k, coloured by count.
pub fn contact_sheet(ctx: &Ctx) -> Canvas {
    let g = &ctx.grid;
    let t = g.layers;
    let aspect = g.nx as f64 / g.ny as f64;
    // About 1.2 times wider than tall; a column count that fills the last
    // row when one is near.
    let ideal = (t as f64 * 1.2 / aspect).sqrt();
    let lo = (ideal * 0.8).floor().max(1.0) as usize;
    let hi = ((ideal * 1.3).ceil() as usize).max(lo);
    let cols = (lo..=hi)
        .filter(|c| t.is_multiple_of(*c))
        .min_by(|a, b| {
            (*a as f64 - ideal)
                .abs()
                .total_cmp(&(*b as f64 - ideal).abs())
        })
        .unwrap_or(ideal.ceil() as usize)
        .clamp(1, t);
    let rows = t.div_ceil(cols);
    let tile_px = (1700 / cols as u32).clamp(60, 220);
    let fov = ctx.scene.sensor.fov;
    let tiles: Vec<Canvas> = (0..t)
        .into_par_iter()
        .map(|k| {
            let mut c = ctx.map(tile_px, 8);
            c.raster_cells(g, |cell| Some(ctx.count_cell(k, cell)));
            ctx.decorate(&mut c, false);
            c
        })
        .collect();
    let band = 24i64;
    let (tw, th) = (
        tiles[0].img.width() as i64,
        tiles[0].img.height() as i64 + band,
    );
    let mut sheet = Canvas::blank((cols as i64 * tw) as u32, (rows as i64 * th) as u32);
    for (k, tile) in tiles.iter().enumerate() {
        let (x, y) = ((k % cols) as i64 * tw, (k / cols) as i64 * th);
        sheet.blit(&tile.img, x, y + band);
        let theta = k as f64 * ctx.step_deg;
        sheet.text_px(x + 8, y + 9, &format!("{} deg", fmt_deg(theta)), 1, BLACK);
        let r = 10.0;
        sheet.sensor_inset(
            (x as f64 + tw as f64 - r - 8.0, y as f64 + r + 3.0),
            r,
            theta.to_radians(),
            fov,
        );
        sheet.rect_px(x, y, x + tw - 1, y + th - 1, GREY);
    }
    let mut legend = ctx.count_legend();
    legend.extend([
        Legend::Gap,
        Legend::Heading("Tiles".into()),
        Legend::Text("one per layer k, titled theta_k".into()),
        Legend::Text(format!(
            "(covers theta_k +- {} deg)",
            fmt_deg(ctx.step_deg / 2.0)
        )),
        Legend::Text("corner: sensor direction (blue)".into()),
        Legend::Text("and field of view (grey)".into()),
    ]);
    legend.extend(ctx.landmark_legend(true));
    figure(
        &format!(
            "Localization space, layer by layer: {:.1}% of W x 2pi",
            100.0 * ctx.build.measures.volume_fraction
        ),
        &ctx.subtitle("one tile per layer k, at orientation theta_k, coloured by the number of landmarks counted".into()),
        &sheet.img,
        &legend,
    )
}

/// Cells localizable in at least one layer, shaded by how many.
pub fn projected(ctx: &Ctx) -> Canvas {
    let g = &ctx.grid;
    let t = g.layers as f64;
    let mut c = ctx.map(MAP_PIXELS, MAP_MARGIN);
    c.raster_cells(g, |cell| {
        Some(if ctx.free[cell] == 0 {
            NOT_FREE
        } else if ctx.loc_layers[cell] == 0 {
            NOT_LOCALIZABLE
        } else {
            layers_colour(ctx.loc_layers[cell] as f64 / t)
        })
    });
    ctx.decorate(&mut c, true);
    let t = g.layers;
    let mut legend = vec![
        Legend::Heading("Orientations in which".into()),
        Legend::Heading("the cell is localizable".into()),
        Legend::Bar(
            layers_colour,
            vec![
                (1.0 / t as f64, format!("1 of {t}")),
                (1.0, format!("all {t}")),
            ],
        ),
        Legend::Text(format!(
            "(layers of {} deg)",
            fmt_deg(ctx.scene.grid.theta_step_deg)
        )),
        Legend::Swatch(NOT_LOCALIZABLE, "none: not localizable".into()),
        Legend::Swatch(NOT_FREE, "cell not wholly in W".into()),
    ];
    legend.extend(ctx.landmark_legend(false));
    figure(
        &format!(
            "Projected area: {:.1}% of W",
            100.0 * ctx.build.measures.projected_area_fraction
        ),
        &ctx.subtitle(
            "cells localizable in at least one orientation, shaded by in how many".into(),
        ),
        &c.img,
        &legend,
    )
}

/// Colour of a share of layers in (0, 1].
fn layers_colour(t: f64) -> Color {
    ramp(t)
}

/// Secure cells (every layer) against the rest.
pub fn secure(ctx: &Ctx) -> Canvas {
    const SECURE: Color = [30, 150, 60];
    const SOME: Color = [190, 215, 245];
    let g = &ctx.grid;
    let t = g.layers as u16;
    let mut c = ctx.map(MAP_PIXELS, MAP_MARGIN);
    c.raster_cells(g, |cell| {
        Some(if ctx.free[cell] == 0 {
            NOT_FREE
        } else if ctx.loc_layers[cell] == t {
            SECURE
        } else if ctx.loc_layers[cell] > 0 {
            SOME
        } else {
            NOT_LOCALIZABLE
        })
    });
    ctx.decorate(&mut c, true);
    let m = &ctx.build.measures;
    let mut legend = vec![
        Legend::Heading("Cells".into()),
        Legend::Swatch(
            SECURE,
            format!(
                "secure: every orientation ({:.1}%)",
                100.0 * m.secure_area_fraction
            ),
        ),
        Legend::Swatch(
            SOME,
            format!(
                "some orientations only ({:.1}%)",
                100.0 * (m.projected_area_fraction - m.secure_area_fraction)
            ),
        ),
        Legend::Swatch(NOT_LOCALIZABLE, "no orientation".into()),
        Legend::Swatch(NOT_FREE, "cell not wholly in W".into()),
        Legend::Text("(percentages of area(W))".into()),
    ];
    legend.extend(ctx.landmark_legend(false));
    figure(
        &format!("Secure area: {:.1}% of W", 100.0 * m.secure_area_fraction),
        &ctx.subtitle("cells localizable in every orientation".into()),
        &c.img,
        &legend,
    )
}

/// Key of the component colours: count and the largest ones with sizes.
pub fn component_legend(ctx: &Ctx, shown: usize) -> Vec<Legend> {
    let m = &ctx.build.measures;
    let mut v = vec![Legend::Heading(format!(
        "{} component{} (6-connected,",
        m.components,
        if m.components == 1 { "" } else { "s" }
    ))];
    v.push(Legend::Heading("theta wraps), largest first".into()));
    let total = m.volume.max(f64::MIN_POSITIVE);
    for (r, comp) in m.component_list.iter().take(shown).enumerate() {
        v.push(Legend::Swatch(
            component_colour(r),
            format!(
                "#{}: {} of L, {} voxels",
                r + 1,
                pct(comp.volume / total),
                comp.voxels
            ),
        ));
    }
    if m.components > shown {
        let rest: f64 = m.component_list[shown..].iter().map(|c| c.volume).sum();
        v.push(Legend::Text(format!(
            "+ {} smaller: {} of L together",
            m.components - shown,
            pct(rest / total)
        )));
    }
    v
}

/// Where a component lies in the plane: cell-unit bounding box.
#[derive(Clone, Copy)]
struct Extent {
    lo: DVec2,
    hi: DVec2,
}

/// Plane extents of the components of rank < `n`.
fn component_extents(ctx: &Ctx, n: usize) -> Vec<Option<Extent>> {
    let g = &ctx.grid;
    let (nx, cells) = (g.nx, g.cells());
    let merge = |mut a: Vec<Option<Extent>>, b: Vec<Option<Extent>>| {
        for (x, y) in a.iter_mut().zip(b) {
            *x = match (*x, y) {
                (Some(p), Some(q)) => Some(Extent {
                    lo: p.lo.min(q.lo),
                    hi: p.hi.max(q.hi),
                }),
                (p, q) => p.or(q),
            };
        }
        a
    };
    (0..g.layers)
        .into_par_iter()
        .map(|k| {
            let mut e: Vec<Option<Extent>> = vec![None; n];
            for c in 0..cells {
                let r = ctx.ranks[k * cells + c] as usize;
                if r < n {
                    let p = DVec2::new((c % nx) as f64, (c / nx) as f64);
                    let q = p + DVec2::ONE;
                    e[r] = Some(match e[r] {
                        Some(x) => Extent {
                            lo: x.lo.min(p),
                            hi: x.hi.max(q),
                        },
                        None => Extent { lo: p, hi: q },
                    });
                }
            }
            e
        })
        .reduce(|| vec![None; n], merge)
}

/// Components projected to the plane. A cell takes the colour of the
/// smallest component it belongs to in some orientation, so that small
/// components stay visible over the large ones; small components are also
/// ringed and numbered.
pub fn components(ctx: &Ctx) -> Canvas {
    const SHOWN: usize = 16;
    let g = &ctx.grid;
    let mut c = ctx.map(MAP_PIXELS, MAP_MARGIN);
    c.raster_cells(g, |cell| {
        Some(if ctx.free[cell] == 0 {
            NOT_FREE
        } else {
            match ctx.smallest_rank[cell] {
                NO_COMPONENT => NOT_LOCALIZABLE,
                r => component_colour(r as usize),
            }
        })
    });
    ctx.decorate(&mut c, true);
    let extents = component_extents(ctx, SHOWN);
    for (r, e) in extents.iter().enumerate().skip(1) {
        let Some(e) = e else { continue };
        let (a, b) = (c.px(g.to_scene(e.lo)), c.px(g.to_scene(e.hi)));
        let size = (b.0 - a.0).abs().max((b.1 - a.1).abs());
        if size > 40.0 {
            continue;
        }
        let centre = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
        let rad = size / 2.0 + 6.0;
        let steps = (rad * 8.0) as usize;
        for st in 0..steps {
            let t = st as f64 / steps as f64 * std::f64::consts::TAU;
            c.disk_px(
                centre.0 + rad * t.cos(),
                centre.1 + rad * t.sin(),
                0.8,
                BLACK,
            );
        }
        c.text_px(
            (centre.0 + rad * 0.75) as i64,
            (centre.1 + rad * 0.75) as i64,
            &format!("#{}", r + 1),
            1,
            BLACK,
        );
    }
    let mut legend = component_legend(ctx, SHOWN);
    legend.extend([
        Legend::Swatch(NOT_LOCALIZABLE, "not localizable".into()),
        Legend::Swatch(NOT_FREE, "cell not wholly in W".into()),
        Legend::Gap,
        Legend::Text("A cell shows the smallest".into()),
        Legend::Text("component it is part of in some".into()),
        Legend::Text("orientation; small components".into()),
        Legend::Text("are ringed and numbered. The 3D".into()),
        Legend::Text("view shows them along theta.".into()),
    ]);
    legend.extend(ctx.landmark_legend(false));
    let m = &ctx.build.measures;
    figure(
        &format!(
            "Connected components: {} (volume {} of W x 2pi)",
            m.components,
            pct(m.volume_fraction)
        ),
        &ctx.subtitle(
            "components of the localizable voxels (6-connected, theta wraps), projected to the plane"
                .into(),
        ),
        &c.img,
        &legend,
    )
}

/// One layer, large, coloured by count, with the sensor direction.
pub fn layer(ctx: &Ctx, k: usize) -> Canvas {
    let g = &ctx.grid;
    let mut c = ctx.map(900, MAP_MARGIN);
    c.raster_cells(g, |cell| Some(ctx.count_cell(k, cell)));
    ctx.decorate(&mut c, true);
    let theta = k as f64 * ctx.step_deg;
    let cells = g.cells();
    let loc = (0..cells)
        .filter(|&x| ctx.counts[k * cells + x] as u32 >= ctx.l)
        .count();
    let free = ctx.free.iter().filter(|&&f| f != 0).count().max(1);
    let mut legend = vec![
        Legend::Heading("Sensor direction".into()),
        Legend::Space(76),
        Legend::Text(format!(
            "theta = {} deg (+- {})",
            fmt_deg(theta),
            fmt_deg(ctx.step_deg / 2.0)
        )),
        Legend::Text(format!(
            "field of view {} deg",
            fmt_deg(ctx.scene.sensor.fov.to_degrees())
        )),
        Legend::Gap,
    ];
    legend.extend(ctx.count_legend());
    legend.extend(ctx.landmark_legend(false));
    let top = 34 + 12 * 3;
    let mut f = figure(
        &format!("Layer {k}: theta = {} deg", fmt_deg(theta)),
        &ctx.subtitle(format!(
            "{} of the free cells localizable in this layer, coloured by the number of landmarks counted",
            pct(loc as f64 / free as f64)
        )),
        &c.img,
        &legend,
    );
    // Centre of the Space(76) under the first heading.
    let centre = (
        c.img.width() as f64 + 10.0 + 40.0,
        top as f64 + 10.0 + 18.0 + 38.0,
    );
    f.sensor_inset(centre, 32.0, theta.to_radians(), ctx.scene.sensor.fov);
    f.disk_px(centre.0, centre.1, 2.0, BLUE);
    f
}

/// Removes layer pictures an earlier run with more layers left behind
/// (layer_KKK.png with KKK >= `layers`), so the folder shows one build.
fn prune_stale_layers(dir: &Path, layers: usize) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let k = name
            .strip_prefix("layer_")
            .and_then(|r| r.strip_suffix(".png"))
            .and_then(|n| n.parse::<usize>().ok());
        if k.is_some_and(|k| k >= layers) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Writes every picture; returns their paths.
pub fn write_pictures(
    dir: &Path,
    scene: &Scene,
    engine: &Engine,
    build: &Build,
    opts: &OutputOptions,
) -> Result<Vec<PathBuf>> {
    let ctx = Ctx::new(scene, engine, build);
    type Job<'b> = (String, Box<dyn Fn() -> Canvas + Send + Sync + 'b>);
    let mut jobs: Vec<Job> = vec![
        ("contact_sheet.png".into(), Box::new(|| contact_sheet(&ctx))),
        ("projected.png".into(), Box::new(|| projected(&ctx))),
        ("secure.png".into(), Box::new(|| secure(&ctx))),
        ("components.png".into(), Box::new(|| components(&ctx))),
        (
            "view3d.png".into(),
            Box::new(|| super::view3d::view3d(&ctx)),
        ),
    ];
    if opts.layer_images {
        let layers_dir = dir.join("layers");
        super::create_dir(&layers_dir)?;
        prune_stale_layers(&layers_dir, ctx.grid.layers);
        for k in 0..ctx.grid.layers {
            let ctx = &ctx;
            jobs.push((
                format!("layers/layer_{k:03}.png"),
                Box::new(move || layer(ctx, k)),
            ));
        }
    }
    jobs.par_iter()
        .map(|(name, draw)| {
            let path = dir.join(name);
            draw().save(&path)?;
            Ok(path)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::BackendChoice;
    use crate::scene::SceneOverrides;

    /// The projected map puts every cell where the north-up mapping says,
    /// row 0 at the bottom, in the colour its number of layers asks for.
    #[test]
    fn projected_picture_is_north_up_and_coloured_by_layers() {
        let scene = Scene::default_scene(&SceneOverrides {
            resolution: Some(32),
            ..Default::default()
        })
        .unwrap();
        let engine = Engine::new(&scene, BackendChoice::Cpu, None).unwrap();
        let build = engine.build(&scene.landmark_positions(), None).unwrap();
        let ctx = Ctx::new(&scene, &engine, &build);
        let fig = projected(&ctx);
        let map = ctx.map(MAP_PIXELS, MAP_MARGIN);
        let top = 34 + 12 * ctx.subtitle(String::new()).len() as u32;
        let g = &ctx.grid;
        let (mut checked, mut grey, mut coloured) = (0, 0, 0);
        for i in 0..g.ny {
            for j in 0..g.nx {
                let c = i * g.nx + j;
                let centre = g.cell_center(i, j);
                // Keep clear of the outline and the landmark labels.
                let near_wall = scene.workspace.boundary_distance(centre).0 < 2.0 * g.h;
                let near_lm = ctx.points.iter().any(|p| p.distance(centre) < 0.8);
                if near_wall || near_lm {
                    continue;
                }
                let (x, y) = map.px(centre);
                let p = fig.img.get_pixel(x as u32, y as u32 + top).0;
                let want = if ctx.free[c] == 0 {
                    grey += 1;
                    NOT_FREE
                } else if ctx.loc_layers[c] == 0 {
                    NOT_LOCALIZABLE
                } else {
                    coloured += 1;
                    layers_colour(ctx.loc_layers[c] as f64 / g.layers as f64)
                };
                assert_eq!(p, want, "cell ({i}, {j})");
                checked += 1;
            }
        }
        assert!(checked > 300 && grey > 20 && coloured > 200);
        // North up: the notch (outside W) is in the upper half of the map.
        let (_, y_notch) = map.px(DVec2::new(5.0, 8.0));
        let (_, y_floor) = map.px(DVec2::new(5.0, 1.5));
        assert!(y_notch < y_floor);
    }

    #[test]
    fn formats_degrees_and_percentages() {
        assert_eq!(fmt_deg(5.0), "5");
        assert_eq!(fmt_deg(2.5), "2.5");
        assert_eq!(pct(0.0), "0.0%");
        assert_eq!(pct(0.0004), "<0.1%");
    }
}
