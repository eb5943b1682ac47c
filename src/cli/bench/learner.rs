//! `navrl bench learner`.

use clap::Args;

/// Arguments of `navrl bench learner`.
#[derive(Debug, Args)]
pub struct BenchLearnerArgs {}

/// Runs `navrl bench learner`.
pub fn run(_args: BenchLearnerArgs) -> anyhow::Result<()> {
    anyhow::bail!("`navrl bench learner` is not implemented yet")
}
