//! navrl's whole D3QN and Rainbow networks against PyTorch on fixed weights and inputs.
//!
//! The numbers in `tests/golden/*.safetensors` were produced by `benches/pytorch_golden.py`
//! (PyTorch 2.15, f64 arithmetic on f32-rounded weights, module `benches/navrl_torch.py`):
//! forward output, per-sample losses, every parameter gradient, μ-only output and one Adam
//! step. Tolerance: per tensor, `max |navrl − torch| ≤ 1e-4 · max |torch|`.

use std::collections::HashMap;

use navrl::nn::{Algo, Learner, LearnerConfig, QNetConfig};
use safetensors::SafeTensors;

fn read(path: &str) -> HashMap<String, (Vec<usize>, Vec<f32>)> {
    read_file(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden").join(path))
}

fn read_file(path: &std::path::Path) -> HashMap<String, (Vec<usize>, Vec<f32>)> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let st = SafeTensors::deserialize(&bytes).unwrap();
    st.tensors()
        .into_iter()
        .map(|(k, v)| {
            let data = v.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect();
            (k, (v.shape().to_vec(), data))
        })
        .collect()
}

fn close(what: &str, got: &[f32], want: &[f32]) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    let scale = want.iter().fold(0f32, |m, v| m.max(v.abs()));
    let err = got.iter().zip(want).fold(0f32, |m, (a, b)| m.max((a - b).abs()));
    assert!(err <= 1e-4 * scale + 1e-7, "{what}: max abs error {err} vs scale {scale}");
}

/// `fused`: the learner's default, where the big layers' weight gradients go straight into
/// Adam (so `last_grads` lacks them); both modes must match PyTorch's step.
fn run(algo: Algo, file: &str, fused: bool) {
    let g = read(file);
    let v = |k: &str| &g.get(k).unwrap_or_else(|| panic!("golden lacks {k}")).1;
    let c = v("config");
    let (h, w, b, a, gf) = (c[0] as usize, c[1] as usize, c[2] as usize, c[3] as usize, c[4] as usize);
    let lr_eps = v("adam_lr_eps");
    let cfg = QNetConfig::new(algo, w, h, gf, a);
    let lc = LearnerConfig { lr: lr_eps[0], adam_eps: lr_eps[1], tau: 0.0, batch: b, threads: 2, seed: 0 };
    let mut l = Learner::new(cfg, lc).unwrap();
    l.set_fused_fc1_adam(fused);
    let fc1 = l.net().fc1_weight_ranges();
    let layout = l.net().layout.clone();
    for e in &layout.entries {
        let (shape, data) = &g[&format!("param.{}", e.name)];
        assert_eq!(shape, &e.shape, "{}", e.name);
        l.online_params_mut()[e.range()].copy_from_slice(data);
    }
    l.sync_target();
    let mut noise = l.noise().0.to_vec();
    for (name, off, len) in l.net().noise_entries() {
        noise[off..off + len].copy_from_slice(v(&format!("noise.{name}")));
    }
    let tn = l.noise().1.to_vec();
    l.set_noise(&noise, &tn);
    let (obs, goals) = (v("obs").clone(), v("goals").clone());
    // μ-only acting values (Rainbow: expectation over the support of the μ-only distribution).
    let q = l.q_values(&obs, &goals, b, false).to_vec();
    let om = v("out_mean");
    let want_q: Vec<f32> = match algo {
        Algo::D3qn => om.clone(),
        Algo::Rainbow => om.chunks(51).map(|lp| lp.iter().zip(l.support()).map(|(&x, &z)| x.exp() * z).sum()).collect(),
    };
    close("q_values (μ only)", &q, &want_q);
    let actions: Vec<usize> = v("actions").iter().map(|&x| x as usize).collect();
    let losses = l.train(&obs, &goals, &actions, v("targets"), v("weights")).unwrap().to_vec();
    close("forward output", l.last_train_output(), v("out"));
    close("per-sample losses", &losses, v("losses"));
    for e in &layout.entries {
        let handed_to_adam = fc1.iter().any(|r| r.start <= e.offset && e.offset < r.end);
        if !(fused && handed_to_adam) {
            close(&format!("grad of {}", e.name), &l.last_grads()[e.range()], v(&format!("grad.{}", e.name)));
        }
        if let Some((_, after)) = g.get(&format!("adam1.{}", e.name)) {
            close(&format!("{} after one Adam step", e.name), &l.online_params()[e.range()], after);
        }
    }
    assert!(g.keys().any(|k| k.starts_with("adam1.")));
}

#[test]
fn d3qn_matches_pytorch() {
    run(Algo::D3qn, "d3qn.safetensors", false);
    run(Algo::D3qn, "d3qn.safetensors", true);
}

#[test]
fn rainbow_matches_pytorch() {
    run(Algo::Rainbow, "rainbow.safetensors", false);
    run(Algo::Rainbow, "rainbow.safetensors", true);
}

fn small_rainbow() -> Learner {
    Learner::new(QNetConfig::new(Algo::Rainbow, 36, 36, 2, 4), LearnerConfig { batch: 2, seed: 7, ..Default::default() }).unwrap()
}

/// Writes the checkpoint that `benches/pytorch_golden.py --check-navrl` loads (run with
/// `cargo test --release --test suite nn_golden:: -- --ignored`, then the script, then copy its output to
/// `tests/golden/navrl_load.safetensors`).
#[test]
#[ignore]
fn write_navrl_checkpoint_for_pytorch() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/navrl_ckpt");
    small_rainbow().save(&dir).unwrap();
}

/// PyTorch's `load_state_dict` of a navrl-written `online.safetensors` under the documented
/// module (docs/PYTORCH.md) reproduces navrl's μ-only outputs.
#[test]
fn pytorch_loading_a_navrl_checkpoint_reproduces_navrl() {
    let g = read("navrl_load.safetensors");
    let mut l = small_rainbow();
    let (obs, goals) = (&g["obs"].1, &g["goals"].1);
    let want: Vec<f32> = g["out_mean"].1.chunks(51).map(|lp| lp.iter().zip(l.support()).map(|(&x, &z)| x.exp() * z).sum()).collect();
    let q = l.q_values(obs, goals, 2, false).to_vec();
    close("q_values of PyTorch-loaded navrl weights", &q, &want);
}

/// docs/PYTORCH.md's example program, `benches/load_checkpoint.py`, run by the Python named in
/// `NAVRL_PYTHON` (one with torch and safetensors) on navrl-written run directories of both
/// algorithms: `QNet(**learner.json's net)`, a strict `load_state_dict` and its `q_values`
/// equal navrl's μ-only Q-values. Without `NAVRL_PYTHON` it says so and passes, unless
/// `NAVRL_REQUIRE_TORCH=1` (which `.ci/run` sets, with a venv it builds).
#[test]
fn pytorch_doc_example_loads_a_run_and_reproduces_navrl() {
    let Ok(python) = std::env::var("NAVRL_PYTHON") else {
        assert!(std::env::var("NAVRL_REQUIRE_TORCH").as_deref() != Ok("1"), "NAVRL_REQUIRE_TORCH=1 but NAVRL_PYTHON is not set");
        eprintln!("skipped: set NAVRL_PYTHON to a Python with torch and safetensors to run docs/PYTORCH.md's example");
        return;
    };
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/load_checkpoint.py");
    for (algo, goals) in [(Algo::Rainbow, 2), (Algo::D3qn, 0)] {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        let mut l =
            Learner::new(QNetConfig::new(algo, 36, 36, goals, 4), LearnerConfig { batch: 2, seed: 11, ..Default::default() }).unwrap();
        l.save(&run.join("checkpoints/latest/agent/learner")).unwrap();
        let out_file = dir.path().join("q.safetensors");
        let out = std::process::Command::new(&python).arg(&script).arg(&run).arg("--out").arg(&out_file).output().unwrap();
        assert!(out.status.success(), "{algo:?}: {}", String::from_utf8_lossy(&out.stderr));
        let g = read_file(&out_file);
        let (obs, goal) = (&g["obs"].1, &g["goals"].1);
        assert_eq!(g["q"].0, vec![3, 4], "{algo:?}: Q is [batch, actions]");
        let q = l.q_values(obs, goal, 3, false).to_vec();
        close(&format!("{algo:?} Q-values of docs/PYTORCH.md's example"), &q, &g["q"].1);
    }
}

/// docs/PYTORCH.md carries the example and the module verbatim, so the page cannot drift.
#[test]
fn pytorch_doc_carries_both_python_files_verbatim() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("docs/PYTORCH.md")).unwrap();
    for file in ["benches/load_checkpoint.py", "benches/navrl_torch.py"] {
        let text = std::fs::read_to_string(root.join(file)).unwrap();
        assert!(doc.contains(&format!("```python\n{text}```")), "docs/PYTORCH.md lacks an exact copy of {file}");
    }
}
