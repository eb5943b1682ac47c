//! `navrl sweep`: runs a sweep file's runs as separate `navrl train` processes on this
//! machine, N at a time, or hands them to SLURM as a job array; `navrl sweep status` reads the
//! run directories. Every step is idempotent: a rerun after a kill continues where it stopped.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::{Args, Subcommand, ValueEnum};

use crate::sweep::{RunSpec, RunState, Sweep};

/// Arguments of `navrl sweep`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepArgs {
    /// `status FILE`: what is done, read from the run directories.
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The sweep file (`sweeps/*.toml`, docs/FORMATS.md).
    #[arg(value_name = "FILE")]
    pub file: Option<PathBuf>,
    /// Where the runs run: this machine, N at a time (`resources.cores` / `resources.threads`),
    /// or a SLURM job array with a dependent job for the evaluations and the report.
    #[arg(long, value_enum, default_value_t = Backend::Local)]
    pub backend: Backend,
    /// SLURM: print the scripts instead of submitting them.
    #[arg(long)]
    pub dry_run: bool,
    /// Train run K of the sweep only (what a SLURM array task runs).
    #[arg(long, value_name = "K", hide = true)]
    pub task: Option<usize>,
    /// Run the evaluations and the report only (what the dependent SLURM job runs).
    #[arg(long, hide = true)]
    pub finish: bool,
}

/// `navrl sweep status FILE`.
#[derive(Debug, Subcommand)]
pub enum SweepAction {
    /// Say which runs, evaluations and report are done, from the run directories (not from SLURM).
    Status {
        /// The sweep file.
        file: PathBuf,
    },
}

/// Where a sweep's runs run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// Separate processes on this machine.
    Local,
    /// A SLURM job array (`sbatch`).
    Slurm,
}

/// Runs `navrl sweep`.
pub fn run(args: SweepArgs) -> anyhow::Result<()> {
    if let Some(SweepAction::Status { file }) = &args.action {
        return status(&Sweep::load(file)?);
    }
    let file = args.file.as_ref().context("give a sweep file: navrl sweep sweeps/smoke.toml [--backend local|slurm]")?;
    let sweep = Sweep::load(file)?;
    sweep.write_configs()?;
    std::fs::create_dir_all(sweep.out.join("logs")).with_context(|| format!("creating {}", sweep.out.join("logs").display()))?;
    if let Some(k) = args.task {
        let run =
            sweep.runs.get(k).with_context(|| format!("--task {k}: the sweep has {} runs (0..{})", sweep.runs.len(), sweep.runs.len()))?;
        return train_blocking(&sweep, run);
    }
    if args.finish {
        return finish(&sweep);
    }
    match args.backend {
        Backend::Local => {
            local(&sweep)?;
            finish(&sweep)
        }
        Backend::Slurm => slurm(&sweep, args.dry_run),
    }
}

/// The `navrl` binary itself, for the child processes and the SLURM scripts.
fn navrl_exe() -> anyhow::Result<PathBuf> {
    std::env::current_exe().context("locating the navrl binary")
}

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// The `navrl train` arguments that start or continue `run`; `None` when it is trained.
fn train_args(sweep: &Sweep, run: &RunSpec) -> anyhow::Result<Option<Vec<String>>> {
    let dir = run.dir.display().to_string();
    Ok(match sweep.state(run) {
        RunState::Trained => None,
        RunState::Partial => Some(vec!["train".into(), "--resume".into(), dir, "--quiet".into()]),
        RunState::Fresh => {
            if run.dir.exists() {
                // Killed before its first checkpoint: nothing to continue, start again.
                std::fs::remove_dir_all(&run.dir).with_context(|| format!("removing the unstarted run {}", run.dir.display()))?;
            }
            let (config, seed) = (run.config_file.display().to_string(), run.seed.to_string());
            Some(vec!["train".into(), "--config".into(), config, "--seed".into(), seed, "--out".into(), dir, "--quiet".into()])
        }
    })
}

/// A child `navrl` with its output appended to `log`; it dies with the sweep (so a killed
/// sweep leaves no orphan training, and its rerun resumes from the checkpoints).
fn spawn(args: &[String], log: &Path) -> anyhow::Result<Child> {
    let out = std::fs::OpenOptions::new().create(true).append(true).open(log).with_context(|| format!("opening {}", log.display()))?;
    let mut cmd = Command::new(navrl_exe()?);
    cmd.args(args).stdin(Stdio::null()).stdout(out.try_clone()?).stderr(out);
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::process::CommandExt;
        // SAFETY: prctl is async-signal-safe; it only sets this child's parent-death signal.
        unsafe {
            cmd.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                Ok(())
            });
        }
    }
    cmd.spawn().with_context(|| format!("starting navrl {}", args.join(" ")))
}

fn log_of(sweep: &Sweep, run: &RunSpec) -> PathBuf {
    sweep.out.join("logs").join(format!("{}-s{}.log", run.config, run.seed))
}

/// Trains one run to its budget in this process's foreground (a SLURM array task).
fn train_blocking(sweep: &Sweep, run: &RunSpec) -> anyhow::Result<()> {
    let Some(args) = train_args(sweep, run)? else {
        println!("run {} is trained", run.dir.display());
        return Ok(());
    };
    let status = spawn(&args, &log_of(sweep, run))?.wait()?;
    anyhow::ensure!(status.success(), "training {} failed ({status}); see {}", run.dir.display(), log_of(sweep, run).display());
    anyhow::ensure!(sweep.state(run) == RunState::Trained, "training {} stopped before its budget; rerun to continue", run.dir.display());
    Ok(())
}

/// Trains every run, `cores / threads` at a time, with a progress line.
fn local(sweep: &Sweep) -> anyhow::Result<()> {
    let slots = (sweep.resources.cores / sweep.resources.threads).max(1);
    let mut queue: Vec<&RunSpec> = sweep.runs.iter().filter(|r| sweep.state(r) != RunState::Trained).collect();
    let total = sweep.runs.len();
    let mut done = total - queue.len();
    queue.reverse();
    let (mut running, mut failed): (Vec<(&RunSpec, Child, Instant)>, Vec<String>) = (Vec::new(), Vec::new());
    let mut durations = Vec::new();
    let clock = Instant::now();
    println!("sweep {}: {total} runs, {done} trained already, {slots} at a time -> {}", sweep.name, sweep.out.display());
    let mut last_line = Instant::now() - Duration::from_secs(60);
    while !queue.is_empty() || !running.is_empty() {
        while running.len() < slots {
            let Some(run) = queue.pop() else { break };
            if let Some(args) = train_args(sweep, run)? {
                running.push((run, spawn(&args, &log_of(sweep, run))?, Instant::now()));
            } else {
                done += 1;
            }
        }
        let mut i = 0;
        while i < running.len() {
            if let Some(status) = running[i].1.try_wait()? {
                let (run, _, started) = running.remove(i);
                if status.success() && sweep.state(run) == RunState::Trained {
                    done += 1;
                    durations.push(started.elapsed().as_secs_f64());
                } else {
                    failed.push(format!("{} ({status}; log {})", run.dir.display(), log_of(sweep, run).display()));
                }
            } else {
                i += 1;
            }
        }
        if last_line.elapsed() >= Duration::from_secs(10) || (queue.is_empty() && running.is_empty()) {
            let left = queue.len() + running.len();
            let eta = if left == 0 {
                "0 s".to_string()
            } else if durations.is_empty() {
                "? (after the first run)".to_string()
            } else {
                let mean = durations.iter().sum::<f64>() / durations.len() as f64;
                format!("{:.0} s", mean * (left as f64 / slots as f64).ceil())
            };
            println!(
                "[{:>7.1}s] runs: {done}/{total} done, {} running, {} failed, {} queued | ETA {eta}",
                clock.elapsed().as_secs_f64(),
                running.len(),
                failed.len(),
                queue.len()
            );
            last_line = Instant::now();
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    anyhow::ensure!(failed.is_empty(), "{} run(s) failed; rerun the sweep to retry them:\n  {}", failed.len(), failed.join("\n  "));
    Ok(())
}

/// The evaluations every trained run lacks, then the report over all runs.
fn finish(sweep: &Sweep) -> anyhow::Result<()> {
    let untrained: Vec<String> =
        sweep.runs.iter().filter(|r| sweep.state(r) != RunState::Trained).map(|r| r.dir.display().to_string()).collect();
    anyhow::ensure!(untrained.is_empty(), "{} run(s) are not trained yet: {}", untrained.len(), untrained.join(", "));
    let evals: Vec<(&RunSpec, crate::sweep::EvalSpec)> =
        sweep.runs.iter().flat_map(|r| sweep.missing_evals(r).into_iter().map(move |e| (r, e))).collect();
    // Inside a SLURM job, its own allocation; here, the sweep's core budget.
    let slots = std::env::var("SLURM_CPUS_PER_TASK").ok().and_then(|v| v.parse::<usize>().ok()).unwrap_or(sweep.resources.cores).max(1);
    println!("sweep {}: {} evaluations to run, {slots} at a time", sweep.name, evals.len());
    let mut queue = evals;
    queue.reverse();
    let mut running: Vec<(String, Child)> = Vec::new();
    let mut failed = Vec::new();
    while !queue.is_empty() || !running.is_empty() {
        while running.len() < slots {
            let Some((run, e)) = queue.pop() else { break };
            let mut args: Vec<String> =
                vec!["eval".into(), "--world".into(), e.world.clone(), "--checkpoint".into(), run.dir.display().to_string()];
            args.extend([
                "--act".into(),
                e.act.clone(),
                "--envs".into(),
                "1".into(),
                "--out".into(),
                e.dir(&run.dir).display().to_string(),
            ]);
            if let Some(n) = e.episodes {
                args.extend(["--episodes".into(), n.to_string()]);
            }
            running.push((format!("{} on {}", run.dir.display(), e.world), spawn(&args, &log_of(sweep, run))?));
        }
        let mut i = 0;
        while i < running.len() {
            if let Some(status) = running[i].1.try_wait()? {
                let (what, _) = running.remove(i);
                if !status.success() {
                    failed.push(format!("{what} ({status})"));
                }
            } else {
                i += 1;
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    anyhow::ensure!(failed.is_empty(), "evaluation(s) failed: {}", failed.join(", "));
    if sweep.report {
        let mut args: Vec<String> = vec!["report".into()];
        args.extend(sweep.runs.iter().map(|r| r.dir.display().to_string()));
        args.extend(["--out".into(), sweep.report_dir().display().to_string()]);
        let log = sweep.out.join("logs").join("report.log");
        let status = spawn(&args, &log)?.wait()?;
        anyhow::ensure!(status.success(), "navrl report failed ({status}); see {}", log.display());
        println!("report: {}", sweep.report_dir().join("report.md").display());
    }
    Ok(())
}

/// `navrl sweep status`.
fn status(sweep: &Sweep) -> anyhow::Result<()> {
    println!("sweep {} ({}) -> {}", sweep.name, sweep.path.display(), sweep.out.display());
    let mut counts = [0usize; 3];
    for r in &sweep.runs {
        let state = sweep.state(r);
        counts[state as usize] += 1;
        let all = sweep.evals_of(r).len();
        let evals = all - sweep.missing_evals(r).len();
        let word = match state {
            RunState::Fresh => "not started",
            RunState::Partial => "partial (resumes from its checkpoint)",
            RunState::Trained => "trained",
        };
        println!("  [{:>3}] {:<32} {word:<38} evaluations {evals}/{all}", r.index, format!("{}-s{}", r.config, r.seed));
    }
    let report = sweep.report_dir().join("report.md").exists();
    println!(
        "runs: {} trained, {} partial, {} not started; report: {}",
        counts[RunState::Trained as usize],
        counts[RunState::Partial as usize],
        counts[RunState::Fresh as usize],
        if report { "written" } else { "not yet" }
    );
    Ok(())
}

/// The job array and the dependent job, as sbatch scripts.
fn slurm_scripts(sweep: &Sweep) -> anyhow::Result<(String, String)> {
    let exe = navrl_exe()?;
    let file = absolute(&sweep.path);
    let logs = absolute(&sweep.out.join("logs"));
    let cwd = std::env::current_dir()?;
    let r = &sweep.resources;
    let partition = r.partition.as_ref().map(|p| format!("#SBATCH --partition={p}\n")).unwrap_or_default();
    let head = |name: &str| {
        format!(
            "#!/bin/bash\n#SBATCH --job-name=navrl-{}-{name}\n#SBATCH --cpus-per-task={}\n#SBATCH --time={}\n#SBATCH --mem={}\n{partition}#SBATCH --chdir={}\n",
            sweep.name,
            r.cpus_per_task,
            r.time,
            r.mem,
            cwd.display()
        )
    };
    // Requeue-safe: a task reruns `--task K`, which resumes run K from its last checkpoint.
    let array = format!(
        "{}#SBATCH --array=0-{}\n#SBATCH --requeue\n#SBATCH --output={}/slurm-%A_%a.out\nexec {} sweep {} --task \"$SLURM_ARRAY_TASK_ID\"\n",
        head("train"),
        sweep.runs.len() - 1,
        logs.display(),
        exe.display(),
        file.display()
    );
    let post = format!(
        "{}#SBATCH --output={}/slurm-finish-%j.out\nexec {} sweep {} --finish\n",
        head("finish"),
        logs.display(),
        exe.display(),
        file.display()
    );
    Ok((array, post))
}

/// Writes the scripts and submits them (`--dry-run`: prints them).
fn slurm(sweep: &Sweep, dry_run: bool) -> anyhow::Result<()> {
    let (array, post) = slurm_scripts(sweep)?;
    let dir = sweep.out.join("slurm");
    std::fs::create_dir_all(&dir)?;
    let (a, p) = (dir.join("train.sbatch"), dir.join("finish.sbatch"));
    crate::fsutil::atomic_write(&a, array.as_bytes())?;
    crate::fsutil::atomic_write(&p, post.as_bytes())?;
    if dry_run {
        println!("# {}\n{array}\n# {} (submitted with --dependency=afterok:<the array's job id>)\n{post}", a.display(), p.display());
        return Ok(());
    }
    let submit = |args: &[&str]| -> anyhow::Result<String> {
        let out = Command::new("sbatch").args(args).output().context("running sbatch (is SLURM installed and on PATH?)")?;
        anyhow::ensure!(out.status.success(), "sbatch {}: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim());
        Ok(String::from_utf8_lossy(&out.stdout).trim().split(';').next().unwrap_or_default().to_string())
    };
    let job = submit(&["--parsable", &a.display().to_string()])?;
    let after = submit(&["--parsable", &format!("--dependency=afterok:{job}"), &p.display().to_string()])?;
    println!("submitted job array {job} ({} runs) and job {after} (evaluations and report, after the array)", sweep.runs.len());
    println!("progress: navrl sweep status {}", sweep.path.display());
    Ok(())
}
