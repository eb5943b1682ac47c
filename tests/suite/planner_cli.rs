//! `navrl plan` smoke tests in a temporary directory.

use std::ffi::OsStr;

use crate::common::{navrl, navrl_stdout, stderr};

#[test]
fn plan_draws_png_and_all_writes_eval_json() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("traj.png");
    let args = ["plan", "--world", "navigation_eval", "--start", "0", "--goal", "0", "--out"].map(OsStr::new);
    let stdout = navrl_stdout(dir.path(), &[&args[..], &[png.as_os_str()]].concat());
    assert!(stdout.contains("given the map"), "{stdout}");
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (480, 480));

    let args = ["plan", "--world", "navigation_eval", "--all", "--episodes", "3", "--json", "--out-dir"].map(OsStr::new);
    let stdout = navrl_stdout(dir.path(), &[&args[..], &[dir.path().as_os_str()]].concat());
    let last: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    assert_eq!(last["episodes"], 3);
    assert_eq!(last["policy"], "baseline");
    let written: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.path().join("eval.json")).unwrap()).unwrap();
    assert_eq!(written["trajectories_csv"], "trajectories.csv");
    let csv = std::fs::read_to_string(dir.path().join("trajectories.csv")).unwrap();
    assert!(csv.starts_with("episode,step,x,y,yaw,action,collided,goal_reached,goal_x,goal_y\n"));
}

#[test]
fn plan_rejects_bad_indices_and_goalless_worlds() {
    let dir = tempfile::tempdir().unwrap();
    let out = navrl(dir.path(), &["plan", "--world", "navigation_eval", "--start", "99"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("out of range"));
    let out = navrl(dir.path(), &["plan", "--world", "circuit"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("no goals"));
}
