//! N environments with independent seeds: physics in parallel (rayon), every
//! view rendered in one renderer call (one wgpu submit, or one CPU batch).

use std::time::Instant;

use rayon::prelude::*;

use super::core::EnvCore;
use super::{check, EnvConfig, ObsRef, StageTimes, StepInfo, StepOutcome};
use crate::render::{make_renderer, CameraModel, DepthRenderer};
use crate::sim::{Pose2, World};
use crate::{Error, Result};

/// A vector of environments sharing one world and one renderer.
pub struct VecEnv {
    cores: Vec<EnvCore>,
    renderer: Box<dyn DepthRenderer>,
    camera: CameraModel,
    poses: Vec<Pose2>,
    /// [N, H, W] z-depth of the last batched render, m.
    raw: Vec<f32>,
    outcomes: Vec<StepOutcome>,
    times: StageTimes,
}

impl VecEnv {
    /// `n` environments for `cfg` (n ≥ 1); each sits on start 0 until reset.
    pub fn new(cfg: &EnvConfig, n: usize) -> Result<VecEnv> {
        if n == 0 {
            return Err(Error::Argument("VecEnv needs at least one environment".into()));
        }
        let world = World::load(&cfg.world)?;
        check(cfg, &world)?;
        if cfg.randomise.camera_height_jitter_m > 0.0 {
            // One camera renders every env's view in one call.
            return Err(Error::Argument(
                "VecEnv renders every view with one camera: camera_height_jitter_m needs Env (training and evaluation use it)".into(),
            ));
        }
        let mut renderer = make_renderer(cfg.renderer)?;
        renderer.set_scene(&world.scene)?;
        let pixels = cfg.width * cfg.height;
        let cores: Vec<EnvCore> = (0..n).map(|_| EnvCore::new(cfg, world.clone())).collect();
        let blank = StepOutcome {
            reward: 0.0,
            terminated: false,
            truncated: false,
            info: StepInfo { collided: false, goal_reached: false, goal_distance: None, pose: Pose2::default(), command: (0.0, 0.0) },
        };
        Ok(VecEnv {
            poses: vec![Pose2::default(); n],
            raw: vec![0.0; n * pixels],
            outcomes: vec![blank; n],
            camera: CameraModel::turtlebot(cfg.width, cfg.height),
            cores,
            renderer,
            times: StageTimes::default(),
        })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.cores.len()
    }

    /// Always false: a `VecEnv` has at least one environment.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Resets every env, env i with `seeds[i]` (start/goal drawn as in [`Env::reset`](super::Env::reset)); one render call.
    pub fn reset_all(&mut self, seeds: &[u64]) -> Result<()> {
        if seeds.len() != self.len() {
            return Err(Error::Argument(format!("reset_all: {} seeds for {} envs", seeds.len(), self.len())));
        }
        for (c, &s) in self.cores.iter_mut().zip(seeds) {
            let (pose, goal) = c.draw(s);
            c.begin_reset(pose, goal, s);
        }
        self.render_all()?;
        let p = self.camera.pixels();
        for (c, raw) in self.cores.iter_mut().zip(self.raw.chunks_mut(p)) {
            c.finish_reset(raw);
        }
        Ok(())
    }

    /// For a procedural world: every env switches to layout `seed` (they share one renderer,
    /// hence one scene); nothing happens for a fixed world or the current layout.
    pub fn use_layout(&mut self, seed: u64) -> Result<()> {
        let Some(l) = &self.cores[0].world.procedural else { return Ok(()) };
        if l.seed == seed {
            return Ok(());
        }
        let world = l.spec.layout(seed)?;
        self.renderer.set_scene(&world.scene)?;
        for c in &mut self.cores {
            c.set_world(world.clone());
        }
        Ok(())
    }

    /// Resets env `i` alone with `seed` (renders its one view).
    pub fn reset(&mut self, i: usize, seed: u64) -> Result<()> {
        let c = self.cores.get_mut(i).ok_or_else(|| Error::Argument(format!("reset: env {i} out of range")))?;
        let (pose, goal) = c.draw(seed);
        self.reset_at(i, pose, goal, seed)
    }

    /// Resets env `i` to start `start` and goal `goal` (fixed episode lists).
    pub fn reset_to(&mut self, i: usize, start: usize, goal: Option<usize>, seed: u64) -> Result<()> {
        let c = self.cores.get_mut(i).ok_or_else(|| Error::Argument(format!("reset_to: env {i} out of range")))?;
        if start >= c.world.starts.len() || goal.is_some_and(|g| g >= c.world.goals.len()) {
            return Err(Error::Argument(format!("reset_to: start {start} / goal {goal:?} out of range for world `{}`", c.world.name)));
        }
        let pose = c.world.starts[start];
        self.reset_at(i, pose, goal, seed)
    }

    /// Resets env `i` to `pose` with goal `goal`.
    pub fn reset_at(&mut self, i: usize, pose: Pose2, goal: Option<usize>, seed: u64) -> Result<()> {
        let p = self.camera.pixels();
        let c = self.cores.get_mut(i).ok_or_else(|| Error::Argument(format!("reset_at: env {i} out of range")))?;
        c.begin_reset(pose, goal, seed);
        let raw = &mut self.raw[i * p..(i + 1) * p];
        self.renderer.render(&self.camera, &[c.pose()], raw)?;
        c.finish_reset(raw);
        Ok(())
    }

    /// Steps env i with discrete action `actions[i]`; returns one outcome per env.
    /// Envs whose episode ended keep stepping until the caller resets them.
    pub fn step(&mut self, actions: &[usize]) -> Result<&[StepOutcome]> {
        if actions.len() != self.len() {
            return Err(Error::Argument(format!("VecEnv::step: {} actions for {} envs", actions.len(), self.len())));
        }
        let n_actions = self.cores[0].cfg.actions.len();
        if let Some(a) = actions.iter().find(|&&a| a >= n_actions) {
            return Err(Error::Argument(format!("action {a} out of range (0..{n_actions})")));
        }
        let t0 = Instant::now();
        self.cores.par_iter_mut().zip(actions.par_iter()).zip(self.outcomes.par_iter_mut()).for_each(|((c, &a), o)| {
            let (v, w) = c.cfg.actions[a];
            *o = c.begin_step(v, w);
        });
        self.finish_step(t0)
    }

    /// Steps env i with the continuous command `commands[i]` = (v m/s, ω rad/s).
    pub fn step_velocity(&mut self, commands: &[(f32, f32)]) -> Result<&[StepOutcome]> {
        if commands.len() != self.len() {
            return Err(Error::Argument(format!("VecEnv::step_velocity: {} commands for {} envs", commands.len(), self.len())));
        }
        let t0 = Instant::now();
        self.cores.par_iter_mut().zip(commands.par_iter()).zip(self.outcomes.par_iter_mut()).for_each(|((c, &(v, w)), o)| {
            *o = c.begin_step(v, w);
        });
        self.finish_step(t0)
    }

    fn finish_step(&mut self, t0: Instant) -> Result<&[StepOutcome]> {
        let t1 = Instant::now();
        self.render_all()?;
        let t2 = Instant::now();
        let p = self.camera.pixels();
        self.cores.par_iter_mut().zip(self.raw.par_chunks_mut(p)).for_each(|(c, raw)| c.push_frame(raw));
        let t3 = Instant::now();
        // Stage times: physics and laser summed over envs as CPU time, scaled to
        // wall time of the parallel section so that the split adds up.
        let (mut phys, mut laser) = (std::time::Duration::ZERO, std::time::Duration::ZERO);
        for c in &mut self.cores {
            self.times.rapier_steps += c.times.rapier_steps;
            phys += c.times.physics;
            laser += c.times.laser;
            c.times = StageTimes::default();
        }
        let par = t1 - t0;
        let sum = (phys + laser).as_secs_f64().max(1e-12);
        self.times.physics += par.mul_f64(phys.as_secs_f64() / sum);
        self.times.laser += par.mul_f64(laser.as_secs_f64() / sum);
        self.times.render += t2 - t1;
        self.times.total += t3 - t0;
        self.times.steps += self.len() as u64;
        Ok(&self.outcomes)
    }

    fn render_all(&mut self) -> Result<()> {
        for (p, c) in self.poses.iter_mut().zip(&self.cores) {
            *p = c.pose();
        }
        self.renderer.render(&self.camera, &self.poses, &mut self.raw)
    }

    /// The observation of env `i`.
    pub fn observation(&self, i: usize) -> ObsRef<'_> {
        let c = &self.cores[i];
        ObsRef { frames: &c.frames, goal: c.goal_features(), sectors: &c.sectors, odometry: c.odometry() }
    }
    /// The newest normalised frame `[H, W]` of env `i`.
    pub fn newest_frame(&self, i: usize) -> &[f32] {
        self.cores[i].newest_frame()
    }
    /// The pose of env `i`.
    pub fn pose(&self, i: usize) -> Pose2 {
        self.cores[i].pose()
    }
    /// The laser scan of env `i`.
    pub fn laser(&self, i: usize) -> &[f32] {
        self.cores[i].laser()
    }
    /// Steps taken in env `i`'s episode.
    pub fn steps(&self, i: usize) -> usize {
        self.cores[i].steps
    }
    /// The shared world.
    pub fn world(&self) -> &World {
        &self.cores[0].world
    }
    /// The renderer's name.
    pub fn renderer_name(&self) -> String {
        self.renderer.name()
    }
    /// Per-stage wall-time split since creation or the last [`VecEnv::reset_times`].
    pub fn times(&self) -> StageTimes {
        self.times
    }
    /// Zeroes the timers.
    pub fn reset_times(&mut self) {
        self.times = StageTimes::default();
    }
}
