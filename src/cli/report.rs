//! `navrl report`.

use std::path::PathBuf;

use clap::Args;

use crate::report::{default_out_dir, write_report_with, ReportOptions};

/// Arguments of `navrl report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// Training run directories (each with episodes.csv, and summary.json when finished).
    /// Runs whose summary.json has the same `config` are drawn as seeds of one experiment.
    /// `eval.json` files inside them are picked up as well.
    #[arg(value_name = "RUN_DIR")]
    pub runs: Vec<PathBuf>,
    /// Evaluation JSON files written by `navrl eval` (repeatable).
    #[arg(long = "eval", value_name = "EVAL_JSON", num_args = 1..)]
    pub evals: Vec<PathBuf>,
    /// Output directory for report.md and the PNG/SVG figures
    /// [default: RUN_DIR/figures for one run, ./report otherwise].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Report each run's checkpoint that `navrl select` chose (RUN/select-<world>.json): its
    /// evaluations (`navrl eval --checkpoint RUN/checkpoints/epN`) instead of the final
    /// checkpoint's, labelled "checkpoint chosen on <world>", without the validation world's own rate.
    #[arg(long)]
    pub selected: bool,
    /// Moving-average window of the training curves, episodes.
    #[arg(long, default_value_t = 100, value_name = "EPISODES")]
    pub window: usize,
    /// Evaluation trajectories drawn per agent on each map.
    #[arg(long, default_value_t = 20, value_name = "EPISODES")]
    pub map_episodes: usize,
}

/// Runs `navrl report`.
pub fn run(args: ReportArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.window >= 1, "--window must be at least 1 episode");
    let out = args.out.clone().unwrap_or_else(|| default_out_dir(&args.runs));
    let opts = ReportOptions { window: args.window, map_episodes: args.map_episodes, selected: args.selected, ..ReportOptions::default() };
    let summary = write_report_with(&args.runs, &args.evals, &out, &opts)?;
    for note in &summary.notes {
        eprintln!("note: {note}");
    }
    println!("wrote {} figures (PNG + SVG) and {}", summary.figures.len(), summary.report_md.display());
    Ok(())
}
