//! `navrl bench planner`: plans per second and control steps per second of the
//! classical baseline on one world.
//!
//! Stages timed apart: the global search alone (A* and Dijkstra), a full
//! episode plan (A* + QP smoothing + the DWA's two distance maps), one DWA
//! control decision, and a whole control step with the rapier robot and laser.

use std::time::{Duration, Instant};

use clap::Args;

use crate::eval::baseline::{Driver, EpisodeSpec, RapierDriver};
use crate::planner::{Algorithm, Baseline, BaselineConfig, Envelope};
use crate::sim::World;

/// Arguments of `navrl bench planner`.
#[derive(Debug, Args)]
pub struct BenchPlannerArgs {
    /// World to plan on (needs goals).
    #[arg(long, default_value = "navigation_eval")]
    pub world: String,
    /// DWA velocity envelope: `agent` or `turtlebot`.
    #[arg(long, default_value = "agent")]
    pub envelope: Envelope,
    /// Seconds per stage.
    #[arg(long, default_value_t = 0.5)]
    pub seconds: f64,
    /// Print one JSON object as the last line of stdout.
    #[arg(long)]
    pub json: bool,
}

/// Calls `f` repeatedly for at least `budget`; returns calls per second.
fn rate(budget: Duration, mut f: impl FnMut() -> usize) -> f64 {
    let t0 = Instant::now();
    let mut n = 0;
    while t0.elapsed() < budget || n == 0 {
        n += f();
    }
    n as f64 / t0.elapsed().as_secs_f64()
}

/// Runs `navrl bench planner`.
pub fn run(args: BenchPlannerArgs) -> anyhow::Result<()> {
    let world = World::load(&args.world)?;
    if world.goals.is_empty() {
        anyhow::bail!("world `{}` has no goals: the planner benchmark plans to goals", world.name);
    }
    let budget = Duration::from_secs_f64(args.seconds.max(0.01));
    let pairs: Vec<(usize, usize)> = (0..world.starts.len()).flat_map(|s| (0..world.goals.len()).map(move |g| (s, g))).collect();
    let mut cfg = BaselineConfig::for_collision_distance(args.envelope, world.rules.collision_distance, 0.05);
    let t0 = Instant::now();
    let mut baseline = Baseline::new(&world.scene, cfg)?;
    let grid_ms = t0.elapsed().as_secs_f64() * 1e3;
    let (w, h) = (baseline.grid().width, baseline.grid().height);

    let mut k = 0;
    let mut search_rate = |baseline: &mut Baseline| {
        rate(budget, || {
            let (s, g) = pairs[k % pairs.len()];
            k += 1;
            let s = world.starts[s];
            std::hint::black_box(baseline.global_path([s.x, s.y], world.goals[g]));
            1
        })
    };
    let astar = search_rate(&mut baseline);
    cfg.algorithm = Algorithm::Dijkstra;
    let mut dijkstra_baseline = Baseline::new(&world.scene, cfg)?;
    let dijkstra = search_rate(&mut dijkstra_baseline);

    let mut k = 0;
    let plans = rate(budget, || {
        let (s, g) = pairs[k % pairs.len()];
        k += 1;
        baseline.plan(world.starts[s], world.goals[g]).map(|p| std::hint::black_box(p.smooth.points.len())).unwrap_or(0);
        1
    });

    // Poses to decide at: one rapier episode per pair, recorded once.
    let mut driver = RapierDriver::new(&world);
    let mut episodes: Vec<(usize, Vec<crate::sim::Pose2>)> = Vec::new();
    let mut drive_steps = 0usize;
    let t_drive = Instant::now();
    for (i, &(s, g)) in pairs.iter().enumerate() {
        let spec = EpisodeSpec { index: i, start: s, goal: Some(g), seed: i as u64, jitter: [0.0; 3] };
        let start = driver.reset(&world, &spec)?;
        baseline.plan(start, world.goals[g])?;
        let mut poses = vec![start];
        for _ in 0..world.rules.max_steps {
            let c = baseline.act(*poses.last().expect("non-empty"));
            let step = driver.step(c.v, c.omega);
            poses.push(step.pose);
            drive_steps += 1;
            if step.done {
                break;
            }
        }
        episodes.push((g, poses));
        if t_drive.elapsed() > budget * 4 {
            break;
        }
    }
    let episode_steps_per_s = drive_steps as f64 / t_drive.elapsed().as_secs_f64();

    // DWA decisions alone, replaying the recorded poses (each episode re-planned first,
    // outside the timed part).
    let (mut control_time, mut control_steps, mut e) = (Duration::ZERO, 0usize, 0usize);
    let t_all = Instant::now();
    while t_all.elapsed() < budget || control_steps == 0 {
        let (g, poses) = &episodes[e % episodes.len()];
        e += 1;
        baseline.plan(poses[0], world.goals[*g])?;
        let t = Instant::now();
        for p in poses {
            std::hint::black_box(baseline.act(*p));
        }
        control_time += t.elapsed();
        control_steps += poses.len();
    }
    let control_steps_per_s = control_steps as f64 / control_time.as_secs_f64().max(1e-9);

    println!(
        "bench planner: world {} ({w}×{h} cells at {} m), envelope {}; grid build {grid_ms:.1} ms",
        world.name,
        baseline.grid().config.resolution,
        args.envelope.name()
    );
    println!("  global search: A* {astar:.0} plans/s, Dijkstra {dijkstra:.0} plans/s");
    println!("  episode plan (A* + QP smoothing + DWA maps): {plans:.0} plans/s");
    println!("  DWA control decisions: {control_steps_per_s:.0} steps/s");
    println!("  control steps with the rapier robot + laser + DWA: {episode_steps_per_s:.0} steps/s");
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "bench": "planner", "world": world.name, "envelope": args.envelope.name(),
                "grid_cells": w * h, "grid_build_ms": grid_ms,
                "astar_plans_per_s": astar, "dijkstra_plans_per_s": dijkstra,
                "episode_plans_per_s": plans, "control_steps_per_s": control_steps_per_s,
                "rapier_control_steps_per_s": episode_steps_per_s,
            })
        );
    }
    Ok(())
}
