//! World files: the five shipped worlds load, match docs/WORLDS.md and are solvable;
//! every validation error names the file, the line and what was expected.

use std::collections::VecDeque;
use std::path::Path;

use navrl::sim::robot::ROBOT_RADIUS;
use navrl::sim::World;
use navrl::Error;

const BASE: &str = r#"
name = "t"
starts = [
    [0.0, 0.0, 0],
    [1.0, 1.0, 90],
]
goals = [[-1.0, -1.0]]

[arena]
size = [4.0, 4.0]

[rules]
max_steps = 10
collision_distance = 0.3
goal_radius = 0.5
collision_ends_episode = true
eval_episodes = 5

[[obstacle]]
name = "crate"
kind = "box"
at = [1.0, -1.0]
size = [0.5, 0.5, 0.5]
"#;

fn parse(text: &str) -> Result<World, Error> {
    World::parse(Path::new("w.toml"), text)
}

fn err(text: &str) -> String {
    match parse(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// Line (1-based) of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).expect(needle)].matches('\n').count() + 1
}

#[test]
fn base_parses() {
    let w = parse(BASE).unwrap();
    assert_eq!(w.name, "t");
    assert_eq!(w.starts.len(), 2);
    assert!((w.starts[1].yaw - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    // Four walls and the crate.
    assert_eq!(w.scene.solids.len(), 5);
    assert_eq!(w.scene.bounds, [-2.0, -2.0, 2.0, 2.0]);
}

#[test]
fn unknown_keys_name_line() {
    let t = BASE.replace("max_steps = 10", "max_steps = 10\nmax_stpes = 3");
    let e = err(&t);
    assert!(e.starts_with(&format!("w.toml:{}:", line_of(&t, "max_stpes"))), "{e}");
    assert!(e.contains("max_stpes"), "{e}");
    let t = BASE.replace("kind = \"box\"", "kind = \"box\"\ncolour = \"red\"");
    let e = err(&t);
    assert!(e.contains("colour") && e.starts_with("w.toml:"), "{e}");
}

#[test]
fn start_overlapping_obstacle() {
    let t = BASE.replace("[1.0, 1.0, 90]", "[1.0, -0.5, 90]");
    let e = err(&t);
    assert!(e.starts_with(&format!("w.toml:{}: field `starts[1]`", line_of(&t, "[1.0, -0.5, 90]"))), "{e}");
    assert!(e.contains("\"crate\"") && e.contains("0.476"), "{e}");
}

#[test]
fn start_outside_arena() {
    let t = BASE.replace("[1.0, 1.0, 90]", "[2.5, 1.0, 90]");
    let e = err(&t);
    assert!(e.starts_with(&format!("w.toml:{}: field `starts[1]`", line_of(&t, "[2.5, 1.0"))), "{e}");
    assert!(e.contains("outside the arena"), "{e}");
    // Inside the bounds but too close to a wall is an overlap with "the arena wall".
    let t = BASE.replace("[1.0, 1.0, 90]", "[1.7, 1.0, 90]");
    assert!(err(&t).contains("the arena wall"));
}

#[test]
fn negative_sizes() {
    let t = BASE.replace("size = [0.5, 0.5, 0.5]", "size = [0.5, -0.5, 0.5]");
    let e = err(&t);
    assert!(e.starts_with(&format!("w.toml:{}: field `obstacle[0] \"crate\".size`", line_of(&t, "size = [0.5, -0.5"))), "{e}");
    assert!(e.contains("> 0"), "{e}");
    let t = BASE.replace(
        "kind = \"box\"\nat = [1.0, -1.0]\nsize = [0.5, 0.5, 0.5]",
        "kind = \"cylinder\"\nat = [1.0, -1.0]\nradius = -0.2\nheight = 0.5",
    );
    let e = err(&t);
    assert!(e.contains(&format!(":{}: field `obstacle[0] \"crate\".radius`", line_of(&t, "radius = -0.2"))), "{e}");
    let t = BASE.replace("size = [4.0, 4.0]", "size = [4.0, 0.0]");
    assert!(err(&t).contains("arena.size"));
}

#[test]
fn empty_start_list() {
    let t = BASE.replace("    [0.0, 0.0, 0],\n    [1.0, 1.0, 90],\n", "");
    let e = err(&t);
    assert!(e.starts_with("w.toml:3: field `starts`") && e.contains("empty"), "{e}");
}

#[test]
fn obstacle_kind_and_keys() {
    let e = err(&BASE.replace("kind = \"box\"", "kind = \"pyramid\""));
    assert!(e.contains("unknown obstacle kind \"pyramid\"") && e.contains("l_wall"), "{e}");
    let e = err(&BASE.replace("kind = \"box\"", "kind = \"box\"\nradius = 0.3"));
    assert!(e.contains("`radius` does not apply to a box"), "{e}");
    let e = err(&BASE.replace("size = [0.5, 0.5, 0.5]", ""));
    assert!(e.contains("a box needs `size`"), "{e}");
    let e = err(&BASE.replace("goal_radius = 0.5\n", ""));
    assert!(e.contains("rules.goal_radius"), "{e}");
    let e = err(&BASE.replace("[[-1.0, -1.0]]", "[[1.0, -1.0]]"));
    assert!(e.contains("goals[0]") && e.contains("\"crate\""), "{e}");
}

#[test]
fn malformed_input_never_panics() {
    let text = navrl::shipped::find(navrl::shipped::Kind::World, "obstacles").unwrap().text;
    let mut cut = 0;
    while cut < text.len() {
        let _ = parse(&text[..cut]);
        cut = (cut + 7).min(text.len());
        while !text.is_char_boundary(cut) {
            cut += 1;
        }
    }
    let _ = parse("starts = 3");
    let _ = parse(&BASE.replace("[0.0, 0.0, 0]", "[0.0, 0.0]"));
    let _ = parse(&BASE.replace("at = [1.0, -1.0]", "at = [nan, 1.0]"));
}

#[test]
fn shipped_worlds_match_spec() {
    let o = World::load("obstacles").unwrap();
    let oe = World::load("obstacles_eval").unwrap();
    let c = World::load("circuit").unwrap();
    let n = World::load("navigation").unwrap();
    let ne = World::load("navigation_eval").unwrap();
    let ns = World::load("navigation_same").unwrap();
    assert_eq!(
        (ns.scene.clone(), ns.starts.clone(), ns.goals.clone()),
        (n.scene.clone(), n.starts.clone(), n.goals.clone()),
        "navigation_same is navigation"
    );
    assert_eq!(
        (ns.rules.max_steps, ns.rules.collision_distance, ns.rules.collision_ends_episode, ns.rules.eval_episodes),
        (350, 0.2, false, 1000)
    );
    assert_eq!((o.starts.len(), o.goals.len()), (15, 0));
    assert_eq!((oe.starts.len(), oe.goals.len()), (12, 0));
    assert_eq!((c.starts.len(), c.goals.len()), (4, 0));
    assert_eq!((n.starts.len(), n.goals.len()), (5, 6));
    assert_eq!((ne.starts.len(), ne.goals.len()), (5, 10));
    assert_eq!(o.scene, oe.scene, "obstacles_eval has the geometry of obstacles");
    let ov = World::load("obstacles_val").unwrap();
    assert_eq!(o.scene, ov.scene, "obstacles_val has the geometry of obstacles");
    assert_eq!((ov.starts.len(), ov.rules.eval_episodes), (12, 240));
    assert_eq!(
        (ov.rules.max_steps, ov.rules.collision_distance, ov.rules.start_jitter),
        (oe.rules.max_steps, oe.rules.collision_distance, oe.rules.start_jitter)
    );
    // The validation starts are their own: none within 0.25 m of a test or training start
    // with a heading within 45° of it.
    let repeats = |v: &navrl::sim::Pose2, e: &navrl::sim::Pose2| {
        let turn = ((v.yaw - e.yaw + std::f32::consts::PI).rem_euclid(2.0 * std::f32::consts::PI) - std::f32::consts::PI).abs();
        (v.x - e.x).hypot(v.y - e.y) < 0.25 && turn <= 45f32.to_radians()
    };
    for v in &ov.starts {
        assert!(!oe.starts.iter().any(|e| repeats(v, e)), "validation start {v:?} repeats a test start");
        assert!(!o.starts.iter().any(|t| repeats(v, t)), "validation start {v:?} repeats a training start");
    }
    assert_eq!(n.scene, ne.scene, "navigation_eval has the geometry of navigation");
    assert_eq!(o.scene.bounds, [-2.5, -2.5, 2.5, 2.5]);
    assert_eq!(n.scene.bounds, [-3.0, -3.0, 3.0, 3.0]);
    assert_ne!(n.starts, ne.starts, "evaluation starts are shifted");
    let r = |w: &World| (w.rules.max_steps, w.rules.collision_distance, w.rules.collision_ends_episode, w.rules.eval_episodes);
    assert_eq!(r(&o), (400, 0.3, true, 1500));
    assert_eq!(r(&oe), (100, 0.2, true, 600));
    assert_eq!(r(&c), (200, 0.2, true, 400));
    assert_eq!(r(&n), (350, 0.3, true, 25000));
    assert_eq!(r(&ne), (250, 0.2, false, 1000));
    assert_eq!((n.rules.goal_radius, ne.rules.goal_radius), (0.8, 0.8));

    // Six visibly different obstacle kinds in the obstacle worlds.
    let text = std::fs::read_to_string(&o.path).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    let mut kinds: Vec<&str> = v["obstacle"].as_array().unwrap().iter().map(|o| o["kind"].as_str().unwrap()).collect();
    kinds.sort();
    kinds.dedup();
    assert_eq!(kinds.len(), 6, "{kinds:?}");
    // obstacles_eval: each start is within 0.7 m of some obstacle (beside it), two per obstacle.
    let ov: toml::Value = toml::from_str(&std::fs::read_to_string(&oe.path).unwrap()).unwrap();
    assert_eq!(ov["obstacle"].as_array().unwrap().len(), 6);
    for s in &oe.starts {
        assert!(oe.clearance([s.x, s.y]) < 0.7, "start {s:?} is not beside an obstacle");
    }
}

/// Cells of a 5 cm grid over the arena where the robot centre may stand
/// (clearance ≥ the collision margin + 2 cm), with BFS reachability.
struct Grid {
    nx: usize,
    ny: usize,
    x0: f32,
    y0: f32,
    free: Vec<bool>,
}

const CELL: f32 = 0.05;

impl Grid {
    fn new(w: &World) -> Grid {
        let b = w.scene.bounds;
        let nx = ((b[2] - b[0]) / CELL) as usize;
        let ny = ((b[3] - b[1]) / CELL) as usize;
        let need = ROBOT_RADIUS.max(w.rules.collision_distance) + 0.02;
        let mut free = vec![false; nx * ny];
        for j in 0..ny {
            for i in 0..nx {
                let p = [b[0] + (i as f32 + 0.5) * CELL, b[1] + (j as f32 + 0.5) * CELL];
                free[j * nx + i] = w.clearance(p) >= need;
            }
        }
        Grid { nx, ny, x0: b[0], y0: b[1], free }
    }
    fn cell(&self, p: [f32; 2]) -> usize {
        let i = ((p[0] - self.x0) / CELL) as usize;
        let j = ((p[1] - self.y0) / CELL) as usize;
        j * self.nx + i
    }
    fn reach(&self, from: usize) -> Vec<bool> {
        let mut seen = vec![false; self.free.len()];
        let mut q = VecDeque::from([from]);
        seen[from] = true;
        while let Some(c) = q.pop_front() {
            let (i, j) = (c % self.nx, c / self.nx);
            let mut push = |n: usize| {
                if self.free[n] && !seen[n] {
                    seen[n] = true;
                    q.push_back(n);
                }
            };
            if i > 0 {
                push(c - 1)
            }
            if i + 1 < self.nx {
                push(c + 1)
            }
            if j > 0 {
                push(c - self.nx)
            }
            if j + 1 < self.ny {
                push(c + self.nx)
            }
        }
        seen
    }
    fn center(&self, c: usize) -> [f32; 2] {
        [self.x0 + ((c % self.nx) as f32 + 0.5) * CELL, self.y0 + ((c / self.nx) as f32 + 0.5) * CELL]
    }
}

#[test]
fn every_world_is_solvable() {
    for name in ["obstacles", "obstacles_eval", "circuit", "navigation", "navigation_eval", "navigation_same"] {
        let w = World::load(name).unwrap();
        let g = Grid::new(&w);
        for (si, s) in w.starts.iter().enumerate() {
            let c = g.cell([s.x, s.y]);
            assert!(g.free[c], "{name}: start {si} is not free");
            let seen = g.reach(c);
            let area = seen.iter().filter(|&&v| v).count() as f32 * CELL * CELL;
            assert!(area > 4.0, "{name}: start {si} reaches only {area} m²");
            // All starts lie in one connected region.
            for (ti, t) in w.starts.iter().enumerate() {
                assert!(seen[g.cell([t.x, t.y])], "{name}: start {ti} unreachable from start {si}");
            }
            // Every goal: some reachable cell within 0.1 m of it (well inside the goal radius).
            for (gi, goal) in w.goals.iter().enumerate() {
                let ok = (0..seen.len()).any(|c| {
                    let p = g.center(c);
                    seen[c] && (p[0] - goal[0]).hypot(p[1] - goal[1]) < 0.1
                });
                assert!(ok, "{name}: goal {gi} unreachable from start {si}");
            }
        }
    }
}

#[test]
fn circuit_is_a_closed_loop() {
    // Blocking the corridor at one place must leave every start connected the
    // other way round: the free space is a ring, not a dead-end corridor.
    let w = World::load("circuit").unwrap();
    let mut g = Grid::new(&w);
    let s0 = w.starts[0];
    // Block a 0.3 m band across the south corridor just behind start 0.
    for c in 0..g.free.len() {
        let p = g.center(c);
        if (p[0] - (s0.x - 0.8)).abs() < 0.15 && p[1] < -2.0 {
            g.free[c] = false;
        }
    }
    let seen = g.reach(g.cell([s0.x, s0.y]));
    for (i, t) in w.starts.iter().enumerate() {
        assert!(seen[g.cell([t.x, t.y])], "start {i} cut off: the circuit is not a loop");
    }
}
