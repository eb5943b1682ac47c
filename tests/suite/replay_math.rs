//! Pure RL math of replay and agents: sum tree, C51 projection, n-step, schedules.
//! Each case is hand-computed; several pin bugs public DQN/Rainbow/PER code has shipped.

use navrl::agent::projection::{
    cross_entropy, entropy, kl_divergence, kl_from_cross_entropy, log_softmax, project_batch, project_distribution, project_onto,
};
use navrl::agent::schedule::{ExponentialEpsilon, LinearBeta, DEFAULT_EPSILON_FRACTION};
use navrl::replay::{n_step_target, StepRecord, SumTree};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn close(a: &[f32], b: &[f32], tol: f32) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= tol, "element {i}: {x} vs {y}\n got {a:?}\nwant {b:?}");
    }
}

// ---------------------------------------------------------------- sum tree

/// [9] Non-power-of-two capacities: a query in the middle of each leaf returns that leaf.
#[test]
fn sum_tree_mid_leaf_queries_for_capacities_3_10_and_a_million() {
    for cap in [3usize, 10, 1_000_000] {
        let mut t = SumTree::new(cap);
        let value = |i: usize| 0.5 + (i % 7) as f64 * 0.25;
        for i in 0..cap {
            t.set(i, value(i));
        }
        let mut prefix = 0.0;
        // Every leaf for the small trees; a spread of leaves (incl. both ends) for 10⁶.
        let step = if cap > 1000 { 997 } else { 1 };
        let mut i = 0;
        let mut next_check = 0;
        while i < cap {
            if i == next_check || i == cap - 1 {
                assert_eq!(t.find(prefix + value(i) / 2.0), i, "capacity {cap}, leaf {i}");
                next_check += step;
            }
            prefix += value(i);
            i += 1;
        }
        assert!((t.total() - prefix).abs() < 1e-6 * prefix, "capacity {cap}: total {} vs {prefix}", t.total());
    }
}

/// [10] Queries at 0, the total, total − ulp and past it; a zero leaf is never picked.
#[test]
fn sum_tree_edges_never_pick_zero_leaves() {
    let mut t = SumTree::new(3);
    t.set(0, 0.1);
    t.set(2, 0.1);
    assert_eq!(t.find(0.1), 0);
    assert_eq!(t.find(0.1 + 1e-6), 2);
    let total = t.total();
    assert_eq!(t.find(total), 2);
    assert_eq!(t.find(f64::from_bits(total.to_bits() - 1)), 2);
    assert_eq!(t.find(total * 2.0), 2);
    assert_eq!(t.find(0.0), 0);

    // Leading and trailing zero leaves.
    let mut t = SumTree::new(5);
    t.set(2, 1.0);
    for q in [0.0, 0.5, 1.0, 1.0 + 1e-12, 7.0] {
        assert_eq!(t.find(q), 2, "query {q}");
    }

    // Size-1 tree.
    let mut t = SumTree::new(1);
    t.set(0, 3.0);
    for q in [0.0, 1.5, 3.0, 4.0] {
        assert_eq!(t.find(q), 0);
    }

    // 10⁶ random queries over a tree with many zero leaves.
    let mut rng = Pcg64::seed_from_u64(7);
    let cap = 1000;
    let mut t = SumTree::new(cap);
    for i in 0..cap {
        let v: f64 = if rng.random::<f64>() < 0.5 { 0.0 } else { rng.random::<f64>() * 1e-3 };
        t.set(i, v);
    }
    let total = t.total();
    for _ in 0..1_000_000 {
        let q = rng.random::<f64>() * total;
        let i = t.find(q);
        assert!(t.get(i) > 0.0, "query {q} hit zero leaf {i}");
    }
}

/// [10] Sampling frequency ∝ leaf value (chi-square, 9 degrees of freedom).
#[test]
fn sum_tree_frequencies_follow_values() {
    let values = [1.0, 2.0, 0.5, 4.0, 0.25, 3.0, 1.5, 2.5, 0.75, 5.0];
    let mut t = SumTree::new(values.len());
    for (i, v) in values.iter().enumerate() {
        t.set(i, *v);
    }
    let mut rng = Pcg64::seed_from_u64(3);
    let draws = 200_000;
    let mut counts = [0usize; 10];
    for _ in 0..draws {
        counts[t.find(rng.random::<f64>() * t.total())] += 1;
    }
    let sum: f64 = values.iter().sum();
    let chi2: f64 = counts
        .iter()
        .zip(&values)
        .map(|(&c, &v)| {
            let e = draws as f64 * v / sum;
            (c as f64 - e).powi(2) / e
        })
        .sum();
    assert!(chi2 < 27.88, "chi-square {chi2} above the p = 0.001 critical value for 9 dof; counts {counts:?}");
}

// ---------------------------------------------------------------- projection

/// dopamine rainbow_agent_test: identical supports return the weights unchanged.
#[test]
fn dopamine_identical_support_is_identity() {
    let w = [0.1, 0.2, 0.1, 0.3, 0.3];
    let mut out = [0.0; 5];
    project_onto(&[0.0, 1.0, 2.0, 3.0, 4.0], &w, &[0.0, 1.0, 2.0, 3.0, 4.0], &mut out);
    close(&out, &w, 1e-6);
}

/// dopamine: [0..4] onto [3..7] → [0.7, 0.3, 0, 0, 0]; [8, 9, 10, 12, 14] onto [0, 4, 8, 12, 16] → [0, 0, 0.45, 0.45, 0.1].
#[test]
fn dopamine_golden_projections() {
    let mut out = [0.0; 5];
    project_onto(&[0.0, 1.0, 2.0, 3.0, 4.0], &[0.1, 0.2, 0.1, 0.3, 0.3], &[3.0, 4.0, 5.0, 6.0, 7.0], &mut out);
    close(&out, &[0.7, 0.3, 0.0, 0.0, 0.0], 1e-6);

    project_onto(&[8.0, 9.0, 10.0, 12.0, 14.0], &[0.1, 0.2, 0.4, 0.1, 0.2], &[0.0, 4.0, 8.0, 12.0, 16.0], &mut out);
    close(&out, &[0.0, 0.0, 0.45, 0.45, 0.1], 1e-6);

    project_onto(&[0.0, 2.0, 4.0, 6.0, 8.0], &[0.1, 0.2, 0.2, 0.2, 0.3], &[0.0, 4.0, 8.0, 12.0, 16.0], &mut out);
    close(&out, &[0.2, 0.4, 0.4, 0.0, 0.0], 1e-6);

    // testProjectFromNonMonotonicSupport and testExampleFromCodeComments.
    project_onto(&[4.0, 3.0, 2.0, 1.0, 0.0], &[0.1, 0.2, 0.1, 0.3, 0.3], &[3.0, 4.0, 5.0, 6.0, 7.0], &mut out);
    close(&out, &[0.9, 0.1, 0.0, 0.0, 0.0], 1e-6);
    project_onto(&[0.0, 2.0, 4.0, 6.0, 8.0], &[0.1, 0.6, 0.1, 0.1, 0.1], &[4.0, 5.0, 6.0, 7.0, 8.0], &mut out);
    close(&out, &[0.8, 0.0, 0.1, 0.0, 0.1], 1e-6);
    project_onto(&[1.0, 3.0, 4.0, 5.0, 6.0], &[0.1, 0.2, 0.5, 0.1, 0.1], &[4.0, 5.0, 6.0, 7.0, 8.0], &mut out);
    close(&out, &[0.8, 0.1, 0.1, 0.0, 0.0], 1e-6);
}

/// rlax L2ProjectTest: unnormalised (even negative) weights project linearly.
#[test]
fn rlax_l2_project_linearity() {
    let old: Vec<f32> = (0..8).map(|i| -1.0 + 0.25 * i as f32).collect();
    let new: Vec<f32> = (0..4).map(|i| -1.0 + 0.5 * i as f32).collect();
    // Row 0: weights = supports with even entries zeroed; row 1: supports + 1, odd entries zeroed.
    let w0: Vec<f32> = old.iter().enumerate().map(|(i, &z)| if i % 2 == 0 { 0.0 } else { z }).collect();
    let old1: Vec<f32> = old.iter().map(|z| z + 1.0).collect();
    let new1: Vec<f32> = new.iter().map(|z| z + 1.0).collect();
    let w1: Vec<f32> = old1.iter().enumerate().map(|(i, &z)| if i % 2 == 1 { 0.0 } else { z }).collect();
    let mut out = [0.0; 4];
    project_onto(&old, &w0, &new, &mut out);
    close(&out, &[-0.375, -0.5, 0.0, 0.875], 1e-6);
    project_onto(&old1, &w1, &new1, &mut out);
    close(&out, &[0.0, 0.5, 1.0, 1.5], 1e-6);
}

fn c51_support(v_min: f32, v_max: f32, n: usize) -> Vec<f32> {
    (0..n).map(|i| v_min + (v_max - v_min) * i as f32 / (n - 1) as f32).collect()
}

/// [1] Tz exactly on an atom, on V_min and on V_max: the whole mass stays there (l == u).
#[test]
fn projection_mass_on_atoms_is_kept() {
    let support = c51_support(-10.0, 10.0, 51); // Δz = 0.4
    let mut one_hot = vec![0.0; 51];
    let mut out = vec![0.0; 51];
    // Mass at z_30 = 2.0; r = 0.8, γ = 1 → Tz = 2.8 = z_32 exactly.
    one_hot[30] = 1.0;
    project_distribution(&support, &one_hot, 0.8, 1.0, &mut out);
    assert!((out[32] - 1.0).abs() < 1e-5, "{:?}", &out[30..35]);
    assert!((out.iter().sum::<f32>() - 1.0).abs() < 1e-6);
    // Tz = V_min and V_max.
    project_distribution(&support, &one_hot, -12.0, 1.0, &mut out);
    assert!((out[0] - 1.0).abs() < 1e-6, "{:?}", &out[..3]);
    project_distribution(&support, &one_hot, 8.0, 1.0, &mut out);
    assert!((out[50] - 1.0).abs() < 1e-6, "{:?}", &out[48..]);
    // Integer support: exact.
    let s = [0.0, 1.0, 2.0, 3.0, 4.0];
    let mut o = [0.0; 5];
    project_distribution(&s, &[0.2; 5], 1.0, 1.0, &mut o);
    assert_eq!(o, [0.0, 0.2, 0.2, 0.2, 0.4]);
}

/// [2] Terminal: Tz = clamp(r) regardless of the next-state distribution.
#[test]
fn projection_terminal_ignores_next_distribution() {
    let support = c51_support(-10.0, 10.0, 51);
    let mut a = vec![0.0; 51];
    let mut b = vec![0.0; 51];
    let uniform = vec![1.0 / 51.0; 51];
    let mut peaked = vec![0.0; 51];
    peaked[50] = 1.0;
    project_distribution(&support, &uniform, -10.0, 0.0, &mut a);
    project_distribution(&support, &peaked, -10.0, 0.0, &mut b);
    assert!((a[0] - 1.0).abs() < 1e-5 && (b[0] - 1.0).abs() < 1e-6, "{} {}", a[0], b[0]);
    close(&a, &b, 1e-5);
    // r between atoms: split 3:1 between z_25 = 0 and z_26 = 0.4 for r = 0.1.
    project_distribution(&support, &peaked, 0.1, 0.0, &mut b);
    assert!((b[25] - 0.75).abs() < 1e-5 && (b[26] - 0.25).abs() < 1e-5, "{} {}", b[25], b[26]);
    // Rewards past the support clamp to the end atoms.
    project_distribution(&support, &uniform, 25.0, 0.0, &mut a);
    assert!((a[50] - 1.0).abs() < 1e-5);
}

/// [5] Fuzz random (V_min, V_max, N): rows stay distributions, mean follows r + γ·mean when unclamped.
#[test]
fn projection_fuzz_rows_sum_to_one() {
    let mut rng = Pcg64::seed_from_u64(11);
    for case in 0..2000 {
        let n = rng.random_range(2..80usize);
        let v_min = rng.random_range(-50.0..10.0f32);
        let v_max = v_min + rng.random_range(0.01..60.0f32);
        let support = c51_support(v_min, v_max, n);
        let mut p: Vec<f32> = (0..n).map(|_| rng.random::<f32>()).collect();
        let s: f32 = p.iter().sum();
        p.iter_mut().for_each(|x| *x /= s);
        let r = rng.random_range(-2.0 * (v_max - v_min)..2.0 * (v_max - v_min)) + v_min;
        let d = if rng.random::<f32>() < 0.2 { 0.0 } else { rng.random::<f32>() };
        let mut out = vec![0.0; n];
        project_distribution(&support, &p, r, d, &mut out);
        let sum: f32 = out.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5, "case {case}: n {n} [{v_min}, {v_max}] r {r} d {d}: sum {sum}");
        assert!(out.iter().all(|&x| (0.0..=1.0 + 1e-6).contains(&x)), "case {case}: {out:?}");
    }
    // Projection preserves the mean when nothing is clamped.
    let support = c51_support(-10.0, 10.0, 51);
    let mut p = vec![0.0; 51];
    p[20..31].iter_mut().for_each(|x| *x = 1.0 / 11.0);
    let mut out = vec![0.0; 51];
    project_distribution(&support, &p, 0.37, 0.9, &mut out);
    let mean = |q: &[f32]| q.iter().zip(&support).map(|(a, z)| a * z).sum::<f32>();
    assert!((mean(&out) - (0.37 + 0.9 * mean(&p))).abs() < 1e-4);
}

#[test]
fn projection_batch_matches_rows() {
    let support = c51_support(-1.0, 1.0, 5);
    let probs = [0.2, 0.2, 0.2, 0.2, 0.2, 0.0, 0.0, 1.0, 0.0, 0.0];
    let mut out = [0.0; 10];
    project_batch(&support, &probs, &[0.5, -0.25], &[0.9, 0.0], &mut out);
    let mut row = [0.0; 5];
    project_distribution(&support, &probs[..5], 0.5, 0.9, &mut row);
    assert_eq!(&out[..5], &row);
    project_distribution(&support, &probs[5..], -0.25, 0.0, &mut row);
    assert_eq!(&out[5..], &row);
    close(&out[5..], &[0.0, 0.5, 0.5, 0.0, 0.0], 1e-6);
}

/// [3] KL priority is 0 when p == m; KL = CE − H(m).
#[test]
fn kl_priority_zero_when_prediction_matches() {
    let m = [0.1f32, 0.0, 0.6, 0.3];
    let log_m: Vec<f32> = m.iter().map(|&x| if x > 0.0 { x.ln() } else { -1e4 }).collect();
    assert!(kl_divergence(&m, &log_m).abs() < 1e-7);
    let ce = cross_entropy(&m, &log_m);
    assert!((ce - entropy(&m)).abs() < 1e-6);
    assert!(kl_from_cross_entropy(ce, &m) < 1e-6);
    let p = [0.25f32, 0.25, 0.25, 0.25];
    let log_p: Vec<f32> = p.iter().map(|x| x.ln()).collect();
    let kl = kl_divergence(&m, &log_p);
    let expected = 0.1 * (0.4f64).ln() + 0.6 * (2.4f64).ln() + 0.3 * (1.2f64).ln();
    assert!((kl as f64 - expected).abs() < 1e-6, "{kl} vs {expected}");
    assert!((kl_from_cross_entropy(cross_entropy(&m, &log_p), &m) - kl).abs() < 1e-6);
}

/// [4] Logits of ±1e4 give finite log-probabilities, loss and KL (no log 0).
#[test]
fn log_softmax_of_extreme_logits_is_finite() {
    let logits = [1e4f32, -1e4, 0.0, 1e4];
    let mut lp = [0.0; 4];
    log_softmax(&logits, &mut lp);
    assert!(lp.iter().all(|x| x.is_finite()), "{lp:?}");
    assert!((lp[0] - (0.5f32).ln()).abs() < 1e-6 && lp[1] < -1e4);
    let m = [0.25f32, 0.25, 0.25, 0.25];
    let ce = cross_entropy(&m, &lp);
    assert!(ce.is_finite() && ce > 1e3, "{ce}");
    assert!(kl_divergence(&m, &lp).is_finite());
    let probs_sum: f64 = lp.iter().map(|&x| (x as f64).exp()).sum();
    assert!((probs_sum - 1.0).abs() < 1e-6);
}

// ---------------------------------------------------------------- n-step

fn rec(reward: f32, terminated: bool, truncated: bool) -> StepRecord {
    StepRecord { reward, terminated, truncated }
}

/// [6] dopamine replay regression: rewards 0..9, terminal after step 3, n = 3, γ = 1
/// → returns [3, 6, 5, _, 15, 18, 21, 24]. Transitions 1, 2, 3 end terminal; 0 and 4.. bootstrap.
#[test]
fn n_step_across_episode_end() {
    let steps: Vec<StepRecord> = (0..10).map(|i| rec(i as f32, i == 3, false)).collect();
    let episode_end = |t: usize| if t <= 3 { 4 } else { 10 };
    let targets: Vec<_> = (0..10).map(|t| n_step_target(steps[t..episode_end(t)].iter().copied(), 3, 1.0)).collect();
    let returns: Vec<f64> = targets.iter().map(|x| x.ret).collect();
    assert_eq!(&returns[..3], &[3.0, 6.0, 5.0]);
    assert_eq!(&returns[4..8], &[15.0, 18.0, 21.0, 24.0]);
    let terminal: Vec<u8> = targets.iter().map(|x| x.terminated as u8).collect();
    assert_eq!(terminal, [0, 1, 1, 1, 0, 0, 0, 0, 0, 0]);
    let discounts: Vec<f64> = targets.iter().map(|x| x.discount).collect();
    assert_eq!(&discounts[..5], &[1.0, 0.0, 0.0, 0.0, 1.0]);
}

/// [7] SB3 test_n_step_replay: termination cuts with done, truncation cuts and bootstraps with γ^k, else γ^n.
#[test]
fn n_step_termination_vs_truncation() {
    let g = 0.9;
    let t = n_step_target([rec(1.0, false, false), rec(1.0, true, false), rec(1.0, false, false)], 3, g);
    assert_eq!((t.ret, t.discount, t.steps, t.terminated), (1.0 + g, 0.0, 2, true));
    let t = n_step_target([rec(1.0, false, false), rec(1.0, false, true), rec(1.0, false, false)], 3, g);
    assert_eq!((t.ret, t.discount, t.steps, t.terminated), (1.0 + g, g * g, 2, false));
    let t = n_step_target([rec(1.0, false, false); 5], 3, g);
    assert_eq!((t.ret, t.discount, t.steps), (1.0 + g + g * g, g * g * g, 3));
}

// ---------------------------------------------------------------- schedules

#[test]
fn epsilon_reaches_min_at_the_fraction_and_round_trips_serde() {
    let budget = 250_000;
    let e = ExponentialEpsilon::reaching_min_at(1.0, 0.01, budget, DEFAULT_EPSILON_FRACTION).unwrap();
    let at = (0.6 * budget as f64) as u64;
    assert_eq!(e.value(0), 1.0);
    assert!(e.value(at - 1) > 0.01 && e.value(at - 1) < 0.0101, "{}", e.value(at - 1));
    assert_eq!(e.value(at), 0.01);
    assert_eq!(e.value(u64::MAX), 0.01);
    // Monotone non-increasing.
    let mut prev = 2.0;
    for t in (0..budget).step_by(997) {
        assert!(e.value(t) <= prev);
        prev = e.value(t);
    }
    let json = serde_json::to_string(&e).unwrap();
    let back: ExponentialEpsilon = serde_json::from_str(&json).unwrap();
    assert_eq!(back, e);
    assert_eq!(back.value(12_345).to_bits(), e.value(12_345).to_bits());
    assert!(ExponentialEpsilon::new(1.0, 0.01, 1.5).is_err());
    assert!(ExponentialEpsilon::reaching_min_at(1.0, 0.01, 10, 0.0).is_err());
}

#[test]
fn beta_anneals_linearly_and_round_trips_serde() {
    let b = LinearBeta::new(0.4, 1.0, 1000).unwrap();
    assert_eq!(b.value(0), 0.4);
    assert!((b.value(250) - 0.55).abs() < 1e-12);
    assert_eq!(b.value(1000), 1.0);
    assert_eq!(b.value(10_000), 1.0);
    let back: LinearBeta = toml::from_str(&toml::to_string(&b).unwrap()).unwrap();
    assert_eq!(back, b);
    assert!(LinearBeta::new(0.4, 1.5, 10).is_err());
    assert_eq!(LinearBeta::new(0.4, 1.0, 0).unwrap().value(0), 1.0);
}
