//! The shadow of one boundary edge seen from a landmark, as a convex
//! polygon in the landmark's frame (cell units): the wedge of points X whose
//! segment [B, X] meets the edge, clipped and inflated (`shadow_polygon`,
//! `clip_half_plane`), its distance from B, and the landmark's reach (`Reach`: the
//! box beyond which its range cuts shadows and cells). The
//! rasterisation of these polygons is the parent's `shadow_spans`.

use super::{Env, FLAT_SIN_CPU, LandmarkGeom, Margins, marker};
use crate::geometry::Edge;
use crate::grid::{Grid, span_to_cells};
use glam::DVec2;

/// The shadow of edge (a, b) seen from the landmark, as a convex polygon in
/// the landmark's frame (cell units), clipped to the grid's box plus one cell
/// (and, given a `reach`, to the box [-reach, reach]^2 around B: see
/// [`Reach`]) and inflated by `delta`. Every point X of the clip box whose
/// segment [B, X] meets the edge lies inside it. `None` when the clip is
/// empty.
pub fn shadow_polygon(
    grid: &Grid,
    lm: &LandmarkGeom,
    e: &Edge,
    delta: f64,
    reach: Option<f64>,
) -> Option<Vec<DVec2>> {
    // Subtract in scene units first: exact rounding of the difference, then
    // a relative error from the scale.
    let mut p = (e.a - lm.pos) / grid.h;
    let mut q = (e.b - lm.pos) / grid.h;
    // Orient the wedge so that Q is counter-clockwise from P. When B lies
    // within rounding of the edge itself the computed sign means nothing;
    // B is in W, and W is to the left of a -> b, so keep (a, b).
    let cross = p.perp_dot(q);
    let flat = cross.abs() <= FLAT_SIN_CPU * p.length() * q.length() && p.dot(q) < 0.0;
    if !flat && cross < 0.0 {
        std::mem::swap(&mut p, &mut q);
    }
    let (ph, qh) = (p.normalize_or_zero(), q.normalize_or_zero());
    // Constraints n . X >= d.
    let mut planes: Vec<(DVec2, f64)> = Vec::with_capacity(4);
    planes.push((DVec2::new(-ph.y, ph.x), -delta)); // left of ray B->P
    planes.push((DVec2::new(qh.y, -qh.x), -delta)); // right of ray B->Q
    let ev = q - p;
    if ev.length() > 0.0 {
        let eh = ev / ev.length();
        let n3 = DVec2::new(eh.y, -eh.x); // away from B
        planes.push((n3, n3.dot(p) - delta));
    }
    let m = ph + qh;
    if m.length() > 0.1 {
        let mh = m / m.length();
        planes.push((mh, mh.dot(p).min(mh.dot(q)) - delta));
    }
    let b = lm.cell;
    let mut lo = DVec2::new(-b.x - 1.0, -b.y - 1.0);
    let mut hi = DVec2::new(grid.nx as f64 - b.x + 1.0, grid.ny as f64 - b.y + 1.0);
    if let Some(r) = reach {
        lo = lo.max(DVec2::splat(-r));
        hi = hi.min(DVec2::splat(r));
    }
    let mut poly = crate::grid::box_corners(lo, hi).to_vec();
    for (n, d) in planes {
        poly = clip_half_plane(&poly, n, d);
        if poly.is_empty() {
            return None;
        }
    }
    Some(poly)
}

/// Sutherland-Hodgman: the part of convex `poly` where n . X >= d.
pub fn clip_half_plane(poly: &[DVec2], n: DVec2, d: f64) -> Vec<DVec2> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    let len = poly.len();
    for k in 0..len {
        let (a, b) = (poly[k], poly[(k + 1) % len]);
        let (da, db) = (n.dot(a) - d, n.dot(b) - d);
        if da >= 0.0 {
            out.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            out.push(a + (b - a) * t);
        }
    }
    out
}

/// How far a range-limited landmark can count a cell, and so which shadows
/// and cells its footprint needs at all.
///
/// A cell that passes the range test of [`super::cell_footprint`] has its farthest
/// corner, hence every point, within r of B (r^2 (1 - range_rel) <= r^2).
/// With `reach` = r + 2 delta:
/// - the cells of [`Reach::rows`] x [`Reach::cols`] (those within delta of
///   the box [-reach, reach]^2 around B) hold every such cell; the others
///   are refused by the range test anyway, so they are never visited;
/// - a shadow polygon clipped to that box marks the same cells within range
///   as the unclipped one: a cell is marked when some point X of the polygon
///   lies within delta of it along both axes (its row strip and its column
///   span are both inflated by delta, and a convex polygon's slice of a
///   strip projects onto a whole interval), and for a cell within r such an
///   X lies within r + delta < reach of B along each axis, so in the box;
/// - an edge whose clipped shadow lies farther than reach from B is skipped:
///   that X would lie within r + sqrt(2) delta < reach of B, so no cell
///   within range meets its inflated shadow; every cell it would mark has a
///   corner beyond range and is refused by the range test anyway.
///
/// Footprints are thus the same words as without any of this, barring a tie
/// at the last bit of a clipped vertex (tests/all/walls.rs checks it against a
/// run with infinite range, masked by the range test). The cut is exact
/// where it matters for the contract too: it only ever drops shadow marks
/// on cells the range test refuses.
#[derive(Clone, Debug, PartialEq)]
pub struct Reach {
    /// r + 2 delta in cell units; `None` for an infinite range.
    pub reach: Option<f64>,
    /// Rows that may count the landmark (inclusive; i0 > i1: none).
    pub rows: (i64, i64),
    /// Columns that may count the landmark (inclusive; j0 > j1: none).
    pub cols: (i64, i64),
}

impl Reach {
    /// The reach of landmark `lm` with margins `m`.
    pub fn new(env: &Env, lm: &LandmarkGeom, m: &Margins) -> Reach {
        let g = &env.grid;
        let Some(r) = marker::range_cells(env, lm) else {
            return Reach {
                reach: None,
                rows: (0, g.ny as i64 - 1),
                cols: (0, g.nx as i64 - 1),
            };
        };
        let reach = r + 2.0 * m.delta;
        let b = lm.cell;
        Reach {
            reach: Some(reach),
            rows: span_to_cells(b.y - reach, b.y + reach, m.delta, g.ny),
            cols: span_to_cells(b.x - reach, b.x + reach, m.delta, g.nx),
        }
    }
}

/// Distance from B (the origin of the landmark's frame) to the convex
/// polygon `poly` (0 when B lies in it).
pub(super) fn distance_from_landmark(poly: &[DVec2]) -> f64 {
    let n = poly.len();
    let o = (0..n).map(|k| poly[k].perp_dot(poly[(k + 1) % n]));
    // Either orientation: B inside when it is on one side of every edge.
    let (mut pos, mut neg) = (true, true);
    for c in o {
        pos &= c >= 0.0;
        neg &= c <= 0.0;
    }
    if pos || neg {
        return 0.0;
    }
    (0..n)
        .map(|k| {
            let (a, b) = (poly[k], poly[(k + 1) % n]);
            let d = b - a;
            let l2 = d.length_squared();
            let t = if l2 > 0.0 {
                (-a.dot(d) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (a + d * t).length()
        })
        .fold(f64::INFINITY, f64::min)
}
