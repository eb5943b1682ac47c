//! Driving the classical baseline through a world's episodes: the episode driver
//! (the rapier robot or the kinematic model), and the records it leaves.
//!
//! The records become the agents' [`super::EpisodeOutcome`]s in [`super::play_baseline`], so
//! the baseline's metrics, SPL and JSON are the agents' ([`super::output`]). The baseline is
//! given the map (the world's full geometry) — its advantage over the mapless agents, stated
//! in every JSON it writes (`"map_given": true`). Continuous commands are binned to the
//! agents' discrete actions (nearest action within 0.1 m/s and π/24 rad/s, else "other").

use crate::planner::baseline::{Baseline, BaselineConfig, Envelope, EpisodePlan};
use crate::planner::grid::{CostGrid, GridConfig, LETHAL};
use crate::planner::search::{Algorithm, CostView, Search};
use crate::sim::{Pose2, World};
use crate::Result;

pub use crate::episodes::EpisodeSpec;

/// The `episodes` episodes `navrl eval` plays on this world with this seed (the same
/// (start, goal) pairs, reset seeds and jitter, [`crate::episodes`]).
pub fn episode_list(world: &World, episodes: usize, seed: u64) -> Vec<EpisodeSpec> {
    crate::episodes::episode_list(world.starts.len(), world.goals.len(), episodes, seed)
}

/// The agents' action set: v ∈ {0.2, 0.4} × ω ∈ {π/6, π/12, 0, −π/12, −π/6},
/// index = 5·(v index) + (ω index).
pub fn agent_actions() -> Vec<(f32, f32)> {
    use std::f32::consts::PI;
    let omegas = [PI / 6.0, PI / 12.0, 0.0, -PI / 12.0, -PI / 6.0];
    [0.2, 0.4].iter().flat_map(|&v| omegas.iter().map(move |&w| (v, w))).collect()
}

/// The index of the action nearest to (v, ω) if it is within 0.1 m/s and π/24 rad/s
/// (normalised Euclidean distance ≤ 1), else `None` ("other").
pub fn bin_command(actions: &[(f32, f32)], v: f32, omega: f32) -> Option<usize> {
    let tol_w = std::f32::consts::PI / 24.0;
    let mut best: Option<(f32, usize)> = None;
    for (i, &(av, aw)) in actions.iter().enumerate() {
        let d = ((v - av) / 0.1).powi(2) + ((omega - aw) / tol_w).powi(2);
        if d <= 1.0 + 1e-6 && best.is_none_or(|(b, _)| d < b) {
            best = Some((d, i));
        }
    }
    best.map(|(_, i)| i)
}

/// The length of the shortest collision-free path (robot radius only, no margin)
/// from `start` to the goal's disc of radius `goal_radius`, m: an any-angle path
/// (8-connected A* shortened by line-of-sight string pulling) minus the radius.
/// `None` when the goal cannot be reached.
pub fn shortest_path_length(grid: &CostGrid, start: [f32; 2], goal: [f32; 2], goal_radius: f32) -> Option<f32> {
    let r = grid.config.robot_radius;
    let free: Vec<u8> = grid.distances().iter().map(|&d| if d >= r { 0 } else { LETHAL }).collect();
    let view = CostView { width: grid.width, height: grid.height, costs: &free };
    let s = grid.cell_of(start[0], start[1])?;
    let g = grid.cell_of(goal[0], goal[1])?;
    let path = Search::new().plan(view, s, g, Algorithm::AStar)?;
    let mut pts: Vec<[f32; 2]> = path.cells.iter().map(|&c| grid.cell_center(c)).collect();
    pts[0] = start;
    *pts.last_mut()? = goal;
    let visible = |a: [f32; 2], b: [f32; 2]| {
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let k = (len / (grid.config.resolution * 0.5)).ceil().max(1.0) as usize;
        (0..=k).all(|j| {
            let t = j as f32 / k as f32;
            grid.exact_distance(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])) >= r - 1e-4
        })
    };
    let mut length = 0.0;
    let mut i = 0;
    while i + 1 < pts.len() {
        let mut j = pts.len() - 1;
        while j > i + 1 && !visible(pts[i], pts[j]) {
            j -= 1;
        }
        length += (pts[j][0] - pts[i][0]).hypot(pts[j][1] - pts[i][1]);
        i = j;
    }
    Some((length - goal_radius).max(0.0))
}

/// What one control step of a driven robot reports back.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveStep {
    /// Pose after the step.
    pub pose: Pose2,
    /// Whether the robot collided during the step.
    pub collided: bool,
    /// Whether the goal was reached.
    pub goal_reached: bool,
    /// Whether the episode is over (terminated or truncated).
    pub done: bool,
}

/// The jittered start pose and the goal of episode `spec` on `world`, for every driver.
fn episode_start(world: &World, spec: &EpisodeSpec) -> Result<(Pose2, Option<[f32; 2]>)> {
    let listed = *world
        .starts
        .get(spec.start)
        .ok_or_else(|| crate::Error::Argument(format!("episode start {} out of range ({} starts)", spec.start, world.starts.len())))?;
    Ok((world.rules.start_jitter.apply(listed, spec.jitter), spec.goal.and_then(|g| world.goals.get(g).copied())))
}

impl DriveStep {
    /// The step that left the robot at `pose` after `steps` steps: the goal and the end of the
    /// episode by the world's rules.
    fn ended_by(rules: &crate::sim::EpisodeRules, goal: Option<[f32; 2]>, steps: usize, pose: Pose2, collided: bool) -> DriveStep {
        let goal_reached = goal.is_some_and(|g| (pose.x - g[0]).hypot(pose.y - g[1]) < rules.goal_radius);
        let done = goal_reached || (collided && rules.collision_ends_episode) || steps >= rules.max_steps;
        DriveStep { pose, collided, goal_reached, done }
    }
}

/// Something the baseline can drive: the rapier [`crate::env::Env`], or the kinematic model.
pub trait Driver {
    /// Starts the episode `spec`; returns the start pose.
    fn reset(&mut self, world: &World, spec: &EpisodeSpec) -> Result<Pose2>;
    /// Applies (v, ω) for one control period.
    fn step(&mut self, v: f32, omega: f32) -> DriveStep;
}

/// The kinematic unicycle of [`super::kinematic`] as a [`Driver`] (collision from
/// the exact clearance, no contacts).
#[derive(Debug)]
pub struct KinematicDriver {
    grid: CostGrid,
    robot: crate::planner::kinematic::Unicycle,
    goal: Option<[f32; 2]>,
    rules: crate::sim::EpisodeRules,
    steps: usize,
}

impl KinematicDriver {
    /// A driver for `world`.
    pub fn new(world: &World) -> Result<KinematicDriver> {
        Ok(KinematicDriver {
            grid: CostGrid::for_world(world, GridConfig::default())?,
            robot: crate::planner::kinematic::Unicycle::new(Pose2::default()),
            goal: None,
            rules: world.rules,
            steps: 0,
        })
    }
}

impl Driver for KinematicDriver {
    fn reset(&mut self, world: &World, spec: &EpisodeSpec) -> Result<Pose2> {
        let (start, goal) = episode_start(world, spec)?;
        self.goal = goal;
        self.robot = crate::planner::kinematic::Unicycle::new(start);
        self.steps = 0;
        Ok(start)
    }

    fn step(&mut self, v: f32, omega: f32) -> DriveStep {
        self.robot.step((v, omega), crate::sim::robot::CONTROL_PERIOD);
        self.steps += 1;
        let p = self.robot.pose;
        // Laser range from the centre = clearance + nothing (the footprint distance is
        // measured from the robot centre), so a collision is clearance < collision distance.
        let collided = self.grid.exact_distance(p.x, p.y) < self.rules.collision_distance;
        DriveStep::ended_by(&self.rules, self.goal, self.steps, p, collided)
    }
}

/// The rapier robot of [`crate::sim::physics`] with the collision laser: the same
/// dynamics and collision rule (minimum laser range below the world's collision
/// distance) as the agents' environment, without rendering depth images the
/// baseline does not look at.
pub struct RapierDriver {
    scene: crate::sim::Scene,
    physics: Option<crate::sim::physics::Physics>,
    laser: crate::sim::laser::Laser,
    goal: Option<[f32; 2]>,
    rules: crate::sim::EpisodeRules,
    steps: usize,
}

impl std::fmt::Debug for RapierDriver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierDriver").field("steps", &self.steps).finish_non_exhaustive()
    }
}

impl RapierDriver {
    /// A driver for `world`.
    pub fn new(world: &World) -> RapierDriver {
        RapierDriver {
            scene: world.scene.clone(),
            physics: None,
            laser: crate::sim::laser::Laser::new(&world.scene),
            goal: None,
            rules: world.rules,
            steps: 0,
        }
    }
}

impl Driver for RapierDriver {
    fn reset(&mut self, world: &World, spec: &EpisodeSpec) -> Result<Pose2> {
        let (start, goal) = episode_start(world, spec)?;
        self.goal = goal;
        self.physics = Some(crate::sim::physics::Physics::new(&self.scene, start, Default::default()));
        self.steps = 0;
        Ok(start)
    }

    fn step(&mut self, v: f32, omega: f32) -> DriveStep {
        let physics = self.physics.as_mut().expect("RapierDriver::step before reset");
        physics.step(v, omega);
        self.steps += 1;
        let p = physics.pose();
        self.laser.scan(p);
        let collided = self.laser.min_range() < self.rules.collision_distance;
        DriveStep::ended_by(&self.rules, self.goal, self.steps, p, collided)
    }
}

/// Plans and drives the baseline on `world` for `specs`, with the driver `opts` asks for.
pub fn drive_baseline(world: &World, specs: &[EpisodeSpec], opts: &BaselineOptions) -> Result<BaselineEval> {
    let (mut driver, name) = opts.driver(world)?;
    evaluate_with(driver.as_mut(), name, world, specs, opts)
}

/// One evaluated episode.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeRecord {
    /// The episode.
    pub spec: EpisodeSpec,
    /// Poses: the start, then one per step.
    pub poses: Vec<Pose2>,
    /// Commands (v, ω) per step.
    pub commands: Vec<(f32, f32)>,
    /// Collision flag per step.
    pub collided: Vec<bool>,
    /// Whether the goal was reached.
    pub goal_reached: bool,
    /// Whether a global path was found.
    pub planned: bool,
    /// Shortest path length ℓ for SPL, m.
    pub shortest: Option<f32>,
    /// The episode's plan (grid path and smoothed path).
    pub plan: EpisodePlan,
}

impl EpisodeRecord {
    /// Driven distance, m.
    pub fn path_length(&self) -> f32 {
        self.poses.windows(2).map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y)).sum()
    }

    /// At least one step collided.
    pub fn any_collision(&self) -> bool {
        self.collided.iter().any(|&c| c)
    }

    /// The step limit ended the episode: no goal and no terminating collision.
    pub fn timed_out(&self, collision_ends_episode: bool) -> bool {
        !(self.goal_reached || (collision_ends_episode && self.any_collision()))
    }
}

/// The episodes the baseline drove.
#[derive(Debug, Clone)]
pub struct BaselineEval {
    /// The envelope the DWA drove in.
    pub envelope: Envelope,
    /// What drove the robot (`rapier` or `kinematic`).
    pub driver: String,
    /// Every episode.
    pub records: Vec<EpisodeRecord>,
}

/// How the baseline plans and drives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselineOptions {
    /// The DWA's velocity envelope.
    pub envelope: Envelope,
    /// The global search.
    pub algorithm: Algorithm,
    /// Extra clearance beyond the world's collision distance the plan keeps, m (default 0.05).
    pub clearance: f32,
    /// Drive the kinematic unicycle instead of the rapier robot.
    pub kinematic: bool,
}

impl BaselineOptions {
    /// A* and 0.05 m clearance in `envelope`, on the rapier robot.
    pub fn new(envelope: Envelope) -> BaselineOptions {
        BaselineOptions { envelope, algorithm: Algorithm::AStar, clearance: 0.05, kinematic: false }
    }

    /// The driver these options ask for, with its name.
    pub fn driver(&self, world: &World) -> Result<(Box<dyn Driver>, &'static str)> {
        Ok(if self.kinematic {
            (Box::new(KinematicDriver::new(world)?), "kinematic")
        } else {
            (Box::new(RapierDriver::new(world)), "rapier")
        })
    }
}

/// Plans and drives every episode of `specs` through `driver`.
pub fn evaluate_with(
    driver: &mut dyn Driver,
    driver_name: &str,
    world: &World,
    specs: &[EpisodeSpec],
    opts: &BaselineOptions,
) -> Result<BaselineEval> {
    if specs.is_empty() {
        // Averages over no episodes would be written as -0.0 and read as results.
        return Err(crate::Error::Argument(format!("evaluation of the baseline on {}: 0 episodes", world.name)));
    }
    let mut cfg = BaselineConfig::for_collision_distance(opts.envelope, world.rules.collision_distance, opts.clearance);
    cfg.algorithm = opts.algorithm;
    CostGrid::check_fits(world, cfg.grid.resolution)?;
    let sp_grid = CostGrid::for_world(world, GridConfig::default())?;
    let mut baseline = Baseline::new(&world.scene, cfg)?;
    let mut records = Vec::with_capacity(specs.len());
    for spec in specs {
        let start = driver.reset(world, spec)?;
        let Some(goal) = spec.goal.and_then(|g| world.goals.get(g).copied()) else {
            return Err(crate::Error::Argument(format!(
                "the baseline needs goals: world `{}` has none{}",
                world.name,
                spec.goal.map_or(String::new(), |g| format!(" (episode goal {g})"))
            )));
        };
        let plan = baseline.plan(start, goal)?.clone();
        let planned = plan.grid_path.is_some();
        let shortest = shortest_path_length(&sp_grid, [start.x, start.y], goal, world.rules.goal_radius);
        let mut rec = EpisodeRecord {
            spec: *spec,
            poses: vec![start],
            commands: Vec::new(),
            collided: Vec::new(),
            goal_reached: false,
            planned,
            shortest,
            plan,
        };
        let mut pose = start;
        for _ in 0..world.rules.max_steps {
            let cmd = baseline.act(pose);
            let step = driver.step(cmd.v, cmd.omega);
            pose = step.pose;
            rec.poses.push(pose);
            rec.commands.push((cmd.v, cmd.omega));
            rec.collided.push(step.collided);
            rec.goal_reached |= step.goal_reached;
            if step.done {
                break;
            }
        }
        records.push(rec);
    }
    Ok(BaselineEval { envelope: opts.envelope, driver: driver_name.to_string(), records })
}

/// The statement every baseline output carries.
pub const MAP_NOTE: &str = "the classical baseline is given the map (the world's full geometry): \
     that is its advantage over the mapless learned agents";

impl BaselineEval {
    /// Episodes for which no global path was found (the DWA followed the goal distance map).
    pub fn plan_failures(&self) -> usize {
        self.records.iter().filter(|r| !r.planned).count()
    }
}
