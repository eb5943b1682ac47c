//! 2-D convolution (no padding) as im2row + GEMM, forward and backward.
//!
//! Activations between convolutions are kept channels-last (`[B, H, W, C]`): then the im2row
//! matrix `[B·P, K]` (P output positions, K = kernel window) has contiguous rows that the GEMM
//! reads in place, and the product `[B·P, Cout]` *is* the next NHWC activation, with no
//! transpose. The network input arrives NCHW (PyTorch's layout); its window is read in
//! `(c, ky, kx)` order, which is exactly the OIHW weight's row, so conv1 needs no weight
//! permutation. Weights are always stored OIHW, as in PyTorch.

use super::gemm::{gemm, MatMut, MatRef};
use super::pool::{Par, SharedMut};
use super::real::Real;

/// Memory layout of a convolution's input.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// `[B, C, H, W]` (the network input).
    Nchw,
    /// `[B, H, W, C]` (activations between convolutions).
    Nhwc,
}

/// Geometry of a square-kernel, unpadded convolution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConvShape {
    /// Input channels.
    pub cin: usize,
    /// Output channels.
    pub cout: usize,
    /// Kernel size (square).
    pub k: usize,
    /// Stride.
    pub stride: usize,
    /// Input height.
    pub h: usize,
    /// Input width.
    pub w: usize,
}

impl ConvShape {
    /// Output height `(h − k)/stride + 1`.
    pub fn oh(&self) -> usize {
        (self.h - self.k) / self.stride + 1
    }
    /// Output width.
    pub fn ow(&self) -> usize {
        (self.w - self.k) / self.stride + 1
    }
    /// Output positions per sample.
    pub fn positions(&self) -> usize {
        self.oh() * self.ow()
    }
    /// Window length `cin·k·k` (the GEMM depth).
    pub fn window(&self) -> usize {
        self.cin * self.k * self.k
    }
    /// Input elements per sample.
    pub fn in_len(&self) -> usize {
        self.cin * self.h * self.w
    }
    /// Output elements per sample.
    pub fn out_len(&self) -> usize {
        self.cout * self.positions()
    }
    /// Multiply-adds ×2 of the forward pass per sample.
    pub fn flops(&self) -> usize {
        2 * self.cout * self.window() * self.positions()
    }
}

/// Builds the im2row matrix `rows[B·P, K]` of `src` (`batch` samples).
///
/// Window order: `(c, ky, kx)` for NCHW input, `(ky, kx, c)` for NHWC.
pub fn im2row<T: Real>(par: Par, s: &ConvShape, layout: Layout, src: &[T], batch: usize, rows: &mut [T]) {
    let (p, kdim) = (s.positions(), s.window());
    assert!(src.len() >= batch * s.in_len() && rows.len() >= batch * p * kdim, "im2row: buffers too short");
    let out = SharedMut::new(rows);
    par.for_ranges(batch, 1, &|bs| {
        for b in bs {
            // SAFETY: each sample's rows are written by one thread only.
            let dst = unsafe { out.slice(b * p * kdim..(b + 1) * p * kdim) };
            let x = &src[b * s.in_len()..(b + 1) * s.in_len()];
            let (ow, k, st) = (s.ow(), s.k, s.stride);
            for oy in 0..s.oh() {
                for ox in 0..ow {
                    let row = &mut dst[(oy * ow + ox) * kdim..(oy * ow + ox + 1) * kdim];
                    match layout {
                        Layout::Nchw => {
                            for c in 0..s.cin {
                                for ky in 0..k {
                                    let from = c * s.h * s.w + (oy * st + ky) * s.w + ox * st;
                                    row[(c * k + ky) * k..(c * k + ky + 1) * k].copy_from_slice(&x[from..from + k]);
                                }
                            }
                        }
                        Layout::Nhwc => {
                            for ky in 0..k {
                                let from = ((oy * st + ky) * s.w + ox * st) * s.cin;
                                let n = k * s.cin;
                                row[ky * n..(ky + 1) * n].copy_from_slice(&x[from..from + n]);
                            }
                        }
                    }
                }
            }
        }
    });
}

/// The adjoint of [`im2row`] for NHWC input: `dx = Σ` of window gradients (overwrites `dx`).
pub fn row2im<T: Real>(par: Par, s: &ConvShape, drows: &[T], batch: usize, dx: &mut [T]) {
    let (p, kdim) = (s.positions(), s.window());
    assert!(dx.len() >= batch * s.in_len() && drows.len() >= batch * p * kdim, "row2im: buffers too short");
    let out = SharedMut::new(dx);
    par.for_ranges(batch, 1, &|bs| {
        for b in bs {
            // SAFETY: each sample's input gradient is written by one thread only.
            let x = unsafe { out.slice(b * s.in_len()..(b + 1) * s.in_len()) };
            x.fill(T::ZERO);
            let src = &drows[b * p * kdim..(b + 1) * p * kdim];
            let (ow, k, st) = (s.ow(), s.k, s.stride);
            for oy in 0..s.oh() {
                for ox in 0..ow {
                    let row = &src[(oy * ow + ox) * kdim..(oy * ow + ox + 1) * kdim];
                    for ky in 0..k {
                        let to = ((oy * st + ky) * s.w + ox * st) * s.cin;
                        let n = k * s.cin;
                        for (d, &g) in x[to..to + n].iter_mut().zip(&row[ky * n..(ky + 1) * n]) {
                            *d += g;
                        }
                    }
                }
            }
        }
    });
}

/// OIHW weight `[cout, cin, k, k]` -> `[cout, k, k, cin]` (the NHWC window order).
pub fn weight_to_ohwi<T: Real>(s: &ConvShape, w: &[T], out: &mut [T]) {
    let k2 = s.k * s.k;
    for o in 0..s.cout {
        for c in 0..s.cin {
            for q in 0..k2 {
                out[(o * k2 + q) * s.cin + c] = w[(o * s.cin + c) * k2 + q];
            }
        }
    }
}

/// `[cout, k, k, cin]` -> OIHW (the adjoint of [`weight_to_ohwi`]).
pub fn weight_from_ohwi<T: Real>(s: &ConvShape, w: &[T], out: &mut [T]) {
    let k2 = s.k * s.k;
    for o in 0..s.cout {
        for c in 0..s.cin {
            for q in 0..k2 {
                out[(o * s.cin + c) * k2 + q] = w[(o * k2 + q) * s.cin + c];
            }
        }
    }
}

/// Forward: `y[B·P, cout] = rows · Wᵀ + b` (NHWC output), from a prepared im2row matrix.
///
/// `w` is the weight in the window order of `rows`: OIHW for NCHW input, OHWI for NHWC.
pub fn conv_forward<T: Real>(par: Par, s: &ConvShape, rows: &[T], w: &[T], bias: &[T], batch: usize, y: &mut [T]) {
    let (m, kdim, co) = (batch * s.positions(), s.window(), s.cout);
    gemm(par, m, co, kdim, MatRef::rows(rows, kdim), MatRef::trans(w, kdim), MatMut::rows(y, co), false);
    add_bias_rows(par, &mut y[..m * co], bias);
}

/// Adds `bias[j]` to column `j` of a row-major `[rows, bias.len()]` matrix.
pub fn add_bias_rows<T: Real>(par: Par, y: &mut [T], bias: &[T]) {
    let n = bias.len();
    let rows = y.len() / n;
    let out = SharedMut::new(y);
    par.for_ranges(rows, 64, &|r| {
        // SAFETY: disjoint row ranges.
        let part = unsafe { out.slice(r.start * n..r.end * n) };
        for row in part.chunks_exact_mut(n) {
            for (v, &b) in row.iter_mut().zip(bias) {
                *v += b;
            }
        }
    });
}

/// Backward of [`conv_forward`]: weight gradient `dw` (window order of `rows`, overwritten),
/// bias gradient `db` (overwritten) and, if asked, the im2row gradient `drows = dy · W`.
#[allow(clippy::too_many_arguments)]
pub fn conv_backward<T: Real>(
    par: Par,
    s: &ConvShape,
    rows: &[T],
    w: &[T],
    dy: &[T],
    batch: usize,
    dw: &mut [T],
    db: &mut [T],
    drows: Option<&mut [T]>,
) {
    let (m, kdim, co) = (batch * s.positions(), s.window(), s.cout);
    // dWᵀ[K, cout] = rowsᵀ[K, B·P] · dy[B·P, cout]; stored as dw[cout, K].
    gemm(par, kdim, co, m, MatRef::trans(rows, kdim), MatRef::rows(dy, co), MatMut::trans(dw, kdim), false);
    column_sums(par, &dy[..m * co], co, db);
    if let Some(dr) = drows {
        gemm(par, m, kdim, co, MatRef::rows(dy, co), MatRef::rows(w, kdim), MatMut::rows(dr, kdim), false);
    }
}

/// `out[j] = Σ_i x[i, j]` for a row-major `[rows, n]` matrix, in a fixed order.
pub fn column_sums<T: Real>(par: Par, x: &[T], n: usize, out: &mut [T]) {
    let rows = x.len() / n;
    let o = SharedMut::new(out);
    par.for_ranges(n, 16, &|cols| {
        // SAFETY: disjoint column ranges.
        let part = unsafe { o.slice(cols.clone()) };
        part.fill(T::ZERO);
        for r in 0..rows {
            let row = &x[r * n + cols.start..r * n + cols.end];
            for (acc, &v) in part.iter_mut().zip(row) {
                *acc += v;
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct convolution, NCHW in, NCHW out (the definition).
    fn direct(s: &ConvShape, x: &[f64], w: &[f64], b: &[f64], batch: usize) -> Vec<f64> {
        let (oh, ow) = (s.oh(), s.ow());
        let mut y = vec![0.0; batch * s.cout * oh * ow];
        for n in 0..batch {
            for o in 0..s.cout {
                for oy in 0..oh {
                    for ox in 0..ow {
                        let mut acc = b[o];
                        for c in 0..s.cin {
                            for ky in 0..s.k {
                                for kx in 0..s.k {
                                    acc += w[((o * s.cin + c) * s.k + ky) * s.k + kx]
                                        * x[((n * s.cin + c) * s.h + oy * s.stride + ky) * s.w + ox * s.stride + kx];
                                }
                            }
                        }
                        y[((n * s.cout + o) * oh + oy) * ow + ox] = acc;
                    }
                }
            }
        }
        y
    }

    #[test]
    fn forward_matches_direct_for_both_layouts() {
        let s = ConvShape { cin: 3, cout: 5, k: 3, stride: 2, h: 9, w: 11 };
        let batch = 2;
        let x: Vec<f64> = (0..batch * s.in_len()).map(|i| ((i * 37 % 101) as f64 - 50.0) / 50.0).collect();
        let w: Vec<f64> = (0..s.cout * s.window()).map(|i| ((i * 53 % 97) as f64 - 48.0) / 60.0).collect();
        let b: Vec<f64> = (0..s.cout).map(|i| i as f64 * 0.1 - 0.2).collect();
        let want = direct(&s, &x, &w, &b, batch);
        let (p, co) = (s.positions(), s.cout);
        let check = |y: &[f64]| {
            for n in 0..batch {
                for q in 0..p {
                    for o in 0..co {
                        let got = y[(n * p + q) * co + o];
                        assert!((got - want[(n * co + o) * p + q]).abs() < 1e-12);
                    }
                }
            }
        };
        let mut rows = vec![0.0; batch * p * s.window()];
        let mut y = vec![0.0; batch * p * co];
        im2row(Par::Seq, &s, Layout::Nchw, &x, batch, &mut rows);
        conv_forward(Par::Seq, &s, &rows, &w, &b, batch, &mut y);
        check(&y);
        // Same input as NHWC, weights permuted to OHWI.
        let mut xh = vec![0.0; x.len()];
        for n in 0..batch {
            for c in 0..s.cin {
                for i in 0..s.h * s.w {
                    xh[(n * s.h * s.w + i) * s.cin + c] = x[(n * s.cin + c) * s.h * s.w + i];
                }
            }
        }
        let mut wp = vec![0.0; w.len()];
        weight_to_ohwi(&s, &w, &mut wp);
        let mut back = vec![0.0; w.len()];
        weight_from_ohwi(&s, &wp, &mut back);
        assert_eq!(back, w);
        im2row(Par::Seq, &s, Layout::Nhwc, &xh, batch, &mut rows);
        conv_forward(Par::Seq, &s, &rows, &wp, &b, batch, &mut y);
        check(&y);
    }
}

#[cfg(test)]
mod grad_tests {
    use super::*;
    use crate::tensor::gradcheck::{check, lcg_vec};

    /// Gradients of `L = Σ up ⊙ conv(x)` w.r.t. input (NHWC), weight and bias.
    #[test]
    fn conv_gradients_match_central_differences() {
        let s = ConvShape { cin: 3, cout: 4, k: 3, stride: 2, h: 7, w: 8 };
        let batch = 2;
        let (p, kd) = (s.positions(), s.window());
        let x = lcg_vec(batch * s.in_len(), 1, 1.0);
        let w = lcg_vec(s.cout * kd, 2, 0.5);
        let b = lcg_vec(s.cout, 3, 0.5);
        let up = lcg_vec(batch * p * s.cout, 4, 1.0);
        let (nx, nw) = (x.len(), w.len());
        let fwd = |th: &[f64]| {
            let mut rows = vec![0.0; batch * p * kd];
            let mut y = vec![0.0; batch * p * s.cout];
            im2row(Par::Seq, &s, Layout::Nhwc, &th[..nx], batch, &mut rows);
            conv_forward(Par::Seq, &s, &rows, &th[nx..nx + nw], &th[nx + nw..], batch, &mut y);
            (rows, y)
        };
        let mut theta: Vec<f64> = [&x[..], &w, &b].concat();
        let (rows, _) = fwd(&theta);
        let (mut dw, mut db, mut dr, mut dx) =
            (vec![0.0; nw], vec![0.0; s.cout], vec![0.0; rows.len()], vec![5.0; nx]);
        conv_backward(Par::Seq, &s, &rows, &theta[nx..nx + nw], &up, batch, &mut dw, &mut db, Some(&mut dr));
        row2im(Par::Seq, &s, &dr, batch, &mut dx);
        let analytic: Vec<f64> = [&dx[..], &dw, &db].concat();
        check("conv2d", &mut theta, &analytic, |th| fwd(th).1.iter().zip(&up).map(|(a, b)| a * b).sum());
    }
}
