//! A world: the scene, the start poses, the goals and the episode rules,
//! loaded from a TOML file in `worlds/` or built into the binary (format: `docs/WORLDS.md`).

use std::path::{Path, PathBuf};

use super::procedural::Layout;
use super::robot::ROBOT_HEIGHT;
use super::scene::{Pose2, Scene};
use super::world_file::{resolve, RawWorld};
use crate::error::Result;
use crate::shipped::{self, Kind};
use crate::tomlfile::parse_toml;

/// How episodes in a world run and end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeRules {
    /// Evaluation start jitter: each evaluation episode moves its start by a seeded offset.
    pub start_jitter: StartJitter,
    /// Step limit; reaching it truncates the episode (never terminates it).
    pub max_steps: usize,
    /// A collision is a minimum laser range below this, m (from the robot centre).
    pub collision_distance: f32,
    /// The goal is reached when the robot centre is within this distance, m (0 when the world has no goals).
    pub goal_radius: f32,
    /// Whether a collision terminates the episode (off in navigation evaluation).
    pub collision_ends_episode: bool,
    /// Number of episodes of the world's evaluation protocol.
    pub eval_episodes: usize,
}

/// Half-widths of the uniform offset an evaluation episode adds to its start pose:
/// x and y each in ±`position_m`, yaw in ±`yaw_rad` (zero: the listed pose exactly).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StartJitter {
    /// Position half-width per axis, m.
    pub position_m: f32,
    /// Yaw half-width, rad.
    pub yaw_rad: f32,
}

impl StartJitter {
    /// `pose` moved by the unit offsets `u` ∈ [−1, 1]³ (x, y, yaw) scaled by the half-widths.
    pub fn apply(&self, pose: Pose2, u: [f32; 3]) -> Pose2 {
        use std::f32::consts::{PI, TAU};
        // |offset| ≤ π and yaw ∈ (−π, π], so one wrap lands in (−π, π].
        let yaw = pose.yaw + u[2] * self.yaw_rad;
        let yaw = if yaw > PI {
            yaw - TAU
        } else if yaw <= -PI {
            yaw + TAU
        } else {
            yaw
        };
        Pose2 { x: pose.x + u[0] * self.position_m, y: pose.y + u[1] * self.position_m, yaw }
    }

    /// Whether the jitter moves anything.
    pub fn is_zero(&self) -> bool {
        self.position_m == 0.0 && self.yaw_rad == 0.0
    }
}

/// A loaded, validated world.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    /// Name (the file's `name`, else its stem).
    pub name: String,
    /// The file it came from (`<embedded>/worlds/NAME.toml` for a shipped world).
    pub path: PathBuf,
    /// The static geometry: arena walls and every obstacle part.
    pub scene: Scene,
    /// Start poses; each has clearance ≥ robot radius + collision distance.
    pub starts: Vec<Pose2>,
    /// Goal positions (x, y), m; empty for obstacle-avoidance worlds.
    pub goals: Vec<[f32; 2]>,
    /// Episode rules.
    pub rules: EpisodeRules,
    /// For a layout of a procedural world: its generator and seed (`None`: a fixed world).
    pub procedural: Option<Layout>,
}

impl World {
    /// Loads a world by name or path ([`shipped::find`]): `circuit` or
    /// `circuit.toml` is `./circuit.toml`, else `./worlds/circuit.toml`, else the
    /// shipped `circuit`; anything with a `/` is a path.
    pub fn load(name_or_path: &str) -> Result<World> {
        let found = shipped::find(Kind::World, name_or_path)?;
        World::parse(&found.path, &found.text)
    }

    /// Parses world `text` (from `path`, used for messages and the default name).
    pub fn parse(path: &Path, text: &str) -> Result<World> {
        let raw: RawWorld = parse_toml(path, text)?;
        resolve(raw, path, text)
    }

    /// This world's layout `seed` (a procedural world's; `None` for a fixed world).
    pub fn with_layout(&self, seed: u64) -> Option<Result<World>> {
        self.procedural.as_ref().map(|l| l.spec.layout(seed))
    }

    /// Length of the arena's diagonal, m (normalises the goal distance).
    pub fn diagonal(&self) -> f32 {
        let b = self.scene.bounds;
        ((b[2] - b[0]).powi(2) + (b[3] - b[1]).powi(2)).sqrt()
    }

    /// Clearance of point `p` from every solid in the robot's height band
    /// (signed: negative inside an obstacle), m; +∞ in an empty scene.
    pub fn clearance(&self, p: [f32; 2]) -> f32 {
        self.scene.clearance(p, 0.0, ROBOT_HEIGHT)
    }

    /// A pose drawn uniformly from the arena's free space: position uniform over the
    /// points at least `need` m from every solid and from the arena's bounds (and at least
    /// `avoid.1` m from `avoid.0`, e.g. a goal), yaw uniform in (−π, π]. Rejection
    /// sampling with `rng`, at most [`FREE_POSE_TRIES`] tries; `None` if none was free.
    pub fn sample_free_pose(&self, rng: &mut impl rand::Rng, need: f32, avoid: Option<([f32; 2], f32)>) -> Option<Pose2> {
        use std::f32::consts::PI;
        let [x0, y0, x1, y1] = self.scene.bounds;
        let (lo_x, hi_x, lo_y, hi_y) = (x0 + need, x1 - need, y0 + need, y1 - need);
        if !(lo_x < hi_x && lo_y < hi_y) {
            return None;
        }
        for _ in 0..FREE_POSE_TRIES {
            let p = [rng.random_range(lo_x..hi_x), rng.random_range(lo_y..hi_y)];
            let yaw = PI - rng.random_range(0.0..2.0 * PI); // (−π, π]
            let near_avoided = avoid.is_some_and(|(q, r)| (p[0] - q[0]).hypot(p[1] - q[1]) < r);
            if !near_avoided && self.clearance(p) >= need {
                return Some(Pose2 { x: p[0], y: p[1], yaw });
            }
        }
        None
    }
}

/// Rejection-sampling tries of [`World::sample_free_pose`]: with a free area of at least
/// 1 % of the arena, all of them miss with probability (0.99)^1000 ≈ 4e-5.
pub const FREE_POSE_TRIES: usize = 1000;

impl Scene {
    /// Smallest signed distance from `p` to the footprint of any solid in the
    /// height band `z_lo..=z_hi`, m; +∞ if no solid reaches the band.
    pub fn clearance(&self, p: [f32; 2], z_lo: f32, z_hi: f32) -> f32 {
        self.solids.iter().filter_map(|s| s.footprint(z_lo, z_hi)).map(|f| f.signed_distance(p)).fold(f32::INFINITY, f32::min)
    }
}
