//! A sweep: one run per (n, placement mode) in the order of
//! [`super::target::next_step`] (every n of the range; with `--target` a
//! bracketing of n, with bound checks between the runs), its search
//! ([`Search`]) on a grid that may be coarser than the scene's. The
//! sampled search's finalists (its best distinct placements) are scored
//! again on the scene's grid ([`super::rerank`]) and the best there is
//! returned; the search over candidates returns its placement moved among
//! the bound's candidates on the scene's grid (`over_candidates`). The
//! returned placement is built with [`Engine::build`].
//!
//! The sweep computes; it writes nothing itself. It hands its state (before
//! its first run, after a run's first generation, then at most once a
//! second (within a long construction too), on a stop and after every
//! run), each run's best placement and the results so far to a
//! [`SweepSink`] (the output layer's `output::sweep::SweepFolder` writes
//! them), and reports progress and asks whether to stop through [`Hooks`]
//! (the command line draws bars and wires Ctrl-C). A sweep resumed from a
//! saved state makes exactly the draws and scores the uninterrupted sweep
//! would have made, so it ends with the same placements.
//!
//! With markers already installed (`SweepConfig::existing`: the scene's
//! landmarks) every search places n markers around them: the space keeps
//! them fixed, the evaluators score each placement after them, and each
//! run returns them, then the markers added (n = 0: them alone).

use super::record::{MeasureRow, RunResult};
use super::rerank::{self, Finalist, RERANK};
use super::saved::{CurrentRun, SweepConfig, SweepState, WarmStart};
use super::settings::{check_population_memory, validate};
use super::sink::{CHECKPOINT_INTERVAL, Hooks, Progress, SweepSink, best_scene, catch_up};
use super::target::{Step, TargetOutcome, next_step, target_outcome};
use crate::engine::{BackendChoice, Engine};
use crate::error::Result;
use crate::optimize::rng::Rng;
use crate::optimize::score::evaluator::{Evaluator, RouteSpec};
use crate::optimize::search::candidate_search::{CandidateSearch, LatticeRecord, LatticeWarmStart};

#[path = "over_candidates.rs"]
mod over_candidates;
use crate::optimize::search::choice::Search;
use crate::optimize::search::construct::Poll;
use crate::optimize::search::driver::{Driver, DriverParams};
use crate::optimize::space::Space;
use crate::scene::{CellSpec, PlacementMode, Scene, SceneOverrides, parse_scene};
use glam::DVec2;
use over_candidates::Over;
use std::time::Duration;

/// How a sweep ended.
pub struct Outcome {
    pub results: Vec<RunResult>,
    pub interrupted: bool,
    pub backend: String,
    pub notices: Vec<String>,
    /// With `--target`: what it found.
    pub target: Option<TargetOutcome>,
    /// The run under way when the sweep was stopped (`None` when it was
    /// stopped between runs or in a bound check).
    pub stopped: Option<(usize, PlacementMode)>,
}

/// The name shared by a run's files: `best_nNN_PLACEMENT`.
pub fn file_stem(n: usize, mode: PlacementMode) -> String {
    format!("best_n{n:02}_{}", mode.name())
}

/// The engines of a sweep: the scene's grid (results), and a coarser one to
/// search on when asked.
struct Engines {
    scene: Scene,
    /// Markers already installed, before every placement (`--existing`).
    fixed: Vec<DVec2>,
    final_engine: Engine,
    search_engine: Option<Engine>,
    notices: Vec<String>,
}

impl Engines {
    fn open(state: &SweepState, backend: BackendChoice, adapter: Option<&str>) -> Result<Engines> {
        // Always work on the scene as saved, fresh or resumed: the same input.
        let scene = parse_scene(
            &state.scene_toml,
            &state.scene_origin,
            &SceneOverrides::default(),
        )?;
        validate(&scene, &state.config)?;
        let final_engine = Engine::new(&scene, backend, adapter)?;
        let notices = final_engine.notice.iter().cloned().collect();
        check_population_memory(&state.config, &final_engine)?;
        let search_engine = match state.config.search_resolution {
            Some(r) if final_engine.grid().nx.max(final_engine.grid().ny) > r as usize => {
                let mut s = scene.clone();
                s.grid.cells = CellSpec::Resolution(r);
                Some(Engine::new(&s, backend, adapter)?)
            }
            _ => None,
        };
        let fixed = match state.config.existing {
            Some(_) => scene.landmark_positions(),
            None => Vec::new(),
        };
        Ok(Engines {
            scene,
            fixed,
            final_engine,
            search_engine,
            notices,
        })
    }

    fn search(&self) -> &Engine {
        self.search_engine.as_ref().unwrap_or(&self.final_engine)
    }
}

/// Runs (or continues) a sweep.
pub fn run(
    mut state: SweepState,
    backend: BackendChoice,
    adapter: Option<&str>,
    hooks: &mut dyn Hooks,
    sink: &mut dyn SweepSink,
) -> Result<Outcome> {
    let engines = Engines::open(&state, backend, adapter)?;
    let config = state.config.clone();
    // The folder holds a state to resume from, and results that say their
    // columns, before any search: an interrupt from here on loses nothing
    // that was saved.
    sink.checkpoint(&state)?;
    sink.results(&state.completed, &state.bound_checks, &config)?;
    // A resumed sweep's runs finished earlier get what is asked for now.
    let caught_up = catch_up(
        (&engines.scene, &engines.final_engine),
        &config,
        &state.completed,
        sink,
    )?;
    let backend_name = engines.search().backend_name().to_string();
    let route = config.route.as_ref().map(RouteSpec::route);
    let focus = |e| -> Result<Evaluator> {
        let ev = Evaluator::new(e, config.objective, config.d_lim)
            .with_fixed(&engines.fixed)
            .with_roi(&engines.scene.roi)?;
        match &route {
            Some(r) => ev.with_route(r),
            None => Ok(ev),
        }
    };
    let mut ev = focus(engines.search())?;
    let reported = match &engines.search_engine {
        Some(_) => Some(focus(&engines.final_engine)?),
        None => None,
    };
    let runs = config.landmarks.len() * config.modes.len();
    let mut ctx = RunCtx {
        engines: &engines,
        config: &config,
        backend: &backend_name,
        runs,
        spent_here: 0,
        reported,
        candidate_searches: Vec::new(),
        route,
        certificates: Default::default(),
        saved: hooks.now(),
    };
    let bounded = config.resolved_search() == Search::Lattice;
    let (mut partial, mut stopped, mut interrupted) = (None, None, false);
    'sweep: loop {
        let (n, modes) = match next_step(&state.completed, &state.bound_checks, &config, bounded) {
            Step::Done => break,
            Step::Check(n, modes) => {
                if !ctx.check(&mut state, n, &modes, hooks)? {
                    interrupted = true;
                    break;
                }
                super::state::seal(&mut state);
                ctx.checkpoint(&state, sink, hooks.now())?;
                continue;
            }
            Step::Search(n, modes) => (n, modes),
        };
        for mode in modes {
            let ri = state.completed.len();
            let result = match n {
                // With markers installed: them alone, no search.
                0 => Some(ctx.installed_alone(&mut ev, mode, hooks, sink)?),
                _ => ctx.run_one(&mut state, &mut ev, ri, n, mode, hooks, sink)?,
            };
            if result.as_ref().is_none_or(|r| r.interrupted) {
                (stopped, interrupted, partial) = (Some((n, mode)), true, result);
                break 'sweep;
            }
            let result = result.expect("a whole run");
            state.completed.push(result);
            state.current = None;
            super::state::seal(&mut state);
            ctx.checkpoint(&state, sink, hooks.now())?;
            sink.results(&state.completed, &state.bound_checks, &config)?;
        }
    }
    let mut results = state.completed.clone();
    results.extend(partial);
    sink.results(&results, &state.bound_checks, &config)?;
    let mut notices = engines.notices.clone();
    notices.extend(caught_up);
    if ev.device_evaluations > 0 {
        notices.push(format!(
            "notice: {} of {} candidates scored on the GPU (counts and components on the device)",
            ev.device_evaluations, ev.evaluations
        ));
    }
    notices.extend(ev.notices());
    notices.extend(ctx.reported.iter().flat_map(Evaluator::notices));
    Ok(Outcome {
        target: target_outcome(&results, &state.bound_checks, &config),
        results,
        interrupted,
        backend: backend_name,
        notices,
        stopped,
    })
}

/// What every run of a sweep shares.
struct RunCtx<'a> {
    engines: &'a Engines,
    config: &'a SweepConfig,
    backend: &'a str,
    runs: usize,
    /// Evaluations spent in this invocation (what `Hooks::stop` is told).
    spent_here: u64,
    /// The evaluator on the reported grid, when the search runs on another.
    reported: Option<Evaluator<'a>>,
    /// The candidates of each mode searched so far ([`Search::Lattice`]).
    candidate_searches: Vec<CandidateSearch>,
    route: Option<crate::route::Route>,
    /// The candidates' bounds on the scene's grid (the rows' `bound`).
    certificates: super::certify::Certificates,
    /// When the state was last handed to the sink (by the hooks' clock).
    saved: Duration,
}

impl<'a> RunCtx<'a> {
    /// The space of a run of `n` markers in `mode`, checked to have room
    /// for them: d_lim kept between them and from the markers already
    /// installed.
    fn space(&self, n: usize, mode: PlacementMode) -> Result<Space<'a>> {
        let space = Space::new(&self.engines.scene, mode)
            .with_min_distance(self.config.d_lim)
            .with_fixed(&self.engines.fixed);
        space.check_room(n)?;
        Ok(space)
    }

    /// Hands the state to the sink (at `now`, by the hooks' clock).
    fn checkpoint(
        &mut self,
        state: &SweepState,
        sink: &mut dyn SweepSink,
        now: Duration,
    ) -> Result<()> {
        sink.checkpoint(state)?;
        self.saved = now;
        Ok(())
    }

    /// A run, fresh or resumed: over candidates when the sweep searches
    /// them (`over_candidates`), else the sampled search ([`Self::sampled`]).
    #[allow(clippy::too_many_arguments)]
    fn run_one(
        &mut self,
        state: &mut SweepState,
        ev: &mut Evaluator,
        ri: usize,
        n: usize,
        mode: PlacementMode,
        hooks: &mut dyn Hooks,
        sink: &mut dyn SweepSink,
    ) -> Result<Option<RunResult>> {
        let space = self.space(n, mode)?;
        let resumed = state
            .current
            .as_ref()
            .is_some_and(|c| c.n == n && c.placement == mode);
        if !resumed && self.config.resolved_search() == Search::Lattice {
            // Fewer markers than n fit the candidates at d_lim: the sampled
            // search runs instead.
            match self.over_candidates(state, ev, &space, (ri, n), hooks, sink)? {
                Over::Done(r) => return Ok(Some(*r)),
                Over::Stopped => return Ok(None),
                Over::TooFew => {}
            }
        }
        self.sampled(state, ev, &space, (ri, n), hooks, sink)
    }

    /// A run's driver, fresh or resumed from `state.current`, with the
    /// seconds and footprints of the run so far.
    fn start<'s>(
        &mut self,
        state: &mut SweepState,
        ev: &mut Evaluator,
        space: &'s Space<'s>,
        n: usize,
    ) -> Result<(Driver<'s>, f64, u64)> {
        match state.current.take() {
            Some(c) if c.n == n && c.placement == space.mode => Ok((
                Driver::resume(space, c.driver, ev)?,
                c.seconds,
                c.footprints_computed,
            )),
            _ => {
                let rng = Rng::derive(self.config.seed, n as u64, space.mode as u64);
                let mut driver =
                    Driver::new(space, n, self.config.population, self.config.budget, rng)?
                        .with_params(DriverParams::for_objective(self.config.objective));
                // With --target, from the returned placement of the largest
                // n run below.
                let seed = (state.warm_starts.iter())
                    .filter(|s| s.n < n && s.placement == space.mode)
                    .max_by_key(|s| s.n);
                if let (Some(_), Some(s)) = (self.config.target, seed) {
                    driver = driver.with_warm_start(s.genes.clone());
                }
                Ok((driver, 0.0, 0))
            }
        }
    }

    /// One run of the sampled search, fresh or resumed from
    /// `state.current`, until its budget is spent or the hooks ask to
    /// stop; returns its result (marked interrupted when stopped), or
    /// `None` when it was stopped before its first generation was whole
    /// (its construction's progress is then in the state handed over).
    fn sampled(
        &mut self,
        state: &mut SweepState,
        ev: &mut Evaluator,
        space: &Space,
        (ri, n): (usize, usize),
        hooks: &mut dyn Hooks,
        sink: &mut dyn SweepSink,
    ) -> Result<Option<RunResult>> {
        let mode = space.mode;
        let (mut driver, seconds0, fps0) = self.start(state, ev, space, n)?;
        let fp_start = ev.footprints_computed;
        let t0 = hooks.now();
        let mut rate = Rate::new(t0);
        let mut interrupted = false;
        // Whether this run's first whole generation was handed over, and
        // whether `state.current` has changed since the last hand-over.
        let (mut handed, mut unsaved) = (false, false);
        let current = |driver: &Driver, ev: &Evaluator, now: Duration| CurrentRun {
            n,
            placement: mode,
            driver: driver.state.clone(),
            seconds: seconds0 + now.saturating_sub(t0).as_secs_f64(),
            footprints_computed: fps0 + ev.footprints_computed - fp_start,
        };
        while !driver.done() {
            let (spent_before, work_before) = (self.spent_here, driver.spent());
            let last_saved = self.saved;
            let mut stopped = false;
            let mut poll = |in_generation: u64| {
                if hooks.stop(spent_before + in_generation) {
                    stopped = true;
                    Poll::Stop
                } else if hooks.now().saturating_sub(last_saved) >= CHECKPOINT_INTERVAL {
                    Poll::Save
                } else {
                    Poll::Go
                }
            };
            let step = driver.step_polled(ev, &mut poll)?;
            let spent = driver.spent() - work_before;
            self.spent_here += spent;
            let Some(_) = step else {
                // Stopped or paused within a generation: the state after the
                // last whole one, with the construction's progress, is what
                // a resumed run continues from.
                if driver.state.building.is_some() {
                    state.current = Some(current(&driver, ev, hooks.now()));
                    unsaved = true;
                }
                if unsaved {
                    self.checkpoint(state, sink, hooks.now())?;
                    unsaved = false;
                }
                if stopped {
                    interrupted = true;
                    break;
                }
                continue;
            };
            let now = hooks.now();
            state.current = Some(current(&driver, ev, now));
            unsaved = true;
            if !handed || now.saturating_sub(self.saved) >= CHECKPOINT_INTERVAL {
                self.checkpoint(state, sink, now)?;
                (handed, unsaved) = (true, false);
            }
            hooks.progress(&Progress::of(
                &driver,
                (ri, self.runs),
                (n, mode),
                rate.update(spent, now),
            ));
            if !driver.done() && hooks.stop(self.spent_here) {
                if unsaved {
                    self.checkpoint(state, sink, hooks.now())?;
                }
                interrupted = true;
                break;
            }
        }
        let Some(best) = driver.best().cloned() else {
            // Stopped before its first generation was whole: nothing to
            // report yet; resuming goes on from the state handed over.
            return Ok(None);
        };
        space.check_spacing(&best.genes, driver.state.evaluations)?;
        let cands = rerank::finalists(&driver.state, space, RERANK);
        let (chosen, finalists) = rerank::rerank(&cands, self.reported.as_mut())?;
        if !interrupted {
            keep_warm_starts(state, n, mode, &cands[chosen].genes, None);
        }
        let info = RunInfo {
            bound: None,
            n,
            mode,
            value: finalists[chosen].reported_value,
            search_value: cands[chosen].value,
            search_best_value: best.value,
            finalists,
            evaluations: driver.state.evaluations,
            generations: driver.state.generation,
            footprints: fps0 + ev.footprints_computed - fp_start,
            seconds: seconds0 + hooks.now().saturating_sub(t0).as_secs_f64(),
            interrupted,
            lattice: None,
        };
        self.finish_run(&cands[chosen].positions(), info, sink)
            .map(Some)
    }

    /// The run of n = 0 with markers already installed: them alone, scored
    /// on both grids (one evaluation), no search.
    fn installed_alone(
        &mut self,
        ev: &mut Evaluator,
        mode: PlacementMode,
        hooks: &mut dyn Hooks,
        sink: &mut dyn SweepSink,
    ) -> Result<RunResult> {
        let (t0, fp0) = (hooks.now(), ev.footprints_computed);
        let value = ev.evaluate(&[])?.fitness.value;
        let alone = crate::optimize::space::Member {
            genes: Vec::new(),
            value,
        };
        let (_, finalists) = rerank::rerank(std::slice::from_ref(&alone), self.reported.as_mut())?;
        let info = RunInfo {
            bound: None,
            n: 0,
            mode,
            value: finalists[0].reported_value,
            search_value: value,
            search_best_value: value,
            finalists,
            evaluations: 1,
            generations: 0,
            footprints: ev.footprints_computed - fp0,
            seconds: hooks.now().saturating_sub(t0).as_secs_f64(),
            interrupted: false,
            lattice: None,
        };
        self.finish_run(&[], info, sink)
    }

    /// Builds the best placement on the scene's grid (and the search grid),
    /// hands it to the sink, and returns the run's result.
    fn finish_run(
        &self,
        added: &[DVec2],
        mut info: RunInfo,
        sink: &mut dyn SweepSink,
    ) -> Result<RunResult> {
        let (scene, d_lim) = (&self.engines.scene, self.config.d_lim);
        // The placement returned: the markers already installed, then those
        // added (and so each finalist).
        let fixed = &self.engines.fixed;
        let positions: Vec<DVec2> = fixed.iter().chain(added).copied().collect();
        let positions = &positions[..];
        for f in &mut info.finalists {
            let pre = fixed.iter().map(|p| [p.x, p.y]);
            f.landmarks = pre.chain(f.landmarks.iter().copied()).collect();
        }
        let build = self.engines.final_engine.build(positions, d_lim)?;
        let search_measures = match &self.engines.search_engine {
            Some(e) => Some(MeasureRow::new(e, e.build(positions, d_lim)?.measures)),
            None => None,
        };
        let best_scene = best_scene(scene, self.config, positions, (info.n, info.mode))?;
        let stem = file_stem(info.n, info.mode);
        let route_check_fraction = match &self.config.route {
            Some(r) => Some(
                crate::route::check_route(
                    &best_scene,
                    self.engines.final_engine.grid(),
                    &r.route(),
                )?
                .localized_fraction,
            ),
            None => None,
        };
        let grid = |e: &Engine| [e.grid().nx, e.grid().ny, e.grid().layers];
        let result = RunResult {
            n: info.n,
            existing: fixed.len(),
            added: info.n,
            placement: info.mode,
            objective: self.config.objective,
            landmarks: positions.iter().map(|p| [p.x, p.y]).collect(),
            search_grid: grid(self.engines.search()),
            reported_grid: grid(&self.engines.final_engine),
            value: info.value,
            search_value: info.search_value,
            search_best_value: info.search_best_value,
            finalists: info.finalists,
            measures: MeasureRow::new(&self.engines.final_engine, build.measures.clone()),
            search_measures,
            evaluations: info.evaluations,
            generations: info.generations,
            footprints_computed: info.footprints,
            seconds: info.seconds,
            backend: self.backend.to_string(),
            interrupted: info.interrupted,
            route_check_fraction,
            bound: info.bound,
            lattice: info.lattice,
            scene_file: format!("{stem}.toml"),
            picture: format!("{stem}.png"),
        };
        sink.best(&result, scene, &best_scene, &build)?;
        Ok(result)
    }
}

/// Keeps a finished run's placements as the warm starts of larger n
/// (`--target`): the returned one, and the search's over its candidates.
fn keep_warm_starts(
    state: &mut SweepState,
    n: usize,
    mode: PlacementMode,
    genes: &[crate::optimize::space::Gene],
    lattice: Option<&LatticeRecord>,
) {
    state
        .warm_starts
        .retain(|s| !(s.n == n && s.placement == mode));
    state.warm_starts.push(WarmStart {
        n,
        placement: mode,
        genes: genes.to_vec(),
    });
    if let Some(rec) = lattice {
        (state.lattice_warm_starts).retain(|s| !(s.n == n && s.placement == mode));
        state.lattice_warm_starts.push(LatticeWarmStart {
            n,
            placement: mode,
            placed: rec.search_placed.clone(),
        });
    }
    super::state::seal(state);
}

/// What a finished run tells [`RunCtx::finish_run`].
struct RunInfo {
    /// The row's bound on the scene's grid ([`super::certify`]).
    bound: Option<f64>,
    n: usize,
    mode: PlacementMode,
    /// The objective of the returned placement on the reported grid.
    value: f64,
    search_value: f64,
    search_best_value: f64,
    finalists: Vec<Finalist>,
    evaluations: u64,
    generations: u64,
    footprints: u64,
    seconds: f64,
    interrupted: bool,
    lattice: Option<LatticeRecord>,
}

/// Evaluations per second over the last second or so (by the hooks'
/// clock).
struct Rate {
    since: Duration,
    evaluations: u64,
}

impl Rate {
    fn new(now: Duration) -> Rate {
        Rate {
            since: now,
            evaluations: 0,
        }
    }

    fn update(&mut self, spent: u64, now: Duration) -> f64 {
        self.evaluations += spent;
        let dt = now.saturating_sub(self.since).as_secs_f64();
        let rate = self.evaluations as f64 / dt.max(1e-9);
        if dt > 1.0 {
            self.since = now;
            self.evaluations = 0;
        }
        rate
    }
}
