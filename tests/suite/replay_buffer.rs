//! The prioritized n-step buffer end to end: the known PER and n-step pitfalls through
//! the real push/sample/update path, frame stacks, lanes, save/load.
//!
//! Frames are 1×1 (or small) images whose quantised value is a frame id, so
//! a sampled stack says exactly which stored frames it was rebuilt from.

use navrl::replay::{quantise, PrioritizedReplay, ReplayConfig, SampledBatch, StepRecord};
use navrl::Error;
use rand::SeedableRng;
use rand_pcg::Pcg64;

fn cfg(capacity: usize, n_step: usize, stack: usize, gamma: f64) -> ReplayConfig {
    let mut c = ReplayConfig::new(capacity, 1, 1, n_step);
    c.stack = stack;
    c.gamma = gamma;
    c
}

/// A 1×1 frame whose quantised value is `id` (< 256).
fn frame(id: usize) -> [f32; 1] {
    assert!(id < 256);
    [id as f32 / 255.0]
}

fn ids(values: &[f32]) -> Vec<usize> {
    values.iter().map(|&v| quantise(v) as usize).collect()
}

/// [6] Rewards 0..9, terminal after step 3, n = 3, γ = 1 → [3, 6, 5, _, 15, 18, 21, 24];
/// the running episode's last two transitions are cut at the newest row (write head).
#[test]
fn dopamine_n_step_regression_through_the_buffer() {
    let mut r = PrioritizedReplay::new(cfg(64, 3, 4, 1.0)).unwrap();
    let mut id = 0;
    r.start_episode(0, &frame(id), &[]).unwrap();
    for step in 0..10usize {
        id += 1;
        r.push_step(0, step, StepRecord { reward: step as f32, terminated: step == 3, truncated: false }, &frame(id), &[]).unwrap();
        if step == 3 {
            id += 1;
            r.start_episode(0, &frame(id), &[]).unwrap();
        }
    }
    // Rows: episode 1 = rows 0..=4 (row 4 its final frame), episode 2 starts at row 5.
    let rows = [0, 1, 2, 3, 5, 6, 7, 8, 9, 10];
    let t: Vec<_> = rows.iter().map(|&i| r.transition(i).unwrap()).collect();
    let returns: Vec<f64> = t.iter().map(|x| x.target.ret).collect();
    assert_eq!(returns, [3.0, 6.0, 5.0, 3.0, 15.0, 18.0, 21.0, 24.0, 17.0, 9.0]);
    let terminal: Vec<u8> = t.iter().map(|x| x.target.terminated as u8).collect();
    assert_eq!(terminal, [0, 1, 1, 1, 0, 0, 0, 0, 0, 0]);
    let steps: Vec<usize> = t.iter().map(|x| x.target.steps).collect();
    assert_eq!(steps, [3, 3, 2, 1, 3, 3, 3, 3, 2, 1]);
    let discounts: Vec<f64> = t.iter().map(|x| x.target.discount).collect();
    assert_eq!(discounts, [1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
    assert_eq!(t.iter().map(|x| x.action).collect::<Vec<_>>(), (0..10).collect::<Vec<_>>());
    // Episode 1's final row and episode 2's newest row are not transitions.
    assert!(r.transition(4).is_none() && r.transition(11).is_none());
    assert_eq!(r.len(), 10);
    // Stacks: the first frame repeats at an episode start, never the previous episode's frames.
    assert_eq!(t[0].stack_rows, [0, 0, 0, 0]);
    assert_eq!(t[2].stack_rows, [0, 0, 1, 2]);
    assert_eq!(t[4].stack_rows, [5, 5, 5, 5]);
    assert_eq!(t[5].stack_rows, [5, 5, 5, 6]);
    assert_eq!(t[9].stack_rows, [7, 8, 9, 10]);
    assert_eq!(t[3].next_stack_rows, [1, 2, 3, 4]);
    assert_eq!(t[8].next_stack_rows, [8, 9, 10, 11]);
}

/// [7] γ = 0.5, n = 3: termination → return cut, discount 0; truncation → cut, γ^k from the
/// final frame; a long episode → γ^n.
#[test]
fn termination_truncation_and_full_windows() {
    let mut r = PrioritizedReplay::new(cfg(64, 3, 2, 0.5)).unwrap();
    // Episode A (frames 0..=2): terminates after 2 steps. Rows 0, 1, final 2.
    r.start_episode(0, &frame(0), &[]).unwrap();
    r.push_step(0, 0, StepRecord::running(1.0), &frame(1), &[]).unwrap();
    r.push_step(0, 0, StepRecord { reward: 1.0, terminated: true, truncated: false }, &frame(2), &[]).unwrap();
    // Episode B (rows 3..=5): truncated after 2 steps.
    r.start_episode(0, &frame(3), &[]).unwrap();
    r.push_step(0, 0, StepRecord::running(1.0), &frame(4), &[]).unwrap();
    r.push_step(0, 0, StepRecord { reward: 1.0, terminated: false, truncated: true }, &frame(5), &[]).unwrap();
    // Episode C (rows 6..): 5 steps, still running.
    r.start_episode(0, &frame(6), &[]).unwrap();
    for i in 0..5 {
        r.push_step(0, 0, StepRecord::running(1.0), &frame(7 + i), &[]).unwrap();
    }
    let a = r.transition(0).unwrap().target;
    assert_eq!((a.ret, a.discount, a.terminated), (1.5, 0.0, true));
    let b = r.transition(3).unwrap();
    assert_eq!((b.target.ret, b.target.discount, b.target.terminated), (1.5, 0.25, false));
    assert_eq!(b.next_stack_rows, [4, 5]);
    let c = r.transition(6).unwrap().target;
    assert_eq!((c.ret, c.discount, c.steps), (1.75, 0.125, 3));
    // Pushing after an ended episode without a reset is an error, not a silent merge.
    assert!(matches!(r.push_step(0, 0, StepRecord::running(1.0), &frame(0), &[]), Ok(())));
    r.push_step(0, 0, StepRecord { reward: 1.0, terminated: true, truncated: false }, &frame(0), &[]).unwrap();
    let err = r.push_step(0, 0, StepRecord::running(1.0), &frame(0), &[]).unwrap_err();
    assert!(err.to_string().contains("start_episode"), "{err}");
}

/// Replays a stream of episodes into `lanes` lanes, then checks every sampled
/// transition against the ground truth computed from frame ids.
fn check_stream(lanes: usize, capacity: usize, stack: usize, n: usize, episode_len: usize, frames_per_lane: usize) {
    let gamma = 0.5;
    let mut c = cfg(capacity, n, stack, gamma);
    c.lanes = lanes;
    let mut r = PrioritizedReplay::new(c).unwrap();
    // Frame k of lane l has id l*frames_per_lane + k; episode e of a lane spans frames
    // e*(L+1) ..= e*(L+1)+L; even episodes terminate, odd ones truncate; reward of the
    // step leaving frame k is k.
    let per_ep = episode_len + 1;
    let stride = frames_per_lane;
    assert!(lanes * stride <= 256, "frame ids must fit in a u8");
    let mut k = vec![0usize; lanes];
    for _ in 0..frames_per_lane {
        for (l, kl) in k.iter_mut().enumerate() {
            let kk = *kl;
            let id = l * stride + kk;
            if kk.is_multiple_of(per_ep) {
                r.start_episode(l, &frame(id), &[]).unwrap();
            } else {
                let end = kk % per_ep == episode_len;
                let ep = kk / per_ep;
                r.push_step(
                    l,
                    kk % 10,
                    StepRecord { reward: (kk - 1) as f32, terminated: end && ep.is_multiple_of(2), truncated: end && ep % 2 == 1 },
                    &frame(id),
                    &[],
                )
                .unwrap();
            }
            *kl += 1;
        }
    }
    let newest: Vec<usize> = k.iter().map(|&x| x - 1).collect();
    let mut batch = SampledBatch::default();
    let mut rng = Pcg64::seed_from_u64(5);
    let mut seen = std::collections::BTreeSet::new();
    for _ in 0..300 {
        r.sample(32, 0.4, &mut rng, &mut batch).unwrap();
        for b in 0..32 {
            let obs = ids(&batch.obs[b * stack..(b + 1) * stack]);
            let next = ids(&batch.next_obs[b * stack..(b + 1) * stack]);
            let lane = obs[stack - 1] / stride;
            let kt = obs[stack - 1] % stride;
            seen.insert((lane, kt));
            let ep_start = kt / per_ep * per_ep;
            let ep_end = ep_start + episode_len;
            let terminal_ep = (kt / per_ep).is_multiple_of(2);
            assert!(kt < ep_end, "sampled an episode's final frame as a state");
            // The oldest frame still stored in this lane.
            let oldest = (newest[lane] + 1).saturating_sub(capacity / lanes);
            let want: Vec<usize> = (0..stack).map(|c| lane * stride + (kt + c + 1).saturating_sub(stack).max(ep_start)).collect();
            assert_eq!(obs, want, "stack of lane {lane} frame {kt} (oldest stored {oldest})");
            assert!(want.iter().all(|&w| w % stride >= oldest), "stack reaches overwritten frames");
            let m = n.min(ep_end - kt).min(newest[lane] - kt);
            let ret: f64 = (0..m).map(|i| gamma.powi(i as i32) * (kt + i) as f64).sum();
            let hits_end = kt + m == ep_end;
            let disc = if hits_end && terminal_ep { 0.0 } else { gamma.powi(m as i32) };
            assert_eq!(batch.returns[b], ret as f32, "return of lane {lane} frame {kt}, window {m}");
            assert_eq!(batch.discounts[b], disc as f32, "discount of lane {lane} frame {kt}, window {m}");
            let knext = kt + m;
            let want_next: Vec<usize> = (0..stack).map(|c| lane * stride + (knext + c + 1).saturating_sub(stack).max(ep_start)).collect();
            assert_eq!(next, want_next, "next stack of lane {lane} frame {kt}");
            assert_eq!(batch.actions[b], (kt + 1) % 10);
            assert!(batch.weights[b] > 0.0 && batch.weights[b] <= 1.0);
        }
    }
    // Every stored transition whose stack is complete was reachable.
    let mut expected = std::collections::BTreeSet::new();
    for (lane, &last) in newest.iter().enumerate() {
        let oldest = (last + 1).saturating_sub(capacity / lanes);
        for kt in oldest..last {
            let ep_start = kt / per_ep * per_ep;
            if kt % per_ep != episode_len && (kt + 1).saturating_sub(stack).max(ep_start) >= oldest {
                expected.insert((lane, kt));
            }
        }
    }
    assert_eq!(seen, expected);
    assert_eq!(r.len(), expected.len());
}

/// [8] Full buffer: the newest row acts as a truncation (γ^k), no transition mixes two
/// episodes, stacks never reach overwritten rows.
#[test]
fn full_buffer_write_head_and_episode_boundaries() {
    check_stream(1, 23, 4, 3, 7, 120);
    check_stream(1, 16, 2, 1, 30, 100); // episodes longer than the ring
}

/// Parallel envs: interleaved lanes never mix.
#[test]
fn lanes_keep_streams_apart() {
    check_stream(3, 3 * 20, 4, 3, 6, 80);
}

/// [11] IS weights: w_i = (N·P(i))^-β with N the current size (3), not the capacity (20),
/// normalised by the batch maximum.
#[test]
fn importance_weights_hand_computed() {
    let mut c = cfg(20, 1, 1, 0.9);
    c.alpha = 1.0;
    c.eps = 0.5;
    let mut r = PrioritizedReplay::new(c).unwrap();
    r.start_episode(0, &frame(0), &[]).unwrap();
    for i in 0..3 {
        r.push_step(0, 0, StepRecord::running(0.0), &frame(i + 1), &[]).unwrap();
    }
    let gens: Vec<u32> = (0..3).map(|i| r.generation(i)).collect();
    r.update_priorities(&[0, 1, 2], &gens, &[0.5, 1.5, 4.5]).unwrap(); // priorities 1, 2, 5; total 8
    assert_eq!((r.priority(0), r.priority(1), r.priority(2), r.total_priority()), (1.0, 2.0, 5.0, 8.0));
    assert!((r.importance_weight(0, 0.5) - (3.0f64 / 8.0).powf(-0.5)).abs() < 1e-12);
    assert!((r.importance_weight(2, 0.5) - (15.0f64 / 8.0).powf(-0.5)).abs() < 1e-12);
    let mut batch = SampledBatch::default();
    r.sample(16, 0.5, &mut Pcg64::seed_from_u64(1), &mut batch).unwrap();
    let want = [1.0, 0.5f64.sqrt(), 0.2f64.sqrt()]; // (P_i / P_0)^-0.5 with P = [1, 2, 5] / 8
    let mut count = [0; 3];
    for (&i, &w) in batch.indices.iter().zip(&batch.weights) {
        assert!((w as f64 - want[i]).abs() < 1e-6, "slot {i}: weight {w}, want {}", want[i]);
        count[i] += 1;
    }
    // Stratified: 16 strata of width 0.5 over (0,1], (1,3], (3,8] → exactly 2, 4, 10.
    assert_eq!(count, [2, 4, 10]);
}

/// [12] New items enter at the max *tree* value (α applied once); [13] priorities are floats.
#[test]
fn new_items_enter_at_max_tree_value() {
    let mut c = cfg(32, 1, 1, 0.9);
    c.alpha = 0.5;
    c.eps = 0.5;
    let mut r = PrioritizedReplay::new(c).unwrap();
    r.start_episode(0, &frame(0), &[]).unwrap();
    r.push_step(0, 0, StepRecord::running(0.0), &frame(1), &[]).unwrap();
    assert_eq!(r.priority(0), 1.0);
    r.update_priorities(&[0], &[r.generation(0)], &[3.5]).unwrap(); // (3.5 + 0.5)^0.5 = 2
    assert_eq!((r.priority(0), r.max_priority()), (2.0, 2.0));
    r.push_step(0, 0, StepRecord::running(0.0), &frame(2), &[]).unwrap();
    assert_eq!(r.priority(1), 2.0, "new item must get max tree value 2, not 2^α");
    r.update_priorities(&[1], &[r.generation(1)], &[0.3]).unwrap();
    assert_eq!(r.priority(1), (0.3f32 as f64 + 0.5).powf(0.5));
    assert_eq!(r.max_priority(), 2.0);
}

/// [14] Zero losses give finite weights; NaN or inf is rejected before anything changes.
#[test]
fn zero_and_nan_priorities() {
    let mut r = PrioritizedReplay::new(cfg(32, 1, 1, 0.9)).unwrap();
    r.start_episode(0, &frame(0), &[]).unwrap();
    for i in 0..5 {
        r.push_step(0, 0, StepRecord::running(0.0), &frame(i + 1), &[]).unwrap();
    }
    let idx = [0, 1, 2, 3, 4];
    let gens: Vec<u32> = idx.iter().map(|&i| r.generation(i)).collect();
    r.update_priorities(&idx, &gens, &[0.0, 0.0, 0.0, 0.0, 2.0]).unwrap();
    assert!(r.priority(0) > 0.0);
    let mut batch = SampledBatch::default();
    r.sample(32, 1.0, &mut Pcg64::seed_from_u64(2), &mut batch).unwrap();
    assert!(batch.weights.iter().all(|w| w.is_finite() && *w > 0.0 && *w <= 1.0), "{:?}", batch.weights);
    assert!(r.importance_weight(0, 1.0).is_finite());
    // All-zero losses: every item keeps eps^α, sampling is uniform, weights are all 1.
    r.update_priorities(&idx, &gens, &[0.0; 5]).unwrap();
    r.sample(10, 1.0, &mut Pcg64::seed_from_u64(2), &mut batch).unwrap();
    assert_eq!(batch.indices, [0, 0, 1, 1, 2, 2, 3, 3, 4, 4]);
    assert!(batch.weights.iter().all(|&w| w == 1.0), "{:?}", batch.weights);

    let before: Vec<f64> = idx.iter().map(|&i| r.priority(i)).collect();
    for bad in [f32::NAN, f32::INFINITY] {
        let err = r.update_priorities(&idx, &gens, &[1.0, 1.0, bad, 1.0, 1.0]).unwrap_err();
        assert!(matches!(err, Error::NonFinite { .. }), "{err}");
        assert!(err.to_string().contains("slot 2"), "{err}");
    }
    let after: Vec<f64> = idx.iter().map(|&i| r.priority(i)).collect();
    assert_eq!(before, after);
    assert!(matches!(r.update_priorities(&idx, &gens, &[1.0]), Err(Error::Shape { .. })));
}

/// [15] A priority computed for a slot that was overwritten meanwhile is ignored.
#[test]
fn stale_priority_updates_are_ignored() {
    let mut r = PrioritizedReplay::new(cfg(10, 1, 1, 0.9)).unwrap();
    r.start_episode(0, &frame(0), &[]).unwrap();
    for i in 0..5 {
        r.push_step(0, 0, StepRecord::running(0.0), &frame(i + 1), &[]).unwrap();
    }
    let mut batch = SampledBatch::default();
    r.sample(4, 0.4, &mut Pcg64::seed_from_u64(3), &mut batch).unwrap();
    let (indices, gens) = (batch.indices.clone(), batch.generations.clone());
    for i in 0..10 {
        r.push_step(0, 0, StepRecord::running(0.0), &frame(i + 6), &[]).unwrap();
        // overwrites every slot
    }
    let before: Vec<f64> = indices.iter().map(|&i| r.priority(i)).collect();
    r.update_priorities(&indices, &gens, &[100.0; 4]).unwrap();
    let after: Vec<f64> = indices.iter().map(|&i| r.priority(i)).collect();
    assert_eq!(before, after);
    assert_eq!(r.max_priority(), 1.0);
    // A fresh sample's generations do apply.
    r.sample(4, 0.4, &mut Pcg64::seed_from_u64(3), &mut batch).unwrap();
    r.update_priorities(&batch.indices, &batch.generations, &[100.0; 4]).unwrap();
    assert!(r.max_priority() > 1.0);
    // The final row of an episode is never made sampleable by an update.
    let newest = (0..10).find(|&i| r.transition(i).is_none()).unwrap();
    r.update_priorities(&[newest], &[r.generation(newest)], &[5.0]).unwrap();
    assert_eq!(r.priority(newest), 0.0);
}

/// Sampling frequency ∝ priority^α (chi-square, 11 dof, p = 0.001 → 31.26).
#[test]
fn sampling_frequency_follows_priority_alpha() {
    let mut r = PrioritizedReplay::new(cfg(64, 1, 1, 0.9)).unwrap();
    r.start_episode(0, &frame(0), &[]).unwrap();
    for i in 0..12 {
        r.push_step(0, 0, StepRecord::running(0.0), &frame(i + 1), &[]).unwrap();
    }
    let idx: Vec<usize> = (0..12).collect();
    let gens: Vec<u32> = idx.iter().map(|&i| r.generation(i)).collect();
    let losses: Vec<f32> = (0..12).map(|i| 0.1 + (i * 37 % 11) as f32 * 0.3).collect();
    r.update_priorities(&idx, &gens, &losses).unwrap();
    let expected: Vec<f64> = losses.iter().map(|&l| (l as f64 + 1e-6).powf(0.6)).collect();
    let sum: f64 = expected.iter().sum();
    let mut counts = [0usize; 12];
    let mut batch = SampledBatch::default();
    let mut rng = Pcg64::seed_from_u64(4);
    let draws = 2000;
    for _ in 0..draws {
        r.sample(32, 0.4, &mut rng, &mut batch).unwrap();
        batch.indices.iter().for_each(|&i| counts[i] += 1);
    }
    let total = (draws * 32) as f64;
    let chi2: f64 = counts.iter().zip(&expected).map(|(&c, &e)| (c as f64 - total * e / sum).powi(2) / (total * e / sum)).sum();
    assert!(chi2 < 31.26, "chi-square {chi2}; counts {counts:?}");
}

/// Goal features are stored per step and come back with s and s'.
#[test]
fn goal_features_follow_their_frames() {
    let mut c = cfg(32, 3, 4, 0.9);
    c.goal_features = 2;
    let mut r = PrioritizedReplay::new(c).unwrap();
    let g = |k: usize| [k as f32 / 10.0, -(k as f32) / 10.0];
    r.start_episode(0, &frame(0), &g(0)).unwrap();
    for k in 1..8 {
        r.push_step(0, 0, StepRecord::running(0.0), &frame(k), &g(k)).unwrap();
    }
    assert!(matches!(r.push_step(0, 0, StepRecord::running(0.0), &frame(9), &[0.0]), Err(Error::Shape { .. })));
    // The acting observation is rebuilt the same way as a sampled one.
    let (mut obs, mut goal) = ([0.0; 4], [0.0; 2]);
    r.latest_stack(0, &mut obs, &mut goal).unwrap();
    assert_eq!((ids(&obs), goal), (vec![4, 5, 6, 7], g(7)));
    let mut batch = SampledBatch::default();
    r.sample(16, 0.4, &mut Pcg64::seed_from_u64(6), &mut batch).unwrap();
    for b in 0..16 {
        let k = ids(&batch.obs[b * 4 + 3..b * 4 + 4])[0];
        let kn = ids(&batch.next_obs[b * 4 + 3..b * 4 + 4])[0];
        assert_eq!(&batch.goals[2 * b..2 * b + 2], &g(k));
        assert_eq!(&batch.next_goals[2 * b..2 * b + 2], &g(kn));
        assert_eq!(kn, (k + 3).min(7));
    }
}

/// Sampling reuses the output buffers: no reallocation after the first call.
#[test]
fn sampling_reuses_buffers() {
    let mut c = ReplayConfig::new(200, 8, 10, 3);
    c.goal_features = 2;
    let mut r = PrioritizedReplay::new(c).unwrap();
    let f = vec![0.5; 80];
    r.start_episode(0, &f, &[0.1, 0.2]).unwrap();
    for _ in 0..150 {
        r.push_step(0, 1, StepRecord::running(0.1), &f, &[0.1, 0.2]).unwrap();
    }
    let mut batch = SampledBatch::default();
    let mut rng = Pcg64::seed_from_u64(8);
    r.sample(32, 0.4, &mut rng, &mut batch).unwrap();
    assert_eq!(batch.obs.len(), 32 * 4 * 80);
    let ptrs = |b: &SampledBatch| {
        (b.obs.as_ptr(), b.next_obs.as_ptr(), b.weights.as_ptr(), b.indices.as_ptr(), b.goals.as_ptr(), b.returns.as_ptr())
    };
    let before = ptrs(&batch);
    for _ in 0..20 {
        r.sample(32, 0.4, &mut rng, &mut batch).unwrap();
        r.update_priorities(&batch.indices.clone(), &batch.generations.clone(), &[0.3; 32]).unwrap();
    }
    assert_eq!(before, ptrs(&batch));
}

/// Input errors are reported, not panics.
#[test]
fn bad_inputs_are_errors() {
    let mut r = PrioritizedReplay::new(ReplayConfig::new(64, 2, 2, 1)).unwrap();
    let mut batch = SampledBatch::default();
    assert!(r.sample(4, 0.4, &mut Pcg64::seed_from_u64(0), &mut batch).is_err(), "empty buffer");
    assert!(r.push_step(0, 0, StepRecord::running(0.0), &[0.0; 4], &[]).is_err(), "no episode");
    assert!(matches!(r.start_episode(0, &[0.0; 3], &[]), Err(Error::Shape { .. })));
    assert!(r.start_episode(1, &[0.0; 4], &[]).is_err(), "lane out of range");
    r.start_episode(0, &[0.0; 4], &[]).unwrap();
    assert!(matches!(r.push_step(0, 0, StepRecord::running(f32::NAN), &[0.0; 4], &[]), Err(Error::NonFinite { .. })));
    r.push_step(0, 0, StepRecord::running(1.0), &[0.0; 4], &[]).unwrap();
    // [10] A buffer holding a single transition samples it, with weight 1.
    r.sample(4, 0.4, &mut Pcg64::seed_from_u64(0), &mut batch).unwrap();
    assert_eq!((batch.indices.as_slice(), batch.weights.as_slice()), (&[0usize; 4][..], &[1.0f32; 4][..]));
    assert!(r.sample(0, 0.4, &mut Pcg64::seed_from_u64(0), &mut batch).is_err());
    assert!(r.sample(4, f64::NAN, &mut Pcg64::seed_from_u64(0), &mut batch).is_err());
    assert!(PrioritizedReplay::new(ReplayConfig::new(4, 2, 2, 3)).is_err());
}

fn filled_buffer() -> PrioritizedReplay {
    let mut c = ReplayConfig::new(2 * 24, 4, 5, 3);
    c.lanes = 2;
    c.goal_features = 2;
    let mut r = PrioritizedReplay::new(c).unwrap();
    let mut rng = Pcg64::seed_from_u64(9);
    let mut batch = SampledBatch::default();
    for step in 0..70usize {
        for lane in 0..2 {
            let f: Vec<f32> = (0..20).map(|p| ((step * 7 + p * 3 + lane) % 97) as f32 / 96.0).collect();
            let g = [step as f32 * 0.01, lane as f32];
            if step % 13 == 0 {
                r.start_episode(lane, &f, &g).unwrap();
            } else {
                r.push_step(
                    lane,
                    step % 4,
                    StepRecord {
                        reward: step as f32 * 0.1,
                        terminated: step % 13 == 12 && lane == 0,
                        truncated: step % 13 == 12 && lane == 1,
                    },
                    &f,
                    &g,
                )
                .unwrap();
            }
        }
        if step > 10 && step % 5 == 0 {
            r.sample(8, 0.5, &mut rng, &mut batch).unwrap();
            let losses: Vec<f32> = batch.returns.iter().map(|x| x.abs() * 0.37).collect();
            r.update_priorities(&batch.indices.clone(), &batch.generations.clone(), &losses).unwrap();
        }
    }
    r
}

/// Whole-buffer checkpoint: save → load → save gives identical bytes, and the
/// loaded buffer samples exactly as the original.
#[test]
fn save_load_round_trip_is_bit_exact() {
    let r = filled_buffer();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("replay.bin");
    r.save(&path).unwrap();
    let loaded = PrioritizedReplay::load(&path).unwrap();
    assert_eq!(loaded, r);
    let path2 = dir.path().join("replay2.bin");
    loaded.save(&path2).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), std::fs::read(&path2).unwrap());
    let (mut a, mut b) = (SampledBatch::default(), SampledBatch::default());
    r.sample(16, 0.6, &mut Pcg64::seed_from_u64(10), &mut a).unwrap();
    loaded.sample(16, 0.6, &mut Pcg64::seed_from_u64(10), &mut b).unwrap();
    assert_eq!(a, b);
    // Pushing after a load continues the same way as pushing into the original.
    let (mut r1, mut r2) = (r.clone(), loaded);
    for x in [&mut r1, &mut r2] {
        x.start_episode(0, &[0.25; 20], &[0.0, 0.0]).unwrap();
        x.push_step(0, 1, StepRecord::running(1.0), &[0.75; 20], &[0.0, 0.0]).unwrap();
    }
    assert_eq!(r1.to_bytes(), r2.to_bytes());
}

/// A bad, truncated or corrupted file is a clear checkpoint error naming the file.
#[test]
fn bad_checkpoint_files_are_rejected() {
    let r = filled_buffer();
    let bytes = r.to_bytes();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("replay.bin");
    let check = |data: &[u8], needle: &str| {
        std::fs::write(&path, data).unwrap();
        let err = PrioritizedReplay::load(&path).unwrap_err();
        assert!(matches!(err, Error::Checkpoint { .. }), "{err}");
        let msg = err.to_string();
        assert!(msg.contains("replay.bin") && msg.contains(needle), "{msg}");
    };
    check(&bytes[..bytes.len() - 100], "bytes");
    check(&bytes[..30], "truncated");
    check(b"not a replay file at all", "magic");
    let mut flipped = bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    check(&flipped, "checksum");
    let mut version = bytes.clone();
    version[8] = 99;
    check(&version, "version");
    assert!(matches!(PrioritizedReplay::load(&dir.path().join("missing.bin")), Err(Error::Io { .. })));
}
