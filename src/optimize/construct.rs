//! The first member of the default search ([`super::ils`]): the greedy
//! baseline's construction ([`greedy::construct`]) with each new landmark
//! refined in place, and lazy candidates: the best spots the landmark
//! before did not take are offered again to the next (`IlsParams::reuse`).
//!
//! Owns the construction's sampling, refinement and pool; never decides a
//! budget, never writes.

use super::fitness::{Evaluator, Scored};
use super::greedy::{self, Key};
use super::ils::{IlsParams, step_spaced};
use super::rng::Rng;
use super::space::{Gene, Space};
use crate::error::Result;

/// Steps per batch while a new landmark is refined ([`construct`]).
const REFINE_BATCH: usize = 4;

/// Spots a new landmark's sample leaves for the next ([`construct`]): the
/// most kept, a bound on memory whatever the budget.
const POOL_MAX: usize = 4096;

/// Adds a chunk of a new landmark's sample (numbered from `first` in the
/// order drawn) to `seen`: each candidate's new landmark (its last gene)
/// with its key, kept best first, equals in the order drawn, at most
/// [`POOL_MAX`] + 1 of them (the chosen one among them).
fn keep_best(seen: &mut Vec<(usize, Gene, Key)>, first: usize, cands: &[Vec<Gene>], keys: &[Key]) {
    seen.extend(
        cands
            .iter()
            .zip(keys)
            .enumerate()
            .map(|(j, (c, &k))| (first + j, *c.last().expect("a new landmark"), k)),
    );
    seen.sort_by(|a, b| greedy::key_order(b.2, a.2).then(a.0.cmp(&b.0)));
    seen.truncate(POOL_MAX + 1);
}

/// The spots of `seen` ([`keep_best`]) but the chosen one (number
/// `chosen`), best first, at most [`POOL_MAX`].
fn unchosen(seen: Vec<(usize, Gene, Key)>, chosen: usize) -> Vec<(Gene, Key)> {
    let mut out: Vec<(Gene, Key)> = seen
        .into_iter()
        .filter(|&(j, _, _)| j != chosen)
        .map(|(_, g, k)| (g, k))
        .collect();
    out.truncate(POOL_MAX);
    out
}

/// At most `r` candidates for the next landmark of `genes` from `pool`
/// ([`unchosen`] of the landmark before), in its order, those at least
/// d_lim from every landmark of `genes`.
fn from_pool(space: &Space, genes: &[Gene], pool: &[(Gene, Key)], r: usize) -> Vec<Vec<Gene>> {
    pool.iter()
        .filter(|(g, _)| space.clear_of(genes, usize::MAX, g.pos()))
        .take(r)
        .map(|(g, _)| {
            let mut c = genes.to_vec();
            c.push(*g);
            c
        })
        .collect()
}

/// The greedy construction with each new landmark refined in place: of its
/// `per_step` candidates, a `1 - p.refine` share sampled and the rest
/// Gaussian steps around the best so far, a few at a time, so that the
/// next landmark is added beside a placement that is locally good rather
/// than the best of a sample. Of the sampled ones a `p.reuse` share are
/// the best candidates the landmark before did not take (lazy greedy: a
/// good spot for one more landmark stays good for the next, so the sample
/// that is scored is in effect larger), the rest drawn anywhere
/// ([`Space::sample_beside`], as [`greedy::construct`] does). Spends
/// `per_step` evaluations per landmark added (at least one); `None` when
/// `keep_going` said no.
#[allow(clippy::too_many_arguments)]
pub fn construct(
    space: &Space,
    ev: &mut Evaluator,
    start: &[Gene],
    n: usize,
    per_step: usize,
    p: &IlsParams,
    rng: &mut Rng,
    keep_going: &mut dyn FnMut(u64) -> bool,
) -> Result<Option<greedy::Built>> {
    let refine = p.refine;
    let per_step = per_step.max(1);
    // The last landmark's sampled candidates that were not chosen, best
    // first, with their keys.
    let mut pool: Vec<(Gene, Key)> = Vec::new();
    let steps = ((per_step as f64 * refine.clamp(0.0, 1.0)) as usize).min(per_step - 1);
    let l = ev.engine.env.sensor.min_landmarks.clamp(1, 255) as u8;
    let mut genes: Vec<Gene> = start.to_vec();
    let mut base: Option<Scored> = None;
    let mut spent = 0u64;
    let mut best_key = (f64::NEG_INFINITY, 0u64);
    while genes.len() < n || base.is_none() {
        let adding = genes.len() < n;
        let k = (genes.len() + adding as usize).min(u8::MAX as usize) as u8;
        let k = k.min(l);
        // The new landmark's candidates: a sample, then steps around the best.
        let mut chosen: Option<(Vec<Gene>, Scored, Key)> = None;
        let mut left = if adding { per_step } else { 1 };
        let mut sample = if adding { per_step - steps } else { 1 };
        // The sample in the order drawn: first the spots the landmark before
        // left, then draws; scored a chunk at a time.
        let r = (sample as f64 * p.reuse.clamp(0.0, 1.0)) as usize;
        let mut reused = if adding && r > 0 {
            from_pool(space, &genes, &std::mem::take(&mut pool), r)
        } else {
            Vec::new()
        }
        .into_iter();
        let (mut drawn, mut seen, mut sample_best) = (0usize, Vec::new(), 0usize);
        let sigma = 0.04;
        while left > 0 {
            if spent > 0 && !keep_going(spent) {
                base.into_iter().for_each(|s| ev.recycle(s));
                chosen.into_iter().for_each(|c| ev.recycle(c.1));
                return Ok(None);
            }
            let m = if sample > 0 {
                sample.min(greedy::SAMPLE_BATCH)
            } else {
                REFINE_BATCH.min(left)
            };
            let sampling = sample > 0 && adding;
            let mut cands: Vec<Vec<Gene>> = if sampling {
                reused.by_ref().take(m).collect()
            } else {
                Vec::with_capacity(m)
            };
            for _ in cands.len()..m {
                let mut g = genes.clone();
                match (&chosen, sample > 0 || !adding) {
                    (Some((c, _, _)), false) => {
                        let i = c.len() - 1;
                        let scale = sigma * [0.25, 1.0, 4.0][rng.below(3)];
                        let mut c = c.clone();
                        c[i] = step_spaced(space, &c, i, scale, rng)?;
                        g = c;
                    }
                    _ if adding => g.push(space.sample_beside(&genes, rng)?),
                    _ => {}
                }
                cands.push(g);
            }
            sample -= m.min(sample);
            left -= m;
            // Ranks, ties broken by coverage, as in [`greedy::construct`].
            let (mut scored, bi, keys) = greedy::best_of(space, ev, &cands, base.as_ref(), k)?;
            let key = keys[bi];
            if sampling && p.reuse > 0.0 {
                keep_best(&mut seen, drawn, &cands, &keys);
            }
            spent += cands.len() as u64;
            let s = scored.swap_remove(bi);
            scored.into_iter().for_each(|s| ev.recycle(s));
            // Ties go to the newer in the refinement (it drifts across
            // plateaus), to the first drawn in the sample.
            let better = |c: &(Vec<Gene>, Scored, Key)| {
                let o = greedy::key_order(key, c.2);
                if sampling { o.is_gt() } else { o.is_ge() }
            };
            if chosen.as_ref().is_none_or(better) {
                if sampling {
                    sample_best = drawn + bi;
                }
                if let Some(old) = chosen.replace((cands.swap_remove(bi), s, key)) {
                    ev.recycle(old.1);
                }
            } else {
                ev.recycle(s);
            }
            if sampling {
                drawn += m;
            }
        }
        if adding && p.reuse > 0.0 {
            pool = unchosen(seen, sample_best);
        }
        let (g, s, key) = chosen.expect("at least one batch");
        if let Some(old) = base.replace(s) {
            ev.recycle(old);
        }
        genes = g;
        best_key = key;
    }
    Ok(Some(greedy::Built {
        genes,
        scored: base.expect("at least one step"),
        value: best_key.0,
        spent,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::space::default_min_distance;
    use crate::scene::{Placement, Scene, SceneOverrides};

    #[test]
    fn the_construction_offers_the_best_unchosen_candidates_that_keep_the_spacing() {
        let s = Scene::default_scene(&SceneOverrides::default()).unwrap();
        let d = default_min_distance(&s);
        let space = Space::new(&s, Placement::Inside).with_min_distance(Some(d));
        let at = |x: f64, y: f64| Gene { x, y, s: None };
        let placed = vec![at(1.0, 1.0)];
        let news = [
            at(2.0, 2.0),
            at(3.0, 1.0),
            at(1.0, 1.0 + d / 2.0),
            at(4.0, 2.0),
        ];
        let cands: Vec<Vec<Gene>> = news
            .iter()
            .map(|g| {
                let mut c = placed.clone();
                c.push(*g);
                c
            })
            .collect();
        let keys = [(5.0, 0), (7.0, 1), (9.0, 0), (7.0, 3)];
        // Candidate 1 was chosen; the others best first, ties by coverage.
        let mut seen = Vec::new();
        keep_best(&mut seen, 0, &cands, &keys);
        let pool = unchosen(seen, 1);
        let order: Vec<Gene> = pool.iter().map(|(g, _)| *g).collect();
        assert_eq!(order, vec![news[2], news[3], news[0]]);
        // The next landmark goes beside [placed, news[1]]: news[2] is
        // within d_lim of placed[0] and is skipped.
        let now = vec![placed[0], news[1]];
        let offered = from_pool(&space, &now, &pool, 5);
        let last: Vec<Gene> = offered.iter().map(|c| *c.last().unwrap()).collect();
        assert_eq!(last, vec![news[3], news[0]]);
        assert!(offered.iter().all(|c| c[..2] == now[..]));
        assert_eq!(from_pool(&space, &now, &pool, 1).len(), 1);
        assert!(from_pool(&space, &now, &pool, 0).is_empty());
    }
}
