//! The map pictures of a build: the contact sheet of every layer, the
//! projected and the secure area, the components projected to the plane,
//! and one picture per layer. All north up, with the workspace outline, the
//! landmarks and a colour key. Returns canvases; never writes files.

use super::canvas::{Canvas, Cone};
use super::colour::{BLACK, BLUE, Color, GREY, ramp};
use super::layers::{Ctx, NOT_FREE, NOT_LOCALIZABLE, component_colour, component_legend};
use super::layout::{Legend, figure, key_origin, scale_legend};
use super::text::Style;
use crate::fmt::{deg, or_dash, percent};
use crate::measures::NO_COMPONENT;
use glam::DVec2;
use rayon::prelude::*;

/// Size of the map pictures (pixels along the longer side).
pub const MAP_PIXELS: u32 = 720;
pub const MAP_MARGIN: u32 = 24;
/// A single layer's picture, larger.
const LAYER_PIXELS: u32 = 900;
/// Width the contact sheet's tiles share, their margin, the caption band
/// above each tile and the radius of its sensor inset.
const SHEET_PIXELS: u32 = 1700;
const TILE_MARGIN: u32 = 8;
const TILE_BAND: i64 = 24;
const TILE_INSET_R: f64 = 10.0;
/// The sensor inset of a layer picture: room in the key, radius.
const INSET_ROOM: i64 = 76;
const INSET_R: f64 = 32.0;

/// Most tiles a contact sheet shows: beyond it the layers are sampled evenly
/// (and the key says so), so that a fine theta step cannot ask for a
/// picture of gigapixels.
pub const MAX_SHEET_TILES: usize = 144;

/// The layers a contact sheet shows: all of them, or [`MAX_SHEET_TILES`]
/// evenly spaced ones starting at layer 0.
pub fn sheet_layers(layers: usize) -> Vec<usize> {
    if layers <= MAX_SHEET_TILES {
        return (0..layers).collect();
    }
    (0..MAX_SHEET_TILES)
        .map(|n| n * layers / MAX_SHEET_TILES)
        .collect()
}

/// Columns of a contact sheet of `t` tiles of width/height `aspect`: about
/// 1.2 times wider than tall, a count that fills the last row when one is
/// near.
fn sheet_columns(t: usize, aspect: f64) -> usize {
    let ideal = (t as f64 * 1.2 / aspect).sqrt();
    let lo = (ideal * 0.8).floor().max(1.0) as usize;
    let hi = ((ideal * 1.3).ceil() as usize).max(lo);
    (lo..=hi)
        .filter(|c| t.is_multiple_of(*c))
        .min_by(|a, b| {
            (*a as f64 - ideal)
                .abs()
                .total_cmp(&(*b as f64 - ideal).abs())
        })
        .unwrap_or(ideal.ceil() as usize)
        .clamp(1, t)
}

/// All T layers as tiles, titled with theta_k, coloured by count.
pub fn contact_sheet(ctx: &Ctx) -> Canvas {
    let g = &ctx.grid;
    let shown = sheet_layers(g.layers);
    let t = shown.len();
    let cols = sheet_columns(t, g.nx as f64 / g.ny as f64);
    let rows = t.div_ceil(cols);
    let tile_px = (SHEET_PIXELS / cols as u32).clamp(60, 220);
    let cones = Cone::of(&ctx.scene.sensors);
    // The map under every tile is the same: drawn once.
    let base = ctx.tile(tile_px, TILE_MARGIN);
    let scale = scale_legend(&base);
    let tiles: Vec<Canvas> = shown
        .par_iter()
        .map(|&k| {
            let mut c = base.clone();
            c.raster_cells(g, |cell| ctx.count_cell(k, cell));
            ctx.decorate(&mut c, false);
            c
        })
        .collect();
    let band = TILE_BAND;
    let (tw, th) = (tiles[0].width() as i64, tiles[0].img_height() as i64 + band);
    let mut sheet = Canvas::blank((cols as i64 * tw) as u32, (rows as i64 * th) as u32);
    for (n, (tile, &k)) in tiles.iter().zip(&shown).enumerate() {
        let (x, y) = ((n % cols) as i64 * tw, (n / cols) as i64 * th);
        sheet.blit(tile, x, y + band);
        let theta = k as f64 * ctx.step_deg;
        sheet.text_px(
            x + 8,
            y + 6,
            &format!("{} deg", deg(theta)),
            Style::BODY,
            BLACK,
        );
        let r = TILE_INSET_R;
        sheet.sensor_inset(
            (x as f64 + tw as f64 - r - 8.0, y as f64 + r + 2.0),
            r,
            theta.to_radians(),
            &cones,
        );
        sheet.rect_px(x, y, x + tw - 1, y + th - 1, GREY);
    }
    let mut legend = ctx.count_legend();
    legend.extend([Legend::Gap, Legend::Heading("Tiles".into())]);
    if t == g.layers {
        legend.push(Legend::Text("one per layer k, titled theta_k".into()));
    } else {
        legend.push(Legend::Text(format!(
            "{t} of the {} layers, evenly spaced,",
            g.layers
        )));
        legend.push(Legend::Text("each titled theta_k".into()));
    }
    legend.extend([
        Legend::Text(format!(
            "(covers theta_k +- {} deg)",
            deg(ctx.step_deg / 2.0)
        )),
        Legend::Text("corner: sensor direction (blue)".into()),
        Legend::Text("and field of view (grey)".into()),
    ]);
    legend.extend(scale);
    legend.extend(ctx.landmark_legend(true));
    figure(
        &format!(
            "Localization space, layer by layer: {}% of W x 2pi",
            percent(Some(ctx.build.measures.volume_fraction), 1)
        ),
        &ctx.subtitle("one tile per layer k, at orientation theta_k, coloured by the number of landmarks counted".into()),
        &sheet,
        &legend,
    )
}

/// Cells localizable in at least one layer, shaded by how many.
pub fn projected(ctx: &Ctx) -> Canvas {
    let g = &ctx.grid;
    let t = g.layers as f64;
    let mut c = ctx.map(MAP_PIXELS, MAP_MARGIN);
    c.raster_cells(g, |cell| {
        if ctx.free[cell] == 0 {
            ctx.ground(NOT_FREE)
        } else if ctx.loc_layers[cell] == 0 {
            ctx.ground(NOT_LOCALIZABLE)
        } else {
            Some(layers_colour(ctx.loc_layers[cell] as f64 / t))
        }
    });
    let free = |cell: usize| ctx.free.get(cell).is_some_and(|&v| v != 0);
    let names = super::placement::draw_rois(&mut c, g, &ctx.scene.roi, &free);
    ctx.decorate(&mut c, true);
    super::placement::draw_roi_names(&mut c, &names);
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
            deg(ctx.scene.grid.theta_step_deg)
        )),
    ];
    legend.extend(ctx.ground_legend("none: not localizable"));
    legend.extend(super::placement::roi_legend(&ctx.scene.roi));
    legend.extend(scale_legend(&c));
    legend.extend(ctx.landmark_legend(false));
    figure(
        &format!(
            "Projected area: {}% of W",
            percent(ctx.build.measures.projected_area_fraction, 1)
        ),
        &ctx.subtitle(
            "cells localizable in at least one orientation, shaded by in how many".into(),
        ),
        &c,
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
        if ctx.free[cell] == 0 {
            ctx.ground(NOT_FREE)
        } else if ctx.loc_layers[cell] == t {
            Some(SECURE)
        } else if ctx.loc_layers[cell] > 0 {
            Some(SOME)
        } else {
            ctx.ground(NOT_LOCALIZABLE)
        }
    });
    ctx.decorate(&mut c, true);
    let m = &ctx.build.measures;
    let mut legend = vec![
        Legend::Heading("Cells".into()),
        Legend::Swatch(
            SECURE,
            format!(
                "secure: every orientation ({}%)",
                percent(m.secure_area_fraction, 1)
            ),
        ),
        Legend::Swatch(
            SOME,
            format!(
                "some orientations only ({}%)",
                percent(
                    (m.projected_area_fraction.zip(m.secure_area_fraction)).map(|(p, s)| p - s),
                    1
                )
            ),
        ),
    ];
    legend.extend(ctx.ground_legend("no orientation"));
    legend.push(Legend::Text("(percentages of area(W))".into()));
    legend.extend(scale_legend(&c));
    legend.extend(ctx.landmark_legend(false));
    figure(
        &format!("Secure area: {}% of W", percent(m.secure_area_fraction, 1)),
        &ctx.subtitle("cells localizable in every orientation".into()),
        &c,
        &legend,
    )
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
            for i in 0..g.ny {
                for (a, b, r) in ctx.ranked_runs(k, i) {
                    let r = r as usize;
                    if r < n {
                        let p = DVec2::new(a as f64, i as f64);
                        let q = DVec2::new(b as f64, (i + 1) as f64);
                        e[r] = Some(match e[r] {
                            Some(x) => Extent {
                                lo: x.lo.min(p),
                                hi: x.hi.max(q),
                            },
                            None => Extent { lo: p, hi: q },
                        });
                    }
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
    // Components smaller than this on the map are ringed, with room.
    const RINGED_BELOW_PX: f64 = 40.0;
    const RING_ROOM: f64 = 6.0;
    let g = &ctx.grid;
    let mut c = ctx.map(MAP_PIXELS, MAP_MARGIN);
    c.raster_cells(g, |cell| {
        if ctx.free[cell] == 0 {
            ctx.ground(NOT_FREE)
        } else {
            match ctx.smallest_rank[cell] {
                NO_COMPONENT => ctx.ground(NOT_LOCALIZABLE),
                r => Some(component_colour(r as usize)),
            }
        }
    });
    ctx.decorate(&mut c, true);
    let extents = component_extents(ctx, SHOWN);
    for (r, e) in extents.iter().enumerate().skip(1) {
        let Some(e) = e else { continue };
        let (a, b) = (c.px(g.to_scene(e.lo)), c.px(g.to_scene(e.hi)));
        let size = (b.0 - a.0).abs().max((b.1 - a.1).abs());
        if size > RINGED_BELOW_PX {
            continue;
        }
        let centre = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
        let rad = size / 2.0 + RING_ROOM;
        c.circle_px(centre.0, centre.1, rad, 1.5, BLACK);
        let at = (centre.0 + rad * 0.7, centre.1 + rad * 0.7);
        c.label_px(at, &format!("#{}", r + 1), Style::BODY, BLACK);
    }
    let mut legend = component_legend(ctx, SHOWN);
    legend.extend(ctx.ground_legend("not localizable"));
    legend.extend([
        Legend::Gap,
        Legend::Text("A cell shows the smallest".into()),
        Legend::Text("component it is part of in some".into()),
        Legend::Text("orientation; small components".into()),
        Legend::Text("are ringed and numbered. The 3D".into()),
        Legend::Text("view shows them along theta.".into()),
    ]);
    legend.extend(scale_legend(&c));
    legend.extend(ctx.landmark_legend(false));
    let m = &ctx.build.measures;
    figure(
        &format!(
            "Connected components: {} (volume {} of W x 2pi)",
            or_dash(m.components, |c| c.to_string()),
            percent(Some(m.volume_fraction), 1) + "%"
        ),
        &ctx.subtitle(
            "components of the localizable voxels (6-connected, theta wraps), projected to the plane"
                .into(),
        ),
        &c,
        &legend,
    )
}

/// One layer, large, coloured by count, with the sensor direction.
pub fn layer(ctx: &Ctx, k: usize) -> Canvas {
    let g = &ctx.grid;
    let mut c = ctx.map(LAYER_PIXELS, MAP_MARGIN);
    c.raster_cells(g, |cell| ctx.count_cell(k, cell));
    ctx.decorate(&mut c, true);
    let theta = k as f64 * ctx.step_deg;
    let cells = g.cells();
    let loc = (0..cells)
        .filter(|&x| ctx.counts[k * cells + x] as u32 >= ctx.l)
        .count();
    let free = ctx.free.iter().filter(|&&f| f != 0).count().max(1);
    let mut legend = vec![
        Legend::Heading("Sensor direction".into()),
        Legend::Space(INSET_ROOM),
        Legend::Text(format!(
            "theta = {} deg (+- {})",
            deg(theta),
            deg(ctx.step_deg / 2.0)
        )),
    ];
    legend.extend(fov_legend(&ctx.scene.sensors, ctx.step_deg));
    legend.push(Legend::Gap);
    legend.extend(ctx.count_legend());
    legend.extend(scale_legend(&c));
    legend.extend(ctx.landmark_legend(false));
    let subtitle = ctx.subtitle(format!(
        "{} of the free cells localizable in this layer, coloured by the number of landmarks counted",
        percent(Some(loc as f64 / free as f64), 1) + "%"
    ));
    let mut f = figure(
        &format!("Layer {k}: theta = {} deg", deg(theta)),
        &subtitle,
        &c,
        &legend,
    );
    // Centre of the Space under the first heading.
    let (kx, ky) = key_origin(c.width(), subtitle.len());
    let centre = (
        (kx + INSET_ROOM / 2) as f64,
        (ky + legend[0].height() + INSET_ROOM / 2) as f64,
    );
    f.sensor_inset(
        centre,
        INSET_R,
        theta.to_radians(),
        &Cone::of(&ctx.scene.sensors),
    );
    f.disk_px(centre.0, centre.1, 2.0, BLUE);
    f
}

/// The key's lines of the sensors' fields of view, in the words of
/// [`crate::scene::Sensors::describe`].
fn fov_legend(s: &crate::scene::Sensors, step_deg: f64) -> Vec<Legend> {
    (s.describe(step_deg).into_iter())
        .map(Legend::Text)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::{BackendChoice, Engine};
    use crate::scene::Scene;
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
        let ctx = Ctx::new(&scene, &build);
        let fig = projected(&ctx);
        let mut map = ctx.map(MAP_PIXELS, MAP_MARGIN);
        // The same decoration as the figure's map: where its labels went.
        ctx.decorate(&mut map, true);
        let halo = crate::render::text::PAD + 1;
        let under_label = |x: f64, y: f64| {
            let (x, y) = (x as i64, y as i64);
            map.taken()
                .iter()
                .any(|r| x >= r.x0 - halo && x < r.x1 + halo && y >= r.y0 - halo && y < r.y1 + halo)
        };
        let top = super::super::layout::figure_top(ctx.subtitle(String::new()).len()) as u32;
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
                if under_label(x, y) {
                    continue;
                }
                let p = fig.get(x as u32, y as u32 + top);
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
}
