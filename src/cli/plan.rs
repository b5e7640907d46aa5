//! `locspace-gpu plan`: not built yet.

use anyhow::Result;
use clap::Args;

#[derive(Args)]
pub struct PlanArgs {
    #[command(flatten)]
    pub scene: super::SceneArgs,
}

pub fn run(_args: PlanArgs) -> Result<i32> {
    anyhow::bail!("`plan` is not implemented yet")
}
