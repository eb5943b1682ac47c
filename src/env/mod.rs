//! The RL environment: world + robot + depth camera + task + reward.
//!
//! [`Env`] is one environment with its own renderer; [`VecEnv`] runs N of them
//! with independent seeds, physics in parallel and every view rendered in one
//! renderer call. An observation is the `[stack, H, W]` depth stack (channel 0
//! the oldest frame, normalised to [0, 1]) plus, for goal-seeking rewards, the
//! goal's polar features `(d / world diagonal, θ / π)` and, when the config asks for them,
//! the laser's range sectors ([`range_sectors`]).
//!
//! Stepping does not allocate: frames live in the env and a [`Step`] borrows them.
//!
//! ```
//! use navrl::env::{Env, EnvConfig, RewardKind};
//! use navrl::render::RendererKind;
//! let mut cfg = EnvConfig::new("obstacles", RewardKind::Simple);
//! cfg.renderer = RendererKind::Cpu;
//! let mut env = Env::new(&cfg).unwrap();
//! let obs = env.reset(7).unwrap();
//! assert_eq!(obs.frames.len(), 4 * 64 * 80);
//! let step = env.step(2).unwrap(); // v = 0.2 m/s, ω = 0
//! assert!(step.reward == 0.1 || step.info.collided);
//! ```

mod collision;
mod config;
mod core;
mod features;
mod reward;
mod vec;

use std::time::{Duration, Instant};

pub use self::core::range_sectors;
pub use collision::{collision_point, CollisionPoint};
pub use config::{default_actions, mirror_actions, EnvConfig, Randomisation, RawEnvConfig, StartSampling};
pub use features::{FeatureLayout, GOAL_FEATURES};
pub use reward::{reward, terminates, RewardKind, RewardParams, StepEvent, COLLISION_REWARD, GOAL_REWARD, SIMPLE_STEP_REWARD};
pub use vec::VecEnv;

use self::core::EnvCore;
use crate::render::{make_renderer, CameraModel, DepthRenderer};
use crate::sim::{Pose2, World};
use crate::{Error, Result};

/// An owned observation (returned by resets).
#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// `[stack, H, W]` normalised depth, channel 0 the oldest frame.
    pub frames: Vec<f32>,
    /// Goal features (d / diagonal, θ / π) for goal-seeking rewards, else `None`.
    pub goal: Option<[f32; 2]>,
    /// The laser's range sectors in [0, `range_sectors_scale`] (empty unless the config's
    /// `range_sectors` > 0).
    pub sectors: Vec<f32>,
    /// The wheels' (v, ω), each over [`EnvConfig::odometry_norm`] and times `odometry_scale`
    /// (the network sees them only with `odometry = true`).
    pub odometry: [f32; 2],
}

impl Observation {
    /// A borrowed view.
    pub fn as_ref(&self) -> ObsRef<'_> {
        ObsRef { frames: &self.frames, goal: self.goal, sectors: &self.sectors, odometry: self.odometry }
    }
}

/// A borrowed observation (returned by steps, so that stepping allocates nothing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObsRef<'a> {
    /// `[stack, H, W]` normalised depth, channel 0 the oldest frame.
    pub frames: &'a [f32],
    /// Goal features (d / diagonal, θ / π), or `None`.
    pub goal: Option<[f32; 2]>,
    /// The laser's range sectors in [0, `range_sectors_scale`] (empty unless the config's
    /// `range_sectors` > 0).
    pub sectors: &'a [f32],
    /// The wheels' (v, ω), normalised as [`Observation::odometry`].
    pub odometry: [f32; 2],
}

impl ObsRef<'_> {
    /// An owned copy.
    pub fn to_owned(&self) -> Observation {
        Observation { frames: self.frames.to_vec(), goal: self.goal, sectors: self.sectors.to_vec(), odometry: self.odometry }
    }
}

/// What happened in a step besides the reward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// Minimum laser range < the world's collision distance.
    pub collided: bool,
    /// Robot centre within the goal radius.
    pub goal_reached: bool,
    /// Distance to the goal after the step, m (`None` without a goal).
    pub goal_distance: Option<f32>,
    /// Pose after the step.
    pub pose: Pose2,
    /// The commanded (v m/s, ω rad/s).
    pub command: (f32, f32),
}

/// A step's result without the observation (what [`VecEnv::step`] returns per env).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// Reward of the step.
    pub reward: f32,
    /// The episode ended in a terminal state (collision with termination on, or goal reached).
    pub terminated: bool,
    /// The step limit was reached without termination: bootstrap through it.
    pub truncated: bool,
    /// Details.
    pub info: StepInfo,
}

/// A step's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step<'a> {
    /// The observation after the step.
    pub obs: ObsRef<'a>,
    /// Reward of the step.
    pub reward: f32,
    /// Terminal state reached.
    pub terminated: bool,
    /// Step limit reached (never together with `terminated`).
    pub truncated: bool,
    /// Details.
    pub info: StepInfo,
}

/// Accumulated wall time per stage since the last [`StageTimes`] reset.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageTimes {
    /// rapier stepping and velocity smoothing.
    pub physics: Duration,
    /// Depth rendering (for a [`VecEnv`], the batched call).
    pub render: Duration,
    /// The 360-beam laser.
    pub laser: Duration,
    /// Everything in `step` (all stages included).
    pub total: Duration,
    /// Env steps counted.
    pub steps: u64,
    /// Of those, steps where rapier ran (an obstacle within reach); the rest took the free-space fast path.
    pub rapier_steps: u64,
}

impl StageTimes {
    /// Time not in physics, render or laser: reward, frame stack, normalisation, bookkeeping.
    pub fn other(&self) -> Duration {
        self.total.saturating_sub(self.physics + self.render + self.laser)
    }
}

/// One environment with its own depth renderer.
pub struct Env {
    core: EnvCore,
    renderer: Box<dyn DepthRenderer>,
    camera: CameraModel,
    /// The camera's mount height without randomisation, m.
    base_mount_height: f32,
    raw: Vec<f32>,
}

impl Env {
    /// Loads the world, builds the physics and the renderer. The robot sits on
    /// start 0 until the first reset.
    pub fn new(cfg: &EnvConfig) -> Result<Env> {
        let world = World::load(&cfg.world)?;
        Env::with_world(cfg, world)
    }

    /// Like [`Env::new`] with an already loaded world (`cfg.world` is ignored).
    pub fn with_world(cfg: &EnvConfig, world: World) -> Result<Env> {
        check(cfg, &world)?;
        let mut renderer = make_renderer(cfg.renderer)?;
        renderer.set_scene(&world.scene)?;
        let camera = CameraModel::turtlebot(cfg.width, cfg.height);
        let base_mount_height = camera.mount_height;
        Ok(Env { core: EnvCore::new(cfg, world), renderer, camera, base_mount_height, raw: vec![0.0; cfg.width * cfg.height] })
    }

    /// Starts an episode from a start (and goal) drawn uniformly from the world's lists with
    /// `seed`, or, with `start_sampling = "free"`, from a free pose of the arena.
    pub fn reset(&mut self, seed: u64) -> Result<Observation> {
        let (pose, goal) = self.core.draw(seed);
        self.reset_at(pose, goal, seed)
    }

    /// Starts an episode from start index `start` and goal index `goal`
    /// (fixed episode lists, as in evaluation); `seed` drives the depth noise.
    pub fn reset_to(&mut self, start: usize, goal: Option<usize>, seed: u64) -> Result<Observation> {
        if start >= self.core.world.starts.len() || goal.is_some_and(|g| g >= self.core.world.goals.len()) {
            return Err(Error::Argument(format!(
                "reset_to: start {start} / goal {goal:?} out of range for world `{}` ({} starts, {} goals)",
                self.core.world.name,
                self.core.world.starts.len(),
                self.core.world.goals.len()
            )));
        }
        let pose = self.core.world.starts[start];
        self.reset_at(pose, goal, seed)
    }

    /// Starts an episode at `pose` (a listed start moved by the evaluation jitter,
    /// [`crate::sim::StartJitter`]) with goal index `goal`; `seed` drives the depth noise.
    pub fn reset_at(&mut self, pose: Pose2, goal: Option<usize>, seed: u64) -> Result<Observation> {
        if goal.is_some_and(|g| g >= self.core.world.goals.len()) || !(pose.x.is_finite() && pose.y.is_finite() && pose.yaw.is_finite()) {
            return Err(Error::Argument(format!("reset_at: pose {pose:?} / goal {goal:?} invalid for world `{}`", self.core.world.name)));
        }
        self.core.begin_reset(pose, goal, seed);
        self.camera.mount_height = self.base_mount_height + self.core.camera_height_offset();
        self.renderer.render(&self.camera, &[self.core.pose()], &mut self.raw)?;
        self.core.finish_reset(&mut self.raw);
        Ok(Observation {
            frames: self.core.frames.clone(),
            goal: self.core.goal_features(),
            sectors: self.core.sectors.clone(),
            odometry: self.core.odometry(),
        })
    }

    /// For a procedural world: switches to layout `seed` before the next reset (nothing
    /// happens if it is the current layout, or the world is fixed).
    pub fn use_layout(&mut self, seed: u64) -> Result<()> {
        let Some(l) = &self.core.world.procedural else { return Ok(()) };
        if l.seed == seed {
            return Ok(());
        }
        let world = l.spec.layout(seed)?;
        self.renderer.set_scene(&world.scene)?;
        self.core.set_world(world);
        Ok(())
    }

    /// One control step with discrete action `action` (index into the config's actions).
    pub fn step(&mut self, action: usize) -> Result<Step<'_>> {
        let Some(&(v, w)) = self.core.cfg.actions.get(action) else {
            return Err(Error::Argument(format!("action {action} out of range (0..{})", self.core.cfg.actions.len())));
        };
        self.step_velocity(v, w)
    }

    /// One control step with a continuous command (v m/s, ω rad/s), e.g. from the DWA baseline.
    pub fn step_velocity(&mut self, v: f32, omega: f32) -> Result<Step<'_>> {
        let t0 = Instant::now();
        let out = self.core.begin_step(v, omega);
        let t1 = Instant::now();
        self.renderer.render(&self.camera, &[out.info.pose], &mut self.raw)?;
        self.core.add_render_time(t1.elapsed());
        self.core.push_frame(&mut self.raw);
        self.core.times.total += t0.elapsed();
        Ok(Step {
            obs: ObsRef {
                frames: &self.core.frames,
                goal: self.core.goal_features(),
                sectors: &self.core.sectors,
                odometry: self.core.odometry(),
            },
            reward: out.reward,
            terminated: out.terminated,
            truncated: out.truncated,
            info: out.info,
        })
    }

    /// The current observation.
    pub fn observation(&self) -> ObsRef<'_> {
        ObsRef { frames: &self.core.frames, goal: self.core.goal_features(), sectors: &self.core.sectors, odometry: self.core.odometry() }
    }
    /// The world.
    pub fn world(&self) -> &World {
        &self.core.world
    }
    /// The config.
    pub fn config(&self) -> &EnvConfig {
        &self.core.cfg
    }
    /// The robot's pose.
    pub fn pose(&self) -> Pose2 {
        self.core.pose()
    }
    /// The velocity smoother's state (v m/s, ω rad/s): what the wheels drive now.
    pub fn drive(&self) -> (f32, f32) {
        self.core.drive()
    }
    /// The goal position of this episode, m.
    pub fn goal(&self) -> Option<[f32; 2]> {
        self.core.goal
    }
    /// Steps taken in this episode.
    pub fn steps(&self) -> usize {
        self.core.steps
    }
    /// The last laser scan, m (360 beams, beam 0 ahead, counter-clockwise).
    pub fn laser(&self) -> &[f32] {
        self.core.laser()
    }
    /// The newest normalised frame `[H, W]` (for the u8 frame store).
    pub fn newest_frame(&self) -> &[f32] {
        self.core.newest_frame()
    }
    /// The depth camera (its `hfov` / 2 is the half-FOV of [`collision_point`]).
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }
    /// The nearest laser beam of the last scan and whether the camera sees its bearing.
    pub fn nearest_obstacle(&self) -> CollisionPoint {
        collision_point(self.laser(), 0.5 * self.camera.hfov)
    }
    /// The renderer's name (says what `auto` picked).
    pub fn renderer_name(&self) -> String {
        self.renderer.name()
    }
    /// Per-stage timers since creation or the last [`Env::reset_times`].
    pub fn times(&self) -> StageTimes {
        self.core.times
    }
    /// Zeroes the per-stage timers.
    pub fn reset_times(&mut self) {
        self.core.times = StageTimes::default();
    }
}

/// Checks a config against its world.
fn check(cfg: &EnvConfig, world: &World) -> Result<()> {
    if cfg.actions.is_empty() {
        return Err(Error::Argument("env config: the action list is empty".into()));
    }
    if cfg.frame_stack == 0 {
        return Err(Error::Argument("env config: frame_stack must be at least 1".into()));
    }
    if cfg.reward.needs_goal() && world.goals.is_empty() {
        return Err(Error::Argument(format!("reward `{}` needs a world with goals; world `{}` has none", cfg.reward.name(), world.name)));
    }
    Ok(())
}
