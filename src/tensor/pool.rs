//! A fixed-size thread pool that runs one closure on every thread and allocates nothing per call.
//!
//! rayon's injector queue allocates a block every few dozen jobs submitted from outside the pool,
//! which breaks the "no allocation in a learner step" rule, and its work stealing makes the
//! split of a loop depend on timing. Here `run(f)` calls `f(tid)` once on each of `threads`
//! threads (the caller is thread 0) and returns when all are done; callers partition work by
//! `tid` statically, so every result is the same bits run to run for a fixed thread count.

use std::cell::UnsafeCell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;

type Job = dyn Fn(usize) + Sync;

/// How long a thread spins before it blocks. A learner step runs tens of parallel regions a few
/// hundred microseconds apart, and waking a blocked thread costs tens of microseconds (an
/// inter-processor interrupt, a VM exit on a virtual machine), so a worker that blocked between
/// regions made two threads barely faster than one. Spinning this long keeps it awake across a
/// whole learner step and gives the core back soon after (e.g. while the env steps).
const SPIN: std::time::Duration = std::time::Duration::from_micros(1000);

/// After this long a spinning thread also yields its core at every clock check, so that on an
/// oversubscribed machine (two trainings on two cores) the thread with work gets to run.
const SPIN_YIELD_AFTER: std::time::Duration = std::time::Duration::from_micros(200);

/// Spins (checking the clock every 64 iterations) until `ready()` or `SPIN` has passed.
#[inline]
fn spin_until(ready: impl Fn() -> bool) -> bool {
    let start = std::time::Instant::now();
    loop {
        for _ in 0..64 {
            if ready() {
                return true;
            }
            std::hint::spin_loop();
        }
        let waited = start.elapsed();
        if waited > SPIN {
            return ready();
        }
        if waited > SPIN_YIELD_AFTER {
            std::thread::yield_now();
        }
    }
}

struct Shared {
    /// Incremented (under `lock`) for each job, so a worker runs each job exactly once.
    epoch: AtomicU64,
    /// Workers still running the current job.
    pending: AtomicUsize,
    /// The current job; written before `epoch` is published, valid until `pending` is 0.
    job: UnsafeCell<Option<*const Job>>,
    panicked: AtomicBool,
    shutdown: AtomicBool,
    lock: Mutex<()>,
    work: Condvar,
    done: Condvar,
}

// SAFETY: `job` is written only by the thread in `run` while no worker reads it (between
// jobs), and read by workers only after observing the new epoch (acquire/release).
unsafe impl Sync for Shared {}
unsafe impl Send for Shared {}

/// A pool of `threads` threads (the calling thread included).
pub struct ThreadPool {
    threads: usize,
    shared: Arc<Shared>,
    workers: Vec<JoinHandle<()>>,
}

impl std::fmt::Debug for ThreadPool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ThreadPool({})", self.threads)
    }
}

impl ThreadPool {
    /// A pool of `threads.max(1)` threads; `threads - 1` workers are spawned.
    ///
    /// Fails (instead of panicking) when the OS refuses a thread; the workers already
    /// spawned are shut down again.
    pub fn new(threads: usize) -> crate::Result<ThreadPool> {
        let threads = threads.max(1);
        let shared = Arc::new(Shared {
            epoch: AtomicU64::new(0),
            pending: AtomicUsize::new(0),
            job: UnsafeCell::new(None),
            panicked: AtomicBool::new(false),
            shutdown: AtomicBool::new(false),
            lock: Mutex::new(()),
            work: Condvar::new(),
            done: Condvar::new(),
        });
        let mut pool = ThreadPool { threads, shared, workers: Vec::with_capacity(threads - 1) };
        for tid in 1..threads {
            let shared = Arc::clone(&pool.shared);
            let spawned = std::thread::Builder::new().name(format!("navrl-nn-{tid}")).spawn(move || worker(tid, &shared));
            match spawned {
                Ok(handle) => pool.workers.push(handle),
                // Dropping the pool joins the workers spawned so far.
                Err(e) => return Err(crate::Error::Argument(format!("starting learner thread {tid} of {threads}: {e}"))),
            }
        }
        Ok(pool)
    }

    /// Number of threads, the caller included.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Calls `f(tid)` for every `tid` in `0..threads`, in parallel, and waits for all.
    ///
    /// Not re-entrant: inside `f`, kernels must run with [`Par::Seq`].
    pub fn run(&self, f: &(dyn Fn(usize) + Sync)) {
        // The caller is thread 0 of this job, whatever pool it may belong to ([`current_tid`]);
        // its own index comes back when the job ends, also by a panic.
        struct Restore(usize);
        impl Drop for Restore {
            fn drop(&mut self) {
                POOL_TID.with(|t| t.set(self.0));
            }
        }
        let _restore = Restore(POOL_TID.with(|t| t.replace(0)));
        self.run_as_caller(f);
    }

    fn run_as_caller(&self, f: &(dyn Fn(usize) + Sync)) {
        if self.threads == 1 {
            f(0);
            return;
        }
        let sh = &*self.shared;
        // SAFETY: the lifetime is erased only for the duration of this call: we wait below until
        // every worker has finished with the pointer before returning.
        let ptr: *const Job = unsafe { std::mem::transmute::<&(dyn Fn(usize) + Sync), &'static Job>(f) };
        // SAFETY: no worker reads `job` between jobs (pending was 0).
        unsafe { *sh.job.get() = Some(ptr) };
        sh.pending.store(self.threads - 1, Ordering::Release);
        {
            let _g = sh.lock.lock().unwrap_or_else(|e| e.into_inner());
            sh.epoch.fetch_add(1, Ordering::AcqRel);
            sh.work.notify_all();
        }
        let mine = catch_unwind(AssertUnwindSafe(|| f(0)));
        if !spin_until(|| sh.pending.load(Ordering::Acquire) == 0) {
            let mut g = sh.lock.lock().unwrap_or_else(|e| e.into_inner());
            while sh.pending.load(Ordering::Acquire) != 0 {
                g = sh.done.wait(g).unwrap_or_else(|e| e.into_inner());
            }
        }
        let panicked = sh.panicked.swap(false, Ordering::AcqRel);
        if let Err(p) = mine {
            std::panic::resume_unwind(p);
        }
        assert!(!panicked, "a learner worker thread panicked");
    }
}

thread_local! {
    /// This thread's index in its pool (0 for threads that are not a pool's workers: callers).
    static POOL_TID: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// The index of the calling thread in the pool running it: `tid` inside [`ThreadPool::run`]'s
/// `f(tid)`, for per-thread accumulators. Outside a job: 0, or a pool worker's own index (where a
/// kernel runs single-threaded without a job, e.g. [`Par::for_ranges`] on a short range).
pub fn current_tid() -> usize {
    POOL_TID.with(|t| t.get())
}

fn worker(tid: usize, sh: &Shared) {
    POOL_TID.with(|t| t.set(tid));
    let mut seen = 0u64;
    loop {
        let woke = || sh.epoch.load(Ordering::Acquire) != seen || sh.shutdown.load(Ordering::Acquire);
        if !spin_until(woke) {
            let mut g = sh.lock.lock().unwrap_or_else(|e| e.into_inner());
            while !woke() {
                g = sh.work.wait(g).unwrap_or_else(|e| e.into_inner());
            }
        }
        if sh.shutdown.load(Ordering::Acquire) {
            return;
        }
        seen = sh.epoch.load(Ordering::Acquire);
        // SAFETY: published before the epoch we observed; `run` keeps it alive until pending is 0.
        let job = unsafe { *sh.job.get() };
        if let Some(j) = job {
            // SAFETY: as above.
            if catch_unwind(AssertUnwindSafe(|| unsafe { (*j)(tid) })).is_err() {
                sh.panicked.store(true, Ordering::Release);
            }
        }
        if sh.pending.fetch_sub(1, Ordering::AcqRel) == 1 {
            let _g = sh.lock.lock().unwrap_or_else(|e| e.into_inner());
            sh.done.notify_all();
        }
    }
}

impl Drop for ThreadPool {
    fn drop(&mut self) {
        {
            let _g = self.shared.lock.lock().unwrap_or_else(|e| e.into_inner());
            self.shared.shutdown.store(true, Ordering::Release);
            self.shared.work.notify_all();
        }
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}

/// How a kernel may parallelise: on a pool, or sequentially (inside another parallel job).
#[derive(Clone, Copy, Debug)]
pub enum Par<'a> {
    /// Single-threaded.
    Seq,
    /// Split across the pool's threads.
    Pool(&'a ThreadPool),
}

impl Par<'_> {
    /// Number of threads this will use.
    pub fn threads(&self) -> usize {
        match self {
            Par::Seq => 1,
            Par::Pool(p) => p.threads(),
        }
    }

    /// Calls `f(tid, range)` on each thread with `0..n` split into contiguous parts whose
    /// boundaries are multiples of `align` (the last part takes the remainder).
    pub fn for_ranges(&self, n: usize, align: usize, f: &(dyn Fn(std::ops::Range<usize>) + Sync)) {
        let t = self.threads();
        if t == 1 || n <= align {
            f(0..n);
            return;
        }
        let blocks = n.div_ceil(align);
        let run = |tid: usize| {
            let lo = (blocks * tid / t * align).min(n);
            let hi = (blocks * (tid + 1) / t * align).min(n);
            if lo < hi {
                f(lo..hi);
            }
        };
        match self {
            Par::Seq => run(0),
            Par::Pool(p) => p.run(&run),
        }
    }
}

/// A raw pointer that may be shared between the pool's threads; each thread must write a
/// disjoint region (callers guarantee it by partitioning ranges).
#[derive(Clone, Copy, Debug)]
pub struct SharedMut<T>(pub *mut T);
// SAFETY: see the type's documentation: disjoint writes only.
unsafe impl<T> Send for SharedMut<T> {}
unsafe impl<T> Sync for SharedMut<T> {}

impl<T> SharedMut<T> {
    /// Wraps a mutable slice.
    pub fn new(s: &mut [T]) -> Self {
        SharedMut(s.as_mut_ptr())
    }
    /// The raw pointer (a method, so closures capture the `Sync` wrapper, not the pointer).
    pub fn ptr(&self) -> *mut T {
        self.0
    }
    /// The sub-slice `range`.
    ///
    /// # Safety
    /// No other thread may access `range` at the same time, and it must be in bounds.
    #[allow(clippy::mut_from_ref)] // the type's purpose: disjoint mutable views from shared threads
    pub unsafe fn slice(&self, range: std::ops::Range<usize>) -> &mut [T] {
        std::slice::from_raw_parts_mut(self.0.add(range.start), range.end - range.start)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn every_thread_runs_once_per_job() {
        let pool = ThreadPool::new(3).unwrap();
        let count = AtomicUsize::new(0);
        for _ in 0..100 {
            pool.run(&|tid| {
                count.fetch_add(1 + tid * 10, Ordering::Relaxed);
            });
        }
        assert_eq!(count.load(Ordering::Relaxed), 100 * (1 + 11 + 21));
    }

    #[test]
    fn ranges_cover_exactly() {
        let pool = ThreadPool::new(2).unwrap();
        let mut v = vec![0u32; 1001];
        let s = SharedMut::new(&mut v);
        Par::Pool(&pool).for_ranges(1001, 8, &|r| {
            assert!(r.start % 8 == 0);
            for x in unsafe { s.slice(r) } {
                *x += 1;
            }
        });
        assert!(v.iter().all(|&x| x == 1));
    }
}
