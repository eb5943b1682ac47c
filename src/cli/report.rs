//! `navrl report`.

use clap::Args;

/// Arguments of `navrl report`.
#[derive(Debug, Args)]
pub struct ReportArgs {}

/// Runs `navrl report`.
pub fn run(_args: ReportArgs) -> anyhow::Result<()> {
    anyhow::bail!("`navrl report` is not implemented yet")
}
