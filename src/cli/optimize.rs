//! `locspace-gpu optimize`: landmark placement (a greedy start, then a local
//! search or a genetic algorithm), one run per number of landmarks and
//! placement mode. Parses and checks flags, shows progress, turns Ctrl-C
//! into a clean stop; the work is in `locspace::optimize`.

use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use locspace::Error;
use locspace::fmt::{or_dash, percent};
use locspace::optimize::Objective;
use locspace::optimize::Search;
use locspace::optimize::score::evaluator::RouteSpec;
use locspace::optimize::sweep::SweepState;
use locspace::optimize::sweep::{self, Hooks, Progress, SweepConfig};
use locspace::output::markers::check_formats;
use locspace::output::sweep::{BestExtras, STATE_FILE, SweepFolder};
use locspace::route::Route;
use locspace::scene::PlacementMode;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use summary::{bound_table, state_range, target_line};

mod summary;

#[derive(Args)]
pub struct OptimizeArgs {
    #[command(flatten)]
    pub scene: super::SceneArgs,
    #[command(flatten)]
    pub backend: super::BackendArgs,
    #[command(flatten)]
    pub sweep: SweepArgs,
    #[command(flatten)]
    pub out: super::OutArgs,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Continue the sweep saved in DIR (scene and settings come from DIR/state.json; results go to DIR).
    #[arg(long, value_name = "DIR", conflicts_with_all = resume_conflicts())]
    pub resume: Option<PathBuf>,
    /// Start over in an output folder that holds an earlier sweep (its files are removed).
    #[arg(long, conflicts_with = "resume")]
    pub force: bool,
    #[command(flatten)]
    pub markers: super::stack::MarkerArgs,
    /// Also write best_nNN_PLACEMENT.html for every best placement: the page of build --html.
    #[arg(long)]
    pub html: bool,
    /// Testing aid: stop as Ctrl-C would once this many evaluations are done in this invocation.
    #[arg(long, hide = true)]
    pub stop_after: Option<u64>,
}

/// What `--resume` refuses beside it: every flag of the scene
/// (`SceneArgs`), of the sweep's settings (`SweepArgs`) and of the output
/// folder (`OutArgs`), read from their definitions, so that a flag added to
/// one of them is refused with `--resume` without being named here (and a
/// refusal names the flag given).
fn resume_conflicts() -> Vec<clap::Id> {
    let cmd = clap::Command::new("resume");
    let cmd =
        super::OutArgs::augment_args(SweepArgs::augment_args(super::SceneArgs::augment_args(cmd)));
    cmd.get_arguments().map(|a| a.get_id().clone()).collect()
}

/// The settings of a sweep ([`SweepConfig`]); their defaults are the
/// library's ([`SweepConfig::default`]; placement and d_lim the scene's,
/// [`SweepConfig::for_scene`]).
#[derive(Args)]
pub struct SweepArgs {
    /// Numbers of landmarks: one number (8) or an inclusive range (2..20); one run each. With --existing, the markers added (0 allowed: the installed ones alone).
    #[arg(long, default_value_t = range_text(&sweep::DEFAULT_LANDMARKS))]
    pub landmarks: String,
    /// Where landmarks may go: anywhere in W, only on its boundary, or both compared (default: the scene's [optimize] placement).
    #[arg(long, value_parser = super::named::<PlacementMode>(PlacementMode::names()))]
    pub placement: Option<PlacementMode>,
    /// What to maximise (each times the spacing factor K): accuracy (the volume where two landmarks in view subtend 30..150 degrees: spread markers that give a fix), the paper's cost C = K * volume / components, a measure, roi (the scene's [[roi]] regions) or route (--route).
    #[arg(long, value_parser = super::named::<Objective>(Objective::names()), default_value_t = SweepConfig::default().objective)]
    pub objective: Objective,
    /// Seed of the search: same seed and backend, same result.
    #[arg(long, default_value_t = SweepConfig::default().seed, value_parser = super::whole::<u64>)]
    pub seed: u64,
    /// Evaluations per run (per n and placement).
    #[arg(long, default_value_t = sweep::DEFAULT_BUDGET, value_parser = super::whole::<u64>)]
    pub budget: u64,
    /// Population size (at least 2): the genetic algorithm's (objectives other than accuracy); for the default objective's local search (accuracy), how many of the best distinct placements it reached are kept, from which the re-ranking on the scene's grid takes up to 8.
    #[arg(long, default_value_t = sweep::DEFAULT_POPULATION, value_parser = super::whole::<usize>)]
    pub population: usize,
    /// Cells along the longer side during the search (the results are judged on the scene's grid); a value at or above the scene's searches on the scene's grid. Default: the grid follows the site, cells of 0.4 (metres on a map), or 128 cells along the longer side where that is finer.
    #[arg(long, value_parser = super::whole::<u32>)]
    pub search_resolution: Option<u32>,
    /// A route the robot drives (CSV x,y,theta_deg, as check-route reads it): what --objective route scores, and every result reports its check-route fraction.
    #[arg(long, value_name = "ROUTE.csv")]
    pub route: Option<PathBuf>,
    /// The fewest landmarks that reach this value of the objective (e.g. --objective projected --target 0.9): n is bracketed within --landmarks (doubled from its start until one reaches it, then bisected; with the search over candidates each n first checked against their bound, which rules it out without a search when below), each run warm-started from the returned placement of the largest n run below it; exit 4 when none does.
    #[arg(long, value_parser = super::finite, allow_hyphen_values = true)]
    pub target: Option<f64>,
    /// The search of each run: lattice (exact gains over candidate markers along the walls, or on a lattice inside, to a local optimum on the search grid, then moves among the candidates on the scene's grid; the placement returned lies on them, with a bound on what any n of them score), sampled (a greedy start, then the local search or the GA, with --budget evaluations), or auto (lattice for every objective but cost and accuracy, measured slower there).
    #[arg(long, value_parser = super::named::<Search>(Search::names()), default_value_t = SweepConfig::default().search)]
    pub search: Search,
    /// Spacing of the candidate markers of --search lattice along the walls (plus every corner), in scene units: those the bound covers and the returned placement lies on (default: the scene's cell size). The search itself runs over candidates no closer than the search grid's cell, and the inside lattice has that spacing.
    #[arg(long, value_parser = super::finite)]
    pub candidate_spacing: Option<f64>,
    /// Markers already installed (a landmarks file: x,y and any marker columns, such as a markers.csv that build or optimize wrote): kept exactly where they are and as they face, counted in every value; the search adds markers around them (each at least d_lim from every marker) and --landmarks counts those added. The file's markers win over the scene's own [[landmarks]], which play no part.
    #[arg(long, value_name = "FILE.csv", conflicts_with = "landmarks_file")]
    pub existing: Option<PathBuf>,
}

/// "2..20", as `--landmarks` is written.
fn range_text(r: &std::ops::RangeInclusive<usize>) -> String {
    format!("{}..{}", r.start(), r.end())
}

/// Parses "8", "2..20" or "2..=20" (inclusive); 0 only when `added`
/// (`--existing`: the markers added to those installed).
pub fn parse_landmarks(s: &str, added: bool) -> Result<Vec<usize>, Error> {
    let least = added as usize ^ 1;
    let bad = |why: &str| {
        Error::parameter(
            "landmarks",
            format!("{s:?}"),
            format!(
                "{why}; give a number (8) or an inclusive range low..high (2..20) with {least} <= low <= high"
            ),
        )
    };
    let num = |t: &str| -> Result<usize, Error> {
        t.trim()
            .parse::<usize>()
            .map_err(|_| bad(&format!("{:?} is not a whole number", t.trim())))
    };
    let (lo, hi) = match s.split_once("..") {
        None => {
            let n = num(s)?;
            (n, n)
        }
        Some((a, b)) => {
            let b = b.strip_prefix('=').unwrap_or(b);
            if a.trim().is_empty() || b.trim().is_empty() {
                return Err(bad("the range is empty (both ends are needed)"));
            }
            (num(a)?, num(b)?)
        }
    };
    if hi < lo {
        return Err(bad(&format!("the range is reversed ({lo} > {hi})")));
    }
    if lo == 0 && !added {
        return Err(bad(
            "0 landmarks cannot be placed (0 added is a run with --existing)",
        ));
    }
    Ok((lo..=hi).collect())
}

struct CliHooks {
    quiet: bool,
    terminal: bool,
    bar: Option<ProgressBar>,
    run: usize,
    last_tenth: u64,
    stop: Arc<AtomicBool>,
    stop_after: Option<u64>,
    /// Whether a stop was seen (the testing aid's `stopping` pause once).
    stopping: bool,
    /// Whether the sweep asked to stop yet (the `started` pause once).
    started: bool,
}

impl Hooks for CliHooks {
    fn progress(&mut self, p: &Progress) {
        if self.quiet {
            return;
        }
        let msg = format!(
            "run {}/{} n={} {} gen {} best {:.4} {:.0} evals/s",
            p.run + 1,
            p.runs,
            p.n,
            p.placement.name(),
            p.generation,
            p.best,
            p.evals_per_second
        );
        if self.terminal {
            if self.bar.is_none() || self.run != p.run {
                if let Some(b) = self.bar.take() {
                    b.finish();
                }
                let b = ProgressBar::new(p.budget);
                b.set_style(
                    ProgressStyle::with_template("{bar:30} {pos}/{len} {msg} [{elapsed}]")
                        .expect("valid template"),
                );
                self.bar = Some(b);
                self.run = p.run;
            }
            let b = self.bar.as_ref().expect("bar");
            b.set_position(p.evaluations);
            b.set_message(msg);
            if p.finished {
                b.finish();
                self.bar = None;
            }
        } else {
            // Plain lines: at each tenth of a run's budget and at its end.
            let tenth = p.evaluations * 10 / p.budget.max(1);
            if self.run != p.run {
                self.run = p.run;
                self.last_tenth = 0;
            }
            if tenth > self.last_tenth || p.finished {
                self.last_tenth = tenth;
                errln!("{msg} ({}/{} evaluations)", p.evaluations, p.budget);
            }
        }
    }

    fn stop(&mut self, evaluations: u64) -> bool {
        if !self.started {
            self.started = true;
            super::test_pause::at("started");
        }
        let stop =
            self.stop.load(Ordering::SeqCst) || self.stop_after.is_some_and(|s| evaluations >= s);
        if stop && !self.stopping {
            self.stopping = true;
            super::test_pause::at("stopping");
        }
        stop
    }
}

/// The state to run, the folder it goes to, fresh or resumed, the
/// spacing line of the summary, and whether the scene is a map's (its
/// units metres).
fn prepare(
    a: &OptimizeArgs,
    extras: &BestExtras,
) -> Result<(SweepState, SweepFolder, String, bool)> {
    if let Some(dir) = &a.resume {
        let (folder, state) = SweepFolder::resume(dir).map_err(|e| with_hint(e, dir, true))?;
        let scene = locspace::scene::parse_scene(
            &state.scene_toml,
            &state.scene_origin,
            &Default::default(),
        )?;
        check_formats(&scene, &extras.markers)?;
        let from = if scene.optimize.min_distance.is_some() {
            "the saved scene's [optimize] min_distance"
        } else {
            DEFAULT_SPACING
        };
        let mut line = format!(
            "{}\n{}",
            spacing_line(state.config.d_lim, from),
            component_line(&scene)
        );
        if let Some(f) = &state.config.existing {
            line = format!("{}\n{line}", existing_line(scene.landmarks.len(), f));
        }
        let metres = scene.map.is_some();
        return Ok((state, folder, line, metres));
    }
    let scene = a.scene.load()?;
    let w = &a.sweep;
    let (scene, existing_line) = match &w.existing {
        Some(f) => with_existing(scene, f)?,
        None => (scene, None),
    };
    // Before any search: a format that cannot hold W's positions.
    check_formats(&scene, &extras.markers)?;
    let from = if a.scene.min_distance.is_some() {
        "--min-distance"
    } else if scene.optimize.min_distance.is_some() {
        "the scene's [optimize] min_distance"
    } else {
        DEFAULT_SPACING
    };
    let defaults = SweepConfig::for_scene(&scene);
    let config = SweepConfig {
        landmarks: parse_landmarks(&w.landmarks, w.existing.is_some())?,
        modes: match w.placement {
            Some(p) => p.modes().to_vec(),
            None => defaults.modes.clone(),
        },
        objective: w.objective,
        seed: w.seed,
        budget: w.budget,
        population: w.population,
        search_resolution: w.search_resolution.or(defaults.search_resolution),
        target: w.target,
        route: match &w.route {
            Some(p) => Some(RouteSpec::of(&Route::load(p, &scene)?)),
            None => None,
        },
        search: w.search,
        candidate_spacing: w.candidate_spacing,
        existing: w.existing.as_ref().map(|f| f.display().to_string()),
        ..defaults
    };
    sweep::validate(&scene, &config)?;
    for line in sweep::existing_notes(&scene, &config) {
        errln!("{line}");
    }
    let out = a.out.dir("optimize", &a.scene);
    let folder = SweepFolder::fresh(&out, a.force).map_err(|e| with_hint(e, &out, false))?;
    let mut lines = format!(
        "{}\n{}",
        spacing_line(config.d_lim, from),
        component_line(&scene)
    );
    if let Some(e) = existing_line {
        lines = format!("{e}\n{lines}");
    }
    let metres = scene.map.is_some();
    Ok((sweep::new_state(&scene, config), folder, lines, metres))
}

/// `scene` with the markers of `--existing FILE` as its landmarks (read as
/// `--landmarks-file` reads them: a bad file is refused naming its line
/// and field), and the summary's line on them; says on stderr when they
/// replace the scene's own landmarks, and warns of markers that do not
/// face the room.
fn with_existing(
    scene: locspace::Scene,
    file: &std::path::Path,
) -> Result<(locspace::Scene, Option<String>)> {
    let own = scene.landmarks.len();
    let with = scene.with_landmarks_file(file)?;
    if own > 0 {
        errln!(
            "note: --existing {} replaces the {own} [[landmarks]] of {}: the file's markers are the ones installed, the scene's play no part",
            file.display(),
            scene.origin
        );
    }
    for w in with.marker_warnings() {
        errln!("warning: {}: {w}", file.display());
    }
    let line = existing_line(with.landmarks.len(), &file.display().to_string());
    Ok((with, Some(line)))
}

/// The summary's line on the markers already installed.
fn existing_line(count: usize, file: &str) -> String {
    format!(
        "existing    {count} marker{} already installed ({file}) kept where they are; n counts the markers added",
        if count == 1 { "" } else { "s" }
    )
}

/// Where the default d_lim comes from, in the summary.
const DEFAULT_SPACING: &str = "default: 2% of the workspace diagonal";

/// The summary's line on the spacing every placement keeps.
fn spacing_line(d_lim: Option<f64>, from: &str) -> String {
    match d_lim {
        Some(d) => format!(
            "spacing     landmarks at least {} apart (d_lim; {from})",
            locspace::fmt::short(d)
        ),
        None => "spacing     none: the saved sweep sets no d_lim, landmarks may coincide".into(),
    }
}

/// The summary's line on the smallest component C counts.
fn component_line(scene: &locspace::Scene) -> String {
    let from = match (&scene.optimize.min_component, &scene.robot) {
        (Some(_), _) => "--min-component or the scene's [optimize] min_component".to_string(),
        (None, Some(r)) if r.radius > 0.0 => format!(
            "default: the robot's footprint pi r^2 (r = {}) times one layer",
            locspace::fmt::short(r.radius)
        ),
        _ => "default: 0.1% of area(W) x 2pi".to_string(),
    };
    format!(
        "components  C counts those of at least {} units^2 rad (min_component; {from})",
        locspace::fmt::short(locspace::measures::min_component(scene))
    )
}

/// A folder refusal, with what gets past it: for `--resume` (which names
/// its folder, so no other `--out` can help) waiting for the other run.
fn with_hint(e: Error, dir: &std::path::Path, resuming: bool) -> anyhow::Error {
    let hint = match &e {
        Error::Folder {
            problem: locspace::FolderProblem::HoldsSweep,
            ..
        } => format!(
            "cannot start a fresh sweep there (continue the earlier one with --resume {}, start over with --force, or choose another --out)",
            dir.display()
        ),
        Error::Folder {
            problem: locspace::FolderProblem::HoldsSweepFiles,
            ..
        } => "cannot start a fresh sweep there (start over with --force, which removes those files, or choose another --out)".to_string(),
        Error::Folder { .. } if resuming => format!(
            "cannot resume the sweep in it now (another run is using it: wait for that run to end, or stop it, then --resume {} again)",
            dir.display()
        ),
        Error::Folder { .. } => "cannot use the output folder (choose another --out)".to_string(),
        _ => return e.into(),
    };
    anyhow::Error::new(e).context(hint)
}

pub fn run(a: OptimizeArgs) -> Result<i32> {
    let extras = BestExtras {
        html: a.html,
        markers: a.markers.formats()?,
    };
    let (state, folder, spacing, metres) = prepare(&a, &extras)?;
    let mut folder = folder.with_extras(extras);
    let out = folder.dir.clone();
    if !a.quiet {
        outln!("{spacing}");
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let (stop, dir, quiet) = (stop.clone(), out.clone(), a.quiet);
        super::signal::on_interrupt(move || {
            if stop.swap(true, Ordering::SeqCst) {
                // A second Ctrl-C leaves at once, saying what it leaves.
                errln!("{}", left_at_once(&dir));
                std::process::exit(super::signal::INTERRUPTED);
            }
            if !quiet {
                errln!("stopping: saving the sweep's state (Ctrl-C again to leave at once)");
            }
        });
    }
    let mut hooks = CliHooks {
        quiet: a.quiet,
        terminal: std::io::stderr().is_terminal(),
        bar: None,
        run: usize::MAX,
        last_tenth: 0,
        stop,
        stop_after: a.stop_after,
        stopping: false,
        started: false,
    };
    let outcome = sweep::run(
        state,
        a.backend.backend,
        a.backend.adapter_name().as_deref(),
        &mut hooks,
        &mut folder,
    )?;
    if let Some(b) = hooks.bar.take() {
        b.finish_and_clear();
    }
    for n in &outcome.notices {
        errln!("{n}");
    }
    print_summary(&outcome, &out, a.quiet, metres);
    if outcome.interrupted {
        errln!(
            "{}",
            interrupted_lines(&out, &outcome.results, outcome.stopped)
        );
        return Ok(super::signal::INTERRUPTED);
    }
    match &outcome.target {
        Some(t) if t.fewest.is_none() => {
            if a.quiet {
                errln!(
                    "{}",
                    target_line(t, &state_range(&outcome.results), &outcome.results, metres)
                );
            }
            Ok(4)
        }
        _ => Ok(0),
    }
}

/// The table of the runs, the lattice lines, where the results went and
/// the target's line (nothing with --quiet).
fn print_summary(outcome: &sweep::Outcome, out: &std::path::Path, quiet: bool, metres: bool) {
    if !quiet {
        // With markers already installed, n is the markers added.
        let installed = outcome.results.iter().map(|r| r.existing).max();
        if let Some(e) = installed.filter(|&e| e > 0) {
            outln!(
                "installed   {e} markers in every placement below, the first of its markers.csv (status existing); n: the markers added (status new)"
            );
        }
        outln!(
            "{:>3} {:<7} {:>10} {:>8} {:>9} {:>10} {:>8} {:>6} {:>7}",
            "n",
            "placing",
            "cost",
            "volume%",
            "comp/all",
            "projected%",
            "secure%",
            "evals",
            "seconds"
        );
        for r in &outcome.results {
            let m = &r.measures.measures;
            let count = |c: Option<usize>| or_dash(c, |c| c.to_string());
            outln!(
                "{:>3} {:<7} {:>10} {:>8.2} {:>9} {:>10} {:>8} {:>6} {:>7.1}{}",
                r.n,
                r.placement.name(),
                or_dash(m.cost, |c| format!("{c:.4}")),
                100.0 * m.volume_fraction,
                format!("{}/{}", count(m.components_counted), count(m.components)),
                percent(m.projected_area_fraction, 2),
                percent(m.secure_area_fraction, 2),
                r.evaluations,
                r.seconds,
                if r.interrupted { "  (interrupted)" } else { "" }
            );
        }
        let (checks, x) = match &outcome.target {
            Some(t) => (&t.bound_checks[..], Some(t.value)),
            None => (&[][..], None),
        };
        if let Some(table) = bound_table(&outcome.results, checks, x, metres) {
            outln!("{table}");
        }
        outln!(
            "backend {}; wrote results to {}",
            outcome.backend,
            out.display()
        );
    }
    if let Some(t) = &outcome.target
        && !quiet
    {
        outln!(
            "{}",
            target_line(t, &state_range(&outcome.results), &outcome.results, metres)
        );
    }
}

/// "n = 4 inside".
fn run_name(n: usize, placement: PlacementMode) -> String {
    format!("n = {n} {}", placement.name())
}

/// What an interrupted sweep left in `dir`, from what is there: the runs
/// finished, the interrupted run's placement so far (if it had one;
/// `stopped`: the run under way), and how to continue (only when the state
/// to continue from exists).
fn interrupted_lines(
    dir: &std::path::Path,
    results: &[locspace::optimize::sweep::RunResult],
    stopped: Option<(usize, PlacementMode)>,
) -> String {
    let d = dir.display();
    let finished: Vec<String> = results
        .iter()
        .filter(|r| !r.interrupted)
        .map(|r| run_name(r.n, r.placement))
        .collect();
    let mut lines = vec![if finished.is_empty() {
        "interrupted before any run finished".to_string()
    } else {
        format!(
            "interrupted; finished and written to {d} (a best_* scene and picture each, rows of results.csv): {}",
            finished.join(", ")
        )
    }];
    let partial = results.iter().find(|r| r.interrupted);
    match (partial, stopped) {
        (Some(r), _) if dir.join(&r.scene_file).is_file() => lines.push(format!(
            "the interrupted run ({}): its best placement so far is in {} (marked interrupted)",
            run_name(r.n, r.placement),
            dir.join(&r.scene_file).display()
        )),
        (_, Some((n, m))) => {
            // Its progress is saved when the state holds it as the run in
            // progress; a run stopped in its search over candidates keeps
            // nothing, and --resume starts it again.
            let saved = locspace::output::sweep::load_state(dir)
                .ok()
                .map(|st| st.current.is_some_and(|c| c.n == n && c.placement == m));
            lines.push(format!(
                "the interrupted run ({}) had no placement yet: no file of it is written{}",
                run_name(n, m),
                match saved {
                    Some(true) => " (its progress is in the saved state)",
                    Some(false) => " (--resume starts it again)",
                    None => "",
                }
            ))
        }
        _ => {}
    }
    if dir.join(STATE_FILE).is_file() {
        lines.push(format!(
            "its state is saved in {}: continue with --resume {d}",
            dir.join(STATE_FILE).display()
        ));
    } else {
        lines.push(format!(
            "no state was saved in {d}: nothing to continue; start again (--force replaces the folder's files)"
        ));
    }
    lines.join("\n")
}

/// What a second Ctrl-C, leaving without waiting for the save, leaves in
/// `dir`: the files there as last written (each whole: written under a
/// temporary name and renamed), so the interrupted run's last steps may be
/// missing from them.
fn left_at_once(dir: &std::path::Path) -> String {
    let d = dir.display();
    let present: Vec<&str> = [STATE_FILE, "results.csv", "results.json"]
        .into_iter()
        .filter(|f| dir.join(f).is_file())
        .collect();
    let missing: Vec<&str> = [STATE_FILE, "results.csv", "results.json"]
        .into_iter()
        .filter(|f| !present.contains(f))
        .collect();
    let mut line = format!(
        "second Ctrl-C: left at once, without waiting for the save; in {d}, each file is as last written (whole), so the interrupted run's latest steps may be missing"
    );
    if !missing.is_empty() {
        line.push_str(&format!("; missing: {}", missing.join(", ")));
    }
    if present.contains(&STATE_FILE) {
        line.push_str(&format!(
            "; continue with --resume {d} (it rewrites results.csv and results.json)"
        ));
    } else {
        line.push_str("; nothing to continue from");
    }
    line
}
