//! Evaluation of an agent: greedy acting uses the μ weights only, so the online noise a
//! Rainbow learner happens to hold changes nothing; noisy acting does depend on the noise it
//! draws itself per episode step, not on what the learner held before.

use std::path::Path;

use navrl::agent::{make_learner, ObsShape};
use navrl::config::Config;
use navrl::eval::{evaluate_agent, ActMode, EvalOptions};

use crate::common::tiny_toml;

/// The suite's tiny Rainbow with a large σ0, so that its noise changes actions.
fn tiny(world: &str) -> Config {
    let world = format!("world = \"{world}\"");
    let text = tiny_toml("rainbow", &[("world = \"obstacles\"", &world), ("threads = 1", "threads = 1\nsigma0 = 4.0")]);
    Config::parse(Path::new("tiny.toml"), &text).unwrap()
}

fn outcomes(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("trajectories.csv")).unwrap()
}

#[test]
fn greedy_evaluation_ignores_the_learners_noise_and_noisy_evaluation_draws_its_own() {
    let config = tiny("obstacles");
    let shape = ObsShape { width: 36, height: 36, stack: 4, goal_features: 0, actions: config.env.actions.len() };
    let mut learner = make_learner(&config.agent, &shape, 3).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let run = |learner: &mut navrl::nn::Learner, act: ActMode, out: &str| {
        let opts = EvalOptions {
            world: "obstacles_eval".into(),
            episodes: Some(12),
            seed: 1_000_000,
            envs: 2,
            out_dir: tmp.path().join(out),
            act,
            collision_arc_deg: None,
            layouts: Default::default(),
        };
        evaluate_agent(&config, std::slice::from_mut(learner), Path::new("none"), &opts).unwrap();
        outcomes(&tmp.path().join(out))
    };
    // Large σ (σ0 = 4): the noise moves the Q-values enough to change actions.
    learner.sample_online_noise_from(1);
    let (g1, n1) = (run(&mut learner, ActMode::Greedy, "g1"), run(&mut learner, ActMode::Noisy, "n1"));
    learner.sample_online_noise_from(2);
    let (g2, n2) = (run(&mut learner, ActMode::Greedy, "g2"), run(&mut learner, ActMode::Noisy, "n2"));
    assert_eq!(g1, g2, "greedy evaluation must not depend on the learner's online noise");
    assert_eq!(n1, n2, "noisy evaluation draws its noise from each episode's seed, not from the learner");
    assert_ne!(g1, n1, "with σ0 = 4 noisy acting differs from greedy");
}

/// An ensemble acts on its checkpoints' mean Q: two copies of one learner play exactly its
/// episodes, the order does not matter, and a D3QN beside its negation (the last layers of both
/// streams negated, so Q → −Q) has a mean Q of exactly 0, whose argmax is the first action at
/// every step. Voting, two copies of a learner outvote a third member scaled to −10 Q, whose
/// large Q differences carry the mean: the vote plays the learner's episodes, the mean its
/// negation's. Noisy acting is refused for an ensemble.
#[test]
fn an_ensemble_acts_on_the_mean_q_or_the_vote_of_its_checkpoints() {
    use navrl::eval::{evaluate_ensemble, EnsembleRule};
    use std::path::PathBuf;
    let config = Config::parse(Path::new("tiny.toml"), &tiny_toml("d3qn", &[("threads = 1", "threads = 1")])).unwrap();
    let shape = ObsShape { width: 36, height: 36, stack: 4, goal_features: 0, actions: config.env.actions.len() };
    let learner = |seed: u64| make_learner(&config.agent, &shape, seed).unwrap();
    // Q → factor · Q: Q = V + A − mean(A) is linear in both streams' last layers.
    let scaled = |seed: u64, factor: f32| {
        let mut l = learner(seed);
        let ranges: Vec<_> = l
            .net()
            .layout
            .entries
            .iter()
            .filter(|e| e.name.starts_with("value.2.") || e.name.starts_with("advantage.2."))
            .map(|e| e.range())
            .collect();
        assert_eq!(ranges.len(), 4, "weight and bias of both streams' last layers");
        for r in ranges {
            l.online_params_mut()[r].iter_mut().for_each(|w| *w *= factor);
        }
        l
    };
    let negated = |seed: u64| scaled(seed, -1.0);
    let tmp = tempfile::tempdir().unwrap();
    let opts = |out: &str, act: ActMode| EvalOptions {
        world: "obstacles_eval".into(),
        episodes: Some(12),
        seed: 1_000_000,
        envs: 2,
        out_dir: tmp.path().join(out),
        act,
        collision_arc_deg: None,
        layouts: Default::default(),
    };
    let names = |k: usize| (0..k).map(|i| PathBuf::from(format!("ckpt{i}"))).collect::<Vec<_>>();
    let play_by = |mut learners: Vec<navrl::nn::Learner>, rule: EnsembleRule, out: &str| {
        let checkpoints = names(learners.len());
        let report = evaluate_ensemble(&config, &mut learners, &checkpoints, rule, &opts(out, ActMode::Greedy)).unwrap();
        (outcomes(&tmp.path().join(out)), report)
    };
    let play = |learners: Vec<navrl::nn::Learner>, out: &str| play_by(learners, EnsembleRule::MeanQ, out);
    let (one, _) = play(vec![learner(3)], "one");
    let (twice, report) = play(vec![learner(3), learner(3)], "twice");
    assert_eq!(one, twice, "the mean of two equal Q-functions is that Q-function");
    assert_eq!(report.ensemble, ["ckpt1"]);
    let (ab, _) = play(vec![learner(3), learner(5)], "ab");
    let (ba, _) = play(vec![learner(5), learner(3)], "ba");
    assert_eq!(ab, ba, "the mean does not depend on the order");
    let (zero, _) = play(vec![learner(3), negated(3)], "zero");
    let actions: Vec<&str> = zero.lines().skip(1).filter_map(|l| l.split(',').nth(5)).filter(|a| !a.is_empty()).collect();
    assert!(actions.len() > 12, "{zero}");
    assert!(actions.iter().all(|&a| a == "0"), "Q + (−Q) = 0 everywhere: the first action on every step: {actions:?}");
    assert!(one.lines().skip(1).filter_map(|l| l.split(',').nth(5)).any(|a| !a.is_empty() && a != "0"), "one net alone acts otherwise");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(tmp.path().join("ab/eval.json")).unwrap()).unwrap();
    assert_eq!(json["ensemble"], serde_json::json!(["ckpt1"]));
    assert!(tmp.path().join("ab/trajectories.csv").metadata().unwrap().len() > 100, "the trajectories stay written");

    assert_eq!(json["ensemble_rule"], "mean-q");

    let outvoted = || vec![learner(3), learner(3), scaled(3, -10.0)];
    let (vote, report) = play_by(outvoted(), EnsembleRule::Vote, "vote");
    assert_eq!(vote, one, "two votes for the learner's action beat one for its opposite");
    assert_eq!(report.ensemble_rule.as_deref(), Some("vote"));
    let (mean, _) = play_by(outvoted(), EnsembleRule::MeanQ, "mean");
    let (alone, _) = play(vec![negated(3)], "negated");
    assert_eq!(mean, alone, "the mean (2Q − 10Q) / 3 = −8Q/3 acts as −Q");
    assert_ne!(mean, one);
    let (single, _) = play_by(vec![learner(3)], EnsembleRule::Vote, "single");
    assert_eq!(single, one, "one checkpoint acts alike under both rules");

    let mut pair = vec![learner(3), learner(5)];
    let err =
        evaluate_ensemble(&config, &mut pair, &names(2), EnsembleRule::MeanQ, &opts("noisy", ActMode::Noisy)).unwrap_err().to_string();
    assert!(err.contains("ensemble"), "{err}");
}

/// Evaluations count collisions on the whole laser ring unless told otherwise, whatever arc the
/// agent trained with; a front arc counts a subset of the ring's beams, so with the same actions
/// every episode that collides on the arc collides on the ring too, and some only on the ring.
#[test]
fn evaluation_counts_the_whole_ring_unless_given_an_arc() {
    use navrl::eval::{evaluate_random, PROTOCOL_COLLISION_ARC_DEG};
    let mut config = tiny("obstacles");
    config.env.collision_arc_deg = 180.0;
    let shape = ObsShape { width: 36, height: 36, stack: 4, goal_features: 0, actions: config.env.actions.len() };
    let mut learner = make_learner(&config.agent, &shape, 3).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let opts = |out: &str, arc: Option<f32>| EvalOptions {
        world: "obstacles_eval".into(),
        episodes: Some(40),
        seed: 1_000_000,
        envs: 2,
        out_dir: tmp.path().join(out),
        act: ActMode::Greedy,
        collision_arc_deg: arc,
        layouts: Default::default(),
    };
    let agent = evaluate_agent(&config, std::slice::from_mut(&mut learner), Path::new("none"), &opts("agent", None)).unwrap();
    assert_eq!(agent.collision_arc_deg, PROTOCOL_COLLISION_ARC_DEG);
    let own = evaluate_agent(&config, std::slice::from_mut(&mut learner), Path::new("none"), &opts("own", Some(180.0))).unwrap();
    assert_eq!(own.collision_arc_deg, 180.0);
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(tmp.path().join("own/eval.json")).unwrap()).unwrap();
    assert_eq!(json["collision_arc_deg"], 180.0);

    // The random policy draws the same actions per episode whatever the arc.
    let ring = evaluate_random(&config.env, &opts("ring", None)).unwrap();
    let front = evaluate_random(&config.env, &opts("front", Some(20.0))).unwrap();
    let collided = |r: &navrl::eval::EvalReport| r.per_start.iter().map(|s| s.collision_pct).collect::<Vec<_>>();
    assert!(
        front.collision_pct < ring.collision_pct,
        "a 20° arc should miss some collisions: {} vs {}",
        front.collision_pct,
        ring.collision_pct
    );
    for (f, r) in collided(&front).iter().zip(collided(&ring)) {
        assert!(*f <= r, "per start, the arc's collisions are a subset of the ring's: {f} > {r}");
    }
}

/// `Layouts::Training` replays the layouts a run of that seed trained on (the training loop's own
/// draw, `episodes::training_layout_seed`) under the evaluated suite's rules: every episode starts
/// at a start of one of those layouts, and at none of the suite's unseen layouts. Agents whose
/// training world is fixed, or draws another distribution, or whose run met fewer layouts than
/// the suite has, are refused.
#[test]
fn training_layouts_replay_the_runs_own_layouts() {
    use navrl::eval::Layouts;
    use navrl::sim::World;
    let config = tiny("procedural_obstacles");
    let shape = ObsShape { width: 36, height: 36, stack: 4, goal_features: 0, actions: config.env.actions.len() };
    let mut learner = make_learner(&config.agent, &shape, 3).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let opts = |out: &str, layouts: Layouts| EvalOptions {
        world: "procedural_obstacles_test".into(),
        episodes: Some(24),
        seed: 1_000_000,
        envs: 2,
        out_dir: tmp.path().join(out),
        act: ActMode::Greedy,
        collision_arc_deg: None,
        layouts,
    };
    // procedural_obstacles draws a layout per episode; the suite has 100.
    let training = |run_episodes| Layouts::Training { run_seed: 5, run_episodes };
    let err = evaluate_agent(&config, std::slice::from_mut(&mut learner), Path::new("none"), &opts("short", training(99)))
        .unwrap_err()
        .to_string();
    assert!(err.contains("the run trained on 99 layouts (99 episodes, a new layout every 1), fewer than the 100"), "{err}");
    let seen = evaluate_agent(&config, std::slice::from_mut(&mut learner), Path::new("none"), &opts("seen", training(100))).unwrap();
    assert_eq!(seen.layouts.as_deref(), Some("training"));
    let suite = evaluate_agent(&config, std::slice::from_mut(&mut learner), Path::new("none"), &opts("suite", Layouts::Suite)).unwrap();
    assert_eq!(suite.layouts.as_deref(), Some("suite"));

    let world = World::load("procedural_obstacles_test").unwrap();
    let spec = world.procedural.as_ref().unwrap().spec.clone();
    let starts_of = |seeds: Vec<u64>| -> Vec<[f32; 2]> {
        seeds.into_iter().flat_map(|s| spec.layout(s).unwrap().starts.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>()).collect()
    };
    let trained = starts_of((0..spec.layouts).map(|i| navrl::episodes::training_layout_seed(5, i)).collect());
    let unseen = starts_of((0..spec.layouts).map(|i| spec.eval_layout_seed(i)).collect());
    let first_poses = |dir: &str| -> Vec<[f32; 2]> {
        outcomes(&tmp.path().join(dir))
            .lines()
            .skip(1)
            .filter(|l| l.split(',').nth(1) == Some("0"))
            .map(|l| {
                let f: Vec<f32> = l.split(',').skip(2).take(2).map(|v| v.parse().unwrap()).collect();
                [f[0], f[1]]
            })
            .collect()
    };
    let near = |p: [f32; 2], list: &[[f32; 2]]| list.iter().any(|q| (p[0] - q[0]).hypot(p[1] - q[1]) < 1e-3);
    let (seen_starts, suite_starts) = (first_poses("seen"), first_poses("suite"));
    assert_eq!((seen_starts.len(), suite_starts.len()), (24, 24));
    for p in &seen_starts {
        assert!(
            near(*p, &trained) && !near(*p, &unseen),
            "{p:?}: a training layout's start ({}), not the suite's ({})",
            near(*p, &trained),
            near(*p, &unseen)
        );
    }
    for p in &suite_starts {
        assert!(near(*p, &unseen) && !near(*p, &trained), "{p:?}: a suite layout's start");
    }

    // A fixed training room has no layouts to replay; another distribution draws other rooms.
    let fixed = tiny("obstacles");
    let err = evaluate_agent(&fixed, std::slice::from_mut(&mut learner), Path::new("none"), &opts("fixed", training(100))).unwrap_err();
    assert!(err.to_string().contains("not drawn like"), "{err}");
    let nav = tiny("procedural_navigation");
    let err = evaluate_agent(&nav, std::slice::from_mut(&mut learner), Path::new("none"), &opts("nav", training(100))).unwrap_err();
    assert!(err.to_string().contains("not drawn like"), "{err}");
    // A fixed suite has one layout.
    let fixed_suite = EvalOptions { world: "obstacles_eval".into(), ..opts("fixed_suite", training(100)) };
    let err = evaluate_agent(&config, std::slice::from_mut(&mut learner), Path::new("none"), &fixed_suite).unwrap_err();
    assert!(err.to_string().contains("world obstacles_eval is not procedural"), "{err}");
}

/// The oracle plays a procedural suite with each layout's own map (built per env as the layout
/// changes): on unseen navigation rooms it reaches the goals without collisions, which it could
/// not do driving by another room's map.
#[test]
fn the_oracle_plays_each_procedural_layout_with_its_own_map() {
    use navrl::eval::evaluate_oracle;
    let config = Config::find("negative_rainbow").unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let opts = EvalOptions {
        world: "procedural_navigation_test".into(),
        episodes: Some(16),
        seed: 1_000_000,
        envs: 2,
        out_dir: tmp.path().join("oracle"),
        act: ActMode::Greedy,
        collision_arc_deg: None,
        layouts: Default::default(),
    };
    let r = evaluate_oracle(&config.env, &opts).unwrap();
    assert_eq!((r.episodes, r.layouts.as_deref()), (16, Some("suite")));
    assert_eq!(r.collision_pct, 0.0, "{}", r.one_line());
    assert!(r.goal_pct >= 80.0, "{}", r.one_line());
}
