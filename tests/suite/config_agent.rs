//! Agent config files: defaults, validation errors naming file, line and field,
//! the shipped configs, and the resolved copy written into run directories.

use std::path::Path;

use navrl::agent::schedule::LinearLrDecay;
use navrl::config::{AlgoKind, Config, PriorityKind};

const BASE: &str = r#"
[env]
world = "obstacles"
reward = "simple"

[agent]
algo = "rainbow"

[train]
episodes = 10
"#;

fn parse(text: &str) -> navrl::Result<Config> {
    Config::parse(Path::new("cfg/x.toml"), text)
}

/// The message for `text` with `line` (1-based) replaced, and the line it names.
fn error_with(key_line: &str) -> String {
    let text = BASE.replace("algo = \"rainbow\"", &format!("algo = \"rainbow\"\n{key_line}"));
    parse(&text).expect_err(key_line).to_string()
}

#[test]
fn defaults_are_the_papers() {
    let cfg = parse(BASE).unwrap();
    assert_eq!(cfg.name, "x");
    let a = &cfg.agent;
    assert_eq!(a.algo, AlgoKind::Rainbow);
    assert_eq!((a.gamma, a.lr, a.batch, a.buffer, a.hidden), (0.99, 0.00025, 32, 100_000, 512));
    assert_eq!((a.n_step, a.tau, a.atoms, a.sigma0), (3, 0.001, 51, 0.5));
    assert_eq!((a.per_alpha, a.per_beta0, a.learn_every, a.initial_random_steps), (0.6, 0.4, 4, 20_000));
    assert_eq!((a.v_min, a.v_max), (-10.0, 10.0));
    assert_eq!(a.priority, PriorityKind::Kl);
    let d = parse(&BASE.replace("rainbow", "d3qn")).unwrap();
    assert_eq!(d.agent.n_step, 1, "D3QN defaults to 1-step returns");
    assert_eq!(d.agent.epsilon_min, 0.01);
    assert_eq!(cfg.train.seed, 0);
    assert!(cfg.train.checkpoint_replay);
}

#[test]
fn unknown_key_names_file_line_and_key() {
    let msg = error_with("gamam = 0.9");
    assert!(msg.starts_with("cfg/x.toml:8:"), "{msg}");
    assert!(msg.contains("gamam"), "{msg}");
    let text = BASE.replace("episodes = 10", "episodes = 10\nepsiodes = 3");
    let msg = parse(&text).unwrap_err().to_string();
    assert!(msg.starts_with("cfg/x.toml:11:") && msg.contains("epsiodes"), "{msg}");
    let msg = parse(&format!("{BASE}\n[trian]\n")).unwrap_err().to_string();
    assert!(msg.contains("trian"), "{msg}");
}

#[test]
fn gamma_outside_unit_interval() {
    for g in ["0.0", "1.5", "-0.1"] {
        let msg = error_with(&format!("gamma = {g}"));
        assert!(msg.starts_with("cfg/x.toml:8: field `agent.gamma`"), "{msg}");
    }
    assert!(parse(&BASE.replace("algo = \"rainbow\"", "algo = \"rainbow\"\ngamma = 1.0")).is_ok());
}

#[test]
fn tau_outside_unit_interval() {
    for t in ["0.0", "1.01"] {
        let msg = error_with(&format!("tau = {t}"));
        assert!(msg.starts_with("cfg/x.toml:8: field `agent.tau`"), "{msg}");
    }
}

#[test]
fn support_must_be_increasing() {
    let text = BASE.replace("algo = \"rainbow\"", "algo = \"rainbow\"\nv_min = 5.0\nv_max = 5.0");
    let msg = parse(&text).unwrap_err().to_string();
    assert!(msg.starts_with("cfg/x.toml:8: field `agent.v_min`"), "{msg}");
}

#[test]
fn too_few_atoms() {
    let msg = error_with("atoms = 1");
    assert!(msg.starts_with("cfg/x.toml:8: field `agent.atoms`"), "{msg}");
}

#[test]
fn n_step_zero() {
    let msg = error_with("n_step = 0");
    assert!(msg.starts_with("cfg/x.toml:8: field `agent.n_step`"), "{msg}");
}

#[test]
fn batch_larger_than_buffer() {
    let text = BASE.replace("algo = \"rainbow\"", "algo = \"rainbow\"\nbuffer = 16\nbatch = 32");
    let msg = parse(&text).unwrap_err().to_string();
    assert!(msg.starts_with("cfg/x.toml:9: field `agent.batch`"), "{msg}");
    assert!(msg.contains("32") && msg.contains("16"), "{msg}");
}

#[test]
fn wrong_type_and_missing_algo_and_budget() {
    let msg = error_with("batch = \"big\"");
    assert!(msg.starts_with("cfg/x.toml:8:"), "{msg}");
    let msg = parse(&BASE.replace("algo = \"rainbow\"", "")).unwrap_err().to_string();
    assert!(msg.contains("agent.algo"), "{msg}");
    let msg = parse(&BASE.replace("algo = \"rainbow\"", "algo = \"dqn\"")).unwrap_err().to_string();
    assert!(msg.starts_with("cfg/x.toml:7:") && msg.contains("dqn"), "{msg}");
    let msg = parse(&BASE.replace("episodes = 10", "seed = 3")).unwrap_err().to_string();
    assert!(msg.contains("train.episodes") && msg.contains("budget"), "{msg}");
}

#[test]
fn resolved_copy_parses_back_to_the_same_config() {
    let text = BASE.replace("algo = \"rainbow\"", "algo = \"rainbow\"\nbuffer = 5000\ntau = 0.01");
    let cfg = parse(&text).unwrap();
    let copy = cfg.to_toml().unwrap();
    assert!(copy.contains("initial_random_steps = 20000"), "every default written out:\n{copy}");
    let again = Config::parse(Path::new("run/config.toml"), &copy).unwrap();
    assert_eq!(again.name, "x", "the name survives the copy");
    assert_eq!(again.agent, cfg.agent);
    assert_eq!(again.train, cfg.train);
    assert_eq!(again.env, cfg.env, "every env default written out and read back");
}

#[test]
fn a_key_the_algorithm_never_reads_is_refused_and_left_out_of_the_copy() {
    let msg = error_with("epsilon_min = 0.05");
    assert!(msg.starts_with("cfg/x.toml:8: field `agent.epsilon_min`"), "{msg}");
    assert!(msg.contains("noisy layers") && msg.contains("remove the key"), "{msg}");
    let d3qn = |line: &str| BASE.replace("algo = \"rainbow\"", &format!("algo = \"d3qn\"\n{line}"));
    for line in ["sigma0 = 1.0", "v_min = -40.0", "v_max = 40.0", "atoms = 21", "priority = \"ce\""] {
        let msg = parse(&d3qn(line)).expect_err(line).to_string();
        let key = line.split(' ').next().unwrap();
        assert!(msg.starts_with(&format!("cfg/x.toml:8: field `agent.{key}`")) && msg.contains("Rainbow's"), "{line}: {msg}");
    }
    // The other algorithm's keys at their defaults are what run copies written before navrl left
    // them out hold: they change nothing and still parse.
    let old_rainbow =
        BASE.replace("algo = \"rainbow\"", "algo = \"rainbow\"\nepsilon_start = 1.0\nepsilon_min = 0.01\nepsilon_decay_fraction = 0.6");
    assert_eq!(parse(&old_rainbow).unwrap().agent, parse(BASE).unwrap().agent);
    let old_d3qn = d3qn("v_min = -10.0\nv_max = 10.0\natoms = 51\nsigma0 = 0.5\npriority = \"kl\"");
    assert_eq!(parse(&old_d3qn).unwrap().agent, parse(&d3qn("")).unwrap().agent);
    // A run's copy shows only what its algorithm reads.
    let rainbow_copy = parse(BASE).unwrap().to_toml().unwrap();
    assert!(rainbow_copy.contains("sigma0 = 0.5") && !rainbow_copy.contains("epsilon"), "{rainbow_copy}");
    let d3qn_copy = parse(&d3qn("")).unwrap().to_toml().unwrap();
    assert!(d3qn_copy.contains("epsilon_min = 0.01"), "{d3qn_copy}");
    for key in ["v_min", "v_max", "atoms", "sigma0", "priority"] {
        assert!(!d3qn_copy.contains(&format!("\n{key} = ")), "{key} in\n{d3qn_copy}");
    }
}

#[test]
fn target_noise_is_rainbows_optional_switch() {
    let cfg = parse(BASE).unwrap();
    assert_eq!(cfg.agent.target_noise, None);
    assert!(!cfg.to_toml().unwrap().contains("target_noise"), "absent stays absent in the run's copy");
    let off = parse(&BASE.replace("algo = \"rainbow\"", "algo = \"rainbow\"\ntarget_noise = false")).unwrap();
    assert_eq!(off.agent.target_noise, Some(false));
    assert_eq!(Config::parse(Path::new("run/config.toml"), &off.to_toml().unwrap()).unwrap().agent.target_noise, Some(false));
    let msg = parse(&BASE.replace("algo = \"rainbow\"", "algo = \"d3qn\"\ntarget_noise = false")).unwrap_err().to_string();
    assert!(msg.starts_with("cfg/x.toml:8: field `agent.target_noise`") && msg.contains("Rainbow's"), "{msg}");
}

#[test]
fn the_source_is_recorded_and_survives_the_copy() {
    let cfg = parse(BASE).unwrap();
    assert!(cfg.source.starts_with("path:/") && cfg.source.ends_with("/cfg/x.toml"), "{}", cfg.source);
    let copy = cfg.to_toml().unwrap();
    assert!(copy.contains(&format!("source = \"{}\"", cfg.source)), "{copy}");
    let again = Config::parse(Path::new("run/config.toml"), &copy).unwrap();
    assert_eq!(again.source, cfg.source, "a run's copy keeps where its original was found");
    assert!(!cfg.to_toml_template().unwrap().contains("source"), "a template has no source record");
    let msg = parse(&format!("source = \"\"\n{BASE}")).unwrap_err().to_string();
    assert!(msg.starts_with("cfg/x.toml:1: field `source`"), "{msg}");
    // Found by name (here from the source tree's configs/): the source is where, whatever the file says.
    let quick = Config::find("quick").unwrap();
    assert_eq!(quick.name, "quick");
    assert_eq!(quick.path, Path::new("configs/quick.toml"));
    assert_eq!(quick.source, format!("path:{}", Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/quick.toml").display()));
    assert_eq!(Config::find("quick.toml").unwrap().path, quick.path);
}

#[test]
fn grad_clip_norm_is_optional_and_positive() {
    let cfg = parse(BASE).unwrap();
    assert_eq!(cfg.agent.grad_clip_norm, None, "no clipping unless asked");
    assert!(!cfg.to_toml().unwrap().contains("grad_clip_norm"), "absent stays absent in the run's copy");
    for c in ["0.0", "-1.0", "inf", "nan"] {
        let msg = error_with(&format!("grad_clip_norm = {c}"));
        assert!(msg.starts_with("cfg/x.toml:8: field `agent.grad_clip_norm`"), "{c}: {msg}");
    }
    let text = BASE.replace("algo = \"rainbow\"", "algo = \"rainbow\"\ngrad_clip_norm = 10.0");
    let cfg = parse(&text).unwrap();
    assert_eq!(cfg.agent.grad_clip_norm, Some(10.0));
    let again = Config::parse(Path::new("run/config.toml"), &cfg.to_toml().unwrap()).unwrap();
    assert_eq!(again.agent.grad_clip_norm, Some(10.0));
}

#[test]
fn lr_decay_is_optional_bounded_and_needs_its_final_rate() {
    let cfg = parse(BASE).unwrap();
    assert_eq!((cfg.agent.lr_final, cfg.agent.lr_decay_start), (None, None), "a constant rate unless asked");
    assert!(LinearLrDecay::of(&cfg.agent).is_none());
    assert!(!cfg.to_toml().unwrap().contains("lr_"), "absent stays absent in the run's copy");
    for v in ["0.0", "-1e-4", "0.001", "inf", "nan"] {
        let msg = error_with(&format!("lr_final = {v}"));
        assert!(msg.starts_with("cfg/x.toml:8: field `agent.lr_final`") && msg.contains("(0, lr = 0.00025]"), "{v}: {msg}");
    }
    let msg = error_with("lr_decay_start = 0.5");
    assert!(msg.starts_with("cfg/x.toml:8: field `agent.lr_decay_start`") && msg.contains("needs `lr_final`"), "{msg}");
    for v in ["1.0", "-0.1", "nan"] {
        let msg = error_with(&format!("lr_final = 2.5e-5\nlr_decay_start = {v}"));
        assert!(msg.starts_with("cfg/x.toml:9: field `agent.lr_decay_start`") && msg.contains("[0, 1)"), "{v}: {msg}");
    }
    let text = BASE.replace("algo = \"rainbow\"", "algo = \"rainbow\"\nlr_final = 2.5e-5\nlr_decay_start = 0.6");
    let cfg = parse(&text).unwrap();
    let decay = LinearLrDecay::of(&cfg.agent).unwrap();
    assert_eq!((decay.start, decay.end, decay.from), (0.00025f32 as f64, 2.5e-5f32 as f64, 0.6f32 as f64));
    let again = Config::parse(Path::new("run/config.toml"), &cfg.to_toml().unwrap()).unwrap();
    assert_eq!(again.agent, cfg.agent, "round trip");
    // Without a start the decay spans the whole budget.
    let text = BASE.replace("algo = \"rainbow\"", "algo = \"rainbow\"\nlr_final = 2.5e-5");
    assert_eq!(LinearLrDecay::of(&parse(&text).unwrap().agent).unwrap().from, 0.0);
}

#[test]
fn diagnostics_every_defaults_to_100_and_must_be_positive() {
    assert_eq!(parse(BASE).unwrap().train.diagnostics_every, 100);
    let text = BASE.replace("episodes = 10", "episodes = 10\ndiagnostics_every = 0");
    let msg = parse(&text).unwrap_err().to_string();
    assert!(msg.starts_with("cfg/x.toml:11: field `train.diagnostics_every`"), "{msg}");
    let text = BASE.replace("episodes = 10", "episodes = 10\ndiagnostics_every = 7");
    assert_eq!(parse(&text).unwrap().train.diagnostics_every, 7);
}
