//! The paper's four reward functions, as pure functions of one control step.

use serde::Deserialize;

/// Which reward function an agent trains on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RewardKind {
    /// Eq. 1: −10 on collision, else +0.1 per step (obstacle avoidance).
    Simple,
    /// Eq. 2: −10 on collision, else v − |ω| (obstacle avoidance, prefers straight motion).
    Behaviour,
    /// Eq. 3: ±10 on collision/goal, else (v − c|ω|)·cos θ − v_max ∈ [−0.8, 0] (navigation).
    Negative,
    /// Eq. 4: ±10 on collision/goal, else (v − c|ω|)·cos θ (navigation).
    Positive,
}

impl RewardKind {
    /// Whether the reward needs a goal (eqs. 3 and 4).
    pub fn needs_goal(self) -> bool {
        matches!(self, RewardKind::Negative | RewardKind::Positive)
    }

    /// The config spelling.
    pub fn name(self) -> &'static str {
        match self {
            RewardKind::Simple => "simple",
            RewardKind::Behaviour => "behaviour",
            RewardKind::Negative => "negative",
            RewardKind::Positive => "positive",
        }
    }
}

impl std::str::FromStr for RewardKind {
    type Err = crate::Error;
    fn from_str(s: &str) -> crate::Result<Self> {
        match s {
            "simple" => Ok(RewardKind::Simple),
            "behaviour" => Ok(RewardKind::Behaviour),
            "negative" => Ok(RewardKind::Negative),
            "positive" => Ok(RewardKind::Positive),
            _ => Err(crate::Error::Argument(format!("reward `{s}`: expected `simple`, `behaviour`, `negative` or `positive`"))),
        }
    }
}

/// Reward on a collision step (all four functions), the paper's; `[env] collision_reward`
/// may set another.
pub const COLLISION_REWARD: f32 = -10.0;
/// Reward on reaching the goal (eqs. 3 and 4).
pub const GOAL_REWARD: f32 = 10.0;
/// Per-step reward of eq. 1.
pub const SIMPLE_STEP_REWARD: f32 = 0.1;

/// What happened in one control step, as the reward sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepEvent {
    /// Minimum laser range fell below the collision distance.
    pub collided: bool,
    /// The robot centre is within the goal radius (only for worlds with a goal).
    pub goal_reached: bool,
    /// Commanded linear velocity of the action, m/s.
    pub v: f32,
    /// Commanded angular velocity of the action, rad/s.
    pub omega: f32,
    /// Heading error to the goal after the step, rad in (−π, π] (0 without a goal).
    pub theta: f32,
    /// The nearest laser range over the collision arc after the step, m.
    pub nearest_m: f32,
}

/// The constants of the reward functions an env config may set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardParams {
    /// c of eqs. 3–4, the turn penalty (the paper's 0.3).
    pub turn_penalty: f32,
    /// v_max of eq. 3, the largest action speed (0.4 m/s with the paper's actions).
    pub v_max: f32,
    /// Reward of a collision step ([`COLLISION_REWARD`] in the paper).
    pub collision: f32,
    /// navrl's proximity cost: every step that does not collide loses
    /// `proximity_penalty · max(0, margin − nearest) / margin` (0 in the paper: off).
    pub proximity_penalty: f32,
    /// The margin of the proximity cost, m.
    pub proximity_margin_m: f32,
}

impl RewardParams {
    /// The paper's constants: c = 0.3, v_max = 0.4 m/s, −10 on collision, no proximity cost.
    pub const PAPER: RewardParams =
        RewardParams { turn_penalty: 0.3, v_max: 0.4, collision: COLLISION_REWARD, proximity_penalty: 0.0, proximity_margin_m: 0.5 };

    /// The proximity cost of a step that ends `nearest_m` from the nearest solid: from 0 at the
    /// margin and beyond, linearly to `proximity_penalty` at contact.
    pub fn proximity_cost(&self, nearest_m: f32) -> f32 {
        self.proximity_penalty * ((self.proximity_margin_m - nearest_m).max(0.0) / self.proximity_margin_m)
    }
}

/// Reward of one step. A collision outranks reaching the goal in the same step.
pub fn reward(kind: RewardKind, e: StepEvent, p: RewardParams) -> f32 {
    if e.collided {
        return p.collision;
    }
    let (c, v_max) = (p.turn_penalty, p.v_max);
    let r = match kind {
        RewardKind::Simple => SIMPLE_STEP_REWARD,
        RewardKind::Behaviour => e.v - e.omega.abs(),
        RewardKind::Negative | RewardKind::Positive if e.goal_reached => GOAL_REWARD,
        RewardKind::Negative => (e.v - c * e.omega.abs()) * e.theta.cos() - v_max,
        RewardKind::Positive => (e.v - c * e.omega.abs()) * e.theta.cos(),
    };
    // Off (the paper's reward, bit for bit) unless the config asks for it.
    if p.proximity_penalty > 0.0 {
        r - p.proximity_cost(e.nearest_m)
    } else {
        r
    }
}

/// Whether the step ends the episode: a collision when the world's rules say
/// so, or the goal reached with a goal-seeking reward. Never the step limit
/// (that is a truncation).
pub fn terminates(kind: RewardKind, e: StepEvent, collision_ends_episode: bool) -> bool {
    (e.collided && collision_ends_episode) || (e.goal_reached && kind.needs_goal())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::{FRAC_PI_3, FRAC_PI_6, PI};

    fn ev(collided: bool, goal: bool, v: f32, omega: f32, theta: f32) -> StepEvent {
        StepEvent { collided, goal_reached: goal, v, omega, theta, nearest_m: f32::INFINITY }
    }

    const P: RewardParams = RewardParams::PAPER;

    // Values by hand from the paper's equations with c = 0.3, v_max = 0.4.
    #[test]
    fn simple_eq1() {
        assert_eq!(reward(RewardKind::Simple, ev(true, false, 0.4, 0.0, 0.0), P), -10.0);
        assert_eq!(reward(RewardKind::Simple, ev(false, false, 0.2, FRAC_PI_6, 0.0), P), 0.1);
        // No goal in eq. 1: reaching one is not rewarded and does not end the episode.
        assert_eq!(reward(RewardKind::Simple, ev(false, true, 0.2, 0.0, 0.0), P), 0.1);
        assert!(!terminates(RewardKind::Simple, ev(false, true, 0.2, 0.0, 0.0), true));
    }

    #[test]
    fn behaviour_eq2() {
        // 0.4 − π/6 = 0.4 − 0.5235988 = −0.1235988
        let r = reward(RewardKind::Behaviour, ev(false, false, 0.4, -FRAC_PI_6, 0.0), P);
        assert!((r - (-0.123_598_8)).abs() < 1e-6, "{r}");
        assert_eq!(reward(RewardKind::Behaviour, ev(false, false, 0.2, 0.0, 0.0), P), 0.2);
        assert_eq!(reward(RewardKind::Behaviour, ev(true, false, 0.2, 0.0, 0.0), P), -10.0);
    }

    #[test]
    fn negative_eq3() {
        // Straight at the goal at full speed: (0.4 − 0)·cos 0 − 0.4 = 0.
        assert_eq!(reward(RewardKind::Negative, ev(false, false, 0.4, 0.0, 0.0), P), 0.0);
        // v = 0.2, ω = π/6, θ = π/3: (0.2 − 0.3·0.5235988)·0.5 − 0.4 = 0.0429204·0.5 − 0.4 = −0.3785398
        let r = reward(RewardKind::Negative, ev(false, false, 0.2, FRAC_PI_6, FRAC_PI_3), P);
        assert!((r - (-0.378_539_8)).abs() < 1e-6, "{r}");
        // Facing away (θ = π) at 0.4: −0.4 − 0.4 = −0.8, the bottom of [−0.8, 0].
        let r = reward(RewardKind::Negative, ev(false, false, 0.4, 0.0, PI), P);
        assert!((r + 0.8).abs() < 1e-6, "{r}");
        assert_eq!(reward(RewardKind::Negative, ev(false, true, 0.4, 0.0, 0.0), P), 10.0);
        assert_eq!(reward(RewardKind::Negative, ev(true, false, 0.4, 0.0, 0.0), P), -10.0);
        assert!(terminates(RewardKind::Negative, ev(false, true, 0.4, 0.0, 0.0), false));
    }

    #[test]
    fn positive_eq4() {
        // v = 0.4, ω = −π/12, θ = −π/3: (0.4 − 0.3·0.2617994)·0.5 = 0.3214602·0.5 = 0.1607301
        let r = reward(RewardKind::Positive, ev(false, false, 0.4, -PI / 12.0, -FRAC_PI_3), P);
        assert!((r - 0.160_730_1).abs() < 1e-6, "{r}");
        assert_eq!(reward(RewardKind::Positive, ev(false, true, 0.2, 0.0, 1.0), P), 10.0);
        // A collision outranks the goal in the same step.
        assert_eq!(reward(RewardKind::Positive, ev(true, true, 0.2, 0.0, 1.0), P), -10.0);
    }

    #[test]
    fn collision_reward_is_configurable_and_only_moves_collisions() {
        let p = RewardParams { collision: -30.0, ..P };
        for k in [RewardKind::Simple, RewardKind::Behaviour, RewardKind::Negative, RewardKind::Positive] {
            assert_eq!(reward(k, ev(true, false, 0.4, 0.0, 0.0), p), -30.0);
            // A collision outranks the goal whatever it costs.
            assert_eq!(reward(k, ev(true, true, 0.4, 0.0, 0.0), p), -30.0);
            let step = ev(false, false, 0.2, FRAC_PI_6, FRAC_PI_3);
            assert_eq!(reward(k, step, p), reward(k, step, P), "{k:?}: a step without collision");
        }
        assert_eq!(reward(RewardKind::Negative, ev(false, true, 0.4, 0.0, 0.0), p), 10.0);
    }

    #[test]
    fn proximity_cost_by_hand_and_off_by_default() {
        let p = RewardParams { proximity_penalty: 1.0, proximity_margin_m: 0.5, ..P };
        let near = |m: f32| StepEvent { nearest_m: m, ..ev(false, false, 0.4, 0.0, 0.0) };
        // eq. 1's 0.1, less 1.0 · (0.5 − 0.3) / 0.5 = 0.4: −0.3.
        assert!((reward(RewardKind::Simple, near(0.3), p) - (-0.3)).abs() < 1e-6);
        // eq. 3 straight at the goal (0), 0.4 m away: −(0.1 / 0.5) = −0.2.
        assert!((reward(RewardKind::Negative, near(0.4), p) - (-0.2)).abs() < 1e-6);
        // At the margin and beyond it costs nothing; at contact the whole penalty.
        assert_eq!(reward(RewardKind::Simple, near(0.5), p), 0.1);
        assert_eq!(reward(RewardKind::Simple, near(3.0), p), 0.1);
        assert_eq!(p.proximity_cost(0.0), 1.0);
        // The goal step pays it too; a collision step is the collision reward alone.
        let goal = StepEvent { nearest_m: 0.25, ..ev(false, true, 0.4, 0.0, 0.0) };
        assert!((reward(RewardKind::Negative, goal, p) - 9.5).abs() < 1e-6);
        assert_eq!(reward(RewardKind::Negative, StepEvent { nearest_m: 0.1, ..ev(true, false, 0.4, 0.0, 0.0) }, p), -10.0);
        // The paper's reward ignores the range entirely.
        for k in [RewardKind::Simple, RewardKind::Behaviour, RewardKind::Negative, RewardKind::Positive] {
            assert_eq!(reward(k, near(0.31), P), reward(k, near(5.0), P), "{k:?}");
        }
    }

    #[test]
    fn termination_rules() {
        let hit = ev(true, false, 0.2, 0.0, 0.0);
        for k in [RewardKind::Simple, RewardKind::Behaviour, RewardKind::Negative, RewardKind::Positive] {
            assert!(terminates(k, hit, true));
            assert!(!terminates(k, hit, false), "collision termination off: the episode goes on");
            assert!(!terminates(k, ev(false, false, 0.2, 0.0, 0.0), true));
        }
    }
}
