//! One environment's state without a renderer: physics, laser, task, frame
//! stack and timers. [`Env`](super::Env) pairs it with its own renderer;
//! [`VecEnv`](super::VecEnv) runs many of these and renders all views at once.

use std::f32::consts::PI;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::config::{EnvConfig, StartSampling};
use super::reward::{reward, terminates, StepEvent};
use super::{StageTimes, StepInfo, StepOutcome};
use crate::render::{encode_depth, DepthNoise};
use crate::sim::{wrap_angle, Laser, Physics, Pose2, World};

/// Goal distance (m) and heading error θ (rad, (−π, π]) from `pose`.
pub(super) fn goal_polar(pose: Pose2, goal: [f32; 2]) -> (f32, f32) {
    let (dx, dy) = (goal[0] - pose.x, goal[1] - pose.y);
    ((dx * dx + dy * dy).sqrt(), wrap_angle(dy.atan2(dx) - pose.yaw))
}

/// The smallest range of the beams within ±`arc_deg`/2 of straight ahead (beam k at k·360/n °,
/// counter-clockwise); the whole ring at 360°.
pub fn collision_range(ranges: &[f32], arc_deg: f32) -> f32 {
    if arc_deg >= 360.0 {
        return ranges.iter().copied().fold(f32::INFINITY, f32::min);
    }
    let n = ranges.len();
    let step = 360.0 / n as f32;
    ranges
        .iter()
        .enumerate()
        .filter(|(k, _)| {
            let b = *k as f32 * step;
            b.min(360.0 - b) <= arc_deg / 2.0
        })
        .map(|(_, &r)| r)
        .fold(f32::INFINITY, f32::min)
}

/// The minimum of `ranges` (beam k at k·360/n °, counter-clockwise) in `out.len()` equal
/// sectors, sector j centred on bearing j·360/`out.len()` °, each as min(range, far) / far in
/// [0, 1], times `scale`. A sector of w beams holds beams j·w − ⌊w/2⌋ … j·w − ⌊w/2⌋ + w − 1 (mod n); n must be a
/// multiple of the sector count (the config checks it).
///
/// ```
/// let mut laser = vec![5.0f32; 360];
/// laser[0] = 0.5; // straight ahead
/// laser[100] = 0.25; // 100° to the left: the sector centred on 90°
/// let mut s = [0.0f32; 4];
/// navrl::env::range_sectors(&laser, 1.0, 1.0, &mut s);
/// assert_eq!(s, [0.5, 0.25, 1.0, 1.0]);
/// navrl::env::range_sectors(&laser, 1.0, 4.0, &mut s);
/// assert_eq!(s, [2.0, 1.0, 4.0, 4.0]);
/// ```
pub fn range_sectors(ranges: &[f32], far: f32, scale: f32, out: &mut [f32]) {
    let (n, sectors) = (ranges.len(), out.len());
    if sectors == 0 {
        return;
    }
    let w = n / sectors;
    for (j, o) in out.iter_mut().enumerate() {
        let first = (j * w + n - w / 2) % n;
        let nearest = (0..w).map(|i| ranges[(first + i) % n]).fold(far, f32::min);
        *o = scale * (nearest.max(0.0) / far);
    }
}

pub(super) struct EnvCore {
    pub cfg: EnvConfig,
    pub world: World,
    physics: Physics,
    laser: Laser,
    noise: Option<DepthNoise>,
    /// This episode's domain randomisation (`None` when the config randomises nothing).
    dr: Option<EpisodeRandomisation>,
    /// [stack, H, W], oldest first.
    pub frames: Vec<f32>,
    pub goal: Option<[f32; 2]>,
    /// The laser's range sectors after the last scan ([`range_sectors`]; empty when the config has none).
    pub sectors: Vec<f32>,
    pub steps: usize,
    pub times: StageTimes,
    pixels: usize,
    /// The camera's focal length, pixels (the pitch jitter's rows per radian, to first order).
    focal_px: f32,
    /// [`EnvConfig::odometry_norm`], once: the odometry is read every step.
    odometry_norm: (f32, f32),
}

impl EnvCore {
    pub fn new(cfg: &EnvConfig, world: World) -> EnvCore {
        let start = world.starts[0];
        let pixels = cfg.width * cfg.height;
        EnvCore {
            physics: Physics::new(&world.scene, start, cfg.physics),
            laser: Laser::new(&world.scene),
            noise: None,
            dr: None,
            frames: vec![0.0; cfg.frame_stack * pixels],
            goal: None,
            sectors: vec![0.0; cfg.range_sectors],
            steps: 0,
            times: StageTimes::default(),
            pixels,
            odometry_norm: cfg.odometry_norm(),
            focal_px: 0.5 * cfg.width as f32 / crate::render::CameraModel::turtlebot(cfg.width, cfg.height).tan_half_h(),
            cfg: cfg.clone(),
            world,
        }
    }

    pub fn pose(&self) -> Pose2 {
        self.physics.pose()
    }

    /// Replaces the world (a new procedural layout); the next reset builds its physics.
    pub fn set_world(&mut self, world: World) {
        self.laser = Laser::new(&world.scene);
        self.world = world;
    }

    pub fn laser(&self) -> &[f32] {
        self.laser.ranges()
    }

    /// Draws a start (and a goal, for goal-seeking rewards) from `seed`.
    /// With `free` start sampling the start is a free pose of the arena instead, at
    /// least a goal radius + 0.5 m from the goal; the listed start drawn first stays the
    /// fallback if the sampler finds none (so `listed` draws exactly as before).
    pub fn draw(&self, seed: u64) -> (Pose2, Option<usize>) {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let start = rng.random_range(0..self.world.starts.len());
        let goal = (self.cfg.reward.needs_goal() && !self.world.goals.is_empty()).then(|| rng.random_range(0..self.world.goals.len()));
        let listed = self.world.starts[start];
        let pose = match self.cfg.start_sampling {
            StartSampling::Listed => listed,
            StartSampling::Free => {
                let need = self.cfg.free_start_need(&self.world);
                let avoid = goal.map(|g| (self.world.goals[g], self.world.rules.goal_radius + 0.5));
                self.world.sample_free_pose(&mut rng, need, avoid).unwrap_or(listed)
            }
        };
        (pose, goal)
    }

    pub fn drive(&self) -> (f32, f32) {
        self.physics.drive()
    }

    /// Puts the robot at rest at `pose` (a fresh rapier world, so no
    /// contact state carries over between episodes) and scans.
    pub fn begin_reset(&mut self, pose: Pose2, goal: Option<usize>, seed: u64) {
        self.physics = Physics::new(&self.world.scene, pose, self.cfg.physics);
        self.goal = goal.and_then(|g| self.world.goals.get(g).copied());
        self.steps = 0;
        // Noise gets its own stream derived from the episode seed.
        self.noise = self.cfg.depth_noise.then(|| DepthNoise::new(seed ^ 0x9E37_79B9_7F4A_7C15));
        self.dr =
            self.cfg.randomise.any().then(|| EpisodeRandomisation::new(&self.cfg.randomise, seed ^ 0xD1B5_4A32_D192_ED03, self.focal_px));
        self.laser.scan(pose);
        range_sectors(self.laser.ranges(), self.cfg.range_sectors_far_m, self.cfg.range_sectors_scale, &mut self.sectors);
    }

    /// The wheels' (v, ω) as odometry features: over [`EnvConfig::odometry_norm`], times
    /// `odometry_scale` (0 at rest, so (0, 0) after a reset).
    pub fn odometry(&self) -> [f32; 2] {
        let (v, w) = self.physics.drive();
        let (nv, nw) = self.odometry_norm;
        [v / nv * self.cfg.odometry_scale, w / nw * self.cfg.odometry_scale]
    }

    /// This episode's camera height offset, m (0 without randomisation).
    pub fn camera_height_offset(&self) -> f32 {
        self.dr.as_ref().map_or(0.0, |d| d.camera_dz)
    }

    /// What the camera reports of a rendered frame: the episode's pitch, the depth noise and the
    /// dropped pixels, in that order (the order fixes the random streams' draws).
    fn sense(&mut self, raw: &mut [f32]) {
        if let Some(d) = &self.dr {
            d.pitch(raw, self.cfg.width);
        }
        if let Some(n) = &mut self.noise {
            n.apply(raw);
        }
        if let Some(d) = &mut self.dr {
            d.degrade(&self.cfg.randomise, raw, self.cfg.width);
        }
    }

    /// Fills every slot of the stack with the first frame.
    pub fn finish_reset(&mut self, raw: &mut [f32]) {
        self.sense(raw);
        let p = self.pixels;
        encode_depth(self.cfg.depth_encoding(), raw, &mut self.frames[..p]);
        for k in 1..self.cfg.frame_stack {
            self.frames.copy_within(0..p, k * p);
        }
    }

    /// Physics, laser and task for command (v m/s, ω rad/s); the reward sees
    /// these commanded velocities.
    pub fn begin_step(&mut self, v: f32, omega: f32) -> StepOutcome {
        let t0 = Instant::now();
        // The reward sees the commands the agent chose; the wheels get them late or scaled.
        let (wv, wo) = match &mut self.dr {
            Some(d) => d.actuate(v, omega),
            None => (v, omega),
        };
        if self.physics.step(wv, wo) {
            self.times.rapier_steps += 1;
        }
        let pose = self.physics.pose();
        let t1 = Instant::now();
        self.laser.scan(pose);
        range_sectors(self.laser.ranges(), self.cfg.range_sectors_far_m, self.cfg.range_sectors_scale, &mut self.sectors);
        let nearest_m = collision_range(self.laser.ranges(), self.cfg.collision_arc_deg);
        let collided = nearest_m < self.world.rules.collision_distance;
        let t2 = Instant::now();
        self.steps += 1;
        let polar = self.goal.map(|g| goal_polar(pose, g));
        let goal_reached = polar.is_some_and(|(d, _)| d <= self.world.rules.goal_radius);
        let e = StepEvent { collided, goal_reached, v, omega, theta: polar.map_or(0.0, |p| p.1), nearest_m };
        let r = reward(self.cfg.reward, e, self.cfg.reward_params());
        let terminated = terminates(self.cfg.reward, e, self.world.rules.collision_ends_episode);
        let truncated = !terminated && self.steps >= self.world.rules.max_steps;
        self.times.physics += t1 - t0;
        self.times.laser += t2 - t1;
        self.times.steps += 1;
        StepOutcome {
            reward: r,
            terminated,
            truncated,
            info: StepInfo { collided, goal_reached, goal_distance: polar.map(|p| p.0), pose, command: (v, omega) },
        }
    }

    /// Shifts the stack by one frame and writes the newest from `raw` (z-depth, m).
    pub fn push_frame(&mut self, raw: &mut [f32]) {
        self.sense(raw);
        let p = self.pixels;
        let len = self.frames.len();
        self.frames.copy_within(p..len, 0);
        encode_depth(self.cfg.depth_encoding(), raw, &mut self.frames[len - p..]);
    }

    pub fn newest_frame(&self) -> &[f32] {
        &self.frames[self.frames.len() - self.pixels..]
    }

    /// Goal features (d / diagonal, θ / π) at the current pose.
    pub fn goal_features(&self) -> Option<[f32; 2]> {
        self.goal.map(|g| {
            let (d, th) = goal_polar(self.pose(), g);
            [d / self.world.diagonal(), th / PI]
        })
    }

    pub fn add_render_time(&mut self, d: Duration) {
        self.times.render += d;
    }
}

/// One episode's draws of the domain randomisation, and its stream for the per-frame ones.
struct EpisodeRandomisation {
    rng: Pcg64Mcg,
    camera_dz: f32,
    /// Image rows the episode's camera pitch moves the view by (positive: pitched down, the scene moves up).
    pitch_rows: i32,
    /// Commands not yet executed, oldest first (length = this episode's delay).
    queue: std::collections::VecDeque<(f32, f32)>,
    scale: (f32, f32),
}

impl EpisodeRandomisation {
    /// `focal_px`: the camera's focal length in pixels, for the pitch.
    fn new(r: &super::config::Randomisation, seed: u64, focal_px: f32) -> Self {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let mut sym = |h: f32| if h > 0.0 { rng.random_range(-h..=h) } else { 0.0 };
        let camera_dz = sym(r.camera_height_jitter_m);
        let scale = (1.0 + sym(r.velocity_noise), 1.0 + sym(r.velocity_noise));
        let delay = if r.control_delay_max > 0 { rng.random_range(0..=r.control_delay_max) } else { 0 };
        // Drawn last, so that the other draws keep their bits when pitch jitter is added.
        let pitch =
            if r.camera_pitch_jitter_deg > 0.0 { rng.random_range(-r.camera_pitch_jitter_deg..=r.camera_pitch_jitter_deg) } else { 0.0 };
        let pitch_rows = (focal_px * pitch.to_radians().tan()).round() as i32;
        // The robot starts at rest: a delayed episode first executes stops.
        EpisodeRandomisation { rng, camera_dz, pitch_rows, queue: std::iter::repeat_n((0.0, 0.0), delay).collect(), scale }
    }

    /// Moves the rendered view (`raw`, rows of `width`) by the episode's pitch: a small rotation
    /// about the camera's x axis is, to first order, a vertical shift of the image (exact for the
    /// centre row; depths are not re-projected, an error of at most 1 − cos δ plus the camera-height
    /// term y·sin δ: about 1 cm for the floor at 2°). The edge row fills the rows moved in.
    fn pitch(&self, raw: &mut [f32], width: usize) {
        let k = self.pitch_rows;
        let h = raw.len() / width;
        if k == 0 || h == 0 {
            return;
        }
        let src = |y: usize| (y as i64 + k as i64).clamp(0, h as i64 - 1) as usize;
        if k > 0 {
            for y in 0..h {
                let s = src(y);
                raw.copy_within(s * width..(s + 1) * width, y * width);
            }
        } else {
            for y in (0..h).rev() {
                let s = src(y);
                raw.copy_within(s * width..(s + 1) * width, y * width);
            }
        }
    }

    /// The command the wheels execute this step for the chosen (v, ω).
    fn actuate(&mut self, v: f32, omega: f32) -> (f32, f32) {
        self.queue.push_back((v, omega));
        let (v, w) = self.queue.pop_front().expect("just pushed");
        (v * self.scale.0, w * self.scale.1)
    }

    /// Drops pixels of `raw` (z-depth, m; 0 = no return; rows of `width`): on depth edges
    /// with the edge probability, anywhere with the dropout fraction.
    fn degrade(&mut self, r: &super::config::Randomisation, raw: &mut [f32], width: usize) {
        if r.depth_edge_holes > 0.0 {
            let h = raw.len() / width;
            let edge = |raw: &[f32], i: usize| {
                let (x, y, z) = (i % width, i / width, raw[i]);
                let far = |j: usize| (raw[j] - z).abs() > 0.1;
                (x > 0 && far(i - 1)) || (x + 1 < width && far(i + 1)) || (y > 0 && far(i - width)) || (y + 1 < h && far(i + width))
            };
            let edges: Vec<usize> = (0..raw.len()).filter(|&i| raw[i] > 0.0 && edge(raw, i)).collect();
            for i in edges {
                if self.rng.random::<f32>() < r.depth_edge_holes {
                    raw[i] = 0.0;
                }
            }
        }
        if r.depth_dropout > 0.0 {
            for z in raw.iter_mut() {
                if self.rng.random::<f32>() < r.depth_dropout {
                    *z = 0.0;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::collision_range;

    #[test]
    fn the_collision_arc_keeps_the_beams_ahead() {
        // 360 beams at 1°: something 0.1 m away at 90° (left), 0.5 m at 10°, 0.3 m at 350°.
        let mut r = vec![5.0f32; 360];
        (r[90], r[10], r[350]) = (0.1, 0.5, 0.3);
        assert_eq!(collision_range(&r, 360.0), 0.1);
        // ±90° still holds the beam at 90°; ±89.5° does not, and then 350° (= −10°) is nearest.
        assert_eq!(collision_range(&r, 180.0), 0.1);
        assert_eq!(collision_range(&r, 179.0), 0.3);
        assert_eq!(collision_range(&r, 21.0), 0.3);
        assert_eq!(collision_range(&r, 19.0), 5.0);
        assert_eq!(collision_range(&r, 1.0), 5.0);
    }
}
