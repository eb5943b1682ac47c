//! Helpers shared by the render_* tests (a directory, so cargo does not build it as a test of its own).
use navrl::render::{CameraModel, DepthRenderer, WgpuRenderer};
use navrl::sim::{Pose2, Scene};

/// The wgpu renderer, or None (with a notice) when there is no adapter and none is required.
/// CI exports NAVRL_REQUIRE_WGPU=1, so there a missing adapter fails loudly.
#[allow(dead_code)]
pub fn wgpu_or_skip(test: &str) -> Option<WgpuRenderer> {
    navrl::render::wgpu::ensure_xdg_runtime_dir();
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

/// Renders `poses` with both; returns (pixels differing by more than `tol`,
/// pixels, median absolute difference over pixels where both see a surface).
#[allow(dead_code)]
pub fn compare(
    a: &mut dyn DepthRenderer,
    b: &mut dyn DepthRenderer,
    scene: &Scene,
    cam: &CameraModel,
    poses: &[Pose2],
    tol: f32,
) -> (usize, usize, f32) {
    a.set_scene(scene).unwrap();
    b.set_scene(scene).unwrap();
    let n = poses.len() * cam.pixels();
    let (mut x, mut y) = (vec![0.0f32; n], vec![-1.0f32; n]);
    a.render(cam, poses, &mut x).unwrap();
    b.render(cam, poses, &mut y).unwrap();
    let bad = x.iter().zip(&y).filter(|(p, q)| (**p - **q).abs() > tol).count();
    let mut both: Vec<f32> = x.iter().zip(&y).filter(|(p, q)| **p > 0.0 && **q > 0.0).map(|(p, q)| (p - q).abs()).collect();
    both.sort_by(f32::total_cmp);
    (bad, n, both.get(both.len() / 2).copied().unwrap_or(0.0))
}
