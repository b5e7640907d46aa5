//! The greedy baseline: landmarks added one at a time, each the best of a
//! sample of spaced candidate positions, then improving single moves of the
//! result until the budget is spent. It is what the default search is
//! measured against (with the hill climber), and its construction is the
//! default search's first member ([`construct`], with the local search's
//! knobs).
//!
//! Deterministic for a seed: candidates are drawn on one thread in a fixed
//! order, scored in parallel, returned in order, and ties go to the first.
//! Never writes, never decides how a sweep's budget is spread.

use super::construct::{Built, Construction, Kept, Knobs, Poll, construct, per_step};
use super::params::check_settings;
use crate::error::Result;
use crate::optimize::rng::Rng;
use crate::optimize::score::evaluator::{Evaluator, Job};
use crate::optimize::space::Member;
use crate::optimize::space::Space;

/// Share of the greedy baseline's budget spent adding landmarks; the rest
/// goes to improving moves.
pub const CONSTRUCT_SHARE: f64 = 0.5;

/// One-landmark proposals per improving step (scored in parallel).
const MOVE_BATCH: usize = 8;

/// Improving single moves of `cur` until `budget` evaluations in all have
/// been spent (`cur.spent` included): batches of one-landmark moves, the
/// best taken when it is at least as good (ties too, so the search drifts
/// across the plateaus of a voxel-counted objective).
pub fn improve(
    space: &Space,
    ev: &mut Evaluator,
    mut cur: Built,
    budget: u64,
    rng: &mut Rng,
) -> Result<Built> {
    let n = cur.genes.len();
    while cur.spent < budget {
        let k = MOVE_BATCH.min((budget - cur.spent) as usize);
        let mut props = Vec::with_capacity(k);
        for _ in 0..k {
            let mut g = cur.genes.clone();
            let i = rng.below(n);
            g[i] = space.mutate_spaced(&g, i, rng)?;
            props.push(g);
        }
        let jobs: Vec<Job> = props
            .iter()
            .map(|g| Job {
                positions: g.iter().map(|x| x.pos()).collect(),
                base: Some(&cur.scored),
            })
            .collect();
        let mut scored = ev.evaluate_batch(&jobs)?;
        cur.spent += k as u64;
        let values: Vec<f64> = props
            .iter()
            .zip(&scored)
            .map(|(g, s)| space.rank(g, s.fitness.value))
            .collect();
        let bi = (0..k)
            .max_by(|&a, &b| values[a].total_cmp(&values[b]).then(b.cmp(&a)))
            .expect("a batch");
        let bs = scored.swap_remove(bi);
        drop(scored);
        if values[bi] >= cur.value {
            cur.scored = bs;
            cur.genes = props.swap_remove(bi);
            cur.value = values[bi];
        }
    }
    Ok(cur)
}

/// The greedy baseline: [`construct`] with [`CONSTRUCT_SHARE`] of the
/// budget, then [`improve`] with the rest. Spends `budget` evaluations
/// (or n, when the budget is smaller); returns the best placement, or
/// refuses when it breaks the spacing.
pub fn greedy(
    space: &Space,
    ev: &mut Evaluator,
    n: usize,
    budget: u64,
    seed: u64,
) -> Result<Member> {
    check_settings(n, 2, budget)?;
    let rng = Rng::new(seed);
    let per = per_step(budget, CONSTRUCT_SHARE, n);
    let mut c = Construction::new(&[], n, per, Knobs::BASELINE, rng);
    let built = construct(space, ev, &mut c, &mut Kept::default(), &mut |_| Poll::Go)?.ok_or_else(
        || crate::error::Error::Internal("the greedy construction stopped unasked".into()),
    )?;
    let mut rng = c.rng;
    let done = improve(space, ev, built, budget, &mut rng)?;
    let spent = done.spent;
    space.check_spacing(&done.genes, spent)?;
    Ok(Member {
        genes: done.genes,
        value: done.value,
    })
}
