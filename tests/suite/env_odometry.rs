//! Odometry features (`[env] odometry`): the wheels' (v, ω) after the acceleration limits as two
//! network inputs after the range sectors. Hand-computed readings from rest, the scale, the
//! config's checks, and a training run that feeds them to the network and resumes bit-exactly.

use std::f32::consts::PI;
use std::path::Path;

use navrl::config::Config;
use navrl::env::{Env, EnvConfig, RewardKind};
use navrl::render::RendererKind;
use navrl::train;

use crate::common::{episode_rows, tiny_toml, train_opts, write_config};

fn env(odometry: bool, scale: f32) -> Env {
    let mut cfg = EnvConfig::new("obstacles", RewardKind::Simple);
    cfg.renderer = RendererKind::Cpu;
    cfg.range_sectors = 8;
    cfg.odometry = odometry;
    cfg.odometry_scale = scale;
    Env::new(&cfg).unwrap()
}

/// From rest the velocity smoother gains 0.2 m/s and 0.4 rad/s per 0.2 s step (1 m/s², 2 rad/s²):
/// action 5, (0.4 m/s, π/6 rad/s), reads (0.5, 0.4 / (π/6)) after one step and (1, 1) after two,
/// over the paper's largest |v| = 0.4 and |ω| = π/6. Nothing else of the observation changes.
#[test]
fn odometry_reads_the_wheels_from_rest_and_changes_nothing_else() {
    let (mut with, mut without, mut scaled) = (env(true, 1.0), env(false, 1.0), env(true, 4.0));
    let (a, b, c) = (with.reset(3).unwrap(), without.reset(3).unwrap(), scaled.reset(3).unwrap());
    assert_eq!((a.odometry, c.odometry), ([0.0, 0.0], [0.0, 0.0]), "at rest after a reset");
    assert_eq!((a.frames == b.frames, a.sectors == b.sectors), (true, true));
    let expect = [[0.5, 0.4 / (PI / 6.0)], [1.0, 1.0], [1.0, 1.0]];
    for (k, e) in expect.iter().enumerate() {
        let s = with.step(5).unwrap();
        let got = s.obs.odometry;
        let t = without.step(5).unwrap();
        assert_eq!((s.obs.frames == t.obs.frames, s.obs.sectors == t.obs.sectors, s.reward), (true, true, t.reward), "step {k}");
        assert!((got[0] - e[0]).abs() < 1e-5 && (got[1] - e[1]).abs() < 1e-5, "step {k}: {got:?} vs {e:?}");
        let g = scaled.step(5).unwrap().obs.odometry;
        assert!((g[0] - 4.0 * got[0]).abs() < 1e-5 && (g[1] - 4.0 * got[1]).abs() < 1e-5, "step {k}: scaled {g:?}");
    }
    // A hard turn the other way: ω falls by 0.4 rad/s per step, through 0 to −π/6.
    let w: Vec<f32> = (0..3).map(|_| with.step(9).unwrap().obs.odometry[1]).collect();
    let step = 0.4 / (PI / 6.0);
    assert!((w[0] - (1.0 - step)).abs() < 1e-5 && (w[1] - (1.0 - 2.0 * step)).abs() < 1e-5 && (w[2] + 1.0).abs() < 1e-5, "{w:?}");
}

fn resolve(text: &str) -> navrl::Result<Config> {
    Config::parse(Path::new("agent.toml"), &format!("{text}[agent]\nalgo = \"d3qn\"\n[train]\nepisodes = 1\n"))
}

#[test]
fn config_is_off_by_default_and_names_bad_values() {
    let c = resolve("[env]\nworld = \"obstacles\"\nreward = \"simple\"\n").unwrap();
    assert_eq!((c.env.odometry, c.env.odometry_scale, c.env.vector_features()), (false, 1.0, 0));
    let again = Config::parse(Path::new("run/config.toml"), &c.to_toml().unwrap()).unwrap();
    assert_eq!(again.env, c.env, "round trip, off");
    let c = resolve("[env]\nworld = \"navigation\"\nreward = \"negative\"\nrange_sectors = 8\nodometry = true\nodometry_scale = 4.0\n")
        .unwrap();
    assert_eq!((c.env.odometry_scale, c.env.vector_features()), (4.0, 12), "goal 2 + sectors 8 + odometry 2");
    let again = Config::parse(Path::new("run/config.toml"), &c.to_toml().unwrap()).unwrap();
    assert_eq!(again.env, c.env, "round trip");
    for s in ["0.0", "-1.0", "101.0", "nan"] {
        let e = resolve(&format!("[env]\nworld = \"obstacles\"\nreward = \"simple\"\nodometry = true\nodometry_scale = {s}\n"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("agent.toml:5: field `env.odometry_scale`") && e.contains("(0, 100]"), "{s}: {e}");
    }
}

/// A D3QN agent with sectors, odometry and the mirror trains, sizes its network by them and
/// resumes bit-exactly.
#[test]
fn an_agent_trains_on_odometry_and_resumes_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let text = tiny_toml(
        "d3qn",
        &[
            ("reward = \"simple\"", "reward = \"simple\"\nrange_sectors = 8\nodometry = true"),
            ("threads = 1", "threads = 1\nmirror_prob = 0.5"),
        ],
    );
    let cfg = write_config(dir.path(), "tiny_odometry.toml", &text);
    let (a, b) = (dir.path().join("straight"), dir.path().join("split"));
    let full = train::train(&cfg, &train_opts(a.clone(), None)).unwrap();
    assert!(full.summary.learner_steps > 20 && full.summary.episodes >= 2, "{:?}", full.summary);
    let net = navrl::nn::checkpoint::read_net_config(&a.join("checkpoints/latest/agent/learner")).unwrap();
    assert_eq!(net.goal_features, 10, "sectors (8) + odometry (2)");
    train::train(&cfg, &train_opts(b.clone(), Some(full.summary.episodes / 2))).unwrap();
    let second = train::resume(&b, &train_opts(b.clone(), None)).unwrap();
    assert_eq!(second.summary.env_steps, full.summary.env_steps);
    assert_eq!(episode_rows(&a), episode_rows(&b), "resume with odometry must be bit-exact");
}
