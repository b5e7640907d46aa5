//! A sweep's runs over candidates ([`Search::Lattice`](crate::optimize::search::choice::Search)):
//! the search over the search's candidates on the search grid
//! ([`CandidateSearch`]), then, where those are not the bound's candidates
//! on the scene's grid (`certify`), its placement moved among the bound's
//! candidates there ([`refine`]). The placement returned lies on the
//! candidates its row's bound covers, on the grid its value is judged on,
//! so its value is at most that bound. Also the bound checks of a
//! `--target` sweep ([`super::super::target::Step::Check`]). A run over
//! candidates has no driver: a stop keeps nothing of it, and a resumed
//! sweep runs it again (it is deterministic from its warm start).

use super::{Engines, RunCtx, RunInfo, keep_warm_starts};
use crate::error::Result;
use crate::optimize::score::evaluator::{Evaluator, Job};
use crate::optimize::search::candidate_search::{
    CandidateSearch, LatticeRecord, REFINE_REACH, refine,
};
use crate::optimize::space::Space;
use crate::optimize::sweep::certify::{Certificates, Making};
use crate::optimize::sweep::record::RunResult;
use crate::optimize::sweep::rerank::Finalist;
use crate::optimize::sweep::saved::BoundCheck;
use crate::optimize::sweep::saved::SweepState;
use crate::optimize::sweep::settings::candidate_spacings;
use crate::optimize::sweep::sink::{Hooks, Progress, SweepSink};
use crate::scene::PlacementMode;
use glam::DVec2;

/// How a run over candidates ended.
pub(super) enum Over {
    Done(Box<RunResult>),
    /// The hooks stopped it: nothing of it is kept.
    Stopped,
    /// Fewer than n candidates fit at d_lim: the sampled search runs.
    TooFew,
}

impl Engines {
    /// The spacings of the bound's candidates along the walls and of the
    /// search's (`candidate_spacings`).
    fn spacings(&self, c: &crate::optimize::sweep::saved::SweepConfig) -> (f64, f64) {
        candidate_spacings(c, self.final_engine.grid().h, self.search().grid().h)
    }
}

/// What `certify` needs to make the bound's candidates of `space`'s mode.
fn making<'a>(
    engines: &'a Engines,
    c: &crate::optimize::sweep::saved::SweepConfig,
    space: &'a Space<'a>,
    route: Option<&'a crate::route::Route>,
) -> Making<'a> {
    Making {
        space,
        scene_engine: &engines.final_engine,
        on_scene_grid: engines.search_engine.is_none(),
        spacings: engines.spacings(c),
        objective: c.objective,
        focus: (&engines.scene.roi, route),
    }
}

impl RunCtx<'_> {
    /// The search's candidates of `space`'s mode on the search grid, made
    /// on first use.
    fn candidate_search(&mut self, space: &Space) -> Result<usize> {
        if let Some(i) = (self.candidate_searches.iter()).position(|p| p.mode == space.mode) {
            return Ok(i);
        }
        let p = CandidateSearch::new(
            space,
            self.engines.search(),
            self.engines.spacings(self.config).1,
            self.config.objective,
            self.route.clone(),
        )?;
        self.candidate_searches.push(p);
        Ok(self.candidate_searches.len() - 1)
    }

    /// Checks the bound of `n` in `modes` (the bound's candidates, on the
    /// scene's grid) against the target, adding each to
    /// `state.bound_checks`; false when the hooks stopped it first.
    pub(super) fn check(
        &mut self,
        state: &mut SweepState,
        n: usize,
        modes: &[PlacementMode],
        hooks: &mut dyn Hooks,
    ) -> Result<bool> {
        let x = self.config.target.expect("checks only with a target");
        for &mode in modes {
            if hooks.stop(self.spent_here) {
                return Ok(false);
            }
            let (engines, space) = (self.engines, self.space(n, mode)?);
            let i = self.candidate_search(&space)?;
            let m = making(engines, self.config, &space, self.route.as_ref());
            let bound = self
                .certificates
                .check(&self.candidate_searches[i], &m, n, x)?;
            state.bound_checks.push(BoundCheck {
                n,
                placement: mode,
                bound,
            });
        }
        Ok(true)
    }

    /// The search over candidates for `n` (with `--target` warm-started
    /// from the search's placement of the largest n run below), its
    /// placement moved among the bound's candidates on the scene's grid,
    /// its row's bound there, and the run's result.
    pub(super) fn over_candidates(
        &mut self,
        state: &mut SweepState,
        ev: &mut Evaluator,
        space: &Space,
        (ri, n): (usize, usize),
        hooks: &mut dyn Hooks,
        sink: &mut dyn SweepSink,
    ) -> Result<Over> {
        let (t0, fp0, evals0) = (hooks.now(), ev.footprints_computed, ev.evaluations);
        // With --target, from the search's placement of the nearest n run
        // below (grown), else above (shrunk).
        let warm = (state.lattice_warm_starts.iter()).filter(|s| s.placement == space.mode);
        let below = warm.clone().filter(|s| s.n < n).max_by_key(|s| s.n);
        let start: Vec<usize> = match self.config.target {
            Some(_) => (below.or_else(|| warm.filter(|s| s.n > n).min_by_key(|s| s.n)))
                .map(|s| s.placed.clone())
                .unwrap_or_default(),
            None => Vec::new(),
        };
        let engines = self.engines;
        let i = self.candidate_search(space)?;
        let spent = self.spent_here;
        let mut stop = || hooks.stop(spent);
        let cs = &mut self.candidate_searches[i];
        let (engine, roi) = (engines.search(), &engines.scene.roi);
        let seed = self.config.seed;
        let Some(rec) = cs.search(engine, roi, n, &start, seed, &mut stop)? else {
            return Ok(Over::Stopped);
        };
        if rec.placed.len() < n {
            return Ok(Over::TooFew);
        }
        let cs = &self.candidate_searches[i];
        let m = making(engines, self.config, space, self.route.as_ref());
        let Some(rec) = moved(&mut self.certificates, cs, &m, rec, n, &mut stop)? else {
            return Ok(Over::Stopped);
        };
        let bound = self.certificates.row_bound(cs, &m, n, rec.bound)?;
        let positions = placed_positions(&mut self.certificates, cs, &m, &rec.placed)?;
        let search_value = score(ev, &positions)?;
        let value = match self.reported.as_mut() {
            Some(r) => score(r, &positions)?,
            None => search_value,
        };
        let evaluations = ev.evaluations - evals0 + self.reported.is_some() as u64;
        self.spent_here += evaluations;
        let genes = placed_genes(&mut self.certificates, cs, &m, &rec.placed)?;
        keep_warm_starts(state, n, space.mode, &genes, Some(&rec));
        hooks.progress(&Progress {
            run: ri,
            runs: self.runs,
            n,
            placement: space.mode,
            generation: 0,
            evaluations: 1,
            budget: 1,
            best: value,
            evals_per_second: 0.0,
            finished: true,
        });
        let info = RunInfo {
            bound: Some(bound),
            n,
            mode: space.mode,
            value,
            search_value,
            search_best_value: rec.value,
            finalists: vec![Finalist {
                landmarks: positions.iter().map(|p| [p.x, p.y]).collect(),
                search_value,
                reported_value: value,
            }],
            evaluations,
            generations: 0,
            footprints: ev.footprints_computed - fp0,
            seconds: hooks.now().saturating_sub(t0).as_secs_f64(),
            interrupted: false,
            lattice: Some(rec),
        };
        self.finish_run(&positions, info, sink)
            .map(|r| Over::Done(Box::new(r)))
    }
}

/// The search's record `rec`, its placement moved among the bound's
/// candidates on the scene's grid when they are not the search's own
/// (`None`: `stop` stopped it).
fn moved(
    certs: &mut Certificates,
    cs: &CandidateSearch,
    m: &Making,
    rec: LatticeRecord,
    n: usize,
    stop: &mut dyn FnMut() -> bool,
) -> Result<Option<LatticeRecord>> {
    let Some(c) = certs.of(cs, m)? else {
        return Ok(Some(rec));
    };
    let start: Vec<DVec2> = rec.search_placed.iter().map(|&i| cs.positions[i]).collect();
    let what = (m.objective, cs.min_distance(), m.focus.1);
    let reach = REFINE_REACH * cs.set.spacing;
    let e = m.scene_engine;
    let fp = (&c.footprints, &c.positions[..], c.set.len());
    Ok(refine(fp, what, e, m.focus.0, n, &start, reach, stop)?
        .map(|r| rec.moved_to(&c.set, c.footprints.bytes(), r)))
}

/// The positions of candidates `ids` of the bound's set.
fn placed_positions(
    certs: &mut Certificates,
    cs: &CandidateSearch,
    m: &Making,
    ids: &[usize],
) -> Result<Vec<DVec2>> {
    Ok(match certs.of(cs, m)? {
        Some(c) => ids.iter().map(|&i| c.positions[i]).collect(),
        None => ids.iter().map(|&i| cs.positions[i]).collect(),
    })
}

/// The genes of candidates `ids` of the bound's set.
fn placed_genes(
    certs: &mut Certificates,
    cs: &CandidateSearch,
    m: &Making,
    ids: &[usize],
) -> Result<Vec<crate::optimize::space::Gene>> {
    Ok(match certs.of(cs, m)? {
        Some(c) => ids.iter().map(|&i| c.set.genes[i]).collect(),
        None => cs.genes(ids),
    })
}

/// The objective of `positions` by `ev`.
fn score(ev: &mut Evaluator, positions: &[DVec2]) -> Result<f64> {
    let s = ev.evaluate_batch(&[Job::fresh(positions.to_vec())])?;
    Ok(s[0].fitness.value)
}
