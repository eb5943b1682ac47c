//! A NaN or infinity in the loss or the weights stops training with a clear
//! message, writes the summary, and keeps the last good checkpoint.

use navrl::train;

use crate::common::{summary, tiny_toml, train_opts, write_config};

#[test]
fn diverging_learner_stops_with_a_message_and_keeps_the_checkpoint() {
    let dir = tempfile::tempdir().unwrap();
    // The suite's tiny D3QN with a learning rate that blows up, learning every step from step 100.
    let exploding = tiny_toml(
        "d3qn",
        &[
            ("initial_random_steps = 40", "initial_random_steps = 100"),
            ("learn_every = 2", "learn_every = 1\nlr = 1e30"),
            ("env_steps = 240", "env_steps = 3000"),
            ("checkpoint_every = 0", "checkpoint_every = 1"),
        ],
    );
    let cfg = write_config(dir.path(), "boom.toml", &exploding);
    let run = dir.path().join("run");
    let err = train::train(&cfg, &train_opts(run.clone(), None)).unwrap_err().to_string();
    eprintln!("{err}");
    assert!(err.contains("non-finite"), "{err}");
    assert!(err.contains("training stopped"), "{err}");
    let summary = summary(&run);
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
