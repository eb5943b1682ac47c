//! Products whose A exists only through a packer (implicit im2row) and products handed to a
//! sink block by block instead of a C matrix; the row-strip driver they share.

use super::*;

/// Packs rows `ic..ic+mc`, columns `pc..pc+kc` of an implicit A into `MR`-row panels
/// `[panel][kk][MR]` at `out` (rows past `mc` in the last panel may hold anything finite).
pub type APacker<'a, T> = &'a (dyn Fn(usize, usize, usize, usize, *mut T) + Sync);

/// `C[m,n] = A·B` (or `+=`) where A exists only through `pack_a` (e.g. the im2row matrix of a
/// convolution, read straight from the input). Rows of C are split across threads.
#[allow(clippy::too_many_arguments)] // BLAS's argument list, as gemm, with A's packer for A
pub fn gemm_implicit_a<T: Real>(par: Par, m: usize, n: usize, k: usize, pack_a: APacker<T>, b: MatRef<T>, c: MatMut<T>, accumulate: bool) {
    check_bounds("B", b.data.len(), k, n, b.rs, b.cs);
    check_bounds("C", c.data.len(), m, n, c.rs, c.cs);
    if m == 0 || n == 0 {
        return;
    }
    let (crs, ccs) = (c.rs, c.cs);
    let cp = SharedMut(c.data.as_mut_ptr());
    // SAFETY: bounds checked above; threads get disjoint row ranges.
    par.for_ranges(m, MR, &|rows| unsafe {
        let out = COut { ptr: cp.ptr(), rs: crs, cs: ccs, accumulate, ep: Epilogue::none() };
        gemm_seq(rows, 0..n, k, ASrc::Packer(pack_a), BSrc::View(b), Dest::C(out))
    });
}

/// Receives finished blocks of a product instead of a C matrix: `(i0, j0, rows, cols, data,
/// ld)` is the block `C[i0..i0+rows, j0..j0+cols]`, element `(i, j)` at `data[i·ld + j]` (e.g.
/// to apply Adam to a weight gradient while it is in cache, without ever storing it).
pub type TileSink<'a, T> = &'a (dyn Fn(usize, usize, usize, usize, &[T], usize) + Sync);

/// Receives the row strips of [`gemm_rows_sink`]: `(i0, mr, strip, ld)` holds rows
/// `i0..i0+mr`, element `(i, j)` at `strip[i·ld + j]`.
pub type StripSink<'a, T> = &'a mut dyn FnMut(usize, usize, &[T], usize);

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
    // SAFETY: bounds checked above; no C is written (every tile goes to the sink).
    let run = |rows: std::ops::Range<usize>, cols: std::ops::Range<usize>| unsafe {
        if k <= KC {
            gemm_strips(rows, cols, k, a, b, sink)
        } else {
            gemm_seq(rows, cols, k, ASrc::View(a), BSrc::View(b), Dest::Sink(sink))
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
pub unsafe fn gemm_rows_sink<T: Real>(rows: std::ops::Range<usize>, n: usize, k: usize, a: MatRef<T>, b_packed: &[T], sink: StripSink<T>) {
    assert!(k <= KC && k > 0 && b_packed.len() >= packed_b_len(k, n), "gemm_rows_sink: k must be in 1..=KC, B packed for [k, n]");
    let kernel = T::fast_kernel().unwrap_or(generic_kernel::<T>);
    let ld = n.div_ceil(NR) * NR;
    ACC.with(|cell| {
        let mut buf = cell.borrow_mut();
        let strip = typed_scratch::<T>(&mut buf, MR * ld).as_mut_ptr();
        let mut ir = rows.start;
        while ir < rows.end {
            let mr = MR.min(rows.end - ir);
            let (ptrs, csa) = a_pointers(a, None, ir, ir, mr, 0, k);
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
pub(super) unsafe fn gemm_strips<T: Real>(
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
    k: usize,
    a: MatRef<T>,
    b: MatRef<T>,
    sink: TileSink<T>,
) {
    let kernel = T::fast_kernel().unwrap_or(generic_kernel::<T>);
    let pack_a_block = a.cs != 1 && a.rs == 1;
    PACK.with(|cell| {
        PACK_A.with(|cell_a| {
            ACC.with(|cell_s| {
                let grow = |v: &mut Vec<f64>, n: usize| typed_scratch::<T>(v, n).as_mut_ptr();
                let packed = grow(&mut cell.borrow_mut(), KC * NC);
                let packed_a = grow(&mut cell_a.borrow_mut(), if pack_a_block { KC * MC } else { 0 });
                let strip = grow(&mut cell_s.borrow_mut(), MR * NC);
                let a_panel = pack_a_block.then_some(packed_a as *const T);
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
                            let (ptrs, csa) = a_pointers(a, a_panel, ic, ir, mr, 0, k);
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
/// into the block's packed panels `packed_a` when A was packed, or into A itself (rows past
/// `mr` repeat the last valid row; their results are dropped).
#[inline(always)]
pub(super) unsafe fn a_pointers<T: Real>(
    a: MatRef<T>,
    packed_a: Option<*const T>,
    ic: usize,
    ir: usize,
    mr: usize,
    pc: usize,
    kc: usize,
) -> ([*const T; MR], isize) {
    let mut ptrs = [std::ptr::null::<T>(); MR];
    if let Some(packed_a) = packed_a {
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
