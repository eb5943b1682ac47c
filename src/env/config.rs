//! The `[env]` table of an agent config: raw serde struct, then the resolved [`EnvConfig`].

use std::f32::consts::PI;
use std::path::Path;

use serde::Deserialize;

use super::features::FeatureLayout;
use super::reward::RewardKind;
use crate::render::{DepthEncoding, DepthProfile, RendererKind};
use crate::sim::robot::{MAX_ANGULAR_SPEED, MAX_LINEAR_SPEED};
use crate::sim::{PhysicsConfig, World};
use crate::tomlfile::invalid;
use crate::Result;

/// The `[env]` table as written; every key optional except `world` and `reward`.
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RawEnvConfig {
    /// World name or path.
    pub world: Option<String>,
    /// Reward function name.
    pub reward: Option<RewardKind>,
    /// Depth image width, pixels (80).
    pub width: Option<usize>,
    /// Depth image height, pixels (64).
    pub height: Option<usize>,
    /// `auto`, `wgpu` or `cpu` (auto).
    pub renderer: Option<RendererKind>,
    /// `gazebo` or `xtion` (gazebo).
    pub depth_profile: Option<DepthProfile>,
    /// Seeded axial depth noise (false).
    pub depth_noise: Option<bool>,
    /// Far clip and divisor of the depth input, m (the profile's: 8 for gazebo, 3.5 for xtion).
    pub depth_far_m: Option<f32>,
    /// Beyond the far clip and no return read 1 (far) instead of 0 (false: the paper's camera).
    pub no_return_far: Option<bool>,
    /// Frames per observation (4).
    pub frame_stack: Option<usize>,
    /// Discrete actions as [v m/s, ω rad/s] (the paper's ten).
    pub actions: Option<Vec<[f32; 2]>>,
    /// c of eqs. 3–4 (0.3).
    pub turn_penalty: Option<f32>,
    /// Reward of a collision step (−10, the paper's, all four rewards).
    pub collision_reward: Option<f32>,
    /// navrl's proximity cost per step at contact, falling linearly to 0 at the margin (0: off).
    pub proximity_penalty: Option<f32>,
    /// The proximity cost's margin, m (0.5).
    pub proximity_margin_m: Option<f32>,
    /// Physics steps per 0.2 s control step (10).
    pub substeps: Option<usize>,
    /// Rapier solver iterations per physics step (1).
    pub solver_iterations: Option<usize>,
    /// Width of the laser arc, centred ahead, whose minimum range defines a collision, ° (360).
    pub collision_arc_deg: Option<f32>,
    /// Where training episodes start: `listed` (the world's start list, the paper's) or `free`.
    pub start_sampling: Option<StartSampling>,
    /// With `free` starts: clearance beyond robot radius + collision distance, m (0.15).
    pub start_clearance_m: Option<f32>,
    /// Domain randomisation: fraction of depth pixels dropped (no return) per frame (0).
    pub depth_dropout: Option<f32>,
    /// Domain randomisation: probability that a pixel at a depth edge reads no return (0).
    pub depth_edge_holes: Option<f32>,
    /// Domain randomisation: per-episode camera height offset, uniform in ±this, m (0).
    pub camera_height_jitter_m: Option<f32>,
    /// Domain randomisation: per-episode camera pitch, uniform in ±this, ° (0).
    pub camera_pitch_jitter_deg: Option<f32>,
    /// Domain randomisation: per-episode control delay, uniform in 0..=this, steps (0).
    pub control_delay_max: Option<usize>,
    /// Domain randomisation: per-episode scales of v and ω, each uniform in 1 ± this (0).
    pub velocity_noise: Option<f32>,
    /// Laser sectors given to the network beside the depth (0: none, the paper's depth-only input).
    pub range_sectors: Option<usize>,
    /// Range at which a sector's feature saturates at 1, m (1.0).
    pub range_sectors_far_m: Option<f32>,
    /// Factor on every sector's reading (1.0).
    pub range_sectors_scale: Option<f32>,
    /// The robot's own velocities as network inputs after the sectors (false).
    pub odometry: Option<bool>,
    /// Factor on both odometry features (1.0).
    pub odometry_scale: Option<f32>,
}

/// Where [`Env::reset`](super::Env::reset) puts the robot (evaluation always plays its fixed list).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum StartSampling {
    /// A start drawn uniformly from the world's list (the paper's protocol).
    #[default]
    Listed,
    /// A pose drawn uniformly from the arena's free space with a random heading
    /// ([`World::sample_free_pose`]): the agent sees the whole room, not 15 routes through it.
    Free,
}

impl StartSampling {
    /// The config's spelling.
    pub fn name(self) -> &'static str {
        match self {
            StartSampling::Listed => "listed",
            StartSampling::Free => "free",
        }
    }
}

/// Everything an [`Env`](super::Env) needs, with defaults filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvConfig {
    /// World name or path (see [`World::load`]).
    pub world: String,
    /// Reward function.
    pub reward: RewardKind,
    /// Depth image width, pixels (default 80).
    pub width: usize,
    /// Depth image height, pixels (default 64).
    pub height: usize,
    /// Which depth renderer (default `auto`: wgpu if an adapter exists, else cpu).
    pub renderer: RendererKind,
    /// Depth range profile (default `gazebo`: 0.05–8 m).
    pub depth_profile: DepthProfile,
    /// Add seeded axial noise to the depth (default false).
    pub depth_noise: bool,
    /// Far clip of the network's depth input, m (default: the profile's far).
    pub depth_far_m: f32,
    /// No return and beyond-far read 1 instead of 0 (default false, as the paper's camera).
    pub no_return_far: bool,
    /// Frames per observation (default 4).
    pub frame_stack: usize,
    /// Discrete actions (v m/s, ω rad/s); default the paper's 2 × 5 product.
    pub actions: Vec<(f32, f32)>,
    /// c of eqs. 3–4 (default 0.3).
    pub turn_penalty: f32,
    /// Reward of a collision step (default −10: the paper's, in all four reward functions).
    pub collision_reward: f32,
    /// navrl's proximity cost: a step that does not collide loses
    /// `proximity_penalty · max(0, margin − nearest range) / margin`, the nearest range over the
    /// collision arc (default 0: off, the paper's reward).
    pub proximity_penalty: f32,
    /// The proximity cost's margin, m (default 0.5).
    pub proximity_margin_m: f32,
    /// Physics substeps and solver iterations (default 10 and 1).
    pub physics: PhysicsConfig,
    /// Laser beams within ±arc/2 of straight ahead define a collision, ° (default 360: the
    /// whole ring, as the paper's openai_ros Turtlebot2; e.g. 180 for a Kobuki's front bumpers).
    pub collision_arc_deg: f32,
    /// Where training episodes start (default `listed`, the paper's).
    pub start_sampling: StartSampling,
    /// With `free` starts, the clearance a start keeps beyond robot radius + collision
    /// distance, m (default 0.15: room to turn away before the collision distance).
    pub start_clearance_m: f32,
    /// Domain randomisation (all off by default, and in the paper's configs).
    pub randomise: Randomisation,
    /// The 360° laser's minimum range in this many equal sectors, as network inputs after the
    /// goal features (default 0: depth images only, the paper's input). Sector k is centred on
    /// bearing k·360/`range_sectors` °, counter-clockwise from straight ahead.
    pub range_sectors: usize,
    /// A sector reads min(range, this) / this, m (default 1.0).
    pub range_sectors_far_m: f32,
    /// A sector's reading is multiplied by this (default 1.0): a larger input weighs the sectors
    /// more beside the 1 536 convolutional features from the first update on.
    pub range_sectors_scale: f32,
    /// navrl's option, not the paper's: the wheels' velocities (v, ω) after the acceleration
    /// limits, as two network inputs after the sectors, each over the action set's largest |v|
    /// and |ω| (default false: the paper's input). The commanded action reaches the wheels over
    /// up to 3 control steps, so without them the velocity is state the depth stack must infer.
    pub odometry: bool,
    /// Both odometry features are multiplied by this (default 1.0), as `range_sectors_scale`.
    pub odometry_scale: f32,
}

/// Domain randomisation of the sensor and the actuation, drawn from each episode's seed
/// (docs/CONFIG.md). All zero: the env is exactly the unrandomised one, bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Randomisation {
    /// Fraction of depth pixels that read no return, drawn anew every frame.
    pub depth_dropout: f32,
    /// Probability that a pixel on a depth edge (a step of more than 0.1 m to a neighbour)
    /// reads no return, as structured-light cameras lose edges.
    pub depth_edge_holes: f32,
    /// The camera's mount height moves by a uniform offset in ±this per episode, m.
    pub camera_height_jitter_m: f32,
    /// The camera pitches by a uniform angle in ±this per episode, °: the image moves by
    /// `round(f·tan δ)` rows (f: the focal length in pixels), the edge row repeated into the gap.
    pub camera_pitch_jitter_deg: f32,
    /// Each episode delays the commands by a number of control steps uniform in 0..=this.
    pub control_delay_max: usize,
    /// Each episode scales the executed v and ω by factors uniform in 1 ± this.
    pub velocity_noise: f32,
}

impl Randomisation {
    /// Whether anything is randomised.
    pub fn any(&self) -> bool {
        *self != Randomisation::default()
    }
}

/// The paper's actions: v ∈ {0.2, 0.4} m/s × ω ∈ {π/6, π/12, 0, −π/12, −π/6} rad/s, v-major.
pub fn default_actions() -> Vec<(f32, f32)> {
    let omegas = [PI / 6.0, PI / 12.0, 0.0, -PI / 12.0, -PI / 6.0];
    [0.2f32, 0.4].iter().flat_map(|&v| omegas.iter().map(move |&w| (v, w))).collect()
}

/// For each action (v, ω), the index of (v, −ω); an error naming the first action without one.
pub fn mirror_actions(actions: &[(f32, f32)]) -> crate::Result<Vec<usize>> {
    actions
        .iter()
        .enumerate()
        .map(|(i, &(v, w))| {
            actions.iter().position(|&(v2, w2)| v2 == v && w2 == -w).ok_or_else(|| {
                crate::Error::Argument(format!("action {i} (v = {v}, ω = {w}) has no mirror image (v = {v}, ω = {}) in the action set", -w))
            })
        })
        .collect()
}

impl EnvConfig {
    /// Defaults for `world` and `reward` (CPU renderer left at `auto`).
    pub fn new(world: &str, reward: RewardKind) -> EnvConfig {
        EnvConfig {
            world: world.to_string(),
            reward,
            width: 80,
            height: 64,
            renderer: RendererKind::Auto,
            depth_profile: DepthProfile::Gazebo,
            depth_noise: false,
            depth_far_m: DepthProfile::Gazebo.far(),
            no_return_far: false,
            frame_stack: 4,
            actions: default_actions(),
            turn_penalty: 0.3,
            collision_reward: super::reward::COLLISION_REWARD,
            proximity_penalty: 0.0,
            proximity_margin_m: 0.5,
            physics: PhysicsConfig::default(),
            collision_arc_deg: 360.0,
            start_sampling: StartSampling::Listed,
            start_clearance_m: 0.15,
            randomise: Randomisation::default(),
            range_sectors: 0,
            range_sectors_far_m: 1.0,
            range_sectors_scale: 1.0,
            odometry: false,
            odometry_scale: 1.0,
        }
    }

    /// The agent network's vector input: the goal's features for the goal-seeking rewards, then
    /// the range sectors.
    pub fn feature_layout(&self) -> FeatureLayout {
        FeatureLayout { goal: self.reward.needs_goal(), sectors: self.range_sectors, odometry: self.odometry }
    }

    /// Goal features the agent's network takes: 2 (d, θ) for the goal-seeking rewards, else 0.
    pub fn goal_features(&self) -> usize {
        self.feature_layout().goal_len()
    }

    /// Non-image inputs of the agent's network: the goal features, then the range sectors.
    pub fn vector_features(&self) -> usize {
        self.feature_layout().len()
    }

    /// How far a `free` start keeps from every solid in `world`, m.
    pub fn free_start_need(&self, world: &World) -> f32 {
        crate::sim::robot::ROBOT_RADIUS + world.rules.collision_distance + self.start_clearance_m
    }

    /// How frames are encoded for the network.
    pub fn depth_encoding(&self) -> DepthEncoding {
        DepthEncoding { near: self.depth_profile.near(), far: self.depth_far_m, no_return_far: self.no_return_far }
    }

    /// The constants the reward functions take.
    pub fn reward_params(&self) -> super::reward::RewardParams {
        super::reward::RewardParams {
            turn_penalty: self.turn_penalty,
            v_max: self.v_max(),
            collision: self.collision_reward,
            proximity_penalty: self.proximity_penalty,
            proximity_margin_m: self.proximity_margin_m,
        }
    }

    /// What the odometry features divide (v, ω) by: the action set's largest |v| and |ω|, or
    /// the robot's limits where every action has 0.
    pub fn odometry_norm(&self) -> (f32, f32) {
        let (v, w) = self.actions.iter().fold((0.0f32, 0.0f32), |(v, w), a| (v.max(a.0.abs()), w.max(a.1.abs())));
        let or = |x: f32, limit: f32| if x > 0.0 { x } else { limit };
        (or(v, crate::sim::robot::MAX_LINEAR_SPEED), or(w, crate::sim::robot::MAX_ANGULAR_SPEED))
    }

    /// v_max of eq. 3: the largest action speed, m/s.
    pub fn v_max(&self) -> f32 {
        self.actions.iter().map(|a| a.0).fold(0.0, f32::max)
    }

    /// Resolves the `[env]` table `raw` of the file `path` (text `text`),
    /// whose table name is `table` (e.g. `"env"`), checking every value;
    /// the world is loaded once to check that it exists and suits the reward.
    pub fn resolve(raw: RawEnvConfig, path: &Path, text: &str, table: &str) -> Result<EnvConfig> {
        let key = |k: &str| format!("{table}.{k}");
        let err = |k: &str, m: String| invalid(path, text, &key(k), m);
        let world = raw.world.ok_or_else(|| err("world", "is required (a world name such as \"obstacles\" or a path)".into()))?;
        let reward = raw.reward.ok_or_else(|| err("reward", "is required: simple, behaviour, negative or positive".into()))?;
        let mut cfg = EnvConfig::new(&world, reward);
        let w = World::load(&world).map_err(|e| err("world", format!("{e}")))?;
        if w.procedural.as_ref().is_some_and(|l| l.spec.split == crate::sim::procedural::Split::Test) {
            return Err(err(
                "world",
                format!(
                    "`{}` is a test suite (split = \"test\"): evaluation only, never trained on; train on its training distribution",
                    w.name
                ),
            ));
        }
        if reward.needs_goal() && w.goals.is_empty() {
            return Err(err("reward", format!("`{}` needs a world with goals; world `{}` has none", reward.name(), w.name)));
        }
        cfg.width = raw.width.unwrap_or(cfg.width);
        cfg.height = raw.height.unwrap_or(cfg.height);
        for (k, v) in [("width", cfg.width), ("height", cfg.height)] {
            if !(8..=4096).contains(&v) {
                return Err(err(k, format!("must lie in 8..=4096 pixels, got {v}")));
            }
        }
        cfg.renderer = raw.renderer.unwrap_or(cfg.renderer);
        cfg.depth_profile = raw.depth_profile.unwrap_or(cfg.depth_profile);
        cfg.depth_noise = raw.depth_noise.unwrap_or(cfg.depth_noise);
        cfg.depth_far_m = raw.depth_far_m.unwrap_or(cfg.depth_profile.far());
        if !(cfg.depth_far_m.is_finite() && cfg.depth_far_m > cfg.depth_profile.near() && cfg.depth_far_m <= 100.0) {
            return Err(err(
                "depth_far_m",
                format!("must lie in ({}, 100] m for the {} profile, got {}", cfg.depth_profile.near(), cfg.depth_profile, cfg.depth_far_m),
            ));
        }
        cfg.no_return_far = raw.no_return_far.unwrap_or(cfg.no_return_far);
        cfg.frame_stack = raw.frame_stack.unwrap_or(cfg.frame_stack);
        if !(1..=16).contains(&cfg.frame_stack) {
            return Err(err("frame_stack", format!("must lie in 1..=16, got {}", cfg.frame_stack)));
        }
        if let Some(actions) = raw.actions {
            if actions.is_empty() {
                return Err(err("actions", "must list at least one [v m/s, ω rad/s]".into()));
            }
            for (i, a) in actions.iter().enumerate() {
                if !(a[0].is_finite() && a[1].is_finite() && a[0].abs() <= MAX_LINEAR_SPEED && a[1].abs() <= MAX_ANGULAR_SPEED) {
                    return Err(err(
                        "actions",
                        format!("action {i} = {a:?} is outside the robot's limits |v| <= {MAX_LINEAR_SPEED} m/s, |ω| <= {MAX_ANGULAR_SPEED} rad/s"),
                    ));
                }
            }
            cfg.actions = actions.iter().map(|a| (a[0], a[1])).collect();
        }
        cfg.turn_penalty = raw.turn_penalty.unwrap_or(cfg.turn_penalty);
        if !(cfg.turn_penalty.is_finite() && cfg.turn_penalty >= 0.0) {
            return Err(err("turn_penalty", format!("must be >= 0, got {}", cfg.turn_penalty)));
        }
        cfg.collision_reward = raw.collision_reward.unwrap_or(cfg.collision_reward);
        // A collision must cost something, and no more than the f32 replay and the losses handle.
        if !(cfg.collision_reward.is_finite() && (-1000.0..0.0).contains(&cfg.collision_reward)) {
            return Err(err("collision_reward", format!("must lie in [-1000, 0), got {}", cfg.collision_reward)));
        }
        cfg.proximity_penalty = raw.proximity_penalty.unwrap_or(cfg.proximity_penalty);
        if !(cfg.proximity_penalty.is_finite() && (0.0..=10.0).contains(&cfg.proximity_penalty)) {
            return Err(err("proximity_penalty", format!("must lie in [0, 10] per step, got {}", cfg.proximity_penalty)));
        }
        cfg.proximity_margin_m = raw.proximity_margin_m.unwrap_or(cfg.proximity_margin_m);
        if !(cfg.proximity_margin_m.is_finite() && cfg.proximity_margin_m > 0.0 && cfg.proximity_margin_m <= 5.0) {
            return Err(err("proximity_margin_m", format!("must lie in (0, 5] m, got {}", cfg.proximity_margin_m)));
        }
        cfg.physics.substeps = raw.substeps.unwrap_or(cfg.physics.substeps);
        if !(10..=1000).contains(&cfg.physics.substeps) {
            return Err(err("substeps", format!("must lie in 10..=1000 (physics dt <= 0.02 s), got {}", cfg.physics.substeps)));
        }
        cfg.physics.solver_iterations = raw.solver_iterations.unwrap_or(cfg.physics.solver_iterations);
        if !(1..=64).contains(&cfg.physics.solver_iterations) {
            return Err(err("solver_iterations", format!("must lie in 1..=64, got {}", cfg.physics.solver_iterations)));
        }
        cfg.collision_arc_deg = raw.collision_arc_deg.unwrap_or(cfg.collision_arc_deg);
        if !(cfg.collision_arc_deg.is_finite() && cfg.collision_arc_deg >= 1.0 && cfg.collision_arc_deg <= 360.0) {
            return Err(err("collision_arc_deg", format!("must lie in 1..=360 °, got {}", cfg.collision_arc_deg)));
        }
        cfg.start_sampling = raw.start_sampling.unwrap_or(cfg.start_sampling);
        cfg.start_clearance_m = raw.start_clearance_m.unwrap_or(cfg.start_clearance_m);
        if !(cfg.start_clearance_m.is_finite() && (0.0..=2.0).contains(&cfg.start_clearance_m)) {
            return Err(err("start_clearance_m", format!("must lie in 0..=2 m, got {}", cfg.start_clearance_m)));
        }
        let dr = &mut cfg.randomise;
        dr.depth_dropout = raw.depth_dropout.unwrap_or(0.0);
        dr.depth_edge_holes = raw.depth_edge_holes.unwrap_or(0.0);
        dr.camera_height_jitter_m = raw.camera_height_jitter_m.unwrap_or(0.0);
        dr.camera_pitch_jitter_deg = raw.camera_pitch_jitter_deg.unwrap_or(0.0);
        dr.control_delay_max = raw.control_delay_max.unwrap_or(0);
        dr.velocity_noise = raw.velocity_noise.unwrap_or(0.0);
        for (k, v, hi) in [
            ("depth_dropout", dr.depth_dropout, 0.5),
            ("depth_edge_holes", dr.depth_edge_holes, 1.0),
            ("camera_height_jitter_m", dr.camera_height_jitter_m, 0.1),
            ("camera_pitch_jitter_deg", dr.camera_pitch_jitter_deg, 10.0),
            ("velocity_noise", dr.velocity_noise, 0.5),
        ] {
            if !(v.is_finite() && (0.0..=hi).contains(&v)) {
                return Err(err(k, format!("must lie in 0..={hi}, got {v}")));
            }
        }
        if dr.control_delay_max > 3 {
            return Err(err("control_delay_max", format!("must lie in 0..=3 control steps, got {}", dr.control_delay_max)));
        }
        cfg.range_sectors = raw.range_sectors.unwrap_or(0);
        let beams = crate::sim::robot::LASER_BEAMS;
        if cfg.range_sectors > 72 || (cfg.range_sectors > 0 && !beams.is_multiple_of(cfg.range_sectors)) {
            return Err(err(
                "range_sectors",
                format!(
                    "must be 0 (off) or a divisor of the laser's {beams} beams up to 72 (e.g. 4, 8, 12, 24), got {}",
                    cfg.range_sectors
                ),
            ));
        }
        cfg.range_sectors_far_m = raw.range_sectors_far_m.unwrap_or(cfg.range_sectors_far_m);
        if !(cfg.range_sectors_far_m.is_finite()
            && cfg.range_sectors_far_m > 0.0
            && cfg.range_sectors_far_m <= crate::sim::robot::LASER_MAX_RANGE)
        {
            return Err(err(
                "range_sectors_far_m",
                format!("must lie in (0, {}] m (the laser's range), got {}", crate::sim::robot::LASER_MAX_RANGE, cfg.range_sectors_far_m),
            ));
        }
        cfg.range_sectors_scale = raw.range_sectors_scale.unwrap_or(cfg.range_sectors_scale);
        if !(cfg.range_sectors_scale.is_finite() && cfg.range_sectors_scale > 0.0 && cfg.range_sectors_scale <= 100.0) {
            return Err(err("range_sectors_scale", format!("must lie in (0, 100], got {}", cfg.range_sectors_scale)));
        }
        cfg.odometry = raw.odometry.unwrap_or(cfg.odometry);
        cfg.odometry_scale = raw.odometry_scale.unwrap_or(cfg.odometry_scale);
        if !(cfg.odometry_scale.is_finite() && cfg.odometry_scale > 0.0 && cfg.odometry_scale <= 100.0) {
            return Err(err("odometry_scale", format!("must lie in (0, 100], got {}", cfg.odometry_scale)));
        }
        if cfg.start_sampling == StartSampling::Free {
            // Fail here, not at the first reset: the world must have free space at this clearance.
            let need = cfg.free_start_need(&w);
            let mut rng = <rand_pcg::Pcg64Mcg as rand::SeedableRng>::seed_from_u64(0);
            if w.sample_free_pose(&mut rng, need, None).is_none() {
                return Err(err(
                    "start_clearance_m",
                    format!(
                        "world `{}` has no free pose {need:.3} m from every solid and wall ({} tries); lower the clearance",
                        w.name,
                        crate::sim::world::FREE_POSE_TRIES
                    ),
                ));
            }
        }
        Ok(cfg)
    }
}
