//! The wgpu renderer against the CPU renderer, on hand-made scenes (and on
//! every world under worlds/ in `render_worlds.rs`).
//!
//! Tolerance: ≥ 99.9 % of pixels within 1 cm. Why this is the right bar:
//! - cylinders and spheres are meshes whose surface is within 0.5 mm of the
//!   true one (`mesh::SURFACE_TOL`); at incidence θ that is a depth error of
//!   ≈ 0.5 mm / cos θ, under 1 cm except at the outermost ~0.1 % of a
//!   silhouette's width;
//! - rasterisation decides coverage at pixel centres with sub-pixel fixed-point
//!   snapping (8 bits on Vulkan), so a pixel whose centre lies within ~1/256 px
//!   of a silhouette or of a crease can land on either side; its depth is then
//!   that of the neighbouring surface, possibly metres away;
//! - everywhere else both renderers compute the same affine z-depth in f32, so
//!   interior errors are ~1e-5 m. The test also asserts this (median error).
//!
//! The wgpu test needs an adapter. CI exports NAVRL_REQUIRE_WGPU=1 and lavapipe
//! is installed, so it runs there and fails loudly without an adapter;
//! elsewhere it is skipped with a printed notice.

use navrl::render::scenes::{free_poses, room, room_without_floor};
use navrl::render::{make_renderer, CameraModel, CpuRenderer, DepthRenderer, RendererKind, WgpuRenderer};
use navrl::sim::{Pose2, Scene};

/// The wgpu renderer, or None (with a notice) when there is no adapter and none is required.
pub fn wgpu_or_skip(test: &str) -> Option<WgpuRenderer> {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        let dir = tempfile::tempdir().expect("temp dir").keep();
        std::env::set_var("XDG_RUNTIME_DIR", dir);
    }
    match WgpuRenderer::new() {
        Ok(r) => Some(r),
        Err(e) if std::env::var("NAVRL_REQUIRE_WGPU").as_deref() == Ok("1") => {
            panic!("{test}: NAVRL_REQUIRE_WGPU=1 but no wgpu adapter: {e}")
        }
        Err(e) => {
            eprintln!("NOTICE: {test} skipped: no wgpu adapter ({e}); set NAVRL_REQUIRE_WGPU=1 to make this fail");
            None
        }
    }
}

/// (pixels off by > 1 cm, pixels, median absolute error of hits both see).
fn agreement(gpu: &mut WgpuRenderer, scene: &Scene, cam: &CameraModel, poses: &[Pose2]) -> (usize, usize, f32) {
    let mut cpu = CpuRenderer::new();
    cpu.set_scene(scene).unwrap();
    gpu.set_scene(scene).unwrap();
    let n = poses.len() * cam.pixels();
    let (mut a, mut b) = (vec![0.0; n], vec![-1.0; n]);
    cpu.render(cam, poses, &mut a).unwrap();
    gpu.render(cam, poses, &mut b).unwrap();
    let bad = a.iter().zip(&b).filter(|(x, y)| (*x - *y).abs() > 0.01).count();
    let mut both: Vec<f32> = a.iter().zip(&b).filter(|(x, y)| **x > 0.0 && **y > 0.0).map(|(x, y)| (x - y).abs()).collect();
    both.sort_by(f32::total_cmp);
    (bad, n, both.get(both.len() / 2).copied().unwrap_or(0.0))
}

#[test]
fn wgpu_agrees_with_cpu_on_hand_made_scenes() {
    let Some(mut gpu) = wgpu_or_skip("wgpu_agrees_with_cpu_on_hand_made_scenes") else { return };
    println!("renderer: {}", gpu.name());
    for (name, scene) in [("room", room()), ("room without floor", room_without_floor())] {
        for (w, h, views) in [(80, 64, 96), (160, 128, 24)] {
            let cam = CameraModel::turtlebot(w, h);
            let poses = free_poses(&scene, views, 0.2, 42);
            let (bad, n, median) = agreement(&mut gpu, &scene, &cam, &poses);
            println!("{name} {w}x{h}: {bad} of {n} pixels off by > 1 cm ({:.4} %), median error {median:.2e} m",
                100.0 * bad as f64 / n as f64);
            assert!(bad as f64 <= 1e-3 * n as f64, "{name} {w}x{h}: {bad} of {n} pixels off by > 1 cm");
            assert!(median < 1e-3, "{name} {w}x{h}: median error {median} m");
        }
    }
}

#[test]
fn wgpu_batches_match_single_views() {
    let Some(mut gpu) = wgpu_or_skip("wgpu_batches_match_single_views") else { return };
    let scene = room();
    gpu.set_scene(&scene).unwrap();
    let cam = CameraModel::turtlebot(80, 64);
    let poses = free_poses(&scene, 9, 0.2, 1);
    let mut batch = vec![0.0; 9 * cam.pixels()];
    gpu.render(&cam, &poses, &mut batch).unwrap();
    for (k, p) in poses.iter().enumerate() {
        let mut one = vec![0.0; cam.pixels()];
        gpu.render(&cam, &[*p], &mut one).unwrap();
        // Not bit-equal: attribute interpolation depends on the tile's window offset by an ulp or so.
        let worst = one.iter().zip(&batch[k * cam.pixels()..]).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        assert!(worst < 1e-4, "view {k}: a batch of 9 and a single render differ by {worst} m");
    }
    // Then a different size on the same renderer (targets rebuilt), and the far limit honoured.
    let mut cam2 = CameraModel::turtlebot(33, 17);
    cam2.max_range = 2.0;
    let mut out = vec![0.0; 3 * cam2.pixels()];
    gpu.render(&cam2, &poses[..3], &mut out).unwrap();
    assert!(out.iter().all(|&z| z == 0.0 || (cam2.near..=2.0).contains(&z)));
    assert!(out.iter().all(|z| !z.is_nan()));
}

#[test]
fn auto_says_which_renderer_it_picked() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() {
        std::env::set_var("XDG_RUNTIME_DIR", tempfile::tempdir().unwrap().keep());
    }
    let r = make_renderer(RendererKind::Auto).unwrap();
    let name = r.name();
    println!("auto picked: {name}");
    assert!(name == "cpu" || name.starts_with("wgpu ("), "{name}");
    if std::env::var("NAVRL_REQUIRE_WGPU").as_deref() == Ok("1") {
        assert!(name.starts_with("wgpu ("), "NAVRL_REQUIRE_WGPU=1 but auto picked {name}");
    }
    assert_eq!(make_renderer(RendererKind::Cpu).unwrap().name(), "cpu");
    assert!("gpu".parse::<RendererKind>().is_err());
}
