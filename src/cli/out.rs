//! The output folder of the commands that write one generation (`build`,
//! `graph`, `plan`, `check-route`, `evaluate --nav2`): locked before the
//! work starts, given up on an interrupt.
//!
//! Testing aid, for the tests of the folder's swap only: the environment
//! variable `LOCSPACE_TEST_SWAP_STEP` = `pause:K` makes the run print
//! `swap step K: PATH` on stderr before the K-th step of its swap (counted
//! from 0) and wait there (for a test to kill it); `fail:K` fails that step
//! as a failed rename would.

use anyhow::Result;
use locspace::output::generation::{Generation, Phase, Step, SwapHook};
use std::path::Path;

/// The testing aid's variable (module docs).
pub const SWAP_STEP_VAR: &str = "LOCSPACE_TEST_SWAP_STEP";

/// Locks `dir` for a run of `command` and opens its generation.
pub fn begin(dir: &Path, command: &'static str) -> Result<Generation> {
    let g = Generation::begin(dir, command)?;
    Ok(match test_hook() {
        Some(h) => g.with_hook(h),
        None => g,
    })
}

/// The hook of [`SWAP_STEP_VAR`], when it is set.
fn test_hook() -> Option<SwapHook> {
    let v = std::env::var(SWAP_STEP_VAR).ok()?;
    let (what, k) = v.split_once(':')?;
    let k: usize = k.parse().ok()?;
    let pause = match what {
        "pause" => true,
        "fail" => false,
        _ => return None,
    };
    Some(Box::new(move |s: &Step| {
        if s.phase != Phase::Swap || s.index != k {
            return Ok(());
        }
        if !pause {
            return Err(std::io::Error::other(format!(
                "a failure injected by {SWAP_STEP_VAR}"
            )));
        }
        errln!("swap step {k}: {}", s.path.display());
        loop {
            std::thread::sleep(std::time::Duration::from_secs(1));
        }
    }))
}
