//! Mirror augmentation (`[agent] mirror_prob`, `navrl::agent::mirror`): the action map, the map
//! checked against an env stepped in a world and in its mirror image, the config's checks, and a
//! training run that mirrors, resumes bit-exactly and differs from one that does not.

use navrl::agent::mirror::Mirror;
use navrl::config::Config;
use navrl::env::{default_actions, mirror_actions, Env, EnvConfig, RewardKind};
use navrl::render::RendererKind;
use navrl::train;

use crate::common::{episode_rows, tiny_toml, train_opts, write_config};

#[test]
fn the_papers_actions_mirror_within_their_speed_and_a_lopsided_set_is_refused() {
    assert_eq!(mirror_actions(&default_actions()).unwrap(), vec![4, 3, 2, 1, 0, 9, 8, 7, 6, 5]);
    let err = mirror_actions(&[(0.2, 0.5), (0.2, 0.0)]).unwrap_err().to_string();
    assert!(err.contains("action 0") && err.contains("-0.5"), "{err}");
    assert_eq!(mirror_actions(&[(0.2, 0.0), (0.3, 0.0)]).unwrap(), vec![0, 1], "straight actions are their own mirror");
}

/// A world of asymmetric obstacles, a start and a goal, and (`mirrored`) its reflection in y = 0.
fn world(mirrored: bool) -> String {
    let s = if mirrored { -1.0 } else { 1.0 };
    format!(
        r#"name = "mirror_probe"
starts = [[-1.6, {y0}, {yaw0}]]
goals = [[1.7, {g}]]

[arena]
size = [5, 5]

[rules]
max_steps = 400
collision_distance = 0.2
goal_radius = 0.3
collision_ends_episode = false
eval_episodes = 1

[[obstacle]]
kind = "box"
at = [-0.6, {b}]
size = [0.5, 0.3, 0.5]
yaw_deg = {byaw}

[[obstacle]]
kind = "cylinder"
at = [0.4, {c}]
radius = 0.25
height = 0.6

[[obstacle]]
kind = "box"
at = [1.0, {d}]
size = [0.3, 0.8, 0.5]
"#,
        y0 = s * 0.35,
        yaw0 = s * 10.0,
        g = s * -0.9,
        b = s * 0.55,
        byaw = s * 25.0,
        c = s * -0.5,
        d = s * 0.7,
    )
}

fn probe_env(dir: &std::path::Path, mirrored: bool) -> Env {
    let path = dir.join(if mirrored { "mirrored.toml" } else { "plain.toml" });
    std::fs::write(&path, world(mirrored)).unwrap();
    let mut cfg = EnvConfig::new(path.to_str().unwrap(), RewardKind::Negative);
    cfg.renderer = RendererKind::Cpu;
    cfg.range_sectors = 8;
    cfg.odometry = true;
    Env::new(&cfg).unwrap()
}

/// What the mirror map predicts is what the mirrored world shows. Stepped with actions a and
/// their mirrors, the two worlds' poses stay mirror images and their observations mirrors of each
/// other while the physics' rounding stays small; then, along a longer path, the mirrored world
/// reset at each mirrored pose shows the mirror of the first world's newest frame, goal features
/// and sectors. The odometry's ω turns with the mirrored action (its v stays).
#[test]
fn the_mirror_of_an_observation_is_what_the_mirrored_world_shows() {
    let dir = tempfile::tempdir().unwrap();
    let (mut plain, mut mirrored) = (probe_env(dir.path(), false), probe_env(dir.path(), true));
    let m = Mirror::for_env(1.0, plain.config()).unwrap();
    let frame = plain.config().width * plain.config().height;
    // `newest`: compare only the newest frame (a reset's stack repeats its first frame).
    let compare = |a: &navrl::env::Observation, b: &navrl::env::Observation, newest: bool, what: &str| {
        let pixels = if newest { frame } else { a.frames.len() };
        let mut frames = a.frames[a.frames.len() - pixels..].to_vec();
        m.frames(&mut frames);
        let b_frames = &b.frames[b.frames.len() - pixels..];
        let off = frames.iter().zip(b_frames).filter(|(x, y)| (*x - *y).abs() > 1e-4).count();
        // A ray grazing an edge may land on either side of it: allow a few such pixels.
        assert!(off * 500 <= pixels, "{what}: {off} of {pixels} pixels differ");
        // A reset at a pose starts at rest: its odometry is (0, 0) whatever the first world's.
        let odometry = if newest { [0.0; 2] } else { a.odometry };
        let mut f = [a.goal.unwrap().to_vec(), a.sectors.clone(), odometry.to_vec()].concat();
        m.features(&mut f);
        let g = [b.goal.unwrap().to_vec(), b.sectors.clone(), b.odometry.to_vec()].concat();
        for (k, (x, y)) in f.iter().zip(&g).enumerate() {
            assert!((x - y).abs() < 1e-4, "{what}: feature {k}: the mirror predicts {x}, the mirrored world shows {y}\n{f:?}\n{g:?}");
        }
    };
    let (a, b) = (plain.reset(5).unwrap(), mirrored.reset(5).unwrap());
    compare(&a, &b, false, "reset");
    // Turns both ways and straight runs, past the obstacles.
    let actions = [0, 0, 7, 7, 9, 9, 2, 2, 3, 5, 5, 7, 7, 4, 4, 7, 1, 1, 7, 7, 8, 8, 6, 7, 7, 7, 9, 9, 5, 7, 7, 7];
    for (k, &act) in actions[..12].iter().enumerate() {
        let (sa, sb) = (plain.step(act).unwrap(), mirrored.step(m.action(act)).unwrap());
        assert!((sa.reward - sb.reward).abs() < 1e-4, "step {k}: rewards {} and {}", sa.reward, sb.reward);
        assert_eq!((sa.terminated, sa.truncated), (sb.terminated, sb.truncated), "step {k}");
        let (oa, ob) = (sa.obs.to_owned(), sb.obs.to_owned());
        compare(&oa, &ob, false, &format!("step {k}"));
        assert!(act % 5 == 2 || oa.odometry[1] != 0.0, "step {k}: a turning action moves ω off 0");
        let (pa, pb) = (plain.pose(), mirrored.pose());
        assert!((pa.x - pb.x).abs() < 1e-5 && (pa.y + pb.y).abs() < 1e-5 && (pa.yaw + pb.yaw).abs() < 1e-5, "step {k}: {pa:?} vs {pb:?}");
    }
    let mut near = false;
    for (k, &act) in actions[12..].iter().enumerate() {
        let sa = plain.step(act).unwrap();
        near |= sa.obs.sectors.iter().any(|&v| v < 0.9);
        let oa = sa.obs.to_owned();
        let p = plain.pose();
        let ob = mirrored.reset_at(navrl::sim::Pose2 { x: p.x, y: -p.y, yaw: -p.yaw }, Some(0), 5).unwrap();
        compare(&oa, &ob, true, &format!("pose {k}"));
    }
    assert!(near, "the probe's path must pass within 0.9 m of something");
}

#[test]
fn the_config_checks_the_probability_and_the_actions() {
    let dir = tempfile::tempdir().unwrap();
    let parse = |edit: &str| {
        let text = tiny_toml("d3qn", &[("threads = 1", &format!("threads = 1\n{edit}"))]);
        let path = dir.path().join("m.toml");
        std::fs::write(&path, &text).unwrap();
        Config::load(&path).map_err(|e| e.to_string())
    };
    assert_eq!(parse("").unwrap().agent.mirror_prob, None, "never, unless asked");
    assert!(!parse("").unwrap().to_toml().unwrap().contains("mirror_prob"), "absent stays absent in the run's copy");
    let cfg = parse("mirror_prob = 0.5").unwrap();
    assert_eq!(cfg.agent.mirror_prob, Some(0.5));
    assert_eq!(Config::parse(&cfg.path, &cfg.to_toml().unwrap()).unwrap().agent.mirror_prob, Some(0.5), "round trip");
    for bad in ["1.5", "-0.1", "nan"] {
        let e = parse(&format!("mirror_prob = {bad}")).unwrap_err();
        assert!(e.contains("field `agent.mirror_prob`") && e.contains("[0, 1]"), "{bad}: {e}");
    }
    let text = tiny_toml(
        "d3qn",
        &[
            ("threads = 1", "threads = 1\nmirror_prob = 0.5"),
            ("renderer = \"cpu\"", "renderer = \"cpu\"\nactions = [[0.2, 0.5], [0.2, 0.0]]"),
        ],
    );
    std::fs::write(dir.path().join("lop.toml"), &text).unwrap();
    let e = Config::load(&dir.path().join("lop.toml")).unwrap_err().to_string();
    assert!(e.contains("field `env.actions`") && e.contains("no mirror image"), "{e}");
    let text = tiny_toml("d3qn", &[("renderer = \"cpu\"", "renderer = \"cpu\"\nactions = [[0.2, 0.5], [0.2, 0.0]]")]);
    std::fs::write(dir.path().join("lop0.toml"), &text).unwrap();
    Config::load(&dir.path().join("lop0.toml")).expect("without mirroring a lopsided action set is fine");
}

/// A run with mirroring learns from other minibatches than one without (the same seed), and
/// resumes bit for bit; mirror_prob = 0 is the run without mirroring, bit for bit.
#[test]
fn a_mirroring_run_differs_from_a_plain_one_and_resumes_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let sectors = ("reward = \"simple\"", "reward = \"simple\"\nrange_sectors = 8");
    let plain = write_config(dir.path(), "plain.toml", &tiny_toml("d3qn", &[sectors]));
    let zero = write_config(dir.path(), "zero.toml", &tiny_toml("d3qn", &[sectors, ("threads = 1", "threads = 1\nmirror_prob = 0.0")]));
    let mirror = write_config(dir.path(), "mirror.toml", &tiny_toml("d3qn", &[sectors, ("threads = 1", "threads = 1\nmirror_prob = 0.5")]));
    let run = |cfg: &Config, name: &str| {
        let out = dir.path().join(name);
        train::train(cfg, &train_opts(out.clone(), None)).unwrap();
        out
    };
    let (p, z, m) = (run(&plain, "p"), run(&zero, "z"), run(&mirror, "m"));
    let diag = |r: &std::path::Path| std::fs::read_to_string(r.join("diagnostics.csv")).unwrap();
    assert_eq!(episode_rows(&p), episode_rows(&z), "mirror_prob = 0 mirrors nothing");
    assert_eq!(diag(&p), diag(&z));
    assert_ne!(episode_rows(&p), episode_rows(&m), "mirroring must change what the agent learns");
    let split = dir.path().join("split");
    let episodes = episode_rows(&m).len() as u64;
    train::train(&mirror, &train_opts(split.clone(), Some(episodes / 2))).unwrap();
    train::resume(&split, &train_opts(split.clone(), None)).unwrap();
    assert_eq!(episode_rows(&m), episode_rows(&split), "resume with mirroring must be bit-exact");
}
