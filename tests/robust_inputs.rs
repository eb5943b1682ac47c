//! Issue 15 "never abort, never lie": degenerate arguments and inputs the machine cannot
//! hold give a clear error (exit 2) instead of a silent result, a panic (101) or an abort (134).

use std::path::Path;
use std::process::{Command, Output};

fn run(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_navrl")).args(args).current_dir(dir).output().expect("runs navrl")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A tiny obstacle-avoidance config (as tests/train_resume.rs's TINY), `extra` lines appended
/// to its `[agent]` table by replacing `threads = 1`.
const TINY: &str = r#"
[env]
world = "obstacles"
reward = "simple"
width = 36
height = 36
renderer = "cpu"

[agent]
algo = "rainbow"
hidden = 16
atoms = 11
batch = 8
buffer = 600
initial_random_steps = 40
learn_every = 2
threads = 1

[train]
env_steps = 240
seed = 7
checkpoint_every = 0
"#;

#[test]
fn zero_counts_are_errors_not_empty_results() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    for args in [
        &["plan", "--world", "circuit", "--all", "--episodes", "0"][..],
        &["eval", "--world", "circuit", "--policy", "random", "--envs", "0"][..],
        &["eval", "--world", "circuit", "--policy", "random", "--episodes", "0"][..],
        &["train", "--config", "quick", "--session-episodes", "0"][..],
    ] {
        let out = run(dir, args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        let flag = args[args.len() - 2];
        assert!(err.contains(flag) && err.contains("must be at least 1"), "{args:?}: {err}");
    }
    assert!(!dir.join("runs").exists(), "nothing was written");
}

#[test]
fn a_warm_up_longer_than_the_step_budget_is_warned_about() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let text = TINY.replace("initial_random_steps = 40", "initial_random_steps = 240").replace("env_steps = 240", "env_steps = 60");
    std::fs::write(dir.join("warm.toml"), text).unwrap();
    let out = run(dir, &["train", "--config", "warm.toml", "--quiet", "--out", "run"]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("warning: agent.initial_random_steps = 240 is at least the whole train.env_steps = 60"), "{err}");

    std::fs::write(dir.join("fine.toml"), TINY.replace("env_steps = 240", "env_steps = 60")).unwrap();
    let out = run(dir, &["train", "--config", "fine.toml", "--quiet", "--out", "run2"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!stderr(&out).contains("warning"), "{}", stderr(&out));
}
