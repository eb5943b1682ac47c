//! Central-difference gradient checking in f64 (test support).

/// Deterministic pseudo-random values in `[-scale, scale]` (no RNG dependency in tests).
pub fn lcg_vec(n: usize, seed: u64, scale: f64) -> Vec<f64> {
    let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * scale
        })
        .collect()
}

/// Asserts that `analytic[i] ≈ (f(θ + h eᵢ) − f(θ − h eᵢ)) / 2h` for every coordinate.
///
/// Tolerance: `1e-6 · max(1, |g|)` absolute-or-relative, with `h = 1e-5`; kinks (ReLU, Huber)
/// are avoided by the tests' choice of inputs.
pub fn check(what: &str, theta: &mut [f64], analytic: &[f64], mut f: impl FnMut(&[f64]) -> f64) {
    assert_eq!(theta.len(), analytic.len(), "{what}: gradient length");
    let h = 1e-5;
    let mut nonzero = 0;
    for i in 0..theta.len() {
        let orig = theta[i];
        theta[i] = orig + h;
        let up = f(theta);
        theta[i] = orig - h;
        let down = f(theta);
        theta[i] = orig;
        let num = (up - down) / (2.0 * h);
        let tol = 1e-6 * num.abs().max(1.0);
        assert!((num - analytic[i]).abs() <= tol, "{what}: coordinate {i}: analytic {} vs numeric {num}", analytic[i]);
        if num.abs() > 1e-9 {
            nonzero += 1;
        }
    }
    assert!(nonzero * 2 >= theta.len(), "{what}: most gradients are zero ({nonzero}/{}), the check is vacuous", theta.len());
}
