//! The environment: observations, rewards per the paper's equations on real steps,
//! termination vs truncation, determinism bit for bit, VecEnv = N Envs.

use std::path::Path;

use navrl::env::{Env, EnvConfig, RewardKind, VecEnv};
use navrl::render::RendererKind;
use navrl::sim::World;

fn cfg(world: &str, reward: RewardKind) -> EnvConfig {
    let mut c = EnvConfig::new(world, reward);
    c.renderer = RendererKind::Cpu;
    c
}

/// A 10 m arena with a wall whose face is x = 1.5; one start at the origin facing it.
fn wall_world(max_steps: usize, ends: bool, goal: Option<[f32; 2]>) -> World {
    let goals = goal.map(|g| format!("goals = [[{}, {}]]\n", g[0], g[1])).unwrap_or_default();
    let text = format!(
        r#"
starts = [[0.0, 0.0, 0]]
{goals}
[arena]
size = [10.0, 10.0]

[rules]
max_steps = {max_steps}
collision_distance = 0.3
goal_radius = 0.8
collision_ends_episode = {ends}
eval_episodes = 1

[[obstacle]]
kind = "box"
at = [1.6, 0.0]
size = [0.2, 4.0, 0.5]
"#
    );
    World::parse(Path::new("wall.toml"), &text).unwrap()
}

#[test]
fn reset_stacks_the_first_frame_four_times() {
    let mut env = Env::new(&cfg("navigation", RewardKind::Negative)).unwrap();
    let obs = env.reset(3).unwrap();
    let p = 80 * 64;
    assert_eq!(obs.frames.len(), 4 * p);
    for k in 1..4 {
        assert_eq!(&obs.frames[..p], &obs.frames[k * p..(k + 1) * p]);
    }
    assert!(obs.frames.iter().all(|v| (0.0..=1.0).contains(v)));
    assert!(obs.frames.iter().any(|&v| v > 0.0), "the camera sees something");
    let g = obs.goal.expect("navigation has goal features");
    assert!(g[0] > 0.0 && g[0] <= 1.0 && g[1] > -1.0 && g[1] <= 1.0, "{g:?}");
    // d is normalised by the 6 m arena's diagonal.
    let (pose, goal) = (env.pose(), env.goal().unwrap());
    let d = (goal[0] - pose.x).hypot(goal[1] - pose.y);
    assert!((g[0] - d / 72f32.sqrt()).abs() < 1e-6);
    // Obstacle worlds have no goal features.
    let mut env = Env::new(&cfg("obstacles", RewardKind::Simple)).unwrap();
    assert_eq!(env.reset(0).unwrap().goal, None);
    // A step shifts the stack: the old newest frame is now channel 2.
    let before = env.newest_frame().to_vec();
    let s = env.step(7).unwrap();
    assert_eq!(&s.obs.frames[2 * p..3 * p], &before[..]);
}

#[test]
fn step_limit_truncates_never_terminates() {
    let mut env = Env::with_world(&cfg("unused", RewardKind::Simple), wall_world(3, true, None)).unwrap();
    env.reset(0).unwrap();
    for k in 1..=3 {
        // Turning on the spot in a 10 m arena with the wall 1.5 m away: no collision.
        let s = env.step_velocity(0.0, 0.5).unwrap();
        assert!(!s.terminated && !s.info.collided);
        assert_eq!(s.truncated, k == 3, "step {k}");
        assert_eq!(s.reward, 0.1);
    }
}

#[test]
fn collision_reward_sets_the_collision_step_only() {
    // `[env] collision_reward = -30`: driving straight at the wall earns eq. 2's 0.4 per step,
    // then -30 on the step the laser comes within the collision distance.
    let mut c = cfg("unused", RewardKind::Behaviour);
    c.collision_reward = -30.0;
    let mut env = Env::with_world(&c, wall_world(200, true, None)).unwrap();
    env.reset(0).unwrap();
    let mut steps = 0;
    loop {
        let s = env.step(7).unwrap();
        steps += 1;
        if s.info.collided {
            assert_eq!(s.reward, -30.0);
            assert!(s.terminated);
            break;
        }
        assert!((s.reward - 0.4).abs() < 1e-6, "step {steps}: {}", s.reward);
        assert!(steps < 60, "never reached the wall");
    }
    assert!(steps > 1, "the wall should be some steps away");
}

#[test]
fn proximity_penalty_costs_each_step_by_the_nearest_range() {
    // `[env] proximity_penalty = 1, proximity_margin_m = 0.6`: driving straight at the wall,
    // each step earns eq. 2's 0.4 less 1 · max(0, 0.6 − nearest) / 0.6, the nearest laser range
    // after the step (the whole ring, the default arc); the collision step is −10 alone.
    let mut c = cfg("unused", RewardKind::Behaviour);
    (c.proximity_penalty, c.proximity_margin_m) = (1.0, 0.6);
    let mut env = Env::with_world(&c, wall_world(200, true, None)).unwrap();
    env.reset(0).unwrap();
    let (mut free, mut charged) = (0, 0);
    for step in 1.. {
        let s = env.step(7).unwrap();
        let (reward, collided) = (s.reward, s.info.collided);
        if collided {
            assert_eq!(reward, -10.0);
            break;
        }
        let nearest = env.nearest_obstacle().range_m;
        let want = 0.4 - (0.6 - nearest).max(0.0) / 0.6;
        assert!((reward - want).abs() < 1e-6, "step {step}: nearest {nearest} m, reward {reward} against {want}");
        if nearest < 0.6 {
            charged += 1;
        } else {
            free += 1;
        }
        assert!(step < 60, "never reached the wall");
    }
    // 0.4 m/s is 8 cm a step: a few steps inside the 0.3 m between margin and collision.
    assert!(free > 1 && charged >= 2, "{free} free steps, {charged} charged");
}

#[test]
fn collision_terminates_only_when_the_rules_say_so() {
    for ends in [true, false] {
        let mut env = Env::with_world(&cfg("unused", RewardKind::Behaviour), wall_world(200, ends, None)).unwrap();
        env.reset(0).unwrap();
        let mut first = None;
        for k in 0..60 {
            let s = env.step(7).unwrap(); // action 7 = (0.4 m/s, 0 rad/s): straight at the wall
            let (collided, reward, terminated, pose) = (s.info.collided, s.reward, s.terminated, s.info.pose);
            let laser_min = env.laser().iter().copied().fold(f32::MAX, f32::min);
            assert_eq!(collided, laser_min < 0.3);
            if collided {
                assert_eq!(reward, -10.0);
                assert_eq!(terminated, ends);
                first.get_or_insert(k);
                if ends {
                    break;
                }
            } else {
                // Eq. 2 with the commanded action: 0.4 − |0|.
                assert!((reward - 0.4).abs() < 1e-6);
                assert!(!terminated);
            }
            assert!(pose.x < 1.5 - 0.176 + 0.012, "inside the wall: {pose:?}");
        }
        assert!(first.is_some(), "never reached the wall (ends = {ends})");
    }
}

#[test]
fn goal_reached_terminates_with_plus_ten_and_shaping_matches_eq3() {
    let mut env = Env::with_world(&cfg("unused", RewardKind::Negative), wall_world(100, true, Some([-1.0, 0.0]))).unwrap();
    env.reset(0).unwrap();
    // Circle left (radius 0.38 m) until within 0.8 m of the goal behind: every non-terminal
    // step's reward is (v − 0.3|ω|)·cos θ − 0.4 with θ after the step.
    let mut reached = false;
    for _ in 0..60 {
        let s = env.step(0).unwrap(); // (0.2, π/6)
        if s.terminated {
            assert!(s.info.goal_reached && s.reward == 10.0);
            assert!(s.info.goal_distance.unwrap() <= 0.8);
            reached = true;
            break;
        }
        let p = s.info.pose;
        let theta = navrl_wrap((0.0 - p.y).atan2(-1.0 - p.x) - p.yaw);
        let want = (0.2 - 0.3 * std::f32::consts::FRAC_PI_6) * theta.cos() - 0.4;
        assert!((s.reward - want).abs() < 1e-5, "{} vs {want}", s.reward);
        let g = s.obs.goal.unwrap();
        assert!((g[1] - theta / std::f32::consts::PI).abs() < 1e-5);
    }
    assert!(reached, "circling at 0.2 m/s with ω = π/6 (radius 0.38 m about (0, 0.38)) passes within 0.8 m of a goal 1 m behind");
}

fn navrl_wrap(a: f32) -> f32 {
    let mut a = a % std::f32::consts::TAU;
    if a <= -std::f32::consts::PI {
        a += std::f32::consts::TAU;
    } else if a > std::f32::consts::PI {
        a -= std::f32::consts::TAU;
    }
    a
}

/// Observation and pose bits after a fixed action sequence.
fn trace(env: &mut Env, seed: u64) -> Vec<u32> {
    let mut bits: Vec<u32> = env.reset(seed).unwrap().frames.iter().map(|v| v.to_bits()).collect();
    for k in 0..40 {
        let s = env.step((k * 7 + seed as usize) % 10).unwrap();
        bits.extend(s.obs.frames.iter().map(|v| v.to_bits()));
        bits.extend([s.info.pose.x.to_bits(), s.info.pose.y.to_bits(), s.info.pose.yaw.to_bits(), s.reward.to_bits()]);
        if s.terminated || s.truncated {
            bits.extend(env.reset(seed + 1).unwrap().frames.iter().map(|v| v.to_bits()));
        }
    }
    bits
}

#[test]
fn same_seed_same_bits() {
    for (world, reward) in [("obstacles", RewardKind::Simple), ("navigation_eval", RewardKind::Positive)] {
        let c = cfg(world, reward);
        let (mut a, mut b) = (Env::new(&c).unwrap(), Env::new(&c).unwrap());
        // b has a different history first: it must not matter.
        b.reset(99).unwrap();
        for _ in 0..5 {
            b.step(3).unwrap();
        }
        assert_eq!(trace(&mut a, 11), trace(&mut b, 11), "{world}");
    }
}

#[test]
fn vec_env_matches_single_envs() {
    let c = cfg("navigation", RewardKind::Negative);
    let seeds = [5u64, 6, 7];
    let mut v = VecEnv::new(&c, 3).unwrap();
    v.reset_all(&seeds).unwrap();
    let mut singles: Vec<Env> = seeds.iter().map(|_| Env::new(&c).unwrap()).collect();
    for (e, &s) in singles.iter_mut().zip(&seeds) {
        e.reset(s).unwrap();
    }
    let starts: Vec<_> = (0..3).map(|i| v.pose(i)).collect();
    assert!(starts[0] != starts[1] || starts[1] != starts[2], "independent seeds draw different starts");
    for k in 0..25 {
        let actions = [k % 10, (k * 3) % 10, (k * 7 + 1) % 10];
        let outs = v.step(&actions).unwrap().to_vec();
        for i in 0..3 {
            let s = singles[i].step(actions[i]).unwrap();
            assert_eq!(outs[i].reward.to_bits(), s.reward.to_bits());
            assert_eq!(outs[i].info.pose, s.info.pose);
            assert_eq!((outs[i].terminated, outs[i].truncated), (s.terminated, s.truncated));
            let same = v.observation(i).frames.iter().zip(s.obs.frames).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "env {i} step {k}: batched render differs");
        }
        for i in 0..3 {
            if outs[i].terminated || outs[i].truncated {
                v.reset(i, 100 + k as u64).unwrap();
                singles[i].reset(100 + k as u64).unwrap();
            }
        }
    }
    assert!(v.times().steps == 75);
}

/// Survival steps of "action `a` for `k` steps, then action `b`" from start `s`.
fn two_phase_survival(env: &mut Env, s: usize, (a, k, b): (usize, usize, usize), max: usize) -> usize {
    env.reset_to(s, None, 1).unwrap();
    for t in 0..max {
        if env.step(if t < k { a } else { b }).unwrap().terminated {
            return t + 1;
        }
    }
    max
}

/// Whether the oracle survives the world's step limit from `pose`.
fn oracle_survives(env: &mut Env, oracle: &navrl::eval::Oracle, pose: navrl::sim::Pose2) -> bool {
    env.reset_at(pose, None, 1).unwrap();
    for _ in 0..env.world().rules.max_steps {
        let a = oracle.act(env.pose(), env.drive(), None);
        if env.step(a).unwrap().terminated {
            return false;
        }
    }
    true
}

/// Every start of an obstacle-avoidance world is fair: the oracle survives it from ≥ 95 % of
/// its jittered evaluation episodes (the eval's own list, 20 per start) and from ≥ 7 of the 8
/// corners of the jitter box. Returns the survival count per start.
fn assert_fair_starts(world: &str) {
    let mut c = cfg(world, RewardKind::Simple);
    (c.width, c.height) = (8, 8);
    let mut env = Env::new(&c).unwrap();
    let w = World::load(world).unwrap();
    assert!(!w.rules.start_jitter.is_zero(), "{world} must declare a start jitter");
    let oracle = navrl::eval::Oracle::new(&w, &c.actions, c.physics.substeps).unwrap();
    let per_start = 20;
    let list = navrl::eval::episodes::episode_list(w.starts.len(), 0, per_start * w.starts.len(), navrl::eval::DEFAULT_EVAL_SEED);
    let mut survived = vec![0usize; w.starts.len()];
    for e in &list {
        survived[e.start] += oracle_survives(&mut env, &oracle, w.rules.start_jitter.apply(w.starts[e.start], e.jitter)) as usize;
    }
    for (s, &n) in survived.iter().enumerate() {
        assert!(n * 100 >= 95 * per_start, "{world} start {s}: the oracle survives {n} of {per_start} jittered episodes");
        let corners = (0..8)
            .filter(|k| {
                let u = [(k & 1) as f32 * 2.0 - 1.0, (k >> 1 & 1) as f32 * 2.0 - 1.0, (k >> 2 & 1) as f32 * 2.0 - 1.0];
                oracle_survives(&mut env, &oracle, w.rules.start_jitter.apply(w.starts[s], u))
            })
            .count();
        assert!(corners >= 7, "{world} start {s}: the oracle survives {corners} of the jitter box's 8 corners");
    }
}

#[test]
fn every_obstacles_eval_start_is_fair_under_jitter() {
    // A start the oracle (full laser ring, the map, a 1000-plan search) cannot survive is a
    // geometry test, not an agent test; docs/results/worlds/ keeps the lists that failed this.
    assert_fair_starts("obstacles_eval");
}

#[test]
fn every_obstacles_val_start_is_fair_under_jitter() {
    // The validation starts that choose among checkpoints obey the test's rule.
    assert_fair_starts("obstacles_val");
}

#[test]
fn every_circuit_start_is_fair_and_circling_fails_everywhere() {
    assert_fair_starts("circuit");
    let mut c = cfg("circuit", RewardKind::Simple);
    (c.width, c.height) = (8, 8);
    let mut env = Env::new(&c).unwrap();
    let w = World::load("circuit").unwrap();
    // The 1.2 m circuit let "circle left", "circle right" and "12 steps of action 6, then
    // action 4" survive; the 1.0 m corridors must not.
    for policy in [(0, 0, 0), (4, 0, 4), (6, 12, 4), (5, 0, 5), (9, 0, 9)] {
        for s in 0..w.starts.len() {
            let t = two_phase_survival(&mut env, s, policy, w.rules.max_steps);
            assert!(t < w.rules.max_steps, "{policy:?} survives circuit start {s}");
        }
    }
}

#[test]
fn obstacles_eval_is_not_passed_by_circling() {
    // Always turning left collides from some starts.
    let circling = starts_where_circling_collides("obstacles_eval", 0);
    assert!(circling >= 3, "circling left collides from only {circling} starts");
}

#[test]
fn obstacles_val_is_not_passed_by_circling() {
    // As for obstacles_eval: an agent that only circles must not look good on the world that
    // chooses among checkpoints (left: action 0, right: action 4; the slow tight circles).
    for a in [0, 4] {
        let crashes = starts_where_circling_collides("obstacles_val", a);
        assert!(crashes >= 3, "circling with action {a} collides from only {crashes} starts");
    }
}

/// How many of `world`'s starts "action `a` at every step" collides from within the step limit.
fn starts_where_circling_collides(world: &str, a: usize) -> usize {
    let mut c = cfg(world, RewardKind::Simple);
    (c.width, c.height) = (8, 8);
    let mut env = Env::new(&c).unwrap();
    let w = World::load(world).unwrap();
    (0..w.starts.len()).filter(|&s| two_phase_survival(&mut env, s, (a, 0, a), w.rules.max_steps) < w.rules.max_steps).count()
}

/// A 10 m arena with one obstacle (TOML of its `[[obstacle]]` body) and one start pose.
fn one_obstacle_world(start: [f32; 3], obstacle: &str) -> World {
    let text = format!(
        r#"
starts = [[{}, {}, {}]]

[arena]
size = [10.0, 10.0]

[rules]
max_steps = 10
collision_distance = 0.3
goal_radius = 0.5
collision_ends_episode = true
eval_episodes = 1

[[obstacle]]
{obstacle}
"#,
        start[0], start[1], start[2]
    );
    World::parse(Path::new("one.toml"), &text).unwrap()
}

#[test]
fn collision_point_names_the_nearest_obstacle_in_the_robot_frame() {
    let half_fov = 0.5 * navrl::render::CameraModel::turtlebot(80, 64).hfov;
    // (start x, y, yaw°), obstacle, expected bearing °, range m, in the camera's view.
    let cases = [
        ([0.0, 0.0, 0.0], "kind = \"box\"\nat = [0.6, 0.0]\nsize = [0.2, 2.0, 0.5]", 0.0, 0.5, true),
        ([0.0, 0.0, 0.0], "kind = \"box\"\nat = [-0.6, 0.0]\nsize = [0.2, 2.0, 0.5]", 180.0, 0.5, false),
        ([0.0, 0.0, 0.0], "kind = \"box\"\nat = [0.0, 0.7]\nsize = [2.0, 0.2, 0.5]", 90.0, 0.6, false),
        ([0.0, 0.0, 0.0], "kind = \"box\"\nat = [0.0, -0.7]\nsize = [2.0, 0.2, 0.5]", -90.0, 0.6, false),
        // Facing +y, a wall at y = 0.5 is straight ahead, one at x = -0.5 on the left.
        ([1.0, 0.0, 90.0], "kind = \"box\"\nat = [1.0, 0.6]\nsize = [2.0, 0.2, 0.5]", 0.0, 0.5, true),
        ([1.0, 0.0, 90.0], "kind = \"box\"\nat = [0.4, 0.0]\nsize = [0.2, 2.0, 0.5]", 90.0, 0.5, false),
        // A cylinder 1 m away at 20° to the right: inside the 58° view; its surface at 1 − r.
        ([0.0, 0.0, 0.0], "kind = \"cylinder\"\nat = [0.9396926, -0.3420201]\nradius = 0.2\nheight = 0.5", -20.0, 0.8, true),
    ];
    for (start, obstacle, bearing, range, in_fov) in cases {
        let world = one_obstacle_world(start, obstacle);
        let mut env = Env::with_world(&cfg("unused", RewardKind::Simple), world).unwrap();
        env.reset(0).unwrap();
        let c = navrl::env::collision_point(env.laser(), half_fov);
        let what = format!("start {start:?}, {obstacle:?}: {c:?}");
        assert_eq!(c.bearing_deg, bearing, "{what}");
        assert!((c.range_m - range).abs() < 1e-4, "{what}");
        assert_eq!(c.in_fov, in_fov, "{what}");
        assert_eq!(env.nearest_obstacle(), c, "{what}");
    }
}

#[test]
fn free_starts_cover_the_room_keep_their_clearance_and_repeat_with_the_seed() {
    use navrl::env::StartSampling;
    let mut c = cfg("obstacles", RewardKind::Simple);
    c.start_sampling = StartSampling::Free;
    let mut env = Env::new(&c).unwrap();
    let world = env.world().clone();
    let need = c.free_start_need(&world);
    let mut poses = Vec::new();
    for seed in 0..200u64 {
        env.reset(seed).unwrap();
        let p = env.pose();
        let [x0, y0, x1, y1] = world.scene.bounds;
        assert!(
            p.x >= x0 + need && p.x <= x1 - need && p.y >= y0 + need && p.y <= y1 - need,
            "seed {seed}: {p:?} outside the arena's margin"
        );
        assert!(world.clearance([p.x, p.y]) >= need, "seed {seed}: {p:?} is {} m from a solid, need {need}", world.clearance([p.x, p.y]));
        assert!(p.yaw > -std::f32::consts::PI && p.yaw <= std::f32::consts::PI);
        // No collision at the start: the laser sees nothing within the collision distance.
        let nearest = env.laser().iter().copied().fold(f32::INFINITY, f32::min);
        assert!(nearest >= world.rules.collision_distance, "seed {seed}: nearest return {nearest} m at the start");
        poses.push(p);
    }
    // Not the listed starts, and spread over the room: every quadrant, every heading quadrant.
    assert!(poses.iter().all(|p| !world.starts.contains(p)), "a free start equals a listed one");
    let (cx, cy) = ((world.scene.bounds[0] + world.scene.bounds[2]) / 2.0, (world.scene.bounds[1] + world.scene.bounds[3]) / 2.0);
    for q in 0..4 {
        let in_q = |p: &&navrl::sim::Pose2| ((p.x > cx) as usize) + 2 * ((p.y > cy) as usize) == q;
        assert!(poses.iter().filter(in_q).count() >= 10, "room quadrant {q} has fewer than 10 of 200 starts");
        let heading_q = |p: &&navrl::sim::Pose2| ((p.yaw + std::f32::consts::PI) / std::f32::consts::FRAC_PI_2) as usize % 4 == q;
        assert!(poses.iter().filter(heading_q).count() >= 20, "heading quadrant {q} has fewer than 20 of 200 starts");
    }
    // Same seed, same pose; a fresh env agrees.
    let mut other = Env::new(&c).unwrap();
    other.reset(17).unwrap();
    env.reset(17).unwrap();
    assert_eq!(env.pose(), other.pose());
    assert_eq!(poses[17], env.pose());
    // Listed sampling still draws from the list.
    let listed = Env::new(&cfg("obstacles", RewardKind::Simple)).map(|mut e| {
        e.reset(17).unwrap();
        e.pose()
    });
    assert!(world.starts.contains(&listed.unwrap()));
}

#[test]
fn free_starts_keep_away_from_the_goal() {
    use navrl::env::StartSampling;
    let mut c = cfg("navigation", RewardKind::Negative);
    c.start_sampling = StartSampling::Free;
    let mut env = Env::new(&c).unwrap();
    let r = env.world().rules.goal_radius;
    for seed in 0..100u64 {
        env.reset(seed).unwrap();
        let (p, g) = (env.pose(), env.goal().unwrap());
        let d = (p.x - g[0]).hypot(p.y - g[1]);
        assert!(d >= r + 0.5, "seed {seed}: start {d} m from the goal");
    }
}

/// Domain randomisation: off is the plain env bit for bit; each switch changes what it says and
/// only that; the same seed gives the same randomised episode.
#[test]
fn domain_randomisation_is_seeded_switchable_and_does_what_it_says() {
    use navrl::env::Randomisation;
    let plain = cfg("obstacles", RewardKind::Simple);
    let mut zero = plain.clone();
    zero.randomise = Randomisation::default();
    assert_eq!(trace(&mut Env::new(&plain).unwrap(), 5), trace(&mut Env::new(&zero).unwrap(), 5));
    let with = |f: &dyn Fn(&mut Randomisation)| {
        let mut c = plain.clone();
        f(&mut c.randomise);
        c
    };
    // Dropout: about that fraction of the first frame's pixels more read no return.
    let c = with(&|r| r.depth_dropout = 0.2);
    let zeros = |c: &EnvConfig| {
        let mut e = Env::new(c).unwrap();
        let o = e.reset(3).unwrap();
        let p = c.width * c.height;
        o.frames[..p].iter().filter(|&&z| z == 0.0).count() as f32 / p as f32
    };
    let (base, dropped) = (zeros(&plain), zeros(&c));
    assert!((dropped - (base + 0.2 * (1.0 - base))).abs() < 0.03, "no-return share {base} -> {dropped}");
    assert_eq!(trace(&mut Env::new(&c).unwrap(), 9), trace(&mut Env::new(&c).unwrap(), 9), "seeded");
    // Edge holes: only pixels next to a depth step go.
    let c = with(&|r| r.depth_edge_holes = 1.0);
    assert!(zeros(&c) > base, "edges dropped");
    // Delay: with delay 1 on every episode the first step executes a stop (the robot stays put).
    let c = with(&|r| r.control_delay_max = 1);
    let mut moved = Vec::new();
    for seed in 0..16u64 {
        let mut e = Env::new(&c).unwrap();
        e.reset(seed).unwrap();
        let p0 = e.pose();
        let p1 = e.step(7).unwrap().info.pose;
        moved.push((p1.x - p0.x).hypot(p1.y - p0.y) > 1e-4);
    }
    assert!(moved.iter().any(|&m| m) && moved.iter().any(|&m| !m), "delays 0 and 1 both drawn: {moved:?}");
    // Velocity noise: the same action moves the robot by different distances per episode.
    let c = with(&|r| r.velocity_noise = 0.3);
    let step_len = |seed: u64| {
        let mut e = Env::new(&c).unwrap();
        e.reset(seed).unwrap();
        let p0 = e.pose();
        for _ in 0..5 {
            e.step(7).unwrap();
        }
        let p = e.pose();
        (p.x - p0.x).hypot(p.y - p0.y)
    };
    let lens: Vec<f32> = (0..6).map(step_len).collect();
    let spread = lens.iter().cloned().fold(f32::MIN, f32::max) - lens.iter().cloned().fold(f32::MAX, f32::min);
    assert!(spread > 0.02, "scaled speeds: {lens:?}");
    // Camera height: the first frame differs from the plain one, the laser and pose do not.
    let c = with(&|r| r.camera_height_jitter_m = 0.05);
    let (mut a, mut b) = (Env::new(&plain).unwrap(), Env::new(&c).unwrap());
    let (oa, ob) = (a.reset(4).unwrap(), b.reset(4).unwrap());
    assert_ne!(oa.frames, ob.frames);
    assert_eq!(a.pose(), b.pose());
    assert!(VecEnv::new(&c, 1).is_err(), "VecEnv refuses per-episode cameras");
    // Camera pitch: the first frame is the plain one moved by whole rows (the edge row repeated
    // into the gap), by different amounts per episode, the same for the same seed.
    let c = with(&|r| r.camera_pitch_jitter_deg = 5.0);
    let (w, h) = (c.width, c.height);
    let shift_of = |seed: u64| -> i32 {
        let (mut a, mut b) = (Env::new(&plain).unwrap(), Env::new(&c).unwrap());
        let (fa, fb) = (a.reset(seed).unwrap().frames[..w * h].to_vec(), b.reset(seed).unwrap().frames[..w * h].to_vec());
        let shifted = |k: i32| -> Vec<f32> {
            (0..h)
                .flat_map(|y| {
                    let s = (y as i32 + k).clamp(0, h as i32 - 1) as usize;
                    fa[s * w..(s + 1) * w].to_vec()
                })
                .collect()
        };
        // f = 40 px / tan 29° = 72 px at 80 px wide: 5° is at most 6.3 rows.
        let ks: Vec<i32> = (-7..=7).filter(|&k| shifted(k) == fb).collect();
        assert!(!ks.is_empty(), "seed {seed}: the pitched frame is not a row shift of the plain one");
        assert_eq!(a.pose(), b.pose());
        ks[0]
    };
    let shifts: Vec<i32> = (0..8).map(shift_of).collect();
    assert!(shifts.iter().any(|&k| k > 0) && shifts.iter().any(|&k| k < 0), "pitched both ways: {shifts:?}");
    assert!(shifts.iter().all(|k| k.abs() <= 7), "{shifts:?}");
    assert_eq!(shift_of(3), shifts[3], "seeded");
}
