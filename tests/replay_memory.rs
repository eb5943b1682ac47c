//! Resident memory of a full paper-size buffer: 100 000 steps of 80×64 frames.
//! Its own test binary, so no other test's allocations share the process.
//! `cargo test --release --test replay_memory -- --nocapture` prints the figure.

use navrl::replay::{PrioritizedReplay, ReplayConfig, SampledBatch, StepRecord};
use rand::SeedableRng;

/// VmRSS of this process in bytes (Linux), or None elsewhere.
fn rss_bytes() -> Option<usize> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: usize = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

#[test]
fn hundred_thousand_80x64_transitions_fit_well_under_a_gigabyte() {
    let before = rss_bytes();
    let mut cfg = ReplayConfig::new(100_000, 64, 80, 3);
    cfg.goal_features = 2;
    let mut r = PrioritizedReplay::new(cfg).unwrap();
    let frame: Vec<f32> = (0..64 * 80).map(|i| (i % 251) as f32 / 250.0).collect();
    // Fill the ring and wrap it once more so every page has been written.
    let mut steps = 0;
    while steps < 110_000 {
        r.start_episode(0, &frame, &[0.5, 0.1]).unwrap();
        for t in 0..250 {
            r.push_step(0, t % 10, StepRecord { reward: 0.1, terminated: false, truncated: t == 249 }, &frame, &[0.5, 0.1]).unwrap();
        }
        steps += 251;
    }
    let mut batch = SampledBatch::default();
    r.sample(32, 0.4, &mut rand_pcg::Pcg64::seed_from_u64(0), &mut batch).unwrap();
    let after = rss_bytes();
    println!("replay: {} transitions in {} rows of 80x64; heap {:.1} MB", r.len(), r.config().capacity, r.memory_bytes() as f64 / 1e6);
    assert!(r.len() > 99_000);
    assert!(r.memory_bytes() < 560_000_000, "{}", r.memory_bytes());
    if std::env::var_os("NAVRL_REPLAY_SAVE_TIMING").is_some() {
        // By hand: NAVRL_REPLAY_SAVE_TIMING=1 cargo test --release --test replay_memory -- --nocapture
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("replay.bin");
        let t = std::time::Instant::now();
        r.save(&path).unwrap();
        let saved = t.elapsed();
        let t = std::time::Instant::now();
        let back = PrioritizedReplay::load(&path).unwrap();
        println!(
            "save {:.2} s, load {:.2} s, file {:.1} MB",
            saved.as_secs_f64(),
            t.elapsed().as_secs_f64(),
            std::fs::metadata(&path).unwrap().len() as f64 / 1e6
        );
        assert!(back == r);
    }
    if let (Some(b), Some(a)) = (before, after) {
        println!("VmRSS before {:.1} MB, after {:.1} MB, growth {:.1} MB", b as f64 / 1e6, a as f64 / 1e6, (a - b) as f64 / 1e6);
        assert!(a - b < 700_000_000, "RSS grew by {} bytes", a - b);
    }
}
