//! The workspace's rings checked: each a simple polygon of finite
//! vertices that encloses a region, the holes strictly inside the outer
//! ring and pairwise disjoint. Every refusal points at the line of the
//! vertex or edge concerned.
//!
//! Never orients or stores the rings ([`Workspace::new`] does).

use super::MAX_COORDINATE;
use super::field::{Ctx, list, pt};
use super::raw::RawRing;
use crate::error::Result;
use crate::fmt::short;
use crate::geometry::{Workspace, inside_ring, orient, segments_intersect, signed_area2};
use glam::DVec2;

/// The validated workspace of the file's rings.
pub(super) fn workspace(cx: &Ctx, outer: &RawRing, holes: Option<&[RawRing]>) -> Result<Workspace> {
    let outer = ring(cx, "workspace.outer", outer)?;
    let raw_holes = holes.unwrap_or(&[]);
    let holes = raw_holes
        .iter()
        .enumerate()
        .map(|(k, h)| ring(cx, &format!("workspace.holes[{k}]"), h))
        .collect::<Result<Vec<_>>>()?;
    check_holes(cx, &outer, &holes, raw_holes)?;
    Ok(Workspace::new(outer, holes))
}

/// Validates one ring: >= 3 vertices of 2 finite numbers each, no repeated
/// vertex, non-zero area, no self-intersection.
pub(super) fn ring(cx: &Ctx, field: &str, raw: &RawRing) -> Result<Vec<DVec2>> {
    let pts = &raw.value;
    let ring_line = cx.lines.of(&raw.at);
    if pts.len() < 3 {
        return Err(cx.invalid(
            field,
            ring_line,
            format!(
                "{} vertices given; a polygon needs at least 3 [x, y] pairs",
                pts.len()
            ),
        ));
    }
    let line_of = |i: usize| cx.lines.of(&pts[i].at);
    for (i, p) in pts.iter().enumerate() {
        let c = &p.value;
        if c.len() != 2 {
            return Err(cx.invalid(
                field,
                line_of(i),
                format!(
                    "vertex {i} {} has {} numbers; give [x, y]",
                    list(c),
                    c.len()
                ),
            ));
        }
        if !c.iter().all(|v| v.is_finite() && v.abs() <= MAX_COORDINATE) {
            return Err(cx.invalid(
                field,
                line_of(i),
                format!(
                    "vertex {i} {} is not a finite coordinate pair; give numbers of magnitude at most {MAX_COORDINATE:e}",
                    list(c)
                ),
            ));
        }
    }
    let v: Vec<DVec2> = pts
        .iter()
        .map(|p| DVec2::new(p.value[0], p.value[1]))
        .collect();
    let n = v.len();
    // Any repeat, not only consecutive ones: a ring that visits a point
    // twice is not simple.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        v[a].x
            .total_cmp(&v[b].x)
            .then(v[a].y.total_cmp(&v[b].y))
            .then(a.cmp(&b))
    });
    for w in order.windows(2) {
        let (i, j) = (w[0].min(w[1]), w[0].max(w[1]));
        if v[i] == v[j] {
            return Err(cx.invalid(
                field,
                line_of(j),
                format!(
                    "vertex {j} {} repeats vertex {i}; a polygon visits each point once: remove the duplicate",
                    pt(v[j])
                ),
            ));
        }
    }
    // All on one line (exact): said plainly rather than as a fold-back.
    let far = (1..n)
        .max_by(|&a, &b| v[a].distance(v[0]).total_cmp(&v[b].distance(v[0])))
        .unwrap_or(1);
    if (1..n).all(|i| orient(v[0], v[far], v[i]) == 0.0) {
        return Err(cx.invalid(
            field,
            ring_line,
            "the polygon has zero area (all its vertices lie on one line); give a simple polygon that encloses a region",
        ));
    }
    if let Some((i, j, adjacent)) = first_crossing(&v) {
        let (a, b, c, d) = (v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]);
        return Err(cx.invalid(
            field,
            line_of(j),
            format!(
                "edge {i} ({} to {}) and edge {j} ({} to {}) {}: the polygon is not simple; give the vertices in boundary order, without crossings",
                pt(a),
                pt(b),
                pt(c),
                pt(d),
                if adjacent { "fold back on each other" } else { "cross or touch" }
            ),
        ));
    }
    // Simple but so thin that its area is lost in rounding.
    let extent = bbox_extent(&v);
    if signed_area2(&v).abs() <= 1e-12 * extent * extent {
        return Err(cx.invalid(
            field,
            ring_line,
            format!(
                "the polygon's area {:e} is negligible against its extent {}; give a polygon that encloses a region",
                signed_area2(&v).abs() / 2.0,
                short(extent)
            ),
        ));
    }
    Ok(v)
}

/// The first pair of edges (i, j, adjacent) that cross, touch away from a
/// shared vertex, or fold back on each other.
fn first_crossing(v: &[DVec2]) -> Option<(usize, usize, bool)> {
    let n = v.len();
    for i in 0..n {
        for j in i + 1..n {
            // Adjacent edges share a vertex; they may only overlap there.
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            let (a, b) = (v[i], v[(i + 1) % n]);
            let (c, d) = (v[j], v[(j + 1) % n]);
            let bad = if adjacent {
                let (shared, other_i, other_j) = if j == i + 1 { (b, a, d) } else { (a, b, c) };
                // Folding back on itself: the far ends lie on the other edge.
                orient(other_i, shared, other_j) == 0.0
                    && (other_i - shared).dot(other_j - shared) > 0.0
            } else {
                segments_intersect(a, b, c, d)
            };
            if bad {
                return Some((i, j, adjacent));
            }
        }
    }
    None
}

fn bbox_extent(v: &[DVec2]) -> f64 {
    let lo = v.iter().fold(DVec2::splat(f64::INFINITY), |a, p| a.min(*p));
    let hi = v
        .iter()
        .fold(DVec2::splat(f64::NEG_INFINITY), |a, p| a.max(*p));
    (hi - lo).max_element()
}

/// Edges of a ring as (index, start, end).
fn edges_of(r: &[DVec2]) -> impl Iterator<Item = (usize, DVec2, DVec2)> + '_ {
    (0..r.len()).map(move |i| (i, r[i], r[(i + 1) % r.len()]))
}

/// The first edge of `h` that crosses or touches an edge of `g`, as
/// (edge of h, its ends, edge of g, its ends).
fn meeting(h: &[DVec2], g: &[DVec2]) -> Option<(usize, DVec2, DVec2, usize, DVec2, DVec2)> {
    edges_of(h).find_map(|(e, a, b)| {
        edges_of(g)
            .find(|&(_, c, d)| segments_intersect(a, b, c, d))
            .map(|(f, c, d)| (e, a, b, f, c, d))
    })
}

/// Holes strictly inside the outer ring and pairwise disjoint (no touching,
/// no nesting). `raw` gives the lines of the holes' vertices.
fn check_holes(cx: &Ctx, outer: &[DVec2], holes: &[Vec<DVec2>], raw: &[RawRing]) -> Result<()> {
    let line = |k: usize, i: usize| {
        raw[k]
            .value
            .get(i)
            .and_then(|p| cx.lines.of(&p.at))
            .or_else(|| cx.lines.of(&raw[k].at))
    };
    for (k, h) in holes.iter().enumerate() {
        let field = format!("workspace.holes[{k}]");
        if let Some((e, a, b, f, c, d)) = meeting(h, outer) {
            return Err(cx.invalid(
                &field,
                line(k, e),
                format!(
                    "edge {e} ({} to {}) crosses or touches edge {f} ({} to {}) of workspace.outer; a hole must lie strictly inside workspace.outer",
                    pt(a),
                    pt(b),
                    pt(c),
                    pt(d)
                ),
            ));
        }
        // No edge meets the outer ring, so the hole is wholly inside or
        // wholly outside it: one vertex tells.
        if !inside_ring(outer, h[0]) {
            return Err(cx.invalid(
                &field,
                line(k, 0),
                format!(
                    "lies outside workspace.outer (vertex 0 {} is outside it); a hole must lie strictly inside workspace.outer",
                    pt(h[0])
                ),
            ));
        }
        for (m, g) in holes.iter().enumerate().take(k) {
            if let Some((e, a, b, f, c, d)) = meeting(h, g) {
                return Err(cx.invalid(
                    &field,
                    line(k, e),
                    format!(
                        "edge {e} ({} to {}) crosses or touches edge {f} ({} to {}) of workspace.holes[{m}]; holes must be pairwise disjoint: merge overlapping obstacles into one polygon",
                        pt(a),
                        pt(b),
                        pt(c),
                        pt(d)
                    ),
                ));
            }
            let (inner, outer_hole) = if inside_ring(g, h[0]) {
                (k, m)
            } else if inside_ring(h, g[0]) {
                (m, k)
            } else {
                continue;
            };
            return Err(cx.invalid(
                &field,
                line(k, 0),
                format!(
                    "workspace.holes[{inner}] lies inside workspace.holes[{outer_hole}]; holes must be pairwise disjoint: an obstacle inside an obstacle is part of it, remove workspace.holes[{inner}]"
                ),
            ));
        }
    }
    Ok(())
}
