//! `navrl bench env`: env steps per second and the per-stage split.

use std::time::Instant;

use anyhow::Context;
use clap::Args;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::env::{EnvConfig, RewardKind, StageTimes, VecEnv};
use crate::render::RendererKind;
use crate::sim::World;

/// Arguments of `navrl bench env`.
///
/// Drives the environment with seeded uniformly random actions, resetting
/// each env when its episode ends, and reports env steps per second (wall
/// time, resets included) and the time spent in physics, depth rendering,
/// the laser and everything else.
#[derive(Debug, Args)]
pub struct BenchEnvArgs {
    /// World name (./worlds/NAME.toml, else the shipped one) or path to a world file.
    #[arg(long, default_value = "obstacles")]
    pub world: String,
    /// Depth renderer: cpu, wgpu or auto (wgpu if an adapter exists, else cpu).
    #[arg(long, default_value = "cpu")]
    pub renderer: String,
    /// Depth image size in pixels, WIDTHxHEIGHT.
    #[arg(long, default_value = "80x64")]
    pub size: String,
    /// Number of environments stepped together (physics in parallel, one batched render).
    #[arg(long, default_value_t = 1)]
    pub envs: usize,
    /// Total env steps to time (summed over all envs), after 100 warm-up steps per env.
    #[arg(long, default_value_t = 5000)]
    pub steps: usize,
    /// Worker threads for parallel physics and rendering (0: one per core).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Reward function (default: negative for worlds with goals, else simple).
    #[arg(long)]
    pub reward: Option<String>,
    /// Physics substeps per 0.2 s control step (>= 10: dt <= 0.02 s).
    #[arg(long, default_value_t = 10)]
    pub substeps: usize,
    /// Run rapier on every step instead of only when an obstacle is within reach (measures the fast path).
    #[arg(long)]
    pub always_rapier: bool,
    /// Seed of the action and episode RNG.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print one JSON object as the last line of stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `navrl bench env`.
pub fn run(args: BenchEnvArgs) -> anyhow::Result<()> {
    anyhow::ensure!(args.envs >= 1, "--envs must be at least 1");
    anyhow::ensure!(args.steps >= 1, "--steps must be at least 1");
    anyhow::ensure!(args.substeps >= 10, "--substeps must be at least 10 (physics dt <= 0.02 s)");
    let (width, height) = super::super::render::parse_size(&args.size)?;
    let renderer: RendererKind = args.renderer.parse()?;
    let world = World::load(&args.world)?;
    let reward: RewardKind = match &args.reward {
        Some(r) => r.parse()?,
        None if world.goals.is_empty() => RewardKind::Simple,
        None => RewardKind::Negative,
    };
    let mut cfg = EnvConfig::new(&args.world, reward);
    cfg.width = width;
    cfg.height = height;
    cfg.renderer = renderer;
    cfg.physics.substeps = args.substeps;
    cfg.physics.always_rapier = args.always_rapier;
    let pool = rayon::ThreadPoolBuilder::new().num_threads(args.threads).build().context("building the thread pool")?;
    let threads = pool.current_num_threads();
    let r = pool.install(|| measure(&cfg, &args))?;
    let (name, t, wall, steps) = r;
    let sps = steps as f64 / wall;
    let secs = |d: std::time::Duration| d.as_secs_f64();
    let other = (wall - secs(t.physics) - secs(t.render) - secs(t.laser)).max(0.0);
    let pct = |x: f64| 100.0 * x / wall;
    let rapier_share = if t.steps > 0 { t.rapier_steps as f64 / t.steps as f64 } else { 0.0 };
    println!(
        "bench env: world {} | renderer {name} | {width}x{height} | {} env(s) | {threads} thread(s) | {} substeps",
        world.name, args.envs, args.substeps
    );
    println!("  {steps} env steps in {wall:.3} s = {sps:.0} env steps/s ({:.1} µs/step)", 1e6 * wall / steps as f64);
    println!(
        "  physics {:.1} %  render {:.1} %  laser {:.1} %  other {:.1} %  (rapier ran on {:.1} % of steps)",
        pct(secs(t.physics)),
        pct(secs(t.render)),
        pct(secs(t.laser)),
        pct(other),
        100.0 * rapier_share
    );
    if args.json {
        let j = serde_json::json!({
            "bench": "env", "world": world.name, "renderer": name, "width": width, "height": height,
            "envs": args.envs, "threads": threads, "substeps": args.substeps, "always_rapier": args.always_rapier,
            "steps": steps, "wall_s": wall, "env_steps_per_s": sps,
            "physics_s": secs(t.physics), "render_s": secs(t.render), "laser_s": secs(t.laser), "other_s": other,
            "rapier_step_share": rapier_share,
        });
        println!("{j}");
    }
    Ok(())
}

/// Warm-up, then timed steps; returns (renderer name, stage times, wall s, steps).
fn measure(cfg: &EnvConfig, args: &BenchEnvArgs) -> anyhow::Result<(String, StageTimes, f64, usize)> {
    let n = args.envs;
    let mut venv = VecEnv::new(cfg, n)?;
    let mut rng = Pcg64Mcg::seed_from_u64(args.seed);
    let mut episode_seed = args.seed.wrapping_mul(1_000_003);
    let seeds: Vec<u64> = (0..n as u64).map(|i| episode_seed + i).collect();
    episode_seed += n as u64;
    venv.reset_all(&seeds)?;
    let n_actions = cfg.actions.len();
    let mut actions = vec![0usize; n];
    let mut done = vec![false; n];
    let mut run = |venv: &mut VecEnv, rounds: usize| -> anyhow::Result<()> {
        for _ in 0..rounds {
            for a in actions.iter_mut() {
                *a = rng.random_range(0..n_actions);
            }
            let outs = venv.step(&actions)?;
            for (d, o) in done.iter_mut().zip(outs) {
                *d = o.terminated || o.truncated;
            }
            for (i, &d) in done.iter().enumerate() {
                if d {
                    if n == 1 {
                        // A procedural world draws a new layout for every episode, as training does.
                        venv.use_layout(crate::sim::procedural::train_layout_seed(episode_seed))?;
                    }
                    venv.reset(i, episode_seed)?;
                    episode_seed += 1;
                }
            }
        }
        Ok(())
    };
    run(&mut venv, 100)?;
    venv.reset_times();
    let rounds = args.steps.div_ceil(n);
    let t0 = Instant::now();
    run(&mut venv, rounds)?;
    let wall = t0.elapsed().as_secs_f64();
    Ok((venv.renderer_name(), venv.times(), wall, rounds * n))
}
