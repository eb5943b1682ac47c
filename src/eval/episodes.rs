//! The fixed episode list of an evaluation, and which env plays which episode.
//!
//! Episode `i` gets a (start, goal) pair from a list of all pairs shuffled once
//! by the eval seed and then cycled, so every pair is played equally often (±1)
//! whatever the episode count, and its env reset seed is sub-seed `i` of the
//! evaluation stream, which training never draws from. With `k` envs, env `j`
//! plays exactly episodes `j, j + k, j + 2k, ...` — a fixed share decided
//! before anything runs, so short episodes cannot crowd out long ones
//! (RL_TRAPS 23) and the results do not depend on the number of envs.

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_pcg::Pcg64;

use crate::agent::{derive_seed, streams};

/// One episode of an evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpisodeSpec {
    /// 0-based index in the list.
    pub index: usize,
    /// Index into the world's start poses.
    pub start: usize,
    /// Index into the world's goals (`None` for worlds without goals).
    pub goal: Option<usize>,
    /// Seed of the env reset (sensor noise and anything else random).
    pub seed: u64,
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
            EpisodeSpec { index: i, start, goal, seed: derive_seed(seed, streams::EVAL_ENV, i as u64) }
        })
        .collect()
}

/// The episodes env `env` of `envs` plays, in order.
pub fn share(list: &[EpisodeSpec], env: usize, envs: usize) -> Vec<EpisodeSpec> {
    list.iter().copied().skip(env).step_by(envs.max(1)).collect()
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
