//! The compute pipelines of `shaders/`, one named field per entry point,
//! their bind group layouts, and the buffers each shader binds, one struct
//! per shader with a field per `@binding`. Made once per engine; never
//! decides what is dispatched.

use super::uniforms::{LAYERS_WGSL, LayerParams, VISIBILITY_WGSL, VisParams};

/// What shaders/visibility.wgsl binds, `@binding(1)` to `@binding(6)`
/// (`@binding(0)` is the uniform block); keep in sync with it.
pub(super) struct VisBindings<'a> {
    pub(super) landmarks: &'a wgpu::Buffer,
    pub(super) edges: &'a wgpu::Buffer,
    pub(super) free_bits: &'a wgpu::Buffer,
    pub(super) diff: &'a wgpu::Buffer,
    pub(super) fp: &'a wgpu::Buffer,
    pub(super) status: &'a wgpu::Buffer,
}

/// What shaders/layers.wgsl binds, `@binding(1)` to `@binding(4)`; keep in
/// sync with it.
pub(super) struct LayerBindings<'a> {
    pub(super) fp: &'a wgpu::Buffer,
    pub(super) counts: &'a wgpu::Buffer,
    pub(super) masks: &'a wgpu::Buffer,
    pub(super) status: &'a wgpu::Buffer,
}

/// The entry points of shaders/visibility.wgsl.
pub(super) struct VisPipelines {
    pub(super) layout: wgpu::BindGroupLayout,
    pub(super) poison: wgpu::ComputePipeline,
    pub(super) shadow_spans: wgpu::ComputePipeline,
    pub(super) footprint: wgpu::ComputePipeline,
    pub(super) atan2_probe: wgpu::ComputePipeline,
}

/// The entry points of shaders/layers.wgsl.
pub(super) struct LayerPipelines {
    pub(super) layout: wgpu::BindGroupLayout,
    pub(super) poison: wgpu::ComputePipeline,
    pub(super) accumulate: wgpu::ComputePipeline,
    /// `accumulate` for sets of fewer than 32 landmarks without counts.
    pub(super) accumulate_narrow: wgpu::ComputePipeline,
}

/// Every pipeline of the engine.
pub(super) struct Pipelines {
    pub(super) vis: VisPipelines,
    pub(super) layers: LayerPipelines,
}

pub(super) fn storage(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// `@binding(0)`: the uniform block, at a dynamic offset per dispatch.
fn uniform(size: usize) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: true,
            min_binding_size: wgpu::BufferSize::new(size as u64),
        },
        count: None,
    }
}

/// `@binding(0)`: a uniform block bound whole (no dynamic offset).
pub(super) fn whole_uniform() -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// A bind group layout of `entries`, for compute shaders.
pub(super) fn bind_layout(
    device: &wgpu::Device,
    label: &str,
    entries: &[wgpu::BindGroupLayoutEntry],
) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries,
    })
}

/// One shader module and the pipeline layout of its single bind group.
pub(super) struct Module<'a> {
    device: &'a wgpu::Device,
    module: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
}

impl Module<'_> {
    pub(super) fn new<'a>(
        device: &'a wgpu::Device,
        src: &str,
        bind: &wgpu::BindGroupLayout,
    ) -> Module<'a> {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: None,
            source: wgpu::ShaderSource::Wgsl(src.into()),
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: None,
            bind_group_layouts: &[Some(bind)],
            immediate_size: 0,
        });
        Module {
            device,
            module,
            layout,
        }
    }

    pub(super) fn pipeline(&self, entry: &str) -> wgpu::ComputePipeline {
        self.device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&self.layout),
                module: &self.module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
    }
}

impl Pipelines {
    /// Compiles both shaders (errors surface through the caller's error
    /// scopes).
    pub(super) fn new(device: &wgpu::Device) -> Pipelines {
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
        let vis = Module::new(device, VISIBILITY_WGSL, &vis_layout);
        let vis = VisPipelines {
            poison: vis.pipeline("poison"),
            shadow_spans: vis.pipeline("shadow_spans"),
            footprint: vis.pipeline("footprint"),
            atan2_probe: vis.pipeline("atan2_probe"),
            layout: vis_layout,
        };
        let lay = Module::new(device, LAYERS_WGSL, &lay_layout);
        let layers = LayerPipelines {
            poison: lay.pipeline("poison"),
            accumulate: lay.pipeline("accumulate"),
            accumulate_narrow: lay.pipeline("accumulate_narrow"),
            layout: lay_layout,
        };
        Pipelines { vis, layers }
    }
}

/// A bind group of `uniforms` (one `T` block at a dynamic offset) and the
/// storage buffers at bindings 1, 2, ... in order.
fn bind_group<T>(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    uniforms: &wgpu::Buffer,
    storage: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let mut entries = vec![wgpu::BindGroupEntry {
        binding: 0,
        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: uniforms,
            offset: 0,
            size: wgpu::BufferSize::new(size_of::<T>() as u64),
        }),
    }];
    for (i, b) in storage.iter().enumerate() {
        entries.push(wgpu::BindGroupEntry {
            binding: i as u32 + 1,
            resource: b.as_entire_binding(),
        });
    }
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout,
        entries: &entries,
    })
}

impl VisBindings<'_> {
    pub(super) fn bind_group(
        &self,
        device: &wgpu::Device,
        p: &VisPipelines,
        uniforms: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        let storage = [
            self.landmarks,
            self.edges,
            self.free_bits,
            self.diff,
            self.fp,
            self.status,
        ];
        bind_group::<VisParams>(device, &p.layout, uniforms, &storage)
    }
}

impl LayerBindings<'_> {
    pub(super) fn bind_group(
        &self,
        device: &wgpu::Device,
        p: &LayerPipelines,
        uniforms: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        let storage = [self.fp, self.counts, self.masks, self.status];
        bind_group::<LayerParams>(device, &p.layout, uniforms, &storage)
    }
}
