//! `locspace-gpu graph`: not built yet.

use anyhow::Result;
use clap::Args;

#[derive(Args)]
pub struct GraphArgs {
    #[command(flatten)]
    pub scene: super::SceneArgs,
}

pub fn run(_args: GraphArgs) -> Result<i32> {
    anyhow::bail!("`graph` is not implemented yet")
}
