//! One GPU device for the whole test binary: opening a device and compiling
//! the pipelines is most of what a GPU engine costs on lavapipe (about
//! 0.15 s), and the GPU tests make some 200 engines. Every engine made here
//! comes from one `SharedGpu` (the adapter `GpuEngine::new` would take,
//! WGPU_BACKEND and WGPU_ADAPTER_NAME included), so the tests check the
//! same engines on one device. The tests of the constructors themselves
//! (own device, adapter choice, staged readback) keep `GpuEngine`'s.

use locspace::gpu::{ChunkLimits, GpuEngine, SharedGpu};
use locspace::visibility::Env;
use locspace::{Engine, Scene};
use std::sync::OnceLock;

/// The test binary's device; no adapter is a failure, as in `gpu_or_fail`
/// (the GPU tests are ignored where the build found no driver).
pub fn shared() -> &'static SharedGpu {
    static SHARED: OnceLock<Result<SharedGpu, String>> = OnceLock::new();
    let opened = SHARED.get_or_init(|| match SharedGpu::open(None) {
        Ok(g) => Ok(g),
        Err(locspace::Error::NoAdapter(m)) => Err(format!(
            "this GPU test needs an adapter, and none was found: {m} \
             (outside CI, LOCSPACE_GPU_TESTS=0 lists the GPU tests as ignored)"
        )),
        Err(e) => Err(format!("opening the GPU: {e}")),
    });
    match opened {
        Ok(g) => g,
        Err(m) => panic!("{m}"),
    }
}

/// `GpuEngine::new(env, None)`, on the shared device.
pub fn engine(env: &Env) -> GpuEngine {
    super::gpu_or_fail(shared().engine(env))
}

/// `GpuEngine::with_chunk_limits(env, None, limits)`, on the shared device.
pub fn chunked(env: &Env, limits: ChunkLimits) -> GpuEngine {
    super::gpu_or_fail(shared().with_chunk_limits(env, limits))
}

/// `Engine::new(scene, BackendChoice::Gpu, None)`, on the shared device.
pub fn scene_engine(scene: &Scene) -> Engine {
    super::gpu_or_fail(Engine::with_gpu(scene, |env| shared().engine(env)))
}
