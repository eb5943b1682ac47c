//! `navrl select`: a run's checkpoints judged on a validation world, the best chosen (ties to the
//! later), every judgement the same as `navrl eval`'s, interrupted work reused, test worlds refused.

use crate::common::{navrl, navrl_ok, navrl_stdout, stderr, tiny_toml};

#[test]
fn select_judges_every_checkpoint_as_eval_does_and_chooses_the_best() {
    let dir = tempfile::tempdir().unwrap();
    let text = tiny_toml("d3qn", &[("checkpoint_every = 0", "checkpoint_every = 0\nsnapshot_every = 2")]);
    std::fs::write(dir.path().join("tiny.toml"), text).unwrap();
    navrl_ok(dir.path(), &["train", "--config", "tiny.toml", "--out", "run", "--quiet"]);
    let select = ["select", "--run", "run", "--episodes", "6", "--envs", "1", "--json"];
    let out = navrl_stdout(dir.path(), &select);
    let sel: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert!(out.contains("chosen: ") && out.contains("--world obstacles_eval"), "{out}");

    let candidates = sel["candidates"].as_array().unwrap();
    let snapshots = std::fs::read_dir(dir.path().join("run/checkpoints"))
        .unwrap()
        .filter(|e| navrl::checkpoint::snapshot_episodes(&e.as_ref().unwrap().file_name().to_string_lossy()).is_some())
        .count();
    assert!(snapshots >= 2, "the test needs snapshots: {snapshots}");
    let last_episodes = candidates.last().unwrap()["trained_episodes"].as_u64().unwrap();
    // Every snapshot before the final checkpoint, oldest first, then the final one.
    let before = candidates.len() - 1;
    assert!(before == snapshots || before + 1 == snapshots, "{} candidates for {snapshots} snapshots", candidates.len());
    let eps: Vec<u64> = candidates.iter().map(|c| c["trained_episodes"].as_u64().unwrap()).collect();
    assert!(eps.windows(2).all(|w| w[0] < w[1]) && eps[before] == last_episodes, "{eps:?}");

    // Each judgement is its eval.json's collision rate, over 6 episodes of obstacles_val.
    let mut rates = Vec::new();
    for c in candidates {
        let e: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join(c["eval_dir"].as_str().unwrap()).join("eval.json")).unwrap()).unwrap();
        assert_eq!((e["world"].as_str(), e["episodes"].as_u64()), (Some("obstacles_val"), Some(6)));
        assert_eq!(e["collision_pct"], c["pct"]);
        assert_eq!(c["reused"], false);
        rates.push(c["pct"].as_f64().unwrap());
    }
    // The chosen one: the lowest rate, the later of ties (computed here by hand).
    let lowest = rates.iter().cloned().fold(f64::INFINITY, f64::min);
    let want = rates.iter().rposition(|&r| r == lowest).unwrap();
    assert_eq!(sel["chosen"].as_u64(), Some(want as u64), "rates {rates:?}");
    assert_eq!(sel["criterion"], "collision");
    let written: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("run/select-obstacles_val.json")).unwrap()).unwrap();
    assert_eq!(written, sel);

    // `navrl eval` of the chosen checkpoint plays the same episodes to the same rate.
    let chosen = candidates[want]["checkpoint"].as_str().unwrap();
    let eval = navrl_stdout(
        dir.path(),
        &["eval", "--checkpoint", chosen, "--world", "obstacles_val", "--episodes", "6", "--envs", "1", "--out", "again", "--json"],
    );
    let again: serde_json::Value = serde_json::from_str(eval.lines().last().unwrap()).unwrap();
    assert_eq!(again["collision_pct"], candidates[want]["pct"]);

    // A second selection reads every judgement back instead of playing it again.
    let out = navrl_stdout(dir.path(), &select);
    let second: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert!(second["candidates"].as_array().unwrap().iter().all(|c| c["reused"] == true), "{second}");
    assert_eq!(second["chosen"], sel["chosen"]);
}

#[test]
fn select_chooses_a_navigation_run_on_the_navigation_validation_world_by_its_goal_rate() {
    let dir = tempfile::tempdir().unwrap();
    let text = tiny_toml(
        "d3qn",
        &[
            ("world = \"obstacles\"", "world = \"navigation\""),
            ("reward = \"simple\"", "reward = \"negative\""),
            ("checkpoint_every = 0", "checkpoint_every = 0\nsnapshot_every = 4"),
        ],
    );
    std::fs::write(dir.path().join("nav.toml"), text).unwrap();
    navrl_ok(dir.path(), &["train", "--config", "nav.toml", "--out", "run", "--quiet"]);
    // No --world: the run's goal reward makes it procedural_navigation_val, judged by goals.
    let out = navrl_stdout(dir.path(), &["select", "--run", "run", "--episodes", "3", "--envs", "1", "--json"]);
    let sel: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    assert_eq!((sel["world"].as_str(), sel["criterion"].as_str()), (Some("procedural_navigation_val"), Some("goal")), "{sel}");
    assert!(out.contains("--world navigation_eval"), "{out}");
    let candidates = sel["candidates"].as_array().unwrap();
    let mut rates = Vec::new();
    for c in candidates {
        let e: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join(c["eval_dir"].as_str().unwrap()).join("eval.json")).unwrap()).unwrap();
        assert_eq!(e["world"].as_str(), Some("procedural_navigation_val"));
        assert_eq!(e["goal_pct"], c["pct"]);
        rates.push(c["pct"].as_f64().unwrap());
    }
    // The highest goal rate, the later of ties.
    let highest = rates.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(sel["chosen"].as_u64(), Some(rates.iter().rposition(|&r| r == highest).unwrap() as u64), "rates {rates:?}");
    assert!(dir.path().join("run/select-procedural_navigation_val.json").is_file());
}

#[test]
fn select_refuses_test_worlds_and_a_missing_run() {
    let dir = tempfile::tempdir().unwrap();
    for world in ["obstacles_eval", "circuit", "procedural_obstacles_test"] {
        // Refused before the (absent) run is looked at.
        let out = navrl(dir.path(), &["select", "--run", "nowhere", "--world", world]);
        assert!(!out.status.success());
        let msg = stderr(&out);
        assert!(msg.contains("is a test world") && msg.contains("obstacles_val"), "{world}: {msg}");
    }
    let out = navrl(dir.path(), &["select", "--run", "nowhere"]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("nowhere"), "{}", stderr(&out));
}

#[test]
fn report_selected_tabulates_the_chosen_checkpoint_instead_of_the_final_one() {
    let dir = tempfile::tempdir().unwrap();
    let text = tiny_toml("d3qn", &[("checkpoint_every = 0", "checkpoint_every = 0\nsnapshot_every = 2")]);
    std::fs::write(dir.path().join("tiny.toml"), text).unwrap();
    navrl_ok(dir.path(), &["train", "--config", "tiny.toml", "--out", "run", "--quiet"]);
    let out = navrl(dir.path(), &["report", "run", "--selected", "--out", "rep"]);
    assert!(!out.status.success() && stderr(&out).contains("navrl select --run run"), "{}", stderr(&out));

    navrl_ok(dir.path(), &["select", "--run", "run", "--episodes", "4", "--envs", "1"]);
    // Point the selection at the oldest snapshot, so that the chosen checkpoint is not the final one.
    let path = dir.path().join("run/select-obstacles_val.json");
    let mut sel: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let snapshot = sel["candidates"][0]["checkpoint"].as_str().unwrap().to_string();
    assert!(snapshot.contains("checkpoints/ep"), "{snapshot}");
    sel["chosen"] = 0.into();
    std::fs::write(&path, sel.to_string()).unwrap();
    let eval = |checkpoint: &str, episodes: &str, out: &str| -> f64 {
        let args = ["eval", "--checkpoint", checkpoint, "--world", "obstacles_eval", "--episodes", episodes, "--envs", "1"];
        let mut args: Vec<&str> = args.to_vec();
        if !out.is_empty() {
            args.extend(["--out", out]);
        }
        args.push("--json");
        let text = navrl_stdout(dir.path(), &args);
        let e: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
        e["collision_pct"].as_f64().unwrap()
    };
    let chosen_pct = eval(&snapshot, "5", "");
    eval("run", "3", "run/eval-obstacles_eval"); // the final checkpoint's, which --selected leaves out

    navrl_ok(dir.path(), &["report", "run", "--selected", "--out", "rep"]);
    let md = std::fs::read_to_string(dir.path().join("rep/report.md")).unwrap();
    let row = format!("| tiny (checkpoint chosen on obstacles_val) | 1 | {chosen_pct:.2}");
    assert!(md.lines().any(|l| l.starts_with(&row)), "no `{row}` in\n{md}");
    assert!(!md.lines().any(|l| l.starts_with("| tiny | ")), "the final checkpoint's row is in\n{md}");
    assert!(!md.contains("World `obstacles_val`"), "the validation rate the choice was made by is in\n{md}");
    // Without --selected the final checkpoint's evaluations are the run's.
    navrl_ok(dir.path(), &["report", "run", "--out", "rep2"]);
    let md = std::fs::read_to_string(dir.path().join("rep2/report.md")).unwrap();
    assert!(md.lines().any(|l| l.starts_with("| tiny | 1 | ")) && !md.contains("chosen on"), "{md}");
}
