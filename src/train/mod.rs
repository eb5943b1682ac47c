//! The training loop: env ↔ agent, per-episode records, checkpoints, resume.
//!
//! One environment, one agent, episodes until the budget (episodes and/or env
//! steps) is spent. Every random stream derives from the run seed
//! ([`crate::agent::derive_seed`]): episode `e` resets the env with sub-seed
//! `e` of the training stream, so a run resumed from an episode-boundary
//! checkpoint continues bit-exactly (weights, replay, RNGs and CSV rows equal
//! to a run that never stopped; `tests/suite/train_resume.rs`).

pub mod checkpoint;
pub mod diagnostics;
pub mod progress;
pub mod record;
mod run_dir;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use crate::agent::mirror::Mirror;
use crate::agent::{derive_seed, streams, Agent, ObsShape};
use crate::config::{AlgoKind, Config};
use crate::env::Env;
use crate::error::{Error, Result};
use checkpoint::{find_verified_checkpoint, read_loop_state, run_of_checkpoint, write_checkpoint, write_snapshot, LoopState};
use diagnostics::{BlockEnd, DiagBlock, DiagnosticsLog};
use progress::{Progress, Rolling};
use record::{EpisodeLog, EpisodeRow, Summary};
pub use run_dir::{default_run_dir, newest_run, utc_timestamp};

/// How to run a training session (what the CLI resolves its flags into).
#[derive(Debug, Clone, Default)]
pub struct TrainOptions {
    /// Run directory; default `<runs_root>/<config>-<UTC timestamp>/`.
    pub out: Option<PathBuf>,
    /// Where default run directories go (`runs`).
    pub runs_root: PathBuf,
    /// Overrides `train.seed`.
    pub seed: Option<u64>,
    /// No progress bar or log lines.
    pub quiet: bool,
    /// Stop (with a checkpoint, as if interrupted at an episode boundary)
    /// after this many episodes of this session. Used by tests and for
    /// splitting long runs; the budget and schedules are unaffected.
    pub session_episodes: Option<u64>,
    /// Set (e.g. by a Ctrl-C handler) to stop with a checkpoint and a clean exit.
    pub stop: Option<Arc<AtomicBool>>,
    /// Skip the end-of-training evaluation and figures (tests).
    pub skip_extras: bool,
    /// On resume, continue with a run `config.toml` edited since the checkpoint (with a
    /// warning listing the edits) instead of refusing.
    pub allow_config_change: bool,
}

/// What a finished (or stopped) session produced.
#[derive(Debug, Clone)]
pub struct TrainOutcome {
    /// The run directory.
    pub run_dir: PathBuf,
    /// The summary written to `summary.json`.
    pub summary: Summary,
    /// The session stopped before the budget (Ctrl-C or `session_episodes`).
    pub interrupted: bool,
    /// The latest checkpoint.
    pub checkpoint: PathBuf,
    /// Extra output the user should know about (evaluation, figures).
    pub notes: Vec<String>,
    /// Warnings printed when the session started (e.g. a corrupt `latest` checkpoint).
    pub warnings: Vec<String>,
}

/// Trains a fresh agent for `config`.
pub fn train(config: &Config, opts: &TrainOptions) -> Result<TrainOutcome> {
    check_options(opts)?;
    let mut config = config.clone();
    if let Some(seed) = opts.seed {
        config.train.seed = seed;
    }
    let run = match &opts.out {
        Some(dir) => dir.clone(),
        None => default_run_dir(&opts.runs_root, &config.name),
    };
    if run.join("episodes.csv").exists() {
        return Err(Error::Argument(format!(
            "{} already holds a run (episodes.csv); use --resume {0} to continue it, or another --out",
            run.display()
        )));
    }
    std::fs::create_dir_all(&run).map_err(|e| Error::io("creating directory", &run, e))?;
    crate::fsutil::atomic_write(&run.join("config.toml"), config.to_toml()?.as_bytes())?;
    Session::start(config, run, None)?.run(opts)
}

/// Continues the run at `path` (a run directory or one of its checkpoints),
/// with the config copy in the run directory.
pub fn resume(path: &Path, opts: &TrainOptions) -> Result<TrainOutcome> {
    check_options(opts)?;
    let (ckpt, warning) = find_verified_checkpoint(path)?;
    let run = run_of_checkpoint(&ckpt).unwrap_or_else(|| path.to_path_buf());
    let config = Config::load(&run.join("config.toml"))?;
    if opts.seed.is_some_and(|s| s != config.train.seed) {
        return Err(Error::Argument(format!("--seed differs from the resumed run's seed {}", config.train.seed)));
    }
    let edits = config_edits(&ckpt, &config)?;
    if !edits.is_empty() && !opts.allow_config_change {
        return Err(Error::Argument(format!(
            "{} was edited since the checkpoint {} was written ({}); undo the edits, or pass --allow-config-change to continue with them",
            run.join("config.toml").display(),
            ckpt.display(),
            edits.join(", ")
        )));
    }
    let mut warnings: Vec<String> = warning.into_iter().collect();
    if !warnings.is_empty() && run.join("checkpoints/latest").is_dir() {
        let aside = checkpoint::set_aside_corrupt_latest(&run)?;
        warnings.push(format!("moved the corrupt checkpoint to {}", aside.display()));
    }
    let mut session = Session::start(config, run, Some(ckpt))?;
    session.warnings.extend(warnings);
    if !edits.is_empty() {
        session.warnings.push(format!("warning: continuing with the edited config.toml: {}", edits.join(", ")));
    }
    session.run(opts)
}

/// The keys of the resolved `config` that differ from the config checkpoint `ckpt` was
/// trained with (`agent.lr = 0.001, was 0.00025`); none for a checkpoint without its copy
/// (written by an older navrl).
fn config_edits(ckpt: &Path, config: &Config) -> Result<Vec<String>> {
    let copy = ckpt.join(checkpoint::CONFIG_COPY);
    if !copy.is_file() {
        return Ok(Vec::new());
    }
    let flat = |text: &str, path: &Path| -> Result<std::collections::BTreeMap<String, String>> {
        let table: toml::Table = crate::config::parse_toml(path, text)?;
        let mut out = std::collections::BTreeMap::new();
        flatten("", &table, &mut out);
        Ok(out)
    };
    let was = flat(&Config::load(&copy)?.to_toml()?, &copy)?;
    let now = flat(&config.to_toml()?, &config.path)?;
    let keys: std::collections::BTreeSet<&String> = was.keys().chain(now.keys()).collect();
    let absent = || "absent".to_string();
    Ok(keys
        .into_iter()
        .filter(|k| was.get(*k) != now.get(*k))
        .map(|k| format!("{k} = {}, was {}", now.get(k).cloned().unwrap_or_else(absent), was.get(k).cloned().unwrap_or_else(absent)))
        .collect())
}

/// `table`'s values by dotted key, as TOML text.
fn flatten(prefix: &str, table: &toml::Table, out: &mut std::collections::BTreeMap<String, String>) {
    for (k, v) in table {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(t) => flatten(&key, t, out),
            v => {
                out.insert(key, v.to_string());
            }
        }
    }
}

/// A session of 0 episodes would write a checkpoint of nothing.
fn check_options(opts: &TrainOptions) -> Result<()> {
    if opts.session_episodes == Some(0) {
        return Err(Error::Argument("--session-episodes must be at least 1".into()));
    }
    Ok(())
}

/// Warnings about a config that is valid but probably not what was meant, printed when
/// training starts.
pub fn config_warnings(config: &Config) -> Vec<String> {
    let (a, t) = (&config.agent, &config.train);
    let mut out = Vec::new();
    // An episodes budget counts learning episodes after the warm-up (by default), so
    // only a step budget can be eaten whole by the warm-up.
    if let Some(steps) = t.env_steps {
        if a.initial_random_steps >= steps {
            out.push(format!(
                "warning: agent.initial_random_steps = {} is at least the whole train.env_steps = {steps} budget: \
                 the run will act randomly throughout and never learn",
                a.initial_random_steps
            ));
        }
    }
    out
}

/// A warning when the filesystem of `run` cannot hold what checkpointing needs: while a
/// checkpoint is written, the new one, `latest` and `previous` exist side by side (a resumed
/// run already holds the ones it has), and every snapshot still to come stays.
fn disk_warning(config: &Config, run: &Path) -> Option<String> {
    let one = crate::config::memory::checkpoint_bytes(config)?;
    let dir = crate::checkpoint::checkpoints_dir(run);
    let held = crate::checkpoint::SLOTS.iter().filter(|n| dir.join(n).is_dir()).count() as u64;
    let snapshots = snapshots_to_come(config, run);
    disk_shortfall(one, 3 - held, snapshots, crate::resources::disk_available(run)?, config.train.checkpoint_replay, run)
}

/// How many snapshots (`[train] snapshot_every`) run directory `run` will still get, at least,
/// and the bytes of one: an episode budget's count over the interval less those already there
/// (none before the first checkpoint; a step budget's episode count is unknown, so it counts none).
fn snapshots_to_come(config: &Config, run: &Path) -> (u64, u64) {
    let (Some(every), Some(episodes)) = (config.train.snapshot_every, config.train.episodes) else { return (0, 0) };
    let Some((_, params)) = crate::config::memory::learner_bytes(config) else { return (0, 0) };
    let held = crate::checkpoint::snapshots(run).map_or(0, |s| s.len()) as u64;
    // A snapshot is the learner's four parameter copies (online, target, Adam's two moments), f32.
    ((episodes / every).saturating_sub(held), params.saturating_mul(4 * 4))
}

/// [`disk_warning`] for `more` further checkpoints of `one` bytes, `snapshots` (count, bytes of
/// one) and `free` bytes free.
fn disk_shortfall(one: u64, more: u64, snapshots: (u64, u64), free: u64, with_replay: bool, run: &Path) -> Option<String> {
    let need = one.saturating_mul(more).saturating_add(snapshots.0.saturating_mul(snapshots.1));
    (free < need).then(|| {
        let hint =
            if with_replay { " (train.checkpoint_replay = false leaves the replay out, at the cost of a bit-exact --resume)" } else { "" };
        let also = if snapshots.0 > 0 {
            format!(", and {} snapshot(s) of {} each (train.snapshot_every)", snapshots.0, crate::resources::bytes(snapshots.1))
        } else {
            String::new()
        };
        format!(
            "warning: {} is free at {}, and checkpointing needs about {} more ({more} checkpoint(s) of {} each: latest, previous and the one being written{also}){hint}",
            crate::resources::bytes(free),
            run.display(),
            crate::resources::bytes(need),
            crate::resources::bytes(one)
        )
    })
}

/// A training session's state.
struct Session {
    config: Config,
    run: PathBuf,
    env: Env,
    agent: Agent,
    log: EpisodeLog,
    diag: DiagnosticsLog,
    /// The diagnostics block in progress (saved with checkpoints).
    block: DiagBlock,
    rolling: Rolling,
    episodes: u64,
    /// Of `episodes`, those that began during the random warm-up.
    warmup_episodes: u64,
    wall_before: f64,
    last_checkpoint: Option<PathBuf>,
    /// Printed when the session starts, with the config's own ([`config_warnings`]).
    warnings: Vec<String>,
}

impl Session {
    fn start(config: Config, run: PathBuf, resume_from: Option<PathBuf>) -> Result<Session> {
        let stale = checkpoint::remove_stale_tmp(&run)?;
        let env = Env::new(&config.env)?;
        let shape = ObsShape {
            width: config.env.width,
            height: config.env.height,
            stack: config.env.frame_stack,
            goal_features: config.env.vector_features(),
            actions: config.env.actions.len(),
        };
        let mut agent = Agent::new(&config.agent, shape, config.train.seed)?;
        if let Some(p) = config.agent.mirror_prob.filter(|&p| p > 0.0) {
            agent.set_mirror(Some(Mirror::for_env(p as f64, &config.env)?));
        }
        let window = config.train.rolling_window;
        let csv = run.join("episodes.csv");
        let diag_csv = run.join("diagnostics.csv");
        let (log, diag, block, rolling, (episodes, warmup_episodes), wall_before) = match &resume_from {
            None => {
                (EpisodeLog::create(&csv)?, DiagnosticsLog::create(&diag_csv)?, DiagBlock::default(), Rolling::new(window), (0, 0), 0.0)
            }
            Some(ckpt) => {
                let state = read_loop_state(ckpt)?;
                agent.load(&ckpt.join("agent"))?;
                let rolling = Rolling::from_parts(window, &state.recent, &state.recent_returns);
                let log = EpisodeLog::resume(&csv, state.episodes)?;
                let diag = DiagnosticsLog::resume(&diag_csv, agent.state().learner_steps)?;
                (log, diag, state.diagnostics, rolling, (state.episodes, state.warmup_episodes), state.wall_time_s)
            }
        };
        let mut warnings = config_warnings(&config);
        warnings.extend(disk_warning(&config, &run));
        if let Some(ckpt) = resume_from.as_ref().filter(|c| !c.join(crate::checkpoint::REPLAY_FILE).is_file()) {
            warnings.push(format!(
                "warning: {} holds no replay buffer (a snapshot, `train.checkpoint_replay = false` or `navrl prune`): it restarts empty, so this continuation is not bit-exact",
                ckpt.display()
            ));
        }
        warnings.extend(stale.iter().map(|p| format!("removed {}, an unfinished checkpoint of an earlier session", p.display())));
        Ok(Session {
            config,
            run,
            env,
            agent,
            log,
            diag,
            block,
            rolling,
            episodes,
            warmup_episodes,
            wall_before,
            last_checkpoint: resume_from,
            warnings,
        })
    }

    /// Episodes that count toward the `episodes` budget: all of them, or (by default) those
    /// that began after the random warm-up.
    fn budget_episodes(&self) -> u64 {
        if self.config.train.budget_counts_warmup {
            self.episodes
        } else {
            self.episodes - self.warmup_episodes
        }
    }

    /// Fraction of the budget done after `episodes` budget episodes and `steps` env steps.
    fn progress(&self, episodes: u64, steps: u64) -> f64 {
        let t = &self.config.train;
        let e = t.episodes.map_or(0.0, |n| episodes as f64 / n as f64);
        let s = t.env_steps.map_or(0.0, |n| steps as f64 / n as f64);
        e.max(s)
    }

    fn budget_spent(&self) -> bool {
        let t = &self.config.train;
        t.episodes.is_some_and(|n| self.budget_episodes() >= n) || t.env_steps.is_some_and(|n| self.agent.state().env_steps >= n)
    }

    /// Writes the diagnostics block in progress as a row (also a partial one) and starts a new one.
    fn flush_diagnostics(&mut self) -> Result<()> {
        let learner = self.agent.learner();
        let end = BlockEnd {
            sigma_mean_abs: (self.config.agent.algo == AlgoKind::Rainbow).then(|| learner.noise_sigma_mean()),
            online_target_diff: learner.online_target_mean_abs_diff(),
            lr: self.agent.lr(),
        };
        if let Some(row) = self.block.row(&end) {
            self.diag.write(&row)?;
        }
        self.block = DiagBlock::default();
        Ok(())
    }

    fn checkpoint(&mut self, wall: f64) -> Result<PathBuf> {
        self.log.sync()?;
        self.diag.sync()?;
        let state = self.loop_state(wall);
        let path = write_checkpoint(&self.run, &self.agent, &state, self.config.train.checkpoint_replay, &self.config.to_toml()?)?;
        self.last_checkpoint = Some(path.clone());
        Ok(path)
    }

    /// Keeps the weights of this moment as `checkpoints/ep<episodes>` (`[train] snapshot_every`).
    fn snapshot(&self, wall: f64) -> Result<PathBuf> {
        let state = self.loop_state(wall);
        write_snapshot(&self.run, &self.agent, &state, &self.config.to_toml()?)
    }

    fn loop_state(&self, wall: f64) -> LoopState {
        let (recent, recent_returns) = self.rolling.parts();
        LoopState {
            config: self.config.name.clone(),
            episodes: self.episodes,
            wall_time_s: wall,
            recent,
            recent_returns,
            mid_episode: false,
            diagnostics: self.block.clone(),
            warmup_episodes: self.warmup_episodes,
        }
    }

    fn run(mut self, opts: &TrainOptions) -> Result<TrainOutcome> {
        let t = self.config.train.clone();
        let by_steps = t.episodes.is_none();
        let total = t.episodes.or(t.env_steps).unwrap_or(0);
        let start_steps = self.agent.state().env_steps;
        let position = |s: &Session| if by_steps { s.agent.state().env_steps } else { s.budget_episodes() };
        let mut progress = Progress::new(total, position(&self), by_steps, t.log_every_s, opts.quiet, start_steps);
        progress.println(&format!(
            "training {} ({}, {} reward) on {} -> {}  [renderer: {}]",
            self.config.name,
            self.config.agent.algo.name(),
            self.config.env.reward.name(),
            self.config.env.world,
            self.run.display(),
            self.env.renderer_name()
        ));
        for warning in &self.warnings {
            // Warnings are shown even with --quiet: they say the run may be wasted.
            if opts.quiet {
                eprintln!("{warning}");
            } else {
                progress.println(warning);
            }
        }
        let clock = Instant::now();
        let wall = |s: &Session| s.wall_before + clock.elapsed().as_secs_f64();
        let stopped = |o: &TrainOptions| o.stop.as_ref().is_some_and(|f| f.load(Ordering::SeqCst));
        let mut session_eps = 0u64;
        let mut interrupted = false;
        let mut finishing = false;
        let mut failure: Option<Error> = None;
        let layout = self.config.env.feature_layout();
        let (mut obs, mut goal) = (Vec::<f32>::new(), vec![0.0f32; layout.len()]);

        'episodes: while !self.budget_spent() {
            if stopped(opts) || opts.session_episodes.is_some_and(|n| session_eps >= n) {
                interrupted = true;
                break;
            }
            let ep = self.episodes;
            let began_in_warmup = self.agent.warming_up();
            let ep_clock = Instant::now();
            if let Some(every) = self.env.world().procedural.as_ref().map(|l| l.spec.resample_every) {
                // A procedural world's layout is a function of the run seed and the episode index.
                self.env.use_layout(crate::episodes::training_layout_seed(t.seed, ep / every))?;
            }
            let first = self.env.reset(derive_seed(t.seed, streams::TRAIN_ENV, ep))?;
            obs.clear();
            obs.extend_from_slice(&first.frames);
            layout.write(&first.as_ref(), &mut goal);
            self.agent.start_episode(self.env.newest_frame(), &goal)?;
            let (mut ret, mut len, mut loss_sum, mut loss_n, mut hit) = (0.0f64, 0u64, 0.0f64, 0u64, false);
            let mut collision = None;
            let (collided, reached) = loop {
                let p = self.progress(self.budget_episodes(), self.agent.state().env_steps);
                self.agent.set_progress(p);
                let action = self.agent.act(&obs, &goal);
                let step = self.env.step(action)?;
                let (reward, terminated, truncated, info) = (step.reward, step.terminated, step.truncated, step.info);
                obs.copy_from_slice(step.obs.frames);
                layout.write(&step.obs, &mut goal);
                ret += reward as f64;
                len += 1;
                hit |= info.collided;
                if info.collided && collision.is_none() {
                    collision = Some(self.env.nearest_obstacle());
                }
                let learned = self.agent.observe(action, reward, self.env.newest_frame(), &goal, terminated, truncated);
                match learned {
                    Ok(Some(stats)) => {
                        loss_sum += stats.loss as f64;
                        loss_n += 1;
                        let s = self.agent.state();
                        self.block.add(&stats, s.learner_steps, s.env_steps, ep);
                        if self.block.steps >= t.diagnostics_every {
                            self.flush_diagnostics()?;
                        }
                    }
                    Ok(None) => {}
                    Err(e @ Error::NonFinite { .. }) => {
                        failure = Some(e);
                        break 'episodes;
                    }
                    Err(e) => return Err(e),
                }
                if terminated || truncated {
                    break (hit, info.goal_reached);
                }
                if stopped(opts) && !finishing {
                    // Ctrl-C mid-episode: play the episode to its end, then checkpoint at the
                    // boundary, so the resumed run is the straight run bit for bit.
                    finishing = true;
                    let note = format!(
                        "interrupt: finishing episode {ep} ({len} steps in), then writing a checkpoint (Ctrl-C again exits at once)"
                    );
                    if opts.quiet {
                        eprintln!("{note}");
                    } else {
                        progress.println(&note);
                    }
                }
            };
            self.episodes += 1;
            self.warmup_episodes += began_in_warmup as u64;
            session_eps += 1;
            self.rolling.push(collided, reached, ret);
            let secs = ep_clock.elapsed().as_secs_f64().max(1e-9);
            let row = EpisodeRow {
                episode: ep,
                env_steps: self.agent.state().env_steps,
                ret,
                length: len,
                collided,
                goal_reached: reached,
                mean_loss: (loss_n > 0).then(|| loss_sum / loss_n as f64),
                exploration: self.agent.exploration(),
                wall_time_s: wall(&self),
                steps_per_s: len as f64 / secs,
                collision,
            };
            self.log.write(&row)?;
            progress.update(position(&self), ep, row.env_steps, &self.rolling, row.exploration);
            let snapshot_due = t.snapshot_every.is_some_and(|n| self.episodes.is_multiple_of(n));
            let checkpoint_due = t.checkpoint_every > 0 && self.episodes.is_multiple_of(t.checkpoint_every) && !self.budget_spent();
            // Both writes check the weights first: non-finite ones end the run, keeping the last good checkpoint.
            let w = wall(&self);
            let written = if snapshot_due { self.snapshot(w).map(drop) } else { Ok(()) }.and_then(|()| {
                if checkpoint_due {
                    self.checkpoint(w).map(drop)
                } else {
                    Ok(())
                }
            });
            match written {
                Ok(()) => {}
                Err(e @ Error::NonFinite { .. }) => {
                    failure = Some(e);
                    break;
                }
                Err(e) => return Err(e),
            }
        }
        progress.finish();
        if stopped(opts) {
            // A Ctrl-C during the budget's last episode: skip the end-of-training evaluation
            // and report; `--resume` finds the budget spent and runs them.
            interrupted = true;
        }

        let stop_reason = match &failure {
            Some(e) => format!("non-finite: {e}"),
            None if interrupted => "interrupted".to_string(),
            None => "budget".to_string(),
        };
        if failure.is_some() || !interrupted {
            // The run ends here: its last, shorter block is written. A session that stops
            // (interrupted) keeps the block in its checkpoint instead, for the resumed run.
            self.flush_diagnostics()?;
        }
        let w = wall(&self);
        let ckpt = if failure.is_some() { self.last_checkpoint.clone() } else { Some(self.checkpoint(w)?) };
        let summary = self.summary(w, stop_reason);
        summary.write(&self.run.join("summary.json"))?;
        if let Some(e) = failure {
            let keep =
                ckpt.map(|p| format!("the last good checkpoint is {}", p.display())).unwrap_or_else(|| "no checkpoint was written".into());
            let what = match e {
                Error::NonFinite { what } => what,
                other => other.to_string(),
            };
            return Err(Error::NonFinite { what: format!("{what}; training stopped, {keep}") });
        }
        let mut notes = Vec::new();
        if !interrupted && !opts.skip_extras {
            notes.extend(self.extras()?);
        }
        Ok(TrainOutcome {
            run_dir: self.run.clone(),
            summary,
            interrupted,
            checkpoint: ckpt.unwrap_or_default(),
            notes,
            warnings: self.warnings,
        })
    }

    fn summary(&self, wall: f64, stopped: String) -> Summary {
        let s = self.agent.state();
        Summary {
            config: self.config.name.clone(),
            algo: self.config.agent.algo.name().into(),
            reward: self.config.env.reward.name().into(),
            world: self.config.env.world.clone(),
            seed: self.config.train.seed,
            episodes: self.episodes,
            warmup_episodes: self.warmup_episodes,
            env_steps: s.env_steps,
            learner_steps: s.learner_steps,
            wall_time_s: wall,
            env_steps_per_s: s.env_steps as f64 / wall.max(1e-9),
            learner_steps_per_s: s.learner_steps as f64 / wall.max(1e-9),
            final_collision_pct: self.rolling.collision_pct(),
            final_goal_pct: self.rolling.goal_pct(),
            final_mean_return: self.rolling.mean_return(),
            rolling_window: self.config.train.rolling_window,
            stopped,
            renderer: self.env.renderer_name(),
        }
    }

    /// End-of-training evaluation and figures, as the config asks.
    fn extras(&mut self) -> Result<Vec<String>> {
        let mut notes = Vec::new();
        if let Some(world) = self.config.train.eval_world.clone() {
            let opts = crate::eval::EvalOptions {
                world: world.clone(),
                episodes: self.config.train.eval_episodes,
                seed: crate::eval::DEFAULT_EVAL_SEED,
                envs: crate::eval::default_envs(),
                out_dir: self.run.join(format!("eval-{}", sanitize(&world))),
                act: crate::eval::ActMode::Greedy,
                collision_arc_deg: None,
                layouts: Default::default(),
            };
            let checkpoint = self.last_checkpoint.clone().unwrap_or_default();
            let result = crate::eval::evaluate_agent(&self.config, self.agent.learners_mut(), &checkpoint, &opts)?;
            notes.push(format!("evaluation on {world}: {}", result.one_line()));
            notes.push(format!("evaluation written to {}", opts.out_dir.join("eval.json").display()));
        }
        if self.config.train.report {
            let out = crate::report::default_out_dir(std::slice::from_ref(&self.run));
            let summary = crate::report::write_report(std::slice::from_ref(&self.run), &[], &out)?;
            notes.push(format!(
                "figures written to {} ({} figures, see {})",
                out.display(),
                summary.figures.len(),
                summary.report_md.display()
            ));
        } else {
            notes.push(format!("draw the figures with: navrl report {}", self.run.display()));
        }
        Ok(notes)
    }
}

/// A world name or path turned into a directory-name part.
fn sanitize(world: &str) -> String {
    let stem = Path::new(world).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| world.to_string());
    stem.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '-' { c } else { '_' }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disk_shortfall_names_the_need_and_the_way_out() {
        let run = Path::new("runs/r");
        // Checkpoints of 500 MB: 1.5 GB while one is written.
        assert_eq!(disk_shortfall(500_000_000, 3, (0, 0), 1_500_000_000, true, run), None);
        let w = disk_shortfall(500_000_000, 3, (0, 0), 1_000_000_000, true, run).unwrap();
        assert!(w.contains("1.0 GB is free at runs/r") && w.contains("about 1.5 GB more") && w.contains("500.0 MB each"), "{w}");
        assert!(w.contains("checkpoint_replay = false") && !w.contains("snapshot"), "{w}");
        // A resumed run holding latest and previous needs room for one more.
        assert_eq!(disk_shortfall(500_000_000, 1, (0, 0), 1_000_000_000, true, run), None);
        let w = disk_shortfall(20_000_000, 1, (0, 0), 1_000_000, false, run).unwrap();
        assert!(!w.contains("checkpoint_replay"), "{w}");
        // Snapshots stay: 150 of 27 MB need 4.05 GB beside the checkpoints.
        assert_eq!(disk_shortfall(500_000_000, 3, (150, 27_000_000), 5_600_000_000, true, run), None);
        let w = disk_shortfall(500_000_000, 3, (150, 27_000_000), 5_000_000_000, true, run).unwrap();
        assert!(w.contains("about 5.5 GB more") && w.contains("150 snapshot(s) of 27.0 MB each"), "{w}");
    }

    #[test]
    fn a_checkpoint_is_the_replay_and_four_parameter_copies() {
        let mut config = crate::config::Config::find("simple_d3qn").unwrap();
        let params = crate::nn::QNet::new(&crate::config::memory::network_config(&config)).unwrap().num_params() as u64;
        let with = crate::config::memory::checkpoint_bytes(&config).unwrap();
        assert_eq!(with, crate::config::memory::replay_bytes(&config) + 16 * params);
        config.train.checkpoint_replay = false;
        assert_eq!(crate::config::memory::checkpoint_bytes(&config).unwrap(), 16 * params);
    }

    #[test]
    fn snapshots_to_come_are_the_budgets_less_those_written() {
        let mut config = crate::config::Config::find("simple_d3qn").unwrap();
        let params = crate::nn::QNet::new(&crate::config::memory::network_config(&config)).unwrap().num_params() as u64;
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(snapshots_to_come(&config, dir.path()), (0, 0), "no snapshot_every, no snapshots");
        config.train.snapshot_every = Some(100);
        assert_eq!(config.train.episodes, Some(1500));
        assert_eq!(snapshots_to_come(&config, dir.path()), (15, 16 * params));
        for name in ["ep100", "ep200", "latest"] {
            std::fs::create_dir_all(crate::checkpoint::checkpoints_dir(dir.path()).join(name)).unwrap();
        }
        // A file named like a snapshot is not one.
        std::fs::write(crate::checkpoint::checkpoints_dir(dir.path()).join("ep300"), b"").unwrap();
        assert_eq!(snapshots_to_come(&config, dir.path()).0, 13, "a resumed run has written two");
        config.train.episodes = None;
        config.train.env_steps = Some(50_000);
        assert_eq!(snapshots_to_come(&config, dir.path()), (0, 0), "a step budget's episodes are unknown");
    }
}
