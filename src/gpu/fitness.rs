//! The fitness of a batch of children on the device: each child's counts
//! derived from its base's (`shaders/fitness.wgsl`, the twin of
//! [`crate::layers::derive_counts`]), then its components counted by the
//! passes of `shaders/components.wgsl`, every child of the batch in one
//! command buffer and one submission, three words per child read back. The
//! counts stay on the device ([`DeviceCounts`]), so that a kept child is the
//! base of the next generation without a round trip. Owns the derive
//! pipeline, the batch's recording and the spare counts buffers; never
//! decides when the GPU is used nor what a child is (the evaluator's call).

use super::GpuEngine;
use super::components::{ComponentCounts, ComponentParams, ComponentPipelines};
use super::context::{ErrorScopes, GpuContext, gpu_err, map_read};
use super::pipelines::{Module, bind_layout, storage, whole_uniform};
use super::pool::Lease;
use crate::error::{Error, Result};
use crate::grid::Grid;
use bytemuck::{Pod, Zeroable};
use std::collections::HashMap;
use std::sync::Mutex;

/// The shader's source.
pub const FITNESS_WGSL: &str = include_str!("../../shaders/fitness.wgsl");

/// Uniforms of `derive` in `fitness.wgsl` (keep in sync with `DeriveParams`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct DeriveParams {
    pub cells: u32,
    pub layers: u32,
    pub voxels: u32,
    pub words: u32,
    pub first: u32,
    pub count: u32,
    pub _pad0: u32,
    pub _pad1: u32,
}

/// The counts of one candidate in a device buffer (four u8 a word, layout
/// (T, ny, nx), zero padding), of the engine that made it. Never written
/// after it is made.
#[derive(Debug)]
pub struct DeviceCounts {
    buffer: wgpu::Buffer,
    device: wgpu::Device,
    queue: wgpu::Queue,
    /// (nx, ny, layers) of the grid.
    shape: (usize, usize, usize),
}

impl DeviceCounts {
    /// Voxels held.
    pub fn voxels(&self) -> usize {
        self.shape.0 * self.shape.1 * self.shape.2
    }

    /// The counts, copied back to the host (for tests and for a caller that
    /// needs them on the CPU: one round trip, wait included).
    pub fn read(&self) -> Result<Vec<u8>> {
        let what = "reading counts back from the GPU";
        let size = self.buffer.size();
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("counts readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = (self.device).create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(&self.buffer, 0, &staging, 0, size);
        self.queue.submit([enc.finish()]);
        map_read(&self.device, &[&staging])?;
        let out = {
            let view = (staging.slice(..).get_mapped_range()).map_err(|e| gpu_err(what, e))?;
            view[..self.voxels()].to_vec()
        };
        staging.unmap();
        Ok(out)
    }
}

/// One child to score: its base's counts with the footprints of the
/// landmarks that left (`removed`) taken away and of those that came
/// (`added`) put in, one word per cell and sensor each (a footprint may
/// appear in both, and several times). The same counts as [`crate::layers::derive_counts`]
/// with `removed` at -1 and `added` at +1.
pub struct ChildJob<'a> {
    pub base: &'a DeviceCounts,
    pub removed: Vec<&'a [u32]>,
    pub added: Vec<&'a [u32]>,
}

/// The derive pipeline, its layout, and the counts buffers handed back.
pub(super) struct FitnessPipelines {
    layout: wgpu::BindGroupLayout,
    derive: wgpu::ComputePipeline,
    spare: Mutex<Vec<wgpu::Buffer>>,
}

/// Most spare counts buffers kept, and their bytes in all.
const SPARE_BUFFERS: usize = 256;
const SPARE_BYTES: u64 = 256 << 20;

impl FitnessPipelines {
    fn new(device: &wgpu::Device) -> FitnessPipelines {
        let layout = bind_layout(
            device,
            "fitness",
            &[
                whole_uniform(),
                storage(1, true),
                storage(2, false),
                storage(3, true),
                storage(4, true),
            ],
        );
        let derive = Module::new(device, FITNESS_WGSL, &layout).pipeline("derive");
        FitnessPipelines {
            layout,
            derive,
            spare: Mutex::new(Vec::new()),
        }
    }
}

/// Children whose distinct footprints share one buffer (one binding).
struct Group {
    footprints: Vec<u32>,
    children: std::ops::Range<usize>,
}

/// How a batch is laid out: footprint groups, and per child the range of
/// its change words (footprint index in its group << 1, | 1 when it left).
struct Batch {
    groups: Vec<Group>,
    changes: Vec<u32>,
    spans: Vec<(u32, u32)>,
}

/// Bytes of a counts buffer of `voxels` voxels (whole words, never empty).
fn counts_bytes(voxels: usize) -> u64 {
    (voxels.div_ceil(4) as u64 * 4).max(16)
}

impl GpuEngine {
    fn fitness_pipelines(&self) -> Result<&FitnessPipelines> {
        let ctx = &self.ctx;
        if self.fitness.get().is_none() {
            let scopes = ErrorScopes::push(&ctx.device);
            let made = FitnessPipelines::new(&ctx.device);
            scopes.pop("compiling shaders/fitness.wgsl")?;
            ctx.check_errors("compiling shaders/fitness.wgsl")?;
            let _ = self.fitness.set(made);
        }
        (self.fitness.get()).ok_or_else(|| Error::Internal("fitness pipeline not made".into()))
    }

    /// Counts (layout (T, ny, nx) of `grid`) put on the device, as the base
    /// of children scored by [`GpuEngine::score_children`].
    pub fn upload_counts(&self, grid: &Grid, counts: &[u8]) -> Result<DeviceCounts> {
        if counts.len() != grid.voxels() {
            return Err(Error::parameter(
                "counts",
                format!("{} bytes", counts.len()),
                format!("one count per voxel: the grid has {}", grid.voxels()),
            ));
        }
        self.check_fits(grid)?;
        let mut packed = counts.to_vec();
        packed.resize(counts_bytes(counts.len()) as usize, 0);
        let buffer = self.counts_buffer(counts_bytes(counts.len()));
        self.ctx.queue.write_buffer(&buffer, 0, &packed);
        Ok(self.device_counts(buffer, grid))
    }

    /// Hands back counts no longer needed, so that a later child's counts
    /// reuse their device memory (optional: dropping them is fine).
    pub fn recycle_counts(&self, counts: DeviceCounts) {
        let Some(p) = self.fitness.get() else { return };
        if counts.device != self.ctx.device {
            return;
        }
        if let Ok(mut spare) = p.spare.lock() {
            let bytes: u64 = spare.iter().map(|b| b.size()).sum();
            if spare.len() < SPARE_BUFFERS && bytes + counts.buffer.size() <= SPARE_BYTES {
                spare.push(counts.buffer);
            }
        }
    }

    /// Scores a batch of children: each one's counts derived from its
    /// base's, then the components of its voxels with counts >= `l`, those
    /// of at least `min_voxels` voxels and the voxels in them, as
    /// [`GpuEngine::component_counts`] counts them. One submission; three
    /// words per child read back; results in input order, each child's
    /// counts left on the device. Refused (an [`Error::Gpu`]) when a child's
    /// labels, counts or footprints would not fit one binding of this
    /// adapter.
    pub fn score_children<'a>(
        &self,
        grid: &Grid,
        children: &[ChildJob<'a>],
        l: u8,
        min_voxels: u64,
    ) -> Result<Vec<(DeviceCounts, ComponentCounts)>> {
        if children.is_empty() {
            return Ok(Vec::new());
        }
        self.check_fits(grid)?;
        // A footprint of several sensors is one change per plane (its
        // planes are disjoint in every cell), the same counts.
        self.check_children(grid, children)?;
        let cells = grid.cells();
        let split = |fps: &[&'a [u32]]| -> Vec<&'a [u32]> {
            (fps.iter()).flat_map(|&f| f.chunks_exact(cells)).collect()
        };
        let planes: Vec<ChildJob> = (children.iter())
            .map(|c| ChildJob {
                base: c.base,
                removed: split(&c.removed),
                added: split(&c.added),
            })
            .collect();
        let children = &planes[..];
        let batch = self.batch(grid, children)?;
        let staging_bytes = 12 * children.len() as u64;
        let uniform_bytes = self.ctx.uniform_align * children.len() as u64;
        if staging_bytes.max(uniform_bytes) > self.ctx.max_buffer {
            return Err(gpu_err(
                "scoring children",
                format!(
                    "{} children need a buffer of {} bytes, more than this adapter makes ({}); score fewer at once",
                    children.len(),
                    staging_bytes.max(uniform_bytes),
                    self.ctx.max_buffer
                ),
            ));
        }
        let fit = self.fitness_pipelines()?;
        let comp = self.component_pipelines()?;
        let scopes = ErrorScopes::push(&self.ctx.device);
        let mut lease = self.pool.lease(&self.ctx);
        let outs: Vec<wgpu::Buffer> = (children.iter())
            .map(|_| self.counts_buffer(counts_bytes(grid.voxels())))
            .collect();
        let rec = Record {
            ctx: &self.ctx,
            fit,
            comp,
            grid,
            children,
            batch: &batch,
            outs: &outs,
        };
        let staging = rec.record(&mut lease, l, min_voxels)?;
        map_read(&self.ctx.device, &[&staging])?;
        scopes.pop("scoring children on the GPU")?;
        self.ctx.check_errors("scoring children on the GPU")?;
        let words: Vec<u32> = {
            let view = (staging.slice(..).get_mapped_range())
                .map_err(|e| gpu_err("reading the children's tallies", e))?;
            bytemuck::pod_collect_to_vec(&view[..staging_bytes as usize])
        };
        lease.complete();
        Ok(outs
            .into_iter()
            .zip(words.chunks_exact(3))
            .map(|(b, w)| {
                let counts = ComponentCounts {
                    components: w[0] as usize,
                    counted: w[1] as usize,
                    voxels: w[2] as u64,
                };
                (self.device_counts(b, grid), counts)
            })
            .collect())
    }

    /// A counts buffer: a spare one of that size, else a new one.
    fn counts_buffer(&self, size: u64) -> wgpu::Buffer {
        let spare = (self.fitness.get())
            .and_then(|p| p.spare.lock().ok())
            .and_then(|mut s| {
                let i = s.iter().position(|b| b.size() == size)?;
                Some(s.swap_remove(i))
            });
        spare.unwrap_or_else(|| {
            self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("device counts"),
                size,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        })
    }

    fn device_counts(&self, buffer: wgpu::Buffer, grid: &Grid) -> DeviceCounts {
        DeviceCounts {
            buffer,
            device: self.ctx.device.clone(),
            queue: self.ctx.queue.clone(),
            shape: (grid.nx, grid.ny, grid.layers),
        }
    }

    /// Refuses a grid whose labels or counts would not fit one binding.
    fn check_fits(&self, grid: &Grid) -> Result<()> {
        let voxels = grid.voxels();
        if voxels == 0 {
            return Err(Error::parameter(
                "grid",
                "of no voxel",
                "a grid of at least one voxel",
            ));
        }
        let labels = 4 * voxels as u64;
        if labels > self.ctx.limits.binding || voxels >= u32::MAX as usize / 4 {
            return Err(gpu_err(
                "scoring children",
                format!(
                    "{voxels} voxels need {labels} bytes of labels, more than one binding of this adapter holds ({})",
                    self.ctx.limits.binding
                ),
            ));
        }
        Ok(())
    }

    /// Every base of this device and grid, every footprint one word a cell.
    fn check_children(&self, grid: &Grid, children: &[ChildJob]) -> Result<()> {
        let shape = (grid.nx, grid.ny, grid.layers);
        for (i, c) in children.iter().enumerate() {
            if c.base.device != self.ctx.device {
                return Err(Error::parameter(
                    "children",
                    format!("[{i}] with counts of another device"),
                    "bases made by this engine (upload_counts, score_children)",
                ));
            }
            if c.base.shape != shape {
                let (x, y, t) = c.base.shape;
                return Err(Error::parameter(
                    "children",
                    format!("[{i}] with counts of {x} x {y} x {t} voxels"),
                    format!(
                        "counts of the grid, {} x {} x {}",
                        shape.0, shape.1, shape.2
                    ),
                ));
            }
            let cells = grid.cells();
            let bad = |f: &&&[u32]| f.is_empty() || !f.len().is_multiple_of(cells);
            if let Some(f) = c.removed.iter().chain(&c.added).find(bad) {
                return Err(Error::parameter(
                    "children",
                    format!("[{i}] with a footprint of {} words", f.len()),
                    format!("one word per cell and sensor, and the grid has {cells} cells"),
                ));
            }
        }
        Ok(())
    }

    /// Groups the children so that the distinct footprints of a group fit
    /// one binding (a footprint is recognised by its slice: the evaluator's
    /// are cached, one per position), and lists every child's changes.
    fn batch(&self, grid: &Grid, children: &[ChildJob]) -> Result<Batch> {
        let fp_bytes = 4 * grid.cells() as u64;
        let per_group = (self.ctx.limits.binding / fp_bytes) as usize;
        let key = |f: &[u32]| (f.as_ptr() as usize, f.len());
        let mut groups: Vec<Group> = Vec::new();
        let mut index: HashMap<(usize, usize), u32> = HashMap::new();
        let mut words: Vec<u32> = Vec::new();
        let (mut changes, mut spans) = (Vec::new(), Vec::new());
        let mut start = 0;
        for (i, c) in children.iter().enumerate() {
            let all = || {
                let gone = c.removed.iter().map(|&f| (f, 1u32));
                gone.chain(c.added.iter().map(|&f| (f, 0u32)))
            };
            let mut distinct: Vec<_> = all().map(|(f, _)| key(f)).collect();
            distinct.sort_unstable();
            distinct.dedup();
            if distinct.len() > per_group {
                return Err(gpu_err(
                    "scoring children",
                    format!(
                        "child {i} changes {} footprints of {fp_bytes} bytes, more than one binding of this adapter holds ({})",
                        distinct.len(),
                        self.ctx.limits.binding
                    ),
                ));
            }
            let new = distinct.iter().filter(|k| !index.contains_key(k)).count();
            if index.len() + new > per_group {
                groups.push(Group {
                    footprints: std::mem::take(&mut words),
                    children: start..i,
                });
                start = i;
                index.clear();
            }
            let first = changes.len() as u32;
            for (f, left) in all() {
                let n = index.len() as u32;
                let at = *index.entry(key(f)).or_insert_with(|| {
                    words.extend_from_slice(f);
                    n
                });
                changes.push((at << 1) | left);
            }
            spans.push((first, changes.len() as u32 - first));
        }
        groups.push(Group {
            footprints: words,
            children: start..children.len(),
        });
        if 4 * changes.len() as u64 > self.ctx.limits.binding {
            return Err(gpu_err(
                "scoring children",
                format!(
                    "{} footprint changes need more than one binding of this adapter ({} bytes); score fewer at once",
                    changes.len(),
                    self.ctx.limits.binding
                ),
            ));
        }
        Ok(Batch {
            groups,
            changes,
            spans,
        })
    }
}

/// What recording one batch needs to see.
struct Record<'a> {
    ctx: &'a GpuContext,
    fit: &'a FitnessPipelines,
    comp: &'a ComponentPipelines,
    grid: &'a Grid,
    children: &'a [ChildJob<'a>],
    batch: &'a Batch,
    /// The children's counts buffers, in input order.
    outs: &'a [wgpu::Buffer],
}

impl Record<'_> {
    /// Uploads the batch's footprints and changes, records every child
    /// (derive, the four components passes, its tallies copied out) in one
    /// command buffer and submits it; returns the buffer the tallies land
    /// in, three words per child.
    fn record(&self, lease: &mut Lease, l: u8, min_voxels: u64) -> Result<wgpu::Buffer> {
        use wgpu::BufferUsages as U;
        let (ctx, g, batch) = (self.ctx, self.grid, self.batch);
        let voxels = g.voxels();
        let n = self.children.len();
        let labels = lease.storage("fitness labels", 4 * voxels as u64, U::empty());
        let sizes = lease.storage("fitness sizes", 4 * voxels as u64, U::empty());
        let totals = lease.storage("fitness totals", 16, U::COPY_SRC);
        let staging = lease.readback("fitness tallies", 12 * n as u64);
        let upload = |lease: &mut Lease, label, words: &[u32]| {
            let b = lease.storage(label, 4 * words.len() as u64, U::COPY_DST);
            if !words.is_empty() {
                ctx.queue.write_buffer(&b, 0, bytemuck::cast_slice(words));
            }
            b
        };
        let changes = upload(lease, "fitness changes", &batch.changes);
        let fps: Vec<wgpu::Buffer> = (batch.groups.iter())
            .map(|gr| upload(lease, "fitness footprints", &gr.footprints))
            .collect();
        let (derive_params, comp_params) = self.uniforms(l, min_voxels);
        let words = voxels.div_ceil(4) as u64;
        let (derive_groups, comp_groups) = (ctx.workgroups(words), ctx.workgroups(voxels as u64));
        let mut enc = (ctx.device).create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("fitness"),
        });
        for (gi, group) in batch.groups.iter().enumerate() {
            for i in group.children.clone() {
                let params = wgpu::BufferBinding {
                    buffer: &derive_params,
                    offset: ctx.uniform_align * i as u64,
                    size: std::num::NonZeroU64::new(std::mem::size_of::<DeriveParams>() as u64),
                };
                let base = &self.children[i].base.buffer;
                let derive = bind(
                    ctx,
                    &self.fit.layout,
                    [
                        wgpu::BindingResource::Buffer(params),
                        base.as_entire_binding(),
                        self.outs[i].as_entire_binding(),
                        fps[gi].as_entire_binding(),
                        changes.as_entire_binding(),
                    ],
                );
                let count = [&comp_params, &self.outs[i], &labels, &sizes, &totals]
                    .map(|b| b.as_entire_binding());
                let count = bind(ctx, &self.comp.layout, count);
                // One pass per stage: each reads what the one before wrote.
                let stages = std::iter::once((&self.fit.derive, &derive, derive_groups))
                    .chain(self.comp.passes.iter().map(|p| (p, &count, comp_groups)));
                for (pipeline, group, n_groups) in stages {
                    let mut cp = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: Some("fitness"),
                        timestamp_writes: None,
                    });
                    cp.set_pipeline(pipeline);
                    cp.set_bind_group(0, group, &[]);
                    cp.dispatch_workgroups(n_groups, 1, 1);
                }
                enc.copy_buffer_to_buffer(&totals, 0, &staging, 12 * i as u64, 12);
            }
        }
        ctx.queue.submit([enc.finish()]);
        Ok(staging)
    }

    /// The derive uniforms of every child (one per `uniform_align` bytes)
    /// and the components uniforms, shared by all.
    fn uniforms(&self, l: u8, min_voxels: u64) -> (wgpu::Buffer, wgpu::Buffer) {
        use wgpu::util::DeviceExt;
        let (ctx, g) = (self.ctx, self.grid);
        let voxels = g.voxels() as u32;
        let align = ctx.uniform_align as usize;
        let mut bytes = vec![0u8; align * self.children.len()];
        for (i, &(first, count)) in self.batch.spans.iter().enumerate() {
            let p = DeriveParams {
                cells: g.cells() as u32,
                layers: g.layers as u32,
                voxels,
                words: voxels.div_ceil(4),
                first,
                count,
                ..Default::default()
            };
            let at = i * align;
            bytes[at..at + std::mem::size_of::<DeriveParams>()]
                .copy_from_slice(bytemuck::bytes_of(&p));
        }
        let init = |label, contents: &[u8]| {
            (ctx.device).create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: wgpu::BufferUsages::UNIFORM,
            })
        };
        let comp = ComponentParams {
            nx: g.nx as u32,
            ny: g.ny as u32,
            layers: g.layers as u32,
            voxels,
            l: l as u32,
            min_voxels: min_voxels.min(u32::MAX as u64) as u32,
            _pad0: 0,
            _pad1: 0,
        };
        (
            init("derive params", &bytes),
            init("component params", bytemuck::bytes_of(&comp)),
        )
    }
}

/// A bind group of five bindings, 0 to 4 in order.
fn bind(
    ctx: &GpuContext,
    layout: &wgpu::BindGroupLayout,
    resources: [wgpu::BindingResource; 5],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = (resources.into_iter().enumerate())
        .map(|(i, resource)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource,
        })
        .collect();
    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("fitness"),
        layout,
        entries: &entries,
    })
}
