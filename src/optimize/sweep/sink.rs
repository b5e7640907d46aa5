//! What a sweep hands its caller while it runs: its progress and the stop
//! question ([`Hooks`]: the command line's bars and Ctrl-C), and its state,
//! best placements and results ([`SweepSink`]: the output layer's folder).
//! Also the best placement as a scene of its own (`best_scene`), and the
//! files a resumed sweep's earlier runs lack (`catch_up`). Never searches.

use super::record::RunResult;
use super::saved::{BoundCheck, SweepConfig, SweepState};
use crate::engine::{Build, Engine};
use crate::error::Result;
use crate::optimize::search::driver::Driver;
use crate::scene::{PlacementMode, Scene};
use glam::DVec2;

/// What the sweep reports while it runs.
#[derive(Clone, Debug)]
pub struct Progress {
    pub run: usize,
    pub runs: usize,
    pub n: usize,
    pub placement: PlacementMode,
    pub generation: u64,
    pub evaluations: u64,
    pub budget: u64,
    pub best: f64,
    pub evals_per_second: f64,
    pub finished: bool,
}

impl Progress {
    /// Where run `run` of `runs` (n markers, `placement`) stands after a
    /// generation of `driver`.
    pub(super) fn of(
        driver: &Driver,
        (run, runs): (usize, usize),
        (n, placement): (usize, PlacementMode),
        evals_per_second: f64,
    ) -> Progress {
        Progress {
            run,
            runs,
            n,
            placement,
            generation: driver.state.generation,
            evaluations: driver.state.evaluations,
            budget: driver.state.budget,
            best: driver.best().map_or(0.0, |b| b.value),
            evals_per_second,
            finished: driver.done(),
        }
    }
}

/// Least time between two states handed to [`SweepSink::checkpoint`]
/// within a run. Writing the state (a few hundred kilobytes, synced to disk)
/// after every generation stalled the search for a third of a default
/// sweep's wall time; a process killed without warning now loses at most
/// this much work, a stop request (Ctrl-C) none.
pub const CHECKPOINT_INTERVAL: std::time::Duration = std::time::Duration::from_secs(1);

/// The caller's side of a sweep: progress display, stop requests and the
/// clock.
pub trait Hooks {
    fn progress(&mut self, _p: &Progress) {}
    /// The sweep's clock: when to hand the state over
    /// ([`CHECKPOINT_INTERVAL`]), a run's seconds and its evaluation rate.
    /// Default: the process's monotonic clock ([`monotonic`]); a test gives
    /// its own, so that what it checks does not hang on the machine's speed.
    fn now(&self) -> std::time::Duration {
        monotonic()
    }
    /// Asked after every generation, between the chunks of a construction
    /// and between the steps of a search over candidates; true stops the
    /// sweep (state is saved).
    fn stop(&mut self, _evaluations_this_sweep: u64) -> bool {
        false
    }
}

/// Time since the process first asked (a monotonic clock).
pub fn monotonic() -> std::time::Duration {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    START.get_or_init(std::time::Instant::now).elapsed()
}

/// Where a sweep's results go (the output layer writes them to a folder).
pub trait SweepSink {
    /// The state to resume from: before the first run of a fresh sweep,
    /// after the first generation of every run, then at most once every
    /// [`CHECKPOINT_INTERVAL`] (within a long first generation too: the
    /// construction's progress at a chunk boundary), when the sweep is
    /// stopped, and after every run. It holds whole generations, and the
    /// progress of a construction under way.
    fn checkpoint(&mut self, state: &SweepState) -> Result<()>;
    /// A run is over (its budget spent, or interrupted): the sweep's scene,
    /// the best placement as a scene of its own, and that placement built on
    /// the scene's grid.
    fn best(
        &mut self,
        result: &RunResult,
        scene: &Scene,
        best: &Scene,
        build: &Build,
    ) -> Result<()>;
    /// The results so far, after each run and once at the end (with the
    /// interrupted run's partial result, if any).
    /// `checks`: the bounds checked without a search (`--target`).
    fn results(
        &mut self,
        results: &[RunResult],
        checks: &[BoundCheck],
        config: &SweepConfig,
    ) -> Result<()>;
    /// A run that an earlier invocation finished (the sweep is resumed):
    /// the files of its best placement that this sink writes now and that
    /// are missing (asked for now and not then), by name; the sweep then
    /// builds that placement again and hands it to [`SweepSink::catch_up`].
    /// Default: none.
    fn missing(&self, _result: &RunResult) -> Vec<String> {
        Vec::new()
    }
    /// Writes the files [`SweepSink::missing`] named for `result`, from
    /// what [`SweepSink::best`] gets.
    fn catch_up(
        &mut self,
        _result: &RunResult,
        _scene: &Scene,
        _best: &Scene,
        _build: &Build,
    ) -> Result<()> {
        Ok(())
    }
}

/// The best placement of `n` markers in `mode` as a scene of its own: the
/// sweep's scene with those landmarks, the spacing they were placed under
/// and a name that says so.
pub(super) fn best_scene(
    scene: &Scene,
    config: &SweepConfig,
    positions: &[DVec2],
    (n, mode): (usize, PlacementMode),
) -> Result<Scene> {
    let mut best = scene.with_landmarks(positions)?;
    // The scene file says under which spacing it was placed.
    best.optimize.min_distance = config.d_lim;
    let existing = super::existing::existing_count(scene, config);
    // The markers already installed (the first of `positions`) keep their
    // names as well as their markers.
    for (b, l) in best.landmarks.iter_mut().enumerate().take(existing) {
        l.name = scene.landmarks[b].name.clone();
    }
    let what = match config.existing {
        Some(_) => format!("{existing} installed and {n} added landmarks"),
        None => format!("{n} landmarks"),
    };
    best.name = format!(
        "{}: best {} placement of {what} ({} objective)",
        scene.name,
        mode.name(),
        config.objective.name()
    );
    Ok(best)
}

/// The runs of `completed` (finished by an earlier invocation) whose best
/// placement lacks files the sink writes now: each is built again on the
/// scene's grid (`scene`, `engine`) and handed to [`SweepSink::catch_up`].
/// Returns a notice naming what was written, if anything was.
pub(super) fn catch_up(
    (scene, engine): (&Scene, &Engine),
    config: &SweepConfig,
    completed: &[RunResult],
    sink: &mut dyn SweepSink,
) -> Result<Option<String>> {
    let mut written = Vec::new();
    for r in completed {
        let missing = sink.missing(r);
        if missing.is_empty() {
            continue;
        }
        let positions: Vec<DVec2> = r.landmarks.iter().map(|p| DVec2::new(p[0], p[1])).collect();
        let build = engine.build(&positions, config.d_lim)?;
        let best = best_scene(scene, config, &positions, (r.n, r.placement))?;
        sink.catch_up(r, scene, &best, &build)?;
        written.extend(missing);
    }
    Ok((!written.is_empty()).then(|| {
        format!(
            "notice: wrote {} file(s) asked for now to the best placements finished before this --resume: {}",
            written.len(),
            written.join(", ")
        )
    }))
}
