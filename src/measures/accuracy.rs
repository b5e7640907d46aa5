//! The accuracy of a fix (DESIGN section 4, "accurate volume"): a
//! localizable voxel is accurate when two of its counted landmarks subtend
//! an angle in [30, 150] degrees at the cell centre, so that their bearings
//! cross well. Owns the good-pair predicate, shared by the triangulation
//! quality of full layers and by the optimiser's fast count from cached
//! footprints, so the two cannot disagree; never builds layers.
//!
//! The predicate needs no acos: the angle between d_a and d_b lies in
//! [30, 150] degrees exactly when cos^2 <= cos^2(30) = 3/4, that is
//! (d_a . d_b)^2 <= 3/4 |d_a|^2 |d_b|^2.

use crate::grid::Grid;
use crate::visibility::LayerRange;
use crate::visibility::sensors::planes;
use glam::DVec2;
use rayon::prelude::*;

/// The good angles, degrees: a pair subtending [LO, 180 - LO] counts.
pub const GOOD_ANGLE_LO_DEG: f64 = 30.0;

/// cos^2 of [`GOOD_ANGLE_LO_DEG`].
const COS2_LO: f64 = 0.75;

/// Whether directions `a` and `b` (from the cell centre to two landmarks,
/// any length) make an angle in [30, 150] degrees. A zero direction (a
/// landmark at the centre, which no voxel of that cell counts) never does.
pub fn good_pair(a: DVec2, b: DVec2) -> bool {
    let n2 = a.length_squared() * b.length_squared();
    let d = a.dot(b);
    n2 > 0.0 && d * d <= COS2_LO * n2
}

/// Whether two of `dirs` make a good pair.
pub fn has_good_pair(dirs: &[DVec2]) -> bool {
    let n = dirs.len();
    (0..n).any(|a| (a + 1..n).any(|b| good_pair(dirs[a], dirs[b])))
}

/// What a child placement's accurate layers are derived from: its base's
/// good-pair layers ([`GoodLayers`]), the footprints of the base's
/// landmarks that left, and which of the child's landmarks came (indices
/// into its footprints; the others are the base's, unchanged).
pub struct Reuse<'a> {
    pub base: &'a GoodLayers,
    pub removed: &'a [&'a [u32]],
    pub added: &'a [usize],
}

/// Per cell, the layers where two landmarks whose footprints cover the
/// layer make a good pair at the cell centre (`words` u64 a cell, layer k
/// = bit k % 64 of word k / 64), before the counts decide (l > 2); and the
/// number of accurate layers of each cell.
#[derive(Clone, Debug, PartialEq)]
pub struct GoodLayers {
    pub words: usize,
    pub bits: Vec<u64>,
    pub accurate: Vec<u16>,
}

impl GoodLayers {
    /// Accurate voxels in all.
    pub fn voxels(&self) -> u64 {
        self.accurate.iter().map(|&x| x as u64).sum()
    }
}

/// Accurate voxels of a placement from its footprints (one per landmark,
/// [`crate::visibility`] words, in landmark order) and counts: per cell,
/// the layers with counts >= `l` where two landmarks whose footprints cover
/// the layer make a good pair at the cell centre. The same voxels as
/// [`super::accuracy_of`] finds in full layers with sets, without building
/// the sets: per cell only the landmarks whose footprint is not empty there
/// are paired, and each good pair adds the layers both cover (bitsets of
/// up to 256 layers in registers; more layers are judged 256 at a time).
///
/// `reuse` derives a child from its base. A cell that no landmark that left
/// or came sees keeps the base's layers. Elsewhere: the pairs among the
/// unchanged landmarks cover, outside the layers of the landmarks that
/// left, exactly what the base's pairs cover there (a pair with a landmark
/// that left covers only that landmark's layers), so those layers are
/// known; the pairs with a landmark that came are judged; only the base's
/// good layers that a landmark that left covered and no new pair covers
/// are open, and the pairs among the unchanged landmarks are judged for
/// those alone, stopping when none is left. The result is the one a fresh
/// count gives (tests/all/objectives.rs).
pub fn accurate_cells(
    grid: &Grid,
    counts: &[u8],
    l: u8,
    footprints: &[&[u32]],
    landmarks: &[DVec2],
    reuse: Option<&Reuse>,
) -> GoodLayers {
    let mut added = vec![false; footprints.len()];
    for &a in reuse.map_or(&[][..], |r| r.added) {
        added[a] = true;
    }
    let cx = CellCx {
        grid,
        footprints,
        landmarks,
        added: &added,
        reuse,
    };
    match grid.layers.div_ceil(64) {
        1 => accurate_cells_in::<1>(&cx, counts, l),
        2 => accurate_cells_in::<2>(&cx, counts, l),
        3 => accurate_cells_in::<3>(&cx, counts, l),
        _ => accurate_cells_in::<4>(&cx, counts, l),
    }
}

/// [`accurate_cells`] with the layers judged in slabs of `W` words.
fn accurate_cells_in<const W: usize>(cx: &CellCx, counts: &[u8], l: u8) -> GoodLayers {
    let (grid, reuse) = (cx.grid, cx.reuse);
    let (nx, cells) = (grid.nx, grid.cells());
    let words = grid.layers.div_ceil(64);
    let mut bits = vec![0u64; cells * words];
    let mut accurate = vec![0u16; cells];
    let came: Vec<&[u32]> = reuse.map_or(Vec::new(), |r| {
        r.added.iter().map(|&a| cx.footprints[a]).collect()
    });
    bits.par_chunks_mut(nx * words)
        .zip(accurate.par_chunks_mut(nx))
        .enumerate()
        .for_each(|(i, (row_bits, row_acc))| {
            let mut scratch = Scratch::<W>::default();
            let mut loc = vec![0u64; words];
            for j in 0..nx {
                let c = i * nx + j;
                let out = &mut row_bits[j * words..(j + 1) * words];
                if let Some(r) = reuse
                    && (r.removed.iter().chain(&came))
                        .all(|fp| planes(fp, cells).all(|p| p[c] == 0))
                {
                    out.copy_from_slice(&r.base.bits[c * words..(c + 1) * words]);
                    row_acc[j] = r.base.accurate[c];
                    continue;
                }
                let centre = grid.cell_center(i, j);
                match reuse {
                    Some(r) => {
                        for (s, chunk) in out.chunks_mut(W).enumerate() {
                            let good = scratch.derived(cx, r, c, s, centre);
                            chunk.copy_from_slice(&good[..chunk.len()]);
                        }
                    }
                    None => {
                        scratch.gather(cx, c, centre);
                        for (s, chunk) in out.chunks_mut(W).enumerate() {
                            let good = scratch.good(cx, s);
                            chunk.copy_from_slice(&good[..chunk.len()]);
                        }
                    }
                }
                row_acc[j] = count_accurate(grid, counts, l, c, out, &mut loc);
            }
        });
    GoodLayers {
        words,
        bits,
        accurate,
    }
}

/// What every cell of one [`accurate_cells`] call reads.
struct CellCx<'a> {
    grid: &'a Grid,
    footprints: &'a [&'a [u32]],
    landmarks: &'a [DVec2],
    added: &'a [bool],
    reuse: Option<&'a Reuse<'a>>,
}

/// The landmarks that see one cell, reused from cell to cell.
struct Scratch<const W: usize> {
    dirs: Vec<DVec2>,
    ranges: Vec<LayerRange>,
    added: Vec<bool>,
    bits: Vec<[u64; W]>,
}

impl<const W: usize> Default for Scratch<W> {
    fn default() -> Self {
        Scratch {
            dirs: Vec::new(),
            ranges: Vec::new(),
            added: Vec::new(),
            bits: Vec::new(),
        }
    }
}

impl<const W: usize> Scratch<W> {
    /// The landmarks whose footprint is not empty at cell `c`.
    fn gather(&mut self, cx: &CellCx, c: usize, centre: DVec2) {
        self.dirs.clear();
        self.ranges.clear();
        // A footprint's planes (one per sensor) are disjoint: a landmark
        // with two never pairs with itself.
        let cells = cx.grid.cells();
        for (fp, &b) in cx.footprints.iter().zip(cx.landmarks) {
            for p in planes(fp, cells) {
                let r = LayerRange::from_word(p[c]);
                if !r.is_empty() {
                    self.dirs.push(b - centre);
                    self.ranges.push(r);
                }
            }
        }
    }

    /// Good-pair layers of cell `c` in slab `s` (layers 64 W s ..), from
    /// every landmark that sees the cell ([`Scratch::gather`] first).
    fn good(&mut self, cx: &CellCx, s: usize) -> [u64; W] {
        let (t, k0) = (cx.grid.layers, 64 * W * s);
        self.bits.clear();
        self.bits
            .extend(self.ranges.iter().map(|&r| slab_bits::<W>(r, t, k0)));
        let (m, dirs, bits) = (self.dirs.len(), &self.dirs, &self.bits);
        let mut good = [0u64; W];
        for a in 0..m {
            for b in a + 1..m {
                let both = and(bits[a], bits[b]);
                if any(andnot(both, good)) && good_pair(dirs[a], dirs[b]) {
                    good = or(good, both);
                }
            }
        }
        good
    }

    /// Good-pair layers of cell `c` in slab `s` of a child derived from its
    /// base (`r`), gathering only the landmarks that can change them.
    fn derived(&mut self, cx: &CellCx, r: &Reuse, c: usize, s: usize, centre: DVec2) -> [u64; W] {
        let (t, k0) = (cx.grid.layers, 64 * W * s);
        let cells = cx.grid.cells();
        let slab = |fp: &[u32]| {
            planes(fp, cells).fold([0u64; W], |acc, p| {
                or(acc, slab_bits::<W>(LayerRange::from_word(p[c]), t, k0))
            })
        };
        let words = r.base.words;
        let mut base = [0u64; W];
        let from = (s * W).min(words);
        let n = (words - from).min(W);
        base[..n].copy_from_slice(&r.base.bits[c * words + from..c * words + from + n]);
        let removed = r
            .removed
            .iter()
            .fold([0u64; W], |acc, fp| or(acc, slab(fp)));
        let came = r
            .added
            .iter()
            .fold([0u64; W], |acc, &a| or(acc, slab(cx.footprints[a])));
        // Known: the base's layers outside those of the landmarks that left.
        let mut good = andnot(base, removed);
        // A pair with a landmark that came adds only layers that landmark
        // covers; a pair among the others only the base's good layers of
        // the landmarks that left. A landmark that covers neither changes
        // nothing and is not gathered.
        let interest = or(came, and(base, removed));
        if !any(interest) {
            return good;
        }
        self.dirs.clear();
        self.bits.clear();
        self.added.clear();
        let lms = cx.footprints.iter().zip(cx.landmarks).zip(cx.added);
        for ((fp, &b), &new) in lms {
            for p in planes(fp, cells) {
                let r = LayerRange::from_word(p[c]);
                if r.is_empty() {
                    continue;
                }
                let bits = slab_bits::<W>(r, t, k0);
                if any(and(bits, interest)) {
                    self.dirs.push(b - centre);
                    self.bits.push(bits);
                    self.added.push(new);
                }
            }
        }
        let (m, dirs, bits, new) = (self.dirs.len(), &self.dirs, &self.bits, &self.added);
        for a in (0..m).filter(|&a| new[a]) {
            for b in (0..m).filter(|&b| b != a && (!new[b] || b > a)) {
                let both = and(bits[a], bits[b]);
                if any(andnot(both, good)) && good_pair(dirs[a], dirs[b]) {
                    good = or(good, both);
                }
            }
        }
        // Open: the base's good layers that a landmark that left covered and
        // no new pair covers; the pairs among the others are judged for
        // those alone, stopping when none is left.
        let mut open = andnot(and(base, removed), good);
        if !any(open) {
            return good;
        }
        for a in (0..m).filter(|&a| !new[a]) {
            for b in (a + 1..m).filter(|&b| !new[b]) {
                let both = and(bits[a], bits[b]);
                if any(and(both, open)) && good_pair(dirs[a], dirs[b]) {
                    good = or(good, both);
                    open = andnot(open, both);
                    if !any(open) {
                        return good;
                    }
                }
            }
        }
        good
    }
}

/// Accurate layers of cell `c` from its good-pair layers: with l > 2
/// only the layers whose counts reach l (a good pair makes two).
fn count_accurate(
    grid: &Grid,
    counts: &[u8],
    l: u8,
    c: usize,
    good: &[u64],
    loc: &mut [u64],
) -> u16 {
    if l <= 2 {
        return good.iter().map(|w| w.count_ones() as u16).sum();
    }
    let (t, cells) = (grid.layers, grid.cells());
    loc.fill(0);
    for k in 0..t {
        if counts[k * cells + c] >= l {
            loc[k / 64] |= 1 << (k % 64);
        }
    }
    good.iter()
        .zip(loc.iter())
        .map(|(g, m)| (g & m).count_ones() as u16)
        .sum()
}

/// Bits of the layers of `r` (of `t`) among layers k0 .. k0 + 64 W,
/// layer k0 + x = bit x % 64 of word x / 64.
fn slab_bits<const W: usize>(r: LayerRange, t: usize, k0: usize) -> [u64; W] {
    if r.is_empty() {
        return [0; W];
    }
    let (lo, n) = (r.k_lo(), r.len().min(t));
    // The range is [lo, lo + n) and, when it wraps, [0, lo + n - t).
    let (end, wrap) = ((lo + n).min(t), (lo + n).saturating_sub(t));
    // Computed word by word in registers: bits set one at a time in an
    // array in memory and read back whole stalled store forwarding.
    std::array::from_fn(|w| {
        let base = k0 + 64 * w;
        interval_word(lo, end, base) | interval_word(0, wrap, base)
    })
}

/// Bits of layers a .. b among layers base .. base + 64.
fn interval_word(a: usize, b: usize, base: usize) -> u64 {
    let (lo, hi) = (a.max(base), b.min(base + 64));
    if lo >= hi {
        return 0;
    }
    let n = hi - lo;
    let ones = if n == 64 { u64::MAX } else { (1u64 << n) - 1 };
    ones << (lo - base)
}

fn and<const W: usize>(a: [u64; W], b: [u64; W]) -> [u64; W] {
    std::array::from_fn(|w| a[w] & b[w])
}

fn or<const W: usize>(a: [u64; W], b: [u64; W]) -> [u64; W] {
    std::array::from_fn(|w| a[w] | b[w])
}

/// `a` without `b`.
fn andnot<const W: usize>(a: [u64; W], b: [u64; W]) -> [u64; W] {
    std::array::from_fn(|w| a[w] & !b[w])
}

fn any<const W: usize>(a: [u64; W]) -> bool {
    a.iter().any(|&w| w != 0)
}
