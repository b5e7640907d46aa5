//! Per-landmark visibility: for every cell, the contiguous range of layers
//! whose voxels count the landmark (DESIGN.md section 3). This is the
//! "footprint" of a landmark; a voxel's count is the number of footprints
//! that cover it, so footprints are what the optimiser caches.
//!
//! A footprint word is a [`LayerRange`], packed `(k_lo << 16) | n`: the
//! voxels (k, i, j) with k in k_lo, k_lo+1, ..., k_lo+n-1 (mod T) count the
//! landmark; 0 means none.
//!
//! Line of sight does not depend on theta, so it is computed once per
//! landmark and cell:
//! - the shadow of a boundary edge e seen from B is the set of points X
//!   whose segment [B, X] meets e. A cell is in sight when it is free and
//!   its interior meets no shadow of an edge not through B. Each shadow is
//!   a convex polygon (a clipped wedge), inflated by the margin and
//!   rasterised row by row into a difference array: `shadow_spans`. The
//!   inflation would also take in the cells that only touch a shadow (every
//!   cell along a wall); on the f64 path the exact predicates of `contact`
//!   let those go again at either end of each row's span.
//! - a landmark on a wall sees through the free cone of W at B only; the
//!   edges through B are left out of the shadows and replaced by the test
//!   that every direction from B to the cell lies strictly inside the cone
//!   (or, on the f64 path, that the cell lies exactly on the inner side of
//!   those walls: `contact::in_free_cone`).
//!
//! Then range, marker (cone and band: `marker`) and field of view per
//! cell: `cell_footprint`. With a finite range, shadows and cells beyond the landmark's reach are cut first
//! (`Reach`): what they would mark the range test refuses anyway.
//! All of it is done in the landmark's frame (coordinates relative to B, in
//! cell units) so that rounding is relative to the distances involved.
//! `shaders/visibility.wgsl` is the GPU twin of this file: same stages, same
//! names, same loop shapes; keep them in sync.

pub mod brute;
mod cell;
pub mod contact;
pub mod marker;
pub mod offset;
mod row;
pub mod sensors;
mod shadow;
pub mod sight;

pub use cell::{cell_footprint, cell_footprint_with, cell_words_with};

pub use marker::{MarkerCone, MarkerGeom};
pub use sensors::{SensorGeom, union_arcs};
use shadow::distance_from_landmark;
pub use shadow::{Reach, clip_half_plane, shadow_polygon};

use crate::geometry::{Edge, Workspace, angle_of, on_segment};
use crate::grid::{Grid, cell_box, convex_row_span, rows_between, span_to_cells};
use crate::scene::{Marker, MarkerDefaults, Scene, Sensors};
use glam::DVec2;
use rayon::prelude::*;
use row::{FOOTPRINT_BAND, footprint_row};
use std::f64::consts::{PI, TAU};

/// Below this sine of (angle P B Q - pi), B counts as on the edge when
/// orienting its shadow (f64; shaders/visibility.wgsl has FLAT_SIN for f32).
pub const FLAT_SIN_CPU: f64 = 1e-12;

/// Marks an unused slot of [`LandmarkGeom::excluded`].
pub const NO_EDGE: u32 = u32::MAX;

/// Bits of the length field of a [`LayerRange`] (k_lo takes the rest).
const LEN_BITS: u32 = 16;

/// Most layers a grid may have: the length of a [`LayerRange`] is a 16-bit
/// field (the scene reader refuses more, with this cap).
pub use crate::scene::MAX_LAYERS;
const _: () = assert!(MAX_LAYERS == (1 << LEN_BITS) - 1);

/// The layers of one cell that count one landmark: k_lo, k_lo + 1, ...,
/// k_lo + len - 1 (mod T), packed as the footprint word `(k_lo << 16) | len`
/// (the shaders write the same word: `layer_range_new`, `layer_range_k_lo`,
/// `layer_range_len` in shaders/visibility.wgsl and shaders/layers.wgsl).
/// The word 0 ([`LayerRange::EMPTY`]) counts no layer. Footprints are kept
/// as `Vec<u32>` of these words; every encode and decode goes through here.
#[repr(transparent)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LayerRange(u32);

impl LayerRange {
    /// No layer.
    pub const EMPTY: LayerRange = LayerRange(0);

    /// Layers k_lo .. k_lo + len (mod T); `k_lo < T <= MAX_LAYERS`,
    /// `len <= T`.
    pub const fn new(k_lo: usize, len: usize) -> LayerRange {
        debug_assert!(k_lo < MAX_LAYERS && len <= MAX_LAYERS);
        LayerRange(((k_lo as u32) << LEN_BITS) | len as u32)
    }

    /// [`LayerRange::new`] with `k_lo` taken mod `layers` (it may be
    /// negative or beyond T, as the angle arithmetic gives it).
    pub fn wrapping(k_lo: i64, len: usize, layers: usize) -> LayerRange {
        LayerRange::new(k_lo.rem_euclid(layers as i64) as usize, len)
    }

    /// The range a footprint word holds.
    pub const fn from_word(word: u32) -> LayerRange {
        LayerRange(word)
    }

    /// The footprint word.
    pub const fn word(self) -> u32 {
        self.0
    }

    /// First layer.
    pub const fn k_lo(self) -> usize {
        (self.0 >> LEN_BITS) as usize
    }

    /// Number of layers.
    pub const fn len(self) -> usize {
        (self.0 & MAX_LAYERS as u32) as usize
    }

    /// Counts no layer.
    pub const fn is_empty(self) -> bool {
        self.len() == 0
    }

    /// Layer `k` (< `layers`) is in the range.
    pub const fn contains(self, k: usize, layers: usize) -> bool {
        (k + layers - self.k_lo()) % layers < self.len()
    }

    /// A word a grid of `layers` layers can hold: empty, or k_lo < T and
    /// len <= T (what a shader's output is checked against).
    pub const fn fits(self, layers: usize) -> bool {
        self.0 == 0 || (self.k_lo() < layers && self.len() <= layers)
    }
}

/// Conservative margins: every inequality of DESIGN.md 3 is tightened by
/// these so that floating-point error can only lose a voxel, never gain one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margins {
    /// Distance, in cell units, by which cells are inflated against shadows
    /// and walls.
    pub delta: f64,
    /// Radians by which the field-of-view and free-cone tests are tightened.
    pub angle: f64,
    /// Relative tightening of the range test (on squared distance).
    pub range_rel: f64,
    /// Let cells go that only touch a shadow or lie on the inner side of
    /// the walls through the landmark, decided by exact predicates
    /// (`contact`): what counts the cells along walls. The f64 path does;
    /// the f32 GPU path cannot and keeps its inflated tests, which lose
    /// those cells (still conservative, just stricter).
    pub exact_contact: bool,
}

impl Margins {
    /// Margins of the f64 CPU path: well above f64 rounding on any grid.
    pub fn cpu(grid: &Grid) -> Margins {
        Margins {
            delta: crate::grid::cpu_delta(grid),
            angle: 1e-9,
            range_rel: 1e-12,
            exact_contact: true,
        }
    }

    /// Margins of the f32 GPU path (see `shaders/visibility.wgsl`): coordinates
    /// up to n = max(nx, ny) cells carry errors of a few ulp(n) = n * 2^-22;
    /// 2^-16 n leaves a factor 64; the angle margin covers the shader's atan2
    /// approximation (< 1e-6 rad), the corner directions, the sums before
    /// the division by the step and the division (below 4e-6 rad in all:
    /// src/gpu/mod.rs), a factor 2.5. A margin ten times wider (2e-4 rad)
    /// would cost narrow sensors their layers: pan_pointer's 4 degrees
    /// lose 3% of their voxels to it at 37 cells, 0.6% to 2e-5.
    pub fn gpu(grid: &Grid) -> Margins {
        Margins {
            delta: grid.nx.max(grid.ny) as f64 * (1.0 / 65536.0) + 1.0 / 4096.0,
            angle: 1e-5,
            range_rel: 1.0 / 65536.0,
            exact_contact: false,
        }
    }

    /// Every margin multiplied by `f` (used by tests to bracket a path).
    pub fn scaled(&self, f: f64) -> Margins {
        Margins {
            delta: self.delta * f,
            angle: self.angle * f,
            range_rel: self.range_rel * f,
            exact_contact: self.exact_contact,
        }
    }
}

/// The free cone of W at a landmark on its boundary: the directions
/// start .. start + width (counter-clockwise) point into W.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeCone {
    pub start: f64,
    pub width: f64,
}

/// What the visibility stage needs to know of one landmark.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LandmarkGeom {
    /// Position in scene units.
    pub pos: DVec2,
    /// Position in cell units.
    pub cell: DVec2,
    /// Set when the landmark sits on the boundary.
    pub cone: Option<FreeCone>,
    /// Edges through the landmark (left out of the shadows), or [`NO_EDGE`].
    pub excluded: [u32; 2],
    /// Its cone and distance band ([`MarkerGeom::ANY`]: none).
    pub marker: MarkerGeom,
}

/// The landmark-independent part of a scene that every evaluation shares:
/// grid, edges, free cells, sensors.
#[derive(Clone, Debug)]
pub struct Env {
    pub grid: Grid,
    pub workspace: Workspace,
    pub edges: Vec<Edge>,
    /// (ny, nx), 1 where the whole closed cell lies in W (exact; cells
    /// with a side on a wall included).
    pub free: Vec<u8>,
    pub sensors: Sensors,
    /// Range in cell units of the sensor that sees farthest (`None`:
    /// infinite): what bounds a landmark's reach.
    pub range_cells: Option<f64>,
    /// The smallest nearest distance of any sensor, cell units (0: none).
    pub min_cells: f64,
    /// The sensors (at least one); a footprint has one plane per sensor
    /// ([`sensors`]).
    pub sensor_geoms: Vec<SensorGeom>,
    /// `[markers]`, and the markers of the scene's own landmarks by position.
    pub markers: MarkerDefaults,
    pub scene_markers: Vec<(DVec2, Marker)>,
    /// Sensors mounted off the robot's centre ([`offset`]); `None` when
    /// every sensor sits at it.
    pub offsets: Option<offset::OffsetPlan>,
}

impl Env {
    /// Prepares the shared part of a scene (computes the free cells).
    pub fn new(scene: &Scene) -> crate::error::Result<Env> {
        let grid = Grid::new(scene)?;
        let free = crate::grid::free_cells(&grid, &scene.workspace, crate::grid::cpu_delta(&grid));
        Ok(Env {
            grid,
            workspace: scene.workspace.clone(),
            edges: scene.workspace.edges(),
            free,
            sensors: scene.sensors.clone(),
            range_cells: scene.sensors.range().map(|r| r / grid.h),
            min_cells: (scene.sensors.list.iter())
                .map(|h| h.min_range / grid.h)
                .fold(f64::INFINITY, f64::min),
            sensor_geoms: (scene.sensors.list.iter())
                .map(|h| SensorGeom::new(h, &grid))
                .collect(),
            markers: scene.markers,
            scene_markers: scene.landmarks.iter().map(|l| (l.pos, l.marker)).collect(),
            offsets: offset::OffsetPlan::new(&scene.sensors.list, &grid),
        })
    }

    /// Area of W.
    pub fn area(&self) -> f64 {
        self.workspace.area()
    }

    /// Words per cell of a footprint: one plane per sensor, or with
    /// sensors mounted off the centre [`offset::OffsetPlan::planes`].
    pub fn planes(&self) -> usize {
        match &self.offsets {
            None => self.sensor_geoms.len(),
            Some(p) => p.planes(),
        }
    }

    /// Planes of the per-sensor stage: one per sensor, merged into
    /// disjoint ranges when every sensor sits at the centre (then these
    /// are the footprint's planes), each sensor's own centred words when
    /// some do not (the input of [`offset::apply`]).
    pub fn head_planes(&self) -> usize {
        self.sensor_geoms.len()
    }

    /// Prepares a landmark at `pos` (which must lie in W): the marker of
    /// the scene's first landmark there, else the `[markers]` defaults
    /// facing the room from a wall ([`Env::landmarks`] for a whole set).
    pub fn landmark(&self, pos: DVec2) -> LandmarkGeom {
        self.landmark_nth(pos, 0)
    }
}

/// Finds the edges through `pos` and the free cone there (no marker:
/// [`Env::landmark`] adds it).
///
/// Only edges that pass exactly through `pos` (exact predicate) are left out
/// of the shadows: for a landmark a hair inside W the general shadow of a
/// nearby edge is right (it is the half-plane beyond the wall), whereas
/// treating it as on the wall could let a sight line cut the corner of an
/// obstacle at a reflex vertex.
pub fn prepare_landmark(edges: &[Edge], grid: &Grid, pos: DVec2) -> LandmarkGeom {
    let near: Vec<usize> = (0..edges.len())
        .filter(|&e| on_segment(edges[e].a, edges[e].b, pos))
        .collect();
    let mut excluded = [NO_EDGE; 2];
    let cone = match near.as_slice() {
        [] => None,
        [e] => {
            excluded[0] = *e as u32;
            let d = edges[*e].b - edges[*e].a;
            Some(FreeCone {
                start: angle_of(d),
                width: PI,
            })
        }
        [e0, e1] => {
            excluded = [*e0 as u32, *e1 as u32];
            // One edge ends at the vertex V, the other starts there; W is to
            // the left of both, so the free directions run from the outgoing
            // edge counter-clockwise to the reversed incoming one.
            let (inc, out) =
                if edges[*e0].b.distance(edges[*e1].a) <= edges[*e1].b.distance(edges[*e0].a) {
                    (edges[*e0], edges[*e1])
                } else {
                    (edges[*e1], edges[*e0])
                };
            let v = out.a;
            let start = angle_of(out.b - v);
            let end = angle_of(inc.a - v);
            Some(FreeCone {
                start,
                width: (end - start).rem_euclid(TAU),
            })
        }
        // Several tiny edges within the tolerance: no safe cone; it sees nothing.
        _ => {
            excluded = [near[0] as u32, near[1] as u32];
            Some(FreeCone {
                start: 0.0,
                width: 0.0,
            })
        }
    };
    LandmarkGeom {
        pos,
        cell: grid.to_cell(pos),
        cone,
        excluded,
        marker: MarkerGeom::ANY,
    }
}

/// The shadow polygon of edge `ei` as [`shadow_spans`] rasterises it:
/// `None` for an edge through the landmark, an edge facing away from it
/// (with `exact_contact`), an empty clip, or a shadow beyond reach
/// ([`Reach`]).
pub fn edge_shadow(
    env: &Env,
    lm: &LandmarkGeom,
    ei: usize,
    m: &Margins,
    reach: &Reach,
) -> Option<Vec<DVec2>> {
    if lm.excluded.contains(&(ei as u32)) {
        return None;
    }
    // An edge with the landmark strictly on its outer side (W lies to the
    // left of a -> b) is not needed: a segment from B that leaves W leaves
    // it through an edge with B on its left or on its line (at a vertex,
    // one of the two edges there), and X then lies in that edge's shadow.
    // Decided exactly, so only where the exact predicates are used
    // (`exact_contact`, the CPU path); the GPU path keeps every shadow.
    let e = &env.edges[ei];
    if m.exact_contact && crate::geometry::orient(e.a, e.b, lm.pos) < 0.0 {
        return None;
    }
    let poly = shadow_polygon(&env.grid, lm, &env.edges[ei], m.delta, reach.reach)?;
    match reach.reach {
        Some(r) if distance_from_landmark(&poly) > r => None,
        _ => Some(poly),
    }
}

/// How many edges' shadows [`shadow_spans`] rasterises for this landmark
/// (the others lie beyond its range, or pass through it).
pub fn shadowing_edges(env: &Env, lm: &LandmarkGeom, m: &Margins) -> usize {
    let reach = Reach::new(env, lm, m);
    (0..env.edges.len())
        .filter(|&ei| edge_shadow(env, lm, ei, m, &reach).is_some())
        .count()
}

/// Rasterises the shadows of every edge not through the landmark and within
/// its reach into a difference array of ny rows of nx + 1 entries: after a
/// running sum along a row from column `reach.cols.0`, a cell of the reach
/// is shadowed where the sum is > 0 (spans are clipped to the reach's
/// columns; rows outside it are left at 0).
///
/// Each row's span holds every cell within `m.delta` of the shadow. With
/// `m.exact_contact`, the cells at either end of it whose interior misses
/// the shadow exactly are taken off: the cells of a row that a convex set
/// meets are contiguous, so what is left is a span again.
pub fn shadow_spans(env: &Env, lm: &LandmarkGeom, m: &Margins, reach: &Reach) -> Vec<i32> {
    let delta = m.delta;
    let g = &env.grid;
    let stride = g.nx + 1;
    let mut diff = vec![0i32; g.ny * stride];
    let (ci0, ci1) = reach.rows;
    let (cj0, cj1) = reach.cols;
    for (ei, e) in env.edges.iter().enumerate() {
        let Some(poly) = edge_shadow(env, lm, ei, m, reach) else {
            continue;
        };
        let sides = m
            .exact_contact
            .then(|| contact::ShadowSides::new(lm.pos, e));
        let b = lm.cell;
        let vmin = poly.iter().map(|p| p.y).fold(f64::INFINITY, f64::min) + b.y;
        let vmax = poly.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max) + b.y;
        for i in rows_between(vmin, vmax, delta, g.ny) {
            if (i as i64) < ci0 || (i as i64) > ci1 {
                continue;
            }
            let (v0, v1) = (i as f64 - b.y - delta, i as f64 + 1.0 - b.y + delta);
            if let Some((lo, hi)) = convex_row_span(&poly, v0, v1) {
                let (j0, j1) = span_to_cells(lo + b.x, hi + b.x, delta, g.nx);
                let (mut j0, mut j1) = (j0.max(cj0), j1.min(cj1));
                if let Some(sides) = &sides {
                    let misses = |j: i64| {
                        let (lo, hi) = cell_box(g, i, j as usize);
                        sides.misses_open_box(lo, hi)
                    };
                    while j0 <= j1 && misses(j0) {
                        j0 += 1;
                    }
                    while j1 >= j0 && misses(j1) {
                        j1 -= 1;
                    }
                }
                if j0 <= j1 {
                    diff[i * stride + j0 as usize] += 1;
                    diff[i * stride + j1 as usize + 1] -= 1;
                }
            }
        }
    }
    diff
}

/// The footprint of one landmark on the CPU (f64): [`Env::planes`]
/// planes of (ny, nx) packed words (plane-major; [`sensors`]; with
/// sensors mounted off the centre, [`offset`]'s pass over each sensor's
/// centred words). Only the cells of the landmark's [`Reach`] are
/// visited for those; the others are beyond range and stay 0.
pub fn footprint(env: &Env, lm: &LandmarkGeom, m: &Margins) -> Vec<u32> {
    let heads = head_footprint(env, lm, m);
    match &env.offsets {
        None => heads,
        Some(plan) => offset::apply(env, plan, &heads),
    }
}

/// The per-sensor stage of [`footprint`]: [`Env::head_planes`] planes.
fn head_footprint(env: &Env, lm: &LandmarkGeom, m: &Margins) -> Vec<u32> {
    let g = &env.grid;
    let reach = Reach::new(env, lm, m);
    let diff = shadow_spans(env, lm, m, &reach);
    let planes = env.head_planes();
    let band_words = g.nx * FOOTPRINT_BAND;
    // Bands of rows, each a task: a band walks its rows in order, so the
    // top line of corner angles of a row is the bottom line of the next,
    // and each grid point's atan2 is computed once per band, not twice.
    let band = |b: usize, rows: &mut [&mut [u32]]| {
        let ((i0, i1), (j0, j1)) = (reach.rows, reach.cols);
        if j0 > j1 {
            return;
        }
        let (j0, j1) = (j0 as usize, j1 as usize);
        // Corner angles of the band's current two lines, on first use
        // (NaN: not yet).
        let mut lines = [vec![f64::NAN; g.nx + 1], vec![f64::NAN; g.nx + 1]];
        let mut fresh = true;
        let n_rows = rows[0].len() / g.nx;
        for r in 0..n_rows {
            let i = b * FOOTPRINT_BAND + r;
            if (i as i64) < i0 || (i as i64) > i1 {
                fresh = true;
                continue;
            }
            if fresh {
                lines[0].fill(f64::NAN);
                fresh = false;
            } else {
                lines.swap(0, 1);
            }
            lines[1].fill(f64::NAN);
            let mut row: Vec<&mut [u32]> = rows
                .iter_mut()
                .map(|p| &mut p[r * g.nx..(r + 1) * g.nx])
                .collect();
            footprint_row(env, lm, m, &diff, i, (j0, j1), &mut row, &mut lines);
        }
    };
    if planes == 1 {
        let mut out = vec![0u32; g.cells()];
        out.par_chunks_mut(band_words)
            .enumerate()
            .for_each(|(b, chunk)| band(b, &mut [chunk]));
        return out;
    }
    // Several sensors: each band fills its rows of every plane in a buffer
    // of its own, copied into the planes after.
    let parts: Vec<Vec<u32>> = (0..g.ny.div_ceil(FOOTPRINT_BAND))
        .into_par_iter()
        .map(|b| {
            let n = band_words.min(g.cells() - b * band_words);
            let mut buf = vec![0u32; n * planes];
            let mut rows: Vec<&mut [u32]> = buf.chunks_mut(n).collect();
            band(b, &mut rows);
            buf
        })
        .collect();
    let mut out = vec![0u32; g.cells() * planes];
    for (b, buf) in parts.iter().enumerate() {
        let n = buf.len() / planes;
        for (p, part) in buf.chunks_exact(n).enumerate() {
            let at = p * g.cells() + b * band_words;
            out[at..at + n].copy_from_slice(part);
        }
    }
    out
}

/// Footprints of many landmarks, in parallel.
pub fn footprints(env: &Env, lms: &[LandmarkGeom], m: &Margins) -> Vec<Vec<u32>> {
    lms.par_iter().map(|lm| footprint(env, lm, m)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{SceneOverrides, parse_scene};

    const ROOM: &str = "[workspace]\nouter = [[0, 0], [10, 0], [10, 10], [0, 10]]\nholes = [[[4, 4], [6, 4], [6, 6], [4, 6]]]\n[sensor]\nrange = \"inf\"\nfov_deg = 90\nmin_landmarks = 1\n[grid]\nresolution = 32\ntheta_step_deg = 10\n";

    /// The packed word round-trips, wraps past T - 1, and is the word the
    /// shaders and the saved footprints use.
    #[test]
    fn layer_ranges_pack_and_wrap() {
        let r = LayerRange::new(3, 2);
        assert_eq!(r.word(), (3 << 16) | 2);
        assert_eq!((r.k_lo(), r.len()), (3, 2));
        assert_eq!(LayerRange::from_word(r.word()), r);
        let in_r: Vec<usize> = (0..4).filter(|&k| r.contains(k, 4)).collect();
        assert_eq!(in_r, [0, 3]);
        assert_eq!(LayerRange::wrapping(-1, 1, 4), LayerRange::new(3, 1));
        assert!(LayerRange::EMPTY.is_empty() && LayerRange::EMPTY.fits(4));
        assert!((0..4).all(|k| !LayerRange::EMPTY.contains(k, 4)));
        assert!(!LayerRange::new(4, 1).fits(4) && !LayerRange::new(0, 5).fits(4));
        assert!(LayerRange::new(MAX_LAYERS - 1, MAX_LAYERS).fits(MAX_LAYERS));
    }

    #[test]
    fn only_edges_exactly_through_the_landmark_are_left_out() {
        let s = parse_scene(ROOM, "room", &SceneOverrides::default()).unwrap();
        let env = Env::new(&s).unwrap();
        // On an edge: one edge, a half-plane cone.
        let on_edge = env.landmark(DVec2::new(0.0, 5.0));
        assert_eq!(
            on_edge.excluded.iter().filter(|&&e| e != NO_EDGE).count(),
            1
        );
        assert!((on_edge.cone.unwrap().width - PI).abs() < 1e-12);
        // At an obstacle's corner: two edges, a 270 degree cone.
        let corner = env.landmark(DVec2::new(6.0, 6.0));
        assert_eq!(corner.excluded.iter().filter(|&&e| e != NO_EDGE).count(), 2);
        assert!((corner.cone.unwrap().width - 1.5 * PI).abs() < 1e-12);
        // A hair inside, next to that corner: a free landmark; no edge left out.
        let near = env.landmark(DVec2::new(6.0 + 1e-12, 6.0 - 0.5e-12));
        assert_eq!(near.excluded, [NO_EDGE; 2]);
        assert!(near.cone.is_none());
    }
}
