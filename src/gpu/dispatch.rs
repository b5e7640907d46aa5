//! Recording one call: one function per stage (`poison`, `shadow_spans`,
//! `footprint` of shaders/visibility.wgsl; `poison`, `accumulate` of
//! shaders/layers.wgsl), buffer clears, fills and copies to staging, then one
//! command buffer encoded and submitted once. Owns the order of the work;
//! never sizes it (`plan`) nor reads results (`readback`).

use super::context::GpuContext;
use super::pipelines::{LayerBindings, Pipelines, VisBindings};
use super::readback::{Expected, Readback, Target};
use super::uniforms::{LayerParams, Uniforms, VisParams};

/// Which bind group a dispatch uses.
#[derive(Clone, Copy, Debug)]
pub(super) enum Bind {
    /// The `n`-th visibility bind group recorded.
    Vis(usize),
    /// The `n`-th layer bind group recorded.
    Layers(usize),
}

/// One recorded command; uniform blocks and bind groups are made once
/// everything is recorded.
enum Command<'a> {
    Dispatch {
        pipeline: &'a wgpu::ComputePipeline,
        bind: Bind,
        /// Dynamic offset of the dispatch's uniform block.
        slot: u32,
        groups: u32,
    },
    Clear {
        buffer: &'a wgpu::Buffer,
        size: u64,
    },
    /// The first `size` bytes of `dst` from copies of the first `piece`
    /// bytes of `src`.
    Fill {
        src: &'a wgpu::Buffer,
        piece: u64,
        dst: &'a wgpu::Buffer,
        size: u64,
    },
    /// `size` bytes from the start of `src` into a staging buffer.
    Copy {
        src: &'a wgpu::Buffer,
        staging: usize,
        offset: u64,
        size: u64,
    },
}

/// The commands of one call, in order.
pub(super) struct Recording<'a> {
    ctx: &'a GpuContext,
    pipes: &'a Pipelines,
    commands: Vec<Command<'a>>,
    vis_binds: Vec<VisBindings<'a>>,
    layer_binds: Vec<LayerBindings<'a>>,
    uniforms: Uniforms,
    pub(super) readback: Readback,
    /// What the status word must count at the end.
    pub(super) expected: Expected,
}

impl<'a> Recording<'a> {
    pub(super) fn new(ctx: &'a GpuContext, pipes: &'a Pipelines) -> Recording<'a> {
        Recording {
            ctx,
            pipes,
            commands: Vec::new(),
            vis_binds: Vec::new(),
            layer_binds: Vec::new(),
            uniforms: Uniforms::new(ctx.uniform_align),
            readback: Readback::new(ctx.max_buffer.min((256u64 << 20).max(ctx.limits.binding))),
            expected: Expected::default(),
        }
    }

    pub(super) fn bind_vis(&mut self, b: VisBindings<'a>) -> Bind {
        self.vis_binds.push(b);
        Bind::Vis(self.vis_binds.len() - 1)
    }

    pub(super) fn bind_layers(&mut self, b: LayerBindings<'a>) -> Bind {
        self.layer_binds.push(b);
        Bind::Layers(self.layer_binds.len() - 1)
    }

    /// A uniform slot holding `p`.
    pub(super) fn vis_params(&mut self, p: &VisParams) -> u32 {
        self.uniforms.push(p)
    }

    /// A uniform slot holding `p`.
    pub(super) fn layer_params(&mut self, p: &LayerParams) -> u32 {
        self.uniforms.push(p)
    }

    fn dispatch(&mut self, pipeline: &'a wgpu::ComputePipeline, bind: Bind, slot: u32, inv: u64) {
        let groups = self.ctx.workgroups(inv);
        self.commands.push(Command::Dispatch {
            pipeline,
            bind,
            slot,
            groups,
        });
    }

    /// Zeroes the first `size` bytes of `buffer`.
    pub(super) fn clear(&mut self, buffer: &'a wgpu::Buffer, size: u64) {
        self.commands.push(Command::Clear { buffer, size });
    }

    /// Fills the first `size` bytes of `dst` with copies of the first
    /// `piece` bytes of `src` (a multiple of 4, as `size` is).
    pub(super) fn fill(
        &mut self,
        src: &'a wgpu::Buffer,
        piece: u64,
        dst: &'a wgpu::Buffer,
        size: u64,
    ) {
        self.commands.push(Command::Fill {
            src,
            piece,
            dst,
            size,
        });
    }

    /// The first `size` bytes of `src`, which hold `target`, for reading:
    /// mapped where they are when `src` is mappable (it then holds this one
    /// chunk), else copied to staging.
    pub(super) fn read_back(&mut self, src: &'a wgpu::Buffer, size: u64, target: Target) {
        if src.usage().contains(wgpu::BufferUsages::MAP_READ) {
            self.readback.add_direct(src, size, target);
            return;
        }
        let (staging, offset) = self.readback.add(size, target);
        self.commands.push(Command::Copy {
            src,
            staging,
            offset,
            size,
        });
    }

    /// `poison` of visibility.wgsl over `cells` footprint words.
    pub(super) fn poison_footprints(&mut self, bind: Bind, slot: u32, cells: u64) {
        self.dispatch(&self.pipes.vis.poison, bind, slot, cells);
    }

    /// `shadow_spans` (stage A), one invocation per (landmark, edge).
    pub(super) fn shadow_spans(&mut self, bind: Bind, slot: u32, lm_edges: u64) {
        self.dispatch(&self.pipes.vis.shadow_spans, bind, slot, lm_edges);
    }

    /// `footprint` (stage B), one invocation per (landmark, row).
    pub(super) fn footprint(&mut self, bind: Bind, slot: u32, lm_rows: u64) {
        self.dispatch(&self.pipes.vis.footprint, bind, slot, lm_rows);
        self.expected.footprint_rows += lm_rows;
    }

    /// `poison` of layers.wgsl over `words` count words and `voxels` sets
    /// (the engine poisons one small buffer so, and copies it over the
    /// outputs: a shader's stores are far slower than a copy on CPU
    /// adapters).
    pub(super) fn poison_layers(&mut self, bind: Bind, slot: u32, words: u64, voxels: u64) {
        self.dispatch(&self.pipes.layers.poison, bind, slot, words.max(voxels));
    }

    /// `accumulate` (or, if `narrow`, `accumulate_narrow`), one invocation
    /// per slice of layers of a count word (four voxels): `words`
    /// invocations.
    pub(super) fn accumulate(&mut self, bind: Bind, slot: u32, words: u64, narrow: bool) {
        let layers = &self.pipes.layers;
        let pipe = if narrow {
            &layers.accumulate_narrow
        } else {
            &layers.accumulate
        };
        self.dispatch(pipe, bind, slot, words);
        self.expected.layer_words += words;
    }

    /// Makes the uniform buffer and bind groups, encodes every command and
    /// then the copy of `status` into `status_read`, and submits once.
    /// `staging` holds the buffers of `self.readback`.
    pub(super) fn submit(
        &self,
        status: &wgpu::Buffer,
        status_read: &wgpu::Buffer,
        staging: &[wgpu::Buffer],
    ) {
        use wgpu::util::DeviceExt;
        let device = &self.ctx.device;
        let uniform_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("uniforms"),
            contents: &self.uniforms.bytes,
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let vis: Vec<wgpu::BindGroup> = (self.vis_binds.iter())
            .map(|b| b.bind_group(device, &self.pipes.vis, &uniform_buf))
            .collect();
        let layers: Vec<wgpu::BindGroup> = (self.layer_binds.iter())
            .map(|b| b.bind_group(device, &self.pipes.layers, &uniform_buf))
            .collect();
        let mut enc =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        let mut i = 0;
        while i < self.commands.len() {
            match &self.commands[i] {
                Command::Clear { buffer, size } => {
                    enc.clear_buffer(buffer, 0, Some(*size));
                    i += 1;
                }
                Command::Fill {
                    src,
                    piece,
                    dst,
                    size,
                } => {
                    let mut off = 0;
                    while off < *size {
                        let n = (*piece).min(*size - off);
                        enc.copy_buffer_to_buffer(src, 0, dst, off, n);
                        off += n;
                    }
                    i += 1;
                }
                Command::Copy {
                    src,
                    staging: s,
                    offset,
                    size,
                } => {
                    enc.copy_buffer_to_buffer(src, 0, &staging[*s], *offset, *size);
                    i += 1;
                }
                Command::Dispatch { .. } => {
                    // Consecutive dispatches share one pass; wgpu orders
                    // their storage accesses.
                    let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: None,
                        timestamp_writes: None,
                    });
                    while let Some(Command::Dispatch {
                        pipeline,
                        bind,
                        slot,
                        groups,
                    }) = self.commands.get(i)
                    {
                        let group = match *bind {
                            Bind::Vis(n) => &vis[n],
                            Bind::Layers(n) => &layers[n],
                        };
                        pass.set_pipeline(pipeline);
                        pass.set_bind_group(0, group, &[*slot]);
                        pass.dispatch_workgroups(*groups, 1, 1);
                        i += 1;
                    }
                }
            }
        }
        enc.copy_buffer_to_buffer(status, 0, status_read, 0, super::uniforms::STATUS_WORDS * 4);
        self.ctx.queue.submit([enc.finish()]);
    }
}
