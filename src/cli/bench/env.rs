//! `navrl bench env`.

use clap::Args;

/// Arguments of `navrl bench env`.
#[derive(Debug, Args)]
pub struct BenchEnvArgs {}

/// Runs `navrl bench env`.
pub fn run(_args: BenchEnvArgs) -> anyhow::Result<()> {
    anyhow::bail!("`navrl bench env` is not implemented yet")
}
