//! Exact incremental evaluation over candidates: the
//! counts of a placement of candidates on the search grid, changed by
//! adding or removing one footprint, and the exact change of an additive
//! objective that adding or removing one candidate makes, read from the
//! counts over that candidate's footprint alone.
//!
//! Counts are held cell-major (the T layers of a cell side by side), so
//! the layers of one footprint word are one or two contiguous runs. What
//! each objective reads besides the counts:
//! - volume, roi (its cells), route (its samples' voxels and weights, per
//!   cell): the voxels whose count crosses l;
//! - projected, secure: per cell the number of localizable layers (a cell
//!   is projected when it is above 0, secure when it is T);
//! - accuracy: per cell the good-pair layers of the placed markers and the
//!   markers that count the cell (a bit per slot), so that the good pairs a
//!   candidate makes or breaks are judged at the cells of its footprint
//!   only, with the predicate of [`measures::accuracy::good_pair`] at the
//!   cell centre (the rule of the full count, `accurate_cells`).
//!
//! Values are those of [`crate::optimize::Evaluator`] on the same grid: the
//! objective's count times its scale times the spacing factor K
//! ([`Coverage::value`]); tests/all/placement.rs checks every change
//! against a full evaluation. The cost objective (components) is not
//! additive and has no coverage ([`Coverage::supports`]).

use super::candidates::Footprints;
use super::evaluator::{Objective, roi_cells, route_voxels};
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::measures::{self, accuracy::good_pair};
use crate::route::Route;
use crate::visibility::LayerRange;
use glam::DVec2;

/// What an objective reads besides the counts (see the module's doc).
#[derive(Clone, Debug)]
enum Focus {
    /// Every voxel (volume), or those of some cells (roi).
    Voxels(Option<Vec<bool>>),
    /// Route samples per cell: `start[c]..start[c + 1]` into (layer, weight).
    Route {
        start: Vec<usize>,
        samples: Vec<(u32, f64)>,
    },
    /// Localizable layers per cell (projected, secure).
    Tally(Vec<u16>),
    /// Good-pair layers per cell (`words` u64 a cell), accurate layers per
    /// cell, markers counting each cell (`mask` u64 a cell, bit = slot),
    /// and per slot and cell where its marker's words at that cell start
    /// among its footprint's entries, plus one (dense; 0: none).
    Accuracy {
        words: usize,
        good: Vec<u64>,
        accurate: Vec<u16>,
        mask: usize,
        cover: Vec<u64>,
        dense: Vec<Vec<u32>>,
    },
}

/// The counts of a placement of candidates and what its objective reads.
#[derive(Clone, Debug)]
pub struct Coverage<'f> {
    fp: &'f Footprints,
    positions: &'f [DVec2],
    grid: Grid,
    objective: Objective,
    l: u8,
    d_lim: Option<f64>,
    /// One byte per voxel, cell-major: voxel (cell c, layer k) is c * T + k.
    counts: Vec<u8>,
    focus: Focus,
    /// The candidate in each slot.
    slots: Vec<Option<usize>>,
    /// The objective's count (voxels, cells or route weight).
    raw: f64,
    /// Objective value per unit of `raw` (before K): a voxel's volume,
    /// a cell's share of area(W), or one over the count of a share.
    scale: f64,
    /// How the evaluator turns the count into a value (the same
    /// arithmetic, so the values are equal).
    per: Per,
    /// Candidates from this index on are markers already installed
    /// ([`Coverage::fixed_from`]): the spacing factor K is taken over the
    /// pairs with one of the others, as the evaluator takes it.
    fixed_from: usize,
}

/// The evaluator's arithmetic from a count to a value (before K).
#[derive(Clone, Copy, Debug)]
enum Per {
    /// Voxels times a voxel's volume.
    Voxel,
    /// Cells times the cell area over area(W).
    Area(f64),
    /// A share: the count over this total (0 when it is 0).
    Share(f64),
}

/// The first and second run of layers of `r` among `t`: [a, b) and [0, c).
fn runs(r: LayerRange, t: usize) -> (usize, usize, usize) {
    let (lo, n) = (r.k_lo(), r.len().min(t));
    ((lo).min(t), (lo + n).min(t), (lo + n).saturating_sub(t))
}

/// Layers of `row` in `r` whose count is `v`.
#[inline]
fn count_eq(row: &[u8], r: LayerRange, v: u8) -> u32 {
    let (a, b, c) = runs(r, row.len());
    // Byte lanes (a block of 255 cannot overflow one), which the compiler
    // vectorises; u32 lanes were a quarter as wide.
    let eq = |s: &[u8]| -> u32 {
        s.chunks(255)
            .map(|b| b.iter().fold(0u8, |n, &x| n.wrapping_add((x == v) as u8)) as u32)
            .sum()
    };
    eq(&row[a..b]) + eq(&row[..c])
}

/// Bits of the layers of the ranges `words` (a footprint's words at one
/// cell, one per sensor plane that counts it; layer k = bit k % 64 of word
/// k / 64).
fn range_bits(words: &[u32], t: usize, out: &mut [u64]) {
    out.fill(0);
    for &w in words {
        let (a, b, c) = runs(LayerRange::from_word(w), t);
        for k in (a..b).chain(0..c) {
            out[k / 64] |= 1 << (k % 64);
        }
    }
}

impl<'f> Coverage<'f> {
    /// Whether `objective` is additive (has a coverage): all but cost.
    pub fn supports(objective: Objective) -> bool {
        objective != Objective::Cost
    }

    /// An empty placement of the candidates `fp` (at `positions`) on
    /// `grid`, for `objective` with at most `slots` markers at once. `roi`
    /// and `route` as the evaluator takes them (`Evaluator::with_roi`,
    /// `with_route`); `area` is area(W).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        fp: &'f Footprints,
        positions: &'f [DVec2],
        grid: &Grid,
        objective: Objective,
        l: u32,
        d_lim: Option<f64>,
        slots: usize,
        focus: (
            &crate::geometry::Workspace,
            &[crate::scene::Roi],
            Option<&Route>,
        ),
    ) -> Result<Coverage<'f>> {
        if !Self::supports(objective) {
            return Err(Error::parameter(
                "objective",
                objective.name(),
                "an additive objective (not cost: components change everywhere)",
            ));
        }
        let (t, cells) = (grid.layers, grid.cells());
        let area = focus.0.area();
        let (f, per) = match objective {
            Objective::Volume => (Focus::Voxels(None), Per::Voxel),
            Objective::Roi => {
                let list = roi_cells(grid, focus.0, focus.1);
                let mut mask = vec![false; cells];
                list.iter().for_each(|&c| mask[c] = true);
                let s = (list.len() * t).max(1) as f64;
                (Focus::Voxels(Some(mask)), Per::Share(s))
            }
            Objective::Route => {
                let route = focus.2.ok_or_else(|| {
                    Error::parameter("objective", "route", "needs a route: give --route")
                })?;
                let vox = route_voxels(grid, route)?;
                let total = vox.iter().fold(0.0, |t, v| t + v.1);
                let mut per: Vec<Vec<(u32, f64)>> = vec![Vec::new(); cells];
                for &(v, w) in &vox {
                    per[v % cells].push(((v / cells) as u32, w));
                }
                let mut start = vec![0];
                let mut samples = Vec::new();
                for p in per {
                    samples.extend(p);
                    start.push(samples.len());
                }
                (Focus::Route { start, samples }, Per::Share(total))
            }
            Objective::Projected | Objective::Secure => {
                (Focus::Tally(vec![0; cells]), Per::Area(area))
            }
            Objective::Accuracy => {
                let (words, mask) = (t.div_ceil(64), slots.div_ceil(64).max(1));
                let f = Focus::Accuracy {
                    words,
                    good: vec![0; cells * words],
                    accurate: vec![0; cells],
                    mask,
                    cover: vec![0; cells * mask],
                    dense: vec![Vec::new(); slots],
                };
                (f, Per::Voxel)
            }
            Objective::Cost => unreachable!("refused above"),
        };
        Ok(Coverage {
            fp,
            positions,
            grid: *grid,
            objective,
            l: l.clamp(1, 255) as u8,
            d_lim,
            counts: vec![0; cells * t],
            focus: f,
            slots: vec![None; slots],
            raw: 0.0,
            scale: match per {
                Per::Voxel => measures::voxel_volume(grid, 1),
                Per::Area(a) => grid.cell_area() / a,
                Per::Share(s) if s > 0.0 => 1.0 / s,
                Per::Share(_) => 0.0,
            },
            per,
            fixed_from: positions.len(),
        })
    }

    /// The same coverage with the candidates from `first` on markers
    /// already installed (`optimize --existing`): placed like the others,
    /// but K of [`Self::value`] leaves their pairs out.
    pub fn fixed_from(mut self, first: usize) -> Coverage<'f> {
        self.fixed_from = first;
        self
    }

    /// The candidates placed, by slot.
    pub fn placed(&self) -> Vec<usize> {
        self.slots.iter().flatten().copied().collect()
    }

    /// The objective's count (voxels, cells or route weight) of the
    /// placement.
    pub fn raw(&self) -> f64 {
        self.raw
    }

    /// Objective value per unit of [`Self::raw`] (before K).
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The objective's value, as the evaluator scores the placement: K
    /// times its scale times the count.
    pub fn value(&self) -> f64 {
        let placed = self.placed();
        let (fixed, added): (Vec<usize>, Vec<usize>) =
            placed.iter().partition(|&&c| c >= self.fixed_from);
        let pos: Vec<DVec2> = (fixed.iter().chain(&added))
            .map(|&c| self.positions[c])
            .collect();
        let dm = measures::d_min_added(&pos, fixed.len());
        let k = measures::k_factor(dm, self.d_lim);
        k * self.unscaled_value(self.raw)
    }

    /// A count's value before K, in the evaluator's arithmetic.
    pub fn unscaled_value(&self, raw: f64) -> f64 {
        match self.per {
            Per::Voxel => measures::voxel_volume(&self.grid, raw.round() as u64),
            Per::Area(a) => raw * self.grid.cell_area() / a,
            Per::Share(s) if s > 0.0 => raw / s,
            Per::Share(_) => 0.0,
        }
    }

    /// Memory held, in bytes (the footprints are shared and not counted).
    pub fn bytes(&self) -> usize {
        let f = match &self.focus {
            Focus::Voxels(m) => m.as_ref().map_or(0, |m| m.len()),
            Focus::Route { start, samples } => start.len() * 8 + samples.len() * 16,
            Focus::Tally(t) => t.len() * 2,
            Focus::Accuracy {
                good,
                accurate,
                cover,
                dense,
                ..
            } => {
                good.len() * 8
                    + accurate.len() * 2
                    + cover.len() * 8
                    + dense.iter().map(|d| d.len() * 4).sum::<usize>()
            }
        };
        self.counts.len() + f
    }

    fn row(&self, c: usize) -> &[u8] {
        let t = self.grid.layers;
        &self.counts[c * t..(c + 1) * t]
    }

    /// The exact change of the objective's count that adding candidate `c`
    /// makes (its footprint's cells only).
    pub fn add_gain(&self, c: usize) -> f64 {
        self.change(c, None)
    }

    /// The exact change (<= 0) of the objective's count that removing the
    /// marker in `slot` makes.
    pub fn remove_gain(&self, slot: usize) -> f64 {
        match self.slots[slot] {
            Some(c) => self.change(c, Some(slot)),
            None => 0.0,
        }
    }

    /// The change of adding `c` (`removing`: None) or removing it from
    /// `removing`'s slot.
    fn change(&self, c: usize, removing: Option<usize>) -> f64 {
        let (cells, words) = self.fp.of(c);
        let (t, l) = (self.grid.layers, self.l);
        // A count that crosses l: l - 1 when adding, l when removing.
        let (at, sign) = match removing {
            None => (l - 1, 1.0),
            Some(_) => (l, -1.0),
        };
        let it = cells
            .iter()
            .zip(words)
            .map(|(&x, &w)| (x as usize, LayerRange::from_word(w)));
        match &self.focus {
            Focus::Voxels(mask) => {
                let n: u64 = it
                    .filter(|(x, _)| mask.as_ref().is_none_or(|m| m[*x]))
                    .map(|(x, r)| count_eq(self.row(x), r, at) as u64)
                    .sum();
                sign * n as f64
            }
            Focus::Route { start, samples } => {
                let mut s = 0.0;
                for (x, r) in it {
                    for &(k, w) in &samples[start[x]..start[x + 1]] {
                        if r.contains(k as usize, t) && self.counts[x * t + k as usize] == at {
                            s += w;
                        }
                    }
                }
                sign * s
            }
            Focus::Tally(tally) => {
                let secure = self.objective == Objective::Secure;
                let mut n = 0i64;
                // A cell's layers crossing l, summed over its disjoint
                // ranges (several sensors), change its tally at once.
                for (x, ws) in self.fp.cells_of(c) {
                    let d: i64 = ws
                        .iter()
                        .map(|&w| count_eq(self.row(x), LayerRange::from_word(w), at) as i64)
                        .sum();
                    if d == 0 {
                        continue;
                    }
                    let before = tally[x] as i64;
                    let after = before + sign as i64 * d;
                    n += if secure {
                        (after == t as i64) as i64 - (before == t as i64) as i64
                    } else {
                        (after > 0) as i64 - (before > 0) as i64
                    };
                }
                n as f64
            }
            Focus::Accuracy { .. } => {
                let mut sc = AccScratch::new(t);
                let n: i64 = (self.fp.cells_of(c))
                    .map(|(x, ws)| self.acc_cell(c, x, ws, removing, &mut sc).0)
                    .sum();
                n as f64
            }
        }
    }

    /// At cell `x` of candidate `c`'s footprint (ranges `rc`): the change of
    /// accurate layers that adding `c` (or removing it from slot
    /// `removing`) makes, and the good-pair layers after (in `sc.good`).
    fn acc_cell(
        &self,
        c: usize,
        x: usize,
        rc: &[u32],
        removing: Option<usize>,
        sc: &mut AccScratch,
    ) -> (i64, u16) {
        let Focus::Accuracy {
            words,
            good,
            accurate,
            mask,
            cover,
            dense,
        } = &self.focus
        else {
            unreachable!("accuracy focus")
        };
        let (t, w) = (self.grid.layers, *words);
        let nx = self.grid.nx;
        let centre = self.grid.cell_center(x / nx, x % nx);
        let before = &good[x * w..(x + 1) * w];
        range_bits(rc, t, &mut sc.rc);
        let slots = &cover[x * mask..(x + 1) * mask];
        let members = slots.iter().enumerate().flat_map(|(i, &m)| {
            (0..64)
                .filter(move |b| m >> b & 1 == 1)
                .map(move |b| i * 64 + b)
        });
        sc.good.copy_from_slice(before);
        match removing {
            None => {
                let dc = self.positions[c] - centre;
                for s in members {
                    let cb = self.slots[s].expect("a covering slot holds a marker");
                    range_bits(self.slot_words(cb, dense[s][x]), t, &mut sc.other);
                    let new = (0..w).any(|i| sc.rc[i] & sc.other[i] & !sc.good[i] != 0);
                    if new && good_pair(dc, self.positions[cb] - centre) {
                        for i in 0..w {
                            sc.good[i] |= sc.rc[i] & sc.other[i];
                        }
                    }
                }
            }
            Some(gone) => {
                // Layers outside c's are kept (a pair with c covers only
                // c's); of c's good layers, those another pair covers stay.
                let mut open = false;
                for (i, &b) in before.iter().enumerate() {
                    sc.open[i] = b & sc.rc[i];
                    sc.good[i] = b & !sc.rc[i];
                    open |= sc.open[i] != 0;
                }
                let others: Vec<usize> = members.filter(|&s| s != gone).collect();
                sc.bits.clear();
                for &s in &others {
                    let cs = self.slots[s].expect("a covering slot holds a marker");
                    range_bits(self.slot_words(cs, dense[s][x]), t, &mut sc.other);
                    sc.bits.extend_from_slice(&sc.other);
                }
                'pairs: for a in 0..others.len() {
                    for b in a + 1..others.len() {
                        if !open {
                            break 'pairs;
                        }
                        let (ba, bb) = (&sc.bits[a * w..(a + 1) * w], &sc.bits[b * w..(b + 1) * w]);
                        let hit = (0..w).any(|i| ba[i] & bb[i] & sc.open[i] != 0);
                        let (pa, pb) = (
                            self.positions[self.slots[others[a]].expect("held")],
                            self.positions[self.slots[others[b]].expect("held")],
                        );
                        if hit && good_pair(pa - centre, pb - centre) {
                            open = false;
                            for i in 0..w {
                                let both = ba[i] & bb[i] & sc.open[i];
                                sc.good[i] |= both;
                                sc.open[i] &= !both;
                                open |= sc.open[i] != 0;
                            }
                        }
                    }
                }
            }
        }
        let after = if self.l <= 2 {
            // A good pair is two markers: l is reached where it is.
            sc.good.iter().map(|g| g.count_ones()).sum::<u32>() as u16
        } else {
            let row = self.row(x);
            let step: i16 = if removing.is_some() { -1 } else { 1 };
            let mut n = 0u32;
            for (k, &count) in row.iter().enumerate() {
                let add = if sc.rc[k / 64] >> (k % 64) & 1 == 1 {
                    step
                } else {
                    0
                };
                if count as i16 + add >= self.l as i16 && sc.good[k / 64] >> (k % 64) & 1 == 1 {
                    n += 1;
                }
            }
            n as u16
        };
        (after as i64 - accurate[x] as i64, after)
    }

    /// Voxels of candidate `c`'s footprint whose count is `at` (in the
    /// objective's cells, for roi): what a group of markers that adds `c`
    /// could bring to l, the order in which pairs are tried.
    pub fn potential(&self, c: usize, at: u8) -> u64 {
        let (cells, words) = self.fp.of(c);
        let mask = match &self.focus {
            Focus::Voxels(Some(m)) => Some(m),
            _ => None,
        };
        cells
            .iter()
            .zip(words)
            .filter(|(x, _)| mask.is_none_or(|m| m[**x as usize]))
            .map(|(&x, &w)| count_eq(self.row(x as usize), LayerRange::from_word(w), at) as u64)
            .sum()
    }

    /// The sensor's l.
    pub fn l(&self) -> u8 {
        self.l
    }

    /// Slots (markers at most at once).
    pub fn capacity(&self) -> usize {
        self.slots.len()
    }

    /// A free slot, if any.
    pub fn free_slot(&self) -> Option<usize> {
        self.slots.iter().position(|s| s.is_none())
    }

    /// The slot holding candidate `c`, if placed.
    pub fn slot_of(&self, c: usize) -> Option<usize> {
        self.slots.iter().position(|&s| s == Some(c))
    }

    /// Adds candidate `c` in a free slot (refused when none is free);
    /// returns the slot.
    pub fn add(&mut self, c: usize) -> Result<usize> {
        let slot = self.free_slot().ok_or_else(|| {
            Error::Internal(format!("no free slot of {} for a marker", self.slots.len()))
        })?;
        self.apply(c, slot, false);
        Ok(slot)
    }

    /// Removes the marker in `slot` (nothing when it is empty).
    pub fn remove(&mut self, slot: usize) {
        if let Some(c) = self.slots[slot] {
            self.apply(c, slot, true);
        }
    }

    /// Moves the counts and the focus by one footprint.
    fn apply(&mut self, c: usize, slot: usize, removing: bool) {
        let gain = self.change(c, removing.then_some(slot));
        // Accuracy's per-cell state is read before the counts move.
        if let Focus::Accuracy { .. } = self.focus {
            self.apply_accuracy(c, slot, removing);
        }
        let (cells, words) = self.fp.of(c);
        let (t, l) = (self.grid.layers, self.l);
        for (&x, &w) in cells.iter().zip(words) {
            let (x, r) = (x as usize, LayerRange::from_word(w));
            let (a, b, e) = runs(r, t);
            let row = &mut self.counts[x * t..(x + 1) * t];
            let mut crossed = 0u16;
            for k in (a..b).chain(0..e) {
                if removing {
                    crossed += (row[k] == l) as u16;
                    row[k] -= 1;
                } else {
                    row[k] += 1;
                    crossed += (row[k] == l) as u16;
                }
            }
            if let Focus::Tally(tally) = &mut self.focus {
                if removing {
                    tally[x] -= crossed;
                } else {
                    tally[x] += crossed;
                }
            }
        }
        self.slots[slot] = (!removing).then_some(c);
        self.raw += gain;
    }

    /// The words of candidate `c` at the cell whose entries start at its
    /// `at`-th (plus one, as a slot's dense index keeps it; 0: none).
    fn slot_words(&self, c: usize, at: u32) -> &[u32] {
        let (cells, words) = self.fp.of(c);
        let Some(a) = (at as usize).checked_sub(1) else {
            return &[];
        };
        let b = a + cells[a..].iter().take_while(|&&x| x == cells[a]).count();
        &words[a..b]
    }

    fn apply_accuracy(&mut self, c: usize, slot: usize, removing: bool) {
        let (cells, _) = self.fp.of(c);
        let t = self.grid.layers;
        let mut sc = AccScratch::new(t);
        let mut updates = Vec::with_capacity(cells.len());
        let mut at = 0u32;
        for (x, ws) in self.fp.cells_of(c) {
            let (_, after) = self.acc_cell(c, x, ws, removing.then_some(slot), &mut sc);
            updates.push((x, at + 1, after, sc.good.clone()));
            at += ws.len() as u32;
        }
        let Focus::Accuracy {
            words: wd,
            good,
            accurate,
            mask,
            cover,
            dense,
        } = &mut self.focus
        else {
            unreachable!("accuracy focus")
        };
        let d = &mut dense[slot];
        if !removing && d.is_empty() {
            d.resize(self.grid.cells(), 0);
        }
        for (x, first, after, g) in updates {
            // The slot's first entry at each cell of its footprint.
            d[x] = if removing { 0 } else { first };
            good[x * *wd..(x + 1) * *wd].copy_from_slice(&g);
            accurate[x] = after;
            let bit = &mut cover[x * *mask + slot / 64];
            if removing {
                *bit &= !(1 << (slot % 64));
            } else {
                *bit |= 1 << (slot % 64);
            }
        }
    }
}

/// Per-cell buffers of the accuracy objective's changes.
struct AccScratch {
    rc: Vec<u64>,
    other: Vec<u64>,
    good: Vec<u64>,
    open: Vec<u64>,
    bits: Vec<u64>,
}

impl AccScratch {
    fn new(t: usize) -> AccScratch {
        let w = t.div_ceil(64);
        AccScratch {
            rc: vec![0; w],
            other: vec![0; w],
            good: vec![0; w],
            open: vec![0; w],
            bits: Vec::new(),
        }
    }
}
