//! Dot products: the one- and two-column products of acting (`gemv_rows`) and the
//! fixed-order vectorisable dot product.

use super::*;

/// `C[rows, cols]` for at most two columns, as dot products of contiguous rows of A with columns of B.
pub(super) unsafe fn gemv_rows<T: Real>(
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
    k: usize,
    a: MatRef<T>,
    b: MatRef<T>,
    out: &COut<T>,
) {
    let COut { ptr: c, rs: crs, cs: ccs, accumulate, ep } = *out;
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

pub(super) fn dot_portable<T: Real>(a: &[T], b: &[T]) -> T {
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

pub(super) unsafe fn dot_strided<T: Real>(a: &[T], b: *const T, rs: usize) -> T {
    let mut s = T::ZERO;
    for (i, &x) in a.iter().enumerate() {
        s = x.mul_add(*b.add(i * rs), s);
    }
    s
}

pub(super) type DotFn<T> = unsafe fn(&[T], &[T]) -> T;

pub(super) fn f32_dot_fast<T: Real>() -> Option<DotFn<T>> {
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
