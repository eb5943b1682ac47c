//! Golden episode traces of the environment (`tests/golden/env_trace.json`): a digest of every
//! observation, reward and ending of a few fixed episodes. The Python package's tests
//! (`python/tests/test_env.py`) compute the same digests through Gymnasium, so the Python env
//! and the Rust env give the same bits for the same seed; this side keeps the env's bits from
//! moving unnoticed. A change that means to move them regenerates the file with
//! `NAVRL_BLESS=1 cargo test --release --test suite env_trace::` (and says so).
//!
//! Digest: 64-bit FNV-1a over the little-endian bytes of, in order, the reset observation's
//! whole stack (f32) and goal features (f32, where the reward has a goal), then per step the
//! newest frame (f32), the reward (f32), `terminated` and `truncated` (one byte each) and the
//! goal features; the episode stops at its end or after the listed actions.

use std::path::Path;

use navrl::env::{Env, EnvConfig, RewardKind};
use navrl::render::RendererKind;

/// The episodes: (world, reward, seed). Actions: `(7 k + 3) mod 10` for step k, at most 60 steps.
/// A procedural world plays layout 0 of a run seeded with the episode's seed, as the Python
/// env's first reset does.
const EPISODES: [(&str, &str, u64); 3] =
    [("obstacles", "simple", 7), ("navigation", "negative", 3), ("procedural_obstacles", "simple", 11)];
const MAX_STEPS: usize = 60;

struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn floats(&mut self, xs: &[f32]) {
        for x in xs {
            self.bytes(&x.to_le_bytes());
        }
    }
}

/// (digest as 16 hex digits, steps played) of one episode.
fn trace(world: &str, reward: &str, seed: u64) -> (String, usize) {
    let mut cfg = EnvConfig::new(world, reward.parse::<RewardKind>().unwrap());
    cfg.renderer = RendererKind::Cpu;
    let mut env = Env::new(&cfg).unwrap();
    env.use_layout(navrl::episodes::training_layout_seed(seed, 0)).unwrap();
    let obs = env.reset(seed).unwrap();
    let mut h = Fnv::new();
    h.floats(&obs.frames);
    if let Some(g) = obs.goal {
        h.floats(&g);
    }
    let mut steps = 0;
    for k in 0..MAX_STEPS {
        let s = env.step((7 * k + 3) % 10).unwrap();
        steps += 1;
        let pixels = cfg.width * cfg.height;
        h.floats(&s.obs.frames[s.obs.frames.len() - pixels..]);
        h.floats(&[s.reward]);
        h.bytes(&[s.terminated as u8, s.truncated as u8]);
        if let Some(g) = s.obs.goal {
            h.floats(&g);
        }
        if s.terminated || s.truncated {
            break;
        }
    }
    (format!("{:016x}", h.0), steps)
}

#[test]
fn env_traces_match_the_golden_file() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/env_trace.json");
    let traces: Vec<serde_json::Value> = EPISODES
        .iter()
        .map(|&(world, reward, seed)| {
            let (digest, steps) = trace(world, reward, seed);
            serde_json::json!({ "world": world, "reward": reward, "seed": seed, "steps": steps, "fnv1a64": digest })
        })
        .collect();
    let golden = serde_json::json!({
        "what": "tests/suite/env_trace.rs: digests of fixed episodes (cpu renderer, default [env] otherwise); python/tests/test_env.py checks the Python env against the same",
        "actions": "(7 k + 3) mod 10 at step k",
        "max_steps": MAX_STEPS,
        "episodes": traces,
    });
    if std::env::var_os("NAVRL_BLESS").is_some() {
        std::fs::write(&path, serde_json::to_string_pretty(&golden).unwrap() + "\n").unwrap();
        return;
    }
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e} (NAVRL_BLESS=1 writes it)", path.display()));
    let want: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(want["episodes"], golden["episodes"], "the env's bits moved: {}", path.display());
    // Each episode plays several steps, so the digests cover stepping, not only resets.
    assert!(traces.iter().all(|t| t["steps"].as_u64().unwrap() >= 5), "{traces:?}");
}

#[test]
fn fnv1a_matches_its_reference_values() {
    // The published FNV-1a 64 test vectors, so the Python side's implementation has a fixed target.
    let mut h = Fnv::new();
    h.bytes(b"");
    assert_eq!(h.0, 0xcbf2_9ce4_8422_2325);
    let mut h = Fnv::new();
    h.bytes(b"a");
    assert_eq!(h.0, 0xaf63_dc4c_8601_ec8c);
    let mut h = Fnv::new();
    h.bytes(b"foobar");
    assert_eq!(h.0, 0x8594_4171_f739_67e8);
}
