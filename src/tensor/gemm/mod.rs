//! General matrix product `C = A·B (+ C)` with arbitrary strides, no allocation after warm-up.
//!
//! Why not the `gemm` or `matrixmultiply` crates: both allocate their packing buffers on every
//! call (see `benches/nn_gemm.rs`, which also times all three on the network's shapes), and the
//! learner step must not allocate. This is a Goto-style product specialised to what the
//! networks need: `B` is packed into `KC×NR` panels held in a thread-local buffer that grows
//! once; `A` is read in place through row pointers and broadcast, which suits both the im2row
//! matrices of the convolutions (rows contiguous) and transposed weights; the `MR×NR = 12×32`
//! tile kernel uses AVX-512 when the CPU has it and a portable loop otherwise (and for `f64`).
//!
//! Every element of `C` is computed by one thread with the same `k` order whatever the thread
//! count, so results are bit-identical run to run and across thread counts.

use std::cell::RefCell;
use std::sync::OnceLock;

use super::alloc::typed_scratch;
use super::pool::{Par, SharedMut};
use super::real::Real;

/// Rows of the tile kernel.
pub const MR: usize = 12;
/// Columns of the tile kernel (two AVX-512 registers of `f32`).
pub const NR: usize = 32;
const KC: usize = 256;
const MC: usize = 8 * MR;
/// Columns of a packed B block (and the widest block a [`TileSink`] receives).
pub const NC: usize = 8 * NR;

/// A tile kernel: `t[MR×NR] = Σ_p a_i[p·csa] · b[p·NR + j]` for `p < kc`, put where `out` says.
pub type TileKernel<T> = unsafe fn(kc: usize, a: &[*const T; MR], csa: isize, b: *const T, out: &TileOut<T>);

/// Where a tile kernel puts its result: rows `i < mr` of `t` go to `c + i·rs` (unit column
/// stride, all `NR` columns) as `relu(t + c_old (if acc) + row_bias[i] + col_bias[j])`, each
/// part optional (null bias pointers are skipped), in that order; the bias pointers are already
/// offset to the tile.
#[derive(Clone, Copy, Debug)]
pub struct TileOut<T> {
    /// First element of the tile in C.
    pub c: *mut T,
    /// Row stride of C.
    pub rs: usize,
    /// Rows to write (≤ MR).
    pub mr: usize,
    /// Add to what C holds.
    pub acc: bool,
    /// `row_bias[i]` for the tile's rows, or null.
    pub row_bias: *const T,
    /// `col_bias[j]` for the tile's columns, or null.
    pub col_bias: *const T,
    /// Clamp at zero (after the biases).
    pub relu: bool,
}

impl<T> TileOut<T> {
    /// A plain `MR×NR` row-major buffer.
    fn buffer(t: *mut T) -> Self {
        TileOut { c: t, rs: NR, mr: MR, acc: false, row_bias: std::ptr::null(), col_bias: std::ptr::null(), relu: false }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512;
mod dot;
mod kernel;
mod pack;
mod sink;

pub use dot::dot;
use dot::*;
use kernel::*;
pub use kernel::{f32_fast_kernel, has_avx512};
use pack::*;
pub use pack::{pack_b_full, pack_b_full_par, packed_b_len};
use sink::*;
pub use sink::{gemm_implicit_a, gemm_rows_sink, gemm_sink, APacker, StripSink, TileSink};

/// A strided read-only matrix view: element `(i, j)` is `data[i*rs + j*cs]`.
#[derive(Clone, Copy, Debug)]
pub struct MatRef<'a, T> {
    /// Backing storage.
    pub data: &'a [T],
    /// Row stride.
    pub rs: usize,
    /// Column stride.
    pub cs: usize,
}

impl<'a, T> MatRef<'a, T> {
    /// Row-major `[rows, cols]` with leading dimension `ld`.
    pub fn rows(data: &'a [T], ld: usize) -> Self {
        MatRef { data, rs: ld, cs: 1 }
    }
    /// The transpose of a row-major matrix with leading dimension `ld`.
    pub fn trans(data: &'a [T], ld: usize) -> Self {
        MatRef { data, rs: 1, cs: ld }
    }
}

/// A strided mutable matrix view.
#[derive(Debug)]
pub struct MatMut<'a, T> {
    /// Backing storage.
    pub data: &'a mut [T],
    /// Row stride.
    pub rs: usize,
    /// Column stride.
    pub cs: usize,
}

impl<'a, T> MatMut<'a, T> {
    /// Row-major `[rows, cols]` with leading dimension `ld`.
    pub fn rows(data: &'a mut [T], ld: usize) -> Self {
        MatMut { data, rs: ld, cs: 1 }
    }
    /// The transpose of a row-major matrix with leading dimension `ld`.
    pub fn trans(data: &'a mut [T], ld: usize) -> Self {
        MatMut { data, rs: 1, cs: ld }
    }
}

fn check_bounds(what: &str, len: usize, rows: usize, cols: usize, rs: usize, cs: usize) {
    if rows > 0 && cols > 0 {
        let last = (rows - 1) * rs + (cols - 1) * cs;
        assert!(last < len, "gemm: {what} view [{rows}, {cols}] strides ({rs}, {cs}) needs {} elements, has {len}", last + 1);
    }
}

/// What to apply to each element of `C` after the product: `c = relu(c + row_bias[i] + col_bias[j])`.
#[derive(Clone, Copy, Debug)]
pub struct Epilogue<'a, T> {
    /// Added to row `i` (e.g. the bias of a transposed linear output).
    pub row_bias: Option<&'a [T]>,
    /// Added to column `j` (e.g. the bias of a convolution's NHWC output).
    pub col_bias: Option<&'a [T]>,
    /// Clamp at zero after the biases.
    pub relu: bool,
}

impl<T> Epilogue<'_, T> {
    /// Nothing after the product.
    pub fn none() -> Self {
        Epilogue { row_bias: None, col_bias: None, relu: false }
    }

    fn is_none(&self) -> bool {
        self.row_bias.is_none() && self.col_bias.is_none() && !self.relu
    }
}

/// Where and how a block of a product is written: `C(i, j)` at `ptr + i·rs + j·cs` becomes
/// the epilogue of `A·B(i, j)`, plus what C held first when `accumulate`.
#[derive(Clone, Copy, Debug)]
pub struct COut<'a, T> {
    /// Element `(0, 0)` of C.
    pub ptr: *mut T,
    /// Row stride of C.
    pub rs: usize,
    /// Column stride of C.
    pub cs: usize,
    /// Add to what C holds.
    pub accumulate: bool,
    /// Applied to each element after the product (and the accumulation).
    pub ep: Epilogue<'a, T>,
}

/// `C[m,n] = A[m,k]·B[k,n]`, or `C += A·B` when `accumulate`.
///
/// Panics if a view is too short for its shape (an internal invariant: layers check shapes first).
#[allow(clippy::too_many_arguments)] // BLAS's own argument list (m, n, k, A, B, C): a struct would hide it
pub fn gemm<T: Real>(par: Par, m: usize, n: usize, k: usize, a: MatRef<T>, b: MatRef<T>, c: MatMut<T>, accumulate: bool) {
    gemm_ex(par, m, n, k, a, b, c, accumulate, Epilogue::none())
}

/// [`gemm`] followed by an [`Epilogue`] (fused into the store of each tile).
#[allow(clippy::too_many_arguments)] // as gemm, and the epilogue
pub fn gemm_ex<T: Real>(
    par: Par,
    m: usize,
    n: usize,
    k: usize,
    a: MatRef<T>,
    b: MatRef<T>,
    c: MatMut<T>,
    accumulate: bool,
    ep: Epilogue<T>,
) {
    check_bounds("A", a.data.len(), m, k, a.rs, a.cs);
    check_bounds("B", b.data.len(), k, n, b.rs, b.cs);
    check_bounds("C", c.data.len(), m, n, c.rs, c.cs);
    if let Some(rb) = ep.row_bias {
        assert!(rb.len() >= m, "gemm: row bias too short");
    }
    if let Some(cb) = ep.col_bias {
        assert!(cb.len() >= n, "gemm: column bias too short");
    }
    if m == 0 || n == 0 {
        return;
    }
    let (crs, ccs) = (c.rs, c.cs);
    let cp = SharedMut(c.data.as_mut_ptr());
    let work = m * n * k.max(1);
    let par = if work < 64 * 64 * 64 { Par::Seq } else { par };
    let out = || COut { ptr: cp.ptr(), rs: crs, cs: ccs, accumulate, ep };
    // SAFETY (all three): bounds checked above; threads get disjoint row or column ranges.
    if n <= 2 && a.cs == 1 {
        par.for_ranges(m, 16, &|rows| unsafe { gemm_raw(rows, 0..n, k, a, b, &out()) });
    } else if m >= n {
        par.for_ranges(m, MR, &|rows| unsafe { gemm_raw(rows, 0..n, k, a, b, &out()) });
    } else {
        par.for_ranges(n, NR, &|cols| unsafe { gemm_raw(0..m, cols, k, a, b, &out()) });
    }
}

/// The block `C[rows, cols]` of `A·B` on the calling thread (for kernels that parallelise
/// around the product themselves).
///
/// # Safety
/// C must be valid for every `(i, j)` of the block at `out.ptr + i·out.rs + j·out.cs`, `A` and
/// `B` must hold the full `[rows.end, k]` and `[k, cols.end]` views, and no other thread may
/// touch the block.
pub unsafe fn gemm_raw<T: Real>(
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
    k: usize,
    a: MatRef<T>,
    b: MatRef<T>,
    out: &COut<T>,
) {
    if rows.is_empty() || cols.is_empty() {
        return;
    }
    if cols.end - cols.start <= 2 && a.cs == 1 {
        gemv_rows(rows, cols, k, a, b, out);
    } else {
        gemm_seq(rows, cols, k, ASrc::View(a), BSrc::View(b), Dest::C(*out));
    }
}

#[inline(always)]
fn finish<T: Real>(mut v: T, i: usize, j: usize, ep: &Epilogue<T>) -> T {
    if let Some(rb) = ep.row_bias {
        v += rb[i];
    }
    if let Some(cb) = ep.col_bias {
        v += cb[j];
    }
    if ep.relu && v < T::ZERO {
        v = T::ZERO;
    }
    v
}

thread_local! {
    /// Packed panels of B; `f64` storage so that both scalar types fit with their alignment.
    static PACK: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
    /// Packed panels of a transposed A (`[panel][kk][MR]`).
    static PACK_A: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
    /// Tile sums of a strided C over k blocks.
    static ACC: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

/// Where the kernel's A rows come from: a view read in place (a transposed one packed per
/// block), or a packer of an A that exists only implicitly (see [`APacker`]).
#[derive(Clone, Copy)]
enum ASrc<'a, T> {
    View(MatRef<'a, T>),
    Packer(APacker<'a, T>),
}

/// Where the kernel's B panels come from: packed per block from a view, or packed once up front
/// by [`pack_b_full`] (for a B shared by many products, e.g. a convolution's weights).
#[derive(Clone, Copy)]
enum BSrc<'a, T> {
    View(MatRef<'a, T>),
    Packed(&'a [T]),
}

/// Where finished tiles go: into C, or to a [`TileSink`] (which needs `k > 0`).
#[derive(Clone, Copy)]
enum Dest<'a, T> {
    C(COut<'a, T>),
    Sink(TileSink<'a, T>),
}

/// Rows of C accumulated at a time in the contiguous scratch of a strided C (see `gemm_seq`).
const SCRATCH_ROWS: usize = 8 * MC;

/// The block `C[rows, cols]` of `A[·, k]·B[k, ·]` on the calling thread, tile by tile.
unsafe fn gemm_seq<T: Real>(rows: std::ops::Range<usize>, cols: std::ops::Range<usize>, k: usize, a: ASrc<T>, b: BSrc<T>, dest: Dest<T>) {
    let kernel = T::fast_kernel().unwrap_or(generic_kernel::<T>);
    let (a, pack_a) = match a {
        ASrc::View(v) => (v, None),
        ASrc::Packer(f) => (MatRef { data: &[], rs: 1, cs: 1 }, Some(f)),
    };
    // A sink's tiles are never stored: the zero strides route every one of them to it.
    let (c, crs, ccs, accumulate, ep, sink) = match dest {
        Dest::C(o) => (o.ptr, o.rs, o.cs, o.accumulate, o.ep, None),
        Dest::Sink(f) => (std::ptr::null_mut(), 0, 0, false, Epilogue::none(), Some(f)),
    };
    if k == 0 {
        assert!(sink.is_none(), "gemm: a tile sink needs k > 0");
        for i in rows.clone() {
            for j in cols.clone() {
                let o = c.add(i * crs + j * ccs);
                *o = finish(if accumulate { *o } else { T::ZERO }, i, j, &ep);
            }
        }
        return;
    }
    if let BSrc::Packed(p) = b {
        assert!(cols.start == 0 && p.len() >= packed_b_len(k, cols.end), "gemm: packed B is for columns 0..n");
    }
    // A transposed A (column stride ≠ 1, e.g. the im2row matrix in a weight gradient) would be
    // read by the kernel one strided cache line per k step, which defeats the prefetcher and
    // halves the throughput: such blocks are packed first, one contiguous copy per k.
    let pack_a_block = pack_a.is_some() || (a.cs != 1 && a.rs == 1);
    // A strided C (e.g. a transposed weight gradient) summed over many k blocks would be read
    // and written one scalar at a time per block: its tiles are summed in a contiguous scratch
    // instead (same additions in the same order) and stored once.
    let in_scratch = (ccs != 1 || sink.is_some()) && k > KC;
    PACK.with(|cell| {
        PACK_A.with(|cell_a| {
            ACC.with(|cell_s| {
                let (mut buf, mut buf_a, mut buf_s) = (cell.borrow_mut(), cell_a.borrow_mut(), cell_s.borrow_mut());
                let packed = typed_scratch::<T>(&mut buf, KC * NC).as_mut_ptr();
                let packed_a = typed_scratch::<T>(&mut buf_a, if pack_a_block { KC * MC } else { 0 }).as_mut_ptr();
                let scratch = typed_scratch::<T>(&mut buf_s, if in_scratch { SCRATCH_ROWS * NC } else { 0 }).as_mut_ptr();
                let a_panel = pack_a_block.then_some(packed_a as *const T);
                let mut tile = [T::ZERO; MR * NR];
                let step = if in_scratch { SCRATCH_ROWS } else { rows.len() };
                let mut r0 = rows.start;
                while r0 < rows.end {
                    let r1 = (r0 + step).min(rows.end);
                    let mut jc = cols.start;
                    while jc < cols.end {
                        let nc = NC.min(cols.end - jc);
                        let panels = nc.div_ceil(NR);
                        let mut pc = 0;
                        while pc < k {
                            let kc = KC.min(k - pc);
                            let b_block = match b {
                                BSrc::View(v) => {
                                    pack_b(v, pc, kc, jc, nc, packed);
                                    packed as *const T
                                }
                                BSrc::Packed(p) => p.as_ptr().add(jc * k + pc * panels * NR),
                            };
                            let acc = accumulate || pc > 0;
                            let last = pc + kc == k;
                            let mut ic = r0;
                            while ic < r1 {
                                let mc = MC.min(r1 - ic);
                                match pack_a {
                                    Some(f) => f(ic, mc, pc, kc, packed_a),
                                    None if pack_a_block => pack_a_trans(a, ic, mc, pc, kc, packed_a),
                                    None => {}
                                }
                                for p in 0..panels {
                                    let nr = NR.min(nc - p * NR);
                                    let bp = b_block.add(p * kc * NR);
                                    let mut ir = ic;
                                    while ir < ic + mc {
                                        let mr = MR.min(ic + mc - ir);
                                        let (ptrs, csa) = a_pointers(a, a_panel, ic, ir, mr, pc, kc);
                                        let c0 = c.add(ir * crs + (jc + p * NR) * ccs);
                                        if in_scratch {
                                            let sp = scratch.add(((ir - r0) / MR * panels + p) * MR * NR);
                                            kernel(kc, &ptrs, csa, bp, &TileOut { acc: pc > 0, ..TileOut::buffer(sp) });
                                            let s = &mut *(sp as *mut [T; MR * NR]);
                                            if pc == 0 && accumulate {
                                                for i in 0..mr {
                                                    for j in 0..nr {
                                                        s[i * NR + j] += *c0.add(i * crs + j * ccs);
                                                    }
                                                }
                                            }
                                            if let (true, Some(f)) = (last, sink) {
                                                f(ir, jc + p * NR, mr, nr, s, NR);
                                            } else if last {
                                                let to = TileDest { c: c0, rs: crs, cs: ccs, mr, nr, acc: false };
                                                if ep.is_none() {
                                                    store_tile(s, &to);
                                                } else {
                                                    store_tile_ep(s, &to, ir, jc + p * NR, &ep);
                                                }
                                            }
                                        } else if let Some(f) = sink {
                                            kernel(kc, &ptrs, csa, bp, &TileOut::buffer(tile.as_mut_ptr()));
                                            f(ir, jc + p * NR, mr, nr, &tile, NR);
                                        } else if ccs == 1 && nr == NR {
                                            // Full-width tiles of a row-major C: the kernel stores them itself.
                                            let (j0, with_ep) = (jc + p * NR, last && !ep.is_none());
                                            let bias = |v: Option<&[T]>, at: usize| match v {
                                                Some(v) if with_ep => v.as_ptr().add(at),
                                                _ => std::ptr::null(),
                                            };
                                            let out = TileOut {
                                                c: c0,
                                                rs: crs,
                                                mr,
                                                acc,
                                                row_bias: bias(ep.row_bias, ir),
                                                col_bias: bias(ep.col_bias, j0),
                                                relu: with_ep && ep.relu,
                                            };
                                            kernel(kc, &ptrs, csa, bp, &out);
                                        } else {
                                            kernel(kc, &ptrs, csa, bp, &TileOut::buffer(tile.as_mut_ptr()));
                                            let to = TileDest { c: c0, rs: crs, cs: ccs, mr, nr, acc };
                                            if last && !ep.is_none() {
                                                store_tile_ep(&tile, &to, ir, jc + p * NR, &ep);
                                            } else {
                                                store_tile(&tile, &to);
                                            }
                                        }
                                        ir += MR;
                                    }
                                }
                                ic += mc;
                            }
                            pc += kc;
                        }
                        jc += nc;
                    }
                    r0 = r1;
                }
            })
        })
    });
}

/// [`gemm_raw`] with B given as [`pack_b_full`]'s output for `[k, n]`: `C[rows, 0..n]`.
///
/// # Safety
/// As [`gemm_raw`].
pub unsafe fn gemm_raw_packed_b<T: Real>(rows: std::ops::Range<usize>, n: usize, k: usize, a: MatRef<T>, b_packed: &[T], out: &COut<T>) {
    if rows.is_empty() || n == 0 {
        return;
    }
    gemm_seq(rows, 0..n, k, ASrc::View(a), BSrc::Packed(b_packed), Dest::C(*out));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tensor::pool::ThreadPool;

    fn naive(m: usize, n: usize, k: usize, a: MatRef<f64>, b: MatRef<f64>) -> Vec<f64> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                for p in 0..k {
                    c[i * n + j] += a.data[i * a.rs + p * a.cs] * b.data[p * b.rs + j * b.cs];
                }
            }
        }
        c
    }

    fn fill(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed.wrapping_mul(0x9E3779B97F4A7C15) | 1;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s % 2001) as f64 / 1000.0 - 1.0
            })
            .collect()
    }

    #[test]
    fn matches_naive_on_odd_shapes_and_layouts() {
        let pool = ThreadPool::new(2).unwrap();
        for &(m, n, k) in &[(1, 1, 1), (13, 33, 7), (40, 70, 300), (100, 2, 50), (5, 300, 600), (64, 64, 64), (1000, 40, 300)] {
            for &(ta, tb) in &[(false, false), (true, false), (false, true), (true, true)] {
                let ad = fill(m * k, 1);
                let bd = fill(k * n, 2);
                let a = if ta { MatRef::trans(&ad, m) } else { MatRef::rows(&ad, k) };
                let b = if tb { MatRef::trans(&bd, k) } else { MatRef::rows(&bd, n) };
                let want = naive(m, n, k, a, b);
                for par in [Par::Seq, Par::Pool(&pool)] {
                    let mut c = vec![0.5; m * n];
                    gemm(par, m, n, k, a, b, MatMut::rows(&mut c, n), false);
                    for (x, y) in c.iter().zip(&want) {
                        assert!((x - y).abs() < 1e-9, "{m}x{n}x{k} {ta} {tb}: {x} vs {y}");
                    }
                    // Accumulate into a transposed C.
                    let mut ct = vec![1.0; m * n];
                    gemm(par, m, n, k, a, b, MatMut::trans(&mut ct, m), true);
                    for i in 0..m {
                        for j in 0..n {
                            assert!((ct[j * m + i] - 1.0 - want[i * n + j]).abs() < 1e-9);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn prepacked_b_gives_the_bits_of_a_b_view() {
        // Several NC and KC blocks, ragged edges, a transposed B and an epilogue.
        let (m, n, k) = (29, 2 * NC + 45, 2 * KC + 77);
        let af: Vec<f32> = fill(m * k, 7).iter().map(|&x| x as f32).collect();
        let bf: Vec<f32> = fill(k * n, 8).iter().map(|&x| x as f32).collect();
        let bias: Vec<f32> = fill(n, 9).iter().map(|&x| x as f32).collect();
        let (a, b) = (MatRef::rows(&af, k), MatRef::trans(&bf, k));
        let ep = Epilogue { row_bias: None, col_bias: Some(&bias), relu: true };
        let mut want = vec![0f32; m * n];
        gemm_ex(Par::Seq, m, n, k, a, b, MatMut::rows(&mut want, n), false, ep);
        let mut packed = vec![f32::NAN; packed_b_len(k, n)];
        pack_b_full(b, k, n, &mut packed);
        let mut c = vec![0f32; m * n];
        // SAFETY: c holds [m, n] row-major.
        let out = COut { ptr: c.as_mut_ptr(), rs: n, cs: 1, accumulate: false, ep };
        unsafe { gemm_raw_packed_b(0..m, n, k, a, &packed, &out) };
        assert!(c.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits()));
        let exact = naive(m, n, k, MatRef::rows(&fill(m * k, 7), k), MatRef::trans(&fill(k * n, 8), k));
        for (i, (&x, &e)) in c.iter().zip(&exact).enumerate() {
            let e = (e + bias[i % n] as f64).max(0.0);
            assert!((x as f64 - e).abs() < 1e-3, "{i}: {x} vs {e}");
        }
    }

    #[test]
    fn tile_sink_sees_every_element_once_with_gemm_bits() {
        let pool = ThreadPool::new(2).unwrap();
        // Splits by rows and by columns; one and several k blocks; a transposed A.
        for &(m, n, k, ta) in
            &[(40, 700, 32, true), (700, 40, 32, false), (29, 70, 2 * KC + 5, true), (70, 29, KC + 1, false), (13, 2 * NC + 40, KC, true)]
        {
            let af: Vec<f32> = fill(m * k, 11).iter().map(|&x| x as f32).collect();
            let bf: Vec<f32> = fill(k * n, 12).iter().map(|&x| x as f32).collect();
            let a = if ta { MatRef::trans(&af, m) } else { MatRef::rows(&af, k) };
            let b = MatRef::rows(&bf, n);
            let mut want = vec![0f32; m * n];
            gemm(Par::Seq, m, n, k, a, b, MatMut::rows(&mut want, n), false);
            let got: Vec<std::sync::atomic::AtomicU32> = (0..m * n).map(|_| std::sync::atomic::AtomicU32::new(u32::MAX)).collect();
            let seen: Vec<std::sync::atomic::AtomicU32> = (0..m * n).map(|_| std::sync::atomic::AtomicU32::new(0)).collect();
            gemm_sink(Par::Pool(&pool), m, n, k, a, b, &|i0, j0, mr, nr, t, ld| {
                assert!(nr <= NC && mr <= MR);
                for i in 0..mr {
                    for j in 0..nr {
                        got[(i0 + i) * n + j0 + j].store(t[i * ld + j].to_bits(), std::sync::atomic::Ordering::Relaxed);
                        seen[(i0 + i) * n + j0 + j].fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    }
                }
            });
            for q in 0..m * n {
                assert_eq!(seen[q].load(std::sync::atomic::Ordering::Relaxed), 1, "{m}x{n}x{k}: element {q} seen");
                assert_eq!(got[q].load(std::sync::atomic::Ordering::Relaxed), want[q].to_bits(), "{m}x{n}x{k}: element {q}");
            }
        }
    }

    #[test]
    fn gemv_path_gives_dot_bits_for_every_row() {
        // The batch-1 path groups rows by four; each row must still equal `dot` bit for bit.
        let (m, k) = (7, 1037);
        let af: Vec<f32> = fill(m * k, 5).iter().map(|&x| x as f32).collect();
        let xf: Vec<f32> = fill(k, 6).iter().map(|&x| x as f32).collect();
        let mut y = vec![0f32; m];
        gemm(Par::Seq, m, 1, k, MatRef::rows(&af, k), MatRef::rows(&xf, 1), MatMut::rows(&mut y, 1), false);
        for i in 0..m {
            assert_eq!(y[i].to_bits(), dot(&af[i * k..(i + 1) * k], &xf).to_bits(), "row {i}");
        }
    }

    #[test]
    fn gemv_skipping_zero_blocks_keeps_dot_bits() {
        // After a ReLU whole 16-value pieces of x are zero and the batch-1/2 path skips their
        // weights; every row must still equal the full `dot` bit for bit, for ±0 alike.
        let (m, k) = (9, 32 * 12 + 7);
        let af: Vec<f32> = fill(m * k, 7).iter().map(|&x| x as f32).collect();
        let mut xs: Vec<f32> = fill(2 * k, 8).iter().map(|&x| x as f32).collect();
        for (q, piece) in xs[..k].chunks_mut(16).enumerate() {
            match q % 5 {
                0 => piece.fill(0.0),              // 16-value pieces zero on either half of a 32-block
                1 => piece.fill(-0.0),             // negative zeros count as zeros
                2 if q % 3 == 0 => piece[3] = 0.0, // a lone zero: the piece is still read
                _ => {}
            }
        }
        xs[k + 32..k + 96].fill(0.0); // the second column: two whole 32-blocks zero
        xs[k - 3] = 0.0; // a zero in the tail
        let mut blocks = Vec::new();
        if has_avx512() {
            unsafe { avx512::nonzero_blocks(&xs[k..2 * k], &mut blocks) };
            assert_eq!(blocks.len(), k / 32 - 2, "two zero blocks dropped");
            assert!(blocks.iter().all(|&e| e & 3 == 3 && e >> 2 != 1 && e >> 2 != 2));
        }
        let mut y = vec![0f32; m * 2];
        gemm(Par::Seq, m, 2, k, MatRef::rows(&af, k), MatRef::trans(&xs, k), MatMut::rows(&mut y, 2), false);
        for i in 0..m {
            for j in 0..2 {
                let want = dot(&af[i * k..(i + 1) * k], &xs[j * k..(j + 1) * k]);
                assert_eq!(y[i * 2 + j].to_bits(), want.to_bits(), "row {i}, column {j}");
            }
        }
    }

    #[test]
    fn f32_fast_path_matches_f64_and_is_thread_count_invariant() {
        let (m, n, k) = (75, 96, 530);
        let ad = fill(m * k, 3);
        let bd = fill(k * n, 4);
        let want = naive(m, n, k, MatRef::rows(&ad, k), MatRef::rows(&bd, n));
        let af: Vec<f32> = ad.iter().map(|&x| x as f32).collect();
        let bf: Vec<f32> = bd.iter().map(|&x| x as f32).collect();
        let mut c1 = vec![0f32; m * n];
        gemm(Par::Seq, m, n, k, MatRef::rows(&af, k), MatRef::rows(&bf, n), MatMut::rows(&mut c1, n), false);
        let pool = ThreadPool::new(3).unwrap();
        let mut c3 = vec![0f32; m * n];
        gemm(Par::Pool(&pool), m, n, k, MatRef::rows(&af, k), MatRef::rows(&bf, n), MatMut::rows(&mut c3, n), false);
        for ((x, y), w) in c1.iter().zip(&c3).zip(&want) {
            assert_eq!(x.to_bits(), y.to_bits());
            assert!((*x as f64 - w).abs() < 1e-3);
        }
    }
}
