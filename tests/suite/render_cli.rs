//! `navrl render` smoke tests in a temporary directory.

use crate::common::navrl;

#[test]
fn render_writes_depth_and_map_pngs() {
    let tmp = tempfile::tempdir().unwrap();
    let world = concat!(env!("CARGO_MANIFEST_DIR"), "/worlds/obstacles.toml");
    let out = navrl(
        tmp.path(),
        &[
            "render",
            "--world",
            world,
            "--start",
            "2",
            "--renderer",
            "cpu",
            "--size",
            "80x64",
            "--scale",
            "3",
            "--out",
            "d/depth.png",
            "--map",
            "map.png",
        ],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("renderer cpu"), "{stdout}");
    let depth = image::open(tmp.path().join("d/depth.png")).unwrap().to_luma8();
    assert_eq!(depth.dimensions(), (240, 192));
    // Bottom rows see the floor (bright), the top row sees nothing or a wall; never all black.
    assert!(depth.get_pixel(120, 191)[0] > 100);
    let map = image::open(tmp.path().join("map.png")).unwrap().to_rgb8();
    assert!(map.width() > 100 && map.height() > 100);
    // The robot (orange) is drawn.
    assert!(map.pixels().any(|p| p.0 == [240, 150, 0]));
}

#[test]
fn render_xtion_profile_and_auto_renderer() {
    let tmp = tempfile::tempdir().unwrap();
    let out = navrl(tmp.path(), &["render", "--world", "circuit", "--profile", "xtion", "--size", "40x32", "--out", "x.png"]);
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("renderer cpu") || stdout.contains("renderer wgpu ("), "{stdout}");
    assert!(tmp.path().join("x.png").exists());
    // The renderer is one short line; the long reason for `auto`'s choice only with --verbose.
    let line = stdout.lines().find(|l| l.contains("renderer ")).unwrap();
    assert!(line.len() < 120 && !line.contains("rasteriser"), "{line}");
    let out = navrl(tmp.path(), &["render", "--world", "circuit", "--size", "40x32", "--out", "x.png", "--verbose"]);
    let verbose = String::from_utf8_lossy(&out.stdout);
    if verbose.contains("renderer cpu (auto") {
        assert!(verbose.lines().any(|l| l.starts_with("renderer: ") && l.contains("wgpu")), "{verbose}");
    }
}

#[test]
fn render_reports_bad_arguments() {
    let tmp = tempfile::tempdir().unwrap();
    for (args, needle) in [
        (vec!["render", "--world", "obstacles", "--size", "80by64", "--out", "a.png"], "--size"),
        (vec!["render", "--world", "obstacles", "--start", "999", "--out", "a.png"], "--start 999"),
        (vec!["render", "--world", "obstacles", "--renderer", "gpu", "--out", "a.png"], "renderer `gpu`"),
        (vec!["render", "--world", "no_such_world", "--out", "a.png"], "no_such_world"),
    ] {
        let out = navrl(tmp.path(), &args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!tmp.path().join("a.png").exists());
    }
}
