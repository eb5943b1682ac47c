//! Classical baseline throughput on navigation_eval (120×120 cells at 0.05 m).
//!
//! `cargo bench --bench planner` — grid build, A* and Dijkstra alone, the QP
//! smoothing alone, a full episode plan (search + QP + the DWA's distance maps),
//! and one DWA control decision.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use navrl::planner::smooth::{smooth, waypoints};
use navrl::planner::{Algorithm, Baseline, BaselineConfig, CostGrid, Envelope};
use navrl::sim::World;

fn planner(c: &mut Criterion) {
    let world = World::load("navigation_eval").unwrap();
    let cfg = BaselineConfig::for_collision_distance(Envelope::Agent, world.rules.collision_distance, 0.05);
    let start = world.starts[4];
    let goal = world.goals[5];
    let mut g = c.benchmark_group("planner");
    g.throughput(Throughput::Elements(1));
    g.bench_function("grid_build", |b| b.iter(|| black_box(CostGrid::from_scene(&world.scene, cfg.grid).unwrap())));
    for algo in [Algorithm::AStar, Algorithm::Dijkstra] {
        let mut base = Baseline::new(&world.scene, BaselineConfig { algorithm: algo, ..cfg }).unwrap();
        g.bench_function(format!("search_{algo:?}"), |b| b.iter(|| black_box(base.global_path([start.x, start.y], goal))));
    }
    let mut base = Baseline::new(&world.scene, cfg).unwrap();
    let path = base.global_path([start.x, start.y], goal).unwrap();
    let wps = waypoints(base.grid(), &path.cells, cfg.smooth.stride, [start.x, start.y], goal);
    g.bench_function("qp_smooth", |b| b.iter(|| black_box(smooth(base.grid(), &wps, &cfg.smooth))));
    g.bench_function("episode_plan", |b| b.iter(|| black_box(base.plan(start, goal).unwrap().smooth.points.len())));
    base.plan(start, goal).unwrap();
    g.bench_function("dwa_decision", |b| b.iter(|| black_box(base.act(start))));
    g.finish();
}

criterion_group!(benches, planner);
criterion_main!(benches);
