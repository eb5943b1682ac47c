//! `navrl select`.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::eval::{self, select, EvalOptions, DEFAULT_EVAL_SEED};

/// Arguments of `navrl select`.
#[derive(Debug, Args)]
pub struct SelectArgs {
    /// Run directory: its final checkpoint and every snapshot it kept (`[train] snapshot_every`)
    /// are compared.
    #[arg(long, value_name = "RUN")]
    pub run: PathBuf,
    /// Validation world to compare them on: a name or a file; never a world the project reports
    /// as a test (obstacles_eval, circuit, navigation_eval, navigation_same, the procedural
    /// test suites). Default: the run's task's, obstacles_val for obstacle avoidance,
    /// procedural_navigation_val for a goal reward (negative, positive).
    #[arg(long, value_name = "NAME_OR_FILE")]
    pub world: Option<String>,
    /// Validation episodes per checkpoint (default: the world's eval_episodes), ≥ 1.
    #[arg(long, value_name = "N", value_parser = super::at_least_one::<usize>)]
    pub episodes: Option<usize>,
    /// Seed of the episode list.
    #[arg(long, value_name = "S", default_value_t = DEFAULT_EVAL_SEED)]
    pub seed: u64,
    /// How the agent acts: greedy, noisy or epsilon=E (as `navrl eval --act`).
    #[arg(long, value_name = "MODE", default_value = "greedy")]
    pub act: eval::ActMode,
    /// Parallel envs, ≥ 1.
    #[arg(long, value_name = "N", value_parser = super::at_least_one::<usize>)]
    pub envs: Option<usize>,
    /// Print the selection as one JSON object on the last line of stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `navrl select`.
pub fn run(args: SelectArgs) -> anyhow::Result<()> {
    if let Some(world) = &args.world {
        select::check_validation_world(world)?;
    }
    let (last, warning) = crate::checkpoint::find_verified_checkpoint(&args.run)?;
    if let Some(w) = warning {
        eprintln!("{w}");
    }
    let run = crate::checkpoint::run_of_checkpoint(&last)
        .with_context(|| format!("{} is not a run directory (a checkpoint inside a run's checkpoints/)", args.run.display()))?;
    let world = match args.world {
        Some(world) => world,
        None => {
            let reward = crate::config::Config::load(&run.join("config.toml"))?.env.reward;
            select::default_validation_world(reward).to_string()
        }
    };
    let last_episodes = crate::train::checkpoint::read_loop_state(&last)?.episodes;
    let stem = eval::world_stem(&world);
    // Oldest first; a snapshot at the final checkpoint's episode holds its weights.
    let mut candidates: Vec<(u64, PathBuf, PathBuf)> = crate::checkpoint::snapshots_before(&run, last_episodes)?
        .into_iter()
        .rev()
        .map(|path| {
            let episodes = crate::checkpoint::snapshot_episodes_of(&path).unwrap_or(0);
            let out = path.join(format!("eval-{stem}"));
            (episodes, path, out)
        })
        .collect();
    candidates.push((last_episodes, last.clone(), run.join(format!("eval-{stem}"))));
    if candidates.len() == 1 {
        eprintln!("note: {} kept no snapshots ([train] snapshot_every); its final checkpoint is the only candidate", run.display());
    }
    let template = EvalOptions {
        world: world.clone(),
        episodes: args.episodes,
        seed: args.seed,
        envs: args.envs.unwrap_or_else(eval::default_envs),
        out_dir: PathBuf::new(),
        act: args.act,
        collision_arc_deg: None,
        layouts: eval::Layouts::Suite,
    };
    eprintln!("judging {} checkpoints of {} on {world}", candidates.len(), run.display());
    let (mut done, total) = (0, candidates.len());
    let selection = select::select(&run, &candidates, &template, |c| {
        done += 1;
        let how = if c.reused { " (read from its eval.json)" } else { "" };
        eprintln!("[{done:>3}/{total}] episode {:>6}: {:5.1} % [{:5.1}, {:5.1}]{how}", c.trained_episodes, c.pct, c.ci95[0], c.ci95[1]);
    })?;
    let path = select::write(&selection, &stem)?;
    let chosen = &selection.candidates[selection.chosen];
    let last = selection.candidates.last().expect("the final checkpoint is a candidate");
    let rate = match selection.criterion {
        select::Criterion::Collision => "collision",
        select::Criterion::Goal => "goal",
    };
    println!(
        "chosen: {} (episode {}): {rate} {:.1} % [{:.1}, {:.1}] on {} over {} episodes; the final checkpoint (episode {}): {:.1} %",
        chosen.checkpoint.display(),
        chosen.trained_episodes,
        chosen.pct,
        chosen.ci95[0],
        chosen.ci95[1],
        selection.world,
        selection.episodes,
        last.trained_episodes,
        last.pct
    );
    // The test worlds of the task the validation world stands for.
    let tests = match selection.criterion {
        select::Criterion::Collision => "obstacles_eval",
        select::Criterion::Goal => "navigation_eval",
    };
    println!("evaluate it on a test world: navrl eval --checkpoint {} --world {tests}", chosen.checkpoint.display());
    eprintln!("wrote {}", path.display());
    if args.json {
        println!("{}", serde_json::to_string(&selection)?);
    }
    Ok(())
}
