//! `navrl plan`.

use clap::Args;

/// Arguments of `navrl plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {}

/// Runs `navrl plan`.
pub fn run(_args: PlanArgs) -> anyhow::Result<()> {
    anyhow::bail!("`navrl plan` is not implemented yet")
}
