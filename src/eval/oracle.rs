//! The oracle: a privileged reactive policy, the ceiling to read beside the random floor.
//!
//! It drives with the agents' discrete actions but sees what they cannot: the
//! exact geometry of the laser's scan plane (so the full 360° of the ring that
//! defines a collision) and, on worlds with goals, the map's geodesic distance
//! to the goal. Every control step it searches all action sequences of three
//! held segments ([`SEGMENTS`] = 2, 4 and 6 steps: 1000 plans over 2.4 s),
//! rolling each out with the robot's own velocity smoother and drive model
//! (the same update as the physics' free-space path, `src/sim/physics.rs`),
//! and takes the first action of the best plan. A plan is scored, in order:
//!
//! 1. by how many of its steps stay safe: clearance from the robot centre to
//!    the nearest scan-plane surface above the world's collision distance plus
//!    [`SAFETY_MARGIN`] (the clearance is a lower bound of the laser's minimum
//!    range, which samples the same surfaces at 1° steps), and the body kept
//!    [`SAFETY_MARGIN`] off every solid's footprint (a sphere bulges beyond its
//!    scan-plane circle, and a contact would stop the robot off the model);
//! 2. by ending where the robot could circle forever on its tightest turn
//!    (a circle's centre at least its radius plus the safe clearance from
//!    every surface), so that it does not drive into a dead end the horizon
//!    is too short to see out of;
//! 3. on goal worlds, by reaching the goal (earlier is better), else by the
//!    geodesic distance to the goal from the plan's end;
//! 4. by its smallest clearance, counted only up to [`CLEARANCE_CAP`] beyond
//!    the collision distance (more room than that is not worth a detour);
//! 5. by the distance it drives (in free space the oracle drives fast; equal
//!    scores keep the lowest action index, so there it circles left at 0.4 m/s).
//!
//! Ties keep the lowest action index, so the oracle is deterministic. It is a
//! ceiling, not a competitor: it is given the map and the whole ring.

use std::collections::BinaryHeap;

use crate::planner::grid::{CostGrid, GridConfig, LETHAL};
use crate::planner::search::{distance_field, CostView};
use crate::sim::robot::{CONTROL_PERIOD, LASER_HEIGHT, MAX_ANGULAR_ACCEL, MAX_LINEAR_ACCEL, ROBOT_HEIGHT, ROBOT_RADIUS};
use crate::sim::{Pose2, Section, World};
use crate::Result;

/// Steps each of a plan's three segments holds its action.
pub const SEGMENTS: [usize; 3] = [2, 4, 6];
/// Clearance beyond the collision distance a step needs to count as safe, m.
pub const SAFETY_MARGIN: f32 = 0.03;
/// Clearance beyond the collision distance above which more does not score, m.
pub const CLEARANCE_CAP: f32 = 0.25;
/// Extra room the geodesic field keeps from obstacles beyond the collision distance, m.
const FIELD_MARGIN: f32 = 0.05;

/// Robot state a rollout advances: pose and the smoother's drive (v, ω).
#[derive(Debug, Clone, Copy)]
struct State {
    pose: Pose2,
    drive: (f32, f32),
}

/// A plan's score; larger is better, compared field by field.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Score {
    safe_steps: usize,
    /// The plan ends where the robot can circle forever on its tightest turn.
    recoverable: bool,
    /// Steps left in the horizon when the goal was reached (0: not reached).
    goal_bonus: usize,
    /// Negative geodesic distance to the goal at the plan's end, m (0 without a goal).
    goal_progress: f32,
    clearance: f32,
    /// Distance driven, m.
    travelled: f32,
}

impl Score {
    fn better_than(&self, other: &Score) -> bool {
        let key = |s: &Score| (s.safe_steps, s.recoverable, s.goal_bonus);
        if key(self) != key(other) {
            return key(self) > key(other);
        }
        for (a, b) in [(self.goal_progress, other.goal_progress), (self.clearance, other.clearance), (self.travelled, other.travelled)] {
            if a != b {
                return a > b;
            }
        }
        false
    }
}

/// Geodesic distance to one goal over the cells the robot centre may cross.
#[derive(Debug, Clone)]
struct GoalField {
    grid_origin: [f32; 2],
    resolution: f32,
    width: usize,
    height: usize,
    metres: Vec<f32>,
    goal: [f32; 2],
}

impl GoalField {
    /// Field value at (x, y); off the grid or unreachable: a large value that still
    /// prefers being closer in a straight line.
    fn at(&self, x: f32, y: f32) -> f32 {
        let col = ((x - self.grid_origin[0]) / self.resolution).floor();
        let row = ((y - self.grid_origin[1]) / self.resolution).floor();
        let straight = (self.goal[0] - x).hypot(self.goal[1] - y);
        if col < 0.0 || row < 0.0 || col as usize >= self.width || row as usize >= self.height {
            return 1e3 + straight;
        }
        let v = self.metres[row as usize * self.width + col as usize];
        if v.is_finite() {
            v
        } else {
            1e3 + straight
        }
    }
}

/// The oracle for one world and action set.
#[derive(Debug, Clone)]
pub struct Oracle {
    sections: Vec<Section>,
    /// The solids' shadows over the robot's height band: what the body itself can touch.
    footprints: Vec<Section>,
    collision_distance: f32,
    goal_radius: f32,
    actions: Vec<(f32, f32)>,
    substeps: usize,
    goals: Vec<GoalField>,
    /// Radius of the tightest circle the actions drive, m (∞ if none turns).
    turn_radius: f32,
}

impl Oracle {
    /// An oracle for `world`, choosing among `actions` (v m/s, ω rad/s), with the
    /// physics' `substeps` per control step.
    pub fn new(world: &World, actions: &[(f32, f32)], substeps: usize) -> Result<Oracle> {
        let sections = world.scene.solids.iter().filter_map(|s| s.section_at(LASER_HEIGHT)).collect();
        let footprints = world.scene.solids.iter().filter_map(|s| s.footprint(0.0, ROBOT_HEIGHT)).collect();
        let goals = if world.goals.is_empty() { Vec::new() } else { goal_fields(world)? };
        Ok(Oracle {
            sections,
            footprints,
            collision_distance: world.rules.collision_distance,
            goal_radius: world.rules.goal_radius,
            actions: actions.to_vec(),
            substeps: substeps.max(1),
            goals,
            turn_radius: actions.iter().filter(|a| a.1 != 0.0).map(|a| (a.0 / a.1).abs()).fold(f32::INFINITY, f32::min),
        })
    }

    /// Distance from `p` to the nearest scan-plane surface, m (negative inside one).
    pub fn clearance(&self, p: [f32; 2]) -> f32 {
        self.sections.iter().map(|s| s.signed_distance(p)).fold(f32::INFINITY, f32::min)
    }

    /// Distance from `p` to the nearest footprint, m: the body touches at [`ROBOT_RADIUS`].
    pub fn body_clearance(&self, p: [f32; 2]) -> f32 {
        self.footprints.iter().map(|s| s.signed_distance(p)).fold(f32::INFINITY, f32::min)
    }

    /// Whether the robot at `pose` could circle forever on its tightest turn, left or right:
    /// a circle's centre far enough from every surface keeps all of the circle clear.
    fn recoverable(&self, pose: Pose2) -> bool {
        let r = self.turn_radius;
        if !r.is_finite() {
            return false;
        }
        let (s, c) = pose.yaw.sin_cos();
        [[pose.x - r * s, pose.y + r * c], [pose.x + r * s, pose.y - r * c]].iter().any(|&centre| {
            self.clearance(centre) > r + self.collision_distance + SAFETY_MARGIN
                && self.body_clearance(centre) > r + ROBOT_RADIUS + SAFETY_MARGIN
        })
    }

    /// The action for the robot at `pose` with drive state `drive`, heading for goal index `goal`.
    pub fn act(&self, pose: Pose2, drive: (f32, f32), goal: Option<usize>) -> usize {
        let field = goal.and_then(|g| self.goals.get(g));
        let start = State { pose, drive };
        let mut best: Option<(Score, usize)> = None;
        for first in 0..self.actions.len() {
            let score = self.search(start, first, 0, Score::default(), field);
            if best.is_none_or(|(b, _)| score.better_than(&b)) {
                best = Some((score, first));
            }
        }
        best.map_or(0, |(_, a)| a)
    }

    /// Best score of the plans that hold `action` for segment `depth` from `state`
    /// (`acc` carries the score of the segments before).
    fn search(&self, mut state: State, action: usize, depth: usize, mut acc: Score, field: Option<&GoalField>) -> Score {
        let (v, w) = self.actions[action];
        let horizon: usize = SEGMENTS.iter().sum();
        let done_before: usize = SEGMENTS[..depth].iter().sum();
        let safe_clearance = self.collision_distance + SAFETY_MARGIN;
        let mut still_safe = acc.safe_steps == done_before;
        if depth == 0 {
            acc.clearance = CLEARANCE_CAP;
        }
        for k in 0..SEGMENTS[depth] {
            self.advance(&mut state, v, w);
            acc.travelled += state.drive.0 * CONTROL_PERIOD;
            let p = [state.pose.x, state.pose.y];
            let c = self.clearance(p) - self.collision_distance;
            acc.clearance = acc.clearance.min(c.min(CLEARANCE_CAP));
            // Touching (a sphere's bulge above the scan plane, say) would stop the body: unsafe too.
            let touches = self.body_clearance(p) < ROBOT_RADIUS + SAFETY_MARGIN;
            if still_safe && c + self.collision_distance > safe_clearance && !touches {
                acc.safe_steps += 1;
                if let Some(f) = field {
                    if (f.goal[0] - state.pose.x).hypot(f.goal[1] - state.pose.y) <= self.goal_radius {
                        // Reaching the goal ends the episode: nothing after this step matters.
                        acc.safe_steps = horizon;
                        acc.recoverable = true;
                        acc.goal_bonus = horizon - (done_before + k);
                        acc.goal_progress = 0.0;
                        return acc;
                    }
                }
            } else {
                still_safe = false;
            }
        }
        if !still_safe || depth + 1 == SEGMENTS.len() {
            // An unsafe prefix decides the score; its continuations cannot change the safe count.
            acc.recoverable = still_safe && self.recoverable(state.pose);
            if let Some(f) = field {
                acc.goal_progress = -f.at(state.pose.x, state.pose.y);
            }
            return acc;
        }
        let mut best: Option<Score> = None;
        for next in 0..self.actions.len() {
            let s = self.search(state, next, depth + 1, acc, field);
            if best.is_none_or(|b| s.better_than(&b)) {
                best = Some(s);
            }
        }
        best.unwrap_or(acc)
    }

    /// One control step of the drive model: the velocity smoother toward (v, ω) under the
    /// acceleration limits, then p += v·dt along the heading, yaw += ω·dt, per substep.
    fn advance(&self, s: &mut State, v: f32, w: f32) {
        let dt = CONTROL_PERIOD / self.substeps as f32;
        let (dv, dw) = (MAX_LINEAR_ACCEL * dt, MAX_ANGULAR_ACCEL * dt);
        for _ in 0..self.substeps {
            let (cv, cw) = s.drive;
            s.drive = (cv + (v - cv).clamp(-dv, dv), cw + (w - cw).clamp(-dw, dw));
            s.pose.x += s.drive.0 * s.pose.yaw.cos() * dt;
            s.pose.y += s.drive.0 * s.pose.yaw.sin() * dt;
            s.pose.yaw += s.drive.1 * dt;
        }
    }
}

/// One geodesic field per goal of `world`: Dijkstra from every cell within the goal
/// radius, through cells whose centre keeps the collision distance plus a margin.
fn goal_fields(world: &World) -> Result<Vec<GoalField>> {
    let grid = CostGrid::for_world(world, GridConfig::default())?;
    let keep = world.rules.collision_distance + FIELD_MARGIN;
    let free: Vec<u8> = grid.distances().iter().map(|&d| if d >= keep { 0 } else { LETHAL }).collect();
    let view = CostView { width: grid.width, height: grid.height, costs: &free };
    let mut heap = BinaryHeap::new();
    let mut fields = Vec::with_capacity(world.goals.len());
    for &g in &world.goals {
        let mut sources = Vec::new();
        for row in 0..grid.height {
            for col in 0..grid.width {
                let c = grid.cell_center((col, row));
                if (c[0] - g[0]).hypot(c[1] - g[1]) <= world.rules.goal_radius {
                    sources.push(((col, row), 0.0));
                }
            }
        }
        let mut metres = vec![f32::INFINITY; grid.width * grid.height];
        distance_field(view, grid.config.resolution, &sources, 1.0, &mut metres, None, &mut heap);
        fields.push(GoalField {
            grid_origin: grid.origin,
            resolution: grid.config.resolution,
            width: grid.width,
            height: grid.height,
            metres,
            goal: g,
        });
    }
    Ok(fields)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(text: &str) -> World {
        World::parse(std::path::Path::new("test.toml"), text).unwrap()
    }

    const BOX_AHEAD: &str = r#"
        starts = [[0, 0, 0]]
        [arena]
        size = [6, 6]
        [rules]
        max_steps = 100
        collision_distance = 0.2
        collision_ends_episode = true
        eval_episodes = 1
        [[obstacle]]
        kind = "box"
        at = [0.9, 0]
        size = [0.4, 3, 0.5]
    "#;

    #[test]
    fn clearance_is_the_distance_to_the_nearest_surface() {
        let w = world(BOX_AHEAD);
        let o = Oracle::new(&w, &crate::env::default_actions(), 10).unwrap();
        // The box's near face is at x = 0.7; the arena wall at x = −3.
        assert!((o.clearance([0.0, 0.0]) - 0.7).abs() < 1e-5);
        assert!((o.clearance([-2.5, 0.0]) - 0.5).abs() < 1e-5);
    }

    #[test]
    fn turns_away_from_a_wall_ahead_and_drives_fast_in_free_space() {
        let w = world(BOX_AHEAD);
        let actions = crate::env::default_actions();
        let o = Oracle::new(&w, &actions, 10).unwrap();
        // Facing the wall 0.7 m away at 0.4 m/s: going straight fails within the horizon.
        let a = o.act(Pose2 { x: 0.0, y: 0.0, yaw: 0.0 }, (0.4, 0.0), None);
        assert_ne!(actions[a].1, 0.0, "must turn, chose {:?}", actions[a]);
        // Facing away from everything with room to spare: full speed (ties keep the lowest index).
        let a = o.act(Pose2 { x: -1.0, y: 0.0, yaw: std::f32::consts::PI / 2.0 }, (0.4, 0.0), None);
        assert_eq!(actions[a].0, 0.4);
        assert_eq!(a, 5);
    }
}
