//! Every shipped agent config parses, resolves, and carries the paper's
//! hyperparameters.

use std::path::Path;

use navrl::config::{AlgoKind, Config};

const NINE: [(&str, AlgoKind, usize); 9] = [
    ("simple_d3qn", AlgoKind::D3qn, 80),
    ("simple_rainbow", AlgoKind::Rainbow, 80),
    ("simple_rainbow_l", AlgoKind::Rainbow, 160),
    ("behaviour_d3qn", AlgoKind::D3qn, 80),
    ("behaviour_rainbow", AlgoKind::Rainbow, 80),
    ("behaviour_rainbow_l", AlgoKind::Rainbow, 160),
    ("negative_d3qn", AlgoKind::D3qn, 80),
    ("negative_rainbow", AlgoKind::Rainbow, 80),
    ("positive_rainbow", AlgoKind::Rainbow, 80),
];

fn load(name: &str) -> Config {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs").join(format!("{name}.toml"));
    Config::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_nine_agents_have_the_papers_hyperparameters() {
    for (name, algo, width) in NINE {
        let c = load(name);
        assert_eq!(c.name, name);
        let a = &c.agent;
        assert_eq!(a.algo, algo, "{name}");
        assert_eq!((a.lr, a.batch, a.hidden, a.gamma, a.buffer), (0.00025, 32, 512, 0.99, 100_000), "{name}");
        assert_eq!((a.initial_random_steps, a.tau, a.per_alpha, a.per_beta0), (20_000, 0.001, 0.6, 0.4), "{name}");
        assert_eq!(a.n_step, if algo == AlgoKind::D3qn { 1 } else { 3 }, "{name}");
        if algo == AlgoKind::D3qn {
            assert_eq!(a.epsilon_min, 0.01, "{name}");
        } else {
            assert_eq!((a.atoms, a.sigma0), (51, 0.5), "{name}");
        }
        let navigation = name.starts_with("negative") || name.starts_with("positive");
        assert_eq!(c.train.episodes, Some(if navigation { 25_000 } else { 1500 }), "{name}");
        let text = std::fs::read_to_string(&c.path).unwrap();
        assert!(text.contains(&format!("width = {width}")), "{name}");
    }
}

#[test]
fn quick_config_is_small() {
    let c = load("quick");
    assert!(c.train.episodes.unwrap_or(u64::MAX) <= 1000 || c.train.env_steps.unwrap_or(u64::MAX) <= 100_000);
    assert!(c.agent.initial_random_steps < 20_000);
}
