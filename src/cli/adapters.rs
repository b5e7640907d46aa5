//! `locspace-gpu adapters`: what wgpu finds and what `auto` would take.

use anyhow::Result;

pub fn run() -> Result<i32> {
    let list = locspace::gpu::list_adapters();
    if list.is_empty() {
        outln!(
            "no wgpu adapter found: every command runs on the CPU (install a Vulkan driver, e.g. mesa-vulkan-drivers, for a software GPU)"
        );
    }
    for (n, a) in list.iter().enumerate() {
        outln!(
            "[{n}] {} ({}, {}, driver {})",
            a.name,
            a.device_type,
            a.backend,
            a.driver
        );
        outln!(
            "    max storage binding {} MiB, max buffer {} MiB, {} workgroups per dimension, {} invocations per workgroup",
            a.max_storage_buffer_binding_size >> 20,
            a.max_buffer_size >> 20,
            a.max_compute_workgroups_per_dimension,
            a.max_compute_invocations_per_workgroup
        );
    }
    match locspace::gpu::auto_adapter(None) {
        Ok(Some(a)) => outln!("auto picks: gpu ({})", a.name),
        Ok(None) => outln!(
            "auto picks: cpu (only software adapters; the CPU path is faster on them; --backend gpu uses one)"
        ),
        Err(e) => outln!("auto picks: cpu ({e})"),
    }
    Ok(0)
}
