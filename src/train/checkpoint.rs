//! Training checkpoints: a directory written atomically beside the previous one.
//!
//! Layout of `<run>/checkpoints/`:
//! - `latest/`: `agent/` ([`Agent::save`]: learner weights + target + Adam,
//!   counters, schedules, RNG streams, replay buffer + sum tree) and
//!   `loop.json` ([`LoopState`]: episodes done, wall time, rolling outcomes).
//! - `previous/`: the checkpoint before `latest`.
//!
//! A checkpoint is built in `tmp-<pid>/`, every file fsynced, then `latest`
//! is renamed to `previous` and `tmp-<pid>` to `latest`. A crash leaves either
//! the old pair, or `previous` plus a complete `tmp-*` (found by
//! [`find_checkpoint`] falling back to `previous`), never a torn `latest`.

use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::diagnostics::DiagBlock;
use crate::agent::Agent;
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
    /// The checkpoint was written mid-episode (Ctrl-C): resuming starts a new
    /// episode, so it is not bit-identical to an uninterrupted run.
    pub mid_episode: bool,
    /// The `diagnostics.csv` block in progress (empty in checkpoints of older versions).
    #[serde(default)]
    pub diagnostics: DiagBlock,
    /// Episodes that began during the random warm-up (0 in checkpoints of older versions,
    /// whose budgets counted them).
    #[serde(default)]
    pub warmup_episodes: u64,
}

/// The `checkpoints/` directory of run directory `run`.
pub fn checkpoints_dir(run: &Path) -> PathBuf {
    run.join("checkpoints")
}

/// Writes `agent` and `state` as the new `latest` checkpoint of `run`.
pub fn write_checkpoint(run: &Path, agent: &Agent, state: &LoopState, with_replay: bool) -> Result<PathBuf> {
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
    sync_tree(&tmp)?;
    let (latest, previous) = (dir.join("latest"), dir.join("previous"));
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

/// fsyncs every file under `dir` (the learner and replay writers need not).
fn sync_tree(dir: &Path) -> Result<()> {
    for entry in fs::read_dir(dir).map_err(|e| Error::io("listing", dir, e))? {
        let path = entry.map_err(|e| Error::io("listing", dir, e))?.path();
        if path.is_dir() {
            sync_tree(&path)?;
        } else {
            let f = fs::File::open(&path).map_err(|e| Error::io("opening", &path, e))?;
            f.sync_all().map_err(|e| Error::io("syncing", &path, e))?;
        }
    }
    if let Ok(d) = fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// The checkpoint directory for `path`: a checkpoint itself (holding
/// `loop.json`), or a run directory (its `latest`, else `previous`).
pub fn find_checkpoint(path: &Path) -> Result<PathBuf> {
    if path.join("loop.json").is_file() {
        return Ok(path.to_path_buf());
    }
    let dir = checkpoints_dir(path);
    for name in ["latest", "previous"] {
        let c = dir.join(name);
        if c.join("loop.json").is_file() {
            return Ok(c);
        }
    }
    Err(Error::Checkpoint {
        path: path.to_path_buf(),
        message: "no checkpoint here (expected a run directory with checkpoints/latest, or a checkpoint directory)".into(),
    })
}

/// The run directory a checkpoint directory belongs to (`<run>/checkpoints/<name>`).
pub fn run_of_checkpoint(checkpoint: &Path) -> Option<PathBuf> {
    let parent = checkpoint.parent()?;
    (parent.file_name()? == "checkpoints").then(|| parent.parent().map(Path::to_path_buf)).flatten()
}

/// Reads the [`LoopState`] of a checkpoint directory.
pub fn read_loop_state(checkpoint: &Path) -> Result<LoopState> {
    let path = checkpoint.join("loop.json");
    let bytes = fs::read(&path).map_err(|e| Error::io("reading", &path, e))?;
    serde_json::from_slice(&bytes).map_err(|e| Error::Checkpoint { path, message: e.to_string() })
}
