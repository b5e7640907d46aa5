//! A placement being edited (the `serve` editor): one engine's
//! footprints kept per marker and the counts of the whole grid kept up to
//! date as markers move, appear and disappear, so that an edit costs the
//! footprints of the markers it moved, not those of all of them.
//!
//! [`Live::set`] takes the whole placement (the order and the positions the
//! caller holds now) and finds what changed: a marker at the position of one
//! it holds keeps its footprint; the others' are computed in one
//! [`Engine::footprints`] call (or taken from the few most recently dropped,
//! so that undo costs no footprint), and the counts change by the footprints
//! that left and came ([`layers::add_footprint`]: exact integers, so the
//! same counts as summing from zero). The measures are then made from the
//! counts as every command makes them ([`measures::Measures::of`] over a
//! [`Tally`]): the same fields and values as `evaluate --json` of the same
//! positions (tests/all/serve.rs checks this field for field), the accurate
//! voxels derived from the previous placement's where no moved marker
//! reaches ([`measures::accuracy::accurate_cells`] with a [`Reuse`]).
//!
//! Owns the incremental state and what a view of it reads (a layer's
//! counts, the headings a cell localizes in, the markers a voxel counts);
//! [`improve`] is "optimise from here". Knows nothing of HTTP, files or
//! threads beyond rayon's.

pub mod improve;

use crate::engine::{Engine, MAX_PLACED_LANDMARKS};
use crate::error::Result;
use crate::layers;
use crate::measures::accuracy::{GoodLayers, Reuse, accurate_cells};
use crate::measures::{self, Basis, Measures, Tally};
use crate::visibility::sensors::planes;
use crate::visibility::{LandmarkGeom, LayerRange};
use glam::DVec2;
use rayon::prelude::*;
use std::sync::Arc;

/// Footprints of markers dropped by recent edits, kept for an undo.
const RECENT: usize = 16;

/// One marker held: where it is, as the engine prepared it, and its
/// footprint.
#[derive(Clone)]
struct Held {
    geom: LandmarkGeom,
    footprint: Arc<Vec<u32>>,
}

/// What an edit changed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Edit {
    /// Markers whose footprint was kept.
    pub kept: usize,
    /// Footprints taken away from the counts, and added to them.
    pub removed: usize,
    pub added: usize,
    /// Footprints computed for this edit (the others added were recent).
    pub computed: usize,
    /// The counts were summed afresh (more than
    /// [`MAX_PLACED_LANDMARKS`] markers before or after: byte counts
    /// saturate there, as a build's do, and cannot be updated).
    pub summed: bool,
    /// Seconds spent on the footprints, the counts and the measures.
    pub seconds: [f64; 3],
}

/// The placement being edited on one engine, and its measures.
pub struct Live<'e> {
    engine: &'e Engine,
    d_lim: Option<f64>,
    positions: Vec<DVec2>,
    held: Vec<Held>,
    recent: Vec<Held>,
    /// (T, ny, nx), as `layers` lays counts out.
    counts: Vec<u8>,
    /// Per cell, the layers in which it is localizable.
    any: Vec<u16>,
    good: GoodLayers,
    measures: Measures,
    scratch: measures::Scratch,
}

impl<'e> Live<'e> {
    /// No marker yet; `d_lim` is the cost's spacing (the scene's
    /// `min_distance`, as `evaluate` takes it).
    pub fn new(engine: &'e Engine, d_lim: Option<f64>) -> Result<Live<'e>> {
        let g = engine.grid();
        let mut live = Live {
            engine,
            d_lim,
            positions: Vec::new(),
            held: Vec::new(),
            recent: Vec::new(),
            counts: layers::zeroed(g.voxels(), "the voxel counts")?,
            any: vec![0; g.cells()],
            good: GoodLayers {
                words: g.layers.div_ceil(64),
                bits: vec![0; g.cells() * g.layers.div_ceil(64)],
                accurate: vec![0; g.cells()],
            },
            measures: Measures::of(&basis(engine, d_lim), &Tally::default(), &[]),
            scratch: measures::Scratch::default(),
        };
        live.measure(None);
        Ok(live)
    }

    /// The engine the placement is evaluated on.
    pub fn engine(&self) -> &'e Engine {
        self.engine
    }

    /// Makes `positions` (each in W, as [`crate::Scene::with_landmarks`]
    /// places them) the placement, in this order, and measures it.
    pub fn set(&mut self, positions: &[DVec2]) -> Result<Edit> {
        let t0 = std::time::Instant::now();
        let geoms = self.engine.landmarks(positions);
        // Nothing of self changes until the footprints are made: a failed edit
        // leaves the placement as it was.
        let mut old: Vec<Option<Held>> = self.held.iter().cloned().map(Some).collect();
        let before = old.len();
        let mut held: Vec<Option<Held>> = vec![None; positions.len()];
        let mut edit = Edit::default();
        // Kept: the first held marker prepared alike (same position and
        // marker), each used once.
        for (slot, geom) in held.iter_mut().zip(&geoms) {
            if let Some(o) = old
                .iter_mut()
                .find(|o| o.as_ref().is_some_and(|h| h.geom == *geom))
            {
                *slot = o.take();
                edit.kept += 1;
            }
        }
        let removed: Vec<Held> = old.into_iter().flatten().collect();
        let mut added: Vec<usize> = Vec::new();
        let mut missing: Vec<usize> = Vec::new();
        for (i, slot) in held.iter_mut().enumerate() {
            if slot.is_some() {
                continue;
            }
            added.push(i);
            match self.recent.iter().position(|h| h.geom == geoms[i]) {
                Some(r) => *slot = Some(self.recent.swap_remove(r)),
                None => missing.push(i),
            }
        }
        if !missing.is_empty() {
            let lms: Vec<LandmarkGeom> = missing.iter().map(|&i| geoms[i]).collect();
            let fps = self.engine.footprints(&lms)?;
            for (&i, fp) in missing.iter().zip(fps) {
                held[i] = Some(Held {
                    geom: geoms[i],
                    footprint: Arc::new(fp),
                });
            }
        }
        edit.computed = missing.len();
        edit.removed = removed.len();
        edit.added = added.len();
        let held: Vec<Held> = held
            .into_iter()
            .map(|h| h.expect("every marker held"))
            .collect();
        let t1 = std::time::Instant::now();
        if removed.is_empty() && added.is_empty() {
            // The same markers, perhaps in another order: the counts and
            // every measure are the ones already held (none depends on the
            // order), so a view that only changes its layer costs nothing.
            self.held = held;
            self.positions = positions.to_vec();
            edit.seconds =
                [t1 - t0, Default::default(), Default::default()].map(|d| d.as_secs_f64());
            return Ok(edit);
        }
        let g = *self.engine.grid();
        if held.len().max(before) > MAX_PLACED_LANDMARKS {
            let fps: Vec<&[u32]> = held.iter().map(|h| h.footprint.as_slice()).collect();
            self.engine.sum_counts(&fps, &mut self.counts);
            edit.summed = true;
        } else {
            // Removed first: a voxel never counts more than it will.
            for h in &removed {
                layers::add_footprint(&g, &mut self.counts, &h.footprint, -1);
            }
            for &i in &added {
                layers::add_footprint(&g, &mut self.counts, &held[i].footprint, 1);
            }
        }
        self.held = held;
        self.positions = positions.to_vec();
        let gone: Vec<Arc<Vec<u32>>> = removed.iter().map(|h| h.footprint.clone()).collect();
        let t2 = std::time::Instant::now();
        self.measure(Some((&gone, &added)));
        edit.seconds = [t1 - t0, t2 - t1, t2.elapsed()].map(|d| d.as_secs_f64());
        for h in removed.into_iter().rev() {
            self.recent.insert(0, h);
        }
        self.recent.truncate(RECENT);
        Ok(edit)
    }

    /// Measures the counts: components, projected and secure cells, and the
    /// accurate voxels (derived from the previous placement's when the
    /// footprints that left and the indices of those that came are given).
    fn measure(&mut self, changed: Option<Changed>) {
        let g = self.engine.grid();
        let l = self.engine.min_landmarks().min(255) as u8;
        let sizes = measures::sizes_at_least(g, &self.counts, l, &mut self.scratch);
        self.any = layers_localizable(g, &self.counts, l);
        let secure = self.any.iter().filter(|&&n| n as usize == g.layers).count() as u64;
        let projected = self.any.iter().filter(|&&n| n > 0).count() as u64;
        let fps: Vec<&[u32]> = self.held.iter().map(|h| h.footprint.as_slice()).collect();
        let removed: Vec<&[u32]> = changed.map_or(Vec::new(), |(r, _)| {
            r.iter().map(|f| f.as_slice()).collect()
        });
        let reuse = changed.map(|(_, added)| Reuse {
            base: &self.good,
            removed: &removed,
            added,
        });
        let good = accurate_cells(g, &self.counts, l, &fps, &self.positions, reuse.as_ref());
        let tally = Tally {
            voxels: sizes.iter().sum(),
            components: Some((
                sizes.len(),
                measures::counted_components(g, &sizes, self.engine.min_component),
            )),
            cells: Some((projected, secure)),
            accurate_voxels: Some(good.voxels()),
        };
        self.good = good;
        self.measures = Measures::of(&basis(self.engine, self.d_lim), &tally, &self.positions);
    }

    /// The placement, as last set.
    pub fn positions(&self) -> &[DVec2] {
        &self.positions
    }

    /// Its measures: those of `evaluate --json` (no component list).
    pub fn measures(&self) -> &Measures {
        &self.measures
    }

    /// Landmarks counted per voxel, layout (T, ny, nx).
    pub fn counts(&self) -> &[u8] {
        &self.counts
    }

    /// The counts of layer `k` (ny, nx).
    pub fn layer(&self, k: usize) -> &[u8] {
        let cells = self.engine.grid().cells();
        &self.counts[k * cells..(k + 1) * cells]
    }

    /// Per cell (ny, nx), the number of layers in which it is localizable
    /// (the "any heading" view).
    pub fn any_layers(&self) -> &[u16] {
        &self.any
    }

    /// The markers (indices into [`Self::positions`]) that voxel (k, i, j)
    /// counts.
    pub fn counted_at(&self, k: usize, i: usize, j: usize) -> Vec<usize> {
        let g = self.engine.grid();
        let c = i * g.nx + j;
        (self.held.iter().enumerate())
            .filter(|(_, h)| {
                planes(&h.footprint, g.cells())
                    .any(|p| LayerRange::from_word(p[c]).contains(k, g.layers))
            })
            .map(|(b, _)| b)
            .collect()
    }
}

/// The footprints that left an edit, and the indices of the markers
/// that came.
type Changed<'a> = (&'a [Arc<Vec<u32>>], &'a [usize]);

/// What the measures are taken against.
fn basis(engine: &Engine, d_lim: Option<f64>) -> Basis<'_> {
    Basis {
        grid: engine.grid(),
        area_w: engine.area(),
        d_lim,
        min_component: engine.min_component,
    }
}

/// Per cell, the layers whose counts are at least `l`.
fn layers_localizable(g: &crate::grid::Grid, counts: &[u8], l: u8) -> Vec<u16> {
    let (nx, cells) = (g.nx, g.cells());
    let mut any = vec![0u16; cells];
    any.par_chunks_mut(nx).enumerate().for_each(|(i, row)| {
        for k in 0..g.layers {
            let c = &counts[k * cells + i * nx..k * cells + (i + 1) * nx];
            for (n, &v) in row.iter_mut().zip(c) {
                *n += (v >= l) as u16;
            }
        }
    });
    any
}

/// `positions` placed as a scene file's landmarks ([`crate::Scene::with_landmarks`]:
/// checked to lie in W, snapped onto a wall within its tolerance), repeated
/// until nothing moves, as `evaluate --placements` places a line: so that
/// a placement written out and read back is the one measured. A refusal
/// names the landmark (`landmarks[i]`) and where it lies.
pub fn placed(scene: &crate::Scene, positions: &[DVec2]) -> Result<Vec<DVec2>> {
    let mut p = scene.with_landmarks(positions)?.landmark_positions();
    for _ in 0..8 {
        let q = scene.with_landmarks(&p)?.landmark_positions();
        if q == p {
            break;
        }
        p = q;
    }
    Ok(p)
}
