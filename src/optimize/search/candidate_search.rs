//! One run's search over candidates, as a sweep runs it
//! ([`crate::optimize::sweep::run`], [`super::choice::Search::Lattice`]):
//! [`CandidateSearch`], the candidates of a mode and
//! their footprints on the search grid (made once per sweep and mode), the
//! search to a local optimum ([`super::lattice`]), its bound
//! ([`crate::optimize::score::bound`]) and, where the candidates are few enough, the
//! exhaustive proof of optimality. What it found is a [`LatticeRecord`].
//! Where the search ran on another grid or over sparser candidates than
//! those the rows' bounds cover, [`refine`] then moves its placement among
//! those candidates on the scene's grid (the answer lies on them, so its
//! value is at most its row's bound). Markers already installed (the space's fixed ones,
//! `optimize --existing`) follow the candidates in `positions` and
//! `footprints`, placed and held in every placement, in the gains and in
//! the bound. Never writes.

use super::lattice::{Lattice, binomial, exhaustive};
use crate::engine::Engine;
use crate::error::Result;
use crate::optimize::score::bound::Bound;
use crate::optimize::score::candidates::{CandidateSet, Footprints};
use crate::optimize::score::coverage::Coverage;
use crate::optimize::score::evaluator::Objective;
use crate::optimize::space::{Gene, Space};
use crate::route::Route;
use crate::scene::PlacementMode;
use glam::DVec2;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Placements tried by the exhaustive proof at most (the number of n-sets
/// of candidates): a few milliseconds of exact changes.
pub const EXHAUSTIVE_LIMIT: u64 = 20_000;

/// What the search over candidates found in one run (results.json's
/// `lattice`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatticeRecord {
    /// The candidates the row's bound covers and the returned placement
    /// lies on: how many, how many of them are corners of W, and their
    /// spacing along the walls (the inside lattice's is `search_spacing`).
    pub candidates: usize,
    pub corners: usize,
    pub spacing: f64,
    /// The candidates of the returned placement (indices into those; the
    /// markers already installed left out).
    pub placed: Vec<usize>,
    /// The candidates the search ran over on the search grid (the same
    /// ones when `search_spacing` is `spacing`): how many, and their
    /// spacing (along the walls and of the inside lattice).
    pub search_candidates: usize,
    pub search_spacing: f64,
    /// Memory of the candidates' footprints (sparse; both sets, on their
    /// grids) and of one placement's counts and objective state, in bytes.
    pub footprint_bytes: usize,
    pub coverage_bytes: usize,
    /// The search's placement over its candidates (indices; the markers
    /// already installed left out), and that placement's objective (with
    /// them) on the search grid.
    pub search_placed: Vec<usize>,
    pub value: f64,
    /// The upper bound on the objective of any n of these candidates on
    /// the search grid ([`Bound`]).
    pub bound: f64,
    /// The placement is proven best of these candidates on the search grid
    /// (exhaustive search, or its value meets the bound).
    pub optimal: bool,
    /// Exact gains computed, and swaps taken.
    pub gains: u64,
    pub swaps: u64,
    /// The same on the scene's grid ([`refine`]; 0 when the search ran
    /// over the bound's candidates on that grid).
    pub scene_gains: u64,
    pub scene_swaps: u64,
    pub seconds: f64,
}

impl LatticeRecord {
    /// The record of a search whose placement was moved among `set`
    /// (footprints of `bytes`) to `refined`.
    pub fn moved_to(mut self, set: &CandidateSet, bytes: usize, refined: Refined) -> LatticeRecord {
        self.candidates = set.len();
        self.corners = set.corners;
        self.spacing = set.spacing;
        self.footprint_bytes += bytes;
        self.placed = refined.placed;
        self.scene_gains = refined.gains;
        self.scene_swaps = refined.swaps;
        self.optimal = false;
        self
    }
}

/// The placement over candidates of a finished run (the search's, on its
/// candidates), the warm start of a larger n in a `--target` sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatticeWarmStart {
    pub n: usize,
    pub placement: PlacementMode,
    pub placed: Vec<usize>,
}

/// The search over candidates of one mode: the candidates on the search
/// grid, with their footprints and the bound's relaxation.
pub struct CandidateSearch {
    pub mode: PlacementMode,
    pub set: CandidateSet,
    /// The candidates' positions, then the fixed markers'.
    pub positions: Vec<DVec2>,
    /// The candidates' footprints, then the fixed markers'.
    pub footprints: Footprints,
    pub bound: Bound,
    objective: Objective,
    d_lim: Option<f64>,
    route: Option<Route>,
}

impl CandidateSearch {
    /// The candidates of `space`'s mode every `spacing`, their footprints
    /// made by `engine`.
    pub fn new(
        space: &Space,
        engine: &Engine,
        spacing: f64,
        objective: Objective,
        route: Option<Route>,
    ) -> Result<CandidateSearch> {
        let set = CandidateSet::new(space, spacing)?;
        let fixed = space.fixed();
        let footprints = footprints_with(&set, fixed, engine)?;
        let bound = Bound::with_fixed(
            &footprints,
            fixed.len(),
            engine.grid(),
            objective,
            engine.min_landmarks(),
            (engine.workspace(), &space.scene.roi, route.as_ref()),
        )?;
        Ok(CandidateSearch {
            mode: space.mode,
            positions: set
                .positions()
                .into_iter()
                .chain(fixed.iter().copied())
                .collect(),
            set,
            footprints,
            bound,
            objective,
            d_lim: space.min_distance(),
            route,
        })
    }

    /// The fixed markers' indices (after the candidates').
    pub fn fixed(&self) -> std::ops::Range<usize> {
        self.set.len()..self.positions.len()
    }

    /// The candidates' footprints, then the fixed markers', made by
    /// `engine` on its grid, and how many are fixed: what a bound on
    /// another grid is made of (`Bound::with_fixed`).
    pub fn footprints_on(&self, engine: &Engine) -> Result<(Footprints, usize)> {
        let fixed = &self.positions[self.fixed()];
        Ok((footprints_with(&self.set, fixed, engine)?, fixed.len()))
    }

    /// An empty placement of these candidates for up to `slots` markers.
    pub fn coverage<'a>(
        &'a self,
        engine: &Engine,
        roi: &[crate::scene::Roi],
        slots: usize,
    ) -> Result<Coverage<'a>> {
        coverage_of(
            &self.footprints,
            &self.positions,
            (self.objective, self.d_lim, self.route.as_ref()),
            engine,
            roi,
            slots,
        )
    }

    /// The spacing its placements keep (d_lim).
    pub fn min_distance(&self) -> Option<f64> {
        self.d_lim
    }

    /// The genes of candidates `ids`.
    pub fn genes(&self, ids: &[usize]) -> Vec<Gene> {
        ids.iter().map(|&c| self.set.genes[c]).collect()
    }

    /// The search for `n` markers from `start` (a warm start's candidates;
    /// with more than `n`, those whose removal loses least are removed):
    /// grown in stages with swaps to a local optimum after each, then
    /// rounds of destroy and repair (drawn from `seed`, n and the mode),
    /// its bound and, when few enough, the exhaustive proof. `stop` is
    /// asked between the search's steps; `None` when it stopped: its work
    /// is dropped, and the same call (the search is deterministic from its
    /// start) gives what an unstopped one would have.
    #[allow(clippy::too_many_arguments)]
    pub fn search(
        &mut self,
        engine: &Engine,
        roi: &[crate::scene::Roi],
        n: usize,
        start: &[usize],
        seed: u64,
        stop: &mut dyn FnMut() -> bool,
    ) -> Result<Option<LatticeRecord>> {
        let t0 = Instant::now();
        let what = (self.objective, self.d_lim, self.route.as_ref());
        let (fp, pos) = (&self.footprints, &self.positions[..]);
        let fixed: Vec<usize> = self.fixed().collect();
        let (first, d_lim) = (self.set.len(), self.d_lim);
        // An empty placement but for the fixed markers, held, with room
        // for `slots` more.
        let fresh = |slots: usize| -> Result<Lattice> {
            let cov = coverage_of(fp, pos, what, engine, roi, slots + fixed.len())?;
            let mut lat = Lattice::new(cov.fixed_from(first), pos, d_lim);
            lat.fix(&fixed);
            Ok(lat)
        };
        let mut lat = fresh(n.max(start.len()))?;
        lat.start_from(start);
        lat.shrink_to(n);
        let Some(swaps) = lat.grow_in_stages(n, stop) else {
            return Ok(None);
        };
        let mut rng = crate::optimize::rng::Rng::derive(seed, n as u64, self.mode as u64);
        if lat.len() == n && lat.destroy_repair(pos, &mut rng, stop).is_none() {
            return Ok(None);
        }
        let mut gains = lat.gains;
        let mut optimal = false;
        let sets = binomial(first as u64, n as u64);
        if lat.len() == n && sets <= EXHAUSTIVE_LIMIT {
            let mut all = fresh(n)?;
            if let Some((best, ids)) = exhaustive(&mut all, n, EXHAUSTIVE_LIMIT) {
                gains += sets;
                if best > lat.cov.raw() + 1e-9 {
                    // The exhaustive search found better: it is the answer.
                    lat = fresh(n)?;
                    lat.start_from(&ids);
                }
                optimal = true;
            }
        }
        let value = lat.cov.value();
        let raw = lat.cov.raw();
        let bound = self.bound.bound(n, lat.cov.unscaled_value(raw));
        // Counts are whole voxels or cells (not a route's weights): below
        // one more than the count found, the bound proves it the best.
        let meets = if self.objective == Objective::Route {
            value >= bound * (1.0 - 2e-8) - 1e-12
        } else {
            bound < lat.cov.unscaled_value(raw + 1.0) && value == lat.cov.unscaled_value(raw)
        };
        let optimal = optimal || meets;
        let placed = lat.added();
        Ok(Some(LatticeRecord {
            candidates: self.set.len(),
            corners: self.set.corners,
            spacing: self.set.spacing,
            placed: placed.clone(),
            search_candidates: self.set.len(),
            search_spacing: self.set.spacing,
            footprint_bytes: self.footprints.bytes(),
            coverage_bytes: lat.cov.bytes(),
            search_placed: placed,
            value,
            bound,
            optimal,
            gains,
            swaps,
            scene_gains: 0,
            scene_swaps: 0,
            seconds: t0.elapsed().as_secs_f64(),
        }))
    }
}

/// What [`refine`] made of a placement.
#[derive(Clone, Debug, PartialEq)]
pub struct Refined {
    /// The candidates placed (indices).
    pub placed: Vec<usize>,
    pub gains: u64,
    pub swaps: u64,
}

/// How far [`refine`] moves a marker, in spacings of the search's
/// candidates: it could not tell positions within its grid's cell apart,
/// and the fine adjustment of a few cells is what the scene's grid sees.
pub const REFINE_REACH: f64 = 4.0;

/// A placement (`start`, positions) moved among the candidates `fp` at
/// `positions` (the first `first` of them; the rest are markers already
/// installed, held) on `engine`'s grid for `what` (objective, d_lim,
/// route): each
/// marker to the eligible candidate nearest it within `reach` (markers
/// left unplaced, or too few, are added by the search's growth), then swap
/// moves among the candidates within `reach` of each marker to a local
/// optimum ([`Lattice::improve_near`]). `None` when `stop` stopped it.
#[allow(clippy::too_many_arguments)]
pub fn refine(
    (fp, positions, first): (&Footprints, &[DVec2], usize),
    what: (Objective, Option<f64>, Option<&Route>),
    engine: &Engine,
    roi: &[crate::scene::Roi],
    n: usize,
    start: &[DVec2],
    reach: f64,
    stop: &mut dyn FnMut() -> bool,
) -> Result<Option<Refined>> {
    let fixed: Vec<usize> = (first..positions.len()).collect();
    let cov = coverage_of(fp, positions, what, engine, roi, n + fixed.len())?;
    let mut lat = Lattice::new(cov.fixed_from(first), positions, what.1);
    lat.fix(&fixed);
    let index = super::lattice::Buckets::new(positions, reach);
    lat.start_near(positions, &index, start, reach);
    if !lat.grow_until(n, stop) {
        return Ok(None);
    }
    let Some(swaps) = lat.improve_near(positions, &index, reach, stop) else {
        return Ok(None);
    };
    Ok(Some(Refined {
        placed: lat.added(),
        gains: lat.gains,
        swaps,
    }))
}

/// The footprints of `set` on `engine`'s grid, then those of the markers
/// at `fixed` (each its own marker: the scene's landmarks there).
pub fn footprints_with(set: &CandidateSet, fixed: &[DVec2], engine: &Engine) -> Result<Footprints> {
    let mut fp = set.footprints(engine)?;
    for d in engine.footprints(&engine.landmarks(fixed))? {
        fp.push_dense(&d);
    }
    Ok(fp)
}

/// An empty placement of candidates `fp` at `positions` for `what`
/// (objective, d_lim, route) on `engine`'s grid.
fn coverage_of<'a>(
    fp: &'a Footprints,
    positions: &'a [DVec2],
    what: (Objective, Option<f64>, Option<&Route>),
    engine: &Engine,
    roi: &[crate::scene::Roi],
    slots: usize,
) -> Result<Coverage<'a>> {
    Coverage::new(
        fp,
        positions,
        engine.grid(),
        what.0,
        engine.min_landmarks(),
        what.1,
        slots,
        (engine.workspace(), roi, what.2),
    )
}
