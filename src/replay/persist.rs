//! Saving and loading a whole replay buffer, for bit-exact `--resume`.
//!
//! File layout (little-endian), version 1:
//! ```text
//! "NAVRLRPL" u32 version
//! config: capacity lanes frame_height frame_width stack goal_features n_step (u64 each), gamma alpha eps (f64)
//! max_priority f64, eligible u64
//! lanes × { head, len, last (u64), open (u8) }
//! flags [u8; C], actions [u32; C], rewards [f32; C], generations [u32; C]
//! goals [f32; C·G], tree leaves [f64; C], frames [u8; C·H·W]
//! checksum u64 (of every byte before it)
//! ```
//! The inner tree nodes are rebuilt from the leaves, which gives the same
//! bits as the saved tree (see [`SumTree::rebuild_from`]). The n-step state
//! needs nothing extra: targets are assembled from the rows at sampling time,
//! and each lane's open episode is its `last`/`open` fields.

use std::path::Path;

use super::config::ReplayConfig;
use super::frame_store::FrameStore;
use super::prioritized::{Lane, PrioritizedReplay, ELIGIBLE, HAS_ACTION, START, TERMINATED, TRUNCATED};
use super::sum_tree::SumTree;
use crate::error::{Error, Result};
use crate::fsutil::{atomic_write, checksum};

const MAGIC: &[u8; 8] = b"NAVRLRPL";
const VERSION: u32 = 1;

struct Writer(Vec<u8>);

impl Writer {
    fn u64(&mut self, v: usize) {
        self.0.extend_from_slice(&(v as u64).to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
    path: &'a Path,
}

impl<'a> Reader<'a> {
    fn err(&self, message: String) -> Error {
        Error::Checkpoint { path: self.path.to_path_buf(), message: format!("replay buffer: {message}") }
    }
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        match end {
            Some(end) => {
                let s = &self.bytes[self.at..end];
                self.at = end;
                Ok(s)
            }
            None => Err(self.err(format!("truncated: {what} needs {n} bytes at offset {}, file has {}", self.at, self.bytes.len()))),
        }
    }
    fn u64(&mut self, what: &str) -> Result<usize> {
        let v = u64::from_le_bytes(self.take(8, what)?.try_into().unwrap());
        usize::try_from(v).map_err(|_| self.err(format!("{what} = {v} does not fit in memory")))
    }
    fn f64(&mut self, what: &str) -> Result<f64> {
        Ok(f64::from_le_bytes(self.take(8, what)?.try_into().unwrap()))
    }
    fn array<const K: usize, T>(&mut self, count: usize, what: &str, f: fn([u8; K]) -> T) -> Result<Vec<T>> {
        let n = count.checked_mul(K).ok_or_else(|| self.err(format!("{what}: size overflow")))?;
        let bytes = self.take(n, what)?;
        Ok(bytes.chunks_exact(K).map(|c| f(c.try_into().unwrap())).collect())
    }
}

impl PrioritizedReplay {
    /// Serialises the whole buffer (see the module docs for the layout).
    pub fn to_bytes(&self) -> Vec<u8> {
        let c = &self.cfg;
        let rows = c.capacity;
        let size = 128 + self.lanes.len() * 25 + rows * (13 + 8) + self.store.memory_bytes() + 8;
        let mut w = Writer(Vec::with_capacity(size));
        w.0.extend_from_slice(MAGIC);
        w.0.extend_from_slice(&VERSION.to_le_bytes());
        for v in [c.capacity, c.lanes, c.frame_height, c.frame_width, c.stack, c.goal_features, c.n_step] {
            w.u64(v);
        }
        for v in [c.gamma, c.alpha, c.eps, self.max_priority] {
            w.f64(v);
        }
        w.u64(self.eligible);
        for l in &self.lanes {
            w.u64(l.head);
            w.u64(l.len);
            w.u64(l.last);
            w.0.push(l.open as u8);
        }
        w.0.extend_from_slice(&self.flags);
        self.actions.iter().for_each(|v| w.0.extend_from_slice(&v.to_le_bytes()));
        self.rewards.iter().for_each(|v| w.0.extend_from_slice(&v.to_le_bytes()));
        self.generations.iter().for_each(|v| w.0.extend_from_slice(&v.to_le_bytes()));
        self.store.raw_goals().iter().for_each(|v| w.0.extend_from_slice(&v.to_le_bytes()));
        self.tree.leaf_values().iter().for_each(|v| w.0.extend_from_slice(&v.to_le_bytes()));
        w.0.extend_from_slice(self.store.raw_frames());
        let sum = checksum(&w.0);
        w.0.extend_from_slice(&sum.to_le_bytes());
        w.0
    }

    /// Writes the buffer to `path` atomically (temp file, fsync, rename).
    ///
    /// Note: the file is assembled in memory first, so saving a full 80×64
    /// buffer briefly needs ~0.5 GB more RAM.
    pub fn save(&self, path: &Path) -> Result<()> {
        atomic_write(path, &self.to_bytes())
    }

    /// Reads a buffer written by [`save`](Self::save). A missing, truncated,
    /// corrupted or inconsistent file gives [`Error::Checkpoint`] naming it.
    pub fn load(path: &Path) -> Result<PrioritizedReplay> {
        let bytes = std::fs::read(path).map_err(|e| Error::io("reading", path, e))?;
        Self::from_bytes(&bytes, path)
    }

    /// Parses [`to_bytes`](Self::to_bytes) output; `path` is only used in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<PrioritizedReplay> {
        let mut r = Reader { bytes, at: 0, path };
        if r.take(8, "magic")? != MAGIC {
            return Err(r.err("not a navrl replay file (bad magic)".into()));
        }
        let version = u32::from_le_bytes(r.take(4, "version")?.try_into().unwrap());
        if version != VERSION {
            return Err(r.err(format!("format version {version}, this navrl reads {VERSION}")));
        }
        if bytes.len() < 8 + 12 {
            return Err(r.err("truncated".into()));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        let stored_sum = u64::from_le_bytes(tail.try_into().unwrap());
        let cfg = ReplayConfig {
            capacity: r.u64("capacity")?,
            lanes: r.u64("lanes")?,
            frame_height: r.u64("frame_height")?,
            frame_width: r.u64("frame_width")?,
            stack: r.u64("stack")?,
            goal_features: r.u64("goal_features")?,
            n_step: r.u64("n_step")?,
            gamma: r.f64("gamma")?,
            alpha: r.f64("alpha")?,
            eps: r.f64("eps")?,
        };
        cfg.validate().map_err(|e| r.err(format!("stored config: {e}")))?;
        // Check the length before allocating anything sized by the header.
        let rows = cfg.capacity;
        let expected = (|| {
            let per_row = 13usize.checked_add(cfg.goal_features.checked_mul(4)?)?.checked_add(8)?.checked_add(cfg.frame_len())?;
            (8 + 4 + 7 * 8 + 4 * 8 + 8 + cfg.lanes * 25 + 8usize).checked_add(rows.checked_mul(per_row)?)
        })();
        if expected != Some(bytes.len()) {
            return Err(r.err(format!(
                "file is {} bytes, the stored config ({} rows of {}x{}) needs {}",
                bytes.len(),
                rows,
                cfg.frame_height,
                cfg.frame_width,
                expected.map_or("more than fits in memory".to_string(), |e| e.to_string())
            )));
        }
        if checksum(body) != stored_sum {
            return Err(r.err("checksum mismatch: the file is corrupted".into()));
        }
        let max_priority = r.f64("max_priority")?;
        let eligible = r.u64("eligible count")?;
        let lane_cap = cfg.lane_capacity();
        let mut lanes = Vec::with_capacity(cfg.lanes);
        for i in 0..cfg.lanes {
            let l = Lane {
                head: r.u64("lane head")?,
                len: r.u64("lane len")?,
                last: r.u64("lane last")?,
                open: r.take(1, "lane open")?[0] != 0,
            };
            if l.head >= lane_cap || l.len > lane_cap || l.last >= lane_cap {
                return Err(r.err(format!("lane {i} position out of range: {l:?}, lane capacity {lane_cap}")));
            }
            lanes.push(l);
        }
        let flags = r.take(rows, "flags")?.to_vec();
        let actions = r.array(rows, "actions", u32::from_le_bytes)?;
        let rewards = r.array(rows, "rewards", f32::from_le_bytes)?;
        let generations = r.array(rows, "generations", u32::from_le_bytes)?;
        let goals = r.array(rows * cfg.goal_features, "goals", f32::from_le_bytes)?;
        let leaves = r.array(rows, "priorities", f64::from_le_bytes)?;
        let frames = r.take(rows * cfg.frame_len(), "frames")?.to_vec();

        // Consistency: flags known, priorities finite and > 0 exactly on sampleable rows.
        let known = START | HAS_ACTION | TERMINATED | TRUNCATED | ELIGIBLE;
        let mut count = 0;
        for (i, (&f, &p)) in flags.iter().zip(&leaves).enumerate() {
            let ok_flags = f & !known == 0 && (f & ELIGIBLE == 0 || f & HAS_ACTION != 0);
            let ok_p = p.is_finite() && if f & ELIGIBLE != 0 { p > 0.0 } else { p == 0.0 };
            if !ok_flags || !ok_p {
                return Err(r.err(format!("slot {i}: inconsistent flags {f:#x} / priority {p}")));
            }
            count += (f & ELIGIBLE != 0) as usize;
        }
        if count != eligible || !(max_priority.is_finite() && max_priority > 0.0) {
            return Err(r.err(format!("header says {eligible} transitions and max priority {max_priority}, slots hold {count}")));
        }
        let mut tree = SumTree::new(rows);
        tree.rebuild_from(&leaves);
        let store = FrameStore::from_raw(rows, cfg.frame_len(), cfg.goal_features, frames, goals)
            .ok_or_else(|| r.err("frame store size mismatch".into()))?;
        Ok(PrioritizedReplay { cfg, lane_cap, store, flags, actions, rewards, generations, tree, max_priority, eligible, lanes })
    }
}
