//! `navrl train`.

use clap::Args;

/// Arguments of `navrl train`.
#[derive(Debug, Args)]
pub struct TrainArgs {}

/// Runs `navrl train`.
pub fn run(_args: TrainArgs) -> anyhow::Result<()> {
    anyhow::bail!("`navrl train` is not implemented yet")
}
