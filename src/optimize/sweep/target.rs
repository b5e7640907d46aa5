//! `optimize --target X`: the fewest landmarks whose returned placement
//! reaches X. The sweep (`super::runner`) runs n upward and asks
//! `reached_below` before each run; this module says what was found
//! ([`target_outcome`]) and keeps the warm starts ([`super::saved::WarmStart`]). It never runs
//! a search itself.

use super::record::RunResult;
use super::saved::SweepConfig;
use crate::optimize::score::evaluator::Objective;
use crate::scene::PlacementMode;
use serde::{Deserialize, Serialize};

/// What a `--target` sweep found (results.json's `target`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetOutcome {
    pub objective: Objective,
    /// The value asked for.
    pub value: f64,
    /// The fewest landmarks whose best placement reaches it (`None`: no n
    /// of the range tried does).
    pub fewest: Option<usize>,
    /// The best value reached, by the run `best_n` / `best_mode`
    /// (with `fewest`, its run; else the best of all runs).
    pub best_value: f64,
    pub best_n: usize,
    #[serde(rename = "best_placement")]
    pub best_mode: PlacementMode,
    /// The scene file of that placement.
    pub scene_file: String,
    /// With the search over candidates: the fewest markers whose bound
    /// reaches the target, over those candidates on the search grid (no
    /// fewer can reach it there; `None`: no n in range can, or no bound).
    pub lower_bound_n: Option<usize>,
    /// Whether the bound was computed (the search over candidates ran).
    pub bounded: bool,
}

/// The outcome of a `--target` sweep from its results (`None` without a
/// target or results). Interrupted runs do not count as reaching it.
pub fn target_outcome(results: &[RunResult], config: &SweepConfig) -> Option<TargetOutcome> {
    let x = config.target?;
    let whole = || results.iter().filter(|r| !r.interrupted);
    let reached = whole()
        .filter(|r| r.value >= x)
        .min_by(|a, b| a.n.cmp(&b.n).then(b.value.total_cmp(&a.value)));
    let pick = reached.or_else(|| {
        results
            .iter()
            .max_by(|a, b| a.value.total_cmp(&b.value).then(b.n.cmp(&a.n)))
    })?;
    Some(TargetOutcome {
        objective: config.objective,
        value: x,
        fewest: reached.map(|r| r.n),
        best_value: pick.value,
        best_n: pick.n,
        best_mode: pick.placement,
        scene_file: pick.scene_file.clone(),
        lower_bound_n: results
            .iter()
            .find_map(|r| r.lattice.as_ref())
            .and_then(|l| l.lower_bound_n),
        bounded: results.iter().any(|r| r.lattice.is_some()),
    })
}

/// Whether a `--target` sweep already reached its target with fewer than
/// `n` landmarks (then no larger n is tried).
pub(crate) fn reached_below(done: &[RunResult], config: &SweepConfig, n: usize) -> bool {
    config.target.is_some_and(|x| {
        done.iter()
            .any(|r| r.n < n && !r.interrupted && r.value >= x)
    })
}
