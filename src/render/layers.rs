//! What every picture of a build shares: the per-cell summaries (in how
//! many layers a cell is localizable, the smallest component it is part
//! of), the colour rules (count, component) and the keys (counts,
//! landmarks, sensor). Reads a finished [`Build`]; never computes measures.
//!
//! Colours mean the same in every picture: grey = the cell is not wholly in
//! W, white = free but not localizable, colour = localizable (by count,
//! number of layers or component, as the key says).

use super::backdrop;
use super::canvas::Canvas;
use super::colour::{Color, GREY, WHITE, ramp};
use super::layout::Legend;
use crate::engine::Build;
use crate::fmt::{deg, percent};
use crate::grid::Grid;
use crate::map::backdrop::Backdrop;
use crate::measures::{Components, NO_COMPONENT};
use crate::scene::Scene;
use glam::DVec2;
use rayon::prelude::*;

/// Cells not wholly in W.
pub const NOT_FREE: Color = GREY;
/// Free cells that are not localizable.
pub const NOT_LOCALIZABLE: Color = WHITE;

pub use super::colour::component as component_colour;

/// Colour of a localizable voxel's count, from `l` (dark) to `max` (bright).
pub fn count_colour(c: u8, l: u32, max: u8) -> Color {
    let (l, max) = (l as f64, max.max(1) as f64);
    if max <= l {
        return ramp(0.6);
    }
    // The darkest end of the ramp would hide the outline and labels.
    ramp(0.12 + 0.88 * (c as f64 - l) / (max - l))
}

/// The runs of voxel row `row` (layout (T, ny)) with the rank of their
/// component.
fn ranked_runs<'c>(
    comps: &'c Components,
    rank_of: &'c [u32],
    row: usize,
) -> impl Iterator<Item = (usize, usize, u32)> + 'c {
    (comps.row_start[row]..comps.row_start[row + 1]).map(move |x| {
        let run = comps.runs[x];
        (
            run.start as usize,
            run.end as usize,
            rank_of[comps.run_label[x] as usize],
        )
    })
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
    /// Per component id: its rank (0 = largest).
    rank_of: Vec<u32>,
    pub build: &'a Build,
    pub step_deg: f64,
    /// The map under the pictures of a map-based scene.
    pub backdrop: Option<&'a Backdrop>,
}

impl<'a> Ctx<'a> {
    pub fn new(scene: &'a Scene, build: &'a Build) -> Ctx<'a> {
        let grid = build.grid;
        let comps = &build.components;
        let mut rank_of = vec![NO_COMPONENT; comps.count];
        for (r, id) in comps.by_size().into_iter().enumerate() {
            rank_of[id] = r as u32;
        }
        let (nx, ny, cells) = (grid.nx, grid.ny, grid.cells());
        let per_row: Vec<(Vec<u16>, Vec<u32>)> = (0..ny)
            .into_par_iter()
            .map(|i| {
                let mut n = vec![0u16; nx];
                let mut best = vec![NO_COMPONENT; nx];
                for k in 0..grid.layers {
                    for (a, b, r) in ranked_runs(comps, &rank_of, k * ny + i) {
                        for j in a..b {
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
            free: &build.free,
            counts: &build.layers.counts,
            l: scene.sensors.min_landmarks,
            max_count: build.layers.counts.par_iter().copied().max().unwrap_or(0),
            points: scene.landmark_positions(),
            labels: (0..scene.landmarks.len())
                .map(|b| scene.landmark_label(b))
                .collect(),
            loc_layers,
            smallest_rank,
            rank_of,
            build,
            step_deg: scene.grid.theta_step_deg,
            backdrop: None,
        }
    }

    /// The same, with the map drawn under the pictures.
    pub fn with_backdrop(mut self, backdrop: Option<&'a Backdrop>) -> Ctx<'a> {
        self.backdrop = backdrop;
        self
    }

    /// The localizable runs of row `i` in layer `k`: `(first cell, one
    /// past the last, component rank)`, from the components' own runs (no
    /// label per voxel is ever made).
    pub fn ranked_runs(
        &self,
        k: usize,
        i: usize,
    ) -> impl Iterator<Item = (usize, usize, u32)> + '_ {
        ranked_runs(&self.build.components, &self.rank_of, k * self.grid.ny + i)
    }

    /// A map canvas over the grid's extent, `pixels` along its longer side
    /// (more on a map-based scene, so that a building is readable), with
    /// the map drawn if there is one.
    pub fn map(&self, pixels: u32, margin: u32) -> Canvas {
        let pixels = backdrop::picture_pixels(pixels, &self.grid, self.backdrop.is_some());
        self.tile(pixels, margin)
    }

    /// A map canvas of exactly `pixels` along its longer side (the contact
    /// sheet's tiles), with the map drawn if there is one.
    pub fn tile(&self, pixels: u32, margin: u32) -> Canvas {
        let mut c = Canvas::over_grid(&self.grid, pixels, margin);
        if let Some(b) = self.backdrop {
            backdrop::draw(&mut c, b);
        }
        c
    }

    /// `colour` where there is no map; nothing (the map shows) where there
    /// is one: for cells that are not localizable.
    pub fn ground(&self, colour: Color) -> Option<Color> {
        self.backdrop.is_none().then_some(colour)
    }

    /// Key entries of what is not localizable: the white and grey of a
    /// scene without a map (`not_loc` names the white), the map's colours
    /// on a map-based one.
    pub fn ground_legend(&self, not_loc: &str) -> Vec<Legend> {
        if self.backdrop.is_some() {
            return backdrop::legend();
        }
        vec![
            Legend::Swatch(NOT_LOCALIZABLE, not_loc.into()),
            Legend::Swatch(NOT_FREE, "cell not wholly in W".into()),
        ]
    }

    /// Outline and landmarks: with their labels, or with their indices
    /// (small tiles, the key says which is which).
    pub fn decorate(&self, c: &mut Canvas, full_labels: bool) {
        let width = if full_labels && self.backdrop.is_none() {
            2.0
        } else {
            1.0
        };
        c.workspace(&self.scene.workspace, width);
        if full_labels {
            c.landmarks(&self.points, &self.labels);
        } else {
            c.landmark_indices(&self.points);
        }
    }

    /// Colour of cell `c` of layer `k` by count (`None`: the map shows).
    pub fn count_cell(&self, k: usize, c: usize) -> Option<Color> {
        if self.free[c] == 0 {
            return self.ground(NOT_FREE);
        }
        let n = self.counts[k * self.grid.cells() + c];
        if (n as u32) < self.l {
            self.ground(NOT_LOCALIZABLE)
        } else {
            Some(count_colour(n, self.l, self.max_count))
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
        v.extend(self.ground_legend(&format!("fewer than l = {}: not localizable", self.l)));
        v
    }

    /// Key of the landmarks (index, label, position).
    pub fn landmark_legend(&self, with_index: bool) -> Vec<Legend> {
        let mut v = vec![Legend::Gap, Legend::Heading("Landmarks (red dots)".into())];
        if self.points.len() > super::canvas::MAX_LABELLED {
            v.push(Legend::Text(format!(
                "{} landmarks: markers.csv lists them",
                self.points.len()
            )));
            return v;
        }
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

    /// The subtitle lines: scene, sensors ([`Sensors::describe`]), grid.
    ///
    /// [`Sensors::describe`]: crate::scene::Sensors::describe
    pub fn sensor_text(&self) -> Vec<String> {
        let s = &self.scene.sensors;
        let words = s.describe(self.step_deg);
        let needed = format!(
            "l = {} landmarks needed, {} landmarks",
            s.min_landmarks,
            self.points.len()
        );
        let mut lines = match s.only() {
            Some(_) => vec![format!(
                "{}: sensor {}, {needed}",
                self.scene.name, words[0]
            )],
            None => [format!(
                "{}: {} sensors, {needed}",
                self.scene.name,
                s.list.len()
            )]
            .into_iter()
            .chain(words.iter().map(|w| format!("  {w}")))
            .collect(),
        };
        lines.push(format!(
            "grid {} x {} cells of {:.4} x {} layers of {} deg; north up",
            self.grid.nx,
            self.grid.ny,
            self.grid.h,
            self.grid.layers,
            deg(self.step_deg),
        ));
        lines
    }

    /// The subtitle lines after a line of its own.
    pub fn subtitle(&self, first: String) -> Vec<String> {
        let mut v = vec![first];
        v.extend(self.sensor_text());
        v
    }
}

/// Key of the component colours: count and the largest ones with sizes.
pub fn component_legend(ctx: &Ctx, shown: usize) -> Vec<Legend> {
    let m = &ctx.build.measures;
    let mut v = vec![Legend::Heading(format!(
        "{} component{} (6-connected,",
        crate::fmt::or_dash(m.components, |c| c.to_string()),
        if m.components == Some(1) { "" } else { "s" }
    ))];
    v.push(Legend::Heading("theta wraps), largest first".into()));
    let total = m.volume.max(f64::MIN_POSITIVE);
    for (r, comp) in m.component_list.iter().take(shown).enumerate() {
        v.push(Legend::Swatch(
            component_colour(r),
            format!(
                "#{}: {} of L, {} voxels",
                r + 1,
                percent(Some(comp.volume / total), 1) + "%",
                comp.voxels
            ),
        ));
    }
    if m.component_list.len() > shown {
        let rest: f64 = m.component_list[shown..].iter().map(|c| c.volume).sum();
        v.push(Legend::Text(format!(
            "+ {} smaller: {} of L together",
            m.component_list.len() - shown,
            percent(Some(rest / total), 1) + "%"
        )));
    }
    v
}
