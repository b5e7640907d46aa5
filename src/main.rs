//! `locspace-gpu`: the command line. Parses flags, calls the library,
//! reports; all logic lives in the library. Exit codes: 0 success; 1 a
//! failure while computing; 2 bad input (scene file, flags, queries, an
//! output folder that cannot be used); 3 (`plan`) no reliable path; 4
//! (`check-route`) a route partly lost, (`optimize --target`) a target no n
//! reaches; 130 stopped by Ctrl-C, SIGTERM or SIGHUP (a sweep's state saved,
//! an output folder left with the previous run's files: `cli::signal`).

mod cli;

fn main() {
    lavapipe_threads();
    quiet_device_select();
    std::process::exit(cli::run());
}

/// Without a Wayland session, Mesa's Vulkan device-select layer makes
/// libwayland print an `error:` line about XDG_RUNTIME_DIR each time the
/// adapters are listed; the layer is turned off there, unless the user
/// steers it (`locspace::gpu::device_select_off_value` says when). Set here,
/// first thing, while the process has one thread.
fn quiet_device_select() {
    if let Some(v) = locspace::gpu::device_select_off_value() {
        // SAFETY: no other thread exists yet, so nothing reads the
        // environment concurrently.
        unsafe { std::env::set_var(locspace::gpu::DEVICE_SELECT_OFF_VAR, v) };
    }
}

/// Lavapipe (Mesa's software Vulkan) runs compute on one thread unless
/// LP_NUM_THREADS is set: give it every core, unless the user chose. Set
/// here, first thing, while the process has one thread; the library never
/// sets the environment.
fn lavapipe_threads() {
    if let Some(n) = locspace::gpu::lavapipe_threads_value() {
        // SAFETY: no other thread exists yet, so nothing reads the
        // environment concurrently.
        unsafe { std::env::set_var(locspace::gpu::LAVAPIPE_THREADS_VAR, n) };
    }
}
