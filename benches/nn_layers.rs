//! Per-layer forward and backward of the 80×64 networks at batch 32 (`cargo bench --bench nn_layers`).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use navrl::nn::dense::{dense_backward, dense_forward, DenseGrads, DenseParams, DenseShape, InputGrad, NoisyParams, NoisyScratch};
use navrl::nn::qnet::{Activations, BackwardScratch, NetWeights};
use navrl::nn::{Algo, QNet, QNetConfig};
use navrl::tensor::conv::{conv_backward, conv_forward, im2row, ConvGrads, ConvShape, Layout};
use navrl::tensor::{Par, ThreadPool};

fn bench(c: &mut Criterion) {
    let pool = ThreadPool::new(2).expect("a 2-thread pool");
    let par = Par::Pool(&pool);
    let b = 32;
    let mut g = c.benchmark_group("layers");
    g.sample_size(10).measurement_time(std::time::Duration::from_secs(1)).warm_up_time(std::time::Duration::from_millis(300));
    let convs = [
        ("conv1", ConvShape { cin: 4, cout: 32, k: 8, stride: 4, h: 64, w: 80 }, Layout::Nchw),
        ("conv2", ConvShape { cin: 32, cout: 64, k: 4, stride: 2, h: 15, w: 19 }, Layout::Nhwc),
        ("conv3", ConvShape { cin: 64, cout: 64, k: 3, stride: 1, h: 6, w: 8 }, Layout::Nhwc),
    ];
    for (name, s, layout) in convs {
        let x = vec![0.5f32; b * s.in_len()];
        let w = vec![0.01f32; s.cout * s.window()];
        let bias = vec![0.0f32; s.cout];
        let mut rows = vec![0f32; b * s.positions() * s.window()];
        let mut y = vec![0f32; b * s.out_len()];
        let (mut dw, mut db, mut dr) = (vec![0f32; w.len()], vec![0f32; s.cout], vec![0f32; rows.len()]);
        g.throughput(Throughput::Elements((s.flops() * b) as u64));
        g.bench_function(BenchmarkId::new("forward", name), |bch| {
            bch.iter(|| {
                im2row(par, &s, layout, &x, b, &mut rows);
                conv_forward(par, &s, &rows, &w, &bias, b, &mut y);
            })
        });
        g.bench_function(BenchmarkId::new("backward", name), |bch| {
            bch.iter(|| {
                let grads = ConvGrads { dw: &mut dw, db: &mut db, drows: (name != "conv1").then_some(&mut dr[..]) };
                conv_backward(par, &s, &rows, &w, &y, b, grads)
            })
        });
    }
    for (name, inp, out, noisy) in [("fc1536", 1536, 512, false), ("noisy1536", 1536, 512, true), ("noisy12288", 12288, 512, true)] {
        let x = vec![0.5f32; b * inp];
        let w = vec![0.01f32; out * inp];
        let sw = w.clone();
        let (bias, ein, eout) = (vec![0f32; out], vec![0.3f32; inp], vec![0.2f32; out]);
        let noise = NoisyParams { sigma_w: &sw, sigma_b: &bias, eps_in: &ein, eps_out: &eout };
        let p = DenseParams { w: &w, b: &bias, noise: noisy.then_some(noise) };
        let shape = DenseShape { inp, out, batch: b };
        let (mut y, mut x_eps_in, mut sigma_x) = (vec![0f32; b * out], vec![0f32; b * inp], vec![0f32; b * out]);
        let (mut dw, mut db, mut dsw, mut dsb, mut dx) =
            (vec![0f32; w.len()], vec![0f32; out], vec![0f32; w.len()], vec![0f32; out], vec![0f32; b * inp]);
        let (mut dy_eps_out, mut sigma_dx) = (vec![0f32; b * out], vec![0f32; b * inp]);
        g.throughput(Throughput::Elements((2 * inp * out * b) as u64));
        g.bench_function(BenchmarkId::new("forward", name), |bch| {
            bch.iter(|| {
                let scratch = NoisyScratch { x_eps_in: &mut x_eps_in, sigma_x: &mut sigma_x };
                dense_forward(par, &shape, &x, p, true, &mut y, scratch)
            })
        });
        g.bench_function(BenchmarkId::new("backward", name), |bch| {
            bch.iter(|| {
                let gr = DenseGrads { w: &mut dw, b: &mut db, sigma: noisy.then_some((&mut dsw[..], &mut dsb[..])) };
                let dxg = InputGrad { dx: &mut dx, accumulate: false, dy_eps_out: &mut dy_eps_out, sigma_dx: &mut sigma_dx };
                dense_backward(par, &shape, &x, &y, p, gr, Some(dxg))
            })
        });
    }
    for algo in [Algo::D3qn, Algo::Rainbow] {
        let net = QNet::new(&QNetConfig::new(algo, 80, 64, 0, 10)).unwrap();
        let params = vec![0.01f32; net.num_params()];
        let noise = vec![0.5f32; net.noise_len];
        let nz = (algo == Algo::Rainbow).then_some(&noise[..]);
        let obs = vec![0.5f32; b * net.obs_len()];
        let (mut acts, mut ws) = (Activations::new(), BackwardScratch::new());
        let mut grads = vec![0f32; net.num_params()];
        let dout = vec![0.01f32; b * net.out_len()];
        g.throughput(Throughput::Elements((net.forward_flops() * b) as u64));
        let name = format!("{algo:?}_80x64");
        let weights = NetWeights::new(&params, nz);
        g.bench_function(BenchmarkId::new("net_forward", &name), |bch| bch.iter(|| net.forward(par, weights, &obs, &[], b, &mut acts)));
        net.forward(par, weights, &obs, &[], b, &mut acts);
        g.bench_function(BenchmarkId::new("net_backward", &name), |bch| {
            bch.iter(|| net.backward(par, weights, &acts, &dout, &mut grads, &mut ws))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
