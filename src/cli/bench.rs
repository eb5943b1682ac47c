//! `navrl bench`: throughput of the simulator, the learner and the planner.

mod env;
mod learner;
mod planner;

use clap::{Args, Subcommand};

/// Arguments of `navrl bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// What to measure.
    #[command(subcommand)]
    pub target: BenchTarget,
}

/// The benchmark targets.
#[derive(Debug, Subcommand)]
pub enum BenchTarget {
    /// Environment steps per second, split by stage (physics, render, laser, other).
    Env(env::BenchEnvArgs),
    /// Learner step and acting latency of the Q-networks.
    Learner(learner::BenchLearnerArgs),
    /// Plans per second and control steps per second of the classical baseline.
    Planner(planner::BenchPlannerArgs),
}

/// Runs `navrl bench`.
pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    match args.target {
        BenchTarget::Env(a) => env::run(a),
        BenchTarget::Learner(a) => learner::run(a),
        BenchTarget::Planner(a) => planner::run(a),
    }
}
