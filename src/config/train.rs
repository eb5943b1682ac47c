//! The `[train]` table of an agent config: budget, seed, checkpoints, logging.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::invalid;
use crate::error::Result;

/// The `[train]` table as written.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawTrainConfig {
    pub episodes: Option<u64>,
    pub env_steps: Option<u64>,
    pub seed: Option<u64>,
    pub checkpoint_every: Option<u64>,
    pub checkpoint_replay: Option<bool>,
    pub snapshot_every: Option<u64>,
    pub report: Option<bool>,
    pub eval_world: Option<String>,
    pub eval_episodes: Option<usize>,
    pub log_every_s: Option<f64>,
    pub rolling_window: Option<usize>,
    pub diagnostics_every: Option<u64>,
    pub budget_counts_warmup: Option<bool>,
}

/// The resolved `[train]` table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrainConfig {
    /// Stop after this many episodes (`None`: no episode limit). At least one of
    /// `episodes` / `env_steps` is required; training stops at whichever comes first.
    /// Unless `budget_counts_warmup`, only episodes that begin after the random warm-up
    /// count: the paper's 1500 episodes are learning episodes (docs/RESULTS.md).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub episodes: Option<u64>,
    /// Stop after this many env steps (checked at episode ends; `None`: no step limit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub env_steps: Option<u64>,
    /// Seed of every random stream of the run (env resets, acting, replay sampling,
    /// network init and noise). Default 0. Overridden by `navrl train --seed`.
    pub seed: u64,
    /// Episodes between checkpoints; 0 = only at the end (and on Ctrl-C). Default 100.
    pub checkpoint_every: u64,
    /// Whether checkpoints include the replay buffer and sum tree (needed for a
    /// bit-exact `--resume`). Default true.
    pub checkpoint_replay: bool,
    /// Episodes between snapshots (`checkpoints/ep<N>/`: the weights without the replay
    /// buffer, kept for evaluating the policy of that moment); `None` = none. Default none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub snapshot_every: Option<u64>,
    /// Draw the training figures into `figures/` when training ends. Default false.
    pub report: bool,
    /// World evaluated (greedy policy) when training ends, e.g. `obstacles_eval`;
    /// empty = no evaluation. Default: none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eval_world: Option<String>,
    /// Episodes of that evaluation (default: the world's own `eval_episodes`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub eval_episodes: Option<usize>,
    /// Seconds between plain log lines when stderr is not a terminal. Default 10.
    pub log_every_s: f64,
    /// Episodes in the rolling collision/goal rates shown while training. Default 100.
    pub rolling_window: usize,
    /// Learner steps per row of the run's `diagnostics.csv` (each row holds means over its
    /// block), ≥ 1. Default 100.
    pub diagnostics_every: u64,
    /// Whether the episodes of the random warm-up count toward `episodes` (and the
    /// schedules' progress). Default false: the budget counts learning episodes only.
    /// `env_steps` always counts every step, warm-up included.
    pub budget_counts_warmup: bool,
}

impl TrainConfig {
    /// Resolves and validates `raw`, from the file `path` whose text is `text`.
    pub fn resolve(raw: RawTrainConfig, path: &Path, text: &str) -> Result<TrainConfig> {
        let bad = |field: &str, msg: String| invalid(path, text, &format!("train.{field}"), msg);
        let cfg = TrainConfig {
            episodes: raw.episodes,
            env_steps: raw.env_steps,
            seed: raw.seed.unwrap_or(0),
            checkpoint_every: raw.checkpoint_every.unwrap_or(100),
            checkpoint_replay: raw.checkpoint_replay.unwrap_or(true),
            snapshot_every: raw.snapshot_every,
            report: raw.report.unwrap_or(false),
            eval_world: raw.eval_world.filter(|w| !w.is_empty()),
            eval_episodes: raw.eval_episodes,
            log_every_s: raw.log_every_s.unwrap_or(10.0),
            rolling_window: raw.rolling_window.unwrap_or(100),
            diagnostics_every: raw.diagnostics_every.unwrap_or(100),
            budget_counts_warmup: raw.budget_counts_warmup.unwrap_or(false),
        };
        if cfg.episodes.is_none() && cfg.env_steps.is_none() {
            return Err(bad("episodes", "a budget is required: `episodes = N` and/or `env_steps = N`".into()));
        }
        if cfg.episodes == Some(0) {
            return Err(bad("episodes", "must be at least 1".into()));
        }
        if cfg.env_steps == Some(0) {
            return Err(bad("env_steps", "must be at least 1".into()));
        }
        if cfg.snapshot_every == Some(0) {
            return Err(bad("snapshot_every", "must be at least 1 (episodes between snapshots; leave it out for none)".into()));
        }
        if cfg.eval_episodes == Some(0) {
            return Err(bad("eval_episodes", "must be at least 1".into()));
        }
        if !(cfg.log_every_s > 0.0 && cfg.log_every_s.is_finite()) {
            return Err(bad("log_every_s", format!("must be positive, got {}", cfg.log_every_s)));
        }
        if cfg.rolling_window == 0 {
            return Err(bad("rolling_window", "must be at least 1".into()));
        }
        if cfg.diagnostics_every == 0 {
            return Err(bad("diagnostics_every", "must be at least 1 (learner steps per diagnostics.csv row)".into()));
        }
        Ok(cfg)
    }
}
