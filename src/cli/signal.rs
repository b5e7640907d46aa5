//! Ctrl-C, SIGTERM and SIGHUP (systemd, docker, `timeout`, a closed
//! terminal): one handler for the process (the `ctrlc` crate with its
//! `termination` feature), installed before any command runs; what it does
//! is set by the command. By default the run ends at once (exit 130); a run
//! writing a generation gives it up first (its staging folder removed, the
//! previous files kept, the lock released: [`give_up_on_interrupt`]); a
//! sweep saves its state and stops at its next step (`optimize`).

use locspace::output::generation::{FolderHolds, Generation};
use std::sync::Mutex;

/// The exit code of a run stopped by Ctrl-C, SIGTERM or SIGHUP (the handler
/// cannot tell them apart).
pub const INTERRUPTED: i32 = 130;

type Action = Box<dyn FnMut() + Send>;

/// What an interrupt does now; `None`: end the run at once.
static ACTION: Mutex<Option<Action>> = Mutex::new(None);

/// Installs the handler (once, first thing).
pub fn install() {
    let _ = ctrlc::set_handler(|| {
        let mut action = ACTION.lock().unwrap_or_else(|e| e.into_inner());
        match action.as_mut() {
            Some(f) => f(),
            None => {
                errln!("interrupted");
                std::process::exit(INTERRUPTED);
            }
        }
    });
}

/// From now on an interrupt calls `f` (each time; `f` ends the process or
/// returns to let the run stop by itself).
pub fn on_interrupt(f: impl FnMut() + Send + 'static) {
    *ACTION.lock().unwrap_or_else(|e| e.into_inner()) = Some(Box::new(f));
}

/// From now on an interrupt gives `g` up (after a swap under way, which is
/// never cut short), says what its folder holds, and ends the run.
pub fn give_up_on_interrupt(g: &Generation) {
    let (interrupt, dir) = (g.interrupt(), g.dir().to_path_buf());
    on_interrupt(move || {
        let given = interrupt.give_up();
        match given.holds {
            FolderHolds::Previous => errln!(
                "interrupted: {} holds the previous run's files as they were (none of this run's)",
                dir.display()
            ),
            FolderHolds::ThisRun => errln!(
                "interrupted once this run's files were all written to {}",
                dir.display()
            ),
        }
        std::process::exit(INTERRUPTED);
    });
}
