//! The `[env]` table: defaults, and errors that name the file, line and key.

use std::path::Path;

use navrl::config::parse_toml;
use navrl::env::{EnvConfig, RawEnvConfig, RewardKind};
use serde::Deserialize;

#[derive(Deserialize)]
struct File {
    env: RawEnvConfig,
}

fn resolve(text: &str) -> navrl::Result<EnvConfig> {
    let path = Path::new("agent.toml");
    let f: File = parse_toml(path, text)?;
    EnvConfig::resolve(f.env, path, text, "env")
}

#[test]
fn defaults_follow_the_spec() {
    let c = resolve("[env]\nworld = \"obstacles\"\nreward = \"simple\"\n").unwrap();
    assert_eq!((c.width, c.height, c.frame_stack), (80, 64, 4));
    assert_eq!(c.reward, RewardKind::Simple);
    assert_eq!(c.actions.len(), 10);
    assert_eq!(c.actions[0], (0.2, std::f32::consts::PI / 6.0));
    assert_eq!(c.actions[9], (0.4, -std::f32::consts::PI / 6.0));
    assert_eq!((c.v_max(), c.turn_penalty), (0.4, 0.3));
    assert_eq!(c.physics.substeps, 10);
    let c = resolve("[env]\nworld = \"navigation\"\nreward = \"negative\"\nwidth = 160\nheight = 128\nactions = [[0.3, 0.0]]\n").unwrap();
    assert_eq!((c.width, c.height, c.actions.clone()), (160, 128, vec![(0.3, 0.0)]));
}

#[test]
fn errors_name_the_line() {
    let e = resolve("[env]\nworld = \"obstacles\"\nreward = \"simple\"\nwidht = 3\n").unwrap_err().to_string();
    assert!(e.starts_with("agent.toml:4:") && e.contains("widht"), "{e}");
    let e = resolve("[env]\nworld = \"obstacles\"\nreward = \"negative\"\n").unwrap_err().to_string();
    assert!(e.starts_with("agent.toml:3: field `env.reward`") && e.contains("goals"), "{e}");
    let e = resolve("[env]\nworld = \"nowhere\"\nreward = \"simple\"\n").unwrap_err().to_string();
    assert!(e.starts_with("agent.toml:2: field `env.world`"), "{e}");
    let e = resolve("[env]\nworld = \"obstacles\"\nreward = \"simple\"\nsubsteps = 4\n").unwrap_err().to_string();
    assert!(e.starts_with("agent.toml:4: field `env.substeps`") && e.contains("0.02"), "{e}");
    let e = resolve("[env]\nworld = \"obstacles\"\nreward = \"simple\"\nactions = [[2.0, 0.0]]\n").unwrap_err().to_string();
    assert!(e.contains("env.actions") && e.contains("limits"), "{e}");
    let e = resolve("[env]\nworld = \"obstacles\"\nreward = \"fast\"\n").unwrap_err().to_string();
    assert!(e.starts_with("agent.toml:3:"), "{e}");
}

#[test]
fn start_sampling_is_listed_by_default_and_free_needs_room() {
    use navrl::env::StartSampling;
    let c = resolve("[env]\nworld = \"obstacles\"\nreward = \"simple\"\n").unwrap();
    assert_eq!((c.start_sampling, c.start_clearance_m), (StartSampling::Listed, 0.15));
    let c = resolve("[env]\nworld = \"obstacles\"\nreward = \"simple\"\nstart_sampling = \"free\"\nstart_clearance_m = 0.3\n").unwrap();
    assert_eq!((c.start_sampling, c.start_clearance_m), (StartSampling::Free, 0.3));
    let e = resolve("[env]\nworld = \"obstacles\"\nreward = \"simple\"\nstart_sampling = \"anywhere\"\n").unwrap_err().to_string();
    assert!(e.starts_with("agent.toml:4:") && e.contains("`listed` or `free`"), "{e}");
    let e = resolve("[env]\nworld = \"obstacles\"\nreward = \"simple\"\nstart_clearance_m = -1\n").unwrap_err().to_string();
    assert!(e.starts_with("agent.toml:4: field `env.start_clearance_m`"), "{e}");
    // 2 m of clearance beyond robot + collision distance leaves no free pose in a 5 m room.
    let e = resolve("[env]\nworld = \"obstacles\"\nreward = \"simple\"\nstart_sampling = \"free\"\nstart_clearance_m = 2.0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("env.start_clearance_m") && e.contains("no free pose"), "{e}");
}

/// Range sectors (`range_sectors`, tests/suite/env_sectors.rs): off by default, bad values named.
#[test]
fn config_defaults_to_none_and_names_bad_values() {
    let c = resolve("[env]\nworld = \"obstacles\"\nreward = \"simple\"\n").unwrap();
    assert_eq!((c.range_sectors, c.range_sectors_far_m, c.vector_features()), (0, 1.0, 0));
    let c = resolve("[env]\nworld = \"navigation\"\nreward = \"negative\"\nrange_sectors = 8\nrange_sectors_far_m = 2.0\n").unwrap();
    assert_eq!((c.range_sectors, c.range_sectors_far_m, c.goal_features(), c.vector_features()), (8, 2.0, 2, 10));
    for (line, hint) in [("range_sectors = 7", "divisor"), ("range_sectors = 120", "up to 72")] {
        let e = resolve(&format!("[env]\nworld = \"obstacles\"\nreward = \"simple\"\n{line}\n")).unwrap_err().to_string();
        assert!(e.starts_with("agent.toml:4: field `env.range_sectors`") && e.contains(hint), "{e}");
    }
    for far in ["0.0", "-1.0", "11.0", "nan"] {
        let e =
            resolve(&format!("[env]\nworld = \"obstacles\"\nreward = \"simple\"\nrange_sectors_far_m = {far}\n")).unwrap_err().to_string();
        assert!(e.starts_with("agent.toml:4: field `env.range_sectors_far_m`"), "{far}: {e}");
    }
}
