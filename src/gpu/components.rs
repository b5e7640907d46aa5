//! Connected components on the device (`shaders/components.wgsl`): the
//! twin of [`crate::measures::label_at_least`] for the three numbers the
//! optimiser reads of it (components, those of at least a volume, voxels in
//! all), so that a candidate's counts need not leave the device. Owns the
//! components pipelines and their one submission; never decides when the
//! GPU is used.

use super::GpuEngine;
use super::context::{ErrorScopes, GpuContext, gpu_err, map_read};
use super::pipelines::{Module, bind_layout, storage, whole_uniform};
use crate::error::{Error, Result};
use crate::grid::Grid;
use bytemuck::{Pod, Zeroable};

/// The shader's source.
pub const COMPONENTS_WGSL: &str = include_str!("../../shaders/components.wgsl");

/// Uniforms of `components.wgsl` (keep in sync with `ComponentParams`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct ComponentParams {
    pub nx: u32,
    pub ny: u32,
    pub layers: u32,
    pub voxels: u32,
    pub l: u32,
    pub min_voxels: u32,
    pub _pad0: u32,
    pub _pad1: u32,
}

/// What the device counted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ComponentCounts {
    /// Components of the voxels with counts >= l.
    pub components: usize,
    /// Those with at least the asked number of voxels.
    pub counted: usize,
    /// Voxels in components.
    pub voxels: u64,
}

/// The four pipelines, in the order they run, and their layout.
pub(super) struct ComponentPipelines {
    pub(super) layout: wgpu::BindGroupLayout,
    pub(super) passes: [wgpu::ComputePipeline; 4],
}

/// The entry points, in the order they run.
const PASSES: [&str; 4] = ["init", "merge", "compress", "tally"];

impl ComponentPipelines {
    pub(super) fn new(device: &wgpu::Device) -> ComponentPipelines {
        let layout = bind_layout(
            device,
            "components",
            &[
                whole_uniform(),
                storage(1, true),
                storage(2, false),
                storage(3, false),
                storage(4, false),
            ],
        );
        let module = Module::new(device, COMPONENTS_WGSL, &layout);
        let passes = PASSES.map(|e| module.pipeline(e));
        ComponentPipelines { layout, passes }
    }
}

/// Bytes of the largest buffer one components call binds.
fn label_bytes(voxels: u64) -> u64 {
    4 * voxels
}

impl GpuEngine {
    /// Components of the voxels of `counts` (layout (T, ny, nx) of `grid`)
    /// whose count is at least `l`, and how many have at least
    /// `min_voxels` voxels: one submission, three words read back.
    /// Refused (an [`Error::Gpu`]) when a voxel label array would not fit
    /// one binding of this adapter; the caller then counts on the CPU.
    pub fn component_counts(
        &self,
        grid: &Grid,
        counts: &[u8],
        l: u8,
        min_voxels: u64,
    ) -> Result<ComponentCounts> {
        let voxels = grid.voxels();
        if counts.len() != voxels {
            return Err(Error::Internal(format!(
                "component_counts: {} counts for a grid of {voxels} voxels",
                counts.len()
            )));
        }
        let ctx = &self.ctx;
        if label_bytes(voxels as u64) > ctx.limits.binding || voxels >= u32::MAX as usize {
            return Err(gpu_err(
                "counting components",
                format!(
                    "{voxels} voxels need {} bytes of labels, more than one binding of this adapter holds ({})",
                    label_bytes(voxels as u64),
                    ctx.limits.binding
                ),
            ));
        }
        let pipelines = self.component_pipelines()?;
        let scopes = ErrorScopes::push(&ctx.device);
        let out = run(ctx, pipelines, grid, counts, l, min_voxels);
        scopes.pop("counting components")?;
        ctx.check_errors("counting components")?;
        out
    }
}

impl GpuEngine {
    /// The components pipelines, made at their first use inside error
    /// scopes, so that a compile error is reported as itself and never
    /// cached.
    pub(super) fn component_pipelines(&self) -> Result<&ComponentPipelines> {
        let ctx = &self.ctx;
        if self.components.get().is_none() {
            let scopes = ErrorScopes::push(&ctx.device);
            let made = ComponentPipelines::new(&ctx.device);
            scopes.pop("compiling shaders/components.wgsl")?;
            ctx.check_errors("compiling shaders/components.wgsl")?;
            let _ = self.components.set(made);
        }
        self.components
            .get()
            .ok_or_else(|| Error::Internal("components pipelines not made".into()))
    }
}

/// The buffers, the four passes and the readback of one call.
fn run(
    ctx: &GpuContext,
    p: &ComponentPipelines,
    grid: &Grid,
    counts: &[u8],
    l: u8,
    min_voxels: u64,
) -> Result<ComponentCounts> {
    use wgpu::util::DeviceExt;
    let voxels = grid.voxels();
    let params = ComponentParams {
        nx: grid.nx as u32,
        ny: grid.ny as u32,
        layers: grid.layers as u32,
        voxels: voxels as u32,
        l: l as u32,
        min_voxels: min_voxels.min(u32::MAX as u64) as u32,
        _pad0: 0,
        _pad1: 0,
    };
    let uniforms = ctx
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("component params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
    let mut packed = counts.to_vec();
    packed.resize(voxels.next_multiple_of(4).max(4), 0);
    let counts_buf = ctx.storage_init("counts", &packed);
    let labels = ctx.storage_buffer(
        "labels",
        label_bytes(voxels as u64),
        wgpu::BufferUsages::empty(),
    );
    let sizes = ctx.storage_buffer(
        "sizes",
        label_bytes(voxels as u64),
        wgpu::BufferUsages::empty(),
    );
    let totals = ctx.storage_buffer("totals", 16, wgpu::BufferUsages::COPY_SRC);
    let staging = ctx.readback_buffer("totals readback", 16);
    let bind = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("components"),
        layout: &p.layout,
        entries: &[&uniforms, &counts_buf, &labels, &sizes, &totals]
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32,
                resource: b.as_entire_binding(),
            })
            .collect::<Vec<_>>(),
    });
    let mut enc = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("components"),
        });
    let groups = ctx.workgroups(voxels as u64);
    for pass in &p.passes {
        // One pass per stage: each stage reads what the one before wrote.
        let mut cp = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("components"),
            timestamp_writes: None,
        });
        cp.set_pipeline(pass);
        cp.set_bind_group(0, &bind, &[]);
        cp.dispatch_workgroups(groups, 1, 1);
    }
    enc.copy_buffer_to_buffer(&totals, 0, &staging, 0, 16);
    ctx.queue.submit([enc.finish()]);
    map_read(&ctx.device, &[&staging])?;
    let words: Vec<u32> = {
        let view = staging
            .slice(..)
            .get_mapped_range()
            .map_err(|e| gpu_err("reading the component totals", e))?;
        bytemuck::pod_collect_to_vec(&view[..16])
    };
    staging.unmap();
    Ok(ComponentCounts {
        components: words[0] as usize,
        counted: words[1] as usize,
        voxels: words[2] as u64,
    })
}
