//! No allocation in a learner step after warm-up (its own test binary: the counting allocator
//! is global here only).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use navrl::nn::{Algo, Learner, LearnerConfig, QNetConfig};

struct Counting;
static COUNT: AtomicUsize = AtomicUsize::new(0);
static ON: AtomicBool = AtomicBool::new(false);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if ON.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if ON.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn learner_steps_allocate_nothing_after_warm_up() {
    for algo in [Algo::D3qn, Algo::Rainbow] {
        let b = 8;
        let mut l =
            Learner::new(QNetConfig::new(algo, 80, 64, 2, 10), LearnerConfig { batch: b, threads: 2, ..Default::default() }).unwrap();
        let obs = vec![0.5f32; b * l.net().obs_len()];
        let goals = vec![0.1f32; b * 2];
        let actions: Vec<usize> = (0..b).collect();
        let weights = vec![1.0f32; b];
        let n = l.net().cfg.atoms_out();
        let mut targets = vec![0f32; b * n];
        let step = |l: &mut Learner, targets: &mut Vec<f32>| {
            l.reset_noise();
            let _ = l.q_values(&obs[..l.net().obs_len()], &goals[..2], 1, true);
            let _ = l.q_values(&obs, &goals, b, false);
            let boot = l.bootstrap(&obs, &goals, b);
            targets.copy_from_slice(boot);
            l.train(&obs, &goals, &actions, targets, &weights).unwrap();
            // The agent's path: both online forwards in one pass.
            let boot = l.bootstrap_pair(&obs, &goals, &obs, &goals, b);
            targets.copy_from_slice(boot);
            l.train_prepared(&actions, targets, &weights).unwrap();
        };
        ON.store(true, Ordering::SeqCst);
        step(&mut l, &mut targets); // warm-up: thread-local packing buffers grow here
        ON.store(false, Ordering::SeqCst);
        assert!(COUNT.load(Ordering::SeqCst) > 0, "the counter sees the warm-up allocations");
        step(&mut l, &mut targets);
        COUNT.store(0, Ordering::SeqCst);
        ON.store(true, Ordering::SeqCst);
        for _ in 0..3 {
            step(&mut l, &mut targets);
        }
        ON.store(false, Ordering::SeqCst);
        assert_eq!(COUNT.load(Ordering::SeqCst), 0, "{algo:?}: allocations in 3 learner steps after warm-up");
    }
}
