//! Re-ranking on the reported grid: the search may run on a grid coarser
//! than the scene's, where the objective can differ a lot (one component at
//! 128 cells, ten at 256), so the best few distinct placements of a run
//! (its finalists) are scored again on the grid the result is reported on
//! and the best THERE is returned: the objective maximised is the one
//! reported.
//!
//! Never searches and never writes; it only picks among what a run found.

use crate::error::Result;
use crate::optimize::score::evaluator::{Evaluator, Job};
use crate::optimize::search::driver::DriverState;
use crate::optimize::space::Member;
use crate::optimize::space::Space;
use serde::{Deserialize, Serialize};

/// Finalists of a run: placements scored again on the reported grid.
pub const RERANK: usize = 8;

/// A finalist: one placement re-ranked, as results.json lists it (under
/// `candidates`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Finalist {
    pub landmarks: Vec<[f64; 2]>,
    /// The objective on the search grid.
    pub search_value: f64,
    /// The objective on the reported grid.
    pub reported_value: f64,
}

/// Up to `k` distinct placements that keep the spacing: the run's best,
/// then the population, best first (a placement and its permutation are
/// one).
pub fn finalists(state: &DriverState, space: &Space, k: usize) -> Vec<Member> {
    let key = |m: &Member| {
        let mut v: Vec<(u64, u64)> = m
            .genes
            .iter()
            .map(|g| (g.x.to_bits(), g.y.to_bits()))
            .collect();
        v.sort_unstable();
        v
    };
    let mut out: Vec<Member> = Vec::new();
    let mut keys = Vec::new();
    for m in state.best.iter().chain(&state.population) {
        if out.len() >= k {
            break;
        }
        let kk = key(m);
        if space.keeps_spacing(&m.genes) && !keys.contains(&kk) {
            keys.push(kk);
            out.push(m.clone());
        }
    }
    out
}

/// Scores `cands` on the reported grid (`reported`; `None` when the search
/// ran on it, and the search values stand) and returns the index of the
/// best there (the better searched one on a tie) with every candidate's
/// values, in the order given.
pub fn rerank(
    cands: &[Member],
    reported: Option<&mut Evaluator>,
) -> Result<(usize, Vec<Finalist>)> {
    let values: Vec<f64> = match reported {
        None => cands.iter().map(|m| m.value).collect(),
        Some(ev) => {
            let jobs: Vec<Job> = cands.iter().map(|m| Job::fresh(m.positions())).collect();
            let scored = ev.evaluate_batch(&jobs)?;
            scored.iter().map(|s| s.fitness.value).collect()
        }
    };
    let mut best = 0;
    for (i, v) in values.iter().enumerate() {
        if *v > values[best] {
            best = i;
        }
    }
    let listed = cands
        .iter()
        .zip(&values)
        .map(|(m, &v)| Finalist {
            landmarks: m.positions().iter().map(|p| [p.x, p.y]).collect(),
            search_value: m.value,
            reported_value: v,
        })
        .collect();
    Ok((best, listed))
}
