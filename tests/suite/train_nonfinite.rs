//! A NaN or infinity in the loss or the weights stops training with a clear
//! message, writes the summary, and keeps the last good checkpoint.

use navrl::config::Config;
use navrl::train;

use crate::common::train_opts;

const EXPLODING: &str = r#"
[env]
world = "obstacles"
reward = "simple"
width = 36
height = 36
renderer = "cpu"

[agent]
algo = "d3qn"
hidden = 16
batch = 8
buffer = 500
initial_random_steps = 100
learn_every = 1
lr = 1e30
threads = 1

[train]
env_steps = 3000
checkpoint_every = 1
"#;

#[test]
fn diverging_learner_stops_with_a_message_and_keeps_the_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("boom.toml");
    std::fs::write(&path, EXPLODING).unwrap();
    let cfg = Config::load(&path).unwrap();
    let run = dir.path().join("run");
    let err = train::train(&cfg, &train_opts(run.clone(), None)).unwrap_err().to_string();
    eprintln!("{err}");
    assert!(err.contains("non-finite"), "{err}");
    assert!(err.contains("training stopped"), "{err}");
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(run.join("summary.json")).unwrap()).unwrap();
    assert!(summary["stopped"].as_str().unwrap().starts_with("non-finite"), "{summary}");
    assert!(summary["env_steps"].as_u64().unwrap() < 3000, "stopped early: {summary}");
    assert!(err.contains("the last good checkpoint is"), "{err}");
    {
        // The kept checkpoint loads and holds finite weights.
        let ckpt = run.join("checkpoints/latest");
        let online = std::fs::read(ckpt.join("agent/learner/online.safetensors")).unwrap();
        let tensors = safetensors::SafeTensors::deserialize(&online).unwrap();
        for (name, t) in tensors.tensors() {
            let finite = t.data().chunks_exact(4).all(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]).is_finite());
            assert!(finite, "checkpoint tensor {name} is not finite");
        }
    }
}
