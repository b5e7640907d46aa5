//! [`SharedGpu`]: one open device with its pipelines compiled, from which
//! engines are made without opening a device again (tests and benches).

use super::GpuEngine;
use super::adapter::AdapterSummary;
use super::components::ComponentPipelines;
use super::context::{ErrorScopes, GpuContext};
use super::pipelines::{LayerPipelines, Pipelines, VisPipelines};
use super::plan::{self, ChunkLimits};
use crate::error::Result;
use crate::visibility::Env;
use std::sync::Arc;

/// One open device with its pipelines compiled, from which engines for any
/// number of scenes are made without opening a device or compiling the
/// shaders again: on a CPU adapter (lavapipe) that is most of the time
/// [`GpuEngine::new`] takes (about 0.15 s, the pipelines' compilation above
/// all). For tests and benches that make many engines, one after another
/// on one thread (the integration tests: one per test). Its engines share
/// the device and queue, and one list of the errors raised outside any
/// error scope, which whichever engine checks next reports; each keeps its
/// own buffers. Engines of one device may be called from several threads
/// at once (wgpu runs the mapping callbacks in whichever thread polls the
/// device; `context::map_read`, the one readback, waits until its own have run).
#[doc(hidden)]
#[derive(Clone)]
pub struct SharedGpu {
    ctx: GpuContext,
    pipelines: Arc<Pipelines>,
    components: Arc<ComponentPipelines>,
}

impl SharedGpu {
    /// Opens the adapter `adapter` names, as [`GpuEngine::new`] does, and
    /// compiles every pipeline but the fitness one (made at its first use,
    /// per engine).
    pub fn open(adapter: Option<&str>) -> Result<SharedGpu> {
        let ctx = GpuContext::open(adapter, None, false)?;
        let scopes = ErrorScopes::push(&ctx.device);
        let pipelines = Pipelines::new(&ctx.device);
        let components = ComponentPipelines::new(&ctx.device);
        scopes.pop("setting up the GPU pipelines")?;
        ctx.check_errors("setting up the GPU pipelines")?;
        Ok(SharedGpu {
            ctx,
            pipelines: Arc::new(pipelines),
            components: Arc::new(components),
        })
    }

    /// Destroys the device, as a driver reset would lose it: every later
    /// call of its engines, and every readback of its counts, fails. For
    /// the tests of what a lost device leaves.
    pub fn destroy(&self) {
        self.ctx.device.destroy();
    }

    /// The adapter opened.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.ctx.adapter
    }

    /// What [`GpuEngine::new`] makes for `env`, on this device.
    pub fn engine(&self, env: &Env) -> Result<GpuEngine> {
        self.engine_on(env, self.ctx.clone())
    }

    /// What [`GpuEngine::with_chunk_limits`] makes, on this device.
    pub fn with_chunk_limits(&self, env: &Env, limits: ChunkLimits) -> Result<GpuEngine> {
        let mut ctx = self.ctx.clone();
        ctx.limits = limits.clamped_to(self.ctx.limits);
        self.engine_on(env, ctx)
    }

    /// What [`GpuEngine::with_staged_readback`] makes, on this device (the
    /// device may offer direct mapping; this engine does not use it).
    pub fn with_staged_readback(&self, env: &Env) -> Result<GpuEngine> {
        let mut ctx = self.ctx.clone();
        ctx.direct_readback = false;
        self.engine_on(env, ctx)
    }

    /// What [`GpuEngine::with_device_shadows`] makes, on this device.
    pub fn with_device_shadows(&self, env: &Env) -> Result<GpuEngine> {
        let mut g = self.engine(env)?;
        g.device_shadows = true;
        Ok(g)
    }

    /// The engine of `env` on `ctx` (this device, its limits possibly cut):
    /// what `GpuEngine::open` does after opening the device and compiling.
    fn engine_on(&self, env: &Env, ctx: GpuContext) -> Result<GpuEngine> {
        let scopes = ErrorScopes::push(&ctx.device);
        let (free_pages, free_words) = plan::free_pages(ctx.limits, env, |bits| {
            ctx.storage_init("free cells", bytemuck::cast_slice(bits))
        });
        let dummy = ctx.storage_buffer("unused binding", 256, wgpu::BufferUsages::empty());
        scopes.pop("setting up the GPU engine")?;
        ctx.check_errors("setting up the GPU engine")?;
        Ok(GpuEngine {
            ctx,
            pipelines: copy_pipelines(&self.pipelines),
            grid: env.grid,
            free_pages,
            dummy,
            vis_base: super::scene_params(env, free_words),
            components: std::sync::OnceLock::from(copy_components(&self.components)),
            fitness: std::sync::OnceLock::new(),
            pool: super::pool::BufferPool::default(),
            device_shadows: false,
        })
    }
}

/// Another handle on the same pipelines (wgpu's handles are shared).
fn copy_pipelines(p: &Pipelines) -> Pipelines {
    Pipelines {
        vis: VisPipelines {
            layout: p.vis.layout.clone(),
            poison: p.vis.poison.clone(),
            shadow_spans: p.vis.shadow_spans.clone(),
            footprint: p.vis.footprint.clone(),
            atan2_probe: p.vis.atan2_probe.clone(),
        },
        layers: LayerPipelines {
            layout: p.layers.layout.clone(),
            poison: p.layers.poison.clone(),
            accumulate: p.layers.accumulate.clone(),
            accumulate_narrow: p.layers.accumulate_narrow.clone(),
        },
    }
}

fn copy_components(c: &ComponentPipelines) -> ComponentPipelines {
    ComponentPipelines {
        layout: c.layout.clone(),
        passes: c.passes.clone(),
    }
}
