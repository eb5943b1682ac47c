//! `navrl bench planner`.

use clap::Args;

/// Arguments of `navrl bench planner`.
#[derive(Debug, Args)]
pub struct BenchPlannerArgs {}

/// Runs `navrl bench planner`.
pub fn run(_args: BenchPlannerArgs) -> anyhow::Result<()> {
    anyhow::bail!("`navrl bench planner` is not implemented yet")
}
