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
    let tol = snap_tolerance(w);
    let edges = w.edges();
    let near: Vec<usize> = (0..edges.len())
        .filter(|&i| closest_on_segment(edges[i].a, edges[i].b, pos).0 <= tol)
        .collect();
    // The incoming edge ends at the vertex, the outgoing starts there.
    let at_vertex = |i: usize, j: usize| {
        if edges[i].b == edges[j].a {
            Some((i, j))
        } else if edges[j].b == edges[i].a {
            Some((j, i))
        } else {
            None
        }
    };
    // (The direction of the outgoing wall, and of the incoming one
    // reversed.)
    let (out_dir, back_dir) = match near.as_slice() {
        [i] => {
            let d = match &w.walls {
                Some(fit) => {
                    let (r, k) = ring_edge(w, *i);
                    fit.wall_of(r, k).normal
                }
                None => angle_of(edges[*i].b - edges[*i].a) + PI / 2.0,
            };
            return Some(wrap(d));
        }
        [i, j] => {
            let (inc, out) = at_vertex(*i, *j)?;
            match &w.walls {
                Some(fit) => {
                    let (ri, ki) = ring_edge(w, inc);
                    let (ro, ko) = ring_edge(w, out);
                    let (wi, wo) = (fit.wall_of(ri, ki), fit.wall_of(ro, ko));
                    if wi == wo {
                        // A step of the staircase inside one wall.
                        return Some(wrap(wo.normal));
                    }
                    (wo.normal - PI / 2.0, wi.normal + PI / 2.0)
                }
                None => (
                    angle_of(edges[out].b - edges[out].a),
                    angle_of(edges[inc].a - edges[out].a),
                ),
            }
        }
        _ => return None,
    };
    // The free directions run from the outgoing wall counter-clockwise to
    // the reversed incoming one: their bisector.
    let width = (back_dir - out_dir).rem_euclid(TAU);
    Some(wrap(out_dir + width / 2.0))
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
fn wrap(a: f64) -> f64 {
    let r = (a + PI).rem_euclid(TAU) - PI;
    if r <= -PI { r + TAU } else { r }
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
