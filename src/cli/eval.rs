//! `navrl eval`.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};

use crate::eval::{self, EvalOptions, DEFAULT_EVAL_SEED};

/// Which policy drives the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PolicyArg {
    /// The trained agent, greedy (mean weights, no noise).
    Agent,
    /// The classical baseline: A* on the known map, QP smoothing, DWA.
    Baseline,
    /// Uniformly random discrete actions (seeded per episode): the floor to beat.
    Random,
    /// A privileged reactive search over the discrete actions with the full laser ring and
    /// the map (docs/EVALUATION.md): the ceiling to read beside the floor.
    Oracle,
}

/// Which layouts a procedural evaluation plays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LayoutsArg {
    /// The world's fixed evaluation list (a test suite: layouts no training draws).
    Suite,
    /// The first layouts the agent's run trained on.
    Training,
}

/// How an ensemble's checkpoints choose together (`--ensemble-rule`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EnsembleRuleArg {
    /// The argmax of their mean Q (one confident checkpoint can outweigh the rest).
    MeanQ,
    /// A majority of their greedy actions, ties going to the larger mean Q (one checkpoint
    /// cannot overturn the others).
    Vote,
}

/// Arguments of `navrl eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Run directory or checkpoint directory (default: the newest run under --runs). Several
    /// (`--checkpoint A B ...`, e.g. a run's last snapshots) act as one ensemble: each step the
    /// argmax of their mean Q (their [env] must agree; docs/EVALUATION.md).
    #[arg(long, value_name = "RUN_OR_DIR", num_args = 1..)]
    pub checkpoint: Vec<PathBuf>,
    /// Act on the mean Q of N checkpoints of one run, N ≥ 2: the one --checkpoint names
    /// (default: the run's final checkpoint) and the N − 1 newest snapshots before it (kept by
    /// `[train] snapshot_every`).
    #[arg(long, value_name = "N", value_parser = at_least_two)]
    pub ensemble: Option<usize>,
    /// How an ensemble (--ensemble N, or several --checkpoint) chooses each action: mean-q,
    /// the argmax of the members' mean Q (the default), or vote, the action most members
    /// pick, ties going to the larger mean Q (docs/EVALUATION.md).
    #[arg(long, value_enum, value_name = "RULE")]
    pub ensemble_rule: Option<EnsembleRuleArg>,
    /// World to evaluate on: a name (obstacles_eval, circuit, navigation_eval; `navrl list worlds`) or a file.
    #[arg(long, value_name = "NAME_OR_FILE")]
    pub world: String,
    /// Episodes (default: the world's eval_episodes), ≥ 1.
    #[arg(long, value_name = "N", value_parser = super::at_least_one::<usize>)]
    pub episodes: Option<usize>,
    /// Seed of the episode list (evaluation seeds never overlap training seeds).
    #[arg(long, value_name = "S", default_value_t = DEFAULT_EVAL_SEED)]
    pub seed: u64,
    /// The policy to evaluate.
    #[arg(long, value_enum, default_value_t = PolicyArg::Agent)]
    pub policy: PolicyArg,
    /// How the agent acts: greedy (mean weights only), noisy (Rainbow's noisy layers
    /// sampled every step) or epsilon=E (random with probability E, e.g. epsilon=0.01).
    #[arg(long, value_name = "MODE", default_value = "greedy")]
    pub act: crate::eval::ActMode,
    /// Agent config (name or file) whose [env] the baseline, the random policy or the oracle
    /// uses (default: simple_rainbow; for the random policy and the oracle on a world with
    /// goals, negative_rainbow).
    #[arg(long, value_name = "NAME_OR_FILE")]
    pub config: Option<String>,
    /// Count collisions on the laser beams within ±DEG/2 of straight ahead only (default: the
    /// whole ring, 360, the protocol's, whatever arc the agent trained with; docs/EVALUATION.md).
    #[arg(long, value_name = "DEG", value_parser = collision_arc)]
    pub collision_arc_deg: Option<f32>,
    /// A procedural world's layouts: `suite`, its fixed list of layouts no training draws, or
    /// `training`, the first layouts the agent's run trained on, under the world's rules (the
    /// training-distribution rate; docs/EVALUATION.md).
    #[arg(long, value_enum, default_value_t = LayoutsArg::Suite)]
    pub layouts: LayoutsArg,
    /// Parallel envs (each plays a fixed share of the episode list), ≥ 1.
    #[arg(long, value_name = "N", value_parser = super::at_least_one::<usize>)]
    pub envs: Option<usize>,
    /// Output directory (default: <run>/eval-<world>/, or runs/{baseline,random}/eval-<world>/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Where runs are looked for.
    #[arg(long, value_name = "DIR", default_value = "runs")]
    pub runs: PathBuf,
    /// Print the report as one JSON object on the last line of stdout.
    #[arg(long)]
    pub json: bool,
}

impl EvalArgs {
    /// The evaluation these arguments ask for, with its envs, output directory and layouts.
    fn options(&self, envs: usize, out_dir: PathBuf, layouts: eval::Layouts) -> EvalOptions {
        EvalOptions {
            world: self.world.clone(),
            episodes: self.episodes,
            seed: self.seed,
            envs,
            out_dir,
            act: self.act,
            collision_arc_deg: self.collision_arc_deg,
            layouts,
        }
    }
}

/// The episodes the agent's run had played at its checkpoint (`loop.json`; for a snapshot,
/// fewer than the run's): `--layouts training` plays only layouts the run had met by then.
fn run_episodes(loaded: &eval::LoadedAgent) -> anyhow::Result<u64> {
    let state = crate::train::checkpoint::read_loop_state(&loaded.checkpoint)
        .with_context(|| format!("--layouts training reads the episodes of {}", loaded.checkpoint.display()))?;
    Ok(state.episodes)
}

/// The `n` − 1 newest snapshots of `first`'s run before it, for `--ensemble n`.
fn ensemble_snapshots(first: &eval::LoadedAgent, n: usize) -> anyhow::Result<Vec<PathBuf>> {
    let run = crate::checkpoint::run_of_checkpoint(&first.checkpoint)
        .with_context(|| format!("--ensemble {n}: {} is not a checkpoint inside a run's checkpoints/", first.checkpoint.display()))?;
    let episodes = crate::train::checkpoint::read_loop_state(&first.checkpoint)?.episodes;
    let mut snapshots = crate::checkpoint::snapshots_before(&run, episodes)?;
    if snapshots.len() < n - 1 {
        anyhow::bail!(
            "--ensemble {n} needs {} snapshots of {} before episode {episodes}; it has {} (a run keeps them with [train] snapshot_every)",
            n - 1,
            run.display(),
            snapshots.len()
        );
    }
    snapshots.truncate(n - 1);
    Ok(snapshots)
}

fn at_least_two(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if n >= 2 => Ok(n),
        Ok(_) => Err("an ensemble has at least 2 checkpoints".into()),
        Err(_) => Err(format!("`{s}` is not a whole number")),
    }
}

fn collision_arc(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v.is_finite() && (1.0..=360.0).contains(&v) => Ok(v),
        _ => Err(format!("expected degrees in 1..=360, got `{s}`")),
    }
}

/// Runs `navrl eval`.
pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    let envs = args.envs.unwrap_or_else(eval::default_envs);
    let report = match args.policy {
        PolicyArg::Agent => {
            let targets = if args.checkpoint.is_empty() {
                let run = crate::train::newest_run(&args.runs)
                    .with_context(|| format!("no --checkpoint given and no run with a checkpoint under {}", args.runs.display()))?;
                eprintln!("evaluating the newest run: {}", run.display());
                vec![run]
            } else {
                args.checkpoint.clone()
            };
            let mut members = Vec::new();
            for target in &targets {
                let m = eval::load_checkpoint(target, &args.world)?;
                if let Some(w) = &m.warning {
                    eprintln!("{w}");
                }
                members.push(m);
            }
            if let Some(n) = args.ensemble {
                if members.len() != 1 {
                    anyhow::bail!(
                        "--ensemble {n} takes its checkpoints from one run's snapshots; give one --checkpoint, not {}",
                        members.len()
                    );
                }
                for snapshot in ensemble_snapshots(&members[0], n)? {
                    members.push(eval::load_checkpoint(&snapshot, &args.world)?);
                }
            }
            let networks: usize = members.iter().map(|m| m.learners.len()).sum();
            if args.ensemble_rule.is_some() && networks < 2 {
                anyhow::bail!(
                    "--ensemble-rule chooses among several networks; give --ensemble N, several --checkpoint, or a checkpoint \
                     of an `[agent] ensemble` run"
                );
            }
            let loaded = members.remove(0);
            let rule = match args.ensemble_rule {
                Some(EnsembleRuleArg::Vote) => eval::EnsembleRule::Vote,
                Some(EnsembleRuleArg::MeanQ) | None => eval::EnsembleRule::MeanQ,
            };
            for m in &members {
                if m.config.env != loaded.config.env
                    || m.config.agent.algo != loaded.config.agent.algo
                    || m.config.agent.members() != loaded.config.agent.members()
                {
                    anyhow::bail!(
                        "--checkpoint {} and {} cannot act as one ensemble: their [env], algorithm or [agent] ensemble differ",
                        loaded.checkpoint.display(),
                        m.checkpoint.display()
                    );
                }
                if args.layouts == LayoutsArg::Training && m.run_dir != loaded.run_dir {
                    anyhow::bail!("--layouts training plays one run's layouts; the ensemble's checkpoints come from several runs");
                }
            }
            let layouts = match args.layouts {
                LayoutsArg::Suite => eval::Layouts::Suite,
                LayoutsArg::Training => {
                    eval::Layouts::Training { run_seed: loaded.config.train.seed, run_episodes: run_episodes(&loaded)? }
                }
            };
            let mut suffix = if args.layouts == LayoutsArg::Training { "-training" } else { "" }.to_string();
            if !members.is_empty() {
                suffix += &format!("-ensemble{}", members.len() + 1);
            }
            if rule == eval::EnsembleRule::Vote && networks > 1 {
                suffix += "-vote";
            }
            // A snapshot's evaluation goes beside it, where `navrl report` does not pool it with
            // the run's own (final) evaluations.
            let snapshot = crate::checkpoint::snapshot_episodes_of(&loaded.checkpoint).is_some();
            let home = if snapshot { &loaded.checkpoint } else { &loaded.run_dir };
            let out = args.out.clone().unwrap_or_else(|| home.join(format!("eval-{}{suffix}", eval::world_stem(&args.world))));
            let opts = args.options(envs, out.clone(), layouts);
            let trained_arc = loaded.config.env.collision_arc_deg;
            if args.collision_arc_deg.is_none() && trained_arc < eval::PROTOCOL_COLLISION_ARC_DEG {
                eprintln!(
                    "note: the agent trained with collisions on a {trained_arc}° front arc; this evaluation counts the whole ring \
                     (the protocol's); --collision-arc-deg {trained_arc} counts its own"
                );
            }
            let checkpoints: Vec<PathBuf> =
                std::iter::once(loaded.checkpoint.clone()).chain(members.iter().map(|m| m.checkpoint.clone())).collect();
            let mut learners: Vec<crate::nn::Learner> =
                std::iter::once(loaded.learners).chain(members.into_iter().map(|m| m.learners)).flatten().collect();
            let report = eval::evaluate_ensemble(&loaded.config, &mut learners, &checkpoints, rule, &opts)?;
            eprintln!("wrote {}", out.join("eval.json").display());
            report
        }
        PolicyArg::Baseline | PolicyArg::Random | PolicyArg::Oracle => {
            if args.ensemble.is_some() || args.ensemble_rule.is_some() {
                anyhow::bail!("--ensemble and --ensemble-rule combine a trained agent's checkpoints (--policy agent)");
            }
            // The random policy's default config has a goal reward on goal worlds, so that
            // reaching the goal ends its episodes as it does for the navigation agents.
            let goal_world = args.policy != PolicyArg::Baseline && !crate::sim::World::load(&args.world)?.goals.is_empty();
            let default_cfg = if goal_world { "negative_rainbow" } else { "simple_rainbow" };
            let env_cfg = eval::baseline_env_config(args.config.as_deref().unwrap_or(default_cfg))?;
            let name = match args.policy {
                PolicyArg::Baseline => "baseline",
                PolicyArg::Random => "random",
                _ => "oracle",
            };
            let out = args.out.clone().unwrap_or_else(|| args.runs.join(name).join(format!("eval-{}", eval::world_stem(&args.world))));
            let layouts = match args.layouts {
                LayoutsArg::Suite => eval::Layouts::Suite,
                // Training layouts are a run's: these policies have none.
                LayoutsArg::Training => anyhow::bail!("--layouts training needs a trained agent (--policy agent)"),
            };
            let opts = args.options(envs, out.clone(), layouts);
            let report = match args.policy {
                PolicyArg::Baseline => {
                    eval::evaluate_baseline(&env_cfg.actions, &opts, &eval::BaselineOptions::new(crate::planner::Envelope::Agent))?
                }
                PolicyArg::Oracle => eval::evaluate_oracle(&env_cfg, &opts)?,
                _ => eval::evaluate_random(&env_cfg, &opts)?,
            };
            eprintln!("wrote {}", out.join("eval.json").display());
            report
        }
    };
    println!("{}", report.table());
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    }
    Ok(())
}
