//! Candidate markers on a lattice: where the exact
//! search ([`crate::optimize::search::lattice`]) and the bound ([`super::bound`]) may put a
//! marker. Border placement: positions along every wall of W, one every
//! `spacing` of arc length from each corner, plus every corner. Inside: a
//! square lattice of that spacing (from the corner of W's bounding box,
//! half a spacing in) within W, plus the border's
//! candidates (W is closed, and its corners are where a marker sees
//! round an obstacle). Each is snapped and checked exactly as a scene
//! file's landmark would be ([`Space::snap`]); a position the scene refuses
//! is not a candidate. The spacing between markers (d_lim) is not applied
//! here: the search keeps it.
//!
//! Owns the candidates' positions and their footprints on the search grid
//! ([`CandidateSet::footprints`], made once by the engine); never scores.

use crate::engine::Engine;
use crate::error::{Error, Result};
use crate::optimize::space::{Gene, Space};
use crate::scene::PlacementMode;
use crate::visibility::LayerRange;
use glam::DVec2;
use std::collections::HashSet;

/// The candidates of one placement mode.
#[derive(Clone, Debug)]
pub struct CandidateSet {
    pub genes: Vec<Gene>,
    /// The spacing they were laid out with along the walls.
    pub spacing: f64,
    /// How many are corners of W (the first ones).
    pub corners: usize,
    /// How many lie inside W, off its walls (the last ones; inside mode).
    pub inside: usize,
    /// The spacing of the inside lattice (inside mode).
    pub inside_spacing: Option<f64>,
}

/// Candidates a set may hold at most: more would take minutes of
/// footprints and gigabytes.
pub const MAX_CANDIDATES: usize = 200_000;

impl CandidateSet {
    /// The candidates of `space`'s mode every `spacing` (> 0), along the
    /// walls and, inside, on a lattice of the same spacing.
    pub fn new(space: &Space, spacing: f64) -> Result<CandidateSet> {
        Self::with_inside(space, spacing, spacing)
    }

    /// The candidates of `space`'s mode: along the walls every `spacing`
    /// (and every corner), and in inside mode a lattice every
    /// `inside_spacing` (both > 0).
    pub fn with_inside(space: &Space, spacing: f64, inside_spacing: f64) -> Result<CandidateSet> {
        let ws = &space.scene.workspace;
        let border = space.mode == PlacementMode::Border;
        let bad = |v: f64| !(v.is_finite() && v > 0.0);
        if bad(spacing) || (!border && bad(inside_spacing)) {
            let v = if bad(spacing) {
                spacing
            } else {
                inside_spacing
            };
            return Err(Error::parameter(
                "candidate_spacing",
                crate::fmt::short(v),
                "give a positive distance in scene units",
            ));
        }
        let (lo, hi) = ws.bbox();
        let lattice = if border {
            0.0
        } else {
            ((hi.x - lo.x) / inside_spacing + 1.0) * ((hi.y - lo.y) / inside_spacing + 1.0)
        };
        let estimate = ws.perimeter() / spacing + ws.edges().len() as f64 + lattice;
        if estimate > MAX_CANDIDATES as f64 {
            let least = ws.perimeter() / (MAX_CANDIDATES as f64 / 2.0);
            return Err(Error::parameter(
                "candidate_spacing",
                crate::fmt::short(spacing.min(inside_spacing)),
                format!(
                    "that makes about {} candidate positions on {}, more than the {MAX_CANDIDATES} allowed; give a spacing of at least {}",
                    estimate.round(),
                    space.scene.origin,
                    crate::fmt::short(least)
                ),
            ));
        }
        let mut out = CandidateSet {
            genes: Vec::new(),
            spacing,
            corners: 0,
            inside: 0,
            inside_spacing: (!border).then_some(inside_spacing),
        };
        let mut seen = HashSet::new();
        let mut push = |g: Gene, out: &mut CandidateSet| {
            if seen.insert((g.x.to_bits(), g.y.to_bits())) {
                out.genes.push(g);
                true
            } else {
                false
            }
        };
        let (corners, along) = match &ws.walls {
            Some(fit) => fitted_positions(space, fit, spacing),
            None => edge_positions(space, spacing),
        };
        for g in corners {
            push(g, &mut out);
        }
        out.corners = out.genes.len();
        for g in along {
            push(g, &mut out);
        }
        if !border {
            let (nx, ny) = (
                ((hi.x - lo.x) / inside_spacing).floor() as usize,
                ((hi.y - lo.y) / inside_spacing).floor() as usize,
            );
            for i in 0..=ny {
                for j in 0..=nx {
                    let p = lo + DVec2::new(j as f64 + 0.5, i as f64 + 0.5) * inside_spacing;
                    if !ws.contains(p) || ws.on_boundary(p) {
                        continue;
                    }
                    if let Ok(q) = space.snap(p) {
                        let g = Gene {
                            x: q.x,
                            y: q.y,
                            s: None,
                        };
                        out.inside += push(g, &mut out) as usize;
                    }
                }
            }
        }
        if out.genes.is_empty() {
            return Err(Error::parameter(
                "candidate_spacing",
                crate::fmt::short(spacing),
                format!(
                    "no position of {} is a valid landmark; give a smaller spacing",
                    space.scene.origin
                ),
            ));
        }
        Ok(out)
    }

    /// Positions along the walls (corners and inside positions left out).
    pub fn along_walls(&self) -> usize {
        self.len() - self.corners - self.inside
    }

    pub fn len(&self) -> usize {
        self.genes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.genes.is_empty()
    }

    pub fn positions(&self) -> Vec<DVec2> {
        self.genes.iter().map(|g| g.pos()).collect()
    }

    /// Every candidate's footprint on `engine`'s grid, made by the engine
    /// (a chunk of candidates per call, so the dense words of only one
    /// chunk are held at once) and kept sparse.
    pub fn footprints(&self, engine: &Engine) -> Result<Footprints> {
        const CHUNK: usize = 256;
        let g = engine.grid();
        let mut fp = Footprints::from_dense(g.layers, g.cells(), &[]);
        for part in self.positions().chunks(CHUNK) {
            for d in engine.footprints(&engine.landmarks(part))? {
                fp.push_dense(&d);
            }
        }
        Ok(fp)
    }
}

/// At most how many candidates [`CandidateSet::new`] makes for `mode`
/// every `spacing`, from W's rings and bounding box alone, before any is
/// made: every corner, every position along the walls, and inside every
/// point of the lattice over the bounding box (those outside W are not
/// candidates, so this bounds them from above).
pub fn most_candidates(ws: &crate::geometry::Workspace, mode: PlacementMode, spacing: f64) -> f64 {
    let corners: f64 = ws.rings().map(|r| r.len() as f64).sum();
    let along: f64 = ws
        .edges()
        .iter()
        .map(|e| ((e.a.distance(e.b) / spacing).ceil() - 1.0).max(0.0))
        .sum();
    if mode == PlacementMode::Border {
        return corners + along;
    }
    let (lo, hi) = ws.bbox();
    let side = |w: f64| (w / spacing).floor() + 1.0;
    corners + along + side(hi.x - lo.x) * side(hi.y - lo.y)
}

/// A drawn workspace's wall positions: every vertex (a corner), then every
/// `spacing` of arc length along each edge from its first vertex.
fn edge_positions(space: &Space, spacing: f64) -> (Vec<Gene>, Vec<Gene>) {
    let border = space.mode == PlacementMode::Border;
    let corners = space.vertices().to_vec();
    let mut along = Vec::new();
    let mut s0 = 0.0;
    for e in space.scene.workspace.edges() {
        let len = e.a.distance(e.b);
        let steps = (len / spacing).ceil() as usize;
        for k in 1..steps {
            let t = k as f64 * spacing / len;
            if let Ok(p) = space.snap(e.a + (e.b - e.a) * t) {
                let s = border.then_some(s0 + k as f64 * spacing);
                along.push(Gene { x: p.x, y: p.y, s });
            }
        }
        s0 += len;
    }
    (corners, along)
}

/// A map's wall positions on its fitted walls ([`crate::map::walls`]):
/// the corners (where the fitted walls turn by 30 degrees or more), then
/// along each wall every `spacing` of its fitted line's length, each the
/// point of the wall's own edges (the pixel outline) at that distance along
/// the line, so that it lies on W's boundary and faces the wall's normal.
fn fitted_positions(
    space: &Space,
    fit: &crate::geometry::WallFit,
    spacing: f64,
) -> (Vec<Gene>, Vec<Gene>) {
    let ws = &space.scene.workspace;
    let border = space.mode == PlacementMode::Border;
    let (mut corners, mut along) = (Vec::new(), Vec::new());
    let mut ring_s = 0.0;
    for (ring, walls) in ws.rings().zip(&fit.rings) {
        let n = ring.len();
        // Arc length of each vertex from the ring's first.
        let mut arc = vec![0.0; n + 1];
        for i in 0..n {
            arc[i + 1] = arc[i] + ring[i].distance(ring[(i + 1) % n]);
        }
        let gene = |p: DVec2, s: f64| Gene {
            x: p.x,
            y: p.y,
            s: border.then_some(ring_s + s),
        };
        for w in walls {
            if w.corner
                && let Ok(p) = space.snap(ring[w.start])
            {
                corners.push(gene(p, arc[w.start]));
            }
            let dir = DVec2::from_angle(w.normal - std::f64::consts::FRAC_PI_2);
            let origin = ring[w.start];
            let length = (ring[w.end] - origin).dot(dir);
            let steps = (length / spacing).ceil().max(0.0) as usize;
            let mut i = w.start;
            for k in 1..steps {
                let t = k as f64 * spacing;
                // The first edge of the wall from `i` on that reaches t
                // along the line.
                let (mut found, mut guard) = (None, 0);
                while guard < n {
                    let j = (i + 1) % n;
                    let (ta, tb) = ((ring[i] - origin).dot(dir), (ring[j] - origin).dot(dir));
                    if (ta <= t && t <= tb) || (tb <= t && t <= ta) {
                        let u = if tb != ta { (t - ta) / (tb - ta) } else { 0.0 };
                        found = Some((
                            ring[i] + (ring[j] - ring[i]) * u,
                            arc[i] + u * (arc[i + 1] - arc[i]),
                        ));
                        break;
                    }
                    if j == w.end {
                        break;
                    }
                    i = j;
                    guard += 1;
                }
                if let Some((p, s)) = found
                    && let Ok(q) = space.snap(p)
                {
                    along.push(gene(q, s));
                }
            }
        }
        ring_s += arc[n];
    }
    (corners, along)
}

/// Footprints of candidates, sparse: per candidate the cells it counts in
/// (ascending; a cell repeated for each of its disjoint layer ranges when
/// the robot has several sensors) and their layer ranges (the engine's
/// words).
#[derive(Clone, Debug)]
pub struct Footprints {
    pub layers: usize,
    pub cells: usize,
    offsets: Vec<usize>,
    cell: Vec<u32>,
    word: Vec<u32>,
}

impl Footprints {
    /// Footprints from the engine's dense words (one `Vec` a candidate).
    pub fn from_dense(layers: usize, cells: usize, dense: &[Vec<u32>]) -> Footprints {
        let mut fp = Footprints {
            layers,
            cells,
            offsets: vec![0],
            cell: Vec::new(),
            word: Vec::new(),
        };
        for d in dense {
            fp.push_dense(d);
        }
        fp
    }

    /// Appends one candidate's footprint: the engine's dense words, one
    /// plane of `cells` words per sensor (one plane with one sensor). A
    /// cell's planes hold disjoint layer ranges (DESIGN section 3, "Several
    /// sensors"), kept as one entry each, the cell repeated: so a cell may
    /// appear up to a plane's count of times in a row, never with two
    /// ranges that share a layer.
    pub fn push_dense(&mut self, dense: &[u32]) {
        let planes = dense.len().checked_div(self.cells).unwrap_or(1).max(1);
        debug_assert_eq!(dense.len(), planes * self.cells, "whole planes");
        for c in 0..self.cells.min(dense.len()) {
            for p in 0..planes {
                let w = dense[p * self.cells + c];
                if !LayerRange::from_word(w).is_empty() {
                    self.cell.push(c as u32);
                    self.word.push(w);
                }
            }
        }
        self.offsets.push(self.cell.len());
    }

    /// Candidate `c`'s cells, each once, with the slice of its words there
    /// (disjoint layer ranges; one with one sensor).
    pub fn cells_of(&self, c: usize) -> impl Iterator<Item = (usize, &[u32])> + '_ {
        let (cells, words) = self.of(c);
        let mut at = 0;
        std::iter::from_fn(move || {
            let x = *cells.get(at)?;
            let start = at;
            while at < cells.len() && cells[at] == x {
                at += 1;
            }
            Some((x as usize, &words[start..at]))
        })
    }

    /// Candidates held.
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Candidate `c`'s cells and words.
    pub fn of(&self, c: usize) -> (&[u32], &[u32]) {
        let (a, b) = (self.offsets[c], self.offsets[c + 1]);
        (&self.cell[a..b], &self.word[a..b])
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        (self.cell.len() + self.word.len()) * 4 + self.offsets.len() * 8
    }

    /// Cells counted by some candidate, summed over candidates.
    pub fn entries(&self) -> usize {
        self.cell.len()
    }
}
