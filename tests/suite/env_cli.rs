//! `navrl bench env` smoke test in a temporary directory.

use crate::common::{navrl, navrl_stdout, stderr, stdout};

#[test]
fn bench_env_prints_json_last() {
    let dir = tempfile::tempdir().unwrap();
    let stdout =
        navrl_stdout(dir.path(), &["bench", "env", "--world", "circuit", "--steps", "50", "--envs", "2", "--threads", "2", "--json"]);
    let last = stdout.lines().last().unwrap();
    let v: serde_json::Value = serde_json::from_str(last).unwrap();
    assert_eq!(v["bench"], "env");
    assert_eq!(v["world"], "circuit");
    assert_eq!(v["envs"], 2);
    assert_eq!(v["steps"], 50);
    assert!(v["env_steps_per_s"].as_f64().unwrap() > 0.0);
    let split: f64 = ["physics_s", "render_s", "laser_s", "other_s"].iter().map(|k| v[k].as_f64().unwrap()).sum();
    assert!((split - v["wall_s"].as_f64().unwrap()).abs() < 1e-3 + 0.01 * split, "{v}");
    // Nothing written to the working directory.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn bench_env_rejects_bad_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| navrl(dir.path(), &[&["bench", "env"], args].concat());
    let out = run(&["--size", "80by64"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--size"));
    let out = run(&["--world", "no_such_world"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no_such_world"));
    let out = run(&["--help"]);
    let help = stdout(&out);
    assert!(help.contains("--envs") && help.contains("[default: 80x64]"), "{help}");
}
