//! One cell seen from one landmark (DESIGN.md 3, items 3 to 5): range,
//! marker, field of view and free cone, once line of sight is decided;
//! one word for a scene with one sensor, one per sensor (merged into
//! disjoint ranges) for several. The WGSL twin is `cell_footprint_with` in
//! shaders/visibility.wgsl.

use super::row::wrap_pi;
use super::{Env, LandmarkGeom, Margins, contact, marker, union_arcs};
use crate::grid::cell_box;
use glam::DVec2;
use std::f64::consts::{PI, TAU};

/// Range, marker, field of view and free cone of cell (i, j) seen from a landmark:
/// `rel` are the cell's four corners minus the landmark, in cell units.
/// Returns the packed footprint word (0: not counted in any layer).
pub fn cell_footprint(
    env: &Env,
    lm: &LandmarkGeom,
    (i, j): (usize, usize),
    rel: [DVec2; 4],
    m: &Margins,
) -> u32 {
    cell_footprint_with(env, lm, (i, j), rel, m, |k| (-rel[k].y).atan2(-rel[k].x))
}

/// [`cell_footprint`] with the direction from corner k to B given by
/// `angle(k)` (so that a caller can share corner angles between cells);
/// called only once the cheap tests pass. The word of the first sensor:
/// for a scene with one sensor, its footprint word ([`cell_words_with`]
/// for several).
pub fn cell_footprint_with(
    env: &Env,
    lm: &LandmarkGeom,
    (i, j): (usize, usize),
    rel: [DVec2; 4],
    m: &Margins,
    angle: impl Fn(usize) -> f64,
) -> u32 {
    match cell_sight(env, lm, (i, j), &rel, m, angle) {
        Some((phi_min, phi_max)) => env.sensor_geoms[0]
            .layer_range(phi_min, phi_max, m, &env.grid)
            .word(),
        None => 0,
    }
}

/// The words of cell (i, j) for every sensor, one per plane: each
/// sensor's layer range where its own band holds, merged into disjoint
/// ranges ([`union_arcs`]); `out` has one slot per sensor. With sensors
/// mounted off the centre they are left unmerged, each sensor's own
/// (what `offset::apply` reads).
pub fn cell_words_with(
    env: &Env,
    lm: &LandmarkGeom,
    (i, j): (usize, usize),
    rel: [DVec2; 4],
    m: &Margins,
    angle: impl Fn(usize) -> f64,
    out: &mut [u32],
) {
    out.fill(0);
    let Some((phi_min, phi_max)) = cell_sight(env, lm, (i, j), &rel, m, angle) else {
        return;
    };
    for (h, w) in env.sensor_geoms.iter().zip(out.iter_mut()) {
        if marker::in_head_band(lm, h, &rel, m) {
            *w = h.layer_range(phi_min, phi_max, m, &env.grid).word();
        }
    }
    if env.offsets.is_none() {
        union_arcs(out, env.grid.layers);
    }
}

/// The directions phi_min ..= phi_max from the cell's corners to B
/// (unwrapped) when the cell passes every test that no sensor's opening
/// decides: B outside the cell, the band of the farthest-seeing sensor,
/// the marker's cone and the free cone. `None`: no sensor counts B there.
fn cell_sight(
    env: &Env,
    lm: &LandmarkGeom,
    (i, j): (usize, usize),
    rel: &[DVec2; 4],
    m: &Margins,
    angle: impl Fn(usize) -> f64,
) -> Option<(f64, f64)> {
    let g = &env.grid;
    let (lo, hi) = (rel[0].min(rel[2]), rel[0].max(rel[2]));
    // B in the (inflated) cell: directions from the cell to B span everything.
    if lo.x - m.delta <= 0.0
        && hi.x + m.delta >= 0.0
        && lo.y - m.delta <= 0.0
        && hi.y + m.delta >= 0.0
    {
        return None;
    }
    if !marker::in_band(env, lm, rel, m) {
        return None;
    }
    // Directions from the corners to B, unwrapped around corner 0's (B is
    // outside the cell, so they span less than pi).
    let phi_0 = angle(0);
    let (mut dlo, mut dhi) = (0.0f64, 0.0f64);
    for k in 1..4 {
        let d = wrap_pi(angle(k) - phi_0);
        dlo = dlo.min(d);
        dhi = dhi.max(d);
    }
    let (phi_min, phi_max) = (phi_0 + dlo, phi_0 + dhi);
    if !marker::in_cone(lm, phi_min, phi_max, m) {
        return None;
    }
    if let Some(cone) = lm.cone {
        // Directions from B to the cell are phi + pi.
        let t0 = (phi_min + PI - cone.start).rem_euclid(TAU);
        let strictly_inside = t0 >= m.angle && t0 + (phi_max - phi_min) <= cone.width - m.angle;
        // A cell along the landmark's own wall touches the cone's border.
        let on_inner_side = || {
            let (lo, hi) = cell_box(g, i, j);
            m.exact_contact && contact::in_free_cone(&env.edges, lm, lo, hi)
        };
        if !strictly_inside && !on_inner_side() {
            return None;
        }
    }
    Some((phi_min, phi_max))
}
