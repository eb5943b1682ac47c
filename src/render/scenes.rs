//! Hand-made scenes and pose samplers for renderer tests and benchmarks.
//!
//! They exercise every case the renderers distinguish: walls seen face-on
//! and at grazing angles, yawed boxes, a box low enough that its top is
//! visible, a table top whose underside is visible (camera below its bottom),
//! vertical cylinders, a sphere on the floor and one floating, and objects
//! beyond the far limit.

use crate::sim::{Pose2, Scene, Shape, Solid};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

fn cuboid(c: [f32; 3], h: [f32; 3], yaw: f32) -> Solid {
    Solid { shape: Shape::Cuboid { half_extents: h }, center: c, yaw }
}

fn cylinder(c: [f32; 3], radius: f32, half_height: f32) -> Solid {
    Solid { shape: Shape::Cylinder { radius, half_height }, center: c, yaw: 0.0 }
}

fn sphere(c: [f32; 3], radius: f32) -> Solid {
    Solid { shape: Shape::Sphere { radius }, center: c, yaw: 0.0 }
}

/// A walled 6 m × 6 m room with one of every obstacle kind (24 solids).
pub fn room() -> Scene {
    let (a, t, wh) = (3.0f32, 0.05, 0.5);
    let mut solids = vec![
        cuboid([0.0, a + t, wh], [a + 2.0 * t, t, wh], 0.0),
        cuboid([0.0, -a - t, wh], [a + 2.0 * t, t, wh], 0.0),
        cuboid([a + t, 0.0, wh], [t, a, wh], 0.0),
        cuboid([-a - t, 0.0, wh], [t, a, wh], 0.0),
        // Yawed box, taller than the camera.
        cuboid([1.5, 1.2, 0.4], [0.3, 0.2, 0.4], 0.6),
        // Low box: its top (0.15 m) is below the camera (0.30 m).
        cuboid([-1.2, 1.6, 0.075], [0.35, 0.25, 0.075], -0.3),
        // L-wall.
        cuboid([-1.8, -1.5, 0.4], [0.6, 0.05, 0.4], 0.2),
        cuboid([-2.35, -1.0, 0.4], [0.05, 0.5, 0.4], 0.2),
        // Cylinders: a post, a drum, a thin pole.
        cylinder([0.8, -1.6, 0.5], 0.15, 0.5),
        cylinder([2.2, -0.6, 0.3], 0.4, 0.3),
        cylinder([-0.4, 2.4, 0.9], 0.03, 0.9),
        // Spheres: on the floor and floating above the camera.
        sphere([0.3, 0.9, 0.25], 0.25),
        sphere([-1.5, 0.2, 0.9], 0.2),
        // A high box the camera passes under only in its own footprint's shadow.
        cuboid([2.3, 2.3, 1.2], [0.4, 0.4, 0.05], 0.0),
    ];
    // A table: top at 0.70–0.74 m on four legs; its underside is visible.
    let (tx, ty) = (0.4f32, -0.4f32);
    solids.push(cuboid([tx, ty, 0.72], [0.5, 0.35, 0.02], 0.25));
    let (s, c) = 0.25f32.sin_cos();
    for (lx, ly) in [(0.45, 0.3), (-0.45, 0.3), (0.45, -0.3), (-0.45, -0.3)] {
        solids.push(cylinder([tx + c * lx - s * ly, ty + s * lx + c * ly, 0.35], 0.025, 0.35));
    }
    // Sparse far objects (beyond 8 m from most poses: exercise the far limit), outside the walls.
    solids.push(cuboid([9.0, 0.0, 0.5], [0.5, 3.0, 0.5], 0.0));
    solids.push(cylinder([-8.5, 4.0, 0.5], 0.5, 0.5));
    solids.push(sphere([0.0, 10.0, 1.0], 1.0));
    solids.push(cuboid([0.0, -2.8, 0.25], [0.2, 0.1, 0.25], 1.0));
    Scene { bounds: [-3.1, -3.1, 3.1, 3.1], solids, floor: true }
}

/// The same room without the floor (tests faces without the floor hiding them).
pub fn room_without_floor() -> Scene {
    Scene { floor: false, ..room() }
}

fn bottom(s: &Solid) -> f32 {
    match s.shape {
        Shape::Cuboid { half_extents } => s.center[2] - half_extents[2],
        Shape::Cylinder { half_height, .. } => s.center[2] - half_height,
        Shape::Sphere { radius } => s.center[2] - radius,
    }
}

/// Distance from (x, y) to a solid's footprint (0 inside).
pub fn footprint_distance(s: &Solid, x: f32, y: f32) -> f32 {
    let (dx, dy) = (x - s.center[0], y - s.center[1]);
    match s.shape {
        Shape::Cuboid { half_extents: [hx, hy, _] } => {
            let (sn, cs) = s.yaw.sin_cos();
            let (lx, ly) = ((cs * dx + sn * dy).abs() - hx, (-sn * dx + cs * dy).abs() - hy);
            (lx.max(0.0).powi(2) + ly.max(0.0).powi(2)).sqrt()
        }
        Shape::Cylinder { radius, .. } | Shape::Sphere { radius } => ((dx * dx + dy * dy).sqrt() - radius).max(0.0),
    }
}

/// `n` seeded poses inside `scene.bounds` whose robot disc (radius `clearance`)
/// touches no solid reaching below 0.5 m: what a driving robot can actually
/// see from, including from under a table top.
pub fn free_poses(scene: &Scene, n: usize, clearance: f32, seed: u64) -> Vec<Pose2> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let [x0, y0, x1, y1] = scene.bounds;
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let p = Pose2 {
            x: rng.random_range(x0..x1),
            y: rng.random_range(y0..y1),
            yaw: rng.random_range(-std::f32::consts::PI..std::f32::consts::PI),
        };
        if scene.solids.iter().all(|s| bottom(s) >= 0.5 || footprint_distance(s, p.x, p.y) > clearance) {
            out.push(p);
        }
    }
    out
}
