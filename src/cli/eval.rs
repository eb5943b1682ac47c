//! `navrl eval`.

use clap::Args;

/// Arguments of `navrl eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {}

/// Runs `navrl eval`.
pub fn run(_args: EvalArgs) -> anyhow::Result<()> {
    anyhow::bail!("`navrl eval` is not implemented yet")
}
