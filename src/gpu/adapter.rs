//! Adapter choice, in one place: which wgpu backends are searched, which
//! adapter is preferred, which one a name asks for, and the environment
//! variables that steer it ([`ADAPTER_NAME_VAR`], [`BACKEND_VAR`]), all read
//! here and nowhere else. Never opens a device (that is `context`) and never
//! sets an environment variable: [`lavapipe_threads_value`] and
//! [`device_select_off_value`] only say what a program should set at its
//! start.

use crate::error::{Error, Result};
use serde::Serialize;

/// Environment variable naming the adapter to use (a case-insensitive
/// substring of its name) when the caller names none.
pub const ADAPTER_NAME_VAR: &str = "WGPU_ADAPTER_NAME";

/// Environment variable restricting the backends searched (wgpu's syntax:
/// `vulkan`, `gl`, `metal`, `dx12`, comma-separated).
pub const BACKEND_VAR: &str = "WGPU_BACKEND";

/// Environment variable giving lavapipe (Mesa's software Vulkan) its number
/// of threads.
pub const LAVAPIPE_THREADS_VAR: &str = "LP_NUM_THREADS";

/// The value a program should give [`LAVAPIPE_THREADS_VAR`] (every core), or
/// `None` when the user already set it.
///
/// Lavapipe may run compute on fewer threads than the machine has unless
/// told. The library never sets the variable itself (setting the process
/// environment is unsound once other threads may read it): the binary, and
/// benches or tests that time lavapipe, set it at process start, before any
/// thread is spawned and before the first adapter is asked for:
///
/// ```no_run
/// if let Some(n) = locspace::gpu::lavapipe_threads_value() {
///     // SAFETY: first statement of main, no other thread exists yet.
///     unsafe { std::env::set_var(locspace::gpu::LAVAPIPE_THREADS_VAR, n) };
/// }
/// ```
pub fn lavapipe_threads_value() -> Option<String> {
    if std::env::var_os(LAVAPIPE_THREADS_VAR).is_some() {
        return None;
    }
    let n = std::thread::available_parallelism().map_or(1, |n| n.get());
    Some(n.to_string())
}

/// Environment variable that turns Mesa's Vulkan device-select layer off.
pub const DEVICE_SELECT_OFF_VAR: &str = "NODEVICE_SELECT";

/// The variables through which a user steers Mesa's device-select layer
/// (and [`DEVICE_SELECT_OFF_VAR`] itself): when one is set, the layer is
/// the user's and stays as it is.
const DEVICE_SELECT_USER_VARS: [&str; 3] =
    [DEVICE_SELECT_OFF_VAR, "MESA_VK_DEVICE_SELECT", "DRI_PRIME"];

/// The variables of a Wayland session.
const WAYLAND_VARS: [&str; 2] = ["XDG_RUNTIME_DIR", "WAYLAND_DISPLAY"];

/// The value a program should give [`DEVICE_SELECT_OFF_VAR`] (`"1"`), or
/// `None` to leave the environment as it is.
///
/// Mesa's Vulkan device-select layer orders the physical devices so that
/// the display's GPU comes first, and to find it asks libwayland for the
/// Wayland display. Without a session (neither `XDG_RUNTIME_DIR` nor
/// `WAYLAND_DISPLAY` set: a headless machine, a container, CI) there is no
/// display to find, and libwayland prints `error: XDG_RUNTIME_DIR is
/// invalid or not set in the environment.` on every enumeration of the
/// adapters, an error line that is not ours and not an error. There the
/// layer is turned off, unless the user steers it (`NODEVICE_SELECT`,
/// `MESA_VK_DEVICE_SELECT`, `DRI_PRIME`). The adapter is chosen here in
/// any case ([`auto_adapter`]: by type, then by name with `--adapter`);
/// only the order among adapters of one type can differ without the layer.
/// Set by the binary at its start, like [`lavapipe_threads_value`].
pub fn device_select_off_value() -> Option<&'static str> {
    device_select_off_with(|v| std::env::var_os(v).is_some()).then_some("1")
}

/// [`device_select_off_value`]'s rule, on an environment given by whether
/// each variable is set.
fn device_select_off_with(set: impl Fn(&str) -> bool) -> bool {
    !DEVICE_SELECT_USER_VARS.iter().any(|v| set(v)) && !WAYLAND_VARS.iter().any(|v| set(v))
}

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

impl AdapterSummary {
    pub(super) fn of(a: &wgpu::Adapter) -> AdapterSummary {
        let info = a.get_info();
        let l = a.limits();
        AdapterSummary {
            name: info.name,
            backend: format!("{:?}", info.backend).to_lowercase(),
            device_type: device_type_name(info.device_type).into(),
            driver: [info.driver, info.driver_info]
                .into_iter()
                .filter(|s| !s.is_empty())
                .collect::<Vec<_>>()
                .join(" "),
            max_storage_buffer_binding_size: l.max_storage_buffer_binding_size,
            max_buffer_size: l.max_buffer_size,
            max_compute_workgroups_per_dimension: l.max_compute_workgroups_per_dimension,
            max_compute_invocations_per_workgroup: l.max_compute_invocations_per_workgroup,
        }
    }

    /// True for a hardware GPU (not a CPU rasteriser such as lavapipe).
    pub fn is_hardware(&self) -> bool {
        self.device_type != "cpu"
    }
}

fn device_type_name(t: wgpu::DeviceType) -> &'static str {
    match t {
        wgpu::DeviceType::DiscreteGpu => "discrete",
        wgpu::DeviceType::IntegratedGpu => "integrated",
        wgpu::DeviceType::VirtualGpu => "virtual",
        wgpu::DeviceType::Cpu => "cpu",
        wgpu::DeviceType::Other => "other",
    }
}

/// Preference: Discrete > Integrated > Other (virtual included) > Cpu, then
/// the native APIs before GL. Lower is better.
fn preference(a: &wgpu::Adapter) -> (u8, u8) {
    let info = a.get_info();
    let t = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu | wgpu::DeviceType::Other => 2,
        wgpu::DeviceType::Cpu => 3,
    };
    let b = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        _ => 1,
    };
    (t, b)
}

/// The backends searched: [`BACKEND_VAR`] when set, else every native API
/// and GL.
fn instance() -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = std::env::var(BACKEND_VAR)
        .ok()
        .as_deref()
        .map(wgpu::Backends::from_comma_list)
        .unwrap_or(
            wgpu::Backends::VULKAN
                | wgpu::Backends::GL
                | wgpu::Backends::METAL
                | wgpu::Backends::DX12,
        );
    wgpu::Instance::new(desc)
}

/// Every adapter, best first.
fn adapters(inst: &wgpu::Instance) -> Vec<wgpu::Adapter> {
    let mut list = pollster::block_on(inst.enumerate_adapters(wgpu::Backends::all()));
    list.sort_by_key(preference);
    list
}

/// The name asked for: the caller's, else [`ADAPTER_NAME_VAR`]; an empty
/// name asks for nothing.
fn wanted_name(name: Option<&str>) -> Option<String> {
    match name {
        Some(n) => Some(n.to_string()),
        None => std::env::var(ADAPTER_NAME_VAR).ok(),
    }
    .filter(|n| !n.is_empty())
}

/// The adapter whose name contains `name` (case-insensitive; `None`:
/// [`ADAPTER_NAME_VAR`]), else the preferred one. The one place adapters
/// are chosen.
pub(super) fn select(name: Option<&str>) -> Result<wgpu::Adapter> {
    let list = adapters(&instance());
    if list.is_empty() {
        return Err(Error::NoAdapter(
            "wgpu found no adapter (install a Vulkan driver, e.g. mesa-vulkan-drivers for the lavapipe software GPU)".into(),
        ));
    }
    let Some(name) = wanted_name(name) else {
        return list
            .into_iter()
            .next()
            .ok_or_else(|| Error::Internal("adapter list emptied".into()));
    };
    let want = name.to_lowercase();
    let names: Vec<String> = list
        .iter()
        .map(|a| {
            let i = a.get_info();
            format!("\"{}\" ({:?})", i.name, i.backend)
        })
        .collect();
    list.into_iter()
        .find(|a| a.get_info().name.to_lowercase().contains(&want))
        .ok_or_else(|| {
            Error::NoAdapter(format!(
                "no adapter name contains \"{name}\"; available: {}",
                names.join(", ")
            ))
        })
}

/// Every adapter found, best first.
pub fn list_adapters() -> Vec<AdapterSummary> {
    adapters(&instance())
        .iter()
        .map(AdapterSummary::of)
        .collect()
}

/// The adapter `auto` would take: `Some` for a hardware GPU, `None` when
/// only software adapters exist (or the named one is software), an error
/// when there is none at all (or none matches the name). `name` is a
/// case-insensitive substring of the adapter's name; `None` falls back to
/// [`ADAPTER_NAME_VAR`].
pub fn auto_adapter(name: Option<&str>) -> Result<Option<AdapterSummary>> {
    let a = AdapterSummary::of(&select(name)?);
    Ok(a.is_hardware().then_some(a))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The caller's name wins; an empty one asks for no particular adapter.
    #[test]
    fn the_callers_name_is_taken_as_given() {
        assert_eq!(wanted_name(Some("llvm")).as_deref(), Some("llvm"));
        assert_eq!(wanted_name(Some("")), None);
    }

    /// The device-select layer is turned off only without a Wayland session
    /// and when the user does not steer it.
    #[test]
    fn the_device_select_layer_is_turned_off_only_headless_and_unsteered() {
        let env = |set: &'static [&'static str]| move |v: &str| set.contains(&v);
        assert!(device_select_off_with(env(&[])));
        assert!(device_select_off_with(env(&["DISPLAY", "HOME"])));
        assert_eq!(DEVICE_SELECT_USER_VARS.len() + WAYLAND_VARS.len(), 5);
        for &v in DEVICE_SELECT_USER_VARS.iter().chain(&WAYLAND_VARS) {
            let one: &'static [&'static str] = Box::leak(vec![v].into_boxed_slice());
            assert!(!device_select_off_with(env(one)), "{v} set");
        }
    }
}
