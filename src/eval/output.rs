//! Evaluation results: per-episode outcomes, the aggregate JSON and the
//! trajectories CSV of `docs/FORMATS.md`, and the printed table.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::sim::Pose2;

/// Header of the trajectories CSV (docs/FORMATS.md).
pub const TRAJECTORIES_HEADER: &str = "episode,step,x,y,yaw,action,collided,goal_reached,goal_x,goal_y";

/// One pose of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajPoint {
    /// Pose after the step (step 0: the start pose).
    pub pose: Pose2,
    /// Action index taken to get here (`None` at step 0 and for continuous policies).
    pub action: Option<usize>,
    /// The step collided.
    pub collided: bool,
    /// The step reached the goal.
    pub goal_reached: bool,
}

/// What happened in one evaluation episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeOutcome {
    /// Episode index in the list.
    pub index: usize,
    /// At least one collision happened.
    pub collided: bool,
    /// The goal was reached.
    pub goal_reached: bool,
    /// The step limit ended the episode (no goal, no terminating collision). With
    /// non-terminating collisions an episode can count as a collision and a timeout.
    pub truncated: bool,
    /// Control steps taken.
    pub steps: usize,
    /// Distance driven, metres.
    pub path_length: f64,
    /// Shortest start→goal distance for SPL (metres), when the world has goals.
    pub shortest: Option<f64>,
    /// The goal position, when the world has goals.
    pub goal: Option<[f32; 2]>,
    /// Poses, step 0 first.
    pub trajectory: Vec<TrajPoint>,
}

impl EpisodeOutcome {
    /// The step limit ended it (the same definition as the baseline's `timeout_pct`).
    pub fn timed_out(&self) -> bool {
        self.truncated
    }
}

/// One action's row of the action distribution.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActionCount {
    /// Action index.
    pub index: usize,
    /// Linear velocity, m/s.
    pub v: f32,
    /// Angular velocity, rad/s.
    pub omega: f32,
    /// Times chosen over the evaluation.
    pub count: u64,
}

/// The evaluation JSON (docs/FORMATS.md) plus run facts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    /// Config name of the agent, or `baseline`.
    pub agent: String,
    /// `d3qn`, `rainbow` or `baseline`.
    pub policy: String,
    /// Checkpoint evaluated (empty for the baseline).
    pub checkpoint: String,
    /// World evaluated.
    pub world: String,
    /// Episodes played.
    pub episodes: usize,
    /// Eval seed.
    pub seed: u64,
    /// % of episodes with at least one collision.
    pub collision_pct: f64,
    /// % of episodes that reached the goal.
    pub goal_pct: f64,
    /// % of episodes ended by the step limit without collision or goal.
    pub timeout_pct: f64,
    /// Mean steps per episode.
    pub avg_steps: f64,
    /// Mean distance driven per episode, metres.
    pub avg_path_length_m: f64,
    /// Success weighted by path length (shortest = straight line start→goal); `null` without goals.
    pub spl: Option<f64>,
    /// Action distribution (empty for a continuous policy).
    pub actions: Vec<ActionCount>,
    /// Trajectories CSV, relative to the JSON file.
    pub trajectories_csv: String,
    /// Parallel envs used.
    pub envs: usize,
    /// Wall time of the evaluation, seconds.
    pub wall_time_s: f64,
    /// The depth renderer used.
    pub renderer: String,
}

/// Aggregates `outcomes` (in episode order) into the report's numbers.
#[allow(clippy::too_many_arguments)]
pub fn aggregate(
    agent: &str,
    policy: &str,
    checkpoint: &str,
    world: &str,
    seed: u64,
    outcomes: &[EpisodeOutcome],
    actions: &[(f32, f32)],
    discrete: bool,
) -> EvalReport {
    let n = outcomes.len().max(1) as f64;
    let pct = |f: &dyn Fn(&EpisodeOutcome) -> bool| 100.0 * outcomes.iter().filter(|o| f(o)).count() as f64 / n;
    let mut counts = vec![0u64; actions.len()];
    for o in outcomes {
        for p in &o.trajectory {
            if let Some(a) = p.action.filter(|&a| a < counts.len()) {
                counts[a] += 1;
            }
        }
    }
    let has_goals = outcomes.iter().any(|o| o.shortest.is_some());
    let spl = has_goals.then(|| {
        outcomes
            .iter()
            .map(|o| match (o.goal_reached, o.shortest) {
                (true, Some(l)) => l / o.path_length.max(l).max(1e-9),
                _ => 0.0,
            })
            .sum::<f64>()
            / n
    });
    EvalReport {
        agent: agent.into(),
        policy: policy.into(),
        checkpoint: checkpoint.into(),
        world: world.into(),
        episodes: outcomes.len(),
        seed,
        collision_pct: pct(&|o| o.collided),
        goal_pct: pct(&|o| o.goal_reached),
        timeout_pct: pct(&|o| o.timed_out()),
        avg_steps: outcomes.iter().map(|o| o.steps as f64).sum::<f64>() / n,
        avg_path_length_m: outcomes.iter().map(|o| o.path_length).sum::<f64>() / n,
        spl,
        actions: if discrete {
            actions.iter().zip(&counts).enumerate().map(|(i, (&(v, omega), &count))| ActionCount { index: i, v, omega, count }).collect()
        } else {
            Vec::new()
        },
        trajectories_csv: "trajectories.csv".into(),
        envs: 0,
        wall_time_s: 0.0,
        renderer: String::new(),
    }
}

/// The trajectories CSV text for `outcomes`.
pub fn trajectories_csv(outcomes: &[EpisodeOutcome]) -> String {
    let mut s = String::with_capacity(outcomes.iter().map(|o| o.trajectory.len() * 48).sum::<usize>() + 80);
    s.push_str(TRAJECTORIES_HEADER);
    s.push('\n');
    for o in outcomes {
        let (gx, gy) = o.goal.map(|g| (g[0].to_string(), g[1].to_string())).unwrap_or_default();
        for (step, p) in o.trajectory.iter().enumerate() {
            let action = p.action.map(|a| a.to_string()).unwrap_or_default();
            let _ = writeln!(
                s,
                "{},{step},{:.4},{:.4},{:.4},{action},{},{},{gx},{gy}",
                o.index, p.pose.x, p.pose.y, p.pose.yaw, p.collided as u8, p.goal_reached as u8
            );
        }
    }
    s
}

/// Writes `eval.json` and `trajectories.csv` into `dir`.
pub fn write(dir: &Path, report: &EvalReport, outcomes: &[EpisodeOutcome]) -> Result<()> {
    crate::fsutil::atomic_write(&dir.join(&report.trajectories_csv), trajectories_csv(outcomes).as_bytes())?;
    let json = serde_json::to_vec_pretty(report).map_err(|e| Error::Argument(format!("serialising eval report: {e}")))?;
    crate::fsutil::atomic_write(&dir.join("eval.json"), &json)
}

impl EvalReport {
    /// One line: collision, goal, timeout %, average steps.
    pub fn one_line(&self) -> String {
        let spl = self.spl.map(|s| format!(", SPL {s:.3}")).unwrap_or_default();
        format!(
            "{} episodes: collision {:.1}%, goal {:.1}%, timeout {:.1}%, {:.1} steps, {:.2} m{spl}",
            self.episodes, self.collision_pct, self.goal_pct, self.timeout_pct, self.avg_steps, self.avg_path_length_m
        )
    }

    /// The printed table.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "{} ({}) on {}, {} episodes, seed {}", self.agent, self.policy, self.world, self.episodes, self.seed);
        if !self.checkpoint.is_empty() {
            let _ = writeln!(s, "checkpoint   {}", self.checkpoint);
        }
        let _ = writeln!(s, "collision    {:6.1} %", self.collision_pct);
        let _ = writeln!(s, "goal         {:6.1} %", self.goal_pct);
        let _ = writeln!(s, "timeout      {:6.1} %", self.timeout_pct);
        let _ = writeln!(s, "avg steps    {:6.1}", self.avg_steps);
        let _ = writeln!(s, "avg path     {:6.2} m", self.avg_path_length_m);
        if let Some(spl) = self.spl {
            let _ = writeln!(s, "SPL          {spl:6.3}");
        }
        if !self.actions.is_empty() {
            let total = self.actions.iter().map(|a| a.count).sum::<u64>().max(1);
            let _ = writeln!(s, "actions      (v m/s, omega rad/s): count");
            for a in &self.actions {
                let _ = writeln!(s, "  {:2} ({:.2}, {:+.3}): {:7} ({:4.1} %)", a.index, a.v, a.omega, a.count, 100.0 * a.count as f64 / total as f64);
            }
        }
        let _ = write!(s, "wall time    {:.1} s ({} envs, renderer {})", self.wall_time_s, self.envs, self.renderer);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(index: usize, collided: bool, goal: bool, path: f64) -> EpisodeOutcome {
        let p = |x: f32, a: Option<usize>| TrajPoint { pose: Pose2 { x, y: 0.0, yaw: 0.0 }, action: a, collided: false, goal_reached: false };
        EpisodeOutcome {
            index,
            collided,
            goal_reached: goal,
            // A world whose collisions end the episode: the step limit ends the rest.
            truncated: !collided && !goal,
            steps: 2,
            path_length: path,
            shortest: Some(2.0),
            goal: Some([2.0, 0.0]),
            trajectory: vec![p(0.0, None), p(1.0, Some(1)), p(2.0, Some(1))],
        }
    }

    #[test]
    fn aggregate_counts_and_spl() {
        let outs = [outcome(0, false, true, 4.0), outcome(1, true, false, 1.0), outcome(2, false, false, 2.0), outcome(3, false, true, 2.0)];
        let r = aggregate("a", "rainbow", "", "w", 1, &outs, &[(0.2, 0.5), (0.4, 0.0)], true);
        assert_eq!((r.collision_pct, r.goal_pct, r.timeout_pct), (25.0, 50.0, 25.0));
        // Non-terminating collisions (navigation_eval): a collided episode that ran out of
        // steps is a collision and a timeout, as in the baseline's JSON.
        let mut bumped = outs.clone();
        bumped[1].truncated = true;
        let rb = aggregate("a", "rainbow", "", "w", 1, &bumped, &[(0.2, 0.5), (0.4, 0.0)], true);
        assert_eq!((rb.collision_pct, rb.goal_pct, rb.timeout_pct), (25.0, 50.0, 50.0));
        assert_eq!(r.avg_steps, 2.0);
        // SPL = (2/4 + 0 + 0 + 2/2) / 4
        assert!((r.spl.unwrap() - 0.375).abs() < 1e-12);
        assert_eq!(r.actions[1].count, 8);
        assert_eq!(r.actions[0].count, 0);
        let csv = trajectories_csv(&outs[..1]);
        assert_eq!(csv.lines().count(), 4);
        assert_eq!(csv.lines().nth(1).unwrap(), "0,0,0.0000,0.0000,0.0000,,0,0,2,0");
    }
}
