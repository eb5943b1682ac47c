//! Checkpoints: safetensors files with PyTorch `state_dict` names, and the learner's full state.
//!
//! A learner checkpoint is a directory:
//!
//! | file | what |
//! |---|---|
//! | `online.safetensors` | online weights, `conv1.weight` … `advantage.2.bias_sigma` (loadable by PyTorch, `docs/PYTORCH.md`) |
//! | `target.safetensors` | target weights, same names |
//! | `optimizer.safetensors` | `exp_avg.<name>`, `exp_avg_sq.<name>`, `noise.online.<layer>.epsilon_in/out`, `noise.target.…` |
//! | `learner.json` | format version, step count, network config, noise RNG state |
//!
//! Loading checks every name, shape and dtype against the network and fails with
//! [`Error::Checkpoint`] naming the file and the tensor; the learner is unchanged on failure.

use std::collections::HashMap;
use std::path::Path;

use rand_pcg::Pcg64;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};

use super::learner::Learner;
use super::params::ParamLayout;
use super::qnet::QNetConfig;
use crate::error::{Error, Result};
use crate::fsutil::atomic_write;

/// A named f32 tensor to write.
pub struct Named<'a> {
    /// The key.
    pub name: String,
    /// The shape.
    pub shape: Vec<usize>,
    /// The values (`shape.product()` of them).
    pub data: &'a [f32],
}

fn ck(path: &Path, message: String) -> Error {
    Error::Checkpoint { path: path.to_path_buf(), message }
}

/// Writes f32 tensors to a safetensors file (atomically).
pub fn write_safetensors(path: &Path, tensors: &[Named]) -> Result<()> {
    let bytes: Vec<Vec<u8>> = tensors.iter().map(|t| t.data.iter().flat_map(|v| v.to_le_bytes()).collect()).collect();
    let mut views = Vec::with_capacity(tensors.len());
    for (t, b) in tensors.iter().zip(&bytes) {
        let v = TensorView::new(Dtype::F32, t.shape.clone(), b).map_err(|e| ck(path, format!("tensor `{}`: {e}", t.name)))?;
        views.push((t.name.clone(), v));
    }
    let out = safetensors::serialize(views, None).map_err(|e| ck(path, format!("serialising: {e}")))?;
    atomic_write(path, &out)
}

/// An expected tensor: name, shape, and where its values go in the destination buffer.
pub struct Expected {
    /// The key.
    pub name: String,
    /// The shape.
    pub shape: Vec<usize>,
    /// Start in the destination buffer.
    pub offset: usize,
}

/// Reads a safetensors file whose tensors must be exactly `expected` (same names, shapes,
/// dtype F32; no missing and no extra ones) into `out`.
pub fn read_safetensors(path: &Path, expected: &[Expected], out: &mut [f32]) -> Result<()> {
    let bytes = std::fs::read(path).map_err(|e| Error::io("reading", path, e))?;
    let st = SafeTensors::deserialize(&bytes).map_err(|e| ck(path, format!("not a safetensors file: {e}")))?;
    let want: HashMap<&str, &Expected> = expected.iter().map(|e| (e.name.as_str(), e)).collect();
    let mut extra: Vec<String> = st.names().into_iter().filter(|n| !want.contains_key(n)).map(String::from).collect();
    if !extra.is_empty() {
        extra.sort();
        return Err(ck(
            path,
            format!(
                "unexpected tensor(s) {} (this network has e.g. `{}`)",
                extra.join(", "),
                expected.first().map(|e| e.name.as_str()).unwrap_or("")
            ),
        ));
    }
    for e in expected {
        let t = st.tensor(&e.name).map_err(|_| ck(path, format!("missing tensor `{}` (shape {:?})", e.name, e.shape)))?;
        if t.dtype() != Dtype::F32 {
            return Err(ck(path, format!("tensor `{}` has dtype {:?}, expected F32", e.name, t.dtype())));
        }
        if t.shape() != e.shape.as_slice() {
            return Err(ck(path, format!("tensor `{}` has shape {:?}, expected {:?}", e.name, t.shape(), e.shape)));
        }
        let n: usize = e.shape.iter().product();
        for (dst, chunk) in out[e.offset..e.offset + n].iter_mut().zip(t.data().chunks_exact(4)) {
            *dst = f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
        }
    }
    Ok(())
}

fn layout_named<'a>(layout: &ParamLayout, prefix: &str, data: &'a [f32]) -> Vec<Named<'a>> {
    layout.entries.iter().map(|e| Named { name: format!("{prefix}{}", e.name), shape: e.shape.clone(), data: &data[e.range()] }).collect()
}

fn layout_expected(layout: &ParamLayout, prefix: &str, base: usize) -> Vec<Expected> {
    layout
        .entries
        .iter()
        .map(|e| Expected { name: format!("{prefix}{}", e.name), shape: e.shape.clone(), offset: base + e.offset })
        .collect()
}

/// Writes a network's weights with PyTorch names (`conv1.weight`, `value.0.weight_mu`, …).
pub fn save_weights(path: &Path, layout: &ParamLayout, params: &[f32]) -> Result<()> {
    write_safetensors(path, &layout_named(layout, "", params))
}

/// Reads weights written by [`save_weights`] (or by PyTorch's `save_file(model.state_dict())`);
/// a NaN or infinite weight is refused, naming the tensor (a network with one acts on garbage).
pub fn load_weights(path: &Path, layout: &ParamLayout, params: &mut [f32]) -> Result<()> {
    read_safetensors(path, &layout_expected(layout, "", 0), params)?;
    for e in &layout.entries {
        if let Some(i) = params[e.range()].iter().position(|v| !v.is_finite()) {
            return Err(ck(path, format!("tensor `{}` holds a non-finite value ({} at flat index {i})", e.name, params[e.offset + i])));
        }
    }
    Ok(())
}

#[derive(Serialize, Deserialize)]
struct LearnerState {
    format: u32,
    step: u64,
    net: QNetConfig,
    rng: Pcg64,
}

const FORMAT: u32 = 1;

/// A learner checkpoint's `learner.json` in `dir`, of this navrl's format.
fn read_state(dir: &Path) -> Result<LearnerState> {
    let jpath = dir.join("learner.json");
    let text = std::fs::read_to_string(&jpath).map_err(|e| Error::io("reading", &jpath, e))?;
    let state: LearnerState = serde_json::from_str(&text).map_err(|e| ck(&jpath, format!("invalid learner state: {e}")))?;
    if state.format != FORMAT {
        return Err(ck(&jpath, format!("format {} (this navrl reads {FORMAT})", state.format)));
    }
    Ok(state)
}

/// The network a learner checkpoint directory (written by [`Learner::save`]) was saved for.
pub fn read_net_config(dir: &Path) -> Result<QNetConfig> {
    Ok(read_state(dir)?.net)
}

impl Learner {
    /// Saves weights, target weights, Adam moments, noise, noise RNG and step count to `dir`,
    /// so that a learner loaded from it continues bit-exactly.
    pub fn save(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io("creating directory", dir, e))?;
        let layout = &self.net.layout;
        save_weights(&dir.join("online.safetensors"), layout, &self.online)?;
        save_weights(&dir.join("target.safetensors"), layout, &self.target)?;
        let mut opt = layout_named(layout, "exp_avg.", &self.adam_m);
        opt.extend(layout_named(layout, "exp_avg_sq.", &self.adam_v));
        for (name, off, len) in self.net.noise_entries() {
            opt.push(Named { name: format!("noise.online.{name}"), shape: vec![len], data: &self.noise_online[off..off + len] });
            opt.push(Named { name: format!("noise.target.{name}"), shape: vec![len], data: &self.noise_target[off..off + len] });
        }
        write_safetensors(&dir.join("optimizer.safetensors"), &opt)?;
        let state = LearnerState { format: FORMAT, step: self.step, net: self.net.cfg.clone(), rng: self.rng.clone() };
        let json = serde_json::to_string_pretty(&state).map_err(|e| ck(&dir.join("learner.json"), e.to_string()))?;
        atomic_write(&dir.join("learner.json"), json.as_bytes())
    }

    /// Loads a checkpoint written by [`Learner::save`] for the same network config.
    ///
    /// The learner settings (lr, τ, threads) are this learner's, not the file's.
    pub fn load(&mut self, dir: &Path) -> Result<()> {
        let state = read_state(dir)?;
        if state.net != self.net.cfg {
            let diff = crate::error::differences(&state.net, &self.net.cfg);
            return Err(ck(&dir.join("learner.json"), format!("the checkpoint's network differs from the config's: {diff}")));
        }
        let layout = &self.net.layout;
        let n = layout.total;
        let mut online = vec![0f32; n];
        let mut target = vec![0f32; n];
        load_weights(&dir.join("online.safetensors"), layout, &mut online)?;
        load_weights(&dir.join("target.safetensors"), layout, &mut target)?;
        let nl = self.net.noise_len;
        let mut opt_buf = vec![0f32; 2 * n + 2 * nl];
        let mut exp = layout_expected(layout, "exp_avg.", 0);
        exp.extend(layout_expected(layout, "exp_avg_sq.", n));
        for (name, off, len) in self.net.noise_entries() {
            exp.push(Expected { name: format!("noise.online.{name}"), shape: vec![len], offset: 2 * n + off });
            exp.push(Expected { name: format!("noise.target.{name}"), shape: vec![len], offset: 2 * n + nl + off });
        }
        read_safetensors(&dir.join("optimizer.safetensors"), &exp, &mut opt_buf)?;
        self.online = online;
        self.online_version += 1;
        self.target = target;
        self.adam_m.copy_from_slice(&opt_buf[..n]);
        self.adam_v.copy_from_slice(&opt_buf[n..2 * n]);
        self.noise_online.copy_from_slice(&opt_buf[2 * n..2 * n + nl]);
        self.noise_target.copy_from_slice(&opt_buf[2 * n + nl..]);
        self.rng = state.rng;
        self.step = state.step;
        Ok(())
    }
}
