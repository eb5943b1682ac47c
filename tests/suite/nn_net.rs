//! Whole-network checks: gradients of D3QN and Rainbow in f64, initialisation, noise rules,
//! soft update, determinism and thread-count invariance of the learner.

use navrl::nn::qnet::{Activations, BackwardScratch, NetWeights};
use navrl::nn::{Algo, Learner, LearnerConfig, QNet, QNetConfig};
use navrl::tensor::gradcheck::lcg_vec;
use navrl::tensor::Par;

fn tiny(algo: Algo, goal: usize) -> QNetConfig {
    QNetConfig { in_channels: 2, hidden: 8, atoms: 5, ..QNetConfig::new(algo, 44, 40, goal, 3) }
}

/// Central differences on a sample of coordinates of every tensor (all of them would take
/// minutes in f64), with the upstream gradient `up` (L = Σ up ⊙ out).
fn net_gradcheck(algo: Algo) {
    net_gradcheck_sized(algo, tiny(algo, 2));
}

fn net_gradcheck_sized(algo: Algo, cfg: QNetConfig) {
    let net = QNet::new(&cfg).unwrap();
    let batch = 2;
    let mut params = lcg_vec(net.num_params(), 11, 0.3);
    // Make σ visible in the output at this scale.
    for r in net.sigma_ranges() {
        for v in &mut params[r] {
            *v = v.abs() * 0.5 + 0.05;
        }
    }
    let noise = (algo == Algo::Rainbow).then(|| lcg_vec(net.noise_len, 12, 1.0));
    let obs = lcg_vec(batch * net.obs_len(), 13, 1.0).iter().map(|v| v.abs()).collect::<Vec<_>>();
    let goals = lcg_vec(batch * 2, 14, 1.0);
    let up = lcg_vec(batch * net.out_len(), 15, 1.0);
    let loss = |p: &[f64], acts: &mut Activations<f64>| {
        net.forward(Par::Seq, NetWeights::new(p, noise.as_deref()), &obs, &goals, batch, acts);
        acts.out[..up.len()].iter().zip(&up).map(|(a, b)| a * b).sum::<f64>()
    };
    let mut acts = Activations::new();
    loss(&params, &mut acts);
    let mut grads = vec![f64::NAN; net.num_params()];
    let mut ws = BackwardScratch::new();
    net.backward(Par::Seq, NetWeights::new(&params, noise.as_deref()), &acts, &up, &mut grads, &mut ws);
    let h = 1e-6;
    let mut checked = 0;
    for e in &net.layout.entries {
        let r = e.range();
        let step = (r.len() / 6).max(1);
        for i in (r.start..r.end).step_by(step) {
            let orig = params[i];
            params[i] = orig + h;
            let lp = loss(&params, &mut acts);
            params[i] = orig - h;
            let lm = loss(&params, &mut acts);
            params[i] = orig;
            let num = (lp - lm) / (2.0 * h);
            let tol = 1e-5 * num.abs().max(1.0);
            assert!((num - grads[i]).abs() <= tol, "{algo:?} {}[{}]: analytic {} vs numeric {num}", e.name, i - r.start, grads[i]);
            checked += 1;
        }
    }
    assert!(checked > 50);
    assert!(grads.iter().all(|g| g.is_finite()), "every gradient is written");
}

#[test]
fn d3qn_whole_net_gradients_match_central_differences() {
    net_gradcheck(Algo::D3qn);
}

#[test]
fn rainbow_whole_net_gradients_match_central_differences() {
    net_gradcheck(Algo::Rainbow);
}

#[test]
fn whole_net_gradients_on_the_nchw_conv1_path() {
    // 45×41 is not a multiple of conv1's stride, so conv1 runs on the NCHW input with a kept
    // im2row matrix instead of the space-to-depth form.
    for algo in [Algo::D3qn, Algo::Rainbow] {
        let cfg = QNetConfig { width: 45, height: 41, ..tiny(algo, 2) };
        assert!(QNet::new(&cfg).unwrap().convs[0].space_to_depth().is_none());
        net_gradcheck_sized(algo, cfg);
    }
}

#[test]
fn nature_body_shapes_and_flop_count() {
    let net = QNet::new(&QNetConfig::new(Algo::D3qn, 80, 64, 0, 10)).unwrap();
    assert_eq!(net.features, 64 * 4 * 6);
    // 12.74 MFLOP per sample (issue 3): convolutions, two 1536→512 and the 512→1, 512→10 layers.
    assert_eq!(net.forward_flops(), 12_741_632);
    let big = QNet::new(&QNetConfig::new(Algo::Rainbow, 160, 128, 2, 10)).unwrap();
    assert_eq!(big.features, 12288);
    assert_eq!(big.fc_in, 12290);
    let e = big.layout.get("value.0.weight_sigma").unwrap();
    assert_eq!(e.shape, vec![512, 12290]);
    assert!(big.num_params() > 25_000_000);
}

#[test]
fn initialisation_follows_pytorch_and_noisy_net_rules() {
    let l = Learner::new(QNetConfig::new(Algo::Rainbow, 80, 64, 2, 10), LearnerConfig::default()).unwrap();
    let p = l.online_params();
    for e in &l.net().layout.entries {
        let v = &p[e.range()];
        let fan_in: usize = if e.name.starts_with("conv") {
            let w = l.net().layout.get(&e.name.replace("bias", "weight")).unwrap();
            w.shape[1..].iter().product()
        } else {
            let base = e.name.rsplit_once('.').unwrap().0;
            l.net().layout.get(&format!("{base}.weight_mu")).unwrap().shape[1]
        };
        let bound = 1.0 / (fan_in as f32).sqrt();
        if e.name.ends_with("sigma") {
            // σ = σ0/√in for weights and biases (Fortunato et al.).
            assert!(v.iter().all(|&s| (s - 0.5 * bound).abs() < 1e-7), "{}", e.name);
        } else {
            assert!(v.iter().all(|&w| w.abs() <= bound), "{} outside ±1/√{fan_in}", e.name);
            let spread = v.iter().fold(0f32, |m, &w| m.max(w.abs()));
            assert!(spread > 0.9 * bound, "{} does not fill its range", e.name);
        }
    }
    assert_eq!(l.target_params(), l.online_params());
}

fn batch_inputs(net: &QNet, batch: usize, seed: u64) -> (Vec<f32>, Vec<f32>) {
    let obs = lcg_vec(batch * net.obs_len(), seed, 1.0).iter().map(|v| v.abs() as f32).collect();
    let goals = lcg_vec(batch * net.cfg.goal_features, seed + 1, 1.0).iter().map(|&v| v as f32).collect();
    (obs, goals)
}

#[test]
fn noise_changes_only_on_reset_and_target_noise_every_bootstrap() {
    let mut l = Learner::new(tiny(Algo::Rainbow, 2), LearnerConfig { batch: 4, ..Default::default() }).unwrap();
    let (obs, goals) = batch_inputs(l.net(), 4, 3);
    let q1 = l.q_values(&obs, &goals, 4, true).to_vec();
    let q2 = l.q_values(&obs, &goals, 4, true).to_vec();
    assert_eq!(q1, q2, "same noise between resets");
    let mean = l.q_values(&obs, &goals, 4, false).to_vec();
    assert_ne!(mean, q1, "μ-only differs from noisy");
    l.reset_noise();
    let q3 = l.q_values(&obs, &goals, 4, true).to_vec();
    assert_ne!(q1, q3, "different after reset_noise");
    assert_eq!(mean, l.q_values(&obs, &goals, 4, false), "μ-only ignores the noise");
    let b1 = l.bootstrap(&obs, &goals, 4).to_vec();
    let b2 = l.bootstrap(&obs, &goals, 4).to_vec();
    assert_ne!(b1, b2, "target noise resampled in every bootstrap");
    for row in b1.chunks(5) {
        assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5);
    }
    // No learner step ran: every σ is still σ0/√fan_in, so the mean |σ| is the
    // parameter-count-weighted mean of σ0/√in over the four noisy layers.
    let sigma0 = l.net().cfg.sigma0 as f64;
    let (mut sum, mut count) = (0f64, 0f64);
    for f in &l.net().fc {
        let n = (f.out * f.inp + f.out) as f64;
        sum += n * sigma0 / (f.inp as f64).sqrt();
        count += n;
    }
    let want = (sum / count) as f32;
    assert!((l.noise_sigma_mean() - want).abs() < 1e-6 * want, "mean |σ| {} vs σ0/√in weighted {want}", l.noise_sigma_mean());
}

#[test]
fn d3qn_bootstrap_is_target_value_of_online_argmax() {
    let cfg = tiny(Algo::D3qn, 0);
    let mut l = Learner::new(cfg, LearnerConfig { batch: 3, tau: 0.5, ..Default::default() }).unwrap();
    let (obs, goals) = batch_inputs(l.net(), 3, 5);
    // Make online and target differ.
    let targets = [1.0f32, -2.0, 0.5];
    l.train(&obs, &goals, &[0, 1, 2], &targets, &[1.0; 3]).unwrap();
    let qo = l.q_values(&obs, &goals, 3, false).to_vec();
    let boot = l.bootstrap(&obs, &goals, 3).to_vec();
    let mut t = Learner::new(tiny(Algo::D3qn, 0), LearnerConfig { batch: 3, ..Default::default() }).unwrap();
    let tp = l.target_params().to_vec();
    t.online_params_mut().copy_from_slice(&tp);
    let qt = t.q_values(&obs, &goals, 3, false).to_vec();
    for b in 0..3 {
        let a = navrl::nn::learner::argmax(&qo[b * 3..b * 3 + 3]);
        assert_eq!(boot[b], qt[b * 3 + a]);
    }
}

#[test]
fn soft_update_inside_train() {
    for (tau, copies) in [(1.0f32, true), (0.0, false)] {
        let mut l = Learner::new(tiny(Algo::Rainbow, 0), LearnerConfig { batch: 2, tau, ..Default::default() }).unwrap();
        let before = l.target_params().to_vec();
        let (obs, goals) = batch_inputs(l.net(), 2, 7);
        let m = vec![0.2f32; 2 * 5];
        l.train(&obs, &goals, &[0, 2], &m, &[1.0, 0.5]).unwrap();
        assert_ne!(l.online_params(), &before[..]);
        if copies {
            assert_eq!(l.target_params(), l.online_params());
        } else {
            assert_eq!(l.target_params(), &before[..]);
        }
    }
    let mut l = Learner::new(tiny(Algo::D3qn, 0), LearnerConfig { batch: 2, tau: 0.1, ..Default::default() }).unwrap();
    let t0 = l.target_params().to_vec();
    let (obs, goals) = batch_inputs(l.net(), 2, 9);
    l.train(&obs, &goals, &[1, 2], &[3.0, -1.0], &[1.0, 1.0]).unwrap();
    for ((&t, &p), &t0) in l.target_params().iter().zip(l.online_params()).zip(&t0) {
        assert_eq!(t, 0.1 * p + 0.9 * t0);
    }
}

fn run_steps(algo: Algo, threads: usize, steps: usize) -> (Vec<u32>, Vec<u32>) {
    run_steps_fused(algo, threads, steps, true)
}

fn run_steps_fused(algo: Algo, threads: usize, steps: usize, fused: bool) -> (Vec<u32>, Vec<u32>) {
    run_steps_with(algo, threads, steps, fused, None)
}

fn run_steps_with(algo: Algo, threads: usize, steps: usize, fused: bool, clip: Option<f32>) -> (Vec<u32>, Vec<u32>) {
    let cfg = QNetConfig::new(algo, 80, 64, 2, 10);
    let mut l = Learner::new(cfg, LearnerConfig { batch: 8, threads, seed: 42, ..Default::default() }).unwrap();
    l.set_fused_fc1_adam(fused);
    l.set_grad_clip_norm(clip).unwrap();
    let (obs, goals) = batch_inputs(l.net(), 8, 21);
    let n = l.net().cfg.atoms_out();
    let mut losses = Vec::new();
    for s in 0..steps {
        l.reset_noise();
        let boot = l.bootstrap(&obs, &goals, 8).to_vec();
        let targets: Vec<f32> = if n == 1 { boot.iter().map(|b| 0.99 * b + 0.1).collect() } else { boot.clone() };
        let actions: Vec<usize> = (0..8).map(|i| (i + s) % 10).collect();
        losses.extend(l.train(&obs, &goals, &actions, &targets, &[0.7; 8]).unwrap().iter().map(|v| v.to_bits()));
    }
    (losses, l.online_params().iter().chain(l.target_params()).map(|v| v.to_bits()).collect())
}

#[test]
fn learner_is_bit_identical_run_to_run_and_across_thread_counts() {
    for algo in [Algo::D3qn, Algo::Rainbow] {
        let a = run_steps(algo, 2, 3);
        let b = run_steps(algo, 2, 3);
        assert!(a == b, "{algo:?}: two runs with 2 threads differ");
        let c = run_steps(algo, 1, 3);
        assert!(a == c, "{algo:?}: 1 and 2 threads differ");
    }
}

#[test]
fn adam_fused_into_the_weight_gradient_gives_the_bits_of_the_separate_pass() {
    for algo in [Algo::D3qn, Algo::Rainbow] {
        for threads in [1, 2] {
            let fused = run_steps_fused(algo, threads, 3, true);
            let separate = run_steps_fused(algo, threads, 3, false);
            assert!(fused.0 == separate.0, "{algo:?}, {threads} threads: losses differ");
            assert!(fused.1 == separate.1, "{algo:?}, {threads} threads: online or target parameters differ");
        }
    }
}

#[test]
fn train_rejects_bad_inputs() {
    let mut l = Learner::new(tiny(Algo::D3qn, 0), LearnerConfig { batch: 2, ..Default::default() }).unwrap();
    let (obs, goals) = batch_inputs(l.net(), 2, 1);
    let e = l.train(&obs, &goals, &[0, 3], &[0.0, 0.0], &[1.0, 1.0]).unwrap_err();
    assert!(e.to_string().contains("action 3"), "{e}");
    let e = l.train(&obs[1..], &goals, &[0, 1], &[0.0, 0.0], &[1.0, 1.0]).unwrap_err();
    assert!(e.to_string().contains("shape mismatch"), "{e}");
    let before = l.online_params().to_vec();
    let e = l.train(&obs, &goals, &[0, 1], &[f32::NAN, 0.0], &[1.0, 1.0]).unwrap_err();
    assert!(e.to_string().contains("non-finite"), "{e}");
    assert_eq!(l.online_params(), &before[..], "a NaN loss leaves the weights unchanged");
}

/// Losses and parameter bits after `steps` learner steps through `bootstrap_pair` +
/// `train_prepared` (`pair`) or `bootstrap` + `train`.
fn run_pair_steps(algo: Algo, width: usize, height: usize, pair: bool) -> (Vec<u32>, Vec<u32>) {
    let cfg = QNetConfig::new(algo, width, height, 2, 10);
    let mut l = Learner::new(cfg, LearnerConfig { batch: 6, threads: 2, seed: 5, ..Default::default() }).unwrap();
    let (obs, goals) = batch_inputs(l.net(), 6, 31);
    let (next, next_goals) = batch_inputs(l.net(), 6, 32);
    let n = l.net().cfg.atoms_out();
    let mut out = Vec::new();
    for s in 0..3 {
        l.reset_noise();
        let boot =
            if pair { l.bootstrap_pair(&obs, &goals, &next, &next_goals, 6).to_vec() } else { l.bootstrap(&next, &next_goals, 6).to_vec() };
        out.extend(boot.iter().map(|v| v.to_bits()));
        let targets: Vec<f32> = if n == 1 { boot.iter().map(|b| 0.99 * b + 0.1).collect() } else { boot.clone() };
        let actions: Vec<usize> = (0..6).map(|i| (i + s) % 10).collect();
        let losses = if pair {
            l.train_prepared(&actions, &targets, &[0.7; 6]).unwrap()
        } else {
            l.train(&obs, &goals, &actions, &targets, &[0.7; 6]).unwrap()
        };
        out.extend(losses.iter().map(|v| v.to_bits()));
    }
    (out, l.online_params().iter().chain(l.target_params()).map(|v| v.to_bits()).collect())
}

#[test]
fn paired_online_forward_gives_the_bits_of_bootstrap_then_train() {
    for algo in [Algo::D3qn, Algo::Rainbow] {
        // 80×64: space-to-depth conv1 (one pass of 2B); 45×41: the NCHW fallback.
        for (w, h) in [(80, 64), (45, 41)] {
            let a = run_pair_steps(algo, w, h, true);
            let b = run_pair_steps(algo, w, h, false);
            assert!(a.0 == b.0, "{algo:?} {w}×{h}: bootstraps or losses differ");
            assert!(a.1 == b.1, "{algo:?} {w}×{h}: parameters differ");
        }
    }
}

#[test]
fn train_prepared_needs_a_fresh_paired_forward() {
    let mut l = Learner::new(QNetConfig::new(Algo::Rainbow, 80, 64, 0, 4), LearnerConfig { batch: 2, ..Default::default() }).unwrap();
    let (obs, goals) = batch_inputs(l.net(), 2, 3);
    let t = vec![1.0 / 51.0; 2 * 51];
    assert!(l.train_prepared(&[0, 1], &t, &[1.0, 1.0]).is_err(), "nothing prepared");
    l.bootstrap_pair(&obs, &goals, &obs, &goals, 2);
    l.reset_noise();
    assert!(l.train_prepared(&[0, 1], &t, &[1.0, 1.0]).is_err(), "noise changed since the forward");
    l.bootstrap_pair(&obs, &goals, &obs, &goals, 2);
    l.train_prepared(&[0, 1], &t, &[1.0, 1.0]).unwrap();
    assert!(l.train_prepared(&[0, 1], &t, &[1.0, 1.0]).is_err(), "a forward serves one step");
}

#[test]
fn acting_reuses_prepared_weights_only_while_the_online_weights_stay_unchanged() {
    let mut l = Learner::new(QNetConfig::new(Algo::D3qn, 80, 64, 0, 4), LearnerConfig { batch: 2, ..Default::default() }).unwrap();
    let (obs, goals) = batch_inputs(l.net(), 2, 41);
    let o1 = &obs[..l.net().obs_len()];
    // A fresh forward on the current online weights, nothing cached.
    let fresh = |l: &Learner| {
        let mut acts = Activations::inference();
        l.net().forward(Par::Seq, NetWeights::new(l.online_params(), None), o1, &[], 1, &mut acts);
        acts.out[..4].iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    };
    let bits = |q: &[f32]| q.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    let q0 = bits(l.q_values(o1, &[], 1, false));
    assert_eq!(q0, fresh(&l));
    assert_eq!(bits(l.q_values(o1, &[], 1, false)), q0, "a second act on the same weights");
    l.train(&obs, &goals, &[0, 1], &[5.0, -5.0], &[1.0, 1.0]).unwrap();
    let q1 = bits(l.q_values(o1, &[], 1, false));
    assert_ne!(q1, q0, "acting after a learner step sees the new weights");
    assert_eq!(q1, fresh(&l));
    let w = l.net().layout.entries.iter().find(|e| e.name == "conv2.weight").unwrap().range();
    for v in &mut l.online_params_mut()[w] {
        *v *= 1.5;
    }
    let q2 = bits(l.q_values(o1, &[], 1, false));
    assert_ne!(q2, q1, "acting after weight surgery sees it");
    assert_eq!(q2, fresh(&l));
}

/// One learner step on the tiny net from the same start, returning the learner.
fn one_step(algo: Algo, fused: bool, clip: Option<f32>) -> Learner {
    let mut l = Learner::new(tiny(algo, 2), LearnerConfig { batch: 3, tau: 0.5, ..Default::default() }).unwrap();
    l.set_fused_fc1_adam(fused);
    l.set_grad_clip_norm(clip).unwrap();
    let (obs, goals) = batch_inputs(l.net(), 3, 11);
    let n = l.net().cfg.atoms_out();
    let targets: Vec<f32> = if n == 1 { vec![2.0, -1.0, 0.5] } else { (0..3 * n).map(|i| if i % n == 1 { 1.0 } else { 0.0 }).collect() };
    l.train(&obs, &goals, &[0, 2, 1], &targets, &[1.0, 0.6, 0.3]).unwrap();
    l
}

#[test]
fn gradient_norm_is_the_l2_norm_of_all_gradients_fused_or_not() {
    for algo in [Algo::D3qn, Algo::Rainbow] {
        // Unfused, every gradient is in last_grads: the norm by hand.
        let l = one_step(algo, false, None);
        let hand = l.last_grads().iter().map(|&g| g as f64 * g as f64).sum::<f64>().sqrt();
        assert!(hand > 0.0 && (l.last_grad_norm() - hand).abs() <= 1e-12 * hand, "{algo:?}: {} vs {hand}", l.last_grad_norm());
        // Fused, the big layers' gradients are summed inside Adam's sink: the same norm up to rounding.
        let f = one_step(algo, true, None);
        assert!((f.last_grad_norm() - hand).abs() <= 1e-9 * hand, "{algo:?}: fused {} vs {hand}", f.last_grad_norm());
        // ... on the full-size net and both thread counts too.
        for threads in [1, 2] {
            let mut norms = Vec::new();
            for fused in [true, false] {
                let cfg = QNetConfig::new(algo, 80, 64, 2, 10);
                let mut l = Learner::new(cfg, LearnerConfig { batch: 4, threads, ..Default::default() }).unwrap();
                l.set_fused_fc1_adam(fused);
                let (obs, goals) = batch_inputs(l.net(), 4, 13);
                let n = l.net().cfg.atoms_out();
                l.train(&obs, &goals, &[0, 3, 5, 9], &vec![1.0 / n as f32; 4 * n], &[1.0; 4]).unwrap();
                norms.push(l.last_grad_norm());
            }
            assert!((norms[0] - norms[1]).abs() <= 1e-9 * norms[1], "{algo:?}, {threads} threads: {norms:?}");
        }
    }
}

#[test]
fn a_clip_above_the_norm_gives_the_bits_of_no_clipping() {
    for algo in [Algo::D3qn, Algo::Rainbow] {
        let plain = run_steps(algo, 2, 3);
        assert!(plain == run_steps_with(algo, 2, 3, true, Some(1e30)), "{algo:?}: a huge clip changed the bits");
    }
}

#[test]
fn clipping_scales_the_gradient_before_adam_exactly() {
    use navrl::nn::adam::{adam_step, AdamConfig, AdamState};
    for algo in [Algo::D3qn, Algo::Rainbow] {
        let fresh = Learner::new(tiny(algo, 2), LearnerConfig { batch: 3, tau: 0.5, ..Default::default() }).unwrap();
        let plain = one_step(algo, false, None);
        let norm = plain.last_grad_norm();
        let clip = (norm / 4.0) as f32;
        let clipped = one_step(algo, true, Some(clip));
        assert_eq!(clipped.last_grad_norm(), norm, "{algo:?}: the norm is measured before clipping");
        // The gradient Adam saw is the unclipped one times clip / norm ...
        let scale = (clip as f64 / norm) as f32;
        let want: Vec<f32> = plain.last_grads().iter().map(|&g| g * scale).collect();
        assert_eq!(clipped.last_grads(), &want[..], "{algo:?}");
        let scaled_norm = want.iter().map(|&g| g as f64 * g as f64).sum::<f64>().sqrt();
        assert!((scaled_norm - clip as f64).abs() <= 1e-5 * clip as f64, "{algo:?}: {scaled_norm} vs clip {clip}");
        // ... and the step is Adam's (with the soft update) on exactly that gradient.
        let (mut p, mut t) = (fresh.online_params().to_vec(), fresh.target_params().to_vec());
        let (mut m, mut v) = (vec![0f32; p.len()], vec![0f32; p.len()]);
        let cfg = AdamConfig::new(fresh.config().lr as f64, fresh.config().adam_eps as f64);
        adam_step(Par::Seq, &cfg, 1, 0.5, AdamState { params: &mut p, grads: &want, m: &mut m, v: &mut v, target: Some(&mut t) });
        assert!(
            clipped.online_params() == &p[..] && clipped.target_params() == &t[..],
            "{algo:?}: the clipped step is not Adam on the scaled gradient"
        );
        assert_ne!(clipped.online_params(), plain.online_params(), "{algo:?}: clipping changed nothing");
    }
}

#[test]
fn the_clip_norm_must_be_finite_and_positive() {
    let mut l = Learner::new(tiny(Algo::D3qn, 0), LearnerConfig { batch: 2, ..Default::default() }).unwrap();
    for bad in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        assert!(l.set_grad_clip_norm(Some(bad)).is_err(), "{bad}");
    }
    assert_eq!(l.grad_clip_norm(), None);
    l.set_grad_clip_norm(Some(5.0)).unwrap();
    assert_eq!(l.grad_clip_norm(), Some(5.0));
}

/// Rainbow's double-Q bootstrap: the target net's distribution (under its freshly resampled
/// noise) at the action whose expectation under the online net (with its current noise) is
/// largest, not at the target's own argmax. Both nets are replayed here with the very noise
/// the bootstrap used, so the check is exact up to f32 rounding.
#[test]
fn rainbow_bootstrap_is_target_distribution_at_online_argmax() {
    let cfg = tiny(Algo::Rainbow, 0);
    let mut l = Learner::new(cfg.clone(), LearnerConfig { batch: 6, tau: 0.001, lr: 0.02, ..Default::default() }).unwrap();
    let (obs, goals) = batch_inputs(l.net(), 6, 11);
    // Make online and target disagree: for a few big steps the online net learns that action 2
    // (the untrained net's favourite here) leads to the bottom atom and action 0 to the top one;
    // the target barely moves.
    let mut m = vec![0.0f32; 6 * 5];
    for b in 0..6 {
        m[b * 5 + if b < 3 { 0 } else { 4 }] = 1.0;
    }
    for _ in 0..10 {
        l.train(&obs, &goals, &[2, 2, 2, 0, 0, 0], &m, &[1.0; 6]).unwrap();
    }
    let qo = l.q_values(&obs, &goals, 6, true).to_vec();
    let boot = l.bootstrap(&obs, &goals, 6).to_vec();
    let target_noise = l.noise().1.to_vec();
    let mut t = Learner::new(cfg, LearnerConfig { batch: 6, ..Default::default() }).unwrap();
    let tp = l.target_params().to_vec();
    t.online_params_mut().copy_from_slice(&tp);
    t.set_noise(&target_noise, &target_noise);
    let qt = t.q_values(&obs, &goals, 6, true).to_vec();
    let support = l.support().to_vec();
    let mut differs = 0;
    for b in 0..6 {
        let row = &boot[b * 5..(b + 1) * 5];
        assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5, "a distribution");
        let a = navrl::nn::learner::argmax(&qo[b * 3..b * 3 + 3]);
        let expectation: f32 = row.iter().zip(&support).map(|(p, z)| p * z).sum();
        assert!((expectation - qt[b * 3 + a]).abs() < 1e-5, "sample {b}: E[boot] {expectation} vs Q_target(s', a*) {}", qt[b * 3 + a]);
        differs += (navrl::nn::learner::argmax(&qt[b * 3..b * 3 + 3]) != a) as usize;
    }
    assert!(differs >= 1, "the test needs samples where double Q and max Q pick different actions: online {qo:?}, target {qt:?}");
}

/// `set_target_noise(false)`: the bootstrap is the target net's mean-weight distribution at the
/// online net's (noisy) argmax; no target noise is drawn, so bootstraps repeat exactly.
#[test]
fn rainbow_bootstrap_without_target_noise_uses_the_target_mean_weights() {
    let cfg = tiny(Algo::Rainbow, 0);
    let mut l = Learner::new(cfg.clone(), LearnerConfig { batch: 6, lr: 0.02, ..Default::default() }).unwrap();
    l.set_target_noise(false);
    let (obs, goals) = batch_inputs(l.net(), 6, 13);
    let mut m = vec![0.0f32; 6 * 5];
    for b in 0..6 {
        m[b * 5 + b % 5] = 1.0;
    }
    for _ in 0..5 {
        l.train(&obs, &goals, &[0, 1, 2, 0, 1, 2], &m, &[1.0; 6]).unwrap();
    }
    let target_noise = l.noise().1.to_vec();
    let boot = l.bootstrap(&obs, &goals, 6).to_vec();
    assert_eq!(boot, l.bootstrap(&obs, &goals, 6), "no target noise drawn: the same bootstrap again");
    assert_eq!(l.noise().1, &target_noise[..], "the target noise is left as it was");
    let qo = l.q_values(&obs, &goals, 6, true).to_vec();
    let mut t = Learner::new(cfg, LearnerConfig { batch: 6, ..Default::default() }).unwrap();
    let tp = l.target_params().to_vec();
    t.online_params_mut().copy_from_slice(&tp);
    let qt_mean = t.q_values(&obs, &goals, 6, false).to_vec();
    let support = l.support().to_vec();
    for b in 0..6 {
        let a = navrl::nn::learner::argmax(&qo[b * 3..b * 3 + 3]);
        let expectation: f32 = boot[b * 5..(b + 1) * 5].iter().zip(&support).map(|(p, z)| p * z).sum();
        assert!(
            (expectation - qt_mean[b * 3 + a]).abs() < 1e-5,
            "sample {b}: E[boot] {expectation} vs μ-only Q_target {}",
            qt_mean[b * 3 + a]
        );
    }
    // The paired path (bootstrap_pair) agrees.
    let pair = l.bootstrap_pair(&obs, &goals, &obs, &goals, 6).to_vec();
    for (x, y) in pair.iter().zip(&boot) {
        assert!((x - y).abs() < 1e-6, "bootstrap_pair {x} vs bootstrap {y}");
    }
}
