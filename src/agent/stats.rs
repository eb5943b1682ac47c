//! What one learner step tells about learning, for the run's `diagnostics.csv`: read from the
//! step's batch and outputs after the step, never feeding back into it.

/// Learning diagnostics of one learner step (docs/FORMATS.md, `diagnostics.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearnStats {
    /// Mean per-sample loss (the one logged in `episodes.csv`): Rainbow's cross-entropy
    /// CE(m, p), D3QN's Huber loss; unweighted by the IS weights.
    pub loss: f32,
    /// Rainbow: mean per-sample KL(m ‖ p) = CE − H(m), not clamped; `None` for D3QN.
    pub loss_kl: Option<f64>,
    /// Global L2 norm of the gradient over all online parameters, before any clipping.
    pub grad_norm: f64,
    /// Mean over the batch of the online net's Q of the taken action (Rainbow: Σ_i p_i z_i).
    pub q_mean: f64,
    /// Largest of those Q.
    pub q_max: f32,
    /// Mean PER importance weight of the batch.
    pub is_weight_mean: f64,
    /// Smallest PER importance weight of the batch.
    pub is_weight_min: f32,
    /// Share of the batch whose n-step window is terminal (bootstrap discount 0).
    pub terminal_share: f64,
    /// The PER β the batch was sampled with.
    pub beta: f64,
}

/// Q of the taken actions `actions [B]` from a training forward's output `out`: D3QN's
/// `Q [B, A]` itself, Rainbow's `Σ_i exp(log p_i) z_i` from `log p [B, A, N]` (`support` = z,
/// empty for D3QN). Writes `q [B]`.
pub fn taken_action_q(out: &[f32], actions: &[usize], n_actions: usize, support: &[f32], q: &mut [f32]) {
    let n = support.len().max(1);
    for (b, (qb, &a)) in q.iter_mut().zip(actions).enumerate() {
        let j = (b * n_actions + a) * n;
        *qb = if support.is_empty() {
            out[j]
        } else {
            // The same expectation the learner acts on (f32 sum over atoms).
            out[j..j + n].iter().zip(support).map(|(&l, &z)| l.exp() * z).sum()
        };
    }
}

/// [`LearnStats`] from a step's values: the mean loss, Rainbow's mean KL, `q [B]` the taken
/// actions' Q, `weights [B]` the IS weights, `discounts [B]` the bootstrap discounts.
pub fn batch_stats(
    loss: f32,
    loss_kl: Option<f64>,
    q: &[f32],
    weights: &[f32],
    discounts: &[f32],
    grad_norm: f64,
    beta: f64,
) -> LearnStats {
    let mean = |x: &[f32]| x.iter().map(|&v| v as f64).sum::<f64>() / x.len().max(1) as f64;
    LearnStats {
        loss,
        loss_kl,
        grad_norm,
        q_mean: mean(q),
        q_max: q.iter().copied().fold(f32::NEG_INFINITY, f32::max),
        is_weight_mean: mean(weights),
        is_weight_min: weights.iter().copied().fold(f32::INFINITY, f32::min),
        terminal_share: discounts.iter().filter(|&&d| d == 0.0).count() as f64 / discounts.len().max(1) as f64,
        beta,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn taken_q_is_the_taken_actions_value_or_expectation() {
        // D3QN: Q [2, 3], actions (2, 0).
        let mut q = [0.0; 2];
        taken_action_q(&[1.0, 2.0, 3.0, -4.0, 5.0, 6.0], &[2, 0], 3, &[], &mut q);
        assert_eq!(q, [3.0, -4.0]);
        // Rainbow: 1 sample, 2 actions, support (−1, 1); action 1 has p = (0.25, 0.75): Q = 0.5.
        let lp = [0.5f32.ln(), 0.5f32.ln(), 0.25f32.ln(), 0.75f32.ln()];
        let mut q = [0.0; 1];
        taken_action_q(&lp, &[1], 2, &[-1.0, 1.0], &mut q);
        assert!((q[0] - 0.5).abs() < 1e-6, "{q:?}");
    }

    #[test]
    fn batch_stats_of_a_hand_batch() {
        let s = batch_stats(0.5, None, &[1.0, 3.0], &[1.0, 0.5], &[0.99, 0.0], 2.0, 0.4);
        assert_eq!((s.q_mean, s.q_max, s.is_weight_mean, s.is_weight_min, s.terminal_share), (2.0, 3.0, 0.75, 0.5, 0.5));
        assert_eq!((s.loss, s.loss_kl, s.grad_norm, s.beta), (0.5, None, 2.0, 0.4));
    }
}
