//! The one greedy construction: landmarks added to a start (none, or a
//! warm start) one at a time, each the best of a sample of spaced
//! candidates scored from the placement so far. Two knobs turn the
//! baseline's construction (both 0: the greedy baseline's, and the GA's
//! first member) into the local search's (`IlsParams::refine`, `reuse`):
//! each new landmark refined in place by Gaussian steps around the best so
//! far, and lazy candidates, the best spots the landmark before did not
//! take offered again to the next.
//!
//! A construction is resumable: its progress ([`Construction`]) is plain
//! data, updated at every chunk boundary, so a construction stopped between
//! two chunks (a stop request, or a checkpoint due) is saved with the run
//! and goes on from there with the same draws and scores.
//!
//! Owns the construction's sampling, refinement, pool and progress; never
//! decides a budget, never writes.

use super::moves::step_spaced;
use crate::error::Result;
use crate::optimize::rng::Rng;
use crate::optimize::score::evaluator::{Evaluator, Job, Scored};
use crate::optimize::space::{Gene, Space};
use serde::{Deserialize, Serialize};

/// Candidates of a construction step scored at once (and held with their
/// counts): a bound on memory whatever the budget. The best of a step is
/// the first of the best whatever the chunks.
pub(super) const SAMPLE_BATCH: usize = 64;

/// Steps per batch while a new landmark is refined.
const REFINE_BATCH: usize = 4;

/// Spots a new landmark's sample leaves for the next: the most kept, a
/// bound on memory whatever the budget.
const POOL_MAX: usize = 4096;

/// Step scale of the refinement, a fraction of the workspace's extent.
const REFINE_SIGMA: f64 = 0.04;

/// A placement built: its genes and their scored counts.
pub struct Built {
    pub genes: Vec<Gene>,
    pub scored: Scored,
    pub value: f64,
    /// Evaluations spent.
    pub spent: u64,
}

/// Candidates per added landmark when `share` of `budget` goes to adding
/// `adding` landmarks.
pub fn per_step(budget: u64, share: f64, adding: usize) -> usize {
    ((budget as f64 * share) as usize / adding.max(1)).max(1)
}

/// A construction candidate's key: its rank, then its voxels seen by at
/// least `k` landmarks (ordered by `key_order`).
pub type Rank = (f64, u64);

/// What a construction answers at a chunk boundary ([`construct`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Poll {
    /// Go on.
    Go,
    /// Hand the progress over (a checkpoint is due), then go on.
    Save,
    /// Stop (the progress is kept).
    Stop,
}

/// A construction's knobs (both 0: the greedy baseline's).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Knobs {
    /// Share of each new landmark's candidates that are steps around the
    /// best so far.
    pub refine: f64,
    /// Share of each new landmark's sampled candidates that are the best
    /// unchosen ones of the landmark before.
    pub reuse: f64,
}

impl Knobs {
    /// The greedy baseline's construction: every candidate drawn afresh.
    pub const BASELINE: Knobs = Knobs {
        refine: 0.0,
        reuse: 0.0,
    };
}

/// A construction in progress, as saved with its run (plain data: what a
/// resumed construction goes on from).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Construction {
    /// Landmarks to place, and candidates per added landmark.
    pub n: usize,
    pub per_step: usize,
    pub knobs: Knobs,
    /// The construction's own stream (the run's, when it began).
    pub rng: Rng,
    /// The placement so far.
    pub genes: Vec<Gene>,
    /// Whether `genes` were scored (false before the first step ends).
    pub scored: bool,
    /// Evaluations spent so far.
    pub spent: u64,
    /// The key of `genes` once scored.
    pub key: Option<Rank>,
    /// The last landmark's sampled candidates that were not chosen, best
    /// first, with their keys.
    pub pool: Vec<(Gene, Rank)>,
    /// The landmark being added, when a step is under way.
    pub step: Option<Step>,
}

/// One landmark's step in progress.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// The best candidate so far and its key.
    pub chosen: Option<(Vec<Gene>, Rank)>,
    /// Candidates still to score, and of them still to sample.
    pub left: usize,
    pub sample: usize,
    /// Spots of the pool still to offer (the new landmark of each).
    pub reused: Vec<Gene>,
    /// Sampled candidates scored, the best of them (by number), and the
    /// best spots seen (`keep_best`).
    pub drawn: usize,
    pub sample_best: usize,
    pub seen: Vec<(usize, Gene, Rank)>,
}

/// The scored counts a construction holds in memory (not saved: scored
/// again from the genes when a construction is resumed).
#[derive(Default)]
pub struct Kept {
    /// The [`Construction::spent`] they belong to.
    at: Option<u64>,
    base: Option<Scored>,
    chosen: Option<Scored>,
}

impl Kept {
    /// Drops the counts (their buffers go back to the evaluator).
    pub fn clear(&mut self) {
        (self.base, self.chosen, self.at) = (None, None, None);
    }
}

impl Construction {
    /// A construction adding landmarks to `start` until there are `n`,
    /// `per_step` candidates each (at least one).
    pub fn new(start: &[Gene], n: usize, per_step: usize, knobs: Knobs, rng: Rng) -> Construction {
        Construction {
            n,
            per_step: per_step.max(1),
            knobs,
            rng,
            genes: start.to_vec(),
            scored: false,
            spent: 0,
            key: None,
            pool: Vec::new(),
            step: None,
        }
    }

    /// Every landmark placed and scored.
    pub fn done(&self) -> bool {
        self.genes.len() >= self.n && self.scored && self.step.is_none()
    }

    /// A new landmark's step (or, with all placed, the start's scoring).
    fn begin(&mut self, space: &Space) -> Step {
        let adding = self.genes.len() < self.n;
        let steps = ((self.per_step as f64 * self.knobs.refine.clamp(0.0, 1.0)) as usize)
            .min(self.per_step - 1);
        let sample = if adding { self.per_step - steps } else { 1 };
        // The sample in the order drawn: first the spots the landmark
        // before left, then draws.
        let r = (sample as f64 * self.knobs.reuse.clamp(0.0, 1.0)) as usize;
        let reused = if adding && r > 0 {
            from_pool(space, &self.genes, &std::mem::take(&mut self.pool), r)
                .into_iter()
                .map(|c| *c.last().expect("a new landmark"))
                .collect()
        } else {
            Vec::new()
        };
        Step {
            chosen: None,
            left: if adding { self.per_step } else { 1 },
            sample,
            reused,
            drawn: 0,
            sample_best: 0,
            seen: Vec::new(),
        }
    }
}

/// Each candidate's rank and its voxels seen by at least `k` landmarks
/// (k <= l), the construction's keys. The coverage decides between
/// candidates while fewer landmarks are placed than a voxel needs (every
/// candidate's objective is then 0), so that the first landmarks go where
/// they overlap most with each other rather than to the first candidate
/// drawn. Counted in parallel.
fn keys(space: &Space, cands: &[Vec<Gene>], scored: &[Scored], k: u8, l: u8) -> Result<Vec<Rank>> {
    use rayon::prelude::*;
    cands
        .par_iter()
        .zip(scored)
        .map(|(g, s)| Ok((space.rank(g, s.fitness.value), s.voxels_at_least(k, l)?)))
        .collect()
}

/// A construction step's candidates scored from `base`: every one's score
/// and key (rank, then voxels covered at `k`), and the index of the best,
/// the first of equals.
fn best_of(
    space: &Space,
    ev: &mut Evaluator,
    cands: &[Vec<Gene>],
    base: Option<&Scored>,
    k: u8,
) -> Result<(Vec<Scored>, usize, Vec<Rank>)> {
    let jobs: Vec<Job> = cands
        .iter()
        .map(|g| Job {
            positions: g.iter().map(|x| x.pos()).collect(),
            base,
        })
        .collect();
    let scored = ev.evaluate_batch(&jobs)?;
    let l = ev.engine.min_landmarks().min(255) as u8;
    let keys = keys(space, cands, &scored, k, l)?;
    let bi = (0..keys.len())
        .max_by(|&a, &b| key_order(keys[a], keys[b]).then(b.cmp(&a)))
        .ok_or_else(|| {
            crate::error::Error::Internal("a construction step without candidates".into())
        })?;
    Ok((scored, bi, keys))
}

/// The order of construction keys: rank, then coverage.
pub(super) fn key_order(x: Rank, y: Rank) -> std::cmp::Ordering {
    x.0.total_cmp(&y.0).then(x.1.cmp(&y.1))
}

/// Adds a chunk of a new landmark's sample (numbered from `first` in the
/// order drawn) to `seen`: each candidate's new landmark (its last gene)
/// with its key, kept best first, equals in the order drawn, at most
/// [`POOL_MAX`] + 1 of them (the chosen one among them).
fn keep_best(
    seen: &mut Vec<(usize, Gene, Rank)>,
    first: usize,
    cands: &[Vec<Gene>],
    keys: &[Rank],
) {
    seen.extend(
        cands
            .iter()
            .zip(keys)
            .enumerate()
            .map(|(j, (c, &k))| (first + j, *c.last().expect("a new landmark"), k)),
    );
    seen.sort_by(|a, b| key_order(b.2, a.2).then(a.0.cmp(&b.0)));
    seen.truncate(POOL_MAX + 1);
}

/// The spots of `seen` ([`keep_best`]) but the chosen one (number
/// `chosen`), best first, at most [`POOL_MAX`].
fn unchosen(seen: Vec<(usize, Gene, Rank)>, chosen: usize) -> Vec<(Gene, Rank)> {
    let mut out: Vec<(Gene, Rank)> = seen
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
fn from_pool(space: &Space, genes: &[Gene], pool: &[(Gene, Rank)], r: usize) -> Vec<Vec<Gene>> {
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

/// Scores again what `held` lacks of `c` (a construction resumed from its
/// saved progress): the placement so far, and the step's best candidate.
/// Not counted in the evaluator's evaluations: scores are a function of
/// positions, so they are the ones the construction had.
fn rescore(ev: &mut Evaluator, c: &Construction, held: &mut Kept) -> Result<()> {
    if held.at == Some(c.spent) {
        return Ok(());
    }
    held.clear();
    let positions = |g: &[Gene]| g.iter().map(|x| x.pos()).collect::<Vec<_>>();
    if c.scored {
        held.base = Some(ev.evaluate(&positions(&c.genes))?);
        ev.evaluations -= 1;
    }
    if let Some((g, _)) = c.step.as_ref().and_then(|s| s.chosen.as_ref()) {
        let job = Job {
            positions: positions(g),
            base: held.base.as_ref(),
        };
        held.chosen = ev.evaluate_batch(&[job])?.pop();
        ev.evaluations -= 1;
    }
    held.at = Some(c.spent);
    Ok(())
}

/// Goes on with construction `c` until every landmark is placed: each new
/// landmark's candidates, `c.per_step` of them, are a `1 - refine` share
/// sampled and the rest Gaussian steps around the best so far, a few at a
/// time (so the next landmark is added beside a placement that is locally
/// good rather than the best of a sample). Of the sampled ones a `reuse`
/// share are the best candidates the landmark before did not take (lazy
/// greedy: a good spot for one more landmark stays good for the next, so
/// the sample scored is in effect larger), the rest drawn anywhere
/// ([`Space::sample_beside`], so the spacing is kept whenever the draws
/// allow). `poll(evaluations in this call)` is asked between chunks; on
/// anything but [`Poll::Go`] it returns `None` with `c` at that chunk
/// boundary and `held` its counts (going on from there makes the same
/// draws and scores). Spends `per_step` evaluations per landmark added.
pub fn construct(
    space: &Space,
    ev: &mut Evaluator,
    c: &mut Construction,
    held: &mut Kept,
    poll: &mut dyn FnMut(u64) -> Poll,
) -> Result<Option<Built>> {
    let l = ev.engine.min_landmarks().clamp(1, 255) as u8;
    rescore(ev, c, held)?;
    let at_call = c.spent;
    while c.genes.len() < c.n || !c.scored {
        let adding = c.genes.len() < c.n;
        let k = ((c.genes.len() + adding as usize).min(u8::MAX as usize) as u8).min(l);
        if c.step.is_none() {
            c.step = Some(c.begin(space));
        }
        while c.step.as_ref().is_some_and(|s| s.left > 0) {
            if c.spent > at_call && poll(c.spent - at_call) != Poll::Go {
                held.at = Some(c.spent);
                return Ok(None);
            }
            chunk(space, ev, c, held, adding, k)?;
        }
        let st = c.step.take().expect("a step");
        if adding && c.knobs.reuse > 0.0 {
            c.pool = unchosen(st.seen, st.sample_best);
        }
        let (g, key) = st.chosen.expect("at least one chunk");
        held.base = held.chosen.take();
        c.genes = g;
        c.key = Some(key);
        c.scored = true;
    }
    held.at = None;
    Ok(Some(Built {
        genes: c.genes.clone(),
        scored: held.base.take().expect("a scored placement"),
        value: c.key.expect("a scored placement").0,
        spent: c.spent,
    }))
}

/// One chunk of the step under way: its candidates drawn, scored from the
/// placement so far, and the best kept.
fn chunk(
    space: &Space,
    ev: &mut Evaluator,
    c: &mut Construction,
    held: &mut Kept,
    adding: bool,
    k: u8,
) -> Result<()> {
    let reuse = c.knobs.reuse;
    let (genes, rng) = (&c.genes, &mut c.rng);
    let st = c.step.as_mut().expect("a step");
    let m = if st.sample > 0 {
        st.sample.min(SAMPLE_BATCH)
    } else {
        REFINE_BATCH.min(st.left)
    };
    let sampling = st.sample > 0 && adding;
    let mut cands: Vec<Vec<Gene>> = Vec::with_capacity(m);
    if sampling {
        let r = m.min(st.reused.len());
        cands.extend(st.reused.drain(..r).map(|g| {
            let mut c = genes.clone();
            c.push(g);
            c
        }));
    }
    for _ in cands.len()..m {
        let mut g = genes.clone();
        match (&st.chosen, st.sample > 0 || !adding) {
            (Some((best, _)), false) => {
                let i = best.len() - 1;
                let scale = REFINE_SIGMA * [0.25, 1.0, 4.0][rng.below(3)];
                let mut b = best.clone();
                b[i] = step_spaced(space, &b, i, scale, rng)?;
                g = b;
            }
            _ if adding => g.push(space.sample_beside(genes, rng)?),
            _ => {}
        }
        cands.push(g);
    }
    st.sample -= m.min(st.sample);
    st.left -= m;
    let (mut scored, bi, keys) = best_of(space, ev, &cands, held.base.as_ref(), k)?;
    let key = keys[bi];
    if sampling && reuse > 0.0 {
        keep_best(&mut st.seen, st.drawn, &cands, &keys);
    }
    c.spent += cands.len() as u64;
    let s = scored.swap_remove(bi);
    drop(scored);
    // Ties go to the newer in the refinement (it drifts across plateaus),
    // to the first drawn in the sample.
    let better = |b: &(Vec<Gene>, Rank)| {
        let o = key_order(key, b.1);
        if sampling { o.is_gt() } else { o.is_ge() }
    };
    if st.chosen.as_ref().is_none_or(better) {
        if sampling {
            st.sample_best = st.drawn + bi;
        }
        st.chosen = Some((cands.swap_remove(bi), key));
        held.chosen = Some(s);
    }
    if sampling {
        st.drawn += m;
    }
    held.at = Some(c.spent);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::space::default_min_distance;
    use crate::scene::{PlacementMode, Scene, SceneOverrides};

    #[test]
    fn the_construction_offers_the_best_unchosen_candidates_that_keep_the_spacing() {
        let s = Scene::default_scene(&SceneOverrides::default()).unwrap();
        let d = default_min_distance(&s);
        let space = Space::new(&s, PlacementMode::Inside).with_min_distance(Some(d));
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
