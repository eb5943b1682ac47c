//! `navrl prune`: frees what finished runs keep only for a bit-exact `--resume`.

use std::path::{Path, PathBuf};

use anyhow::bail;
use clap::Args;

use crate::resources::bytes;

/// Arguments of `navrl prune`.
#[derive(Debug, Args)]
pub struct PruneArgs {
    /// Run directories (not while they train).
    #[arg(required = true, value_name = "RUN")]
    pub runs: Vec<PathBuf>,
    /// Say what would be removed and remove nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Prune runs that did not finish their budget too (an interrupted run then resumes with an
    /// empty replay buffer, no longer bit-exact).
    #[arg(long)]
    pub unfinished: bool,
}

/// Runs `navrl prune`.
pub fn run(args: PruneArgs) -> anyhow::Result<()> {
    let verb = if args.dry_run { "would remove" } else { "removed" };
    let (mut total, mut pruned, mut failed) = (0u64, 0usize, 0usize);
    for run in &args.runs {
        if !crate::checkpoint::checkpoints_dir(run).is_dir() {
            if run.join("config.toml").is_file() {
                println!("{}: nothing to prune (no checkpoints/)", run.display());
            } else {
                eprintln!("{}: not a run directory (no config.toml, no checkpoints/)", run.display());
                failed += 1;
            }
            continue;
        }
        if let Some(reason) = unfinished(run).filter(|_| !args.unfinished) {
            eprintln!("{}: skipped, {reason}; pruning it would cost its bit-exact --resume (--unfinished prunes it anyway)", run.display());
            continue;
        }
        match crate::checkpoint::prune(run, args.dry_run) {
            Ok(p) if p.removed.is_empty() => println!("{}: nothing to prune", run.display()),
            Ok(p) => {
                let what: Vec<String> = p
                    .removed
                    .iter()
                    .map(|(path, b)| format!("{} ({})", path.strip_prefix(run).unwrap_or(path).display(), bytes(*b)))
                    .collect();
                println!("{}: {verb} {}", run.display(), what.join(", "));
                total += p.bytes();
                pruned += 1;
            }
            Err(e) => {
                eprintln!("{}: {e}", run.display());
                failed += 1;
            }
        }
    }
    let freed = if args.dry_run { "would free" } else { "freed" };
    println!("{freed} {} in {pruned} run(s); weights, snapshots and evaluations kept", bytes(total));
    if failed > 0 {
        bail!("{failed} of {} run(s) could not be pruned (above)", args.runs.len());
    }
    Ok(())
}

/// Why run directory `run` has not finished its budget (from `summary.json`), `None` when it has.
fn unfinished(run: &Path) -> Option<String> {
    match crate::train::record::how_stopped(run) {
        Ok(how) if how == "budget" => None,
        Ok(how) => Some(format!("its summary.json says it stopped: {how}")),
        Err(why) => Some(why),
    }
}
