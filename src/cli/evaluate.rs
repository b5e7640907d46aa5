//! `locspace-gpu evaluate`: not built yet.

use anyhow::Result;
use clap::Args;

#[derive(Args)]
pub struct EvaluateArgs {
    #[command(flatten)]
    pub scene: super::SceneArgs,
}

pub fn run(_args: EvaluateArgs) -> Result<i32> {
    anyhow::bail!("`evaluate` is not implemented yet")
}
