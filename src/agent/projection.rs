//! C51 categorical projection and the divergences used for Rainbow priorities.
//!
//! Bellemare et al. 2017, Algorithm 1: the target distribution of
//! `Tz_j = r + γᵏ z_j` (mass `p_j`) is projected onto the fixed support
//! `z_0 < … < z_{N−1}` by splitting each `p_j` between the two neighbouring
//! atoms in proportion to closeness. Pure functions, no allocation.

/// Projects the n-step target `r + discount · z_j` with next-state
/// probabilities `next_probs[j]` onto `support`, writing `out` (`[N]`).
///
/// `support` must be evenly spaced and increasing (as the C51 head's atoms
/// are); `discount` is `γᵏ`, or 0 for a terminal transition, in which case
/// every atom maps to `clamp(r)` and the result does not depend on
/// `next_probs` beyond their sum. Atoms falling on a support
/// point keep their whole mass there, values outside
/// `[V_min, V_max]` are clamped to the end atoms, and the output
/// sums to the input's sum.
///
/// ```
/// use navrl::agent::projection::project_distribution;
/// let support = [-1.0, 0.0, 1.0];
/// let mut out = [0.0; 3];
/// project_distribution(&support, &[0.2, 0.3, 0.5], 0.5, 0.0, &mut out);
/// assert_eq!(out, [0.0, 0.5, 0.5]);
/// ```
pub fn project_distribution(support: &[f32], next_probs: &[f32], reward: f32, discount: f32, out: &mut [f32]) {
    assert_eq!(next_probs.len(), support.len(), "project_distribution: next_probs vs support length");
    let (r, d) = (reward as f64, discount as f64);
    project_mapped(support.len(), |j| (r + d * support[j] as f64, next_probs[j]), support, out);
}

/// Projects `weights` located at `source_support` onto the evenly spaced
/// `target_support` (`out` has the target's length); the general form of
/// [`project_distribution`] (dopamine `project_distribution`, rlax
/// `categorical_l2_project`). Linear in `weights`, which may be negative.
pub fn project_onto(source_support: &[f32], weights: &[f32], target_support: &[f32], out: &mut [f32]) {
    assert_eq!(source_support.len(), weights.len(), "project_onto: source support vs weights length");
    project_mapped(source_support.len(), |j| (source_support[j] as f64, weights[j]), target_support, out);
}

/// [`project_distribution`] for a batch: `next_probs` `[B, N]`, `rewards` and
/// `discounts` `[B]`, `out` `[B, N]`.
pub fn project_batch(support: &[f32], next_probs: &[f32], rewards: &[f32], discounts: &[f32], out: &mut [f32]) {
    let n = support.len();
    let b = rewards.len();
    assert_eq!(discounts.len(), b, "project_batch: discounts vs rewards length");
    assert_eq!(next_probs.len(), b * n, "project_batch: next_probs must be [B, N]");
    assert_eq!(out.len(), b * n, "project_batch: out must be [B, N]");
    for i in 0..b {
        project_distribution(support, &next_probs[i * n..(i + 1) * n], rewards[i], discounts[i], &mut out[i * n..(i + 1) * n]);
    }
}

/// Shared kernel: `atom(j)` gives (position, mass) of source atom j.
fn project_mapped(count: usize, atom: impl Fn(usize) -> (f64, f32), target: &[f32], out: &mut [f32]) {
    let n = target.len();
    assert!(n >= 1, "projection onto an empty support");
    assert_eq!(out.len(), n, "projection: out vs target support length");
    out.fill(0.0);
    if n == 1 {
        out[0] = (0..count).map(|j| atom(j).1).sum();
        return;
    }
    let v_min = target[0] as f64;
    let v_max = target[n - 1] as f64;
    assert!(v_max > v_min, "projection: support must be increasing (V_min {v_min} < V_max {v_max})");
    let dz = (v_max - v_min) / (n - 1) as f64;
    let last = (n - 1) as f64;
    for j in 0..count {
        let (tz, p) = atom(j);
        // b ∈ [0, N−1]; clamping b (not only Tz) keeps rounding from indexing past the end.
        let b = ((tz.clamp(v_min, v_max) - v_min) / dz).clamp(0.0, last);
        // l ≤ N−2 so u = l + 1 exists; when b is an integer the whole mass
        // lands on one atom (frac 0 or 1), so nothing is lost when l == u.
        let l = (b.floor() as usize).min(n - 2);
        let frac = b - l as f64;
        out[l] += (p as f64 * (1.0 - frac)) as f32;
        out[l + 1] += (p as f64 * frac) as f32;
    }
}

/// Log-softmax of `logits` into `out`: `z_i − max − ln Σ exp(z_j − max)`.
///
/// Never takes log 0, so logits of ±1e4 give finite log-probabilities and a
/// finite loss; use it instead of `ln(softmax)`.
pub fn log_softmax(logits: &[f32], out: &mut [f32]) {
    assert_eq!(logits.len(), out.len(), "log_softmax lengths");
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let sum: f64 = logits.iter().map(|&z| ((z - max) as f64).exp()).sum();
    let log_sum = sum.ln();
    for (o, &z) in out.iter_mut().zip(logits) {
        *o = ((z - max) as f64 - log_sum) as f32;
    }
}

/// Cross-entropy `−Σ m_i log p_i` of the target `m` under the prediction
/// whose log-probabilities are `log_probs` (from a log-softmax, never log 0).
pub fn cross_entropy(target: &[f32], log_probs: &[f32]) -> f32 {
    assert_eq!(target.len(), log_probs.len(), "cross_entropy lengths");
    -target.iter().zip(log_probs).map(|(&m, &lp)| m as f64 * lp as f64).sum::<f64>() as f32
}

/// Entropy `−Σ m_i ln m_i` (with 0 ln 0 = 0).
pub fn entropy(p: &[f32]) -> f32 {
    -p.iter().filter(|&&m| m > 0.0).map(|&m| m as f64 * (m as f64).ln()).sum::<f64>() as f32
}

/// KL divergence `KL(m ‖ p) = Σ m_i (ln m_i − log p_i)`, 0 when p equals m.
///
/// navrl's Rainbow priorities use this KL (Hessel et al. 2018), not the
/// cross-entropy: the two differ by the entropy of the target, which would
/// make sharp targets look "easier" regardless of the prediction.
/// Given the learner's per-sample cross-entropy `ce`, the same value is
/// [`kl_from_cross_entropy`]`(ce, m)`.
pub fn kl_divergence(target: &[f32], log_probs: &[f32]) -> f32 {
    assert_eq!(target.len(), log_probs.len(), "kl_divergence lengths");
    target.iter().zip(log_probs).filter(|(&m, _)| m > 0.0).map(|(&m, &lp)| m as f64 * ((m as f64).ln() - lp as f64)).sum::<f64>() as f32
}

/// `KL(m ‖ p) = CE(m, p) − H(m)`, clamped at 0 against rounding.
pub fn kl_from_cross_entropy(cross_entropy: f32, target: &[f32]) -> f32 {
    (cross_entropy - entropy(target)).max(0.0)
}
