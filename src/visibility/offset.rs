//! Sensors mounted off the robot's centre (DESIGN.md 3, "Mounting
//! offsets"): in layer k (headings theta within step/2 of theta_k)
//! sensor s of a robot at p stands at p + R(theta) o_s. Every pose of a
//! voxel (robot cell c, layer k) puts the sensor inside the cell c swept
//! along the arc of R(theta) o_s over the layer, whose bounding box lies
//! in the union of the grid cells of a block `c + D_k` that depends on k
//! alone ([`Block`]). Each
//! of those cells' words of the sensor computed as if it sat at the
//! robot's centre (the "centred" words, one plane per sensor) says where
//! a sensor standing anywhere in that cell sees B at every heading of
//! layer k; so layer k of cell c counts B for sensor s when every cell of
//! `c + D_k` counts it at layer k (a cell beyond the grid, not free, or
//! beyond the landmark's reach counts nothing: a sensor outside W sees
//! nothing), and c itself is free (the robot's reference point is in W).
//!
//! The layers of a cell that pass are any subset of the circle of
//! layers, not one range. They are written as the runs of the union over
//! the offset sensors that hold one of [`ANCHORS`] fixed layers (k = q T /
//! ANCHORS): taking the run through a fixed layer is monotone in the set
//! (a smaller set gives a sub-run), so the GPU path, whose centred words
//! lie inside the CPU's, never counts a voxel the CPU does not; a run of
//! at least T / ANCHORS layers always holds an anchor, a shorter one may
//! be lost (conservative). The centred sensors' words join them as they
//! are, and [`union_arcs`] merges all of it into disjoint ranges: a
//! footprint of a scene with offsets has (centred sensors + ANCHORS)
//! planes. Both paths run this pass on the host, the CPU on its own
//! centred words, the GPU on the device's (`shaders/visibility.wgsl`
//! writes them unmerged for such a scene).
//!
//! Owns the blocks and the pass; never tests geometry itself (the
//! centred words do).

use super::{Env, LayerRange, union_arcs};
use crate::grid::Grid;
use crate::scene::Sensor;
use glam::DVec2;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Fixed layers whose runs are kept for the offset sensors of a cell (at
/// most this many ranges, so this many planes).
pub const ANCHORS: usize = 8;

/// The cells, relative to the robot's cell, that hold every position of
/// a sensor over one layer: columns `dx.0 ..= dx.1`, rows `dy.0 ..= dy.1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Block {
    pub dx: (i64, i64),
    pub dy: (i64, i64),
}

impl Block {
    /// The block of layer `k` for a sensor mounted at `offset` (scene
    /// units, robot frame) on `grid`. The sensor's positions over the
    /// layer are p + R(theta) o with p in the cell and theta in
    /// [theta_k - step / 2, theta_k + step / 2]: the cell swept along an
    /// arc of the circle of radius |o|. The arc's x-range [x_lo, x_hi] is
    /// that of |o| cos(psi) over psi = theta + angle(o) in an interval:
    /// its ends, and |o| where psi crosses a multiple of 2 pi, -|o| where
    /// it crosses pi plus one; its y-range likewise. In cell units every
    /// position has x in [j + x_lo, j + 1 + x_hi], which the cells j +
    /// floor(x_lo) ..= j + ceil(x_hi) cover, grown by a rounding margin;
    /// and so for rows.
    pub fn of(offset: DVec2, grid: &Grid, k: usize) -> Block {
        let len = offset.length() / grid.h;
        let a = grid.theta(k) - grid.step * 0.5 + offset.y.atan2(offset.x);
        let b = a + grid.step;
        let (x, y) = (arc_range(a, b, 0.0), arc_range(a, b, FRAC_PI_2));
        let m = 1e-9 * (1.0 + len);
        Block {
            dx: (
                (x.0 * len - m).floor() as i64,
                (x.1 * len + m).ceil() as i64,
            ),
            dy: (
                (y.0 * len - m).floor() as i64,
                (y.1 * len + m).ceil() as i64,
            ),
        }
    }

    fn cells(&self) -> i64 {
        (self.dx.1 - self.dx.0 + 1) * (self.dy.1 - self.dy.0 + 1)
    }
}

/// The range of cos(psi - phase) over psi in [a, b] (b - a < pi): the
/// values at the ends, 1 where psi - phase crosses a multiple of 2 pi, -1
/// where it crosses pi plus one.
fn arc_range(a: f64, b: f64, phase: f64) -> (f64, f64) {
    let (ca, cb) = ((a - phase).cos(), (b - phase).cos());
    let (mut lo, mut hi) = (ca.min(cb), ca.max(cb));
    let crosses = |at: f64| {
        let first = at + ((a - phase - at) / TAU).ceil() * TAU;
        first <= b - phase
    };
    if crosses(0.0) {
        hi = 1.0;
    }
    if crosses(PI) {
        lo = -1.0;
    }
    (lo, hi)
}

/// What the pass needs of a scene's sensors: which sit at the centre, the
/// blocks of the others, the anchors. `None` from [`OffsetPlan::new`]
/// when every sensor sits at the centre (the plain footprint pass).
#[derive(Clone, Debug, PartialEq)]
pub struct OffsetPlan {
    /// Sensors at the centre, by index: their words kept as they are.
    pub centred: Vec<usize>,
    /// Sensors mounted off it, by index, with their block per layer.
    pub mounted: Vec<(usize, Vec<Block>)>,
    /// The anchor layers.
    pub anchors: Vec<usize>,
}

impl OffsetPlan {
    /// The plan of `sensors` on `grid`, or `None` when none is mounted
    /// off the centre.
    pub fn new(sensors: &[Sensor], grid: &Grid) -> Option<OffsetPlan> {
        if sensors.iter().all(|h| h.offset == DVec2::ZERO) {
            return None;
        }
        let t = grid.layers;
        let n = ANCHORS.min(t);
        let (mut centred, mut mounted) = (Vec::new(), Vec::new());
        for (s, h) in sensors.iter().enumerate() {
            if h.offset == DVec2::ZERO {
                centred.push(s);
            } else {
                mounted.push((s, (0..t).map(|k| Block::of(h.offset, grid, k)).collect()));
            }
        }
        Some(OffsetPlan {
            centred,
            mounted,
            anchors: (0..n).map(|q| q * t / n).collect(),
        })
    }

    /// Words per cell of a footprint: the centred sensors' and one per
    /// anchor.
    pub fn planes(&self) -> usize {
        self.centred.len() + self.anchors.len()
    }
}

/// Inclusive row and column ranges of a box of cells.
#[derive(Clone, Copy, Debug)]
struct CellBox {
    i: (i64, i64),
    j: (i64, i64),
}

impl CellBox {
    fn is_empty(&self) -> bool {
        self.i.0 > self.i.1 || self.j.0 > self.j.1
    }
    fn width(&self) -> usize {
        (self.j.1 - self.j.0 + 1) as usize
    }
    fn height(&self) -> usize {
        (self.i.1 - self.i.0 + 1) as usize
    }
}

/// The box of the cells of `plane` with a word, `None` when none.
fn extent(plane: &[u32], nx: usize) -> Option<CellBox> {
    let mut b = CellBox {
        i: (i64::MAX, i64::MIN),
        j: (i64::MAX, i64::MIN),
    };
    for (c, &w) in plane.iter().enumerate() {
        if w != 0 {
            let (i, j) = ((c / nx) as i64, (c % nx) as i64);
            b.i = (b.i.0.min(i), b.i.1.max(i));
            b.j = (b.j.0.min(j), b.j.1.max(j));
        }
    }
    (!b.is_empty()).then_some(b)
}

/// The footprint of a scene with offset sensors from the centred words
/// `heads` (one unmerged plane per sensor, as `cell_words_with` writes
/// them for such a scene): [`OffsetPlan::planes`] planes of disjoint
/// ranges per cell.
pub fn apply(env: &Env, plan: &OffsetPlan, heads: &[u32]) -> Vec<u32> {
    let g = &env.grid;
    let (cells, t, nx, ny) = (g.cells(), g.layers, g.nx as i64, g.ny as i64);
    assert_eq!(
        heads.len(),
        cells * env.head_planes(),
        "one plane per sensor"
    );
    let words = t.div_ceil(64);
    // Per offset sensor, the box of its centred words; the robot cells
    // whose blocks can reach it make the window the layers' bits cover.
    let boxes: Vec<Option<CellBox>> = (plan.mounted.iter())
        .map(|(s, _)| extent(&heads[s * cells..(s + 1) * cells], g.nx))
        .collect();
    let mut win = CellBox {
        i: (i64::MAX, i64::MIN),
        j: (i64::MAX, i64::MIN),
    };
    for ((_, blocks), b) in plan.mounted.iter().zip(&boxes) {
        let Some(b) = b else { continue };
        let dy = blocks.iter().fold((i64::MAX, i64::MIN), |a, k| {
            (a.0.min(k.dy.0), a.1.max(k.dy.1))
        });
        let dx = blocks.iter().fold((i64::MAX, i64::MIN), |a, k| {
            (a.0.min(k.dx.0), a.1.max(k.dx.1))
        });
        win.i = (win.i.0.min(b.i.0 - dy.1), win.i.1.max(b.i.1 - dy.0));
        win.j = (win.j.0.min(b.j.0 - dx.1), win.j.1.max(b.j.1 - dx.0));
    }
    win.i = (win.i.0.max(0), win.i.1.min(ny - 1));
    win.j = (win.j.0.max(0), win.j.1.min(nx - 1));
    let mut bits = if win.is_empty() {
        Vec::new()
    } else {
        vec![0u64; win.width() * win.height() * words]
    };
    let mut prefix = Vec::new();
    for ((s, blocks), b) in plan.mounted.iter().zip(&boxes) {
        let Some(b) = b else { continue };
        let plane = &heads[s * cells..(s + 1) * cells];
        for (k, blk) in blocks.iter().enumerate() {
            layer_bits(
                env,
                plane,
                *b,
                *blk,
                k,
                (&win, words),
                &mut prefix,
                &mut bits,
            );
        }
    }
    let planes = plan.planes();
    let mut out = vec![0u32; cells * planes];
    let mut slots = vec![0u32; planes];
    for c in 0..cells {
        slots.fill(0);
        for (slot, &s) in slots.iter_mut().zip(&plan.centred) {
            *slot = heads[s * cells + c];
        }
        let (i, j) = ((c / g.nx) as i64, (c % g.nx) as i64);
        if !win.is_empty() && (win.i.0..=win.i.1).contains(&i) && (win.j.0..=win.j.1).contains(&j) {
            let at = ((i - win.i.0) as usize * win.width() + (j - win.j.0) as usize) * words;
            let runs = &mut slots[plan.centred.len()..];
            anchored_runs(&bits[at..at + words], t, &plan.anchors, runs);
        }
        if slots.iter().any(|&w| w != 0) {
            union_arcs(&mut slots, t);
            for (p, &w) in slots.iter().enumerate() {
                out[p * cells + c] = w;
            }
        }
    }
    out
}

/// Sets bit `k` of every robot cell of the window whose block `blk`
/// (layer k's) lies within the box `b` of the sensor's centred words and
/// holds only cells whose word counts layer k, the robot's cell free.
/// `prefix` is scratch: the 2D prefix count of those cells over `b`.
#[allow(clippy::too_many_arguments)]
fn layer_bits(
    env: &Env,
    plane: &[u32],
    b: CellBox,
    blk: Block,
    k: usize,
    (win, words): (&CellBox, usize),
    prefix: &mut Vec<u32>,
    bits: &mut [u64],
) {
    let g = &env.grid;
    let t = g.layers;
    // Robot cells whose block lies inside the box (outside it every word
    // is 0: nothing is counted).
    let rows = (
        (b.i.0 - blk.dy.0).max(win.i.0),
        (b.i.1 - blk.dy.1).min(win.i.1),
    );
    let cols = (
        (b.j.0 - blk.dx.0).max(win.j.0),
        (b.j.1 - blk.dx.1).min(win.j.1),
    );
    if rows.0 > rows.1 || cols.0 > cols.1 {
        return;
    }
    let (h, w) = (b.height(), b.width());
    let stride = w + 1;
    prefix.clear();
    prefix.resize((h + 1) * stride, 0);
    for r in 0..h {
        let mut run = 0u32;
        let i = (b.i.0 as usize) + r;
        for col in 0..w {
            let word = plane[i * g.nx + b.j.0 as usize + col];
            run += LayerRange::from_word(word).contains(k, t) as u32;
            prefix[(r + 1) * stride + col + 1] = prefix[r * stride + col + 1] + run;
        }
    }
    let need = blk.cells() as u32;
    let count = |r0: i64, r1: i64, c0: i64, c1: i64| {
        let (r0, r1) = ((r0 - b.i.0) as usize, (r1 - b.i.0) as usize + 1);
        let (c0, c1) = ((c0 - b.j.0) as usize, (c1 - b.j.0) as usize + 1);
        prefix[r1 * stride + c1] + prefix[r0 * stride + c0]
            - prefix[r0 * stride + c1]
            - prefix[r1 * stride + c0]
    };
    for i in rows.0..=rows.1 {
        for j in cols.0..=cols.1 {
            if env.free[i as usize * g.nx + j as usize] == 0 {
                continue;
            }
            if count(i + blk.dy.0, i + blk.dy.1, j + blk.dx.0, j + blk.dx.1) == need {
                let at = ((i - win.i.0) as usize * win.width() + (j - win.j.0) as usize) * words;
                bits[at + k / 64] |= 1 << (k % 64);
            }
        }
    }
}

/// The runs of the layers set in `bits` (T of them, on the circle) that
/// hold one of `anchors`, each once, as ranges into `out` (one slot per
/// anchor; the rest stay empty).
pub fn anchored_runs(bits: &[u64], t: usize, anchors: &[usize], out: &mut [u32]) {
    let on = |k: usize| bits[k / 64] >> (k % 64) & 1 == 1;
    let mut n = 0;
    let mut found: [(usize, usize); ANCHORS] = [(0, 0); ANCHORS];
    for &a in anchors {
        if !on(a) {
            continue;
        }
        // Inside a run found already (start s, length len, on the circle)?
        if found[..n].iter().any(|&(s, len)| (a + t - s) % t < len) {
            continue;
        }
        let mut len = 1;
        while len < t && on((a + len) % t) {
            len += 1;
        }
        if len == t {
            out[0] = LayerRange::new(0, t).word();
            out[1..].fill(0);
            return;
        }
        let mut start = a;
        while on((start + t - 1) % t) {
            start = (start + t - 1) % t;
            len += 1;
        }
        found[n] = (start, len);
        out[n] = LayerRange::new(start, len).word();
        n += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimize::Rng;

    fn grid(h: f64, step_deg: f64) -> Grid {
        let layers = (360.0 / step_deg).round() as usize;
        Grid {
            origin: DVec2::ZERO,
            h,
            nx: 100,
            ny: 100,
            layers,
            step: step_deg.to_radians(),
        }
    }

    /// Every sensor position of every pose of a voxel lies in a cell of
    /// the block of its layer: random offsets up to 2 m, cells, headings
    /// (ends of the interval included).
    #[test]
    fn blocks_hold_every_position_of_the_layer() {
        let mut r = Rng::new(3);
        for trial in 0..4000 {
            let g = grid(
                [0.05, 0.1, 0.37][trial % 3],
                [1.0, 5.0, 10.0, 45.0][trial % 4],
            );
            let o = DVec2::new(r.range(-2.0, 2.0), r.range(-2.0, 2.0));
            let k = r.below(g.layers);
            let blk = Block::of(o, &g, k);
            let (i, j) = (40i64, 50i64);
            for s in 0..20 {
                let (u, v, f) = match s {
                    0..=7 => ((s & 1) as f64, ((s >> 1) & 1) as f64, (s >> 2) as f64 - 0.5),
                    _ => (r.f64(), r.f64(), r.f64() - 0.5),
                };
                let p = g.to_scene(DVec2::new(j as f64 + u, i as f64 + v));
                let th = g.theta(k) + f * g.step;
                let at = g.to_cell(p + DVec2::from_angle(th).rotate(o));
                // The sensor lies in the union of the block's closed cells.
                let (cx, cy) = (at.x - j as f64, at.y - i as f64);
                assert!(
                    cx >= blk.dx.0 as f64 - 1e-9
                        && cx <= (blk.dx.1 + 1) as f64 + 1e-9
                        && cy >= blk.dy.0 as f64 - 1e-9
                        && cy <= (blk.dy.1 + 1) as f64 + 1e-9,
                    "offset {o:?} layer {k}: sensor at {at:?} outside {blk:?} of cell ({i}, {j})"
                );
            }
        }
    }

    /// A run through an anchor is kept once; runs through none are lost;
    /// a full turn is one range; the result is monotone in the set.
    #[test]
    fn anchored_runs_are_monotone_and_cover_long_runs() {
        let t = 72;
        let anchors = [0, 18, 36, 54];
        let set = |ks: &[std::ops::Range<usize>]| {
            let mut b = vec![0u64; 2];
            for r in ks {
                for k in r.clone() {
                    b[k % t / 64] |= 1 << (k % t % 64);
                }
            }
            b
        };
        let layers = |w: &[u32]| -> Vec<usize> {
            (0..t)
                .filter(|&k| w.iter().any(|&x| LayerRange::from_word(x).contains(k, t)))
                .collect()
        };
        let mut out = [0u32; 4];
        anchored_runs(&set(&[0..36, 36..72]), t, &anchors, &mut out);
        assert_eq!(out[0], LayerRange::new(0, 72).word());
        assert!(out[1..].iter().all(|&w| w == 0));
        out.fill(0);
        // 60..76 wraps through anchor 0, 30..40 holds anchor 36 (and
        // touches 20..30: one run); anchor 18 lies in none.
        anchored_runs(&set(&[60..76, 20..30, 30..40]), t, &anchors, &mut out);
        let kept = layers(&out);
        assert_eq!(kept.len(), 16 + 20);
        assert!(kept.contains(&2) && kept.contains(&61) && kept.contains(&20));
        out.fill(0);
        anchored_runs(&set(&[1..17, 19..35]), t, &anchors, &mut out);
        assert!(layers(&out).is_empty(), "no anchor in either run");
        // Monotone: random subsets give subsets.
        let mut r = Rng::new(11);
        for _ in 0..3000 {
            let mut big = vec![0u64; 2];
            for k in 0..t {
                if r.below(3) > 0 {
                    big[k / 64] |= 1 << (k % 64);
                }
            }
            let small: Vec<u64> = big.iter().map(|&w| w & r.next_u64()).collect();
            let (mut a, mut b) = ([0u32; 4], [0u32; 4]);
            anchored_runs(&small, t, &anchors, &mut a);
            anchored_runs(&big, t, &anchors, &mut b);
            let (la, lb) = (layers(&a), layers(&b));
            assert!(la.iter().all(|k| lb.contains(k)), "{a:?} not within {b:?}");
            // Every kept layer is in the set; every long run is kept.
            assert!(lb.iter().all(|&k| big[k / 64] >> (k % 64) & 1 == 1));
        }
    }
}
