//! Landmarks put onto the workspace: a point of W stays where it is, a
//! point outside W within the snap tolerance of a wall is moved onto it,
//! any other point is refused with the wall it is nearest to.
//!
//! Also owns the normal a marker on a wall faces by default
//! ([`wall_normal`]): part of what a landmark is, so the engine and the pose
//! test read it from the scene alike.
//!
//! Never decides what the engine does with a point on a wall
//! (`visibility::prepare_landmark` does).

use super::field::pt;
use super::{Marker, MarkerDefaults, snap_tolerance};
use crate::fmt::short;
use crate::geometry::{Workspace, angle_of, closest_on_segment};
use glam::DVec2;
use std::f64::consts::{PI, TAU};

/// The direction into the room of a marker at `pos` on W's boundary
/// (radians, in (-pi, pi]): the inward normal of its wall (W is on the left
/// of each edge of [`Workspace::edges`]), the bisector of the free angle at
/// a vertex (reflex vertices included). "On" is within the snap tolerance,
/// as the scene snaps landmarks (a point placed on a wall may lie a few ulps
/// inside it); `None` farther from every wall, or where walls that do not
/// meet at one vertex are that close.
pub fn wall_normal(w: &Workspace, pos: DVec2) -> Option<f64> {
    if let Some(fit) = &w.walls {
        return fitted_normal(w, fit, pos);
    }
    let (start, width) = free_cone(w, pos)?;
    Some(principal(start + width / 2.0))
}

/// [`wall_normal`] on a map's fitted walls: the normal of the wall whose
/// edge `pos` is on (a step of the staircase inside one wall included),
/// the bisector of the two fitted walls where one ends and the next starts.
fn fitted_normal(w: &Workspace, fit: &crate::geometry::WallFit, pos: DVec2) -> Option<f64> {
    let tol = snap_tolerance(w);
    let edges = w.edges();
    let near: Vec<usize> = (0..edges.len())
        .filter(|&i| closest_on_segment(edges[i].a, edges[i].b, pos).0 <= tol)
        .collect();
    let wall = |i: usize| {
        let (r, k) = ring_edge(w, i);
        fit.wall_of(r, k)
    };
    match near.as_slice() {
        [i] => Some(principal(wall(*i).normal)),
        [i, j] => {
            // The incoming edge ends at the vertex, the outgoing starts there.
            let (inc, out) = if edges[*i].b == edges[*j].a {
                (*i, *j)
            } else if edges[*j].b == edges[*i].a {
                (*j, *i)
            } else {
                return None;
            };
            let (wi, wo) = (wall(inc), wall(out));
            if wi == wo {
                return Some(principal(wo.normal));
            }
            // From the outgoing wall's direction counter-clockwise to the
            // reversed incoming one's: their bisector.
            let (start, back) = (wo.normal - PI / 2.0, wi.normal + PI / 2.0);
            let width = (back - start).rem_euclid(TAU);
            Some(principal(start + width / 2.0))
        }
        _ => None,
    }
}

/// The ring and the edge within it of edge `i` of [`Workspace::edges`].
fn ring_edge(w: &Workspace, mut i: usize) -> (usize, usize) {
    for (r, ring) in w.rings().enumerate() {
        if i < ring.len() {
            return (r, i);
        }
        i -= ring.len();
    }
    unreachable!("an edge of the workspace")
}

/// An angle in (-pi, pi].
fn principal(a: f64) -> f64 {
    let r = (a + PI).rem_euclid(TAU) - PI;
    if r <= -PI { r + TAU } else { r }
}

/// W's free directions at `pos` on its boundary, as (start, width): the
/// directions from `start` counter-clockwise through `width` radians (pi on
/// an edge, the inner angle at a vertex). "On" as for [`wall_normal`];
/// `None` off the walls.
pub(crate) fn free_cone(w: &Workspace, pos: DVec2) -> Option<(f64, f64)> {
    let tol = snap_tolerance(w);
    let edges = w.edges();
    let near: Vec<_> = edges
        .iter()
        .filter(|e| closest_on_segment(e.a, e.b, pos).0 <= tol)
        .collect();
    match near.as_slice() {
        [e] => Some((angle_of(e.b - e.a), PI)),
        [e0, e1] => {
            // The incoming edge ends at the vertex, the outgoing starts there;
            // the free directions run from the outgoing edge counter-clockwise
            // to the reversed incoming one.
            let (inc, out) = if e0.b == e1.a {
                (e0, e1)
            } else if e1.b == e0.a {
                (e1, e0)
            } else {
                return None;
            };
            let start = angle_of(out.b - out.a);
            Some((start, (angle_of(inc.a - out.a) - start).rem_euclid(TAU)))
        }
        _ => None,
    }
}

/// How many radians two arcs of the circle share, each (start, width) with
/// a width in [0, 2 pi].
pub(crate) fn arc_overlap((a, la): (f64, f64), (b, lb): (f64, f64)) -> f64 {
    let d = (b - a).rem_euclid(TAU);
    let part = |lo: f64| (la.min(lo + lb) - lo.max(0.0)).max(0.0);
    part(d) + part(d - TAU)
}

/// Checks that `p` lies in W and returns the position to use.
///
/// A point of W (closed) stays where it is; the engine treats one within
/// the snap tolerance of a wall as sitting on it
/// (`visibility::prepare_landmark`). A point outside W but within the
/// tolerance of its boundary is moved onto it: onto the nearest vertex when
/// one is that close, else onto the nearest edge point, stepped inward by
/// ulps until W holds it. The result always lies in W, so placing a placed
/// point returns it unchanged (scenes written by `to_toml` read back the
/// same).
pub(crate) fn place_landmark(w: &Workspace, p: DVec2) -> std::result::Result<DVec2, String> {
    let at = format!("position ({}, {})", short(p.x), short(p.y));
    if !(p.x.is_finite() && p.y.is_finite()) {
        return Err(format!("{at} is not finite; give real numbers x and y"));
    }
    if w.contains(p) {
        return Ok(p);
    }
    let tol = snap_tolerance(w);
    let edges = w.edges();
    let Some((e, (d, q))) = edges
        .iter()
        .map(|e| closest_on_segment(e.a, e.b, p))
        .enumerate()
        .min_by(|a, b| a.1.0.total_cmp(&b.1.0))
    else {
        return Err(format!("{at}: the workspace has no walls to place it by"));
    };
    if d <= tol {
        let vertex = w
            .rings()
            .flat_map(|r| r.iter())
            .map(|v| (v.distance(p), *v))
            .filter(|(dv, _)| *dv <= tol)
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((_, v)) = vertex {
            return Ok(v);
        }
        // The projection may sit a rounding error off the edge line, maybe
        // outside W; step it inward by ulps until W (closed) holds it.
        let edge = edges[e];
        let inward = (edge.b - edge.a).perp().normalize();
        let ulp = q.abs().max_element().max(f64::MIN_POSITIVE) * f64::EPSILON;
        for k in 0..64 {
            let c = q + inward * (ulp * k as f64);
            if w.contains(c) {
                return Ok(c);
            }
        }
        return Err(format!(
            "{at} is {d:.3e} from a wall but cannot be placed on it exactly; move it onto the wall or clearly inside"
        ));
    }
    let wall = wall_name(w, e);
    let hint = format!(
        "put it in the free space or on a wall (points within {tol:.1e} of a wall are moved onto it)"
    );
    let d = distance(d);
    Err(format!(
        "{at} lies {}, {d} from the nearest wall ({wall}); {hint}",
        w.blocked_name(p)
    ))
}

/// Two landmarks closer than this are one marker listed twice (DESIGN.md 6):
/// 1e-6 of the workspace's larger side, ten times the snap tolerance (so two
/// copies of a point that snapping moved apart are still one). No marker is
/// that small in any workspace a grid can cover (1 mm at 1 km), and it is
/// far above the rounding of coordinates.
pub fn same_marker_tolerance(w: &Workspace) -> f64 {
    10.0 * snap_tolerance(w)
}

/// The first landmark within `tol` of an earlier one, as (earlier, later)
/// indices: the smallest such later index, with the first earlier one;
/// `None` when every two are farther apart. Points are hashed by cells of
/// side `tol`, so this is linear in their number, whatever their layout.
pub(crate) fn twin(points: &[DVec2], tol: f64) -> Option<(usize, usize)> {
    let tol = tol.max(f64::MIN_POSITIVE);
    // `as` saturates: far points may share a key, which costs time only.
    let key = |p: DVec2| ((p.x / tol).floor() as i64, (p.y / tol).floor() as i64);
    let mut cells: std::collections::HashMap<(i64, i64), Vec<usize>> =
        std::collections::HashMap::with_capacity(points.len());
    for (b, &p) in points.iter().enumerate() {
        let (kx, ky) = key(p);
        let near = (-1..=1i64)
            .flat_map(|dx| {
                (-1..=1i64).map(move |dy| (kx.saturating_add(dx), ky.saturating_add(dy)))
            })
            .filter_map(|k| cells.get(&k))
            .flatten()
            .copied()
            .filter(|&a| points[a].distance(p) <= tol)
            .min();
        if let Some(a) = near {
            return Some((a, b));
        }
        cells.entry((kx, ky)).or_default().push(b);
    }
    None
}

/// What is wrong with landmark `later` at `p`, the position of `earlier`
/// (each named in the user's terms: a name, a field and its line, a line
/// of a file), for a sensor that needs `l` landmarks: every refusal of a
/// marker listed twice says this.
pub(crate) fn twin_message(later: &str, earlier: &str, p: DVec2, tol: f64, l: u32) -> String {
    format!(
        "{later} is at the position ({}, {}) of {earlier}: a marker listed twice would count twice towards the {l} distinct landmarks a pose needs, though the sensor sees one; remove one of them (landmarks within {} of each other, 1e-6 of the workspace's larger side, are one marker)",
        short(p.x),
        short(p.y),
        short(tol)
    )
}

/// A distance to four decimals, or in short form when that would be long.
fn distance(d: f64) -> String {
    if d < 1e6 { format!("{d:.4}") } else { short(d) }
}

/// "edge [10, 0] to [10, 10] of workspace.outer" for edge `e` of
/// [`Workspace::edges`]. Edge numbers follow the normalised orientation.
fn wall_name(w: &Workspace, mut e: usize) -> String {
    for (r, ring) in w.rings().enumerate() {
        if e < ring.len() {
            let name = if w.map_frame.is_some() {
                "the map's outline".to_string()
            } else if r == 0 {
                "workspace.outer".to_string()
            } else {
                format!("workspace.holes[{}]", r - 1)
            };
            return format!(
                "edge {} to {} of {name}",
                pt(ring[e]),
                pt(ring[(e + 1) % ring.len()])
            );
        }
        e -= ring.len();
    }
    "a wall".into()
}

/// A landmark's own marker fields, as a file gives them (degrees; `None`:
/// not given).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct MarkerFields {
    pub normal_deg: Option<f64>,
    pub max_incidence_deg: Option<f64>,
    pub min_range: Option<f64>,
    pub range: Option<f64>,
}

/// A refusal of one marker field: its name and what is wrong.
pub(crate) type FieldProblem = (&'static str, String);

fn incidence(deg: f64) -> std::result::Result<f64, FieldProblem> {
    if !(deg.is_finite() && deg > 0.0 && deg <= 180.0) {
        let m = format!(
            "{} is not valid; give degrees in (0, 180] (the largest angle from the marker's normal at which it is still detected; 180: from every direction)",
            short(deg)
        );
        return Err(("max_incidence_deg", m));
    }
    Ok(if deg == 180.0 { PI } else { deg.to_radians() })
}

fn min_range(d: f64) -> std::result::Result<f64, FieldProblem> {
    if !(d.is_finite() && d >= 0.0) {
        let m = format!("{} is not valid; give a distance >= 0", short(d));
        return Err(("min_range", m));
    }
    Ok(d)
}

/// The band [min, range] is not empty (`range` `None`: `sensor`'s); a
/// refusal blames `range` when `own_range` (the file gave it here), else
/// `min_range`.
fn band(
    min: f64,
    range: Option<f64>,
    sensor: Option<f64>,
    own_range: bool,
) -> std::result::Result<(), FieldProblem> {
    let (max, whose) = match (range, sensor) {
        (Some(r), _) => (r, "range"),
        (None, Some(p)) => (p, "the sensor's range"),
        (None, None) => return Ok(()),
    };
    if !(max.is_finite() && max > min) {
        let m = format!(
            "{} is not valid with min_range {}: {whose} must be a distance > min_range",
            short(max),
            short(min)
        );
        return Err(if own_range {
            ("range", m)
        } else {
            ("min_range", m)
        });
    }
    Ok(())
}

/// `[markers]` from its fields (no normal: that is each landmark's).
pub(crate) fn marker_defaults(
    f: &MarkerFields,
    sensor: Option<f64>,
) -> std::result::Result<MarkerDefaults, FieldProblem> {
    let d = MarkerDefaults {
        max_incidence: f.max_incidence_deg.map_or(Ok(PI), incidence)?,
        min_range: f.min_range.map_or(Ok(0.0), min_range)?,
        range: f.range,
    };
    band(d.min_range, d.range, sensor, f.range.is_some())?;
    Ok(d)
}

/// The marker of a landmark at `pos` (already placed in W) with its own
/// fields `f`, the rest from `defaults` and the wall. A cone (max incidence
/// below 180) that the landmark asks for itself needs a normal: given, or
/// the wall's.
pub(crate) fn marker(
    w: &Workspace,
    defaults: &MarkerDefaults,
    sensor: Option<f64>,
    pos: DVec2,
    f: &MarkerFields,
) -> std::result::Result<Marker, FieldProblem> {
    let normal = match f.normal_deg {
        Some(n) if !(n.is_finite() && n.abs() <= 360.0) => {
            let m = format!(
                "{} is not valid; give the direction the marker faces in degrees, in [-360, 360] (counter-clockwise from +x)",
                short(n)
            );
            return Err(("normal_deg", m));
        }
        Some(n) => Some(n.to_radians()),
        None => wall_normal(w, pos),
    };
    let max_incidence = f
        .max_incidence_deg
        .map_or(Ok(defaults.max_incidence), incidence)?;
    if normal.is_none() && max_incidence < PI && f.max_incidence_deg.is_some() {
        let m = format!(
            "{} degrees needs a direction to measure incidence from, and the landmark at ({}, {}) is not on a wall (whose inward normal would be the default): give normal_deg, the direction the marker faces, or 180 for a landmark seen from all sides",
            short(f.max_incidence_deg.unwrap_or(180.0)),
            short(pos.x),
            short(pos.y)
        );
        return Err(("max_incidence_deg", m));
    }
    if let Some(n) = normal.filter(|_| f.normal_deg.is_some()) {
        blind_check(w, pos, n, max_incidence)?;
    }
    let min = f.min_range.map_or(Ok(defaults.min_range), min_range)?;
    let range = f.range.or(defaults.range);
    band(min, range, sensor, f.range.is_some())?;
    Ok(Marker {
        normal,
        max_incidence,
        min_range: min,
        range,
    })
}

/// Angles below this (radians) are rounding: a cone that shares no more
/// than this with the room's directions shares nothing.
const ANGLE_EPS: f64 = 1e-9;

/// How the cone of a marker facing `normal` with max incidence `i` at `pos`
/// on a wall of `w` meets the room; `None` off the walls, or without a cone
/// (`i` = pi).
pub fn facing(w: &Workspace, pos: DVec2, normal: f64, i: f64) -> Option<Facing> {
    let (start, width) = free_cone(w, pos)?;
    if i >= PI {
        return None;
    }
    let rel = (normal - start).rem_euclid(TAU);
    Some(Facing {
        seen: arc_overlap((normal - i, 2.0 * i), (start, width)),
        cone: 2.0 * i,
        into_room: rel > ANGLE_EPS && rel < width - ANGLE_EPS,
        inward: principal(start + width / 2.0),
    })
}

/// How a marker's cone meets the room at its wall ([`facing`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Facing {
    /// Radians of the cone that look into W.
    pub seen: f64,
    /// The cone's width, 2 max_incidence.
    pub cone: f64,
    /// The normal points strictly into W's free directions.
    pub into_room: bool,
    /// The wall's inward normal (the bisector at a vertex).
    pub inward: f64,
}

/// A given normal whose cone holds no direction into the room: the marker
/// can never be seen (a compass bearing or an outward normal mistaken for
/// the direction it faces).
fn blind_check(w: &Workspace, pos: DVec2, n: f64, i: f64) -> std::result::Result<(), FieldProblem> {
    let Some(f) = facing(w, pos, n, i) else {
        return Ok(());
    };
    if f.seen > ANGLE_EPS {
        return Ok(());
    }
    let m = format!(
        "{} faces into its wall: its cone of +-{} degrees about it holds no direction into the room, so the marker at ({}, {}) can never be seen; the wall's inward normal there is {} degrees (normal_deg is the direction the marker faces, counter-clockwise from +x, not a compass bearing): give a normal that points into the room, such as {}, or leave normal_deg out",
        crate::fmt::deg(n.to_degrees()),
        crate::fmt::deg(i.to_degrees()),
        short(pos.x),
        short(pos.y),
        crate::fmt::deg(f.inward.to_degrees()),
        crate::fmt::deg(f.inward.to_degrees()),
    );
    Err(("normal_deg", m))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small generator of its own (the optimiser's is a room above).
    fn lcg(s: &mut u64) -> f64 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*s >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The first pair by the obvious O(n^2) search: the smallest later
    /// index with an earlier point within `tol`, and the first such.
    fn brute(points: &[DVec2], tol: f64) -> Option<(usize, usize)> {
        (0..points.len()).find_map(|b| {
            (0..b)
                .find(|&a| points[a].distance(points[b]) <= tol)
                .map(|a| (a, b))
        })
    }

    #[test]
    fn twin_finds_the_pair_the_obvious_search_finds() {
        let mut s = 7u64;
        for case in 0..400 {
            let tol = [1e-5, 1e-3, 0.5][case % 3];
            let n = 1 + (lcg(&mut s) * 60.0) as usize;
            // Clusters a few tolerances wide, on lines (one x: a wall) and
            // far apart, so that pairs fall near the cells' edges.
            let points: Vec<DVec2> = (0..n)
                .map(|_| {
                    let c = (lcg(&mut s) * 4.0).floor();
                    let d = DVec2::new(lcg(&mut s) - 0.5, lcg(&mut s) - 0.5) * 6.0 * tol;
                    let p = DVec2::new(c * 1e3, -c * 7.0) + d;
                    if case % 5 == 0 {
                        DVec2::new(3.0, p.y)
                    } else {
                        p
                    }
                })
                .collect();
            assert_eq!(twin(&points, tol), brute(&points, tol), "case {case}");
        }
    }

    #[test]
    fn arc_overlap_is_the_measure_of_the_common_directions() {
        let mut s = 11u64;
        for _ in 0..2000 {
            let a = (lcg(&mut s) * 20.0 - 10.0, lcg(&mut s) * TAU);
            let b = (lcg(&mut s) * 20.0 - 10.0, lcg(&mut s) * TAU);
            let steps = 20_000;
            let inside = |(start, width): (f64, f64), t: f64| (t - start).rem_euclid(TAU) < width;
            let hits = (0..steps)
                .map(|k| (k as f64 + 0.5) * TAU / steps as f64)
                .filter(|&t| inside(a, t) && inside(b, t))
                .count();
            let sampled = hits as f64 * TAU / steps as f64;
            let got = arc_overlap(a, b);
            assert!(
                (got - sampled).abs() < 3.0 * TAU / steps as f64,
                "{a:?} {b:?}: {got} {sampled}"
            );
        }
    }
}
