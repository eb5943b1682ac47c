//! The fixed episode list of an evaluation, and which env plays which episode.
//!
//! Episode `i` gets a (start, goal) pair from a list of all pairs shuffled once
//! by the eval seed and then cycled, so every pair is played equally often (±1)
//! whatever the episode count, and its env reset seed is sub-seed `i` of the
//! evaluation stream, which training never draws from. With `k` envs, env `j`
//! plays exactly episodes `j, j + k, j + 2k, ...` — a fixed share decided
//! before anything runs, so short episodes cannot crowd out long ones
//! and the results do not depend on the number of envs.
//!
//! Each episode also carries its start jitter: three uniform draws in [−1, 1]
//! from its own sub-seed, which the world's `start_jitter_*` half-widths scale
//! ([`crate::sim::StartJitter`]). A rerun with the same eval seed replays the
//! same jittered starts, bit for bit.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use crate::agent::{derive_seed, streams};

/// One episode of an evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeSpec {
    /// 0-based index in the list.
    pub index: usize,
    /// Index into the world's start poses.
    pub start: usize,
    /// Index into the world's goals (`None` for worlds without goals).
    pub goal: Option<usize>,
    /// Seed of the env reset (sensor noise and anything else random).
    pub seed: u64,
    /// Unit start offsets (x, y, yaw) in [−1, 1]: the jitter before the world's half-widths scale it.
    pub jitter: [f32; 3],
}

/// Sub-stream of an episode's seed that its start jitter is drawn from.
const JITTER_SUBSTREAM: u64 = u64::MAX - 2;

/// The unit jitter of the episode whose reset seed is `seed`.
pub fn unit_jitter(seed: u64) -> [f32; 3] {
    let mut rng = Pcg64::seed_from_u64(derive_seed(seed, streams::EVAL_ENV, JITTER_SUBSTREAM));
    [rng.random_range(-1.0..=1.0), rng.random_range(-1.0..=1.0), rng.random_range(-1.0..=1.0)]
}

/// `episodes` episodes over `starts` start poses and `goals` goals (0: none), from `seed`.
pub fn episode_list(starts: usize, goals: usize, episodes: usize, seed: u64) -> Vec<EpisodeSpec> {
    let mut pairs: Vec<(usize, Option<usize>)> = if goals == 0 {
        (0..starts).map(|s| (s, None)).collect()
    } else {
        (0..starts).flat_map(|s| (0..goals).map(move |g| (s, Some(g)))).collect()
    };
    pairs.shuffle(&mut Pcg64::seed_from_u64(derive_seed(seed, streams::EVAL_ENV, u64::MAX)));
    (0..episodes)
        .map(|i| {
            let (start, goal) = pairs[i % pairs.len().max(1)];
            let seed = derive_seed(seed, streams::EVAL_ENV, i as u64);
            EpisodeSpec { index: i, start, goal, seed, jitter: unit_jitter(seed) }
        })
        .collect()
}

/// The episodes env `env` of `envs` plays, in order.
pub fn share(list: &[EpisodeSpec], env: usize, envs: usize) -> Vec<EpisodeSpec> {
    list.iter().copied().skip(env).step_by(envs.max(1)).collect()
}

/// The seed of layout `index` of a training run with seed `run_seed` on a procedural world
/// (layout `index` serves episodes `index·K ..` with K the world's `resample_every`). The
/// training loop draws its layouts with it, and `navrl eval --layouts training` replays them.
pub fn training_layout_seed(run_seed: u64, index: u64) -> u64 {
    crate::sim::procedural::train_layout_seed(derive_seed(run_seed, streams::TRAIN_LAYOUT, index))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_are_balanced_and_reproducible() {
        let list = episode_list(5, 10, 1000, 1_000_000);
        assert_eq!(list, episode_list(5, 10, 1000, 1_000_000));
        let mut counts = vec![0; 50];
        for e in &list {
            counts[e.start * 10 + e.goal.unwrap()] += 1;
        }
        assert!(counts.iter().all(|&c| c == 20), "{counts:?}");
        let other = episode_list(5, 10, 1000, 7);
        assert_ne!(list, other, "the seed decides the order");
        let none = episode_list(12, 0, 600, 1);
        assert!(none.iter().all(|e| e.goal.is_none()));
        assert_eq!(none.iter().filter(|e| e.start == 3).count(), 50);
    }

    #[test]
    fn jitter_is_reproducible_bounded_and_spread() {
        let list = episode_list(12, 0, 600, 1_000_000);
        assert_eq!(list, episode_list(12, 0, 600, 1_000_000));
        let other = episode_list(12, 0, 600, 7);
        assert!(list.iter().zip(&other).all(|(a, b)| a.jitter != b.jitter), "the seed decides the jitter");
        for k in 0..3 {
            let u: Vec<f32> = list.iter().map(|e| e.jitter[k]).collect();
            assert!(u.iter().all(|v| (-1.0..=1.0).contains(v)));
            // Uniform on [−1, 1]: mean ≈ 0, and both ends reached closely over 600 draws.
            let mean = u.iter().sum::<f32>() / u.len() as f32;
            assert!(mean.abs() < 0.1, "axis {k}: mean {mean}");
            assert!(u.iter().cloned().fold(f32::MAX, f32::min) < -0.95 && u.iter().cloned().fold(f32::MIN, f32::max) > 0.95);
        }
        // Episodes of one start differ from each other: the 600 episodes are 600 distinct starts.
        let mut seen: Vec<[u32; 3]> = list.iter().map(|e| e.jitter.map(f32::to_bits)).collect();
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), 600);
    }

    #[test]
    fn jitter_scales_and_wraps() {
        use crate::sim::{Pose2, StartJitter};
        let j = StartJitter { position_m: 0.05, yaw_rad: 10f32.to_radians() };
        let p = j.apply(Pose2 { x: 1.0, y: -1.0, yaw: 3.1 }, [1.0, -1.0, 1.0]);
        assert!((p.x - 1.05).abs() < 1e-6 && (p.y + 1.05).abs() < 1e-6);
        // 3.1 rad + 10° passes π and wraps to the negative side.
        let want = 3.1 + 10f32.to_radians() - std::f32::consts::TAU;
        assert!((p.yaw - want).abs() < 1e-5 && p.yaw > -std::f32::consts::PI, "{}", p.yaw);
        let none = StartJitter::default();
        let q = Pose2 { x: 0.3, y: 0.2, yaw: -1.0 };
        assert_eq!(none.apply(q, [0.7, -0.2, 1.0]), q);
    }

    #[test]
    fn shares_partition_the_list() {
        let list = episode_list(4, 0, 10, 0);
        let mut seen: Vec<usize> = (0..3).flat_map(|j| share(&list, j, 3)).map(|e| e.index).collect();
        seen.sort();
        assert_eq!(seen, (0..10).collect::<Vec<_>>());
        assert_eq!(share(&list, 1, 3).iter().map(|e| e.index).collect::<Vec<_>>(), vec![1, 4, 7]);
    }

    #[test]
    fn eval_seeds_differ_from_training_seeds() {
        let list = episode_list(4, 0, 500, 0);
        let train: std::collections::HashSet<u64> = (0..10_000).map(|e| derive_seed(0, streams::TRAIN_ENV, e)).collect();
        assert!(list.iter().all(|e| !train.contains(&e.seed)));
    }
}
