//! The robot in rapier: contacts stop it at walls and let it slide, never pass through.

use navrl::sim::robot::ROBOT_RADIUS;
use navrl::sim::{Laser, Physics, PhysicsConfig, Pose2, Scene, Shape, Solid};

/// A wall whose face is the plane x = 1 (the wall spans x ∈ [1, 1.2]).
fn wall_scene() -> Scene {
    Scene {
        bounds: [-5.0, -5.0, 5.0, 5.0],
        solids: vec![Solid { shape: Shape::Cuboid { half_extents: [0.1, 20.0, 0.25] }, center: [1.1, 0.0, 0.25], yaw: 0.0 }],
        floor: true,
    }
}

#[test]
fn driving_into_a_wall_never_passes_through() {
    let scene = wall_scene();
    let mut p = Physics::new(&scene, Pose2 { x: 0.0, y: 0.0, yaw: 0.0 }, PhysicsConfig::default());
    let mut max_x = f32::MIN;
    for _ in 0..300 {
        p.step(0.7, 0.0);
        max_x = max_x.max(p.pose().x);
    }
    // The robot's front touches the face x = 1: centre at 1 − r, up to a few mm of contact slop.
    assert!(max_x < 1.0 - ROBOT_RADIUS + 0.01, "penetrated: max x = {max_x}");
    assert!(max_x > 1.0 - ROBOT_RADIUS - 0.02, "stopped short: max x = {max_x}");
    let q = p.pose();
    // A frictionless disc pushed head-on is in unstable equilibrium: allow slow sideways creep.
    assert!(q.y.abs() < 0.3 && q.yaw.abs() < 0.05, "head-on push drifted: {q:?}");
}

#[test]
fn slides_along_a_wall_at_an_angle() {
    let scene = wall_scene();
    // Heading 45° into the wall from 0.5 m away.
    let yaw = std::f32::consts::FRAC_PI_4;
    let mut p = Physics::new(&scene, Pose2 { x: 0.3, y: 0.0, yaw }, PhysicsConfig::default());
    let mut laser = Laser::new(&scene);
    for _ in 0..100 {
        p.step(0.4, 0.0);
        let q = p.pose();
        assert!(q.x < 1.0 - ROBOT_RADIUS + 0.012, "passed into the wall: {q:?}");
        // Centre distance to the wall never below the radius (minus slop): the laser agrees.
        laser.scan(q);
        assert!(laser.min_range() > ROBOT_RADIUS - 0.01, "laser min {} at {q:?}", laser.min_range());
    }
    let q = p.pose();
    // 20 s at up to 0.4 m/s: it slid several metres along +y instead of sticking.
    assert!(q.y > 2.0, "did not slide: {q:?}");
}

#[test]
fn same_commands_same_bits() {
    let scene = wall_scene();
    let run = || {
        let mut p = Physics::new(&scene, Pose2 { x: 0.0, y: 0.2, yaw: 0.3 }, PhysicsConfig::default());
        let mut out = Vec::new();
        for k in 0..80 {
            p.step(0.2 + 0.1 * (k % 3) as f32, 0.5 * ((k % 5) as f32 - 2.0));
            let q = p.pose();
            out.extend([q.x.to_bits(), q.y.to_bits(), q.yaw.to_bits()]);
        }
        out
    };
    assert_eq!(run(), run());
}
