//! Choosing among a run's checkpoints on a validation world (`navrl select`).
//!
//! The snapshots of one run differ widely in skill, and the last is often not the best. Choosing
//! the one that scores best on a test world would report a test-selected number, so selection
//! plays a validation world instead (`obstacles_val`: the training room with starts of its own)
//! and refuses the worlds the project reports as tests ([`TEST_WORLDS`]). The chosen checkpoint
//! is then evaluated on the test worlds like any other (`navrl eval --checkpoint`).

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::{Error, Result};

use super::{load_checkpoint, EvalOptions};

/// The worlds whose rates the project reports as test numbers (docs/EVALUATION.md): never
/// chosen on.
pub const TEST_WORLDS: &[&str] = &[
    "obstacles_eval",
    "circuit",
    "navigation_eval",
    "navigation_same",
    "procedural_obstacles_test",
    "procedural_navigation_test",
    "procedural_navigation_test_strict",
];

/// What a checkpoint is judged by: a world with goals by its goal rate (higher is better),
/// any other by its collision rate (lower is better).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Criterion {
    /// Lowest collision %.
    Collision,
    /// Highest goal %.
    Goal,
}

/// One checkpoint's validation result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// The checkpoint directory.
    pub checkpoint: PathBuf,
    /// Episodes the run had played when it was written.
    pub trained_episodes: u64,
    /// Where its validation `eval.json` is.
    pub eval_dir: PathBuf,
    /// The criterion's rate, %.
    pub pct: f64,
    /// Its 95 % Wilson interval over the validation episodes.
    pub ci95: [f64; 2],
    /// Whether an `eval.json` of the same evaluation was found and read instead of played again.
    pub reused: bool,
}

/// The result of a selection (`select-<world>.json` in the run directory).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Selection {
    /// The run directory.
    pub run: PathBuf,
    /// The validation world.
    pub world: String,
    /// What the checkpoints were judged by.
    pub criterion: Criterion,
    /// Validation episodes per checkpoint.
    pub episodes: usize,
    /// The evaluation seed.
    pub seed: u64,
    /// How the agent acted.
    pub act: String,
    /// Every checkpoint, oldest first.
    pub candidates: Vec<Candidate>,
    /// Index into `candidates` of the chosen one: the best rate, ties going to the later checkpoint.
    pub chosen: usize,
}

/// The validation world of a run's task when `navrl select` is given none: the training room's
/// own starts for obstacle avoidance, unseen procedural rooms apart from the test suites' for a
/// goal reward.
pub fn default_validation_world(reward: crate::env::RewardKind) -> &'static str {
    if reward.needs_goal() {
        "procedural_navigation_val"
    } else {
        "obstacles_val"
    }
}

/// Refuses a world the project reports as a test: choosing on it would report a test-selected number.
pub fn check_validation_world(world: &str) -> Result<()> {
    let stem = Path::new(world).file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    if TEST_WORLDS.contains(&stem.as_str()) {
        return Err(Error::Argument(format!(
            "`{world}` is a test world; choosing checkpoints on it would make its rate a test-selected number. \
             Choose on a validation world (obstacles_val for obstacle avoidance, procedural_navigation_val for \
             navigation), then evaluate the choice on `{world}`"
        )));
    }
    Ok(())
}

/// The index of the best of `rates` by `criterion`, ties going to the later one; `None` if empty.
pub fn best(rates: &[f64], criterion: Criterion) -> Option<usize> {
    let better = |a: f64, b: f64| match criterion {
        Criterion::Collision => a <= b,
        Criterion::Goal => a >= b,
    };
    (0..rates.len()).reduce(|best, i| if better(rates[i], rates[best]) { i } else { best })
}

/// Evaluates every checkpoint of `candidates` (`(trained episodes, checkpoint dir, eval dir)`,
/// oldest first) on `template.world` with `template`'s episodes, seed and acting mode, each into
/// its own eval dir; an `eval.json` already there from the same evaluation is read instead, so an
/// interrupted selection continues where it stopped. `progress` hears of each checkpoint as it is
/// judged. Returns the selection (not yet written: [`write`]).
pub fn select(
    run: &Path,
    candidates: &[(u64, PathBuf, PathBuf)],
    template: &EvalOptions,
    mut progress: impl FnMut(&Candidate),
) -> Result<Selection> {
    check_validation_world(&template.world)?;
    if candidates.is_empty() {
        return Err(Error::Argument(format!("{} has no checkpoint to choose from", run.display())));
    }
    let world = crate::sim::World::load(&template.world)?;
    // A procedural world's first layout is drawn at load, with its goals if it has any.
    let criterion = if world.goals.is_empty() { Criterion::Collision } else { Criterion::Goal };
    let episodes = template.episodes.unwrap_or(world.rules.eval_episodes);
    let act = template.act.to_string();
    let mut judged = Vec::with_capacity(candidates.len());
    for (trained_episodes, checkpoint, eval_dir) in candidates {
        let (report, reused) = match previous(eval_dir, &world.name, episodes, template.seed, &act) {
            Some(report) => (report, true),
            None => {
                let mut loaded = load_checkpoint(checkpoint, &template.world)?;
                let opts = EvalOptions { out_dir: eval_dir.clone(), episodes: Some(episodes), ..template.clone() };
                let r = super::evaluate_agent(&loaded.config, &mut loaded.learners, &loaded.checkpoint, &opts)?;
                (
                    Judged {
                        collision_pct: r.collision_pct,
                        collision_ci95: r.collision_ci95,
                        goal_pct: r.goal_pct,
                        goal_ci95: r.goal_ci95,
                    },
                    false,
                )
            }
        };
        let (pct, ci95) = match criterion {
            Criterion::Collision => (report.collision_pct, report.collision_ci95),
            Criterion::Goal => (report.goal_pct, report.goal_ci95),
        };
        let c = Candidate {
            checkpoint: checkpoint.clone(),
            trained_episodes: *trained_episodes,
            eval_dir: eval_dir.clone(),
            pct,
            ci95,
            reused,
        };
        progress(&c);
        judged.push(c);
    }
    let rates: Vec<f64> = judged.iter().map(|c| c.pct).collect();
    let chosen = best(&rates, criterion).expect("candidates are not empty");
    Ok(Selection { run: run.to_path_buf(), world: world.name, criterion, episodes, seed: template.seed, act, candidates: judged, chosen })
}

/// Writes `selection` as `select-<world stem>.json` into its run directory; returns the path.
pub fn write(selection: &Selection, world_stem: &str) -> Result<PathBuf> {
    let path = selection.run.join(format!("select-{world_stem}.json"));
    let json = serde_json::to_vec_pretty(selection).map_err(|e| Error::Argument(format!("serialising selection: {e}")))?;
    crate::fsutil::atomic_write(&path, &json)?;
    Ok(path)
}

/// The rates of one evaluation.
#[derive(Debug, serde::Deserialize)]
struct Judged {
    collision_pct: f64,
    collision_ci95: [f64; 2],
    goal_pct: f64,
    goal_ci95: [f64; 2],
}

/// The rates in `dir/eval.json` if it holds the same evaluation (world, episodes, seed, acting
/// mode, one checkpoint, the whole laser ring); anything else is played again.
fn previous(dir: &Path, world: &str, episodes: usize, seed: u64, act: &str) -> Option<Judged> {
    let text = std::fs::read(dir.join("eval.json")).ok()?;
    let v: serde_json::Value = serde_json::from_slice(&text).ok()?;
    let same = v["world"] == world
        && v["episodes"] == episodes
        && v["seed"] == seed
        && v["act"] == act
        && v.get("ensemble").is_none()
        && v["collision_arc_deg"] == 360.0;
    if !same {
        return None;
    }
    serde_json::from_value(v).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn best_takes_the_lowest_collision_or_highest_goal_rate_and_the_later_of_ties() {
        assert_eq!(best(&[30.0, 12.5, 20.0, 12.5, 40.0], Criterion::Collision), Some(3));
        assert_eq!(best(&[30.0, 12.5, 20.0, 12.5, 40.0], Criterion::Goal), Some(4));
        assert_eq!(best(&[50.0, 50.0], Criterion::Goal), Some(1));
        assert_eq!(best(&[7.0], Criterion::Collision), Some(0));
        assert_eq!(best(&[], Criterion::Collision), None);
    }

    #[test]
    fn test_worlds_are_refused_by_name_or_path() {
        for world in ["obstacles_eval", "worlds/circuit.toml", "navigation_eval", "procedural_obstacles_test"] {
            let msg = check_validation_world(world).unwrap_err().to_string();
            assert!(msg.contains("test world") && msg.contains("obstacles_val"), "{world}: {msg}");
        }
        assert!(check_validation_world("obstacles_val").is_ok());
        assert!(check_validation_world("worlds/obstacles.toml").is_ok());
    }
}
