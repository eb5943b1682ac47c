//! The learner: online and target networks, Adam, noise, and the two-phase step API.
//!
//! The agent layer owns the RL target math (n-step returns, the C51 projection); the learner
//! gives it what it needs in two phases: [`Learner::bootstrap`] evaluates `s'` (double-DQN
//! action choice by the online net, evaluation by the target net) and [`Learner::train`] takes
//! the finished targets, does the loss, backward pass, Adam and soft update, and returns the
//! per-sample losses for the priorities. The agent uses the same two phases as
//! [`Learner::bootstrap_pair`] (which also runs the online forward on `s`, in one pass with
//! `s'`) and [`Learner::train_prepared`]; both pairs give the same bits. Every buffer is
//! allocated in `new` or on the first call with a larger batch; after that a step allocates
//! nothing (`tests/nn_alloc.rs`).
//!
//! Every step also measures the global L2 norm of the gradient before any clipping
//! ([`Learner::last_grad_norm`]) by reading the gradients where they pass, and, when
//! [`Learner::set_grad_clip_norm`] asks for it, scales them by `min(1, clip / norm)` before Adam.

use std::ops::Range;
use std::time::Instant;

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

use crate::tensor::alloc;

use super::adam::{adam_chunk_fast, adam_step_observed, adam_step_with, clip_coefficient, AdamConfig, AdamConsts, AdamState, ADAM_CHUNK};
use super::dense::scale_noise;
use super::head::{cross_entropy_loss, huber_loss, TdTargets};
use super::qnet::{Activations, Algo, BackwardScratch, NetInput, NetWeights, QNet, QNetConfig};
use crate::error::{Error, Result};
use crate::tensor::pool::current_tid;
use crate::tensor::{Par, SharedMut, ThreadPool};

/// Optimiser and execution settings of a learner.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnerConfig {
    /// Adam learning rate (0.00025).
    pub lr: f32,
    /// Adam ε (the paper's configs: 1.5e-4, an assumption).
    pub adam_eps: f32,
    /// Soft target update rate τ per learner step (0.001).
    pub tau: f32,
    /// Training batch size (32); buffers are sized for it up front.
    pub batch: usize,
    /// Threads of the learner's pool (results are identical run to run for a fixed count).
    pub threads: usize,
    /// Seed of the initial weights and of the noise stream.
    pub seed: u64,
}

impl Default for LearnerConfig {
    fn default() -> Self {
        LearnerConfig { lr: 0.00025, adam_eps: 1.5e-4, tau: 0.001, batch: 32, threads: 2, seed: 0 }
    }
}

/// Online and target Q-networks with their optimiser state.
pub struct Learner {
    pub(crate) net: QNet,
    pub(crate) cfg: LearnerConfig,
    pool: ThreadPool,
    pub(crate) online: Vec<f32>,
    pub(crate) target: Vec<f32>,
    grads: Vec<f32>,
    pub(crate) adam_m: Vec<f32>,
    pub(crate) adam_v: Vec<f32>,
    pub(crate) noise_online: Vec<f32>,
    pub(crate) noise_target: Vec<f32>,
    pub(crate) rng: Pcg64,
    pub(crate) step: u64,
    acts_train: Activations<f32>,
    acts_infer: Activations<f32>,
    back: BackwardScratch<f32>,
    support: Vec<f32>,
    q_out: Vec<f32>,
    boot: Vec<f32>,
    greedy: Vec<usize>,
    losses: Vec<f32>,
    dout: Vec<f32>,
    train_phases: TrainPhases,
    fuse_fc1_adam: bool,
    /// Batch whose online forward on `s` is in `acts_train`, from [`Learner::bootstrap_pair`].
    prepared: Option<usize>,
    /// Bumped whenever the online parameters change (names them for [`QNet::forward_input`]).
    pub(crate) online_version: u64,
    /// Clip the global gradient norm to this before Adam (`None`: no clipping, the default).
    grad_clip_norm: Option<f32>,
    /// Rainbow: whether the target net's bootstrap samples noise (the Rainbow paper's) or uses μ.
    target_noise: bool,
    /// Global L2 norm of the last step's gradient, before clipping.
    grad_norm: f64,
    /// Per-chunk sums of squares of the gradients in memory (one slot per [`ADAM_CHUNK`]).
    block_squares: Vec<f64>,
    /// Per-thread sums of squares of the gradients the fused Adam consumed.
    thread_squares: Vec<f64>,
}

/// Wall time of the phases of the last [`Learner::train`], in milliseconds (for benchmarks).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrainPhases {
    /// Online forward on `s` (none after [`Learner::bootstrap_pair`], which ran it) and the loss.
    pub forward_ms: f64,
    /// Backward pass (without the weight gradients of `value.0` and `advantage.0` when they
    /// are fused with Adam, the default).
    pub backward_ms: f64,
    /// Adam fused with the soft update (and, by default, the `value.0` / `advantage.0`
    /// weight gradients it consumes).
    pub adam_ms: f64,
}

impl std::fmt::Debug for Learner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Learner").field("net", &self.net.cfg).field("cfg", &self.cfg).field("step", &self.step).finish()
    }
}

impl Learner {
    /// A learner with PyTorch-default initial weights (drawn from `cfg.seed`), the target net
    /// a copy of the online net, fresh noise for both, and buffers for `cfg.batch`.
    pub fn new(net: QNetConfig, cfg: LearnerConfig) -> Result<Learner> {
        if cfg.batch == 0 || !(cfg.lr > 0.0 && cfg.adam_eps > 0.0) || !(0.0..=1.0).contains(&cfg.tau) {
            return Err(Error::Argument(format!(
                "learner config: batch = {}, lr = {}, adam_eps = {}, tau = {} (need batch ≥ 1, lr > 0, adam_eps > 0, 0 ≤ tau ≤ 1)",
                cfg.batch, cfg.lr, cfg.adam_eps, cfg.tau
            )));
        }
        let net = QNet::new(&net)?;
        let mut rng = Pcg64::seed_from_u64(cfg.seed);
        let mut online = alloc::zeroed(net.num_params());
        net.layout.init(&mut rng, &mut online);
        let target = alloc::copied(&online);
        let n = net.num_params();
        let support = net.cfg.support();
        let mut l = Learner {
            pool: ThreadPool::new(cfg.threads)?,
            online,
            target,
            grads: alloc::zeroed(n),
            adam_m: alloc::zeroed(n),
            adam_v: alloc::zeroed(n),
            noise_online: vec![0.0; net.noise_len],
            noise_target: vec![0.0; net.noise_len],
            rng,
            step: 0,
            acts_train: Activations::new(),
            acts_infer: Activations::inference(),
            back: BackwardScratch::new(),
            support,
            q_out: Vec::new(),
            boot: Vec::new(),
            greedy: Vec::new(),
            losses: Vec::new(),
            dout: Vec::new(),
            train_phases: TrainPhases::default(),
            fuse_fc1_adam: true,
            prepared: None,
            online_version: 0,
            grad_clip_norm: None,
            target_noise: true,
            grad_norm: 0.0,
            // Each range of the layout split adds at most one partial block.
            block_squares: vec![0.0; n.div_ceil(ADAM_CHUNK) + 4],
            thread_squares: vec![0.0; cfg.threads.max(1)],
            net,
            cfg,
        };
        l.reset_noise();
        l.resample_target_noise();
        l.reserve(l.cfg.batch);
        Ok(l)
    }

    fn reserve(&mut self, batch: usize) {
        self.acts_train.ensure(&self.net, batch);
        self.acts_infer.ensure(&self.net, batch);
        self.back.ensure(&self.net, batch);
        let (a, n) = (self.net.cfg.actions, self.net.cfg.atoms_out());
        for (v, len) in
            [(&mut self.q_out, batch * a), (&mut self.boot, batch * n), (&mut self.losses, batch), (&mut self.dout, batch * a * n)]
        {
            if v.len() < len {
                v.resize(len, 0.0);
            }
        }
        if self.greedy.len() < batch {
            self.greedy.resize(batch, 0);
        }
    }

    /// The network structure.
    pub fn net(&self) -> &QNet {
        &self.net
    }

    /// The learner settings.
    pub fn config(&self) -> &LearnerConfig {
        &self.cfg
    }

    /// Learner steps taken (Adam's t).
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// The online parameters (layout of `net().layout`).
    pub fn online_params(&self) -> &[f32] {
        &self.online
    }

    /// Mutable online parameters (tests and weight surgery; call [`Learner::sync_target`] to copy).
    pub fn online_params_mut(&mut self) -> &mut [f32] {
        self.prepared = None;
        self.online_version += 1;
        &mut self.online
    }

    /// The target parameters.
    pub fn target_params(&self) -> &[f32] {
        &self.target
    }

    /// Copies the online parameters into the target net (a hard update).
    pub fn sync_target(&mut self) {
        self.target.copy_from_slice(&self.online);
    }

    /// The online and target noise vectors (`ε_in`, `ε_out` per noisy layer; empty for D3QN).
    pub fn noise(&self) -> (&[f32], &[f32]) {
        (&self.noise_online, &self.noise_target)
    }

    /// Overwrites the online and target noise (goldens and tests).
    pub fn set_noise(&mut self, online: &[f32], target: &[f32]) {
        self.prepared = None;
        self.noise_online.copy_from_slice(online);
        self.noise_target.copy_from_slice(target);
    }

    /// C51 support `z_i = V_min + i ΔZ` (empty for D3QN).
    pub fn support(&self) -> &[f32] {
        &self.support
    }

    /// Mean |σ| over the online net's noisy parameters (0 for D3QN): the "exploration" column.
    pub fn noise_sigma_mean(&self) -> f32 {
        let (mut s, mut n) = (0f64, 0usize);
        for r in self.net.sigma_ranges() {
            n += r.len();
            s += self.online[r].iter().map(|v| v.abs() as f64).sum::<f64>();
        }
        if n == 0 {
            0.0
        } else {
            (s / n as f64) as f32
        }
    }

    /// Draws new factorised noise for the online net (Rainbow; no-op for D3QN). Noise changes
    /// only here and, for the target net, inside [`Learner::bootstrap`].
    pub fn reset_noise(&mut self) {
        self.prepared = None;
        sample_noise(&mut self.rng, &mut self.noise_online);
    }

    /// Draws the online net's noise from a generator seeded with `seed`, leaving the learner's
    /// own stream untouched: noisy evaluation gives every (episode, step) its own sample, so
    /// the result does not depend on how episodes are batched.
    pub fn sample_online_noise_from(&mut self, seed: u64) {
        self.prepared = None;
        sample_noise(&mut Pcg64::seed_from_u64(seed), &mut self.noise_online);
    }

    fn resample_target_noise(&mut self) {
        sample_noise(&mut self.rng, &mut self.noise_target);
    }

    fn check_obs(&self, op: &'static str, obs: &[f32], goals: &[f32], batch: usize) {
        let (ol, g) = (self.net.obs_len(), self.net.cfg.goal_features);
        assert!(obs.len() == batch * ol, "{op}: obs has {} values, expected {batch}×{ol}", obs.len());
        assert!(goals.len() == batch * g, "{op}: goals has {} values, expected {batch}×{g}", goals.len());
    }

    /// Q-values `[B, A]` for acting (Rainbow: the expectation `Σ_i z_i p_i` over atoms).
    ///
    /// `noisy = false` uses μ only (greedy evaluation); D3QN ignores it.
    /// Panics if `obs`/`goals` do not hold `batch` samples (a programming error).
    pub fn q_values(&mut self, obs: &[f32], goals: &[f32], batch: usize, noisy: bool) -> &[f32] {
        self.check_obs("q_values", obs, goals, batch);
        self.reserve(batch);
        let noise = (noisy && self.net.cfg.algo == Algo::Rainbow).then_some(&self.noise_online[..]);
        // Acting between learner steps reuses the convolution weights prepared for the last act.
        let input = NetInput::Obs { obs, goals };
        let weights = NetWeights { params: &self.online, noise, version: Some(self.online_version) };
        self.net.forward_input(Par::Pool(&self.pool), weights, input, batch, &mut self.acts_infer);
        expected_q(&self.net, &self.support, &self.acts_infer.out, batch, &mut self.q_out);
        &self.q_out[..batch * self.net.cfg.actions]
    }

    /// The network's output of the last [`Learner::q_values`] call: Rainbow's log-probabilities
    /// `[B, A, atoms]` (D3QN: its Q-values `[B, A]`).
    pub fn last_q_output(&self, batch: usize) -> &[f32] {
        &self.acts_infer.out[..batch * self.net.cfg.actions * self.net.cfg.atoms_out()]
    }

    /// Double-DQN bootstrap from `s'`: D3QN → `[B]` = `Q_target(s', argmax_a Q_online(s', a))`;
    /// Rainbow → `[B, N]` = `p_target(s', a*)` with `a* = argmax_a E[Z_online(s', a)]`.
    ///
    /// Rainbow resamples the target net's noise first (every bootstrap); the online
    /// net uses its current noise (reset by the agent with [`Learner::reset_noise`]).
    pub fn bootstrap(&mut self, next_obs: &[f32], next_goals: &[f32], batch: usize) -> &[f32] {
        self.check_obs("bootstrap", next_obs, next_goals, batch);
        self.reserve(batch);
        let rainbow = self.net.cfg.algo == Algo::Rainbow;
        let noisy_target = rainbow && self.target_noise;
        if noisy_target {
            self.resample_target_noise();
        }
        let par = Par::Pool(&self.pool);
        let noise = rainbow.then_some(&self.noise_online[..]);
        self.net.forward(par, NetWeights::new(&self.online, noise), next_obs, next_goals, batch, &mut self.acts_infer);
        expected_q(&self.net, &self.support, &self.acts_infer.out, batch, &mut self.q_out);
        let noise = noisy_target.then_some(&self.noise_target[..]);
        self.net.forward(par, NetWeights::new(&self.target, noise), next_obs, next_goals, batch, &mut self.acts_infer);
        self.boot_from_target(batch)
    }

    /// The bootstrap from the target net's output in `acts_infer` and `greedy` ← argmax of `q_out`.
    fn boot_from_target(&mut self, batch: usize) -> &[f32] {
        let (a, n) = (self.net.cfg.actions, self.net.cfg.atoms_out());
        let rainbow = self.net.cfg.algo == Algo::Rainbow;
        for b in 0..batch {
            self.greedy[b] = argmax(&self.q_out[b * a..(b + 1) * a]);
        }
        let out = &self.acts_infer.out;
        for b in 0..batch {
            let j = (b * a + self.greedy[b]) * n;
            if rainbow {
                for i in 0..n {
                    self.boot[b * n + i] = out[j + i].exp();
                }
            } else {
                self.boot[b] = out[j];
            }
        }
        &self.boot[..batch * n]
    }

    /// One learner step on a batch: online forward on `obs` (with the online noise), loss —
    /// D3QN: Huber to `targets [B]`; Rainbow: cross-entropy to the projected distribution
    /// `targets [B, N]` — weighted by the IS `weights [B]`, backward, Adam, soft update.
    ///
    /// Returns the unweighted per-sample losses `[B]` (Rainbow: the cross-entropy; KL priorities
    /// are this minus the target's entropy, for the agent to derive). Errors on inconsistent
    /// lengths, out-of-range actions, or a non-finite loss (the parameters are then unchanged).
    pub fn train(&mut self, obs: &[f32], goals: &[f32], actions: &[usize], targets: &[f32], weights: &[f32]) -> Result<&[f32]> {
        let batch = actions.len();
        self.check_train_inputs(batch, actions, targets, weights)?;
        if obs.len() != batch * self.net.obs_len() || goals.len() != batch * self.net.cfg.goal_features {
            return Err(Error::Shape {
                op: "learner train",
                message: format!(
                    "batch of {batch} actions needs obs {}×{} and goals {}×{}, got {} and {}",
                    batch,
                    self.net.obs_len(),
                    batch,
                    self.net.cfg.goal_features,
                    obs.len(),
                    goals.len()
                ),
            });
        }
        self.reserve(batch);
        let t0 = Instant::now();
        self.forward_train(obs, goals, batch);
        self.train_from(t0, actions, targets, weights)
    }

    /// The online forward on `s` into `acts_train`, for [`Learner::train_from`].
    fn forward_train(&mut self, obs: &[f32], goals: &[f32], batch: usize) {
        let noise = (self.net.cfg.algo == Algo::Rainbow).then_some(&self.noise_online[..]);
        self.net.forward(Par::Pool(&self.pool), NetWeights::new(&self.online, noise), obs, goals, batch, &mut self.acts_train);
        self.prepared = Some(batch);
    }

    /// [`Learner::bootstrap`] on `next_obs` and the online forward of [`Learner::train`] on
    /// `obs` in one pass: the online net runs on both as one batch of 2B (its weights read once),
    /// and the target net on that pass's space-to-depth `s'`. Follow with
    /// [`Learner::train_prepared`]; the two give the bits of `bootstrap` then `train`.
    pub fn bootstrap_pair(&mut self, obs: &[f32], goals: &[f32], next_obs: &[f32], next_goals: &[f32], batch: usize) -> &[f32] {
        self.check_obs("bootstrap_pair", obs, goals, batch);
        self.check_obs("bootstrap_pair", next_obs, next_goals, batch);
        let rainbow = self.net.cfg.algo == Algo::Rainbow;
        if !self.net.has_space_to_depth() {
            // Odd input sizes (conv1 on NCHW): the two passes, one after the other.
            self.reserve(batch);
            self.forward_train(obs, goals, batch);
            return self.bootstrap(next_obs, next_goals, batch);
        }
        self.reserve(batch);
        self.acts_train.ensure(&self.net, 2 * batch);
        let noisy_target = rainbow && self.target_noise;
        if noisy_target {
            self.resample_target_noise();
        }
        let par = Par::Pool(&self.pool);
        let noise = rainbow.then_some(&self.noise_online[..]);
        let input = NetInput::Pair { obs: [obs, next_obs], goals: [goals, next_goals] };
        self.net.forward_input(par, NetWeights::new(&self.online, noise), input, batch, &mut self.acts_train);
        let half = batch * self.net.out_len();
        expected_q(&self.net, &self.support, &self.acts_train.out[half..2 * half], batch, &mut self.q_out);
        // The backward sees the s half (samples 0..B) only.
        self.acts_train.batch = batch;
        self.prepared = Some(batch);
        let s2d = self.acts_train.space_to_depth(&self.net, batch..2 * batch);
        let noise = noisy_target.then_some(&self.noise_target[..]);
        let input = NetInput::SpaceToDepth { s2d, goals: next_goals };
        self.net.forward_input(par, NetWeights::new(&self.target, noise), input, batch, &mut self.acts_infer);
        self.boot_from_target(batch)
    }

    /// [`Learner::train`] after [`Learner::bootstrap_pair`], whose online forward on `s` it
    /// uses. Errors if that forward is not there (another batch size, or the online weights
    /// or noise changed since).
    pub fn train_prepared(&mut self, actions: &[usize], targets: &[f32], weights: &[f32]) -> Result<&[f32]> {
        let batch = actions.len();
        self.check_train_inputs(batch, actions, targets, weights)?;
        if self.prepared != Some(batch) {
            return Err(Error::Argument(format!(
                "learner train_prepared: no online forward of a batch of {batch} (call bootstrap_pair with the same batch first)"
            )));
        }
        self.train_from(Instant::now(), actions, targets, weights)
    }

    fn check_train_inputs(&self, batch: usize, actions: &[usize], targets: &[f32], weights: &[f32]) -> Result<()> {
        let (na, n) = (self.net.cfg.actions, self.net.cfg.atoms_out());
        let shape = |m: String| Err(Error::Shape { op: "learner train", message: m });
        if batch == 0 {
            return shape("empty batch".into());
        }
        if targets.len() != batch * n || weights.len() != batch {
            return shape(format!(
                "targets have {} values (expected {batch}×{n}), weights {} (expected {batch})",
                targets.len(),
                weights.len()
            ));
        }
        if let Some((i, &a)) = actions.iter().enumerate().find(|(_, &a)| a >= na) {
            return Err(Error::Argument(format!("learner train: action {a} of sample {i} is out of range (0..{na})")));
        }
        Ok(())
    }

    /// The rest of a learner step once `acts_train` holds the online forward on `s`.
    fn train_from(&mut self, t0: Instant, actions: &[usize], targets: &[f32], weights: &[f32]) -> Result<&[f32]> {
        let batch = actions.len();
        let (na, n) = (self.net.cfg.actions, self.net.cfg.atoms_out());
        self.prepared = None;
        self.online_version += 1;
        let par = Par::Pool(&self.pool);
        let rainbow = self.net.cfg.algo == Algo::Rainbow;
        let noise = rainbow.then_some(&self.noise_online[..]);
        let out = &self.acts_train.out;
        let td = TdTargets { actions, targets, weights };
        let loss = if rainbow {
            cross_entropy_loss(out, &td, na, n, &mut self.losses, &mut self.dout)
        } else {
            huber_loss(out, &td, na, &mut self.losses, &mut self.dout)
        };
        if !loss.is_finite() {
            return Err(Error::NonFinite { what: format!("loss at learner step {}", self.step + 1) });
        }
        let t1 = Instant::now();
        // Clipping needs the norm before any update, so it takes the unfused path (which gives the
        // same bits as the fused one) and the fused sink stays as it was.
        let fused = self.fuse_fc1_adam && self.grad_clip_norm.is_none();
        let online = NetWeights::new(&self.online[..], noise);
        if fused {
            self.net.backward_without_fc1_weights(par, online, &self.acts_train, &self.dout, &mut self.grads, &mut self.back);
        } else {
            self.net.backward(par, online, &self.acts_train, &self.dout, &mut self.grads, &mut self.back);
        }
        let t2 = Instant::now();
        self.step += 1;
        let adam = AdamConfig::new(self.cfg.lr as f64, self.cfg.adam_eps as f64);
        let k = AdamConsts::new(&adam, self.step, self.cfg.tau as f64);
        let total = self.net.num_params();
        // What the fused pass does not cover (empty ranges when unfused).
        let mut rest = [0..total, total..total, total..total];
        if fused {
            // The two big layers' weight gradients go from the GEMM's tiles straight into Adam,
            // never to memory: for the 160×128 nets that saves writing and re-reading 50–100 MB
            // per step. Same elementwise update, same bits (tests/suite/nn_net.rs).
            let fc1 = self.net.fc1_weight_ranges();
            rest = [0..fc1[0].start, fc1[0].end..fc1[1].start, fc1[1].end..total];
            let (p, m, v, t) = (
                SharedMut::new(&mut self.online[..]),
                SharedMut::new(&mut self.adam_m[..]),
                SharedMut::new(&mut self.adam_v[..]),
                SharedMut::new(&mut self.target[..]),
            );
            // These gradients exist only in GEMM tiles: their squares are summed as they pass,
            // per pool thread (each in a fixed order, so the bits are the same run to run).
            self.thread_squares.fill(0.0);
            let slots = self.thread_squares.len();
            let squares = SharedMut::new(&mut self.thread_squares[..]);
            self.net.fc1_weight_grads(par, noise, &self.acts_train, &self.back, &|off, g| {
                let r = off..off + g.len();
                // Only reads g: the update below is the same arithmetic as without the norm.
                // Inside the pool's jobs tids are 0..threads, one per thread; a kernel that runs
                // without a job runs alone, so clamping cannot make two threads share a slot.
                let slot = current_tid().min(slots - 1);
                // SAFETY: each running thread adds to its own slot, in bounds.
                unsafe { *squares.ptr().add(slot) += sum_squares(g) };
                // SAFETY: every element is handed over once, so the runs are disjoint.
                unsafe { adam_chunk_fast(&k, g, p.slice(r.clone()), m.slice(r.clone()), v.slice(r.clone()), Some(t.slice(r))) }
            });
        }
        let consumed: f64 = if fused { self.thread_squares.iter().sum() } else { 0.0 };
        if let Some(clip) = self.grad_clip_norm {
            // The norm must be known before any update: a pass of its own (unfused, so no
            // gradient was consumed), then every gradient scaled, then Adam.
            self.grad_norm = sum_squares_ranges(par, &self.grads, &rest, &mut self.block_squares).sqrt();
            let scale = clip_coefficient(self.grad_norm, clip as f64) as f32;
            // scale = 1 leaves the gradients, and so the step, bit for bit as without clipping.
            if scale < 1.0 {
                let g = SharedMut::new(&mut self.grads[..]);
                par.for_ranges(total, 4096, &|r| {
                    // SAFETY: disjoint ranges per thread.
                    for x in unsafe { g.slice(r) } {
                        *x *= scale;
                    }
                });
            }
        }
        // Without clipping, the rest of the norm is summed inside Adam's pass, one slot per
        // chunk while it is in cache (slots in layout order: bits independent of the threads).
        let observing = self.grad_clip_norm.is_none();
        let slots = SharedMut::new(&mut self.block_squares[..]);
        let mut used = 0;
        for r in rest {
            let base = used;
            used += r.len().div_ceil(ADAM_CHUNK);
            let state = AdamState {
                params: &mut self.online[r.clone()],
                grads: &self.grads[r.clone()],
                m: &mut self.adam_m[r.clone()],
                v: &mut self.adam_v[r.clone()],
                target: Some(&mut self.target[r]),
            };
            if observing {
                // SAFETY: each chunk has its own slot; `block_squares` holds every range's chunks.
                let observe = |off: usize, g: &[f32]| unsafe { *slots.ptr().add(base + off / ADAM_CHUNK) = sum_squares(g) };
                adam_step_observed(par, &k, state, &observe);
            } else {
                adam_step_with(par, &k, state);
            }
        }
        if observing {
            self.grad_norm = (self.block_squares[..used].iter().sum::<f64>() + consumed).sqrt();
        }
        let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
        self.train_phases = TrainPhases { forward_ms: ms(t0, t1), backward_ms: ms(t1, t2), adam_ms: ms(t2, Instant::now()) };
        Ok(&self.losses[..batch])
    }

    /// Whether `value.0` / `advantage.0` weight gradients go straight into Adam (default true;
    /// false also writes them to [`Learner::last_grads`], for goldens and the test that both
    /// give the same bits).
    pub fn set_fused_fc1_adam(&mut self, fused: bool) {
        self.fuse_fc1_adam = fused;
    }

    /// Clips the global L2 norm of each step's gradient (all online parameters) to `clip` before
    /// Adam, scaling every gradient by `min(1, clip / norm)` as PyTorch's `clip_grad_norm_` does
    /// (without its `+ 1e-6` in the denominator). `None` (the default) does not clip. Errors
    /// unless `clip` is finite and positive.
    pub fn set_grad_clip_norm(&mut self, clip: Option<f32>) -> Result<()> {
        if let Some(c) = clip {
            if !(c > 0.0 && c.is_finite()) {
                return Err(Error::Argument(format!("learner: gradient clip norm must be finite and positive, got {c}")));
            }
        }
        self.grad_clip_norm = clip;
        Ok(())
    }

    /// Rainbow: whether each bootstrap evaluates the target net with freshly sampled noise (`true`,
    /// the default and the Rainbow paper's) or with its mean weights μ only (`false`: the target
    /// distribution is that of the noise-free target net; the double-Q action `a*` still comes
    /// from the online net with its current noise). D3QN has no noise and ignores it.
    pub fn set_target_noise(&mut self, on: bool) {
        self.target_noise = on;
    }

    /// Sets the learning rate of the next steps (a schedule's value); Adam's moments and step
    /// count stay. Errors unless `lr` is finite and positive.
    pub fn set_lr(&mut self, lr: f32) -> Result<()> {
        if !(lr > 0.0 && lr.is_finite()) {
            return Err(Error::Argument(format!("learner: learning rate must be finite and positive, got {lr}")));
        }
        self.cfg.lr = lr;
        Ok(())
    }

    /// The gradient clip norm (`None`: no clipping).
    pub fn grad_clip_norm(&self) -> Option<f32> {
        self.grad_clip_norm
    }

    /// Global L2 norm of the last step's gradient over all online parameters, before clipping
    /// (0 before the first step). Its last bits depend on the thread count, not on the run.
    pub fn last_grad_norm(&self) -> f64 {
        self.grad_norm
    }

    /// Mean |θ_online − θ_target| over all parameters (O(parameters): call it now and then).
    pub fn online_target_mean_abs_diff(&self) -> f64 {
        let sum: f64 = self.online.iter().zip(&self.target).map(|(&a, &b)| (a as f64 - b as f64).abs()).sum();
        sum / self.online.len().max(1) as f64
    }

    /// Phase timings of the last [`Learner::train`].
    pub fn train_phases(&self) -> TrainPhases {
        self.train_phases
    }

    /// The gradients of the last [`Learner::train`] (layout order; tests and goldens). With the
    /// fused Adam (the default) the `value.0` / `advantage.0` weight entries are not written.
    pub fn last_grads(&self) -> &[f32] {
        &self.grads
    }

    /// Output of the last training forward: `Q [B, A]` or `log p [B, A, N]` (goldens).
    pub fn last_train_output(&self) -> &[f32] {
        &self.acts_train.out[..self.acts_train.batch * self.net.out_len()]
    }
}

/// ε for each noisy layer: f(x) = sgn(x)√|x| with x ~ N(0, 1), in layout order.
fn sample_noise(rng: &mut Pcg64, out: &mut [f32]) {
    for v in out {
        let x: f32 = StandardNormal.sample(rng);
        *v = scale_noise(x);
    }
}

/// Σ x² in f64, in eight lanes added in a fixed order (the same bits every call); compiled for
/// AVX-512 when the CPU has it (same operations, same bits), as it runs inside Adam's sink.
fn sum_squares(x: &[f32]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if crate::tensor::gemm::has_avx512() {
        // SAFETY: the CPU has AVX-512F.
        return unsafe { sum_squares_avx512(x) };
    }
    sum_squares_lanes(x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn sum_squares_avx512(x: &[f32]) -> f64 {
    sum_squares_lanes(x)
}

#[inline(always)]
fn sum_squares_lanes(x: &[f32]) -> f64 {
    let mut lanes = [0f64; 8];
    let chunks = x.chunks_exact(8);
    let tail = chunks.remainder();
    for c in chunks {
        for (l, &v) in lanes.iter_mut().zip(c) {
            *l += v as f64 * v as f64;
        }
    }
    let tail: f64 = tail.iter().map(|&v| v as f64 * v as f64).sum();
    lanes.iter().sum::<f64>() + tail
}

/// Σ g² over `ranges` of `g`: blocks of [`ADAM_CHUNK`] values summed in parallel into `parts`,
/// then added in block order, so the bits do not depend on the thread count.
fn sum_squares_ranges(par: Par, g: &[f32], ranges: &[Range<usize>], parts: &mut [f64]) -> f64 {
    let blocks: usize = ranges.iter().map(|r| r.len().div_ceil(ADAM_CHUNK)).sum();
    assert!(blocks <= parts.len(), "gradient norm: {blocks} blocks for {} slots", parts.len());
    let block = |mut i: usize| {
        for r in ranges {
            let n = r.len().div_ceil(ADAM_CHUNK);
            if i < n {
                let lo = r.start + i * ADAM_CHUNK;
                return lo..(lo + ADAM_CHUNK).min(r.end);
            }
            i -= n;
        }
        0..0
    };
    let out = SharedMut::new(&mut parts[..blocks]);
    par.for_ranges(blocks, 1, &|bs| {
        for i in bs {
            // SAFETY: each block index is written by one thread.
            unsafe { *out.ptr().add(i) = sum_squares(&g[block(i)]) };
        }
    });
    parts[..blocks].iter().sum()
}

/// Index of the largest value (the first on ties).
pub fn argmax(x: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in x.iter().enumerate() {
        if v > x[best] {
            best = i;
        }
    }
    best
}

/// `Q [B, A]` from a forward's output: itself for D3QN, `Σ_i z_i exp(log p_i)` for Rainbow.
fn expected_q(net: &QNet, support: &[f32], out: &[f32], batch: usize, q: &mut [f32]) {
    let a = net.cfg.actions;
    match net.cfg.algo {
        Algo::D3qn => q[..batch * a].copy_from_slice(&out[..batch * a]),
        Algo::Rainbow => {
            let n = support.len();
            for (j, qv) in q[..batch * a].iter_mut().enumerate() {
                *qv = out[j * n..(j + 1) * n].iter().zip(support).map(|(&l, &z)| l.exp() * z).sum();
            }
        }
    }
}
