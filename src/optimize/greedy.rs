//! The greedy baseline: landmarks added one at a time, each the best of a
//! sample of spaced candidate positions, then improving single moves of the
//! result until the budget is spent. It is what the default search is
//! measured against (with the hill climber), and its construction is the
//! default search's first member ([`construct`]).
//!
//! Deterministic for a seed: candidates are drawn on one thread in a fixed
//! order, scored in parallel, returned in order, and ties go to the first.
//! Never writes, never decides how a sweep's budget is spread.

use super::fitness::{Evaluator, Job, Scored};
use super::ga::{Member, check_settings};
use super::rng::Rng;
use super::space::{Gene, Space};
use crate::error::Result;

/// Share of the greedy baseline's budget spent adding landmarks; the rest
/// goes to improving moves.
pub const CONSTRUCT_SHARE: f64 = 0.5;

/// Candidates of a construction step scored at once (and held with their
/// counts): a bound on memory whatever the budget. The best of a step is
/// the first of the best whatever the chunks.
pub(super) const SAMPLE_BATCH: usize = 64;

/// One-landmark proposals per improving step (scored in parallel).
const MOVE_BATCH: usize = 8;

/// A placement under construction: its genes and their scored counts.
pub struct Built {
    pub genes: Vec<Gene>,
    pub scored: Scored,
    pub value: f64,
    /// Evaluations spent.
    pub spent: u64,
}

/// A construction candidate's key: its rank, then its voxels seen by at
/// least `k` landmarks ([`key_order`]).
pub(super) type Key = (f64, u64);

/// Each candidate's rank and its voxels seen by at least `k` landmarks
/// (k <= l), the construction's keys. The coverage decides between
/// candidates while fewer landmarks are placed than a voxel needs (every
/// candidate's objective is then 0), so that the first landmarks go where
/// they overlap most with each other rather than to the first candidate
/// drawn. Counted in parallel (a pass over each candidate's counts, which
/// on one thread left the others idle between batches; none at k = l).
fn keys(space: &Space, cands: &[Vec<Gene>], scored: &[Scored], k: u8, l: u8) -> Result<Vec<Key>> {
    use rayon::prelude::*;
    cands
        .par_iter()
        .zip(scored)
        .map(|(g, s)| Ok((space.rank(g, s.fitness.value), s.voxels_at_least(k, l)?)))
        .collect()
}

/// A construction step's candidates scored from `base`: every one's score
/// and key (rank, then voxels covered at `k`), and the index of the best,
/// the first of equals (shared with [`super::ils`]'s construction).
pub(super) fn best_of(
    space: &Space,
    ev: &mut Evaluator,
    cands: &[Vec<Gene>],
    base: Option<&Scored>,
    k: u8,
) -> Result<(Vec<Scored>, usize, Vec<Key>)> {
    let jobs: Vec<Job> = cands
        .iter()
        .map(|g| Job {
            positions: g.iter().map(|x| x.pos()).collect(),
            base,
        })
        .collect();
    let scored = ev.evaluate_batch(&jobs)?;
    let l = ev.engine.env.sensor.min_landmarks.min(255) as u8;
    let keys = keys(space, cands, &scored, k, l)?;
    let bi = (0..keys.len())
        .max_by(|&a, &b| key_order(keys[a], keys[b]).then(b.cmp(&a)))
        .ok_or_else(|| {
            crate::error::Error::Internal("a construction step without candidates".into())
        })?;
    Ok((scored, bi, keys))
}

/// The order of construction keys: rank, then coverage.
pub(super) fn key_order(x: Key, y: Key) -> std::cmp::Ordering {
    x.0.total_cmp(&y.0).then(x.1.cmp(&y.1))
}

/// Adds landmarks to `start` (none, or a warm start) until there are `n`,
/// each the best of `per_step` candidates drawn by [`Space::sample_beside`]
/// (so the spacing is kept whenever the draws allow), scored from the
/// placement so far. `keep_going(evaluations so far)` is asked between
/// steps; `None` when it said no (the evaluator's buffers handed back).
/// Spends `per_step` evaluations per landmark added (at least one).
pub fn construct(
    space: &Space,
    ev: &mut Evaluator,
    start: &[Gene],
    n: usize,
    per_step: usize,
    rng: &mut Rng,
    keep_going: &mut dyn FnMut(u64) -> bool,
) -> Result<Option<Built>> {
    let per_step = per_step.max(1);
    let l = ev.engine.env.sensor.min_landmarks.clamp(1, 255) as u8;
    let mut genes: Vec<Gene> = start.to_vec();
    let mut base: Option<Scored> = None;
    let mut value = f64::NEG_INFINITY;
    let mut spent = 0u64;
    while genes.len() < n || base.is_none() {
        let adding = genes.len() < n;
        let k = ((genes.len() + adding as usize).min(u8::MAX as usize) as u8).min(l);
        let mut left = if adding { per_step } else { 1 };
        let mut chosen: Option<(Vec<Gene>, Scored, Key)> = None;
        while left > 0 {
            if spent > 0 && !keep_going(spent) {
                base.into_iter().for_each(|s| ev.recycle(s));
                chosen.into_iter().for_each(|c| ev.recycle(c.1));
                return Ok(None);
            }
            let m = left.min(SAMPLE_BATCH);
            left -= m;
            let mut cands = Vec::with_capacity(m);
            for _ in 0..m {
                let mut g = genes.clone();
                if adding {
                    g.push(space.sample_beside(&genes, rng)?);
                }
                cands.push(g);
            }
            let (mut scored, bi, keys) = best_of(space, ev, &cands, base.as_ref(), k)?;
            spent += cands.len() as u64;
            let s = scored.swap_remove(bi);
            scored.into_iter().for_each(|s| ev.recycle(s));
            // The first of the best: a later chunk wins only when better.
            if chosen
                .as_ref()
                .is_none_or(|c| key_order(keys[bi], c.2).is_gt())
            {
                if let Some(old) = chosen.replace((cands.swap_remove(bi), s, keys[bi])) {
                    ev.recycle(old.1);
                }
            } else {
                ev.recycle(s);
            }
        }
        let (g, s, key) = chosen.expect("at least one chunk");
        if let Some(old) = base.replace(s) {
            ev.recycle(old);
        }
        genes = g;
        value = key.0;
    }
    Ok(Some(Built {
        genes,
        scored: base.expect("at least one step"),
        value,
        spent,
    }))
}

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
        scored.into_iter().for_each(|s| ev.recycle(s));
        if values[bi] >= cur.value {
            ev.recycle(std::mem::replace(&mut cur.scored, bs));
            cur.genes = props.swap_remove(bi);
            cur.value = values[bi];
        } else {
            ev.recycle(bs);
        }
    }
    Ok(cur)
}

/// Candidates per added landmark when `share` of `budget` goes to adding
/// `adding` landmarks.
pub fn per_step(budget: u64, share: f64, adding: usize) -> usize {
    ((budget as f64 * share) as usize / adding.max(1)).max(1)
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
    let mut rng = Rng::new(seed);
    let per = per_step(budget, CONSTRUCT_SHARE, n);
    let built = construct(space, ev, &[], n, per, &mut rng, &mut |_| true)?.ok_or_else(|| {
        crate::error::Error::Internal("the greedy construction stopped unasked".into())
    })?;
    let done = improve(space, ev, built, budget, &mut rng)?;
    let spent = done.spent;
    ev.recycle(done.scored);
    space.check_spacing(&done.genes, spent)?;
    Ok(Member {
        genes: done.genes,
        value: done.value,
    })
}
