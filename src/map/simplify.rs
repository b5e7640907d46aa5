//! Simplification of a workspace's outline within a distance, so that the
//! free region only ever shrinks: the simplified W lies inside the exact
//! one, so whatever is localizable in the simplified world is localizable
//! in the real one (a line of sight inside the smaller W is inside the
//! larger, and so is every pose).
//!
//! A vertex v between its neighbours a and b is removed only when (1) it is
//! a convex vertex of W (a left turn a -> v -> b, or a straight one with v
//! between a and b), so the chord a-b cuts the triangle (a, v, b) off W;
//! (2) every original vertex between a and b lies within the tolerance of
//! the chord (the error is measured against the exact outline, not the
//! last simplified one); (3) no other vertex of any ring and no kept point
//! lies in the closed triangle (a kept point may lie on the chord, and one
//! within [`KEEP_SLACK`] of a cut edge counts as on it), and no other edge
//! meets the chord, so the rings stay simple and pairwise
//! disjoint and the triangle was free space. A ring keeps at least 3
//! vertices, so no hole is ever dropped (a hole can only grow). The cheapest
//! removal (smallest error) goes first; a bucket grid of vertices and
//! edges keeps each test local.
//!
//! Owns the geometry of simplification; never reads files or knows maps'
//! pixels (the caller gives rings and metres).

use crate::geometry::{Workspace, closest_on_segment, orient, segments_intersect};
use glam::DVec2;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// `ws` simplified within `tol` (scene units): every original vertex within
/// `tol` of the result's boundary, the result's W inside `ws`'s, and every
/// point of `keep` that is in `ws` (or within [`KEEP_SLACK`] of its
/// boundary) still in the result's closed W (or as near it). The
/// input's rings must be simple and pairwise disjoint (as a map's outline
/// and a validated scene's are); a `tol` that is not > 0 returns `ws`.
pub fn simplify(ws: &Workspace, tol: f64, keep: &[DVec2]) -> Workspace {
    if tol.is_nan() || tol <= 0.0 {
        return ws.clone();
    }
    let mut s = State::new(ws, keep);
    // A removal refused because of a vertex that a later removal takes
    // away may become possible: a few rounds take those.
    for _ in 0..4 {
        if s.round(tol) == 0 {
            break;
        }
    }
    s.into_workspace()
}

/// Points of `keep` this close to a wall, relative to the workspace's
/// larger side, count as on it: a landmark put on a wall by arithmetic may
/// sit just outside W, where the scene's snapping (1e-7 of the side)
/// accepts it; its wall is then not cut.
pub const KEEP_SLACK: f64 = 1e-6;

/// A removal: vertex `v` with the error of removing it, valid
/// while `stamp` matches the vertex's.
#[derive(PartialEq)]
struct Removal {
    err: f64,
    v: u32,
    stamp: u32,
}

impl Eq for Removal {}

impl Ord for Removal {
    fn cmp(&self, o: &Self) -> Ordering {
        // A min-heap on the error, ties by vertex for a stable result.
        o.err.total_cmp(&self.err).then(o.v.cmp(&self.v))
    }
}

impl PartialOrd for Removal {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Vertices of all rings in one array (ring by ring), linked in a cycle per
/// ring, with a bucket grid of the live vertices, edges and kept points.
struct State {
    pos: Vec<DVec2>,
    ring: Vec<u32>,
    /// Index within its original ring.
    local: Vec<u32>,
    next: Vec<u32>,
    prev: Vec<u32>,
    alive: Vec<bool>,
    stamp: Vec<u32>,
    /// Per ring: first vertex's global index, original length, live length.
    start: Vec<usize>,
    len: Vec<usize>,
    live: Vec<usize>,
    grid: Buckets,
    /// [`KEEP_SLACK`] in scene units.
    slack: f64,
}

/// Cells of side `side` from `lo`, each listing vertices, edges (start,
/// end) and kept points that may lie in it. Entries go stale as vertices
/// are removed and are checked when read.
struct Buckets {
    lo: DVec2,
    side: f64,
    nx: usize,
    ny: usize,
    verts: Vec<Vec<u32>>,
    edges: Vec<Vec<(u32, u32)>>,
    keep: Vec<Vec<DVec2>>,
}

impl Buckets {
    fn new(lo: DVec2, hi: DVec2, items: usize) -> Buckets {
        let ext = (hi - lo).max(DVec2::splat(f64::MIN_POSITIVE));
        // About one edge per cell, at most 4096 cells a side.
        let side = ((ext.x * ext.y) / items.max(1) as f64)
            .sqrt()
            .max(ext.max_element() / 4096.0);
        let side = if side > 0.0 && side.is_finite() {
            side
        } else {
            1.0
        };
        let nx = ((ext.x / side).ceil() as usize).clamp(1, 4096);
        let ny = ((ext.y / side).ceil() as usize).clamp(1, 4096);
        Buckets {
            lo,
            side,
            nx,
            ny,
            verts: vec![Vec::new(); nx * ny],
            edges: vec![Vec::new(); nx * ny],
            keep: vec![Vec::new(); nx * ny],
        }
    }

    /// The cells a box (lo, hi) covers, clamped to the grid: column and
    /// row ranges, inclusive.
    fn span(&self, lo: DVec2, hi: DVec2) -> (usize, usize, usize, usize) {
        let cell = |v: f64, n: usize| {
            let c = (v / self.side).floor();
            if c.is_nan() || c < 0.0 {
                0
            } else {
                (c as usize).min(n - 1)
            }
        };
        (
            cell(lo.x - self.lo.x, self.nx),
            cell(hi.x - self.lo.x, self.nx),
            cell(lo.y - self.lo.y, self.ny),
            cell(hi.y - self.lo.y, self.ny),
        )
    }

    fn cells(&self, lo: DVec2, hi: DVec2) -> impl Iterator<Item = usize> + use<> {
        let (x0, x1, y0, y1) = self.span(lo, hi);
        let nx = self.nx;
        (y0..=y1).flat_map(move |y| (x0..=x1).map(move |x| y * nx + x))
    }

    fn add_edge(&mut self, s: u32, e: u32, a: DVec2, b: DVec2) {
        for c in self.cells(a.min(b), a.max(b)) {
            self.edges[c].push((s, e));
        }
    }
}

/// `p` lies in the closed triangle (a, v, b), counter-clockwise or flat.
fn in_triangle(a: DVec2, v: DVec2, b: DVec2, p: DVec2) -> bool {
    let (lo, hi) = (a.min(v).min(b), a.max(v).max(b));
    // The box makes a flat triangle its segment.
    p.x >= lo.x
        && p.y >= lo.y
        && p.x <= hi.x
        && p.y <= hi.y
        && orient(a, v, p) >= 0.0
        && orient(v, b, p) >= 0.0
        && orient(b, a, p) >= 0.0
}

impl State {
    fn new(ws: &Workspace, keep: &[DVec2]) -> State {
        let total: usize = ws.rings().map(|r| r.len()).sum();
        let (lo, hi) = ws.bbox();
        let mut s = State {
            pos: Vec::with_capacity(total),
            ring: Vec::with_capacity(total),
            local: Vec::with_capacity(total),
            next: Vec::with_capacity(total),
            prev: Vec::with_capacity(total),
            alive: vec![true; total],
            stamp: vec![0; total],
            start: Vec::new(),
            len: Vec::new(),
            live: Vec::new(),
            grid: Buckets::new(lo, hi, total),
            slack: KEEP_SLACK * (hi - lo).max_element(),
        };
        for (r, ring) in ws.rings().enumerate() {
            let (g0, n) = (s.pos.len(), ring.len());
            s.start.push(g0);
            s.len.push(n);
            s.live.push(n);
            for (i, &p) in ring.iter().enumerate() {
                s.pos.push(p);
                s.ring.push(r as u32);
                s.local.push(i as u32);
                s.next.push((g0 + (i + 1) % n) as u32);
                s.prev.push((g0 + (i + n - 1) % n) as u32);
            }
        }
        for g in 0..total {
            let p = s.pos[g];
            for c in s.grid.cells(p, p) {
                s.grid.verts[c].push(g as u32);
            }
            let e = s.next[g];
            s.grid.add_edge(g as u32, e, p, s.pos[e as usize]);
        }
        for &p in keep.iter().filter(|p| p.is_finite()) {
            for c in s.grid.cells(p, p) {
                s.grid.keep[c].push(p);
            }
        }
        s
    }

    /// One pass of removals, cheapest first; returns how many.
    fn round(&mut self, tol: f64) -> usize {
        let mut heap = BinaryHeap::new();
        for v in 0..self.pos.len() as u32 {
            self.push(&mut heap, v, tol);
        }
        let mut removed = 0;
        while let Some(c) = heap.pop() {
            let v = c.v as usize;
            if !self.alive[v] || self.stamp[v] != c.stamp || !self.removable(v) {
                continue;
            }
            let (a, b) = (self.prev[v], self.next[v]);
            self.alive[v] = false;
            self.next[a as usize] = b;
            self.prev[b as usize] = a;
            self.live[self.ring[v] as usize] -= 1;
            let (pa, pb) = (self.pos[a as usize], self.pos[b as usize]);
            self.grid.add_edge(a, b, pa, pb);
            removed += 1;
            for w in [a, b] {
                self.stamp[w as usize] += 1;
                self.push(&mut heap, w, tol);
            }
        }
        removed
    }

    /// Queues `v` with its error if it is a convex (or straight) vertex
    /// whose removal stays within `tol` of the original outline.
    fn push(&self, heap: &mut BinaryHeap<Removal>, v: u32, tol: f64) {
        let g = v as usize;
        if !self.alive[g] || self.live[self.ring[g] as usize] <= 3 || !self.convex(g) {
            return;
        }
        if let Some(err) = self.error(g, tol) {
            heap.push(Removal {
                err,
                v,
                stamp: self.stamp[g],
            });
        }
    }

    /// a -> v -> b turns left, or goes straight on with v between a and b.
    fn convex(&self, v: usize) -> bool {
        let (a, b) = (
            self.pos[self.prev[v] as usize],
            self.pos[self.next[v] as usize],
        );
        let p = self.pos[v];
        let o = orient(a, p, b);
        o > 0.0 || (o == 0.0 && (p - a).dot(b - a) > 0.0 && (p - b).dot(a - b) > 0.0)
    }

    /// The largest distance from the chord prev(v)-next(v) to the original
    /// vertices between them, if none is beyond `tol`.
    fn error(&self, v: usize, tol: f64) -> Option<f64> {
        let (a, b) = (self.prev[v] as usize, self.next[v] as usize);
        let r = self.ring[v] as usize;
        let (g0, n) = (self.start[r], self.len[r]);
        let (pa, pb) = (self.pos[a], self.pos[b]);
        let (la, lb) = (self.local[a] as usize, self.local[b] as usize);
        let mut k = (la + 1) % n;
        let mut worst: f64 = 0.0;
        while k != lb {
            let d = closest_on_segment(pa, pb, self.pos[g0 + k]).0;
            if d.is_nan() || d > tol {
                return None;
            }
            worst = worst.max(d);
            k = (k + 1) % n;
        }
        Some(worst)
    }

    /// Removing `v` keeps the rings simple and disjoint, cuts only free
    /// space, and keeps every kept point (see the module's condition 3).
    fn removable(&self, v: usize) -> bool {
        if self.live[self.ring[v] as usize] <= 3 || !self.convex(v) {
            return false;
        }
        let (a, b) = (self.prev[v] as usize, self.next[v] as usize);
        let (pa, pv, pb) = (self.pos[a], self.pos[v], self.pos[b]);
        let (pre, post) = (self.prev[a] as usize, self.next[b] as usize);
        let (lo, hi) = (pa.min(pv).min(pb), pa.max(pv).max(pb));
        let slack = DVec2::splat(self.slack);
        for c in self.grid.cells(lo - slack, hi + slack) {
            for &k in &self.grid.keep[c] {
                let near = |p: DVec2, q: DVec2| closest_on_segment(p, q, k).0 <= self.slack;
                let cut = in_triangle(pa, pv, pb, k) && orient(pa, pb, k) != 0.0;
                if cut || near(pa, pv) || near(pv, pb) {
                    return false;
                }
            }
        }
        for c in self.grid.cells(lo, hi) {
            for &w in &self.grid.verts[c] {
                let w = w as usize;
                if self.alive[w]
                    && w != a
                    && w != v
                    && w != b
                    && in_triangle(pa, pv, pb, self.pos[w])
                {
                    return false;
                }
            }
            for &(s, e) in &self.grid.edges[c] {
                let (s, e) = (s as usize, e as usize);
                if !self.alive[s] || !self.alive[e] || self.next[s] as usize != e {
                    continue;
                }
                if (s == a && e == v) || (s == v && e == b) {
                    continue;
                }
                let bad = if s == pre && e == a {
                    // The edge into a must leave a outside the triangle's
                    // corner there.
                    let p = self.pos[s];
                    orient(pa, pv, p) >= 0.0 && orient(pa, pb, p) <= 0.0
                } else if s == b && e == post {
                    let q = self.pos[e];
                    orient(pb, pa, q) >= 0.0 && orient(pb, pv, q) <= 0.0
                } else {
                    segments_intersect(pa, pb, self.pos[s], self.pos[e])
                };
                if bad {
                    return false;
                }
            }
        }
        true
    }

    fn into_workspace(self) -> Workspace {
        let mut rings: Vec<Vec<DVec2>> = Vec::with_capacity(self.start.len());
        for (r, &g0) in self.start.iter().enumerate() {
            // The first live vertex of the ring, then its cycle.
            let Some(first) = (g0..g0 + self.len[r]).find(|&g| self.alive[g]) else {
                continue;
            };
            let mut ring = vec![self.pos[first]];
            let mut g = self.next[first] as usize;
            while g != first {
                ring.push(self.pos[g]);
                g = self.next[g] as usize;
            }
            rings.push(ring);
        }
        let mut it = rings.into_iter();
        let outer = it.next().unwrap_or_default();
        Workspace {
            outer,
            holes: it.collect(),
            map_frame: None,
            walls: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> DVec2 {
        DVec2::new(x, y)
    }

    #[test]
    fn a_staircase_becomes_a_chord_inside_the_exact_region() {
        // A square with a staircase corner: steps of 0.1.
        let mut outer = vec![v(0.0, 0.0), v(1.0, 0.0)];
        for k in 0..5 {
            let x = 1.0 - 0.1 * k as f64;
            let y = 0.5 + 0.1 * k as f64;
            outer.push(v(x, y));
            outer.push(v(x - 0.1, y));
        }
        outer.push(v(0.0, 1.0));
        let ws = Workspace::new(outer, vec![vec![v(0.2, 0.2), v(0.3, 0.2), v(0.3, 0.3)]]);
        let s = simplify(&ws, 0.08, &[]);
        assert!(s.edges().len() < ws.edges().len(), "{s:?}");
        assert!(s.area() <= ws.area());
        for r in s.rings() {
            for &p in r {
                assert!(ws.contains(p));
            }
        }
        assert_eq!(s.holes.len(), 1);
        assert_eq!(s.holes[0].len(), 3);
    }

    #[test]
    fn a_kept_point_stays_in_w() {
        let ws = Workspace::new(
            vec![
                v(0.0, 0.0),
                v(1.0, 0.0),
                v(1.0, 0.01),
                v(1.01, 0.01),
                v(1.01, 1.0),
                v(0.0, 1.0),
            ],
            vec![],
        );
        let k = v(1.0, 0.005);
        let s = simplify(&ws, 0.05, &[k]);
        assert!(s.contains(k), "{s:?}");
        let s = simplify(&ws, 0.05, &[]);
        assert!(s.outer.len() < 6);
    }
}
