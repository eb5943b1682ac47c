//! 2-D convolution (no padding) as im2row + GEMM, forward and backward.
//!
//! Activations between convolutions are kept channels-last (`[B, H, W, C]`): then the im2row
//! matrix `[B·P, K]` (P output positions, K = kernel window) has contiguous rows that the GEMM
//! reads in place, and the product `[B·P, Cout]` *is* the next NHWC activation, with no
//! transpose. The network input arrives NCHW (PyTorch's layout); its window is read in
//! `(c, ky, kx)` order, which is exactly the OIHW weight's row, so conv1 needs no weight
//! permutation. Weights are always stored OIHW, as in PyTorch.

use std::cell::RefCell;

use super::alloc::typed_scratch;
use super::gemm::{
    gemm, gemm_ex, gemm_implicit_a, gemm_raw_packed_b, gemm_rows_sink, pack_b_full, packed_b_len, COut, Epilogue, MatMut, MatRef, MR,
};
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
    // SAFETY: each row range is written by one thread only.
    par.for_ranges(batch * p, 1, &|r| unsafe { im2row_range(s, layout, src, r.clone(), out.ptr().add(r.start * kdim)) });
}

/// Rows `range` (of `B·P`) of the im2row matrix, row `q` written at `dst + (q − range.start)·K`.
///
/// # Safety
/// `dst` must hold `range.len() · K` values that no other thread accesses.
unsafe fn im2row_range<T: Real>(s: &ConvShape, layout: Layout, src: &[T], range: std::ops::Range<usize>, dst: *mut T) {
    let q0 = range.start;
    let (p, kdim, ow, k, st) = (s.positions(), s.window(), s.ow(), s.k, s.stride);
    for q in range {
        let (b, pos) = (q / p, q % p);
        let (oy, ox) = (pos / ow, pos % ow);
        let x = &src[b * s.in_len()..(b + 1) * s.in_len()];
        let row = std::slice::from_raw_parts_mut(dst.add((q - q0) * kdim), kdim);
        match layout {
            Layout::Nchw => {
                for c in 0..s.cin {
                    for ky in 0..k {
                        let from = c * s.h * s.w + (oy * st + ky) * s.w + ox * st;
                        copy_small(&mut row[(c * k + ky) * k..(c * k + ky + 1) * k], &x[from..from + k]);
                    }
                }
            }
            Layout::Nhwc => {
                let n = k * s.cin;
                for ky in 0..k {
                    let from = ((oy * st + ky) * s.w + ox * st) * s.cin;
                    copy_small(&mut row[ky * n..(ky + 1) * n], &x[from..from + n]);
                }
            }
        }
    }
}

/// `d.copy_from_slice(s)` for short runs (8–192 values) without a libc `memcpy` call each.
#[inline(always)]
fn copy_small<T: Copy>(d: &mut [T], s: &[T]) {
    let (d8, dr) = d.as_chunks_mut::<8>();
    let (s8, sr) = s.as_chunks::<8>();
    for (x, y) in d8.iter_mut().zip(s8) {
        *x = *y;
    }
    for (x, y) in dr.iter_mut().zip(sr) {
        *x = *y;
    }
}

thread_local! {
    /// im2row rows of forwards that do not keep them (inference): one cache-sized chunk.
    static CHUNK: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
    /// A convolution's packed `W` for its input gradient, on the thread that calls the backward.
    static WPACK: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

/// Output positions per im2row chunk: the chunk (≤ 96 × 576 floats) stays in L2 between
/// being written and being multiplied.
const CHUNK_ROWS: usize = 8 * MR;

/// Packs a convolution's `[cout, window]` weight (window order of the input layout) the way
/// [`conv_relu_forward_packed`] reads it, into `out` (at least `packed_b_len(window, cout)`).
pub fn pack_conv_weights<T: Real>(s: &ConvShape, w: &[T], out: &mut [T]) {
    pack_b_full(MatRef::trans(w, s.window()), s.window(), s.cout, out)
}

/// A convolution's parameters as [`conv_relu_forward_packed`] reads them.
#[derive(Clone, Copy, Debug)]
pub struct PackedConv<'a, T> {
    /// The layout of the inputs the weight is for (its window order).
    pub layout: Layout,
    /// The weight packed by [`pack_conv_weights`].
    pub weight: &'a [T],
    /// `[cout]`.
    pub bias: &'a [T],
}

/// Convolution + bias + ReLU of `src` (in `conv.layout`) in one parallel region, the weight
/// packed by [`pack_conv_weights`] (once per weight version: acting between learner steps
/// reuses it). Each thread builds the im2row rows of its share of the `B·P` output positions,
/// a cache-sized chunk at a time, and multiplies them while they are hot. With `rows = Some(..)`
/// the im2row matrix is kept there for the backward pass; with `None` it only ever lives in a
/// per-thread chunk. `y [B·P, cout]` (NHWC) is overwritten.
pub fn conv_relu_forward_packed<T: Real>(
    par: Par,
    s: &ConvShape,
    conv: &PackedConv<T>,
    src: &[T],
    batch: usize,
    rows: Option<&mut [T]>,
    y: &mut [T],
) {
    let PackedConv { layout, weight: wpack, bias } = *conv;
    let (m, kdim, co) = (batch * s.positions(), s.window(), s.cout);
    assert!(src.len() >= batch * s.in_len() && y.len() >= m * co, "conv forward: buffers too short");
    assert!(wpack.len() >= packed_b_len(kdim, co) && bias.len() >= co, "conv forward: weights too short");
    let keep = rows.map(|r| {
        assert!(r.len() >= m * kdim, "conv forward: rows buffer too short");
        SharedMut::new(r)
    });
    let yp = SharedMut::new(y);
    let ep = Epilogue { row_bias: None, col_bias: Some(bias), relu: true };
    par.for_ranges(m, MR, &|r| {
        CHUNK.with(|cell| {
            let mut scratch = cell.borrow_mut();
            let chunk =
                if keep.is_none() { typed_scratch::<T>(&mut scratch, CHUNK_ROWS * kdim).as_mut_ptr() } else { std::ptr::null_mut() };
            let mut q0 = r.start;
            while q0 < r.end {
                let q1 = (q0 + CHUNK_ROWS).min(r.end);
                let len = q1 - q0;
                // SAFETY: rows `q0..q1` of `rows` and `y` belong to this thread; the A view
                // covers only the chunk just written.
                unsafe {
                    let dst = match keep {
                        Some(k) => k.ptr().add(q0 * kdim),
                        None => chunk,
                    };
                    im2row_range(s, layout, src, q0..q1, dst);
                    let a = MatRef::rows(std::slice::from_raw_parts(dst as *const T, len * kdim), kdim);
                    let out = COut { ptr: yp.ptr().add(q0 * co), rs: co, cs: 1, accumulate: false, ep };
                    gemm_raw_packed_b(0..len, co, kdim, a, wpack, &out);
                }
                q0 = q1;
            }
        })
    });
}

/// The adjoint of [`im2row`] for NHWC input: `dx = Σ` of window gradients (overwrites `dx`).
pub fn row2im<T: Real>(par: Par, s: &ConvShape, drows: &[T], batch: usize, dx: &mut [T]) {
    row2im_relu(par, s, drows, batch, None, dx)
}

/// [`row2im`], then (if `relu_out` is given) the backward of the ReLU that produced the
/// layer's input: `dx = 0` where `relu_out ≤ 0`, applied to each sample while it is in cache.
pub fn row2im_relu<T: Real>(par: Par, s: &ConvShape, drows: &[T], batch: usize, relu_out: Option<&[T]>, dx: &mut [T]) {
    if let Some(y) = relu_out {
        assert!(y.len() >= batch * s.in_len(), "row2im: ReLU output too short");
    }
    let (p, kdim) = (s.positions(), s.window());
    assert!(dx.len() >= batch * s.in_len() && drows.len() >= batch * p * kdim, "row2im: buffers too short");
    let out = SharedMut::new(dx);
    par.for_ranges(batch, 1, &|bs| {
        for b in bs {
            // SAFETY: each sample's input gradient is written by one thread only.
            let x = unsafe { out.slice(b * s.in_len()..(b + 1) * s.in_len()) };
            x.fill(T::ZERO);
            let src = &drows[b * p * kdim..(b + 1) * p * kdim];
            for (pos, row) in src.chunks_exact(kdim).enumerate() {
                add_window(s, x, pos, row);
            }
            if let Some(y) = relu_out {
                relu_mask(x, &y[b * s.in_len()..(b + 1) * s.in_len()]);
            }
        }
    });
}

/// Adds the window gradient `row` of output position `pos` into one sample's NHWC `x`.
#[inline(always)]
fn add_window<T: Real>(s: &ConvShape, x: &mut [T], pos: usize, row: &[T]) {
    let (ow, k, st, n) = (s.ow(), s.k, s.stride, s.k * s.cin);
    let (oy, ox) = (pos / ow, pos % ow);
    for ky in 0..k {
        let to = ((oy * st + ky) * s.w + ox * st) * s.cin;
        for (d, &g) in x[to..to + n].iter_mut().zip(&row[ky * n..(ky + 1) * n]) {
            *d += g;
        }
    }
}

/// The ReLU backward on a layer input's gradient: `d = 0` where the ReLU output `y ≤ 0`.
#[inline(always)]
fn relu_mask<T: Real>(d: &mut [T], y: &[T]) {
    for (d, &v) in d.iter_mut().zip(y) {
        if v <= T::ZERO {
            *d = T::ZERO;
        }
    }
}

/// `row2im_relu(dy · W)` without the im2row gradient matrix: each thread takes whole samples,
/// computes `MR` positions' window gradients at a time and adds them into the sample's `dx`
/// while they are in cache — the additions of [`row2im_relu`] in its order, so the same bits.
/// `w` is `[cout, window]` in the window order of the input layout (OHWI for NHWC).
pub fn conv_input_grad_relu<T: Real>(par: Par, s: &ConvShape, w: &[T], dy: &[T], batch: usize, relu_out: Option<&[T]>, dx: &mut [T]) {
    let (p, kdim, co) = (s.positions(), s.window(), s.cout);
    assert!(dx.len() >= batch * s.in_len() && dy.len() >= batch * p * co && w.len() >= co * kdim, "conv input grad: buffers too short");
    if let Some(y) = relu_out {
        assert!(y.len() >= batch * s.in_len(), "conv input grad: ReLU output too short");
    }
    WPACK.with(|cell| {
        let mut buf = cell.borrow_mut();
        let wpack = typed_scratch::<T>(&mut buf, packed_b_len(co, kdim));
        pack_b_full(MatRef::rows(w, kdim), co, kdim, wpack);
        let wpack = &wpack[..];
        let out = SharedMut::new(dx);
        par.for_ranges(batch, 1, &|bs| {
            for b in bs {
                // SAFETY: each sample's input gradient is written by one thread only; `dy`
                // holds rows b·P..(b+1)·P (checked above).
                let x = unsafe { out.slice(b * s.in_len()..(b + 1) * s.in_len()) };
                x.fill(T::ZERO);
                let mut add = |q0: usize, mr: usize, strip: &[T], ld: usize| {
                    for r in 0..mr {
                        add_window(s, x, q0 + r - b * p, &strip[r * ld..r * ld + kdim]);
                    }
                };
                unsafe { gemm_rows_sink(b * p..(b + 1) * p, kdim, co, MatRef::rows(dy, co), wpack, &mut add) };
                if let Some(y) = relu_out {
                    relu_mask(x, &y[b * s.in_len()..(b + 1) * s.in_len()]);
                }
            }
        });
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
    let ep = Epilogue { row_bias: None, col_bias: Some(bias), relu: false };
    gemm_ex(par, m, co, kdim, MatRef::rows(rows, kdim), MatRef::trans(w, kdim), MatMut::rows(y, co), false, ep);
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

/// The gradients a convolution's backward writes (each overwritten).
#[derive(Debug)]
pub struct ConvGrads<'a, T> {
    /// `[cout, window]` weight gradient, in the window order of the input.
    pub dw: &'a mut [T],
    /// `[cout]` bias gradient.
    pub db: &'a mut [T],
    /// The im2row gradient `dy · W` `[B·P, window]`, if asked.
    pub drows: Option<&'a mut [T]>,
}

/// Backward of [`conv_forward`] from `dy [B·P, cout]`, the weight gradient in the window order
/// of `rows`.
pub fn conv_backward<T: Real>(par: Par, s: &ConvShape, rows: &[T], w: &[T], dy: &[T], batch: usize, grads: ConvGrads<T>) {
    let (m, kdim, co) = (batch * s.positions(), s.window(), s.cout);
    // dWᵀ[K, cout] = rowsᵀ[K, B·P] · dy[B·P, cout]; stored as dw[cout, K].
    gemm(par, kdim, co, m, MatRef::trans(rows, kdim), MatRef::rows(dy, co), MatMut::trans(grads.dw, kdim), false);
    bias_and_rows_grad(par, s, w, dy, batch, grads.db, grads.drows);
}

/// The bias gradient (column sums of `dy`) and, if asked, `drows = dy · W`.
fn bias_and_rows_grad<T: Real>(par: Par, s: &ConvShape, w: &[T], dy: &[T], batch: usize, db: &mut [T], drows: Option<&mut [T]>) {
    let (m, kdim, co) = (batch * s.positions(), s.window(), s.cout);
    column_sums(par, &dy[..m * co], co, db);
    if let Some(dr) = drows {
        gemm(par, m, kdim, co, MatRef::rows(dy, co), MatRef::rows(w, kdim), MatMut::rows(dr, kdim), false);
    }
}

/// [`conv_backward`] for an NHWC input, without the im2row matrix: the weight gradient's
/// GEMM packs its rows straight from `input [B, H, W, C]` (each window is `k` runs of `k·C`
/// contiguous values), so the forward need not keep a matrix `k²/stride²` times the input's size.
pub fn conv_backward_nhwc<T: Real>(par: Par, s: &ConvShape, input: &[T], w: &[T], dy: &[T], batch: usize, grads: ConvGrads<T>) {
    let (m, kdim, co) = (batch * s.positions(), s.window(), s.cout);
    assert!(input.len() >= batch * s.in_len() && dy.len() >= m * co, "conv backward: buffers too short");
    let (p, ow, st, seg, row) = (s.positions(), s.ow(), s.stride, s.k * s.cin, s.w * s.cin);
    let src = input.as_ptr() as usize;
    // A = rowsᵀ [K, B·P]: A(i, q) = input[base(q) + offset(i)], offset(i) = ky·W·C + (i mod k·C).
    let pack = move |ic: usize, mc: usize, pc: usize, kc: usize, out: *mut T| {
        let src = src as *const T;
        let mut bases = [0usize; 512];
        let mut q0 = pc;
        let mut kk0 = 0;
        // Bases of positions pc..pc+kc, in pieces of at most 512.
        while kk0 < kc {
            let len = (kc - kk0).min(bases.len());
            for (j, base) in bases[..len].iter_mut().enumerate() {
                let q = q0 + j;
                let (b, pos) = (q / p, q % p);
                let (oy, ox) = (pos / ow, pos % ow);
                *base = b * s.in_len() + (oy * st * s.w + ox * st) * s.cin;
            }
            for panel in 0..mc.div_ceil(MR) {
                let i0 = ic + panel * MR;
                let mr = MR.min(ic + mc - i0);
                let offs: [usize; MR] = std::array::from_fn(|r| {
                    let i = i0 + r.min(mr - 1);
                    (i / seg) * row + i % seg
                });
                let contiguous = offs[MR - 1] == offs[0] + MR - 1;
                // SAFETY: `out` holds the [panel][kk][MR] block; every offset lies in `input`.
                unsafe {
                    let dst = out.add(panel * kc * MR + kk0 * MR);
                    for (j, &base) in bases[..len].iter().enumerate() {
                        let d = dst.add(j * MR);
                        if contiguous {
                            *(d as *mut [T; MR]) = *(src.add(base + offs[0]) as *const [T; MR]);
                        } else {
                            for (r, &off) in offs.iter().enumerate() {
                                *d.add(r) = *src.add(base + off);
                            }
                        }
                    }
                }
            }
            kk0 += len;
            q0 += len;
        }
    };
    // dWᵀ[K, cout] = rowsᵀ[K, B·P] · dy[B·P, cout]; stored as dw[cout, K].
    gemm_implicit_a(par, kdim, co, m, &pack, MatRef::rows(dy, co), MatMut::trans(grads.dw, kdim), false);
    bias_and_rows_grad(par, s, w, dy, batch, grads.db, grads.drows);
}

/// `out[j] = Σ_i x[i, j]` for a row-major `[rows, n]` matrix, in a fixed order.
pub fn column_sums<T: Real>(par: Par, x: &[T], n: usize, out: &mut [T]) {
    let rows = x.len() / n;
    // Below ~64 K values a parallel region costs more than the sums.
    let par = if x.len() < 1 << 16 { Par::Seq } else { par };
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

/// Space-to-depth of the input of `conv`, whose stride s divides its kernel and input:
/// NCHW `[B, C, H, W]` -> NHWC `[B, H/s, W/s, C·s·s]` with channel `(c, dy, dx)`.
///
/// A k×k stride-s convolution of the input is then a (k/s)×(k/s) stride-1 convolution of this
/// tensor ([`ConvShape::space_to_depth`]), whose im2row copies runs of `C·s·s` contiguous
/// values instead of `k` — for conv1 (8×8 stride 4 on 4 channels) 2 runs of 128 floats per row
/// instead of 32 runs of 8.
pub fn space_to_depth<T: Real>(par: Par, conv: &ConvShape, src: &[T], batch: usize, out: &mut [T]) {
    let (c, h, w, s) = (conv.cin, conv.h, conv.w, conv.stride);
    let (hs, ws, cs) = (h / s, w / s, c * s * s);
    assert!(src.len() >= batch * c * h * w && out.len() >= batch * hs * ws * cs, "space_to_depth: buffers too short");
    let o = SharedMut::new(out);
    par.for_ranges(batch * hs, 1, &|r| {
        for q in r {
            let (b, y) = (q / hs, q % hs);
            // SAFETY: each output row `(b, y)` is written by one thread only.
            let dst = unsafe { o.slice(q * ws * cs..(q + 1) * ws * cs) };
            for ch in 0..c {
                for dy in 0..s {
                    let row = &src[((b * c + ch) * h + y * s + dy) * w..][..w];
                    let off = (ch * s + dy) * s;
                    // A run of `s` values: a fixed-size copy for the network's stride 4 (a
                    // memcpy call per 16 bytes cost more than the copy).
                    if s == 4 {
                        for (x, run) in row[..ws * 4].chunks_exact(4).enumerate() {
                            let d: &mut [T; 4] = (&mut dst[x * cs + off..x * cs + off + 4]).try_into().unwrap();
                            *d = run.try_into().unwrap();
                        }
                    } else {
                        for x in 0..ws {
                            dst[x * cs + off..][..s].copy_from_slice(&row[x * s..x * s + s]);
                        }
                    }
                }
            }
        }
    });
}

/// OIHW weight of a k×k stride-s convolution -> the weight of its space-to-depth form
/// `[cout, k/s, k/s, cin·s·s]` (window order of [`space_to_depth`] + NHWC im2row).
pub fn weight_to_s2d<T: Real>(sh: &ConvShape, w: &[T], out: &mut [T]) {
    s2d_permute(sh, w, out, false)
}

/// The inverse of [`weight_to_s2d`] (used for the weight gradient).
pub fn weight_from_s2d<T: Real>(sh: &ConvShape, w: &[T], out: &mut [T]) {
    s2d_permute(sh, w, out, true)
}

fn s2d_permute<T: Real>(sh: &ConvShape, w: &[T], out: &mut [T], inverse: bool) {
    let (s, k, cin) = (sh.stride, sh.k, sh.cin);
    let kk = k / s;
    debug_assert_eq!(kk * s, k, "space-to-depth needs the stride to divide the kernel");
    // ky = ky2·s + dy, kx = kx2·s + dx, looped without divisions (this runs at every act after
    // a learner step).
    for o in 0..sh.cout {
        for c in 0..cin {
            for ky2 in 0..kk {
                for dy in 0..s {
                    let row = ((o * cin + c) * k + ky2 * s + dy) * k;
                    for kx2 in 0..kk {
                        let s2d = (((o * kk + ky2) * kk + kx2) * cin + c) * s * s + dy * s;
                        let oihw = row + kx2 * s;
                        for dx in 0..s {
                            if inverse {
                                out[oihw + dx] = w[s2d + dx];
                            } else {
                                out[s2d + dx] = w[oihw + dx];
                            }
                        }
                    }
                }
            }
        }
    }
}

impl ConvShape {
    /// The stride-1 convolution equivalent to this one on the [`space_to_depth`] input, when
    /// the stride divides the kernel and the input size.
    pub fn space_to_depth(&self) -> Option<ConvShape> {
        let s = self.stride;
        (s > 1 && self.k.is_multiple_of(s) && self.h.is_multiple_of(s) && self.w.is_multiple_of(s)).then(|| ConvShape {
            cin: self.cin * s * s,
            cout: self.cout,
            k: self.k / s,
            stride: 1,
            h: self.h / s,
            w: self.w / s,
        })
    }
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

    #[test]
    fn space_to_depth_form_matches_direct() {
        let s = ConvShape { cin: 2, cout: 3, k: 4, stride: 2, h: 10, w: 12 };
        let batch = 2;
        let x: Vec<f64> = (0..batch * s.in_len()).map(|i| ((i * 31 % 89) as f64 - 44.0) / 40.0).collect();
        let w: Vec<f64> = (0..s.cout * s.window()).map(|i| ((i * 17 % 53) as f64 - 26.0) / 30.0).collect();
        let b = vec![0.1, -0.2, 0.3];
        let want = direct(&s, &x, &w, &b, batch);
        let t = s.space_to_depth().unwrap();
        assert_eq!((t.oh(), t.ow(), t.window()), (s.oh(), s.ow(), s.window()));
        let mut xs = vec![0.0; x.len()];
        space_to_depth(Par::Seq, &s, &x, batch, &mut xs);
        let (mut ws, mut back) = (vec![0.0; w.len()], vec![0.0; w.len()]);
        weight_to_s2d(&s, &w, &mut ws);
        weight_from_s2d(&s, &ws, &mut back);
        assert_eq!(back, w);
        let mut rows = vec![0.0; batch * t.positions() * t.window()];
        let mut y = vec![0.0; batch * t.positions() * t.cout];
        im2row(Par::Seq, &t, Layout::Nhwc, &xs, batch, &mut rows);
        conv_forward(Par::Seq, &t, &rows, &ws, &b, batch, &mut y);
        let p = t.positions();
        for n in 0..batch {
            for q in 0..p {
                for o in 0..3 {
                    assert!((y[(n * p + q) * 3 + o] - want[(n * 3 + o) * p + q]).abs() < 1e-12);
                }
            }
        }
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
        let (mut dw, mut db, mut dr, mut dx) = (vec![0.0; nw], vec![0.0; s.cout], vec![0.0; rows.len()], vec![5.0; nx]);
        conv_backward(Par::Seq, &s, &rows, &theta[nx..nx + nw], &up, batch, ConvGrads { dw: &mut dw, db: &mut db, drows: Some(&mut dr) });
        row2im(Par::Seq, &s, &dr, batch, &mut dx);
        let analytic: Vec<f64> = [&dx[..], &dw, &db].concat();
        check("conv2d", &mut theta, &analytic, |th| fwd(th).1.iter().zip(&up).map(|(a, b)| a * b).sum());
        // Without the im2row matrix: the same bits (windows of 9 values straddle the 12-row panels).
        let (mut dw2, mut db2, mut dr2) = (vec![0.0; nw], vec![0.0; s.cout], vec![0.0; rows.len()]);
        let grads = ConvGrads { dw: &mut dw2, db: &mut db2, drows: Some(&mut dr2) };
        conv_backward_nhwc(Par::Seq, &s, &theta[..nx], &theta[nx..nx + nw], &up, batch, grads);
        assert_eq!((dw2, db2, dr2), (dw, db, dr));
    }

    #[test]
    fn implicit_weight_gradient_gives_the_im2row_bits_on_network_shapes() {
        let pool = crate::tensor::ThreadPool::new(2).unwrap();
        for s in [
            ConvShape { cin: 32, cout: 64, k: 4, stride: 2, h: 15, w: 19 },
            ConvShape { cin: 64, cout: 64, k: 3, stride: 1, h: 6, w: 8 },
            ConvShape { cin: 64, cout: 32, k: 2, stride: 1, h: 16, w: 20 },
        ] {
            let batch = 5;
            let x: Vec<f32> = lcg_vec(batch * s.in_len(), 7, 1.0).iter().map(|&v| v as f32).collect();
            let w: Vec<f32> = lcg_vec(s.cout * s.window(), 8, 0.5).iter().map(|&v| v as f32).collect();
            let dy: Vec<f32> = lcg_vec(batch * s.positions() * s.cout, 9, 1.0).iter().map(|&v| v as f32).collect();
            let mut rows = vec![0f32; batch * s.positions() * s.window()];
            im2row(Par::Seq, &s, Layout::Nhwc, &x, batch, &mut rows);
            let (mut dw, mut db) = (vec![0f32; w.len()], vec![0f32; s.cout]);
            conv_backward(Par::Pool(&pool), &s, &rows, &w, &dy, batch, ConvGrads { dw: &mut dw, db: &mut db, drows: None });
            let (mut dw2, mut db2) = (vec![0f32; w.len()], vec![0f32; s.cout]);
            conv_backward_nhwc(Par::Pool(&pool), &s, &x, &w, &dy, batch, ConvGrads { dw: &mut dw2, db: &mut db2, drows: None });
            assert!(dw.iter().zip(&dw2).all(|(a, b)| a.to_bits() == b.to_bits()), "{s:?}");
            assert_eq!(db, db2);
        }
    }

    #[test]
    fn fused_input_gradient_gives_the_bits_of_im2row_gradient_then_row2im() {
        let pool = crate::tensor::ThreadPool::new(2).unwrap();
        // Windows of 512 and 576 values: several packed column blocks per strip.
        for s in
            [ConvShape { cin: 32, cout: 64, k: 4, stride: 2, h: 15, w: 19 }, ConvShape { cin: 64, cout: 64, k: 3, stride: 1, h: 6, w: 8 }]
        {
            let batch = 5;
            let w: Vec<f32> = lcg_vec(s.cout * s.window(), 8, 0.5).iter().map(|&v| v as f32).collect();
            let dy: Vec<f32> = lcg_vec(batch * s.positions() * s.cout, 9, 1.0).iter().map(|&v| v as f32).collect();
            // A ReLU output with zeros, so the mask matters.
            let y: Vec<f32> = lcg_vec(batch * s.in_len(), 10, 1.0).iter().map(|&v| (v as f32).max(0.0)).collect();
            let mut drows = vec![0f32; batch * s.positions() * s.window()];
            gemm(
                Par::Seq,
                batch * s.positions(),
                s.window(),
                s.cout,
                MatRef::rows(&dy, s.cout),
                MatRef::rows(&w, s.window()),
                MatMut::rows(&mut drows, s.window()),
                false,
            );
            let mut want = vec![0f32; batch * s.in_len()];
            row2im_relu(Par::Seq, &s, &drows, batch, Some(&y), &mut want);
            let mut got = vec![f32::NAN; batch * s.in_len()];
            conv_input_grad_relu(Par::Pool(&pool), &s, &w, &dy, batch, Some(&y), &mut got);
            assert!(want.iter().zip(&got).all(|(a, b)| a.to_bits() == b.to_bits()), "{s:?}");
            assert!(want.contains(&0.0) && want.iter().any(|&v| v != 0.0));
        }
    }
}
