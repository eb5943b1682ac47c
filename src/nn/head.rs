//! The heads: dueling combine, log-softmax over atoms, and the two per-sample weighted losses.
//!
//! Shapes are written `[B, A, N]` (batch, actions, atoms); D3QN is the `N = 1` case.

use crate::tensor::Real;

/// Dueling combine (Wang et al. 2016, eq. 9): `q[b,a,i] = v[b,i] + adv[b,a,i] − mean_a adv[b,·,i]`.
///
/// The mean is over actions, per atom (never over the batch, a bug public implementations have shipped).
pub fn dueling_forward<T: Real>(v: &[T], adv: &[T], batch: usize, actions: usize, atoms: usize, q: &mut [T]) {
    let inv = T::ONE / T::from_f64(actions as f64);
    for b in 0..batch {
        for i in 0..atoms {
            let mut mean = T::ZERO;
            for a in 0..actions {
                mean += adv[(b * actions + a) * atoms + i];
            }
            mean *= inv;
            let vb = v[b * atoms + i];
            for a in 0..actions {
                let j = (b * actions + a) * atoms + i;
                q[j] = vb + adv[j] - mean;
            }
        }
    }
}

/// Backward of [`dueling_forward`]: `dv = Σ_a dq`, `dadv = dq − mean_a dq` (both overwritten).
pub fn dueling_backward<T: Real>(dq: &[T], batch: usize, actions: usize, atoms: usize, dv: &mut [T], dadv: &mut [T]) {
    let inv = T::ONE / T::from_f64(actions as f64);
    for b in 0..batch {
        for i in 0..atoms {
            let mut s = T::ZERO;
            for a in 0..actions {
                s += dq[(b * actions + a) * atoms + i];
            }
            dv[b * atoms + i] = s;
            let mean = s * inv;
            for a in 0..actions {
                let j = (b * actions + a) * atoms + i;
                dadv[j] = dq[j] - mean;
            }
        }
    }
}

/// Log-softmax over each contiguous group of `atoms` values (max-shifted: logits of ±1e4 stay
/// finite).
pub fn log_softmax<T: Real>(x: &[T], atoms: usize, out: &mut [T]) {
    for (xr, or) in x.chunks_exact(atoms).zip(out.chunks_exact_mut(atoms)) {
        let mut m = xr[0];
        for &v in xr {
            m = m.max(v);
        }
        let mut s = T::ZERO;
        for &v in xr {
            s += (v - m).exp();
        }
        let lse = m + s.ln();
        for (o, &v) in or.iter_mut().zip(xr) {
            *o = v - lse;
        }
    }
}

/// Backward of [`log_softmax`] from its output: `dx = dlogp − softmax · Σ dlogp`.
pub fn log_softmax_backward<T: Real>(logp: &[T], dlogp: &[T], atoms: usize, dx: &mut [T]) {
    for ((lr, dr), xr) in logp.chunks_exact(atoms).zip(dlogp.chunks_exact(atoms)).zip(dx.chunks_exact_mut(atoms)) {
        let mut s = T::ZERO;
        for &d in dr {
            s += d;
        }
        for ((x, &l), &d) in xr.iter_mut().zip(lr).zip(dr) {
            *x = d - l.exp() * s;
        }
    }
}

/// What a TD loss compares a batch's predictions with, per sampled transition.
#[derive(Clone, Copy, Debug)]
pub struct TdTargets<'a, T> {
    /// `[B]` the action taken.
    pub actions: &'a [usize],
    /// The targets: `[B]` values (Huber) or `[B, N]` projected distributions (cross-entropy).
    pub targets: &'a [T],
    /// `[B]` importance weights.
    pub weights: &'a [T],
}

/// Huber (smooth-L1, δ = 1) TD loss for D3QN, importance-weighted.
///
/// `q [B, A]`; the minimised scalar is `mean_b w_b · huber(q[b, a_b] − target_b)` (PyTorch's
/// `(w * smooth_l1_loss(q, t, reduction="none")).mean()`). Writes the unweighted per-sample
/// losses to `losses` and `∂/∂q` to `dq` (zero off the taken action); returns the scalar.
pub fn huber_loss<T: Real>(q: &[T], td: &TdTargets<T>, n_actions: usize, losses: &mut [T], dq: &mut [T]) -> T {
    let TdTargets { actions, targets, weights } = *td;
    let batch = actions.len();
    let inv_b = T::ONE / T::from_f64(batch as f64);
    let half = T::from_f64(0.5);
    dq[..batch * n_actions].fill(T::ZERO);
    let mut total = T::ZERO;
    for b in 0..batch {
        let j = b * n_actions + actions[b];
        let d = q[j] - targets[b];
        let (l, g) = if d.abs() < T::ONE { (half * d * d, d) } else { (d.abs() - half, if d > T::ZERO { T::ONE } else { -T::ONE }) };
        losses[b] = l;
        total += weights[b] * l;
        dq[j] = weights[b] * g * inv_b;
    }
    total * inv_b
}

/// Cross-entropy of the target distributions `m [B, N]` (`td.targets`) against the predicted
/// log-probabilities of the taken actions, for Rainbow (C51), importance-weighted.
///
/// `logp [B, A, N]`; per-sample loss `−Σ_i m_i log p_i(s, a)`; the minimised scalar is the
/// weighted mean. Writes `∂/∂logp` (zero off the taken action); returns the scalar.
pub fn cross_entropy_loss<T: Real>(logp: &[T], td: &TdTargets<T>, n_actions: usize, atoms: usize, losses: &mut [T], dlogp: &mut [T]) -> T {
    let TdTargets { actions, targets: m, weights } = *td;
    let batch = actions.len();
    let inv_b = T::ONE / T::from_f64(batch as f64);
    dlogp[..batch * n_actions * atoms].fill(T::ZERO);
    let mut total = T::ZERO;
    for b in 0..batch {
        let base = (b * n_actions + actions[b]) * atoms;
        let mut l = T::ZERO;
        for i in 0..atoms {
            let mi = m[b * atoms + i];
            l -= mi * logp[base + i];
            dlogp[base + i] = -(weights[b] * mi * inv_b);
        }
        losses[b] = l;
        total += weights[b] * l;
    }
    total * inv_b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tensor::gradcheck::{check, lcg_vec};

    #[test]
    fn dueling_gradients_and_advantage_shift_invariance() {
        let (batch, actions, atoms) = (3, 4, 5);
        let v = lcg_vec(batch * atoms, 1, 1.0);
        let adv = lcg_vec(batch * actions * atoms, 2, 1.0);
        let up = lcg_vec(batch * actions * atoms, 3, 1.0);
        let nv = v.len();
        let f = |th: &[f64]| {
            let mut q = vec![0.0; up.len()];
            dueling_forward(&th[..nv], &th[nv..], batch, actions, atoms, &mut q);
            q.iter().zip(&up).map(|(a, b)| a * b).sum::<f64>()
        };
        let (mut dv, mut da) = (vec![0.0; nv], vec![0.0; adv.len()]);
        dueling_backward(&up, batch, actions, atoms, &mut dv, &mut da);
        let mut theta = [&v[..], &adv].concat();
        check("dueling", &mut theta, &[&dv[..], &da].concat(), f);
        // Adding a constant per (sample, atom) to every action's advantage leaves q unchanged.
        let mut q0 = vec![0.0; up.len()];
        dueling_forward(&v, &adv, batch, actions, atoms, &mut q0);
        let mut shifted = adv.clone();
        for b in 0..batch {
            for a in 0..actions {
                for i in 0..atoms {
                    shifted[(b * actions + a) * atoms + i] += 3.5 + b as f64 - 0.25 * i as f64;
                }
            }
        }
        let mut q1 = vec![0.0; up.len()];
        dueling_forward(&v, &shifted, batch, actions, atoms, &mut q1);
        for (a, b) in q0.iter().zip(&q1) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn log_softmax_gradients_and_extreme_logits() {
        let atoms = 6;
        let x = lcg_vec(4 * atoms, 4, 3.0);
        let up = lcg_vec(x.len(), 5, 1.0);
        let f = |th: &[f64]| {
            let mut o = vec![0.0; th.len()];
            log_softmax(th, atoms, &mut o);
            o.iter().zip(&up).map(|(a, b)| a * b).sum::<f64>()
        };
        let mut lp = vec![0.0; x.len()];
        log_softmax(&x, atoms, &mut lp);
        let mut dx = vec![0.0; x.len()];
        log_softmax_backward(&lp, &up, atoms, &mut dx);
        check("log_softmax", &mut x.clone(), &dx, f);
        let big = [1e4f32, -1e4, 0.0, 5.0];
        let mut o = [0f32; 4];
        log_softmax(&big, 4, &mut o);
        assert!(o.iter().all(|v| v.is_finite()));
        assert_eq!(o[0], 0.0);
        let mut d = [0f32; 4];
        log_softmax_backward(&o, &[1.0, 2.0, 3.0, 4.0], 4, &mut d);
        assert!(d.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn huber_gradient_and_values() {
        let (batch, na) = (4, 3);
        let actions = [2usize, 0, 1, 2];
        // TD errors of 0.3, -0.8 (quadratic side) and 2.5, -4 (linear side): no kink at ±1.
        let q = lcg_vec(batch * na, 6, 1.0);
        let mut targets = vec![0.0; batch];
        for (b, d) in [0.3, -0.8, 2.5, -4.0].iter().enumerate() {
            targets[b] = q[b * na + actions[b]] - d;
        }
        let w = [1.0, 0.5, 0.25, 2.0];
        let (mut l, mut dq) = (vec![0.0; batch], vec![0.0; batch * na]);
        let td = TdTargets { actions: &actions, targets: &targets, weights: &w };
        let total = huber_loss(&q, &td, na, &mut l, &mut dq);
        let want = [0.045, 0.32, 2.0, 3.5];
        for (a, b) in l.iter().zip(want) {
            assert!((a - b).abs() < 1e-12);
        }
        assert!((total - (0.045 + 0.16 + 0.5 + 7.0) / 4.0).abs() < 1e-12);
        let f = |th: &[f64]| {
            let (mut l, mut d) = (vec![0.0; batch], vec![0.0; batch * na]);
            huber_loss(th, &td, na, &mut l, &mut d)
        };
        let mut theta = q.clone();
        // Off-action entries have zero gradient; check() needs most to be non-zero, so check
        // only the taken-action coordinates through a reduced function.
        let idx: Vec<usize> = (0..batch).map(|b| b * na + actions[b]).collect();
        let g: Vec<f64> = idx.iter().map(|&j| dq[j]).collect();
        let mut sub: Vec<f64> = idx.iter().map(|&j| theta[j]).collect();
        check("huber", &mut sub, &g, |s| {
            for (k, &j) in idx.iter().enumerate() {
                theta[j] = s[k];
            }
            f(&theta)
        });
    }

    #[test]
    fn cross_entropy_gradient_through_log_softmax() {
        let (batch, na, atoms) = (3, 2, 5);
        let actions = [1usize, 0, 1];
        let logits = lcg_vec(batch * na * atoms, 7, 2.0);
        let mut m = lcg_vec(batch * atoms, 8, 1.0).iter().map(|v| v.abs() + 0.1).collect::<Vec<_>>();
        for row in m.chunks_exact_mut(atoms) {
            let s: f64 = row.iter().sum();
            row.iter_mut().for_each(|v| *v /= s);
        }
        let w = [0.3, 1.0, 0.7];
        let td = TdTargets { actions: &actions, targets: &m, weights: &w };
        let f = |th: &[f64]| {
            let mut lp = vec![0.0; th.len()];
            log_softmax(th, atoms, &mut lp);
            let (mut l, mut d) = (vec![0.0; batch], vec![0.0; th.len()]);
            cross_entropy_loss(&lp, &td, na, atoms, &mut l, &mut d)
        };
        let mut lp = vec![0.0; logits.len()];
        log_softmax(&logits, atoms, &mut lp);
        let (mut l, mut dlp) = (vec![0.0; batch], vec![0.0; logits.len()]);
        cross_entropy_loss(&lp, &td, na, atoms, &mut l, &mut dlp);
        let mut dx = vec![0.0; logits.len()];
        log_softmax_backward(&lp, &dlp, atoms, &mut dx);
        // Only the taken actions' logits carry gradient: check those coordinates.
        let idx: Vec<usize> = (0..batch).flat_map(|b| (0..atoms).map(move |i| (b * na + actions[b]) * atoms + i)).collect();
        let mut theta = logits.clone();
        let g: Vec<f64> = idx.iter().map(|&j| dx[j]).collect();
        let mut sub: Vec<f64> = idx.iter().map(|&j| theta[j]).collect();
        check("cross_entropy", &mut sub, &g, |s| {
            for (k, &j) in idx.iter().enumerate() {
                theta[j] = s[k];
            }
            f(&theta)
        });
        for (b, &lb) in l.iter().enumerate() {
            let want: f64 = -(0..atoms).map(|i| m[b * atoms + i] * lp[(b * na + actions[b]) * atoms + i]).sum::<f64>();
            assert!((lb - want).abs() < 1e-12);
        }
    }
}
