//! Issue 15 "never abort, never lie": degenerate arguments and inputs the machine cannot
//! hold give a clear error (exit 2) instead of a silent result, a panic (101) or an abort (134).

use std::path::Path;

use crate::common::{navrl, stderr, tiny_toml};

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
        let out = navrl(dir, args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        let flag = args[args.len() - 2];
        assert!(err.contains(flag) && err.contains("must be at least 1"), "{args:?}: {err}");
    }
    let out = navrl(dir, &["train", "--config", "quick", "--allow-config-change"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("--allow-config-change applies to --resume only"), "{}", stderr(&out));
    assert!(!dir.join("runs").exists(), "nothing was written");
}

#[test]
fn a_warm_up_longer_than_the_step_budget_is_warned_about() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let text = tiny_toml("rainbow", &[("initial_random_steps = 40", "initial_random_steps = 240"), ("env_steps = 240", "env_steps = 60")]);
    std::fs::write(dir.join("warm.toml"), text).unwrap();
    let out = navrl(dir, &["train", "--config", "warm.toml", "--quiet", "--out", "run"]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("warning: agent.initial_random_steps = 240 is at least the whole train.env_steps = 60"), "{err}");

    std::fs::write(dir.join("fine.toml"), tiny_toml("rainbow", &[("env_steps = 240", "env_steps = 60")])).unwrap();
    let out = navrl(dir, &["train", "--config", "fine.toml", "--quiet", "--out", "run2"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!stderr(&out).contains("warning"), "{}", stderr(&out));
}

/// `text` with the first line starting with `key =` (after `after`, a line such as `[agent]`)
/// replaced by `key = value`.
fn with_key(text: &str, after: &str, key: &str, value: &str) -> String {
    let mut seen = after.is_empty();
    let mut done = false;
    let lines: Vec<String> = text
        .lines()
        .map(|l| {
            seen |= l.trim() == after;
            if seen && !done && l.split('=').next().map(str::trim) == Some(key) {
                done = true;
                format!("{key} = {value}")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(done, "no `{key}` after `{after}` in:\n{text}");
    lines.join("\n") + "\n"
}

/// Runs navrl on `file` (written into `dir`) and checks for a clean refusal naming
/// `file:LINE: field `field``: exit 2, never a panic (101) or an abort (134).
fn refuses(dir: &Path, args: &[&str], file: &str, field: &str, text: &str) {
    std::fs::write(dir.join(file), text).unwrap();
    let out = navrl(dir, args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?} on {file}: {err}");
    assert!(!err.contains("panicked") && !err.contains("memory allocation"), "{err}");
    let line = text.lines().position(|l| l.starts_with(field.rsplit('.').next().unwrap())).map(|i| i + 1);
    let want = format!("{file}:{}: field `{field}`", line.unwrap());
    assert!(err.contains(&want), "{args:?} on {file}: expected `{want}` in: {err}");
}

#[test]
fn configs_and_worlds_the_machine_cannot_hold_are_refused_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let base = String::from_utf8(navrl(dir, &["show", "config", "quick"]).stdout).unwrap();
    let configs = [
        // 20 TB of frames (the 50 000 000 needs 258 GB: some machines have that).
        ("buffer.toml", "[agent]", "buffer", "4000000000", "agent.buffer", "would need about"),
        ("u32.toml", "[agent]", "buffer", "5000000000", "agent.buffer", "exceeds the largest replay buffer"),
        ("threads.toml", "[agent]", "threads", "100000", "agent.threads", "8 per core"),
        ("lr.toml", "[agent]", "lr", "1e39", "agent.lr", "1e39"),
        ("width20.toml", "[env]", "width", "20", "env.width", "at least 36"),
    ];
    for (file, table, key, value, field, says) in configs {
        let text = with_key(&base, table, key, value);
        refuses(dir, &["train", "--config", file, "--quiet", "--out", "never"], file, field, &text);
        let err = stderr(&navrl(dir, &["train", "--config", file, "--quiet", "--out", "never"]));
        assert!(err.contains(says), "{file}: {err}");
    }
    // Both image sides at the renderer's limit: the network alone is too big.
    let text = with_key(&with_key(&base, "[env]", "width", "4096"), "[env]", "height", "4096");
    refuses(dir, &["train", "--config", "image.toml", "--quiet", "--out", "never"], "image.toml", "env.width", &text);
    assert!(!dir.join("never").exists(), "nothing was started");

    let world = String::from_utf8(navrl(dir, &["show", "world", "navigation_eval"]).stdout).unwrap();
    let huge = with_key(&world, "[arena]", "size", "[1e7, 1e7]");
    for args in [
        &["plan", "--world", "./huge.toml"][..],
        &["plan", "--world", "./huge.toml", "--all", "--episodes", "1"][..],
        &["eval", "--world", "./huge.toml", "--policy", "baseline", "--episodes", "1"][..],
        &["eval", "--world", "./huge.toml", "--policy", "oracle", "--episodes", "1"][..],
    ] {
        refuses(dir, args, "huge.toml", "arena.size", &huge);
    }
    let mut renders = vec![(&["render", "--world", "./huge.toml", "--out", "d.png", "--map", "m.png"][..], "--map-scale")];
    // A 262144² PNG needs 137 GB: refused only on a machine with less.
    if navrl::resources::memory().is_some_and(|m| m.total < 137_000_000_000) {
        renders.push((&["render", "--world", "obstacles", "--out", "d.png", "--size", "4096x4096", "--scale", "64"][..], "--scale 64"));
    }
    for (args, says) in renders {
        let out = navrl(dir, args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says) && err.contains("would need about"), "{args:?}: {err}");
        assert!(!dir.join("d.png").exists() && !dir.join("m.png").exists(), "refused before rendering");
    }
}

#[test]
fn a_missing_or_unsuitable_eval_world_fails_before_training() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let nowhere = tiny_toml("rainbow", &[("checkpoint_every = 0", "checkpoint_every = 0\neval_world = \"nowhere\"")]);
    std::fs::write(dir.join("nowhere.toml"), &nowhere).unwrap();
    let out = navrl(dir, &["train", "--config", "nowhere.toml", "--quiet", "--out", "run"]);
    let err = stderr(&out);
    let line = nowhere.lines().position(|l| l.starts_with("eval_world")).unwrap() + 1;
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("nowhere.toml:{line}: field `train.eval_world`")) && err.contains("nowhere"), "{err}");
    assert!(!dir.join("run").exists(), "refused before the run started");

    // A goal-seeking agent evaluated on a world without goals.
    let goal = tiny_toml(
        "rainbow",
        &[
            ("world = \"obstacles\"", "world = \"navigation\""),
            ("reward = \"simple\"", "reward = \"negative\""),
            ("checkpoint_every = 0", "checkpoint_every = 0\neval_world = \"obstacles_eval\""),
        ],
    );
    std::fs::write(dir.join("goal.toml"), &goal).unwrap();
    let out = navrl(dir, &["train", "--config", "goal.toml", "--quiet", "--out", "run"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("field `train.eval_world`") && err.contains("has none"), "{err}");
    assert!(!dir.join("run").exists());
}

#[test]
fn messages_hold_no_rust_debug_output_or_doubled_prefixes() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = navrl(dir, &["plan", "--world", "navigation_eval"]);
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(text.contains("(A*)") && text.contains(" m, 0 steps in collision, shortest path "), "{text}");
    assert!(!text.contains("Some(") && !text.contains("AStar"), "{text}");

    let out = navrl(dir, &["report"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.starts_with("error: report: no run directories") && !err.contains("report: report:"), "{err}");
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dest = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &dest);
        } else {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

#[test]
fn damaged_checkpoints_are_refused_naming_the_file_never_a_panic() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("tiny.toml"), tiny_toml("rainbow", &[])).unwrap();
    let out = navrl(dir, &["train", "--config", "tiny.toml", "--quiet", "--out", "good", "--session-episodes", "1"]);
    assert!(out.status.success(), "{}", stderr(&out));
    type Damage = fn(&Path);
    let truncate: Damage = |p| {
        let bytes = std::fs::read(p).unwrap();
        std::fs::write(p, &bytes[..bytes.len() / 2]).unwrap();
    };
    let garbage: Damage = |p| std::fs::write(p, b"{ not json").unwrap();
    let remove: Damage = |p| std::fs::remove_file(p).unwrap();
    // (file in the checkpoint, damage, whether eval reads it: resume reads them all)
    let table: [(&str, Damage, bool); 8] = [
        ("agent/learner/online.safetensors", truncate, true),
        ("agent/learner/optimizer.safetensors", truncate, true),
        ("agent/learner/learner.json", garbage, true),
        ("agent/learner/target.safetensors", remove, true),
        ("agent/agent_state.json", garbage, true),
        ("manifest.json", garbage, true),
        ("loop.json", truncate, true),
        ("agent/replay.bin", truncate, false),
    ];
    for (i, (file, damage, eval_reads)) in table.into_iter().enumerate() {
        let run_dir = dir.join(format!("bad{i}"));
        copy_dir(&dir.join("good"), &run_dir);
        let ckpt = run_dir.join("checkpoints/latest");
        damage(&ckpt.join(file));
        let name = Path::new(file).file_name().unwrap().to_str().unwrap();
        let ckpt_arg = ckpt.to_str().unwrap();
        let mut commands = vec![vec!["train", "--resume", ckpt_arg, "--session-episodes", "1", "--quiet"]];
        if eval_reads {
            commands.push(vec!["eval", "--checkpoint", ckpt_arg, "--world", "obstacles_eval", "--episodes", "1"]);
        }
        for args in commands {
            let out = navrl(dir, &args);
            let err = stderr(&out);
            assert_eq!(out.status.code(), Some(2), "{file} damaged, {args:?}: {err}");
            assert!(!err.contains("panicked"), "{err}");
            assert!(err.contains(name), "{file} damaged, {args:?}: the error should name {name}: {err}");
        }
    }
}
