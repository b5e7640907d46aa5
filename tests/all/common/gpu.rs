//! One GPU device for a test's engines: opening a device and compiling the
//! pipelines is most of what a GPU engine costs on lavapipe (about 0.15 s),
//! and the GPU tests make some 200 engines, most of them in a few tests
//! (one per scene). A test opens one `SharedGpu` (the adapter
//! `GpuEngine::new` would take, WGPU_BACKEND and WGPU_ADAPTER_NAME
//! included) and makes its engines on it; it is closed when the test ends.
//! Not one device for the whole binary: tests on parallel threads would
//! then map buffers on one device at once, which `SharedGpu` does not
//! promise to survive (its docs); nor one per thread in a thread-local
//! (wgpu panics when a device is dropped in a thread-local destructor). The
//! tests of the constructors themselves (own device, adapter choice,
//! staged readback) keep `GpuEngine`'s.

use locspace::gpu::{ChunkLimits, GpuEngine, SharedGpu};
use locspace::visibility::Env;
use locspace::{Engine, Scene};

/// A device for this test's engines; no adapter is a failure, as in
/// `gpu_or_fail` (the GPU tests are ignored where the build found no
/// driver).
pub fn open() -> SharedGpu {
    super::gpu_or_fail(SharedGpu::open(None))
}

/// `GpuEngine::new(env, None)`, on `dev`.
pub fn engine(dev: &SharedGpu, env: &Env) -> GpuEngine {
    super::gpu_or_fail(dev.engine(env))
}

/// `GpuEngine::with_chunk_limits(env, None, limits)`, on `dev`.
pub fn chunked(dev: &SharedGpu, env: &Env, limits: ChunkLimits) -> GpuEngine {
    super::gpu_or_fail(dev.with_chunk_limits(env, limits))
}

/// `Engine::new(scene, BackendChoice::Gpu, None)`, on `dev`.
pub fn scene_engine(dev: &SharedGpu, scene: &Scene) -> Engine {
    super::gpu_or_fail(Engine::with_gpu(scene, |env| dev.engine(env)))
}
