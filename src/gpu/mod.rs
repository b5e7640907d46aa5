//! The GPU path: wgpu device, WGSL pipelines and buffers (twins of
//! `visibility` and `layers`). Placeholder until the GPU path lands: every
//! call reports that no adapter is usable, so `auto` falls back to the CPU.

use crate::error::{Error, Result};
use crate::layers::Layers;
use crate::visibility::{Env, LandmarkGeom};
use serde::Serialize;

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

/// Every adapter found.
pub fn list_adapters() -> Vec<AdapterSummary> {
    Vec::new()
}

/// The adapter `auto` would take: `Some` for a hardware GPU, `None` when
/// only software adapters exist, an error when there is none at all.
pub fn auto_adapter(_name: Option<&str>) -> Result<Option<AdapterSummary>> {
    Err(Error::NoAdapter("the GPU path is not built yet".into()))
}

/// Pipelines and scene buffers on one device.
pub struct GpuEngine {
    adapter: AdapterSummary,
}

impl GpuEngine {
    /// Opens the adapter (by name substring, else the default) and uploads
    /// the scene.
    pub fn new(_env: &Env, _adapter: Option<&str>) -> Result<GpuEngine> {
        Err(Error::NoAdapter("the GPU path is not built yet".into()))
    }

    pub fn adapter(&self) -> &AdapterSummary {
        &self.adapter
    }

    /// Footprints of landmarks, computed by `shaders/visibility.wgsl`.
    pub fn footprints(&self, _env: &Env, _lms: &[LandmarkGeom]) -> Result<Vec<Vec<u32>>> {
        Err(Error::Gpu("not built yet".into()))
    }

    /// Layers from footprints, computed by `shaders/layers.wgsl`.
    pub fn layers(&self, _env: &Env, _fps: &[&[u32]], _with_masks: bool) -> Result<Layers> {
        Err(Error::Gpu("not built yet".into()))
    }
}
