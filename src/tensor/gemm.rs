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

/// Packs rows `ic..ic+mc`, columns `pc..pc+kc` of an implicit A into `MR`-row panels
/// `[panel][kk][MR]` at `out` (rows past `mc` in the last panel may hold anything finite).
pub type APacker<'a, T> = &'a (dyn Fn(usize, usize, usize, usize, *mut T) + Sync);

/// `C[m,n] = A·B` (or `+=`) where A exists only through `pack_a` (e.g. the im2row matrix of a
/// convolution, read straight from the input). Rows of C are split across threads.
pub fn gemm_implicit_a<T: Real>(par: Par, m: usize, n: usize, k: usize, pack_a: APacker<T>, b: MatRef<T>, c: MatMut<T>, accumulate: bool) {
    check_bounds("B", b.data.len(), k, n, b.rs, b.cs);
    check_bounds("C", c.data.len(), m, n, c.rs, c.cs);
    if m == 0 || n == 0 {
        return;
    }
    let (crs, ccs) = (c.rs, c.cs);
    let cp = SharedMut(c.data.as_mut_ptr());
    let none = MatRef { data: &[], rs: 1, cs: 1 };
    let kernel = T::fast_kernel().unwrap_or(generic_kernel::<T>);
    // SAFETY: bounds checked above; threads get disjoint row ranges.
    par.for_ranges(m, MR, &|rows| unsafe {
        gemm_seq(kernel, rows, 0..n, k, none, Some(pack_a), BSrc::View(b), cp, crs, ccs, accumulate, Epilogue::none(), None)
    });
}

/// Receives finished blocks of a product instead of a C matrix: `(i0, j0, rows, cols, data,
/// ld)` is the block `C[i0..i0+rows, j0..j0+cols]`, element `(i, j)` at `data[i·ld + j]` (e.g.
/// to apply Adam to a weight gradient while it is in cache, without ever storing it).
pub type TileSink<'a, T> = &'a (dyn Fn(usize, usize, usize, usize, &[T], usize) + Sync);

/// The blocks of `A[m,k]·B[k,n]` handed to `sink` (each element once, on one thread, with the
/// bits [`gemm`] would store). With `k ≤ KC` (a weight gradient at batch ≤ 256) the blocks are
/// strips of `MR` rows and up to `NC` columns, so the sink sees long row runs.
pub fn gemm_sink<T: Real>(par: Par, m: usize, n: usize, k: usize, a: MatRef<T>, b: MatRef<T>, sink: TileSink<T>) {
    check_bounds("A", a.data.len(), m, k, a.rs, a.cs);
    check_bounds("B", b.data.len(), k, n, b.rs, b.cs);
    if m == 0 || n == 0 {
        return;
    }
    assert!(k > 0, "gemm_sink: k = 0");
    let kernel = T::fast_kernel().unwrap_or(generic_kernel::<T>);
    let none = Epilogue::none();
    let c = SharedMut(std::ptr::null_mut());
    // SAFETY: bounds checked above; no C is written (crs = ccs = 0 route every tile to the sink).
    let run = |rows: std::ops::Range<usize>, cols: std::ops::Range<usize>| unsafe {
        if k <= KC {
            gemm_strips(kernel, rows, cols, k, a, b, sink)
        } else {
            gemm_seq(kernel, rows, cols, k, a, None, BSrc::View(b), c, 0, 0, false, none, Some(sink))
        }
    };
    if m >= n {
        par.for_ranges(m, MR, &|rows| run(rows, 0..n));
    } else {
        par.for_ranges(n, NR, &|cols| run(0..m, cols));
    }
}

/// Rows `rows` of `A[·, k]·B[k, n]`, B packed by [`pack_b_full`] and `k ≤ KC`, handed to
/// `sink(i0, mr, strip, ld)` in row order as strips of `mr ≤ MR` whole rows (`strip[i·ld + j]`),
/// on the calling thread, with the bits [`gemm`] would store.
///
/// # Safety
/// `A` must hold rows `rows` (`A(i, p)` at `a.data[i·rs + p·cs]`, bounds not checked here).
pub unsafe fn gemm_rows_sink<T: Real>(
    rows: std::ops::Range<usize>,
    n: usize,
    k: usize,
    a: MatRef<T>,
    b_packed: &[T],
    sink: &mut dyn FnMut(usize, usize, &[T], usize),
) {
    assert!(k <= KC && k > 0 && b_packed.len() >= packed_b_len(k, n), "gemm_rows_sink: k must be in 1..=KC, B packed for [k, n]");
    let kernel = T::fast_kernel().unwrap_or(generic_kernel::<T>);
    let ld = n.div_ceil(NR) * NR;
    ACC.with(|cell| {
        let mut buf = cell.borrow_mut();
        let strip = typed_scratch::<T>(&mut buf, MR * ld).as_mut_ptr();
        let mut ir = rows.start;
        while ir < rows.end {
            let mr = MR.min(rows.end - ir);
            let (ptrs, csa) = a_pointers(a, false, std::ptr::null(), ir, ir, mr, 0, k);
            for p in 0..n.div_ceil(NR) {
                // Panel p of the packed B: block jc = p·NR rounded down to NC, then its panel.
                let (jc, q) = (p * NR / NC * NC, p % (NC / NR));
                let bp = b_packed.as_ptr().add(jc * k + q * k * NR);
                kernel(k, &ptrs, csa, bp, &TileOut { c: strip.add(p * NR), rs: ld, ..TileOut::buffer(strip) });
            }
            sink(ir, mr, std::slice::from_raw_parts(strip, MR * ld), ld);
            ir += MR;
        }
    });
}

/// [`gemm_sink`] for one k block: for each `MR`-row tile, all panels of an `NC` column block
/// go into one strip, handed over whole.
unsafe fn gemm_strips<T: Real>(
    kernel: TileKernel<T>,
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
    k: usize,
    a: MatRef<T>,
    b: MatRef<T>,
    sink: TileSink<T>,
) {
    let pack_a_block = a.cs != 1 && a.rs == 1;
    PACK.with(|cell| {
        PACK_A.with(|cell_a| {
            ACC.with(|cell_s| {
                let grow = |v: &mut Vec<f64>, n: usize| typed_scratch::<T>(v, n).as_mut_ptr();
                let packed = grow(&mut cell.borrow_mut(), KC * NC);
                let packed_a = grow(&mut cell_a.borrow_mut(), if pack_a_block { KC * MC } else { 0 });
                let strip = grow(&mut cell_s.borrow_mut(), MR * NC);
                let mut jc = cols.start;
                while jc < cols.end {
                    let nc = NC.min(cols.end - jc);
                    pack_b(b, 0, k, jc, nc, packed);
                    let mut ic = rows.start;
                    while ic < rows.end {
                        let mc = MC.min(rows.end - ic);
                        if pack_a_block {
                            pack_a_trans(a, ic, mc, 0, k, packed_a);
                        }
                        let mut ir = ic;
                        while ir < ic + mc {
                            let mr = MR.min(ic + mc - ir);
                            let (ptrs, csa) = a_pointers(a, pack_a_block, packed_a, ic, ir, mr, 0, k);
                            for p in 0..nc.div_ceil(NR) {
                                let out = TileOut { c: strip.add(p * NR), rs: NC, ..TileOut::buffer(strip) };
                                kernel(k, &ptrs, csa, packed.add(p * k * NR), &out);
                            }
                            sink(ir, jc, mr, nc, std::slice::from_raw_parts(strip, MR * NC), NC);
                            ir += MR;
                        }
                        ic += mc;
                    }
                    jc += nc;
                }
            })
        })
    });
}

/// The kernel's row pointers and k stride for the tile at row `ir` of the block at `ic`:
/// into the packed panel, or into A itself (rows past `mr` repeat the last valid row; their
/// results are dropped).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn a_pointers<T: Real>(
    a: MatRef<T>,
    packed: bool,
    packed_a: *const T,
    ic: usize,
    ir: usize,
    mr: usize,
    pc: usize,
    kc: usize,
) -> ([*const T; MR], isize) {
    let mut ptrs = [std::ptr::null::<T>(); MR];
    if packed {
        // Row i of the panel is at offset i, one k step is MR values on.
        let panel = packed_a.add((ir - ic) * kc);
        for (i, p) in ptrs.iter_mut().enumerate() {
            *p = panel.add(i);
        }
        (ptrs, MR as isize)
    } else {
        for (i, p) in ptrs.iter_mut().enumerate() {
            *p = a.data.as_ptr().add((ir + i.min(mr - 1)) * a.rs + pc * a.cs);
        }
        (ptrs, a.cs as isize)
    }
}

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

/// `C[m,n] = A[m,k]·B[k,n]`, or `C += A·B` when `accumulate`.
///
/// Panics if a view is too short for its shape (an internal invariant: layers check shapes first).
pub fn gemm<T: Real>(par: Par, m: usize, n: usize, k: usize, a: MatRef<T>, b: MatRef<T>, c: MatMut<T>, accumulate: bool) {
    gemm_ex(par, m, n, k, a, b, c, accumulate, Epilogue::none())
}

/// [`gemm`] followed by an [`Epilogue`] (fused into the store of each tile).
#[allow(clippy::too_many_arguments)]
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
    let cptr = c.data.as_mut_ptr();
    let cp = SharedMut(cptr);
    let work = m * n * k.max(1);
    let par = if work < 64 * 64 * 64 { Par::Seq } else { par };
    // SAFETY (all three): bounds checked above; threads get disjoint row or column ranges.
    if n <= 2 && a.cs == 1 {
        par.for_ranges(m, 16, &|rows| unsafe { gemm_raw(rows, 0..n, k, a, b, cp.ptr(), crs, ccs, accumulate, ep) });
    } else if m >= n {
        par.for_ranges(m, MR, &|rows| unsafe { gemm_raw(rows, 0..n, k, a, b, cp.ptr(), crs, ccs, accumulate, ep) });
    } else {
        par.for_ranges(n, NR, &|cols| unsafe { gemm_raw(0..m, cols, k, a, b, cp.ptr(), crs, ccs, accumulate, ep) });
    }
}

/// The block `C[rows, cols]` of `A·B` on the calling thread (for kernels that parallelise
/// around the product themselves).
///
/// # Safety
/// `C` must be valid for every `(i, j)` in the block at `c + i*crs + j*ccs`, `A` and `B` must
/// hold the full `[rows.end, k]` and `[k, cols.end]` views, and no other thread may touch the block.
#[allow(clippy::too_many_arguments)]
pub unsafe fn gemm_raw<T: Real>(
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
    k: usize,
    a: MatRef<T>,
    b: MatRef<T>,
    c: *mut T,
    crs: usize,
    ccs: usize,
    accumulate: bool,
    ep: Epilogue<T>,
) {
    if rows.is_empty() || cols.is_empty() {
        return;
    }
    if cols.end - cols.start <= 2 && a.cs == 1 {
        gemv_rows(rows, cols, k, a, b, c, crs, ccs, accumulate, ep);
    } else {
        let kernel = T::fast_kernel().unwrap_or(generic_kernel::<T>);
        gemm_seq(kernel, rows, cols, k, a, None, BSrc::View(b), SharedMut(c), crs, ccs, accumulate, ep, None);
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

/// Where the kernel's B panels come from: packed per block from a view, or packed once up front
/// by [`pack_b_full`] (for a B shared by many products, e.g. a convolution's weights).
#[derive(Clone, Copy)]
enum BSrc<'a, T> {
    View(MatRef<'a, T>),
    Packed(&'a [T]),
}

/// Rows of C accumulated at a time in the contiguous scratch of a strided C (see `gemm_seq`).
const SCRATCH_ROWS: usize = 8 * MC;

#[allow(clippy::too_many_arguments)]
unsafe fn gemm_seq<T: Real>(
    kernel: TileKernel<T>,
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
    k: usize,
    a: MatRef<T>,
    pack_a: Option<APacker<T>>,
    b: BSrc<T>,
    c: SharedMut<T>,
    crs: usize,
    ccs: usize,
    accumulate: bool,
    ep: Epilogue<T>,
    sink: Option<TileSink<T>>,
) {
    if k == 0 {
        assert!(sink.is_none(), "gemm: a tile sink needs k > 0");
        for i in rows.clone() {
            for j in cols.clone() {
                let o = c.0.add(i * crs + j * ccs);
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
                                        let (ptrs, csa) = a_pointers(a, pack_a_block, packed_a, ic, ir, mr, pc, kc);
                                        let c0 = c.0.add(ir * crs + (jc + p * NR) * ccs);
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
                                            } else if last && ep.is_none() {
                                                store_tile(s, mr, nr, c0, crs, ccs, false);
                                            } else if last {
                                                store_tile_ep(s, mr, nr, c0, crs, ccs, false, ir, jc + p * NR, &ep);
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
                                            if last && !ep.is_none() {
                                                store_tile_ep(&tile, mr, nr, c0, crs, ccs, acc, ir, jc + p * NR, &ep);
                                            } else {
                                                store_tile(&tile, mr, nr, c0, crs, ccs, acc);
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

/// Length of [`pack_b_full`]'s output for a `[k, n]` B.
pub fn packed_b_len(k: usize, n: usize) -> usize {
    n.div_ceil(NR) * NR * k
}

/// Packs all of `B[k, n]` the way the kernel reads it, `[NC block][KC block][panel][kk][NR]`,
/// so that many products with the same B (one per im2row chunk) skip their own packing.
pub fn pack_b_full<T: Real>(b: MatRef<T>, k: usize, n: usize, out: &mut [T]) {
    pack_b_full_par(Par::Seq, b, k, n, out)
}

/// [`pack_b_full`] with its k blocks shared among the pool's threads (e.g. a layer input
/// `xᵀ` that every thread's share of the product reads).
pub fn pack_b_full_par<T: Real>(par: Par, b: MatRef<T>, k: usize, n: usize, out: &mut [T]) {
    check_bounds("B", b.data.len(), k, n, b.rs, b.cs);
    assert!(out.len() >= packed_b_len(k, n), "pack_b_full: output too short");
    let o = SharedMut(out.as_mut_ptr());
    let par = if k * n < 1 << 15 { Par::Seq } else { par };
    par.for_ranges(k.div_ceil(KC), 1, &|blocks| {
        for blk in blocks {
            let (pc, mut jc) = (blk * KC, 0);
            let kc = KC.min(k - pc);
            while jc < n {
                let nc = NC.min(n - jc);
                // SAFETY: bounds checked above; each (jc, pc) block lies inside `out` (offsets as
                // in gemm_seq) and is written by one thread.
                unsafe { pack_b(b, pc, kc, jc, nc, o.ptr().add(jc * k + pc * nc.div_ceil(NR) * NR)) };
                jc += nc;
            }
        }
    });
}

/// [`gemm_raw`] with B given as [`pack_b_full`]'s output for `[k, n]`: `C[rows, 0..n]`.
///
/// # Safety
/// As [`gemm_raw`].
#[allow(clippy::too_many_arguments)]
pub unsafe fn gemm_raw_packed_b<T: Real>(
    rows: std::ops::Range<usize>,
    n: usize,
    k: usize,
    a: MatRef<T>,
    b_packed: &[T],
    c: *mut T,
    crs: usize,
    ccs: usize,
    accumulate: bool,
    ep: Epilogue<T>,
) {
    if rows.is_empty() || n == 0 {
        return;
    }
    let kernel = T::fast_kernel().unwrap_or(generic_kernel::<T>);
    gemm_seq(kernel, rows, 0..n, k, a, None, BSrc::Packed(b_packed), SharedMut(c), crs, ccs, accumulate, ep, None);
}

/// Packs `A[ic..ic+mc, pc..pc+kc]` of a transposed A (`rs = 1`) into `MR`-row panels
/// `[panel][kk][MR]`; rows past `mc` repeat the last row (their results are dropped).
unsafe fn pack_a_trans<T: Real>(a: MatRef<T>, ic: usize, mc: usize, pc: usize, kc: usize, out: *mut T) {
    let src = a.data.as_ptr();
    for panel in 0..mc.div_ceil(MR) {
        let i0 = ic + panel * MR;
        let mr = MR.min(ic + mc - i0);
        let dst = out.add(panel * kc * MR);
        for kk in 0..kc {
            let s = src.add((pc + kk) * a.cs + i0);
            let d = dst.add(kk * MR);
            if mr == MR {
                *(d as *mut [T; MR]) = *(s as *const [T; MR]);
            } else {
                for i in 0..MR {
                    *d.add(i) = *s.add(i.min(mr - 1));
                }
            }
        }
    }
}

/// Packs `B[pc..pc+kc, jc..jc+nc]` into panels `[panel][kk][NR]`, zero-padding past `nc`.
unsafe fn pack_b<T: Real>(b: MatRef<T>, pc: usize, kc: usize, jc: usize, nc: usize, out: *mut T) {
    #[cfg(target_arch = "x86_64")]
    if has_avx512() {
        // SAFETY: the CPU has AVX-512F; the copies are the same, in 64-byte moves.
        return pack_b_avx512(b, pc, kc, jc, nc, out);
    }
    pack_b_body(b, pc, kc, jc, nc, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn pack_b_avx512<T: Real>(b: MatRef<T>, pc: usize, kc: usize, jc: usize, nc: usize, out: *mut T) {
    pack_b_body(b, pc, kc, jc, nc, out)
}

#[inline(always)]
unsafe fn pack_b_body<T: Real>(b: MatRef<T>, pc: usize, kc: usize, jc: usize, nc: usize, out: *mut T) {
    let src = b.data.as_ptr();
    for p in 0..nc.div_ceil(NR) {
        let j0 = jc + p * NR;
        let w = NR.min(jc + nc - j0);
        let dst = out.add(p * kc * NR);
        if b.cs == 1 && w == NR {
            // Fixed-size copies compile to vector moves (a libc memcpy call per 128 bytes cost
            // more than the copy).
            for kk in 0..kc {
                let s = src.add((pc + kk) * b.rs + j0) as *const [T; NR];
                *(dst.add(kk * NR) as *mut [T; NR]) = *s;
            }
        } else if b.cs == 1 {
            for kk in 0..kc {
                let s = src.add((pc + kk) * b.rs + j0);
                let d = dst.add(kk * NR);
                for j in 0..NR {
                    *d.add(j) = if j < w { *s.add(j) } else { T::ZERO };
                }
            }
        } else if b.rs == 1 {
            // Transposed B (e.g. Wᵀ of a convolution): read each source row contiguously.
            for j in 0..NR {
                if j < w {
                    let s = src.add((j0 + j) * b.cs + pc);
                    for kk in 0..kc {
                        *dst.add(kk * NR + j) = *s.add(kk);
                    }
                } else {
                    for kk in 0..kc {
                        *dst.add(kk * NR + j) = T::ZERO;
                    }
                }
            }
        } else {
            for kk in 0..kc {
                let d = dst.add(kk * NR);
                for j in 0..NR {
                    *d.add(j) = if j < w { *src.add((pc + kk) * b.rs + (j0 + j) * b.cs) } else { T::ZERO };
                }
            }
        }
    }
}

#[inline(always)]
unsafe fn store_tile<T: Real>(tile: &[T; MR * NR], mr: usize, nr: usize, c: *mut T, crs: usize, ccs: usize, acc: bool) {
    if crs == 1 && ccs != 1 {
        // Transposed C (e.g. a weight gradient stored as dWᵀ): contiguous runs down each column.
        for j in 0..nr {
            let cj = c.add(j * ccs);
            for i in 0..mr {
                let o = cj.add(i);
                let t = tile[i * NR + j];
                *o = if acc { *o + t } else { t };
            }
        }
        return;
    }
    for i in 0..mr {
        let row = &tile[i * NR..i * NR + nr];
        let ci = c.add(i * crs);
        if ccs == 1 && nr == NR {
            let out = &mut *(ci as *mut [T; NR]);
            let row = &*(row.as_ptr() as *const [T; NR]);
            if acc {
                for j in 0..NR {
                    out[j] += row[j];
                }
            } else {
                *out = *row;
            }
        } else if ccs == 1 {
            let out = std::slice::from_raw_parts_mut(ci, nr);
            if acc {
                for (o, &t) in out.iter_mut().zip(row) {
                    *o += t;
                }
            } else {
                out.copy_from_slice(row);
            }
        } else {
            for (j, &t) in row.iter().enumerate() {
                let o = ci.add(j * ccs);
                *o = if acc { *o + t } else { t };
            }
        }
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn store_tile_ep<T: Real>(
    tile: &[T; MR * NR],
    mr: usize,
    nr: usize,
    c: *mut T,
    crs: usize,
    ccs: usize,
    acc: bool,
    i0: usize,
    j0: usize,
    ep: &Epilogue<T>,
) {
    for i in 0..mr {
        for j in 0..nr {
            let o = c.add(i * crs + j * ccs);
            let v = if acc { *o + tile[i * NR + j] } else { tile[i * NR + j] };
            *o = finish(v, i0 + i, j0 + j, ep);
        }
    }
}

/// The portable tile kernel (also the `f64` path used by gradient checks).
unsafe fn generic_kernel<T: Real>(kc: usize, a: &[*const T; MR], csa: isize, b: *const T, out: &TileOut<T>) {
    let mut c = [[T::ZERO; NR]; MR];
    for p in 0..kc {
        let bp = std::slice::from_raw_parts(b.add(p * NR), NR);
        for i in 0..MR {
            let ai = *a[i].offset(p as isize * csa);
            for j in 0..NR {
                c[i][j] = ai.mul_add(bp[j], c[i][j]);
            }
        }
    }
    for (i, row) in c.iter().enumerate().take(out.mr) {
        for (j, &t) in row.iter().enumerate() {
            let o = out.c.add(i * out.rs + j);
            let mut v = if out.acc { *o + t } else { t };
            if !out.row_bias.is_null() {
                v += *out.row_bias.add(i);
            }
            if !out.col_bias.is_null() {
                v += *out.col_bias.add(j);
            }
            if out.relu && v < T::ZERO {
                v = T::ZERO;
            }
            *o = v;
        }
    }
}

/// `C[rows, cols]` for at most two columns, as dot products of contiguous rows of A with columns of B.
#[allow(clippy::too_many_arguments)]
unsafe fn gemv_rows<T: Real>(
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
    k: usize,
    a: MatRef<T>,
    b: MatRef<T>,
    c: *mut T,
    crs: usize,
    ccs: usize,
    accumulate: bool,
    ep: Epilogue<T>,
) {
    #[cfg(target_arch = "x86_64")]
    if b.rs == 1 && f32_dot_fast::<T>().is_some() {
        // Four rows per pass: acting at batch 1 is a read of the linear weights, and four
        // streams in flight draw about twice the memory bandwidth of one. Pieces of the weight
        // rows that meet only zeros of x are not read. Same bits as `dot`.
        for j in cols {
            let bcol = std::slice::from_raw_parts(b.data.as_ptr().add(j * b.cs) as *const f32, k);
            let mut blocks = GEMV_BLOCKS.take();
            avx512::nonzero_blocks(bcol, &mut blocks);
            let mut i = rows.start;
            while i < rows.end {
                let n = (rows.end - i).min(4);
                let row = |r: usize| std::slice::from_raw_parts(a.data.as_ptr().add((i + r.min(n - 1)) * a.rs) as *const f32, k);
                let s4 = avx512::dot4_skipping_zeros([row(0), row(1), row(2), row(3)], bcol, &blocks);
                for (r, &s) in s4.iter().enumerate().take(n) {
                    let s = T::from_f32(s);
                    let o = c.add((i + r) * crs + j * ccs);
                    *o = finish(if accumulate { *o + s } else { s }, i + r, j, &ep);
                }
                i += n;
            }
            GEMV_BLOCKS.set(blocks);
        }
        return;
    }
    for j in cols {
        for i in rows.clone() {
            let ar = std::slice::from_raw_parts(a.data.as_ptr().add(i * a.rs), k);
            let bcol = b.data.as_ptr().add(j * b.cs);
            let s = if b.rs == 1 { dot(ar, std::slice::from_raw_parts(bcol, k)) } else { dot_strided(ar, bcol, b.rs) };
            let o = c.add(i * crs + j * ccs);
            *o = finish(if accumulate { *o + s } else { s }, i, j, &ep);
        }
    }
}

thread_local! {
    /// The non-zero 32-value blocks of the vector of the gemv running on this thread.
    static GEMV_BLOCKS: std::cell::Cell<Vec<u32>> = const { std::cell::Cell::new(Vec::new()) };
}

/// Dot product with 16 independent partial sums (vectorisable, fixed order).
#[inline]
pub fn dot<T: Real>(a: &[T], b: &[T]) -> T {
    if let Some(f) = f32_dot_fast::<T>() {
        // SAFETY: only returned for T = f32 on CPUs with AVX-512F.
        return unsafe { f(a, b) };
    }
    dot_portable(a, b)
}

fn dot_portable<T: Real>(a: &[T], b: &[T]) -> T {
    let mut acc = [T::ZERO; 16];
    let chunks = a.len() / 16;
    for c in 0..chunks {
        let (x, y) = (&a[c * 16..c * 16 + 16], &b[c * 16..c * 16 + 16]);
        for l in 0..16 {
            acc[l] = x[l].mul_add(y[l], acc[l]);
        }
    }
    let mut s = T::ZERO;
    for i in chunks * 16..a.len() {
        s = a[i].mul_add(b[i], s);
    }
    for v in acc {
        s += v;
    }
    s
}

unsafe fn dot_strided<T: Real>(a: &[T], b: *const T, rs: usize) -> T {
    let mut s = T::ZERO;
    for (i, &x) in a.iter().enumerate() {
        s = x.mul_add(*b.add(i * rs), s);
    }
    s
}

type DotFn<T> = unsafe fn(&[T], &[T]) -> T;

fn f32_dot_fast<T: Real>() -> Option<DotFn<T>> {
    #[cfg(target_arch = "x86_64")]
    {
        if std::any::TypeId::of::<T>() == std::any::TypeId::of::<f32>() && has_avx512() {
            let f: DotFn<f32> = avx512::dot;
            // SAFETY: T is f32 (checked above), so the function types are identical.
            return Some(unsafe { std::mem::transmute::<DotFn<f32>, DotFn<T>>(f) });
        }
    }
    None
}

/// Whether the AVX-512 kernels are used on this CPU (`NAVRL_NO_AVX512=1` disables them).
pub fn has_avx512() -> bool {
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            std::env::var_os("NAVRL_NO_AVX512").is_none() && std::is_x86_feature_detected!("avx512f")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}

/// The AVX-512 `f32` tile kernel when the CPU has it.
pub fn f32_fast_kernel() -> Option<TileKernel<f32>> {
    #[cfg(target_arch = "x86_64")]
    {
        if has_avx512() {
            return Some(avx512::kernel);
        }
    }
    None
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{TileOut, MR, NR};
    use std::arch::x86_64::*;

    /// 12×32 tile: 24 accumulators, 2 loads of B and 12 broadcasts of A per step of k; the
    /// accumulators go to C (with the epilogue) straight from the registers.
    #[target_feature(enable = "avx512f")]
    pub unsafe fn kernel(kc: usize, a: &[*const f32; MR], csa: isize, b: *const f32, out: &TileOut<f32>) {
        let mut c = [_mm512_setzero_ps(); 2 * MR];
        let mut pa = *a;
        for p in 0..kc {
            let b0 = _mm512_loadu_ps(b.add(p * NR));
            let b1 = _mm512_loadu_ps(b.add(p * NR + 16));
            for i in 0..MR {
                let ai = _mm512_set1_ps(*pa[i]);
                c[2 * i] = _mm512_fmadd_ps(ai, b0, c[2 * i]);
                c[2 * i + 1] = _mm512_fmadd_ps(ai, b1, c[2 * i + 1]);
                pa[i] = pa[i].offset(csa);
            }
        }
        let zero = _mm512_setzero_ps();
        for i in 0..MR {
            if i >= out.mr {
                break;
            }
            let row = out.c.add(i * out.rs);
            let (mut v0, mut v1) = (c[2 * i], c[2 * i + 1]);
            if out.acc {
                v0 = _mm512_add_ps(_mm512_loadu_ps(row), v0);
                v1 = _mm512_add_ps(_mm512_loadu_ps(row.add(16)), v1);
            }
            if !out.row_bias.is_null() {
                let r = _mm512_set1_ps(*out.row_bias.add(i));
                v0 = _mm512_add_ps(v0, r);
                v1 = _mm512_add_ps(v1, r);
            }
            if !out.col_bias.is_null() {
                v0 = _mm512_add_ps(v0, _mm512_loadu_ps(out.col_bias));
                v1 = _mm512_add_ps(v1, _mm512_loadu_ps(out.col_bias.add(16)));
            }
            if out.relu {
                // `v < 0 → 0` exactly as the scalar path: −0.0 and NaN pass through.
                v0 = _mm512_mask_mov_ps(v0, _mm512_cmp_ps_mask::<_CMP_LT_OQ>(v0, zero), zero);
                v1 = _mm512_mask_mov_ps(v1, _mm512_cmp_ps_mask::<_CMP_LT_OQ>(v1, zero), zero);
            }
            _mm512_storeu_ps(row, v0);
            _mm512_storeu_ps(row.add(16), v1);
        }
    }

    /// The 32-value blocks of `b` (whole blocks only) holding a non-zero, as `index << 2 | halves`
    /// with bit 0 (bit 1) set when the first (second) 16 values hold one. NaN counts as non-zero.
    #[target_feature(enable = "avx512f")]
    pub unsafe fn nonzero_blocks(b: &[f32], out: &mut Vec<u32>) {
        out.clear();
        let (pb, zero) = (b.as_ptr(), _mm512_setzero_ps());
        for q in 0..b.len() / 32 {
            let lo = _mm512_cmp_ps_mask::<_CMP_NEQ_UQ>(_mm512_loadu_ps(pb.add(q * 32)), zero) != 0;
            let hi = _mm512_cmp_ps_mask::<_CMP_NEQ_UQ>(_mm512_loadu_ps(pb.add(q * 32 + 16)), zero) != 0;
            let halves = lo as u32 | (hi as u32) << 1;
            if halves != 0 {
                out.push((q as u32) << 2 | halves);
            }
        }
    }

    /// [`dot`] of four rows with one vector, each with exactly `dot`'s operation order, reading
    /// only the 16-value pieces of the rows where `b` holds a non-zero (`blocks` from
    /// [`nonzero_blocks`] of `b`). A skipped piece would add `a·0 = ±0` to partial sums that
    /// start at +0, which leaves them unchanged (a sum turns −0 only by underflow), so the bits
    /// are `dot`'s for finite `a`.
    /// Acting reads the weights of the layers after a ReLU, where a quarter of those pieces
    /// (at random initialisation) multiply zeros only.
    #[target_feature(enable = "avx512f")]
    pub unsafe fn dot4_skipping_zeros(a: [&[f32]; 4], b: &[f32], blocks: &[u32]) -> [f32; 4] {
        let n = b.len();
        let pb = b.as_ptr();
        let pa = a.map(|r| r.as_ptr());
        let mut s0 = [_mm512_setzero_ps(); 4];
        let mut s1 = [_mm512_setzero_ps(); 4];
        for &e in blocks {
            let i = (e >> 2) as usize * 32;
            if e & 1 != 0 {
                let b0 = _mm512_loadu_ps(pb.add(i));
                for r in 0..4 {
                    s0[r] = _mm512_fmadd_ps(_mm512_loadu_ps(pa[r].add(i)), b0, s0[r]);
                }
            }
            if e & 2 != 0 {
                let b1 = _mm512_loadu_ps(pb.add(i + 16));
                for r in 0..4 {
                    s1[r] = _mm512_fmadd_ps(_mm512_loadu_ps(pa[r].add(i + 16)), b1, s1[r]);
                }
            }
        }
        let mut out = [0f32; 4];
        for r in 0..4 {
            let mut s = _mm512_reduce_add_ps(_mm512_add_ps(s0[r], s1[r]));
            for t in n / 32 * 32..n {
                s += a[r][t] * b[t];
            }
            out[r] = s;
        }
        out
    }

    #[target_feature(enable = "avx512f")]
    pub unsafe fn dot(a: &[f32], b: &[f32]) -> f32 {
        let n = a.len().min(b.len());
        let (pa, pb) = (a.as_ptr(), b.as_ptr());
        let mut s0 = _mm512_setzero_ps();
        let mut s1 = _mm512_setzero_ps();
        let mut i = 0;
        while i + 32 <= n {
            s0 = _mm512_fmadd_ps(_mm512_loadu_ps(pa.add(i)), _mm512_loadu_ps(pb.add(i)), s0);
            s1 = _mm512_fmadd_ps(_mm512_loadu_ps(pa.add(i + 16)), _mm512_loadu_ps(pb.add(i + 16)), s1);
            i += 32;
        }
        let mut s = _mm512_reduce_add_ps(_mm512_add_ps(s0, s1));
        while i < n {
            s += a[i] * b[i];
            i += 1;
        }
        s
    }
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
        unsafe { gemm_raw_packed_b(0..m, n, k, a, &packed, c.as_mut_ptr(), n, 1, false, ep) };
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
