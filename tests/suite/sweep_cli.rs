//! `navrl sweep`: the local backend runs every run, evaluation and the report; a rerun does
//! nothing twice; a sweep killed in the middle continues to the very runs a straight sweep
//! makes; bad sweep files are refused naming file, line and field; SLURM scripts (dry run).

use std::path::Path;

use crate::common::{episode_rows, navrl, navrl_command, navrl_stdout, summary};

fn smoke(dir: &Path) {
    std::fs::create_dir_all(dir.join("sweeps")).unwrap();
    std::fs::copy(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/smoke.toml"), dir.join("sweeps/smoke.toml")).unwrap();
}

#[test]
fn the_smoke_sweep_runs_everything_once() {
    let tmp = tempfile::tempdir().unwrap();
    smoke(tmp.path());
    let out = navrl_stdout(tmp.path(), &["sweep", "sweeps/smoke.toml", "--backend", "local"]);
    assert!(out.contains("4 runs, 0 trained already, 2 at a time"), "{out}");
    let root = tmp.path().join("runs/sweeps/smoke");
    for run in ["quick-s1", "quick-s2", "simple_d3qn-s1", "simple_d3qn-s2"] {
        let s = summary(&root.join(run));
        assert_eq!(s["stopped"], "budget", "{run}");
        assert!(root.join(run).join("eval-obstacles_eval-greedy/eval.json").exists(), "{run}: evaluation");
        // The sweep's overrides reached the run, and its seed.
        let cfg = std::fs::read_to_string(root.join(run).join("config.toml")).unwrap();
        assert!(cfg.contains("width = 36") && cfg.contains("threads = 1"), "{run}: {cfg}");
        assert_eq!(s["seed"].as_u64().unwrap(), if run.ends_with("s1") { 1 } else { 2 });
    }
    let report = std::fs::read_to_string(root.join("report/report.md")).unwrap();
    assert!(report.contains("quick") && report.contains("simple_d3qn"), "{report:.400}");
    let status = navrl_stdout(tmp.path(), &["sweep", "status", "sweeps/smoke.toml"]);
    assert!(status.contains("runs: 4 trained, 0 partial, 0 not started; report: written"), "{status}");
    // A rerun trains and evaluates nothing again.
    let before = std::fs::metadata(root.join("quick-s1/episodes.csv")).unwrap().modified().unwrap();
    let out = navrl_stdout(tmp.path(), &["sweep", "sweeps/smoke.toml"]);
    assert!(out.contains("4 trained already") && out.contains("0 evaluations to run"), "{out}");
    assert_eq!(std::fs::metadata(root.join("quick-s1/episodes.csv")).unwrap().modified().unwrap(), before);
}

#[test]
fn a_sweep_killed_in_the_middle_continues_to_the_straight_sweeps_runs() {
    let tmp = tempfile::tempdir().unwrap();
    smoke(tmp.path());
    // Longer runs, so the kill lands inside them.
    let text = std::fs::read_to_string(tmp.path().join("sweeps/smoke.toml")).unwrap();
    let text = text
        .replace("\"train.env_steps\" = 300", "\"train.env_steps\" = 4000")
        .replace("\"train.episodes\" = 12", "\"train.episodes\" = 150");
    let (a, b) = (text.replace("runs/sweeps/smoke", "runs/killed"), text.replace("runs/sweeps/smoke", "runs/straight"));
    std::fs::write(tmp.path().join("sweeps/killed.toml"), a).unwrap();
    std::fs::write(tmp.path().join("sweeps/straight.toml"), b).unwrap();
    let mut child = navrl_command(tmp.path(), &["sweep", "sweeps/killed.toml"]).stdout(std::process::Stdio::null()).spawn().unwrap();
    // Kill -9 once a run has a checkpoint and before every run is done.
    let root = tmp.path().join("runs/killed");
    let t0 = std::time::Instant::now();
    loop {
        let ckpt = ["quick-s1", "quick-s2"].iter().any(|r| root.join(r).join("checkpoints/latest").exists());
        if ckpt || t0.elapsed().as_secs() > 60 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    // The children die with the sweep (a parent-death signal); on a loaded machine that can take
    // a moment, and a rerun beside a dying child would share its run directory.
    let t0 = std::time::Instant::now();
    while processes_in(tmp.path()) > 0 && t0.elapsed().as_secs() < 20 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert_eq!(processes_in(tmp.path()), 0, "the sweep's children outlived it");
    let status = navrl_stdout(tmp.path(), &["sweep", "status", "sweeps/killed.toml"]);
    assert!(!status.contains("report: written"), "the kill came before the end: {status}");
    let rerun = navrl(tmp.path(), &["sweep", "sweeps/killed.toml"]);
    if !rerun.status.success() {
        let logs: Vec<String> = std::fs::read_dir(root.join("logs"))
            .map(|d| {
                d.flatten().map(|e| format!("{}:\n{}", e.path().display(), std::fs::read_to_string(e.path()).unwrap_or_default())).collect()
            })
            .unwrap_or_default();
        panic!("the rerun failed: {}\n{}", String::from_utf8_lossy(&rerun.stderr), logs.join("\n"));
    }
    navrl_stdout(tmp.path(), &["sweep", "sweeps/straight.toml"]);
    for run in ["quick-s1", "quick-s2", "simple_d3qn-s1", "simple_d3qn-s2"] {
        let (k, s) = (episode_rows(&root.join(run)), episode_rows(&tmp.path().join("runs/straight").join(run)));
        assert_eq!(k, s, "{run}: the killed and rerun sweep's episodes differ from the straight sweep's");
    }
    assert!(root.join("report/report.md").exists());
}

#[test]
fn bad_sweep_files_are_refused_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    smoke(tmp.path());
    let base = std::fs::read_to_string(tmp.path().join("sweeps/smoke.toml")).unwrap();
    for (from, to, says) in [
        ("seeds = [1, 2]", "seeds = []", "field `seeds`"),
        ("seeds = [1, 2]", "seeds = [1, 1]", "twice"),
        ("configs = [\"quick\", \"simple_d3qn\"]", "configs = [\"quick\", \"nowhere\"]", "field `configs[1]`"),
        ("\"agent.hidden\" = 16", "\"agent.hidden\" = 0", "agent.hidden"),
        ("\"agent.hidden\" = 16", "\"agent.hiden\" = 16", "hiden"),
        ("\"agent.hidden\" = 16", "\"hidden\" = 16", "field `overrides.hidden`"),
        ("[overrides.quick]", "[overrides.quik]", "field `overrides.quik`"),
        ("world = \"obstacles_eval\"", "world = \"nowhere\"", "field `eval[0].world`"),
        ("threads = 1 ", "threads = 8 ", "field `resources.threads`"),
        ("name = \"smoke\"", "name = \"smoke\"\nbudget = 3", "unknown field `budget`"),
    ] {
        assert!(base.contains(from), "{from}");
        std::fs::write(tmp.path().join("sweeps/bad.toml"), base.replace(from, to)).unwrap();
        let out = navrl(tmp.path(), &["sweep", "sweeps/bad.toml"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{to}: {err}");
        assert!(err.contains("sweeps/bad.toml:") && err.contains(says), "{to}: expected `{says}` in: {err}");
        assert!(!tmp.path().join("runs/sweeps/smoke").join("quick-s1").exists(), "{to}: refused before any run");
    }
}

#[test]
fn the_slurm_backend_writes_a_requeueable_array_and_a_dependent_job() {
    let tmp = tempfile::tempdir().unwrap();
    smoke(tmp.path());
    let out = navrl_stdout(tmp.path(), &["sweep", "sweeps/smoke.toml", "--backend", "slurm", "--dry-run"]);
    for want in [
        "#SBATCH --array=0-3",
        "#SBATCH --cpus-per-task=1",
        "#SBATCH --time=00:10:00",
        "#SBATCH --mem=2G",
        "#SBATCH --requeue",
        "--task \"$SLURM_ARRAY_TASK_ID\"",
        "--finish",
        "--dependency=afterok",
    ] {
        assert!(out.contains(want), "missing `{want}` in:\n{out}");
    }
    assert!(tmp.path().join("runs/sweeps/smoke/slurm/train.sbatch").exists());
    // An array task trains its one run; the finishing job evaluates and reports.
    navrl_stdout(tmp.path(), &["sweep", "sweeps/smoke.toml", "--task", "2"]);
    let status = navrl_stdout(tmp.path(), &["sweep", "status", "sweeps/smoke.toml"]);
    assert!(status.contains("runs: 1 trained, 0 partial, 3 not started"), "{status}");
    let out = navrl(tmp.path(), &["sweep", "sweeps/smoke.toml", "--finish"]);
    assert_eq!(out.status.code(), Some(2), "finishing before every run is trained is an error");
}

#[test]
fn the_shipped_paper_sweep_is_valid_and_evaluates_each_agent_on_its_worlds() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(tmp.path().join("sweeps")).unwrap();
    std::fs::copy(concat!(env!("CARGO_MANIFEST_DIR"), "/sweeps/paper.toml"), tmp.path().join("sweeps/paper.toml")).unwrap();
    let status = navrl_stdout(tmp.path(), &["sweep", "status", "sweeps/paper.toml"]);
    assert!(status.contains("runs: 0 trained, 0 partial, 27 not started"), "{status}");
    assert!(status.lines().any(|l| l.contains("simple_rainbow-s1") && l.ends_with("evaluations 0/3")), "{status}");
    assert!(status.lines().any(|l| l.contains("negative_rainbow-s3") && l.ends_with("evaluations 0/2")), "{status}");
}

/// Processes other than this one whose working directory is `dir` (a sweep's children run there).
fn processes_in(dir: &Path) -> usize {
    let dir = dir.canonicalize().unwrap_or_else(|_| dir.to_path_buf());
    let me = std::process::id().to_string();
    let Ok(procs) = std::fs::read_dir("/proc") else { return 0 };
    procs
        .flatten()
        .filter(|p| p.file_name().to_str().is_some_and(|n| n.bytes().all(|b| b.is_ascii_digit()) && n != me))
        .filter(|p| std::fs::read_link(p.path().join("cwd")).is_ok_and(|c| c == dir))
        .count()
}
