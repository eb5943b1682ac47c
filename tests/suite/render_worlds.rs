//! Both renderers on every world under worlds/, from every start pose and
//! from seeded free poses: ≥ 99.9 % of pixels within 1 cm (the tolerance is
//! justified in `render_agreement.rs`). Also checks the CPU renderer against
//! parry3d ray casts on each world.

use navrl::render::scenes::free_poses;
use navrl::render::{CameraModel, CpuRenderer, RefRenderer};
use navrl::sim::{Pose2, World};

use crate::common::{compare, wgpu_or_skip};

fn worlds() -> Vec<World> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .expect("worlds/ exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    names.sort();
    assert!(!names.is_empty(), "no worlds under {}", dir.display());
    names.iter().map(|p| World::load(p.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"))).collect()
}

fn poses(world: &World, n: usize) -> Vec<Pose2> {
    let mut p = world.starts.clone();
    p.extend(free_poses(&world.scene, n, 0.2, 17));
    p
}

#[test]
fn wgpu_agrees_with_cpu_on_every_world() {
    let Some(mut gpu) = wgpu_or_skip("wgpu_agrees_with_cpu_on_every_world") else { return };
    for world in worlds() {
        let mut cpu = CpuRenderer::new();
        for (w, h, extra) in [(80, 64, 48), (160, 128, 8)] {
            let cam = CameraModel::turtlebot(w, h);
            let poses = poses(&world, extra);
            let (bad, n, median) = compare(&mut cpu, &mut gpu, &world.scene, &cam, &poses, 0.01);
            println!("{} {w}x{h}: {bad} of {n} pixels off by > 1 cm, median error {median:.2e} m", world.name);
            assert!(bad as f64 <= 1e-3 * n as f64, "{} {w}x{h}: {bad} of {n} pixels off by > 1 cm", world.name);
            assert!(median < 1e-3, "{}: median error {median}", world.name);
        }
    }
}

#[test]
fn cpu_agrees_with_parry_on_every_world() {
    for world in worlds() {
        let cam = CameraModel::turtlebot(80, 64);
        let poses = poses(&world, 8);
        let (bad, n, _) = compare(&mut CpuRenderer::new(), &mut RefRenderer::new(), &world.scene, &cam, &poses, 1e-3);
        println!("{}: {bad} of {n} pixels differ from parry by > 1 mm", world.name);
        assert!(bad as f64 <= 5e-4 * n as f64, "{}: {bad} of {n}", world.name);
    }
}
