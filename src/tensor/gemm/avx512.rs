//! The AVX-512 `f32` kernels: the 12×32 tile, the zero-skipping dot products of acting, the
//! plain dot product. Compiled for x86_64 only, used when the CPU has AVX-512.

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
