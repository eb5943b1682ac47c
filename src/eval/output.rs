//! Evaluation results: per-episode outcomes, the aggregate JSON and the
//! trajectories CSV of `docs/FORMATS.md`, and the printed table.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::sim::{Pose2, World};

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
    /// Index of the world's start pose it began from.
    pub start: usize,
    /// The pose it began from: the listed start moved by the episode's jitter.
    pub start_pose: Pose2,
    /// An agent's predicted value of the start state, max_a Q(s₀, a) (`None` for other policies).
    pub start_value: Option<f64>,
    /// Σ γᵗ r_{t+1} over the episode, with the agent's γ (0 for policies without one).
    pub discounted_return: f64,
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

/// The results of the episodes that began from one start pose.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StartResult {
    /// Index into the world's starts.
    pub start: usize,
    /// The listed pose (before jitter): x, y m, yaw °.
    pub x: f32,
    /// See `x`.
    pub y: f32,
    /// See `x`.
    pub yaw_deg: f32,
    /// Episodes from this start.
    pub episodes: usize,
    /// % of them with a collision, and its 95 % Wilson interval.
    pub collision_pct: f64,
    /// See `collision_pct`.
    pub collision_ci95: [f64; 2],
    /// % that reached the goal, and its 95 % Wilson interval.
    pub goal_pct: f64,
    /// See `goal_pct`.
    pub goal_ci95: [f64; 2],
    /// % ended by the step limit.
    pub timeout_pct: f64,
    /// Mean steps per episode.
    pub avg_steps: f64,
}

/// Predicted start values against realised discounted returns (agents only).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// The agent's discount.
    pub gamma: f64,
    /// Mean of max_a Q(s₀, a).
    pub mean_predicted: f64,
    /// Mean of Σ γᵗ r_{t+1}.
    pub mean_realised: f64,
    /// mean_predicted − mean_realised: positive means the agent overestimates.
    pub mean_difference: f64,
    /// Per episode.
    pub episodes: Vec<CalibrationPoint>,
}

/// One episode of the [`Calibration`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationPoint {
    /// Episode index.
    pub episode: usize,
    /// Start index.
    pub start: usize,
    /// max_a Q(s₀, a).
    pub predicted: f64,
    /// Σ γᵗ r_{t+1}.
    pub realised: f64,
}

/// 95 % Wilson score interval, in percent, of `k` successes in `n` trials ([0, 0] for n = 0).
///
/// Unlike the normal approximation it stays inside [0, 100] and is not empty at k = 0 or k = n.
pub fn wilson_pct(k: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 0.0];
    }
    const Z: f64 = 1.959_963_984_540_054;
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = Z * Z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = Z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    // At k = 0 and k = n one end is exactly 0 or 100 %; the formula only reaches it up to rounding.
    let lo = if k == 0.0 { 0.0 } else { 100.0 * (centre - half).max(0.0) };
    let hi = if k == n { 100.0 } else { 100.0 * (centre + half).min(1.0) };
    [lo, hi]
}

/// The calibration of `outcomes`, when they carry predicted values.
pub fn calibration(gamma: f64, outcomes: &[EpisodeOutcome]) -> Option<Calibration> {
    let episodes: Vec<CalibrationPoint> = outcomes
        .iter()
        .filter_map(|o| {
            o.start_value.map(|v| CalibrationPoint { episode: o.index, start: o.start, predicted: v, realised: o.discounted_return })
        })
        .collect();
    if episodes.is_empty() {
        return None;
    }
    let n = episodes.len() as f64;
    let mean_predicted = episodes.iter().map(|e| e.predicted).sum::<f64>() / n;
    let mean_realised = episodes.iter().map(|e| e.realised).sum::<f64>() / n;
    Some(Calibration { gamma, mean_predicted, mean_realised, mean_difference: mean_predicted - mean_realised, episodes })
}

/// Per-start results of `outcomes` over the world's `starts`.
fn per_start(starts: &[Pose2], outcomes: &[EpisodeOutcome]) -> Vec<StartResult> {
    starts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mine: Vec<&EpisodeOutcome> = outcomes.iter().filter(|o| o.start == i).collect();
            let n = mine.len();
            let count = |f: &dyn Fn(&EpisodeOutcome) -> bool| mine.iter().filter(|o| f(o)).count();
            let pct = |k: usize| if n == 0 { 0.0 } else { 100.0 * k as f64 / n as f64 };
            let (c, g, t) = (count(&|o| o.collided), count(&|o| o.goal_reached), count(&|o| o.timed_out()));
            StartResult {
                start: i,
                x: p.x,
                y: p.y,
                yaw_deg: p.yaw.to_degrees(),
                episodes: n,
                collision_pct: pct(c),
                collision_ci95: wilson_pct(c, n),
                goal_pct: pct(g),
                goal_ci95: wilson_pct(g, n),
                timeout_pct: pct(t),
                avg_steps: if n == 0 { 0.0 } else { mine.iter().map(|o| o.steps as f64).sum::<f64>() / n as f64 },
            }
        })
        .collect()
}

/// The evaluation JSON (docs/FORMATS.md) plus run facts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    /// Config name of the agent, or `baseline`.
    pub agent: String,
    /// `d3qn`, `rainbow`, `random`, `oracle` or `baseline`.
    pub policy: String,
    /// How an agent acted: `greedy`, `noisy` or `epsilon=E` (`-` for the other policies).
    pub act: String,
    /// Checkpoint evaluated: with an ensemble, its first; empty for the baseline.
    pub checkpoint: String,
    /// The ensemble's other checkpoints, which with `checkpoint` chose the actions by
    /// `ensemble_rule` (`navrl eval --checkpoint A B ...`); empty, and absent from eval.json, for one checkpoint.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub ensemble: Vec<String>,
    /// How the ensemble chose (`mean-q` or `vote`, [`super::EnsembleRule`]); absent for one
    /// checkpoint.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ensemble_rule: Option<String>,
    /// World evaluated.
    pub world: String,
    /// Episodes played.
    pub episodes: usize,
    /// Eval seed.
    pub seed: u64,
    /// The world's start jitter half-widths: position per axis, m.
    pub start_jitter_m: f32,
    /// Yaw half-width, °.
    pub start_jitter_yaw_deg: f32,
    /// The laser arc that counted a collision, ° (360: the whole ring, the protocol's).
    pub collision_arc_deg: f32,
    /// A procedural world's layouts: `suite` (its fixed list) or `training` (the run's own); `null` for a fixed world.
    pub layouts: Option<String>,
    /// % of episodes with at least one collision.
    pub collision_pct: f64,
    /// 95 % Wilson score interval of `collision_pct` over the episodes.
    pub collision_ci95: [f64; 2],
    /// % of episodes that reached the goal.
    pub goal_pct: f64,
    /// 95 % Wilson score interval of `goal_pct`.
    pub goal_ci95: [f64; 2],
    /// % of episodes ended by the step limit without collision or goal.
    pub timeout_pct: f64,
    /// 95 % Wilson score interval of `timeout_pct`.
    pub timeout_ci95: [f64; 2],
    /// Mean steps per episode.
    pub avg_steps: f64,
    /// Mean distance driven per episode, metres.
    pub avg_path_length_m: f64,
    /// Success weighted by path length (shortest = straight line start→goal); `null` without goals.
    pub spl: Option<f64>,
    /// Action distribution (empty for a continuous policy).
    pub actions: Vec<ActionCount>,
    /// Results per start pose, in the world's order.
    pub per_start: Vec<StartResult>,
    /// Predicted start values against realised returns (agents only, else `null`).
    pub calibration: Option<Calibration>,
    /// Trajectories CSV, relative to the JSON file.
    pub trajectories_csv: String,
    /// Parallel envs used.
    pub envs: usize,
    /// Wall time of the evaluation, seconds.
    pub wall_time_s: f64,
    /// The depth renderer used.
    pub renderer: String,
    /// What the classical baseline's JSON adds (`None` for the other policies).
    #[serde(flatten)]
    pub baseline: Option<BaselineFacts>,
}

/// The classical baseline's own fields of eval.json, beside the agents' (docs/FORMATS.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BaselineFacts {
    /// Always true: the baseline plans on the world's full geometry.
    pub map_given: bool,
    /// The same statement in words.
    pub note: String,
    /// The DWA's velocity envelope (`agent` or `turtlebot`).
    pub envelope: String,
    /// The planning stack.
    pub planner: String,
    /// What drove the robot (`rapier` or `kinematic`).
    pub driver: String,
    /// Commands outside every discrete action's bin (not in `actions`).
    pub actions_other: u64,
    /// Episodes without a global path (the DWA followed the goal distance map).
    pub plan_failures: usize,
}

/// Aggregates `outcomes` (in episode order) into the report's numbers, counting the
/// episodes' choices among the discrete `actions`.
pub fn aggregate(
    agent: &str,
    policy: &str,
    checkpoint: &str,
    world: &World,
    seed: u64,
    outcomes: &[EpisodeOutcome],
    actions: &[(f32, f32)],
) -> EvalReport {
    let n = outcomes.len().max(1) as f64;
    let count = |f: &dyn Fn(&EpisodeOutcome) -> bool| outcomes.iter().filter(|o| f(o)).count();
    let pct = |k: usize| 100.0 * k as f64 / n;
    let (collisions, goals, timeouts) = (count(&|o| o.collided), count(&|o| o.goal_reached), count(&|o| o.timed_out()));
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
        act: "-".into(),
        ensemble: Vec::new(),
        ensemble_rule: None,
        world: world.name.clone(),
        episodes: outcomes.len(),
        seed,
        start_jitter_m: world.rules.start_jitter.position_m,
        start_jitter_yaw_deg: world.rules.start_jitter.yaw_rad.to_degrees(),
        collision_arc_deg: 360.0,
        layouts: None,
        collision_pct: pct(collisions),
        collision_ci95: wilson_pct(collisions, outcomes.len()),
        goal_pct: pct(goals),
        goal_ci95: wilson_pct(goals, outcomes.len()),
        timeout_pct: pct(timeouts),
        timeout_ci95: wilson_pct(timeouts, outcomes.len()),
        avg_steps: outcomes.iter().map(|o| o.steps as f64).sum::<f64>() / n,
        avg_path_length_m: outcomes.iter().map(|o| o.path_length).sum::<f64>() / n,
        spl,
        actions: actions
            .iter()
            .zip(&counts)
            .enumerate()
            .map(|(i, (&(v, omega), &count))| ActionCount { index: i, v, omega, count })
            .collect(),
        // A procedural suite's starts differ per layout: no per-start table (trajectories.csv has every episode).
        per_start: if world.procedural.is_some() { Vec::new() } else { per_start(&world.starts, outcomes) },
        calibration: None,
        trajectories_csv: "trajectories.csv".into(),
        envs: 0,
        wall_time_s: 0.0,
        renderer: String::new(),
        baseline: None,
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
    /// One line: collision, goal, timeout % (with 95 % Wilson intervals), average steps.
    pub fn one_line(&self) -> String {
        let spl = self.spl.map(|s| format!(", SPL {s:.3}")).unwrap_or_default();
        let ci = |c: [f64; 2]| format!("[{:.1}, {:.1}]", c[0], c[1]);
        let act = if self.act == "-" { String::new() } else { format!(" ({})", self.act) };
        format!(
            "{} episodes{act}: collision {:.1}% {}, goal {:.1}% {}, timeout {:.1}%, {:.1} steps, {:.2} m{spl}",
            self.episodes,
            self.collision_pct,
            ci(self.collision_ci95),
            self.goal_pct,
            ci(self.goal_ci95),
            self.timeout_pct,
            self.avg_steps,
            self.avg_path_length_m
        )
    }

    /// The printed table.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let act = if self.act == "-" { String::new() } else { format!(", act {}", self.act) };
        let _ = writeln!(s, "{} ({}{act}) on {}, {} episodes, seed {}", self.agent, self.policy, self.world, self.episodes, self.seed);
        let _ = writeln!(s, "start jitter ±{} m, ±{:.1}°", self.start_jitter_m, self.start_jitter_yaw_deg);
        if self.collision_arc_deg < 360.0 {
            let _ = writeln!(s, "collisions counted on the {}° front arc only (not the protocol's full ring)", self.collision_arc_deg);
        }
        if !self.checkpoint.is_empty() {
            let _ = writeln!(s, "checkpoint   {}", self.checkpoint);
        }
        let ci = |c: [f64; 2]| format!("[{:5.1}, {:5.1}]", c[0], c[1]);
        let _ = writeln!(s, "             rate     95 % Wilson interval over episodes");
        let _ = writeln!(s, "collision    {:6.1} %  {}", self.collision_pct, ci(self.collision_ci95));
        let _ = writeln!(s, "goal         {:6.1} %  {}", self.goal_pct, ci(self.goal_ci95));
        let _ = writeln!(s, "timeout      {:6.1} %  {}", self.timeout_pct, ci(self.timeout_ci95));
        let _ = writeln!(s, "avg steps    {:6.1}", self.avg_steps);
        let _ = writeln!(s, "avg path     {:6.2} m", self.avg_path_length_m);
        if let Some(spl) = self.spl {
            let _ = writeln!(s, "SPL          {spl:6.3}");
        }
        if !self.actions.is_empty() {
            let total = self.actions.iter().map(|a| a.count).sum::<u64>().max(1);
            let _ = writeln!(s, "actions      (v m/s, omega rad/s): count");
            for a in &self.actions {
                let _ = writeln!(
                    s,
                    "  {:2} ({:.2}, {:+.3}): {:7} ({:4.1} %)",
                    a.index,
                    a.v,
                    a.omega,
                    a.count,
                    100.0 * a.count as f64 / total as f64
                );
            }
        }
        if self.per_start.len() > 1 {
            let _ = writeln!(s, "per start    (x m, y m, yaw °): episodes, collision % [95 %], goal %, avg steps");
            for p in &self.per_start {
                let _ = writeln!(
                    s,
                    "  {:2} ({:5.2}, {:5.2}, {:6.1}): {:4}, {:5.1} {}, {:5.1}, {:5.1}",
                    p.start,
                    p.x,
                    p.y,
                    p.yaw_deg,
                    p.episodes,
                    p.collision_pct,
                    ci(p.collision_ci95),
                    p.goal_pct,
                    p.avg_steps
                );
            }
        }
        if let Some(c) = &self.calibration {
            let _ = writeln!(
                s,
                "calibration  mean max Q(s0) {:.3}, mean discounted return {:.3} (γ {:.4}): difference {:+.3}",
                c.mean_predicted, c.mean_realised, c.gamma, c.mean_difference
            );
        }
        let _ = write!(s, "wall time    {:.1} s ({} envs, renderer {})", self.wall_time_s, self.envs, self.renderer);
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(index: usize, collided: bool, goal: bool, path: f64) -> EpisodeOutcome {
        let p =
            |x: f32, a: Option<usize>| TrajPoint { pose: Pose2 { x, y: 0.0, yaw: 0.0 }, action: a, collided: false, goal_reached: false };
        EpisodeOutcome {
            index,
            start: index % 2,
            start_pose: Pose2::default(),
            start_value: Some(index as f64),
            discounted_return: 1.0,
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

    fn test_world() -> World {
        let text = "starts = [[-1, 0, 0], [1, 0, 90]]\n[arena]\nsize = [4, 4]\n[rules]\nmax_steps = 10\ncollision_distance = 0.2\ncollision_ends_episode = true\neval_episodes = 4\n";
        World::parse(Path::new("w.toml"), text).unwrap()
    }

    #[test]
    fn wilson_matches_hand_computed_intervals() {
        // k = 0, n = 10: centre = (z²/2n)/(1 + z²/n), half-width the same, so [0, z²/(n + z²)].
        let z2 = 1.959_963_984_540_054f64.powi(2);
        let w = wilson_pct(0, 10);
        assert_eq!(w[0], 0.0);
        assert!((w[1] - 100.0 * z2 / (10.0 + z2)).abs() < 1e-9, "{w:?}");
        // k = 5, n = 10: symmetric about 50 %, half-width z·sqrt(0.025 + z²/400)/(1 + z²/10).
        let w = wilson_pct(5, 10);
        let half = 100.0 * 1.959_963_984_540_054 * (0.025 + z2 / 400.0).sqrt() / (1.0 + z2 / 10.0);
        assert!((w[0] - (50.0 - half)).abs() < 1e-9 && (w[1] - (50.0 + half)).abs() < 1e-9, "{w:?}");
        // The textbook value for 5/10: [23.66 %, 76.34 %].
        assert!((w[0] - 23.659).abs() < 0.01 && (w[1] - 76.341).abs() < 0.01, "{w:?}");
        // 251/600 (the paper's 41.83 %): [37.9 %, 45.9 %].
        let w = wilson_pct(251, 600);
        assert!((w[0] - 37.95).abs() < 0.05 && (w[1] - 45.85).abs() < 0.05, "{w:?}");
        // k = n mirrors k = 0.
        let (a, b) = (wilson_pct(10, 10), wilson_pct(0, 10));
        assert!((a[0] - (100.0 - b[1])).abs() < 1e-9 && a[1] == 100.0);
        assert_eq!(wilson_pct(0, 0), [0.0, 0.0]);
    }

    #[test]
    fn aggregate_counts_and_spl() {
        let outs =
            [outcome(0, false, true, 4.0), outcome(1, true, false, 1.0), outcome(2, false, false, 2.0), outcome(3, false, true, 2.0)];
        let w = test_world();
        let r = aggregate("a", "rainbow", "", &w, 1, &outs, &[(0.2, 0.5), (0.4, 0.0)]);
        assert_eq!((r.collision_pct, r.goal_pct, r.timeout_pct), (25.0, 50.0, 25.0));
        // Non-terminating collisions (navigation_eval): a collided episode that ran out of
        // steps is a collision and a timeout, as in the baseline's JSON.
        let mut bumped = outs.clone();
        bumped[1].truncated = true;
        let rb = aggregate("a", "rainbow", "", &w, 1, &bumped, &[(0.2, 0.5), (0.4, 0.0)]);
        assert_eq!((rb.collision_pct, rb.goal_pct, rb.timeout_pct), (25.0, 50.0, 50.0));
        assert_eq!(r.avg_steps, 2.0);
        // SPL = (2/4 + 0 + 0 + 2/2) / 4
        assert!((r.spl.unwrap() - 0.375).abs() < 1e-12);
        assert_eq!(r.actions[1].count, 8);
        assert_eq!(r.actions[0].count, 0);
        // Per start: episodes 0 and 2 began from start 0 (no collision), 1 and 3 from start 1.
        assert_eq!(r.per_start.len(), 2);
        assert_eq!((r.per_start[0].episodes, r.per_start[0].collision_pct, r.per_start[0].goal_pct), (2, 0.0, 50.0));
        assert_eq!((r.per_start[1].episodes, r.per_start[1].collision_pct, r.per_start[1].goal_pct), (2, 50.0, 50.0));
        assert_eq!(r.collision_ci95, wilson_pct(1, 4));
        let c = calibration(0.99, &outs).unwrap();
        // Predicted 0, 1, 2, 3 (the index), realised 1 each: mean difference 1.5 − 1.
        assert!((c.mean_predicted - 1.5).abs() < 1e-12 && (c.mean_difference - 0.5).abs() < 1e-12);
        let csv = trajectories_csv(&outs[..1]);
        assert_eq!(csv.lines().count(), 4);
        assert_eq!(csv.lines().nth(1).unwrap(), "0,0,0.0000,0.0000,0.0000,,0,0,2,0");
    }
}
