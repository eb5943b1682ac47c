//! `navrl prune`: a finished run loses its `previous` checkpoint and the replay buffer of
//! `latest` and evaluates exactly as before; an unfinished run is skipped unless asked; a corrupt
//! `latest` keeps everything; resuming a pruned checkpoint warns that it is not bit-exact.

use std::path::{Path, PathBuf};

use navrl::train;

use crate::common::{flip_a_byte, navrl, navrl_ok, navrl_stdout, stderr, stdout, tiny_resumable, train_opts};

/// A run of [`tiny_resumable`] under `dir` trained to its budget in two sessions, so that it has both
/// checkpoint slots.
fn finished_run(dir: &Path) -> PathBuf {
    let run = dir.join("run");
    train::train(&tiny_resumable(dir), &train_opts(run.clone(), Some(1))).unwrap();
    train::resume(&run, &train_opts(run.clone(), None)).unwrap();
    run
}

/// `obstacles_eval`'s trajectories from `run`'s checkpoint, 3 episodes, written under `out`.
fn trajectories(dir: &Path, run: &Path, out: &str) -> Vec<u8> {
    let out = dir.join(out);
    navrl_ok(
        dir,
        &["eval", "--world", "obstacles_eval", "--episodes", "3", "--checkpoint", run.to_str().unwrap(), "--out", out.to_str().unwrap()],
    );
    std::fs::read(out.join("trajectories.csv")).unwrap()
}

#[test]
fn a_pruned_run_keeps_its_weights_and_evaluates_as_before() {
    let tmp = tempfile::tempdir().unwrap();
    let run = finished_run(tmp.path());
    let (ckpts, arg) = (run.join("checkpoints"), run.to_str().unwrap());
    let (previous, replay) = (ckpts.join("previous"), ckpts.join("latest/agent/replay.bin"));
    assert!(previous.join("loop.json").is_file() && replay.is_file(), "two sessions leave both slots, with replay");
    let before = trajectories(tmp.path(), &run, "before");

    let dry = navrl_stdout(tmp.path(), &["prune", "--dry-run", arg]);
    assert!(dry.contains("would remove checkpoints/previous (") && dry.contains("checkpoints/latest/agent/replay.bin ("), "{dry}");
    assert!(previous.is_dir() && replay.is_file(), "a dry run removes nothing");

    let out = navrl_stdout(tmp.path(), &["prune", arg]);
    assert!(out.contains("removed checkpoints/previous (") && out.contains("freed ") && out.contains("in 1 run(s)"), "{out}");
    assert!(!previous.exists() && !replay.exists());
    let left: Vec<String> = std::fs::read_dir(&ckpts).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(left, ["latest"], "no tmp-* left behind");
    train::checkpoint::verify_checkpoint(&ckpts.join("latest")).unwrap();
    assert_eq!(trajectories(tmp.path(), &run, "after"), before, "the same weights act the same");
    assert!(navrl_stdout(tmp.path(), &["prune", arg]).contains("nothing to prune"));
}

#[test]
fn an_unfinished_run_is_skipped_unless_asked_and_its_resume_warns() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    train::train(&tiny_resumable(tmp.path()), &train_opts(run.clone(), Some(1))).unwrap();
    let replay = run.join("checkpoints/latest/agent/replay.bin");
    let out = navrl_ok(tmp.path(), &["prune", run.to_str().unwrap()]);
    assert!(stderr(&out).contains("skipped, its summary.json says it stopped: interrupted"), "{}", stderr(&out));
    assert!(replay.is_file(), "a skipped run keeps its replay");

    navrl_ok(tmp.path(), &["prune", "--unfinished", run.to_str().unwrap()]);
    assert!(!replay.exists());
    let resumed = train::resume(&run, &train_opts(run.clone(), Some(1))).unwrap();
    assert_eq!(resumed.summary.episodes, 2);
    assert!(resumed.warnings.iter().any(|w| w.contains("holds no replay buffer") && w.contains("not bit-exact")), "{:?}", resumed.warnings);
}

#[test]
fn a_corrupt_latest_or_a_stranger_directory_is_refused_and_left_whole() {
    let tmp = tempfile::tempdir().unwrap();
    let run = finished_run(tmp.path());
    flip_a_byte(&run.join("checkpoints/latest/agent/learner/online.safetensors"));

    let stranger = tmp.path().join("notes");
    std::fs::create_dir(&stranger).unwrap();
    let out = navrl(tmp.path(), &["prune", run.to_str().unwrap(), stranger.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("online.safetensors") && err.contains("left whole"), "{err}");
    assert!(err.contains("notes: not a run directory"), "{err}");
    // A run whose checkpoints were deleted by hand has nothing left to prune, which is no error.
    let bare = tmp.path().join("bare");
    std::fs::create_dir(&bare).unwrap();
    std::fs::copy(run.join("config.toml"), bare.join("config.toml")).unwrap();
    assert!(navrl_stdout(tmp.path(), &["prune", bare.to_str().unwrap()]).contains("bare: nothing to prune (no checkpoints/)"));
    assert!(err.contains("2 of 2 run(s) could not be pruned"), "{err}");
    assert!(stdout(&out).contains("freed 0.0 kB in 0 run(s)"), "{}", stdout(&out));
    assert!(run.join("checkpoints/previous/loop.json").is_file() && run.join("checkpoints/latest/agent/replay.bin").is_file());
}
