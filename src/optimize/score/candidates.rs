//! Candidate markers on a lattice (issue 29, item 1): where the exact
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
    /// The spacing they were laid out with.
    pub spacing: f64,
    /// How many are corners of W (the first ones).
    pub corners: usize,
}

impl CandidateSet {
    /// The candidates of `space`'s mode every `spacing` (> 0).
    pub fn new(space: &Space, spacing: f64) -> Result<CandidateSet> {
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(Error::parameter(
                "candidate_spacing",
                crate::fmt::short(spacing),
                "give a positive distance in scene units",
            ));
        }
        let mut out = CandidateSet {
            genes: Vec::new(),
            spacing,
            corners: 0,
        };
        let mut seen = HashSet::new();
        let border = space.mode == PlacementMode::Border;
        let mut push = |g: Gene, out: &mut CandidateSet| {
            if space.allows(g.pos()) && seen.insert((g.x.to_bits(), g.y.to_bits())) {
                out.genes.push(g);
            }
        };
        for v in space.vertices() {
            push(*v, &mut out);
        }
        out.corners = out.genes.len();
        let mut s0 = 0.0;
        for e in space.scene.workspace.edges() {
            let len = e.a.distance(e.b);
            let steps = (len / spacing).ceil() as usize;
            for k in 1..steps {
                let t = k as f64 * spacing / len;
                if let Ok(p) = space.snap(e.a + (e.b - e.a) * t) {
                    let s = border.then_some(s0 + k as f64 * spacing);
                    push(Gene { x: p.x, y: p.y, s }, &mut out);
                }
            }
            s0 += len;
        }
        if !border {
            let (lo, hi) = space.scene.workspace.bbox();
            let (nx, ny) = (
                ((hi.x - lo.x) / spacing).floor() as usize,
                ((hi.y - lo.y) / spacing).floor() as usize,
            );
            for i in 0..=ny {
                for j in 0..=nx {
                    let p = lo + DVec2::new(j as f64 + 0.5, i as f64 + 0.5) * spacing;
                    if !space.scene.workspace.contains(p) {
                        continue;
                    }
                    if let Ok(q) = space.snap(p) {
                        push(
                            Gene {
                                x: q.x,
                                y: q.y,
                                s: None,
                            },
                            &mut out,
                        );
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
        let g = &engine.env.grid;
        let mut fp = Footprints::from_dense(g.layers, g.cells(), &[]);
        for part in self.positions().chunks(CHUNK) {
            for d in engine.footprints(&engine.landmarks(part))? {
                fp.push_dense(&d);
            }
        }
        Ok(fp)
    }
}

/// Footprints of candidates, sparse: per candidate the cells it counts in
/// (ascending) and their layer ranges (the engine's words).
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

    /// Appends one candidate's footprint (dense words, one per cell).
    pub fn push_dense(&mut self, dense: &[u32]) {
        for (c, &w) in dense.iter().enumerate() {
            if !LayerRange::from_word(w).is_empty() {
                self.cell.push(c as u32);
                self.word.push(w);
            }
        }
        self.offsets.push(self.cell.len());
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
