//! Left-right mirror augmentation of sampled transitions (`[agent] mirror_prob`, navrl's
//! option, not the paper's).
//!
//! Reflecting the world in the robot's heading axis maps a transition to one the robot
//! could have lived in the mirrored room: every depth row reverses (the camera's columns
//! are symmetric about its axis), range sector k (centred on bearing k·360/n°) becomes
//! sector (n − k) mod n, the goal's heading error θ becomes −θ (its distance stays), and
//! the action (v, ω) becomes (v, −ω). Every reward and termination of the paper depends on
//! |ω|, cos θ and distances only, so the return and the bootstrap factor stay. The learner
//! then sees each sampled transition or its mirror image, with probability `mirror_prob`.
//!
//! The mirror is exact for the camera and for sectors of an odd number of beams (360 / n
//! odd: 8 sectors of 45 beams); with an even number a sector's beams sit one beam off
//! symmetric. `tests/suite/agent_mirror.rs` checks the map against an env stepped in a
//! mirrored world.

use rand::Rng;

use crate::env::{mirror_actions, EnvConfig, FeatureLayout};
use crate::error::{Error, Result};
use crate::replay::SampledBatch;

/// How to mirror one observation layout and action set.
#[derive(Debug, Clone, PartialEq)]
pub struct Mirror {
    /// Probability that a sampled transition is mirrored, in [0, 1].
    pub prob: f64,
    width: usize,
    /// The vector features (goal, then sectors) and how they reflect.
    features: FeatureLayout,
    /// `actions[a]` = the index of action a's mirror image.
    actions: Vec<usize>,
}

impl Mirror {
    /// The mirror of `width`-pixel frames, vector features laid out as `features`, and the
    /// actions `actions` (v, ω). Refuses an action set in which some (v, ω) has no (v, −ω).
    pub fn new(prob: f64, width: usize, features: FeatureLayout, actions: &[(f32, f32)]) -> Result<Mirror> {
        if !(0.0..=1.0).contains(&prob) {
            return Err(Error::Argument(format!("mirror probability {prob} must lie in [0, 1]")));
        }
        let map = mirror_actions(actions)?;
        Ok(Mirror { prob, width, features, actions: map })
    }

    /// The mirror of an env config's observations and actions.
    pub fn for_env(prob: f64, env: &EnvConfig) -> Result<Mirror> {
        Mirror::new(prob, env.width, env.feature_layout(), &env.actions)
    }

    /// The mirror image of action `a`.
    pub fn action(&self, a: usize) -> usize {
        self.actions[a]
    }

    /// Mirrors frames (any number of `[H, W]` frames, back to back) in place.
    pub fn frames(&self, frames: &mut [f32]) {
        for row in frames.chunks_exact_mut(self.width) {
            row.reverse();
        }
    }

    /// Mirrors one observation's vector features (goal, then sectors) in place.
    pub fn features(&self, f: &mut [f32]) {
        self.features.mirror(f);
    }

    /// Mirrors each transition of `batch` with probability `prob` (one draw from `rng` per
    /// transition), states, next states and actions together.
    pub fn apply<R: Rng + ?Sized>(&self, batch: &mut SampledBatch, rng: &mut R) {
        let b = batch.batch;
        if b == 0 {
            return;
        }
        let obs = batch.obs.len() / b;
        for i in 0..b {
            if rng.random::<f64>() >= self.prob {
                continue;
            }
            self.frames(&mut batch.obs[i * obs..(i + 1) * obs]);
            self.frames(&mut batch.next_obs[i * obs..(i + 1) * obs]);
            let f = self.features.len();
            self.features(&mut batch.goals[i * f..(i + 1) * f]);
            self.features(&mut batch.next_goals[i * f..(i + 1) * f]);
            batch.actions[i] = self.actions[batch.actions[i]];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_frame_goal_and_sectors() {
        // Two 1 × 3 frames, goal (d, θ/π), 4 sectors.
        let m = Mirror::new(1.0, 3, FeatureLayout { goal: true, sectors: 4, odometry: false }, &crate::env::default_actions()).unwrap();
        let mut frames = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        m.frames(&mut frames);
        assert_eq!(frames, [3.0, 2.0, 1.0, 6.0, 5.0, 4.0]);
        let mut f = [0.5, 0.25, 0.1, 0.2, 0.3, 0.4];
        m.features(&mut f);
        assert_eq!(f, [0.5, -0.25, 0.1, 0.4, 0.3, 0.2]);
        // The other layouts: src/env/features.rs.
        assert!(Mirror::new(1.5, 3, FeatureLayout { goal: false, sectors: 0, odometry: false }, &crate::env::default_actions()).is_err());
    }

    #[test]
    fn a_batch_mirrors_each_transition_whole_or_not_at_all_and_twice_is_identity() {
        let m = Mirror::new(0.5, 2, FeatureLayout { goal: true, sectors: 2, odometry: false }, &crate::env::default_actions()).unwrap();
        let n = 64;
        let batch = SampledBatch {
            batch: n,
            obs: (0..n * 4).map(|x| x as f32).collect(),
            next_obs: (0..n * 4).map(|x| -(x as f32)).collect(),
            goals: (0..n * 4).map(|x| x as f32 + 0.5).collect(),
            next_goals: (0..n * 4).map(|x| x as f32 - 0.5).collect(),
            actions: (0..n).map(|i| i % 10).collect(),
            ..SampledBatch::default()
        };
        let mut rng = rand_pcg::Pcg64::new(7, 9);
        let mut once = batch.clone();
        m.apply(&mut once, &mut rng);
        let mut mirrored = 0;
        for i in 0..n {
            let flipped = once.obs[i * 4] != batch.obs[i * 4];
            mirrored += flipped as usize;
            let expect_obs = if flipped { vec![batch.obs[i * 4 + 1], batch.obs[i * 4]] } else { batch.obs[i * 4..i * 4 + 2].to_vec() };
            assert_eq!(once.obs[i * 4..i * 4 + 2], expect_obs[..]);
            assert_eq!(once.next_obs[i * 4] != batch.next_obs[i * 4], flipped);
            assert_eq!(once.goals[i * 4 + 1] == -batch.goals[i * 4 + 1], flipped);
            assert_eq!(
                once.next_goals[i * 4 + 2..i * 4 + 4],
                batch.next_goals[i * 4 + 2..i * 4 + 4],
                "2 sectors: 0 and 1 (behind) both stay"
            );
            assert_eq!(once.actions[i], if flipped { m.action(batch.actions[i]) } else { batch.actions[i] });
        }
        assert!((16..=48).contains(&mirrored), "about half of 64 mirrored, got {mirrored}");
        // Mirroring the mirrored ones again gives the batch back.
        let mut all =
            Mirror::new(1.0, 2, FeatureLayout { goal: true, sectors: 2, odometry: false }, &crate::env::default_actions()).unwrap();
        let mut twice = batch.clone();
        all.apply(&mut twice, &mut rng);
        all.apply(&mut twice, &mut rng);
        assert_eq!(twice, batch);
        all.prob = 0.0;
        all.apply(&mut twice, &mut rng);
        assert_eq!(twice, batch);
    }
}
