//! The `[agent]` table of an agent config: the learning algorithm and its hyperparameters.
//!
//! Defaults are the paper's Table; where the paper is silent the
//! default is marked "assumed". `n_step` depends on the algorithm (1 for D3QN,
//! 3 for Rainbow) when it is not written.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::config::invalid;
use crate::error::Result;

/// Which deep-RL agent to train.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AlgoKind {
    /// Double + dueling DQN with prioritized replay and ε-greedy exploration.
    D3qn,
    /// Rainbow: D3QN + n-step + C51 + noisy nets.
    Rainbow,
}

impl AlgoKind {
    /// The lower-case name used in files (`"d3qn"`, `"rainbow"`).
    pub fn name(self) -> &'static str {
        match self {
            AlgoKind::D3qn => "d3qn",
            AlgoKind::Rainbow => "rainbow",
        }
    }
}

/// What Rainbow's replay priorities are computed from.
///
/// The learner returns the per-sample cross-entropy CE(m, p) = −Σ m log p; the
/// KL divergence is CE − H(m), i.e. it does not charge a transition for the
/// entropy of its own target. KL is the default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PriorityKind {
    /// KL(m ‖ p) = CE − H(m): zero when the prediction equals the target.
    Kl,
    /// The cross-entropy itself (the loss).
    Ce,
}

/// The `[agent]` table as written (every key optional except `algo`).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawAgentConfig {
    pub algo: Option<AlgoKind>,
    pub gamma: Option<f64>,
    pub lr: Option<f64>,
    pub adam_eps: Option<f64>,
    pub batch: Option<usize>,
    pub buffer: Option<usize>,
    pub hidden: Option<usize>,
    pub n_step: Option<usize>,
    pub tau: Option<f64>,
    pub epsilon_start: Option<f64>,
    pub epsilon_min: Option<f64>,
    pub epsilon_decay_fraction: Option<f64>,
    pub v_min: Option<f64>,
    pub v_max: Option<f64>,
    pub atoms: Option<usize>,
    pub sigma0: Option<f64>,
    pub priority: Option<PriorityKind>,
    pub per_alpha: Option<f64>,
    pub per_beta0: Option<f64>,
    pub per_eps: Option<f64>,
    pub learn_every: Option<u64>,
    pub initial_random_steps: Option<u64>,
    pub threads: Option<usize>,
    pub grad_clip_norm: Option<f64>,
    pub per_beta_steps: Option<u64>,
    pub mirror_prob: Option<f64>,
    pub lr_final: Option<f64>,
    pub lr_decay_start: Option<f64>,
    pub target_noise: Option<bool>,
    pub ensemble: Option<usize>,
}

/// The resolved `[agent]` table: every field set, validated. It serialises every key its
/// algorithm reads and no other, so that a run's `config.toml` shows nothing that is ignored.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentConfig {
    /// The algorithm. Required.
    pub algo: AlgoKind,
    /// Discount factor γ, in (0, 1]. Default 0.99.
    pub gamma: f32,
    /// Adam learning rate. Default 0.00025.
    pub lr: f32,
    /// Adam ε (assumed 1.5e-4, the Rainbow paper's value). Default 1.5e-4.
    pub adam_eps: f32,
    /// Mini-batch size (transitions per learner step). Default 32.
    pub batch: usize,
    /// Replay capacity in transitions. Default 100 000.
    pub buffer: usize,
    /// Width of the dueling streams' hidden layer. Default 512.
    pub hidden: usize,
    /// n of the n-step return, ≥ 1. Default 1 (D3QN) or 3 (Rainbow).
    pub n_step: usize,
    /// Soft target-update rate τ in (0, 1], applied after every learner step. Default 0.001.
    pub tau: f32,
    /// D3QN: ε at the first step after the random warm-up. Default 1.0.
    pub epsilon_start: f32,
    /// D3QN: the floor of ε. Default 0.01.
    pub epsilon_min: f32,
    /// D3QN: fraction of the training budget at which ε reaches `epsilon_min`
    /// (exponential decay in between), in (0, 1]. Default 0.6.
    pub epsilon_decay_fraction: f32,
    /// Rainbow: lowest atom of the C51 support (return units). Default −10 (assumed).
    pub v_min: f32,
    /// Rainbow: highest atom. Default 10 (assumed).
    pub v_max: f32,
    /// Rainbow: number of atoms, ≥ 2. Default 51.
    pub atoms: usize,
    /// Rainbow: noisy-layer σ0 (σ initialised to σ0/√fan_in). Default 0.5.
    pub sigma0: f32,
    /// Rainbow: what priorities are computed from. Default `kl`.
    pub priority: PriorityKind,
    /// PER exponent α in [0, 1]. Default 0.6.
    pub per_alpha: f32,
    /// PER importance exponent β at the start, annealed linearly to 1 over the budget. Default 0.4.
    pub per_beta0: f32,
    /// Small constant added to every priority so that none is zero. Default 1e-6.
    pub per_eps: f32,
    /// Env steps between learner steps (after the warm-up), ≥ 1. Default 4 (assumed).
    pub learn_every: u64,
    /// Env steps of uniformly random actions before learning starts. Default 20 000.
    pub initial_random_steps: u64,
    /// Threads of the learner's matrix kernels, ≥ 1. Default 2.
    pub threads: usize,
    /// Clip the global L2 norm of each learner step's gradient (all online parameters) to this
    /// before Adam: every gradient is scaled by `min(1, clip / norm)`. A finite number > 0;
    /// absent (the default, and the paper's configs) = no clipping.
    pub grad_clip_norm: Option<f32>,
    /// Anneal PER's β from `per_beta0` to 1 over this many env steps instead of over the
    /// budget, so that a run continued with a larger budget keeps its β (absent, the default:
    /// over the budget, as before).
    pub per_beta_steps: Option<u64>,
    /// navrl's option, not the paper's: the probability that the learner sees a sampled
    /// transition mirrored left-right (`agent::mirror`), in [0, 1]; the env's actions must come
    /// in (v, ±ω) pairs. Absent (the default, and the paper's configs) = never.
    pub mirror_prob: Option<f32>,
    /// navrl's option, not the paper's: the learning rate at the end of the budget, reached
    /// linearly from `lr` after `lr_decay_start` of it (the budget's progress, as ε's schedule).
    /// Finite, in (0, `lr`]. Absent (the default, and the paper's configs) = `lr` throughout.
    pub lr_final: Option<f32>,
    /// With `lr_final`: the fraction of the budget where the decay begins, in [0, 1).
    /// Absent = 0 (the decay spans the whole budget); not allowed without `lr_final`.
    pub lr_decay_start: Option<f32>,
    /// navrl's option, not the paper's; Rainbow only: `false` evaluates the target net's
    /// bootstrap with its mean weights instead of sampled noise (`nn::Learner::set_target_noise`).
    /// Absent (the default, and the paper's configs) = sampled noise, as the Rainbow paper.
    pub target_noise: Option<bool>,
    /// navrl's option, not the paper's: the number of Q-networks trained side by side on the
    /// same replay samples, each from its own initialisation with its own target net; the agent
    /// acts on their mean Q and each sample's priority is their mean (`agent::Agent`). In
    /// 1..=16; absent (the default, and the paper's configs) = one network.
    pub ensemble: Option<usize>,
}

/// Most networks `[agent] ensemble` may train side by side.
pub const MAX_ENSEMBLE: usize = 16;

impl AgentConfig {
    /// The number of Q-networks the agent trains and acts with (`ensemble`, else 1).
    pub fn members(&self) -> usize {
        self.ensemble.unwrap_or(1)
    }
}

impl Serialize for AgentConfig {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut t = serializer.serialize_struct("AgentConfig", 32)?;
        let unread = unread_keys(self.algo);
        macro_rules! keys {
            ($($key:ident),*) => {$(
                if !unread.contains(&stringify!($key)) {
                    t.serialize_field(stringify!($key), &self.$key)?;
                }
            )*};
        }
        macro_rules! optional_keys {
            ($($key:ident),*) => {$(
                if let Some(value) = &self.$key {
                    t.serialize_field(stringify!($key), value)?;
                }
            )*};
        }
        keys!(algo, gamma, lr, adam_eps, batch, buffer, hidden, n_step, tau);
        keys!(epsilon_start, epsilon_min, epsilon_decay_fraction, v_min, v_max, atoms, sigma0, priority);
        keys!(per_alpha, per_beta0, per_eps, learn_every, initial_random_steps, threads);
        optional_keys!(grad_clip_norm, per_beta_steps, mirror_prob, lr_final, lr_decay_start, target_noise, ensemble);
        t.end()
    }
}

/// The keys only the other algorithm reads: ε's schedule is D3QN's (Rainbow explores with its
/// noisy layers), the C51 support, σ0, the priority kind and the target's noise are Rainbow's.
const D3QN_ONLY: [&str; 3] = ["epsilon_start", "epsilon_min", "epsilon_decay_fraction"];
const RAINBOW_ONLY: [&str; 6] = ["v_min", "v_max", "atoms", "sigma0", "priority", "target_noise"];

// The defaults of the algorithm-specific keys: what resolving fills in, and what a run copy
// written before those keys were left out holds.
const EPSILON_START: f64 = 1.0;
const EPSILON_MIN: f64 = 0.01;
const EPSILON_DECAY_FRACTION: f64 = 0.6;
const V_MIN: f64 = -10.0;
const V_MAX: f64 = 10.0;
const ATOMS: usize = 51;
const SIGMA0: f64 = 0.5;
const PRIORITY: PriorityKind = PriorityKind::Kl;

/// The keys of `algo`'s table that it never reads (a resolved config leaves them out).
pub fn unread_keys(algo: AlgoKind) -> &'static [&'static str] {
    match algo {
        AlgoKind::D3qn => &RAINBOW_ONLY,
        AlgoKind::Rainbow => &D3QN_ONLY,
    }
}

/// Refuses a key the chosen algorithm would silently ignore. One holding its default is let
/// through: run `config.toml` files written before navrl left these keys out carry every key
/// with its default, and a default changes nothing.
fn refuse_unread_keys(raw: &RawAgentConfig, algo: AlgoKind, bad: &dyn Fn(&str, String) -> crate::error::Error) -> Result<()> {
    let differs = |key: &str| -> bool {
        match key {
            "epsilon_start" => raw.epsilon_start.is_some_and(|v| v != EPSILON_START),
            "epsilon_min" => raw.epsilon_min.is_some_and(|v| v != EPSILON_MIN),
            "epsilon_decay_fraction" => raw.epsilon_decay_fraction.is_some_and(|v| v != EPSILON_DECAY_FRACTION),
            "v_min" => raw.v_min.is_some_and(|v| v != V_MIN),
            "v_max" => raw.v_max.is_some_and(|v| v != V_MAX),
            "atoms" => raw.atoms.is_some_and(|v| v != ATOMS),
            "sigma0" => raw.sigma0.is_some_and(|v| v != SIGMA0),
            "priority" => raw.priority.is_some_and(|v| v != PRIORITY),
            // Newer than the copies that wrote every key: no run copy holds it, so any value.
            "target_noise" => raw.target_noise.is_some(),
            _ => unreachable!("not an algorithm-specific key: {key}"),
        }
    };
    let why = match algo {
        AlgoKind::Rainbow => "`algo = \"rainbow\"` explores with its noisy layers and never reads ε's schedule",
        AlgoKind::D3qn => "`algo = \"d3qn\"` learns one value per action with ε-greedy exploration; this key is Rainbow's",
    };
    match unread_keys(algo).iter().find(|k| differs(k)) {
        Some(key) => Err(bad(key, format!("{why}; remove the key"))),
        None => Ok(()),
    }
}

impl AgentConfig {
    /// Resolves and validates `raw`, from the file `path` whose text is `text`.
    pub fn resolve(raw: RawAgentConfig, path: &Path, text: &str) -> Result<AgentConfig> {
        let bad = |field: &str, msg: String| invalid(path, text, &format!("agent.{field}"), msg);
        // A value beyond f32 (e.g. `lr = 1e39`) would become inf and be reported as "inf":
        // refuse it quoting what was written.
        let narrow = |field: &str, v: f64| -> Result<f32> {
            if v.is_finite() && !(v as f32).is_finite() {
                let written = crate::config::written(text, &format!("agent.{field}")).unwrap_or_else(|| v.to_string());
                return Err(bad(field, format!("{written} is beyond the range of a 32-bit float (about ±3.4e38)")));
            }
            Ok(v as f32)
        };
        let algo = raw.algo.ok_or_else(|| bad("algo", "missing: `algo = \"d3qn\"` or `\"rainbow\"`".into()))?;
        let cfg = AgentConfig {
            algo,
            gamma: narrow("gamma", raw.gamma.unwrap_or(0.99))?,
            lr: narrow("lr", raw.lr.unwrap_or(0.00025))?,
            adam_eps: narrow("adam_eps", raw.adam_eps.unwrap_or(1.5e-4))?,
            batch: raw.batch.unwrap_or(32),
            buffer: raw.buffer.unwrap_or(100_000),
            hidden: raw.hidden.unwrap_or(512),
            n_step: raw.n_step.unwrap_or(match algo {
                AlgoKind::D3qn => 1,
                AlgoKind::Rainbow => 3,
            }),
            tau: narrow("tau", raw.tau.unwrap_or(0.001))?,
            epsilon_start: narrow("epsilon_start", raw.epsilon_start.unwrap_or(EPSILON_START))?,
            epsilon_min: narrow("epsilon_min", raw.epsilon_min.unwrap_or(EPSILON_MIN))?,
            epsilon_decay_fraction: narrow("epsilon_decay_fraction", raw.epsilon_decay_fraction.unwrap_or(EPSILON_DECAY_FRACTION))?,
            v_min: narrow("v_min", raw.v_min.unwrap_or(V_MIN))?,
            v_max: narrow("v_max", raw.v_max.unwrap_or(V_MAX))?,
            atoms: raw.atoms.unwrap_or(ATOMS),
            sigma0: narrow("sigma0", raw.sigma0.unwrap_or(SIGMA0))?,
            priority: raw.priority.unwrap_or(PRIORITY),
            per_alpha: narrow("per_alpha", raw.per_alpha.unwrap_or(0.6))?,
            per_beta0: narrow("per_beta0", raw.per_beta0.unwrap_or(0.4))?,
            per_eps: narrow("per_eps", raw.per_eps.unwrap_or(1e-6))?,
            learn_every: raw.learn_every.unwrap_or(4),
            initial_random_steps: raw.initial_random_steps.unwrap_or(20_000),
            threads: raw.threads.unwrap_or(2),
            grad_clip_norm: raw.grad_clip_norm.map(|c| narrow("grad_clip_norm", c)).transpose()?,
            per_beta_steps: raw.per_beta_steps,
            mirror_prob: raw.mirror_prob.map(|p| narrow("mirror_prob", p)).transpose()?,
            lr_final: raw.lr_final.map(|l| narrow("lr_final", l)).transpose()?,
            lr_decay_start: raw.lr_decay_start.map(|f| narrow("lr_decay_start", f)).transpose()?,
            target_noise: raw.target_noise,
            ensemble: raw.ensemble,
        };
        refuse_unread_keys(&raw, algo, &bad)?;
        let unit = |x: f32| x > 0.0 && x <= 1.0;
        if !unit(cfg.gamma) {
            return Err(bad("gamma", format!("must lie in (0, 1], got {}", cfg.gamma)));
        }
        if !unit(cfg.tau) {
            return Err(bad("tau", format!("must lie in (0, 1], got {}", cfg.tau)));
        }
        if !(cfg.lr > 0.0 && cfg.lr.is_finite()) {
            return Err(bad("lr", format!("must be positive, got {}", cfg.lr)));
        }
        if !(cfg.adam_eps > 0.0 && cfg.adam_eps.is_finite()) {
            return Err(bad("adam_eps", format!("must be positive, got {}", cfg.adam_eps)));
        }
        if cfg.batch == 0 {
            return Err(bad("batch", "must be at least 1".into()));
        }
        if cfg.batch > cfg.buffer {
            return Err(bad("batch", format!("batch {} exceeds the replay buffer {}", cfg.batch, cfg.buffer)));
        }
        if cfg.hidden == 0 {
            return Err(bad("hidden", "must be at least 1".into()));
        }
        if cfg.n_step < 1 {
            return Err(bad("n_step", "must be at least 1".into()));
        }
        if cfg.n_step >= cfg.buffer {
            return Err(bad("n_step", format!("n {} must be smaller than the buffer {}", cfg.n_step, cfg.buffer)));
        }
        if !(0.0..=1.0).contains(&cfg.epsilon_start) || !(0.0..=1.0).contains(&cfg.epsilon_min) {
            return Err(bad("epsilon_start", "ε values must lie in [0, 1]".into()));
        }
        if algo == AlgoKind::D3qn && cfg.epsilon_min <= 0.0 {
            // The schedule decays geometrically toward the floor, which it can only reach above 0.
            return Err(bad(
                "epsilon_min",
                format!("must be > 0 (ε decays geometrically toward it; 1e-6 acts as good as greedy), got {}", cfg.epsilon_min),
            ));
        }
        if cfg.epsilon_min > cfg.epsilon_start {
            return Err(bad("epsilon_min", format!("{} exceeds epsilon_start {}", cfg.epsilon_min, cfg.epsilon_start)));
        }
        if !unit(cfg.epsilon_decay_fraction) {
            return Err(bad("epsilon_decay_fraction", format!("must lie in (0, 1], got {}", cfg.epsilon_decay_fraction)));
        }
        if !(cfg.v_min.is_finite() && cfg.v_max.is_finite()) || cfg.v_min >= cfg.v_max {
            return Err(bad("v_min", format!("V_min {} must be below V_max {}", cfg.v_min, cfg.v_max)));
        }
        if cfg.atoms < 2 {
            return Err(bad("atoms", format!("need at least 2 atoms, got {}", cfg.atoms)));
        }
        if !(cfg.sigma0 >= 0.0 && cfg.sigma0.is_finite()) {
            return Err(bad("sigma0", format!("must be ≥ 0, got {}", cfg.sigma0)));
        }
        if !(0.0..=1.0).contains(&cfg.per_alpha) {
            return Err(bad("per_alpha", format!("must lie in [0, 1], got {}", cfg.per_alpha)));
        }
        if !(0.0..=1.0).contains(&cfg.per_beta0) {
            return Err(bad("per_beta0", format!("must lie in [0, 1], got {}", cfg.per_beta0)));
        }
        if !(cfg.per_eps > 0.0 && cfg.per_eps.is_finite()) {
            return Err(bad("per_eps", format!("must be positive, got {}", cfg.per_eps)));
        }
        if cfg.learn_every == 0 {
            return Err(bad("learn_every", "must be at least 1".into()));
        }
        if cfg.threads == 0 {
            return Err(bad("threads", "must be at least 1".into()));
        }
        let max_threads = crate::resources::max_threads();
        if cfg.threads > max_threads {
            return Err(bad("threads", format!("{} is more than 8 per core of this machine ({max_threads})", cfg.threads)));
        }
        if u32::try_from(cfg.buffer).is_err() {
            return Err(bad("buffer", format!("{} exceeds the largest replay buffer, {} transitions", cfg.buffer, u32::MAX)));
        }
        if let Some(c) = cfg.grad_clip_norm {
            if !(c > 0.0 && c.is_finite()) {
                return Err(bad("grad_clip_norm", format!("must be a finite number > 0 (or absent: no clipping), got {c}")));
            }
        }
        if cfg.per_beta_steps == Some(0) {
            return Err(bad("per_beta_steps", "must be at least 1 env step (or absent: anneal over the budget)".into()));
        }
        if let Some(p) = cfg.mirror_prob {
            if !(0.0..=1.0).contains(&p) {
                return Err(bad("mirror_prob", format!("must lie in [0, 1] (or be absent: never mirror), got {p}")));
            }
        }
        if let Some(l) = cfg.lr_final {
            if !(l > 0.0 && l <= cfg.lr) {
                return Err(bad("lr_final", format!("must lie in (0, lr = {}] (or be absent: no decay), got {l}", cfg.lr)));
            }
        }
        if let Some(k) = cfg.ensemble {
            if !(1..=MAX_ENSEMBLE).contains(&k) {
                return Err(bad("ensemble", format!("must lie in 1..={MAX_ENSEMBLE} networks (or be absent: one), got {k}")));
            }
        }
        if let Some(f) = cfg.lr_decay_start {
            if cfg.lr_final.is_none() {
                return Err(bad("lr_decay_start", "needs `lr_final`, the rate the decay reaches".into()));
            }
            if !(0.0..1.0).contains(&f) {
                return Err(bad("lr_decay_start", format!("must lie in [0, 1), got {f}")));
            }
        }
        Ok(cfg)
    }
}
