//! Packing: B into `KC×NR` panels (per block, or all of B once up front), a transposed A
//! into `MR`-row panels.

use super::*;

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

/// Packs `A[ic..ic+mc, pc..pc+kc]` of a transposed A (`rs = 1`) into `MR`-row panels
/// `[panel][kk][MR]`; rows past `mc` repeat the last row (their results are dropped).
pub(super) unsafe fn pack_a_trans<T: Real>(a: MatRef<T>, ic: usize, mc: usize, pc: usize, kc: usize, out: *mut T) {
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
pub(super) unsafe fn pack_b<T: Real>(b: MatRef<T>, pc: usize, kc: usize, jc: usize, nc: usize, out: *mut T) {
    #[cfg(target_arch = "x86_64")]
    if has_avx512() {
        // SAFETY: the CPU has AVX-512F; the copies are the same, in 64-byte moves.
        return pack_b_avx512(b, pc, kc, jc, nc, out);
    }
    pack_b_body(b, pc, kc, jc, nc, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
pub(super) unsafe fn pack_b_avx512<T: Real>(b: MatRef<T>, pc: usize, kc: usize, jc: usize, nc: usize, out: *mut T) {
    pack_b_body(b, pc, kc, jc, nc, out)
}

#[inline(always)]
pub(super) unsafe fn pack_b_body<T: Real>(b: MatRef<T>, pc: usize, kc: usize, jc: usize, nc: usize, out: *mut T) {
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
