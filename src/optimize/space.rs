//! Where landmarks may go: the search space of one placement mode (its
//! moves, draws and mutations, are the search's: `search::moves`). Inside: anywhere in the closed W (uniform by
//! rejection in the bounding box, sometimes on a wall). Border: the boundary
//! of W (outer ring and obstacles) parametrised by arc length.
//!
//! Every position handed out is snapped exactly as a scene file's landmark
//! would be ([`Scene::with_landmarks`]), so a placement written as a scene
//! and built again gives the same footprints.
//!
//! Spacing (the paper's d_lim) is a hard constraint of the space when it is
//! given ([`Space::with_min_distance`]): landmarks closer than it are not two
//! landmarks. Placements are drawn and moved so that every pair stays at
//! least d_lim apart, and [`Space::rank`] puts any candidate that still
//! breaks it below every one that keeps it.
//!
//! Markers already installed (`optimize --existing`) are fixed points of
//! the space ([`Space::with_fixed`]): never moved nor handed out, but every
//! marker placed keeps d_lim from them too (they may be closer to one
//! another: they are as installed).

use crate::error::{Error, Result};
use crate::scene::{PlacementMode, Scene};
use glam::DVec2;
use serde::{Deserialize, Serialize};

/// One landmark of a candidate: its position, and its arc length along the
/// boundary in border mode (what border mutations move).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gene {
    pub x: f64,
    pub y: f64,
    pub s: Option<f64>,
}

impl Gene {
    pub fn pos(&self) -> DVec2 {
        DVec2::new(self.x, self.y)
    }
}

/// A placement and the value a search ranks it by (one member of a
/// population).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Member {
    pub genes: Vec<Gene>,
    pub value: f64,
}

impl Member {
    pub fn positions(&self) -> Vec<DVec2> {
        self.genes.iter().map(|g| g.pos()).collect()
    }
}

/// Validates and snaps a landmark position as [`Scene::with_landmarks`]
/// does, repeated until it no longer moves: snapping a point near a wall may
/// move it by an ulp each time it is applied, and a placement written to a
/// scene file is snapped again when the file is read, so only a fixed point
/// reads back as the very position that was scored.
pub fn snap(scene: &Scene, p: DVec2) -> Result<DVec2> {
    let mut q = scene.with_landmarks(&[p])?.landmarks[0].pos;
    for _ in 0..8 {
        let r = scene.with_landmarks(&[q])?.landmarks[0].pos;
        if r == q {
            return Ok(q);
        }
        q = r;
    }
    Ok(q)
}

/// The search space of one placement on one scene. `PlacementMode::Both`
/// stands for two runs ([`PlacementMode::modes`]); a space of its own it searches
/// as `Inside`, which contains the border.
pub struct Space<'a> {
    pub scene: &'a Scene,
    pub mode: PlacementMode,
    pub(super) lo: DVec2,
    pub(super) hi: DVec2,
    pub(super) perimeter: f64,
    /// Larger side of the bounding box: the scale of mutation steps.
    pub(super) extent: f64,
    /// d_lim as a hard constraint (`None`: landmarks may coincide).
    pub(super) min_distance: Option<f64>,
    /// [`Space::vertices`], made on first use.
    vertices: std::sync::OnceLock<Vec<Gene>>,
    /// The boundary's pieces the mount zones allow (`optimize::zones`).
    pub(super) arcs: std::sync::OnceLock<Arcs>,
    /// Markers already installed, kept where they are ([`Space::with_fixed`]).
    fixed: Vec<DVec2>,
}

/// The allowed pieces of W's boundary: closed arc-length intervals along
/// the whole boundary ([`crate::geometry::Workspace::point_at_arc_length`]),
/// per ring the runs of allowed points, a run through a ring's first
/// vertex split at it. Made and read by `optimize::zones`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Arcs {
    /// (start, end) arc lengths, end >= start, in order.
    pub pieces: Vec<(f64, f64)>,
    /// Per ring: its runs' lengths (a run through the first vertex
    /// joined), and whether the whole ring is allowed.
    pub(crate) rings: Vec<(Vec<f64>, bool, f64)>,
}

/// Decimals of a position the optimiser places (scene units: a micrometre
/// in a scene in metres).
pub const PLACED_DIGITS: i32 = 6;

/// `x` rounded to [`PLACED_DIGITS`] decimals, as the shortest decimal that
/// reads back as it (`3.9`, not `3.9000000000000004`).
fn round_placed(x: f64) -> f64 {
    format!("{x:.*}", PLACED_DIGITS as usize)
        .parse()
        .unwrap_or(x)
}

/// Share of the workspace's bounding-box diagonal that is the default d_lim.
pub const DEFAULT_MIN_DISTANCE_SHARE: f64 = 0.02;

/// The d_lim `optimize` uses on a scene that sets no `min_distance`: 2% of
/// the diagonal of the workspace's bounding box, rounded to three
/// significant digits so that the number printed is the number used.
pub fn default_min_distance(scene: &Scene) -> f64 {
    let (lo, hi) = scene.workspace.bbox();
    round_significant(DEFAULT_MIN_DISTANCE_SHARE * lo.distance(hi), 3)
}

/// `x` rounded to `digits` significant digits (x > 0 and finite; else x).
fn round_significant(x: f64, digits: i32) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let scale = 10f64.powi(digits - 1 - x.log10().floor() as i32);
    let r = (x * scale).round() / scale;
    // Formatting and parsing gives the shortest decimal of that value.
    format!("{:.*e}", (digits - 1) as usize, r)
        .parse()
        .unwrap_or(r)
}

impl<'a> Space<'a> {
    pub fn new(scene: &'a Scene, mode: PlacementMode) -> Space<'a> {
        let (lo, hi) = scene.workspace.bbox();
        Space {
            scene,
            mode,
            lo,
            hi,
            perimeter: scene.workspace.perimeter(),
            extent: (hi - lo).max_element(),
            min_distance: None,
            vertices: std::sync::OnceLock::new(),
            arcs: std::sync::OnceLock::new(),
            fixed: Vec::new(),
        }
    }

    /// The same space around markers already installed at `fixed`: no
    /// placement moves them, and every landmark placed keeps d_lim from
    /// them as from the others.
    pub fn with_fixed(mut self, fixed: &[DVec2]) -> Space<'a> {
        self.fixed = fixed.to_vec();
        self
    }

    /// The markers already installed ([`Space::with_fixed`]).
    pub fn fixed(&self) -> &[DVec2] {
        &self.fixed
    }

    /// The same space with d_lim as a hard constraint (`None`: none).
    pub fn with_min_distance(mut self, d_lim: Option<f64>) -> Space<'a> {
        self.min_distance = d_lim.filter(|d| *d > 0.0);
        self
    }

    /// The spacing this space keeps.
    pub fn min_distance(&self) -> Option<f64> {
        self.min_distance
    }

    /// `p` is at least d_lim from every gene of `genes` but `skip`, and
    /// from every fixed marker.
    pub(super) fn clear_of(&self, genes: &[Gene], skip: usize, p: DVec2) -> bool {
        let Some(d) = self.min_distance else {
            return true;
        };
        self.fixed.iter().all(|f| f.distance(p) >= d)
            && genes
                .iter()
                .enumerate()
                .all(|(j, g)| j == skip || g.pos().distance(p) >= d)
    }

    /// Distance from `p` to the nearest gene of `genes` but `skip`, or
    /// fixed marker.
    pub(super) fn clearance(&self, genes: &[Gene], skip: usize, p: DVec2) -> f64 {
        let fixed = self.fixed.iter().map(|f| f.distance(p));
        genes
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != skip)
            .map(|(_, g)| g.pos().distance(p))
            .chain(fixed)
            .fold(f64::INFINITY, f64::min)
    }

    /// Every pair of landmarks is at least d_lim apart, and every landmark
    /// that far from the fixed markers (always true without a spacing).
    pub fn keeps_spacing(&self, genes: &[Gene]) -> bool {
        (0..genes.len()).all(|i| self.clear_of(&genes[..i], usize::MAX, genes[i].pos()))
    }

    /// Refuses a search's result that breaks the spacing (no placement that
    /// keeps it was found in `evaluations`), so that none is ever returned.
    /// Refuses one with a marker outside the mount zones as well.
    pub fn check_spacing(&self, genes: &[Gene], evaluations: u64) -> Result<()> {
        self.check_zones(&genes.iter().map(|g| g.pos()).collect::<Vec<_>>())?;
        match self.min_distance {
            Some(d) if !self.keeps_spacing(genes) => Err(Error::parameter(
                "min_distance",
                crate::fmt::short(d),
                format!(
                    "no placement of {} landmarks at least that far apart was found on {} ({} placement) in {evaluations} evaluations; lower min_distance, ask for fewer landmarks or spend a larger budget",
                    genes.len(),
                    self.scene.origin,
                    self.mode.name()
                ),
            )),
            _ => Ok(()),
        }
    }

    /// The value the search ranks a candidate by: its objective value when
    /// it keeps the spacing; otherwise a number in [-2, -1), below every
    /// candidate that keeps it (objectives are >= 0), higher the nearer its
    /// closest pair is to d_lim. So a placement closer than d_lim is never
    /// the best of a search that has seen one that is not.
    pub fn rank(&self, genes: &[Gene], value: f64) -> f64 {
        match self.min_distance {
            Some(d) if !self.keeps_spacing(genes) => {
                let pos: Vec<DVec2> = (self.fixed.iter().copied())
                    .chain(genes.iter().map(|g| g.pos()))
                    .collect();
                let d_min = crate::measures::d_min_added(&pos, self.fixed.len()).unwrap_or(d);
                -2.0 + (d_min / d).clamp(0.0, 1.0 - f64::EPSILON)
            }
            _ => value,
        }
    }

    /// Snaps a position the optimiser made like a scene file's landmark
    /// (see [`snap`]), then rounds it to [`PLACED_DIGITS`] decimals when
    /// the rounded point is itself a fixed point of the snapping and still
    /// on a wall when the snapped one is (a point on a slanted wall, which
    /// the rounding would move off it, stays unrounded): so the
    /// positions scored, written to markers.csv and read back are one and
    /// the same, and an installer reads `3.9`, not `3.9000000000000004`.
    /// Every position the optimiser hands out comes through here.
    pub fn snap(&self, p: DVec2) -> Result<DVec2> {
        let q = snap(self.scene, p)?;
        let r = DVec2::new(round_placed(q.x), round_placed(q.y));
        let w = &self.scene.workspace;
        if r != q
            && r.is_finite()
            && (w.on_boundary(r) || !w.on_boundary(q))
            && let Ok(s) = self.scene.with_landmarks(&[r])
            && s.landmarks[0].pos == r
        {
            return Ok(r);
        }
        Ok(q)
    }

    /// The vertices of W's boundary (outer ring, then holes) as landmarks
    /// of this mode, at their arc lengths in border mode: the corners, where
    /// a landmark on an obstacle's corner sees around it, and which a
    /// uniform draw along the boundary never hits exactly. (A vertex that
    /// a scene's landmark cannot take, or the mount zones forbid, is left
    /// out.)
    pub fn vertices(&self) -> &[Gene] {
        self.vertices.get_or_init(|| {
            let mut s = 0.0;
            let mut out = Vec::new();
            for e in self.scene.workspace.edges() {
                if let Ok(p) = self.snap(e.a)
                    && self.allows(p)
                {
                    out.push(Gene {
                        x: p.x,
                        y: p.y,
                        s: (self.mode == PlacementMode::Border).then_some(s),
                    });
                }
                s += e.a.distance(e.b);
            }
            out
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::rng::Rng;
    use crate::scene::{SceneOverrides, parse_scene};

    /// A U-shaped hall around a pillar: 8 outer and 4 hole vertices.
    const HALL: &str = "[workspace]\nouter = [[0, 0], [10, 0], [10, 10], [7, 10], [7, 3], [3, 3], [3, 10], [0, 10]]\nholes = [[[4, 1], [6, 1], [6, 2], [4, 2]]]\n[sensor]\nrange = \"inf\"\nfov_deg = 90\nmin_landmarks = 2\n[grid]\nresolution = 20\ntheta_step_deg = 10\n";

    #[test]
    fn placed_positions_are_rounded_to_a_micrometre_where_that_stays_in_w() {
        let s = parse_scene(HALL, "hall", &SceneOverrides::default()).unwrap();
        let space = Space::new(&s, PlacementMode::Inside);
        let p = space
            .snap(DVec2::new(1.0 + 0.1 + 0.2, 3.9000000000000004))
            .unwrap();
        assert_eq!(p, DVec2::new(1.3, 3.9));
        assert_eq!(format!("{},{}", p.x, p.y), "1.3,3.9");
        let q = space.snap(DVec2::new(5.123456789, 0.1 * 3.0)).unwrap();
        assert_eq!(q, DVec2::new(5.123457, 0.3));
        // On a wall: rounded and still on it.
        let w = space.snap(DVec2::new(7.000000000000001, 6.2)).unwrap();
        assert_eq!(w, DVec2::new(7.0, 6.2));
        assert!(s.workspace.on_boundary(w));
        // Every placed position reads back as itself from its shortest text.
        let mut rng = Rng::new(3);
        let border = Space::new(&s, PlacementMode::Border);
        for _ in 0..200 {
            let g = border.sample(&mut rng).unwrap();
            let back: f64 = format!("{}", g.x).parse().unwrap();
            assert_eq!(back, g.x);
            assert!(format!("{}", g.x).len() <= 12, "{}", g.x);
        }
    }

    #[test]
    fn vertices_are_the_corners_of_w_at_their_arc_lengths() {
        let s = parse_scene(HALL, "hall", &SceneOverrides::default()).unwrap();
        let corners: Vec<DVec2> = s.workspace.edges().iter().map(|e| e.a).collect();
        assert_eq!(corners.len(), 12);
        for mode in [PlacementMode::Border, PlacementMode::Inside] {
            let space = Space::new(&s, mode);
            let v = space.vertices();
            let at: Vec<DVec2> = v.iter().map(|g| g.pos()).collect();
            assert_eq!(at, corners, "{mode:?}: every vertex, exactly");
            for g in v {
                match mode {
                    PlacementMode::Border => {
                        let p = s.workspace.point_at_arc_length(g.s.unwrap());
                        assert!(p.distance(g.pos()) < 1e-12, "{g:?} at its arc length");
                    }
                    _ => assert_eq!(g.s, None),
                }
            }
        }
    }

    #[test]
    fn a_free_vertex_is_neither_taken_nor_too_close() {
        let s = parse_scene(HALL, "hall", &SceneOverrides::default()).unwrap();
        let space = Space::new(&s, PlacementMode::Border).with_min_distance(Some(1.5));
        let v = space.vertices().to_vec();
        let mut rng = Rng::new(7);
        // Landmark 0 moves; landmark 1 sits on the hole's corner (4, 1),
        // so (4, 1) is taken and (4, 2) is 1 m from it, within d_lim.
        let on = |p: DVec2| *v.iter().find(|g| g.pos() == p).unwrap();
        let genes = vec![on(DVec2::new(0.0, 0.0)), on(DVec2::new(4.0, 1.0))];
        let mut seen = std::collections::HashSet::new();
        for _ in 0..400 {
            let g = space.free_vertex(&genes, 0, &mut rng).unwrap();
            assert!(g.pos().distance(genes[1].pos()) >= 1.5, "{g:?}");
            assert!(v.contains(&g));
            seen.insert((g.x.to_bits(), g.y.to_bits()));
        }
        // Every other vertex is drawn: not (0, 0), where it is.
        assert_eq!(seen.len(), 9, "all but (0, 0), (4, 1) and (4, 2)");
        // Nothing left: every vertex is within d_lim of some landmark.
        let crowd = v.clone();
        assert_eq!(space.free_vertex(&crowd, 0, &mut rng), None);
    }
}
