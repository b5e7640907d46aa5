//! Testing aid, for the tests of interrupts and locks only: with the
//! environment variable `LOCSPACE_TEST_PAUSE` set to events separated by
//! commas, the run stops at each of them, prints `paused: EVENT` on stderr
//! and waits for a line on stdin (or its end) before it goes on. So a test
//! acts (a signal, a second run into the folder) at a known step of the
//! run, whatever the machine's speed, instead of sleeping and polling.
//! Unset it does nothing.
//!
//! Events of `optimize`: `started`, the first time the sweep asks whether
//! to stop (the folder locked, its state saved before its first run,
//! Ctrl-C caught); `stopping`, once a stop was asked (Ctrl-C) and before the
//! sweep saves its state.

use std::io::BufRead;
use std::sync::OnceLock;

/// The testing aid's variable (module docs).
pub const PAUSE_VAR: &str = "LOCSPACE_TEST_PAUSE";

/// Pauses at `event` when [`PAUSE_VAR`] names it (module docs).
pub fn at(event: &str) {
    static EVENTS: OnceLock<Vec<String>> = OnceLock::new();
    let events = EVENTS.get_or_init(|| {
        std::env::var(PAUSE_VAR)
            .map(|v| v.split(',').map(|e| e.trim().to_string()).collect())
            .unwrap_or_default()
    });
    if events.iter().any(|e| e == event) {
        errln!("paused: {event}");
        let mut line = String::new();
        let _ = std::io::stdin().lock().read_line(&mut line);
    }
}
