//! The baseline end to end on hand-made scenes, on the kinematic unicycle:
//! the smoothed path stays in the corridor and is smoother than the grid path,
//! and the DWA drives around obstacles to the goal in both envelopes.

use navrl::planner::kinematic::{drive_kinematic, KinematicRules, Outcome};
use navrl::planner::smooth::{roughness, waypoints};
use navrl::planner::{Baseline, BaselineConfig, Envelope};
use navrl::sim::{Pose2, Scene, Shape, Solid};

/// A 6 m × 4 m room with a wall in the middle that leaves a 1.2 m gap at the top,
/// and a pole below the gap.
fn room() -> Scene {
    let wall = Solid { shape: Shape::Cuboid { half_extents: [0.1, 1.4, 0.25] }, center: [3.0, 1.4, 0.25], yaw: 0.0 };
    let pole = Solid { shape: Shape::Cylinder { radius: 0.15, half_height: 0.4 }, center: [4.5, 2.0, 0.4], yaw: 0.0 };
    let table_top = Solid { shape: Shape::Cuboid { half_extents: [0.5, 0.5, 0.02] }, center: [1.5, 3.0, 0.72], yaw: 0.0 };
    Scene { bounds: [0.0, 0.0, 6.0, 4.0], solids: vec![wall, pole, table_top], floor: true }
}

fn rules() -> KinematicRules {
    KinematicRules { max_steps: 400, goal_radius: 0.3, collision_distance: 0.2, period: 0.2 }
}

#[test]
fn smoothing_stays_in_corridor_and_reduces_roughness() {
    let cfg = BaselineConfig::for_collision_distance(Envelope::Agent, 0.2, 0.05);
    let mut b = Baseline::new(&room(), cfg).unwrap();
    let start = Pose2 { x: 1.0, y: 1.0, yaw: 0.0 };
    let goal = [5.0, 1.0];
    let plan = b.plan(start, goal).unwrap().clone();
    let path = plan.grid_path.as_ref().expect("a path through the gap");
    let grid = b.grid();
    // The path goes through the gap above the wall (y > 2.8).
    assert!(path.cells.iter().any(|&c| grid.cell_center(c)[1] > 2.8));
    assert!(plan.smooth.smoothed, "the QP should solve");
    let wps = waypoints(grid, &path.cells, cfg.smooth.stride, [start.x, start.y], goal);
    assert!(roughness(&plan.smooth.points) < 0.5 * roughness(&wps), "{} vs {}", roughness(&plan.smooth.points), roughness(&wps));
    let r_in = grid.config.inscribed_radius();
    for p in &plan.smooth.points {
        assert!(grid.exact_distance(p[0], p[1]) >= r_in - 1e-4, "{p:?} leaves the corridor");
    }
    assert_eq!(plan.smooth.points.first(), Some(&[start.x, start.y]));
    assert_eq!(plan.smooth.points.last(), Some(&goal));
}

#[test]
fn dwa_reaches_goal_in_both_envelopes() {
    for envelope in [Envelope::Agent, Envelope::Turtlebot] {
        let cfg = BaselineConfig::for_collision_distance(envelope, 0.2, 0.05);
        let mut b = Baseline::new(&room(), cfg).unwrap();
        let start = Pose2 { x: 1.0, y: 1.0, yaw: std::f32::consts::PI };
        let trace = drive_kinematic(&mut b, start, [5.0, 1.0], &rules()).unwrap();
        assert_eq!(trace.outcome, Outcome::Goal, "{envelope:?}: ended {:?} after {} steps", trace.outcome, trace.commands.len());
        let p = cfg.dwa;
        for &(v, w) in &trace.commands {
            assert!(v >= 0.0 && v <= p.max_vel_x + 1e-6 && w.abs() <= p.max_rot_vel + 1e-6, "{envelope:?}: command ({v}, {w})");
        }
        if envelope == Envelope::Agent {
            assert!(p.max_vel_x <= 0.4 && p.max_rot_vel <= std::f32::consts::FRAC_PI_6 + 1e-6);
        }
    }
}

#[test]
fn deterministic() {
    let run = || {
        let cfg = BaselineConfig::for_collision_distance(Envelope::Agent, 0.2, 0.05);
        let mut b = Baseline::new(&room(), cfg).unwrap();
        drive_kinematic(&mut b, Pose2 { x: 1.0, y: 3.0, yaw: 0.5 }, [5.0, 3.5], &rules()).unwrap()
    };
    let (a, b) = (run(), run());
    assert_eq!(a.poses.len(), b.poses.len());
    for (p, q) in a.poses.iter().zip(&b.poses) {
        assert_eq!((p.x.to_bits(), p.y.to_bits(), p.yaw.to_bits()), (q.x.to_bits(), q.y.to_bits(), q.yaw.to_bits()));
    }
}

#[test]
fn rapier_episodes_on_navigation_eval_reach_their_goals() {
    use navrl::eval::{play_baseline, ActMode, BaselineOptions, EvalOptions};
    let opts = EvalOptions {
        world: "navigation_eval".into(),
        episodes: Some(8),
        seed: 1_000_000,
        envs: 2,
        out_dir: std::path::PathBuf::new(),
        act: ActMode::Greedy,
        collision_arc_deg: None,
        layouts: Default::default(),
    };
    let actions = navrl::eval::baseline::agent_actions();
    let (report, outcomes) = play_baseline(&actions, &opts, &BaselineOptions::new(Envelope::Agent)).unwrap();
    assert_eq!((report.episodes, outcomes.len()), (8, 8));
    assert!(report.goal_pct >= 87.5, "goal {} %", report.goal_pct);
    assert_eq!(report.collision_pct, 0.0);
    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(json["map_given"], true);
    assert_eq!(json["episodes"], 8);
    assert_eq!(json["driver"], "rapier");
    // Every command is binned to an action or counted as other.
    let binned: u64 = report.actions.iter().map(|a| a.count).sum();
    let steps: usize = outcomes.iter().map(|o| o.steps).sum();
    assert_eq!(binned + report.baseline.as_ref().unwrap().actions_other, steps as u64);
    // SPL ≤ goal fraction, and positive when goals are reached.
    let spl = report.spl.unwrap();
    assert!(spl > 0.0 && spl <= report.goal_pct / 100.0 + 1e-9);
    // The episodes do not depend on how many envs play them.
    let (one, _) = play_baseline(&actions, &EvalOptions { envs: 1, ..opts.clone() }, &BaselineOptions::new(Envelope::Agent)).unwrap();
    assert_eq!(
        (one.collision_pct, one.goal_pct, one.avg_steps, one.spl),
        (report.collision_pct, report.goal_pct, report.avg_steps, report.spl)
    );
}
