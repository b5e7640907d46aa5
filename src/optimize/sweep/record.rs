//! What a sweep records of each run (results.json's rows, DESIGN section
//! 8): the returned placement, its values on both grids, the re-ranked
//! candidates and the measures. Plain data; the sweep fills it, the output
//! layer writes it.

use super::rerank::Finalist;
use crate::engine::Engine;
use crate::measures::Measures;
use crate::optimize::score::evaluator::Objective;
use crate::scene::PlacementMode;
use serde::{Deserialize, Serialize};

/// Measures of a placement on one grid: the grid, and the build's
/// [`Measures`] as they are (without the list of components).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeasureRow {
    /// [nx, ny, layers].
    pub grid: [usize; 3],
    #[serde(flatten)]
    pub measures: Measures,
}

impl MeasureRow {
    pub(super) fn new(engine: &Engine, mut measures: Measures) -> MeasureRow {
        let g = engine.grid();
        measures.component_list = Vec::new();
        MeasureRow {
            grid: [g.nx, g.ny, g.layers],
            measures,
        }
    }
}

/// The outcome of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The markers placed (added to those already installed).
    pub n: usize,
    /// Markers already installed (`--existing`), kept: the first
    /// `existing` of `landmarks`; 0 without.
    pub existing: usize,
    /// Markers added: `n`, the rest of `landmarks`.
    pub added: usize,
    pub placement: PlacementMode,
    pub objective: Objective,
    /// The placement returned: the best on the reported grid of the
    /// run's re-ranked candidates (the markers already installed first).
    pub landmarks: Vec<[f64; 2]>,
    /// [nx, ny, layers] of the grid searched on.
    pub search_grid: [usize; 3],
    /// [nx, ny, layers] of the grid reported on (the scene's).
    pub reported_grid: [usize; 3],
    /// The objective of the returned placement on the reported grid.
    pub value: f64,
    /// The objective of the returned placement on the search grid.
    pub search_value: f64,
    /// The best objective the search reached on its grid (that of
    /// `finalists[0]`).
    pub search_best_value: f64,
    /// The finalists re-ranked, best searched first (results.json's
    /// `candidates`).
    #[serde(rename = "candidates")]
    pub finalists: Vec<Finalist>,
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
    /// With `--route`: the route's localized fraction for the returned
    /// placement by check-route's pose test (the final judge).
    pub route_check_fraction: Option<f64>,
    /// With the search over candidates: the upper bound on the objective
    /// of any n of its candidates on the scene's grid (compare with
    /// `value`, on that grid; not a bound off the candidates, where the
    /// returned placement may lie: `certify`). The search grid's
    /// is `lattice.bound`.
    pub bound: Option<f64>,
    /// What the search over candidates found ([`crate::optimize::search::candidate_search::LatticeRecord`]).
    pub lattice: Option<crate::optimize::search::candidate_search::LatticeRecord>,
    pub scene_file: String,
    pub picture: String,
}
