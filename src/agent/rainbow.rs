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

/// Mean over the batch of KL(m ‖ p) = CE(m, p) − H(m) from the per-sample cross-entropies
/// `ce [B]` and the targets `m [B, N]`; not clamped at 0 (a diagnostic: rounding shows as it is).
pub fn mean_kl(ce: &[f32], targets: &[f32], atoms: usize) -> f64 {
    assert!(targets.len() == ce.len() * atoms, "mean_kl: targets must be [B, N]");
    let sum: f64 = ce.iter().zip(targets.chunks_exact(atoms)).map(|(&l, m)| l as f64 - entropy(m) as f64).sum();
    sum / ce.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::projection::{cross_entropy, kl_divergence};

    #[test]
    fn kl_is_cross_entropy_minus_target_entropy_by_hand() {
        // Sample 0: m = (1/2, 1/2, 0), p = (1/4, 1/2, 1/4):
        //   CE = −(½ ln ¼ + ½ ln ½) = 1.5 ln 2 = 1.0397208, H(m) = ln 2 = 0.6931472, KL = ½ ln 2 = 0.3465736.
        // Sample 1: m = (0, 1, 0), p = (0.2, 0.6, 0.2): CE = −ln 0.6 = 0.5108256, H = 0, KL = 0.5108256.
        let m = [0.5f32, 0.5, 0.0, 0.0, 1.0, 0.0];
        let log_p: Vec<f32> = [0.25f32, 0.5, 0.25, 0.2, 0.6, 0.2].iter().map(|p| p.ln()).collect();
        let ce = [cross_entropy(&m[..3], &log_p[..3]), cross_entropy(&m[3..], &log_p[3..])];
        assert!((ce[0] - 1.0397208).abs() < 1e-6 && (ce[1] - 0.5108256).abs() < 1e-6, "{ce:?}");
        assert!((entropy(&m[..3]) - std::f32::consts::LN_2).abs() < 1e-6 && entropy(&m[3..]) == 0.0);
        let kl = mean_kl(&ce, &m, 3);
        assert!((kl - (0.3465736 + 0.5108256) / 2.0).abs() < 1e-6, "{kl}");
        // The same as the direct Σ m (ln m − ln p).
        let direct = (kl_divergence(&m[..3], &log_p[..3]) + kl_divergence(&m[3..], &log_p[3..])) as f64 / 2.0;
        assert!((kl - direct).abs() < 1e-6, "{kl} vs {direct}");
    }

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
