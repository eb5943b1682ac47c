//! Rainbow's pieces of RL math: categorical (C51) targets from the learner's
//! bootstrap distribution, and priorities from the per-sample cross-entropy.
//!
//! Priorities are the **KL divergence** KL(m ‖ p) = CE(m, p) − H(m) by default
//! (config `priority = "kl"`), or the cross-entropy itself (`"ce"`). KL does not
//! charge a transition for the entropy of its own target, so a sample whose
//! prediction already equals its target gets priority 0 (+ the PER ε).

use crate::agent::projection::{entropy, project_batch};
use crate::config::PriorityKind;

/// Projected targets `m [B, N]` of `Tz = R + discount · z` with `next_probs [B, N]`
/// = `p_target(s', a*)` (a* chosen by the online net, double DQN).
///
/// `discount_b` is γ^k, or 0 for a terminal window (then m = δ(clamp(R))).
pub fn categorical_targets(support: &[f32], next_probs: &[f32], returns: &[f32], discounts: &[f32], out: &mut [f32]) {
    project_batch(support, next_probs, returns, discounts, out);
}

/// Priorities `[B]` from the learner's per-sample cross-entropies `ce [B]` and
/// the targets `m [B, N]` they were computed against.
pub fn priorities(kind: PriorityKind, ce: &[f32], targets: &[f32], atoms: usize, out: &mut [f32]) {
    assert!(ce.len() == out.len() && targets.len() == ce.len() * atoms);
    for (b, (p, &l)) in out.iter_mut().zip(ce).enumerate() {
        *p = match kind {
            PriorityKind::Ce => l,
            // Clamped at 0: CE − H(m) can dip below by rounding.
            PriorityKind::Kl => (l - entropy(&targets[b * atoms..(b + 1) * atoms])).max(0.0),
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kl_priority_is_zero_when_prediction_equals_target() {
        let m = [0.25f32, 0.5, 0.25, 0.0, 1.0, 0.0];
        // CE(m, m) = H(m) for the first sample; a peaked second sample has H = 0.
        let h0 = -(0.25f32 * 0.25f32.ln() * 2.0 + 0.5 * 0.5f32.ln());
        let ce = [h0, 0.7];
        let mut p = [9.0; 2];
        priorities(PriorityKind::Kl, &ce, &m, 3, &mut p);
        assert!(p[0].abs() < 1e-6, "{p:?}");
        assert!((p[1] - 0.7).abs() < 1e-6);
        priorities(PriorityKind::Ce, &ce, &m, 3, &mut p);
        assert_eq!(p, ce);
    }

    #[test]
    fn terminal_target_ignores_next_distribution() {
        let support = [-1.0f32, 0.0, 1.0];
        let mut a = [0.0; 3];
        let mut b = [0.0; 3];
        categorical_targets(&support, &[1.0, 0.0, 0.0], &[0.5], &[0.0], &mut a);
        categorical_targets(&support, &[0.0, 0.0, 1.0], &[0.5], &[0.0], &mut b);
        assert_eq!(a, b);
        assert!((a[1] - 0.5).abs() < 1e-6 && (a[2] - 0.5).abs() < 1e-6, "{a:?}");
    }
}
