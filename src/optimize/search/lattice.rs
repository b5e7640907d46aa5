//! The search over candidates, with the exact gains of
//! [`Coverage`]: markers added one at a time, each the candidate of best
//! gain; when no single candidate gains (with l >= 2 a lone marker in a
//! room nobody sees gains nothing while a pair gains the room), the best
//! group of up to l (a pair, or a triple when l = 3) whose first member
//! sees most voxels that the group could bring to l; then swap moves
//! (remove one, add the best one) to a local optimum, and when no single
//! swap gains, a pair swap (remove the two markers that lose least, add
//! the best pair; [`LatticeParams::pair_swaps`] pairs among the three that
//! lose least). Every move is judged by its exact change; a move is
//! taken only when it gains, so the search ends.
//!
//! Why no lazy (stale) gains: with l >= 2 the objectives are not
//! submodular (a marker's gain grows as others come), so a stale gain is no
//! upper bound and a lazy queue could pass the best candidate over; every
//! step scans the candidates, in parallel, ties to the first.
//!
//! Spacing (d_lim) is kept: a candidate closer than d_lim to a placed
//! marker is not eligible. Markers already installed are placed first and
//! held ([`Lattice::fix`]): never removed nor swapped, not counted among
//! the n added. Deterministic: no random draw, scans return in
//! candidate order. Never writes, never decides a budget.

use crate::optimize::score::coverage::Coverage;
use glam::DVec2;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Knobs of the search.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatticeParams {
    /// First members tried for a pair (or triple): those whose footprint
    /// holds most voxels the group could bring to l.
    pub group_width: usize,
    /// Pairs of markers removed in a pair swap when no single swap gains
    /// (the pairs among the markers that lose least); 0: no pair swaps.
    pub pair_swaps: usize,
    /// Rounds of destroy and repair after the local optimum
    /// ([`Lattice::destroy_repair`]), and the markers each removes.
    pub rounds: usize,
    pub destroy: usize,
}

impl Default for LatticeParams {
    fn default() -> LatticeParams {
        LatticeParams {
            group_width: 16,
            pair_swaps: 3,
            rounds: 20,
            destroy: 6,
        }
    }
}

/// A change is taken when it gains more than this (counts are whole
/// voxels or cells; route weights are sums of floats).
const EPS: f64 = 1e-9;

/// A placement of candidates being searched.
pub struct Lattice<'c> {
    pub cov: Coverage<'c>,
    /// Candidates within d_lim of each candidate (not itself).
    near: Vec<Vec<u32>>,
    /// Placed markers within d_lim of each candidate.
    blocked: Vec<u32>,
    placed: Vec<bool>,
    /// Candidates held placed ([`Lattice::fix`]).
    fixed: Vec<bool>,
    pub params: LatticeParams,
    /// Exact gains computed so far.
    pub gains: u64,
}

impl<'c> Lattice<'c> {
    /// A search of `cov` (empty) over candidates at `positions`, keeping
    /// `d_lim` between markers.
    pub fn new(cov: Coverage<'c>, positions: &[DVec2], d_lim: Option<f64>) -> Lattice<'c> {
        let n = positions.len();
        Lattice {
            near: neighbours(positions, d_lim),
            blocked: vec![0; n],
            placed: vec![false; n],
            fixed: vec![false; n],
            cov,
            params: LatticeParams::default(),
            gains: 0,
        }
    }

    /// Candidate `c` may be added now.
    pub fn eligible(&self, c: usize) -> bool {
        !self.placed[c] && self.blocked[c] == 0
    }

    /// Places candidates `ids` and holds them (markers already installed:
    /// they stay whatever their spacing, and are not counted by
    /// [`Self::len`]).
    pub fn fix(&mut self, ids: &[usize]) {
        for &c in ids {
            if c < self.placed.len() && !self.placed[c] {
                self.cov.add(c).expect("a slot for each fixed marker");
                self.placed[c] = true;
                self.fixed[c] = true;
                for &o in &self.near[c] {
                    self.blocked[o as usize] += 1;
                }
            }
        }
    }

    /// The candidates placed and not fixed (by slot).
    pub fn added(&self) -> Vec<usize> {
        (self.cov.placed().into_iter())
            .filter(|&c| !self.fixed[c])
            .collect()
    }

    /// Markers placed, the fixed ones left out.
    pub fn len(&self) -> usize {
        (self.placed.iter().zip(&self.fixed))
            .filter(|&(&p, &f)| p && !f)
            .count()
    }

    /// Markers that may still be added (slots left).
    fn room(&self) -> usize {
        let held = self.fixed.iter().filter(|&&f| f).count();
        self.cov.capacity() - held
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Adds `c` (eligible, with a free slot).
    pub fn add(&mut self, c: usize) {
        debug_assert!(self.eligible(c));
        self.cov.add(c).expect("a free slot");
        self.placed[c] = true;
        for &o in &self.near[c] {
            self.blocked[o as usize] += 1;
        }
    }

    /// Removes the marker of candidate `c`.
    pub fn remove(&mut self, c: usize) {
        if let Some(s) = self.cov.slot_of(c) {
            self.cov.remove(s);
            self.placed[c] = false;
            for &o in &self.near[c] {
                self.blocked[o as usize] -= 1;
            }
        }
    }

    /// Starts from `ids` (those eligible in turn, while slots last).
    pub fn start_from(&mut self, ids: &[usize]) {
        for &c in ids {
            if c < self.placed.len() && self.eligible(c) && self.cov.free_slot().is_some() {
                self.add(c);
            }
        }
    }

    /// The eligible candidate of best gain (the first of equals), with its
    /// gain; `None` when none is eligible.
    pub fn best_single(&mut self) -> Option<(f64, usize)> {
        let n = self.placed.len();
        let this = &*self;
        let best = (0..n)
            .into_par_iter()
            .filter(|&c| this.eligible(c))
            .map(|c| (this.cov.add_gain(c), c))
            .reduce_with(|a, b| {
                if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
                    b
                } else {
                    a
                }
            });
        self.gains += (0..n).filter(|&c| self.eligible(c)).count() as u64;
        best
    }

    /// The best group of `k` eligible candidates found (first members:
    /// the [`LatticeParams::group_width`] of most voxels the group could
    /// bring to l), with its total gain; `None` when fewer are eligible.
    pub fn best_group(&mut self, k: usize, width: usize) -> Option<(f64, Vec<usize>)> {
        if k <= 1 {
            return self.best_single().map(|(g, c)| (g, vec![c]));
        }
        let l = self.cov.l();
        let at = l.saturating_sub(k as u8);
        let n = self.placed.len();
        let this = &*self;
        let mut firsts: Vec<(u64, usize)> = (0..n)
            .into_par_iter()
            .filter(|&c| this.eligible(c))
            .map(|c| (this.cov.potential(c, at), c))
            .collect();
        firsts.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        firsts.truncate(width.max(1));
        let mut best: Option<(f64, Vec<usize>)> = None;
        for (_, a) in firsts {
            let ga = self.cov.add_gain(a);
            self.gains += 1;
            self.add(a);
            if let Some((gr, mut rest)) = self.best_group(k - 1, (width / 3).max(4)) {
                let total = ga + gr;
                if best.as_ref().is_none_or(|b| total > b.0 + EPS) {
                    rest.insert(0, a);
                    best = Some((total, rest));
                }
            }
            self.remove(a);
        }
        best
    }

    /// Adds markers until there are `n` (or none is eligible): the best
    /// single while one gains, else the best group of up to l (at most
    /// what is left to add) when it gains, else the single that sees most
    /// voxels one more marker short of l.
    pub fn grow(&mut self, n: usize) {
        self.grow_until(n, &mut || false);
    }

    /// [`Self::grow`], asking `stop` before each marker is added: false
    /// when it stopped (the placement is then part grown).
    pub fn grow_until(&mut self, n: usize, stop: &mut dyn FnMut() -> bool) -> bool {
        let l = self.cov.l() as usize;
        while self.len() < n.min(self.room()) {
            if stop() {
                return false;
            }
            let Some((g, c)) = self.best_single() else {
                return true;
            };
            if g > EPS {
                self.add(c);
                continue;
            }
            let k = l.min(n - self.len());
            if k >= 2
                && let Some((gg, group)) = self.best_group(k, self.params.group_width)
                && gg > EPS
            {
                group.into_iter().for_each(|c| self.add(c));
                continue;
            }
            let at = (l as u8).saturating_sub(2);
            let pick = (0..self.placed.len())
                .filter(|&c| self.eligible(c))
                .max_by(|&a, &b| {
                    (self.cov.potential(a, at).cmp(&self.cov.potential(b, at))).then(b.cmp(&a))
                })
                .unwrap_or(c);
            self.add(pick);
        }
        true
    }

    /// Swap moves to a local optimum: each marker in turn removed and the
    /// best candidate added in its place when that gains; when a whole
    /// pass gains nothing, pair swaps ([`LatticeParams::pair_swaps`]).
    /// Returns the swaps taken.
    pub fn improve(&mut self) -> u64 {
        self.improve_until(&mut || false).unwrap_or(0)
    }

    /// [`Self::improve`], asking `stop` before each swap is tried: `None`
    /// when it stopped (the placement is then part improved).
    pub fn improve_until(&mut self, stop: &mut dyn FnMut() -> bool) -> Option<u64> {
        let mut taken = 0;
        loop {
            let mut gained = false;
            for c in self.added() {
                if stop() {
                    return None;
                }
                if !self.placed[c] {
                    continue;
                }
                let before = self.cov.raw();
                self.remove(c);
                match self.best_single() {
                    Some((g, b)) if self.cov.raw() + g > before + EPS && b != c => {
                        self.add(b);
                        taken += 1;
                        gained = true;
                    }
                    _ => self.add(c),
                }
            }
            if !gained {
                if stop() {
                    return None;
                }
                if self.pair_swap() {
                    taken += 1;
                    continue;
                }
                return Some(taken);
            }
        }
    }

    /// One pair swap that gains, if one is found among the pairs of the
    /// markers that lose least.
    fn pair_swap(&mut self) -> bool {
        if self.params.pair_swaps == 0 || self.len() < 2 {
            return false;
        }
        let mut losses: Vec<(f64, usize)> = self
            .added()
            .into_iter()
            .map(|c| {
                let s = self.cov.slot_of(c).expect("placed");
                (self.cov.remove_gain(s), c)
            })
            .collect();
        self.gains += losses.len() as u64;
        // Least loss first (gains are <= 0).
        losses.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let m = losses.len().min(3);
        let mut pairs = Vec::new();
        for a in 0..m {
            for b in a + 1..m {
                pairs.push((losses[a].1, losses[b].1));
            }
        }
        pairs.truncate(self.params.pair_swaps);
        for (a, b) in pairs {
            let before = self.cov.raw();
            self.remove(a);
            self.remove(b);
            match self.best_group(2, self.params.group_width) {
                Some((g, group)) if self.cov.raw() + g > before + EPS => {
                    group.into_iter().for_each(|c| self.add(c));
                    return true;
                }
                _ => {
                    self.add(a);
                    self.add(b);
                }
            }
        }
        false
    }

    /// Destroy and repair ([`LatticeParams::rounds`] times), from a local
    /// optimum: the [`LatticeParams::destroy`] markers nearest a marker
    /// drawn by `rng` removed, markers grown back to as many as before
    /// ([`Self::grow_until`]), then swaps to a local optimum among the
    /// markers within twice the removed ones' distance of that marker
    /// (each swapped for the best candidate anywhere); kept when the count
    /// rises, else the placement before restored. A swap alone moves one
    /// marker and cannot leave a local optimum whose region wants its
    /// markers arranged otherwise; on the 30 x 50 m warehouse map this
    /// lifted n = 32 from 0.840 to 0.877 on the search grid. `None` when
    /// `stop` stopped it; else the rounds kept.
    pub fn destroy_repair(
        &mut self,
        positions: &[DVec2],
        rng: &mut crate::optimize::rng::Rng,
        stop: &mut dyn FnMut() -> bool,
    ) -> Option<u64> {
        let n = self.len();
        let (rounds, k) = (self.params.rounds, self.params.destroy.min(n));
        if k == 0 {
            return Some(0);
        }
        let (mut best, mut best_raw, mut kept) = (self.added(), self.cov.raw(), 0);
        for _ in 0..rounds {
            if stop() {
                return None;
            }
            let mut placed = self.added();
            placed.sort_unstable();
            let c0 = positions[placed[rng.below(placed.len())]];
            let d = |c: usize| positions[c].distance(c0);
            placed.sort_by(|&a, &b| d(a).total_cmp(&d(b)).then(a.cmp(&b)));
            let radius = 2.0 * d(placed[k - 1]);
            placed[..k].iter().for_each(|&c| self.remove(c));
            if !self.grow_until(n, stop) || !self.improve_within(positions, c0, radius, stop) {
                return None;
            }
            if self.cov.raw() > best_raw + EPS {
                (best, best_raw) = (self.added(), self.cov.raw());
                kept += 1;
            } else {
                self.added().into_iter().for_each(|c| self.remove(c));
                self.start_from(&best);
            }
        }
        Some(kept)
    }

    /// Swaps to a local optimum among the markers within `radius` of `c0`
    /// (each removed in turn and the best candidate anywhere added in its
    /// place when that gains); false when `stop` stopped it.
    fn improve_within(
        &mut self,
        positions: &[DVec2],
        c0: DVec2,
        radius: f64,
        stop: &mut dyn FnMut() -> bool,
    ) -> bool {
        loop {
            let mut gained = false;
            let mut near = self.added();
            near.retain(|&c| positions[c].distance(c0) <= radius);
            near.sort_unstable();
            for c in near {
                if stop() {
                    return false;
                }
                if !self.placed[c] {
                    continue;
                }
                let before = self.cov.raw();
                self.remove(c);
                match self.best_single() {
                    Some((g, b)) if self.cov.raw() + g > before + EPS && b != c => {
                        self.add(b);
                        gained = true;
                    }
                    _ => self.add(c),
                }
            }
            if !gained {
                return true;
            }
        }
    }

    /// Removes markers, each the one whose removal loses least (the first
    /// of equals), until at most `n` are placed.
    pub fn shrink_to(&mut self, n: usize) {
        while self.len() > n {
            let least = (self.added().into_iter())
                .map(|c| {
                    let s = self.cov.slot_of(c).expect("placed");
                    (self.cov.remove_gain(s), c)
                })
                .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)));
            self.gains += self.len() as u64;
            match least {
                Some((_, c)) => self.remove(c),
                None => break,
            }
        }
    }

    /// Grows to `n` in stages, each a third more markers than the last
    /// (at least one), with swaps to a local optimum after each
    /// ([`Self::improve_until`]): a placement of n grown from far fewer
    /// takes the path a sweep of every n in turn would (each n from the
    /// local optimum of the one before), which ends higher than growing
    /// to n at once and swapping there (the 30 x 50 m warehouse map, n =
    /// 28 from none: 0.8725 on the scene's grid grown at once, the sweep
    /// of every n 0.8897), for fewer swaps in all. `None` when `stop`
    /// stopped it; else the swaps taken.
    pub fn grow_in_stages(&mut self, n: usize, stop: &mut dyn FnMut() -> bool) -> Option<u64> {
        let mut swaps = 0;
        loop {
            let len = self.len();
            let stage = n.min((len + len / 3).max(len + 1));
            if !self.grow_until(stage, stop) {
                return None;
            }
            swaps += self.improve_until(stop)?;
            if stage >= n || self.len() < stage {
                return Some(swaps);
            }
        }
    }

    /// Adds, for each of `targets` in turn (while slots last), the eligible
    /// candidate nearest it within `reach` (the first of equals; none when
    /// none is eligible there). `index` buckets `positions`.
    pub fn start_near(
        &mut self,
        positions: &[DVec2],
        index: &Buckets,
        targets: &[DVec2],
        reach: f64,
    ) {
        for &p in targets {
            if self.cov.free_slot().is_none() {
                break;
            }
            let nearest = (index.within(positions, p, reach).into_iter())
                .filter(|&c| self.eligible(c))
                .min_by(|&a, &b| {
                    let d = |c: usize| positions[c].distance_squared(p);
                    d(a).total_cmp(&d(b)).then(a.cmp(&b))
                });
            if let Some(c) = nearest {
                self.add(c);
            }
        }
    }

    /// Swap moves among near candidates to a local optimum: each marker in
    /// turn removed and the eligible candidate of best gain within `reach`
    /// of it added in its place when that gains, until a whole pass gains
    /// nothing. Each pass costs the markers times the candidates near each,
    /// not times all of them, so that it scales with the site. `stop` is
    /// asked before each swap is tried: `None` when it stopped. Returns the
    /// swaps taken.
    pub fn improve_near(
        &mut self,
        positions: &[DVec2],
        index: &Buckets,
        reach: f64,
        stop: &mut dyn FnMut() -> bool,
    ) -> Option<u64> {
        let mut taken = 0;
        loop {
            let mut gained = false;
            for c in self.added() {
                if stop() {
                    return None;
                }
                if !self.placed[c] {
                    continue;
                }
                let before = self.cov.raw();
                self.remove(c);
                let near: Vec<usize> = (index.within(positions, positions[c], reach).into_iter())
                    .filter(|&b| self.eligible(b))
                    .collect();
                self.gains += near.len() as u64;
                let this = &*self;
                let best = (near.par_iter())
                    .map(|&b| (this.cov.add_gain(b), b))
                    .reduce_with(|a, b| {
                        if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
                            b
                        } else {
                            a
                        }
                    });
                match best {
                    Some((g, b)) if self.cov.raw() + g > before + EPS && b != c => {
                        self.add(b);
                        taken += 1;
                        gained = true;
                    }
                    _ => self.add(c),
                }
            }
            if !gained {
                return Some(taken);
            }
        }
    }

    /// Grows to `n` then improves: the search's local optimum.
    pub fn search(&mut self, n: usize) {
        self.grow(n);
        self.improve();
    }
}

/// Every placement of `n` of the candidates that keeps the spacing, the
/// best count and one placement reaching it; `None` when there are more
/// than `limit` placements to try (or none keeps the spacing).
pub fn exhaustive(lat: &mut Lattice, n: usize, limit: u64) -> Option<(f64, Vec<usize>)> {
    let free = lat.fixed.iter().filter(|&&f| !f).count();
    if binomial(free as u64, n as u64) > limit {
        return None;
    }
    let mut best: Option<(f64, Vec<usize>)> = None;
    let mut chosen = Vec::new();
    fn go(
        lat: &mut Lattice,
        from: usize,
        n: usize,
        chosen: &mut Vec<usize>,
        best: &mut Option<(f64, Vec<usize>)>,
    ) {
        if chosen.len() == n {
            let v = lat.cov.raw();
            if best.as_ref().is_none_or(|b| v > b.0 + EPS) {
                *best = Some((v, chosen.clone()));
            }
            return;
        }
        for c in from..lat.placed.len() {
            if lat.eligible(c) {
                lat.add(c);
                chosen.push(c);
                go(lat, c + 1, n, chosen, best);
                chosen.pop();
                lat.remove(c);
            }
        }
    }
    go(lat, 0, n, &mut chosen, &mut best);
    best
}

/// n choose k, saturating.
pub fn binomial(n: u64, k: u64) -> u64 {
    if k > n {
        return 0;
    }
    let k = k.min(n - k);
    let mut r: u128 = 1;
    for i in 0..k {
        r = r * (n - i) as u128 / (i + 1) as u128;
        if r > u64::MAX as u128 {
            return u64::MAX;
        }
    }
    r as u64
}

/// Positions bucketed on a square grid, to find those near a point.
pub struct Buckets {
    size: f64,
    cells: std::collections::HashMap<(i64, i64), Vec<u32>>,
}

impl Buckets {
    /// `positions` in buckets of `size` (> 0; else one bucket).
    pub fn new(positions: &[DVec2], size: f64) -> Buckets {
        let size = if size.is_finite() && size > 0.0 {
            size
        } else {
            f64::INFINITY
        };
        let mut cells: std::collections::HashMap<(i64, i64), Vec<u32>> = Default::default();
        for (i, &p) in positions.iter().enumerate() {
            cells.entry(Self::key(p, size)).or_default().push(i as u32);
        }
        Buckets { size, cells }
    }

    fn key(p: DVec2, size: f64) -> (i64, i64) {
        if size.is_infinite() {
            return (0, 0);
        }
        ((p.x / size).floor() as i64, (p.y / size).floor() as i64)
    }

    /// The positions within `r` (at most the bucket size) of `p`, in
    /// index order.
    pub fn within(&self, positions: &[DVec2], p: DVec2, r: f64) -> Vec<usize> {
        let (bx, by) = Self::key(p, self.size);
        let mut out = Vec::new();
        for dx in -1..=1 {
            for dy in -1..=1 {
                for &j in self.cells.get(&(bx + dx, by + dy)).into_iter().flatten() {
                    if positions[j as usize].distance(p) <= r {
                        out.push(j as usize);
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// For each position, the others closer than `d_lim` (bucketed by d_lim).
fn neighbours(positions: &[DVec2], d_lim: Option<f64>) -> Vec<Vec<u32>> {
    let n = positions.len();
    let Some(d) = d_lim.filter(|d| *d > 0.0) else {
        return vec![Vec::new(); n];
    };
    let key = |p: DVec2| ((p.x / d).floor() as i64, (p.y / d).floor() as i64);
    let mut buckets: std::collections::HashMap<(i64, i64), Vec<u32>> = Default::default();
    for (i, &p) in positions.iter().enumerate() {
        buckets.entry(key(p)).or_default().push(i as u32);
    }
    (0..n)
        .into_par_iter()
        .map(|i| {
            let p = positions[i];
            let (bx, by) = key(p);
            let mut out = Vec::new();
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for &j in buckets.get(&(bx + dx, by + dy)).into_iter().flatten() {
                        if j as usize != i && positions[j as usize].distance(p) < d {
                            out.push(j);
                        }
                    }
                }
            }
            out.sort_unstable();
            out
        })
        .collect()
}
