//! Exploration and importance-sampling schedules, as plain serde values so
//! that checkpoints restore them exactly.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// ε-greedy schedule for D3QN: `ε(t) = max(ε_min, ε_start · decayᵗ)`.
///
/// A geometric decay per step that reaches ε_min in finite time (a plain
/// `ε_min + (1 − ε_min)e^{−t/τ}` never gets there). `t` is whatever step
/// count the caller decays over (navrl: env steps since training started).
///
/// ```
/// use navrl::agent::schedule::ExponentialEpsilon;
/// let eps = ExponentialEpsilon::reaching_min_at(1.0, 0.01, 100_000, 0.6).unwrap();
/// assert_eq!(eps.value(0), 1.0);
/// assert!(eps.value(59_000) > 0.01);
/// assert_eq!(eps.value(60_000), 0.01);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExponentialEpsilon {
    /// ε at step 0 (1.0: fully random).
    pub start: f64,
    /// Floor ε_min (paper: 0.01).
    pub min: f64,
    /// Factor per step, in (0, 1].
    pub decay: f64,
}

/// Default fraction of the training budget at which ε reaches ε_min (assumed).
pub const DEFAULT_EPSILON_FRACTION: f64 = 0.6;

impl ExponentialEpsilon {
    /// A schedule from `start` to `min` with `decay` per step.
    pub fn new(start: f64, min: f64, decay: f64) -> Result<ExponentialEpsilon> {
        if !(0.0..=1.0).contains(&min) || !(min..=1.0).contains(&start) {
            return Err(Error::Argument(format!("epsilon schedule: need 0 <= min ({min}) <= start ({start}) <= 1")));
        }
        if !(decay > 0.0 && decay <= 1.0) {
            return Err(Error::Argument(format!("epsilon schedule: decay = {decay} must be in (0, 1]")));
        }
        Ok(ExponentialEpsilon { start, min, decay })
    }

    /// The schedule whose ε first equals `min` at step `fraction · budget_steps`
    /// (e.g. 0.6 of the training budget, [`DEFAULT_EPSILON_FRACTION`]).
    pub fn reaching_min_at(start: f64, min: f64, budget_steps: u64, fraction: f64) -> Result<ExponentialEpsilon> {
        if !(fraction > 0.0 && fraction <= 1.0) {
            return Err(Error::Argument(format!("epsilon schedule: fraction = {fraction} must be in (0, 1]")));
        }
        if min.is_nan() || min <= 0.0 {
            return Err(Error::Argument(format!("epsilon schedule: min = {min} must be > 0 to be reached geometrically")));
        }
        let steps = (fraction * budget_steps as f64).round().max(1.0);
        // start · decay^steps = min  ⇒  decay = (min / start)^(1/steps); nudged
        // down by an ulp so rounding cannot leave ε a hair above min at `steps`.
        let decay = if start > min { (min / start).powf(1.0 / steps) * (1.0 - f64::EPSILON) } else { 1.0 };
        ExponentialEpsilon::new(start, min, decay)
    }

    /// ε at step `t`.
    pub fn value(&self, t: u64) -> f64 {
        // powi takes i32; beyond that ε is at the floor anyway for any decay < 1.
        let e = if self.decay == 1.0 {
            self.start
        } else if t > i32::MAX as u64 {
            0.0
        } else {
            self.start * self.decay.powi(t as i32)
        };
        e.max(self.min)
    }
}

/// PER importance exponent β annealed linearly: `β(t) = start + (end − start)·min(t/steps, 1)`.
///
/// ```
/// use navrl::agent::schedule::LinearBeta;
/// let beta = LinearBeta::new(0.4, 1.0, 1000).unwrap();
/// assert_eq!((beta.value(0), beta.value(500), beta.value(5000)), (0.4, 0.7, 1.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearBeta {
    /// β at step 0 (paper: 0.4).
    pub start: f64,
    /// β from `steps` on (1.0: full correction at the end of training).
    pub end: f64,
    /// Steps of the annealing (navrl: the training budget).
    pub steps: u64,
}

impl LinearBeta {
    /// A schedule from `start` to `end` (both in [0, 1]) over `steps` steps.
    pub fn new(start: f64, end: f64, steps: u64) -> Result<LinearBeta> {
        if !(0.0..=1.0).contains(&start) || !(0.0..=1.0).contains(&end) {
            return Err(Error::Argument(format!("beta schedule: start {start} and end {end} must be in [0, 1]")));
        }
        Ok(LinearBeta { start, end, steps })
    }

    /// β at step `t`.
    pub fn value(&self, t: u64) -> f64 {
        if t >= self.steps {
            return self.end;
        }
        self.start + (self.end - self.start) * (t as f64 / self.steps as f64)
    }
}

/// A learning rate held at `start` until the fraction `from` of the budget, then linear to `end`
/// at the budget's end: `lr(p) = start + (end − start)·max(0, p − from)/(1 − from)`.
///
/// ```
/// use navrl::agent::schedule::LinearLrDecay;
/// let lr = LinearLrDecay::new(1e-3, 1e-4, 0.5).unwrap();
/// assert_eq!((lr.value(0.0), lr.value(0.5), lr.value(1.0)), (1e-3, 1e-3, 1e-4));
/// assert!((lr.value(0.75) - 5.5e-4).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearLrDecay {
    /// The learning rate until `from` (the config's `lr`).
    pub start: f64,
    /// The learning rate at the end of the budget (`lr_final`).
    pub end: f64,
    /// Fraction of the budget where the decay begins, in [0, 1) (`lr_decay_start`).
    pub from: f64,
}

impl LinearLrDecay {
    /// A decay from `start` to `end` (both finite and > 0) beginning at `from` ∈ [0, 1).
    pub fn new(start: f64, end: f64, from: f64) -> Result<LinearLrDecay> {
        if !(start > 0.0 && start.is_finite() && end > 0.0 && end.is_finite()) {
            return Err(Error::Argument(format!("learning-rate decay: start {start} and end {end} must be finite and > 0")));
        }
        if !(0.0..1.0).contains(&from) {
            return Err(Error::Argument(format!("learning-rate decay: from = {from} must be in [0, 1)")));
        }
        Ok(LinearLrDecay { start, end, from })
    }

    /// The schedule of an agent config (validated), when it sets `lr_final`.
    pub fn of(cfg: &crate::config::AgentConfig) -> Option<LinearLrDecay> {
        let end = cfg.lr_final?;
        let from = cfg.lr_decay_start.unwrap_or(0.0);
        Some(LinearLrDecay { start: cfg.lr as f64, end: end as f64, from: from as f64 })
    }

    /// The learning rate at `fraction` of the budget (clamped to [0, 1]).
    pub fn value(&self, fraction: f64) -> f64 {
        let p = fraction.clamp(0.0, 1.0);
        if p <= self.from {
            return self.start;
        }
        if p == 1.0 {
            return self.end; // exactly, whatever start + (end − start) rounds to
        }
        self.start + (self.end - self.start) * ((p - self.from) / (1.0 - self.from))
    }
}
