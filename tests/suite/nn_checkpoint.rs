//! Learner checkpoints: bit-exact resume, PyTorch names, and clear rejection of bad files.

use navrl::nn::checkpoint::{load_weights, read_safetensors, write_safetensors, Expected, Named};
use navrl::nn::{Algo, Learner, LearnerConfig, QNetConfig};
use navrl::tensor::gradcheck::lcg_vec;
use safetensors::tensor::{Dtype, TensorView};

fn cfg(algo: Algo) -> QNetConfig {
    QNetConfig { hidden: 16, atoms: 7, ..QNetConfig::new(algo, 40, 36, 2, 3) }
}

fn learner(algo: Algo) -> Learner {
    Learner::new(cfg(algo), LearnerConfig { batch: 4, seed: 9, ..Default::default() }).unwrap()
}

fn step(l: &mut Learner, s: usize) -> Vec<u32> {
    let obs: Vec<f32> = lcg_vec(4 * l.net().obs_len(), s as u64, 1.0).iter().map(|v| v.abs() as f32).collect();
    let goals: Vec<f32> = lcg_vec(8, s as u64 + 100, 1.0).iter().map(|&v| v as f32).collect();
    l.reset_noise();
    let boot = l.bootstrap(&obs, &goals, 4).to_vec();
    let targets: Vec<f32> = if l.support().is_empty() { boot.iter().map(|b| b + 1.0).collect() } else { boot };
    let actions = [s % 3, (s + 1) % 3, 2, 0];
    l.train(&obs, &goals, &actions, &targets, &[1.0, 0.5, 0.25, 1.0]).unwrap().iter().map(|v| v.to_bits()).collect()
}

fn bits(l: &Learner) -> Vec<u32> {
    l.online_params().iter().chain(l.target_params()).map(|v| v.to_bits()).collect()
}

#[test]
fn resume_is_bit_exact_and_save_load_save_is_identical() {
    for algo in [Algo::D3qn, Algo::Rainbow] {
        let dir = tempfile::tempdir().unwrap();
        let mut straight = learner(algo);
        let mut ls = Vec::new();
        for s in 0..4 {
            ls.push(step(&mut straight, s));
        }
        let mut first = learner(algo);
        let mut lr = Vec::new();
        for s in 0..2 {
            lr.push(step(&mut first, s));
        }
        first.save(dir.path()).unwrap();
        let mut resumed = Learner::new(cfg(algo), LearnerConfig { batch: 4, seed: 12345, ..Default::default() }).unwrap();
        resumed.load(dir.path()).unwrap();
        assert_eq!(resumed.step_count(), 2);
        let again = tempfile::tempdir().unwrap();
        resumed.save(again.path()).unwrap();
        for f in ["online.safetensors", "target.safetensors", "optimizer.safetensors", "learner.json"] {
            assert_eq!(std::fs::read(dir.path().join(f)).unwrap(), std::fs::read(again.path().join(f)).unwrap(), "{f}");
        }
        for s in 2..4 {
            lr.push(step(&mut resumed, s));
        }
        assert_eq!(ls, lr, "{algo:?}: losses differ after resume");
        assert!(bits(&straight) == bits(&resumed), "{algo:?}: weights differ after resume");
    }
}

#[test]
fn weights_use_pytorch_names() {
    let dir = tempfile::tempdir().unwrap();
    learner(Algo::Rainbow).save(dir.path()).unwrap();
    let bytes = std::fs::read(dir.path().join("online.safetensors")).unwrap();
    let st = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let mut names = st.names();
    names.sort();
    assert!(names.contains(&"conv1.weight") && names.contains(&"value.0.weight_mu") && names.contains(&"advantage.2.bias_sigma"));
    assert_eq!(st.tensor("conv1.weight").unwrap().shape(), &[32, 4, 8, 8]);
    assert_eq!(st.tensor("value.0.weight_sigma").unwrap().shape(), &[16, 66]);
}

#[test]
fn loading_rejects_wrong_names_shapes_dtypes_and_configs() {
    let l = learner(Algo::D3qn);
    let layout = l.net().layout.clone();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("w.safetensors");
    let params = l.online_params().to_vec();
    let named = |rename: Option<(&str, &str)>, reshape: Option<&str>| -> Vec<Named> {
        layout
            .entries
            .iter()
            .map(|e| {
                let mut name = e.name.clone();
                if let Some((from, to)) = rename {
                    if name == from {
                        name = to.into();
                    }
                }
                let shape = if reshape == Some(e.name.as_str()) { vec![e.len()] } else { e.shape.clone() };
                Named { name, shape, data: &params[e.range()] }
            })
            .collect()
    };
    let mut out = vec![0f32; layout.total];
    write_safetensors(&p, &named(Some(("conv2.bias", "conv2.b")), None)).unwrap();
    let e = load_weights(&p, &layout, &mut out).unwrap_err().to_string();
    assert!(e.contains("unexpected tensor(s) conv2.b") && e.contains("w.safetensors"), "{e}");
    write_safetensors(&p, &named(None, Some("value.0.weight"))).unwrap();
    let e = load_weights(&p, &layout, &mut out).unwrap_err().to_string();
    assert!(e.contains("`value.0.weight` has shape [1056], expected [16, 66]"), "{e}");
    let mut short = named(None, None);
    short.pop();
    write_safetensors(&p, &short).unwrap();
    let e = load_weights(&p, &layout, &mut out).unwrap_err().to_string();
    assert!(e.contains("missing tensor `advantage.2.bias`"), "{e}");
    // An F64 tensor where F32 is expected.
    let bytes = vec![0u8; 8 * 32];
    let view = TensorView::new(Dtype::F64, vec![32], &bytes).unwrap();
    std::fs::write(&p, safetensors::serialize(vec![("conv1.bias", view)], None).unwrap()).unwrap();
    let exp = [Expected { name: "conv1.bias".into(), shape: vec![32], offset: 0 }];
    let e = read_safetensors(&p, &exp, &mut out).unwrap_err().to_string();
    assert!(e.contains("dtype F64, expected F32"), "{e}");
    std::fs::write(&p, b"not a safetensors file").unwrap();
    assert!(load_weights(&p, &layout, &mut out).unwrap_err().to_string().contains("not a safetensors file"));
    // A checkpoint of another network.
    let ck = tempfile::tempdir().unwrap();
    learner(Algo::Rainbow).save(ck.path()).unwrap();
    let mut d3qn = learner(Algo::D3qn);
    let before = bits(&d3qn);
    let e = d3qn.load(ck.path()).unwrap_err().to_string();
    assert!(e.contains("learner.json") && e.contains("differs"), "{e}");
    assert!(bits(&d3qn) == before, "a failed load leaves the learner unchanged");
}
