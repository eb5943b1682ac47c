//! `navrl train`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Context;
use clap::Args;

use crate::config::Config;
use crate::train::{self, TrainOptions};

/// Arguments of `navrl train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Agent config: a name such as `quick` (./quick.toml, ./configs/quick.toml, else the
    /// shipped one; `navrl list configs`) or a path. Not needed with --resume.
    #[arg(long, value_name = "NAME_OR_FILE", required_unless_present = "resume")]
    pub config: Option<String>,
    /// Run directory (default: runs/<config>-<UTC timestamp>/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Seed of every random stream (overrides train.seed).
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Continue the run in DIR (a run directory or one of its checkpoints), bit-exactly.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["config", "out"])]
    pub resume: Option<PathBuf>,
    /// Stop with a checkpoint after N episodes of this session (resume later), N ≥ 1.
    #[arg(long, value_name = "N", value_parser = super::at_least_one::<u64>)]
    pub session_episodes: Option<u64>,
    /// With --resume: continue although the run's config.toml was edited since its
    /// checkpoint (the edits are listed; without this flag they are refused).
    #[arg(long)]
    pub allow_config_change: bool,
    /// No progress bar or log lines.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs `navrl train`.
pub fn run(args: TrainArgs) -> anyhow::Result<()> {
    if args.allow_config_change && args.resume.is_none() {
        anyhow::bail!("--allow-config-change applies to --resume only (a new run has no checkpoint to differ from)");
    }
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    // First Ctrl-C: finish the episode, checkpoint and exit cleanly (the resume is exact);
    // a second one exits at once, leaving the last periodic checkpoint.
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            eprintln!("second interrupt: exiting without a new checkpoint (--resume continues from the last one written)");
            std::process::exit(130);
        }
    });
    let opts = TrainOptions {
        out: args.out,
        runs_root: PathBuf::from("runs"),
        seed: args.seed,
        quiet: args.quiet,
        session_episodes: args.session_episodes,
        stop: Some(stop),
        skip_extras: false,
        allow_config_change: args.allow_config_change,
    };
    let outcome = match (&args.resume, &args.config) {
        (Some(dir), _) => train::resume(dir, &opts).with_context(|| format!("resuming {}", dir.display()))?,
        (None, Some(name)) => {
            let config = Config::find(name)?;
            train::train(&config, &opts)?
        }
        (None, None) => anyhow::bail!("give --config NAME_OR_FILE or --resume DIR"),
    };
    let s = &outcome.summary;
    println!(
        "{} {}: {} episodes, {} env steps, {} learner steps in {:.1} s ({:.1} env steps/s, {:.2} learner steps/s)",
        if outcome.interrupted { "stopped" } else { "finished" },
        s.config,
        s.episodes,
        s.env_steps,
        s.learner_steps,
        s.wall_time_s,
        s.env_steps_per_s,
        s.learner_steps_per_s
    );
    println!(
        "last {} episodes: collision {:.1}%, goal {:.1}%, mean return {:.2}",
        s.rolling_window.min(s.episodes as usize),
        s.final_collision_pct,
        s.final_goal_pct,
        s.final_mean_return
    );
    println!("run directory: {}", outcome.run_dir.display());
    println!("checkpoint:    {}", outcome.checkpoint.display());
    for note in &outcome.notes {
        println!("{note}");
    }
    if outcome.interrupted {
        println!("resume with: navrl train --resume {}", outcome.run_dir.display());
    }
    Ok(())
}
