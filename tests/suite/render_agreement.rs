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
use navrl::render::{make_renderer, CameraModel, CpuRenderer, DepthRenderer, RendererKind};

use crate::common::{compare, ensure_xdg_runtime_dir, wgpu_or_skip};

#[test]
fn wgpu_agrees_with_cpu_on_hand_made_scenes() {
    let Some(mut gpu) = wgpu_or_skip("wgpu_agrees_with_cpu_on_hand_made_scenes") else { return };
    println!("renderer: {}", gpu.name());
    for (name, scene) in [("room", room()), ("room without floor", room_without_floor())] {
        for (w, h, views) in [(80, 64, 96), (160, 128, 24)] {
            let cam = CameraModel::turtlebot(w, h);
            let poses = free_poses(&scene, views, 0.2, 42);
            let (bad, n, median) = compare(&mut CpuRenderer::new(), &mut gpu, &scene, &cam, &poses, 0.01);
            println!(
                "{name} {w}x{h}: {bad} of {n} pixels off by > 1 cm ({:.4} %), median error {median:.2e} m",
                100.0 * bad as f64 / n as f64
            );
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
    ensure_xdg_runtime_dir();
    let r = make_renderer(RendererKind::Auto).unwrap();
    let name = r.name();
    println!("auto picked: {name}");
    assert!(name.starts_with("cpu (auto: ") || name.starts_with("wgpu ("), "{name}");
    match navrl::render::WgpuRenderer::new() {
        // auto prefers the CPU renderer over a software adapter, says so in a few words,
        // and names the adapter in the detail.
        Ok(gpu) if gpu.is_software() => {
            assert_eq!(name, "cpu (auto: software GPU adapter only)");
            assert!(r.detail().unwrap().contains(&gpu.name()), "{:?}", r.detail());
        }
        Ok(gpu) => assert_eq!(name, gpu.name()),
        Err(_) => {
            assert!(std::env::var("NAVRL_REQUIRE_WGPU").as_deref() != Ok("1"), "NAVRL_REQUIRE_WGPU=1 but no adapter");
            assert_eq!(name, "cpu (auto: no GPU adapter)");
            assert!(r.detail().unwrap().contains("no adapter"), "{:?}", r.detail());
        }
    }
    assert_eq!(make_renderer(RendererKind::Cpu).unwrap().name(), "cpu");
    assert!("gpu".parse::<RendererKind>().is_err());
}
