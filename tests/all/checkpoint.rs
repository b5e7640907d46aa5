//! When a sweep hands its state to the sink: not after every generation
//! (that stalled the search), but before a fresh sweep's first run, after a
//! run's first generation, at most once a second (within a long
//! construction too), on a stop and after every run; a stop loses nothing
//! (a stop within a construction keeps its progress), and a sweep resumed
//! from the last state handed over ends as an uninterrupted one does.

use crate::common;

use locspace::optimize::sweep::{self, Hooks, Progress, SweepConfig, SweepSink};
use locspace::optimize::{Objective, PlacementMode};
use locspace::{BackendChoice, Scene, SceneOverrides};
use std::time::Duration;

fn scene() -> Scene {
    Scene::default_scene(&SceneOverrides {
        resolution: Some(24),
        theta_step_deg: Some(15.0),
        ..Default::default()
    })
    .unwrap()
}

fn config(s: &Scene) -> SweepConfig {
    SweepConfig {
        landmarks: vec![3, 4],
        modes: vec![PlacementMode::Inside],
        objective: Objective::Cost,
        seed: 7,
        budget: 400,
        population: 8,
        search_resolution: None,
        d_lim: Some(locspace::optimize::default_min_distance(s)),
        target: None,
        route: None,
        search: locspace::optimize::Search::Sampled,
        candidate_spacing: None,
        existing: None,
    }
}

/// What the test clock advances by at each generation.
const TICK: Duration = Duration::from_millis(300);

/// Counts generations; asks to stop once `stop_at` evaluations are spent.
/// Its clock is the test's: [`TICK`] a generation, whatever the machine's
/// speed.
struct Watch {
    generations: u64,
    last_generation: u64,
    stop_at: u64,
    clock: Duration,
}

fn watch(stop_at: u64) -> Watch {
    Watch {
        generations: 0,
        last_generation: 0,
        stop_at,
        clock: Duration::ZERO,
    }
}

impl Hooks for Watch {
    fn progress(&mut self, p: &Progress) {
        self.generations += 1;
        self.last_generation = p.generation;
        self.clock += TICK;
    }
    fn stop(&mut self, spent: u64) -> bool {
        spent >= self.stop_at
    }
    fn now(&self) -> Duration {
        self.clock
    }
}

/// A fresh sweep of `s` with [`config`].
fn fresh(s: &Scene, hooks: &mut dyn Hooks, sink: &mut dyn SweepSink) -> sweep::Outcome {
    fresh_with(s, config(s), hooks, sink)
}

/// A fresh sweep of `s` with `cfg`.
fn fresh_with(
    s: &Scene,
    cfg: SweepConfig,
    hooks: &mut dyn Hooks,
    sink: &mut dyn SweepSink,
) -> sweep::Outcome {
    sweep::run(
        sweep::new_state(s, cfg),
        BackendChoice::Cpu,
        None,
        hooks,
        sink,
    )
    .unwrap()
}

fn strip(mut r: Vec<sweep::RunResult>) -> Vec<sweep::RunResult> {
    for x in &mut r {
        x.seconds = 0.0;
        x.footprints_computed = 0;
        if let Some(l) = &mut x.lattice {
            l.seconds = 0.0;
        }
    }
    r
}

/// A fresh sweep of `s` with `cfg`, never stopped.
fn uninterrupted(s: &Scene, cfg: SweepConfig) -> sweep::Outcome {
    fresh_with(s, cfg, &mut watch(u64::MAX), &mut common::Keep::default())
}

/// A sweep resumed from `state`, never stopped, ends with `whole`'s results
/// (timings aside).
fn assert_resumes_to(state: sweep::SweepState, whole: &sweep::Outcome, what: &str) {
    let resumed = sweep::run(
        state,
        BackendChoice::Cpu,
        None,
        &mut watch(u64::MAX),
        &mut common::Keep::default(),
    )
    .unwrap();
    assert_eq!(
        strip(resumed.results),
        strip(whole.results.clone()),
        "{what}"
    );
}

#[test]
fn state_is_handed_over_at_the_first_generation_then_at_most_once_a_second() {
    let s = scene();
    let (mut sink, mut hooks) = (common::Keep::default(), watch(u64::MAX));
    let o = fresh(&s, &mut hooks, &mut sink);
    assert_eq!(o.results.len(), 2);
    // By the test's clock (TICK a generation): within a run, after its
    // first generation, one state every CHECKPOINT_INTERVAL, not more, not
    // fewer; a run's seconds are that clock's.
    let interval = sweep::CHECKPOINT_INTERVAL.as_secs_f64();
    let per_save = (interval / TICK.as_secs_f64()).ceil() as u64;
    for n in [3, 4] {
        let during: Vec<(u64, f64)> = (sink.states.iter())
            .filter_map(|st| st.current.as_ref().filter(|c| c.n == n))
            .map(|c| (c.driver.generation, c.seconds))
            .collect();
        let generations = o.results.iter().find(|r| r.n == n).unwrap().generations;
        assert!(
            generations > 3 * per_save,
            "run n = {n}: {generations} generations, too few to see the interval"
        );
        assert_eq!(
            during[0].0, 1,
            "run n = {n}: its first generation handed over"
        );
        for w in during.windows(2) {
            let (dg, dt) = (w[1].0 - w[0].0, w[1].1 - w[0].1);
            assert!(
                dg == per_save && dt >= interval - 1e-9,
                "run n = {n}: states at generations {:?}: {dg} generations and {dt} s apart (every {per_save}, {interval} s)",
                during.iter().map(|d| d.0).collect::<Vec<_>>()
            );
        }
        assert!(
            during.last().unwrap().0 + per_save >= generations,
            "run n = {n}: the last state within the run is more than an interval before its end"
        );
    }
    // Each run's first generation is handed over.
    for n in [3, 4] {
        assert!(
            sink.states.iter().any(|st| st
                .current
                .as_ref()
                .is_some_and(|c| c.n == n && c.driver.generation == 1)),
            "run n = {n}: its first generation was not handed over"
        );
    }
    let last = sink.states.last().unwrap();
    assert_eq!(last.completed.len(), 2);
    assert!(last.current.is_none());
}

#[test]
fn a_stop_hands_over_the_last_whole_generation_and_a_resume_ends_as_an_uninterrupted_sweep() {
    // Cost runs the GA; accuracy the local search: its first step is the
    // construction (200 of 400 evaluations), its last 30% of the budget
    // (from 280) the pattern search: 250 stops in the moves, 330 and 730
    // in the pattern search.
    for (objective, stops) in [
        (Objective::Cost, &[150, 530][..]),
        (Objective::Accuracy, &[250, 330, 730][..]),
    ] {
        stop_and_resume(objective, stops);
    }
}

/// Stops at the `at`th stop question: between the steps of a search over
/// candidates and before each bound check.
struct Countdown {
    asked: usize,
    at: usize,
}

impl Hooks for Countdown {
    fn stop(&mut self, _: u64) -> bool {
        self.asked += 1;
        self.asked >= self.at
    }
}

/// A `--target` sweep over candidates brackets n and checks bounds
/// between its runs: stopped at several points (in a check, in a run's
/// search) and resumed from the last state handed over, it ends as an
/// uninterrupted one (its rows, placements and checks).
#[test]
fn a_bracketing_sweep_stopped_and_resumed_ends_as_an_uninterrupted_one() {
    let (s, cfg) = over_candidates(Objective::Projected, Some(0.6));
    let cfg = SweepConfig {
        landmarks: (2..=9).collect(),
        modes: vec![PlacementMode::Border],
        ..cfg
    };
    let whole = uninterrupted(&s, cfg.clone());
    let t = whole.target.as_ref().unwrap();
    assert!(t.fewest.is_some() && !t.bound_checks.is_empty(), "{t:?}");
    let mut stops = 0;
    for at in [1, 2, 5, 20, 80] {
        let what = format!("stop at question {at}");
        let mut sink = common::Keep::default();
        let mut hooks = Countdown { asked: 0, at };
        let o = fresh_with(&s, cfg.clone(), &mut hooks, &mut sink);
        if !o.interrupted {
            break;
        }
        stops += 1;
        let state = sink.states.last().unwrap().clone();
        assert!(
            state.current.is_none(),
            "{what}: a run over candidates kept"
        );
        let resumed = sweep::run(
            state,
            BackendChoice::Cpu,
            None,
            &mut watch(u64::MAX),
            &mut common::Keep::default(),
        )
        .unwrap();
        assert_eq!(
            strip(resumed.results),
            strip(whole.results.clone()),
            "{what}"
        );
        assert_eq!(resumed.target, whole.target, "{what}");
    }
    assert!(stops >= 4, "only {stops} stops");
}

/// [`scene`] and [`config`] for the search over candidates.
fn over_candidates(objective: Objective, target: Option<f64>) -> (Scene, SweepConfig) {
    let s = scene();
    let cfg = SweepConfig {
        objective,
        target,
        search: locspace::optimize::Search::Lattice,
        ..config(&s)
    };
    (s, cfg)
}

fn stop_and_resume(objective: Objective, stops: &[u64]) {
    let s = scene();
    let cfg = SweepConfig {
        objective,
        ..config(&s)
    };
    stop_and_resume_with(cfg, stops);
}

fn stop_and_resume_with(cfg: SweepConfig, stops: &[u64]) {
    let s = scene();
    let whole = uninterrupted(&s, cfg.clone());
    // Stops in the middle of the first and of the second run.
    for &stop_at in stops {
        let mut sink = common::Keep::default();
        let mut hooks = watch(stop_at);
        let o = fresh_with(&s, cfg.clone(), &mut hooks, &mut sink);
        assert!(o.interrupted, "stop at {stop_at}");
        let last = sink.states.last().unwrap().clone();
        let current = last.current.as_ref().expect("a run in progress");
        assert_eq!(
            current.driver.generation, hooks.last_generation,
            "stop at {stop_at}: the state handed over is not the last whole generation"
        );
        assert_resumes_to(last, &whole, &format!("stop at {stop_at}"));
    }
}

#[test]
fn the_sweep_runs_the_search_chosen_for_its_objective() {
    use locspace::optimize::{DriverMethod, DriverParams};
    let s = scene();
    for (objective, search) in [
        (Objective::Accuracy, DriverMethod::Ils),
        (Objective::Cost, DriverMethod::Genetic),
        (Objective::Volume, DriverMethod::Genetic),
    ] {
        let cfg = SweepConfig {
            objective,
            landmarks: vec![3],
            budget: 120,
            ..config(&s)
        };
        let mut sink = common::Keep::default();
        sweep::run(
            sweep::new_state(&s, cfg),
            BackendChoice::Cpu,
            None,
            &mut watch(u64::MAX),
            &mut sink,
        )
        .unwrap();
        let run = sink
            .states
            .iter()
            .find_map(|st| st.current.as_ref())
            .expect("a run in progress was handed over");
        assert_eq!(run.driver.params.method, search, "{}", objective.name());
        assert_eq!(run.driver.params, DriverParams::for_objective(objective));
    }
}

/// Stops once `stop_at` evaluations of this invocation are spent.
struct Stopper {
    stop_at: u64,
}

impl Hooks for Stopper {
    fn stop(&mut self, spent: u64) -> bool {
        spent >= self.stop_at
    }
}

/// The first run's construction (cost: the GA's greedy first member, a
/// quarter of the budget; accuracy: the local search's, half of it) and
/// the second run's, each stopped between two of its chunks: the state
/// handed over holds the construction's progress, and a sweep resumed from
/// it ends as an uninterrupted one.
#[test]
fn a_stop_within_a_construction_keeps_its_progress_and_a_resume_ends_as_an_uninterrupted_sweep() {
    // Cost: 33 candidates a landmark in run 1 (evaluations 0..99), 25 in
    // run 2 (400..500); accuracy: 66 a landmark in run 1 (0..198), 50 in
    // run 2 (400..600), sampled then refined.
    for (objective, stops) in [
        (Objective::Cost, &[40, 440, 460][..]),
        (Objective::Accuracy, &[60, 100, 150, 470, 560][..]),
    ] {
        let s = scene();
        let cfg = SweepConfig {
            objective,
            ..config(&s)
        };
        let whole = uninterrupted(&s, cfg.clone());
        for &stop_at in stops {
            let what = format!("{}, stop at {stop_at}", objective.name());
            let mut sink = common::Keep::default();
            let o = fresh_with(&s, cfg.clone(), &mut Stopper { stop_at }, &mut sink);
            assert!(o.interrupted, "{what}");
            let last = sink.states.last().expect("a state").clone();
            let cur = last.current.as_ref().expect("a run in progress");
            assert_eq!(
                cur.driver.generation, 0,
                "{what}: not in the first generation"
            );
            let b = cur
                .driver
                .building
                .as_ref()
                .expect("the construction's progress");
            let before: u64 = last.completed.iter().map(|r| r.evaluations).sum();
            assert!(
                b.spent > 0 && before + b.spent >= stop_at,
                "{what}: {} evaluations of the construction saved after {before}",
                b.spent
            );
            assert_resumes_to(last.clone(), &whole, &what);
        }
    }
}

/// A sweep stopped again and again, a few chunks after each resume, still
/// finishes (every stop keeps the work done, the first run's construction
/// included) and ends as an uninterrupted one.
#[test]
fn a_sweep_stopped_every_few_chunks_still_finishes_as_an_uninterrupted_one() {
    for objective in [Objective::Accuracy, Objective::Cost] {
        let s = scene();
        let cfg = SweepConfig {
            objective,
            budget: 1200,
            ..config(&s)
        };
        let whole = uninterrupted(&s, cfg.clone());
        let mut sink = common::Keep::default();
        let mut o = fresh_with(&s, cfg.clone(), &mut Stopper { stop_at: 100 }, &mut sink);
        let mut resumes = 0;
        while o.interrupted {
            resumes += 1;
            assert!(
                resumes <= 40,
                "{}: not finished after {resumes} resumes (the work of each stop is lost)",
                objective.name()
            );
            let last = sink.states.last().expect("a state to resume from").clone();
            sink = common::Keep::default();
            o = sweep::run(
                last,
                BackendChoice::Cpu,
                None,
                &mut Stopper { stop_at: 100 },
                &mut sink,
            )
            .unwrap();
        }
        assert!(resumes >= 10, "{}: {resumes} resumes", objective.name());
        assert_eq!(
            strip(o.results),
            strip(whole.results.clone()),
            "{}",
            objective.name()
        );
    }
}

/// A fresh sweep hands over its state before its first run, so that a
/// folder interrupted in the first construction has a state to resume
/// from.
#[test]
fn a_fresh_sweep_hands_over_its_state_before_its_first_run() {
    let s = scene();
    let mut sink = common::Keep::default();
    let o = fresh(&s, &mut Stopper { stop_at: 1 }, &mut sink);
    assert!(o.interrupted);
    let first = sink.states.first().expect("a state before the first run");
    assert!(first.completed.is_empty() && first.current.is_none());
}

/// Its clock passes the checkpoint interval once, inside the first run's
/// construction: the construction is then handed over at its next chunk
/// boundary, without a stop.
struct Slow {
    slept: bool,
    clock: Duration,
}

impl Hooks for Slow {
    fn stop(&mut self, spent: u64) -> bool {
        if !self.slept && spent > 0 {
            self.slept = true;
            self.clock += sweep::CHECKPOINT_INTERVAL;
        }
        false
    }
    fn now(&self) -> Duration {
        self.clock
    }
}

#[test]
fn a_long_construction_is_handed_over_at_the_checkpoint_interval() {
    let s = scene();
    let cfg = SweepConfig {
        objective: Objective::Accuracy,
        ..config(&s)
    };
    let mut sink = common::Keep::default();
    let o = fresh_with(
        &s,
        cfg.clone(),
        &mut Slow {
            slept: false,
            clock: Duration::ZERO,
        },
        &mut sink,
    );
    assert!(!o.interrupted);
    let during = sink
        .states
        .iter()
        .find(|st| {
            st.current
                .as_ref()
                .is_some_and(|c| c.driver.building.is_some())
        })
        .expect("the construction's progress was handed over")
        .clone();
    let whole = uninterrupted(&s, cfg);
    assert_eq!(strip(o.results), strip(whole.results.clone()));
    assert_resumes_to(during, &whole, "resumed during the construction");
}

/// Asks to stop at its `stop_at`-th question after the first run finished,
/// and notes what the sweep had spent at each of those questions.
struct InSecondRun {
    finished: usize,
    asked: Vec<u64>,
    stop_at: usize,
}

fn in_second_run(stop_at: usize) -> InSecondRun {
    InSecondRun {
        finished: 0,
        asked: Vec::new(),
        stop_at,
    }
}

impl Hooks for InSecondRun {
    fn progress(&mut self, p: &Progress) {
        self.finished += p.finished as usize;
    }
    fn stop(&mut self, spent: u64) -> bool {
        if self.finished != 1 {
            return false;
        }
        self.asked.push(spent);
        self.asked.len() == self.stop_at
    }
}

/// A stop within the search over candidates takes effect between its
/// steps, not when it ends: nothing of that run is kept (no run in progress
/// is handed over), and a sweep resumed from the state handed over ends as
/// an uninterrupted one (the search is deterministic from its warm start).
#[test]
fn a_stop_within_the_search_over_candidates_drops_it_and_a_resume_ends_as_an_uninterrupted_sweep() {
    for objective in [Objective::Projected, Objective::Volume] {
        let (s, cfg) = over_candidates(objective, None);
        let mut all = in_second_run(usize::MAX);
        let whole = fresh_with(&s, cfg.clone(), &mut all, &mut common::Keep::default());
        // The second run's questions: its growth, swaps, destroy and repair.
        let asked_in_search = all.asked.len();
        assert!(asked_in_search >= 3, "{objective:?}: {:?}", all.asked);
        // The first question is its growth's first step; the last among
        // its rounds of destroy and repair.
        for stop_at in [1, asked_in_search / 2, asked_in_search] {
            let what = format!("{objective:?}, question {stop_at}");
            let mut hooks = in_second_run(stop_at);
            let mut sink = common::Keep::default();
            let o = fresh_with(&s, cfg.clone(), &mut hooks, &mut sink);
            assert!(o.interrupted, "{what}");
            assert_eq!(o.results.len(), 1, "{what}: only the first run");
            let last = sink.states.last().unwrap().clone();
            assert!(last.current.is_none(), "{what}: no run in progress");
            assert_eq!(last.completed.len(), 1, "{what}");
            assert_resumes_to(last, &whole, &what);
        }
    }
}
