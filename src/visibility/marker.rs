//! Markers as they are (DESIGN.md 1 and 3): a landmark detected only from
//! within `max_incidence` of the direction it faces, and within its
//! distance band [min_range, range]. Owns the per-landmark data of that
//! ([`MarkerGeom`], in cell units and radians) and the two voxel tests,
//! each conservative over the whole cell: every point of the cell inside
//! the band, every direction from the landmark to the cell inside the cone.
//!
//! Never decides a landmark's marker (the scene resolves the defaults and
//! the wall's normal: `scene::Marker`) and never rasterises.

use super::{Env, LandmarkGeom, Margins, SensorGeom, prepare_landmark};
use crate::scene::Marker;
use glam::DVec2;
use std::f64::consts::{PI, TAU};

/// The cone of directions from a marker towards poses that detect it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarkerCone {
    /// The direction the marker faces, radians.
    pub normal: f64,
    /// Largest angle from `normal`, radians in (0, pi).
    pub max_incidence: f64,
}

/// What the visibility stage knows of a landmark's marker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarkerGeom {
    /// `None`: seen from all directions.
    pub cone: Option<MarkerCone>,
    /// Nearest distance, cell units (0: none).
    pub min_cells: f64,
    /// The marker's own farthest distance, cell units; `None`: the sensor's
    /// alone. [`range_cells`] gives the one that applies.
    pub range_cells: Option<f64>,
}

impl MarkerGeom {
    /// A landmark seen as far and wide as the sensor allows.
    pub const ANY: MarkerGeom = MarkerGeom {
        cone: None,
        min_cells: 0.0,
        range_cells: None,
    };

    /// `m` on a grid of cell size `h`.
    pub fn new(m: &Marker, h: f64) -> MarkerGeom {
        MarkerGeom {
            cone: m.cone().map(|(normal, max_incidence)| MarkerCone {
                normal,
                max_incidence,
            }),
            min_cells: m.min_range / h,
            range_cells: m.range.map(|r| r / h),
        }
    }
}

impl Env {
    /// Prepares a set of landmarks (in W). The k-th of them at a position
    /// takes the marker of the scene's k-th landmark there, so the scene's
    /// own set gets its own markers, stacked ones included; any other
    /// position (the optimiser's, an evaluated set) gets the `[markers]`
    /// defaults, facing the room from a wall.
    pub fn landmarks(&self, positions: &[DVec2]) -> Vec<LandmarkGeom> {
        (0..positions.len())
            .map(|b| {
                let p = positions[b];
                self.landmark_nth(p, positions[..b].iter().filter(|&&q| q == p).count())
            })
            .collect()
    }

    pub(super) fn landmark_nth(&self, pos: DVec2, nth: usize) -> LandmarkGeom {
        let marker = self
            .scene_markers
            .iter()
            .filter(|(p, _)| *p == pos)
            .nth(nth)
            .map_or_else(|| self.markers.at(&self.workspace, pos), |(_, m)| *m);
        LandmarkGeom {
            marker: MarkerGeom::new(&marker, self.grid.h),
            ..prepare_landmark(&self.edges, &self.grid, pos)
        }
    }
}

/// The smaller of two ranges (`None`: infinite).
fn nearer(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(p), Some(r)) => Some(p.min(r)),
        (p, r) => p.or(r),
    }
}

/// The range that limits landmark `lm`, cell units: the smaller of the
/// farthest-seeing sensor's and the marker's (`None`: infinite).
pub fn range_cells(env: &Env, lm: &LandmarkGeom) -> Option<f64> {
    nearer(env.range_cells, lm.marker.range_cells)
}

/// Every point of the cell lies in the band of the farthest-seeing sensor
/// and the marker (with the smallest nearest distance of any sensor): what
/// every sensor that counts the cell needs. With one sensor, its band.
pub fn in_band(env: &Env, lm: &LandmarkGeom, rel: &[DVec2; 4], m: &Margins) -> bool {
    let min = lm.marker.min_cells.max(env.min_cells);
    in_band_of(range_cells(env, lm), min, rel, m)
}

/// Every point of the cell lies in the band of sensor `h` and the marker:
/// the nearer of their ranges, the farther of their nearest distances.
pub fn in_head_band(lm: &LandmarkGeom, h: &SensorGeom, rel: &[DVec2; 4], m: &Margins) -> bool {
    let min = lm.marker.min_cells.max(h.min_cells);
    in_band_of(nearer(h.range_cells, lm.marker.range_cells), min, rel, m)
}

/// Every point of the cell lies in the band [min, range] (cell units):
/// its farthest corner within the range, and its nearest point (of the box
/// inflated by the margin; not a corner: B may face a side) at least `min`
/// away. `rel` are the corners minus B, in cell units.
pub fn in_band_of(range: Option<f64>, min: f64, rel: &[DVec2; 4], m: &Margins) -> bool {
    if let Some(r) = range {
        let far = rel.iter().map(|c| c.length_squared()).fold(0.0, f64::max);
        if far > r * r * (1.0 - m.range_rel) {
            return false;
        }
    }
    if min > 0.0 {
        let (lo, hi) = (rel[0].min(rel[2]), rel[0].max(rel[2]));
        // Per axis, how far the origin lies outside the inflated box.
        let gap = |lo: f64, hi: f64| (lo - m.delta).max(-hi - m.delta).max(0.0);
        let near = DVec2::new(gap(lo.x, hi.x), gap(lo.y, hi.y)).length_squared();
        if near < min * min * (1.0 + m.range_rel) {
            return false;
        }
    }
    true
}

/// Every direction from B to the cell lies in the marker's cone, tightened
/// by the angle margin: `phi_min ..= phi_max` are the directions from the
/// cell's corners to B (unwrapped, spanning less than pi), so the
/// directions from B to the cell are those plus pi.
pub fn in_cone(lm: &LandmarkGeom, phi_min: f64, phi_max: f64, m: &Margins) -> bool {
    let Some(c) = lm.marker.cone else {
        return true;
    };
    let t0 = (phi_min + PI - (c.normal - c.max_incidence)).rem_euclid(TAU);
    t0 >= m.angle && t0 + (phi_max - phi_min) <= 2.0 * c.max_incidence - m.angle
}
