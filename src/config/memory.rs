//! The memory an agent config needs, estimated before anything is built.
//!
//! The replay buffer (u8 frames at the image size, plus per-row records and the sum
//! tree) and the learner (weights, target, Adam moments, gradients, activations of a
//! batch) are what grow with the config; a config the machine cannot hold is refused
//! here with the field that makes it big, instead of an allocation that aborts.

use std::path::Path;

use super::{invalid, AlgoKind, Config};
use crate::error::Result;
use crate::nn::{Algo, QNet, QNetConfig};

/// Bytes per replay row besides its frame: flags, action, reward, generation, goal
/// features, and the sum tree's two f64 nodes per leaf.
const ROW_OVERHEAD: u64 = 1 + 4 + 4 + 4 + 16;

/// Copies of the parameter vector a learner holds: online, target, Adam m and v,
/// gradient, and a spare for the gradient's reductions.
const PARAM_COPIES: u64 = 6;

/// Forward passes whose activations a learner step keeps (s online, s' online and
/// target), plus the backward workspace.
const ACTIVATION_COPIES: u64 = 4;

/// The network config an agent config builds (as `crate::agent::qnet_config` does).
pub fn network_config(config: &Config) -> QNetConfig {
    let (e, a) = (&config.env, &config.agent);
    QNetConfig {
        algo: match a.algo {
            AlgoKind::D3qn => Algo::D3qn,
            AlgoKind::Rainbow => Algo::Rainbow,
        },
        in_channels: e.frame_stack,
        height: e.height,
        width: e.width,
        goal_features: e.vector_features(),
        actions: e.actions.len(),
        hidden: a.hidden,
        atoms: a.atoms,
        v_min: a.v_min,
        v_max: a.v_max,
        sigma0: a.sigma0,
    }
}

/// Bytes of the replay buffer of `config`.
pub fn replay_bytes(config: &Config) -> u64 {
    let frame = (config.env.width as u64).saturating_mul(config.env.height as u64);
    (config.agent.buffer as u64).saturating_mul(frame.saturating_add(ROW_OVERHEAD + 8))
}

/// Bytes of one checkpoint of `config` on disk, about: the replay (when `checkpoint_replay`)
/// and the learner's online and target weights and Adam's two moments, in f32.
pub fn checkpoint_bytes(config: &Config) -> Option<u64> {
    let (_, params) = learner_bytes(config)?;
    let replay = if config.train.checkpoint_replay { replay_bytes(config) } else { 0 };
    Some(replay.saturating_add(params.saturating_mul(4 * 4)))
}

/// Bytes of the learner of `config` (parameters and a batch's activations), and its
/// parameter count, over all its `[agent] ensemble` networks; `None` when the network cannot be
/// built for the image size.
pub fn learner_bytes(config: &Config) -> Option<(u64, u64)> {
    let net = QNet::new(&network_config(config)).ok()?;
    let members = config.agent.members() as u64;
    let params = (net.num_params() as u64).saturating_mul(members);
    // Conv outputs per sample (kernels 8/4/3, strides 4/2/1) and the input stack.
    let (mut h, mut w) = (config.env.height as u64, config.env.width as u64);
    let mut acts = h * w * config.env.frame_stack as u64;
    for (k, s, c) in [(8, 4, 32), (4, 2, 64), (3, 1, 64)] {
        h = (h - k) / s + 1;
        w = (w - k) / s + 1;
        acts += c * h * w;
    }
    let batch = config.agent.batch as u64;
    let bytes =
        params.saturating_mul(4 * PARAM_COPIES).saturating_add(acts.saturating_mul(batch).saturating_mul(4 * ACTIVATION_COPIES * members));
    Some((bytes, params))
}

/// Refuses `config` (from `path`, text `text`) when its network cannot be built for the
/// image size, or when it would need more memory than the machine has.
pub fn check(config: &Config, path: &Path, text: &str) -> Result<()> {
    let (e, a) = (&config.env, &config.agent);
    for (field, v) in [("width", e.width), ("height", e.height)] {
        if v < 36 {
            return Err(invalid(
                path,
                text,
                &format!("env.{field}"),
                format!("must be at least 36 pixels for the network (its convolutions need 36×36), got {v}"),
            ));
        }
    }
    let replay = replay_bytes(config);
    let Some((learner, params)) = learner_bytes(config) else { return Ok(()) };
    let what = format!(
        "the replay buffer ({} frames of {}×{} px) and the {} ({params} parameters, batch {})",
        a.buffer,
        e.width,
        e.height,
        if a.members() > 1 { format!("{} networks", a.members()) } else { "network".into() },
        a.batch
    );
    if let Some(msg) = crate::resources::exceeds_memory(replay.saturating_add(learner), &what) {
        let field = if replay >= learner { "agent.buffer" } else { "env.width" };
        return Err(invalid(path, text, field, msg));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_config_needs_about_half_a_gigabyte_of_replay() {
        let config = Config::find("simple_rainbow").unwrap();
        let replay = replay_bytes(&config);
        // 100 000 frames of 80×64 u8: 512 MB, plus the per-row records.
        assert!((512_000_000..520_000_000).contains(&replay), "{replay}");
        let (learner, params) = learner_bytes(&config).unwrap();
        assert!(params > 1_000_000 && learner > params * 4 * PARAM_COPIES, "{learner} {params}");
    }
}
