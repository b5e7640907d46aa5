//! One solve of the relaxation ([`super::CoverLp::solve`]): the PDHG
//! iterates and their products with A on runs of items, the restarts and
//! the primal weight, and the helpers they share with the relaxation's
//! values (fixed-order chunked sums, the n largest, the projection onto the
//! capped simplex).

use super::*;

/// Problems with fewer items and candidates than this run on one thread.
pub(super) const SMALL: usize = 20_000;

/// Steps between two evaluations of the iterates (values, restarts).
pub(super) const EVALUATE_EVERY: usize = 8;

/// The state of one solve: iterates, their products, the running
/// average, the step sizes and the best values seen.
pub(super) struct Pdhg<'a> {
    lp: &'a CoverLp,
    n: usize,
    x: Vec<f64>,
    nu: Vec<f64>,
    /// s = A x and a = A^T (w / need * nu) of the current iterates.
    s: Vec<f64>,
    a: Vec<f64>,
    /// The primal step's scale per candidate and the dual's per item.
    tau: Vec<f64>,
    inv_cover: Vec<f64>,
    lambda: f64,
    /// Step size and primal weight (PDLP's eta and omega).
    eta: f64,
    omega: f64,
    avg: Average,
    last_gap: f64,
    prev_candidate: f64,
    last_x: Vec<f64>,
    last_nu: Vec<f64>,
    since: usize,
    pub(super) steps: usize,
    pub(super) restarts: usize,
    pub(super) best_bound: f64,
    pub(super) best_primal: f64,
    pub(super) best_x: Vec<f64>,
    pub(super) best_nu: Vec<f64>,
    scratch: Vec<f64>,
    // Buffers of a step.
    x_new: Vec<f64>,
    nu_new: Vec<f64>,
    s_new: Vec<f64>,
    a_new: Vec<f64>,
}

impl<'a> Pdhg<'a> {
    pub(super) fn new(
        lp: &'a CoverLp,
        n: usize,
        start: Option<&[f64]>,
        warm: Option<(&[f64], &[f64])>,
    ) -> Pdhg<'a> {
        let (m, items) = (lp.candidates(), lp.items());
        // A candidate that covers nothing that weighs gets the largest
        // step: with no price to hold it up, the projection's threshold
        // takes its mass to the others.
        let least = lp
            .colsum
            .iter()
            .copied()
            .filter(|&c| c > 0.0)
            .fold(f64::INFINITY, f64::min);
        let tau: Vec<f64> = lp
            .colsum
            .iter()
            .map(|&c| {
                if c > 0.0 {
                    1.0 / c
                } else if least.is_finite() {
                    1.0 / least
                } else {
                    1.0
                }
            })
            .collect();
        let inv_cover: Vec<f64> = lp
            .cover
            .iter()
            .zip(&lp.weight)
            .map(|(&c, &w)| {
                if c > 0 && w > 0.0 {
                    1.0 / c as f64
                } else {
                    0.0
                }
            })
            .collect();
        let nu: Vec<f64> = match warm {
            Some((_, v)) if v.len() == items => v.to_vec(),
            _ => lp.weight.iter().map(|&w| (w > 0.0) as u8 as f64).collect(),
        };
        // Prices of items no candidate covers are fixed: 1 where the item
        // weighs (it can never count), 0 where it does not.
        let mut nu = nu;
        for ((v, &c), &w) in nu.iter_mut().zip(&lp.cover).zip(&lp.weight) {
            if c == 0 || w <= 0.0 {
                *v = (w > 0.0) as u8 as f64;
            }
        }
        let mut x: Vec<f64> = match (warm, start) {
            (Some((w, _)), _) if w.len() == m => w.to_vec(),
            (_, Some(s)) if s.len() == m => s.to_vec(),
            _ => vec![n as f64 / m as f64; m],
        };
        let mut lambda = 0.0;
        project(&mut x, &vec![1.0; m], n as f64, &mut lambda);
        let mut s = vec![0.0; items];
        lp.times_x(&x, &mut s);
        let mut a = vec![0.0; m];
        lp.transpose_times(&nu, &mut a);
        let mut scratch = Vec::with_capacity(m);
        let best_bound = lp.dual_value(&nu, &a, n, &mut scratch).min(lp.total);
        let best_primal = lp.primal_value(&s);
        // The ratio of the dual's to the primal's distances, roughly, in
        // the steps' norms: sqrt(m / n).
        let omega = (m as f64 / n.max(1) as f64).sqrt();
        Pdhg {
            lp,
            n,
            best_x: x.clone(),
            best_nu: nu.clone(),
            last_x: x.clone(),
            last_nu: nu.clone(),
            x_new: x.clone(),
            nu_new: nu.clone(),
            s_new: s.clone(),
            a_new: a.clone(),
            x,
            nu,
            s,
            a,
            tau,
            inv_cover,
            lambda: 0.0,
            eta: 0.95,
            omega,
            avg: Average::new(m, items),
            last_gap: (best_bound - best_primal).max(0.0),
            prev_candidate: f64::INFINITY,
            since: 0,
            steps: 0,
            restarts: 0,
            best_bound,
            best_primal,
            scratch,
        }
    }

    /// One PDHG step with PDLP's adaptive step size: tried at eta, taken
    /// when eta is at most the largest step the move allows
    /// (||dz||^2_omega / (2 |dnu^T K dx|)), else tried again smaller.
    pub(super) fn step(&mut self) {
        let lp = self.lp;
        loop {
            let step_x = self.eta / self.omega;
            let (x, a, tau) = (&self.x, &self.a, &self.tau);
            self.x_new
                .par_iter_mut()
                .zip(x.par_iter().zip(a.par_iter().zip(tau.par_iter())))
                .for_each(|(z, (&x, (&a, &t)))| *z = x + step_x * t * a);
            project(&mut self.x_new, &self.tau, self.n as f64, &mut self.lambda);
            lp.times_x(&self.x_new, &mut self.s_new);
            let step_nu = self.eta * self.omega;
            let (nu, s, sn, ic) = (&self.nu, &self.s, &self.s_new, &self.inv_cover);
            self.nu_new
                .par_iter_mut()
                .zip(nu.par_iter())
                .zip(sn.par_iter().zip(s.par_iter().zip(ic.par_iter())))
                .enumerate()
                .for_each(|(i, ((v, &old), (&sn, (&so, &ic))))| {
                    let bar = 2.0 * sn - so;
                    // An item no candidate covers keeps its price (1 when
                    // it weighs: it adds to no candidate's a_c).
                    if ic != 0.0 {
                        let need = lp.need_of(i);
                        *v = (old - step_nu * (bar - need) * ic).clamp(0.0, 1.0);
                    } else {
                        *v = old;
                    }
                });
            lp.transpose_times(&self.nu_new, &mut self.a_new);
            self.steps += 1;
            // The largest step this move allows, in the steps' norms.
            let (xn, xo, col) = (&self.x_new, &self.x, &lp.colsum);
            let dx = chunked(xn.len(), |r| {
                (xn[r.clone()].iter().zip(&xo[r.clone()]))
                    .zip(&col[r])
                    .map(|((a, b), &c)| (a - b) * (a - b) * c)
                    .sum()
            });
            let (vn, vo, sn, so) = (&self.nu_new, &self.nu, &self.s_new, &self.s);
            let (dnu, cross) = chunked2(vn.len(), |r| {
                let mut p = (0.0, 0.0);
                for i in r {
                    let d = vn[i] - vo[i];
                    p.0 += d * d * lp.scaled[i] * lp.cover[i] as f64;
                    p.1 += lp.scaled[i] * d * (sn[i] - so[i]);
                }
                p
            });
            let norm = self.omega * dx + dnu / self.omega;
            let limit = if cross.abs() > 1e-300 {
                norm / (2.0 * cross.abs())
            } else {
                f64::INFINITY
            };
            let k = self.steps as f64 + 1.0;
            let next = ((1.0 - k.powf(-0.3)) * limit).min((1.0 + k.powf(-0.6)) * self.eta);
            if self.eta <= limit {
                std::mem::swap(&mut self.x, &mut self.x_new);
                std::mem::swap(&mut self.nu, &mut self.nu_new);
                std::mem::swap(&mut self.s, &mut self.s_new);
                std::mem::swap(&mut self.a, &mut self.a_new);
                self.eta = next.max(1e-12);
                self.since += 1;
                self.avg.add(&self.x, &self.nu, &self.s, &self.a);
                return;
            }
            self.eta = next.max(1e-12);
        }
    }

    /// The exact values of the current and the averaged iterates (the
    /// best kept), and a restart to the better of them when its gap has
    /// fallen enough (PDLP's rule: to 0.2 of the gap at the last restart,
    /// or to 0.8 with no progress since the last evaluation, or after a
    /// long time).
    pub(super) fn evaluate_and_restart(&mut self) {
        let lp = self.lp;
        let fc = lp.primal_value(&self.s);
        let bc = lp.dual_value(&self.nu, &self.a, self.n, &mut self.scratch);
        let fa = lp.primal_value(&self.avg.s);
        let ba = lp.dual_value(&self.avg.nu, &self.avg.a, self.n, &mut self.scratch);
        if bc < self.best_bound {
            self.best_bound = bc;
            self.best_nu.clone_from(&self.nu);
        }
        if ba < self.best_bound {
            self.best_bound = ba;
            self.best_nu.clone_from(&self.avg.nu);
        }
        if fc > self.best_primal {
            self.best_primal = fc;
            self.best_x.clone_from(&self.x);
        }
        if fa > self.best_primal {
            self.best_primal = fa;
            self.best_x.clone_from(&self.avg.x);
        }
        let (gc, ga) = ((bc - fc).max(0.0), (ba - fa).max(0.0));
        let (candidate, to_avg) = if ga < gc { (ga, true) } else { (gc, false) };
        let restart = candidate <= 0.2 * self.last_gap
            || (candidate <= 0.8 * self.last_gap && candidate > self.prev_candidate)
            || (self.since as f64 >= 0.36 * self.steps as f64 && self.since >= 64);
        self.prev_candidate = candidate;
        if !restart {
            return;
        }
        if to_avg {
            self.x.clone_from(&self.avg.x);
            self.nu.clone_from(&self.avg.nu);
            self.s.clone_from(&self.avg.s);
            self.a.clone_from(&self.avg.a);
        }
        let dx = weighted_distance(&self.x, &self.last_x, &lp.colsum);
        let cw: Vec<f64> = (lp.scaled.par_iter().zip(lp.cover.par_iter()))
            .map(|(&w, &c)| w * c as f64)
            .collect();
        let dnu = weighted_distance(&self.nu, &self.last_nu, &cw);
        if dx > 1e-12 && dnu > 1e-12 {
            self.omega = (0.5 * (dnu / dx).ln() + 0.5 * self.omega.ln()).exp();
        }
        self.last_x.clone_from(&self.x);
        self.last_nu.clone_from(&self.nu);
        self.last_gap = candidate;
        self.prev_candidate = f64::INFINITY;
        self.avg.clear();
        self.since = 0;
        self.restarts += 1;
    }
}

/// The distance of two vectors in the norm sum_k q_k d_k^2.
pub(super) fn weighted_distance(a: &[f64], b: &[f64], q: &[f64]) -> f64 {
    chunked(a.len(), |r| {
        (a[r.clone()].iter().zip(&b[r.clone()]))
            .zip(&q[r])
            .map(|((x, y), q)| (x - y) * (x - y) * q)
            .sum()
    })
    .sqrt()
}

/// Elements per chunk of a reduction.
pub(super) const CHUNK: usize = 1 << 13;

/// The sum of `f` over fixed chunks of 0..len, in parallel, added in
/// order: the rounding does not depend on the threads (a resumed sweep
/// finds the same bound as an uninterrupted one).
pub(super) fn chunked(len: usize, f: impl Fn(std::ops::Range<usize>) -> f64 + Sync) -> f64 {
    chunked2(len, |r| (f(r), 0.0)).0
}

/// [`chunked`] of pairs.
pub(super) fn chunked2(
    len: usize,
    f: impl Fn(std::ops::Range<usize>) -> (f64, f64) + Sync,
) -> (f64, f64) {
    let parts: Vec<(f64, f64)> = (0..len.div_ceil(CHUNK))
        .into_par_iter()
        .map(|k| f(k * CHUNK..((k + 1) * CHUNK).min(len)))
        .collect();
    parts
        .into_iter()
        .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1))
}

/// The sum of the `n` largest of `a` (all of them when n >= len).
pub(super) fn top_sum(a: &[f64], n: usize, scratch: &mut Vec<f64>) -> f64 {
    if n == 0 {
        return 0.0;
    }
    scratch.clear();
    scratch.extend_from_slice(a);
    if n < scratch.len() {
        scratch.select_nth_unstable_by(n - 1, |x, y| y.total_cmp(x));
        scratch.truncate(n);
    }
    // In a fixed order, so the rounding does not depend on the selection.
    scratch.sort_unstable_by(|x, y| y.total_cmp(x));
    scratch.iter().sum()
}

/// `z` projected onto {x : sum x = n, 0 <= x <= 1} in the metric of
/// `tau` (x_c = clamp(z_c - lambda tau_c, 0, 1) for the lambda that makes
/// the sum n; `lambda` is the start and the result). Candidates with tau
/// 0 keep clamp(z_c, 0, 1).
pub(super) fn project(z: &mut [f64], tau: &[f64], n: f64, lambda: &mut f64) {
    let sum_at = |l: f64| -> (f64, f64) {
        chunked2(z.len(), |r| {
            let mut p = (0.0, 0.0);
            for (&z, &t) in z[r.clone()].iter().zip(&tau[r]) {
                let v = z - l * t;
                if v >= 1.0 {
                    p.0 += 1.0;
                } else if v > 0.0 {
                    p.0 += v;
                    p.1 += t;
                }
            }
            p
        })
    };
    // Bracket: g decreases in lambda.
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut l = *lambda;
    for _ in 0..200 {
        let (g, slope) = sum_at(l);
        if (g - n).abs() <= 1e-12 * n.max(1.0) {
            break;
        }
        if g > n {
            lo = l;
        } else {
            hi = l;
        }
        let newton = if slope > 0.0 {
            l + (g - n) / slope
        } else {
            f64::NAN
        };
        l = if newton.is_finite() && newton > lo && newton < hi {
            newton
        } else if lo.is_finite() && hi.is_finite() {
            0.5 * (lo + hi)
        } else if lo.is_finite() {
            lo + (lo.abs() + 1.0) * 2.0
        } else {
            hi - (hi.abs() + 1.0) * 2.0
        };
    }
    *lambda = l;
    z.par_iter_mut().zip(tau.par_iter()).for_each(|(z, &t)| {
        *z = (*z - l * t).clamp(0.0, 1.0);
    });
}

/// A sum whose rounding does not depend on the threads.
pub(super) fn sum_fixed(xs: &[f64]) -> f64 {
    chunked(xs.len(), |r| xs[r].iter().sum())
}
