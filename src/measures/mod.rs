//! Measures of a localization space (DESIGN.md section 4): volume,
//! components (all of them, and those at least `min_component` large that
//! the cost counts), projected and secure area, triangulation quality and
//! the accurate volume ([`accuracy`]), and the placement cost of section
//! 4.3.1.

pub mod accuracy;
pub mod components;

pub use components::{
    Components, NO_COMPONENT, Scratch, label, label_at_least, sizes_at_least, sizes_derived,
};

use crate::grid::Grid;
use crate::layers::Layers;
use crate::scene::Scene;
use glam::DVec2;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// One connected component.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ComponentMeasure {
    pub id: usize,
    pub voxels: u64,
    /// Volume in scene units^2 x radians.
    pub volume: f64,
}

/// The measures of section 4, all made from a [`Tally`] by
/// [`Measures::of`]: a build's (every count taken, so no field is `None`
/// but those documented), the evaluator's (only what its objective reads:
/// a measure not counted is `None`) and the results rows'.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Measures {
    /// Sum over layers of area(L_k) * step.
    pub volume: f64,
    /// volume / (area(W) * 2 pi).
    pub volume_fraction: f64,
    pub localizable_voxels: u64,
    /// Number of connected components (6-connectivity, theta wraps).
    pub components: Option<usize>,
    /// Components whose volume is at least `min_component`: those the cost
    /// divides by (slivers of a few voxels would otherwise divide C).
    pub components_counted: Option<usize>,
    /// The smallest volume of a counted component (units^2 rad).
    pub min_component: f64,
    /// Components, largest first (left out of files when empty: L is empty,
    /// or the writer dropped the list, as `evaluate` lines and results rows
    /// do).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub component_list: Vec<ComponentMeasure>,
    /// Cells localizable in at least one layer, as a fraction of area(W).
    pub projected_area_fraction: Option<f64>,
    /// Cells localizable in every layer, as a fraction of area(W).
    pub secure_area_fraction: Option<f64>,
    /// Share of the localizable volume whose best angle between two counted
    /// landmarks lies in [30, 150] degrees; `None` without landmark sets.
    pub triangulation_quality: Option<f64>,
    /// Volume of the accurate voxels: localizable, with a pair of counted
    /// landmarks subtending [30, 150] degrees at the cell centre
    /// ([`accuracy`]); `None` without landmark sets.
    pub accurate_volume: Option<f64>,
    /// accurate_volume / (area(W) * 2 pi).
    pub accurate_fraction: Option<f64>,
    /// Smallest distance between two landmarks (`None` with fewer than two).
    pub d_min: Option<f64>,
    /// d_lim used by the cost.
    pub d_lim: Option<f64>,
    /// K = (d_min / d_lim)^2 when d_min <= d_lim, else 1.
    pub k_factor: f64,
    /// C = K * volume / max(1, components_counted) (0 when L is empty);
    /// with the components.
    pub cost: Option<f64>,
}

/// What is counted of a localizable voxel set: the integers every measure
/// is made from ([`Measures::of`]). `None`: not counted (a build counts
/// everything; the evaluator what its objective reads).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tally {
    /// Voxels with counts >= l.
    pub voxels: u64,
    /// Components: all of them, and those of at least `min_component`.
    pub components: Option<(usize, usize)>,
    /// Cells localizable in some layer, and in every layer.
    pub cells: Option<(u64, u64)>,
    /// Localizable voxels with a good pair of counted landmarks
    /// ([`accuracy`]).
    pub accurate_voxels: Option<u64>,
}

/// What the measures of one grid are taken against.
#[derive(Clone, Copy, Debug)]
pub struct Basis<'a> {
    pub grid: &'a Grid,
    /// area(W).
    pub area_w: f64,
    /// d_lim of the cost ([`k_factor`]).
    pub d_lim: Option<f64>,
    /// The smallest volume of a component the cost counts
    /// ([`min_component`]).
    pub min_component: f64,
}

impl Basis<'_> {
    /// `cells` cells as a fraction of area(W).
    pub fn area_fraction(&self, cells: u64) -> f64 {
        cells as f64 * self.grid.cell_area() / self.area_w
    }

    /// A volume as a fraction of area(W) * 2 pi.
    pub fn volume_fraction(&self, volume: f64) -> f64 {
        volume / (self.area_w * std::f64::consts::TAU)
    }
}

impl Measures {
    /// The measures of a tally of the placement `landmarks`: the one place
    /// where counts become volumes, fractions, K and C (without the list of
    /// components, which only [`measure`] labels).
    pub fn of(basis: &Basis, tally: &Tally, landmarks: &[DVec2]) -> Measures {
        let g = basis.grid;
        let volume = voxel_volume(g, tally.voxels);
        let dm = d_min(landmarks);
        let k = k_factor(dm, basis.d_lim);
        let accurate_volume = tally.accurate_voxels.map(|v| voxel_volume(g, v));
        Measures {
            volume,
            volume_fraction: basis.volume_fraction(volume),
            localizable_voxels: tally.voxels,
            components: tally.components.map(|c| c.0),
            components_counted: tally.components.map(|c| c.1),
            min_component: basis.min_component,
            component_list: Vec::new(),
            projected_area_fraction: tally.cells.map(|c| basis.area_fraction(c.0)),
            secure_area_fraction: tally.cells.map(|c| basis.area_fraction(c.1)),
            triangulation_quality: tally
                .accurate_voxels
                .map(|good| quality(good, tally.voxels)),
            accurate_volume,
            accurate_fraction: accurate_volume.map(|v| basis.volume_fraction(v)),
            d_min: dm,
            d_lim: basis.d_lim,
            k_factor: k,
            cost: tally.components.map(|c| cost(volume, c.1, k)),
        }
    }
}

/// Share of W x 2 pi that is the default `min_component` of a scene
/// without a robot (or with a robot of radius 0).
pub const DEFAULT_MIN_COMPONENT_SHARE: f64 = 0.001;

/// The smallest volume of a component the cost counts: the scene's
/// `[optimize] min_component`, else the robot's footprint times one layer
/// (pi r^2 * theta step: a piece the robot's disc cannot turn in is no place
/// to localize), else 0.1% of area(W) * 2 pi. Fixed per scene, so that the
/// cost of a placement does not depend on the others searched with it.
pub fn min_component(scene: &Scene) -> f64 {
    if let Some(v) = scene.optimize.min_component {
        return v;
    }
    let step = scene.grid.theta_step();
    match &scene.robot {
        Some(r) if r.radius > 0.0 => std::f64::consts::PI * r.radius * r.radius * step,
        _ => DEFAULT_MIN_COMPONENT_SHARE * scene.workspace.area() * std::f64::consts::TAU,
    }
}

/// Components of `voxels` (per component) whose volume is at least
/// `min_component`.
pub fn counted_components(grid: &Grid, voxels: &[u64], min_component: f64) -> usize {
    voxels
        .iter()
        .filter(|&&v| voxel_volume(grid, v) >= min_component)
        .count()
}

/// Smallest pairwise distance.
pub fn d_min(landmarks: &[DVec2]) -> Option<f64> {
    let mut best: Option<f64> = None;
    for a in 0..landmarks.len() {
        for b in a + 1..landmarks.len() {
            let d = landmarks[a].distance(landmarks[b]);
            best = Some(best.map_or(d, |x: f64| x.min(d)));
        }
    }
    best
}

/// Smallest distance between two landmarks of which at least one is not
/// among the first `fixed` (markers already installed, `optimize
/// --existing`: their own spacing is as installed). `None` without such a
/// pair.
pub fn d_min_added(landmarks: &[DVec2], fixed: usize) -> Option<f64> {
    let mut best: Option<f64> = None;
    for b in fixed.min(landmarks.len())..landmarks.len() {
        for a in 0..b {
            let d = landmarks[a].distance(landmarks[b]);
            best = Some(best.map_or(d, |x: f64| x.min(d)));
        }
    }
    best
}

/// K of the placement cost.
pub fn k_factor(d_min: Option<f64>, d_lim: Option<f64>) -> f64 {
    match (d_min, d_lim) {
        (Some(d), Some(lim)) if d <= lim => (d / lim).powi(2),
        _ => 1.0,
    }
}

/// Placement cost C = K * volume / max(1, counted components): when every
/// piece of L is below the minimum, the volume still counts, undivided, so
/// that growing it remains worth something to the search.
pub fn cost(volume: f64, counted_components: usize, k: f64) -> f64 {
    if volume <= 0.0 {
        0.0
    } else {
        k * volume / counted_components.max(1) as f64
    }
}

/// Volume of `voxels` voxels.
pub fn voxel_volume(grid: &Grid, voxels: u64) -> f64 {
    voxels as f64 * grid.cell_area() * grid.step
}

/// The fewest voxels whose volume is at least `min_component`: a
/// component counts in C exactly when it has that many
/// ([`counted_components`] in voxels, for counters that see no volumes).
pub fn min_voxels(grid: &Grid, min_component: f64) -> u64 {
    if min_component.is_nan() || min_component <= 0.0 {
        return 0;
    }
    let per = voxel_volume(grid, 1);
    let mut v = (min_component / per).floor().clamp(0.0, 1e18) as u64;
    // The division may round either way: settle on the exact boundary.
    while v > 0 && voxel_volume(grid, v - 1) >= min_component {
        v -= 1;
    }
    while voxel_volume(grid, v) < min_component {
        v += 1;
    }
    v
}

/// Voxels whose count is at least `l`: the localizable voxels when `l` is
/// the sensor's minimum, without their components. Counted in byte lanes
/// (blocks short enough that a lane cannot overflow), which the compiler
/// vectorises 16 or 32 bytes at a time; a plain `filter().count()` widened
/// every byte to a 64-bit lane and was a third of the evaluator's time.
pub fn count_at_least(counts: &[u8], l: u8) -> u64 {
    wide!(count_at_least_body(counts: &[u8], l: u8) -> u64)
}

#[inline(always)]
fn count_at_least_body(counts: &[u8], l: u8) -> u64 {
    const BLOCK: usize = 240;
    let blocks = counts.chunks_exact(BLOCK);
    let tail = blocks.remainder().iter().filter(|&&c| c >= l).count() as u64;
    tail + blocks
        .map(|b| b.iter().fold(0u8, |a, &c| a + (c >= l) as u8) as u64)
        .sum::<u64>()
}

/// Projected and secure cell counts of a localizable voxel set (0/1 bytes):
/// cells localizable in some layer, and in every layer.
pub fn projected_secure(grid: &Grid, loc: &[u8]) -> (u64, u64) {
    let (nx, cells) = (grid.nx, grid.cells());
    (0..grid.ny)
        .into_par_iter()
        .map(|i| {
            let mut n = vec![0u16; nx];
            for k in 0..grid.layers {
                let row = &loc[k * cells + i * nx..k * cells + (i + 1) * nx];
                for (c, &v) in n.iter_mut().zip(row) {
                    *c += v as u16;
                }
            }
            let proj = n.iter().filter(|&&c| c > 0).count() as u64;
            let secure = n.iter().filter(|&&c| c as usize == grid.layers).count() as u64;
            (proj, secure)
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
}

/// Share of localizable voxels with a landmark pair subtending [30, 150]
/// degrees at the cell centre. `None` for layers without sets.
pub fn triangulation_quality(layers: &Layers, loc: &[u8], landmarks: &[DVec2]) -> Option<f64> {
    let (good, total) = accuracy_of(layers, loc, landmarks)?;
    Some(quality(good, total))
}

/// Triangulation quality: `good` of `total` localizable voxels (0 when
/// there are none).
fn quality(good: u64, total: u64) -> f64 {
    if total == 0 {
        0.0
    } else {
        good as f64 / total as f64
    }
}

/// Accurate voxels (a counted pair subtends [30, 150] degrees at the cell
/// centre, [`accuracy::good_pair`]) and localizable voxels. Per cell, a
/// landmark set seen in successive layers is judged once. `None` for
/// layers without sets.
pub fn accuracy_of(layers: &Layers, loc: &[u8], landmarks: &[DVec2]) -> Option<(u64, u64)> {
    let sets = layers.sets.as_ref()?;
    let g = &layers.grid;
    let (nx, cells) = (g.nx, g.cells());
    Some(
        (0..g.ny)
            .into_par_iter()
            .map(|i| {
                let mut last_set = vec![None; nx];
                let mut dirs = Vec::new();
                let mut last_ok = vec![false; nx];
                let (mut good, mut total) = (0u64, 0u64);
                for k in 0..g.layers {
                    let base = k * cells + i * nx;
                    for j in 0..nx {
                        if loc[base + j] == 0 {
                            continue;
                        }
                        total += 1;
                        let s = sets.key(base + j);
                        if Some(s) != last_set[j] {
                            let centre = g.cell_center(i, j);
                            dirs.clear();
                            dirs.extend(sets.members_of(s).map(|b| landmarks[b] - centre));
                            last_ok[j] = accuracy::has_good_pair(&dirs);
                            last_set[j] = Some(s);
                        }
                        good += last_ok[j] as u64;
                    }
                }
                (good, total)
            })
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1)),
    )
}

/// All measures of a localizable voxel set `loc` (0/1, layout (T, ny, nx)),
/// every count taken, and its components. `area_w` is area(W);
/// `landmarks` are the positions in mask order; `min_component` the
/// smallest volume of a component the cost counts ([`min_component`]).
pub fn measure(
    layers: &Layers,
    loc: &[u8],
    area_w: f64,
    landmarks: &[DVec2],
    d_lim: Option<f64>,
    min_component: f64,
) -> (Measures, Components) {
    let g = &layers.grid;
    let comps = label_at_least(g, loc, 1);
    let tally = Tally {
        voxels: comps.voxels.iter().sum(),
        components: Some((
            comps.count,
            counted_components(g, &comps.voxels, min_component),
        )),
        cells: Some(projected_secure(g, loc)),
        accurate_voxels: accuracy_of(layers, loc, landmarks).map(|(good, _)| good),
    };
    let basis = Basis {
        grid: g,
        area_w,
        d_lim,
        min_component,
    };
    let mut m = Measures::of(&basis, &tally, landmarks);
    m.component_list = comps
        .by_size()
        .into_iter()
        .map(|id| ComponentMeasure {
            id,
            voxels: comps.voxels[id],
            volume: voxel_volume(g, comps.voxels[id]),
        })
        .collect();
    (m, comps)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The byte-lane count equals the plain one at every threshold and
    /// length (tails of the 240-byte blocks included), in the AVX2 copy
    /// (on a CPU that has it) and as built.
    #[test]
    fn count_at_least_counts_every_byte_at_or_above() {
        let mut s = 5u64;
        let bytes: Vec<u8> = (0..5000)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 56) as u8
            })
            .collect();
        for len in [0, 1, 239, 240, 241, 4999, 5000] {
            let v = &bytes[..len];
            for l in [0u8, 1, 2, 7, 128, 200, 255] {
                let want = v.iter().filter(|&&c| c >= l).count() as u64;
                assert_eq!(count_at_least(v, l), want, "len {len}, l {l}");
                assert_eq!(
                    count_at_least_body(v, l),
                    want,
                    "as built, len {len}, l {l}"
                );
            }
        }
    }
}
