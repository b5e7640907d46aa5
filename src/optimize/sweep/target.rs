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
    /// With the search over candidates: the fewest n of the range that the
    /// rows' own bounds leave possible ([`fewest_by_bound`]): no placement
    /// of fewer of those candidates reaches the target on the grid the
    /// bounds cover; `None`: no n of the range can, or no bound.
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
        lower_bound_n: fewest_by_bound(results, &config.landmarks, &config.modes, x),
        bounded: results.iter().any(|r| r.lattice.is_some()),
    })
}

/// The fewest n of `range` whose bound may reach `x`, from the rows' own
/// bounds (`bound`, the bound of the row's search over candidates). Per
/// mode: the first n of the range above every n whose row's bound is below
/// `x` (the best value of n' candidates is at most that of n >= n', so a
/// bound below `x` at n rules out every n' <= n); the least over the modes.
/// So every row whose bound is below `x` has n below it. `None`: in every
/// mode some row at the range's end is ruled out.
pub fn fewest_by_bound(
    results: &[RunResult],
    range: &[usize],
    modes: &[PlacementMode],
    x: f64,
) -> Option<usize> {
    modes
        .iter()
        .filter_map(|&m| {
            let ruled_out = results
                .iter()
                .filter(|r| r.placement == m && r.bound.is_some_and(|b| b < x))
                .map(|r| r.n)
                .max();
            match ruled_out {
                Some(below) => range.iter().copied().filter(|&n| n > below).min(),
                None => range.iter().copied().min(),
            }
        })
        .min()
}

/// Whether a `--target` sweep already reached its target with fewer than
/// `n` landmarks (then no larger n is tried).
pub(crate) fn reached_below(done: &[RunResult], config: &SweepConfig, n: usize) -> bool {
    config.target.is_some_and(|x| {
        done.iter()
            .any(|r| r.n < n && !r.interrupted && r.value >= x)
    })
}
