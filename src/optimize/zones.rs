//! The scene's mount zones in the optimiser's space (DESIGN.md 6):
//! [`Space::allows`], the one test every position the optimiser
//! considers goes through (candidates, draws, steps, moves,
//! corners), after it is snapped as a scene's landmark; the allowed
//! pieces of W's boundary, which border draws take their arc lengths
//! from; and [`Space::room`], an upper bound on how many markers at least
//! d_lim apart the zones leave room for, which refuses a run that asks
//! for more.
//!
//! Owns nothing of the zones' geometry (`scene::MountZones` does); never
//! scores.

use crate::error::{Error, Result};
use crate::geometry::{Edge, on_segment, orient, segments_intersect};
use crate::optimize::rng::Rng;
use crate::optimize::space::{Arcs, Space};
use crate::scene::{PlacementMode, Roi, RoiShape, Scene, zone_contains};
use glam::DVec2;

/// Square-by-edge tests [`Space::room`] makes of W's outer ring at most
/// (beyond, the squares of W's bounding box count).
const MAX_SQUARE_TESTS: usize = 20_000_000;

/// Rejection draws of an allowed point inside W before a draw falls back
/// to the allowed walls.
const INSIDE_TRIES: usize = 4096;

impl Arcs {
    /// The allowed pieces of `scene`'s boundary.
    pub fn of(scene: &Scene) -> Arcs {
        let zones = &scene.mount_zones;
        let mut out = Arcs::default();
        let mut s0 = 0.0;
        for ring in scene.workspace.rings() {
            let n = ring.len();
            let mut runs: Vec<(f64, f64)> = Vec::new();
            let mut open: Option<f64> = None;
            let ring_start = s0;
            for i in 0..n {
                let e = Edge {
                    a: ring[i],
                    b: ring[(i + 1) % n],
                };
                let len = e.a.distance(e.b);
                let ts = breakpoints(scene, e);
                for (w, &t) in ts.iter().enumerate() {
                    let at = s0 + t * len;
                    let p = match t {
                        0.0 => e.a,
                        1.0 => e.b,
                        _ => e.a + (e.b - e.a) * t,
                    };
                    let point_ok = zones.allows(p);
                    match (open, point_ok) {
                        (None, true) => open = Some(at),
                        (Some(a), false) => {
                            runs.push((a, at));
                            open = None;
                        }
                        _ => {}
                    }
                    if let Some(&t1) = ts.get(w + 1) {
                        let mid = e.a + (e.b - e.a) * ((t + t1) * 0.5);
                        let mid_ok = zones.allows(mid);
                        match (open, mid_ok) {
                            (None, true) => open = Some(at),
                            (Some(a), false) => {
                                runs.push((a, at));
                                open = None;
                            }
                            _ => {}
                        }
                    }
                }
                s0 += len;
            }
            if let Some(a) = open {
                runs.push((a, s0));
            }
            let whole = runs.len() == 1 && runs[0] == (ring_start, s0);
            let mut lengths: Vec<f64> = runs.iter().map(|r| r.1 - r.0).collect();
            if !whole && runs.len() > 1 {
                let (first, last) = (runs[0], runs[runs.len() - 1]);
                if first.0 == ring_start && last.1 == s0 {
                    let joined = lengths.pop().unwrap_or(0.0);
                    lengths[0] += joined;
                }
            }
            out.rings.push((lengths, whole, s0 - ring_start));
            out.pieces.extend(runs);
        }
        out
    }

    /// Total allowed length.
    pub fn length(&self) -> f64 {
        self.pieces.iter().map(|p| p.1 - p.0).sum()
    }

    /// At most how many points at least `d` apart the pieces hold: a run of
    /// length L holds at most floor(L / d) + 1 (points at distance >= d
    /// are at least d apart along it), a whole ring of length P at most
    /// floor(P / d).
    pub fn room(&self, d: f64) -> usize {
        let fits = |l: f64| (l / d + 1e-9).floor() as usize;
        (self.rings.iter())
            .map(|(runs, whole, p)| match whole {
                true => fits(*p).max(1),
                false => runs.iter().map(|&l| fits(l) + 1).sum(),
            })
            .sum()
    }
}

/// The parameters t in [0, 1] along `e` where its allowed status may
/// change: its ends, where it meets a zone polygon's edge (both ends of
/// a collinear overlap), where it crosses a mask's pixel lines.
fn breakpoints(scene: &Scene, e: Edge) -> Vec<f64> {
    let z = &scene.mount_zones;
    let mut ts = vec![0.0, 1.0];
    let d = e.b - e.a;
    let len2 = d.length_squared().max(f64::MIN_POSITIVE);
    let along = |p: DVec2| (p - e.a).dot(d) / len2;
    for zone in z.forbidden.iter().chain(&z.allowed) {
        match &zone.shape {
            RoiShape::Polygon(ring) => {
                let n = ring.len();
                for i in 0..n {
                    let (p, q) = (ring[i], ring[(i + 1) % n]);
                    if !segments_intersect(e.a, e.b, p, q) {
                        continue;
                    }
                    let (o1, o2) = (orient(e.a, e.b, p), orient(e.a, e.b, q));
                    if o1 == 0.0 && o2 == 0.0 {
                        ts.extend([along(p), along(q)]);
                        continue;
                    }
                    if on_segment(e.a, e.b, p) {
                        ts.push(along(p));
                    }
                    if on_segment(e.a, e.b, q) {
                        ts.push(along(q));
                    }
                    let den = d.perp_dot(q - p);
                    if den != 0.0 {
                        ts.push((p - e.a).perp_dot(q - p) / den);
                    }
                }
            }
            RoiShape::Mask(m) => {
                for axis in 0..2 {
                    let (a, b) = (e.a[axis], e.b[axis]);
                    if a == b {
                        continue;
                    }
                    let o = m.origin[axis];
                    let (k0, k1) = (
                        ((a.min(b) - o) / m.resolution).floor() as i64,
                        ((a.max(b) - o) / m.resolution).ceil() as i64,
                    );
                    for k in k0..=k1 {
                        ts.push((o + k as f64 * m.resolution - a) / (b - a));
                    }
                }
            }
        }
    }
    ts.retain(|t| (0.0..=1.0).contains(t));
    ts.sort_by(f64::total_cmp);
    ts.dedup();
    ts
}

impl Space<'_> {
    /// The allowed pieces of the boundary, made on first use.
    pub(crate) fn arcs(&self) -> &Arcs {
        self.arcs.get_or_init(|| Arcs::of(self.scene))
    }

    /// Whether the scene's zones let a marker be mounted at `p` (always,
    /// without zones). Every position the optimiser hands out passes it.
    pub fn allows(&self, p: DVec2) -> bool {
        self.scene.mount_zones.allows(p)
    }

    /// The scene has mount zones.
    pub fn zoned(&self) -> bool {
        !self.scene.mount_zones.is_empty()
    }

    /// An arc length along the boundary for a draw: uniform over the
    /// whole boundary without zones, over its
    /// allowed pieces with them (`None` when no piece is allowed).
    pub(crate) fn draw_arc_length(&self, rng: &mut Rng) -> Option<f64> {
        if !self.zoned() {
            return Some(rng.range(0.0, self.perimeter));
        }
        let arcs = self.arcs();
        let total = arcs.length();
        if arcs.pieces.is_empty() {
            return None;
        }
        let mut u = rng.range(0.0, total);
        for &(a, b) in &arcs.pieces {
            if u <= b - a {
                return Some(a + u);
            }
            u -= b - a;
        }
        arcs.pieces.last().map(|p| p.1)
    }

    /// A uniform point of W where a marker may go, by rejection in the
    /// bounding box of W and the mount zones (`None` after a bounded
    /// number of draws).
    pub(crate) fn draw_allowed_in_w(&self, rng: &mut Rng) -> Option<DVec2> {
        let (mut lo, mut hi) = (self.lo, self.hi);
        if let Some((zlo, zhi)) = allowed_bbox(&self.scene.mount_zones.allowed) {
            (lo, hi) = (lo.max(zlo), hi.min(zhi));
        }
        if lo.x > hi.x || lo.y > hi.y {
            return None;
        }
        (0..INSIDE_TRIES).find_map(|_| {
            let p = DVec2::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y));
            (self.scene.workspace.contains(p) && self.allows(p)).then_some(p)
        })
    }

    /// At most how many markers at least d_lim apart the zones leave room
    /// for in this mode (`None`: no bound, that is no zones, or no d_lim
    /// and some allowed position). Border: [`Arcs::room`]. Inside: the
    /// half-open squares of side d_lim / sqrt 2 (two points in one are
    /// closer than d_lim) that may hold an allowed point of W, those
    /// wholly inside a no-mount polygon left out; the allowed walls lie
    /// in W, so in those squares too.
    pub fn room(&self) -> Option<usize> {
        if !self.zoned() {
            return None;
        }
        let arcs = self.arcs();
        let inside = self.mode != PlacementMode::Border;
        match self.min_distance {
            None if arcs.pieces.is_empty() && !inside => Some(0),
            None => None,
            Some(d) if !inside => Some(arcs.room(d)),
            Some(d) => Some(inside_room(self.scene, d)),
        }
    }

    /// Refuses a run of `n` markers that the zones leave no room for,
    /// naming the count they allow.
    pub fn check_room(&self, n: usize) -> Result<()> {
        match self.room() {
            Some(k) if n > k => Err(Error::parameter(
                "landmarks",
                n.to_string(),
                format!(
                    "the mount zones of {} leave room for at most {k} markers{} ({} placement); ask for at most {k}, widen the [[mount_zone]]s or narrow the [[no_mount_zone]]s{}",
                    self.scene.origin,
                    self.min_distance
                        .map(|d| format!(" at least d_lim = {} apart", crate::fmt::short(d)))
                        .unwrap_or_default(),
                    self.mode.name(),
                    if self.min_distance.is_some() {
                        ", or lower min_distance"
                    } else {
                        ""
                    }
                ),
            )),
            _ => Ok(()),
        }
    }

    /// Refuses a result with a marker where the zones allow none (no
    /// search hands one out: a check that it stays so).
    pub fn check_zones(&self, positions: &[DVec2]) -> Result<()> {
        for p in positions {
            if let Some(why) = self.scene.mount_zones.why_not(*p) {
                return Err(Error::Internal(format!(
                    "a placement's marker at ({}, {}) {why}",
                    p.x, p.y
                )));
            }
        }
        Ok(())
    }
}

/// The bounding box of the mount zones (`None` without any).
fn allowed_bbox(zones: &[Roi]) -> Option<(DVec2, DVec2)> {
    let boxes = zones.iter().map(|z| match &z.shape {
        RoiShape::Polygon(ring) => ring.iter().fold(
            (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        ),
        RoiShape::Mask(m) => (
            m.origin,
            m.origin + DVec2::new(m.width as f64, m.height as f64) * m.resolution,
        ),
    });
    boxes.reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
}

/// The closed square [lo, lo + c]^2 meets the closed polygon `ring`.
fn square_meets(ring: &[DVec2], lo: DVec2, c: f64) -> bool {
    let sq = square(lo, c);
    let n = ring.len();
    sq.iter().any(|&p| closed_in(ring, p))
        || ring
            .iter()
            .any(|p| p.x >= lo.x && p.x <= lo.x + c && p.y >= lo.y && p.y <= lo.y + c)
        || (0..n).any(|i| {
            (0..4).any(|k| segments_intersect(ring[i], ring[(i + 1) % n], sq[k], sq[(k + 1) % 4]))
        })
}

/// The closed square lies in the closed polygon with no edge of it
/// touching the square: its corners inside and its boundary clear.
fn square_within(ring: &[DVec2], lo: DVec2, c: f64) -> bool {
    let sq = square(lo, c);
    let n = ring.len();
    sq.iter().all(|&p| closed_in(ring, p))
        && !ring
            .iter()
            .any(|p| p.x >= lo.x && p.x <= lo.x + c && p.y >= lo.y && p.y <= lo.y + c)
        && !(0..n).any(|i| {
            (0..4).any(|k| segments_intersect(ring[i], ring[(i + 1) % n], sq[k], sq[(k + 1) % 4]))
        })
}

fn square(lo: DVec2, c: f64) -> [DVec2; 4] {
    [
        lo,
        lo + DVec2::new(c, 0.0),
        lo + DVec2::new(c, c),
        lo + DVec2::new(0.0, c),
    ]
}

fn closed_in(ring: &[DVec2], p: DVec2) -> bool {
    let zone = Roi {
        name: None,
        shape: RoiShape::Polygon(ring.to_vec()),
    };
    zone_contains(&zone, p)
}

/// A mask pixel in the zone meets the closed square (pixels are closed
/// squares of the mask's resolution).
fn mask_meets(m: &crate::scene::RoiMask, lo: DVec2, c: f64) -> bool {
    let r = m.resolution;
    let (c0, c1) = (
        ((lo.x - m.origin.x) / r).floor() as i64 - 1,
        ((lo.x + c - m.origin.x) / r).ceil() as i64,
    );
    let (v0, v1) = (
        ((lo.y - m.origin.y) / r).floor() as i64 - 1,
        ((lo.y + c - m.origin.y) / r).ceil() as i64,
    );
    (v0.max(0)..=v1.min(m.height as i64 - 1)).any(|v| {
        (c0.max(0)..=c1.min(m.width as i64 - 1)).any(|u| {
            let row = m.height - 1 - v as usize;
            m.pixels[row * m.width + u as usize]
        })
    })
}

/// The squares of [`Space::room`] for inside placement on `scene`.
fn inside_room(scene: &Scene, d: f64) -> usize {
    let z = &scene.mount_zones;
    let c = d / std::f64::consts::SQRT_2;
    let (lo, hi) = scene.workspace.bbox();
    let (nx, ny) = (
        ((hi.x - lo.x) / c).floor() as usize + 1,
        ((hi.y - lo.y) / c).floor() as usize + 1,
    );
    // The squares meeting W's outer ring, when that is affordable (a
    // map's outline has thousands of edges); else every square of the
    // box counts for W, a looser bound.
    let outer = &scene.workspace.outer;
    let test_w = (nx * ny).saturating_mul(outer.len()) <= MAX_SQUARE_TESTS;
    let mut count = 0;
    for i in 0..ny {
        for j in 0..nx {
            let at = lo + DVec2::new(j as f64, i as f64) * c;
            let in_allowed = z.allowed.is_empty()
                || z.allowed.iter().any(|a| match &a.shape {
                    RoiShape::Polygon(r) => square_meets(r, at, c),
                    RoiShape::Mask(m) => mask_meets(m, at, c),
                });
            let forbidden = z.forbidden.iter().any(|f| match &f.shape {
                RoiShape::Polygon(r) => square_within(r, at, c),
                RoiShape::Mask(_) => false,
            });
            let in_w = || !test_w || square_meets(outer, at, c);
            count += (in_allowed && !forbidden && in_w()) as usize;
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{SceneOverrides, parse_scene};

    const ROOM: &str = "[workspace]\nouter = [[0, 0], [10, 0], [10, 6], [0, 6]]\nholes = [[[4, 2], [6, 2], [6, 4], [4, 4]]]\n[sensor]\nrange = 5\nfov_deg = 270\nmin_landmarks = 2\n[grid]\nresolution = 20\ntheta_step_deg = 10\n";

    fn scene(zones: &str) -> Scene {
        parse_scene(
            &format!("{ROOM}{zones}"),
            "room",
            &SceneOverrides::default(),
        )
        .unwrap()
    }

    /// The allowed pieces of the boundary and the room they leave: a
    /// mount zone over the east wall (6 m) and the hole's east face (2 m),
    /// a no-mount strip across it at y in [2.5, 3.5].
    #[test]
    fn arcs_and_room_follow_the_zones() {
        let s = scene(
            "[[mount_zone]]\npolygon = [[5.5, -1], [11, -1], [11, 7], [5.5, 7]]\n[[no_mount_zone]]\npolygon = [[9, 2.5], [11, 2.5], [11, 3.5], [9, 3.5]]\n",
        );
        let space = Space::new(&s, PlacementMode::Border).with_min_distance(Some(1.0));
        let arcs = space.arcs();
        // Outer: south 4.5 m (x 5.5..10) + east 2.5 m, then east 2.5 m +
        // north 4.5 m; the hole: its south face x 5.5..6, east face,
        // north face x 6..5.5.
        let total: f64 = arcs.length();
        assert!(
            (total - (4.5 + 2.5 + 2.5 + 4.5 + 0.5 + 2.0 + 0.5)).abs() < 1e-9,
            "{total}"
        );
        // Runs: 7 m (south + east to 2.5), 7 m (east from 3.5 + north),
        // 3 m (the hole's three faces): 8 + 8 + 4 markers 1 m apart.
        assert_eq!(space.room(), Some(20));
        for _ in 0..3 {
            let mut rng = Rng::new(5);
            for _ in 0..500 {
                let s = space.draw_arc_length(&mut rng).unwrap();
                let p = space.scene.workspace.point_at_arc_length(s);
                assert!(p.x >= 5.5 - 1e-9, "{p:?}");
                assert!(!(p.x == 10.0 && p.y > 2.5 && p.y < 3.5), "{p:?}");
            }
        }
        // Every draw, step and candidate is allowed.
        for mode in [PlacementMode::Border, PlacementMode::Inside] {
            let space = Space::new(&s, mode).with_min_distance(Some(1.0));
            let mut rng = Rng::new(9);
            let mut g = space.sample(&mut rng).unwrap();
            for _ in 0..400 {
                g = space.mutate(&g, &mut rng).unwrap();
                assert!(
                    g.x >= 5.5 && !(g.x >= 9.0 && (2.5..=3.5).contains(&g.y)),
                    "{g:?}"
                );
            }
            let c = crate::optimize::score::candidates::CandidateSet::new(&space, 0.25).unwrap();
            assert!(c.genes.iter().all(|g| space.allows(g.pos())) && c.len() > 20);
            assert!(space.vertices().iter().all(|v| v.x >= 5.5));
        }
        // Inside: squares of side 1 / sqrt 2 meeting the wing.
        let inside = Space::new(&s, PlacementMode::Inside).with_min_distance(Some(1.0));
        let k = inside.room().unwrap();
        assert!((40..=120).contains(&k), "{k}");
        assert!(inside.check_room(k).is_ok() && inside.check_room(k + 1).is_err());
        // Without zones, no bound.
        let free = scene("");
        assert_eq!(Space::new(&free, PlacementMode::Border).room(), None);
    }
}
