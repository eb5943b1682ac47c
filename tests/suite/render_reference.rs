//! The analytic CPU renderer against per-pixel parry3d ray casts.
//!
//! Both are exact, so they must agree to float rounding except where a pixel
//! centre lies within rounding of a silhouette or face boundary; we allow
//! 0.05 % such pixels and require 1 mm elsewhere.

use navrl::render::scenes::{free_poses, room, room_without_floor};
use navrl::render::{CameraModel, CpuRenderer, DepthRenderer, RefRenderer};
use navrl::sim::{Pose2, Scene};

fn compare(scene: &Scene, cam: &CameraModel, poses: &[Pose2]) -> (usize, usize, f32) {
    let (mut cpu, mut reference) = (CpuRenderer::new(), RefRenderer::new());
    let (bad, n, _) = crate::common::compare(&mut cpu, &mut reference, scene, cam, poses, 1e-3);
    // Worst difference, for the log.
    let n_img = poses.len() * cam.pixels();
    let (mut a, mut b) = (vec![0.0; n_img], vec![0.0; n_img]);
    cpu.render(cam, poses, &mut a).unwrap();
    reference.render(cam, poses, &mut b).unwrap();
    let worst = a.iter().zip(&b).map(|(x, y): (&f32, &f32)| (x - y).abs()).fold(0.0, f32::max);
    (bad, n, worst)
}

#[test]
fn cpu_matches_parry_ray_casts() {
    for (name, scene) in [("room", room()), ("room without floor", room_without_floor())] {
        let cam = CameraModel::turtlebot(80, 64);
        let poses = free_poses(&scene, 24, 0.2, 11);
        let (bad, n, worst) = compare(&scene, &cam, &poses);
        println!("{name}: {bad} of {n} pixels differ by > 1 mm (worst {worst:.4} m)");
        assert!(bad as f64 <= 5e-4 * n as f64, "{name}: {bad} of {n} pixels differ by > 1 mm");
    }
}

#[test]
fn cpu_matches_parry_at_160x128_and_odd_sizes() {
    let scene = room();
    for (w, h) in [(160, 128), (37, 23)] {
        let cam = CameraModel::turtlebot(w, h);
        let poses = free_poses(&scene, 6, 0.2, 5);
        let (bad, n, worst) = compare(&scene, &cam, &poses);
        println!("{w}x{h}: {bad} of {n} pixels differ by > 1 mm (worst {worst:.4} m)");
        assert!(bad as f64 <= 5e-4 * n as f64, "{w}x{h}: {bad} of {n}");
    }
}

#[test]
fn near_plane_cut_matches_parry() {
    // Cameras standing inside solids' footprints, close to walls: the near-plane rules.
    let scene = room();
    let mut cam = CameraModel::turtlebot(80, 64);
    cam.near = 0.3;
    let poses: Vec<Pose2> = free_poses(&scene, 12, 0.0, 3);
    let (bad, n, worst) = compare(&scene, &cam, &poses);
    println!("near 0.3: {bad} of {n} pixels differ (worst {worst:.4} m)");
    assert!(bad as f64 <= 5e-4 * n as f64, "{bad} of {n}");
}
