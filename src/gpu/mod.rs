//! The GPU path: one wgpu device with the WGSL pipelines of `shaders/`
//! (twins of [`crate::visibility`] and [`crate::layers`]), and the chunked,
//! single-submission evaluation of landmark sets.
//!
//! Owns the device, the pipelines, the cutting of work to the adapter's
//! limits and the validation of what comes back. Never decides policy (when
//! the GPU is worth using is [`crate::engine`]'s call), never prints, never
//! sets an environment variable, and reads the adapter-choice variables in
//! `adapter` only.
//!
//! # Rooms
//! - `adapter`: which adapter (preference, name, [`ADAPTER_NAME_VAR`],
//!   [`BACKEND_VAR`]), [`list_adapters`], [`auto_adapter`];
//! - `context`: the open device and queue, limits, error scopes, mapping;
//! - `pipelines`: one named pipeline per entry point, the bind group layouts
//!   and one struct of buffers per shader's bindings;
//! - `uniforms`: the `#[repr(C)]` structs shared with WGSL, status bits;
//! - `plan`: free-cell pages, row bands, landmark and layer groups;
//! - `dispatch`: one recording function per stage, one submission;
//! - `readback`: staging or direct mapping, status word, poison checks,
//!   unpacking;
//! - `pool`: the big per-call buffers (chunks, outputs, staging), leased
//!   per call and kept across calls;
//! - `call`: one call from buffers to results;
//! - `components`: connected components of counts on the device;
//! - `fitness`: a batch of children's counts derived from their bases' and
//!   their components, one submission, the counts kept on the device;
//! - `atan2`: the CPU replica of the shader's `atan2p` and the device probe.
//!
//! # Stages
//! - `shaders/visibility.wgsl`, per (row band, landmark group):
//!   `poison` fills the footprint chunk with `u32::MAX`; `shadow_spans`
//!   (stage A, one invocation per (landmark, edge)) builds the clipped shadow
//!   polygon of the edge with the same four half-planes and box clip as
//!   [`crate::visibility::shadow_polygon`] and rasterises its rows into an
//!   i32 difference array with `atomicAdd`; `footprint` (stage B, one
//!   invocation per (landmark, row)) runs the sum along the row and, for
//!   every free unshadowed cell, applies `cell_footprint_with` (range, field
//!   of view, free cone) exactly as the CPU does, writing the packed word;
//!   the directions from the grid points to B are computed once per row and
//!   shared by the two cells on each side, as the CPU shares them. By
//!   default stage A is not run: the host's sight bits
//!   ([`crate::visibility::sight`], the CPU's shadows and exact contacts
//!   in f64, two bits per cell) are uploaded per (band, landmark group)
//!   and bound in place of the difference arrays, so that the GPU's line of
//!   sight is the CPU's ([`GpuEngine::with_device_shadows`] runs stage A
//!   instead). With several sensors each footprint entry is one (landmark,
//!   plane) ([`crate::visibility::sensors`]).
//! - `shaders/layers.wgsl`, per (row band, layer group): the outputs
//!   filled with poison (copies of one buffer that `poison` filled once per
//!   call), then `accumulate` once per landmark group, the first group
//!   writing and the others adding. It has the shape of
//!   [`crate::layers::accumulate`]: one invocation per (slice of up to 128
//!   layers, four voxels along j) reads each footprint word once, turns it
//!   into toggles of private difference arrays over the slice's layers
//!   (sets by XOR; without sets, counts as four bytes of a u32), then runs
//!   one pass over the layers writing four u8 counts in a u32 and the sets
//!   as (lo, hi) u32 pairs per voxel, or the lo word alone for fewer than
//!   32 landmarks, rows padded to whole count words. With sets of fewer
//!   than 64 landmarks no set can be all ones (the poison), so the counts
//!   are not written: the host takes the sets' popcounts as it unpacks
//!   them. With fewer than 32, the entry point `accumulate_narrow`
//!   (`narrow_sets`) replaces the difference arrays: each landmark's
//!   footprint words (one vec4 load for four cells when nx is a multiple
//!   of 4) tested against blocks of 32 layers held in registers, because a
//!   CPU adapter makes every private-array access at a per-lane index a
//!   loop over the lanes (BENCHMARKS.md).
//!
//! Everything of one call is recorded in one command buffer and submitted
//! once; footprints stay on the device between the two shaders
//! ([`GpuEngine::footprints_and_layers`]) and are read back only because the
//! caller keeps them. Pipelines, layouts and the free-cell mask are made once
//! in [`GpuEngine::new`]; the big buffers of a call come from the engine's
//! pool and go back to it when the call has succeeded, so a repeated call
//! reuses them (each output is still filled with poison by every call).
//!
//! # Margins, and why they suffice
//! The shaders work in f32 in the landmark's frame, in cell units. A
//! landmark's cell position goes down as integer part + f32 fraction
//! (hi + lo), so a cell corner relative to B is `((j - bi) - hi) - lo`: an
//! exact integer, then roundings relative to the result, about
//! n * 2^-24 for a grid of n = max(nx, ny) cells. Edge endpoints go down as
//! (P - B) / h computed in f64 and rounded once (relative error 2^-24).
//! Normalising, dot products and the Sutherland-Hodgman intersections add a
//! few ulp of the coordinates, so every position the shaders compare carries
//! an error of a few n * 2^-23 cells, while [`Margins::gpu`] inflates
//! shadows and cells by delta = n / 65536 + 1 / 4096 cells: a factor above 30
//! to spare. Angles: the polynomial `atan2p` is within 1e-6 rad (tested on
//! the device; about 3e-7 in fact: the constants and the reflection
//! pi - a round), corner directions are within about 1.2e-7 rad more
//! (their coordinates relative to B round relative to themselves), the
//! unwrapping and the sums before the division by the step (a sensor's yaw
//! subtracted, the margin and half the opening added) round half an ulp of
//! 4 pi each, about 2e-6 rad in all, and the division and the step's own
//! rounding a relative 2^-24 each of at most 4 pi, 1.5e-6 rad: below 4e-6
//! rad together, a factor 2.5 below the 1e-5 rad angle margin
//! (tests/all/gpu.rs checks every cell and layer against the f64 path). The
//! range test compares |corner|^2 (relative error a few 2^-24) with
//! r^2 (1 - 2^-16), computed in f64. So each GPU test is at least as strict
//! as the exact one (a voxel may be lost, never gained: DESIGN.md 3), and at
//! most as strict as the f64 test with twice the margins, which is what
//! tests/all/gpu.rs checks cell by cell: CPU(gpu margins x 2) <= GPU <= CPU(cpu
//! margins).
//!
//! # Chunking
//! No buffer bound to a shader exceeds the adapter's
//! `max_storage_buffer_binding_size` (nor `max_buffer_size`), and no dispatch
//! exceeds `max_compute_workgroups_per_dimension` (shaders loop with a grid
//! stride over whatever the dispatch does not cover). So a large grid is
//! cut, never refused:
//! - rows into pages for the free-cell bit mask, and pages into bands of R
//!   rows, R small enough that one landmark's difference array and one layer
//!   of sets of a band fit one binding, and all footprints of a band fit a
//!   few bindings;
//! - landmarks into groups whose difference arrays (and footprints) of one
//!   band fit one binding;
//! - layers into groups whose counts and sets of one band fit one binding.
//!
//! # Readback
//! Outputs come back through mapped staging buffers, each below
//! `max_buffer_size`, filled by copies after the shaders. On a CPU adapter
//! (lavapipe) whose backend offers `MAPPABLE_PRIMARY_BUFFERS`, the counts
//! and sets (and the footprints, when there is one band) are mapped where
//! the shaders wrote them instead, one buffer per chunk: device memory is
//! host memory there, and the copy would be a memcpy of every output byte.
//! A real GPU keeps the staging copies.
//!
//! Every output chunk is pre-filled with the poison value and checked after
//! readback; a status word counts the invocations that
//! completed and flags GPU-side overflow, and a mismatch is an
//! [`Error::Gpu`], as are validation errors, out-of-memory and a lost
//! device. Nothing here panics on a GPU failure.

mod adapter;
mod atan2;
mod call;
mod components;
mod context;
mod dispatch;
mod fitness;
mod pipelines;
mod plan;
mod pool;
mod readback;
mod shared;
mod uniforms;

pub use adapter::{
    ADAPTER_NAME_VAR, AdapterSummary, BACKEND_VAR, DEVICE_SELECT_OFF_VAR, LAVAPIPE_THREADS_VAR,
    auto_adapter, device_select_off_value, lavapipe_threads_value, list_adapters,
};
pub use atan2::atan2p_f32;
pub use components::{COMPONENTS_WGSL, ComponentCounts, ComponentParams};
pub use fitness::{ChildJob, DeriveParams, DeviceCounts, FITNESS_WGSL};
pub use plan::ChunkLimits;
pub use shared::SharedGpu;
pub use uniforms::{GpuLandmark, LAYERS_WGSL, LayerParams, VISIBILITY_WGSL, VisParams};

use crate::error::{Error, Result};
use crate::fmt::short;
use crate::grid::Grid;
use crate::layers::Layers;
use crate::visibility::{Env, LandmarkGeom, Margins};
use call::Work;
use context::{ErrorScopes, GpuContext};
use pipelines::Pipelines;
use plan::FreePage;

/// Pipelines and scene buffers on one device.
pub struct GpuEngine {
    ctx: GpuContext,
    pipelines: Pipelines,
    grid: Grid,
    free_pages: Vec<FreePage>,
    /// Bound where a binding is unused (e.g. sets when none are asked for).
    dummy: wgpu::Buffer,
    /// Scene-wide uniforms, completed per dispatch.
    vis_base: VisParams,
    /// The components pipelines, made at their first use.
    components: std::sync::OnceLock<components::ComponentPipelines>,
    /// The fitness pipeline and spare counts buffers, made at first use.
    fitness: std::sync::OnceLock<fitness::FitnessPipelines>,
    /// The big per-call buffers, kept across calls.
    pool: pool::BufferPool,
    /// Shadows from the device's f32 stage A instead of the host's sight
    /// bits (`visibility::sight`), for comparison
    /// ([`GpuEngine::with_device_shadows`]).
    device_shadows: bool,
}

impl GpuEngine {
    /// Opens the adapter whose name contains `adapter` (case-insensitive;
    /// `None`: the [`ADAPTER_NAME_VAR`] environment variable, else the
    /// preferred adapter) with its own limits, builds the pipelines and
    /// uploads the free cells.
    pub fn new(env: &Env, adapter: Option<&str>) -> Result<GpuEngine> {
        Self::open(env, adapter, None, false)
    }

    /// [`GpuEngine::new`] with the chunk sizes forced (clamped to the
    /// adapter's); for tests of the chunking.
    #[doc(hidden)]
    pub fn with_chunk_limits(
        env: &Env,
        adapter: Option<&str>,
        limits: ChunkLimits,
    ) -> Result<GpuEngine> {
        Self::open(env, adapter, Some(limits), false)
    }

    /// [`GpuEngine::new`] that always copies the outputs to staging buffers,
    /// as on a real GPU, even on a CPU adapter whose outputs could be mapped
    /// where they were written; for tests of both ways.
    #[doc(hidden)]
    pub fn with_staged_readback(env: &Env, adapter: Option<&str>) -> Result<GpuEngine> {
        Self::open(env, adapter, None, true)
    }

    /// [`GpuEngine::new`] whose shadows come from the device's f32 stage
    /// A, without the host's exact contacts (what the GPU path did before
    /// `visibility::sight`: it loses the cells along walls); for tests and
    /// benches that compare.
    #[doc(hidden)]
    pub fn with_device_shadows(env: &Env, adapter: Option<&str>) -> Result<GpuEngine> {
        let mut g = Self::open(env, adapter, None, false)?;
        g.device_shadows = true;
        Ok(g)
    }

    /// Whether this engine maps its outputs where the shaders wrote them
    /// (see the module docs, Readback).
    #[doc(hidden)]
    pub fn maps_outputs_directly(&self) -> bool {
        self.ctx.direct_readback
    }

    fn open(
        env: &Env,
        name: Option<&str>,
        force: Option<ChunkLimits>,
        staged: bool,
    ) -> Result<GpuEngine> {
        let ctx = GpuContext::open(name, force, staged)?;
        let scopes = ErrorScopes::push(&ctx.device);
        let pipelines = Pipelines::new(&ctx.device);
        let (free_pages, free_words) = plan::free_pages(ctx.limits, env, |bits| {
            ctx.storage_init("free cells", bytemuck::cast_slice(bits))
        });
        let dummy = ctx.storage_buffer("unused binding", 256, wgpu::BufferUsages::empty());
        scopes.pop("setting up the GPU pipelines")?;
        ctx.check_errors("setting up the GPU pipelines")?;
        Ok(GpuEngine {
            ctx,
            pipelines,
            grid: env.grid,
            free_pages,
            dummy,
            vis_base: scene_params(env, free_words),
            components: std::sync::OnceLock::new(),
            fitness: std::sync::OnceLock::new(),
            pool: pool::BufferPool::default(),
            device_shadows: false,
        })
    }

    pub fn adapter(&self) -> &AdapterSummary {
        &self.ctx.adapter
    }

    /// Footprints of landmarks, computed by `shaders/visibility.wgsl`.
    pub fn footprints(&self, env: &Env, lms: &[LandmarkGeom]) -> Result<Vec<Vec<u32>>> {
        self.check_env(env)?;
        if lms.is_empty() {
            return Ok(Vec::new());
        }
        let heads = self.run(env, Work::Footprints(lms))?.footprints;
        Ok(match &env.offsets {
            None => heads,
            // Sensors off the centre: the device's centred words, then the
            // host's pass (the CPU path's own, on these words).
            Some(plan) => {
                use rayon::prelude::*;
                (heads.par_iter())
                    .map(|h| crate::visibility::offset::apply(env, plan, h))
                    .collect()
            }
        })
    }

    /// Layers from footprints, computed by `shaders/layers.wgsl`.
    pub fn layers(&self, env: &Env, fps: &[&[u32]], with_sets: bool) -> Result<Layers> {
        self.check_env(env)?;
        let (cells, planes) = (self.grid.cells(), env.planes());
        if let Some(b) = fps.iter().position(|f| f.len() != cells * planes) {
            return Err(Error::parameter(
                "fps",
                format!("[{b}] of {} words", fps[b].len()),
                format!(
                    "a footprint holds one word per cell and sensor, and the grid has {cells} cells, the scene {planes} sensors"
                ),
            ));
        }
        if fps.is_empty() {
            return crate::layers::accumulate(&self.grid, fps, with_sets);
        }
        let job = Work::Layers {
            footprints: fps,
            with_masks: with_sets,
        };
        let (_, layers, masks) = self.run(env, job)?.layers()?;
        with_landmark_sets(layers, masks, fps, with_sets)
    }

    /// Footprints and layers in one submission: the footprints stay on the
    /// device between the two shaders and are read back once.
    pub fn footprints_and_layers(
        &self,
        env: &Env,
        lms: &[LandmarkGeom],
        with_sets: bool,
    ) -> Result<(Vec<Vec<u32>>, Layers)> {
        self.check_env(env)?;
        if lms.is_empty() {
            return Ok((
                Vec::new(),
                crate::layers::accumulate(&self.grid, &[], with_sets)?,
            ));
        }
        if env.offsets.is_some() {
            // The offset pass runs on the host between the two shaders.
            let fps = self.footprints(env, lms)?;
            let refs: Vec<&[u32]> = fps.iter().map(|f| f.as_slice()).collect();
            let layers = self.layers(env, &refs, with_sets)?;
            return Ok((fps, layers));
        }
        let job = Work::FootprintsAndLayers {
            landmarks: lms,
            with_masks: with_sets,
        };
        let (fps, layers, masks) = self.run(env, job)?.layers()?;
        let refs: Vec<&[u32]> = fps.iter().map(|f| f.as_slice()).collect();
        let layers = with_landmark_sets(layers, masks, &refs, with_sets)?;
        Ok((fps, layers))
    }

    fn check_env(&self, env: &Env) -> Result<()> {
        if env.grid != self.grid {
            let g = |g: &Grid| format!("{} x {} cells x {} layers", g.nx, g.ny, g.layers);
            return Err(Error::parameter(
                "env",
                format!("with grid {} (cell {})", g(&env.grid), short(env.grid.h)),
                format!(
                    "the GPU engine was built for grid {} (cell {}); make a new one for this scene",
                    g(&self.grid),
                    short(self.grid.h)
                ),
            ));
        }
        Ok(())
    }
}

/// The scene-wide part of the visibility uniforms (margins of
/// [`Margins::gpu`], range, field of view, grid).
fn scene_params(env: &Env, free_words: usize) -> VisParams {
    let g = &env.grid;
    let m = Margins::gpu(g);
    VisParams {
        nx: g.nx as u32,
        ny: g.ny as u32,
        layers: g.layers as u32,
        free_words: free_words as u32,
        has_range: env.range_cells.is_some() as u32,
        delta: m.delta as f32,
        angle: m.angle as f32,
        range2: env
            .range_cells
            .map_or(0.0, |r| (r * r * (1.0 - m.range_rel)) as f32),
        step: g.step as f32,
        half_fov: env.sensor_geoms[0].half as f32,
        reach: env.range_cells.map_or(0.0, |r| (r + 3.0 * m.delta) as f32),
        n_heads: env.head_planes() as u32,
        unmerged: env.offsets.is_some() as u32,
        heads: std::array::from_fn(|h| match env.sensor_geoms.get(h) {
            Some(hd) => [hd.yaw as f32, hd.half as f32, hd.full as u32 as f32, 0.0],
            None => [0.0; 4],
        }),
        ..Default::default()
    }
}

/// Most landmarks whose sets `shaders/layers.wgsl` computes (one 64-bit mask
/// per voxel); beyond, the host computes them from the same footprints.
pub const MAX_MASK_LANDMARKS: usize = 64;

/// The layers with their landmark sets: the device's masks when it computed
/// them, else (more than [`MAX_MASK_LANDMARKS`] landmarks) the table made on
/// the host from the footprints the device used, so that both paths give the
/// same sets for the same footprints.
fn with_landmark_sets(
    mut layers: Layers,
    masks: Option<Vec<u64>>,
    fps: &[&[u32]],
    with_sets: bool,
) -> Result<Layers> {
    if with_sets {
        layers.sets = Some(match masks {
            Some(m) => crate::layers::LandmarkSets::Masks(m),
            None => crate::layers::LandmarkSets::from_footprints(&layers.grid, fps)?,
        });
    }
    Ok(layers)
}
