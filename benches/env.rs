//! Criterion benchmarks of the simulator stages: laser scan, physics control
//! step (free-space fast path and rapier), and a whole env step with the CPU
//! renderer at 80×64.
//!
//! `cargo bench --bench env`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use navrl::env::{Env, EnvConfig, RewardKind};
use navrl::render::RendererKind;
use navrl::sim::{Laser, Physics, PhysicsConfig, World};

fn stages(c: &mut Criterion) {
    let world = World::load("obstacles").unwrap();
    let start = world.starts[0];

    let mut g = c.benchmark_group("laser");
    g.measurement_time(Duration::from_secs(2)).sample_size(20).throughput(Throughput::Elements(1));
    let mut laser = Laser::new(&world.scene);
    g.bench_function("scan_360_obstacles", |b| b.iter(|| black_box(laser.scan(black_box(start))[0])));
    g.finish();

    let mut g = c.benchmark_group("physics");
    g.measurement_time(Duration::from_secs(2)).sample_size(20).throughput(Throughput::Elements(1));
    for (name, always) in [("control_step_fast_path", false), ("control_step_rapier", true)] {
        let cfg = PhysicsConfig { always_rapier: always, ..Default::default() };
        let mut p = Physics::new(&world.scene, start, cfg);
        let mut k = 0u32;
        g.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                // Spin in place (v = 0) so the robot stays at its start, clear of obstacles.
                p.step(0.0, if k % 20 < 10 { 0.5 } else { -0.5 });
                black_box(p.pose())
            })
        });
    }
    g.finish();

    let mut g = c.benchmark_group("env");
    g.measurement_time(Duration::from_secs(3)).sample_size(20).throughput(Throughput::Elements(1));
    let mut cfg = EnvConfig::new("obstacles", RewardKind::Simple);
    cfg.renderer = RendererKind::Cpu;
    let mut env = Env::new(&cfg).unwrap();
    env.reset(0).unwrap();
    let mut k = 0usize;
    g.bench_function("step_80x64_cpu", |b| {
        b.iter(|| {
            k += 1;
            let s = env.step(k % 10).unwrap();
            let done = s.terminated || s.truncated;
            if done {
                env.reset(k as u64).unwrap();
            }
        })
    });
    g.finish();
}

criterion_group!(benches, stages);
criterion_main!(benches);
