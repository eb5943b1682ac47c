//! Checkpoint directories on disk, whoever reads or writes them: where they are, their
//! manifests (size and checksum of every file), verification, the fallback from a corrupt
//! `latest` to `previous`, stale `tmp-*` cleanup, pruning a finished run. Training writes checkpoints
//! (`crate::train::checkpoint`), evaluation and reports only read them, so this sits below both.

use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The `checkpoints/` directory of run directory `run`.
pub fn checkpoints_dir(run: &Path) -> PathBuf {
    run.join("checkpoints")
}

/// The newest checkpoint of a run, under [`checkpoints_dir`].
pub const LATEST: &str = "latest";

/// The checkpoint before [`LATEST`], kept until the next one is in place (the fallback when
/// `latest` is corrupt).
pub const PREVIOUS: &str = "previous";

/// Both checkpoint slots of a run, newest first.
pub const SLOTS: [&str; 2] = [LATEST, PREVIOUS];

/// The name of the snapshot a run keeps after `episodes` episodes (`[train] snapshot_every`):
/// `ep<episodes>`, under [`checkpoints_dir`] beside the two slots.
pub fn snapshot_name(episodes: u64) -> String {
    format!("ep{episodes}")
}

/// The episode count of snapshot directory name `name` (`ep1500` → 1500), `None` for a slot.
pub fn snapshot_episodes(name: &str) -> Option<u64> {
    name.strip_prefix("ep").and_then(|n| n.parse().ok())
}

/// The episode count of snapshot directory `path` (`<run>/checkpoints/ep1500` → 1500), `None`
/// for a slot or any other directory.
pub fn snapshot_episodes_of(path: &Path) -> Option<u64> {
    path.file_name().and_then(|n| snapshot_episodes(&n.to_string_lossy()))
}

/// The snapshots (`checkpoints/ep<E>/` directories) of run directory `run` with their episodes,
/// newest first.
pub fn snapshots(run: &Path) -> Result<Vec<(u64, PathBuf)>> {
    let dir = checkpoints_dir(run);
    let entries = fs::read_dir(&dir).map_err(|e| Error::io("listing", &dir, e))?;
    let mut found = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| Error::io("listing", &dir, e))?;
        if let Some(ep) = snapshot_episodes(&entry.file_name().to_string_lossy()) {
            if entry.path().is_dir() {
                found.push((ep, entry.path()));
            }
        }
    }
    found.sort_by_key(|(ep, _)| std::cmp::Reverse(*ep));
    Ok(found)
}

/// The snapshots of run directory `run` taken before its checkpoint at `episodes` episodes,
/// newest first (a snapshot at `episodes` itself holds that checkpoint's weights, so is left out).
pub fn snapshots_before(run: &Path, episodes: u64) -> Result<Vec<PathBuf>> {
    Ok(snapshots(run)?.into_iter().filter(|(ep, _)| *ep < episodes).map(|(_, path)| path).collect())
}

/// The replay buffer's file, in a checkpoint directory (absent from snapshots, from checkpoints
/// written with `checkpoint_replay = false` and from pruned ones).
pub const REPLAY_FILE: &str = "agent/replay.bin";

/// The manifest's file name, in a checkpoint directory.
pub const MANIFEST: &str = "manifest.json";

/// Version of `manifest.json`.
const MANIFEST_FORMAT: u32 = 1;

/// Size and checksum of one checkpoint file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct FileSum {
    bytes: u64,
    /// [`crate::fsutil::checksum`] as 16 hex digits.
    checksum: String,
}

/// `manifest.json`: every file of a checkpoint (paths relative to it, `/`-separated)
/// except itself and `replay.bin`, which holds its own checksum.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Manifest {
    format: u32,
    files: std::collections::BTreeMap<String, FileSum>,
}

fn file_sum(bytes: &[u8]) -> FileSum {
    FileSum { bytes: bytes.len() as u64, checksum: format!("{:016x}", crate::fsutil::checksum(bytes)) }
}

/// Files under `dir` the manifest covers, relative, sorted.
fn manifest_files(base: &Path, dir: &Path, out: &mut Vec<String>) -> Result<()> {
    for entry in fs::read_dir(dir).map_err(|e| Error::io("listing", dir, e))? {
        let path = entry.map_err(|e| Error::io("listing", dir, e))?.path();
        if path.is_dir() {
            manifest_files(base, &path, out)?;
            continue;
        }
        let rel = path.strip_prefix(base).unwrap_or(&path);
        let rel = rel.components().map(|c| c.as_os_str().to_string_lossy()).collect::<Vec<_>>().join("/");
        if rel != MANIFEST && !rel.ends_with("replay.bin") {
            out.push(rel);
        }
    }
    out.sort();
    Ok(())
}

pub(crate) fn write_manifest(dir: &Path) -> Result<()> {
    let mut names = Vec::new();
    manifest_files(dir, dir, &mut names)?;
    let mut files = std::collections::BTreeMap::new();
    for name in names {
        let path = dir.join(&name);
        let bytes = fs::read(&path).map_err(|e| Error::io("reading", &path, e))?;
        files.insert(name, file_sum(&bytes));
    }
    let json = serde_json::to_vec_pretty(&Manifest { format: MANIFEST_FORMAT, files })
        .map_err(|e| Error::Argument(format!("serialising checkpoint manifest: {e}")))?;
    crate::fsutil::atomic_write(&dir.join(MANIFEST), &json)
}

/// Checks every file `checkpoint/manifest.json` lists against its size and checksum.
/// A checkpoint without a manifest (written by an older navrl) is not checked.
pub fn verify_checkpoint(checkpoint: &Path) -> Result<()> {
    let mpath = checkpoint.join(MANIFEST);
    let text = match fs::read(&mpath) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(Error::io("reading", &mpath, e)),
    };
    let manifest: Manifest =
        serde_json::from_slice(&text).map_err(|e| Error::Checkpoint { path: mpath.clone(), message: format!("invalid manifest: {e}") })?;
    if manifest.format != MANIFEST_FORMAT {
        return Err(Error::Checkpoint {
            path: mpath,
            message: format!("manifest format {} (this navrl reads {MANIFEST_FORMAT})", manifest.format),
        });
    }
    for (name, want) in &manifest.files {
        let path = checkpoint.join(name);
        let bytes = fs::read(&path).map_err(|e| Error::io("reading", &path, e))?;
        let got = file_sum(&bytes);
        if got != *want {
            let message = if got.bytes != want.bytes {
                format!("{} bytes, but manifest.json records {}: the file is truncated or corrupted", got.bytes, want.bytes)
            } else {
                "checksum differs from manifest.json's: the file is corrupted".to_string()
            };
            return Err(Error::Checkpoint { path, message });
        }
    }
    Ok(())
}

/// [`find_checkpoint`], verified ([`verify_checkpoint`]): for a run directory whose `latest`
/// is corrupt but whose `previous` is intact, `previous`, with a warning naming what was
/// wrong. A checkpoint directory given itself must be intact.
pub fn find_verified_checkpoint(path: &Path) -> Result<(PathBuf, Option<String>)> {
    let found = find_checkpoint(path)?;
    let failure = match verify_checkpoint(&found) {
        Ok(()) => return Ok((found, None)),
        Err(e) => e,
    };
    let previous = checkpoints_dir(path).join(PREVIOUS);
    let is_latest = found == checkpoints_dir(path).join(LATEST);
    if is_latest && previous.join("loop.json").is_file() && verify_checkpoint(&previous).is_ok() {
        let warning = format!("warning: {failure}; using the checkpoint before it, {}", previous.display());
        return Ok((previous, Some(warning)));
    }
    Err(failure)
}

/// Moves the corrupt `latest` of `run` to `checkpoints/corrupt-latest` (replacing an older
/// one), so that the next checkpoint does not rotate it into `previous` over the intact one a
/// resume fell back to; it is kept for inspection. Returns where it went.
pub fn set_aside_corrupt_latest(run: &Path) -> Result<PathBuf> {
    let dir = checkpoints_dir(run);
    let (latest, aside) = (dir.join(LATEST), dir.join(format!("corrupt-{LATEST}")));
    if aside.exists() {
        fs::remove_dir_all(&aside).map_err(|e| Error::io("removing", &aside, e))?;
    }
    fs::rename(&latest, &aside).map_err(|e| Error::io("renaming", &latest, e))?;
    Ok(aside)
}

/// fsyncs every file under `dir` (the learner and replay writers need not).
pub(crate) fn sync_tree(dir: &Path) -> Result<()> {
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

/// Removes the `checkpoints/tmp-<pid>` directories of `run` left by a process that is gone
/// (a kill, a full disk, a second Ctrl-C during a write); returns what was removed. A
/// directory of a live process (another session writing) is kept.
pub fn remove_stale_tmp(run: &Path) -> Result<Vec<PathBuf>> {
    let dir = checkpoints_dir(run);
    let Ok(entries) = fs::read_dir(&dir) else { return Ok(Vec::new()) };
    let mut removed = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(pid) = name.strip_prefix("tmp-").and_then(|p| p.parse::<u32>().ok()) else { continue };
        let alive = pid != std::process::id() && Path::new("/proc").join(pid.to_string()).exists();
        if !alive && entry.path().is_dir() {
            fs::remove_dir_all(entry.path()).map_err(|e| Error::io("removing", entry.path(), e))?;
            removed.push(entry.path());
        }
    }
    Ok(removed)
}

/// The checkpoint directory for `path`: a checkpoint itself (holding
/// `loop.json`), or a run directory (its `latest`, else `previous`).
pub fn find_checkpoint(path: &Path) -> Result<PathBuf> {
    if path.join("loop.json").is_file() {
        return Ok(path.to_path_buf());
    }
    let dir = checkpoints_dir(path);
    for name in SLOTS {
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

/// What [`prune`] removed from a run (or would remove): each path with its bytes.
#[derive(Debug, Default)]
pub struct Pruned {
    /// The removed files and directories, with their sizes.
    pub removed: Vec<(PathBuf, u64)>,
}

impl Pruned {
    /// The bytes freed.
    pub fn bytes(&self) -> u64 {
        self.removed.iter().map(|(_, b)| b).sum()
    }
}

/// Frees the disk run directory `run` needs only to continue bit-exactly: its `previous`
/// checkpoint and the replay buffer of `latest` (most of a checkpoint: 0.5 GB of 0.52 at 80×64).
/// The weights, snapshots and evaluations stay, so `eval`, `select`, `report` and `export` work
/// as before; a `--resume` afterwards restarts the replay buffer empty (and warns). `latest` is
/// verified first and nothing is removed when it fails, since `previous` is its fallback. With
/// `dry_run`, only says what it would remove.
pub fn prune(run: &Path, dry_run: bool) -> Result<Pruned> {
    let dir = checkpoints_dir(run);
    let latest = dir.join(LATEST);
    if !latest.join("loop.json").is_file() {
        return Err(Error::Checkpoint {
            path: run.to_path_buf(),
            message: "no checkpoints/latest here: not a run directory, or no checkpoint to keep".into(),
        });
    }
    verify_checkpoint(&latest).map_err(|e| Error::Checkpoint {
        path: latest.clone(),
        message: format!("left whole, since `previous` is the fallback of a `latest` that fails its check: {e}"),
    })?;
    let mut pruned = Pruned::default();
    let previous = dir.join(PREVIOUS);
    if previous.is_dir() {
        pruned.removed.push((previous.clone(), tree_bytes(&previous)?));
    }
    let replay = latest.join(REPLAY_FILE);
    if let Ok(meta) = fs::metadata(&replay) {
        pruned.removed.push((replay.clone(), meta.len()));
    }
    if dry_run {
        return Ok(pruned);
    }
    if previous.is_dir() {
        // Renamed first, so a crash mid-removal leaves a `tmp-<pid>` that the next session
        // removes ([`remove_stale_tmp`]), never a torn `previous`.
        let doomed = dir.join(format!("tmp-{}", std::process::id()));
        if doomed.exists() {
            fs::remove_dir_all(&doomed).map_err(|e| Error::io("removing", &doomed, e))?;
        }
        fs::rename(&previous, &doomed).map_err(|e| Error::io("renaming", &previous, e))?;
        fs::remove_dir_all(&doomed).map_err(|e| Error::io("removing", &doomed, e))?;
    }
    if replay.is_file() {
        fs::remove_file(&replay).map_err(|e| Error::io("removing", &replay, e))?;
    }
    Ok(pruned)
}

/// The bytes of the files under `dir`.
fn tree_bytes(dir: &Path) -> Result<u64> {
    let mut total = 0;
    for entry in fs::read_dir(dir).map_err(|e| Error::io("listing", dir, e))? {
        let entry = entry.map_err(|e| Error::io("listing", dir, e))?;
        let meta = entry.metadata().map_err(|e| Error::io("reading", entry.path(), e))?;
        total += if meta.is_dir() { tree_bytes(&entry.path())? } else { meta.len() };
    }
    Ok(total)
}
