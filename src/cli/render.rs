//! `navrl render`.

use clap::Args;

/// Arguments of `navrl render`.
#[derive(Debug, Args)]
pub struct RenderArgs {}

/// Runs `navrl render`.
pub fn run(_args: RenderArgs) -> anyhow::Result<()> {
    anyhow::bail!("`navrl render` is not implemented yet")
}
