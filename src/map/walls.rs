//! The real walls of a map's outline: a map's free
//! region is outlined in pixel edges, so a wall that runs at 30 degrees is
//! a staircase of short horizontal and vertical edges, each of whose
//! vertices turns 90 degrees. A marker's normal and the candidates'
//! corners must follow the wall, not the staircase.
//!
//! Each ring is split (Douglas and Peucker's split, on the closed ring,
//! then every kept vertex whose two neighbours' chord still holds its
//! stretch within the tolerance is dropped again) into stretches that stay
//! within [`FIT_TOLERANCE_PIXELS`] pixels of a straight line; each stretch
//! is a wall whose direction is the total least squares line of its edges
//! (each edge weighted by its length). A wall's start is a corner when the
//! fitted directions turn there by at least [`CORNER_DEG`]: a turn that
//! lasts less than the tolerance (a pixel or two of noise, a pinch's
//! chamfer) is no corner. A ring that fits fewer than three walls (a speck
//! of a few pixels) keeps its own edges as walls.
//!
//! Owns the fit; never decides where a marker goes (the optimiser's
//! candidates and the scene's default normals read the fit).

use crate::geometry::{FittedWall, WallFit, Workspace, angle_of};
use glam::DVec2;
use std::f64::consts::{PI, TAU};

/// A stretch of outline is one wall while it stays within this many
/// pixels of its chord: a digital straight line stays within one.
pub const FIT_TOLERANCE_PIXELS: f64 = 1.5;

/// The least turn between two fitted walls that makes a corner.
pub const CORNER_DEG: f64 = 30.0;

/// The fitted walls of `ws`, a map's outline at `resolution` metres a
/// pixel.
pub fn fit(ws: &Workspace, resolution: f64) -> WallFit {
    let tol = FIT_TOLERANCE_PIXELS * resolution;
    let rings: Vec<Vec<FittedWall>> = ws.rings().map(|r| fit_ring(r, tol)).collect();
    WallFit::new(rings, ws)
}

/// The walls of one ring (W on its left), in ring order.
fn fit_ring(ring: &[DVec2], tol: f64) -> Vec<FittedWall> {
    let n = ring.len();
    let kept = split(ring, tol);
    if kept.len() < 3 {
        // Too small to have walls of its own: each edge is one.
        let starts: Vec<usize> = (0..n).collect();
        return walls_of(ring, &starts);
    }
    walls_of(ring, &kept)
}

/// The ring's vertices kept by the split, ascending, cyclically.
fn split(ring: &[DVec2], tol: f64) -> Vec<usize> {
    let n = ring.len();
    if n <= 3 {
        return (0..n).collect();
    }
    let a = (0..n)
        .min_by(|&i, &j| {
            (ring[i].x, ring[i].y)
                .partial_cmp(&(ring[j].x, ring[j].y))
                .expect("finite")
        })
        .expect("a ring has vertices");
    let b = (0..n)
        .max_by(|&i, &j| {
            ring[a]
                .distance_squared(ring[i])
                .total_cmp(&ring[a].distance_squared(ring[j]))
                .then(j.cmp(&i))
        })
        .expect("a ring has vertices");
    let mut keep = vec![false; n];
    keep[a] = true;
    keep[b] = true;
    // Split each of the two chains between a and b at its farthest vertex
    // while that is beyond the tolerance.
    let mut stack = vec![(a, b), (b, a)];
    while let Some((s, e)) = stack.pop() {
        if let Some((far, d)) = farthest(ring, s, e)
            && d > tol
        {
            keep[far] = true;
            stack.push((s, far));
            stack.push((far, e));
        }
    }
    // The two ends were forced: drop any kept vertex (ends included) whose
    // neighbours' chord holds its stretch, until none is left.
    let mut kept: Vec<usize> = (0..n).filter(|&i| keep[i]).collect();
    loop {
        let k = kept.len();
        if k <= 3 {
            break;
        }
        let drop = (0..k).find(|&i| {
            let (p, q) = (kept[(i + k - 1) % k], kept[(i + 1) % k]);
            farthest(ring, p, q).is_some_and(|(_, d)| d <= tol)
        });
        match drop {
            Some(i) => {
                kept.remove(i);
            }
            None => break,
        }
    }
    kept
}

/// The vertex strictly between `s` and `e` (cyclically) farthest from the
/// segment [ring[s], ring[e]], and its distance; `None` when none is.
fn farthest(ring: &[DVec2], s: usize, e: usize) -> Option<(usize, f64)> {
    let n = ring.len();
    let (p, q) = (ring[s], ring[e]);
    let mut best: Option<(usize, f64)> = None;
    let mut i = (s + 1) % n;
    while i != e {
        let d = crate::geometry::closest_on_segment(p, q, ring[i]).0;
        if best.is_none_or(|b| d > b.1) {
            best = Some((i, d));
        }
        i = (i + 1) % n;
    }
    best
}

/// The walls that start at `starts` (ascending ring vertices), each over
/// the ring's edges to the next start, fitted and with its corner flag.
fn walls_of(ring: &[DVec2], starts: &[usize]) -> Vec<FittedWall> {
    let n = ring.len();
    let k = starts.len();
    let dirs: Vec<f64> = (0..k)
        .map(|i| fitted_direction(ring, starts[i], starts[(i + 1) % k]))
        .collect();
    (0..k)
        .map(|i| {
            let prev = dirs[(i + k - 1) % k];
            let turn = (dirs[i] - prev + PI).rem_euclid(TAU) - PI;
            let _ = n;
            FittedWall {
                start: starts[i],
                end: starts[(i + 1) % k],
                normal: wrap(dirs[i] + PI / 2.0),
                corner: k < 3 || turn.abs() >= CORNER_DEG.to_radians(),
            }
        })
        .collect()
}

/// The direction (radians) of the total least squares line of the ring's
/// edges from vertex `s` to vertex `e` (cyclically), each weighted by its
/// length, oriented from `s` towards `e`.
fn fitted_direction(ring: &[DVec2], s: usize, e: usize) -> f64 {
    let n = ring.len();
    let mut edges = Vec::new();
    let mut i = s;
    loop {
        let j = (i + 1) % n;
        edges.push((ring[i], ring[j]));
        i = j;
        if i == e {
            break;
        }
    }
    let len: f64 = edges.iter().map(|(a, b)| a.distance(*b)).sum();
    let chord = ring[e] - ring[s];
    if len <= 0.0 {
        return angle_of(chord);
    }
    let c = edges.iter().fold(DVec2::ZERO, |acc, (a, b)| {
        acc + (*a + *b) * 0.5 * a.distance(*b)
    }) / len;
    // Second moments of uniform mass on each segment about c.
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in &edges {
        let l = a.distance(*b);
        let (u, v) = (*a - c, *b - c);
        sxx += l * (u.x * u.x + v.x * v.x + u.x * v.x) / 3.0;
        syy += l * (u.y * u.y + v.y * v.y + u.y * v.y) / 3.0;
        sxy += l * (2.0 * u.x * u.y + 2.0 * v.x * v.y + u.x * v.y + v.x * u.y) / 6.0;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let d = DVec2::new(angle.cos(), angle.sin());
    // Along the stretch's way: from its start to its end, or (a ring of a
    // single wall's back and forth) along its first edge.
    let way = if chord.length() > 1e-12 * len {
        chord
    } else {
        edges[0].1 - edges[0].0
    };
    if d.dot(way) >= 0.0 {
        angle_of(d)
    } else {
        angle_of(-d)
    }
}

/// An angle in (-pi, pi].
fn wrap(a: f64) -> f64 {
    let r = (a + PI).rem_euclid(TAU) - PI;
    if r <= -PI { r + TAU } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn deg(a: f64) -> f64 {
        a.to_degrees()
    }

    /// A staircase square room, rotated: the outline of a digital square.
    #[test]
    fn a_rectangle_has_four_walls_and_four_corners() {
        let ws = Workspace::new(
            vec![
                DVec2::new(0.0, 0.0),
                DVec2::new(4.0, 0.0),
                DVec2::new(4.0, 3.0),
                DVec2::new(0.0, 3.0),
            ],
            vec![],
        );
        let f = fit(&ws, 0.1);
        assert_eq!(f.rings[0].len(), 4);
        assert!(f.rings[0].iter().all(|w| w.corner));
        let mut normals: Vec<i64> = f.rings[0]
            .iter()
            .map(|w| deg(w.normal).round() as i64)
            .collect();
        normals.sort();
        assert_eq!(normals, vec![-90, 0, 90, 180]);
    }

    #[test]
    fn a_staircase_is_one_wall_along_its_slope() {
        // A digital line at atan(1/2) ~ 26.6 degrees: steps of 2 along x,
        // 1 along y (pixels of 0.1), closed by a large triangle's other sides.
        let mut outer = vec![DVec2::new(0.0, 0.0)];
        let (mut x, mut y) = (0.0, 0.0);
        for _ in 0..20 {
            x += 0.2;
            outer.push(DVec2::new(x, y));
            y += 0.1;
            outer.push(DVec2::new(x, y));
        }
        outer.push(DVec2::new(0.0, y));
        let ws = Workspace::new(outer.clone(), vec![]);
        let f = fit(&ws, 0.1);
        // W is above the staircase: the wall's inward normal points up-left.
        let slope = (0.5f64).atan();
        let stair = f.rings[0]
            .iter()
            .find(|w| (w.normal - (slope + PI / 2.0)).abs() < 5f64.to_radians())
            .expect("a wall along the staircase");
        assert!(stair.end - stair.start >= 38, "{stair:?}");
        assert_eq!(f.rings[0].iter().filter(|w| w.corner).count(), 3);
    }
}
