//! The network's vector input beside the depth stack, in one place: the goal's polar
//! features `(d / world diagonal, θ / π)` when the reward seeks a goal, then the laser's range
//! sectors, then the odometry (v, ω) when asked. The env writes it ([`FeatureLayout::write`]), the mirror augmentation reflects it
//! ([`FeatureLayout::mirror`]), and the learner, the replay and the ONNX export size their
//! inputs by [`FeatureLayout::len`].

use std::ops::Range;

use super::ObsRef;

/// Goal features when a layout has them: d / diagonal, θ / π.
pub const GOAL_FEATURES: usize = 2;

/// Odometry features when a layout has them: v and ω, each over its normaliser.
pub const ODOMETRY_FEATURES: usize = 2;

/// Which vector features an agent's network takes, and where each sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FeatureLayout {
    /// Whether the features start with the goal's (d, θ / π).
    pub goal: bool,
    /// Range sectors after them (sector k centred on bearing k·360/n°, counter-clockwise from
    /// straight ahead).
    pub sectors: usize,
    /// Whether the odometry (v, ω) follows the sectors.
    pub odometry: bool,
}

impl FeatureLayout {
    /// Vector features in all.
    pub fn len(&self) -> usize {
        self.goal_len() + self.sectors + self.odometry_len()
    }

    /// Whether there are none (the paper's obstacle agents: depth only).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Goal features: 2 or 0.
    pub fn goal_len(&self) -> usize {
        if self.goal {
            GOAL_FEATURES
        } else {
            0
        }
    }

    /// Odometry features: 2 or 0.
    pub fn odometry_len(&self) -> usize {
        if self.odometry {
            ODOMETRY_FEATURES
        } else {
            0
        }
    }

    /// Where the range sectors sit.
    pub fn sector_range(&self) -> Range<usize> {
        self.goal_len()..self.goal_len() + self.sectors
    }

    /// Where the odometry sits (empty without it).
    pub fn odometry_range(&self) -> Range<usize> {
        self.sector_range().end..self.len()
    }

    /// Writes `obs`'s features in this layout into `out` (`len()` entries). The goal is written
    /// only when the layout takes it: an obstacle agent evaluated on a world with goals gets none.
    pub fn write(&self, obs: &ObsRef<'_>, out: &mut [f32]) {
        debug_assert_eq!(out.len(), self.len());
        debug_assert_eq!(obs.sectors.len(), self.sectors);
        if let (true, Some(g)) = (self.goal, obs.goal) {
            out[..GOAL_FEATURES].copy_from_slice(&g);
        }
        out[self.sector_range()].copy_from_slice(obs.sectors);
        if self.odometry {
            out[self.odometry_range()].copy_from_slice(&obs.odometry);
        }
    }

    /// Reflects features of this layout in the robot's heading axis, in place: the heading
    /// error θ becomes −θ (the distance stays), sector 0 (ahead) stays and sector k swaps with
    /// n − k, the odometry's ω becomes −ω (v stays). Twice is the identity.
    pub fn mirror(&self, f: &mut [f32]) {
        debug_assert_eq!(f.len(), self.len());
        if self.goal {
            f[1] = -f[1];
        }
        let s = self.sector_range();
        if self.sectors > 1 {
            f[s.start + 1..s.end].reverse();
        }
        if self.odometry {
            let o = self.odometry_range().start;
            f[o + 1] = -f[o + 1];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_layouts() {
        let both = FeatureLayout { goal: true, sectors: 4, odometry: false };
        assert_eq!((both.len(), both.goal_len(), both.sector_range()), (6, 2, 2..6));
        let obs = ObsRef { frames: &[], goal: Some([0.5, 0.25]), sectors: &[0.1, 0.2, 0.3, 0.4], odometry: [0.7, -0.3] };
        let mut f = [9.0; 6];
        both.write(&obs, &mut f);
        assert_eq!(f, [0.5, 0.25, 0.1, 0.2, 0.3, 0.4]);
        both.mirror(&mut f);
        assert_eq!(f, [0.5, -0.25, 0.1, 0.4, 0.3, 0.2]);
        both.mirror(&mut f);
        assert_eq!(f, [0.5, 0.25, 0.1, 0.2, 0.3, 0.4]);

        // An obstacle agent (no goal) on an episode with one: only the sectors are written.
        let sectors = FeatureLayout { goal: false, sectors: 4, odometry: false };
        let mut f = [9.0; 4];
        sectors.write(&obs, &mut f);
        assert_eq!(f, [0.1, 0.2, 0.3, 0.4]);
        // 8 sectors: 0 and 4 (behind) stay, 1 <-> 7, 2 <-> 6, 3 <-> 5.
        let eight = FeatureLayout { goal: false, sectors: 8, odometry: false };
        let mut f = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        eight.mirror(&mut f);
        assert_eq!(f, [0.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0]);

        let goal = FeatureLayout { goal: true, sectors: 0, odometry: false };
        let obs = ObsRef { frames: &[], goal: Some([0.5, 0.25]), sectors: &[], odometry: [0.0; 2] };
        let mut f = [0.0; 2];
        goal.write(&obs, &mut f);
        goal.mirror(&mut f);
        assert_eq!(f, [0.5, -0.25]);

        let none = FeatureLayout { goal: false, sectors: 0, odometry: false };
        assert!(none.is_empty());
        none.write(&ObsRef { frames: &[], goal: Some([0.5, 0.25]), sectors: &[], odometry: [0.0; 2] }, &mut []);
        none.mirror(&mut []);

        // Odometry after the sectors: v stays under the mirror, ω changes sign.
        let odo = FeatureLayout { goal: true, sectors: 4, odometry: true };
        let obs = ObsRef { frames: &[], goal: Some([0.5, 0.25]), sectors: &[0.1, 0.2, 0.3, 0.4], odometry: [0.7, -0.3] };
        assert_eq!((odo.len(), odo.odometry_len(), odo.sector_range(), odo.odometry_range()), (8, 2, 2..6, 6..8));
        let mut f = [9.0; 8];
        odo.write(&obs, &mut f);
        assert_eq!(f, [0.5, 0.25, 0.1, 0.2, 0.3, 0.4, 0.7, -0.3]);
        odo.mirror(&mut f);
        assert_eq!(f, [0.5, -0.25, 0.1, 0.4, 0.3, 0.2, 0.7, 0.3]);
        odo.mirror(&mut f);
        assert_eq!(f, [0.5, 0.25, 0.1, 0.2, 0.3, 0.4, 0.7, -0.3]);
        let only = FeatureLayout { goal: false, sectors: 0, odometry: true };
        let mut f = [9.0; 2];
        only.write(&ObsRef { frames: &[], goal: None, sectors: &[], odometry: [0.7, -0.3] }, &mut f);
        assert_eq!(f, [0.7, -0.3]);
    }
}
