//! Evaluating the baseline on a world's episode list, with the agents' metrics.
//!
//! The baseline is given the map (the world's full geometry) — its advantage
//! over the mapless agents, stated in every JSON it writes (`"map_given": true`).
//!
//! Metrics (docs/FORMATS.md): per episode the robot either reaches the goal,
//! collides (laser range below the world's collision distance; with
//! `collision_ends_episode = false` the episode goes on and still counts as a
//! collision) or times out. `collision_pct` counts episodes with at least one
//! collision, `goal_pct` episodes that reached the goal, `timeout_pct` the rest
//! (neither goal nor a terminating collision), so with non-terminating
//! collisions an episode can count both as a collision and a goal. SPL =
//! mean over episodes of Sᵢ·ℓᵢ / max(pᵢ, ℓᵢ), ℓᵢ from [`shortest_path_length`].
//! Continuous commands are binned to the agents' discrete actions (nearest
//! action within 0.1 m/s and π/24 rad/s, else "other").

use crate::planner::baseline::{Baseline, BaselineConfig, Envelope, EpisodePlan};
use crate::planner::grid::{CostGrid, GridConfig, LETHAL};
use crate::planner::search::{Algorithm, CostView, Search};
use crate::sim::{Pose2, World};
use crate::Result;

/// One episode of an evaluation: indices into the world's starts and goals, and a seed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EpisodeSpec {
    /// Index into `world.starts`.
    pub start: usize,
    /// Index into `world.goals` (`None` for worlds without goals).
    pub goal: Option<usize>,
    /// Seed of the episode (the env's reset seed).
    pub seed: u64,
    /// Unit start jitter in [−1, 1]³ that the world's `start_jitter_*` scale (zeros: the listed pose).
    pub jitter: [f32; 3],
}

/// The `episodes` episodes `navrl eval` plays on this world with this seed (the same
/// (start, goal) pairs and reset seeds, `crate::episodes`), so the baseline's and the
/// agents' figures come from the same episodes.
pub fn episode_list(world: &World, episodes: usize, seed: u64) -> Vec<EpisodeSpec> {
    crate::episodes::episode_list(world.starts.len(), world.goals.len(), episodes, seed)
        .into_iter()
        .map(|e| EpisodeSpec { start: e.start, goal: e.goal, seed: e.seed, jitter: e.jitter })
        .collect()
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
        let start = world.rules.start_jitter.apply(
            *world.starts.get(spec.start).ok_or_else(|| {
                crate::Error::Argument(format!("episode start {} out of range ({} starts)", spec.start, world.starts.len()))
            })?,
            spec.jitter,
        );
        self.goal = spec.goal.and_then(|g| world.goals.get(g).copied());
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
        let goal_reached = self.goal.is_some_and(|g| (p.x - g[0]).hypot(p.y - g[1]) < self.rules.goal_radius);
        let done = goal_reached || (collided && self.rules.collision_ends_episode) || self.steps >= self.rules.max_steps;
        DriveStep { pose: p, collided, goal_reached, done }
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
        let start = world.rules.start_jitter.apply(
            *world.starts.get(spec.start).ok_or_else(|| {
                crate::Error::Argument(format!("episode start {} out of range ({} starts)", spec.start, world.starts.len()))
            })?,
            spec.jitter,
        );
        self.goal = spec.goal.and_then(|g| world.goals.get(g).copied());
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
        let goal_reached = self.goal.is_some_and(|g| (p.x - g[0]).hypot(p.y - g[1]) < self.rules.goal_radius);
        let done = goal_reached || (collided && self.rules.collision_ends_episode) || self.steps >= self.rules.max_steps;
        DriveStep { pose: p, collided, goal_reached, done }
    }
}

/// Evaluates the baseline on `world` for `specs`, driving the rapier robot.
pub fn evaluate_baseline(world: &World, specs: &[EpisodeSpec], opts: &EvalOptions) -> Result<BaselineEval> {
    let mut driver = RapierDriver::new(world);
    evaluate_with(&mut driver, "rapier", world, specs, opts)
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

/// The result of an evaluation.
#[derive(Debug, Clone)]
pub struct BaselineEval {
    /// World name.
    pub world: String,
    /// The envelope the DWA drove in.
    pub envelope: Envelope,
    /// What drove the robot ("env (rapier)" or "kinematic").
    pub driver: String,
    /// Base seed of the episode list.
    pub seed: u64,
    /// Every episode.
    pub records: Vec<EpisodeRecord>,
    /// The agents' actions the commands are binned to.
    pub actions: Vec<(f32, f32)>,
}

/// How the baseline is run in an evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalOptions {
    /// The DWA's velocity envelope.
    pub envelope: Envelope,
    /// The global search.
    pub algorithm: Algorithm,
    /// Extra clearance beyond the world's collision distance the plan keeps, m (default 0.05).
    pub clearance: f32,
    /// Base seed of the episode list (reported in the JSON).
    pub seed: u64,
}

impl EvalOptions {
    /// A* and 0.05 m clearance in `envelope`.
    pub fn new(envelope: Envelope, seed: u64) -> EvalOptions {
        EvalOptions { envelope, algorithm: Algorithm::AStar, clearance: 0.05, seed }
    }
}

/// Plans and drives every episode of `specs` through `driver`.
pub fn evaluate_with(
    driver: &mut dyn Driver,
    driver_name: &str,
    world: &World,
    specs: &[EpisodeSpec],
    opts: &EvalOptions,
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
    Ok(BaselineEval {
        world: world.name.clone(),
        envelope: opts.envelope,
        driver: driver_name.to_string(),
        seed: opts.seed,
        records,
        actions: agent_actions(),
    })
}

/// Evaluates the baseline on `world` for `specs` on the kinematic model (no rapier).
pub fn evaluate_kinematic(world: &World, specs: &[EpisodeSpec], opts: &EvalOptions) -> Result<BaselineEval> {
    let mut driver = KinematicDriver::new(world)?;
    evaluate_with(&mut driver, "kinematic", world, specs, opts)
}

impl BaselineEval {
    fn pct(&self, f: impl Fn(&EpisodeRecord) -> bool) -> f64 {
        let n = self.records.len().max(1) as f64;
        100.0 * self.records.iter().filter(|r| f(r)).count() as f64 / n
    }

    /// % of episodes with at least one collision.
    pub fn collision_pct(&self) -> f64 {
        self.pct(|r| r.any_collision())
    }

    /// % of episodes that reached the goal.
    pub fn goal_pct(&self) -> f64 {
        self.pct(|r| r.goal_reached)
    }

    /// % of episodes that ran out of steps (no goal, no terminating collision).
    pub fn timeout_pct(&self, collision_ends_episode: bool) -> f64 {
        self.pct(|r| r.timed_out(collision_ends_episode))
    }

    /// Mean steps per episode.
    pub fn avg_steps(&self) -> f64 {
        self.records.iter().map(|r| r.commands.len() as f64).sum::<f64>() / self.records.len().max(1) as f64
    }

    /// Mean driven distance, m.
    pub fn avg_path_length(&self) -> f64 {
        self.records.iter().map(|r| r.path_length() as f64).sum::<f64>() / self.records.len().max(1) as f64
    }

    /// Success weighted by path length.
    pub fn spl(&self) -> f64 {
        let sum: f64 = self
            .records
            .iter()
            .map(|r| match (r.goal_reached, r.shortest) {
                (true, Some(l)) => l as f64 / (r.path_length() as f64).max(l as f64).max(1e-9),
                _ => 0.0,
            })
            .sum();
        sum / self.records.len().max(1) as f64
    }

    /// Counts of commands per binned action, and of "other" commands.
    pub fn action_histogram(&self) -> (Vec<u64>, u64) {
        let mut counts = vec![0u64; self.actions.len()];
        let mut other = 0;
        for r in &self.records {
            for &(v, w) in &r.commands {
                match bin_command(&self.actions, v, w) {
                    Some(i) => counts[i] += 1,
                    None => other += 1,
                }
            }
        }
        (counts, other)
    }
}

/// The statement every baseline output carries.
pub const MAP_NOTE: &str = "the classical baseline is given the map (the world's full geometry): \
     that is its advantage over the mapless learned agents";

impl BaselineEval {
    /// The evaluation JSON of docs/FORMATS.md, plus the baseline's own fields
    /// (`map_given`, `note`, `envelope`, `driver`, `actions_other`, `plan_failures`).
    pub fn to_json(&self, world: &World, trajectories_csv: Option<&str>) -> serde_json::Value {
        let (counts, other) = self.action_histogram();
        let actions: Vec<serde_json::Value> = self
            .actions
            .iter()
            .zip(&counts)
            .enumerate()
            .map(|(i, (&(v, w), &c))| serde_json::json!({"index": i, "v": v, "omega": w, "count": c}))
            .collect();
        serde_json::json!({
            "agent": format!("baseline-{}", self.envelope.name()),
            "policy": "baseline",
            "checkpoint": null,
            "world": self.world,
            "episodes": self.records.len(),
            "seed": self.seed,
            "collision_pct": self.collision_pct(),
            "goal_pct": self.goal_pct(),
            "timeout_pct": self.timeout_pct(world.rules.collision_ends_episode),
            "avg_steps": self.avg_steps(),
            "avg_path_length_m": self.avg_path_length(),
            "spl": if world.goals.is_empty() { None } else { Some(self.spl()) },
            "actions": actions,
            "actions_other": other,
            "trajectories_csv": trajectories_csv,
            "map_given": true,
            "note": MAP_NOTE,
            "envelope": self.envelope.name(),
            "planner": "A* on the inflated cost grid + clarabel QP smoothing + DWA",
            "driver": self.driver,
            "plan_failures": self.records.iter().filter(|r| !r.planned).count(),
        })
    }

    /// The trajectories CSV of docs/FORMATS.md; `action` is the binned action index,
    /// `-1` for a command outside every action's bin.
    pub fn trajectories_csv(&self, world: &World) -> String {
        let mut s = String::from("episode,step,x,y,yaw,action,collided,goal_reached,goal_x,goal_y\n");
        for (e, r) in self.records.iter().enumerate() {
            let goal = r.spec.goal.and_then(|g| world.goals.get(g));
            let (gx, gy) = goal.map_or((String::new(), String::new()), |g| (g[0].to_string(), g[1].to_string()));
            for (k, p) in r.poses.iter().enumerate() {
                let (action, collided, reached) = if k == 0 {
                    (String::new(), 0, 0)
                } else {
                    let (v, w) = r.commands[k - 1];
                    let a = bin_command(&self.actions, v, w).map_or(-1, |i| i as i64);
                    let last = k == r.poses.len() - 1;
                    (a.to_string(), r.collided[k - 1] as u8, (last && r.goal_reached) as u8)
                };
                s.push_str(&format!("{e},{k},{:.4},{:.4},{:.4},{action},{collided},{reached},{gx},{gy}\n", p.x, p.y, p.yaw));
            }
        }
        s
    }

    /// Writes `eval.json` and `trajectories.csv` into `dir` (created if needed).
    pub fn write(&self, world: &World, dir: &std::path::Path) -> Result<serde_json::Value> {
        std::fs::create_dir_all(dir).map_err(|e| crate::Error::io("creating", dir, e))?;
        crate::fsutil::atomic_write(&dir.join("trajectories.csv"), self.trajectories_csv(world).as_bytes())?;
        let json = self.to_json(world, Some("trajectories.csv"));
        let text = serde_json::to_string_pretty(&json).expect("JSON of plain values");
        crate::fsutil::atomic_write(&dir.join("eval.json"), text.as_bytes())?;
        Ok(json)
    }
}
