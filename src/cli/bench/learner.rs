//! `navrl bench learner`: ms per full learner step, acting latency, achieved GFLOP/s.
//!
//! A "full learner step" is what the agent does per learning step: `reset_noise`,
//! `bootstrap_pair` (the online forward on s and s' as one batch of 2B, the target forward on
//! s'), the targets (Rainbow: the C51 projection of `crate::agent::projection`; D3QN:
//! `r + γ Q`), then `train_prepared` (loss, backward, Adam, soft update; the big layers' weight
//! gradients are computed inside the Adam phase). Inputs are synthetic (uniform depth in
//! [0, 1]); timings are medians.

use std::time::Instant;

use anyhow::{bail, Context};
use clap::Args;

use crate::agent::projection::project_batch;
use crate::nn::{Algo, Learner, LearnerConfig, QNetConfig};
use crate::tensor::{gemm, MatMut, MatRef, Par, ThreadPool};

/// Arguments of `navrl bench learner`.
#[derive(Debug, Args)]
pub struct BenchLearnerArgs {
    /// d3qn or rainbow.
    #[arg(long, default_value = "d3qn")]
    pub algo: Algo,
    /// Image size WIDTHxHEIGHT (80x64 or 160x128).
    #[arg(long, default_value = "80x64")]
    pub size: String,
    /// Training batch.
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// Learner threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Goal features after flatten (0 or 2).
    #[arg(long, default_value_t = 0)]
    pub goal_features: usize,
    /// Timed learner steps (after 2 warm-up steps).
    #[arg(long, default_value_t = 10)]
    pub steps: usize,
    /// Print one JSON object as the last line.
    #[arg(long)]
    pub json: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn time_ms(reps: usize, mut f: impl FnMut()) -> f64 {
    median(
        (0..reps)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect(),
    )
}

/// Milliseconds for the act's two big products alone, `W·x` over `ranges` of `params` (each
/// `[rows, inp]`: value.0 and advantage.0, with σ below μ for noisy layers), on a dense x so
/// that no weight is skipped, on `threads` threads in a loop: the weight-streaming part of an act.
fn weight_products_ms(params: &[f32], ranges: &[std::ops::Range<usize>], inp: usize, threads: usize) -> crate::Result<f64> {
    let pool = ThreadPool::new(threads)?;
    let par = Par::Pool(&pool);
    let x = vec![1.0f32; inp];
    let mut y = vec![0f32; ranges.iter().map(|r| r.len() / inp).max().unwrap_or(0)];
    let mut run = || {
        for r in ranges {
            let rows = r.len() / inp;
            gemm(par, rows, 1, inp, MatRef::rows(&params[r.clone()], inp), MatRef::rows(&x, 1), MatMut::rows(&mut y[..rows], 1), false);
        }
        std::hint::black_box(&y);
    };
    for _ in 0..ACT_WARMUP {
        run();
    }
    Ok(time_ms(30, run))
}

/// Untimed acts before acting is timed in a loop.
const ACT_WARMUP: usize = 30;

/// Runs `navrl bench learner`.
pub fn run(args: BenchLearnerArgs) -> anyhow::Result<()> {
    let (w, h) = args
        .size
        .split_once('x')
        .and_then(|(w, h)| Some((w.parse::<usize>().ok()?, h.parse::<usize>().ok()?)))
        .with_context(|| format!("--size {}: expected WIDTHxHEIGHT, e.g. 80x64", args.size))?;
    if args.batch == 0 || args.steps == 0 {
        bail!("--batch and --steps must be positive");
    }
    let b = args.batch;
    let net = QNetConfig::new(args.algo, w, h, args.goal_features, 10);
    let mut l = Learner::new(net, LearnerConfig { batch: b, threads: args.threads, ..Default::default() })?;
    let ol = l.net().obs_len();
    let g = args.goal_features;
    let mut s = 0x2545F4914F6CDD1Du64;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    let obs: Vec<f32> = (0..b * ol).map(|_| rnd()).collect();
    let next_obs: Vec<f32> = (0..b * ol).map(|_| rnd()).collect();
    let goals: Vec<f32> = (0..b * g).map(|_| rnd() * 2.0 - 1.0).collect();
    let actions: Vec<usize> = (0..b).map(|i| i % 10).collect();
    let rewards: Vec<f32> = (0..b).map(|_| rnd() - 0.5).collect();
    let discounts = vec![0.99f32; b];
    let weights: Vec<f32> = (0..b).map(|_| 0.5 + 0.5 * rnd()).collect();
    let n = l.net().cfg.atoms_out();
    let mut targets = vec![0f32; b * n];
    let support = l.support().to_vec();
    let mut phase = [Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    let mut step = |l: &mut Learner, phase: &mut [Vec<f64>; 5]| -> anyhow::Result<()> {
        let t0 = Instant::now();
        l.reset_noise();
        // As the agent does: the online forwards on s and s' in one pass.
        let boot = l.bootstrap_pair(&obs, &goals, &next_obs, &goals, b);
        if args.algo == Algo::Rainbow {
            project_batch(&support, boot, &rewards, &discounts, &mut targets);
        } else {
            for i in 0..b {
                targets[i] = rewards[i] + discounts[i] * boot[i];
            }
        }
        let t1 = Instant::now();
        l.train_prepared(&actions, &targets, &weights)?;
        phase[0].push((t1 - t0).as_secs_f64() * 1e3);
        phase[1].push(t1.elapsed().as_secs_f64() * 1e3);
        let p = l.train_phases();
        phase[2].push(p.forward_ms);
        phase[3].push(p.backward_ms);
        phase[4].push(p.adam_ms);
        Ok(())
    };
    for _ in 0..2 {
        step(&mut l, &mut phase)?;
    }
    phase = Default::default();
    let noisy = args.algo == Algo::Rainbow;
    let o1 = obs[..ol].to_vec();
    let g1 = goals[..g].to_vec();
    let (mut totals, mut acts_after_step) = (Vec::new(), Vec::new());
    for _ in 0..args.steps {
        let t = Instant::now();
        step(&mut l, &mut phase)?;
        totals.push(t.elapsed().as_secs_f64() * 1e3);
        // Acting as in training: the first act after a learner step finds the weights out of
        // the caches (the step streamed its gradients, Adam moments and target through them).
        let t = Instant::now();
        l.q_values(&o1, &g1, 1, noisy);
        acts_after_step.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let act_after_step_ms = median(acts_after_step);
    let step_ms = median(totals);
    let [boot_v, train_v, fwd_v, bwd_v, adam_v] = phase;
    let (boot_ms, train_ms) = (median(boot_v), median(train_v));
    let (train_fwd_ms, train_bwd_ms, adam_ms) = (median(fwd_v), median(bwd_v), median(adam_v));
    // Acting in a loop (evaluation): after a warm-up, since the first ~20 acts after a learner
    // step still find part of the weights out of the caches.
    for _ in 0..ACT_WARMUP {
        l.q_values(&o1, &g1, 1, noisy);
    }
    let act_ms = time_ms(30, || {
        l.q_values(&o1, &g1, 1, noisy);
    });
    let fc1 = l.net().fc1_weight_ranges();
    let fc1_mb = fc1.iter().map(|r| r.len() * 4).sum::<usize>() as f64 / 1e6;
    let read_ms = weight_products_ms(l.online_params(), &fc1, l.net().fc_in, args.threads)?;
    let fwd_ms = time_ms(10, || {
        l.q_values(&obs, &goals, b, noisy);
    });
    let flops = l.net().forward_flops() as f64;
    // Nominal step work: 3 forwards (s online, s' online, s' target) + backward ≈ 2 forwards.
    let step_gflops = 5.0 * flops * b as f64 / (step_ms * 1e6);
    let fwd_gflops = flops * b as f64 / (fwd_ms * 1e6);
    let act_gflops = flops / (act_ms * 1e6);
    println!(
        "navrl bench learner: {} {w}x{h}, batch {b}, {} threads, {:.2} M parameters, {:.2} MFLOP/sample forward",
        args.algo.name(),
        args.threads,
        l.net().num_params() as f64 / 1e6,
        flops / 1e6
    );
    println!("  learner step  {step_ms:8.2} ms  (forwards+targets {boot_ms:.2} ms, train {train_ms:.2} ms)  ~{step_gflops:.1} GFLOP/s");
    println!("    train = loss {train_fwd_ms:.2} ms, backward {train_bwd_ms:.2} ms, Adam+soft update (with value.0/advantage.0 dW) {adam_ms:.2} ms");
    println!("  forward b={b:<3} {fwd_ms:8.2} ms  {fwd_gflops:.1} GFLOP/s");
    println!("  act     b=1   {act_ms:8.3} ms  {act_gflops:.1} GFLOP/s  (in a loop; {act_after_step_ms:.3} ms as the first act after a learner step)");
    println!(
        "    an act reads the {fc1_mb:.1} MB of value.0/advantage.0 weights: those two products alone, on a dense input, take {read_ms:.3} ms ({:.0} GB/s)",
        fc1_mb / read_ms
    );
    if args.json {
        let j = serde_json::json!({
            "bench": "learner", "algo": args.algo, "width": w, "height": h, "batch": b, "threads": args.threads,
            "params": l.net().num_params(), "mflop_per_sample": flops / 1e6,
            "step_ms": step_ms, "forwards_ms": boot_ms, "train_ms": train_ms,
            "loss_ms": train_fwd_ms, "backward_ms": train_bwd_ms, "adam_ms": adam_ms,
            "forward_batch_ms": fwd_ms, "act_ms": act_ms, "act_after_step_ms": act_after_step_ms,
            "act_weights_mb": fc1_mb, "weight_products_ms": read_ms,
            "step_gflops": step_gflops, "forward_gflops": fwd_gflops,
        });
        println!("{j}");
    }
    Ok(())
}
