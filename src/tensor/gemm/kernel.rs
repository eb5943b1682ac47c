//! The tile kernels and their stores: the portable `MR×NR` kernel (also the `f64` path of the
//! gradient checks), storing a tile with or without the epilogue, and which kernel this CPU uses.

use super::*;

/// Where a finished tile goes in C: rows `i < mr` and columns `j < nr` at `c + i·rs + j·cs`,
/// added to what C holds when `acc`.
#[derive(Clone, Copy)]
pub(super) struct TileDest<T> {
    pub(super) c: *mut T,
    pub(super) rs: usize,
    pub(super) cs: usize,
    pub(super) mr: usize,
    pub(super) nr: usize,
    pub(super) acc: bool,
}

/// Stores a tile where `to` says.
#[inline(always)]
pub(super) unsafe fn store_tile<T: Real>(tile: &[T; MR * NR], to: &TileDest<T>) {
    let TileDest { c, rs: crs, cs: ccs, mr, nr, acc } = *to;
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

/// [`store_tile`] with the epilogue of the tile at row `i0`, column `j0` of C (its bias entries).
#[inline(always)]
pub(super) unsafe fn store_tile_ep<T: Real>(tile: &[T; MR * NR], to: &TileDest<T>, i0: usize, j0: usize, ep: &Epilogue<T>) {
    let TileDest { c, rs: crs, cs: ccs, mr, nr, acc } = *to;
    for i in 0..mr {
        for j in 0..nr {
            let o = c.add(i * crs + j * ccs);
            let v = if acc { *o + tile[i * NR + j] } else { tile[i * NR + j] };
            *o = finish(v, i0 + i, j0 + j, ep);
        }
    }
}

/// The portable tile kernel (also the `f64` path used by gradient checks).
pub(super) unsafe fn generic_kernel<T: Real>(kc: usize, a: &[*const T; MR], csa: isize, b: *const T, out: &TileOut<T>) {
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
