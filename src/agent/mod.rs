//! Agents: D3QN and Rainbow on top of the replay buffer and the learner.
//!
//! The RL target math lives here as pure functions ([`projection`], [`d3qn`],
//! [`rainbow`]) and the exploration/importance schedules in [`schedule`];
//! [`Agent`] glues them to a [`Learner`] and a [`PrioritizedReplay`]:
//! acting (random warm-up, ε-greedy or noisy), storing transitions, and a
//! learner step every `learn_every` env steps, which reports its [`LearnStats`].

pub mod d3qn;
pub mod mirror;
pub mod projection;
pub mod rainbow;
pub mod schedule;
pub mod stats;

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::config::{AgentConfig, AlgoKind};
use crate::error::{Error, Result};
use crate::nn::{Algo, Learner, LearnerConfig, QNetConfig};
use crate::replay::{PrioritizedReplay, ReplayConfig, SampledBatch, StepRecord};
use mirror::Mirror;
use schedule::{ExponentialEpsilon, LinearBeta, LinearLrDecay};
pub use stats::LearnStats;

/// Resolution of the training-progress clock the schedules run on: progress
/// is a fraction of the budget, counted in millionths.
pub const PROGRESS_UNITS: u64 = 1_000_000;

/// What the agent sees and does: image size, stack depth, goal features, actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObsShape {
    /// Image width W in pixels.
    pub width: usize,
    /// Image height H in pixels.
    pub height: usize,
    /// Frames per stacked observation (4).
    pub stack: usize,
    /// Goal features after the CNN's flatten (0 or 2).
    pub goal_features: usize,
    /// Number of discrete actions.
    pub actions: usize,
}

impl ObsShape {
    /// Values in one stacked observation `[stack, H, W]`.
    pub fn obs_len(&self) -> usize {
        self.stack * self.height * self.width
    }
}

/// Everything of an agent that is not the network or the buffer: counters,
/// schedules and RNG streams, serialised whole into checkpoints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentState {
    /// Env steps observed so far.
    pub env_steps: u64,
    /// Learner steps done so far.
    pub learner_steps: u64,
    /// Fraction of the training budget done, in millionths (set by the loop).
    pub progress: u64,
    /// D3QN's ε over `progress`.
    pub epsilon: ExponentialEpsilon,
    /// PER β over `progress`.
    pub beta: LinearBeta,
    /// Stream of the random warm-up and ε-greedy draws.
    pub act_rng: Pcg64,
    /// Stream of the replay's stratified sampling.
    pub sample_rng: Pcg64,
}

/// A D3QN or Rainbow agent: learner, replay buffer, schedules. With `[agent] ensemble = K`
/// it trains K learners side by side on the same samples (each with its own initialisation,
/// noise and target net), acts on their mean Q and gives each sample their mean priority.
pub struct Agent {
    cfg: AgentConfig,
    shape: ObsShape,
    /// The learners; the first is the one of a single-network agent, with the same seed.
    learners: Vec<Learner>,
    /// The members' summed Q of the observation being acted on (`ensemble` > 1): its argmax is their mean's.
    mean_q: Vec<f32>,
    replay: PrioritizedReplay,
    state: AgentState,
    batch: SampledBatch,
    targets: Vec<f32>,
    priorities: Vec<f32>,
    /// One further ensemble member's priorities, before they are added to `priorities`.
    member_priorities: Vec<f32>,
    /// Q of the batch's taken actions after the last learner step (diagnostics).
    taken_q: Vec<f32>,
    /// The C51 support z_i (a copy, so it can be read while the learner is borrowed).
    support: Vec<f32>,
    /// Left-right mirror augmentation of sampled transitions (`[agent] mirror_prob`).
    mirror: Option<Mirror>,
}

impl std::fmt::Debug for Agent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Agent").field("algo", &self.cfg.algo).field("shape", &self.shape).field("state", &self.state).finish()
    }
}

/// The network shape for an agent config and observation shape.
pub fn qnet_config(cfg: &AgentConfig, shape: &ObsShape) -> QNetConfig {
    QNetConfig {
        algo: match cfg.algo {
            AlgoKind::D3qn => Algo::D3qn,
            AlgoKind::Rainbow => Algo::Rainbow,
        },
        in_channels: shape.stack,
        height: shape.height,
        width: shape.width,
        goal_features: shape.goal_features,
        actions: shape.actions,
        hidden: cfg.hidden,
        atoms: cfg.atoms,
        v_min: cfg.v_min,
        v_max: cfg.v_max,
        sigma0: cfg.sigma0,
    }
}

/// A learner for `cfg` (no replay buffer): what evaluation loads a checkpoint into.
pub fn make_learner(cfg: &AgentConfig, shape: &ObsShape, seed: u64) -> Result<Learner> {
    let lc = LearnerConfig { lr: cfg.lr, adam_eps: cfg.adam_eps, tau: cfg.tau, batch: cfg.batch, threads: cfg.threads, seed };
    let mut learner = Learner::new(qnet_config(cfg, shape), lc)?;
    learner.set_grad_clip_norm(cfg.grad_clip_norm)?;
    learner.set_target_noise(cfg.target_noise.unwrap_or(true));
    Ok(learner)
}

/// The directory of ensemble member `k` inside a checkpoint's `agent/`: `learner` for the
/// first (a single network's), `learner_<k>` for the others.
pub fn member_dir(k: usize) -> String {
    if k == 0 {
        "learner".into()
    } else {
        format!("learner_{k}")
    }
}

/// Greedy actions for `n` stacked observations with the mean weights only
/// (no noise), written to `out [n]`.
pub fn greedy_actions(learner: &mut Learner, obs: &[f32], goals: &[f32], n: usize, out: &mut [usize]) {
    let q = learner.q_values(obs, goals, n, false);
    let a = q.len() / n.max(1);
    for (i, o) in out.iter_mut().enumerate().take(n) {
        *o = d3qn::greedy(&q[i * a..(i + 1) * a]);
    }
}

/// Sub-seed `index` of stream `stream` of the run seed `seed` (SplitMix64 mixing),
/// so that every random stream of a run is independent and reproducible.
pub fn derive_seed(seed: u64, stream: u64, index: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03);
    for _ in 0..2 {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
    }
    z
}

/// Stream tags for [`derive_seed`].
pub mod streams {
    /// Network initialisation and noise.
    pub const LEARNER: u64 = 1;
    /// Random warm-up and ε-greedy.
    pub const ACT: u64 = 2;
    /// Replay sampling.
    pub const SAMPLE: u64 = 3;
    /// Training env resets (index = episode).
    pub const TRAIN_ENV: u64 = 4;
    /// Evaluation env resets (index = episode); never used by training.
    pub const EVAL_ENV: u64 = 5;
    /// Training layouts of a procedural world (index = episode / resample_every).
    pub const TRAIN_LAYOUT: u64 = 6;
}

impl Agent {
    /// A fresh agent for observations of `shape`, with all streams derived from `seed`
    /// (learner k of an ensemble from index k of the learner stream).
    pub fn new(cfg: &AgentConfig, shape: ObsShape, seed: u64) -> Result<Agent> {
        let learners = (0..cfg.members())
            .map(|k| make_learner(cfg, &shape, derive_seed(seed, streams::LEARNER, k as u64)))
            .collect::<Result<Vec<_>>>()?;
        if learners[0].net().cfg.actions != shape.actions {
            return Err(Error::Argument("agent: learner action count mismatch".into()));
        }
        let rc = ReplayConfig {
            capacity: cfg.buffer,
            lanes: 1,
            frame_height: shape.height,
            frame_width: shape.width,
            stack: shape.stack,
            goal_features: shape.goal_features,
            n_step: cfg.n_step,
            gamma: cfg.gamma as f64,
            alpha: cfg.per_alpha as f64,
            eps: cfg.per_eps as f64,
        };
        let replay = PrioritizedReplay::new(rc)?;
        let epsilon = ExponentialEpsilon::reaching_min_at(
            cfg.epsilon_start as f64,
            (cfg.epsilon_min as f64).max(1e-9),
            PROGRESS_UNITS,
            cfg.epsilon_decay_fraction as f64,
        )?;
        let state = AgentState {
            env_steps: 0,
            learner_steps: 0,
            progress: 0,
            epsilon,
            beta: LinearBeta::new(cfg.per_beta0 as f64, 1.0, PROGRESS_UNITS)?,
            act_rng: Pcg64::seed_from_u64(derive_seed(seed, streams::ACT, 0)),
            sample_rng: Pcg64::seed_from_u64(derive_seed(seed, streams::SAMPLE, 0)),
        };
        let atoms = if cfg.algo == AlgoKind::Rainbow { cfg.atoms } else { 1 };
        Ok(Agent {
            cfg: cfg.clone(),
            shape,
            replay,
            state,
            batch: SampledBatch::default(),
            targets: vec![0.0; cfg.batch * atoms],
            priorities: vec![0.0; cfg.batch],
            member_priorities: vec![0.0; cfg.batch],
            taken_q: vec![0.0; cfg.batch],
            support: learners[0].support().to_vec(),
            mean_q: vec![0.0; shape.actions],
            learners,
            mirror: None,
        })
    }

    /// Mirrors sampled transitions with `mirror` (None: never, the default). Its draws come
    /// from the replay's sampling stream, so an agent without a mirror draws as before.
    pub fn set_mirror(&mut self, mirror: Option<Mirror>) {
        self.mirror = mirror;
    }

    /// The config the agent was built from.
    pub fn config(&self) -> &AgentConfig {
        &self.cfg
    }

    /// Counters, schedules and RNG streams.
    pub fn state(&self) -> &AgentState {
        &self.state
    }

    /// The (first) learner (weights, target, Adam).
    pub fn learner(&self) -> &Learner {
        &self.learners[0]
    }

    /// The (first) learner, mutably.
    pub fn learner_mut(&mut self) -> &mut Learner {
        &mut self.learners[0]
    }

    /// Every learner, mutably (greedy evaluation at the end of training): one, or the
    /// ensemble's members.
    pub fn learners_mut(&mut self) -> &mut [Learner] {
        &mut self.learners
    }

    /// The replay buffer.
    pub fn replay(&self) -> &PrioritizedReplay {
        &self.replay
    }

    /// Sets how far through the budget training is (a fraction in [0, 1]);
    /// ε and β follow it.
    pub fn set_progress(&mut self, fraction: f64) {
        self.state.progress = (fraction.clamp(0.0, 1.0) * PROGRESS_UNITS as f64).round() as u64;
    }

    /// How far through the budget training is, as a fraction in [0, 1].
    pub fn progress(&self) -> f64 {
        self.state.progress as f64 / PROGRESS_UNITS as f64
    }

    /// The learning rate of the next learner step: `lr`, or its decay toward `lr_final`.
    pub fn lr(&self) -> f32 {
        LinearLrDecay::of(&self.cfg).map_or(self.cfg.lr, |d| d.value(self.progress()) as f32)
    }

    /// PER's β now: over the budget's progress, or over env steps with `per_beta_steps`.
    pub fn beta(&self) -> f64 {
        match self.cfg.per_beta_steps {
            Some(n) => LinearBeta { start: self.cfg.per_beta0 as f64, end: 1.0, steps: n }.value(self.state.env_steps),
            None => self.state.beta.value(self.state.progress),
        }
    }

    /// Whether the random warm-up is still running.
    pub fn warming_up(&self) -> bool {
        self.state.env_steps < self.cfg.initial_random_steps
    }

    /// Current ε (D3QN; 1 during warm-up) or mean |σ| of the noisy layers (Rainbow).
    pub fn exploration(&self) -> f32 {
        match self.cfg.algo {
            AlgoKind::D3qn if self.warming_up() => 1.0,
            AlgoKind::D3qn => self.state.epsilon.value(self.state.progress) as f32,
            AlgoKind::Rainbow => self.learners[0].noise_sigma_mean(),
        }
    }

    /// The training action for the stacked observation `obs [stack, H, W]` and
    /// goal features `goal`: uniform during the warm-up, then ε-greedy (D3QN)
    /// or greedy under the current noise sample (Rainbow).
    pub fn act(&mut self, obs: &[f32], goal: &[f32]) -> usize {
        let a = self.shape.actions;
        if self.warming_up() {
            return self.state.act_rng.random_range(0..a);
        }
        let noisy = match self.cfg.algo {
            AlgoKind::D3qn => {
                let eps = self.state.epsilon.value(self.state.progress);
                if let Some(r) = d3qn::explore(eps, a, &mut self.state.act_rng) {
                    return r;
                }
                false
            }
            AlgoKind::Rainbow => true,
        };
        if let [learner] = self.learners.as_mut_slice() {
            return d3qn::greedy(learner.q_values(obs, goal, 1, noisy));
        }
        self.mean_q.fill(0.0);
        for learner in &mut self.learners {
            for (m, &q) in self.mean_q.iter_mut().zip(learner.q_values(obs, goal, 1, noisy)) {
                *m += q;
            }
        }
        // The argmax of the sum is the argmax of the mean.
        d3qn::greedy(&self.mean_q)
    }

    /// Begins an episode with its first frame `[H, W]` and goal features.
    pub fn start_episode(&mut self, frame: &[f32], goal: &[f32]) -> Result<()> {
        self.replay.start_episode(0, frame, goal)
    }

    /// Records one env step (the action taken, its reward, the new newest frame
    /// and goal, the end flags) and, when one is due, runs a learner step.
    /// Returns that step's diagnostics (its mean per-sample loss among them), or `None`
    /// when no learning happened.
    pub fn observe(
        &mut self,
        action: usize,
        reward: f32,
        next_frame: &[f32],
        next_goal: &[f32],
        terminated: bool,
        truncated: bool,
    ) -> Result<Option<LearnStats>> {
        self.replay.push_step(0, action, StepRecord { reward, terminated, truncated }, next_frame, next_goal)?;
        self.state.env_steps += 1;
        let due = self.state.env_steps > self.cfg.initial_random_steps
            && self.state.env_steps.is_multiple_of(self.cfg.learn_every)
            && self.replay.len() >= self.cfg.batch;
        if due {
            self.learn().map(Some)
        } else {
            Ok(None)
        }
    }

    /// One learner step: sample, then for each learner bootstrap, targets, train and its
    /// priorities; the samples' priorities (the learners' mean) and the first learner's
    /// diagnostics, read from what the step left (they change nothing of it).
    fn learn(&mut self) -> Result<LearnStats> {
        let b = self.cfg.batch;
        let is_rainbow = self.cfg.algo == AlgoKind::Rainbow;
        if is_rainbow {
            // Fresh online noise for this learning step (and the acting until the next one).
            for learner in &mut self.learners {
                learner.reset_noise();
            }
        }
        let beta = self.beta();
        self.replay.sample(b, beta, &mut self.state.sample_rng, &mut self.batch)?;
        if let Some(m) = &self.mirror {
            m.apply(&mut self.batch, &mut self.state.sample_rng);
        }
        let step = self.state.learner_steps + 1;
        let lr = self.cfg.lr_final.is_some().then(|| self.lr());
        let members = self.learners.len();
        let s = &self.batch;
        let mut first = None;
        for (k, learner) in self.learners.iter_mut().enumerate() {
            // The online net's forwards on s and s' run as one pass (see Learner::bootstrap_pair).
            let boot = learner.bootstrap_pair(&s.obs, &s.goals, &s.next_obs, &s.next_goals, b);
            match self.cfg.algo {
                AlgoKind::D3qn => d3qn::td_targets(&s.returns, &s.discounts, boot, &mut self.targets),
                AlgoKind::Rainbow => rainbow::categorical_targets(&self.support, boot, &s.returns, &s.discounts, &mut self.targets),
            }
            if let Some(lr) = lr {
                // From the progress (restored on resume), so a resumed run steps with the same rates.
                learner.set_lr(lr)?;
            }
            let losses = learner.train_prepared(&s.actions, &self.targets, &s.weights)?;
            let mean = losses.iter().map(|&l| l as f64).sum::<f64>() / b as f64;
            if !mean.is_finite() {
                let whose = if members > 1 { format!(" of ensemble member {k}") } else { String::new() };
                return Err(Error::NonFinite { what: format!("loss{whose} at learner step {step}") });
            }
            if k == 0 {
                let loss_kl = is_rainbow.then(|| rainbow::mean_kl(losses, &self.targets, self.cfg.atoms));
                first = Some((mean, loss_kl));
            }
            // The first learner's priorities land in `priorities`, the others' are added to them.
            let out = if k == 0 { &mut self.priorities } else { &mut self.member_priorities };
            match self.cfg.algo {
                AlgoKind::D3qn => {
                    for (p, &l) in out.iter_mut().zip(losses) {
                        *p = d3qn::td_error_from_huber(l);
                    }
                }
                AlgoKind::Rainbow => rainbow::priorities(self.cfg.priority, losses, &self.targets, self.cfg.atoms, out),
            }
            if k > 0 {
                for (p, &q) in self.priorities.iter_mut().zip(&self.member_priorities) {
                    *p += q;
                }
            }
        }
        if members > 1 {
            for p in &mut self.priorities {
                *p /= members as f32;
            }
        }
        let (mean, loss_kl) = first.expect("an agent has at least one learner");
        self.replay.update_priorities(&s.indices, &s.generations, &self.priorities)?;
        self.state.learner_steps = step;
        let learner = &self.learners[0];
        stats::taken_action_q(learner.last_train_output(), &s.actions, self.shape.actions, &self.support, &mut self.taken_q);
        let grad_norm = learner.last_grad_norm();
        let stats = stats::batch_stats(mean as f32, loss_kl, &self.taken_q[..b], &s.weights, &s.discounts, grad_norm, beta);
        Ok(stats)
    }

    /// Checks that every online and target weight is finite.
    pub fn check_weights(&self) -> Result<()> {
        let bad = |w: &[f32]| w.iter().position(|v| !v.is_finite());
        let step = self.state.learner_steps;
        for (k, learner) in self.learners.iter().enumerate() {
            let whose = if self.learners.len() > 1 { format!(" of ensemble member {k}") } else { String::new() };
            if let Some(i) = bad(learner.online_params()) {
                return Err(Error::NonFinite { what: format!("online weight {i}{whose} after learner step {step}") });
            }
            if let Some(i) = bad(learner.target_params()) {
                return Err(Error::NonFinite { what: format!("target weight {i}{whose} after learner step {step}") });
            }
        }
        Ok(())
    }

    /// Writes the agent into directory `dir`: `learner/` (weights, target, Adam,
    /// noise RNG; an ensemble's further members in `learner_1/`, `learner_2/`...),
    /// `agent_state.json` (counters, schedules, RNGs) and, when `with_replay`, `replay.bin`
    /// (frames, priorities, sum tree).
    pub fn save(&self, dir: &Path, with_replay: bool) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io("creating directory", dir, e))?;
        for (k, learner) in self.learners.iter().enumerate() {
            learner.save(&dir.join(member_dir(k)))?;
        }
        let json = serde_json::to_vec_pretty(&self.state).map_err(|e| Error::Argument(format!("serialising agent state: {e}")))?;
        crate::fsutil::atomic_write(&dir.join("agent_state.json"), &json)?;
        if with_replay {
            self.replay.save(&dir.join("replay.bin"))?;
        }
        Ok(())
    }

    /// Restores what [`Agent::save`] wrote into this agent (built from the same
    /// config). Without `replay.bin` the buffer starts empty (not bit-exact).
    pub fn load(&mut self, dir: &Path) -> Result<()> {
        for (k, learner) in self.learners.iter_mut().enumerate() {
            learner.load(&dir.join(member_dir(k)))?;
        }
        let path = dir.join("agent_state.json");
        let bytes = std::fs::read(&path).map_err(|e| Error::io("reading", &path, e))?;
        self.state = serde_json::from_slice(&bytes).map_err(|e| Error::Checkpoint { path: path.clone(), message: e.to_string() })?;
        let rpath = dir.join("replay.bin");
        if rpath.exists() {
            let replay = PrioritizedReplay::load(&rpath)?;
            if replay.config() != self.replay.config() {
                return Err(Error::Checkpoint {
                    path: rpath,
                    message: format!(
                        "the replay buffer differs from the config's: {}",
                        crate::error::differences(replay.config(), self.replay.config())
                    ),
                });
            }
            self.replay = replay;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ENSEMBLE: &str = r#"
[env]
world = "obstacles"
reward = "simple"
width = 36
height = 36

[agent]
algo = "d3qn"
hidden = 16
batch = 8
buffer = 600
initial_random_steps = 40
learn_every = 2
threads = 1
# ε = 1e-6: acting is greedy but for one step in a million
epsilon_start = 0.000001
epsilon_min = 0.000001
ensemble = 2

[train]
env_steps = 240
"#;

    fn agent(text: &str) -> (Agent, AgentConfig, ObsShape) {
        let cfg = crate::config::Config::parse(Path::new("ens.toml"), text).unwrap().agent;
        let shape = ObsShape { width: 36, height: 36, stack: 4, goal_features: 0, actions: 10 };
        (Agent::new(&cfg, shape, 5).unwrap(), cfg, shape)
    }

    /// A frame that changes with `t`, so that the batch's transitions differ.
    fn frame(t: usize) -> Vec<f32> {
        (0..36 * 36).map(|i| ((i * 7 + t * 13) % 97) as f32 / 97.0).collect()
    }

    /// A copy of `learner` through its own save and load.
    fn copy(learner: &Learner, cfg: &AgentConfig, shape: &ObsShape, dir: &Path) -> Learner {
        learner.save(dir).unwrap();
        let mut c = make_learner(cfg, shape, 0).unwrap();
        c.load(dir).unwrap();
        c
    }

    #[test]
    fn the_members_learn_from_one_batch_and_its_priorities_are_their_mean() {
        let (mut two, cfg, shape) = agent(ENSEMBLE);
        let (mut one, ..) = agent(&ENSEMBLE.replace("ensemble = 2\n", ""));
        let tmp = tempfile::tempdir().unwrap();
        for a in [&mut two, &mut one] {
            a.start_episode(&frame(0), &[]).unwrap();
        }
        let mut copies = Vec::new();
        for t in 1..=cfg.initial_random_steps as usize + cfg.learn_every as usize {
            if t == cfg.initial_random_steps as usize + cfg.learn_every as usize {
                // The members as they are before the first learner step.
                copies = (0..2).map(|k| copy(&two.learners[k], &cfg, &shape, &tmp.path().join(format!("m{k}")))).collect();
            }
            let (action, reward) = (t % 10, if t % 5 == 0 { -10.0 } else { 0.1 });
            let learned = two.observe(action, reward, &frame(t), &[], t % 5 == 0, false).unwrap();
            one.observe(action, reward, &frame(t), &[], t % 5 == 0, false).unwrap();
            if t % 5 == 0 {
                for a in [&mut two, &mut one] {
                    a.start_episode(&frame(t + 100), &[]).unwrap();
                }
            }
            assert_eq!(learned.is_some(), copies.len() == 2, "step {t}");
        }
        assert_eq!(two.state.learner_steps, 1);
        // The first member is the single-network agent's learner, step for step.
        assert_eq!(two.learners[0].online_params(), one.learners[0].online_params());
        assert_ne!(two.learners[0].online_params(), two.learners[1].online_params());
        // Each member's priorities on the batch the step sampled, from its copy before the step.
        let s = &two.batch;
        let mut member = Vec::new();
        for c in &mut copies {
            let boot = c.bootstrap_pair(&s.obs, &s.goals, &s.next_obs, &s.next_goals, cfg.batch).to_vec();
            let mut targets = vec![0.0; cfg.batch];
            d3qn::td_targets(&s.returns, &s.discounts, &boot, &mut targets);
            let losses = c.train_prepared(&s.actions, &targets, &s.weights).unwrap();
            member.push(losses.iter().map(|&l| d3qn::td_error_from_huber(l)).collect::<Vec<f32>>());
        }
        let want: Vec<f32> = member[0].iter().zip(&member[1]).map(|(a, b)| (a + b) / 2.0).collect();
        assert_eq!(two.priorities, want);
        assert_ne!(member[0], member[1]);
        assert_eq!(one.priorities, member[0], "a single network's priorities are its own");
        // The learners after the step are their copies after the same step.
        for (k, c) in copies.iter().enumerate() {
            assert_eq!(c.online_params(), two.learners[k].online_params(), "member {k}");
        }

        // Acting (ε ≈ 0): the argmax of the members' summed (so mean) Q.
        let obs: Vec<f32> = (0..4).flat_map(|t| frame(t + 200)).collect();
        let q: Vec<Vec<f32>> = (0..2).map(|k| two.learners[k].q_values(&obs, &[], 1, false).to_vec()).collect();
        let sum: Vec<f32> = q[0].iter().zip(&q[1]).map(|(a, b)| a + b).collect();
        assert_eq!(two.act(&obs, &[]), d3qn::greedy(&sum));
        assert_eq!(one.act(&obs, &[]), d3qn::greedy(&q[0]), "the single agent's first member acts on its own Q");
    }
}
