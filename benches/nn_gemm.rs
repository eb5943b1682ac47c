//! GEMM on the networks' shapes: navrl's kernel vs the `gemm` and `matrixmultiply` crates.
//!
//! `cargo bench --bench nn_gemm` times navrl's kernel; `--features compare-gemm` adds the two
//! crates (optional dependencies, off by default). Shapes (80×64 input, batch 32; M×N×K,
//! row-major A[M,K], B[K,N] as the learner lays them out): conv1/2/3 forward (im2row · Wᵀ),
//! the 1536→512 and 12288→512 linear forwards (W · Xᵀ, the thin N = 32 case) and the
//! 1536→512 weight gradient (K = 32). Both crates allocate packing buffers on every call,
//! which the learner step may not do; this bench is the measurement behind writing
//! `tensor::gemm`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use navrl::tensor::{gemm, MatMut, MatRef, Par, ThreadPool};

const SHAPES: &[(&str, usize, usize, usize)] = &[
    ("conv1_fwd", 9120, 32, 256),
    ("conv2_fwd", 1536, 64, 512),
    ("conv3_fwd", 768, 64, 576),
    ("fc1536_fwd", 512, 32, 1536),
    ("fc12288_fwd", 512, 32, 12288),
    ("fc1536_dw", 512, 1536, 32),
];

fn bench(c: &mut Criterion) {
    let threads = 2;
    let pool = ThreadPool::new(threads).expect("a thread pool");
    let mut g = c.benchmark_group("gemm");
    g.sample_size(10).measurement_time(std::time::Duration::from_secs(1)).warm_up_time(std::time::Duration::from_millis(300));
    for &(name, m, n, k) in SHAPES {
        let a: Vec<f32> = (0..m * k).map(|i| (i % 17) as f32 * 0.01).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i % 13) as f32 * 0.01).collect();
        let mut cbuf = vec![0f32; m * n];
        g.throughput(Throughput::Elements((2 * m * n * k) as u64));
        g.bench_function(BenchmarkId::new("navrl", name), |bch| {
            bch.iter(|| gemm(Par::Pool(&pool), m, n, k, MatRef::rows(&a, k), MatRef::rows(&b, n), MatMut::rows(&mut cbuf, n), false))
        });
        #[cfg(feature = "compare-gemm")]
        g.bench_function(BenchmarkId::new("gemm_crate", name), |bch| {
            bch.iter(|| unsafe {
                ::gemm::gemm(
                    m,
                    n,
                    k,
                    cbuf.as_mut_ptr(),
                    1,
                    n as isize,
                    false,
                    a.as_ptr(),
                    1,
                    k as isize,
                    b.as_ptr(),
                    1,
                    n as isize,
                    0.0,
                    1.0,
                    false,
                    false,
                    false,
                    ::gemm::Parallelism::Rayon(threads),
                )
            })
        });
        #[cfg(feature = "compare-gemm")]
        g.bench_function(BenchmarkId::new("matrixmultiply", name), |bch| {
            bch.iter(|| unsafe {
                matrixmultiply::sgemm(
                    m,
                    k,
                    n,
                    1.0,
                    a.as_ptr(),
                    k as isize,
                    1,
                    b.as_ptr(),
                    n as isize,
                    1,
                    0.0,
                    cbuf.as_mut_ptr(),
                    n as isize,
                    1,
                )
            })
        });
        std::hint::black_box(&cbuf);
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
