//! The GPU path: adapter choice, one wgpu device with the WGSL pipelines of
//! `shaders/` (twins of [`crate::visibility`] and [`crate::layers`]), and the
//! chunked, single-submission evaluation of landmark sets.
//!
//! # Stages
//! - `shaders/visibility.wgsl`, per (row band, landmark group):
//!   `poison` fills the footprint chunk with `u32::MAX`; `shadow_spans`
//!   (stage A, one invocation per (landmark, edge)) builds the clipped shadow
//!   polygon of the edge with the same four half-planes and box clip as
//!   [`crate::visibility::shadow_polygon`] and rasterises its rows into an
//!   i32 difference array with `atomicAdd`; `footprint` (stage B, one
//!   invocation per (landmark, row)) runs the sum along the row and, for
//!   every free unshadowed cell, applies `cell_footprint` (range, field of
//!   view, free cone) exactly as the CPU does, writing the packed word.
//! - `shaders/layers.wgsl`, per (row band, layer group): `poison`, then
//!   `accumulate` once per landmark group (one invocation per four voxels
//!   along j: four u8 counts in a u32, sets as `vec2<u32>` per voxel), the
//!   first group writing and the others adding.
//!
//! Everything of one call is recorded in one command buffer and submitted
//! once; footprints stay on the device between the two shaders
//! ([`GpuEngine::footprints_and_layers`]) and are read back only because the
//! caller keeps them. Pipelines, layouts and the free-cell mask are made once
//! in [`GpuEngine::new`].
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
//! the device), corner directions are within about 1e-6 rad more (corners
//! tested are at least delta from B), and the division by the step adds a
//! relative 2^-24 of at most 2 pi: all below the 2e-4 rad angle margin. The
//! range test compares |corner|^2 (relative error a few 2^-24) with
//! r^2 (1 - 2^-16), computed in f64. So each GPU test is at least as strict
//! as the exact one (a voxel may be lost, never gained: DESIGN.md 3), and at
//! most as strict as the f64 test with twice the margins, which is what
//! tests/gpu.rs checks cell by cell: CPU(gpu margins x 2) <= GPU <= CPU(cpu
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
//! Outputs come back through mapped staging buffers, each below
//! `max_buffer_size`. Every output chunk is pre-filled with the poison value
//! and checked after readback; a status word counts the invocations that
//! completed and flags GPU-side overflow, and a mismatch is an
//! [`Error::Gpu`], as are validation errors, out-of-memory and a lost
//! device. Nothing here panics on a GPU failure.

use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::layers::Layers;
use crate::visibility::{Env, LandmarkGeom, Margins};
use bytemuck::{Pod, Zeroable};
use serde::Serialize;
use std::sync::{Arc, Mutex};
use wgpu::util::DeviceExt;

/// WGSL of the visibility stages (twin of `src/visibility/mod.rs`).
pub const VISIBILITY_WGSL: &str = include_str!("../../shaders/visibility.wgsl");
/// WGSL of the layer accumulation (twin of `layers::accumulate`).
pub const LAYERS_WGSL: &str = include_str!("../../shaders/layers.wgsl");

/// Workgroup size of every entry point (`@workgroup_size(64)`).
const WG: u32 = 64;

// Status words, keep in sync with shaders/visibility.wgsl and layers.wgsl:
// [0] error bits, [1] footprint rows completed, [2] layer words completed.
const STATUS_POLY_OVERFLOW: u32 = 1;
const STATUS_DIFF_OUT_OF_RANGE: u32 = 2;
const STATUS_MASK_BIT_OUT_OF_RANGE: u32 = 4;
const STATUS_WORDS: u64 = 4;

const POISON: u32 = u32::MAX;

/// Uniforms of `shaders/visibility.wgsl` (`VisParams`); keep in sync with it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct VisParams {
    pub nx: u32,
    pub ny: u32,
    pub row0: u32,
    pub rows: u32,
    pub n_lms: u32,
    pub n_edges: u32,
    pub layers: u32,
    pub free_words: u32,
    pub free_row0: u32,
    pub has_range: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub delta: f32,
    pub angle: f32,
    pub range2: f32,
    pub step: f32,
    pub half_fov: f32,
    pub _pad2: f32,
    pub _pad3: f32,
    pub _pad4: f32,
}

/// One landmark as `shaders/visibility.wgsl` sees it (`Landmark`); keep in
/// sync with it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuLandmark {
    pub cell_int: [i32; 2],
    pub frac_hi: [f32; 2],
    pub frac_lo: [f32; 2],
    pub cone_start: f32,
    pub cone_width: f32,
    pub has_cone: u32,
    pub excluded0: u32,
    pub excluded1: u32,
    pub _pad: u32,
}

/// Uniforms of `shaders/layers.wgsl` (`LayerParams`); keep in sync with it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct LayerParams {
    pub nx: u32,
    pub words: u32,
    pub rows: u32,
    pub n_lms: u32,
    pub lm_base: u32,
    pub k0: u32,
    pub kn: u32,
    pub layers: u32,
    pub accumulate: u32,
    pub with_masks: u32,
    pub _pad0: u32,
    pub _pad1: u32,
}

impl GpuLandmark {
    /// The landmark's cell position split as integer + (hi + lo) so that
    /// corner coordinates relative to it round only once, relative to
    /// their size.
    pub fn new(lm: &LandmarkGeom) -> GpuLandmark {
        let split = |c: f64| {
            let i = c.floor();
            let frac = c - i; // exact in f64
            let hi = frac as f32;
            let lo = (frac - hi as f64) as f32;
            (i as i32, hi, lo)
        };
        let (ix, hx, lx) = split(lm.cell.x);
        let (iy, hy, ly) = split(lm.cell.y);
        let (has_cone, start, width) = match lm.cone {
            Some(c) => (1, c.start as f32, c.width as f32),
            None => (0, 0.0, 0.0),
        };
        GpuLandmark {
            cell_int: [ix, iy],
            frac_hi: [hx, hy],
            frac_lo: [lx, ly],
            cone_start: start,
            cone_width: width,
            has_cone,
            excluded0: lm.excluded[0],
            excluded1: lm.excluded[1],
            _pad: 0,
        }
    }
}

/// An adapter as shown to users.
#[derive(Clone, Debug, Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub max_storage_buffer_binding_size: u64,
    pub max_buffer_size: u64,
    pub max_compute_workgroups_per_dimension: u32,
    pub max_compute_invocations_per_workgroup: u32,
}

impl AdapterSummary {
    fn of(a: &wgpu::Adapter) -> AdapterSummary {
        let info = a.get_info();
        let l = a.limits();
        AdapterSummary {
            name: info.name,
            backend: format!("{:?}", info.backend).to_lowercase(),
            device_type: device_type_name(info.device_type).into(),
            driver: [info.driver, info.driver_info]
                .into_iter()
                .filter(|s| !s.is_empty())
                .collect::<Vec<_>>()
                .join(" "),
            max_storage_buffer_binding_size: l.max_storage_buffer_binding_size,
            max_buffer_size: l.max_buffer_size,
            max_compute_workgroups_per_dimension: l.max_compute_workgroups_per_dimension,
            max_compute_invocations_per_workgroup: l.max_compute_invocations_per_workgroup,
        }
    }

    /// True for a hardware GPU (not a CPU rasteriser such as lavapipe).
    pub fn is_hardware(&self) -> bool {
        self.device_type != "cpu"
    }
}

fn device_type_name(t: wgpu::DeviceType) -> &'static str {
    match t {
        wgpu::DeviceType::DiscreteGpu => "discrete",
        wgpu::DeviceType::IntegratedGpu => "integrated",
        wgpu::DeviceType::VirtualGpu => "virtual",
        wgpu::DeviceType::Cpu => "cpu",
        wgpu::DeviceType::Other => "other",
    }
}

/// Preference: Discrete > Integrated > Other (virtual included) > Cpu, then
/// the native APIs before GL. Lower is better.
fn preference(a: &wgpu::Adapter) -> (u8, u8) {
    let info = a.get_info();
    let t = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu | wgpu::DeviceType::Other => 2,
        wgpu::DeviceType::Cpu => 3,
    };
    let b = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        _ => 1,
    };
    (t, b)
}

/// Lavapipe runs compute on one thread unless LP_NUM_THREADS is set: give
/// it every core, unless the user chose. Done once, before any instance.
fn set_lavapipe_threads() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if std::env::var_os("LP_NUM_THREADS").is_none() {
            let n = std::thread::available_parallelism().map_or(1, |n| n.get());
            // SAFETY: set once, before the first wgpu instance (the only
            // reader: the Vulkan driver) is created; nothing in this crate
            // reads the variable concurrently.
            unsafe { std::env::set_var("LP_NUM_THREADS", n.to_string()) };
        }
    });
}

fn instance() -> wgpu::Instance {
    set_lavapipe_threads();
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = wgpu::Backends::from_env().unwrap_or(
        wgpu::Backends::VULKAN | wgpu::Backends::GL | wgpu::Backends::METAL | wgpu::Backends::DX12,
    );
    wgpu::Instance::new(desc)
}

/// Every adapter, best first.
fn adapters(inst: &wgpu::Instance) -> Vec<wgpu::Adapter> {
    let mut list = pollster::block_on(inst.enumerate_adapters(wgpu::Backends::all()));
    list.sort_by_key(preference);
    list
}

/// The adapter asked for (case-insensitive substring of its name), else the
/// preferred one. The one place adapters are chosen.
fn select(inst: &wgpu::Instance, name: Option<&str>) -> Result<wgpu::Adapter> {
    let list = adapters(inst);
    if list.is_empty() {
        return Err(Error::NoAdapter(
            "wgpu found no adapter (install a Vulkan driver, e.g. mesa-vulkan-drivers for the lavapipe software GPU)".into(),
        ));
    }
    let Some(name) = name.filter(|n| !n.is_empty()) else {
        return Ok(list.into_iter().next().expect("non-empty"));
    };
    let want = name.to_lowercase();
    let names: Vec<String> = list
        .iter()
        .map(|a| {
            let i = a.get_info();
            format!("\"{}\" ({:?})", i.name, i.backend)
        })
        .collect();
    list.into_iter()
        .find(|a| a.get_info().name.to_lowercase().contains(&want))
        .ok_or_else(|| {
            Error::NoAdapter(format!(
                "no adapter name contains \"{name}\"; available: {}",
                names.join(", ")
            ))
        })
}

/// Every adapter found, best first.
pub fn list_adapters() -> Vec<AdapterSummary> {
    adapters(&instance())
        .iter()
        .map(AdapterSummary::of)
        .collect()
}

/// The adapter `auto` would take: `Some` for a hardware GPU, `None` when
/// only software adapters exist (or the named one is software), an error
/// when there is none at all (or none matches the name).
pub fn auto_adapter(name: Option<&str>) -> Result<Option<AdapterSummary>> {
    let a = AdapterSummary::of(&select(&instance(), name)?);
    Ok(a.is_hardware().then_some(a))
}

/// Sizes the work is cut to (see the module docs). Real ones come from the
/// adapter; tests pass tiny ones to exercise every chunking path.
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChunkLimits {
    /// Largest buffer bound to one shader binding, in bytes.
    pub binding: u64,
    /// Most workgroups dispatched along x.
    pub max_workgroups: u32,
}

/// A run of rows whose free-cell bits live in one buffer.
struct FreePage {
    row0: usize,
    rows: usize,
    buffer: wgpu::Buffer,
}

/// Rows [row0, row0 + rows) processed together; within one free page.
#[derive(Clone, Copy, Debug)]
struct Band {
    row0: usize,
    rows: usize,
    page: usize,
}

/// How one call is cut.
#[derive(Debug)]
struct Plan {
    bands: Vec<Band>,
    /// Landmarks per group, layers per group.
    lg: usize,
    kg: usize,
}

/// Where an output chunk lands in the staging buffers and in the result.
enum Target {
    /// Footprints of landmarks l0.. of a band.
    Fp { band: Band, l0: usize, n: usize },
    /// Counts of layers k0..k0+kn of a band (rows of `words` u32).
    Counts { band: Band, k0: usize, kn: usize },
    /// Sets of layers k0..k0+kn of a band.
    Masks { band: Band, k0: usize, kn: usize },
}

struct Region {
    staging: usize,
    offset: u64,
    size: u64,
    target: Target,
}

/// Staging buffers filled by copies, mapped once after the submission.
struct Readback {
    cap: u64,
    sizes: Vec<u64>,
    regions: Vec<Region>,
}

impl Readback {
    fn add(&mut self, size: u64, target: Target) -> (usize, u64) {
        let size = size.next_multiple_of(8);
        if self.sizes.last().is_none_or(|&s| s + size > self.cap) {
            self.sizes.push(0);
        }
        let staging = self.sizes.len() - 1;
        let offset = self.sizes[staging];
        self.sizes[staging] += size;
        self.regions.push(Region {
            staging,
            offset,
            size,
            target,
        });
        (staging, offset)
    }
}

/// Uniform slots, one per dispatch, at the adapter's dynamic-offset
/// alignment.
struct Uniforms {
    align: u64,
    bytes: Vec<u8>,
}

impl Uniforms {
    fn push<T: Pod>(&mut self, v: &T) -> u32 {
        let off = self.bytes.len() as u64;
        self.bytes.extend_from_slice(bytemuck::bytes_of(v));
        self.bytes.resize((off + self.align) as usize, 0);
        off as u32
    }
}

/// Pipelines and scene buffers on one device.
pub struct GpuEngine {
    adapter: AdapterSummary,
    device: wgpu::Device,
    queue: wgpu::Queue,
    grid: Grid,
    limits: ChunkLimits,
    max_buffer: u64,
    uniform_align: u64,
    vis_layout: wgpu::BindGroupLayout,
    vis_poison: wgpu::ComputePipeline,
    vis_shadow: wgpu::ComputePipeline,
    vis_footprint: wgpu::ComputePipeline,
    vis_probe: wgpu::ComputePipeline,
    lay_layout: wgpu::BindGroupLayout,
    lay_poison: wgpu::ComputePipeline,
    lay_accumulate: wgpu::ComputePipeline,
    free_pages: Vec<FreePage>,
    /// Bound where a binding is unused (e.g. sets when none are asked for).
    dummy: wgpu::Buffer,
    /// Scene-wide uniforms, completed per dispatch.
    vis_base: VisParams,
    /// Messages of errors outside any scope, and of a lost device.
    errors: Arc<Mutex<Vec<String>>>,
}

fn gpu_err(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Gpu(format!("{what}: {e}"))
}

impl GpuEngine {
    /// Opens the adapter (by name substring, else the preferred one) with its
    /// own limits, builds the pipelines and uploads the free cells.
    pub fn new(env: &Env, adapter: Option<&str>) -> Result<GpuEngine> {
        Self::open(env, adapter, None)
    }

    /// [`GpuEngine::new`] with the chunk sizes forced (clamped to the
    /// adapter's); for tests of the chunking.
    #[doc(hidden)]
    pub fn with_chunk_limits(
        env: &Env,
        adapter: Option<&str>,
        limits: ChunkLimits,
    ) -> Result<GpuEngine> {
        Self::open(env, adapter, Some(limits))
    }

    fn open(env: &Env, name: Option<&str>, force: Option<ChunkLimits>) -> Result<GpuEngine> {
        let inst = instance();
        let adapter = select(&inst, name)?;
        let summary = AdapterSummary::of(&adapter);
        let al = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("locspace"),
            required_features: wgpu::Features::empty(),
            required_limits: al.clone(),
            ..Default::default()
        }))
        .map_err(|e| gpu_err(&format!("opening {}", summary.name), e))?;
        let errors = Arc::new(Mutex::new(Vec::new()));
        {
            let errs = errors.clone();
            device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                if let Ok(mut v) = errs.lock() {
                    v.push(e.to_string());
                }
            }));
            let errs = errors.clone();
            device.set_device_lost_callback(move |reason, msg| {
                if let Ok(mut v) = errs.lock() {
                    v.push(format!("device lost ({reason:?}): {msg}"));
                }
            });
        }
        let real = ChunkLimits {
            binding: al
                .max_storage_buffer_binding_size
                .min(al.max_buffer_size)
                .min(u32::MAX as u64)
                / 256
                * 256,
            max_workgroups: al.max_compute_workgroups_per_dimension.max(1),
        };
        let limits = match force {
            Some(f) => ChunkLimits {
                binding: f.binding.min(real.binding) / 4 * 4,
                max_workgroups: f.max_workgroups.clamp(1, real.max_workgroups),
            },
            None => real,
        };
        let scopes = ErrorScopes::push(&device);

        let storage = |binding: u32, read_only: bool| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let uniform = |size: usize| wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: true,
                min_binding_size: wgpu::BufferSize::new(size as u64),
            },
            count: None,
        };
        let vis_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("visibility"),
            entries: &[
                uniform(size_of::<VisParams>()),
                storage(1, true),
                storage(2, true),
                storage(3, true),
                storage(4, false),
                storage(5, false),
                storage(6, false),
            ],
        });
        let lay_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("layers"),
            entries: &[
                uniform(size_of::<LayerParams>()),
                storage(1, true),
                storage(2, false),
                storage(3, false),
                storage(4, false),
            ],
        });
        let pipelines = |src: &str, layout: &wgpu::BindGroupLayout, entries: &[&str]| {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: None,
                source: wgpu::ShaderSource::Wgsl(src.into()),
            });
            let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: &[Some(layout)],
                immediate_size: 0,
            });
            entries
                .iter()
                .map(|e| {
                    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                        label: Some(e),
                        layout: Some(&pl),
                        module: &module,
                        entry_point: Some(e),
                        compilation_options: Default::default(),
                        cache: None,
                    })
                })
                .collect::<Vec<_>>()
        };
        let mut vis = pipelines(
            VISIBILITY_WGSL,
            &vis_layout,
            &["poison", "shadow_spans", "footprint", "atan2_probe"],
        )
        .into_iter();
        let mut lay = pipelines(LAYERS_WGSL, &lay_layout, &["poison", "accumulate"]).into_iter();

        // Free cells as bits, rows padded to whole words, in pages that each
        // fit one binding.
        let g = env.grid;
        let free_words = g.nx.div_ceil(32);
        let row_bytes = free_words as u64 * 4;
        let page_rows = ((limits.binding / row_bytes) as usize).clamp(1, g.ny);
        let mut free_pages = Vec::new();
        let mut row0 = 0;
        while row0 < g.ny {
            let rows = page_rows.min(g.ny - row0);
            let mut bits = vec![0u32; rows * free_words];
            for i in 0..rows {
                for j in 0..g.nx {
                    if env.free[(row0 + i) * g.nx + j] != 0 {
                        bits[i * free_words + j / 32] |= 1 << (j % 32);
                    }
                }
            }
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("free cells"),
                contents: bytemuck::cast_slice(&bits),
                usage: wgpu::BufferUsages::STORAGE,
            });
            free_pages.push(FreePage { row0, rows, buffer });
            row0 += rows;
        }
        let dummy = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("unused binding"),
            size: 256,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let m = Margins::gpu(&g);
        let vis_base = VisParams {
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
            half_fov: (env.fov_eff * 0.5) as f32,
            ..Default::default()
        };
        scopes.pop("setting up the GPU pipelines")?;
        let engine = GpuEngine {
            adapter: summary,
            grid: g,
            limits,
            max_buffer: al.max_buffer_size,
            uniform_align: al.min_uniform_buffer_offset_alignment.max(256) as u64,
            vis_layout,
            vis_poison: vis.next().expect("pipeline"),
            vis_shadow: vis.next().expect("pipeline"),
            vis_footprint: vis.next().expect("pipeline"),
            vis_probe: vis.next().expect("pipeline"),
            lay_layout,
            lay_poison: lay.next().expect("pipeline"),
            lay_accumulate: lay.next().expect("pipeline"),
            free_pages,
            dummy,
            vis_base,
            errors,
            device,
            queue,
        };
        engine.check_errors("setting up the GPU pipelines")?;
        Ok(engine)
    }

    pub fn adapter(&self) -> &AdapterSummary {
        &self.adapter
    }

    /// Footprints of landmarks, computed by `shaders/visibility.wgsl`.
    pub fn footprints(&self, env: &Env, lms: &[LandmarkGeom]) -> Result<Vec<Vec<u32>>> {
        self.check_env(env)?;
        if lms.is_empty() {
            return Ok(Vec::new());
        }
        Ok(self.run(env, Input::Landmarks(lms), None)?.0)
    }

    /// Layers from footprints, computed by `shaders/layers.wgsl`.
    pub fn layers(&self, env: &Env, fps: &[&[u32]], with_masks: bool) -> Result<Layers> {
        self.check_env(env)?;
        let cells = self.grid.cells();
        if let Some(b) = fps.iter().position(|f| f.len() != cells) {
            return Err(Error::Usage(format!(
                "footprint {b} has {} words, the grid has {cells} cells",
                fps[b].len()
            )));
        }
        if fps.is_empty() {
            return Ok(crate::layers::accumulate(&self.grid, fps, with_masks));
        }
        let (_, layers) = self.run(env, Input::Footprints(fps), Some(with_masks))?;
        Ok(layers.expect("layers asked for"))
    }

    /// Footprints and layers in one submission: the footprints stay on the
    /// device between the two shaders and are read back once.
    pub fn footprints_and_layers(
        &self,
        env: &Env,
        lms: &[LandmarkGeom],
        with_masks: bool,
    ) -> Result<(Vec<Vec<u32>>, Layers)> {
        self.check_env(env)?;
        if lms.is_empty() {
            return Ok((
                Vec::new(),
                crate::layers::accumulate(&self.grid, &[], with_masks),
            ));
        }
        let (fps, layers) = self.run(env, Input::Landmarks(lms), Some(with_masks))?;
        Ok((fps, layers.expect("layers asked for")))
    }

    fn check_env(&self, env: &Env) -> Result<()> {
        if env.grid != self.grid {
            return Err(Error::Usage(
                "the GPU engine was built for another grid; make a new one for this scene".into(),
            ));
        }
        Ok(())
    }

    fn check_errors(&self, what: &str) -> Result<()> {
        let mut v = self
            .errors
            .lock()
            .map_err(|_| gpu_err(what, "poisoned lock"))?;
        if v.is_empty() {
            return Ok(());
        }
        let msg = v.join("; ");
        v.clear();
        Err(gpu_err(what, msg))
    }

    /// How a call on `n_lms` landmarks is cut (module docs, Chunking).
    fn plan(&self, n_lms: usize, with_masks: bool) -> Plan {
        let g = &self.grid;
        let b = self.limits.binding;
        let (nx, ny) = (g.nx as u64, g.ny as u64);
        // One landmark's difference array and one layer of sets per binding;
        // all footprints of a band within four bindings.
        let r = (b / ((nx + 1) * 8))
            .min(4 * b / (n_lms.max(1) as u64 * nx * 4))
            .clamp(1, ny) as usize;
        let mut bands = Vec::new();
        for (p, page) in self.free_pages.iter().enumerate() {
            let mut row0 = page.row0;
            while row0 < page.row0 + page.rows {
                let rows = r.min(page.row0 + page.rows - row0);
                bands.push(Band {
                    row0,
                    rows,
                    page: p,
                });
                row0 += rows;
            }
        }
        let r = r as u64;
        let lg = (b / (r * (nx + 1) * 4)).clamp(1, n_lms.max(1) as u64) as usize;
        let per_layer = if with_masks {
            r * nx * 8
        } else {
            r * nx.div_ceil(4) * 4
        };
        let kg = (b / per_layer).clamp(1, g.layers as u64) as usize;
        Plan { bands, lg, kg }
    }

    fn groups(n: usize, size: usize) -> impl Iterator<Item = (usize, usize)> {
        (0..n.div_ceil(size)).map(move |g| (g * size, size.min(n - g * size)))
    }

    fn workgroups(&self, invocations: u64) -> u32 {
        invocations
            .div_ceil(WG as u64)
            .clamp(1, self.limits.max_workgroups as u64) as u32
    }

    fn storage_buffer(&self, label: &str, size: u64, extra: wgpu::BufferUsages) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size.max(16).next_multiple_of(4),
            usage: wgpu::BufferUsages::STORAGE | extra,
            mapped_at_creation: false,
        })
    }

    /// Records the whole call in one command buffer, submits it once, maps
    /// the outputs and unpacks them.
    fn run(
        &self,
        env: &Env,
        input: Input,
        layers: Option<bool>,
    ) -> Result<(Vec<Vec<u32>>, Option<Layers>)> {
        let g = self.grid;
        let (nx, ny, t) = (g.nx, g.ny, g.layers);
        let n_lms = match input {
            Input::Landmarks(l) => l.len(),
            Input::Footprints(f) => f.len(),
        };
        let with_masks = layers.is_some_and(|m| m && n_lms <= 64);
        let plan = self.plan(n_lms, with_masks);
        let words = nx.div_ceil(4);
        let edges = &env.edges;
        let n_edges = edges.len();

        let scopes = ErrorScopes::push(&self.device);
        let mut uniforms = Uniforms {
            align: self.uniform_align,
            bytes: Vec::new(),
        };
        let mut readback = Readback {
            cap: self.max_buffer.min((256u64 << 20).max(self.limits.binding)),
            sizes: Vec::new(),
            regions: Vec::new(),
        };
        let copy = wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST;
        let status = self.storage_buffer("status", STATUS_WORDS * 4, copy);
        let max_rows = plan.bands.iter().map(|b| b.rows).max().unwrap_or(1) as u64;
        let lgroups: Vec<(usize, usize)> = Self::groups(n_lms, plan.lg).collect();

        // Per landmark group: landmarks and edges in its frame (visibility),
        // or nothing (footprints come from the caller).
        let mut lm_bufs = Vec::new();
        if let Input::Landmarks(lms) = input {
            for &(l0, n) in &lgroups {
                let gl: Vec<GpuLandmark> = lms[l0..l0 + n].iter().map(GpuLandmark::new).collect();
                let mut ev: Vec<[f32; 4]> = Vec::with_capacity(n * n_edges);
                for lm in &lms[l0..l0 + n] {
                    for e in edges {
                        let p = (e.a - lm.pos) / g.h;
                        let q = (e.b - lm.pos) / g.h;
                        ev.push([p.x as f32, p.y as f32, q.x as f32, q.y as f32]);
                    }
                }
                let init = |label, contents: &[u8]| {
                    self.device
                        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                            label: Some(label),
                            contents,
                            usage: wgpu::BufferUsages::STORAGE,
                        })
                };
                lm_bufs.push((
                    init("landmarks", bytemuck::cast_slice(&gl)),
                    init("edges", bytemuck::cast_slice(&ev)),
                ));
            }
        }
        let diff = match input {
            Input::Landmarks(_) => Some(self.storage_buffer(
                "difference arrays",
                plan.lg as u64 * max_rows * (nx as u64 + 1) * 4,
                copy,
            )),
            Input::Footprints(_) => None,
        };
        // Footprint buffers: one per landmark group, reused by every band
        // (visibility), or one per (band, group) filled by the upload.
        let fp_size = |n: usize, rows: usize| (n * rows * nx * 4) as u64;
        let mut fp_bufs: Vec<wgpu::Buffer> = Vec::new();
        match input {
            Input::Landmarks(_) => {
                for &(_, n) in &lgroups {
                    fp_bufs.push(self.storage_buffer(
                        "footprints",
                        fp_size(n, max_rows as usize),
                        copy,
                    ));
                }
            }
            Input::Footprints(fps) => {
                for band in &plan.bands {
                    for &(l0, n) in &lgroups {
                        let mut data = Vec::with_capacity(n * band.rows * nx);
                        for f in &fps[l0..l0 + n] {
                            data.extend_from_slice(
                                &f[band.row0 * nx..(band.row0 + band.rows) * nx],
                            );
                        }
                        fp_bufs.push(self.device.create_buffer_init(
                            &wgpu::util::BufferInitDescriptor {
                                label: Some("footprints"),
                                contents: bytemuck::cast_slice(&data),
                                usage: wgpu::BufferUsages::STORAGE,
                            },
                        ));
                    }
                }
            }
        }
        let (counts_buf, masks_buf) = if layers.is_some() {
            let kg = plan.kg as u64;
            let c = self.storage_buffer("counts", kg * max_rows * words as u64 * 4, copy);
            let m = with_masks
                .then(|| self.storage_buffer("sets", kg * max_rows * nx as u64 * 8, copy));
            (Some(c), m)
        } else {
            (None, None)
        };

        // Record the dispatches; uniform slots are written once at the end.
        enum Step<'a> {
            Dispatch {
                pipeline: &'a wgpu::ComputePipeline,
                bind: usize,
                slot: u32,
                groups: u32,
            },
            Clear(&'a wgpu::Buffer, u64),
            Copy(&'a wgpu::Buffer, usize, u64, u64),
        }
        let mut steps: Vec<Step> = Vec::new();
        let mut binds: Vec<(bool, Vec<&wgpu::Buffer>)> = Vec::new(); // (is_vis, buffers 1..)
        let (mut want_fp_rows, mut want_layer_words) = (0u64, 0u64);
        let mut fps_out: Vec<Vec<u32>> = match input {
            Input::Landmarks(_) => vec![vec![0u32; g.cells()]; n_lms],
            Input::Footprints(_) => Vec::new(),
        };
        steps.push(Step::Clear(&status, STATUS_WORDS * 4));
        for (bi, band) in plan.bands.iter().enumerate() {
            let page = &self.free_pages[band.page];
            if let (Input::Landmarks(_), Some(diff)) = (input, &diff) {
                for (gi, &(l0, n)) in lgroups.iter().enumerate() {
                    let p = VisParams {
                        row0: band.row0 as u32,
                        rows: band.rows as u32,
                        n_lms: n as u32,
                        n_edges: n_edges as u32,
                        free_row0: page.row0 as u32,
                        ..self.vis_base
                    };
                    let slot = uniforms.push(&p);
                    binds.push((
                        true,
                        vec![
                            &lm_bufs[gi].0,
                            &lm_bufs[gi].1,
                            &page.buffer,
                            diff,
                            &fp_bufs[gi],
                            &status,
                        ],
                    ));
                    let bind = binds.len() - 1;
                    let cells = (n * band.rows * nx) as u64;
                    steps.push(Step::Clear(diff, (n * band.rows * (nx + 1) * 4) as u64));
                    for (pipeline, inv) in [
                        (&self.vis_poison, cells),
                        (&self.vis_shadow, (n * n_edges) as u64),
                        (&self.vis_footprint, (n * band.rows) as u64),
                    ] {
                        steps.push(Step::Dispatch {
                            pipeline,
                            bind,
                            slot,
                            groups: self.workgroups(inv),
                        });
                    }
                    want_fp_rows += (n * band.rows) as u64;
                    let size = fp_size(n, band.rows);
                    let (s, off) = readback.add(size, Target::Fp { band: *band, l0, n });
                    steps.push(Step::Copy(&fp_bufs[gi], s, off, size));
                }
            }
            let Some(counts_buf) = &counts_buf else {
                continue;
            };
            let masks = masks_buf.as_ref().unwrap_or(&self.dummy);
            let fp_of = |gi: usize| match input {
                Input::Landmarks(_) => &fp_bufs[gi],
                Input::Footprints(_) => &fp_bufs[bi * lgroups.len() + gi],
            };
            let first_bind = binds.len();
            for gi in 0..lgroups.len() {
                binds.push((false, vec![fp_of(gi), counts_buf, masks, &status]));
            }
            for (k0, kn) in Self::groups(t, plan.kg) {
                let vox_words = (kn * band.rows * words) as u64;
                for (gi, &(l0, n)) in lgroups.iter().enumerate() {
                    let p = LayerParams {
                        nx: nx as u32,
                        words: words as u32,
                        rows: band.rows as u32,
                        n_lms: n as u32,
                        lm_base: l0 as u32,
                        k0: k0 as u32,
                        kn: kn as u32,
                        layers: t as u32,
                        accumulate: (gi > 0) as u32,
                        with_masks: with_masks as u32,
                        ..Default::default()
                    };
                    let slot = uniforms.push(&p);
                    if gi == 0 {
                        let vox = (kn * band.rows * nx) as u64;
                        steps.push(Step::Dispatch {
                            pipeline: &self.lay_poison,
                            bind: first_bind,
                            slot,
                            groups: self.workgroups(vox_words.max(vox)),
                        });
                    }
                    steps.push(Step::Dispatch {
                        pipeline: &self.lay_accumulate,
                        bind: first_bind + gi,
                        slot,
                        groups: self.workgroups(vox_words),
                    });
                    want_layer_words += vox_words;
                }
                let size = vox_words * 4;
                let (s, off) = readback.add(
                    size,
                    Target::Counts {
                        band: *band,
                        k0,
                        kn,
                    },
                );
                steps.push(Step::Copy(counts_buf, s, off, size));
                if let Some(mb) = &masks_buf {
                    let size = (kn * band.rows * nx * 8) as u64;
                    let (s, off) = readback.add(
                        size,
                        Target::Masks {
                            band: *band,
                            k0,
                            kn,
                        },
                    );
                    steps.push(Step::Copy(mb, s, off, size));
                }
            }
        }

        let uniform_buf = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("uniforms"),
                contents: &uniforms.bytes,
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let bind_groups: Vec<wgpu::BindGroup> = binds
            .iter()
            .map(|(is_vis, bufs)| {
                let (layout, size) = if *is_vis {
                    (&self.vis_layout, size_of::<VisParams>())
                } else {
                    (&self.lay_layout, size_of::<LayerParams>())
                };
                let mut entries = vec![wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &uniform_buf,
                        offset: 0,
                        size: wgpu::BufferSize::new(size as u64),
                    }),
                }];
                for (i, b) in bufs.iter().enumerate() {
                    entries.push(wgpu::BindGroupEntry {
                        binding: i as u32 + 1,
                        resource: b.as_entire_binding(),
                    });
                }
                self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: None,
                    layout,
                    entries: &entries,
                })
            })
            .collect();
        let staging: Vec<wgpu::Buffer> = readback
            .sizes
            .iter()
            .map(|&size| {
                self.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("readback"),
                    size,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            })
            .collect();
        let status_read = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("status readback"),
            size: STATUS_WORDS * 4,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });

        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        let mut i = 0;
        while i < steps.len() {
            match &steps[i] {
                Step::Clear(b, size) => {
                    enc.clear_buffer(b, 0, Some(*size));
                    i += 1;
                }
                Step::Copy(src, s, off, size) => {
                    enc.copy_buffer_to_buffer(src, 0, &staging[*s], *off, *size);
                    i += 1;
                }
                Step::Dispatch { .. } => {
                    // Consecutive dispatches share one pass; wgpu orders
                    // their storage accesses.
                    let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: None,
                        timestamp_writes: None,
                    });
                    while let Some(Step::Dispatch {
                        pipeline,
                        bind,
                        slot,
                        groups,
                    }) = steps.get(i)
                    {
                        pass.set_pipeline(pipeline);
                        pass.set_bind_group(0, &bind_groups[*bind], &[*slot]);
                        pass.dispatch_workgroups(*groups, 1, 1);
                        i += 1;
                    }
                }
            }
        }
        enc.copy_buffer_to_buffer(&status, 0, &status_read, 0, STATUS_WORDS * 4);
        self.queue.submit([enc.finish()]);
        let mapped = self.map_all(staging.iter().chain([&status_read]))?;
        scopes.pop("computing on the GPU")?;
        self.check_errors("computing on the GPU")?;
        drop(mapped);

        // Status: no overflow, and every invocation ran.
        let st: Vec<u32> = {
            let view = status_read
                .slice(..)
                .get_mapped_range()
                .map_err(|e| gpu_err("reading the status word", e))?;
            bytemuck::pod_collect_to_vec(&view)
        };
        if st[0] != 0 {
            let mut what = Vec::new();
            if st[0] & STATUS_POLY_OVERFLOW != 0 {
                what.push("a shadow polygon had more vertices than the shader holds");
            }
            if st[0] & STATUS_DIFF_OUT_OF_RANGE != 0 {
                what.push("a shadow span fell outside its difference array");
            }
            if st[0] & STATUS_MASK_BIT_OUT_OF_RANGE != 0 {
                what.push("a landmark set bit beyond 64 was asked for");
            }
            return Err(Error::Gpu(format!(
                "the shaders reported overflow (status {:#x}: {})",
                st[0],
                what.join("; ")
            )));
        }
        if st[1] as u64 != want_fp_rows || st[2] as u64 != want_layer_words {
            return Err(Error::Gpu(format!(
                "the shaders completed {} footprint rows and {} layer words of {want_fp_rows} and {want_layer_words} dispatched",
                st[1], st[2]
            )));
        }

        // Unpack into the CPU layouts, checking that no poison is left.
        let mut layers_out = layers.map(|_| Layers {
            grid: g,
            counts: vec![0u8; g.voxels()],
            masks: with_masks.then(|| vec![0u64; g.voxels()]),
        });
        let check_counts_poison = n_lms < 255;
        let check_masks_poison = n_lms < 64;
        let poisoned = |what: &str| {
            Error::Gpu(format!(
                "{what} still holds the poison value after the GPU ran: a dispatch did not cover its output"
            ))
        };
        for r in &readback.regions {
            let view = staging[r.staging]
                .slice(r.offset..r.offset + r.size)
                .get_mapped_range()
                .map_err(|e| gpu_err("reading back", e))?;
            match r.target {
                Target::Fp { band, l0, n } => {
                    let w: &[u32] = bytemuck::cast_slice(&view[..n * band.rows * nx * 4]);
                    for b in 0..n {
                        let src = &w[b * band.rows * nx..(b + 1) * band.rows * nx];
                        let bad = |x: u32| {
                            x == POISON
                                || (x != 0
                                    && ((x & 0xffff) as usize > t || (x >> 16) as usize >= t))
                        };
                        if src.iter().any(|&x| bad(x)) {
                            return Err(poisoned("a footprint"));
                        }
                        fps_out[l0 + b][band.row0 * nx..(band.row0 + band.rows) * nx]
                            .copy_from_slice(src);
                    }
                }
                Target::Counts { band, k0, kn } => {
                    let w: &[u32] = bytemuck::cast_slice(&view[..kn * band.rows * words * 4]);
                    if check_counts_poison && w.contains(&POISON) {
                        return Err(poisoned("a voxel count"));
                    }
                    let bytes: &[u8] = bytemuck::cast_slice(w);
                    let out = &mut layers_out.as_mut().expect("layers").counts;
                    for kl in 0..kn {
                        for i in 0..band.rows {
                            let src = &bytes[(kl * band.rows + i) * words * 4..][..nx];
                            let dst = ((k0 + kl) * ny + band.row0 + i) * nx;
                            out[dst..dst + nx].copy_from_slice(src);
                        }
                    }
                }
                Target::Masks { band, k0, kn } => {
                    let w: &[u32] = bytemuck::cast_slice(&view[..kn * band.rows * nx * 8]);
                    let out = layers_out
                        .as_mut()
                        .and_then(|l| l.masks.as_mut())
                        .expect("masks");
                    for kl in 0..kn {
                        for i in 0..band.rows {
                            let src = &w[(kl * band.rows + i) * nx * 2..][..nx * 2];
                            let dst = ((k0 + kl) * ny + band.row0 + i) * nx;
                            for (d, s) in out[dst..dst + nx].iter_mut().zip(src.chunks_exact(2)) {
                                *d = s[0] as u64 | (s[1] as u64) << 32;
                            }
                        }
                    }
                    if check_masks_poison {
                        let k_range = k0 * ny * nx..(k0 + kn) * ny * nx;
                        let rows = (band.row0 * nx)..((band.row0 + band.rows) * nx);
                        for k in k_range.step_by(ny * nx) {
                            if out[k + rows.start..k + rows.end].contains(&u64::MAX) {
                                return Err(poisoned("a voxel's landmark set"));
                            }
                        }
                    }
                }
            }
        }
        Ok((fps_out, layers_out))
    }

    /// Maps every buffer for reading and waits for the device.
    fn map_all<'a>(
        &self,
        bufs: impl Iterator<Item = &'a wgpu::Buffer>,
    ) -> Result<Vec<&'a wgpu::Buffer>> {
        let results: Arc<Mutex<Vec<Result<(), String>>>> = Arc::new(Mutex::new(Vec::new()));
        let bufs: Vec<&wgpu::Buffer> = bufs.collect();
        for b in &bufs {
            let r = results.clone();
            b.slice(..).map_async(wgpu::MapMode::Read, move |res| {
                if let Ok(mut v) = r.lock() {
                    v.push(res.map_err(|e| e.to_string()));
                }
            });
        }
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| gpu_err("waiting for the GPU", e))?;
        let v = results
            .lock()
            .map_err(|_| gpu_err("mapping", "poisoned lock"))?;
        if v.len() != bufs.len() {
            return Err(Error::Gpu(format!(
                "only {} of {} readback buffers were mapped after the GPU finished",
                v.len(),
                bufs.len()
            )));
        }
        if let Some(Err(e)) = v.iter().find(|r| r.is_err()) {
            return Err(gpu_err("mapping the results", e));
        }
        Ok(bufs)
    }

    /// `atan2p` of `shaders/visibility.wgsl` on the device, for the test of
    /// its error bound: `(y, x)` pairs in, angles out.
    #[doc(hidden)]
    pub fn atan2_probe(&self, points: &[(f32, f32)]) -> Result<Vec<f32>> {
        let n = points.len();
        if n == 0 {
            return Ok(Vec::new());
        }
        let scopes = ErrorScopes::push(&self.device);
        let ev: Vec<[f32; 4]> = points.iter().map(|&(y, x)| [y, x, 0.0, 0.0]).collect();
        let p = VisParams {
            n_edges: n as u32,
            ..self.vis_base
        };
        let mut uniforms = Uniforms {
            align: self.uniform_align,
            bytes: Vec::new(),
        };
        uniforms.push(&p);
        let init = |contents: &[u8], usage| {
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("probe"),
                    contents,
                    usage,
                })
        };
        let ubuf = init(&uniforms.bytes, wgpu::BufferUsages::UNIFORM);
        let ebuf = init(bytemuck::cast_slice(&ev), wgpu::BufferUsages::STORAGE);
        let size = (n * 4) as u64;
        let out = self.storage_buffer("probe out", size, wgpu::BufferUsages::COPY_SRC);
        let status = self.storage_buffer("status", STATUS_WORDS * 4, wgpu::BufferUsages::empty());
        let read = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("probe readback"),
            size: size.next_multiple_of(8),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &ubuf,
                offset: 0,
                size: wgpu::BufferSize::new(size_of::<VisParams>() as u64),
            }),
        }];
        let scratch = self.storage_buffer("probe scratch", 256, wgpu::BufferUsages::empty());
        for (i, b) in [&self.dummy, &ebuf, &self.dummy, &scratch, &out, &status]
            .into_iter()
            .enumerate()
        {
            entries.push(wgpu::BindGroupEntry {
                binding: i as u32 + 1,
                resource: b.as_entire_binding(),
            });
        }
        let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &self.vis_layout,
            entries: &entries,
        });
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: None,
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.vis_probe);
            pass.set_bind_group(0, &bind, &[0]);
            pass.dispatch_workgroups(self.workgroups(n as u64), 1, 1);
        }
        enc.copy_buffer_to_buffer(&out, 0, &read, 0, size);
        self.queue.submit([enc.finish()]);
        self.map_all([&read].into_iter())?;
        scopes.pop("atan2 probe")?;
        self.check_errors("atan2 probe")?;
        let view = read
            .slice(..)
            .get_mapped_range()
            .map_err(|e| gpu_err("reading back", e))?;
        Ok(bytemuck::cast_slice::<u8, f32>(&view)[..n].to_vec())
    }
}

/// What a call starts from.
#[derive(Clone, Copy)]
enum Input<'a> {
    Landmarks(&'a [LandmarkGeom]),
    Footprints(&'a [&'a [u32]]),
}

/// Validation, out-of-memory and internal error scopes around one call.
struct ErrorScopes {
    guards: Vec<wgpu::ErrorScopeGuard>,
}

impl ErrorScopes {
    fn push(device: &wgpu::Device) -> ErrorScopes {
        ErrorScopes {
            guards: vec![
                device.push_error_scope(wgpu::ErrorFilter::Validation),
                device.push_error_scope(wgpu::ErrorFilter::OutOfMemory),
                device.push_error_scope(wgpu::ErrorFilter::Internal),
            ],
        }
    }

    fn pop(mut self, what: &str) -> Result<()> {
        let mut errs = Vec::new();
        while let Some(g) = self.guards.pop() {
            if let Some(e) = pollster::block_on(g.pop()) {
                errs.push(e.to_string());
            }
        }
        if errs.is_empty() {
            Ok(())
        } else {
            Err(gpu_err(what, errs.join("; ")))
        }
    }
}

/// The f32 arithmetic of `atan2p` in `shaders/visibility.wgsl`, replicated
/// on the CPU (same constants, same order) so that its error bound is
/// checked on every machine, adapter or not.
#[doc(hidden)]
#[allow(clippy::excessive_precision)]
pub fn atan2p_f32(y: f32, x: f32) -> f32 {
    fn kernel(x: f32) -> f32 {
        let z = x * x;
        (((8.05374449538e-2_f32 * z - 1.38776856032e-1) * z + 1.99777106478e-1) * z
            - 3.33329491539e-1)
            * z
            * x
            + x
    }
    let (ax, ay) = (x.abs(), y.abs());
    let mx = ax.max(ay);
    if mx == 0.0 {
        return 0.0;
    }
    let t = ax.min(ay) / mx;
    let mut a = if t > 0.41421356237 {
        std::f32::consts::FRAC_PI_4 + kernel((t - 1.0) / (t + 1.0))
    } else {
        kernel(t)
    };
    if ay > ax {
        a = std::f32::consts::FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = std::f32::consts::PI - a;
    }
    if y < 0.0 {
        a = -a;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::offset_of;

    /// The Rust structs match the WGSL layouts (uniform and storage rules:
    /// 4-byte scalars, vec2 aligned to 8, sizes rounded to 16 for uniforms).
    #[test]
    fn shared_struct_layouts_match_the_shaders() {
        assert_eq!(size_of::<VisParams>(), 80);
        assert_eq!(offset_of!(VisParams, free_row0), 32);
        assert_eq!(offset_of!(VisParams, has_range), 36);
        assert_eq!(offset_of!(VisParams, delta), 48);
        assert_eq!(offset_of!(VisParams, half_fov), 64);
        assert_eq!(size_of::<GpuLandmark>(), 48);
        assert_eq!(offset_of!(GpuLandmark, frac_hi), 8);
        assert_eq!(offset_of!(GpuLandmark, frac_lo), 16);
        assert_eq!(offset_of!(GpuLandmark, cone_start), 24);
        assert_eq!(offset_of!(GpuLandmark, has_cone), 32);
        assert_eq!(offset_of!(GpuLandmark, excluded1), 40);
        assert_eq!(size_of::<LayerParams>(), 48);
        assert_eq!(offset_of!(LayerParams, k0), 20);
        assert_eq!(offset_of!(LayerParams, with_masks), 36);
    }

    /// The same layouts as naga computes them from the WGSL source.
    #[test]
    fn naga_agrees_on_the_layouts() {
        fn layout_of(src: &str, name: &str) -> (u32, Vec<(String, u32)>) {
            let module = naga::front::wgsl::parse_str(src).unwrap();
            let mut layouter = naga::proc::Layouter::default();
            layouter.update(module.to_ctx()).unwrap();
            for (h, ty) in module.types.iter() {
                if ty.name.as_deref() == Some(name)
                    && let naga::TypeInner::Struct { members, span } = &ty.inner
                {
                    let m = members
                        .iter()
                        .map(|m| (m.name.clone().unwrap(), m.offset))
                        .collect();
                    assert_eq!(layouter[h].size, *span);
                    return (*span, m);
                }
            }
            panic!("no struct {name}");
        }
        let (size, members) = layout_of(VISIBILITY_WGSL, "VisParams");
        assert_eq!(size as usize, size_of::<VisParams>());
        let rust = [
            ("nx", offset_of!(VisParams, nx)),
            ("row0", offset_of!(VisParams, row0)),
            ("free_row0", offset_of!(VisParams, free_row0)),
            ("has_range", offset_of!(VisParams, has_range)),
            ("delta", offset_of!(VisParams, delta)),
            ("angle", offset_of!(VisParams, angle)),
            ("range2", offset_of!(VisParams, range2)),
            ("step", offset_of!(VisParams, step)),
            ("half_fov", offset_of!(VisParams, half_fov)),
        ];
        for (name, off) in rust {
            let m = members.iter().find(|m| m.0 == name).unwrap();
            assert_eq!(m.1 as usize, off, "VisParams.{name}");
        }
        let (size, members) = layout_of(VISIBILITY_WGSL, "Landmark");
        assert_eq!(size as usize, size_of::<GpuLandmark>());
        let rust = [
            ("cell_int", offset_of!(GpuLandmark, cell_int)),
            ("frac_hi", offset_of!(GpuLandmark, frac_hi)),
            ("frac_lo", offset_of!(GpuLandmark, frac_lo)),
            ("cone_start", offset_of!(GpuLandmark, cone_start)),
            ("cone_width", offset_of!(GpuLandmark, cone_width)),
            ("has_cone", offset_of!(GpuLandmark, has_cone)),
            ("excluded0", offset_of!(GpuLandmark, excluded0)),
            ("excluded1", offset_of!(GpuLandmark, excluded1)),
        ];
        for (name, off) in rust {
            let m = members.iter().find(|m| m.0 == name).unwrap();
            assert_eq!(m.1 as usize, off, "Landmark.{name}");
        }
        let (size, members) = layout_of(LAYERS_WGSL, "LayerParams");
        assert_eq!(size as usize, size_of::<LayerParams>());
        let rust = [
            ("nx", offset_of!(LayerParams, nx)),
            ("words", offset_of!(LayerParams, words)),
            ("lm_base", offset_of!(LayerParams, lm_base)),
            ("k0", offset_of!(LayerParams, k0)),
            ("kn", offset_of!(LayerParams, kn)),
            ("accumulate", offset_of!(LayerParams, accumulate)),
            ("with_masks", offset_of!(LayerParams, with_masks)),
        ];
        for (name, off) in rust {
            let m = members.iter().find(|m| m.0 == name).unwrap();
            assert_eq!(m.1 as usize, off, "LayerParams.{name}");
        }
    }

    /// The polynomial atan2 is within 1e-6 rad of f64's everywhere (dense
    /// sweep of directions and magnitudes, f32 arithmetic as in the shader).
    #[test]
    fn polynomial_atan2_error_below_1e6() {
        let mut worst = 0.0f64;
        for k in 0..200_000 {
            let a = k as f64 / 200_000.0 * std::f64::consts::TAU - std::f64::consts::PI;
            for r in [1e-4, 0.37, 1.0, 513.0, 7.1e4] {
                let (y, x) = ((r * a.sin()) as f32, (r * a.cos()) as f32);
                let exact = (y as f64).atan2(x as f64);
                let got = atan2p_f32(y, x) as f64;
                let mut d = (got - exact).abs();
                if d > std::f64::consts::PI {
                    d = std::f64::consts::TAU - d;
                }
                worst = worst.max(d);
            }
        }
        assert!(worst < 1e-6, "worst error {worst:e} rad");
        assert!(
            worst > 0.0,
            "a sweep that finds no error at all checks nothing"
        );
    }

    #[test]
    fn shader_constants_match_the_replica() {
        for c in [
            "8.05374449538e-2",
            "1.38776856032e-1",
            "1.99777106478e-1",
            "3.33329491539e-1",
            "0.41421356237",
        ] {
            assert!(VISIBILITY_WGSL.contains(c), "visibility.wgsl lacks {c}");
        }
    }
}
