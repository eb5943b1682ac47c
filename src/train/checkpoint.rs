//! Training checkpoints: a directory written atomically beside the previous one.
//!
//! Layout of `<run>/checkpoints/`:
//! - `latest/`: `agent/` ([`Agent::save`]: learner weights + target + Adam,
//!   counters, schedules, RNG streams, replay buffer + sum tree) and
//!   `loop.json` ([`LoopState`]: episodes done, wall time, rolling outcomes).
//!   `config.toml` is the session's resolved config, so that `--resume` can tell an
//!   edited run `config.toml` from the one the checkpoint was trained with.
//! - `previous/`: the checkpoint before `latest`.
//! - `ep<N>/` (with `[train] snapshot_every`): a snapshot after N episodes, the same files
//!   without the replay buffer: for evaluating the policy of that moment, not for resuming.
//!
//! A checkpoint is built in `tmp-<pid>/`, every file fsynced, then `latest`
//! is renamed to `previous` and `tmp-<pid>` to `latest`. A crash leaves either
//! the old pair, or `previous` plus a complete `tmp-*` (found by
//! [`find_checkpoint`] falling back to `previous`), never a torn `latest`.
//!
//! `manifest.json`, written last, holds the size and checksum of every other file
//! (`replay.bin` carries its own); [`verify_checkpoint`] checks them on every load, and
//! [`find_verified_checkpoint`] falls back to an intact `previous` when `latest` is corrupt.

use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::diagnostics::DiagBlock;
use crate::agent::Agent;
pub use crate::checkpoint::{
    checkpoints_dir, find_checkpoint, find_verified_checkpoint, remove_stale_tmp, run_of_checkpoint, set_aside_corrupt_latest,
    verify_checkpoint, MANIFEST,
};
use crate::checkpoint::{sync_tree, write_manifest};
use crate::error::{Error, Result};

/// The training loop's own state at a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopState {
    /// Config name the run belongs to.
    pub config: String,
    /// Episodes completed (rows in `episodes.csv`).
    pub episodes: u64,
    /// Wall time of the run so far, seconds.
    pub wall_time_s: f64,
    /// (collided, goal reached) of the last `rolling_window` episodes, oldest first.
    pub recent: Vec<(bool, bool)>,
    /// Returns of those episodes.
    pub recent_returns: Vec<f64>,
    /// Written mid-episode: only by versions before session 6, whose Ctrl-C dropped the
    /// episode in progress. Now a Ctrl-C finishes the episode first, so this is always false.
    #[serde(default)]
    pub mid_episode: bool,
    /// The `diagnostics.csv` block in progress (empty in checkpoints of older versions).
    #[serde(default)]
    pub diagnostics: DiagBlock,
    /// Episodes that began during the random warm-up (0 in checkpoints of older versions,
    /// whose budgets counted them).
    #[serde(default)]
    pub warmup_episodes: u64,
}

/// The copy of the run's resolved config a checkpoint keeps: what `--resume` compares the
/// run's `config.toml` with.
pub const CONFIG_COPY: &str = "config.toml";

/// Writes `agent`, `state` and `config_toml` (the session's resolved config) as the new
/// `latest` checkpoint of `run`.
pub fn write_checkpoint(run: &Path, agent: &Agent, state: &LoopState, with_replay: bool, config_toml: &str) -> Result<PathBuf> {
    let (dir, tmp) = build_in_tmp(run, agent, state, with_replay, config_toml)?;
    let (latest, previous) = (dir.join(crate::checkpoint::LATEST), dir.join(crate::checkpoint::PREVIOUS));
    if latest.exists() {
        if previous.exists() {
            fs::remove_dir_all(&previous).map_err(|e| Error::io("removing", &previous, e))?;
        }
        fs::rename(&latest, &previous).map_err(|e| Error::io("renaming", &latest, e))?;
    }
    fs::rename(&tmp, &latest).map_err(|e| Error::io("renaming into place", &latest, e))?;
    if let Ok(d) = fs::File::open(&dir) {
        let _ = d.sync_all(); // best effort: not every filesystem syncs directories
    }
    Ok(latest)
}

/// Writes `agent`, `state` and `config_toml` without the replay buffer as the snapshot
/// `checkpoints/ep<episodes>` of `run` (replacing one of that name: a resumed run rewrites the
/// snapshots after its checkpoint, bit for bit).
pub fn write_snapshot(run: &Path, agent: &Agent, state: &LoopState, config_toml: &str) -> Result<PathBuf> {
    let (dir, tmp) = build_in_tmp(run, agent, state, false, config_toml)?;
    let snapshot = dir.join(crate::checkpoint::snapshot_name(state.episodes));
    if snapshot.exists() {
        fs::remove_dir_all(&snapshot).map_err(|e| Error::io("removing", &snapshot, e))?;
    }
    fs::rename(&tmp, &snapshot).map_err(|e| Error::io("renaming into place", &snapshot, e))?;
    Ok(snapshot)
}

/// Builds a complete, fsynced checkpoint in `checkpoints/tmp-<pid>` of `run`; returns the
/// checkpoints directory and the tmp directory, for the caller to rename into place.
fn build_in_tmp(run: &Path, agent: &Agent, state: &LoopState, with_replay: bool, config_toml: &str) -> Result<(PathBuf, PathBuf)> {
    agent.check_weights()?;
    let dir = checkpoints_dir(run);
    fs::create_dir_all(&dir).map_err(|e| Error::io("creating directory", &dir, e))?;
    let tmp = dir.join(format!("tmp-{}", std::process::id()));
    if tmp.exists() {
        fs::remove_dir_all(&tmp).map_err(|e| Error::io("removing", &tmp, e))?;
    }
    agent.save(&tmp.join("agent"), with_replay)?;
    let json = serde_json::to_vec_pretty(state).map_err(|e| Error::Argument(format!("serialising loop state: {e}")))?;
    crate::fsutil::atomic_write(&tmp.join("loop.json"), &json)?;
    crate::fsutil::atomic_write(&tmp.join(CONFIG_COPY), config_toml.as_bytes())?;
    write_manifest(&tmp)?;
    sync_tree(&tmp)?;
    Ok((dir, tmp))
}

/// Reads the [`LoopState`] of a checkpoint directory.
pub fn read_loop_state(checkpoint: &Path) -> Result<LoopState> {
    let path = checkpoint.join("loop.json");
    let bytes = fs::read(&path).map_err(|e| Error::io("reading", &path, e))?;
    serde_json::from_slice(&bytes).map_err(|e| Error::Checkpoint { path, message: e.to_string() })
}
