//! Replay buffer parameters.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Largest supported frame stack (sampling keeps stack rows in a fixed array).
pub const MAX_STACK: usize = 16;

/// Parameters of a [`PrioritizedReplay`](super::PrioritizedReplay).
///
/// `capacity` counts stored *steps* (frames), split evenly over `lanes`
/// (one lane per parallel environment, so each lane is a contiguous ring and
/// consecutive rows are consecutive steps of one env). Every episode also
/// stores its final observation as a row without a transition, so a buffer of
/// capacity C holds C − (episodes in the buffer) sampleable transitions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayConfig {
    /// Rows (stored frames) in total; must be a multiple of `lanes`. Paper: 100 000.
    pub capacity: usize,
    /// Independent step streams (parallel envs); default 1.
    pub lanes: usize,
    /// Frame height H in pixels (64 or 128).
    pub frame_height: usize,
    /// Frame width W in pixels (80 or 160).
    pub frame_width: usize,
    /// Frames per observation stack; default 4.
    pub stack: usize,
    /// Goal features per step: 0 (obstacle avoidance) or 2 (navigation).
    pub goal_features: usize,
    /// n of the n-step return: 1 for D3QN, 3 for Rainbow.
    pub n_step: usize,
    /// Discount γ per step, in (0, 1]; default 0.99.
    pub gamma: f64,
    /// Prioritisation exponent α (0 = uniform); default 0.6.
    pub alpha: f64,
    /// Added to |loss| before the exponent so no item reaches priority 0; default 1e-6, must be > 0.
    pub eps: f64,
}

impl ReplayConfig {
    /// The paper's defaults (stack 4, γ 0.99, α 0.6, eps 1e-6, one lane, no
    /// goal features) for `capacity` rows of `frame_height × frame_width`
    /// frames and `n_step`-step returns.
    pub fn new(capacity: usize, frame_height: usize, frame_width: usize, n_step: usize) -> ReplayConfig {
        ReplayConfig {
            capacity,
            lanes: 1,
            frame_height,
            frame_width,
            stack: 4,
            goal_features: 0,
            n_step,
            gamma: 0.99,
            alpha: 0.6,
            eps: 1e-6,
        }
    }

    /// Rows per lane.
    pub fn lane_capacity(&self) -> usize {
        self.capacity / self.lanes.max(1)
    }

    /// Pixels per frame (H·W).
    pub fn frame_len(&self) -> usize {
        self.frame_height * self.frame_width
    }

    /// Checks every field; the error names the field and the allowed range.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, msg: String| Err(Error::Argument(format!("replay config: `{field}` {msg}")));
        if self.lanes == 0 {
            return bad("lanes", "must be at least 1".into());
        }
        if !self.capacity.is_multiple_of(self.lanes) {
            return bad("capacity", format!("= {} must be a multiple of lanes = {}", self.capacity, self.lanes));
        }
        if self.frame_height == 0 || self.frame_width == 0 {
            return bad("frame_height/frame_width", format!("= {}x{} must be positive", self.frame_height, self.frame_width));
        }
        if self.stack == 0 || self.stack > MAX_STACK {
            return bad("stack", format!("= {} must be in 1..={MAX_STACK}", self.stack));
        }
        if self.n_step == 0 {
            return bad("n_step", "must be at least 1".into());
        }
        let min_lane = self.stack + self.n_step + 1;
        if self.lane_capacity() < min_lane {
            return bad(
                "capacity",
                format!("= {} gives {} rows per lane; need at least stack + n_step + 1 = {min_lane}", self.capacity, self.lane_capacity()),
            );
        }
        if u32::try_from(self.capacity).is_err() {
            return bad("capacity", format!("= {} exceeds {}", self.capacity, u32::MAX));
        }
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return bad("gamma", format!("= {} must be in (0, 1]", self.gamma));
        }
        if !(self.alpha >= 0.0 && self.alpha.is_finite()) {
            return bad("alpha", format!("= {} must be finite and >= 0", self.alpha));
        }
        if !(self.eps > 0.0 && self.eps.is_finite()) {
            return bad("eps", format!("= {} must be finite and > 0 (it keeps every priority positive)", self.eps));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_errors_name_the_field() {
        ReplayConfig::new(100_000, 64, 80, 3).validate().unwrap();
        let mut c = ReplayConfig::new(100, 4, 4, 1);
        c.gamma = 1.5;
        assert!(c.validate().unwrap_err().to_string().contains("`gamma`"));
        let mut c = ReplayConfig::new(100, 4, 4, 1);
        c.eps = 0.0;
        assert!(c.validate().unwrap_err().to_string().contains("`eps`"));
        let mut c = ReplayConfig::new(7, 4, 4, 3);
        assert!(c.validate().unwrap_err().to_string().contains("`capacity`"));
        c.capacity = 10;
        c.lanes = 3;
        assert!(c.validate().unwrap_err().to_string().contains("multiple of lanes"));
    }
}
