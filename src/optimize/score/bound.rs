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
//! Markers already installed (`optimize --existing`, [`Bound::with_fixed`])
//! are held at 1: an item they already count weighs in the bound as it
//! is (`counted`), and any other needs `need` less the markers fixed
//! there (the item's own need, at least 1; for projected the fixed
//! markers of the cell's best layer, for secure those of the layer the
//! item is taken at). A placement's 0/1 point still meets every such
//! constraint, so the bound stays above it, and tighter than the
//! relaxation with the fixed markers as free candidates at x = 1.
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
    /// Item weights in objective units (0: can never count, or counted
    /// by the fixed markers already).
    weight: Vec<f64>,
    need: f64,
    /// Per item, what it needs beyond the fixed markers (`None`: `need`
    /// everywhere, no marker fixed).
    needs: Option<Vec<u8>>,
    /// The weight of the items the fixed markers count already.
    counted: f64,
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
        Self::with_fixed(fp, 0, grid, objective, l, focus)
    }

    /// [`Bound::new`] with the last `fixed` footprints of `fp` markers
    /// already installed, held at 1 (see the module's doc): the bound is
    /// on those markers and any n of the others.
    pub fn with_fixed(
        fp: &Footprints,
        fixed: usize,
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
        let free = fp.len() - fixed.min(fp.len());
        let l = l as usize;
        let need = if objective == Objective::Accuracy {
            l.max(2)
        } else {
            l.max(1)
        };
        // Free candidates, and fixed markers, covering each voxel
        // (cell-major).
        let cover = covering(fp, 0..free, cells * t, t);
        let have = covering(fp, free..fp.len(), if fixed > 0 { cells * t } else { 0 }, t);
        let items = Items::of(objective, grid, focus, need, &cover, &have)?;
        let (offsets, runs_out) = item_runs(
            fp,
            free,
            (t, items.per_cell),
            &items.weight,
            items.layer.as_deref(),
        );
        let (lp_offsets, lp_runs) = lp_runs(&offsets, &runs_out, items.per_cell);
        let lp = CoverLp::with_needs(
            items.weight.clone(),
            need as f64,
            items.needs.clone(),
            lp_offsets,
            lp_runs,
        );
        Ok(Bound {
            per_cell: items.per_cell,
            cells,
            counted: items.counted,
            weight: items.weight,
            need: need as f64,
            needs: items.needs,
            offsets,
            runs: runs_out,
            steps: 60,
            lp,
            lp_params: LpParams::default(),
        })
    }

    /// The weight of the items the fixed markers count already
    /// ([`Bound::with_fixed`]; 0 without): what every bound adds to the
    /// relaxation's.
    pub fn counted(&self) -> f64 {
        self.counted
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
        let first = sum_fixed(&self.weight) - self.priced(mu);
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
        // The relaxation bounds what the fixed markers do not count yet.
        let found = found - self.counted;
        let sub = self.subgradient(n, found);
        if sub - found <= 1e-12 * sub.abs().max(1.0) {
            return self.with_counted(sub);
        }
        let lp = self.lp.solve(n, None, None, &self.lp_params);
        self.with_counted(sub.min(lp.bound * (1.0 + 1e-8) + 1e-12))
    }

    /// A bound on the rest, plus what the fixed markers count already
    /// (with the same relative slack for its rounding).
    fn with_counted(&self, rest: f64) -> f64 {
        match self.counted {
            0.0 => rest,
            c => rest + c * (1.0 + 1e-8),
        }
    }

    /// What item `i` needs beyond the fixed markers.
    fn need_of(&self, i: usize) -> f64 {
        self.needs.as_ref().map_or(self.need, |n| n[i] as f64)
    }

    /// sum_i need_i mu_i.
    fn priced(&self, mu: &[f64]) -> f64 {
        match &self.needs {
            None => self.need * sum_fixed(mu),
            Some(nd) => {
                let each: Vec<f64> = (mu.par_iter().zip(nd.par_iter()))
                    .map(|(m, &k)| m * k as f64)
                    .collect();
                sum_fixed(&each)
            }
        }
    }

    /// The LP solve's bound alone (to `params`), for grids where the
    /// subgradient's passes over every item cost more than they gain.
    pub fn lp_bound(&self, n: usize, params: &LpParams) -> f64 {
        let all = sum_fixed(&self.weight);
        let lp = self.lp.solve(n, None, None, params);
        self.with_counted(lp.bound.min(all) * (1.0 + 1e-8) + 1e-12)
    }

    /// The subgradient descent's bound (Polyak's steps aimed at `found`).
    fn subgradient(&self, n: usize, found: f64) -> f64 {
        let p = self.per_cell;
        // The plain bounds first: every item (mu = 0, `all`), and the n best
        // coverages over need (mu = w / need), where the descent starts.
        let all = sum_fixed(&self.weight);
        let mut mu: Vec<f64> = (self.weight.iter().enumerate())
            .map(|(i, w)| w / self.need_of(i))
            .collect();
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
            let g: Vec<f64> = (cnt.par_chunks(p + 1).zip(self.weight.par_chunks(p)))
                .enumerate()
                .flat_map_iter(|(x, (d, w))| {
                    let mut run = 0u16;
                    (0..p).map(move |k| {
                        run = run.wrapping_add(d[k]);
                        if w[k] > 0.0 {
                            run as f64 - self.need_of(x * p + k)
                        } else {
                            0.0
                        }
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
                .enumerate()
                .for_each(|(i, ((m, g), w))| *m = (*m - step * g).clamp(0.0, w / self.need_of(i)));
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

/// Per candidate of the first `free` of `fp`, the (cell, first item, end item) runs of the
/// items it covers: its layers' voxels (`per_cell` = T), or its cells that
/// weigh (`per_cell` = 1; with `layer_of`, only where it counts that layer).
fn item_runs(
    fp: &Footprints,
    free: usize,
    (t, per_cell): (usize, usize),
    weight: &[f64],
    layer_of: Option<&[usize]>,
) -> (Vec<usize>, Vec<(u32, u16, u16)>) {
    let mut offsets = vec![0];
    let mut runs_out = Vec::new();
    for c in 0..free {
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

/// How many of the footprints `of` of `fp` cover each voxel (cell-major:
/// voxel (c, k) is c * t + k), over `len` voxels (0: none counted).
fn covering(fp: &Footprints, of: std::ops::Range<usize>, len: usize, t: usize) -> Vec<u32> {
    let mut cover = vec![0u32; len];
    if len == 0 {
        return cover;
    }
    for c in of {
        let (cs, ws) = fp.of(c);
        for (&x, &w) in cs.iter().zip(ws) {
            let (a, b, e) = runs(LayerRange::from_word(w), t);
            let row = &mut cover[x as usize * t..(x as usize + 1) * t];
            for k in (a..b).chain(0..e) {
                row[k] += 1;
            }
        }
    }
    cover
}

/// The relaxation's items: their weights (0: never counts, or counted by
/// the fixed markers already), what each needs beyond the fixed markers,
/// the weight those count already, and for secure the layer each cell's
/// item is taken at.
struct Items {
    per_cell: usize,
    weight: Vec<f64>,
    needs: Option<Vec<u8>>,
    /// Summed in the items' order (the same sum whatever the threads).
    counted: f64,
    layer: Option<Vec<usize>>,
}

impl Items {
    /// The items of `objective` on `grid`, each counting with `need`
    /// markers, `cover` free candidates and `have` fixed markers covering
    /// each voxel (`have` empty: none fixed).
    fn of(
        objective: Objective,
        grid: &Grid,
        focus: (
            &crate::geometry::Workspace,
            &[crate::scene::Roi],
            Option<&Route>,
        ),
        need: usize,
        cover: &[u32],
        have: &[u32],
    ) -> Result<Items> {
        let (t, cells) = (grid.layers, grid.cells());
        let has = |v: usize| have.get(v).map_or(0, |&h| h as usize);
        let left = |v: usize| need.saturating_sub(has(v));
        let mut counted = 0.0;
        let mut weight = match objective {
            Objective::Volume | Objective::Accuracy | Objective::Cost => {
                vec![measures::voxel_volume(grid, 1); cells * t]
            }
            Objective::Roi => {
                let list = roi_cells(grid, focus.0, focus.1);
                let w = 1.0 / (list.len() * t).max(1) as f64;
                let mut weight = vec![0.0; cells * t];
                for &x in &list {
                    weight[x * t..(x + 1) * t].fill(w);
                }
                weight
            }
            Objective::Route => {
                let mut weight = vec![0.0; cells * t];
                if let Some(r) = focus.2 {
                    let vox = route_voxels(grid, r)?;
                    let total = vox.iter().fold(0.0, |s, v| s + v.1);
                    for &(v, w) in &vox {
                        let (x, k) = (v % cells, v / cells);
                        if total > 0.0 {
                            weight[x * t + k] += w / total;
                        }
                    }
                }
                weight
            }
            Objective::Projected | Objective::Secure => {
                return Ok(Self::cells(
                    objective,
                    grid,
                    focus.0.area(),
                    need,
                    cover,
                    have,
                ));
            }
        };
        // Voxels: counted when the fixed markers reach `need`, else weigh
        // when the candidates can bring them there.
        for (v, w) in weight.iter_mut().enumerate() {
            if *w > 0.0 {
                match left(v) {
                    0 => {
                        counted += *w;
                        *w = 0.0;
                    }
                    k if cover[v] as usize >= k => {}
                    _ => *w = 0.0,
                }
            }
        }
        let needs =
            (!have.is_empty()).then(|| (0..cells * t).map(|v| left(v).max(1) as u8).collect());
        Ok(Items {
            per_cell: t,
            weight,
            needs,
            counted,
            layer: None,
        })
    }

    /// The items of projected (secure): cells, which count when some
    /// layer (every layer) has `need` markers, each of which counts the
    /// cell; so the candidates covering one are those that count it in
    /// some layer (secure: in the layer taken, the one of fewest markers
    /// of those the fixed ones leave short), and it needs `need` less the
    /// fixed markers of its best layer (of that layer).
    fn cells(
        objective: Objective,
        grid: &Grid,
        area: f64,
        need: usize,
        cover: &[u32],
        have: &[u32],
    ) -> Items {
        let (t, cells) = (grid.layers, grid.cells());
        let secure = objective == Objective::Secure;
        let cell_w = grid.cell_area() / area;
        let mut weight = vec![0.0; cells];
        let mut layer = vec![usize::MAX; cells];
        let mut needs = vec![need.min(255) as u8; cells];
        let mut counted = 0.0;
        for x in 0..cells {
            let row = &cover[x * t..(x + 1) * t];
            let h = |k: usize| have.get(x * t + k).map_or(0, |&h| h as usize);
            let total = |k: usize| row[k] as usize + h(k);
            if secure {
                if (0..t).all(|k| h(k) >= need) {
                    counted += cell_w;
                } else if (0..t).all(|k| total(k) >= need) {
                    let k = (0..t)
                        .filter(|&k| h(k) < need)
                        .min_by_key(|&k| total(k))
                        .expect("a layer the fixed markers leave short");
                    weight[x] = cell_w;
                    layer[x] = k;
                    needs[x] = (need - h(k)) as u8;
                }
            } else {
                let best = (0..t).map(h).max().unwrap_or(0);
                if best >= need {
                    counted += cell_w;
                } else if (0..t).any(|k| total(k) >= need) {
                    weight[x] = cell_w;
                    needs[x] = (need - best) as u8;
                }
            }
        }
        Items {
            per_cell: 1,
            weight,
            needs: (!have.is_empty()).then_some(needs),
            counted,
            layer: secure.then_some(layer),
        }
    }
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
