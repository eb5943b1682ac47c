//! `--resume` continues bit-exactly: N episodes straight equal N/2, checkpoint,
//! load, N/2 — weights, target, Adam, replay, counters, RNGs, the
//! episodes.csv rows and diagnostics.csv byte for byte (its blocks straddle the
//! split). A tiny network and image keep it to seconds.

use std::collections::BTreeMap;
use std::path::Path;

use navrl::config::Config;
use navrl::train;

use crate::common::{episode_rows, navrl_command, navrl_stderr, summary, tiny_toml, train_opts, write_config};

fn tiny(dir: &Path, algo: &str) -> Config {
    write_config(dir, &format!("tiny_{algo}.toml"), &tiny_toml(algo, &[]))
}

/// Every file of a checkpoint except the loop state (which holds wall time) and the manifest
/// (which holds the loop state's checksum), by relative path.
fn checkpoint_files(run: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else if p.file_name().unwrap() != "loop.json" && p.file_name().unwrap() != "manifest.json" {
                out.insert(p.strip_prefix(base).unwrap().display().to_string(), std::fs::read(&p).unwrap());
            }
        }
    }
    let base = run.join("checkpoints/latest");
    let mut out = BTreeMap::new();
    walk(&base, &base, &mut out);
    out
}

/// Trains `cfg` straight into `dir/straight` and split at half its episodes into `dir/split`
/// (train, then resume); asserts the episode rows and every checkpoint file agree. Returns the
/// straight run.
fn split_equals_straight(cfg: &Config, dir: &Path, what: &str) -> std::path::PathBuf {
    let (a, b) = (dir.join("straight"), dir.join("split"));
    let full = train::train(cfg, &train_opts(a.clone(), None)).unwrap();
    assert!(full.summary.episodes >= 4, "{:?}", full.summary);
    train::train(cfg, &train_opts(b.clone(), Some(full.summary.episodes / 2))).unwrap();
    train::resume(&b, &train_opts(b.clone(), None)).unwrap();
    assert_eq!(episode_rows(&a), episode_rows(&b), "CSV rows differ");
    let (fa, fb) = (checkpoint_files(&a), checkpoint_files(&b));
    for (k, v) in &fa {
        assert!(v == &fb[k], "checkpoint file {k} differs between straight and resumed {what} runs");
    }
    a
}

fn straight_equals_split(algo: &str) {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(dir.path(), algo);
    let a = dir.path().join("straight");
    let b = dir.path().join("split");
    let full = train::train(&cfg, &train_opts(a.clone(), None)).unwrap();
    assert!(!full.interrupted);
    assert!(full.summary.learner_steps > 20, "the test must cover learning: {:?}", full.summary);
    assert!(full.summary.episodes >= 3, "need several episodes to split: {:?}", full.summary);
    let half = full.summary.episodes / 2;
    let first = train::train(&cfg, &train_opts(b.clone(), Some(half))).unwrap();
    assert!(first.interrupted);
    assert_eq!(first.summary.episodes, half);
    let second = train::resume(&b, &train_opts(b.clone(), None)).unwrap();
    assert!(!second.interrupted);
    assert_eq!(second.summary.env_steps, full.summary.env_steps);
    assert_eq!(second.summary.learner_steps, full.summary.learner_steps);
    assert_eq!(episode_rows(&a), episode_rows(&b), "CSV rows differ");
    assert!(
        episode_rows(&a).iter().skip(1).any(|r| r.ends_with(",1") || r.ends_with(",0")),
        "collision columns filled: {:?}",
        episode_rows(&a)
    );
    let (da, db) =
        (std::fs::read_to_string(a.join("diagnostics.csv")).unwrap(), std::fs::read_to_string(b.join("diagnostics.csv")).unwrap());
    assert_eq!(da, db, "diagnostics.csv differs between straight and resumed runs");
    let steps: Vec<u64> = da.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
    assert_eq!(steps.len() as u64, full.summary.learner_steps.div_ceil(5), "{da}");
    assert!(steps.iter().rev().skip(1).all(|s| s % 5 == 0) && *steps.last().unwrap() == full.summary.learner_steps, "{da}");
    // The split falls inside a block: the first session's steps are not a multiple of 5.
    assert_ne!(first.summary.learner_steps % 5, 0, "the split should cut a block: {:?}", first.summary);
    let (fa, fb) = (checkpoint_files(&a), checkpoint_files(&b));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    assert!(fa.keys().any(|k| k.contains("replay")), "replay saved: {:?}", fa.keys());
    for (k, v) in &fa {
        assert!(v == &fb[k], "checkpoint file {k} differs between straight and resumed runs");
    }
}

#[test]
fn rainbow_resume_is_bit_exact() {
    straight_equals_split("rainbow");
}

#[test]
fn d3qn_resume_is_bit_exact() {
    straight_equals_split("d3qn");
}

#[test]
fn checkpoint_keeps_previous_and_resume_refuses_a_used_out_dir() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = tiny(dir.path(), "d3qn");
    let run = dir.path().join("run");
    train::train(&cfg, &train_opts(run.clone(), Some(1))).unwrap();
    train::resume(&run, &train_opts(run.clone(), Some(1))).unwrap();
    assert!(run.join("checkpoints/latest/loop.json").is_file());
    assert!(run.join("checkpoints/previous/loop.json").is_file());
    let leftovers: Vec<_> = std::fs::read_dir(run.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("tmp-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let err = train::train(&cfg, &train_opts(run.clone(), None)).unwrap_err().to_string();
    assert!(err.contains("--resume"), "{err}");
    let summary = summary(&run);
    assert_eq!(summary["episodes"], 2);
    assert_eq!(summary["config"], "tiny_d3qn");
}

#[test]
fn an_episode_budget_counts_learning_episodes_unless_told_otherwise() {
    // The paper's 1500 episodes are learning episodes: its warm-up only fills the buffer.
    let tmp = tempfile::tempdir().unwrap();
    let text = tiny_toml("d3qn", &[("env_steps = 240", "episodes = 6"), ("initial_random_steps = 40", "initial_random_steps = 150")]);
    for (counts, name) in [(false, "learning"), (true, "all")] {
        let text = if counts { text.replace("[train]", "[train]\nbudget_counts_warmup = true") } else { text.clone() };
        let cfg = write_config(tmp.path(), &format!("{name}.toml"), &text);
        let run = tmp.path().join(name);
        let out = train::train(&cfg, &train_opts(run.clone(), None)).unwrap();
        let s = &out.summary;
        // Random episodes here last a few steps, so 150 warm-up steps take several episodes.
        assert!(s.warmup_episodes >= 2, "{s:?}");
        if counts {
            assert_eq!(s.episodes, 6, "the warm-up counts toward the budget");
        } else {
            assert_eq!(s.episodes - s.warmup_episodes, 6, "six episodes after the warm-up");
            assert!(s.learner_steps > 0);
        }
        // Resuming a split run gives the same count (the warm-up episodes are in the checkpoint).
        if !counts {
            let split = tmp.path().join("split");
            train::train(&cfg, &train_opts(split.clone(), Some(s.warmup_episodes))).unwrap();
            let resumed = train::resume(&split, &train_opts(split.clone(), None)).unwrap();
            assert_eq!((resumed.summary.episodes, resumed.summary.warmup_episodes), (s.episodes, s.warmup_episodes));
        }
    }
}

fn summary_counts(run: &Path) -> (u64, u64) {
    let s = summary(run);
    (s["episodes"].as_u64().unwrap(), s["env_steps"].as_u64().unwrap())
}

/// A real SIGINT to a real `navrl train` lands mid-episode; the run finishes that episode,
/// checkpoints, and its resume equals the straight run byte for byte (rows and checkpoint).
#[test]
fn ctrl_c_mid_episode_resumes_bit_exactly() {
    let dir = tempfile::tempdir().unwrap();
    // The budget is far away: only the interrupt and the session limits end these runs.
    let text = tiny_toml("rainbow", &[("env_steps = 240", "env_steps = 10000000")]);
    std::fs::write(dir.path().join("tiny.toml"), &text).unwrap();
    let mut landed_mid_episode = None;
    for attempt in 0..6u64 {
        let run = format!("interrupted{attempt}");
        let child = navrl_command(dir.path(), &["train", "--config", "tiny.toml", "--out", &run, "--quiet"])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Past the warm-up and into learning, at a moment that differs per attempt.
        std::thread::sleep(std::time::Duration::from_millis(1500 + 137 * attempt));
        let killed = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
        assert!(killed.success());
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert!(out.status.success(), "interrupted run failed: {stderr}");
        if stderr.contains("interrupt: finishing episode") && !stderr.contains("(0 steps in)") {
            landed_mid_episode = Some((dir.path().join(&run), stderr));
            break;
        }
    }
    let (run, stderr) = landed_mid_episode.expect("no interrupt of 6 landed mid-episode");
    let (episodes, env_steps) = summary_counts(&run);
    assert!(episodes >= 2, "interrupted too early to test anything: {episodes} episodes; {stderr}");
    let lengths: u64 = episode_rows(&run).iter().skip(1).map(|r| r.split(',').nth(3).unwrap().parse::<u64>().unwrap()).sum();
    assert_eq!(lengths, env_steps, "no env step may be dropped: sum of episode lengths vs env_steps");
    // Resume for 3 more episodes; a straight run of the same total must equal it.
    navrl_stderr(&run, &["train", "--resume", ".", "--session-episodes", "3", "--quiet"]);
    let total = (episodes + 3).to_string();
    navrl_stderr(dir.path(), &["train", "--config", "tiny.toml", "--out", "straight", "--session-episodes", &total, "--quiet"]);
    let straight = dir.path().join("straight");
    assert_eq!(summary_counts(&run), summary_counts(&straight));
    assert_eq!(episode_rows(&run), episode_rows(&straight), "episodes.csv differs after a mid-episode Ctrl-C and resume");
    let (fa, fb) = (checkpoint_files(&straight), checkpoint_files(&run));
    assert_eq!(fa.keys().collect::<Vec<_>>(), fb.keys().collect::<Vec<_>>());
    for (k, v) in &fa {
        assert!(v == &fb[k], "checkpoint file {k} differs after a mid-episode Ctrl-C and resume");
    }
}

/// A procedural world draws a layout per episode from the run seed and the episode index, and
/// the domain randomisation its draws from each episode's seed, so a split run still equals
/// the straight one.
#[test]
fn procedural_world_resume_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    // With every domain randomisation on: each is drawn from the episode's seed.
    let text = tiny_toml(
        "rainbow",
        &[(
            "world = \"obstacles\"",
            "world = \"procedural_obstacles\"\ndepth_dropout = 0.05\ndepth_edge_holes = 0.5\ncamera_height_jitter_m = 0.03\ncamera_pitch_jitter_deg = 2\ncontrol_delay_max = 1\nvelocity_noise = 0.2",
        )],
    );
    let cfg = write_config(dir.path(), "tiny_procedural.toml", &text);
    let a = split_equals_straight(&cfg, dir.path(), "procedural");
    // And the layouts matter: the fixed world's run is another run.
    let fixed = write_config(dir.path(), "tiny_fixed.toml", &tiny_toml("rainbow", &[]));
    let c = dir.path().join("fixed");
    train::train(&fixed, &train_opts(c.clone(), None)).unwrap();
    assert_ne!(episode_rows(&a), episode_rows(&c));
}

/// A learning-rate decay follows the budget's progress, which the checkpoint keeps: the split
/// run steps with the same rates, and diagnostics.csv records them falling to `lr_final`.
#[test]
fn a_decaying_learning_rate_resumes_bit_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let text = tiny_toml("d3qn", &[("threads = 1", "threads = 1\nlr = 0.001\nlr_final = 0.0001\nlr_decay_start = 0.5")]);
    let cfg = write_config(dir.path(), "tiny_lr_decay.toml", &text);
    let a = split_equals_straight(&cfg, dir.path(), "decaying");
    let diag = std::fs::read_to_string(a.join("diagnostics.csv")).unwrap();
    let col = diag.lines().next().unwrap().split(',').position(|c| c == "lr").unwrap();
    let lrs: Vec<f32> = diag.lines().skip(1).map(|l| l.split(',').nth(col).unwrap().parse().unwrap()).collect();
    // The run's first blocks fall before half the budget; its last ends with the budget.
    assert_eq!(lrs[0], 0.001, "{diag}");
    assert_eq!(*lrs.last().unwrap(), 0.0001, "{diag}");
    assert!(lrs.windows(2).all(|w| w[1] <= w[0]) && lrs.iter().any(|&l| l < 0.001 && l > 0.0001), "{lrs:?}");
}
