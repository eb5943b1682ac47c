//! What the suite's test files share: the one way to run the built `navrl` binary, the tiny
//! training config, the training options and run outputs the training tests compare, and the
//! render tests' helpers.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Once;

use navrl::config::Config;
use navrl::render::{CameraModel, DepthRenderer, WgpuRenderer};
use navrl::sim::{Pose2, Scene};
use navrl::train::TrainOptions;

/// `navrl ARGS` in `dir`, not yet run: for a child the test signals or kills, or pipes.
pub fn navrl_command<S: AsRef<OsStr>>(dir: &Path, args: &[S]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_navrl"));
    c.args(args).current_dir(dir);
    c
}

/// Runs `navrl ARGS` in `dir` and returns its output, whatever its exit status.
pub fn navrl<S: AsRef<OsStr>>(dir: &Path, args: &[S]) -> Output {
    navrl_command(dir, args).output().expect("runs navrl")
}

/// Runs `navrl ARGS` in `dir`, which must succeed: else the test fails with the command, the
/// folder, the exit status and both streams.
pub fn navrl_ok<S: AsRef<OsStr>>(dir: &Path, args: &[S]) -> Output {
    let out = navrl(dir, args);
    let shown: Vec<String> = args.iter().map(|a| a.as_ref().to_string_lossy().into_owned()).collect();
    assert!(
        out.status.success(),
        "navrl {shown:?} failed ({}) in {}:\nstdout: {}\nstderr: {}",
        out.status,
        dir.display(),
        stdout(&out),
        stderr(&out)
    );
    out
}

/// [`navrl_ok`]'s standard output as text (results, `--json` lines).
pub fn navrl_stdout<S: AsRef<OsStr>>(dir: &Path, args: &[S]) -> String {
    stdout(&navrl_ok(dir, args))
}

/// [`navrl_ok`]'s standard error as text (progress lines such as `training ...` go there).
pub fn navrl_stderr<S: AsRef<OsStr>>(dir: &Path, args: &[S]) -> String {
    stderr(&navrl_ok(dir, args))
}

/// A run's standard output as text (results, `--json` lines).
pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A run's standard error as text (errors, warnings, progress such as `training ...`).
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The suite's tiny training config: Rainbow or D3QN (`ALGO`, see [`tiny_toml`]) on the obstacle
/// world with 36x36 images and 16 hidden units, learning from step 40 on every second step, for
/// 240 env steps, checkpointing only when a session ends. A run takes seconds.
const TINY: &str = r#"
[env]
world = "obstacles"
reward = "simple"
width = 36
height = 36
renderer = "cpu"

[agent]
algo = "ALGO"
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
diagnostics_every = 5
"#;

/// [`TINY`] for `algo` (`rainbow` or `d3qn`) with each `(text, replacement)` of `edits` made.
/// An edit whose text is not there fails the test, which would otherwise run the unedited config.
pub fn tiny_toml(algo: &str, edits: &[(&str, &str)]) -> String {
    let mut text = TINY.replace("ALGO", algo);
    if algo == "d3qn" {
        text = text.replace("atoms = 11\n", ""); // Rainbow's key: refused in a D3QN config
    }
    for (from, to) in edits {
        assert!(text.contains(from), "no `{from}` in the tiny config:\n{text}");
        text = text.replacen(from, to, 1);
    }
    text
}

/// [`tiny_toml`]'s Rainbow with a 400-step budget, written to `dir/tiny.toml`: room for the
/// second session a resume test needs.
pub fn tiny_resumable(dir: &Path) -> Config {
    write_config(dir, "tiny.toml", &tiny_toml("rainbow", &[("env_steps = 240", "env_steps = 400")]))
}

/// `text` written to `dir/name` and loaded as a config (its name is the file's stem).
pub fn write_config(dir: &Path, name: &str, text: &str) -> Config {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    Config::load(&path).unwrap()
}

/// Flips one bit near the end of `path`: inside a safetensors file's data, past its header.
pub fn flip_a_byte(path: &Path) {
    let mut bytes = std::fs::read(path).unwrap();
    let i = bytes.len() - 5;
    bytes[i] ^= 0x40;
    std::fs::write(path, bytes).unwrap();
}

/// A run's `summary.json`.
pub fn summary(run: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(run.join("summary.json")).unwrap()).unwrap()
}

/// Training options for in-process runs: quiet, into `out`, ending the session after `session`
/// episodes if given, without the end-of-run evaluation and report.
pub fn train_opts(out: PathBuf, session: Option<u64>) -> TrainOptions {
    TrainOptions { out: Some(out), quiet: true, session_episodes: session, skip_extras: true, ..Default::default() }
}

/// A run's `episodes.csv` rows without the wall-clock columns (wall_time_s, steps_per_s):
/// what two runs of the same seed must agree on.
pub fn episode_rows(run: &Path) -> Vec<String> {
    std::fs::read_to_string(run.join("episodes.csv"))
        .unwrap()
        .lines()
        .map(|l| l.split(',').enumerate().filter(|(i, _)| *i != 8 && *i != 9).map(|(_, c)| c).collect::<Vec<_>>().join(","))
        .collect()
}

/// Points `XDG_RUNTIME_DIR` at a private directory if it is unset, once per process and before
/// any wgpu instance: changing the environment is only sound while nothing else reads it, and
/// every in-process wgpu use of the suite goes through here first.
pub fn ensure_xdg_runtime_dir() {
    static ONCE: Once = Once::new();
    ONCE.call_once(navrl::render::wgpu::ensure_xdg_runtime_dir);
}

/// The wgpu renderer, or None (with a notice) when there is no adapter and none is required.
/// CI exports NAVRL_REQUIRE_WGPU=1, so there a missing adapter fails loudly.
pub fn wgpu_or_skip(test: &str) -> Option<WgpuRenderer> {
    ensure_xdg_runtime_dir();
    match WgpuRenderer::new() {
        Ok(r) => Some(r),
        Err(e) if std::env::var("NAVRL_REQUIRE_WGPU").as_deref() == Ok("1") => {
            panic!("{test}: NAVRL_REQUIRE_WGPU=1 but no wgpu adapter: {e}")
        }
        Err(e) => {
            eprintln!("NOTICE: {test} skipped: no wgpu adapter ({e}); set NAVRL_REQUIRE_WGPU=1 to make this fail");
            None
        }
    }
}

/// Renders `poses` with both; returns (pixels differing by more than `tol`,
/// pixels, median absolute difference over pixels where both see a surface).
pub fn compare(
    a: &mut dyn DepthRenderer,
    b: &mut dyn DepthRenderer,
    scene: &Scene,
    cam: &CameraModel,
    poses: &[Pose2],
    tol: f32,
) -> (usize, usize, f32) {
    a.set_scene(scene).unwrap();
    b.set_scene(scene).unwrap();
    let n = poses.len() * cam.pixels();
    let (mut x, mut y) = (vec![0.0f32; n], vec![-1.0f32; n]);
    a.render(cam, poses, &mut x).unwrap();
    b.render(cam, poses, &mut y).unwrap();
    let bad = x.iter().zip(&y).filter(|(p, q)| (**p - **q).abs() > tol).count();
    let mut both: Vec<f32> = x.iter().zip(&y).filter(|(p, q)| **p > 0.0 && **q > 0.0).map(|(p, q)| (p - q).abs()).collect();
    both.sort_by(f32::total_cmp);
    (bad, n, both.get(both.len() / 2).copied().unwrap_or(0.0))
}
