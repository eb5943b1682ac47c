//! n-step returns: `G = Σ_{i<k} γ^i r_{t+i}`, bootstrapped with `γ^k` from `s_{t+k}`.
//!
//! The replay buffer keeps one record per step and assembles the n-step
//! target at sampling time, so a transition near the newest row simply gets a
//! shorter window instead of needing a pending queue. The window for the
//! transition at step t stops at the first of:
//! - n steps taken (`discount = γⁿ`);
//! - a step that *terminated* the episode (`discount = 0`: nothing to bootstrap
//!   from);
//! - a step that *truncated* it (step limit; `discount = γ^k`, bootstrap from
//!   the final observation);
//! - the end of the recorded steps, i.e. the newest row of an episode still
//!   running, which also covers the write head of a full buffer
//!   (`discount = γ^k`).

/// One recorded step: the reward of `a_t` and how the episode continued.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// Reward `r_t` received for the action taken at step t.
    pub reward: f32,
    /// The episode ended in a terminal state after this step.
    pub terminated: bool,
    /// The episode was cut (time limit) after this step; not terminal.
    pub truncated: bool,
}

impl StepRecord {
    /// A step after which the episode goes on.
    pub fn running(reward: f32) -> Self {
        StepRecord { reward, terminated: false, truncated: false }
    }
}

/// An assembled n-step target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NStepTarget {
    /// Discounted reward sum `Σ_{i<k} γ^i r_{t+i}`.
    pub ret: f64,
    /// Factor for the bootstrap value of `s_{t+k}`: `γ^k`, or 0 if terminated.
    pub discount: f64,
    /// Steps k in the window, 1 ≤ k ≤ n (0 only for an empty input).
    pub steps: usize,
    /// The window ended in a terminal state.
    pub terminated: bool,
}

/// Assembles the n-step target of the first step of `steps`.
///
/// `steps` yields the records of steps t, t+1, … of one episode, as far as
/// they have been recorded; the function reads at most `n` of them.
///
/// ```
/// use navrl::replay::{n_step_target, StepRecord};
/// let r = |reward, terminated| StepRecord { reward, terminated, truncated: false };
/// let t = n_step_target([r(1.0, false), r(2.0, true), r(5.0, false)], 3, 0.5);
/// assert_eq!((t.ret, t.discount, t.steps, t.terminated), (2.0, 0.0, 2, true));
/// ```
pub fn n_step_target(steps: impl IntoIterator<Item = StepRecord>, n: usize, gamma: f64) -> NStepTarget {
    let mut ret = 0.0;
    let mut discount = 1.0;
    let mut k = 0;
    for s in steps.into_iter().take(n) {
        ret += discount * s.reward as f64;
        discount *= gamma;
        k += 1;
        if s.terminated {
            return NStepTarget { ret, discount: 0.0, steps: k, terminated: true };
        }
        if s.truncated {
            break;
        }
    }
    NStepTarget { ret, discount, steps: k, terminated: false }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(reward: f32) -> StepRecord {
        StepRecord { reward, terminated: false, truncated: false }
    }

    #[test]
    fn full_window_discounts_gamma_n() {
        let t = n_step_target([rec(1.0), rec(1.0), rec(1.0), rec(7.0)], 3, 0.5);
        assert_eq!((t.ret, t.discount, t.steps, t.terminated), (1.75, 0.125, 3, false));
    }

    #[test]
    fn truncation_cuts_but_bootstraps() {
        let mut s = rec(2.0);
        s.truncated = true;
        let t = n_step_target([rec(1.0), s, rec(100.0)], 3, 0.5);
        assert_eq!((t.ret, t.discount, t.steps, t.terminated), (2.0, 0.25, 2, false));
    }

    #[test]
    fn short_input_is_a_truncation_at_the_head() {
        let t = n_step_target([rec(4.0)], 3, 0.9);
        assert_eq!((t.ret, t.discount, t.steps), (4.0, 0.9, 1));
    }
}
