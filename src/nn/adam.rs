//! Adam (PyTorch semantics) fused with the soft target update, in one multi-threaded pass.
//!
//! Per element: `m ← β1 m + (1−β1) g`, `v ← β2 v + (1−β2) g²`,
//! `θ ← θ − (lr / (1−β1ᵗ)) · m / (√v / √(1−β2ᵗ) + ε)` — exactly `torch.optim.Adam`'s
//! non-fused update, bias corrections computed in f64 as PyTorch does in Python — then
//! `θ' ← τθ + (1−τ)θ'` (the soft update). One pass reads g, m, v, θ, θ' once: for the
//! 25 M-parameter 160×128 Rainbow net this loop is memory-bound, so fusing is what matters.
//! Only μ and σ are parameters; noise samples live elsewhere and are never copied.

use crate::tensor::{Par, Real, SharedMut};

/// Adam's hyperparameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamConfig {
    /// Learning rate (0.00025).
    pub lr: f64,
    /// β1 (0.9).
    pub beta1: f64,
    /// β2 (0.999).
    pub beta2: f64,
    /// ε added to the denominator (the paper's configs assume 1.5e-4; PyTorch's default is 1e-8).
    pub eps: f64,
}

impl AdamConfig {
    /// β = (0.9, 0.999) with the given learning rate and ε.
    pub fn new(lr: f64, eps: f64) -> Self {
        AdamConfig { lr, beta1: 0.9, beta2: 0.999, eps }
    }
}

/// Slices the fused update works on (all the same length).
#[derive(Debug)]
pub struct AdamState<'a, T> {
    /// Online parameters θ (updated).
    pub params: &'a mut [T],
    /// Gradients.
    pub grads: &'a [T],
    /// First moments.
    pub m: &'a mut [T],
    /// Second moments.
    pub v: &'a mut [T],
    /// Target parameters θ' (soft-updated after Adam), if any.
    pub target: Option<&'a mut [T]>,
}

/// One Adam step number `step` (1-based), then the soft update with `tau` if a target is given.
pub fn adam_step<T: Real>(par: Par, cfg: &AdamConfig, step: u64, tau: f64, s: AdamState<T>) {
    adam_step_with(par, &AdamConsts::new(cfg, step, tau), s)
}

/// [`adam_step`] with its constants already derived (to update a buffer in several parts).
pub(crate) fn adam_step_with<T: Real>(par: Par, k: &AdamConsts<T>, s: AdamState<T>) {
    adam_step_observed(par, k, s, &|_, _| {})
}

/// [`adam_step_with`] that also hands each chunk of gradients it has just used to
/// `observe(offset, g)` while the chunk is in cache (offsets are multiples of [`ADAM_CHUNK`]
/// from the buffer's start, whatever the thread count). Reading g changes nothing of the update.
pub(crate) fn adam_step_observed<T: Real>(par: Par, k: &AdamConsts<T>, s: AdamState<T>, observe: &(dyn Fn(usize, &[T]) + Sync)) {
    let n = s.params.len();
    assert!(s.grads.len() == n && s.m.len() == n && s.v.len() == n, "adam: buffer lengths differ");
    let (p, m, v) = (SharedMut::new(s.params), SharedMut::new(s.m), SharedMut::new(s.v));
    let t = s.target.map(|t| {
        assert_eq!(t.len(), n, "adam: target length differs");
        SharedMut::new(t)
    });
    let grads = s.grads;
    par.for_ranges(n, 4096, &|r| {
        // Chunks small enough that θ is still in L1 when the soft update re-reads it.
        let mut c0 = r.start;
        while c0 < r.end {
            let c = c0..(c0 + ADAM_CHUNK).min(r.end);
            // SAFETY: disjoint ranges per thread.
            let (p, m, v) = unsafe { (p.slice(c.clone()), m.slice(c.clone()), v.slice(c.clone())) };
            let t = t.as_ref().map(|t| unsafe { t.slice(c.clone()) });
            adam_chunk_fast(k, &grads[c.clone()], p, m, v, t);
            observe(c.start, &grads[c.clone()]);
            c0 = c.end;
        }
    });
}

/// [`adam_chunk`], compiled for AVX-512 when the CPU has it (same operations, same bits).
/// Elementwise, so any split of a buffer into runs gives the bits of one pass.
pub(crate) fn adam_chunk_fast<T: Real>(k: &AdamConsts<T>, g: &[T], p: &mut [T], m: &mut [T], v: &mut [T], t: Option<&mut [T]>) {
    #[cfg(target_arch = "x86_64")]
    if crate::tensor::gemm::has_avx512() {
        // SAFETY: the CPU has AVX-512F.
        return unsafe { adam_chunk_avx512(k, g, p, m, v, t) };
    }
    adam_chunk(k, g, p, m, v, t)
}

/// Elements per fused Adam + soft-update chunk.
pub(crate) const ADAM_CHUNK: usize = 2048;

/// The per-step constants of Adam step `step` and the soft update with `tau`.
pub(crate) struct AdamConsts<T> {
    step_size: T,
    bc2_sqrt: T,
    b2: T,
    ob1: T,
    ob2: T,
    eps: T,
    tau: T,
    one_m_tau: T,
}

impl<T: Real> AdamConsts<T> {
    /// Bias corrections in f64, as PyTorch computes them in Python.
    pub(crate) fn new(cfg: &AdamConfig, step: u64, tau: f64) -> Self {
        let bc1 = 1.0 - cfg.beta1.powi(step as i32);
        let bc2_sqrt = (1.0 - cfg.beta2.powi(step as i32)).sqrt();
        AdamConsts {
            step_size: T::from_f64(cfg.lr / bc1),
            bc2_sqrt: T::from_f64(bc2_sqrt),
            b2: T::from_f64(cfg.beta2),
            ob1: T::from_f64(1.0 - cfg.beta1),
            ob2: T::from_f64(1.0 - cfg.beta2),
            eps: T::from_f64(cfg.eps),
            tau: T::from_f64(tau),
            one_m_tau: T::from_f64(1.0 - tau),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn adam_chunk_avx512<T: Real>(k: &AdamConsts<T>, g: &[T], p: &mut [T], m: &mut [T], v: &mut [T], t: Option<&mut [T]>) {
    adam_chunk(k, g, p, m, v, t)
}

/// Adam on one chunk, then the soft update of the same chunk.
#[inline(always)]
fn adam_chunk<T: Real>(k: &AdamConsts<T>, g: &[T], p: &mut [T], m: &mut [T], v: &mut [T], t: Option<&mut [T]>) {
    let n = p.len();
    let (g, m, v) = (&g[..n], &mut m[..n], &mut v[..n]);
    for i in 0..n {
        let gi = g[i];
        // PyTorch: exp_avg.lerp_(grad, 1 − β1); exp_avg_sq.mul_(β2).addcmul_(grad, grad, 1 − β2)
        let mi = m[i] + k.ob1 * (gi - m[i]);
        let vi = k.b2 * v[i] + k.ob2 * gi * gi;
        m[i] = mi;
        v[i] = vi;
        let denom = vi.sqrt() / k.bc2_sqrt + k.eps;
        p[i] -= k.step_size * mi / denom;
    }
    if let Some(t) = t {
        soft_update_slice(p, t, k.tau, k.one_m_tau);
    }
}

/// The factor `min(1, max_norm / norm)` that scales a gradient of global L2 norm `norm` down to
/// `max_norm` (gradient-norm clipping); 1 when the norm is within the limit or not a number.
pub fn clip_coefficient(norm: f64, max_norm: f64) -> f64 {
    if norm > max_norm {
        max_norm / norm
    } else {
        1.0
    }
}

/// `θ' ← τθ + (1−τ)θ'` over whole buffers (τ = 1 copies; τ = 0 leaves θ' unchanged).
pub fn soft_update<T: Real>(par: Par, tau: f64, online: &[T], target: &mut [T]) {
    assert_eq!(online.len(), target.len(), "soft update: lengths differ");
    let (tau_t, one_m_tau) = (T::from_f64(tau), T::from_f64(1.0 - tau));
    let t = SharedMut::new(target);
    par.for_ranges(online.len(), 4096, &|r| {
        // SAFETY: disjoint ranges per thread.
        soft_update_slice(&online[r.clone()], unsafe { t.slice(r.clone()) }, tau_t, one_m_tau)
    });
}

#[inline(always)]
fn soft_update_slice<T: Real>(p: &[T], t: &mut [T], tau: T, one_m_tau: T) {
    if tau == T::ONE {
        t.copy_from_slice(p);
    } else if tau != T::ZERO {
        for (ti, &pi) in t.iter_mut().zip(p) {
            *ti = tau * pi + one_m_tau * *ti;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tensor::ThreadPool;

    #[test]
    fn adam_matches_hand_computed_pytorch_steps() {
        // torch.optim.Adam([p], lr=0.1, eps=1e-8) on p=1.0 with grads 0.5 then -1.0 gives
        // 0.9 then 0.8544... (hand-derived from the formula, below).
        let cfg = AdamConfig::new(0.1, 1e-8);
        let (mut p, mut m, mut v) = (vec![1.0f64], vec![0.0], vec![0.0]);
        adam_step(Par::Seq, &cfg, 1, 0.0, AdamState { params: &mut p, grads: &[0.5], m: &mut m, v: &mut v, target: None });
        assert!((p[0] - 0.9).abs() < 1e-7, "{}", p[0]);
        let p1 = p[0];
        adam_step(Par::Seq, &cfg, 2, 0.0, AdamState { params: &mut p, grads: &[-1.0], m: &mut m, v: &mut v, target: None });
        let g2 = -1.0;
        let (m2, v2) = (0.9 * 0.05 + 0.1 * g2, 0.999 * 0.00025 + 0.001 * g2 * g2);
        let want = p1 - 0.1 / (1.0 - 0.81) * m2 / (f64::sqrt(v2) / (1.0f64 - 0.998001).sqrt() + 1e-8);
        assert!((p[0] - want).abs() < 1e-12 && (m[0] - m2).abs() < 1e-14 && (v[0] - v2).abs() < 1e-14);
    }

    #[test]
    fn clip_coefficient_scales_only_norms_above_the_limit() {
        // g = (3, 4): norm 5; clipped to 2.5 it becomes (1.5, 2), of norm 2.5.
        assert_eq!(clip_coefficient(5.0, 2.5), 0.5);
        assert_eq!([3.0, 4.0].map(|g| g * clip_coefficient(5.0, 2.5)), [1.5, 2.0]);
        assert_eq!(clip_coefficient(5.0, 1.0), 0.2);
        assert_eq!(clip_coefficient(5.0, 5.0), 1.0);
        assert_eq!(clip_coefficient(0.0, 1.0), 1.0);
        assert_eq!(clip_coefficient(f64::NAN, 1.0), 1.0);
    }

    #[test]
    fn soft_update_tau_one_copies_zero_keeps_else_formula() {
        let pool = ThreadPool::new(2).unwrap();
        let online: Vec<f32> = (0..10_000).map(|i| i as f32 * 0.5).collect();
        let orig: Vec<f32> = (0..10_000).map(|i| -(i as f32)).collect();
        let mut t = orig.clone();
        soft_update(Par::Pool(&pool), 0.0, &online, &mut t);
        assert_eq!(t, orig);
        soft_update(Par::Pool(&pool), 0.25, &online, &mut t);
        for i in 0..t.len() {
            assert_eq!(t[i], 0.25 * online[i] + 0.75 * orig[i]);
        }
        soft_update(Par::Pool(&pool), 1.0, &online, &mut t);
        assert_eq!(t, online);
    }
}
