//! How near the starts of a world lie to the obstacles: each start's clearance (the distance from
//! the robot's centre to the nearest solid in its height band, m), as quantiles. For a procedural
//! world, over the starts of the layouts of seeds 0–299 (training seeds). Session 10 used it to compare the
//! training starts of `obstacles` and `procedural_obstacles` with `obstacles_eval`'s
//! (docs/RESULTS.md).
//!
//! `cargo run --release --example start_clearance -- obstacles_eval procedural_obstacles`

use navrl::sim::World;

fn quantiles(mut c: Vec<f32>) -> String {
    c.sort_by(f32::total_cmp);
    let at = |f: f64| c[((c.len() - 1) as f64 * f).round() as usize];
    let near = c.iter().filter(|&&x| x < 0.6).count() as f64 / c.len() as f64;
    format!(
        "{} starts: min {:.2}, 10 % {:.2}, median {:.2}, 90 % {:.2}, max {:.2} m; {:.0} % nearer than 0.6 m",
        c.len(),
        at(0.0),
        at(0.1),
        at(0.5),
        at(0.9),
        at(1.0),
        100.0 * near
    )
}

fn main() -> anyhow::Result<()> {
    let worlds: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(!worlds.is_empty(), "usage: start_clearance WORLD... (names or paths)");
    for name in worlds {
        let world = World::load(&name)?;
        let layouts: Vec<World> = match world.procedural {
            // layout seeds below 2^62 are training seeds
            Some(_) => (0..300u64).map(|s| world.with_layout(s).expect("procedural")).collect::<Result<_, _>>()?,
            None => vec![world],
        };
        let c: Vec<f32> = layouts.iter().flat_map(|l| l.starts.iter().map(|s| l.clearance([s.x, s.y]))).collect();
        anyhow::ensure!(!c.is_empty(), "{name}: no starts");
        println!("{name}: {}", quantiles(c));
    }
    Ok(())
}
