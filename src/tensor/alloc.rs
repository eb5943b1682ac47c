//! Zeroed buffers backed by transparent huge pages where the kernel offers them.
//!
//! The learner's big buffers (parameters, gradients, Adam moments, target, im2row matrices:
//! up to ~100 MB each for the 160×128 Rainbow net) are streamed through every step. With 4 KB
//! pages each pass over them misses the TLB every few cache lines; 2 MB pages remove most of
//! those misses. Linux's default THP mode is `madvise`, so the buffers ask for it; elsewhere
//! (or when THP is off) this is a plain zeroed allocation.

use super::real::Real;

/// Buffers smaller than this are left on normal pages.
const HUGE_MIN_BYTES: usize = 4 << 20;

/// `n` zeros, on huge pages when the OS allows it.
pub fn zeroed<T: Real>(n: usize) -> Vec<T> {
    // `vec![0; n]` is a calloc: large blocks arrive untouched from mmap, so the advice below
    // takes effect at the first write.
    let mut v = vec![T::ZERO; n];
    if advise_huge(&v) {
        // Fault the pages in now (as huge pages) rather than inside the first learner step.
        v.fill(T::ZERO);
    }
    v
}

/// A copy of `src` on huge pages when the OS allows it.
pub fn copied<T: Real>(src: &[T]) -> Vec<T> {
    let mut v = zeroed(src.len());
    v.copy_from_slice(src);
    v
}

/// Grows `v` to at least `n` values (zeroed, contents not kept) on huge pages when allowed.
pub fn grow_scratch<T: Real>(v: &mut Vec<T>, n: usize) {
    if v.len() < n {
        *v = zeroed(n);
    }
}

/// `len` values of `T` in a growable `f64` buffer (f64 storage holds both scalar types with
/// their alignment; the values are whatever was left there). Grows only when too short, so a
/// thread-local buffer allocates once.
pub fn typed_scratch<T: Real>(buf: &mut Vec<f64>, len: usize) -> &mut [T] {
    let need = (len * std::mem::size_of::<T>()).div_ceil(8);
    if buf.len() < need {
        buf.resize(need, 0.0);
    }
    // SAFETY: the buffer holds at least `len · size_of::<T>()` initialised bytes, aligned for
    // f64 and so for T (f32 or f64, both plain data).
    unsafe { std::slice::from_raw_parts_mut(buf.as_mut_ptr() as *mut T, len) }
}

/// Whether the advice was given.
#[cfg(target_os = "linux")]
fn advise_huge<T>(v: &[T]) -> bool {
    const HUGE: usize = 2 << 20;
    let bytes = std::mem::size_of_val(v);
    if bytes < HUGE_MIN_BYTES || std::env::var_os("NAVRL_NO_HUGEPAGES").is_some() {
        return false;
    }
    let start = v.as_ptr() as usize;
    let (lo, hi) = (start.next_multiple_of(HUGE), (start + bytes) / HUGE * HUGE);
    if hi > lo {
        // SAFETY: the range lies inside `v`'s allocation; MADV_HUGEPAGE changes no contents.
        // Failure (THP disabled, old kernel) only means normal pages.
        unsafe {
            libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_HUGEPAGE);
        }
    }
    true
}

#[cfg(not(target_os = "linux"))]
fn advise_huge<T>(_: &[T]) -> bool {
    false
}

#[cfg(test)]
mod tests {
    #[test]
    fn zeroed_and_copied_hold_the_values() {
        let z = super::zeroed::<f32>(3 << 20);
        assert!(z.iter().all(|&x| x == 0.0));
        let src: Vec<f32> = (0..(2 << 20)).map(|i| i as f32).collect();
        assert_eq!(super::copied(&src), src);
        let mut g = vec![1.0f32; 4];
        super::grow_scratch(&mut g, 2);
        assert_eq!(g.len(), 4);
        super::grow_scratch(&mut g, 8);
        assert_eq!(g, vec![0.0; 8]);
    }
}
