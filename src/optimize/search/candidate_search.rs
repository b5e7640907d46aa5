//! One run's search over candidates, as a sweep runs it
//! ([`crate::optimize::sweep::run`], [`super::choice::Search::Lattice`]):
//! [`CandidateSearch`], the candidates of a mode and
//! their footprints on the search grid (made once per sweep and mode), the
//! search to a local optimum ([`super::lattice`]), its bound
//! ([`crate::optimize::score::bound`]) and, where the candidates are few enough, the
//! exhaustive proof of optimality. What it found is a [`LatticeRecord`];
//! the sweep then refines the placement off the lattice and re-ranks it on
//! the scene's grid. Markers already installed (the space's fixed ones,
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
    /// Candidates, and how many of them are corners of W.
    pub candidates: usize,
    pub corners: usize,
    /// Their spacing along the walls (and of the inside lattice).
    pub spacing: f64,
    /// Memory of the candidates' footprints (sparse) and of one placement's
    /// counts and objective state, in bytes.
    pub footprint_bytes: usize,
    pub coverage_bytes: usize,
    /// The candidates placed (indices; the markers already installed left
    /// out), and the objective's value of that placement (with them) on
    /// the search grid.
    pub placed: Vec<usize>,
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
    pub seconds: f64,
}

/// The placement of a finished run's search over candidates, the warm start
/// of n + 1 in a `--target` sweep.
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
    /// The candidates of `space`'s mode every `spacing` (`None`: the search
    /// grid's cell size), their footprints made by `engine`.
    pub fn new(
        space: &Space,
        engine: &Engine,
        spacing: Option<f64>,
        objective: Objective,
        route: Option<Route>,
    ) -> Result<CandidateSearch> {
        let set = CandidateSet::new(space, spacing.unwrap_or(engine.grid().h))?;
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

    /// The genes of candidates `ids`.
    pub fn genes(&self, ids: &[usize]) -> Vec<Gene> {
        ids.iter().map(|&c| self.set.genes[c]).collect()
    }

    /// The search for `n` markers from `start` (a warm start's candidates),
    /// its bound and, when few enough, the exhaustive proof. `stop` is
    /// asked between the search's steps; `None` when it stopped: its work
    /// is dropped, and the same call (the search is deterministic from its
    /// start) gives what an unstopped one would have.
    pub fn search(
        &mut self,
        engine: &Engine,
        roi: &[crate::scene::Roi],
        n: usize,
        start: &[usize],
        stop: &mut dyn FnMut() -> bool,
    ) -> Result<Option<LatticeRecord>> {
        let t0 = Instant::now();
        let what = (self.objective, self.d_lim, self.route.as_ref());
        let (fp, pos) = (&self.footprints, &self.positions[..]);
        let fixed: Vec<usize> = self.fixed().collect();
        let (first, d_lim) = (self.set.len(), self.d_lim);
        // An empty placement but for the fixed markers, held.
        let fresh = || -> Result<Lattice> {
            let cov = coverage_of(fp, pos, what, engine, roi, n + fixed.len())?;
            let mut lat = Lattice::new(cov.fixed_from(first), pos, d_lim);
            lat.fix(&fixed);
            Ok(lat)
        };
        let mut lat = fresh()?;
        lat.start_from(start);
        if !lat.grow_until(n, stop) {
            return Ok(None);
        }
        let Some(swaps) = lat.improve_until(stop) else {
            return Ok(None);
        };
        let mut gains = lat.gains;
        let mut optimal = false;
        let sets = binomial(first as u64, n as u64);
        if lat.len() == n && sets <= EXHAUSTIVE_LIMIT {
            let mut all = fresh()?;
            if let Some((best, ids)) = exhaustive(&mut all, n, EXHAUSTIVE_LIMIT) {
                gains += sets;
                if best > lat.cov.raw() + 1e-9 {
                    // The exhaustive search found better: it is the answer.
                    lat = fresh()?;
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
        Ok(Some(LatticeRecord {
            candidates: self.set.len(),
            corners: self.set.corners,
            spacing: self.set.spacing,
            footprint_bytes: self.footprints.bytes(),
            coverage_bytes: lat.cov.bytes(),
            placed: lat.added(),
            value,
            bound,
            optimal,
            gains,
            swaps,
            seconds: t0.elapsed().as_secs_f64(),
        }))
    }
}

/// The footprints of `set` on `engine`'s grid, then those of the markers
/// at `fixed` (each its own marker: the scene's landmarks there).
fn footprints_with(set: &CandidateSet, fixed: &[DVec2], engine: &Engine) -> Result<Footprints> {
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
