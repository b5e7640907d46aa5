//! One open device: the wgpu device and queue of the chosen adapter, the
//! limits work is cut to, and how GPU failures become [`Error::Gpu`] (error
//! scopes, the uncaptured-error and device-lost callbacks, mapping). Owns the
//! device; never chooses the adapter (`adapter`) nor what runs on it.
//! [`SharedGpu`]: one open device and its pipelines, for many engines.

use super::adapter::{self, AdapterSummary};
use super::plan::ChunkLimits;
use super::uniforms::WG;
use crate::error::{Error, Result};
use std::sync::{Arc, Mutex};

/// A GPU failure while doing `what`.
pub(super) fn gpu_err(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Gpu(format!("{what}: {e}"))
}

/// The device and what is known of it. A clone is the same device (wgpu's
/// handles are shared), as [`SharedGpu`]'s engines use it.
#[derive(Clone)]
pub(super) struct GpuContext {
    pub(super) adapter: AdapterSummary,
    pub(super) device: wgpu::Device,
    pub(super) queue: wgpu::Queue,
    /// What the work is cut to (the adapter's, or smaller ones forced by tests).
    pub(super) limits: ChunkLimits,
    /// Largest buffer the device creates (staging buffers stay below it).
    pub(super) max_buffer: u64,
    /// Dynamic uniform offsets are multiples of this.
    pub(super) uniform_align: u64,
    /// The outputs are mapped where the shaders wrote them, without a copy
    /// to staging buffers: on CPU adapters (lavapipe, llvmpipe, WARP),
    /// where device memory is host memory and that copy is a memcpy of
    /// every output byte, when the backend offers
    /// `MAPPABLE_PRIMARY_BUFFERS`. A real GPU keeps the staging copies
    /// (wgpu warns that mappable storage can be slow there).
    pub(super) direct_readback: bool,
    /// Messages of errors outside any scope, and of a lost device.
    errors: Arc<Mutex<Vec<String>>>,
}

impl GpuContext {
    /// Opens the adapter `name` asks for (see `adapter::select`) with its
    /// own limits; `force` shrinks the chunk limits (clamped to the real
    /// ones); `staged` keeps the staging copies even where the outputs
    /// could be mapped directly (for tests of both ways).
    pub(super) fn open(
        name: Option<&str>,
        force: Option<ChunkLimits>,
        staged: bool,
    ) -> Result<GpuContext> {
        let adapter = adapter::select(name)?;
        let summary = AdapterSummary::of(&adapter);
        let al = adapter.limits();
        let mappable = wgpu::Features::MAPPABLE_PRIMARY_BUFFERS;
        let direct_readback = !staged
            && adapter.get_info().device_type == wgpu::DeviceType::Cpu
            && adapter.features().contains(mappable);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("locspace"),
            required_features: if direct_readback {
                mappable
            } else {
                wgpu::Features::empty()
            },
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
        let real = ChunkLimits::of(&al);
        Ok(GpuContext {
            adapter: summary,
            device,
            queue,
            limits: force.map_or(real, |f| f.clamped_to(real)),
            max_buffer: al.max_buffer_size,
            uniform_align: al.min_uniform_buffer_offset_alignment.max(256) as u64,
            direct_readback,
            errors,
        })
    }

    /// The errors the callbacks collected since the last check, as one.
    pub(super) fn check_errors(&self, what: &str) -> Result<()> {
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

    /// Workgroups for `invocations`, within the dispatch limit (the shaders
    /// loop with a grid stride over the rest).
    pub(super) fn workgroups(&self, invocations: u64) -> u32 {
        invocations
            .div_ceil(WG as u64)
            .clamp(1, self.limits.max_workgroups as u64) as u32
    }

    /// A storage buffer of at least `size` bytes (never empty).
    pub(super) fn storage_buffer(
        &self,
        label: &str,
        size: u64,
        extra: wgpu::BufferUsages,
    ) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size.max(16).next_multiple_of(4),
            usage: wgpu::BufferUsages::STORAGE | extra,
            mapped_at_creation: false,
        })
    }

    /// A storage buffer holding `contents`.
    pub(super) fn storage_init(&self, label: &str, contents: &[u8]) -> wgpu::Buffer {
        use wgpu::util::DeviceExt;
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: wgpu::BufferUsages::STORAGE,
            })
    }

    /// A buffer the CPU maps to read what was copied into it.
    pub(super) fn readback_buffer(&self, label: &str, size: u64) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }
}

/// Maps every buffer for reading and waits until each one's callback ran:
/// the one readback of the device (every copy back to the host goes
/// through it). A map failed, or not done [`MAP_DEADLINE`] after the device
/// went idle, is an error.
pub(super) fn map_read(device: &wgpu::Device, bufs: &[&wgpu::Buffer]) -> Result<()> {
    let results: Arc<Mutex<Vec<Result<(), String>>>> = Arc::new(Mutex::new(Vec::new()));
    for b in bufs {
        let r = results.clone();
        b.slice(..).map_async(wgpu::MapMode::Read, move |res| {
            if let Ok(mut v) = r.lock() {
                v.push(res.map_err(|e| e.to_string()));
            }
        });
    }
    // Another thread polling the same device may be the one that runs
    // this call's callbacks, a moment after this poll returns (wgpu takes
    // the callbacks under its lock and runs them after): poll again until
    // they all ran (tests/all/gpu.rs and gpu_fitness.rs call from many
    // threads at once).
    let deadline = std::time::Instant::now() + MAP_DEADLINE;
    loop {
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| gpu_err("waiting for the GPU", e))?;
        let mapped = results
            .lock()
            .map_err(|_| gpu_err("mapping", "poisoned lock"))?
            .len();
        if mapped == bufs.len() {
            break;
        }
        if std::time::Instant::now() > deadline {
            return Err(Error::Gpu(format!(
                "only {mapped} of {} readback buffers were mapped {} s after the GPU finished",
                bufs.len(),
                MAP_DEADLINE.as_secs()
            )));
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let v = results
        .lock()
        .map_err(|_| gpu_err("mapping", "poisoned lock"))?;
    if let Some(Err(e)) = v.iter().find(|r| r.is_err()) {
        return Err(gpu_err("mapping the results", e));
    }
    Ok(())
}

/// How long [`map_read`] waits for the map callbacks of a call
/// once the device is idle.
const MAP_DEADLINE: std::time::Duration = std::time::Duration::from_secs(30);

/// Validation, out-of-memory and internal error scopes around one call.
pub(super) struct ErrorScopes {
    guards: Vec<wgpu::ErrorScopeGuard>,
}

/// Scopes left unpopped (a call that returns an error between the push and
/// the pop) are dropped innermost first: wgpu panics when a scope is popped
/// out of order, which would turn the call's error into a panic.
impl Drop for ErrorScopes {
    fn drop(&mut self) {
        while let Some(g) = self.guards.pop() {
            drop(g);
        }
    }
}

impl ErrorScopes {
    pub(super) fn push(device: &wgpu::Device) -> ErrorScopes {
        ErrorScopes {
            guards: vec![
                device.push_error_scope(wgpu::ErrorFilter::Validation),
                device.push_error_scope(wgpu::ErrorFilter::OutOfMemory),
                device.push_error_scope(wgpu::ErrorFilter::Internal),
            ],
        }
    }

    /// The errors of the scopes, as one.
    pub(super) fn pop(mut self, what: &str) -> Result<()> {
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
