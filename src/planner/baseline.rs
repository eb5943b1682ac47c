//! The classical baseline policy: plan once per episode on the known map, then
//! follow the plan with DWA at the control period.
//!
//! Unlike the learned agents, which see only depth images (and the goal's polar
//! coordinates), this policy is given the world's full geometry — the map is
//! its advantage, and every output that reports it says so.
//!
//! Per episode: A* (or Dijkstra) on the [`CostGrid`] from the start to the goal
//! cell, the QP smoothing of [`super::smooth`], then the two distance maps the
//! DWA scores against (grid distance to the smoothed path, and to the goal).
//! Per control step: one [`Dwa::command`].

use std::collections::BinaryHeap;

use super::dwa::{Dwa, DwaCommand, DwaMaps, DwaParams};
use super::grid::{Cell, CostGrid, GridConfig};
use super::search::{distance_field, Algorithm, GridPath, Search};
use super::smooth::{smooth, waypoints, SmoothConfig, SmoothPath};
use crate::sim::{Pose2, Scene};
use crate::{Error, Result};

/// Which velocity envelope the local planner drives in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Envelope {
    /// Clamped to the agents' action envelope: v ≤ 0.4 m/s, abs(ω) ≤ π/6 rad/s.
    Agent,
    /// turtlebot_navigation's Kobuki defaults (capped at the robot's limits).
    Turtlebot,
}

impl Envelope {
    /// The DWA parameters of this envelope.
    pub fn params(self) -> DwaParams {
        match self {
            Envelope::Agent => DwaParams::agent_envelope(),
            Envelope::Turtlebot => DwaParams::turtlebot(),
        }
    }

    /// Its name in outputs ("agent" or "turtlebot").
    pub fn name(self) -> &'static str {
        match self {
            Envelope::Agent => "agent",
            Envelope::Turtlebot => "turtlebot",
        }
    }
}

impl std::str::FromStr for Envelope {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "agent" => Ok(Envelope::Agent),
            "turtlebot" => Ok(Envelope::Turtlebot),
            other => Err(format!("unknown envelope `{other}` (expected `agent` or `turtlebot`)")),
        }
    }
}

/// Everything the baseline is configured by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselineConfig {
    /// The cost grid (its margin is usually set from the world's collision distance,
    /// see [`BaselineConfig::for_collision_distance`]).
    pub grid: GridConfig,
    /// The smoothing QP.
    pub smooth: SmoothConfig,
    /// The local planner.
    pub dwa: DwaParams,
    /// The global search (A* by default; both return the same cost).
    pub algorithm: Algorithm,
}

impl BaselineConfig {
    /// Defaults for `envelope`, with the inscribed radius set so that the robot keeps
    /// `clearance` m more than `collision_distance` (the laser range that counts as a
    /// collision) from every obstacle: margin = max(0, collision_distance − radius) + clearance.
    pub fn for_collision_distance(envelope: Envelope, collision_distance: f32, clearance: f32) -> BaselineConfig {
        let mut grid = GridConfig::default();
        grid.margin = (collision_distance - grid.robot_radius).max(0.0) + clearance;
        BaselineConfig { grid, smooth: SmoothConfig::default(), dwa: envelope.params(), algorithm: Algorithm::AStar }
    }
}

/// One episode's plan.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodePlan {
    /// The start pose.
    pub start: Pose2,
    /// The goal (x, y), m.
    pub goal: [f32; 2],
    /// The grid path (empty when no path exists: the DWA then follows the goal map alone).
    pub grid_path: Option<GridPath>,
    /// The smoothed path the DWA follows (the waypoints when smoothing did not apply).
    pub smooth: SmoothPath,
}

/// The baseline policy on one world: the grid, the search buffers, the DWA.
#[derive(Debug)]
pub struct Baseline {
    /// Its configuration.
    pub config: BaselineConfig,
    grid: CostGrid,
    search: Search,
    path_dist: Vec<f32>,
    goal_dist: Vec<f32>,
    labels: Vec<u32>,
    heap: BinaryHeap<(std::cmp::Reverse<u64>, u32)>,
    dwa: Dwa,
    plan: Option<EpisodePlan>,
}

impl Baseline {
    /// Builds the grid of `scene`.
    pub fn new(scene: &Scene, config: BaselineConfig) -> Result<Baseline> {
        let grid = CostGrid::from_scene(scene, config.grid)?;
        let n = grid.width * grid.height;
        Ok(Baseline {
            config,
            grid,
            search: Search::new(),
            path_dist: vec![0.0; n],
            goal_dist: vec![0.0; n],
            labels: vec![0; n],
            heap: BinaryHeap::new(),
            dwa: Dwa::new(config.dwa),
            plan: None,
        })
    }

    /// The cost grid.
    pub fn grid(&self) -> &CostGrid {
        &self.grid
    }

    /// The current episode's plan, once [`Baseline::plan`] has run.
    pub fn current_plan(&self) -> Option<&EpisodePlan> {
        self.plan.as_ref()
    }

    /// Only the global search, start to goal (for benchmarks and tests).
    pub fn global_path(&mut self, start: [f32; 2], goal: [f32; 2]) -> Option<GridPath> {
        let (s, g) = self.endpoints(start, goal)?;
        let view = super::search::CostView { width: self.grid.width, height: self.grid.height, costs: self.grid.costs() };
        self.search.plan(view, s, g, self.config.algorithm)
    }

    fn endpoints(&self, start: [f32; 2], goal: [f32; 2]) -> Option<(Cell, Cell)> {
        let s = self.grid.clamped_cell_of(start[0], start[1]);
        // A goal inside the inflation is replaced by the nearest free cell within 1 m.
        let g = self.grid.nearest_free(self.grid.clamped_cell_of(goal[0], goal[1]), 1.0)?;
        Some((s, g))
    }

    /// Plans the episode from `start` to `goal` and resets the local planner.
    /// Returns an error only for a start or goal outside the arena; an unreachable
    /// goal gives a plan without a grid path (the DWA then heads for the goal map's
    /// nearest reachable cells).
    pub fn plan(&mut self, start: Pose2, goal: [f32; 2]) -> Result<&EpisodePlan> {
        for (what, [x, y]) in [("start", [start.x, start.y]), ("goal", goal)] {
            if self.grid.cell_of(x, y).is_none() {
                return Err(Error::Argument(format!(
                    "baseline: {what} ({x:.3}, {y:.3}) is outside the arena {:?}",
                    [self.grid.origin[0], self.grid.origin[1]]
                )));
            }
        }
        self.dwa.reset();
        let grid_path = self.global_path([start.x, start.y], goal);
        let view = super::search::CostView { width: self.grid.width, height: self.grid.height, costs: self.grid.costs() };
        let res = self.grid.config.resolution;
        let goal_cell = self.endpoints([start.x, start.y], goal).map_or(self.grid.clamped_cell_of(goal[0], goal[1]), |e| e.1);
        let smooth_path = match &grid_path {
            Some(path) => {
                let wps = waypoints(&self.grid, &path.cells, self.config.smooth.stride, [start.x, start.y], goal);
                smooth(&self.grid, &wps, &self.config.smooth)
            }
            None => SmoothPath { points: vec![[start.x, start.y], goal], smoothed: false, iterations: 0 },
        };
        // path_dist: grid distance to the path. goal_dist: path_dist plus the remaining
        // path length from the *nearest* path cell, i.e. progress along the plan (what ROS
        // gets from a local goal on the path). A free geodesic to the goal would pull the
        // robot towards shortcuts the global planner rejected (a gap too narrow for the
        // inflated robot) and trap it between the two pulls.
        let sources = if grid_path.is_some() { rasterise(&self.grid, &smooth_path.points) } else { vec![(goal_cell, 0.0)] };
        let path_sources: Vec<(Cell, f32)> = sources.iter().map(|&(c, _)| (c, 0.0)).collect();
        distance_field(view, res, &path_sources, INSCRIBED_PENALTY, &mut self.path_dist, Some(&mut self.labels), &mut self.heap);
        for ((g, &d), &l) in self.goal_dist.iter_mut().zip(&self.path_dist).zip(&self.labels) {
            *g = if l == u32::MAX { f32::INFINITY } else { d + sources[l as usize].1 };
        }
        self.plan = Some(EpisodePlan { start, goal, grid_path, smooth: smooth_path });
        Ok(self.plan.as_ref().expect("just set"))
    }

    /// The velocity command for the robot at `pose` (call [`Baseline::plan`] first).
    pub fn act(&mut self, pose: Pose2) -> DwaCommand {
        let goal = self.plan.as_ref().map_or([pose.x, pose.y], |p| p.goal);
        let maps = DwaMaps { grid: &self.grid, path_dist: &self.path_dist, goal_dist: &self.goal_dist, goal };
        self.dwa.command(pose, &maps)
    }
}

/// Length multiplier of cells inside the inscribed radius in the DWA's distance maps:
/// large enough that no shortcut through a gap the robot does not fit is ever cheaper
/// than a detour, finite so that a robot inside the inflation still sees a way out.
const INSCRIBED_PENALTY: f32 = 1000.0;

/// The cells a polyline passes through (sampled every half cell, without repeats),
/// each with the polyline's remaining length from there to its end, m.
pub fn rasterise(grid: &CostGrid, points: &[[f32; 2]]) -> Vec<(Cell, f32)> {
    let step = grid.config.resolution * 0.5;
    let total: f32 = points.windows(2).map(|s| (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1])).sum();
    let mut done = 0.0;
    let mut cells: Vec<(Cell, f32)> = Vec::new();
    for seg in points.windows(2) {
        let len = (seg[1][0] - seg[0][0]).hypot(seg[1][1] - seg[0][1]);
        let k = (len / step).ceil().max(1.0) as usize;
        for j in 0..=k {
            let t = j as f32 / k as f32;
            let c = grid.clamped_cell_of(seg[0][0] + t * (seg[1][0] - seg[0][0]), seg[0][1] + t * (seg[1][1] - seg[0][1]));
            let remaining = (total - done - t * len).max(0.0);
            match cells.last_mut() {
                Some(last) if last.0 == c => last.1 = last.1.min(remaining),
                _ => cells.push((c, remaining)),
            }
        }
        done += len;
    }
    cells
}
