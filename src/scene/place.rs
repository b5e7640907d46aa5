//! Landmarks put onto the workspace: a point of W stays where it is, a
//! point outside W within the snap tolerance of a wall is moved onto it,
//! any other point is refused with the wall it is nearest to.
//!
//! Never decides what the engine does with a point on a wall
//! (`visibility::prepare_landmark` does).

use super::snap_tolerance;
use super::validate::pt;
use crate::fmt::short;
use crate::geometry::{Workspace, closest_on_segment, inside_ring};
use glam::DVec2;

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
    Err(match w.holes.iter().position(|h| inside_ring(h, p)) {
        Some(k) => format!(
            "{at} lies inside obstacle workspace.holes[{k}], {d} from its nearest wall ({wall}); {hint}"
        ),
        None => {
            format!("{at} lies outside workspace.outer, {d} from the nearest wall ({wall}); {hint}")
        }
    })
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
            let name = if r == 0 {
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
