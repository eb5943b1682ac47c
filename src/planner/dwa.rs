//! The Dynamic Window Approach local planner, after ROS's `dwa_local_planner`.
//!
//! Every control period it samples `vx_samples × vth_samples` velocity pairs
//! in the window reachable within one period under the acceleration limits,
//! rolls each out at constant velocity for `sim_time`, and picks the cheapest:
//!
//! ```text
//! cost = path_distance_bias · (path_dist(end) + path_dist(nose))
//!      + goal_distance_bias · (goal_dist(end) + goal_dist(nose))
//!      + occdist_scale      · max costmap cost along the rollout
//! ```
//!
//! with distances in metres (ROS multiplies cell counts by the resolution, the
//! same thing), `nose` the point `forward_point_distance` ahead of the rollout's
//! end (ROS's alignment and goal-front critics; the alignment term is dropped
//! within `forward_point_distance` of the goal, as ROS does), `path_dist` the
//! grid distance to the global path and `goal_dist` the distance still to go
//! along the plan (path_dist plus the path's remaining length from the nearest
//! path cell; ROS scores the distance to a local goal on the path, which has the
//! same effect: the robot is never pulled off the plan's homotopy class). A rollout that enters the inscribed radius is invalid, except that a
//! robot already inside it may take rollouts that do not get any closer (the
//! way out). As in ROS, samples slower than `min_trans_vel` that also turn
//! slower than `min_rot_vel` are skipped, and an oscillation guard forbids
//! reversing the direction of an in-place turn until the robot has moved
//! `oscillation_reset_dist`.
//!
//! Parameters: turtlebot_navigation `param/dwa_local_planner_params.yaml`
//! (github.com/turtlebot/turtlebot_apps, "Robot Configuration Parameters -
//! Kobuki"): max_vel_x 0.5, min_vel_x 0, min_trans_vel 0.1, max_rot_vel 5.0,
//! min_rot_vel 0.4, acc_lim_x 2.0, acc_lim_theta 2.0, vx_samples 6,
//! vtheta_samples 20, path_distance_bias 32, goal_distance_bias 24,
//! forward_point_distance 0.325, oscillation_reset_dist 0.05. For sim_time and
//! occdist_scale that file sets 3.0 and 0.5 but records the dwa_local_planner
//! values 1.7 and 0.01 beside them; we use 1.7 and 0.01, because with 3.0/0.5
//! the max-cost obstacle critic and the long horizon make the robot stall in
//! front of gaps (kinematic test room, 24 episodes: 21 goals with 3.0/0.5 vs 24
//! with 1.7/0.01 in the Turtlebot envelope, and 1.7/0.01 is also the faster).
//! sim_granularity 0.025 m and angular_sim_granularity 0.1 rad are
//! dwa_local_planner's defaults. Speeds and accelerations are then clamped to
//! what the simulated robot can do (0.7 m/s, 1.92 rad/s, 1.0 m/s²,
//! 2.0 rad/s²), so acc_lim_x is effectively 1.0.

use super::grid::{CostGrid, INSCRIBED};
use crate::sim::Pose2;

/// DWA parameters (ROS names; SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DwaParams {
    /// Largest forward speed, m/s.
    pub max_vel_x: f32,
    /// Smallest forward speed, m/s (0: no reversing).
    pub min_vel_x: f32,
    /// Below this speed a sample must turn at least `min_rot_vel`, m/s.
    pub min_trans_vel: f32,
    /// Largest abs(ω), rad/s.
    pub max_rot_vel: f32,
    /// Smallest abs(ω) of an (almost) in-place turn, rad/s.
    pub min_rot_vel: f32,
    /// Linear acceleration limit, m/s².
    pub acc_lim_x: f32,
    /// Angular acceleration limit, rad/s².
    pub acc_lim_theta: f32,
    /// Rollout horizon, s.
    pub sim_time: f32,
    /// Rollout step along the path, m.
    pub sim_granularity: f32,
    /// Rollout step in heading, rad.
    pub angular_sim_granularity: f32,
    /// Linear velocity samples.
    pub vx_samples: usize,
    /// Angular velocity samples.
    pub vth_samples: usize,
    /// Weight of staying on the global path (per metre).
    pub path_distance_bias: f32,
    /// Weight of approaching the goal (per metre).
    pub goal_distance_bias: f32,
    /// Weight of the costmap cost (per cost unit, 0–252).
    pub occdist_scale: f32,
    /// Distance of the scored "nose" point ahead of the rollout's end, m.
    pub forward_point_distance: f32,
    /// Distance the robot must move before an in-place turn may change direction, m.
    pub oscillation_reset_dist: f32,
    /// The control period the window is computed for, s (0.2).
    pub control_period: f32,
}

/// The robot's physical limits, which every envelope is clamped to.
pub const ROBOT_MAX_V: f32 = 0.7;
/// Largest angular speed of the robot, rad/s (110°/s).
pub const ROBOT_MAX_OMEGA: f32 = 1.92;
/// Linear acceleration limit of the robot, m/s².
pub const ROBOT_ACC_V: f32 = 1.0;
/// Angular acceleration limit of the robot, rad/s².
pub const ROBOT_ACC_OMEGA: f32 = 2.0;

impl DwaParams {
    /// turtlebot_navigation's Kobuki parameters, clamped to the robot's limits.
    pub fn turtlebot() -> DwaParams {
        DwaParams {
            max_vel_x: 0.5,
            min_vel_x: 0.0,
            min_trans_vel: 0.1,
            max_rot_vel: 5.0,
            min_rot_vel: 0.4,
            acc_lim_x: 2.0,
            acc_lim_theta: 2.0,
            sim_time: 1.7,
            sim_granularity: 0.025,
            angular_sim_granularity: 0.1,
            vx_samples: 6,
            vth_samples: 20,
            path_distance_bias: 32.0,
            goal_distance_bias: 24.0,
            occdist_scale: 0.01,
            forward_point_distance: 0.325,
            oscillation_reset_dist: 0.05,
            control_period: 0.2,
        }
        .clamped_to_robot()
    }

    /// The Turtlebot parameters inside the agents' action envelope (v ≤ 0.4 m/s, abs(ω) ≤ π/6).
    pub fn agent_envelope() -> DwaParams {
        DwaParams { max_vel_x: 0.4, max_rot_vel: std::f32::consts::FRAC_PI_6, ..DwaParams::turtlebot() }
    }

    /// Caps speeds and accelerations at the simulated robot's limits.
    pub fn clamped_to_robot(mut self) -> DwaParams {
        self.max_vel_x = self.max_vel_x.min(ROBOT_MAX_V);
        self.max_rot_vel = self.max_rot_vel.min(ROBOT_MAX_OMEGA);
        self.acc_lim_x = self.acc_lim_x.min(ROBOT_ACC_V);
        self.acc_lim_theta = self.acc_lim_theta.min(ROBOT_ACC_OMEGA);
        self
    }
}

/// What the local planner scores against: the grid and the two distance maps.
#[derive(Debug, Clone, Copy)]
pub struct DwaMaps<'a> {
    /// The cost grid.
    pub grid: &'a CostGrid,
    /// Grid distance to the global path, m, `[height, width]`.
    pub path_dist: &'a [f32],
    /// Grid distance to the goal, m, `[height, width]`.
    pub goal_dist: &'a [f32],
    /// The goal (x, y), m.
    pub goal: [f32; 2],
}

/// One control decision.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DwaCommand {
    /// Forward speed, m/s.
    pub v: f32,
    /// Angular speed, rad/s (counter-clockwise positive).
    pub omega: f32,
    /// How many samples were valid (0: the planner fell back on the safest rollout).
    pub valid: usize,
    /// The chosen rollout's cost (infinite when none was valid).
    pub cost: f32,
}

/// The local planner's state between control steps.
#[derive(Debug, Clone)]
pub struct Dwa {
    /// Its parameters.
    pub params: DwaParams,
    last: (f32, f32),
    turn_sign: i8,
    turn_anchor: [f32; 2],
}

impl Dwa {
    /// A planner at rest.
    pub fn new(params: DwaParams) -> Dwa {
        Dwa { params, last: (0.0, 0.0), turn_sign: 0, turn_anchor: [0.0; 2] }
    }

    /// Forgets the previous command (call at the start of an episode).
    pub fn reset(&mut self) {
        self.last = (0.0, 0.0);
        self.turn_sign = 0;
    }

    /// The velocity command for the robot at `pose`. The robot's current velocity is
    /// taken to be the previous command (it tracks commands under the same limits
    /// the window assumes). Allocates nothing.
    pub fn command(&mut self, pose: Pose2, maps: &DwaMaps<'_>) -> DwaCommand {
        let p = self.params;
        let grid = maps.grid;
        let dt = p.control_period;
        let (v0, w0) = self.last;
        let v_lo = (v0 - p.acc_lim_x * dt).max(p.min_vel_x);
        let v_hi = (v0 + p.acc_lim_x * dt).min(p.max_vel_x).max(v_lo);
        let w_lo = (w0 - p.acc_lim_theta * dt).max(-p.max_rot_vel);
        let w_hi = (w0 + p.acc_lim_theta * dt).min(p.max_rot_vel).max(w_lo);
        let r_in = grid.config.inscribed_radius();
        let d_now = grid.distance_at(pose.x, pose.y);
        // A rollout may not go below this clearance (see the module doc).
        let floor = r_in.min(d_now - 1e-3);
        let goal_dist_now = (pose.x - maps.goal[0]).hypot(pose.y - maps.goal[1]);
        let align = goal_dist_now > p.forward_point_distance;
        if self.turn_sign != 0 && (pose.x - self.turn_anchor[0]).hypot(pose.y - self.turn_anchor[1]) > p.oscillation_reset_dist {
            self.turn_sign = 0;
        }

        let mut best = (f32::INFINITY, 0.0, 0.0);
        let mut safest = (f32::NEG_INFINITY, 0.0, 0.0);
        let mut valid = 0;
        let nv = p.vx_samples.max(1);
        let nw = p.vth_samples.max(1);
        // ROS's velocity iterator also samples ω = 0 when the window straddles it.
        let extra_zero = w_lo < 0.0 && w_hi > 0.0;
        for iv in 0..nv {
            let v = lerp(v_lo, v_hi, iv, nv);
            for iw in 0..nw + extra_zero as usize {
                let w = if iw == nw { 0.0 } else { lerp(w_lo, w_hi, iw, nw) };
                if v + 1e-6 < p.min_trans_vel && w.abs() + 1e-6 < p.min_rot_vel {
                    continue;
                }
                let in_place = v + 1e-6 < p.min_trans_vel;
                if in_place && self.turn_sign != 0 && (w.signum() as i8) != self.turn_sign {
                    continue;
                }
                let Some(r) = rollout(grid, maps, pose, v, w, &p, align) else { continue };
                if r.min_clearance > safest.0 {
                    safest = (r.min_clearance, v, w);
                }
                if r.min_clearance < floor {
                    continue;
                }
                valid += 1;
                if r.cost < best.0 {
                    best = (r.cost, v, w);
                }
            }
        }
        let (cost, v, w) = if valid > 0 { best } else { (f32::INFINITY, safest.1, safest.2) };
        if v + 1e-6 < p.min_trans_vel && w != 0.0 {
            if self.turn_sign == 0 {
                self.turn_anchor = [pose.x, pose.y];
            }
            self.turn_sign = w.signum() as i8;
        }
        self.last = (v, w);
        DwaCommand { v, omega: w, valid, cost }
    }
}

fn lerp(lo: f32, hi: f32, i: usize, n: usize) -> f32 {
    if n == 1 {
        hi
    } else {
        lo + (hi - lo) * i as f32 / (n - 1) as f32
    }
}

struct Rollout {
    cost: f32,
    min_clearance: f32,
}

/// Rolls (v, ω) out from `pose` for `sim_time` and scores it; `None` if it leaves the map
/// or ends where the distance maps cannot reach.
fn rollout(grid: &CostGrid, maps: &DwaMaps<'_>, pose: Pose2, v: f32, w: f32, p: &DwaParams, align: bool) -> Option<Rollout> {
    let steps = ((v.abs() * p.sim_time / p.sim_granularity).max(w.abs() * p.sim_time / p.angular_sim_granularity)).ceil().max(1.0) as usize;
    let dt = p.sim_time / steps as f32;
    let (mut x, mut y, mut th) = (pose.x, pose.y, pose.yaw);
    let mut max_cost = grid.cost_at(x, y).min(INSCRIBED);
    let mut min_clearance = grid.distance_at(x, y);
    for _ in 0..steps {
        x += v * th.cos() * dt;
        y += v * th.sin() * dt;
        th += w * dt;
        let c = grid.cost_at(x, y);
        max_cost = max_cost.max(c.min(INSCRIBED));
        min_clearance = min_clearance.min(grid.distance_at(x, y));
    }
    let end = grid.cell_of(x, y)?;
    let (nx, ny) = (x + p.forward_point_distance * th.cos(), y + p.forward_point_distance * th.sin());
    let nose = grid.cell_of(nx, ny).unwrap_or(end);
    let (end, nose) = (grid.index(end), grid.index(nose));
    // A nose inside the inflation (or an obstacle) is scored as the end point: the
    // maps' penalised values there would otherwise swamp every other term.
    let nose_free = grid.costs()[nose] < INSCRIBED;
    let at_nose = |m: &[f32]| if nose_free && m[nose].is_finite() { m[nose] } else { m[end] };
    let path = maps.path_dist[end];
    let goal = maps.goal_dist[end];
    let path_nose = if align { at_nose(maps.path_dist) } else { 0.0 };
    let goal_nose = at_nose(maps.goal_dist);
    let cost = p.path_distance_bias * (path + path_nose) + p.goal_distance_bias * (goal + goal_nose) + p.occdist_scale * max_cost as f32;
    cost.is_finite().then_some(Rollout { cost, min_clearance })
}
