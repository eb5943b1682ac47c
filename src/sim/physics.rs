//! The rapier world: static colliders for the scene and the Turtlebot2 as a
//! dynamic cylinder driven by velocity commands under acceleration limits.
//!
//! Each control step ([`CONTROL_PERIOD`]) is split into `substeps` physics
//! steps. Before each, a velocity smoother moves the drive state (v, ω) toward
//! the command by at most a·dt (1.0 m/s², 2.0 rad/s²) and sets the
//! body's velocity to v along its heading and ω about z; rapier then resolves
//! contacts, so against an obstacle the robot stops or slides (zero friction)
//! and never passes through. The body is locked to the floor plane (z
//! translation, x/y rotations) and gravity is off: the floor carries no
//! collider, which keeps the contact set to real obstacles only.
//!
//! Fast path: when the robot's footprint clearance from every solid exceeds
//! the farthest it can travel in the control period (from its current and
//! commanded speeds) plus a 2 cm margin, no contact can arise, and rapier's
//! step would only integrate the velocities we set. Those control steps
//! integrate the same smoother and the same explicit update (p += v·dt along
//! the heading before the step, yaw += ω·dt) without rapier; the test
//! `fast_path_matches_rapier` checks they agree. Rapier runs whenever an
//! obstacle is within reach, with the body placed at the current pose.

use rapier3d::glamx::{Quat, Vec3};
use rapier3d::prelude::*;

use super::robot::{CONTROL_PERIOD, MAX_ANGULAR_ACCEL, MAX_ANGULAR_SPEED, MAX_LINEAR_ACCEL, MAX_LINEAR_SPEED, ROBOT_HEIGHT, ROBOT_RADIUS};
use super::scene::{wrap_angle, Pose2, Scene, Shape};
use super::section::Section;

/// Extra clearance, beyond the reachable distance, before rapier is skipped, m.
const FAST_PATH_MARGIN: f32 = 0.02;

/// Physics settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicsConfig {
    /// Physics steps per control step (dt = 0.2 s / substeps; ≥ 10 keeps dt ≤ 0.02 s).
    pub substeps: usize,
    /// Rapier solver iterations per physics step.
    pub solver_iterations: usize,
    /// Run rapier on every control step, even in free space (for measuring
    /// the fast path; results agree within 1e-4 m, see the tests).
    pub always_rapier: bool,
}

impl Default for PhysicsConfig {
    /// 10 substeps (dt = 0.02 s, the coarsest the design allows) and 1 solver
    /// iteration: the only dynamic body is the robot against static geometry,
    /// and rapier's TGS-soft solver resolves a single contact in one pass; more
    /// iterations change nothing measurable here but cost time.
    fn default() -> Self {
        PhysicsConfig { substeps: 10, solver_iterations: 1, always_rapier: false }
    }
}

/// The simulated robot in its world.
pub struct Physics {
    world: PhysicsWorld,
    robot: RigidBodyHandle,
    cfg: PhysicsConfig,
    /// Drive state of the velocity smoother: (v m/s, ω rad/s).
    drive: (f32, f32),
    /// The pose (authoritative; rapier's body is synced to it before rapier runs).
    pose: Pose2,
    /// Whether rapier's body is at `pose` (false after fast-path steps).
    synced: bool,
    /// Footprints of the solids in the robot's height band, for the fast-path test.
    footprints: Vec<Section>,
}

/// Yaw of a rotation about z, in (−π, π].
fn yaw_of(q: Quat) -> f32 {
    let (z, w) = if q.w < 0.0 { (-q.z, -q.w) } else { (q.z, q.w) };
    let a = 2.0 * z.atan2(w);
    if a <= -std::f32::consts::PI {
        a + std::f32::consts::TAU
    } else {
        a
    }
}

impl Physics {
    /// Builds the rapier world for `scene` with the robot at `pose`, at rest.
    pub fn new(scene: &Scene, pose: Pose2, cfg: PhysicsConfig) -> Physics {
        let mut world = PhysicsWorld::new();
        world.gravity = Vec3::ZERO;
        world.integration_parameters.dt = CONTROL_PERIOD / cfg.substeps.max(1) as f32;
        world.integration_parameters.num_solver_iterations = cfg.solver_iterations.max(1);
        // z-up: rapier's cylinders stand along y, so they are turned onto z.
        let upright = Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
        for s in &scene.solids {
            let c = Vec3::new(s.center[0], s.center[1], s.center[2]);
            let (builder, rot) = match s.shape {
                Shape::Cuboid { half_extents: h } => (ColliderBuilder::cuboid(h[0], h[1], h[2]), Quat::from_rotation_z(s.yaw)),
                Shape::Cylinder { radius, half_height } => (ColliderBuilder::cylinder(half_height, radius), upright),
                Shape::Sphere { radius } => (ColliderBuilder::ball(radius), Quat::IDENTITY),
            };
            world.colliders.insert(builder.position(Pose::from_parts(c, rot)).friction(0.0).restitution(0.0).build());
        }
        let body = RigidBodyBuilder::dynamic()
            .pose(Pose::from_parts(Vec3::new(pose.x, pose.y, 0.0), Quat::from_rotation_z(pose.yaw)))
            .locked_axes(LockedAxes::TRANSLATION_LOCKED_Z | LockedAxes::ROTATION_LOCKED_X | LockedAxes::ROTATION_LOCKED_Y)
            .can_sleep(false)
            .build();
        let robot = world.bodies.insert(body);
        // The collider's bottom sits 5 mm above the floor so that nothing touches z = 0.
        let collider = ColliderBuilder::cylinder(ROBOT_HEIGHT / 2.0, ROBOT_RADIUS)
            .position(Pose::from_parts(Vec3::new(0.0, 0.0, ROBOT_HEIGHT / 2.0 + 0.005), upright))
            .density(1.0)
            .friction(0.0)
            .restitution(0.0)
            .build();
        world.colliders.insert_with_parent(collider, robot, &mut world.bodies);
        let footprints = scene.solids.iter().filter_map(|s| s.footprint(0.0, ROBOT_HEIGHT)).collect();
        Physics { world, robot, cfg, drive: (0.0, 0.0), pose, synced: true, footprints }
    }

    /// The robot's pose.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// The velocity smoother's state (v m/s, ω rad/s): what the wheels are driving.
    pub fn drive(&self) -> (f32, f32) {
        self.drive
    }

    /// Advances one control period with command (v m/s, ω rad/s), clamped to
    /// the robot's limits. Returns whether rapier ran (false: fast path).
    pub fn step(&mut self, v: f32, omega: f32) -> bool {
        let v = if v.is_finite() { v.clamp(-MAX_LINEAR_SPEED, MAX_LINEAR_SPEED) } else { 0.0 };
        let omega = if omega.is_finite() { omega.clamp(-MAX_ANGULAR_SPEED, MAX_ANGULAR_SPEED) } else { 0.0 };
        let substeps = self.cfg.substeps.max(1);
        let dt = CONTROL_PERIOD / substeps as f32;
        let (dv, dw) = (MAX_LINEAR_ACCEL * dt, MAX_ANGULAR_ACCEL * dt);
        // Speed never exceeds max(|current|, |command|) during the period.
        let reach = self.drive.0.abs().max(v.abs()) * CONTROL_PERIOD + FAST_PATH_MARGIN + ROBOT_RADIUS;
        let p = [self.pose.x, self.pose.y];
        let free = !self.cfg.always_rapier && self.footprints.iter().all(|f| f.signed_distance(p) > reach);
        if free {
            let (mut x, mut y, mut yaw) = (self.pose.x, self.pose.y, self.pose.yaw);
            for _ in 0..substeps {
                let (cv, cw) = self.drive;
                self.drive = (cv + (v - cv).clamp(-dv, dv), cw + (omega - cw).clamp(-dw, dw));
                x += self.drive.0 * yaw.cos() * dt;
                y += self.drive.0 * yaw.sin() * dt;
                yaw = wrap_angle(yaw + self.drive.1 * dt);
            }
            self.pose = Pose2 { x, y, yaw };
            self.synced = false;
            return false;
        }
        if !self.synced {
            let pose = Pose::from_parts(Vec3::new(self.pose.x, self.pose.y, 0.0), Quat::from_rotation_z(self.pose.yaw));
            self.world.bodies[self.robot].set_position(pose, true);
            self.synced = true;
        }
        for _ in 0..substeps {
            let (cv, cw) = self.drive;
            self.drive = (cv + (v - cv).clamp(-dv, dv), cw + (omega - cw).clamp(-dw, dw));
            let body = &mut self.world.bodies[self.robot];
            let yaw = yaw_of(*body.rotation());
            body.set_linvel(Vec3::new(self.drive.0 * yaw.cos(), self.drive.0 * yaw.sin(), 0.0), true);
            body.set_angvel(Vec3::new(0.0, 0.0, self.drive.1), true);
            self.world.step();
        }
        let b = &self.world.bodies[self.robot];
        let t = b.translation();
        self.pose = Pose2 { x: t.x, y: t.y, yaw: yaw_of(*b.rotation()) };
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn empty() -> Scene {
        Scene { bounds: [-10.0, -10.0, 10.0, 10.0], solids: vec![], floor: true }
    }

    #[test]
    fn accelerates_under_limits_and_drives_straight() {
        let mut p = Physics::new(&empty(), Pose2::default(), PhysicsConfig::default());
        p.step(0.4, 0.0);
        // 0.2 s at 1 m/s²: v reaches 0.2 m/s, distance ≈ ½·a·t² = 0.02 m (stepwise: a bit more).
        assert!((p.drive().0 - 0.2).abs() < 1e-5, "{:?}", p.drive());
        let x1 = p.pose().x;
        assert!(x1 > 0.015 && x1 < 0.03, "{x1}");
        for _ in 0..10 {
            p.step(0.4, 0.0);
        }
        assert!((p.drive().0 - 0.4).abs() < 1e-5);
        let q = p.pose();
        assert!(q.y.abs() < 1e-4 && q.yaw.abs() < 1e-4, "{q:?}");
        // Turning in place: ω = π/6 reached after 0.26 s; yaw grows.
        let mut p = Physics::new(&empty(), Pose2::default(), PhysicsConfig::default());
        for _ in 0..10 {
            p.step(0.0, std::f32::consts::FRAC_PI_6);
        }
        let q = p.pose();
        assert!(q.x.abs() < 1e-4 && q.yaw > 0.9 && q.yaw < 1.05, "{q:?}");
    }

    #[test]
    fn fast_path_matches_rapier() {
        let scene = empty();
        let start = Pose2 { x: 0.1, y: -0.2, yaw: 2.9 };
        let mut fast = Physics::new(&scene, start, PhysicsConfig::default());
        let mut slow = Physics::new(&scene, start, PhysicsConfig { always_rapier: true, ..Default::default() });
        for k in 0..60 {
            let (v, w) = (0.2 + 0.2 * (k % 2) as f32, [0.52, 0.26, 0.0, -0.26, -0.52][k % 5]);
            assert!(!fast.step(v, w));
            assert!(slow.step(v, w));
            let (a, b) = (fast.pose(), slow.pose());
            assert!((a.x - b.x).abs() < 1e-4 && (a.y - b.y).abs() < 1e-4, "step {k}: {a:?} vs {b:?}");
            assert!(wrap_angle(a.yaw - b.yaw).abs() < 1e-4, "step {k}: {a:?} vs {b:?}");
            assert_eq!(fast.drive(), slow.drive());
        }
    }
}
