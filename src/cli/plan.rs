//! `navrl plan`: plan and drive one episode with the classical baseline and draw
//! it, or (`--all`) evaluate the baseline on the world's whole episode list.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::eval::baseline::{evaluate_with, BaselineOptions, EpisodeSpec, MAP_NOTE};
use crate::eval::{self, EvalOptions};
use crate::planner::draw::{draw, Overlay, LEGEND};
use crate::planner::{Algorithm, Envelope};
use crate::sim::World;

/// Arguments of `navrl plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// World name (./worlds/<name>.toml, else the shipped one) or path.
    #[arg(long)]
    pub world: String,
    /// Index of the start pose in the world's list.
    #[arg(long, default_value_t = 0)]
    pub start: usize,
    /// Index of the goal in the world's list.
    #[arg(long, default_value_t = 0)]
    pub goal: usize,
    /// Write a top-down PNG of the grid, paths and driven trajectory here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// DWA velocity envelope: `agent` (v ≤ 0.4 m/s, abs(ω) ≤ π/6) or `turtlebot`.
    #[arg(long, default_value = "agent")]
    pub envelope: Envelope,
    /// Global search: `astar` or `dijkstra` (same path cost).
    #[arg(long, default_value = "astar", value_parser = parse_algorithm)]
    pub algorithm: Algorithm,
    /// Drive the kinematic unicycle instead of the rapier robot.
    #[arg(long)]
    pub kinematic: bool,
    /// Evaluate the world's full episode list instead of one episode.
    #[arg(long)]
    pub all: bool,
    /// Episodes for `--all` (default: the world's `eval_episodes`), ≥ 1.
    #[arg(long, value_parser = super::at_least_one::<usize>)]
    pub episodes: Option<usize>,
    /// Seed of the episode list for `--all`.
    #[arg(long, default_value_t = 1_000_000)]
    pub seed: u64,
    /// Directory for `eval.json` and `trajectories.csv` (with `--all`).
    #[arg(long)]
    pub out_dir: Option<PathBuf>,
    /// Print the result as one JSON object on the last line of stdout.
    #[arg(long)]
    pub json: bool,
}

fn parse_algorithm(s: &str) -> Result<Algorithm, String> {
    match s {
        "astar" | "a*" => Ok(Algorithm::AStar),
        "dijkstra" => Ok(Algorithm::Dijkstra),
        other => Err(format!("unknown algorithm `{other}` (expected `astar` or `dijkstra`)")),
    }
}

/// Runs `navrl plan`.
pub fn run(args: PlanArgs) -> anyhow::Result<()> {
    let world = World::load(&args.world)?;
    if world.goals.is_empty() {
        anyhow::bail!("world `{}` has no goals: the baseline plans to a goal", world.name);
    }
    crate::planner::CostGrid::check_fits(&world, crate::planner::GridConfig::default().resolution)?;
    if args.all {
        return run_all(&args);
    }
    if args.start >= world.starts.len() || args.goal >= world.goals.len() {
        anyhow::bail!(
            "--start {} / --goal {} out of range: world `{}` has {} starts and {} goals",
            args.start,
            args.goal,
            world.name,
            world.starts.len(),
            world.goals.len()
        );
    }
    let spec = EpisodeSpec { index: 0, start: args.start, goal: Some(args.goal), seed: args.seed, jitter: [0.0; 3] };
    let setup = options(&args);
    let (mut driver, driver_name) = setup.driver(&world)?;
    let eval = evaluate_with(driver.as_mut(), driver_name, &world, &[spec], &setup)?;
    let rec = &eval.records[0];
    let plan = &rec.plan;
    // The grid the baseline planned on, for the drawing.
    let cfg = crate::planner::BaselineConfig::for_collision_distance(args.envelope, world.rules.collision_distance, 0.05);
    let grid = crate::planner::CostGrid::for_world(&world, cfg.grid)?;
    let grid_pts: Vec<[f32; 2]> = plan.grid_path.iter().flat_map(|p| p.cells.iter().map(|&c| grid.cell_center(c))).collect();
    let outcome = if rec.goal_reached {
        "goal"
    } else if rec.any_collision() && world.rules.collision_ends_episode {
        "collision"
    } else {
        "timeout"
    };
    println!("world {} start {} goal {} envelope {} driver {}", world.name, args.start, args.goal, args.envelope.name(), driver_name);
    println!("note: {MAP_NOTE}");
    match &plan.grid_path {
        Some(p) => println!(
            "global path: {} cells, cost {:.1}, {} cells expanded ({}); smoothed by QP: {} ({} iterations)",
            p.cells.len(),
            p.cost,
            p.expanded,
            match args.algorithm {
                Algorithm::AStar => "A*",
                Algorithm::Dijkstra => "Dijkstra",
            },
            plan.smooth.smoothed,
            plan.smooth.iterations
        ),
        None => println!("global path: none found (DWA followed the goal distance map)"),
    }
    let collisions = rec.collided.iter().filter(|&&c| c).count();
    println!(
        "driven: {outcome} after {} steps, {:.2} m, {collisions} steps in collision, shortest path {}",
        rec.commands.len(),
        rec.path_length(),
        rec.shortest.map_or("unknown (no grid path to the goal)".to_string(), |m| format!("{m:.2} m"))
    );
    if let Some(out) = &args.out {
        let overlay = Overlay {
            grid_path: &grid_pts,
            smooth: &plan.smooth.points,
            driven: &rec.poses,
            start: Some(plan.start),
            goal: Some((plan.goal, world.rules.goal_radius)),
        };
        // RGB at 4 px per cell, and as much again while encoding.
        let png_bytes = 6 * (4 * grid.width as u64) * (4 * grid.height as u64);
        if let Some(msg) = crate::resources::exceeds_memory(png_bytes, &format!("the --out drawing of world `{}`", world.name)) {
            anyhow::bail!("{msg}");
        }
        let img = draw(&grid, &overlay, 4);
        let mut bytes = Vec::new();
        img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png).context("encoding PNG")?;
        crate::fsutil::atomic_write(out, &bytes)?;
        println!("wrote {} ({LEGEND})", out.display());
    }
    if args.json {
        let actions = crate::eval::baseline::agent_actions();
        let outcome = eval::baseline_outcome(&world, rec, &actions);
        let mut report = eval::output::aggregate("baseline", "baseline", "", &world, args.seed, &[outcome], &actions);
        let other = rec.commands.iter().filter(|&&(v, w)| crate::eval::baseline::bin_command(&actions, v, w).is_none()).count();
        report.baseline = Some(eval::baseline_facts(&setup, driver_name, other as u64, eval.plan_failures()));
        report.renderer = "none (the baseline is given the map)".into();
        println!("{}", serde_json::to_string(&report)?);
    }
    Ok(())
}

fn options(args: &PlanArgs) -> BaselineOptions {
    BaselineOptions { algorithm: args.algorithm, kinematic: args.kinematic, ..BaselineOptions::new(args.envelope) }
}

/// `--all`: the world's episode list through the agents' evaluation (eval.json of docs/FORMATS.md).
fn run_all(args: &PlanArgs) -> anyhow::Result<()> {
    let opts = EvalOptions {
        world: args.world.clone(),
        episodes: args.episodes,
        seed: args.seed,
        envs: eval::default_envs(),
        out_dir: args.out_dir.clone().unwrap_or_default(),
        act: eval::ActMode::Greedy,
        collision_arc_deg: None,
        layouts: Default::default(),
    };
    let (report, outcomes) = eval::play_baseline(&crate::eval::baseline::agent_actions(), &opts, &options(args))?;
    if let Some(dir) = &args.out_dir {
        eval::output::write(dir, &report, &outcomes)?;
    }
    println!("note: {MAP_NOTE}");
    println!(
        "baseline ({} envelope, {}) on {}: {} ({:.1} s)",
        args.envelope.name(),
        if args.kinematic { "kinematic" } else { "rapier" },
        report.world,
        report.one_line(),
        report.wall_time_s
    );
    if let Some(dir) = &args.out_dir {
        println!("wrote {}/eval.json and trajectories.csv", dir.display());
    }
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    }
    Ok(())
}
