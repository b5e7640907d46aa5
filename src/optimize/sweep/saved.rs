//! What state.json holds: a sweep's settings, the runs it finished and the
//! run in progress, the warm starts, and the digests of its input files.
//! Plain data; checked by [`super::state`], run by the runner.

use super::record::RunResult;
use crate::optimize::score::evaluator::{Objective, RouteSpec};
use crate::optimize::search::candidate_search::LatticeWarmStart;
use crate::optimize::search::choice::Search;
use crate::optimize::search::driver::DriverState;
use crate::optimize::space::Gene;
use crate::scene::PlacementMode;
use serde::{Deserialize, Serialize};

/// What a sweep does.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepConfig {
    /// Numbers of landmarks, one run each.
    pub landmarks: Vec<usize>,
    /// Single placements (`Inside`, `Border`), one run each per n.
    pub modes: Vec<PlacementMode>,
    pub objective: Objective,
    pub seed: u64,
    /// Evaluations per run.
    pub budget: u64,
    pub population: usize,
    /// Cells along the longer side during the search (`None`: the scene's).
    pub search_resolution: Option<u32>,
    /// d_lim: the spacing factor K of the cost, and a hard constraint of
    /// the search (no returned placement has two landmarks closer). `None`:
    /// neither; the command line always gives one (the scene's
    /// `min_distance`, else [`default_min_distance`](crate::optimize::default_min_distance)).
    pub d_lim: Option<f64>,
    /// `--target`: the value of the objective (on the reported grid) to
    /// reach with as few landmarks as the range allows. The n are
    /// bracketed ([`super::target`]), each run warm-started from the
    /// returned placement of the largest n run below it.
    pub target: Option<f64>,
    /// `--route`: the route the `route` objective scores, and whose
    /// check-route fraction every result reports.
    pub route: Option<RouteSpec>,
    /// The search each run makes ([`Search`], resolved: never `auto` in a
    /// saved state).
    pub search: Search,
    /// Spacing of the candidate markers of [`Search::Lattice`], those the
    /// rows' bounds cover and the returned placements lie on (`None`: the
    /// scene's cell size).
    pub candidate_spacing: Option<f64>,
    /// `--existing`: the file the markers already installed were read
    /// from. `Some`: the saved scene's `[[landmarks]]` are those markers,
    /// kept where they are (and as they face) in every placement, counted
    /// in every value, gain and bound, and `landmarks` counts the markers
    /// added (0 allowed). `None`: the scene's own landmarks play no part.
    pub existing: Option<String>,
}

/// The run in progress.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurrentRun {
    pub n: usize,
    pub placement: PlacementMode,
    pub driver: DriverState,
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
    /// [`super::state::state_digest`] of the scene, the settings, the input
    /// files and the finished runs: a state edited by hand (a setting, a
    /// result, a landmark) is refused rather than continued under results
    /// that belong to other ones.
    pub digest: String,
    pub completed: Vec<RunResult>,
    pub current: Option<CurrentRun>,
    /// The returned placement of each finished run (the warm starts of
    /// `--target`).
    pub warm_starts: Vec<WarmStart>,
    /// The placement over candidates of each finished run
    /// ([`Search::Lattice`]; the warm starts of `--target`).
    pub lattice_warm_starts: Vec<LatticeWarmStart>,
    /// The bounds checked without a search (`--target` over candidates):
    /// which n the bracket ruled out, or could not.
    pub bound_checks: Vec<BoundCheck>,
    /// The files outside the scene text the results depend on (map YAML
    /// and image, masks) and their digests when the sweep started: a
    /// resume refuses a state whose files changed.
    pub inputs: Vec<InputFile>,
}

/// The best placement of a finished run, kept for the warm start of n + 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WarmStart {
    pub n: usize,
    pub placement: PlacementMode,
    pub genes: Vec<Gene>,
}

/// A file the results depend on (a map's YAML and image, a region's
/// mask), with the FNV-1a digest of its bytes when the sweep started.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputFile {
    pub path: String,
    pub digest: String,
}

/// The bound of one n and mode computed before (or instead of) its search
/// (`super::target`):
/// the first-order LP solve of the relaxation over the candidates on the
/// scene's grid, stopped as soon as it rules the target out or cannot
/// (state.json's and results.json's `bound_checks`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoundCheck {
    pub n: usize,
    pub placement: PlacementMode,
    /// An upper bound on the objective of any n of the candidates.
    pub bound: f64,
}
