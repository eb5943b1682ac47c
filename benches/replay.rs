//! Replay throughput at the paper's size: capacity 100 000, 80×64 frames, stack 4.
//!
//! `cargo bench --bench replay` — push (quantise + tree insert, overwriting a
//! full ring) and sample(32) (stratified tree walk + rebuilding 2×4 frames per
//! transition + n-step) + priority update.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use navrl::replay::{PrioritizedReplay, ReplayConfig, SampledBatch, StepRecord};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

const CAPACITY: usize = 100_000;
const H: usize = 64;
const W: usize = 80;

fn full_buffer(n_step: usize) -> (PrioritizedReplay, Vec<Vec<f32>>) {
    let mut rng = Pcg64::seed_from_u64(0);
    let frames: Vec<Vec<f32>> = (0..16).map(|_| (0..H * W).map(|_| rng.random::<f32>()).collect()).collect();
    let mut r = PrioritizedReplay::new(ReplayConfig::new(CAPACITY, H, W, n_step)).unwrap();
    let mut step = 0;
    while step < CAPACITY + 1000 {
        r.start_episode(0, &frames[step % 16], &[]).unwrap();
        for t in 0..200 {
            step += 1;
            r.push_step(0, t % 10, StepRecord { reward: 0.1, terminated: false, truncated: t == 199 }, &frames[step % 16], &[]).unwrap();
        }
    }
    (r, frames)
}

fn bench(c: &mut Criterion) {
    let (mut r, frames) = full_buffer(3);
    let mut group = c.benchmark_group("replay_100k_80x64");
    group.sample_size(20);

    group.throughput(Throughput::Elements(1));
    let mut i = 0usize;
    r.start_episode(0, &frames[0], &[]).unwrap();
    group.bench_function("push", |b| {
        b.iter(|| {
            i += 1;
            r.push_step(0, i % 10, StepRecord::running(0.1), black_box(&frames[i % 16]), &[]).unwrap();
        })
    });

    let mut batch = SampledBatch::default();
    let mut rng = Pcg64::seed_from_u64(1);
    let losses = vec![0.5f32; 32];
    group.throughput(Throughput::Elements(32));
    group.bench_function("sample32", |b| {
        b.iter(|| {
            r.sample(32, 0.4, &mut rng, &mut batch).unwrap();
            black_box(&batch.obs);
        })
    });
    group.bench_function("sample32_update", |b| {
        b.iter(|| {
            r.sample(32, 0.4, &mut rng, &mut batch).unwrap();
            r.update_priorities(&batch.indices, &batch.generations, &losses).unwrap();
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
