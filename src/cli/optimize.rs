//! `locspace-gpu optimize`: not built yet.

use anyhow::Result;
use clap::Args;

#[derive(Args)]
pub struct OptimizeArgs {
    #[command(flatten)]
    pub scene: super::SceneArgs,
}

pub fn run(_args: OptimizeArgs) -> Result<i32> {
    anyhow::bail!("`optimize` is not implemented yet")
}
