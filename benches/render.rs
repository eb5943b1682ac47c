//! Depth-render throughput: views/s of the CPU and wgpu renderers at 80×64
//! and 160×128, batched 1, 8 and 64 views per call (one submit per call on wgpu).
//!
//! `cargo bench --bench render` (add `-- cpu` or `-- wgpu` to filter).
//! The wgpu group is skipped with a notice when there is no adapter.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use navrl::render::scenes::{free_poses, room};
use navrl::render::{CameraModel, CpuRenderer, DepthRenderer, WgpuRenderer};
use std::hint::black_box;
use std::time::Duration;

fn bench_renderer(c: &mut Criterion, group: &str, r: &mut dyn DepthRenderer) {
    let scene = room();
    r.set_scene(&scene).unwrap();
    let poses = free_poses(&scene, 64, 0.2, 9);
    let mut g = c.benchmark_group(group);
    g.measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_millis(500)).sample_size(20);
    for (w, h) in [(80, 64), (160, 128)] {
        let cam = CameraModel::turtlebot(w, h);
        for views in [1usize, 8, 64] {
            let mut out = vec![0.0; views * cam.pixels()];
            g.throughput(Throughput::Elements(views as u64));
            g.bench_with_input(BenchmarkId::new(format!("{w}x{h}"), views), &views, |b, &v| {
                b.iter(|| r.render(&cam, black_box(&poses[..v]), &mut out).unwrap())
            });
        }
    }
    g.finish();
}

fn cpu(c: &mut Criterion) {
    let mut r = CpuRenderer::new();
    r.set_parallel(false);
    bench_renderer(c, "cpu_1thread", &mut r);
    let mut r = CpuRenderer::new();
    bench_renderer(c, "cpu_rayon", &mut r);
}

fn wgpu(c: &mut Criterion) {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        std::env::set_var("XDG_RUNTIME_DIR", tempfile::tempdir().unwrap().keep());
    }
    match WgpuRenderer::new() {
        Ok(mut r) => {
            eprintln!("wgpu adapter: {}", r.name());
            bench_renderer(c, "wgpu", &mut r)
        }
        Err(e) => eprintln!("NOTICE: wgpu benchmarks skipped: {e}"),
    }
}

criterion_group!(benches, cpu, wgpu);
criterion_main!(benches);
