//! The random-restart hill climber: one of the two yardsticks the default
//! search is measured against (with the greedy baseline). Deterministic for
//! a seed; never changes with the default search's knobs.

use super::params::check_settings;
use crate::error::Result;
use crate::optimize::rng::Rng;
use crate::optimize::score::evaluator::{Evaluator, Job};
use crate::optimize::space::Member;
use crate::optimize::space::Space;

/// One-landmark proposals per step of the hill climber.
const CLIMB_BATCH: usize = 8;

/// Proposals without improvement after which the hill climber restarts.
fn patience(n: usize) -> u64 {
    (5 * n).max(24) as u64
}

/// Random-restart hill climber with the same moves as the GA: from a random
/// placement, propose one-landmark mutations (a batch at a time, scored in
/// parallel), take the best proposal when it is at least as good, restart
/// after `patience` proposals without improvement. Values are ranked as the
/// GA ranks them ([`Space::rank`]: a placement that breaks the spacing below
/// any that keeps it). Spends exactly `budget` evaluations; returns the best
/// member found, or refuses when none kept the spacing.
pub fn hill_climb(
    space: &Space,
    ev: &mut Evaluator,
    n: usize,
    budget: u64,
    seed: u64,
) -> Result<Member> {
    check_settings(n, 2, budget)?;
    let mut rng = Rng::new(seed);
    let batch = CLIMB_BATCH;
    let patience = patience(n);
    let mut spent = 0u64;
    let mut best: Option<Member> = None;
    while spent < budget {
        let genes = space.sample_placement(n, &mut rng)?;
        let mut cur_scored = ev.evaluate(&genes.iter().map(|g| g.pos()).collect::<Vec<_>>())?;
        spent += 1;
        let mut cur = Member {
            value: space.rank(&genes, cur_scored.fitness.value),
            genes,
        };
        let mut stale = 0u64;
        while spent < budget && stale < patience {
            let k = batch.min((budget - spent) as usize);
            let mut props = Vec::with_capacity(k);
            for _ in 0..k {
                let mut g = cur.genes.clone();
                let i = rng.below(n);
                g[i] = space.mutate_spaced(&g, i, &mut rng)?;
                props.push(g);
            }
            let jobs: Vec<Job> = props
                .iter()
                .map(|g| Job {
                    positions: g.iter().map(|x| x.pos()).collect(),
                    base: Some(&cur_scored),
                })
                .collect();
            let mut scored = ev.evaluate_batch(&jobs)?;
            spent += k as u64;
            let values: Vec<f64> = props
                .iter()
                .zip(&scored)
                .map(|(g, s)| space.rank(g, s.fitness.value))
                .collect();
            let bi = (0..values.len())
                .max_by(|&a, &b| values[a].total_cmp(&values[b]).then(b.cmp(&a)))
                .expect("a batch");
            let bs = scored.swap_remove(bi);
            drop(scored);
            if values[bi] > cur.value {
                stale = 0;
            } else {
                stale += k as u64;
            }
            if values[bi] >= cur.value {
                cur = Member {
                    genes: props[bi].clone(),
                    value: values[bi],
                };
                cur_scored = bs;
            }
        }
        if best.as_ref().is_none_or(|b| cur.value > b.value) {
            best = Some(cur);
        }
    }
    let best = best.expect("budget > 0");
    space.check_spacing(&best.genes, budget)?;
    Ok(best)
}
