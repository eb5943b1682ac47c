//! `navrl bench env` smoke test in a temporary directory.

use std::process::Command;

#[test]
fn bench_env_prints_json_last() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_navrl"))
        .current_dir(dir.path())
        .args(["bench", "env", "--world", "circuit", "--steps", "50", "--envs", "2", "--threads", "2", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8(out.stdout).unwrap();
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
    let run = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_navrl")).args(["bench", "env"]).args(args).output().unwrap();
    let out = run(&["--size", "80by64"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--size"));
    let out = run(&["--world", "no_such_world"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no_such_world"));
    let out = run(&["--help"]);
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(help.contains("--envs") && help.contains("[default: 80x64]"), "{help}");
}
