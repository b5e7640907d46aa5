//! Subcommands and the flags they share. One file per subcommand.

#[macro_use]
pub mod term;

mod adapters;
mod build;
mod check_route;
mod evaluate;
mod graph;
mod optimize;
mod out;
mod plan;
mod serve;
mod signal;
mod stack;
mod test_pause;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use locspace::{BackendChoice, Scene, SceneOverrides};
use std::path::PathBuf;

pub use out::OutArgs;

#[derive(Parser)]
#[command(
    name = "locspace-gpu",
    version,
    about = "Where can a landmark-based robot localize, where should the landmarks go, and which path keeps it localized?",
    long_about = None
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Compute the localization space of a scene: summary, report.json, exports, pictures.
    Build(build::BuildArgs),
    /// List the wgpu adapters, their type and limits, and which one `auto` picks.
    Adapters,
    /// Region graph of the localization space (paper section 4.1).
    Graph(graph::GraphArgs),
    /// Plan a reliable path that keeps the robot localized (paper section 5).
    Plan(plan::PlanArgs),
    /// Optimise landmark placements: a greedy start, then a local search (accuracy) or a genetic algorithm (paper section 4).
    Optimize(optimize::OptimizeArgs),
    /// Measures and cost of the scene's landmarks or of many placements (JSON lines).
    Evaluate(evaluate::EvaluateArgs),
    /// Is a route safe with the scene's markers? Samples it with the pose test: route.json, route.png.
    CheckRoute(check_route::CheckRouteArgs),
    /// A live editor in the browser: drag, add and delete markers and see the localization space change (prints the URL to open first).
    Serve(serve::ServeArgs),
}

/// A ROS map_server YAML file rather than a scene: by its extension.
pub fn is_map_yaml(p: &std::path::Path) -> bool {
    p.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("yaml") || e.eq_ignore_ascii_case("yml"))
}

/// The summary line of a map-based scene, and for a bare map YAML the
/// sensor it was given (printed so the user knows what was assumed).
pub fn map_lines(scene: &Scene, bare: bool) -> Vec<String> {
    let Some(m) = &scene.map else {
        return Vec::new();
    };
    if let Some(d) = &m.drawing {
        return drawing_lines(m, d);
    }
    let mut lines = vec![format!(
        "map         {} ({} x {} px of {} m; {} free, {} occupied, {} unknown as {}); {}",
        m.yaml.display(),
        m.width,
        m.height,
        locspace::fmt::short(m.meta.resolution),
        m.free_pixels,
        m.occupied_pixels,
        m.unknown_pixels,
        m.unknown,
        outline_words(m)
    )];
    if bare {
        let d = locspace::scene::MAP_DEFAULTS;
        lines.push(format!(
            "defaults    a bare map: range {} m, opening {} deg, l = {}, theta step {} deg, cell {} m (override with --range, --fov, --min-landmarks, --theta-step, --cell-size); landmarks from --landmarks-file",
            d.range, d.fov_deg, d.min_landmarks, d.theta_step_deg, d.cell_size
        ));
    }
    lines
}

/// The summary lines of a scene read from a CAD drawing: the drawing,
/// then its raster as the map path outlined it.
fn drawing_lines(m: &locspace::map::MapInfo, d: &locspace::map::dxf::DrawingInfo) -> Vec<String> {
    vec![
        format!("drawing     {}", d.summary()),
        format!(
            "raster      {} x {} px of {} m ({} free, {} occupied); {}",
            m.width,
            m.height,
            locspace::fmt::short(m.meta.resolution),
            m.free_pixels,
            m.occupied_pixels,
            outline_words(m)
        ),
    ]
}

/// The map's region and outline in words, for the map and drawing lines.
fn outline_words(m: &locspace::map::MapInfo) -> String {
    let simplified = if m.simplify > 0.0 {
        format!(
            ", {} simplified within {} m",
            m.edges,
            locspace::fmt::short(m.simplify)
        )
    } else {
        String::new()
    };
    format!(
        "region of {} px, outline of {} edges{simplified} ({} holes, {} corner contacts closed)",
        m.region_pixels, m.edges_exact, m.holes, m.pinches
    )
}

/// The summary lines of the sensors: one for `[sensor]` alone, else l and
/// then one line per sensor of `[[sensors]]` ([`locspace::scene::Sensors::describe`]).
pub fn sensor_lines(scene: &Scene) -> Vec<String> {
    let s = &scene.sensors;
    let words = s.describe(scene.grid.theta_step_deg);
    if s.only().is_some() {
        return vec![format!(
            "sensor      {}, l = {}, {} landmarks",
            words[0],
            s.min_landmarks,
            scene.landmarks.len()
        )];
    }
    let mounted = s
        .list
        .iter()
        .filter(|h| h.offset != glam::DVec2::ZERO)
        .count();
    let placed = match mounted {
        0 => "at the robot's centre".to_string(),
        m if m == s.list.len() => "mounted off the robot's centre".to_string(),
        m => format!("{m} of them mounted off the robot's centre"),
    };
    let head = format!(
        "sensors     {} {placed}, l = {} distinct landmarks seen by any of them, {} landmarks",
        s.list.len(),
        s.min_landmarks,
        scene.landmarks.len()
    );
    [head]
        .into_iter()
        .chain(words.iter().map(|w| format!("  {w}")))
        .collect()
}

/// The summary lines of a placement's measures, as `build` and `evaluate`
/// print them; a measure the evaluator did not count shows "-".
pub fn measure_lines(m: &locspace::measures::Measures) -> Vec<String> {
    use locspace::fmt::{or_dash, percent, short};
    let largest = (m.component_list.first()).map_or(String::new(), |c| {
        let share = c.volume / m.volume.max(f64::MIN_POSITIVE);
        format!(" (largest {}% of the volume)", percent(Some(share), 1))
    });
    let triangulation = match m.triangulation_quality {
        Some(q) => format!(
            "{}% of the volume has a landmark pair at 30..150 deg",
            percent(Some(q), 1)
        ),
        None => "n/a (not counted)".to_string(),
    };
    vec![
        format!(
            "volume      {}% of W x 2pi ({:.4} units^2 rad)",
            percent(Some(m.volume_fraction), 2),
            m.volume
        ),
        format!(
            "components  {}{largest}; {} of at least {} units^2 rad counted in C",
            or_dash(m.components, |c| c.to_string()),
            or_dash(m.components_counted, |c| c.to_string()),
            short(m.min_component)
        ),
        format!(
            "projected   {}% of W (some orientation)",
            percent(m.projected_area_fraction, 2)
        ),
        format!(
            "secure      {}% of W (every orientation)",
            percent(m.secure_area_fraction, 2)
        ),
        format!("triangulation {triangulation}"),
        format!(
            "cost        C = K * volume / counted components = {} (K = {:.3}, d_min {}, d_lim {})",
            or_dash(m.cost, |c| format!("{c:.4}")),
            m.k_factor,
            or_dash(m.d_min, |d| format!("{d:.3}")),
            m.d_lim.map_or("none".into(), short)
        ),
    ]
}

/// The scene and the values that override it.
#[derive(Args, Clone, Debug)]
pub struct SceneArgs {
    /// Scene file (TOML) or a ROS map YAML (map_server / map_saver); the embedded U-shaped hall when omitted.
    pub scene: Option<PathBuf>,
    /// Cells along the longer side of the workspace.
    #[arg(long)]
    pub resolution: Option<u32>,
    /// Cell size in scene units (instead of --resolution).
    #[arg(long, conflicts_with = "resolution", value_parser = finite, allow_hyphen_values = true)]
    pub cell_size: Option<f64>,
    /// Layer width in degrees (must divide 360).
    #[arg(long = "theta-step", value_name = "THETA_STEP", value_parser = finite, allow_hyphen_values = true)]
    pub theta_step_deg: Option<f64>,
    /// Sensor opening in degrees.
    #[arg(long = "fov", value_name = "FOV", value_parser = finite, allow_hyphen_values = true)]
    pub fov_deg: Option<f64>,
    /// Sensor range in scene units, or "inf".
    #[arg(long, allow_hyphen_values = true)]
    pub range: Option<String>,
    /// Landmarks needed to localize (l).
    #[arg(long = "min-landmarks")]
    pub min_landmarks: Option<u32>,
    /// Landmarks from a CSV file (a header naming x and y and any of name, normal_deg, max_incidence_deg, min_range, range, in any order; scene or map frame, scene units), such as the markers.csv that build and optimize write, instead of the scene's own.
    #[arg(long = "landmarks-file", value_name = "FILE.csv")]
    pub landmarks_file: Option<PathBuf>,
    /// d_lim: the placement cost's spacing, and for optimize a hard minimum distance between landmarks (default: the scene's [optimize] min_distance; for optimize, else 2% of the workspace diagonal).
    #[arg(long = "min-distance", value_parser = finite, allow_hyphen_values = true)]
    pub min_distance: Option<f64>,
    /// Simplify a map's outline within this many metres (obstacles only grow; 0: the exact outline; default: the scene's workspace.simplify, else 0).
    #[arg(long, value_name = "M", value_parser = finite, allow_hyphen_values = true)]
    pub simplify: Option<f64>,
    /// Smallest volume (units^2 rad) of a component that the cost C counts (default: the scene's [optimize] min_component, else pi r^2 times one layer for a robot of radius r, else 0.1% of area(W) x 2 pi).
    #[arg(long = "min-component", value_parser = finite, allow_hyphen_values = true)]
    pub min_component: Option<f64>,
}

impl SceneArgs {
    /// Loads the scene with the overrides applied.
    pub fn load(&self) -> Result<Scene> {
        let range = match self.range.as_deref() {
            None => None,
            Some(r) if r.trim().eq_ignore_ascii_case("inf") => Some(None),
            Some(r) => Some(Some(r.trim().parse::<f64>().map_err(|_| {
                locspace::Error::parameter("range", r, "give a number > 0 or inf")
            })?)),
        };
        let ov = SceneOverrides {
            resolution: self.resolution,
            cell_size: self.cell_size,
            theta_step_deg: self.theta_step_deg,
            fov_deg: self.fov_deg,
            range,
            min_landmarks: self.min_landmarks,
            min_distance: self.min_distance,
            simplify: self.simplify,
            min_component: self.min_component,
        };
        let scene = match self.scene.as_deref() {
            Some(p) if is_map_yaml(p) => Scene::from_map_yaml(p, &ov)?,
            p => Scene::load_or_default(p, &ov)?,
        };
        let scene = match &self.landmarks_file {
            Some(f) => scene.with_landmarks_file(f)?,
            None => scene,
        };
        let from = self
            .landmarks_file
            .as_ref()
            .map_or(scene.origin.clone(), |f| f.display().to_string());
        for w in scene.marker_warnings() {
            errln!("warning: {from}: {w}");
        }
        Ok(scene)
    }

    /// A short name for output folders: the file stem, or "u_shape".
    pub fn stem(&self) -> String {
        self.scene
            .as_ref()
            .and_then(|p| p.file_stem())
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "u_shape".into())
    }
}

/// Which backend computes.
#[derive(Args, Clone, Debug)]
pub struct BackendArgs {
    /// auto: a hardware GPU if there is one, else the CPU; gpu: any adapter (lavapipe too), an error if none; cpu: the rayon path.
    #[arg(long, value_parser = named::<BackendChoice>(BackendChoice::names()), default_value_t = BackendChoice::Auto)]
    pub backend: BackendChoice,
    /// Use the adapter whose name contains this text (also WGPU_ADAPTER_NAME).
    #[arg(long)]
    pub adapter: Option<String>,
}

impl BackendArgs {
    /// The adapter name asked for (the library falls back to
    /// WGPU_ADAPTER_NAME when the flag is absent).
    pub fn adapter_name(&self) -> Option<String> {
        self.adapter.clone()
    }

    /// Opens the engine, printing the backend notice if any.
    pub fn engine(&self, scene: &Scene) -> Result<locspace::Engine> {
        let e = locspace::Engine::new(scene, self.backend, self.adapter_name().as_deref())?;
        if let Some(n) = &e.notice {
            errln!("{n}");
        }
        Ok(e)
    }
}

/// A clap parser for a number flag: NaN and infinities are refused here, so
/// that no flag is silently turned into a default or a wrapped value.
pub fn finite(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err("give a finite number".into()),
        Err(_) => Err("give a number".into()),
    }
}

/// A clap parser for a whole number >= 0 of type `T`, whose refusal says
/// what is wrong in words (a negative one, one too large for `T`), not as
/// Rust's parse error ("invalid digit found in string").
pub fn whole<T: TryFrom<i128>>(s: &str) -> Result<T, String> {
    match s.trim().parse::<i128>() {
        Ok(v) if v < 0 => Err(format!("{v} is below 0: give a whole number >= 0")),
        Ok(v) => T::try_from(v).map_err(|_| format!("{v} is too large")),
        Err(_) => Err(format!(
            "`{}` is not a whole number: give one >= 0",
            s.trim()
        )),
    }
}

/// A clap parser for a library enum declared with `locspace::named_enum!`:
/// the names it lists are the library's own, so flags, files and messages
/// spell every value alike.
pub fn named<T>(names: Vec<&'static str>) -> impl clap::builder::TypedValueParser<Value = T>
where
    T: std::str::FromStr + Clone + Send + Sync + 'static,
    T::Err: std::fmt::Debug,
{
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(names)
        .map(|s| s.parse::<T>().expect("clap admits only the listed names"))
}

/// The flag of a library parameter ([`locspace::Error::Parameter`]
/// names): the flag whose field bears the parameter's name (the flags'
/// fields are named as the library's parameters, whatever their spelling
/// on the command line: `theta_step_deg` is `--theta-step`), else the
/// parameter's own name. Read from the flags' definitions, so a new flag
/// needs no entry here.
pub fn flag_of(name: &str) -> String {
    use clap::CommandFactory;
    let cmd = Cli::command();
    let long = (cmd.get_subcommands())
        .flat_map(|c| c.get_arguments())
        .find(|a| a.get_id() == name)
        .and_then(|a| a.get_long());
    long.map_or_else(|| name.to_string(), |l| format!("--{l}"))
}

/// The message of an error for the user: library parameters under their
/// flag names, the causes after a colon.
pub fn message(e: &anyhow::Error) -> String {
    if let Some(locspace::Error::Parameter {
        name,
        value,
        message,
    }) = e.downcast_ref::<locspace::Error>()
    {
        return format!("{} {value}: {message}", flag_of(name));
    }
    format!("{e:#}")
}

/// The command line as clap reads it, where every value may be a negative
/// number: `--seed -1` is then a value to refuse with its own words (the
/// flag's range), not an unknown `-1` with clap's tip to write `-- -1`,
/// which leads to another error. Set on every argument that takes a value,
/// so a flag added later has it too.
fn parse() -> Cli {
    use clap::{CommandFactory, FromArgMatches};
    let negative = |a: clap::Arg| {
        if a.get_action().takes_values() {
            a.allow_negative_numbers(true)
        } else {
            a
        }
    };
    let cmd = Cli::command().mut_subcommands(move |s| s.mut_args(negative));
    Cli::from_arg_matches(&cmd.get_matches()).unwrap_or_else(|e| e.exit())
}

/// Runs the command line; returns the exit code.
pub fn run() -> i32 {
    let cli = parse();
    signal::install();
    let result = match cli.command {
        Command::Build(a) => build::run(a),
        Command::Adapters => adapters::run(),
        Command::Graph(a) => graph::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Optimize(a) => optimize::run(a),
        Command::Evaluate(a) => evaluate::run(a),
        Command::CheckRoute(a) => check_route::run(a),
        Command::Serve(a) => serve::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            errln!("error: {}", message(&e));
            exit_code(&e)
        }
    }
}

/// 2 for bad input, 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> i32 {
    match e.downcast_ref::<locspace::Error>() {
        Some(le) if le.is_bad_input() => 2,
        _ => 1,
    }
}
