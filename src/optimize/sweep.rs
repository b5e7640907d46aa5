//! A sweep: one GA run per (n, placement mode), with the search on a grid
//! that may be coarser than the scene's, the best placements re-evaluated on
//! the scene's grid with [`Engine::build`], and everything written to an
//! output folder: results.csv / results.json, a scene file and a picture per
//! best placement, occupancy.png and cost.png, and state.json.
//!
//! state.json is rewritten (atomically) after every generation; a sweep
//! resumed from it makes exactly the draws and scores the uninterrupted
//! sweep would have made, so it ends with the same placements.

use super::fitness::{Evaluator, Objective};
use super::ga::{Ga, GaState, check_settings};
use super::rng::Rng;
use super::space::{Mode, Space};
use crate::engine::{BackendChoice, Engine};
use crate::error::{Error, Result};
use crate::measures::Measures;
use crate::output::pictures::{LinePlot, Series, write_line_plots, write_placement_picture};
use crate::scene::{CellSpec, Scene, SceneOverrides, parse_scene};
use glam::DVec2;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What a sweep does.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepConfig {
    /// Numbers of landmarks, one run each.
    pub landmarks: Vec<usize>,
    pub modes: Vec<Mode>,
    pub objective: Objective,
    pub seed: u64,
    /// Evaluations per run.
    pub budget: u64,
    pub population: usize,
    /// Cells along the longer side during the search (`None`: the scene's).
    pub search_resolution: Option<u32>,
    /// d_lim of the cost.
    pub d_lim: Option<f64>,
}

/// Measures of a placement on one grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeasureRow {
    /// [nx, ny, layers].
    pub grid: [usize; 3],
    pub cost: f64,
    pub volume_fraction: f64,
    pub components: usize,
    pub projected_area_fraction: f64,
    pub secure_area_fraction: f64,
    pub triangulation_quality: Option<f64>,
    pub d_min: Option<f64>,
    pub k_factor: f64,
}

impl MeasureRow {
    fn new(engine: &Engine, m: &Measures) -> MeasureRow {
        let g = &engine.env.grid;
        MeasureRow {
            grid: [g.nx, g.ny, g.layers],
            cost: m.cost,
            volume_fraction: m.volume_fraction,
            components: m.components,
            projected_area_fraction: m.projected_area_fraction,
            secure_area_fraction: m.secure_area_fraction,
            triangulation_quality: m.triangulation_quality,
            d_min: m.d_min,
            k_factor: m.k_factor,
        }
    }
}

/// The outcome of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    pub n: usize,
    pub placement: Mode,
    pub objective: Objective,
    /// The best placement found.
    pub landmarks: Vec<[f64; 2]>,
    /// Objective value of the best placement on the search grid.
    pub search_value: f64,
    /// Measures on the scene's grid.
    pub measures: MeasureRow,
    /// Measures on the search grid when it differs from the scene's.
    pub search_measures: Option<MeasureRow>,
    pub evaluations: u64,
    pub generations: u64,
    pub footprints_computed: u64,
    pub seconds: f64,
    pub backend: String,
    /// True when the run was stopped before its budget was spent.
    pub interrupted: bool,
    pub scene_file: String,
    pub picture: String,
}

/// The run in progress.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurrentRun {
    pub n: usize,
    pub placement: Mode,
    pub ga: GaState,
    pub seconds: f64,
    pub footprints_computed: u64,
}

/// What state.json holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepState {
    pub version: u32,
    pub scene_origin: String,
    pub scene_toml: String,
    pub config: SweepConfig,
    pub completed: Vec<RunResult>,
    pub current: Option<CurrentRun>,
}

const STATE_VERSION: u32 = 1;

/// What the sweep reports while it runs.
#[derive(Clone, Debug)]
pub struct Progress {
    pub run: usize,
    pub runs: usize,
    pub n: usize,
    pub placement: Mode,
    pub generation: u64,
    pub evaluations: u64,
    pub budget: u64,
    pub best: f64,
    pub evals_per_second: f64,
    pub finished: bool,
}

/// The caller's side of a sweep: progress display and stop requests.
pub trait Hooks {
    fn progress(&mut self, _p: &Progress) {}
    /// Asked after every generation; true stops the sweep (state is saved).
    fn stop(&mut self, _evaluations_this_sweep: u64) -> bool {
        false
    }
}

/// How a sweep ended.
pub struct Outcome {
    pub results: Vec<RunResult>,
    pub interrupted: bool,
    pub files: Vec<PathBuf>,
    pub backend: String,
    pub notices: Vec<String>,
}

/// Writes a file atomically: a temporary file in the same folder, then a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = tmp_path(path);
    std::fs::write(&tmp, bytes)
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|source| Error::Io {
            path: path.to_path_buf(),
            action: "cannot write",
            source,
        })
}

/// A hidden temporary name beside `path` that keeps its extension (so that
/// image encoders still know the format).
fn tmp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".tmp-{}-{name}", std::process::id()))
}

/// Refuses a configuration that cannot run, before any work.
pub fn validate(scene: &Scene, c: &SweepConfig) -> Result<()> {
    if c.landmarks.is_empty() {
        return Err(Error::Usage("--landmarks: the range is empty".into()));
    }
    if c.modes.is_empty() {
        return Err(Error::Usage("--placement: no placement mode".into()));
    }
    for &n in &c.landmarks {
        check_settings(n, c.population, c.budget)?;
        crate::engine::check_landmark_count(n)?;
    }
    if let (Some(d), true) = (c.d_lim, c.modes.contains(&Mode::Border)) {
        let per = scene.workspace.perimeter();
        let cap = (per / d).floor() as usize;
        let n = *c.landmarks.iter().max().expect("non-empty");
        if n > cap {
            return Err(Error::Usage(format!(
                "--landmarks {n}: the border of {} is {per:.3} long and holds at most {cap} landmarks {d} apart (d_lim, from --min-distance or [optimize] min_distance); ask for at most {cap}, lower d_lim, or use --placement inside",
                scene.origin
            )));
        }
    }
    if let Some(r) = c.search_resolution
        && r == 0
    {
        return Err(Error::Usage(
            "--search-resolution 0: give at least 1 cell".into(),
        ));
    }
    Ok(())
}

/// Reads a sweep's saved state.
pub fn load_state(dir: &Path) -> Result<SweepState> {
    let path = dir.join("state.json");
    let text = std::fs::read_to_string(&path).map_err(|source| Error::Io {
        path: path.clone(),
        action: "cannot read saved optimiser state (was this folder written by `optimize`?)",
        source,
    })?;
    let st: SweepState = serde_json::from_str(&text).map_err(|e| Error::Parse {
        origin: path.display().to_string(),
        line: Some(e.line()),
        message: format!("not a saved optimiser state: {e}"),
    })?;
    if st.version != STATE_VERSION {
        return Err(Error::Usage(format!(
            "{}: state version {} is not the version {STATE_VERSION} this program writes",
            path.display(),
            st.version
        )));
    }
    Ok(st)
}

/// A fresh state for a scene and configuration.
pub fn new_state(scene: &Scene, config: SweepConfig) -> SweepState {
    SweepState {
        version: STATE_VERSION,
        scene_origin: scene.origin.clone(),
        scene_toml: scene.to_toml(),
        config,
        completed: Vec::new(),
        current: None,
    }
}

fn file_stem(n: usize, mode: Mode) -> String {
    format!("best_n{n:02}_{}", mode.name())
}

/// Runs (or continues) a sweep, writing into `dir`.
pub fn run(
    mut state: SweepState,
    dir: &Path,
    backend: BackendChoice,
    adapter: Option<&str>,
    hooks: &mut dyn Hooks,
) -> Result<Outcome> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        action: "cannot create output folder",
        source,
    })?;
    // Always work on the scene as saved, fresh or resumed: the same input.
    let scene = parse_scene(
        &state.scene_toml,
        &state.scene_origin,
        &SceneOverrides::default(),
    )?;
    let config = state.config.clone();
    validate(&scene, &config)?;
    let mut notices = Vec::new();
    let final_engine = Engine::new(&scene, backend, adapter)?;
    notices.extend(final_engine.notice.clone());
    let search_scene = match config.search_resolution {
        Some(r) if final_engine.env.grid.nx.max(final_engine.env.grid.ny) > r as usize => {
            let mut s = scene.clone();
            s.grid.cells = CellSpec::Resolution(r);
            Some(s)
        }
        _ => None,
    };
    let search_engine = match &search_scene {
        Some(s) => Some(Engine::new(s, backend, adapter)?),
        None => None,
    };
    let engine = search_engine.as_ref().unwrap_or(&final_engine);
    let backend_name = engine.backend_name().to_string();
    let mut ev = Evaluator::new(engine, config.objective, config.d_lim);

    let mut jobs: Vec<(usize, Mode)> = Vec::new();
    for &n in &config.landmarks {
        for &m in &config.modes {
            jobs.push((n, m));
        }
    }
    let runs = jobs.len();
    let mut interrupted = false;
    let mut spent_here = 0u64;
    let mut partial: Option<RunResult> = None;
    for (ri, &(n, mode)) in jobs.iter().enumerate() {
        if state
            .completed
            .iter()
            .any(|r| r.n == n && r.placement == mode)
        {
            continue;
        }
        let space = Space::new(&scene, mode);
        let (mut ga, mut seconds, mut fps0) = match state.current.take() {
            Some(c) if c.n == n && c.placement == mode => (
                Ga::resume(&space, c.ga, &mut ev)?,
                c.seconds,
                c.footprints_computed,
            ),
            _ => {
                let rng = Rng::derive(config.seed, n as u64, mode as u64);
                (
                    Ga::new(&space, n, config.population, config.budget, rng)?,
                    0.0,
                    0,
                )
            }
        };
        let fp_start = ev.footprints_computed;
        let t0 = Instant::now();
        let mut last = Instant::now();
        let mut evals_since = 0u64;
        while !ga.done() {
            let spent = ga.step(&mut ev)?;
            spent_here += spent;
            evals_since += spent;
            let now = Instant::now();
            let rate = evals_since as f64 / (now - last).as_secs_f64().max(1e-9);
            if (now - last).as_secs_f64() > 1.0 {
                last = now;
                evals_since = 0;
            }
            state.current = Some(CurrentRun {
                n,
                placement: mode,
                ga: ga.state.clone(),
                seconds: seconds + t0.elapsed().as_secs_f64(),
                footprints_computed: fps0 + ev.footprints_computed - fp_start,
            });
            write_atomic(
                &dir.join("state.json"),
                &serde_json::to_vec(&state).expect("state serialises"),
            )?;
            hooks.progress(&Progress {
                run: ri,
                runs,
                n,
                placement: mode,
                generation: ga.state.generation,
                evaluations: ga.state.evaluations,
                budget: ga.state.budget,
                best: ga.best().map_or(0.0, |b| b.value),
                evals_per_second: rate,
                finished: ga.done(),
            });
            if !ga.done() && hooks.stop(spent_here) {
                interrupted = true;
                break;
            }
        }
        seconds += t0.elapsed().as_secs_f64();
        fps0 += ev.footprints_computed - fp_start;
        let best = ga
            .best()
            .cloned()
            .ok_or_else(|| Error::Usage("no evaluation was made".into()))?;
        let positions = best.positions();
        let stem = file_stem(n, mode);
        let result = finish_run(
            dir,
            &scene,
            &final_engine,
            config.d_lim,
            search_engine.as_ref(),
            &positions,
            RunInfo {
                n,
                mode,
                objective: config.objective,
                value: best.value,
                evaluations: ga.state.evaluations,
                generations: ga.state.generation,
                footprints: fps0,
                seconds,
                backend: backend_name.clone(),
                interrupted,
                stem,
            },
        )?;
        if interrupted {
            partial = Some(result);
            break;
        }
        state.completed.push(result);
        state.current = None;
        write_atomic(
            &dir.join("state.json"),
            &serde_json::to_vec(&state).expect("state serialises"),
        )?;
        write_results(dir, &state.completed, &config)?;
    }
    let mut results = state.completed.clone();
    results.extend(partial);
    let files = write_results(dir, &results, &config)?;
    Ok(Outcome {
        results,
        interrupted,
        files,
        backend: backend_name,
        notices,
    })
}

struct RunInfo {
    n: usize,
    mode: Mode,
    objective: Objective,
    value: f64,
    evaluations: u64,
    generations: u64,
    footprints: u64,
    seconds: f64,
    backend: String,
    interrupted: bool,
    stem: String,
}

fn finish_run(
    dir: &Path,
    scene: &Scene,
    final_engine: &Engine,
    d_lim: Option<f64>,
    search_engine: Option<&Engine>,
    positions: &[DVec2],
    info: RunInfo,
) -> Result<RunResult> {
    let build = final_engine.build(positions, d_lim)?;
    let search_measures = match search_engine {
        Some(e) => Some(MeasureRow::new(e, &e.build(positions, d_lim)?.measures)),
        None => None,
    };
    let mut best_scene = scene.with_landmarks(positions)?;
    best_scene.name = format!(
        "{}: best {} placement of {} landmarks ({} objective)",
        scene.name,
        info.mode.name(),
        info.n,
        info.objective.name()
    );
    let toml_name = format!("{}.toml", info.stem);
    let png_name = format!("{}.png", info.stem);
    let header = format!(
        "# Written by `locspace-gpu optimize` from {}: the best {} placement of {} landmarks\n# found with objective {} (seed {}, {} evaluations{}).\n",
        scene.origin,
        info.mode.name(),
        info.n,
        info.objective.name(),
        "see results.json",
        info.evaluations,
        if info.interrupted {
            ", interrupted"
        } else {
            ""
        }
    );
    write_atomic(
        &dir.join(&toml_name),
        format!("{header}{}", best_scene.to_toml()).as_bytes(),
    )?;
    let m = &build.measures;
    let title = format!(
        "{} {}: n = {}, volume {:.1}%, {} component{}, cost {:.3}",
        scene.name,
        info.mode.name(),
        info.n,
        100.0 * m.volume_fraction,
        m.components,
        if m.components == 1 { "" } else { "s" },
        m.cost
    );
    write_placement_picture(&dir.join(&png_name), &best_scene, &build, &title)?;
    Ok(RunResult {
        n: info.n,
        placement: info.mode,
        objective: info.objective,
        landmarks: positions.iter().map(|p| [p.x, p.y]).collect(),
        search_value: info.value,
        measures: MeasureRow::new(final_engine, m),
        search_measures,
        evaluations: info.evaluations,
        generations: info.generations,
        footprints_computed: info.footprints,
        seconds: info.seconds,
        backend: info.backend,
        interrupted: info.interrupted,
        scene_file: toml_name,
        picture: png_name,
    })
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x}"))
}

/// Writes results.csv, results.json, occupancy.png and cost.png.
pub fn write_results(
    dir: &Path,
    results: &[RunResult],
    config: &SweepConfig,
) -> Result<Vec<PathBuf>> {
    let mut rows: Vec<&RunResult> = results.iter().collect();
    rows.sort_by_key(|r| (r.n, r.placement as u8));
    let mut csv = String::from(
        "n,placement,objective,cost,volume_fraction,components,projected_area_fraction,secure_area_fraction,triangulation_quality,d_min,k_factor,grid,search_grid,search_cost,search_volume_fraction,search_components,evaluations,generations,seconds,backend,interrupted,scene_file\n",
    );
    for r in &rows {
        let m = &r.measures;
        let s = r.search_measures.as_ref();
        let grid = format!("{}x{}x{}", m.grid[0], m.grid[1], m.grid[2]);
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.3},{},{},{}\n",
            r.n,
            r.placement.name(),
            r.objective.name(),
            m.cost,
            m.volume_fraction,
            m.components,
            m.projected_area_fraction,
            m.secure_area_fraction,
            opt(m.triangulation_quality),
            opt(m.d_min),
            m.k_factor,
            grid,
            s.map_or(String::new(), |s| format!(
                "{}x{}x{}",
                s.grid[0], s.grid[1], s.grid[2]
            )),
            s.map_or(String::new(), |s| format!("{}", s.cost)),
            s.map_or(String::new(), |s| format!("{}", s.volume_fraction)),
            s.map_or(String::new(), |s| format!("{}", s.components)),
            r.evaluations,
            r.generations,
            r.seconds,
            r.backend,
            r.interrupted,
            r.scene_file
        ));
    }
    let mut files = Vec::new();
    let p = dir.join("results.csv");
    write_atomic(&p, csv.as_bytes())?;
    files.push(p);
    #[derive(Serialize)]
    struct Doc<'a> {
        config: &'a SweepConfig,
        results: Vec<&'a RunResult>,
    }
    let p = dir.join("results.json");
    let doc = Doc {
        config,
        results: rows.clone(),
    };
    write_atomic(
        &p,
        serde_json::to_string_pretty(&doc)
            .expect("results serialise")
            .as_bytes(),
    )?;
    files.push(p);
    let curves = |f: &dyn Fn(&RunResult) -> f64| -> Vec<Series> {
        [Mode::Inside, Mode::Border]
            .into_iter()
            .filter(|m| rows.iter().any(|r| r.placement == *m))
            .map(|m| Series {
                name: m.name().to_string(),
                key: m as usize,
                points: rows
                    .iter()
                    .filter(|r| r.placement == m)
                    .map(|r| (r.n as f64, f(r)))
                    .collect(),
            })
            .collect()
    };
    let plots = [
        (
            "occupancy",
            "Localizable volume vs number of landmarks",
            "volume fraction of W x 2pi (%)",
            curves(&|r| 100.0 * r.measures.volume_fraction),
        ),
        (
            "cost",
            "Placement cost C = K * volume / components",
            "cost C (units^2 rad)",
            curves(&|r| r.measures.cost),
        ),
    ];
    let xlabel = "number of landmarks n";
    for (name, title, ylabel, series) in &plots {
        let plot = LinePlot {
            title,
            xlabel,
            ylabel,
            series,
        };
        files.extend(write_line_plots(dir, name, &plot)?);
    }
    Ok(files)
}
