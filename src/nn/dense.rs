//! Fully connected layers: `Linear` and factorised-Gaussian `NoisyLinear`, forward and backward.
//!
//! Weights are `[out, in]` (PyTorch). The noisy weight `W = μ + σ ⊙ (ε_out ε_inᵀ)` is never
//! formed: `y = μx + ε_out ⊙ (σ (ε_in ⊙ x)) + μ_b + σ_b ⊙ ε_out`, and in the backward pass
//! `∂L/∂σ = ∂L/∂μ ⊙ ε_out ε_inᵀ`, so each step reads μ and σ twice and writes each gradient
//! once, instead of building a 12288×512 noisy matrix for every forward (Fortunato et al. 2018,
//! eq. 10–11, factorised noise f(x) = sgn(x)√|x|).

use crate::tensor::conv::column_sums;
use crate::tensor::gemm::{gemm_raw, Epilogue, MR};
use crate::tensor::{gemm, MatMut, MatRef, Par, Real, SharedMut};

/// Parameters of a dense layer, borrowed from a flat buffer.
#[derive(Clone, Copy, Debug)]
pub struct DenseParams<'a, T> {
    /// `[out, in]` weight (μ for noisy layers).
    pub w: &'a [T],
    /// `[out]` bias (μ for noisy layers).
    pub b: &'a [T],
    /// Noisy layers: `(σ_w [out, in], σ_b [out], ε_in [in], ε_out [out])`; `None` = plain or μ only.
    pub noise: Option<(&'a [T], &'a [T], &'a [T], &'a [T])>,
}

/// Gradients of a dense layer (all overwritten).
#[derive(Debug)]
pub struct DenseGrads<'a, T> {
    /// `[out, in]`.
    pub w: &'a mut [T],
    /// `[out]`.
    pub b: &'a mut [T],
    /// Noisy layers: `(∂σ_w, ∂σ_b)`; zeroed when the forward ran on μ only.
    pub sigma: Option<(&'a mut [T], &'a mut [T])>,
}

/// `y[B, out] = x[B, in]·Wᵀ + b` (then ReLU if `relu`), with noise if `p.noise` is set.
///
/// One parallel region over output features (plus one for `xe` when noisy). `xe [B, in]` and
/// `t [B, out]` are scratch (noisy only); `xe` is kept for the backward.
#[allow(clippy::too_many_arguments)]
pub fn dense_forward<T: Real>(
    par: Par,
    inp: usize,
    out: usize,
    batch: usize,
    x: &[T],
    p: DenseParams<T>,
    relu: bool,
    y: &mut [T],
    xe: &mut [T],
    t: &mut [T],
) {
    let x = &x[..batch * inp];
    assert!(y.len() >= batch * out && p.w.len() >= out * inp && p.b.len() >= out, "dense forward: buffers too short");
    let yp = SharedMut::new(&mut y[..batch * out]);
    match p.noise {
        None => {
            let ep = Epilogue { row_bias: Some(p.b), col_bias: None, relu };
            // yᵀ[out, B] = W[out, in] · xᵀ[in, B]; rows of yᵀ (features) split across threads.
            par.for_ranges(out, MR, &|r| unsafe {
                // SAFETY: each thread writes the features in `r` only.
                gemm_raw(r, 0..batch, inp, MatRef::rows(p.w, inp), MatRef::trans(x, inp), yp.ptr(), 1, out, false, ep)
            });
        }
        Some((sw, sb, ein, eout)) => {
            assert!(xe.len() >= batch * inp && t.len() >= batch * out, "dense forward: scratch too short");
            let xp = SharedMut::new(&mut xe[..batch * inp]);
            let small = if batch * inp < 1 << 16 { Par::Seq } else { par };
            small.for_ranges(batch, 1, &|r| {
                // SAFETY: disjoint sample rows.
                let rows = unsafe { xp.slice(r.start * inp..r.end * inp) };
                for (row_e, row) in rows.chunks_exact_mut(inp).zip(x[r.start * inp..r.end * inp].chunks_exact(inp)) {
                    for ((d, &v), &e) in row_e.iter_mut().zip(row).zip(ein) {
                        *d = v * e;
                    }
                }
            });
            let xe = &xe[..batch * inp];
            let tp = SharedMut::new(&mut t[..batch * out]);
            par.for_ranges(out, MR, &|r| unsafe {
                // SAFETY: each thread reads and writes the features in `r` only.
                let none = Epilogue::none();
                gemm_raw(r.clone(), 0..batch, inp, MatRef::rows(p.w, inp), MatRef::trans(x, inp), yp.ptr(), 1, out, false, none);
                gemm_raw(r.clone(), 0..batch, inp, MatRef::rows(sw, inp), MatRef::trans(xe, inp), tp.ptr(), 1, out, false, none);
                for b in 0..batch {
                    for o in r.clone() {
                        let yo = yp.ptr().add(b * out + o);
                        let mut v = *yo + eout[o] * *tp.ptr().add(b * out + o) + p.b[o] + sb[o] * eout[o];
                        if relu && v < T::ZERO {
                            v = T::ZERO;
                        }
                        *yo = v;
                    }
                }
            });
        }
    }
}

/// Backward of [`dense_forward`]: parameter gradients, and `dx` if given (overwritten, or
/// added to when `accumulate_dx`). `dye [B, out]`, `t2 [B, in]` are scratch (noisy only).
#[allow(clippy::too_many_arguments)]
pub fn dense_backward<T: Real>(
    par: Par,
    inp: usize,
    out: usize,
    batch: usize,
    x: &[T],
    xe: &[T],
    dy: &[T],
    p: DenseParams<T>,
    g: DenseGrads<T>,
    dx: Option<&mut [T]>,
    accumulate_dx: bool,
    dye: &mut [T],
    t2: &mut [T],
) {
    let (x, dy) = (&x[..batch * inp], &dy[..batch * out]);
    // dW[out, in] = dyᵀ[out, B] · x[B, in]
    gemm(par, out, inp, batch, MatRef::trans(dy, out), MatRef::rows(x, inp), MatMut::rows(g.w, inp), false);
    column_sums(par, dy, out, g.b);
    match (p.noise, g.sigma) {
        (Some((_, _, ein, eout)), Some((gsw, gsb))) => {
            // ∂σ_w = ∂μ_w ⊙ ε_out ε_inᵀ, ∂σ_b = ∂μ_b ⊙ ε_out
            let src = &*g.w;
            let dst = SharedMut::new(gsw);
            par.for_ranges(out, 8, &|rows| {
                // SAFETY: disjoint row ranges.
                let d = unsafe { dst.slice(rows.start * inp..rows.end * inp) };
                for (k, o) in rows.clone().enumerate() {
                    let e = eout[o];
                    let (dr, sr) = (&mut d[k * inp..(k + 1) * inp], &src[o * inp..(o + 1) * inp]);
                    for ((dv, &sv), &ei) in dr.iter_mut().zip(sr).zip(ein) {
                        *dv = sv * e * ei;
                    }
                }
            });
            for o in 0..out {
                gsb[o] = g.b[o] * eout[o];
            }
        }
        (None, Some((gsw, gsb))) => {
            gsw.fill(T::ZERO);
            gsb.fill(T::ZERO);
        }
        _ => {}
    }
    let _ = xe;
    if let Some(dx) = dx {
        let dx = &mut dx[..batch * inp];
        // dx[B, in] = dy[B, out] · W[out, in]: W is read row by row.
        gemm(par, batch, inp, out, MatRef::rows(dy, out), MatRef::rows(p.w, inp), MatMut::rows(dx, inp), accumulate_dx);
        if let Some((sw, _, ein, eout)) = p.noise {
            let dye = &mut dye[..batch * out];
            for (dr, yr) in dye.chunks_exact_mut(out).zip(dy.chunks_exact(out)) {
                for o in 0..out {
                    dr[o] = yr[o] * eout[o];
                }
            }
            let t2 = &mut t2[..batch * inp];
            gemm(par, batch, inp, out, MatRef::rows(dye, out), MatRef::rows(sw, inp), MatMut::rows(t2, inp), false);
            for (dr, tr) in dx.chunks_exact_mut(inp).zip(t2.chunks_exact(inp)) {
                for i in 0..inp {
                    dr[i] += ein[i] * tr[i];
                }
            }
        }
    }
}

/// ReLU in place.
pub fn relu<T: Real>(x: &mut [T]) {
    for v in x {
        if *v < T::ZERO {
            *v = T::ZERO;
        }
    }
}

/// ReLU backward in place: `dy[i] = 0` where the ReLU output `y[i]` is 0.
pub fn relu_backward<T: Real>(y: &[T], dy: &mut [T]) {
    for (d, &v) in dy.iter_mut().zip(y) {
        if v <= T::ZERO {
            *d = T::ZERO;
        }
    }
}

/// Factorised noise scaling f(x) = sgn(x)·√|x|.
pub fn scale_noise(x: f32) -> f32 {
    x.signum() * x.abs().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tensor::gradcheck::{check, lcg_vec};

    fn run(noisy: bool) {
        let (inp, out, batch) = (7, 5, 3);
        let x = lcg_vec(batch * inp, 1, 1.0);
        let w = lcg_vec(out * inp, 2, 0.5);
        let b = lcg_vec(out, 3, 0.5);
        let sw = lcg_vec(out * inp, 4, 0.3);
        let sb = lcg_vec(out, 5, 0.3);
        let ein = lcg_vec(inp, 6, 1.0);
        let eout = lcg_vec(out, 7, 1.0);
        let up = lcg_vec(batch * out, 8, 1.0); // upstream gradient: L = Σ up ⊙ y
        // Flat parameter vector for the check: [x, w, b, sw, sb]
        let mut theta: Vec<f64> = [&x[..], &w, &b, &sw, &sb].concat();
        let n = [x.len(), w.len(), b.len(), sw.len(), sb.len()];
        let split = |th: &[f64]| {
            let mut o = 0;
            let mut parts = Vec::new();
            for len in n {
                parts.push(th[o..o + len].to_vec());
                o += len;
            }
            parts
        };
        let f = |th: &[f64]| {
            let pt = split(th);
            let noise = noisy.then_some((&pt[3][..], &pt[4][..], &ein[..], &eout[..]));
            let p = DenseParams { w: &pt[1], b: &pt[2], noise };
            let (mut y, mut xe, mut t) = (vec![0.0; batch * out], vec![0.0; batch * inp], vec![0.0; batch * out]);
            dense_forward(Par::Seq, inp, out, batch, &pt[0], p, false, &mut y, &mut xe, &mut t);
            y.iter().zip(&up).map(|(a, b)| a * b).sum::<f64>()
        };
        let pt = split(&theta);
        let noise = noisy.then_some((&pt[3][..], &pt[4][..], &ein[..], &eout[..]));
        let p = DenseParams { w: &pt[1], b: &pt[2], noise };
        let (mut y, mut xe, mut t) = (vec![0.0; batch * out], vec![0.0; batch * inp], vec![0.0; batch * out]);
        dense_forward(Par::Seq, inp, out, batch, &pt[0], p, false, &mut y, &mut xe, &mut t);
        let (mut dx, mut dw, mut db, mut dsw, mut dsb) =
            (vec![7.0; x.len()], vec![0.0; w.len()], vec![0.0; b.len()], vec![9.0; sw.len()], vec![9.0; sb.len()]);
        let (mut dye, mut t2) = (vec![0.0; batch * out], vec![0.0; batch * inp]);
        let g = DenseGrads { w: &mut dw, b: &mut db, sigma: Some((&mut dsw, &mut dsb)) };
        dense_backward(Par::Seq, inp, out, batch, &pt[0], &xe, &up, p, g, Some(&mut dx), false, &mut dye, &mut t2);
        let analytic: Vec<f64> = [&dx[..], &dw, &db, &dsw, &dsb].concat();
        check("dense", &mut theta, &analytic, f);
    }

    #[test]
    fn linear_gradients_match_central_differences() {
        run(false);
    }

    #[test]
    fn noisy_linear_gradients_match_central_differences() {
        run(true);
    }
}
