//! Several sensors on one robot (DESIGN.md 3): a voxel counts a landmark
//! when ONE of the sensors sees it from every pose of the voxel, so the
//! layers of a cell that count it are the union over the sensors of each
//! sensor's own layer range (its opening, turned by its mounting angle, and
//! its own range and nearest distance).
//!
//! A union of ranges on the circle of layers is not one range: the
//! footprint of a scene with S sensors holds S planes of words
//! ([`super::LayerRange`]s, plane-major: plane p of cell c at p * cells +
//! c), which for each cell are the disjoint ranges of the union
//! ([`union_arcs`], canonical: sorted, merged, empties last). Disjoint, so
//! summing the planes counts each landmark once and XOR-ing them sets its
//! bit once. A scene with one sensor has one plane: the footprint of
//! before. `shaders/visibility.wgsl` has the twin (`union_arcs`,
//! `head_range`).

use super::row::{ceil_i64, floor_i64};
use super::{LayerRange, Margins};
use crate::grid::Grid;
use crate::scene::{MAX_SENSORS, Sensor};
use std::f64::consts::{PI, TAU};

/// One sensor as the visibility stage uses it (cell units, radians).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorGeom {
    /// Mounting angle from the robot's heading.
    pub yaw: f64,
    /// (alpha - theta_step) / 2: half the opening a whole layer keeps.
    pub half: f64,
    /// Its range in cell units (`None`: infinite).
    pub range_cells: Option<f64>,
    /// Its nearest distance in cell units (0: none).
    pub min_cells: f64,
    /// A full turn (360 degrees): every direction is in view from every
    /// heading, so every layer counts (the opening test is vacuous, not
    /// tightened by a layer's width).
    pub full: bool,
}

impl SensorGeom {
    /// `h` on `grid`.
    pub fn new(h: &Sensor, grid: &Grid) -> SensorGeom {
        // In [-pi, pi) (0 stays exactly 0), so that the layer positions
        // stay within a few turns.
        let yaw = (h.yaw + PI).rem_euclid(TAU) - PI;
        SensorGeom {
            yaw,
            half: (h.fov - grid.step) * 0.5,
            range_cells: h.range.map(|r| r / grid.h),
            min_cells: h.min_range / grid.h,
            full: h.fov >= TAU,
        }
    }

    /// The layers k whose closed interval of headings keeps every direction
    /// phi_min ..= phi_max (from the cell to B, unwrapped) within this
    /// sensor's opening, tightened by the angle margin: theta_k + yaw -
    /// half <= phi_min and phi_max <= theta_k + yaw + half with a layer's
    /// half-width taken off the opening (`half`).
    pub fn layer_range(&self, phi_min: f64, phi_max: f64, m: &Margins, g: &Grid) -> LayerRange {
        if self.full {
            return LayerRange::new(0, g.layers);
        }
        // With yaw 0 the subtraction is exact: a sensor along the heading
        // gives the words of the plain single-sensor test, bit for bit.
        let k_lo = ceil_i64((phi_max - self.yaw + m.angle - self.half) / g.step);
        let k_hi = floor_i64((phi_min - self.yaw - m.angle + self.half) / g.step);
        if k_hi < k_lo {
            return LayerRange::EMPTY;
        }
        let t = g.layers as i64;
        let n = (k_hi - k_lo + 1).min(t);
        LayerRange::wrapping(k_lo, n as usize, g.layers)
    }
}

/// Most ranges [`union_arcs`] merges: one per sensor, or with sensors
/// mounted off the centre the centred ones' and one per anchor
/// ([`super::offset::ANCHORS`]). The WGSL twin merges the sensors' alone
/// (8 slots): the offset pass runs on the host.
pub const MAX_ARCS: usize = MAX_SENSORS + super::offset::ANCHORS;

/// The union of the ranges `words[..n]` on the circle of `layers` layers,
/// written back as disjoint ranges in ascending order of their first layer
/// (a full circle as layers 0 .. T), the other slots [`LayerRange::EMPTY`].
/// Ranges that touch are merged, so the result is canonical: the same
/// union gives the same words. The WGSL twin is `union_arcs`.
pub fn union_arcs(words: &mut [u32], layers: usize) {
    let n = words.len();
    assert!(n <= MAX_ARCS, "{n} ranges; at most {MAX_ARCS}");
    let t = layers as u32;
    // (start, end) on the unrolled line, start < T, end - start <= T.
    let mut arcs = [(0u32, 0u32); MAX_ARCS];
    let mut m = 0;
    for &w in words.iter() {
        let r = LayerRange::from_word(w);
        if r.is_empty() {
            continue;
        }
        if r.len() >= layers {
            words.fill(0);
            words[0] = LayerRange::new(0, layers).word();
            return;
        }
        arcs[m] = (r.k_lo() as u32, (r.k_lo() + r.len()) as u32);
        m += 1;
    }
    // Insertion sort by start (a handful of sensors).
    for a in 1..m {
        let mut b = a;
        while b > 0 && arcs[b - 1].0 > arcs[b].0 {
            arcs.swap(b - 1, b);
            b -= 1;
        }
    }
    // Merge along the line, then the last arc with the first ones it
    // reaches past T.
    let mut out = [(0u32, 0u32); MAX_ARCS];
    let mut o = 0;
    for &(s, e) in &arcs[..m] {
        if o > 0 && s <= out[o - 1].1 {
            out[o - 1].1 = out[o - 1].1.max(e);
        } else {
            out[o] = (s, e);
            o += 1;
        }
    }
    let mut first = 0;
    while o - first > 1 && out[o - 1].1 >= out[first].0 + t {
        out[o - 1].1 = out[o - 1].1.max(out[first].1 + t);
        first += 1;
    }
    words.fill(0);
    if o > first && out[o - 1].1 - out[o - 1].0 >= t {
        words[0] = LayerRange::new(0, layers).word();
        return;
    }
    // The arc that took in the first ones past T starts last: the order
    // stays ascending.
    for (slot, &(s, e)) in words.iter_mut().zip(&out[first..o]) {
        *slot = LayerRange::new(s as usize, (e - s) as usize).word();
    }
}

/// Layer `k` of cell `cell` is in one of the planes of footprint `fp`.
pub fn covers(fp: &[u32], cells: usize, cell: usize, k: usize, layers: usize) -> bool {
    fp.chunks_exact(cells)
        .any(|p| LayerRange::from_word(p[cell]).contains(k, layers))
}

/// The planes of a footprint as one word slice each.
pub fn planes(fp: &[u32], cells: usize) -> std::slice::ChunksExact<'_, u32> {
    assert!(
        cells > 0 && fp.len().is_multiple_of(cells),
        "a footprint holds whole planes of one word per cell"
    );
    fp.chunks_exact(cells)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The layers of a set of words, as a bit vector.
    fn layers_of(words: &[u32], t: usize) -> Vec<bool> {
        (0..t)
            .map(|k| {
                words
                    .iter()
                    .any(|&w| LayerRange::from_word(w).contains(k, t))
            })
            .collect()
    }

    #[test]
    fn unions_are_disjoint_canonical_and_exact() {
        let mut s = 7u64;
        let mut rnd = |n: u64| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 33) % n
        };
        for trial in 0..20_000 {
            let t = [4usize, 9, 36, 72, 360][trial % 5];
            let n = 1 + rnd(MAX_SENSORS as u64) as usize;
            let mut w: Vec<u32> = (0..n)
                .map(|_| match rnd(5) {
                    0 => 0,
                    1 => LayerRange::new(rnd(t as u64) as usize, t).word(),
                    _ => LayerRange::new(rnd(t as u64) as usize, 1 + rnd(t as u64 - 1) as usize)
                        .word(),
                })
                .collect();
            let want = layers_of(&w, t);
            let before = w.clone();
            union_arcs(&mut w, t);
            assert_eq!(layers_of(&w, t), want, "{before:?} -> {w:?}, T = {t}");
            // Disjoint: every layer in at most one word.
            for k in 0..t {
                let hits = w
                    .iter()
                    .filter(|&&x| LayerRange::from_word(x).contains(k, t))
                    .count();
                assert!(hits <= 1, "{before:?} -> {w:?}: layer {k} twice");
            }
            // Canonical: no two words touch, empties last, starts ascending.
            let ranges: Vec<LayerRange> = w
                .iter()
                .map(|&x| LayerRange::from_word(x))
                .take_while(|r| !r.is_empty())
                .collect();
            assert!(w[ranges.len()..].iter().all(|&x| x == 0));
            assert!(ranges.windows(2).all(|p| p[0].k_lo() < p[1].k_lo()));
            for a in &ranges {
                if a.len() < t {
                    let end = (a.k_lo() + a.len()) % t;
                    assert!(!layers_of(&w, t)[end], "{w:?} not merged at {end}");
                }
            }
            // Idempotent.
            let mut again = w.clone();
            union_arcs(&mut again, t);
            assert_eq!(again, w);
        }
    }
}
