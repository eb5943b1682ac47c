//! Range sectors (`[env] range_sectors`): the laser's nearest range per sector as network
//! inputs beside the depth. Hand-computed sectors, the observation a step gives (the config's
//! checks are in env_config.rs), and a training run that feeds them to the network, resumes
//! bit-exactly and evaluates.

use navrl::env::{range_sectors, Env, EnvConfig, RewardKind};
use navrl::render::RendererKind;
use navrl::train;

use crate::common::{episode_rows, tiny_toml, train_opts, write_config};

#[test]
fn sectors_are_centred_on_their_bearing_wrap_around_and_saturate() {
    let far = 1.0;
    let mut laser = vec![5.0f32; 360];
    // 8 sectors of 45 beams: sector 0 holds beams 338..=359 and 0..=22, sector 1 holds 23..=67.
    laser[338] = 0.75;
    laser[22] = 0.5;
    laser[23] = 0.25;
    laser[337] = 0.125; // the last beam of sector 7 (293..=337)
    let mut s = [0.0f32; 8];
    range_sectors(&laser, far, 1.0, &mut s);
    assert_eq!(s, [0.5, 0.25, 1.0, 1.0, 1.0, 1.0, 1.0, 0.125]);
    // Beyond the far range reads 1; inside an obstacle (range 0) reads 0; the far range divides.
    let mut laser = vec![1.5f32; 360];
    laser[180] = 0.0;
    let mut s = [0.0f32; 4];
    range_sectors(&laser, 2.0, 1.0, &mut s);
    assert_eq!(s, [0.75, 0.75, 0.0, 0.75]);
    // No sectors: nothing to write.
    range_sectors(&laser, 2.0, 1.0, &mut []);
}

fn env(sectors: usize) -> Env {
    let mut cfg = EnvConfig::new("obstacles", RewardKind::Simple);
    cfg.renderer = RendererKind::Cpu;
    cfg.range_sectors = sectors;
    Env::new(&cfg).unwrap()
}

/// Every observation carries the sectors of the scan just made, and adding them changes nothing else.
#[test]
fn observations_carry_the_sectors_of_the_last_scan_and_nothing_else_changes() {
    let (mut with, mut without) = (env(12), env(0));
    let (a, b) = (with.reset(3).unwrap(), without.reset(3).unwrap());
    assert_eq!((a.frames == b.frames, a.sectors.len(), b.sectors.len()), (true, 12, 0));
    let mut expect = vec![0.0f32; 12];
    range_sectors(with.laser(), 1.0, 1.0, &mut expect);
    assert_eq!(a.sectors, expect);
    let mut near = false;
    for k in 0..60 {
        let action = [2, 0, 4, 7][k % 4];
        let (s, t) = (with.step(action).unwrap(), without.step(action).unwrap());
        assert_eq!((s.reward, s.terminated, s.obs.frames == t.obs.frames), (t.reward, t.terminated, true));
        let got = s.obs.sectors.to_vec();
        let ended = s.terminated || s.truncated;
        range_sectors(with.laser(), 1.0, 1.0, &mut expect);
        assert_eq!(got, expect, "step {k}");
        assert!(got.iter().all(|v| (0.0..=1.0).contains(v)));
        near |= got.iter().any(|&v| v < 1.0);
        if ended {
            with.reset(k as u64).unwrap();
            without.reset(k as u64).unwrap();
        }
    }
    assert!(near, "some sector must see an obstacle within 1 m in 60 steps of the obstacle room");
}

/// `range_sectors_scale` multiplies every reading and changes nothing else.
#[test]
fn the_sector_scale_multiplies_the_readings_only() {
    let mut scaled_cfg = EnvConfig::new("obstacles", RewardKind::Simple);
    scaled_cfg.renderer = RendererKind::Cpu;
    scaled_cfg.range_sectors = 8;
    scaled_cfg.range_sectors_scale = 4.0;
    let (mut scaled, mut plain) = (Env::new(&scaled_cfg).unwrap(), env(8));
    let (a, b) = (scaled.reset(5).unwrap(), plain.reset(5).unwrap());
    assert_eq!(a.frames, b.frames);
    assert_eq!(a.sectors, b.sectors.iter().map(|v| 4.0 * v).collect::<Vec<_>>());
    let mut near = false;
    for k in 0..40 {
        let action = [7, 2, 0, 9][k % 4];
        let (s, t) = (scaled.step(action).unwrap(), plain.step(action).unwrap());
        assert_eq!((s.reward, s.terminated, s.obs.frames == t.obs.frames), (t.reward, t.terminated, true));
        for (x, y) in s.obs.sectors.iter().zip(t.obs.sectors) {
            assert_eq!(*x, 4.0 * y, "step {k}");
        }
        near |= t.obs.sectors.iter().any(|&v| v < 1.0);
        if s.terminated || s.truncated {
            scaled.reset(k as u64).unwrap();
            plain.reset(k as u64).unwrap();
        }
    }
    assert!(near, "some sector must see an obstacle within 1 m");
}

/// A goal agent with sectors: the network takes 2 + 8 vector inputs, training resumes bit for bit,
/// and evaluation feeds the same inputs.
#[test]
fn a_navigation_agent_trains_on_goal_and_sectors_resumes_exactly_and_evaluates() {
    let dir = tempfile::tempdir().unwrap();
    let text = tiny_toml(
        "d3qn",
        &[("world = \"obstacles\"", "world = \"navigation\""), ("reward = \"simple\"", "reward = \"negative\"\nrange_sectors = 8")],
    );
    let cfg = write_config(dir.path(), "tiny_sectors.toml", &text);
    let (a, b) = (dir.path().join("straight"), dir.path().join("split"));
    let full = train::train(&cfg, &train_opts(a.clone(), None)).unwrap();
    assert!(full.summary.learner_steps > 20 && full.summary.episodes >= 2, "{:?}", full.summary);
    let net = navrl::nn::checkpoint::read_net_config(&a.join("checkpoints/latest/agent/learner")).unwrap();
    assert_eq!(net.goal_features, 10, "goal (2) + sectors (8)");
    train::train(&cfg, &train_opts(b.clone(), Some(full.summary.episodes / 2))).unwrap();
    let second = train::resume(&b, &train_opts(b.clone(), None)).unwrap();
    assert_eq!(second.summary.env_steps, full.summary.env_steps);
    assert_eq!(episode_rows(&a), episode_rows(&b), "resume with sectors must be bit-exact");
    let agent = navrl::eval::load_checkpoint(&a, "navigation_eval").unwrap();
    let opts = navrl::eval::EvalOptions {
        world: "navigation_eval".into(),
        episodes: Some(4),
        seed: 1_000_000,
        envs: 2,
        out_dir: dir.path().join("eval"),
        act: navrl::eval::ActMode::Greedy,
        collision_arc_deg: None,
        layouts: Default::default(),
    };
    let mut learners = agent.learners;
    let out = navrl::eval::evaluate_agent(&agent.config, &mut learners, &agent.checkpoint, &opts).unwrap();
    assert_eq!(out.episodes, 4);
}
