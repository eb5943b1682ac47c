//! `navrl export --onnx`: the model's structure (decoded with the same protobuf schema) and, with
//! onnxruntime, its outputs against navrl's own on the same inputs.
//!
//! The onnxruntime comparison runs `benches/onnx_check.py` with the Python named in
//! `NAVRL_PYTHON`; without onnxruntime there it says so and passes, unless
//! `NAVRL_REQUIRE_ONNX=1` (which `.ci/run` sets, with a venv it builds).

use std::path::Path;

use navrl::export::proto::ModelProto;
use navrl::nn::{Algo, Learner, LearnerConfig, QNetConfig};
use prost::Message;

use crate::common::{navrl, navrl_ok, tiny_toml};

/// A learner of `algo` saved as a checkpoint's learner directory under `dir` (`run/…/learner`).
fn saved_learner(dir: &Path, algo: Algo, goals: usize) -> Learner {
    saved_learner_sized(dir, algo, goals, 36, 36)
}

fn saved_learner_sized(dir: &Path, algo: Algo, goals: usize, width: usize, height: usize) -> Learner {
    let l =
        Learner::new(QNetConfig::new(algo, width, height, goals, 10), LearnerConfig { batch: 2, seed: 11, ..Default::default() }).unwrap();
    l.save(&dir.join("run/checkpoints/latest/agent/learner")).unwrap();
    l
}

fn export(dir: &Path) -> ModelProto {
    let onnx = dir.join("policy.onnx");
    let learner = dir.join("run/checkpoints/latest/agent/learner");
    let target = if learner.is_dir() && !dir.join("run/checkpoints/latest/loop.json").exists() { learner } else { dir.join("run") };
    navrl_ok(dir, &["export".as_ref(), "--checkpoint".as_ref(), target.as_os_str(), "--onnx".as_ref(), onnx.as_os_str()]);
    ModelProto::decode(std::fs::read(&onnx).unwrap().as_slice()).unwrap()
}

/// Trains the suite's tiny D3QN for two episodes in `dir/run`, with `env_keys` added to its
/// `[env]`, and exports it.
fn train_and_export(dir: &Path, env_keys: &str) -> ModelProto {
    let cfg = dir.join("tiny.toml");
    let env = format!("renderer = \"cpu\"\n{env_keys}");
    std::fs::write(&cfg, tiny_toml("d3qn", &[("renderer = \"cpu\"", &env), ("env_steps = 240", "episodes = 2")])).unwrap();
    let run = dir.join("run");
    navrl_ok(dir, &["train".as_ref(), "--quiet".as_ref(), "--config".as_ref(), cfg.as_os_str(), "--out".as_ref(), run.as_os_str()]);
    export(dir)
}

fn metadata(m: &ModelProto) -> std::collections::HashMap<&str, &str> {
    m.metadata_props.iter().map(|e| (e.key.as_str(), e.value.as_str())).collect()
}

fn dims(v: &navrl::export::proto::ValueInfoProto) -> Vec<Option<i64>> {
    v.r#type.as_ref().unwrap().tensor_type.as_ref().unwrap().shape.as_ref().unwrap().dim.iter().map(|d| d.dim_value).collect()
}

#[test]
fn the_graph_has_the_networks_inputs_outputs_and_mean_weights() {
    for (algo, goals) in [(Algo::D3qn, 0), (Algo::Rainbow, 2)] {
        let dir = tempfile::tempdir().unwrap();
        let learner = saved_learner(dir.path(), algo, goals);
        let m = export(dir.path());
        assert_eq!((m.ir_version, m.opset_import[0].version), (7, 13));
        let g = m.graph.unwrap();
        let inputs: Vec<&str> = g.input.iter().map(|i| i.name.as_str()).collect();
        let outputs: Vec<&str> = g.output.iter().map(|o| o.name.as_str()).collect();
        assert_eq!(dims(&g.input[0]), vec![None, Some(4), Some(36), Some(36)], "{algo:?}: depth [batch, stack, H, W]");
        assert_eq!(dims(&g.output[0]), vec![None, Some(10)]);
        let ops: Vec<&str> = g.node.iter().map(|n| n.op_type.as_str()).collect();
        assert_eq!(&ops[..7], ["Conv", "Relu", "Conv", "Relu", "Conv", "Relu", "Flatten"]);
        match algo {
            Algo::D3qn => {
                assert_eq!((inputs, outputs), (vec!["depth"], vec!["q_values"]));
                assert!(!ops.contains(&"Softmax"));
            }
            Algo::Rainbow => {
                assert_eq!((inputs, outputs), (vec!["depth", "goal"], vec!["q_values", "distribution"]));
                assert_eq!(dims(&g.output[1]), vec![None, Some(10), Some(51)]);
                assert!(ops.contains(&"Concat") && ops.contains(&"Softmax"));
                let z = g.initializer.iter().find(|t| t.name == "support").unwrap();
                let z: Vec<f32> = z.raw_data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
                assert_eq!(z.as_slice(), learner.support(), "the learner's own support");
            }
        }
        // Every weight is the checkpoint's tensor of that name: μ only for Rainbow's noisy layers.
        let layout = &learner.net().layout;
        for t in g.initializer.iter().filter(|t| t.name.contains('.')) {
            let e =
                layout.entries.iter().find(|e| e.name == t.name).unwrap_or_else(|| panic!("{algo:?}: {} is not a layer tensor", t.name));
            assert!(!t.name.contains("sigma"), "{}: noise is off", t.name);
            let values: Vec<f32> = t.raw_data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
            assert_eq!(values.as_slice(), &learner.online_params()[e.range()], "{}", t.name);
        }
        let weights = g.initializer.iter().filter(|t| t.name.contains('.')).count();
        assert_eq!(weights, 14, "{algo:?}: 3 convs and 4 dense layers, weight and bias each");
    }
}

#[test]
fn a_trained_run_exports_what_a_robot_needs_to_feed_it() {
    let dir = tempfile::tempdir().unwrap();
    let m = train_and_export(dir.path(), "no_return_far = true\ndepth_far_m = 4.0");
    let meta = metadata(&m);
    assert_eq!(meta["navrl.algo"], "d3qn");
    assert_eq!(meta["navrl.frame_stack"], "4");
    assert_eq!(meta["navrl.depth_far_m"], "4");
    assert_eq!(meta["navrl.no_return"], "1.0");
    assert!(meta["navrl.actions"].starts_with("[[0.2, 0.5235988]"), "{}", meta["navrl.actions"]);
    // A missing checkpoint is an error naming it, not a panic.
    let out = navrl(dir.path(), &["export", "--checkpoint", "/nonexistent/run", "--onnx", "x.onnx"]);
    assert_eq!(out.status.code(), Some(2), "{}", crate::common::stderr(&out));
    assert!(!meta.contains_key("navrl.range_sectors"), "no sectors, no sector metadata");
}

/// A run with range sectors: the `goal` input carries them (here alone: an obstacle agent) and
/// the metadata says how to compute them.
#[test]
fn range_sectors_export_as_the_goal_input_with_their_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let m = train_and_export(dir.path(), "range_sectors = 12\nrange_sectors_far_m = 1.5");
    let meta = metadata(&m);
    assert_eq!((meta["navrl.range_sectors"], meta["navrl.range_sectors_far_m"]), ("12", "1.5"));
    let graph = m.graph.unwrap();
    let goal = graph.input.iter().find(|i| i.name == "goal").expect("a goal input carrying the sectors");
    assert_eq!(dims(goal), vec![None, Some(12)]);
    assert!(goal.doc_string.contains("12 laser range sectors"), "{}", goal.doc_string);
}

fn python_with_onnxruntime() -> Option<String> {
    let required = std::env::var("NAVRL_REQUIRE_ONNX").as_deref() == Ok("1");
    let python = std::env::var("NAVRL_PYTHON").ok();
    let ok = python.as_ref().is_some_and(|p| {
        std::process::Command::new(p).args(["-c", "import onnxruntime, safetensors, numpy"]).status().is_ok_and(|s| s.success())
    });
    if !ok {
        assert!(!required, "NAVRL_REQUIRE_ONNX=1 but NAVRL_PYTHON ({python:?}) cannot import onnxruntime, safetensors and numpy");
        eprintln!("skipped: set NAVRL_PYTHON to a Python with onnxruntime, safetensors and numpy to compare the ONNX model's outputs");
        return None;
    }
    python
}

#[test]
fn onnxruntime_computes_navrls_outputs() {
    let Some(python) = python_with_onnxruntime() else { return };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/onnx_check.py");
    // Both of the paper's image sizes, and a small one for every algorithm and input set.
    let cases = [(Algo::D3qn, 0, 36, 36), (Algo::Rainbow, 0, 36, 36), (Algo::D3qn, 2, 80, 64), (Algo::Rainbow, 2, 160, 128)];
    for (algo, goals, w, h) in cases {
        let dir = tempfile::tempdir().unwrap();
        let mut learner = saved_learner_sized(dir.path(), algo, goals, w, h);
        export(dir.path());
        let b = 3;
        // Depth-like inputs in [0, 1] and goal features in (-1, 1], from a fixed generator.
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let depth: Vec<f32> = (0..b * 4 * h * w).map(|_| next()).collect();
        let goal: Vec<f32> = (0..b * goals).map(|_| 2.0 * next() - 1.0).collect();
        let q = learner.q_values(&depth, &goal, b, false).to_vec();
        let mut tensors = vec![("depth", vec![b, 4, h, w], depth.clone()), ("q", vec![b, 10], q)];
        if goals > 0 {
            tensors.push(("goal", vec![b, goals], goal.clone()));
        }
        if algo == Algo::Rainbow {
            let p: Vec<f32> = learner.last_q_output(b).iter().map(|l| l.exp()).collect();
            tensors.push(("distribution", vec![b, 10, 51], p));
        }
        let bytes: Vec<(String, Vec<u8>, Vec<usize>)> =
            tensors.into_iter().map(|(n, s, v)| (n.to_string(), v.iter().flat_map(|x| x.to_le_bytes()).collect(), s)).collect();
        let views: Vec<(String, safetensors::tensor::TensorView)> = bytes
            .iter()
            .map(|(n, d, s)| (n.clone(), safetensors::tensor::TensorView::new(safetensors::Dtype::F32, s.clone(), d).unwrap()))
            .collect();
        let io = dir.path().join("io.safetensors");
        std::fs::write(&io, safetensors::serialize(views, None).unwrap()).unwrap();
        let out = std::process::Command::new(&python).arg(&script).arg(dir.path().join("policy.onnx")).arg(&io).output().unwrap();
        assert!(
            out.status.success(),
            "{algo:?} {w}x{h}, {goals} goal features: {}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        eprintln!("{algo:?} {w}x{h}, {goals} goal features:\n{}", String::from_utf8_lossy(&out.stdout));
    }
}
