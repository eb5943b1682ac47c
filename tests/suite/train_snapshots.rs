//! `[train] snapshot_every`: weights kept every N episodes as `checkpoints/ep<N>/`, equal to
//! those of a run stopped at that episode, without changing the run; a resumed run rewrites
//! them bit for bit; `navrl eval` of a snapshot (or of several, as an ensemble) writes beside it.

use std::path::Path;

use navrl::checkpoint::{snapshot_episodes, verify_checkpoint};
use navrl::config::Config;
use navrl::train;

use crate::common::{episode_rows, navrl, navrl_ok, stderr, tiny_toml, train_opts, write_config};

const LEARNER_FILES: [&str; 3] = ["online.safetensors", "target.safetensors", "optimizer.safetensors"];

fn tiny(dir: &Path, snapshot_every: Option<u64>) -> Config {
    let edit = match snapshot_every {
        Some(n) => format!("checkpoint_every = 0\nsnapshot_every = {n}"),
        None => "checkpoint_every = 0".into(),
    };
    write_config(dir, "tiny_d3qn.toml", &tiny_toml("d3qn", &[("checkpoint_every = 0", &edit)]))
}

fn learner_file(checkpoint: &Path, name: &str) -> Vec<u8> {
    std::fs::read(checkpoint.join("agent/learner").join(name)).unwrap()
}

/// The snapshots of `run`, by episode.
fn snapshots(run: &Path) -> Vec<u64> {
    let mut eps: Vec<u64> = std::fs::read_dir(run.join("checkpoints"))
        .unwrap()
        .filter_map(|e| snapshot_episodes(&e.unwrap().file_name().to_string_lossy()))
        .collect();
    eps.sort();
    eps
}

#[test]
fn a_snapshot_holds_the_weights_of_its_episode_and_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (with, without, stopped) = (dir.path().join("with"), dir.path().join("without"), dir.path().join("stopped"));
    let full = train::train(&tiny(dir.path(), Some(2)), &train_opts(with.clone(), None)).unwrap();
    let episodes = full.summary.episodes;
    assert!(episodes >= 5, "the test needs snapshots after learning began: {:?}", full.summary);
    let want: Vec<u64> = (1..=episodes / 2).map(|k| 2 * k).collect();
    assert_eq!(snapshots(&with), want);

    // The same run without snapshots: the same episodes and final weights.
    train::train(&tiny(dir.path(), None), &train_opts(without.clone(), None)).unwrap();
    assert_eq!(episode_rows(&with), episode_rows(&without), "snapshots must not change the run");
    for f in LEARNER_FILES {
        assert_eq!(learner_file(&with.join("checkpoints/latest"), f), learner_file(&without.join("checkpoints/latest"), f), "{f}");
    }

    // Snapshot ep4 is the run stopped after 4 episodes, minus the replay buffer.
    train::train(&tiny(dir.path(), None), &train_opts(stopped.clone(), Some(4))).unwrap();
    let ep4 = with.join("checkpoints/ep4");
    verify_checkpoint(&ep4).unwrap();
    assert!(!ep4.join("agent/replay.bin").exists(), "a snapshot leaves the replay buffer out");
    assert!(stopped.join("checkpoints/latest/agent/replay.bin").exists());
    for f in LEARNER_FILES {
        assert_eq!(learner_file(&ep4, f), learner_file(&stopped.join("checkpoints/latest"), f), "{f} of ep4");
    }
    assert_ne!(learner_file(&ep4, "online.safetensors"), learner_file(&with.join("checkpoints/ep2"), "online.safetensors"));
}

#[test]
fn a_resumed_run_rewrites_its_snapshots_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(dir.path(), Some(2));
    let (a, b) = (dir.path().join("straight"), dir.path().join("split"));
    train::train(&cfg, &train_opts(a.clone(), None)).unwrap();
    // Stop between two snapshots, then continue.
    train::train(&cfg, &train_opts(b.clone(), Some(3))).unwrap();
    assert_eq!(snapshots(&b), [2]);
    train::resume(&b, &train_opts(b.clone(), None)).unwrap();
    assert_eq!(snapshots(&a), snapshots(&b));
    for ep in snapshots(&a) {
        let name = format!("checkpoints/ep{ep}");
        for f in LEARNER_FILES {
            assert_eq!(learner_file(&a.join(&name), f), learner_file(&b.join(&name), f), "{name}: {f}");
        }
    }
}

#[test]
fn snapshot_every_zero_is_refused_naming_the_field() {
    let text = tiny_toml("d3qn", &[("checkpoint_every = 0", "checkpoint_every = 0\nsnapshot_every = 0")]);
    let err = Config::parse(Path::new("cfg/tiny.toml"), &text).unwrap_err().to_string();
    assert!(err.contains("cfg/tiny.toml") && err.contains("train.snapshot_every") && err.contains("at least 1"), "{err}");
}

#[test]
fn evaluating_a_snapshot_writes_beside_it() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    train::train(&tiny(dir.path(), Some(2)), &train_opts(run.clone(), None)).unwrap();
    let args = ["eval", "--checkpoint", "run/checkpoints/ep4", "--world", "obstacles_eval", "--episodes", "2", "--envs", "1"];
    navrl_ok(dir.path(), &args);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("checkpoints/ep4/eval-obstacles_eval/eval.json")).unwrap()).unwrap();
    assert!(json["checkpoint"].as_str().unwrap().ends_with("checkpoints/ep4"), "{}", json["checkpoint"]);
    assert!(!run.join("eval-obstacles_eval").exists(), "the run's own evaluation directory is left to its final checkpoint");

    // Two snapshots as one ensemble: written beside the first, named for the ensemble.
    let args = ["eval", "--checkpoint", "run/checkpoints/ep4", "run/checkpoints/ep2", "--world", "obstacles_eval", "--episodes", "2"];
    navrl_ok(dir.path(), &args);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("checkpoints/ep4/eval-obstacles_eval-ensemble2/eval.json")).unwrap()).unwrap();
    assert!(json["ensemble"][0].as_str().unwrap().ends_with("checkpoints/ep2"), "{}", json["ensemble"]);

    // `--ensemble 3` of the run: its final checkpoint and the two newest snapshots before it
    // (a snapshot at the final checkpoint's episode holds its weights and is left out).
    let episodes = snapshots(&run).last().copied().unwrap();
    let last = navrl::train::checkpoint::read_loop_state(&run.join("checkpoints/latest")).unwrap().episodes;
    let newest_before = if episodes == last { episodes - 2 } else { episodes };
    navrl_ok(dir.path(), &["eval", "--checkpoint", "run", "--ensemble", "3", "--world", "obstacles_eval", "--episodes", "2"]);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("eval-obstacles_eval-ensemble3/eval.json")).unwrap()).unwrap();
    assert!(json["checkpoint"].as_str().unwrap().ends_with("checkpoints/latest"), "{}", json["checkpoint"]);
    let members: Vec<String> = json["ensemble"].as_array().unwrap().iter().map(|m| m.as_str().unwrap().to_string()).collect();
    assert_eq!(members.len(), 2, "{members:?}");
    assert!(members[0].ends_with(&format!("checkpoints/ep{newest_before}")), "{members:?}");
    assert!(members[1].ends_with(&format!("checkpoints/ep{}", newest_before - 2)), "{members:?}");
    assert_eq!(json["ensemble_rule"], "mean-q", "the default rule is recorded");

    // The same members voting: their own directory, the rule in eval.json.
    let vote =
        ["eval", "--checkpoint", "run", "--ensemble", "3", "--ensemble-rule", "vote", "--world", "obstacles_eval", "--episodes", "2"];
    navrl_ok(dir.path(), &vote);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("eval-obstacles_eval-ensemble3-vote/eval.json")).unwrap()).unwrap();
    assert_eq!(json["ensemble_rule"], "vote");
    assert!(run.join("eval-obstacles_eval-ensemble3-vote/trajectories.csv").exists(), "written with its eval.json");
    assert_eq!(json["ensemble"].as_array().unwrap().len(), 2);
    // A rule without an ensemble is refused rather than ignored.
    let out =
        navrl(dir.path(), &["eval", "--checkpoint", "run", "--ensemble-rule", "vote", "--world", "obstacles_eval", "--episodes", "2"]);
    let err = stderr(&out);
    assert!(!out.status.success() && err.contains("--ensemble-rule chooses among several networks"), "{err}");
    // A missing checkpoint is named first: whether it is an ensemble is only known once it is read.
    let out = navrl(dir.path(), &["eval", "--checkpoint", "no-such-run", "--ensemble-rule", "vote", "--world", "obstacles_eval"]);
    let err = stderr(&out);
    assert!(!out.status.success() && err.contains("no-such-run"), "{err}");

    // More members than the run kept snapshots: refused, saying how many it has.
    let out = navrl(dir.path(), &["eval", "--checkpoint", "run", "--ensemble", "50", "--world", "obstacles_eval", "--episodes", "2"]);
    let err = stderr(&out);
    assert!(!out.status.success() && err.contains("--ensemble 50 needs 49 snapshots") && err.contains("snapshot_every"), "{err}");
}
