//! The optimiser's folder: state.json (to resume), a scene file and a
//! picture per best placement, results.csv / results.json, and the
//! occupancy and cost plots. [`SweepFolder`] is the [`SweepSink`] the
//! command line hands to [`crate::optimize::sweep::run`].

use super::lock::FolderLock;
use super::markers::{MarkerFormats, format_file_names, write_marker_files, write_missing_formats};
use super::pictures::{LinePlot, Series, write_line_plots, write_placement_picture};
use super::{atomic_write, create_dir, write_json};
use crate::engine::Build;
use crate::error::{Error, FolderProblem, Result};
use crate::fmt;
use crate::optimize::sweep::{
    BoundCheck, RunResult, SweepConfig, SweepSink, SweepState, TargetOutcome, target_outcome,
};
use crate::scene::{PlacementMode, Scene};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// Writes a sweep's files into one folder, which it holds locked
/// ([`FolderLock`]) while it lives.
pub struct SweepFolder {
    pub dir: PathBuf,
    /// The files written so far by [`SweepSink::results`].
    pub files: Vec<PathBuf>,
    /// The map under the placement pictures, read at the first one.
    map: Option<Option<crate::map::backdrop::Backdrop>>,
    /// The poses of the sweep's `--route`, drawn on the placement
    /// pictures: taken from the state, which [`SweepSink::checkpoint`]
    /// hands over after a run's first generation (so before any best placement)
    /// and [`SweepFolder::resume`] reads.
    route: Option<Vec<[f64; 3]>>,
    /// What each best placement gets beyond its scene file, picture and
    /// markers.csv.
    extras: BestExtras,
    _lock: FolderLock,
}

/// What every best placement of a sweep gets beyond the defaults.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BestExtras {
    /// `best_nNN_PLACEMENT.html`, the page of [`super::html`].
    pub html: bool,
    /// The marker lists beyond `best_nNN_PLACEMENT_markers.csv`.
    pub markers: MarkerFormats,
}

/// The saved state's file name.
pub const STATE_FILE: &str = "state.json";

impl SweepFolder {
    /// The folder for a fresh sweep, created if needed and locked. A folder
    /// holding an earlier sweep's state is refused ([`FolderProblem::HoldsSweep`])
    /// unless `replace`, which removes that sweep's files first.
    pub fn fresh(dir: &Path, replace: bool) -> Result<SweepFolder> {
        create_dir(dir)?;
        let lock = FolderLock::take(dir)?;
        super::remove_stale_temporaries(dir);
        if let Some((what, files)) = super::generation::holds_generation(dir)? {
            let shown: Vec<&str> = files.iter().take(6).map(String::as_str).collect();
            let more = files.len() - shown.len();
            let listed = match (shown.is_empty(), more) {
                (true, _) => String::new(),
                (false, 0) => format!(" ({})", shown.join(", ")),
                (false, m) => format!(" ({} and {m} more)", shown.join(", ")),
            };
            return Err(Error::Folder {
                dir: dir.to_path_buf(),
                problem: FolderProblem::HoldsGeneration,
                message: format!(
                    "holds the files of {what}{listed}: a sweep's files would be mixed with them; choose another output folder"
                ),
            });
        }
        let earlier = sweep_files(dir)?;
        if !earlier.is_empty() && !replace {
            let (problem, message) = if earlier.iter().any(|f| f == STATE_FILE) {
                (
                    FolderProblem::HoldsSweep,
                    "holds an earlier sweep (state.json); continue it, or replace it (its files are removed)".to_string(),
                )
            } else {
                (
                    FolderProblem::HoldsSweepFiles,
                    format!(
                        "holds files of an earlier sweep ({}) but no state.json to continue it from; replace them (they are removed)",
                        earlier.join(", ")
                    ),
                )
            };
            return Err(Error::Folder {
                dir: dir.to_path_buf(),
                problem,
                message,
            });
        }
        remove_sweep_files(dir, &earlier)?;
        Ok(SweepFolder {
            dir: dir.to_path_buf(),
            files: Vec::new(),
            map: None,
            route: None,
            extras: BestExtras::default(),
            _lock: lock,
        })
    }

    /// The same folder, each best placement also getting `extras`.
    pub fn with_extras(mut self, extras: BestExtras) -> SweepFolder {
        self.extras = extras;
        self
    }

    /// The folder of a saved sweep, locked, with its checked state.
    pub fn resume(dir: &Path) -> Result<(SweepFolder, SweepState)> {
        if !dir.join(STATE_FILE).is_file() {
            // Say what is missing (state.json), not that no lock fits there.
            load_state(dir)?;
        }
        let lock = FolderLock::take(dir)?;
        super::remove_stale_temporaries(dir);
        let state = load_state(dir)?;
        let folder = SweepFolder {
            dir: dir.to_path_buf(),
            files: Vec::new(),
            map: None,
            route: route_poses(&state),
            extras: BestExtras::default(),
            _lock: lock,
        };
        Ok((folder, state))
    }
}

/// The poses of the sweep's route, if it was given one.
fn route_poses(state: &SweepState) -> Option<Vec<[f64; 3]>> {
    state.config.route.as_ref().map(|r| r.poses.clone())
}

/// Reads and checks the state a sweep saved in `dir`.
pub fn load_state(dir: &Path) -> Result<SweepState> {
    let path = dir.join(STATE_FILE);
    let text = std::fs::read_to_string(&path).map_err(Error::io(
        &path,
        "cannot read saved optimiser state (was this folder written by `optimize`?)",
    ))?;
    crate::optimize::sweep::parse_state(&text, &path.display().to_string())
}

/// Whether a file name is one a sweep writes.
fn is_sweep_file(name: &str) -> bool {
    let stem_ext = name.rsplit_once('.');
    matches!(
        name,
        "state.json"
            | "results.json"
            | "results.csv"
            | "occupancy.png"
            | "occupancy.svg"
            | "cost.png"
            | "cost.svg"
    ) || (name.starts_with("best_n")
        && matches!(
            stem_ext,
            Some((_, "toml" | "png" | "csv" | "imk" | "yaml" | "html"))
        ))
}

/// The names of the files an earlier sweep wrote in `dir`, sorted.
fn sweep_files(dir: &Path) -> Result<Vec<String>> {
    let entries = std::fs::read_dir(dir).map_err(Error::io(dir, "cannot list output folder"))?;
    let mut names = Vec::new();
    for e in entries {
        let e = e.map_err(Error::io(dir, "cannot list output folder"))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if is_sweep_file(&name) {
            names.push(name);
        }
    }
    names.sort();
    Ok(names)
}

/// Removes the files `names` of an earlier sweep from `dir`.
fn remove_sweep_files(dir: &Path, names: &[String]) -> Result<()> {
    for name in names {
        let path = dir.join(name);
        std::fs::remove_file(&path)
            .map_err(Error::io(&path, "cannot remove an earlier sweep's file"))?;
    }
    Ok(())
}

/// The title of a best placement's picture and page.
fn best_title(scene: &Scene, r: &RunResult, build: &Build) -> String {
    let m = &build.measures;
    let n = match r.existing {
        0 => r.n.to_string(),
        e => format!("{e} existing + {} new", r.n),
    };
    format!(
        "{} {}: n = {n}, volume {:.1}%, {} component{} ({} counted), cost {}",
        scene.name,
        r.placement.name(),
        100.0 * m.volume_fraction,
        fmt::or_dash(m.components, |c| c.to_string()),
        if m.components == Some(1) { "" } else { "s" },
        fmt::or_dash(m.components_counted, |c| c.to_string()),
        fmt::or_dash(m.cost, |c| format!("{c:.3}"))
    )
}

impl SweepFolder {
    /// Reads the map under the pictures, at the first one.
    fn load_map(&mut self, scene: &Scene) -> Result<()> {
        if self.map.is_none() {
            self.map = Some(crate::map::backdrop::for_map(scene.map.as_ref())?);
        }
        Ok(())
    }

    /// `{stem}.html`, the page of `best` built as `build`, the first
    /// `existing` of its markers already installed.
    fn write_page(
        &mut self,
        stem: &str,
        title: String,
        (best, existing): (&Scene, usize),
        build: &Build,
    ) -> Result<()> {
        self.load_map(best)?;
        let map = self.map.as_ref().and_then(Option::as_ref);
        let input = super::html::HtmlInput {
            title,
            scene: best,
            build,
            map,
            existing: (existing > 0).then_some(existing),
        };
        super::html::write_html(&self.dir.join(format!("{stem}.html")), &input)
    }
}

impl SweepSink for SweepFolder {
    fn checkpoint(&mut self, state: &SweepState) -> Result<()> {
        if self.route.is_none() {
            self.route = route_poses(state);
        }
        // Compact: rewritten up to once a second (`CHECKPOINT_INTERVAL`).
        let bytes = serde_json::to_vec(state)
            .map_err(|e| Error::Internal(format!("the optimiser state does not serialise: {e}")))?;
        atomic_write(&self.dir.join("state.json"), &bytes)
    }

    fn missing(&self, r: &RunResult) -> Vec<String> {
        let stem = r.scene_file.trim_end_matches(".toml");
        let mut names = format_file_names(Some(stem), &self.extras.markers);
        if self.extras.html {
            names.push(format!("{stem}.html"));
        }
        names.retain(|n| !self.dir.join(n).exists());
        names
    }

    fn catch_up(
        &mut self,
        r: &RunResult,
        scene: &Scene,
        best: &Scene,
        build: &Build,
    ) -> Result<()> {
        let stem = r.scene_file.trim_end_matches(".toml");
        write_missing_formats(&self.dir, Some(stem), best, build, &self.extras.markers)?;
        if self.extras.html && !self.dir.join(format!("{stem}.html")).exists() {
            let title = best_title(scene, r, build);
            self.write_page(stem, title, (best, r.existing), build)?;
        }
        Ok(())
    }

    fn best(&mut self, r: &RunResult, scene: &Scene, best: &Scene, build: &Build) -> Result<()> {
        let what = match r.existing {
            0 => format!("{} landmarks", r.n),
            e => format!(
                "{} landmarks added to the {e} already installed (the first {e} [[landmarks]])",
                r.n
            ),
        };
        let header = format!(
            "# Written by `locspace-gpu optimize` from {}: the best {} placement of {what}\n# found with objective {} (seed see results.json, {} evaluations{}).\n",
            scene.origin,
            r.placement.name(),
            r.objective.name(),
            r.evaluations,
            if r.interrupted { ", interrupted" } else { "" }
        );
        atomic_write(
            &self.dir.join(&r.scene_file),
            format!("{header}{}", best.to_toml()).as_bytes(),
        )?;
        let title = best_title(scene, r, build);
        let path = self.dir.join(&r.picture);
        self.load_map(scene)?;
        let map = self.map.as_ref().and_then(Option::as_ref);
        write_placement_picture(
            &path,
            (best, r.existing),
            build,
            &title,
            map,
            self.route.as_deref(),
        )?;
        let stem = r.scene_file.trim_end_matches(".toml");
        let existing = (r.existing > 0).then_some(r.existing);
        write_marker_files(
            &self.dir,
            Some(stem),
            (best, existing),
            build,
            &self.extras.markers,
        )?;
        if self.extras.html {
            self.write_page(stem, title, (best, r.existing), build)?;
        }
        Ok(())
    }

    fn results(
        &mut self,
        results: &[RunResult],
        checks: &[BoundCheck],
        config: &SweepConfig,
    ) -> Result<()> {
        self.files = write_results(&self.dir, results, checks, config)?;
        Ok(())
    }
}

/// One column of results.csv: its name, where its value stands in the
/// run's results.json row (a JSON pointer), and how that value is written.
struct Column {
    name: &'static str,
    at: &'static str,
    text: fn(&serde_json::Value) -> String,
}

const fn col(name: &'static str, at: &'static str) -> Column {
    Column {
        name,
        at,
        text: field_text,
    }
}

/// results.csv's columns (DESIGN section 8): every row and the header are
/// read from this one list, each value from the run's results.json row as
/// serialised, so the two files cannot say different things.
const CSV_COLUMNS: [Column; 32] = [
    col("n", "/n"),
    col("placement", "/placement"),
    col("objective", "/objective"),
    col("cost", "/measures/cost"),
    col("volume_fraction", "/measures/volume_fraction"),
    col("components", "/measures/components"),
    col("components_counted", "/measures/components_counted"),
    col("min_component", "/measures/min_component"),
    col(
        "projected_area_fraction",
        "/measures/projected_area_fraction",
    ),
    col("secure_area_fraction", "/measures/secure_area_fraction"),
    col("triangulation_quality", "/measures/triangulation_quality"),
    col("accurate_fraction", "/measures/accurate_fraction"),
    col("d_min", "/measures/d_min"),
    col("k_factor", "/measures/k_factor"),
    col("value", "/value"),
    col("route_check_fraction", "/route_check_fraction"),
    col("search_value", "/search_value"),
    col("search_best_value", "/search_best_value"),
    col("grid", "/reported_grid"),
    col("search_grid", "/search_grid"),
    col("search_cost", "/search_measures/cost"),
    col("search_volume_fraction", "/search_measures/volume_fraction"),
    col("search_components", "/search_measures/components"),
    col(
        "search_components_counted",
        "/search_measures/components_counted",
    ),
    col("evaluations", "/evaluations"),
    col("generations", "/generations"),
    Column {
        name: "seconds",
        at: "/seconds",
        text: |v| v.as_f64().map_or_else(String::new, |s| format!("{s:.3}")),
    },
    col("backend", "/backend"),
    col("interrupted", "/interrupted"),
    col("scene_file", "/scene_file"),
    col("existing", "/existing"),
    col("added", "/added"),
];

/// The value at a JSON pointer of `row`, null when its parent is null
/// (`/search_measures/cost` of a run searched on the scene's grid); `None`
/// when the path names a field the row does not have.
fn lookup<'a>(row: &'a serde_json::Value, at: &str) -> Option<&'a serde_json::Value> {
    static NULL: serde_json::Value = serde_json::Value::Null;
    row.pointer(at).or_else(|| {
        let (parent, _) = at.rsplit_once('/')?;
        (!parent.is_empty() && row.pointer(parent)?.is_null()).then_some(&NULL)
    })
}

/// A results.json value as a CSV field: absent or null is an empty field,
/// a grid [nx, ny, T] is `NXxNYxT`, a string is itself.
fn field_text(v: &serde_json::Value) -> String {
    use serde_json::Value;
    match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        Value::Array(a) => a.iter().map(field_text).collect::<Vec<_>>().join("x"),
        other => other.to_string(),
    }
}

/// results.json: the sweep's settings and one entry per run, by n then
/// placement (fields: docs/DESIGN.md section 8).
#[derive(Serialize)]
pub struct ResultsFile<'a> {
    pub config: &'a SweepConfig,
    /// With `--target` only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<TargetOutcome>,
    pub results: Vec<&'a RunResult>,
}

/// Writes results.csv, results.json, occupancy.png/.svg and cost.png/.svg.
pub fn write_results(
    dir: &Path,
    results: &[RunResult],
    checks: &[BoundCheck],
    config: &SweepConfig,
) -> Result<Vec<PathBuf>> {
    let mut rows: Vec<&RunResult> = results.iter().collect();
    rows.sort_by_key(|r| (r.n, r.placement as u8));
    let p = dir.join("results.csv");
    atomic_write(&p, &csv_bytes(&rows)?)?;
    let mut files = vec![p];
    let p = dir.join("results.json");
    write_json(
        &p,
        &ResultsFile {
            config,
            target: target_outcome(results, checks, config),
            results: rows.clone(),
        },
    )?;
    files.push(p);
    files.extend(write_plots(dir, &rows)?);
    Ok(files)
}

/// results.csv's header: the names of `CSV_COLUMNS`, in order. Written
/// on its own while no run has finished, so the file always says its
/// columns.
pub const CSV_HEADER: [&str; CSV_COLUMNS.len()] = {
    let mut names = [""; CSV_COLUMNS.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = CSV_COLUMNS[i].name;
        i += 1;
    }
    names
};

fn csv_bytes(rows: &[&RunResult]) -> Result<Vec<u8>> {
    let failed = |e: &dyn std::fmt::Display| Error::Internal(format!("results.csv: {e}"));
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    w.write_record(CSV_HEADER).map_err(|e| failed(&e))?;
    for r in rows {
        let row = serde_json::to_value(r).map_err(|e| failed(&e))?;
        let fields = CSV_COLUMNS
            .iter()
            .map(|c| {
                let v = lookup(&row, c.at).ok_or_else(|| {
                    failed(&format!(
                        "column {} reads {}, which the row lacks",
                        c.name, c.at
                    ))
                })?;
                Ok((c.text)(v))
            })
            .collect::<Result<Vec<String>>>()?;
        w.write_record(fields).map_err(|e| failed(&e))?;
    }
    w.into_inner().map_err(|e| failed(&e))
}

fn write_plots(dir: &Path, rows: &[&RunResult]) -> Result<Vec<PathBuf>> {
    let curves = |f: &dyn Fn(&RunResult) -> f64| -> Vec<Series> {
        [PlacementMode::Inside, PlacementMode::Border]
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
            curves(&|r| 100.0 * r.measures.measures.volume_fraction),
        ),
        (
            "cost",
            "Placement cost C = K * volume / counted components",
            "cost C (units^2 rad)",
            curves(&|r| r.measures.measures.cost.unwrap_or(0.0)),
        ),
    ];
    let mut files = Vec::new();
    for (name, title, ylabel, series) in &plots {
        let plot = LinePlot {
            title,
            xlabel: "number of landmarks n",
            ylabel,
            series,
        };
        files.extend(write_line_plots(dir, name, &plot)?);
    }
    Ok(files)
}
