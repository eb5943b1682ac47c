//! `navrl train`, `navrl eval` and `navrl report` end to end in a temporary directory, with
//! tiny budgets.

use crate::common::{navrl, navrl_ok, stderr, stdout, summary, tiny_toml};

/// The suite's tiny Rainbow for 120 steps, checkpointing every episode.
fn tiny() -> String {
    tiny_toml("rainbow", &[("env_steps = 240", "env_steps = 120"), ("checkpoint_every = 0", "checkpoint_every = 1")])
}

#[test]
fn train_then_eval_newest_run() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("tiny.toml"), tiny()).unwrap();
    let out = navrl_ok(dir.path(), &["train", "--config", "tiny.toml", "--seed", "3"]);
    let said = stdout(&out);
    assert!(said.contains("run directory: runs/tiny-"), "{said}");
    let run = std::fs::read_dir(dir.path().join("runs")).unwrap().next().unwrap().unwrap().path();
    for f in ["config.toml", "episodes.csv", "diagnostics.csv", "summary.json", "checkpoints/latest/loop.json"] {
        assert!(run.join(f).exists(), "{f} missing in {}", run.display());
    }
    let csv = std::fs::read_to_string(run.join("episodes.csv")).unwrap();
    assert!(csv.starts_with(
        "episode,env_steps,return,length,collided,goal_reached,mean_loss,exploration,wall_time_s,steps_per_s,\
         collision_bearing_deg,collision_range_m,collision_in_fov\n"
    ));
    let diag = std::fs::read_to_string(run.join("diagnostics.csv")).unwrap();
    assert!(diag.starts_with("learner_step,block_steps,env_steps,episode,loss_ce,loss_kl,grad_norm,"), "{diag}");
    assert!(diag.lines().count() >= 2, "a row at the end of training at least:\n{diag}");
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(config.contains("seed = 3"), "the --seed is recorded:\n{config}");
    let summary = summary(&run);
    assert_eq!(summary["algo"], "rainbow");
    assert!(summary["env_steps"].as_u64().unwrap() >= 120);

    let out = navrl_ok(dir.path(), &["eval", "--world", "obstacles_eval", "--episodes", "3", "--envs", "2", "--json"]);
    let progress = stderr(&out);
    assert!(progress.contains("evaluating the newest run"), "{progress}");
    let report: serde_json::Value = serde_json::from_str(stdout(&out).lines().last().unwrap()).unwrap();
    assert_eq!(report["episodes"], 3);
    assert_eq!(report["world"], "obstacles_eval");
    let pct = report["collision_pct"].as_f64().unwrap() + report["goal_pct"].as_f64().unwrap() + report["timeout_pct"].as_f64().unwrap();
    assert!((pct - 100.0).abs() < 1e-9 || report["goal_pct"].as_f64().unwrap() > 0.0, "{report}");
    let traj = std::fs::read_to_string(run.join("eval-obstacles_eval/trajectories.csv")).unwrap();
    assert!(traj.starts_with("episode,step,x,y,yaw,action,collided,goal_reached,goal_x,goal_y\n"));
    assert!(run.join("eval-obstacles_eval/eval.json").is_file());
}

#[test]
fn bad_config_names_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.toml"), tiny_toml("rainbow", &[("hidden = 16", "hidden = 16\ntau = 2.0")])).unwrap();
    let out = navrl(dir.path(), &["train", "--config", "bad.toml"]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains("bad.toml:12: field `agent.tau`"), "{err}");
}

#[test]
fn eval_without_runs_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let out = navrl(dir.path(), &["eval", "--world", "obstacles_eval"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no run with a checkpoint"));
}

/// `--layouts training` replays the layouts an agent's run met (as many as its episodes.csv
/// lists): refused for the other policies, and for a run that met fewer than the suite has.
#[test]
fn training_layouts_are_a_trained_agents() {
    let dir = tempfile::tempdir().unwrap();
    let eval = ["eval", "--world", "procedural_obstacles_test", "--layouts", "training", "--episodes", "1"];
    for policy in ["random", "oracle", "baseline"] {
        let out = navrl(dir.path(), &[&eval[..], &["--policy", policy]].concat());
        assert_eq!(out.status.code(), Some(2), "{policy}: {}", stderr(&out));
        assert!(stderr(&out).contains("--layouts training needs a trained agent (--policy agent)"), "{policy}: {}", stderr(&out));
    }
    let procedural = tiny_toml("rainbow", &[("world = \"obstacles\"", "world = \"procedural_obstacles\"")]);
    std::fs::write(dir.path().join("tiny.toml"), procedural).unwrap();
    navrl_ok(dir.path(), &["train", "--config", "tiny.toml", "--out", "run", "--session-episodes", "2", "--quiet"]);
    let out = navrl(dir.path(), &[&eval[..], &["--checkpoint", "run"]].concat());
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("the run trained on 2 layouts (2 episodes, a new layout every 1), fewer than the 100"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn random_policy_is_seeded_and_independent_of_the_env_count() {
    let dir = tempfile::tempdir().unwrap();
    // A goal reward, so that reaching the goal ends the episode.
    let nav =
        tiny_toml("rainbow", &[("world = \"obstacles\"", "world = \"navigation\""), ("reward = \"simple\"", "reward = \"negative\"")]);
    std::fs::write(dir.path().join("tiny.toml"), nav).unwrap();
    let eval = |envs: &str, seed: &str, out: &str| {
        let args = ["eval", "--policy", "random", "--config", "tiny.toml", "--world", "navigation_eval", "--episodes", "12"];
        let out = navrl_ok(dir.path(), &[&args[..], &["--envs", envs, "--seed", seed, "--out", out, "--json"]].concat());
        let v: serde_json::Value = serde_json::from_str(stdout(&out).lines().last().unwrap()).unwrap();
        v
    };
    let (a, b, c) = (eval("1", "7", "a"), eval("3", "7", "b"), eval("1", "8", "c"));
    assert_eq!(a["policy"], "random");
    for k in ["collision_pct", "goal_pct", "timeout_pct", "avg_steps", "actions"] {
        assert_eq!(a[k], b[k], "{k} depends on --envs");
    }
    assert_ne!((&a["avg_steps"], &a["actions"]), (&c["avg_steps"], &c["actions"]), "the seed changes the episodes");
    // navigation_eval: collisions do not end episodes, so each ends at the goal or the step limit.
    let (goal, timeout) = (a["goal_pct"].as_f64().unwrap(), a["timeout_pct"].as_f64().unwrap());
    assert!((goal + timeout - 100.0).abs() < 1e-9, "{a}");
    let steps: u64 = a["actions"].as_array().unwrap().iter().map(|x| x["count"].as_u64().unwrap()).sum();
    assert_eq!(steps as f64, a["avg_steps"].as_f64().unwrap() * 12.0);
}

/// The rows of the Markdown table in `md` whose header line starts with `first`, each as
/// (column heading, cell) pairs in the table's order.
fn markdown_table(md: &str, first: &str) -> Vec<Vec<(String, String)>> {
    let cells = |line: &str| -> Vec<String> { line.trim().trim_matches('|').split('|').map(|c| c.trim().to_string()).collect() };
    let mut lines = md.lines().skip_while(|l| !l.starts_with(first));
    let header = cells(lines.next().unwrap_or_else(|| panic!("no table starting `{first}` in:\n{md}")));
    lines.next(); // the |---| line
    lines.take_while(|l| l.starts_with('|')).map(|l| header.iter().cloned().zip(cells(l)).collect()).collect()
}

/// The cell under `heading` in a row of [`markdown_table`].
fn cell<'a>(row: &'a [(String, String)], heading: &str) -> &'a str {
    &row.iter().find(|(h, _)| h == heading).unwrap_or_else(|| panic!("no column `{heading}` in {row:?}")).1
}

/// Train, eval and report on real outputs: the report's tables hold what `train` wrote to
/// summary.json (read back through episodes.csv) and what `eval` wrote to eval.json, so the
/// writer and the reader of each file cannot drift apart.
#[test]
fn report_tables_hold_what_train_and_eval_wrote() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("tiny.toml"), tiny()).unwrap();
    navrl_ok(dir.path(), &["train", "--config", "tiny.toml", "--seed", "5", "--out", "run", "--quiet"]);
    navrl_ok(dir.path(), &["eval", "--checkpoint", "run", "--world", "obstacles_eval", "--episodes", "12"]);
    navrl_ok(dir.path(), &["report", "run"]);
    let run = dir.path().join("run");
    let json = |p: &str| -> serde_json::Value { serde_json::from_slice(&std::fs::read(run.join(p)).unwrap()).unwrap() };
    let (summary, eval) = (summary(&run), json("eval-obstacles_eval/eval.json"));
    let md = std::fs::read_to_string(run.join("figures/report.md")).unwrap();

    // The runs table: the report reads episodes.csv; train counted the same episodes into summary.json.
    let runs = markdown_table(&md, "| run |");
    assert_eq!(runs.len(), 1, "{runs:?}");
    let row = &runs[0];
    assert_eq!(cell(row, "run"), "`run`");
    assert_eq!(cell(row, "config"), summary["config"].as_str().unwrap());
    assert_eq!(cell(row, "seed"), summary["seed"].to_string());
    assert_eq!(cell(row, "algo"), summary["algo"].as_str().unwrap());
    assert_eq!(cell(row, "world"), summary["world"].as_str().unwrap());
    assert_eq!(cell(row, "episodes"), summary["episodes"].to_string());
    assert_eq!(cell(row, "env steps"), summary["env_steps"].to_string());
    // Fewer episodes than the rolling window (100): the last-100 figures cover the whole run.
    assert!(summary["episodes"].as_u64().unwrap() < summary["rolling_window"].as_u64().unwrap(), "{summary}");
    let pct = |key: &str, d: usize| format!("{:.d$}", summary[key].as_f64().unwrap());
    assert_eq!(cell(row, "collision % (last 100)"), pct("final_collision_pct", 1));
    assert_eq!(cell(row, "goal % (last 100)"), pct("final_goal_pct", 1));
    assert_eq!(cell(row, "return (last 100)"), pct("final_mean_return", 1));

    // The results table of obstacles_eval: one evaluation, read from eval.json.
    let world = md.split_once("### World `obstacles_eval`").unwrap_or_else(|| panic!("no section for obstacles_eval in:\n{md}")).1;
    let of = |key: &str, d: usize| format!("{:.d$}", eval[key].as_f64().unwrap());
    let ci = &eval["collision_ci95"];
    let rows = markdown_table(world, "| agent | evaluations |");
    assert_eq!(rows.len(), 1, "{rows:?}");
    let row = &rows[0];
    assert_eq!(cell(row, "agent"), eval["agent"].as_str().unwrap());
    assert_eq!(cell(row, "evaluations"), "1");
    let interval = format!("{} [{:.2}, {:.2}]", of("collision_pct", 2), ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
    assert_eq!(cell(row, "navrl collision %"), interval);
    assert_eq!(cell(row, "interval"), "95 % Wilson, over episodes");
    assert_eq!(cell(row, "navrl average steps"), of("avg_steps", 1));
    let rows = markdown_table(world, "| agent | collision % |");
    assert_eq!(rows.len(), 1, "{rows:?}");
    for (heading, key) in
        [("collision %", "collision_pct"), ("goal %", "goal_pct"), ("timeout %", "timeout_pct"), ("path length (m)", "avg_path_length_m")]
    {
        assert_eq!(cell(&rows[0], heading), of(key, 2), "{heading}");
    }
    assert_eq!(eval["episodes"], 12);
}
