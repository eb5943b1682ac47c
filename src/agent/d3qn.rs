//! D3QN's pieces of RL math: double-DQN targets, ε-greedy acting, and TD errors
//! recovered from the learner's Huber losses for the priorities.
//!
//! Pure functions, so that each is tested on small hand-computed cases.

use rand::Rng;

/// Double-DQN targets `y_b = R_b + discount_b · bootstrap_b`.
///
/// `returns [B]` are the n-step discounted reward sums, `discounts [B]` are
/// γ^k (0 when the window terminated, so no bootstrap through a terminal), and
/// `bootstrap [B]` = `Q_target(s', argmax_a Q_online(s', a))` from
/// [`crate::nn::Learner::bootstrap`]. Writes `out [B]`.
pub fn td_targets(returns: &[f32], discounts: &[f32], bootstrap: &[f32], out: &mut [f32]) {
    assert!(returns.len() == discounts.len() && returns.len() == bootstrap.len() && returns.len() == out.len());
    for (((y, &r), &d), &q) in out.iter_mut().zip(returns).zip(discounts).zip(bootstrap) {
        // A terminal window has d == 0: y = R exactly, whatever Q(s') holds.
        *y = if d == 0.0 { r } else { r + d * q };
    }
}

/// |δ| from the unweighted Huber loss (δ = 1) of one sample.
///
/// Huber is monotone in |δ|: `l = δ²/2` for `|δ| < 1`, else `|δ| − 1/2`, so the
/// TD error is recovered exactly and PER can use `|δ|` as in Schaul et al.
pub fn td_error_from_huber(loss: f32) -> f32 {
    if loss < 0.5 {
        (2.0 * loss.max(0.0)).sqrt()
    } else {
        loss + 0.5
    }
}

/// Index of the largest Q-value (the first on ties).
pub fn greedy(q: &[f32]) -> usize {
    let mut best = 0;
    for (i, &v) in q.iter().enumerate() {
        if v > q[best] {
            best = i;
        }
    }
    best
}

/// The exploration half of ε-greedy: `Some(random action)` with probability
/// `epsilon`, `None` when the caller should act greedily.
///
/// The caller computes Q-values only on `None`, so exploring steps skip the
/// forward pass; the RNG stream advances the same way whatever Q holds.
pub fn explore<R: Rng + ?Sized>(epsilon: f64, actions: usize, rng: &mut R) -> Option<usize> {
    (rng.random::<f64>() < epsilon).then(|| rng.random_range(0..actions))
}

/// ε-greedy over `q`: [`explore`], else [`greedy`].
pub fn epsilon_greedy<R: Rng + ?Sized>(q: &[f32], epsilon: f64, rng: &mut R) -> usize {
    explore(epsilon, q.len(), rng).unwrap_or_else(|| greedy(q))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn targets_bootstrap_only_through_non_terminals() {
        let mut y = [0.0; 3];
        td_targets(&[1.0, -10.0, 0.5], &[0.99, 0.0, 0.9801], &[2.0, 100.0, -1.0], &mut y);
        assert_eq!(y, [1.0 + 0.99 * 2.0, -10.0, 0.5 - 0.9801]);
    }

    #[test]
    fn td_error_inverts_huber() {
        for d in [0.0f32, 0.1, 0.7, 0.999, 1.0, 1.5, 12.0] {
            let l = if d < 1.0 { 0.5 * d * d } else { d - 0.5 };
            assert!((td_error_from_huber(l) - d).abs() < 1e-5, "{d}");
        }
    }

    #[test]
    fn epsilon_extremes() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let q = [0.0, 5.0, 1.0];
        assert!((0..100).all(|_| epsilon_greedy(&q, 0.0, &mut rng) == 1));
        let mut counts = [0; 3];
        for _ in 0..3000 {
            counts[epsilon_greedy(&q, 1.0, &mut rng)] += 1;
        }
        assert!(counts.iter().all(|&c| c > 800), "{counts:?}");
        assert_eq!(greedy(&[1.0, 3.0, 3.0]), 1, "first on ties");
    }
}
