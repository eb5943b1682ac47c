//! The command line: one subcommand per job, each in its own file.
//!
//! Raw arguments are turned into resolved options here; the work itself lives
//! in the library. Only this module (and `main.rs`) uses `anyhow`.

mod bench;
mod completions;
mod eval;
mod export;
mod list;
mod plan;
mod prune;
mod render;
mod report;
mod select;
mod show;
mod sweep;
mod train;

use clap::{Parser, Subcommand};

/// navrl: train and evaluate deep-RL agents that drive a simulated Turtlebot2 from depth images.
#[derive(Debug, Parser)]
#[command(name = "navrl", version, about, long_about = None)]
pub struct Cli {
    /// The job to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Train an agent from a config file.
    Train(train::TrainArgs),
    /// Evaluate a trained agent (or the classical baseline) on a world's protocol.
    Eval(eval::EvalArgs),
    /// Write a trained agent's Q-network as an ONNX model (docs/ONNX.md).
    Export(export::ExportArgs),
    /// Render a depth image (and a top-down map) of a world.
    Render(render::RenderArgs),
    /// Plan and drive one episode with the classical baseline and draw it.
    Plan(plan::PlanArgs),
    /// Draw figures and tables for runs and evaluations.
    Report(report::ReportArgs),
    /// Choose among a run's checkpoints on a validation world (never a test world) and say which to evaluate.
    Select(select::SelectArgs),
    /// Free the disk finished runs keep only for a bit-exact --resume (`previous`, the replay buffer).
    Prune(prune::PruneArgs),
    /// Measure the speed of the simulator, the learner or the planner.
    Bench(bench::BenchArgs),
    /// List the configs and worlds available by name (shipped, and on disk here).
    List(list::ListArgs),
    /// Print a config with every default written out, or a world's file.
    Show(show::ShowArgs),
    /// Run a study (configs × seeds, evaluations, a report) here or on a SLURM cluster; `sweep status FILE` says what is done.
    Sweep(sweep::SweepArgs),
    /// Print a shell completion script, e.g. `navrl completions bash > ~/.local/share/bash-completion/completions/navrl`.
    Completions(completions::CompletionsArgs),
}

/// A count given on the command line that must be at least 1 (episodes, envs): 0 would
/// run nothing and still report a result.
fn at_least_one<T: std::str::FromStr + PartialOrd + From<u8>>(s: &str) -> Result<T, String> {
    let n: T = s.parse().map_err(|_| format!("`{s}` is not a whole number"))?;
    if n < T::from(1u8) {
        return Err("must be at least 1".into());
    }
    Ok(n)
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Train(args) => train::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Export(args) => export::run(args),
        Command::Render(args) => render::run(args),
        Command::Plan(args) => plan::run(args),
        Command::Report(args) => report::run(args),
        Command::Select(args) => select::run(args),
        Command::Prune(args) => prune::run(args),
        Command::Bench(args) => bench::run(args),
        Command::List(args) => list::run(args),
        Command::Show(args) => show::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Completions(args) => completions::run(args),
    }
}
