//! Fully connected layers: `Linear` and factorised-Gaussian `NoisyLinear`, forward and backward.
//!
//! Weights are `[out, in]` (PyTorch). The noisy weight `W = μ + σ ⊙ (ε_out ε_inᵀ)` is never
//! formed: `y = μx + ε_out ⊙ (σ (ε_in ⊙ x)) + μ_b + σ_b ⊙ ε_out`, and in the backward pass
//! `∂L/∂σ = ∂L/∂μ ⊙ ε_out ε_inᵀ`, so each step reads μ and σ twice and writes each gradient
//! once, instead of building a 12288×512 noisy matrix for every forward (Fortunato et al. 2018,
//! eq. 10–11, factorised noise f(x) = sgn(x)√|x|).

use crate::tensor::alloc::typed_scratch;
use crate::tensor::conv::column_sums;
use crate::tensor::gemm::{gemm_raw, gemm_raw_packed_b, gemm_sink, pack_b_full_par, packed_b_len, COut, Epilogue, MR, NC};
use crate::tensor::{gemm, MatMut, MatRef, Par, Real, SharedMut};

/// The shape of a dense layer's pass: `x [batch, inp] -> y [batch, out]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DenseShape {
    /// Input features.
    pub inp: usize,
    /// Output features.
    pub out: usize,
    /// Samples.
    pub batch: usize,
}

/// Parameters of a dense layer, borrowed from a flat buffer.
#[derive(Clone, Copy, Debug)]
pub struct DenseParams<'a, T> {
    /// `[out, in]` weight (μ for noisy layers).
    pub w: &'a [T],
    /// `[out]` bias (μ for noisy layers).
    pub b: &'a [T],
    /// Noisy layers' tensors; `None` = plain or μ only.
    pub noise: Option<NoisyParams<'a, T>>,
}

/// A noisy layer's σ tensors and the noise they scale.
#[derive(Clone, Copy, Debug)]
pub struct NoisyParams<'a, T> {
    /// `[out, in]`.
    pub sigma_w: &'a [T],
    /// `[out]`.
    pub sigma_b: &'a [T],
    /// `[in]`: the input side of the factorised noise.
    pub eps_in: &'a [T],
    /// `[out]`: the output side.
    pub eps_out: &'a [T],
}

/// Scratch of a noisy layer's forward (plain layers do not touch it).
#[derive(Debug)]
pub struct NoisyScratch<'a, T> {
    /// `[B, in]`: `x ⊙ ε_in`.
    pub x_eps_in: &'a mut [T],
    /// `[B, out]`: `(x ⊙ ε_in)·σ_wᵀ`.
    pub sigma_x: &'a mut [T],
}

/// The input gradient a backward computes, and the scratch its noisy part needs.
#[derive(Debug)]
pub struct InputGrad<'a, T> {
    /// `dx [B, in]`: overwritten, or added to when `accumulate`.
    pub dx: &'a mut [T],
    /// Add to what `dx` holds.
    pub accumulate: bool,
    /// `[B, out]` scratch (noisy layers): `dy ⊙ ε_out`.
    pub dy_eps_out: &'a mut [T],
    /// `[B, in]` scratch (noisy layers): `(dy ⊙ ε_out)·σ_w`, the σ part of `dx` before `⊙ ε_in`.
    pub sigma_dx: &'a mut [T],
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
/// One parallel region over output features (plus those packing the input, and one for
/// `x ⊙ ε_in` when noisy).
pub fn dense_forward<T: Real>(par: Par, shape: &DenseShape, x: &[T], p: DenseParams<T>, relu: bool, y: &mut [T], scratch: NoisyScratch<T>) {
    let DenseShape { inp, out, batch } = *shape;
    let x = &x[..batch * inp];
    assert!(y.len() >= batch * out && p.w.len() >= out * inp && p.b.len() >= out, "dense forward: buffers too short");
    let yp = SharedMut::new(&mut y[..batch * out]);
    // yᵀ[out, B] = W[out, in] · xᵀ[in, B]; rows of yᵀ (features) split across threads.
    match p.noise {
        None => with_inputs(par, inp, batch, [x], |[xt]| {
            let ep = Epilogue { row_bias: Some(p.b), col_bias: None, relu };
            par.for_ranges(out, MR, &|r| unsafe {
                // SAFETY: each thread writes the features in `r` only.
                xt.product(r, shape, p.w, yp.ptr(), ep)
            });
        }),
        Some(NoisyParams { sigma_w: sw, sigma_b: sb, eps_in: ein, eps_out: eout }) => {
            let NoisyScratch { x_eps_in, sigma_x } = scratch;
            assert!(x_eps_in.len() >= batch * inp && sigma_x.len() >= batch * out, "dense forward: scratch too short");
            let xp = SharedMut::new(&mut x_eps_in[..batch * inp]);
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
            let x_eps_in = &x_eps_in[..batch * inp];
            let tp = SharedMut::new(&mut sigma_x[..batch * out]);
            with_inputs(par, inp, batch, [x, x_eps_in], |[xt, xet]| {
                par.for_ranges(out, MR, &|r| unsafe {
                    // SAFETY: each thread reads and writes the features in `r` only.
                    xt.product(r.clone(), shape, p.w, yp.ptr(), Epilogue::none());
                    xet.product(r.clone(), shape, sw, tp.ptr(), Epilogue::none());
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
            });
        }
    }
}

/// A dense layer's input as the kernel's B: `xᵀ` packed (batch > 2), or the plain view for
/// batch 1–2 (acting), where the product runs as dot products of the weight rows with x.
#[derive(Clone, Copy)]
enum Input<'a, T> {
    Packed(&'a [T]),
    View(MatRef<'a, T>),
}

impl<T: Real> Input<'_, T> {
    /// Features `r` of `yᵀ = W·xᵀ` (then `ep`), stored at `y[b·out + o]`.
    ///
    /// # Safety
    /// As [`gemm_raw`]: no other thread writes features `r` of `y`.
    unsafe fn product(self, r: std::ops::Range<usize>, shape: &DenseShape, w: &[T], y: *mut T, ep: Epilogue<T>) {
        let DenseShape { inp, out, batch } = *shape;
        let yt = COut { ptr: y, rs: 1, cs: out, accumulate: false, ep };
        match self {
            Input::Packed(xt) => gemm_raw_packed_b(r, batch, inp, MatRef::rows(w, inp), xt, &yt),
            Input::View(xv) => gemm_raw(r, 0..batch, inp, MatRef::rows(w, inp), xv, &yt),
        }
    }
}

/// Runs `f` with the `[batch, inp]` inputs `xs` as kernel inputs: for a batch of more than two,
/// each `xᵀ` is packed once, both threads sharing the packing, instead of once by each thread.
fn with_inputs<T: Real, const N: usize>(par: Par, inp: usize, batch: usize, xs: [&[T]; N], f: impl FnOnce([Input<T>; N])) {
    if batch <= 2 {
        return f(xs.map(|x| Input::View(MatRef::trans(x, inp))));
    }
    XPACK.with(|cell| {
        let mut buf = cell.borrow_mut();
        let len = packed_b_len(inp, batch);
        let packed = typed_scratch::<T>(&mut buf, N * len);
        for (x, dst) in xs.iter().zip(packed.chunks_exact_mut(len)) {
            pack_b_full_par(par, MatRef::trans(x, inp), inp, batch, dst);
        }
        let packed = &*packed;
        f(std::array::from_fn(|i| Input::Packed(&packed[i * len..(i + 1) * len])))
    })
}

thread_local! {
    /// Packed `xᵀ` (and `(x ⊙ ε_in)ᵀ`) of the forward running on this thread.
    static XPACK: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Backward of [`dense_forward`] on input `x` from `dy [B, out]`: the parameter gradients,
/// and the input gradient if asked.
pub fn dense_backward<T: Real>(
    par: Par,
    shape: &DenseShape,
    x: &[T],
    dy: &[T],
    p: DenseParams<T>,
    g: DenseGrads<T>,
    dx: Option<InputGrad<T>>,
) {
    let (sigma_w, sigma_b) = match g.sigma {
        Some((w, b)) => (Some(w), Some(b)),
        None => (None, None),
    };
    dense_backward_input(par, shape, dy, p, g.b, sigma_b, dx);
    let noise = p.noise.map(|n| (n.eps_in, n.eps_out));
    dense_weight_grads(par, shape, x, dy, noise, WeightGrads::Buffers { w: g.w, sigma: sigma_w });
}

/// The part of [`dense_backward`] that needs the weights: the bias gradients (`db`, and
/// `dsb = ∂σ_b` for noisy layers, zero when the forward ran on μ only) and the input gradient
/// if asked.
pub fn dense_backward_input<T: Real>(
    par: Par,
    shape: &DenseShape,
    dy: &[T],
    p: DenseParams<T>,
    db: &mut [T],
    dsb: Option<&mut [T]>,
    dx: Option<InputGrad<T>>,
) {
    let DenseShape { inp, out, batch } = *shape;
    let dy = &dy[..batch * out];
    column_sums(par, dy, out, db);
    if let Some(dsb) = dsb {
        match p.noise {
            // ∂σ_b = ∂μ_b ⊙ ε_out
            Some(NoisyParams { eps_out: eout, .. }) => {
                for o in 0..out {
                    dsb[o] = db[o] * eout[o];
                }
            }
            None => dsb.fill(T::ZERO),
        }
    }
    if let Some(InputGrad { dx, accumulate, dy_eps_out, sigma_dx }) = dx {
        let dx = &mut dx[..batch * inp];
        // dx[B, in] = dy[B, out] · W[out, in]: W is read row by row.
        gemm(par, batch, inp, out, MatRef::rows(dy, out), MatRef::rows(p.w, inp), MatMut::rows(dx, inp), accumulate);
        if let Some(NoisyParams { sigma_w: sw, eps_in: ein, eps_out: eout, .. }) = p.noise {
            let dy_eps_out = &mut dy_eps_out[..batch * out];
            for (dr, yr) in dy_eps_out.chunks_exact_mut(out).zip(dy.chunks_exact(out)) {
                for o in 0..out {
                    dr[o] = yr[o] * eout[o];
                }
            }
            let sigma_dx = &mut sigma_dx[..batch * inp];
            gemm(par, batch, inp, out, MatRef::rows(dy_eps_out, out), MatRef::rows(sw, inp), MatMut::rows(sigma_dx, inp), false);
            for (dr, tr) in dx.chunks_exact_mut(inp).zip(sigma_dx.chunks_exact(inp)) {
                for i in 0..inp {
                    dr[i] += ein[i] * tr[i];
                }
            }
        }
    }
}

/// Receives runs of one row of a weight gradient: `(tensor, row, first column, values)`.
pub type RowSink<'a, T> = &'a (dyn Fn(usize, usize, usize, &[T]) + Sync);

/// Where [`dense_weight_grads`] puts `∂W` (μ for noisy layers) and `∂σ_w`.
pub enum WeightGrads<'a, T> {
    /// Overwrites `[out, in]` buffers; `sigma` (noisy layers) is zeroed when there is no noise.
    Buffers {
        /// `∂W`.
        w: &'a mut [T],
        /// `∂σ_w`.
        sigma: Option<&'a mut [T]>,
    },
    /// Hands over each gradient once, a run of one row at a time: `sink(tensor, o, i0, g)` with
    /// `g = ∂[o, i0..i0 + g.len()]` of W (`tensor = 0`) or of σ_w (`tensor = 1`, when `sigma`).
    /// The weights are not read, so the sink may update them (Adam while the tile is in cache).
    Sink {
        /// The layer has σ_w (zero gradients when there is no noise).
        sigma: bool,
        /// The receiver, called from the pool's threads.
        sink: RowSink<'a, T>,
    },
}

/// The weight gradients of a dense layer: `∂W = dyᵀ·x`, and for noisy layers
/// `∂σ_w = ∂W ⊙ ε_out ε_inᵀ` (`noise = (ε_in, ε_out)`).
pub fn dense_weight_grads<T: Real>(par: Par, shape: &DenseShape, x: &[T], dy: &[T], noise: Option<(&[T], &[T])>, g: WeightGrads<T>) {
    let DenseShape { inp, out, batch } = *shape;
    let (x, dy) = (&x[..batch * inp], &dy[..batch * out]);
    let (a, b) = (MatRef::trans(dy, out), MatRef::rows(x, inp));
    match g {
        WeightGrads::Buffers { w, sigma } => {
            // dW[out, in] = dyᵀ[out, B] · x[B, in]
            gemm(par, out, inp, batch, a, b, MatMut::rows(w, inp), false);
            match (noise, sigma) {
                (Some((ein, eout)), Some(gsw)) => {
                    let src = &*w;
                    let dst = SharedMut::new(gsw);
                    par.for_ranges(out, 8, &|rows| {
                        // SAFETY: disjoint row ranges.
                        let d = unsafe { dst.slice(rows.start * inp..rows.end * inp) };
                        for (k, o) in rows.clone().enumerate() {
                            sigma_row(&src[o * inp..(o + 1) * inp], eout[o], ein, &mut d[k * inp..(k + 1) * inp]);
                        }
                    });
                }
                (None, Some(gsw)) => gsw.fill(T::ZERO),
                _ => {}
            }
        }
        WeightGrads::Sink { sigma, sink } => gemm_sink(par, out, inp, batch, a, b, &|o0, i0, rows, cols, data, ld| {
            let mut row_sigma = [T::ZERO; NC];
            for r in 0..rows {
                let (o, row) = (o0 + r, &data[r * ld..r * ld + cols]);
                sink(0, o, i0, row);
                if sigma {
                    let d = &mut row_sigma[..cols];
                    if let Some((ein, eout)) = noise {
                        sigma_row(row, eout[o], &ein[i0..i0 + cols], d);
                    }
                    sink(1, o, i0, d);
                }
            }
        }),
    }
}

/// `∂σ_w[o, ·] = ∂W[o, ·] · ε_out[o] · ε_in[·]`.
#[inline(always)]
fn sigma_row<T: Real>(dw: &[T], eout: T, ein: &[T], out: &mut [T]) {
    for ((d, &g), &ei) in out.iter_mut().zip(dw).zip(ein) {
        *d = g * eout * ei;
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
        let shape = DenseShape { inp, out, batch };
        // [x, w, b, sw, sb] as the layer's parameters, with the noise if noisy.
        fn params<'a>(pt: &'a [Vec<f64>], eps: Option<(&'a [f64], &'a [f64])>) -> DenseParams<'a, f64> {
            let noise = eps.map(|(eps_in, eps_out)| NoisyParams { sigma_w: &pt[3], sigma_b: &pt[4], eps_in, eps_out });
            DenseParams { w: &pt[1], b: &pt[2], noise }
        }
        let eps = noisy.then_some((&ein[..], &eout[..]));
        let forward = |pt: &[Vec<f64>]| {
            let (mut y, mut x_eps_in, mut sigma_x) = (vec![0.0; batch * out], vec![0.0; batch * inp], vec![0.0; batch * out]);
            let scratch = NoisyScratch { x_eps_in: &mut x_eps_in, sigma_x: &mut sigma_x };
            dense_forward(Par::Seq, &shape, &pt[0], params(pt, eps), false, &mut y, scratch);
            y
        };
        let f = |th: &[f64]| forward(&split(th)).iter().zip(&up).map(|(a, b)| a * b).sum::<f64>();
        let pt = split(&theta);
        let (mut dx, mut dw, mut db, mut dsw, mut dsb) =
            (vec![7.0; x.len()], vec![0.0; w.len()], vec![0.0; b.len()], vec![9.0; sw.len()], vec![9.0; sb.len()]);
        let (mut dy_eps_out, mut sigma_dx) = (vec![0.0; batch * out], vec![0.0; batch * inp]);
        let g = DenseGrads { w: &mut dw, b: &mut db, sigma: Some((&mut dsw, &mut dsb)) };
        let dxg = InputGrad { dx: &mut dx, accumulate: false, dy_eps_out: &mut dy_eps_out, sigma_dx: &mut sigma_dx };
        dense_backward(Par::Seq, &shape, &pt[0], &up, params(&pt, eps), g, Some(dxg));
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
