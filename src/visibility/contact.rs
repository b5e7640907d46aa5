//! Exact contact of a cell with a shadow or with the walls through a
//! landmark (DESIGN.md 3, item 2): the f64 path's way of counting cells that
//! touch a wall, where the margin-inflated tests of the parent module would
//! lose them. Owns only predicates on scene-unit f64 points (cell boxes from
//! `grid::cell_box`); never rasterises and never decides a cell on its own:
//! it only says "this contact is harmless", exactly, so that a cell the
//! inflated tests took in may be let go.
//!
//! Why it is exact: conv({B} + cell) lies in the closed W exactly when no
//! boundary edge meets its interior (the cell being in W). That interior is
//! swept by the half-open segments [X, B) from the open cell, so edge e
//! blocks only if the open cell meets the shadow S_e = {X : [X, B) meets e}.
//! S_e is convex and lies in a closed half-plane of each of three lines: the
//! edge's own line (the side away from B), and the lines from B through
//! either end (the side of the other end). A closed cell in the opposite
//! closed half-plane of one of them has its interior outside S_e. The signs
//! come from the exact orientation predicate, so no rounding enters.

use super::{FreeCone, LandmarkGeom, NO_EDGE};
use crate::geometry::{Edge, on_segment, orient};
use glam::DVec2;

/// -1, 0 or 1 (`f64::signum` gives 1 for 0).
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The corner of the box (lo, hi) where orient(a, b, .) is least. The exact
/// orientation is affine in its third point with gradient (a.y - b.y,
/// b.x - a.x), so its least value over the box is at the corner that each
/// gradient component's sign picks (either, for a zero component). The
/// signs of the floating-point differences are exact: a difference of two
/// floats is 0 only when they are equal and otherwise has the exact sign.
fn least_corner(a: DVec2, b: DVec2, lo: DVec2, hi: DVec2) -> DVec2 {
    DVec2::new(
        if a.y - b.y > 0.0 { lo.x } else { hi.x },
        if b.x - a.x > 0.0 { lo.y } else { hi.y },
    )
}

/// Every corner c of the box (lo, hi) has orient(a, b, c) of sign `want`
/// or 0; with `want` 0, all on one closed side, either one. Exact, and the
/// same as testing the four corners: the extreme corners decide (the least
/// for `want` 1, the greatest for -1, both for 0; [`least_corner`]), and
/// the sign of the robust orientation at a corner is exact.
fn on_closed_side(a: DVec2, b: DVec2, want: f64, lo: DVec2, hi: DVec2) -> bool {
    // The greatest corner of orient(a, b, .) is the least of orient(b, a, .).
    let least = || orient(a, b, least_corner(a, b, lo, hi));
    let greatest = || orient(a, b, least_corner(b, a, lo, hi));
    if want > 0.0 {
        least() >= 0.0
    } else if want < 0.0 {
        greatest() <= 0.0
    } else {
        least() >= 0.0 || greatest() <= 0.0
    }
}

/// The three lines that bound the shadow of one edge seen from one landmark,
/// each with the side (orientation sign) on which S_e does NOT lie.
#[derive(Clone, Copy, Debug)]
pub struct ShadowSides {
    /// (a, b, sign): S_e lies where orient(a, b, X) has sign -sign or is 0.
    lines: [(DVec2, DVec2, f64); 3],
    /// False when B lies on the edge (its shadow is then not a wedge).
    usable: bool,
}

impl ShadowSides {
    /// For X = B + s (Y - B), Y on [P, Q], s >= 1: orient(P, Q, X) =
    /// (1 - s) orient(P, Q, B); orient(B, P, X) = s t orient(B, P, Q);
    /// orient(B, Q, X) = s (1 - t) orient(B, Q, P); hence the signs.
    pub fn new(b: DVec2, e: &Edge) -> ShadowSides {
        let (p, q) = (e.a, e.b);
        let s_b = sign(orient(p, q, b));
        let s_1 = sign(orient(b, p, q));
        ShadowSides {
            lines: [(p, q, s_b), (b, p, -s_1), (b, q, s_1)],
            usable: !on_segment(p, q, b),
        }
    }

    /// The open box (lo, hi) does not meet the shadow (exact).
    pub fn misses_open_box(&self, lo: DVec2, hi: DVec2) -> bool {
        if !self.usable {
            return false;
        }
        self.lines
            .iter()
            .any(|&(a, b, want)| on_closed_side(a, b, want, lo, hi))
    }
}

/// The closed box (lo, hi) lies in the closed free cone of the walls
/// through the landmark so that no wall through it meets the interior of
/// conv({B} + box) (exact). On one wall: the box is on its closed inner
/// side. At a convex vertex: on the closed inner side of both walls; at a
/// reflex one, of either (each half-plane lies in the cone there). False
/// for a landmark with no usable cone (none, or several tiny walls).
pub fn in_free_cone(edges: &[Edge], lm: &LandmarkGeom, lo: DVec2, hi: DVec2) -> bool {
    let Some(FreeCone { width, .. }) = lm.cone else {
        return false;
    };
    if width <= 0.0 {
        return false;
    }
    let inner = |e: &Edge| on_closed_side(e.a, e.b, 1.0, lo, hi);
    match lm.excluded {
        [e, NO_EDGE] | [NO_EDGE, e] if e != NO_EDGE => inner(&edges[e as usize]),
        [e0, e1] if e0 != NO_EDGE && e1 != NO_EDGE => {
            let (a, b) = (&edges[e0 as usize], &edges[e1 as usize]);
            let (inc, out) = if a.b == lm.pos && b.a == lm.pos {
                (a, b)
            } else if b.b == lm.pos && a.a == lm.pos {
                (b, a)
            } else {
                return false;
            };
            let turn = orient(inc.a, lm.pos, out.b);
            let straight = turn == 0.0 && (out.b - lm.pos).dot(lm.pos - inc.a) > 0.0;
            if turn > 0.0 || straight {
                inner(inc) && inner(out)
            } else if turn < 0.0 {
                inner(inc) || inner(out)
            } else {
                false
            }
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::box_corners;

    /// The four-corner test `on_closed_side` replaces.
    fn four_corners(a: DVec2, b: DVec2, want: f64, lo: DVec2, hi: DVec2) -> bool {
        let o = box_corners(lo, hi).map(|c| orient(a, b, c));
        if want != 0.0 {
            return o.iter().all(|&s| s * want >= 0.0);
        }
        o.iter().all(|&s| s >= 0.0) || o.iter().all(|&s| s <= 0.0)
    }

    #[test]
    fn extreme_corners_decide_as_the_four_corners_do() {
        // Lines through box corners, along its sides, axis-aligned and
        // degenerate (a == b), on a coarse lattice (many exact zeros) and at
        // irrational-looking offsets.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut coord = |lattice: bool| {
            let r = next();
            if lattice {
                (r % 7) as f64 * 0.5 - 1.5
            } else {
                (r >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
            }
        };
        let (mut disagreements, mut trues) = (0, 0);
        for t in 0..20_000 {
            let lattice = t % 2 == 0;
            let p = |c: &mut dyn FnMut(bool) -> f64| DVec2::new(c(lattice), c(lattice));
            let (a, b, u, v) = (p(&mut coord), p(&mut coord), p(&mut coord), p(&mut coord));
            let (lo, hi) = (u.min(v), u.max(v));
            for want in [-1.0, 0.0, 1.0] {
                let got = on_closed_side(a, b, want, lo, hi);
                trues += got as usize;
                disagreements += (got != four_corners(a, b, want, lo, hi)) as usize;
            }
        }
        assert_eq!(disagreements, 0);
        assert!(
            trues > 1000,
            "the cases must include boxes on a closed side"
        );
    }
}
