//! Evaluation: a world's protocol (docs/WORLDS.md, docs/EVALUATION.md) played by an agent, the random
//! policy, the oracle or the classical baseline on a fixed episode list.
//!
//! Every episode starts from its listed pose moved by a seeded jitter (the
//! world's `start_jitter_*`, [`episodes`]). An agent acts in one of three
//! modes ([`ActMode`]): greedy (mean weights only), noisy (the noisy layers
//! sampled afresh for every episode step from the episode's seed) or
//! ε-greedy. The agent plays `envs` environments in lock-step: each step, one
//! batched forward pass for every env still running (noisy mode: one per env,
//! each with its own noise), then the envs step in parallel. Env `j` plays a
//! fixed share of the list ([`episodes::share`]), and outcomes are stored by
//! episode index, so the result is the same for any number of envs.

pub mod baseline;
pub use crate::episodes;
pub mod oracle;
pub mod output;
pub mod select;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;

use crate::config::Config;
use crate::env::{Env, EnvConfig, FeatureLayout};
use crate::error::{Error, Result};
use crate::nn::Learner;
use crate::sim::World;
pub use baseline::BaselineOptions;
use episodes::{episode_list, share, EpisodeSpec};
pub use oracle::Oracle;
pub use output::{wilson_pct, BaselineFacts, Calibration, EpisodeOutcome, EvalReport, StartResult, TrajPoint};

/// Default eval seed (disjoint from training: evaluation resets draw from
/// their own seed stream, see [`crate::agent::streams`]).
pub const DEFAULT_EVAL_SEED: u64 = 1_000_000;

/// Sub-stream of an episode's seed that the random policy and ε-greedy draw from.
const RANDOM_POLICY_SUBSTREAM: u64 = u64::MAX - 1;
/// Sub-stream of an episode's seed that noisy acting draws its noise from (index: the step).
const NOISE_SUBSTREAM: u64 = u64::MAX - 3;

/// Parallel envs used by default: one per core, at most 4.
pub fn default_envs() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).clamp(1, 4)
}

/// How an agent chooses its actions in evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ActMode {
    /// argmax of Q with the mean weights only (μ, no noise): the policy one would deploy.
    #[default]
    Greedy,
    /// Rainbow's noisy layers sampled as in training, a fresh sample every episode step.
    Noisy,
    /// A uniform random action with probability ε, else greedy (D3QN's exploration at ε_min).
    Epsilon(f32),
}

impl std::str::FromStr for ActMode {
    type Err = Error;
    fn from_str(s: &str) -> Result<ActMode> {
        match s {
            "greedy" => Ok(ActMode::Greedy),
            "noisy" => Ok(ActMode::Noisy),
            _ => {
                let bad =
                    || Error::Argument(format!("act mode `{s}`: expected greedy, noisy or epsilon=E with 0 ≤ E ≤ 1 (e.g. epsilon=0.01)"));
                let e: f32 = s.strip_prefix("epsilon=").ok_or_else(bad)?.parse().map_err(|_| bad())?;
                if (0.0..=1.0).contains(&e) {
                    Ok(ActMode::Epsilon(e))
                } else {
                    Err(bad())
                }
            }
        }
    }
}

impl std::fmt::Display for ActMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ActMode::Greedy => f.write_str("greedy"),
            ActMode::Noisy => f.write_str("noisy"),
            ActMode::Epsilon(e) => write!(f, "epsilon={e}"),
        }
    }
}

/// What to evaluate on, and where to write.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// World name (`obstacles_eval`) or path.
    pub world: String,
    /// Episodes (default: the world's `eval_episodes`).
    pub episodes: Option<usize>,
    /// Seed of the episode list and of every episode's jitter and noise.
    pub seed: u64,
    /// Parallel envs, ≥ 1.
    pub envs: usize,
    /// Directory for `eval.json` and `trajectories.csv`.
    pub out_dir: PathBuf,
    /// How an agent acts (ignored by the other policies).
    pub act: ActMode,
    /// The laser arc that counts a collision, ° (`None`: the full ring, the protocol's, whatever
    /// arc the agent trained with; `[env] collision_arc_deg`).
    pub collision_arc_deg: Option<f32>,
    /// Which layouts a procedural world plays (ignored by fixed worlds).
    pub layouts: Layouts,
}

/// The layouts a procedural evaluation plays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Layouts {
    /// The world's fixed evaluation list (a test suite: layouts training can never draw).
    #[default]
    Suite,
    /// The first layouts a run of this seed trained on, under the evaluated world's rules: the
    /// training-distribution rate that the unseen suite's rate is compared with.
    Training {
        /// The run's seed (`[train] seed`).
        run_seed: u64,
        /// The episodes the run played: an agent's evaluation refuses a run that has not met
        /// every layout it would play (its world draws a new one every `resample_every`).
        run_episodes: u64,
    },
}

impl Layouts {
    /// Its name in eval.json and the report.
    pub fn name(self) -> &'static str {
        match self {
            Layouts::Suite => "suite",
            Layouts::Training { .. } => "training",
        }
    }
}

/// A fixed world asked for its training layouts.
fn not_procedural(world: &World) -> Error {
    Error::Argument(format!("--layouts training: world {} is not procedural (it has one layout)", world.name))
}

/// The layout seeds of a procedural evaluation, by layout index (empty for a fixed world).
fn layout_seeds(world: &World, layouts: Layouts) -> Result<Arc<[u64]>> {
    let Some(l) = &world.procedural else {
        return match layouts {
            Layouts::Suite => Ok(Arc::from(Vec::new())),
            Layouts::Training { .. } => Err(not_procedural(world)),
        };
    };
    Ok((0..l.spec.layouts)
        .map(|i| match layouts {
            Layouts::Suite => l.spec.eval_layout_seed(i),
            // The training loop's draw: layout i of the run.
            Layouts::Training { run_seed, .. } => episodes::training_layout_seed(run_seed, i),
        })
        .collect())
}

/// The arc every evaluation counts collisions on unless told otherwise: the whole laser ring,
/// as the paper's robot and every published number in docs/RESULTS.md.
pub const PROTOCOL_COLLISION_ARC_DEG: f32 = 360.0;

/// An env config with the evaluation world swapped in.
fn with_world(env: &EnvConfig, world: &str) -> EnvConfig {
    EnvConfig { world: world.to_string(), ..env.clone() }
}

/// The env an evaluation plays: `env` with the evaluation's world and collision arc.
fn eval_env(env: &EnvConfig, opts: &EvalOptions) -> EnvConfig {
    EnvConfig { collision_arc_deg: opts.collision_arc_deg.unwrap_or(PROTOCOL_COLLISION_ARC_DEG), ..with_world(env, &opts.world) }
}

/// Per-env episode state.
struct Slot {
    env: Env,
    queue: std::vec::IntoIter<EpisodeSpec>,
    current: Option<(EpisodeSpec, EpisodeOutcome)>,
    obs: Vec<f32>,
    /// The agent's vector features (goal, then sectors) in its layout.
    features: Vec<f32>,
    layout: FeatureLayout,
    /// The random policy's and ε-greedy's draws, reseeded from each episode's seed.
    rng: Pcg64,
    /// γ^t of the next reward (the realised discounted return of the calibration).
    discount: f64,
    /// A procedural world's layout seeds by layout index ([`layout_seeds`]).
    layouts: Arc<[u64]>,
    /// The oracle of the current procedural layout, with that layout's seed.
    layout_oracle: Option<(u64, Oracle)>,
}

impl Slot {
    /// Starts the next episode of this env's share; false when none is left.
    fn begin(&mut self, world: &World) -> Result<bool> {
        let Some(spec) = self.queue.next() else {
            self.current = None;
            return Ok(false);
        };
        // A procedural suite's start index runs over layouts × starts per layout.
        let local = match &world.procedural {
            Some(l) => {
                let per = l.spec.starts_per_layout();
                self.env.use_layout(self.layouts[spec.start / per])?;
                spec.start % per
            }
            None => spec.start,
        };
        let w = self.env.world();
        let start_pose = w.rules.start_jitter.apply(w.starts[local], spec.jitter);
        let goal = spec.goal.map(|g| w.goals[g]);
        let o = self.env.reset_at(start_pose, spec.goal, spec.seed)?;
        self.rng = Pcg64::seed_from_u64(crate::agent::derive_seed(spec.seed, crate::agent::streams::EVAL_ENV, RANDOM_POLICY_SUBSTREAM));
        self.discount = 1.0;
        self.obs.clear();
        self.obs.extend_from_slice(&o.frames);
        self.layout.write(&o.as_ref(), &mut self.features);
        let start = self.env.pose();
        let shortest = goal.map(|g| ((g[0] - start.x).hypot(g[1] - start.y)) as f64);
        let first = TrajPoint { pose: start, action: None, collided: false, goal_reached: false };
        let outcome = EpisodeOutcome {
            index: spec.index,
            start: spec.start,
            start_pose,
            collided: false,
            goal_reached: false,
            truncated: false,
            steps: 0,
            path_length: 0.0,
            shortest,
            goal,
            start_value: None,
            discounted_return: 0.0,
            trajectory: vec![first],
        };
        self.current = Some((spec, outcome));
        Ok(true)
    }

    /// Applies one step's result; returns true when the episode ended.
    fn step(&mut self, action: usize, gamma: f64) -> Result<bool> {
        let step = self.env.step(action)?;
        let (_, out) = self.current.as_mut().expect("step on a running episode");
        let prev = out.trajectory.last().map(|p| p.pose).unwrap_or(step.info.pose);
        out.path_length += ((step.info.pose.x - prev.x).hypot(step.info.pose.y - prev.y)) as f64;
        out.steps += 1;
        out.collided |= step.info.collided;
        out.goal_reached |= step.info.goal_reached;
        out.truncated = step.truncated && !step.terminated;
        out.discounted_return += self.discount * step.reward as f64;
        self.discount *= gamma;
        out.trajectory.push(TrajPoint {
            pose: step.info.pose,
            action: Some(action),
            collided: step.info.collided,
            goal_reached: step.info.goal_reached,
        });
        self.obs.copy_from_slice(step.obs.frames);
        self.layout.write(&step.obs, &mut self.features);
        Ok(step.terminated || step.truncated)
    }
}

fn make_slots(env_cfg: &EnvConfig, list: &[EpisodeSpec], envs: usize, layouts: &Arc<[u64]>) -> Result<Vec<Slot>> {
    let layout = env_cfg.feature_layout();
    let envs = envs.clamp(1, list.len().max(1));
    (0..envs)
        .map(|j| {
            Ok(Slot {
                env: Env::new(env_cfg)?,
                queue: share(list, j, envs).into_iter(),
                current: None,
                obs: Vec::new(),
                features: vec![0.0; layout.len()],
                layout,
                rng: Pcg64::seed_from_u64(0),
                discount: 1.0,
                layouts: layouts.clone(),
                layout_oracle: None,
            })
        })
        .collect()
}

/// The oracle and the baseline plan on one known map; a procedural suite has one per layout.
fn refuse_procedural(world: &World, who: &str) -> Result<()> {
    match &world.procedural {
        Some(_) => Err(Error::Argument(format!(
            "{who} does not play procedural worlds yet (world {} draws a layout per episode); use --policy agent, random or oracle",
            world.name
        ))),
        None => Ok(()),
    }
}

/// Start poses the episode list runs over: the world's, or for a procedural world every
/// start of every layout of its fixed evaluation list.
fn start_count(world: &World) -> usize {
    match &world.procedural {
        Some(l) => l.spec.layouts as usize * l.spec.starts_per_layout(),
        None => world.starts.len(),
    }
}

fn episode_count(world: &World, opts: &EvalOptions) -> Result<usize> {
    let n = opts.episodes.unwrap_or(world.rules.eval_episodes);
    if n == 0 {
        return Err(Error::Argument(format!("evaluation of {}: 0 episodes", world.name)));
    }
    if opts.envs == 0 {
        return Err(Error::Argument(format!("evaluation of {}: 0 parallel envs (need at least 1)", world.name)));
    }
    if world.starts.is_empty() {
        return Err(Error::Argument(format!("world {} has no start poses", world.name)));
    }
    Ok(n)
}

/// A trained agent loaded for evaluation.
#[derive(Debug)]
pub struct LoadedAgent {
    /// The run's resolved config.
    pub config: Config,
    /// The learners with the checkpoint's weights: one, or an ensemble's members (`[agent] ensemble`).
    pub learners: Vec<Learner>,
    /// The checkpoint directory used.
    pub checkpoint: PathBuf,
    /// The run directory it belongs to.
    pub run_dir: PathBuf,
    /// Set when a corrupt `latest` was passed over for `previous`: what was wrong.
    pub warning: Option<String>,
}

/// Loads the checkpoint at `target` (a run directory or a checkpoint
/// directory) with its run's config, for evaluation on `world`.
pub fn load_checkpoint(target: &Path, world: &str) -> Result<LoadedAgent> {
    let (checkpoint, warning) = crate::checkpoint::find_verified_checkpoint(target)?;
    let run_dir = crate::checkpoint::run_of_checkpoint(&checkpoint).unwrap_or_else(|| target.to_path_buf());
    let config = Config::load(&run_dir.join("config.toml"))?;
    let env_cfg = with_world(&config.env, world);
    let shape = crate::agent::ObsShape {
        width: env_cfg.width,
        height: env_cfg.height,
        stack: env_cfg.frame_stack,
        goal_features: env_cfg.vector_features(),
        actions: env_cfg.actions.len(),
    };
    let mut learners = Vec::with_capacity(config.agent.members());
    for k in 0..config.agent.members() {
        let mut learner = crate::agent::make_learner(&config.agent, &shape, 0)?;
        learner.load(&checkpoint.join("agent").join(crate::agent::member_dir(k)))?;
        learners.push(learner);
    }
    Ok(LoadedAgent { config, learners, checkpoint, run_dir, warning })
}

/// A world's name as it appears in output directories (`eval-<stem>`): a file's stem, with any
/// character other than letters, digits, `_` and `-` replaced by `_`.
pub fn world_stem(world: &str) -> String {
    let stem = Path::new(world).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| world.into());
    stem.chars().map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '-' { c } else { '_' }).collect()
}

/// The `[env]` of the agent config `name_or_path` ([`Config::find`]): what the baseline drives in.
pub fn baseline_env_config(name_or_path: &str) -> Result<EnvConfig> {
    Ok(Config::find(name_or_path)?.env)
}

/// How an ensemble of checkpoints ([`evaluate_ensemble`]) turns its members' Q values into one
/// action.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EnsembleRule {
    /// The argmax of the members' mean Q. A member whose Q values differ most between actions
    /// weighs most, so one confident member can outvote the rest.
    #[default]
    MeanQ,
    /// Each member votes for its own greedy action; the most votes win, and a tie goes to the
    /// tied action with the larger mean Q. One member cannot overturn a majority, however large
    /// its Q differences.
    Vote,
}

impl EnsembleRule {
    /// The rule's name in eval.json and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            EnsembleRule::MeanQ => "mean-q",
            EnsembleRule::Vote => "vote",
        }
    }
}

/// The action `rule` picks from `members` (each member's Q over the same actions) and their
/// element-wise mean `mean`, with the mean Q at that action (the ensemble's value estimate).
pub fn ensemble_action(rule: EnsembleRule, members: &[&[f32]], mean: &[f32]) -> (usize, f32) {
    match rule {
        EnsembleRule::MeanQ => best_action(mean),
        EnsembleRule::Vote => {
            let mut votes = vec![0usize; mean.len()];
            for q in members {
                votes[crate::agent::d3qn::greedy(q)] += 1;
            }
            let most = votes.iter().copied().max().unwrap_or(0);
            // Among the actions with the most votes, the larger mean Q (the first on ties).
            let a = (0..mean.len()).filter(|&a| votes[a] == most).fold(None, |best: Option<usize>, a| match best {
                Some(b) if mean[b] >= mean[a] => Some(b),
                _ => Some(a),
            });
            let a = a.unwrap_or(0);
            (a, mean[a])
        }
    }
}

/// A trained agent in a mode, with its γ for the calibration: one learner, or several
/// checkpoints of one agent acting together by `rule` ([`evaluate_ensemble`]).
struct AgentDriver<'a> {
    learners: &'a mut [Learner],
    act: ActMode,
    rule: EnsembleRule,
    gamma: f64,
}

/// Who picks the actions of [`evaluate_discrete`].
enum Driver<'a> {
    /// A trained agent.
    Agent(AgentDriver<'a>),
    /// Uniform random actions.
    Random,
    /// The privileged reactive policy: one for a fixed world, else one per layout, built by each env.
    Oracle { fixed: Option<Box<Oracle>>, actions: Vec<(f32, f32)>, substeps: usize },
}

/// Evaluates the agent `config` with `learners` (one checkpoint's: one, or its `[agent]
/// ensemble` networks acting on their mean Q) on `opts.world` in mode `opts.act`, writes
/// `eval.json` + `trajectories.csv` into `opts.out_dir`, and returns the report.
pub fn evaluate_agent(config: &Config, learners: &mut [Learner], checkpoint: &Path, opts: &EvalOptions) -> Result<EvalReport> {
    evaluate_ensemble(config, learners, &[checkpoint.to_path_buf()], EnsembleRule::MeanQ, opts)
}

/// [`evaluate_agent`] for several checkpoints of the agent `config` (the learners of
/// `checkpoints[i]` at `learners[i·K..(i+1)·K]`, K its `[agent] ensemble` networks, all built
/// from that config): each step's action is the one `rule` picks from every learner's Q values
/// (greedy or ε-greedy; Rainbow: their expected values). One checkpoint is
/// [`evaluate_agent`] under either rule. eval.json names the first as `checkpoint`, the others
/// as `ensemble` and, when more than one network acts, the rule as `ensemble_rule`.
pub fn evaluate_ensemble(
    config: &Config,
    learners: &mut [Learner],
    checkpoints: &[PathBuf],
    rule: EnsembleRule,
    opts: &EvalOptions,
) -> Result<EvalReport> {
    let members = config.agent.members();
    if learners.is_empty() || learners.len() != checkpoints.len() * members {
        return Err(Error::Argument(format!(
            "an ensemble needs {members} learner(s) per checkpoint: {} for {} checkpoint(s)",
            learners.len(),
            checkpoints.len()
        )));
    }
    if opts.act == ActMode::Noisy && learners.len() > 1 {
        return Err(Error::Argument(
            "--act noisy samples one network's noise; an ensemble (of checkpoints, or a checkpoint's `[agent] ensemble` networks) acts greedy or epsilon=E".into(),
        ));
    }
    if opts.act == ActMode::Noisy && config.agent.algo == crate::config::AlgoKind::D3qn {
        return Err(Error::Argument(format!(
            "--act noisy: agent {} is a D3QN, which has no noisy layers; use --act greedy or --act epsilon=E",
            config.name
        )));
    }
    let world = World::load(&opts.world)?;
    if let Layouts::Training { run_episodes, .. } = opts.layouts {
        check_training_layouts(config, &world, run_episodes)?;
    }
    let env_cfg = eval_env(&config.env, opts);
    let policy = config.agent.algo.name();
    let learners_len = learners.len();
    let driver = Driver::Agent(AgentDriver { learners, act: opts.act, rule, gamma: config.agent.gamma as f64 });
    let (mut report, outcomes) =
        evaluate_discrete(&env_cfg, &world, &config.name, policy, &checkpoints[0].display().to_string(), driver, opts)?;
    report.ensemble = checkpoints[1..].iter().map(|c| c.display().to_string()).collect();
    if learners_len > 1 {
        report.ensemble_rule = Some(rule.name().to_string());
    }
    output::write(&opts.out_dir, &report, &outcomes)?;
    Ok(report)
}

/// `Layouts::Training` replays the layouts the agent `config`'s run met: `evaluated` must be
/// procedural, drawn like the training world, and the run (`run_episodes` long) must have met
/// every one of its layouts.
fn check_training_layouts(config: &Config, evaluated: &World, run_episodes: u64) -> Result<()> {
    let refuse = |message: String| Err(Error::Argument(format!("--layouts training: {message}")));
    let Some(e) = &evaluated.procedural else { return Err(not_procedural(evaluated)) };
    let trained = World::load(&config.env.world)?;
    let t = match &trained.procedural {
        Some(t) if t.spec.same_distribution(&e.spec) => t,
        _ => {
            return refuse(format!(
                "agent {} trained on world {}, whose layouts are not drawn like {}'s",
                config.name, trained.name, evaluated.name
            ))
        }
    };
    // The training world's resampling decides how many layouts the run met.
    let every = t.spec.resample_every;
    let seen = run_episodes.div_ceil(every);
    if seen < e.spec.layouts {
        return refuse(format!(
            "the run trained on {seen} layouts ({run_episodes} episodes, a new layout every {every}), fewer than the {} of world {}",
            e.spec.layouts, evaluated.name
        ));
    }
    Ok(())
}

/// Evaluates a uniformly random choice among the discrete actions of `env_cfg` (each episode
/// draws from its own sub-seed, so the result does not depend on `opts.envs`): the floor any
/// learned policy has to beat, on the same episode list as the agents.
pub fn evaluate_random(env_cfg: &EnvConfig, opts: &EvalOptions) -> Result<EvalReport> {
    let world = World::load(&opts.world)?;
    let (report, outcomes) = evaluate_discrete(&eval_env(env_cfg, opts), &world, "random", "random", "", Driver::Random, opts)?;
    output::write(&opts.out_dir, &report, &outcomes)?;
    Ok(report)
}

/// Evaluates the oracle ([`oracle`]) with the discrete actions of `env_cfg`: the ceiling
/// read beside the random floor, on the same episode list as the agents.
pub fn evaluate_oracle(env_cfg: &EnvConfig, opts: &EvalOptions) -> Result<EvalReport> {
    let world = World::load(&opts.world)?;
    // A procedural world's oracle knows each layout's map: every env builds its layout's.
    let fixed = match world.procedural {
        Some(_) => None,
        None => Some(Box::new(Oracle::new(&world, &env_cfg.actions, env_cfg.physics.substeps)?)),
    };
    let driver = Driver::Oracle { fixed, actions: env_cfg.actions.clone(), substeps: env_cfg.physics.substeps };
    let (report, outcomes) = evaluate_discrete(&eval_env(env_cfg, opts), &world, "oracle", "oracle", "", driver, opts)?;
    output::write(&opts.out_dir, &report, &outcomes)?;
    Ok(report)
}

/// Index and value of the largest of `q` (the first on ties).
fn best_action(q: &[f32]) -> (usize, f32) {
    let a = crate::agent::d3qn::greedy(q);
    (a, q[a])
}

/// An agent's actions for the live slots `live` (observations `obs`, goals `goals`), and
/// each one's value under the mode's weights: Q(s, a) of the action taken, for an ensemble its
/// members' mean (greedy on one network or the mean Q: V(s) = max_a Q(s, a)).
fn agent_actions(agent: &mut AgentDriver<'_>, slots: &mut [Slot], live: &[usize], obs: &[f32], goals: &[f32], out: &mut [(usize, f32)]) {
    let n = live.len();
    let AgentDriver { learners, act, rule, .. } = agent;
    let (act, rule) = (*act, *rule);
    match act {
        ActMode::Greedy | ActMode::Epsilon(_) => {
            let mut mean: Vec<f32> = Vec::new();
            // The vote needs every member's own Q; the mean needs only their sum.
            let mut each: Vec<Vec<f32>> = Vec::new();
            for (i, learner) in learners.iter_mut().enumerate() {
                let q = learner.q_values(obs, goals, n, false);
                if i == 0 {
                    mean.extend_from_slice(q);
                } else {
                    mean.iter_mut().zip(q).for_each(|(m, v)| *m += v);
                }
                if rule == EnsembleRule::Vote {
                    each.push(q.to_vec());
                }
            }
            if learners.len() > 1 {
                let k = learners.len() as f32;
                mean.iter_mut().for_each(|m| *m /= k);
            }
            let a = mean.len() / n.max(1);
            let mut members: Vec<&[f32]> = Vec::with_capacity(each.len());
            for (k, o) in out.iter_mut().enumerate().take(n) {
                members.clear();
                members.extend(each.iter().map(|q| &q[k * a..(k + 1) * a]));
                *o = ensemble_action(rule, &members, &mean[k * a..(k + 1) * a]);
            }
        }
        ActMode::Noisy => {
            // One forward per env, each under the noise of its own (episode, step); an ensemble
            // is refused noisy acting, so there is one learner.
            let learner = &mut learners[0];
            let (ol, gl) = (obs.len() / n.max(1), goals.len() / n.max(1));
            for (k, &j) in live.iter().enumerate() {
                let (spec, out_k) = slots[j].current.as_ref().expect("live slot");
                let seed = crate::agent::derive_seed(spec.seed, NOISE_SUBSTREAM, out_k.steps as u64);
                learner.sample_online_noise_from(seed);
                out[k] = best_action(learner.q_values(&obs[k * ol..(k + 1) * ol], &goals[k * gl..(k + 1) * gl], 1, true));
            }
        }
    }
    if let ActMode::Epsilon(eps) = act {
        let na = learners[0].net().cfg.actions;
        for (k, &j) in live.iter().enumerate() {
            let rng = &mut slots[j].rng;
            if rng.random::<f32>() < eps {
                out[k].0 = rng.random_range(0..na);
            }
        }
    }
}

/// The agent, the random policy or the oracle on `world` (`opts.world`, loaded), without
/// writing: the report and every episode (the caller completes the report, then writes it once).
fn evaluate_discrete(
    env_cfg: &EnvConfig,
    world: &World,
    agent: &str,
    policy: &str,
    checkpoint: &str,
    mut driver: Driver<'_>,
    opts: &EvalOptions,
) -> Result<(EvalReport, Vec<EpisodeOutcome>)> {
    let clock = Instant::now();
    let n = episode_count(world, opts)?;
    let is_agent = matches!(driver, Driver::Agent(_));
    // Goals only for agents that see them (an obstacle agent on a world with goals drives
    // without one); the random policy and the oracle play the world's goals, as the baseline does.
    let gf = env_cfg.goal_features();
    let goal_count = if gf > 0 || !is_agent { world.goals.len() } else { 0 };
    if gf > 0 && goal_count == 0 {
        return Err(Error::Argument(format!("agent {agent} needs goals; world {} has none", world.name)));
    }
    let na = env_cfg.actions.len();
    let list = episode_list(start_count(world), goal_count, n, opts.seed);
    let layouts = layout_seeds(world, opts.layouts)?;
    let mut slots = make_slots(env_cfg, &list, opts.envs, &layouts)?;
    let renderer = slots[0].env.renderer_name();
    let gamma = match &driver {
        Driver::Agent(agent) => agent.gamma,
        _ => 1.0,
    };
    let mut done: Vec<Option<EpisodeOutcome>> = vec![None; n];
    for s in &mut slots {
        s.begin(world)?;
    }
    let (mut obs, mut goals, mut live) = (Vec::new(), Vec::new(), Vec::new());
    let mut picked: Vec<(usize, f32)> = Vec::new();
    loop {
        live.clear();
        obs.clear();
        goals.clear();
        for (j, s) in slots.iter().enumerate() {
            if s.current.is_some() {
                live.push(j);
                obs.extend_from_slice(&s.obs);
                goals.extend_from_slice(&s.features);
            }
        }
        if live.is_empty() {
            break;
        }
        // The network acts for every live env at once; the other policies act per env, in parallel below.
        let mut chosen: Vec<Option<usize>> = vec![None; slots.len()];
        if let Driver::Agent(agent) = &mut driver {
            picked.resize(live.len(), (0, 0.0));
            agent_actions(agent, &mut slots, &live, &obs, &goals, &mut picked);
            for (k, &j) in live.iter().enumerate() {
                chosen[j] = Some(picked[k].0);
                let (_, out) = slots[j].current.as_mut().expect("live slot");
                if out.steps == 0 {
                    out.start_value = Some(picked[k].1 as f64);
                }
            }
        }
        let oracle = match &driver {
            Driver::Oracle { fixed, actions, substeps } => Some((fixed.as_deref(), actions.as_slice(), *substeps)),
            _ => None,
        };
        let ended: Vec<Result<Option<EpisodeOutcome>>> = slots
            .par_iter_mut()
            .zip(chosen.par_iter())
            .map(|(s, a)| {
                let Some((spec, _)) = &s.current else { return Ok(None) };
                let goal = spec.goal;
                let a = match (*a, oracle) {
                    (Some(a), _) => a,
                    (None, Some((Some(o), ..))) => o.act(s.env.pose(), s.env.drive(), goal),
                    (None, Some((None, actions, substeps))) => {
                        let seed = s.env.world().procedural.as_ref().map(|l| l.seed).expect("a procedural world's env has a layout");
                        if s.layout_oracle.as_ref().is_none_or(|(k, _)| *k != seed) {
                            s.layout_oracle = Some((seed, Oracle::new(s.env.world(), actions, substeps)?));
                        }
                        let (_, o) = s.layout_oracle.as_ref().expect("just built");
                        o.act(s.env.pose(), s.env.drive(), goal)
                    }
                    (None, None) => s.rng.random_range(0..na),
                };
                if s.step(a, gamma)? {
                    let out = s.current.take().map(|c| c.1);
                    s.begin(world)?;
                    Ok(out)
                } else {
                    Ok(None)
                }
            })
            .collect();
        for out in ended.into_iter().collect::<Result<Vec<_>>>()?.into_iter().flatten() {
            let i = out.index;
            done[i] = Some(out);
        }
    }
    let mut outcomes: Vec<EpisodeOutcome> = done.into_iter().map(|o| o.expect("every episode played")).collect();
    if goal_count > 0 {
        // SPL's ℓ: the shortest collision-free path on the baseline's grid (as for the baseline).
        let lengths = shortest_lengths(world, &outcomes, &layouts)?;
        for (o, l) in outcomes.iter_mut().zip(lengths) {
            o.shortest = Some(l);
        }
    }
    let mut report = output::aggregate(agent, policy, checkpoint, world, opts.seed, &outcomes, &env_cfg.actions);
    report.collision_arc_deg = env_cfg.collision_arc_deg;
    report.layouts = world.procedural.is_some().then(|| opts.layouts.name().to_string());
    if let Driver::Agent(agent) = &driver {
        report.act = agent.act.to_string();
        report.calibration = output::calibration(gamma, &outcomes);
    }
    report.envs = slots.len();
    report.wall_time_s = clock.elapsed().as_secs_f64();
    report.renderer = renderer;
    Ok((report, outcomes))
}

/// Evaluates the classical baseline (A* on the known map, QP smoothing, DWA) on
/// `opts.world`'s episode list, as the agents are evaluated: the same episodes, metrics,
/// intervals and files. Needs a world with goals. `actions` is the discrete action list the
/// continuous commands are binned to (nearest action within 0.1 m/s and π/24 rad/s).
pub fn evaluate_baseline(actions: &[(f32, f32)], opts: &EvalOptions, setup: &BaselineOptions) -> Result<EvalReport> {
    let (report, outcomes) = play_baseline(actions, opts, setup)?;
    output::write(&opts.out_dir, &report, &outcomes)?;
    Ok(report)
}

/// [`evaluate_baseline`] without writing: the report and every episode.
pub fn play_baseline(actions: &[(f32, f32)], opts: &EvalOptions, setup: &BaselineOptions) -> Result<(EvalReport, Vec<EpisodeOutcome>)> {
    let clock = Instant::now();
    let world = World::load(&opts.world)?;
    refuse_procedural(&world, "the baseline")?;
    if opts.collision_arc_deg.is_some_and(|a| a < PROTOCOL_COLLISION_ARC_DEG) {
        return Err(Error::Argument(
            "the baseline counts collisions on the whole laser ring; --collision-arc-deg is for the other policies".into(),
        ));
    }
    if world.goals.is_empty() {
        return Err(Error::Argument(format!("the baseline plans to a goal; world {} has none", world.name)));
    }
    let n = episode_count(&world, opts)?;
    let list = episode_list(world.starts.len(), world.goals.len(), n, opts.seed);
    let envs = opts.envs.clamp(1, n);
    let shares: Vec<Vec<EpisodeSpec>> = (0..envs).map(|j| share(&list, j, envs)).collect();
    let results: Vec<Result<baseline::BaselineEval>> =
        shares.into_par_iter().map(|mine| baseline::drive_baseline(&world, &mine, setup)).collect();
    let mut done: Vec<Option<EpisodeOutcome>> = vec![None; n];
    let (mut other, mut plan_failures, mut driver) = (0u64, 0usize, String::new());
    for r in results {
        let eval = r?;
        plan_failures += eval.plan_failures();
        driver = eval.driver.clone();
        for rec in &eval.records {
            other += rec.commands.iter().filter(|&&(v, w)| baseline::bin_command(actions, v, w).is_none()).count() as u64;
            done[rec.spec.index] = Some(baseline_outcome(&world, rec, actions));
        }
    }
    let outcomes: Vec<EpisodeOutcome> = done.into_iter().map(|o| o.expect("every episode played")).collect();
    let agent = match setup.envelope {
        crate::planner::Envelope::Agent => "baseline".to_string(),
        e => format!("baseline-{}", e.name()),
    };
    let mut report = output::aggregate(&agent, "baseline", "", &world, opts.seed, &outcomes, actions);
    report.envs = envs;
    report.wall_time_s = clock.elapsed().as_secs_f64();
    report.renderer = "none (the baseline is given the map)".into();
    report.baseline = Some(baseline_facts(setup, &driver, other, plan_failures));
    Ok((report, outcomes))
}

/// The baseline's own eval.json fields for a run of `setup` on `driver`.
pub fn baseline_facts(setup: &BaselineOptions, driver: &str, actions_other: u64, plan_failures: usize) -> output::BaselineFacts {
    let search = match setup.algorithm {
        crate::planner::Algorithm::AStar => "A*",
        crate::planner::Algorithm::Dijkstra => "Dijkstra",
    };
    output::BaselineFacts {
        map_given: true,
        note: baseline::MAP_NOTE.into(),
        envelope: setup.envelope.name().into(),
        planner: format!("{search} on the inflated cost grid + clarabel QP smoothing + DWA"),
        driver: driver.into(),
        actions_other,
        plan_failures,
    }
}

/// One baseline episode as the agents' outcome.
pub fn baseline_outcome(world: &World, rec: &baseline::EpisodeRecord, actions: &[(f32, f32)]) -> EpisodeOutcome {
    let spec = rec.spec;
    let mut trajectory = Vec::with_capacity(rec.poses.len());
    for (k, &pose) in rec.poses.iter().enumerate() {
        let action = k.checked_sub(1).and_then(|i| rec.commands.get(i)).and_then(|&(v, w)| baseline::bin_command(actions, v, w));
        let collided = k > 0 && rec.collided.get(k - 1).copied().unwrap_or(false);
        let last = k + 1 == rec.poses.len();
        trajectory.push(TrajPoint { pose, action, collided, goal_reached: last && rec.goal_reached });
    }
    EpisodeOutcome {
        index: spec.index,
        start: spec.start,
        start_pose: world.rules.start_jitter.apply(world.starts[spec.start], spec.jitter),
        start_value: None,
        discounted_return: 0.0,
        collided: rec.any_collision(),
        goal_reached: rec.goal_reached,
        truncated: rec.timed_out(world.rules.collision_ends_episode),
        steps: rec.commands.len(),
        path_length: rec.path_length() as f64,
        shortest: Some(rec.shortest.map_or_else(|| straight_line(world, &spec), |l| l as f64)),
        goal: spec.goal.map(|g| world.goals[g]),
        trajectory,
    }
}

/// SPL's ℓ per episode: the planner's grid shortest path from the (jittered) start to within
/// the goal radius, or the straight line when the grid has none.
fn shortest_lengths(world: &World, outcomes: &[EpisodeOutcome], layouts: &[u64]) -> Result<Vec<f64>> {
    use crate::planner::grid::{CostGrid, GridConfig};
    // One grid per layout (a fixed world has one).
    let mut grids: std::collections::HashMap<usize, (World, CostGrid)> = std::collections::HashMap::new();
    let mut out = Vec::with_capacity(outcomes.len());
    for o in outcomes {
        let s = o.start_pose;
        let Some(g) = o.goal else {
            out.push(0.0);
            continue;
        };
        let (layout, w) = match &world.procedural {
            Some(l) => {
                let i = o.start / l.spec.starts_per_layout();
                (i, if grids.contains_key(&i) { None } else { Some(l.spec.layout(layouts[i])?) })
            }
            None => (0, if grids.contains_key(&0) { None } else { Some(world.clone()) }),
        };
        if let Some(w) = w {
            let grid = CostGrid::for_world(&w, GridConfig::default())?;
            grids.insert(layout, (w, grid));
        }
        let (w, grid) = &grids[&layout];
        let straight = ((g[0] - s.x).hypot(g[1] - s.y)) as f64;
        out.push(crate::eval::baseline::shortest_path_length(grid, [s.x, s.y], g, w.rules.goal_radius).map_or(straight, |l| l as f64));
    }
    Ok(out)
}

/// Straight-line start→goal distance of `spec` (SPL's ℓ when the grid has no path).
fn straight_line(world: &World, spec: &EpisodeSpec) -> f64 {
    let s = world.rules.start_jitter.apply(world.starts[spec.start], spec.jitter);
    spec.goal.map_or(0.0, |g| ((world.goals[g][0] - s.x).hypot(world.goals[g][1] - s.y)) as f64)
}

#[cfg(test)]
mod tests {
    use super::{ensemble_action, EnsembleRule};

    fn mean(members: &[&[f32]]) -> Vec<f32> {
        let k = members.len() as f32;
        (0..members[0].len()).map(|a| members.iter().map(|q| q[a]).sum::<f32>() / k).collect()
    }

    /// Four members prefer action 1 by 0.1; the fifth prefers action 2 by 10. Their mean Q,
    /// [0, 0.08, 2.0], picks 2; the vote picks 1, four to one.
    #[test]
    fn one_confident_member_carries_the_mean_but_not_the_vote() {
        let calm: &[f32] = &[0.0, 0.1, 0.0];
        let loud: &[f32] = &[0.0, 0.0, 10.0];
        let members = [calm, calm, calm, calm, loud];
        let m = mean(&members);
        assert!((m[1] - 0.08).abs() < 1e-6 && (m[2] - 2.0).abs() < 1e-6, "{m:?}");
        assert_eq!(ensemble_action(EnsembleRule::MeanQ, &members, &m), (2, m[2]));
        assert_eq!(ensemble_action(EnsembleRule::Vote, &members, &m), (1, m[1]));
    }

    /// Two votes each for actions 0 and 3 (and one for 1): the tie goes to the larger mean Q;
    /// equal means go to the first action, as a single network's argmax does.
    #[test]
    fn a_tied_vote_goes_to_the_larger_mean_q() {
        let a: &[f32] = &[1.0, 0.0, 0.0, 0.5];
        let b: &[f32] = &[0.0, 0.0, 0.0, 3.0];
        let c: &[f32] = &[0.0, 2.0, 0.0, 0.0];
        let members = [a, a, b, b, c];
        let m = mean(&members); // [0.4, 0.4, 0, 1.4]
        assert_eq!(ensemble_action(EnsembleRule::Vote, &members, &m).0, 3);
        let even: &[f32] = &[1.0, 0.0, 1.0];
        let flip: &[f32] = &[0.0, 0.0, 1.0];
        let first: &[f32] = &[1.0, 0.0, 0.0];
        let members = [first, flip];
        assert_eq!(ensemble_action(EnsembleRule::Vote, &members, even).0, 0, "1 vote each, equal mean: the first");
        // One member: its own argmax under both rules.
        assert_eq!(ensemble_action(EnsembleRule::Vote, &[b], b), ensemble_action(EnsembleRule::MeanQ, &[b], b));
    }
}
