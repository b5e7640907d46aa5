//! Subcommands and the flags they share. One file per subcommand.

mod adapters;
mod build;
mod evaluate;
mod graph;
mod optimize;
mod plan;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};
use locspace::{BackendChoice, Scene, SceneOverrides};
use std::path::PathBuf;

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
    /// Optimise landmark placements with a genetic algorithm (paper section 4).
    Optimize(optimize::OptimizeArgs),
    /// Measures and cost of the scene's landmarks or of many placements (JSON lines).
    Evaluate(evaluate::EvaluateArgs),
}

/// The scene and the values that override it.
#[derive(Args, Clone, Debug)]
pub struct SceneArgs {
    /// Scene file (TOML); the embedded U-shaped hall when omitted.
    pub scene: Option<PathBuf>,
    /// Cells along the longer side of the workspace.
    #[arg(long)]
    pub resolution: Option<u32>,
    /// Cell size in scene units (instead of --resolution).
    #[arg(long, conflicts_with = "resolution")]
    pub cell_size: Option<f64>,
    /// Layer width in degrees (must divide 360).
    #[arg(long = "theta-step")]
    pub theta_step: Option<f64>,
    /// Sensor opening in degrees.
    #[arg(long)]
    pub fov: Option<f64>,
    /// Sensor range in scene units, or "inf".
    #[arg(long)]
    pub range: Option<String>,
    /// Landmarks needed to localize (l).
    #[arg(long = "min-landmarks")]
    pub min_landmarks: Option<u32>,
    /// d_lim of the placement cost (default: the scene's [optimize] min_distance).
    #[arg(long = "min-distance")]
    pub min_distance: Option<f64>,
}

impl SceneArgs {
    /// Loads the scene with the overrides applied.
    pub fn load(&self) -> Result<Scene> {
        let range = match self.range.as_deref() {
            None => None,
            Some(r) if r.trim().eq_ignore_ascii_case("inf") => Some(None),
            Some(r) => Some(Some(r.trim().parse::<f64>().map_err(|_| {
                locspace::Error::Usage(format!("--range {r}: give a number > 0 or inf"))
            })?)),
        };
        let ov = SceneOverrides {
            resolution: self.resolution,
            cell_size: self.cell_size,
            theta_step_deg: self.theta_step,
            fov_deg: self.fov,
            range,
            min_landmarks: self.min_landmarks,
            min_distance: self.min_distance,
        };
        Ok(Scene::load_or_default(self.scene.as_deref(), &ov)?)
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
    /// The adapter name asked for, from the flag or WGPU_ADAPTER_NAME.
    pub fn adapter_name(&self) -> Option<String> {
        self.adapter.clone().or_else(|| {
            std::env::var("WGPU_ADAPTER_NAME")
                .ok()
                .filter(|s| !s.is_empty())
        })
    }

    /// Opens the engine, printing the backend notice if any.
    pub fn engine(&self, scene: &Scene) -> Result<locspace::Engine> {
        let e = locspace::Engine::new(scene, self.backend, self.adapter_name().as_deref())?;
        if let Some(n) = &e.notice {
            eprintln!("{n}");
        }
        Ok(e)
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

/// Runs the command line; returns the exit code.
pub fn run() -> i32 {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Build(a) => build::run(a),
        Command::Adapters => adapters::run(),
        Command::Graph(a) => graph::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Optimize(a) => optimize::run(a),
        Command::Evaluate(a) => evaluate::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            exit_code(&e)
        }
    }
}

/// 2 for bad input, 1 otherwise.
pub fn exit_code(e: &anyhow::Error) -> i32 {
    match e.downcast_ref::<locspace::Error>() {
        Some(
            locspace::Error::Parse { .. }
            | locspace::Error::Invalid { .. }
            | locspace::Error::Parameter { .. }
            | locspace::Error::GridTooLarge { .. }
            | locspace::Error::Usage(_)
            | locspace::Error::Io { .. },
        ) => 2,
        _ => 1,
    }
}
