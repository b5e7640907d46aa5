//! Drawn curves cut into chords, each with a bound on how far the true
//! curve strays from its chords, so that widening the chords by that bound
//! covers the curve (mod.rs says why that makes W conservative).
//!
//! - Conics: c + a cos t + b sin t over [t0, t1], the one form of circles,
//!   arcs, bulge arcs and ellipses under any affine map (a circle in its
//!   plane is the unit circle under the linear map [a b]). The unit
//!   circle's arc of angle d <= pi/2 lies within its sagitta 1 - cos(d/2)
//!   of its chord, and a linear map stretches distances by at most its
//!   operator norm, so the conic lies within |[a b]| (1 - cos(d/2)) of its
//!   chords.
//! - Splines (NURBS): each knot span's polynomial piece is turned into
//!   Bezier form by blossoming (de Boor's recurrence with the span's end
//!   knots as arguments, in homogeneous coordinates for weights), then
//!   halved by de Casteljau until every control point lies within the
//!   tolerance of the chord between the ends. A Bezier curve with positive
//!   weights lies in the convex hull of its control points (L. Piegl, W.
//!   Tiller, The NURBS Book, 2nd ed., sections 1.4 and 4.2), so within the
//!   largest of those distances of its chord: that distance is the bound,
//!   even where the depth limit stops the halving early.
//!
//! Owns the arithmetic of curves; knows nothing of DXF entities.

use glam::{DVec2, DVec3};

/// Most chords one conic is cut into; beyond it the chords are longer and
/// the bound larger (still a bound).
const MAX_CONIC_CHORDS: usize = 1 << 20;
/// Most halvings of one spline span.
const MAX_DEPTH: u32 = 18;

/// The operator norm of the 2 x 2 matrix with columns `a` and `b`.
pub(super) fn norm2(a: DVec2, b: DVec2) -> f64 {
    let (p, q, r) = (a.dot(a), a.dot(b), b.dot(b));
    let half_tr = 0.5 * (p + r);
    let root = (0.25 * (p - r) * (p - r) + q * q).sqrt();
    (half_tr + root).max(0.0).sqrt()
}

/// The most a linear map to the plane with columns `cols` stretches a
/// vector: the operator norm, the root of the largest eigenvalue of the
/// sum of c c^T.
pub(super) fn stretch(cols: &[DVec2]) -> f64 {
    let (mut p, mut q, mut r) = (0.0, 0.0, 0.0);
    for c in cols {
        p += c.x * c.x;
        q += c.x * c.y;
        r += c.y * c.y;
    }
    let half_tr = 0.5 * (p + r);
    let root = (0.25 * (p - r) * (p - r) + q * q).sqrt();
    (half_tr + root).max(0.0).sqrt()
}

/// The conic c + a cos t + b sin t from t0 to t1 (either way round) in
/// chords within `tol` of it: the points and the bound actually reached.
pub(super) fn conic(c: DVec2, a: DVec2, b: DVec2, t0: f64, t1: f64, tol: f64) -> (Vec<DVec2>, f64) {
    let at = |t: f64| c + a * t.cos() + b * t.sin();
    let m = norm2(a, b);
    let span = (t1 - t0).abs();
    if span.is_nan() || span == 0.0 || m == 0.0 {
        return (vec![at(t0), at(t1)], 0.0);
    }
    // The largest step whose sagitta bound is within tol, at most pi/2.
    let step = if tol >= m {
        std::f64::consts::FRAC_PI_2
    } else {
        (2.0 * (1.0 - tol / m).acos()).min(std::f64::consts::FRAC_PI_2)
    };
    let n = ((span / step).ceil() as usize).clamp(1, MAX_CONIC_CHORDS);
    let d = span / n as f64;
    let err = m * (1.0 - (0.5 * d).cos());
    let points = (0..=n)
        .map(|k| at(t0 + (t1 - t0) * (k as f64 / n as f64)))
        .collect();
    (points, err)
}

/// Why a spline's data cannot be a curve, in words.
pub(super) fn spline_problem(
    ctrl: usize,
    weights: &[f64],
    knots: &[f64],
    degree: i32,
) -> Option<String> {
    if degree < 1 {
        return Some(format!(
            "its degree is {degree}; a spline has degree 1 or more"
        ));
    }
    let p = degree as usize;
    if ctrl < p + 1 {
        return Some(format!(
            "it has {ctrl} control points, fewer than degree + 1 = {}",
            p + 1
        ));
    }
    if knots.len() != ctrl + p + 1 {
        return Some(format!(
            "it has {} knots; {ctrl} control points of degree {p} need {}",
            knots.len(),
            ctrl + p + 1
        ));
    }
    if knots.iter().any(|k| !k.is_finite()) || knots.windows(2).any(|w| w[1] < w[0]) {
        return Some("its knots are not finite and non-decreasing".into());
    }
    if !weights.is_empty() && weights.len() != ctrl {
        return Some(format!(
            "it has {} weights for {ctrl} control points",
            weights.len()
        ));
    }
    if weights.iter().any(|w| !(w.is_finite() && *w > 0.0)) {
        return Some("a weight is not a positive number (only positive weights keep the curve in its control polygon's hull)".into());
    }
    if knots[p] >= knots[ctrl] {
        return Some("its knots leave no parameter range to draw".into());
    }
    None
}

/// The spline of control points `ctrl` (projected), `weights` (empty:
/// all 1), `knots` and `degree`, checked by [`spline_problem`], as one
/// chord list per knot span, each with its bound.
pub(super) fn spline(
    ctrl: &[DVec2],
    weights: &[f64],
    knots: &[f64],
    degree: usize,
    tol: f64,
) -> Vec<(Vec<DVec2>, f64)> {
    let p = degree;
    let w = |i: usize| weights.get(i).copied().unwrap_or(1.0);
    let homogeneous: Vec<DVec3> = (0..ctrl.len())
        .map(|i| (ctrl[i] * w(i)).extend(w(i)))
        .collect();
    let mut out = Vec::new();
    for i in p..ctrl.len() {
        let (u0, u1) = (knots[i], knots[i + 1]);
        if u1 <= u0 {
            continue;
        }
        let bezier: Vec<DVec3> = (0..=p)
            .map(|k| blossom(&homogeneous, knots, p, i, u0, u1, p - k))
            .collect();
        let mut points = vec![project(bezier[0])];
        let mut err: f64 = 0.0;
        halve(&bezier, tol, 0, &mut points, &mut err);
        out.push((points, err));
    }
    out
}

/// The blossom of span `i` at (`a` x `n_a`, `b` x (p - `n_a`)), by de
/// Boor's recurrence with the r-th argument at level r.
fn blossom(ctrl: &[DVec3], knots: &[f64], p: usize, i: usize, a: f64, b: f64, n_a: usize) -> DVec3 {
    let mut d: Vec<DVec3> = (0..=p).map(|j| ctrl[i - p + j]).collect();
    for r in 1..=p {
        let t = if r <= n_a { a } else { b };
        for j in (r..=p).rev() {
            let k = i - p + j;
            let (lo, hi) = (knots[k], knots[k + p + 1 - r]);
            let alpha = (t - lo) / (hi - lo);
            d[j] = d[j - 1] * (1.0 - alpha) + d[j] * alpha;
        }
    }
    d[p]
}

fn project(h: DVec3) -> DVec2 {
    h.truncate() / h.z
}

/// Appends the chords of the rational Bezier curve `q` (homogeneous)
/// after its first point, halving it until flat within `tol`.
fn halve(q: &[DVec3], tol: f64, depth: u32, points: &mut Vec<DVec2>, err: &mut f64) {
    let (a, b) = (project(q[0]), project(q[q.len() - 1]));
    let far = q[1..q.len() - 1]
        .iter()
        .map(|&h| distance_to_segment(project(h), a, b))
        .fold(0.0, f64::max);
    if far <= tol || depth >= MAX_DEPTH || !far.is_finite() {
        *err = err.max(far);
        points.push(b);
        return;
    }
    // de Casteljau at 1/2: the left half's points are the first of each
    // level, the right half's the last.
    let n = q.len();
    let mut level = q.to_vec();
    let mut left = Vec::with_capacity(n);
    let mut right = Vec::with_capacity(n);
    left.push(level[0]);
    right.push(level[n - 1]);
    for m in (1..n).rev() {
        for j in 0..m {
            level[j] = (level[j] + level[j + 1]) * 0.5;
        }
        left.push(level[0]);
        right.push(level[m - 1]);
    }
    right.reverse();
    halve(&left, tol, depth + 1, points, err);
    halve(&right, tol, depth + 1, points, err);
}

/// Distance from `p` to the segment [a, b].
pub(super) fn distance_to_segment(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let d = b - a;
    let n = d.length_squared();
    let t = if n > 0.0 {
        ((p - a).dot(d) / n).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + d * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The farthest of `samples` points of the curve from the chords.
    fn stray(points: &[DVec2], curve: impl Fn(f64) -> DVec2, samples: usize) -> f64 {
        (0..=samples)
            .map(|k| {
                let p = curve(k as f64 / samples as f64);
                points
                    .windows(2)
                    .map(|w| distance_to_segment(p, w[0], w[1]))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_sheared_ellipse_stays_within_its_bound() {
        let (c, a, b) = (
            DVec2::new(3.0, -1.0),
            DVec2::new(4.0, 1.0),
            DVec2::new(-0.5, 1.5),
        );
        for tol in [1e-1, 1e-3, 1e-5] {
            let (pts, err) = conic(c, a, b, 0.3, 5.0, tol);
            assert!(err <= tol * (1.0 + 1e-12), "{err} > {tol}");
            let s = stray(
                &pts,
                |u| {
                    let t = 0.3 + 4.7 * u;
                    c + a * t.cos() + b * t.sin()
                },
                20_000,
            );
            assert!(s <= err + 1e-12, "strays {s} beyond {err}");
            assert_eq!(pts[0], c + a * 0.3f64.cos() + b * 0.3f64.sin());
        }
    }

    #[test]
    fn the_norm_is_the_largest_stretch() {
        let (a, b) = (DVec2::new(2.0, 1.0), DVec2::new(0.5, -3.0));
        let m = norm2(a, b);
        let most = (0..3600)
            .map(|k| {
                let t = k as f64 * std::f64::consts::TAU / 3600.0;
                (a * t.cos() + b * t.sin()).length()
            })
            .fold(0.0, f64::max);
        assert!(m >= most && m < most * (1.0 + 1e-5), "{m} vs {most}");
    }

    /// A rational quadratic with weights (1, cos 45 deg, 1) is exactly a
    /// quarter of the unit circle (The NURBS Book, section 7.3).
    #[test]
    fn a_rational_quarter_circle_is_a_circle() {
        let ctrl = [
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
        ];
        let w = [1.0, std::f64::consts::FRAC_1_SQRT_2, 1.0];
        let knots = [0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        assert_eq!(spline_problem(3, &w, &knots, 2), None);
        let pieces = spline(&ctrl, &w, &knots, 2, 1e-4);
        assert_eq!(pieces.len(), 1);
        let (pts, err) = &pieces[0];
        assert!(*err <= 1e-4);
        for p in pts {
            assert!((p.length() - 1.0).abs() < 1e-12, "{p}");
        }
        // Every point of the arc is within the bound of the chords.
        let s = stray(
            pts,
            |u| {
                let t = u * std::f64::consts::FRAC_PI_2;
                DVec2::new(t.cos(), t.sin())
            },
            10_000,
        );
        assert!(s <= err + 1e-12, "{s} > {err}");
    }

    /// A clamped cubic with interior knots against de Boor's evaluation.
    #[test]
    fn a_cubic_spline_stays_within_its_bound() {
        let ctrl: Vec<DVec2> = [
            (0.0, 0.0),
            (1.0, 3.0),
            (3.0, -2.0),
            (4.0, 4.0),
            (6.0, 0.0),
            (7.0, 2.0),
        ]
        .iter()
        .map(|&(x, y)| DVec2::new(x, y))
        .collect();
        let knots = [0.0, 0.0, 0.0, 0.0, 0.3, 0.7, 1.0, 1.0, 1.0, 1.0];
        let pieces = spline(&ctrl, &[], &knots, 3, 1e-3);
        assert_eq!(pieces.len(), 3);
        let all: Vec<DVec2> = pieces.iter().flat_map(|(p, _)| p.clone()).collect();
        let err = pieces.iter().map(|p| p.1).fold(0.0, f64::max);
        assert!(err <= 1e-3);
        let h: Vec<DVec3> = ctrl.iter().map(|p| p.extend(1.0)).collect();
        let eval = |u: f64| {
            let u = u.min(1.0 - 1e-12);
            let i = (3..6).rfind(|&i| knots[i] <= u).unwrap();
            project(blossom(&h, &knots, 3, i, u, u, 3))
        };
        assert!((eval(0.0) - ctrl[0]).length() < 1e-12);
        let s = stray(&all, eval, 20_000);
        assert!(s <= err + 1e-12, "{s} > {err}");
        assert!((all[all.len() - 1] - ctrl[5]).length() < 1e-12);
    }

    #[test]
    fn bad_splines_are_named() {
        let k = [0.0, 0.0, 1.0, 1.0];
        assert!(spline_problem(2, &[], &k, 0).unwrap().contains("degree"));
        assert!(
            spline_problem(2, &[], &k[..3], 1)
                .unwrap()
                .contains("knots")
        );
        assert!(
            spline_problem(2, &[1.0, -1.0], &k, 1)
                .unwrap()
                .contains("weight")
        );
        assert_eq!(spline_problem(2, &[], &k, 1), None);
    }
}
