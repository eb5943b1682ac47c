//! Procedural worlds: a layout is a function of its seed; every layout keeps its clearances,
//! its goals reachable and far from its starts; test suites and training never share a layout.

use navrl::eval::baseline::shortest_path_length;
use navrl::planner::grid::{CostGrid, GridConfig};
use navrl::sim::procedural::{train_layout_seed, Split, EVAL_LAYOUTS, TEST_LAYOUTS};
use navrl::sim::robot::ROBOT_RADIUS;
use navrl::sim::World;

use crate::common::{navrl, navrl_ok, stderr};

#[test]
fn a_layout_is_a_function_of_its_seed() {
    let w = World::load("procedural_obstacles").unwrap();
    let l = w.procedural.clone().expect("procedural");
    let (a, b) = (l.spec.layout(17).unwrap(), l.spec.layout(17).unwrap());
    assert_eq!(a, b);
    let c = l.spec.layout(18).unwrap();
    assert_ne!(a.scene, c.scene, "another seed, another room");
    // World::load gives the first evaluation layout.
    assert_eq!(w.procedural.as_ref().unwrap().seed, EVAL_LAYOUTS);
    assert_eq!(w, l.spec.layout(EVAL_LAYOUTS).unwrap());
}

#[test]
fn layouts_vary_and_keep_their_clearances() {
    let w = World::load("procedural_obstacles").unwrap();
    let spec = w.procedural.unwrap().spec;
    let (mut sizes, mut counts) = (Vec::new(), Vec::new());
    for i in 0..60u64 {
        let w = spec.layout(train_layout_seed(i.wrapping_mul(0x9E37_79B9_7F4A_7C15))).unwrap();
        let [x0, y0, x1, y1] = w.scene.bounds;
        assert!((4.0..=6.0).contains(&(x1 - x0)) && (4.0..=6.0).contains(&(y1 - y0)), "layout {i}: arena {:?}", w.scene.bounds);
        sizes.push(x1 - x0);
        counts.push(w.scene.solids.len());
        assert_eq!(w.starts.len(), 6);
        let need = ROBOT_RADIUS + w.rules.collision_distance + 0.15;
        for s in &w.starts {
            assert!(w.clearance([s.x, s.y]) >= need, "layout {i}: start {s:?} has {} m", w.clearance([s.x, s.y]));
        }
    }
    sizes.sort_by(f32::total_cmp);
    assert!(sizes[59] - sizes[0] > 1.0, "arena sizes spread: {sizes:?}");
    assert!(counts.iter().min() != counts.iter().max(), "obstacle counts vary: {counts:?}");
}

#[test]
fn navigation_goals_are_far_from_every_start_and_reachable_from_it() {
    let w = World::load("procedural_navigation").unwrap();
    let spec = w.procedural.unwrap().spec;
    for i in 0..8u64 {
        let w = spec.layout(train_layout_seed(1000 + i)).unwrap();
        assert_eq!((w.starts.len(), w.goals.len()), (5, 6));
        let grid = CostGrid::for_world(&w, GridConfig::default()).unwrap();
        for s in &w.starts {
            for g in &w.goals {
                assert!((s.x - g[0]).hypot(s.y - g[1]) >= 2.0, "layout {i}: goal {g:?} near start {s:?}");
                assert!(
                    shortest_path_length(&grid, [s.x, s.y], *g, w.rules.goal_radius).is_some(),
                    "layout {i}: goal {g:?} unreachable from {s:?}"
                );
            }
        }
    }
}

#[test]
fn test_suites_and_training_draw_disjoint_layouts() {
    let suite = World::load("procedural_obstacles_test").unwrap().procedural.unwrap().spec;
    let train = World::load("procedural_obstacles").unwrap().procedural.unwrap().spec;
    assert_eq!((suite.split, train.split), (Split::Test, Split::Train));
    for i in [0u64, 1, 99] {
        assert!(suite.eval_layout_seed(i) & TEST_LAYOUTS != 0);
        assert!(train.eval_layout_seed(i) & TEST_LAYOUTS == 0 && train.eval_layout_seed(i) & EVAL_LAYOUTS != 0);
    }
    for h in [0u64, 1, u64::MAX, 0xDEAD_BEEF_DEAD_BEEF] {
        assert!(train_layout_seed(h) < EVAL_LAYOUTS, "training seeds stay below every evaluation seed");
    }
}

#[test]
fn validation_suites_draw_no_test_layout() {
    // The validation suite `navrl select` chooses on shares its test suites' distribution, so
    // one seed in both lists would be one room in both.
    let val = World::load("procedural_navigation_val").unwrap().procedural.unwrap().spec;
    for name in ["procedural_navigation_test", "procedural_navigation_test_strict"] {
        let test = World::load(name).unwrap().procedural.unwrap().spec;
        assert!(val.same_distribution(&test), "{name}: the validation rooms are drawn as the test rooms are");
        let tests: std::collections::HashSet<u64> = (0..test.layouts).map(|i| test.eval_layout_seed(i)).collect();
        assert!((0..val.layouts).all(|i| !tests.contains(&val.eval_layout_seed(i))), "{name} shares a layout");
    }
    let val = World::load("procedural_navigation_val").unwrap();
    assert_eq!((val.rules.collision_ends_episode, val.rules.eval_episodes), (true, 250));
    navrl::eval::select::check_validation_world("procedural_navigation_val").unwrap();
}

#[test]
fn training_on_a_test_suite_is_refused_naming_the_field() {
    let text = "[env]\nworld = \"procedural_obstacles_test\"\nreward = \"simple\"\n[agent]\nalgo = \"rainbow\"\n[train]\nenv_steps = 10\n";
    let e = navrl::config::Config::parse(std::path::Path::new("t.toml"), text).unwrap_err().to_string();
    assert!(e.starts_with("t.toml:2: field `env.world`") && e.contains("test suite"), "{e}");
}

#[test]
fn bad_procedural_tables_name_the_key() {
    let base = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/worlds/procedural_obstacles.toml")).unwrap();
    for (from, to, key) in [
        ("obstacles = [4, 9]", "obstacles = [9, 4]", "procedural.obstacles"),
        ("clearance_m = 0.6", "clearance_m = -1", "procedural.clearance_m"),
        ("starts = 6", "starts = 0", "procedural.starts"),
        ("resample_every = 1", "resample_every = 0", "procedural.resample_every"),
        ("layouts = 100", "layouts = 0", "procedural.layouts"),
        ("arena_size_min = [4, 4]", "arena_size_min = [7, 4]", "procedural.arena_size_min"),
        ("obstacles = [4, 9]", "obstacles = [4, 9]\nkinds = { pyramid = 1 }", "procedural.kinds"),
        // Too crowded to place 6 starts: the file is refused at load, not at the first reset.
        ("clearance_m = 0.6", "clearance_m = 0.6\nstart_clearance_m = 2.0", "procedural"),
    ] {
        let text = base.replace(from, to);
        let e = World::parse(std::path::Path::new("p.toml"), &text).unwrap_err().to_string();
        assert!(e.contains(&format!("field `{key}`")) && e.starts_with("p.toml:"), "{to}: {e}");
    }
    let e = World::parse(std::path::Path::new("p.toml"), &format!("starts = [[0, 0, 0]]\n{base}")).unwrap_err().to_string();
    assert!(e.contains("field `starts`") && e.contains("samples its starts"), "{e}");
}

#[test]
fn a_test_suite_evaluates_its_fixed_layouts_reproducibly() {
    let tmp = tempfile::tempdir().unwrap();
    let run = |out: &str| {
        navrl_ok(
            tmp.path(),
            &["eval", "--world", "procedural_obstacles_test", "--policy", "random", "--episodes", "18", "--envs", "2", "--out", out],
        );
        let mut j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(tmp.path().join(out).join("eval.json")).unwrap()).unwrap();
        j.as_object_mut().unwrap().remove("wall_time_s");
        j.as_object_mut().unwrap().remove("envs");
        (j, std::fs::read_to_string(tmp.path().join(out).join("trajectories.csv")).unwrap())
    };
    let (a, ta) = run("a");
    let (b, tb) = run("b");
    assert_eq!(a, b, "the same suite and seed give the same evaluation");
    assert_eq!(ta, tb);
    assert_eq!(a["episodes"], 18);
    assert_eq!(a["per_start"].as_array().map(|v| v.len()), Some(0), "no per-start table across layouts");
    // 18 episodes of 600 (100 layouts x 6 starts, shuffled): they span several layouts.
    let suite = World::load("procedural_obstacles_test").unwrap().procedural.unwrap().spec;
    let firsts: Vec<(f32, f32)> = ta
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|c| c[1] == "0")
        .map(|c| (c[2].parse().unwrap(), c[3].parse().unwrap()))
        .collect();
    assert_eq!(firsts.len(), 18);
    let layouts: Vec<u64> = (0..100u64)
        .filter(|&i| {
            let w = suite.layout(suite.eval_layout_seed(i)).unwrap();
            firsts.iter().any(|&(x, y)| w.starts.iter().any(|s| (s.x - x).abs() < 1e-3 && (s.y - y).abs() < 1e-3))
        })
        .collect();
    assert!(layouts.len() >= 2, "episodes from {} layouts", layouts.len());
    // The baseline plans on one known map and refuses a world of many (the oracle plays them:
    // tests/suite/eval_agent.rs).
    let o = navrl(tmp.path(), &["eval", "--world", "procedural_navigation_test", "--policy", "baseline", "--episodes", "2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("procedural"), "{}", stderr(&o));
}
