//! The linear relaxation of "the best n of these candidates",
//! solved by a first-order primal-dual method with a valid upper
//! bound at every step.
//!
//! Items i (voxels or cells) weigh w_i > 0; an item counts when at least
//! `need` placed candidates cover it. The relaxation:
//!
//!   P(n) = max sum_i w_i y_i  s.t.  need y_i <= (A x)_i,  0 <= y <= 1,
//!          sum_c x_c = n,  0 <= x <= 1,
//!
//! where (A x)_i sums x over the candidates covering i. With prices
//! mu_i = (w_i / need) nu_i, nu in [0, 1], weak duality gives for every nu
//!
//!   B(nu) = sum_i w_i (1 - nu_i) + (the n largest of a_c),
//!   a_c = sum_{i covered by c} (w_i / need) nu_i,
//!
//! at or above P(n), hence above every placement of n candidates (a 0/1
//! point). And for every feasible x, f(x) = sum_i w_i min(1, (A x)_i / need)
//! is at or below P(n). So min B over the iterates is a bound, max f a
//! witness of how tight it is; their gap says how far the bound can be
//! from P(n).
//!
//! The solver is PDHG (Chambolle and Pock's primal-dual hybrid gradient, as
//! PDLP runs it) on the saddle problem min_nu max_x L(x, nu) = sum w +
//! sum_i w_i nu_i ((A x)_i / need - 1) over x in the capped simplex and nu
//! in the box: diagonal steps (Pock and Chambolle's, alpha = 1: one over a
//! column's and a row's sum), adaptive restarts to the current or the
//! averaged iterate on the duality gap (both sets are bounded, so the gap
//! itself is the restart measure), and the primal weight updated at each
//! restart. Each step is two products with A, made on runs of consecutive
//! items (a candidate's footprint is a few runs per grid row): prefix sums
//! for A^T, difference arrays for A. The products are summed in a fixed
//! order whatever the threads, so the same problem gives the same bound.
//!
//! Owns the relaxation's numbers only; which items and candidates it holds
//! is the caller's ([`super::bound`]).

mod pdhg;

use pdhg::{EVALUATE_EVERY, Pdhg, SMALL, chunked, sum_fixed, top_sum};
use rayon::prelude::*;

/// The relaxation's data: items, weights and the candidates' runs.
#[derive(Clone, Debug)]
pub struct CoverLp {
    /// Item weights (0: the item never counts, its price stays 0).
    weight: Vec<f64>,
    /// w_i / need_i.
    scaled: Vec<f64>,
    need: f64,
    /// Per item its own need (`None`: `need` for every item): what it
    /// needs beyond markers held fixed (`Bound::with_fixed`).
    needs: Option<Vec<u8>>,
    /// Candidates covering each item (the dual step's scale).
    cover: Vec<u32>,
    /// Candidate c's runs are `runs[offsets[c]..offsets[c + 1]]`, each
    /// [start, end) of item indices.
    offsets: Vec<usize>,
    runs: Vec<[u32; 2]>,
    /// Per candidate, the sum of its items' scaled weights (the primal
    /// step's scale; 0: it covers nothing that weighs).
    colsum: Vec<f64>,
    /// Sum of the weights (the bound when every item counts).
    total: f64,
    /// Fixed chunks of candidates for the scatter of A x (each its own
    /// difference array), summed in order.
    chunks: usize,
}

/// How far to solve, and when to stop early.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LpParams {
    /// Stop when (bound - primal) <= tol * bound.
    pub tol: f64,
    /// Steps at most.
    pub max_steps: usize,
    /// Stop as soon as the bound is below this (it then rules the value
    /// out); `None`: never.
    pub stop_below: Option<f64>,
    /// Stop as soon as a primal point reaches this (the relaxation cannot
    /// rule it out); `None`: never.
    pub stop_above: Option<f64>,
}

impl Default for LpParams {
    fn default() -> LpParams {
        LpParams {
            tol: 2e-3,
            max_steps: 20_000,
            stop_below: None,
            stop_above: None,
        }
    }
}

/// What a solve found.
#[derive(Clone, Debug, PartialEq)]
pub struct LpSolution {
    /// An upper bound on P(n): the least B(nu) seen, times (1 + 1e-9) for
    /// rounding.
    pub bound: f64,
    /// A lower bound on P(n): the best f(x) seen.
    pub primal: f64,
    /// Steps taken, and restarts.
    pub steps: usize,
    pub restarts: usize,
    /// The primal and dual points of the best values (a warm start).
    pub x: Vec<f64>,
    pub nu: Vec<f64>,
}

impl LpSolution {
    /// The relative gap between bound and primal.
    pub fn gap(&self) -> f64 {
        if self.bound > 0.0 {
            ((self.bound - self.primal) / self.bound).max(0.0)
        } else {
            0.0
        }
    }
}

/// Running sums of the iterates since the last restart.
struct Average {
    count: f64,
    x: Vec<f64>,
    nu: Vec<f64>,
    s: Vec<f64>,
    a: Vec<f64>,
}

impl Average {
    fn new(m: usize, items: usize) -> Average {
        Average {
            count: 0.0,
            x: vec![0.0; m],
            nu: vec![0.0; items],
            s: vec![0.0; items],
            a: vec![0.0; m],
        }
    }

    fn clear(&mut self) {
        self.count = 0.0;
        for v in [&mut self.x, &mut self.nu, &mut self.s, &mut self.a] {
            v.par_iter_mut().for_each(|e| *e = 0.0);
        }
    }

    fn add(&mut self, x: &[f64], nu: &[f64], s: &[f64], a: &[f64]) {
        self.count += 1.0;
        let k = 1.0 / self.count;
        let mix = |avg: &mut Vec<f64>, v: &[f64]| {
            avg.par_iter_mut()
                .zip(v.par_iter())
                .for_each(|(m, &e)| *m += k * (e - *m))
        };
        mix(&mut self.x, x);
        mix(&mut self.nu, nu);
        mix(&mut self.s, s);
        mix(&mut self.a, a);
    }
}

impl CoverLp {
    /// The relaxation of items weighing `weight` (0: never counts), each
    /// counting with `need` candidates, over candidates given as runs of
    /// item indices: candidate c covers `runs[offsets[c]..offsets[c + 1]]`
    /// (each [start, end), within the items; runs of one candidate must not
    /// overlap). A run may span items that weigh 0.
    pub fn new(weight: Vec<f64>, need: f64, offsets: Vec<usize>, runs: Vec<[u32; 2]>) -> CoverLp {
        Self::with_needs(weight, need, None, offsets, runs)
    }

    /// [`CoverLp::new`] with each item's own need (`needs[i]` >= 1; `None`:
    /// `need` for every item): need_i y_i <= (A x)_i.
    pub fn with_needs(
        weight: Vec<f64>,
        need: f64,
        needs: Option<Vec<u8>>,
        offsets: Vec<usize>,
        runs: Vec<[u32; 2]>,
    ) -> CoverLp {
        assert!(need >= 1.0, "an item needs at least one candidate");
        assert!(
            needs
                .as_ref()
                .is_none_or(|n| n.len() == weight.len() && n.iter().all(|&k| k >= 1)),
            "every item needs at least one candidate"
        );
        assert!(
            offsets.first() == Some(&0) && offsets.last() == Some(&runs.len()),
            "offsets index the runs"
        );
        let items = weight.len();
        let scaled: Vec<f64> = match &needs {
            None => weight.iter().map(|w| w / need).collect(),
            Some(n) => weight.iter().zip(n).map(|(w, &k)| w / k as f64).collect(),
        };
        let chunks = if items <= (1 << 22) { 4 } else { 1 };
        let mut lp = CoverLp {
            weight,
            scaled,
            need,
            needs,
            cover: Vec::new(),
            offsets,
            runs,
            colsum: Vec::new(),
            total: 0.0,
            chunks,
        };
        let m = lp.candidates();
        let mut s = vec![0.0; items];
        lp.times_x(&vec![1.0; m], &mut s);
        lp.cover = s.iter().map(|&c| c.round() as u32).collect();
        let mut a = vec![0.0; m];
        lp.transpose_times(&vec![1.0; items], &mut a);
        lp.colsum = a;
        lp.total = sum_fixed(&lp.weight);
        lp
    }

    /// Candidates held.
    pub fn candidates(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Items held (weighing or not).
    pub fn items(&self) -> usize {
        self.weight.len()
    }

    /// Item weights (0: never counts), and the items' need (each item's
    /// own is [`Self::need_of`]).
    pub fn weights(&self) -> (&[f64], f64) {
        (&self.weight, self.need)
    }

    /// What item `i` needs.
    pub fn need_of(&self, i: usize) -> f64 {
        self.needs.as_ref().map_or(self.need, |n| n[i] as f64)
    }

    /// The items candidate `c` covers, ascending within each run.
    pub fn items_of(&self, c: usize) -> impl Iterator<Item = usize> + '_ {
        self.runs[self.offsets[c]..self.offsets[c + 1]]
            .iter()
            .flat_map(|&[s, e]| s as usize..e as usize)
    }

    /// Runs held, over all candidates.
    pub fn runs(&self) -> usize {
        self.runs.len()
    }

    /// Sum of the weights.
    pub fn total(&self) -> f64 {
        self.total
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.weight.len() * (8 + 8 + 4) + self.runs.len() * 8 + self.offsets.len() * 16
    }

    /// a = A^T (w / need * nu): each candidate's priced items.
    fn transpose_times(&self, nu: &[f64], a: &mut [f64]) {
        let mut pre = vec![0.0; nu.len() + 1];
        let mut acc = 0.0;
        for (i, (&v, &w)) in nu.iter().zip(&self.scaled).enumerate() {
            acc += w * v;
            pre[i + 1] = acc;
        }
        a.par_iter_mut().enumerate().for_each(|(c, out)| {
            *out = self.runs[self.offsets[c]..self.offsets[c + 1]]
                .iter()
                .map(|&[s, e]| pre[e as usize] - pre[s as usize])
                .sum();
        });
    }

    /// s = A x: each item's covering mass.
    fn times_x(&self, x: &[f64], s: &mut [f64]) {
        let (m, items) = (self.candidates(), self.items());
        let per = m.div_ceil(self.chunks).max(1);
        let parts: Vec<Vec<f64>> = (0..self.chunks)
            .into_par_iter()
            .map(|k| {
                let mut d = vec![0.0; items + 1];
                let first = (k * per).min(m);
                for (c, &v) in x
                    .iter()
                    .enumerate()
                    .take(((k + 1) * per).min(m))
                    .skip(first)
                {
                    if v == 0.0 {
                        continue;
                    }
                    for &[a, b] in &self.runs[self.offsets[c]..self.offsets[c + 1]] {
                        d[a as usize] += v;
                        d[b as usize] -= v;
                    }
                }
                d
            })
            .collect();
        let mut run = 0.0;
        for (i, out) in s.iter_mut().enumerate() {
            for p in &parts {
                run += p[i];
            }
            *out = run;
        }
    }

    /// f(x) = sum w min(1, s / need), from s = A x.
    fn primal_value(&self, s: &[f64]) -> f64 {
        chunked(s.len(), |r| {
            let first = r.start;
            s[r.clone()]
                .iter()
                .zip(&self.weight[r])
                .enumerate()
                .map(|(i, (&s, &w))| {
                    if w > 0.0 {
                        w * (s / self.need_of(first + i)).min(1.0)
                    } else {
                        0.0
                    }
                })
                .sum()
        })
    }

    /// B(nu) from nu and a = A^T (w / need * nu), for n candidates;
    /// `scratch` holds m values.
    fn dual_value(&self, nu: &[f64], a: &[f64], n: usize, scratch: &mut Vec<f64>) -> f64 {
        let first = chunked(nu.len(), |r| {
            nu[r.clone()]
                .iter()
                .zip(&self.weight[r])
                .map(|(&v, &w)| w * (1.0 - v))
                .sum()
        });
        first + top_sum(a, n, scratch)
    }

    /// P(n), from `warm` (a primal and a dual point, e.g. of another n)
    /// or from nu = 1 and `start` (a placement's 0/1 indicator, or none).
    pub fn solve(
        &self,
        n: usize,
        start: Option<&[f64]>,
        warm: Option<(&[f64], &[f64])>,
        params: &LpParams,
    ) -> LpSolution {
        let (m, items) = (self.candidates(), self.items());
        if n >= m || m == 0 {
            // Every candidate placed: the best is every item that can count.
            let x = vec![1.0; m];
            let mut s = vec![0.0; items];
            self.times_x(&x, &mut s);
            let v = self.primal_value(&s);
            return LpSolution {
                bound: self.total * (1.0 + 1e-9) + 1e-300,
                primal: v,
                steps: 0,
                restarts: 0,
                x,
                nu: vec![0.0; items],
            };
        }
        if items + m < SMALL {
            // Small problems run on one thread: the pool's overhead would
            // be most of each step.
            if let Ok(pool) = rayon::ThreadPoolBuilder::new().num_threads(1).build() {
                return pool.install(|| self.solve_here(n, start, warm, params));
            }
        }
        self.solve_here(n, start, warm, params)
    }

    /// [`Self::solve`] on the current thread pool.
    fn solve_here(
        &self,
        n: usize,
        start: Option<&[f64]>,
        warm: Option<(&[f64], &[f64])>,
        params: &LpParams,
    ) -> LpSolution {
        let mut p = Pdhg::new(self, n, start, warm);
        let done = |b: f64, f: f64| {
            b - f <= params.tol * b.abs().max(1e-300)
                || params.stop_below.is_some_and(|t| b < t)
                || params.stop_above.is_some_and(|t| f >= t)
        };
        while p.steps < params.max_steps && !done(p.best_bound, p.best_primal) {
            p.step();
            if p.steps.is_multiple_of(EVALUATE_EVERY) || p.steps >= params.max_steps {
                p.evaluate_and_restart();
            }
        }
        // Float sums may round either way: a relative slack of 1e-9 keeps
        // the bound above the exact B(nu).
        LpSolution {
            bound: p.best_bound.min(self.total) * (1.0 + 1e-9) + 1e-300,
            primal: p.best_primal,
            steps: p.steps,
            restarts: p.restarts,
            x: p.best_x,
            nu: p.best_nu,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three items, three candidates, need 1: a set cover LP whose optimum
    /// is known by hand.
    #[test]
    fn a_small_cover_reaches_its_optimum() {
        // c0 covers items 0, 1; c1 covers 1, 2; c2 covers 2.
        let lp = CoverLp::new(
            vec![1.0, 1.0, 1.0],
            1.0,
            vec![0, 1, 2, 3],
            vec![[0, 2], [1, 3], [2, 3]],
        );
        let p = LpParams {
            tol: 1e-9,
            max_steps: 100_000,
            ..Default::default()
        };
        let one = lp.solve(1, None, None, &p);
        assert!((one.bound - 2.0).abs() < 1e-6, "{one:?}");
        let two = lp.solve(2, None, None, &p);
        assert!((two.bound - 3.0).abs() < 1e-6, "{two:?}");
    }
}
