//! A kinematic unicycle stand-in for the simulator, for tests and benchmarks of
//! the planner alone.
//!
//! The robot tracks velocity commands under the same acceleration limits as the
//! rapier robot and is integrated in 0.02 s substeps; "collision" is
//! the exact clearance of the grid's footprints falling below the world's
//! collision distance. It has no contacts: the real evaluation drives
//! [`crate::env::Env`] instead.

use super::baseline::Baseline;
use super::dwa::{ROBOT_ACC_OMEGA, ROBOT_ACC_V};
use crate::sim::{wrap_angle, Pose2};
use crate::Result;

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// Reached the goal radius.
    Goal,
    /// Came closer than the collision distance to an obstacle.
    Collision,
    /// Ran out of steps.
    Timeout,
}

/// The rules of a kinematic episode (the world's `EpisodeRules` for the planner alone).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicRules {
    /// Step limit.
    pub max_steps: usize,
    /// Distance to the goal that counts as reached, m.
    pub goal_radius: f32,
    /// Clearance below which the robot has collided, m.
    pub collision_distance: f32,
    /// Control period, s.
    pub period: f32,
}

/// One driven episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Poses, the start first, then one per control step.
    pub poses: Vec<Pose2>,
    /// The command of each control step (v, ω).
    pub commands: Vec<(f32, f32)>,
    /// How it ended.
    pub outcome: Outcome,
}

impl Trace {
    /// Driven distance, m.
    pub fn path_length(&self) -> f32 {
        self.poses.windows(2).map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y)).sum()
    }
}

/// A unicycle tracking velocity commands under acceleration limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unicycle {
    /// Current pose.
    pub pose: Pose2,
    /// Current forward speed, m/s.
    pub v: f32,
    /// Current angular speed, rad/s.
    pub omega: f32,
}

impl Unicycle {
    /// At rest at `pose`.
    pub fn new(pose: Pose2) -> Unicycle {
        Unicycle { pose, v: 0.0, omega: 0.0 }
    }

    /// Applies (v, ω) for `period` seconds in 0.02 s substeps.
    pub fn step(&mut self, (v_cmd, w_cmd): (f32, f32), period: f32) {
        let n = (period / 0.02).round().max(1.0) as usize;
        let h = period / n as f32;
        for _ in 0..n {
            self.v += (v_cmd - self.v).clamp(-ROBOT_ACC_V * h, ROBOT_ACC_V * h);
            self.omega += (w_cmd - self.omega).clamp(-ROBOT_ACC_OMEGA * h, ROBOT_ACC_OMEGA * h);
            let mid = self.pose.yaw + 0.5 * self.omega * h;
            self.pose.x += self.v * mid.cos() * h;
            self.pose.y += self.v * mid.sin() * h;
            self.pose.yaw = wrap_angle(self.pose.yaw + self.omega * h);
        }
    }
}

/// Plans and drives one episode on the unicycle model.
pub fn drive_kinematic(baseline: &mut Baseline, start: Pose2, goal: [f32; 2], rules: &KinematicRules) -> Result<Trace> {
    baseline.plan(start, goal)?;
    let mut robot = Unicycle::new(start);
    let mut poses = vec![start];
    let mut commands = Vec::new();
    let mut outcome = Outcome::Timeout;
    for _ in 0..rules.max_steps {
        let cmd = baseline.act(robot.pose);
        robot.step((cmd.v, cmd.omega), rules.period);
        poses.push(robot.pose);
        commands.push((cmd.v, cmd.omega));
        let p = robot.pose;
        if baseline.grid().exact_distance(p.x, p.y) < rules.collision_distance {
            outcome = Outcome::Collision;
            break;
        }
        if (p.x - goal[0]).hypot(p.y - goal[1]) < rules.goal_radius {
            outcome = Outcome::Goal;
            break;
        }
    }
    Ok(Trace { poses, commands, outcome })
}
