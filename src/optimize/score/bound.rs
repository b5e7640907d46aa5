//! An upper bound on the objective of n markers over a set of candidates
//! on the search grid: the Lagrangian dual of the
//! linear relaxation, which needs no LP solver and is valid at every step
//! of its descent (DESIGN section 7, "the bound").
//!
//! An additive objective is a weighted count of items (voxels: volume,
//! accuracy, roi, route; cells: projected, secure), an item counting when
//! at least `need` placed candidates cover it (need = l; 2 at least for
//! accuracy, whose good pair is two markers). Relaxed:
//!
//!   maximise sum_v w_v y_v  subject to  need y_v <= sum_{c covers v} x_c,
//!   sum_c x_c = n,  0 <= x, y <= 1.
//!
//! For any prices 0 <= mu_v <= w_v / need, weak duality gives
//!
//!   B(mu) = sum_v (w_v - need mu_v) + (the n largest of a_c = sum_{v in c} mu_v)
//!
//! at or above the relaxation's optimum, hence at or above every placement
//! of n candidates (a placement is a 0/1 point of the relaxation). The
//! prices are improved by projected subgradient steps (Polyak's rule with
//! the best placement found as the target) and the least B seen is the
//! bound. Items that fewer than `need` candidates cover can never count and
//! weigh 0. For projected (secure), a cell counts only if some layer (every
//! layer) has `need` markers, and each of them counts the cell: the items
//! are cells, covered by a candidate that counts the cell in some layer
//! (secure: in the cell's layer with fewest candidates). The spacing factor
//! K <= 1 and d_lim are left out, which only loosens the bound.
//!
//! Scope: the bound covers these candidates on this grid, not positions
//! off the lattice nor the scene's finer grid.

use super::candidates::Footprints;
use super::evaluator::{Objective, roi_cells, route_voxels};
use super::lp::{CoverLp, LpParams};
use crate::error::Result;
use crate::grid::Grid;
use crate::measures;
use crate::route::Route;
use crate::visibility::LayerRange;
use rayon::prelude::*;

/// The relaxation of one objective over candidates.
pub struct Bound {
    /// Items per cell: T (voxels) or 1 (cells).
    per_cell: usize,
    cells: usize,
    /// Item weights in objective units (0: can never count).
    weight: Vec<f64>,
    need: f64,
    /// Per candidate, (cell, first item, end item) of the items it covers.
    offsets: Vec<usize>,
    runs: Vec<(u32, u16, u16)>,
    /// Subgradient steps per bound.
    pub steps: usize,
    /// The same relaxation for the first-order LP solve ([`super::lp`]).
    lp: CoverLp,
    /// How far the LP solve goes per bound.
    pub lp_params: LpParams,
}

impl Bound {
    /// The relaxation of `objective` over the candidates `fp` on `grid`
    /// (`focus` as for `Coverage::new`).
    pub fn new(
        fp: &Footprints,
        grid: &Grid,
        objective: Objective,
        l: u32,
        focus: (
            &crate::geometry::Workspace,
            &[crate::scene::Roi],
            Option<&Route>,
        ),
    ) -> Result<Bound> {
        let (t, cells) = (grid.layers, grid.cells());
        let l = l as usize;
        let need = if objective == Objective::Accuracy {
            l.max(2)
        } else {
            l.max(1)
        };
        // Candidates covering each voxel (cell-major).
        let mut cover = vec![0u32; cells * t];
        for c in 0..fp.len() {
            let (cs, ws) = fp.of(c);
            for (&x, &w) in cs.iter().zip(ws) {
                let (a, b, e) = runs(LayerRange::from_word(w), t);
                let row = &mut cover[x as usize * t..(x as usize + 1) * t];
                for k in (a..b).chain(0..e) {
                    row[k] += 1;
                }
            }
        }
        let ok = |v: usize| cover[v] as usize >= need;
        let area = focus.0.area();
        let voxel = measures::voxel_volume(grid, 1);
        let (per_cell, weight, layer_of): (usize, Vec<f64>, Option<Vec<usize>>) = match objective {
            Objective::Volume | Objective::Accuracy | Objective::Cost => (
                t,
                (0..cells * t)
                    .map(|v| if ok(v) { voxel } else { 0.0 })
                    .collect(),
                None,
            ),
            Objective::Roi => {
                let list = roi_cells(grid, focus.0, focus.1);
                let w = 1.0 / (list.len() * t).max(1) as f64;
                let mut weight = vec![0.0; cells * t];
                for &x in &list {
                    for k in 0..t {
                        if ok(x * t + k) {
                            weight[x * t + k] = w;
                        }
                    }
                }
                (t, weight, None)
            }
            Objective::Route => {
                let mut weight = vec![0.0; cells * t];
                if let Some(r) = focus.2 {
                    let vox = route_voxels(grid, r)?;
                    let total = vox.iter().fold(0.0, |s, v| s + v.1);
                    for &(v, w) in &vox {
                        let (x, k) = (v % cells, v / cells);
                        if total > 0.0 && ok(x * t + k) {
                            weight[x * t + k] += w / total;
                        }
                    }
                }
                (t, weight, None)
            }
            Objective::Projected | Objective::Secure => {
                let secure = objective == Objective::Secure;
                let cell_w = grid.cell_area() / area;
                let mut weight = vec![0.0; cells];
                let mut layer = vec![usize::MAX; cells];
                for x in 0..cells {
                    let row = &cover[x * t..(x + 1) * t];
                    if secure {
                        let (k, &m) = row.iter().enumerate().min_by_key(|e| *e.1).expect("T > 0");
                        if m as usize >= need {
                            weight[x] = cell_w;
                            layer[x] = k;
                        }
                    } else if row.iter().any(|&m| m as usize >= need) {
                        // Some layer must have `need` markers, each of which
                        // counts the cell; fewer candidates count it than
                        // the sum over layers, so take those that count it.
                        weight[x] = cell_w;
                    }
                }
                (1, weight, secure.then_some(layer))
            }
        };
        let (offsets, runs_out) = item_runs(fp, t, per_cell, &weight, layer_of.as_deref());
        let (lp_offsets, lp_runs) = lp_runs(&offsets, &runs_out, per_cell);
        let lp = CoverLp::new(weight.clone(), need as f64, lp_offsets, lp_runs);
        Ok(Bound {
            per_cell,
            cells,
            weight,
            need: need as f64,
            offsets,
            runs: runs_out,
            steps: 60,
            lp,
            lp_params: LpParams::default(),
        })
    }

    /// Items that can count (weight > 0).
    pub fn items(&self) -> usize {
        self.weight.iter().filter(|&&w| w > 0.0).count()
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.weight.len() * 8 + self.runs.len() * 8 + self.offsets.len() * 8 + self.lp.bytes()
    }

    /// The relaxation as the LP solve holds it (items, weights, runs).
    pub fn lp(&self) -> &CoverLp {
        &self.lp
    }

    /// B(mu) for `n` markers and which candidates are the n largest.
    fn value(&self, mu: &[f64], n: usize) -> (f64, Vec<usize>) {
        let p = self.per_cell;
        // Prefix sums of the prices within each cell.
        let mut pre = vec![0.0; self.cells * (p + 1)];
        pre.par_chunks_mut(p + 1)
            .zip(mu.par_chunks(p))
            .for_each(|(out, m)| {
                for k in 0..p {
                    out[k + 1] = out[k] + m[k];
                }
            });
        let nc = self.offsets.len() - 1;
        let a: Vec<f64> = (0..nc)
            .into_par_iter()
            .map(|c| {
                self.runs[self.offsets[c]..self.offsets[c + 1]]
                    .iter()
                    .map(|&(x, lo, hi)| {
                        let base = x as usize * (p + 1);
                        pre[base + hi as usize] - pre[base + lo as usize]
                    })
                    .sum::<f64>()
            })
            .collect();
        let mut order: Vec<usize> = (0..nc).collect();
        let n = n.min(nc);
        if n > 0 && n < nc {
            order.select_nth_unstable_by(n - 1, |&x, &y| a[y].total_cmp(&a[x]).then(x.cmp(&y)));
        }
        order.truncate(n);
        let first = sum_fixed(&self.weight) - self.need * sum_fixed(mu);
        (first + order.iter().map(|&c| a[c]).sum::<f64>(), order)
    }

    /// An upper bound on the objective (objective units, before K <= 1)
    /// of any placement of `n` candidates: the least of the subgradient
    /// descent's bound and the first-order LP solve's ([`CoverLp::solve`],
    /// to `lp_params`: within its tolerance of the relaxation's optimum);
    /// `found`, the best value known (a placement's), steers the steps and
    /// ends the work when met. Valid whatever the steps. Each call starts
    /// afresh (no state is kept between calls), so a resumed sweep finds
    /// the same bounds as an uninterrupted one.
    pub fn bound(&self, n: usize, found: f64) -> f64 {
        let sub = self.subgradient(n, found);
        if sub - found <= 1e-12 * sub.abs().max(1.0) {
            return sub;
        }
        let lp = self.lp.solve(n, None, None, &self.lp_params);
        sub.min(lp.bound * (1.0 + 1e-8) + 1e-12)
    }

    /// The LP solve's bound alone (to `params`), for grids where the
    /// subgradient's passes over every item cost more than they gain.
    pub fn lp_bound(&self, n: usize, params: &LpParams) -> f64 {
        let all = sum_fixed(&self.weight);
        let lp = self.lp.solve(n, None, None, params);
        lp.bound.min(all) * (1.0 + 1e-8) + 1e-12
    }

    /// The subgradient descent's bound (Polyak's steps aimed at `found`).
    fn subgradient(&self, n: usize, found: f64) -> f64 {
        let p = self.per_cell;
        // The plain bounds first: every item (mu = 0, `all`), and the n best
        // coverages over need (mu = w / need), where the descent starts.
        let all = sum_fixed(&self.weight);
        let mut mu: Vec<f64> = self.weight.iter().map(|w| w / self.need).collect();
        let (mut best, top) = self.value(&mu, n);
        let mut theta = 1.0;
        let mut since = 0;
        let (mut cur, mut cur_top) = (best, top);
        for _ in 0..self.steps {
            if cur - found <= 1e-12 * cur.abs().max(1.0) {
                break;
            }
            // Subgradient: top-n coverage minus need, on items that weigh.
            let mut cnt = vec![0u16; self.cells * (p + 1)];
            for &c in &cur_top {
                for &(x, lo, hi) in &self.runs[self.offsets[c]..self.offsets[c + 1]] {
                    let base = x as usize * (p + 1);
                    cnt[base + lo as usize] = cnt[base + lo as usize].wrapping_add(1);
                    cnt[base + hi as usize] = cnt[base + hi as usize].wrapping_sub(1);
                }
            }
            let need = self.need;
            let g: Vec<f64> = (cnt.par_chunks(p + 1).zip(self.weight.par_chunks(p)))
                .flat_map_iter(|(d, w)| {
                    let mut run = 0u16;
                    (0..p).map(move |k| {
                        run = run.wrapping_add(d[k]);
                        if w[k] > 0.0 { run as f64 - need } else { 0.0 }
                    })
                })
                .collect();
            let squares: Vec<f64> = g.par_iter().map(|x| x * x).collect();
            let norm = sum_fixed(&squares);
            if norm <= 0.0 {
                break;
            }
            let step = theta * (cur - found).max(1e-12 * cur.abs().max(1.0)) / norm;
            mu.par_iter_mut()
                .zip(&g)
                .zip(&self.weight)
                .for_each(|((m, g), w)| *m = (*m - step * g).clamp(0.0, w / need));
            (cur, cur_top) = self.value(&mu, n);
            if cur < best - 1e-12 * best.abs() {
                best = cur;
                since = 0;
            } else {
                since += 1;
                if since >= 4 {
                    theta /= 2.0;
                    since = 0;
                }
            }
        }
        // Float sums may round either way: a relative slack of 1e-8, far below
        // a voxel's share of a grid, keeps the bound above the exact one.
        best.min(all) * (1.0 + 1e-8) + 1e-12
    }
}

/// Per candidate of `fp`, the (cell, first item, end item) runs of the
/// items it covers: its layers' voxels (`per_cell` = T), or its cells that
/// weigh (`per_cell` = 1; with `layer_of`, only where it counts that layer).
fn item_runs(
    fp: &Footprints,
    t: usize,
    per_cell: usize,
    weight: &[f64],
    layer_of: Option<&[usize]>,
) -> (Vec<usize>, Vec<(u32, u16, u16)>) {
    let mut offsets = vec![0];
    let mut runs_out = Vec::new();
    for c in 0..fp.len() {
        // A cell once, whatever the count of its disjoint ranges (one per
        // sensor plane that counts it).
        for (x, ws) in fp.cells_of(c) {
            let ranges = ws.iter().map(|&w| LayerRange::from_word(w));
            if per_cell == 1 {
                let covers = match layer_of {
                    Some(layer) => {
                        layer[x] != usize::MAX
                            && ranges.into_iter().any(|r| r.contains(layer[x], t))
                    }
                    None => true,
                };
                if covers && weight[x] > 0.0 {
                    runs_out.push((x as u32, 0, 1));
                }
            } else {
                for r in ranges {
                    let (a, b, e) = runs(r, t);
                    runs_out.push((x as u32, a as u16, b as u16));
                    if e > 0 {
                        runs_out.push((x as u32, 0, e as u16));
                    }
                }
            }
        }
        offsets.push(runs_out.len());
    }
    (offsets, runs_out)
}

/// The LP's runs of each candidate: item indices (cell * `per_cell` +
/// layer), consecutive ones merged (a footprint's cells come in runs along
/// the grid's rows).
fn lp_runs(
    offsets: &[usize],
    runs_out: &[(u32, u16, u16)],
    per_cell: usize,
) -> (Vec<usize>, Vec<[u32; 2]>) {
    let (mut lp_offsets, mut lp_runs) = (vec![0], Vec::<[u32; 2]>::new());
    for c in 0..offsets.len() - 1 {
        let first = lp_runs.len();
        for &(x, lo, hi) in &runs_out[offsets[c]..offsets[c + 1]] {
            let at = x * per_cell as u32;
            let (a, b) = (at + lo as u32, at + hi as u32);
            let open = lp_runs.len() > first;
            match lp_runs.last_mut() {
                Some(last) if open && last[1] == a => last[1] = b,
                _ => lp_runs.push([a, b]),
            }
        }
        lp_offsets.push(lp_runs.len());
    }
    (lp_offsets, lp_runs)
}

/// The first and second run of layers of `r` among `t`: [a, b) and [0, c).
fn runs(r: LayerRange, t: usize) -> (usize, usize, usize) {
    let (lo, n) = (r.k_lo(), r.len().min(t));
    (lo.min(t), (lo + n).min(t), (lo + n).saturating_sub(t))
}

/// A sum whose rounding does not depend on the threads: fixed chunks
/// summed in parallel, then in order (so a resumed sweep reports the same
/// bound as an uninterrupted one).
fn sum_fixed(xs: &[f64]) -> f64 {
    let parts: Vec<f64> = xs
        .par_chunks(1 << 14)
        .map(|c| c.iter().sum::<f64>())
        .collect();
    parts.iter().sum()
}
