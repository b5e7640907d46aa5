//! The output folder: `--out` (declared once, [`OutArgs`]), its default
//! `out/KIND-SCENE`, and for the commands that write one generation
//! (`build`, `graph`, `plan`, `check-route`, `evaluate --nav2`) the folder
//! locked before the work starts and given up on an interrupt
//! ([`super::signal`]).
//!
//! Testing aid, for the tests of the folder's swap only: the environment
//! variable `LOCSPACE_TEST_SWAP_STEP` = `pause:K` makes the run print
//! `swap step K: PATH` on stderr before the K-th step of its swap (counted
//! from 0) and wait there (for a test to kill it); `fail:K` fails that step
//! as a failed rename would; `pause:begun` prints `begun: DIR` once the
//! folder is locked and waits there, before the work (for a test to
//! interrupt the run while it computes).

use anyhow::Result;
use clap::Args;
use locspace::output::generation::{Generation, Phase, Step, SwapHook};
use std::path::PathBuf;

/// The testing aid's variable (module docs).
pub const SWAP_STEP_VAR: &str = "LOCSPACE_TEST_SWAP_STEP";

/// `--out`.
#[derive(Args, Clone, Debug)]
pub struct OutArgs {
    /// Output folder (default out/KIND-SCENE: out/build-u_shape for `build` of the embedded hall; KIND is the command's name, `route` for check-route).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

impl OutArgs {
    /// The folder: `--out`, else `out/KIND-STEM`.
    pub fn dir(&self, kind: &str, scene: &super::SceneArgs) -> PathBuf {
        self.out
            .clone()
            .unwrap_or_else(|| PathBuf::from(format!("out/{kind}-{}", scene.stem())))
    }

    /// Locks the folder for a run of `command` (files named `kind` by
    /// default) and opens its generation, before the work: from then on an
    /// interrupt gives the run up (its files removed, the previous ones
    /// kept). `yaml`: the run names the folder in YAML (nav2's
    /// filters.yaml), which cannot hold a name that is not UTF-8.
    pub fn begin(
        &self,
        command: &'static str,
        kind: &str,
        scene: &super::SceneArgs,
        yaml: bool,
    ) -> Result<Generation> {
        let dir = self.dir(kind, scene);
        if yaml {
            locspace::output::nav2::check_folder(&dir)?;
        }
        let g = Generation::begin(&dir, command)?;
        let g = match test_hook() {
            Some(h) => g.with_hook(h),
            None => g,
        };
        super::signal::give_up_on_interrupt(&g);
        if std::env::var(SWAP_STEP_VAR).is_ok_and(|v| v == "pause:begun") {
            errln!("begun: {}", dir.display());
            loop {
                std::thread::sleep(std::time::Duration::from_secs(1));
            }
        }
        Ok(g)
    }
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
