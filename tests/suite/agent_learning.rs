//! The agents learn, decay their exploration, keep evaluation noise-free and
//! survive save/load/save unchanged — on a synthetic contextual bandit fed
//! straight into the agent (no simulator), so the test takes seconds.
//!
//! The task: the frame is all 0.2 or all 0.8 (the context); action 0 pays +1
//! in the dark context and action 1 pays +1 in the bright one, the other pays
//! −1; every episode is one step and terminates. A learner that works picks
//! the paying action in both contexts.

use std::path::Path;

use navrl::agent::{greedy_actions, Agent, ObsShape};
use navrl::config::{AgentConfig, AlgoKind, Config};
use rand::{Rng, SeedableRng};

const W: usize = 36;
const H: usize = 36;

fn config(algo: &str, extra: &str) -> AgentConfig {
    // The C51 support is Rainbow's alone (a D3QN config refuses it).
    let support = if algo == "rainbow" { "atoms = 11\nv_min = -2.0\nv_max = 2.0\n" } else { "" };
    let text = format!(
        "[env]\nworld = \"obstacles\"\nreward = \"simple\"\n[agent]\nalgo = \"{algo}\"\nhidden = 16\n{support}batch = 16\nbuffer = 2000\n\
         initial_random_steps = 64\nlearn_every = 1\nlr = 0.001\ntau = 0.05\nthreads = 1\n{extra}\n[train]\nenv_steps = 1000\n"
    );
    Config::parse(Path::new("bandit.toml"), &text).unwrap().agent
}

fn shape() -> ObsShape {
    ObsShape { width: W, height: H, stack: 4, goal_features: 0, actions: 2 }
}

fn frame(bright: bool) -> Vec<f32> {
    vec![if bright { 0.8 } else { 0.2 }; W * H]
}

/// Plays `steps` one-step episodes; returns the agent.
fn train_bandit(cfg: &AgentConfig, steps: u64) -> Agent {
    let mut agent = Agent::new(cfg, shape(), 11).unwrap();
    let mut ctx = rand_pcg::Pcg64::seed_from_u64(5);
    for t in 0..steps {
        agent.set_progress(t as f64 / steps as f64);
        let bright = ctx.random::<bool>();
        let f = frame(bright);
        let obs: Vec<f32> = f.iter().cycle().take(4 * W * H).copied().collect();
        agent.start_episode(&f, &[]).unwrap();
        let a = agent.act(&obs, &[]);
        let reward = if (a == 1) == bright { 1.0 } else { -1.0 };
        agent.observe(a, reward, &frame(!bright), &[], true, false).unwrap();
    }
    agent
}

fn greedy_for(agent: &mut Agent, bright: bool) -> usize {
    let obs: Vec<f32> = frame(bright).iter().cycle().take(4 * W * H).copied().collect();
    let mut a = [9];
    greedy_actions(agent.learner_mut(), &obs, &[], 1, &mut a);
    a[0]
}

#[test]
fn d3qn_learns_the_bandit() {
    let mut agent = train_bandit(&config("d3qn", "epsilon_decay_fraction = 0.5"), 700);
    assert!(agent.state().learner_steps > 600);
    assert_eq!((greedy_for(&mut agent, false), greedy_for(&mut agent, true)), (0, 1));
}

#[test]
fn rainbow_learns_the_bandit() {
    let mut agent = train_bandit(&config("rainbow", ""), 700);
    assert_eq!((greedy_for(&mut agent, false), greedy_for(&mut agent, true)), (0, 1));
    assert!(agent.exploration() > 0.0, "mean |sigma| of the noisy layers");
}

#[test]
fn epsilon_is_one_in_warm_up_then_decays_to_min_at_the_fraction() {
    let cfg = config("d3qn", "epsilon_decay_fraction = 0.5");
    assert_eq!(cfg.algo, AlgoKind::D3qn);
    let mut agent = Agent::new(&cfg, shape(), 0).unwrap();
    assert_eq!(agent.exploration(), 1.0);
    let f = frame(false);
    agent.start_episode(&f, &[]).unwrap();
    for _ in 0..64 {
        agent.observe(0, 0.0, &f, &[], false, false).unwrap();
    }
    agent.set_progress(0.25);
    let mid = agent.exploration();
    assert!(mid < 1.0 && mid > 0.01, "{mid}");
    agent.set_progress(0.5);
    assert!((agent.exploration() - 0.01).abs() < 1e-6);
    agent.set_progress(0.9);
    assert!((agent.exploration() - 0.01).abs() < 1e-6);
}

#[test]
fn greedy_evaluation_ignores_the_noise() {
    let mut agent = train_bandit(&config("rainbow", ""), 100);
    let obs: Vec<f32> = frame(true).iter().cycle().take(4 * W * H).copied().collect();
    let before = agent.learner_mut().q_values(&obs, &[], 1, false).to_vec();
    agent.learner_mut().reset_noise();
    let after = agent.learner_mut().q_values(&obs, &[], 1, false).to_vec();
    assert_eq!(before, after, "mu-only Q-values do not depend on the noise sample");
    let noisy = agent.learner_mut().q_values(&obs, &[], 1, true).to_vec();
    assert_ne!(noisy, after, "acting uses the noise");
}

#[test]
fn save_load_save_is_identical() {
    for algo in ["d3qn", "rainbow"] {
        let cfg = config(algo, "");
        let agent = train_bandit(&cfg, 150);
        let dir = tempfile::tempdir().unwrap();
        agent.save(&dir.path().join("a"), true).unwrap();
        let mut again = Agent::new(&cfg, shape(), 99).unwrap();
        again.load(&dir.path().join("a")).unwrap();
        assert_eq!(again.state(), agent.state(), "{algo}: counters, schedules and RNGs");
        again.save(&dir.path().join("b"), true).unwrap();
        for f in ["agent_state.json", "replay.bin"] {
            let (x, y) = (std::fs::read(dir.path().join("a").join(f)).unwrap(), std::fs::read(dir.path().join("b").join(f)).unwrap());
            assert!(x == y, "{algo}: {f} differs after save/load/save");
        }
        assert_eq!(again.learner().online_params(), agent.learner().online_params());
        assert_eq!(again.learner().target_params(), agent.learner().target_params());
    }
}

#[test]
fn per_beta_runs_on_the_budget_or_on_env_steps() {
    let f = frame(false);
    // Over the budget (the default): β follows the progress the loop sets, whatever the steps.
    let mut agent = Agent::new(&config("rainbow", "per_beta0 = 0.4"), shape(), 0).unwrap();
    agent.set_progress(0.5);
    assert!((agent.beta() - 0.7).abs() < 1e-6, "{}", agent.beta()); // β0 is stored as f32
                                                                    // Over 100 env steps: 0.4 + 0.6 · 25/100 after 25 steps, whatever the progress says.
    let mut agent = Agent::new(&config("rainbow", "per_beta0 = 0.4\nper_beta_steps = 100"), shape(), 0).unwrap();
    agent.set_progress(0.9);
    for _ in 0..25 {
        agent.start_episode(&f, &[]).unwrap();
        agent.observe(0, 0.0, &f, &[], true, false).unwrap();
    }
    assert!((agent.beta() - 0.55).abs() < 1e-6, "{}", agent.beta());
    for _ in 0..100 {
        agent.start_episode(&f, &[]).unwrap();
        agent.observe(0, 0.0, &f, &[], true, false).unwrap();
    }
    assert_eq!(agent.beta(), 1.0);
}

/// `lr_final` decays the rate linearly after `lr_decay_start` of the budget: before it the agent
/// steps exactly as one without a decay, at the budget's end exactly as one trained at `lr_final`.
#[test]
fn the_learning_rate_decays_after_its_start_and_ends_at_lr_final() {
    let decaying = config("d3qn", "lr_final = 0.0001\nlr_decay_start = 0.5");
    let mut agent = Agent::new(&decaying, shape(), 0).unwrap();
    for (p, lr) in [(0.0, 0.001), (0.5, 0.001), (0.75, 0.00055), (1.0, 0.0001)] {
        agent.set_progress(p);
        assert!((agent.lr() - lr).abs() < 1e-9, "progress {p}: {} vs {lr}", agent.lr());
    }
    // Same seed, same contexts, progress held: the weights say which rate was used.
    let run = |cfg: &AgentConfig, progress: f64| {
        let mut agent = Agent::new(cfg, shape(), 11).unwrap();
        let mut ctx = rand_pcg::Pcg64::seed_from_u64(5);
        agent.set_progress(progress);
        for _ in 0..150 {
            let bright = ctx.random::<bool>();
            let f = frame(bright);
            let obs: Vec<f32> = f.iter().cycle().take(4 * W * H).copied().collect();
            agent.start_episode(&f, &[]).unwrap();
            let a = agent.act(&obs, &[]);
            agent.observe(a, if (a == 1) == bright { 1.0 } else { -1.0 }, &frame(!bright), &[], true, false).unwrap();
        }
        assert!(agent.state().learner_steps > 50);
        agent.learner().online_params().to_vec()
    };
    let constant = config("d3qn", "");
    let at_final = AgentConfig { lr: 0.0001, ..config("d3qn", "") };
    assert_eq!(run(&decaying, 0.4), run(&constant, 0.4), "before the decay starts: the constant rate");
    assert_eq!(run(&decaying, 1.0), run(&at_final, 1.0), "at the budget's end: lr_final");
    assert_ne!(run(&decaying, 0.75), run(&constant, 0.75), "in between: neither");
    assert_ne!(run(&decaying, 0.75), run(&at_final, 0.75), "in between: neither");
}

/// The online noise is redrawn before every learner step and at no other time, so acting
/// between two learner steps uses one fixed noise sample (learn_every = 3 here).
#[test]
fn the_agent_redraws_the_online_noise_exactly_at_each_learner_step() {
    let mut cfg = config("rainbow", "");
    cfg.learn_every = 3;
    let mut agent = Agent::new(&cfg, shape(), 4).unwrap();
    let f = frame(true);
    let obs: Vec<f32> = f.iter().cycle().take(4 * W * H).copied().collect();
    agent.start_episode(&f, &[]).unwrap();
    let (mut changes, mut steps) = (0, 0);
    for t in 0..200u64 {
        let before = agent.learner().noise().0.to_vec();
        let learner_before = agent.state().learner_steps;
        let a = agent.act(&obs, &[]);
        let done = t % 5 == 4;
        agent.observe(a, 0.1, &f, &[], done, false).unwrap();
        if done {
            agent.start_episode(&f, &[]).unwrap();
        }
        let learned = agent.state().learner_steps > learner_before;
        let changed = agent.learner().noise().0 != &before[..];
        assert_eq!(changed, learned, "env step {t}: noise changed = {changed}, learner step = {learned}");
        changes += changed as usize;
        steps += learned as usize;
    }
    assert!(steps >= 40, "learner steps ran: {steps}");
    assert_eq!(changes, steps);
}
