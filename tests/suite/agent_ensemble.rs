//! `[agent] ensemble = K`: K networks trained side by side on the same samples. The config
//! key's bounds, a K-network run that resumes bit for bit and keeps every member in its
//! checkpoint, evaluation acting on the members' mean Q, and the refusals (ONNX export of an
//! ensemble, noisy acting).

use std::path::Path;

use navrl::train;

use crate::common::{navrl, navrl_ok, navrl_stdout, stderr, tiny_toml, train_opts, write_config};

fn tiny_ensemble(dir: &Path, algo: &str, k: usize) -> navrl::config::Config {
    let text = tiny_toml(algo, &[("threads = 1", &format!("threads = 1\nensemble = {k}"))]);
    write_config(dir, &format!("tiny_{algo}_ens{k}.toml"), &text)
}

#[test]
fn ensemble_size_is_checked_and_recorded() {
    let dir = tempfile::tempdir().unwrap();
    for (k, ok) in [(0, false), (1, true), (3, true), (16, true), (17, false)] {
        let text = tiny_toml("d3qn", &[("threads = 1", &format!("threads = 1\nensemble = {k}"))]);
        let path = dir.path().join(format!("e{k}.toml"));
        std::fs::write(&path, &text).unwrap();
        match navrl::config::Config::load(&path) {
            Ok(cfg) => {
                assert!(ok, "ensemble = {k} accepted");
                assert_eq!(cfg.agent.members(), k);
                assert!(cfg.to_toml().unwrap().contains(&format!("\nensemble = {k}\n")), "the run's copy keeps it");
            }
            Err(e) => {
                assert!(!ok, "ensemble = {k} refused: {e}");
                let line = text.lines().position(|l| l.starts_with("ensemble")).unwrap() + 1;
                let msg = e.to_string();
                assert!(msg.contains(&format!("e{k}.toml:{line}: field `agent.ensemble`")) && msg.contains("1..=16"), "{msg}");
            }
        }
    }
    let single = write_config(dir.path(), "single.toml", &tiny_toml("d3qn", &[]));
    assert_eq!(single.agent.members(), 1);
    assert!(!single.to_toml().unwrap().contains("ensemble"), "absent stays absent in the run's copy");
}

#[test]
fn an_ensemble_run_resumes_bit_exactly_and_keeps_every_member() {
    for algo in ["rainbow", "d3qn"] {
        let dir = tempfile::tempdir().unwrap();
        let cfg = tiny_ensemble(dir.path(), algo, 3);
        let (a, b) = (dir.path().join("straight"), dir.path().join("split"));
        let full = train::train(&cfg, &train_opts(a.clone(), None)).unwrap();
        assert!(full.summary.learner_steps > 20 && full.summary.episodes >= 3, "{:?}", full.summary);
        train::train(&cfg, &train_opts(b.clone(), Some(full.summary.episodes / 2))).unwrap();
        train::resume(&b, &train_opts(b.clone(), None)).unwrap();
        assert_eq!(crate::common::episode_rows(&a), crate::common::episode_rows(&b), "{algo}: CSV rows differ");
        let agent = a.join("checkpoints/latest/agent");
        let online: Vec<Vec<u8>> = ["learner", "learner_1", "learner_2"]
            .iter()
            .map(|m| std::fs::read(agent.join(m).join("online.safetensors")).unwrap())
            .collect();
        assert!(!agent.join("learner_3").exists());
        assert!(online[0] != online[1] && online[1] != online[2], "{algo}: members start apart and stay apart");
        for m in ["learner", "learner_1", "learner_2"] {
            for f in ["online.safetensors", "target.safetensors", "optimizer.safetensors"] {
                let (x, y) = (
                    std::fs::read(agent.join(m).join(f)).unwrap(),
                    std::fs::read(b.join("checkpoints/latest/agent").join(m).join(f)).unwrap(),
                );
                assert!(x == y, "{algo}: {m}/{f} differs between straight and resumed runs");
            }
        }
    }
}

#[test]
fn an_ensemble_acts_on_its_members_mean_q_and_is_not_exported_as_one_network() {
    let dir = tempfile::tempdir().unwrap();
    let text = tiny_toml("rainbow", &[("threads = 1", "threads = 1\nensemble = 2")]);
    std::fs::write(dir.path().join("ens.toml"), text).unwrap();
    navrl_ok(dir.path(), &["train", "--config", "ens.toml", "--out", "run", "--quiet"]);
    let eval = |args: &[&str]| -> serde_json::Value {
        let mut all = vec!["eval", "--world", "obstacles_eval", "--episodes", "4", "--envs", "1", "--json"];
        all.extend_from_slice(args);
        serde_json::from_str(navrl_stdout(dir.path(), &all).lines().last().unwrap()).unwrap()
    };
    let both = eval(&["--checkpoint", "run", "--out", "both"]);
    // The same episodes acted on by the two members loaded as an ensemble of two checkpoints:
    // each member's directory as a checkpoint of its own (a copy with only that learner).
    let ckpt = dir.path().join("run/checkpoints/latest");
    let single_run = |k: usize| -> std::path::PathBuf {
        let run = dir.path().join(format!("member{k}"));
        copy_dir(&dir.path().join("run"), &run, &["checkpoints"]);
        let latest = run.join("checkpoints/latest");
        copy_dir(&ckpt, &latest, &["agent", "manifest.json"]);
        std::fs::create_dir_all(latest.join("agent")).unwrap();
        copy_dir(&ckpt.join("agent").join(navrl::agent::member_dir(k)), &latest.join("agent/learner"), &[]);
        let config = std::fs::read_to_string(run.join("config.toml")).unwrap().replace("ensemble = 2\n", "");
        std::fs::write(run.join("config.toml"), config).unwrap();
        run
    };
    let (m0, m1) = (single_run(0), single_run(1));
    let pair = eval(&["--checkpoint", m0.to_str().unwrap(), m1.to_str().unwrap(), "--out", "pair"]);
    for key in ["collision_pct", "avg_steps", "actions", "per_start", "calibration"] {
        assert_eq!(both[key], pair[key], "{key}: one ensemble checkpoint and its two members as checkpoints act alike");
    }
    let alone = eval(&["--checkpoint", m0.to_str().unwrap(), "--out", "alone"]);
    // Member 0 alone values the starts otherwise than the pair's mean (a tiny run's members
    // may still agree on every action).
    assert!(both["calibration"].is_object(), "{both}");
    assert_ne!(alone["calibration"], both["calibration"], "member 0 alone is not the ensemble");

    // Its networks voting: a row of their own, the rule recorded; as the two members voting.
    let vote = eval(&["--checkpoint", "run", "--ensemble-rule", "vote"]);
    assert_eq!(vote["ensemble_rule"], "vote");
    assert!(dir.path().join("run/eval-obstacles_eval-vote/eval.json").is_file());
    let pair_vote = eval(&["--checkpoint", m0.to_str().unwrap(), m1.to_str().unwrap(), "--ensemble-rule", "vote", "--out", "pair_vote"]);
    assert_eq!(vote["actions"], pair_vote["actions"]);
    assert_eq!(vote["per_start"], pair_vote["per_start"]);

    let out = navrl(dir.path(), &["eval", "--world", "obstacles_eval", "--checkpoint", "run", "--act", "noisy", "--episodes", "2"]);
    assert!(!out.status.success() && stderr(&out).contains("ensemble"), "{}", stderr(&out));
    let out = navrl(dir.path(), &["export", "--checkpoint", "run", "--onnx", "p.onnx"]);
    assert!(!out.status.success() && stderr(&out).contains("ensemble") && stderr(&out).contains("agent/learner"), "{}", stderr(&out));
    assert!(!dir.path().join("p.onnx").exists());
}

/// Copies directory `from` to `to`, recursively, leaving out the entries named in `skip` at its top.
fn copy_dir(from: &Path, to: &Path, skip: &[&str]) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let name = e.file_name();
        if skip.iter().any(|s| name == *s) {
            continue;
        }
        if e.path().is_dir() {
            copy_dir(&e.path(), &to.join(&name), &[]);
        } else {
            std::fs::copy(e.path(), to.join(&name)).unwrap();
        }
    }
}
