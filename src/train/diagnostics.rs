//! `diagnostics.csv`: learning diagnostics, one row per block of `diagnostics_every` learner
//! steps (docs/FORMATS.md).
//!
//! The block being summed is part of the checkpoint's loop state ([`DiagBlock`], sums stored
//! as their f64 bits), so a resumed run writes the rows of a run that never stopped: rows end
//! on the same learner steps and hold the same bits. Only the end of training (the budget, or
//! a non-finite failure) writes a shorter last block, with its `block_steps`.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::agent::LearnStats;
use crate::error::{Error, Result};

/// Header of `diagnostics.csv` (docs/FORMATS.md).
pub const DIAGNOSTICS_HEADER: &str = "learner_step,block_steps,env_steps,episode,loss_ce,loss_kl,grad_norm,grad_norm_max,\
     q_mean,q_max,is_weight_mean,is_weight_min,terminal_share,sigma_mean_abs,online_target_diff,lr,beta";

/// Sums over the learner steps of the current block.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "SavedBlock", into = "SavedBlock")]
pub struct DiagBlock {
    /// Learner steps in the block so far.
    pub steps: u64,
    /// Learner steps, env steps and episode at the block's last step.
    last: (u64, u64, u64),
    loss: f64,
    kl: f64,
    kl_steps: u64,
    grad: f64,
    grad_max: f64,
    q: f64,
    q_max: f64,
    weight: f64,
    weight_min: f64,
    terminal: f64,
    beta: f64,
}

impl Default for DiagBlock {
    fn default() -> Self {
        DiagBlock {
            steps: 0,
            last: (0, 0, 0),
            loss: 0.0,
            kl: 0.0,
            kl_steps: 0,
            grad: 0.0,
            grad_max: f64::NEG_INFINITY,
            q: 0.0,
            q_max: f64::NEG_INFINITY,
            weight: 0.0,
            weight_min: f64::INFINITY,
            terminal: 0.0,
            beta: 0.0,
        }
    }
}

/// The per-block values read from the agent when a row is written (once per block: the
/// parameter difference costs a pass over every weight).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockEnd {
    /// Rainbow: mean |σ| of the noisy layers; `None` for D3QN.
    pub sigma_mean_abs: Option<f32>,
    /// Mean |θ_online − θ_target| over all parameters.
    pub online_target_diff: f64,
    /// Adam's learning rate.
    pub lr: f32,
}

impl DiagBlock {
    /// Adds learner step `learner_step` (taken at `env_steps` in episode `episode`).
    pub fn add(&mut self, s: &LearnStats, learner_step: u64, env_steps: u64, episode: u64) {
        self.steps += 1;
        self.last = (learner_step, env_steps, episode);
        self.loss += s.loss as f64;
        if let Some(kl) = s.loss_kl {
            self.kl += kl;
            self.kl_steps += 1;
        }
        self.grad += s.grad_norm;
        self.grad_max = self.grad_max.max(s.grad_norm);
        self.q += s.q_mean;
        self.q_max = self.q_max.max(s.q_max as f64);
        self.weight += s.is_weight_mean;
        self.weight_min = self.weight_min.min(s.is_weight_min as f64);
        self.terminal += s.terminal_share;
        self.beta += s.beta;
    }

    /// The block's row (its means, and `end`'s values), or `None` for an empty block.
    pub fn row(&self, end: &BlockEnd) -> Option<String> {
        if self.steps == 0 {
            return None;
        }
        let n = self.steps as f64;
        // f32's shortest round-trip form: compact, and equal values print equal.
        let f = |v: f64| (v as f32).to_string();
        let kl = if self.kl_steps > 0 { f(self.kl / self.kl_steps as f64) } else { String::new() };
        let sigma = end.sigma_mean_abs.map(|s| s.to_string()).unwrap_or_default();
        let (step, env_steps, episode) = self.last;
        Some(format!(
            "{step},{},{env_steps},{episode},{},{kl},{},{},{},{},{},{},{},{sigma},{},{},{}",
            self.steps,
            f(self.loss / n),
            f(self.grad / n),
            f(self.grad_max),
            f(self.q / n),
            f(self.q_max),
            f(self.weight / n),
            f(self.weight_min),
            f(self.terminal / n),
            f(end.online_target_diff),
            end.lr,
            f(self.beta / n),
        ))
    }
}

/// [`DiagBlock`] as stored in `loop.json`: every sum as its f64 bits, so that the resumed block
/// is bit for bit the one saved.
#[derive(Serialize, Deserialize)]
struct SavedBlock {
    steps: u64,
    last: (u64, u64, u64),
    kl_steps: u64,
    /// loss, kl, grad, grad_max, q, q_max, weight, weight_min, terminal, beta.
    bits: [u64; 10],
}

impl From<DiagBlock> for SavedBlock {
    fn from(b: DiagBlock) -> Self {
        let v = [b.loss, b.kl, b.grad, b.grad_max, b.q, b.q_max, b.weight, b.weight_min, b.terminal, b.beta];
        SavedBlock { steps: b.steps, last: b.last, kl_steps: b.kl_steps, bits: v.map(f64::to_bits) }
    }
}

impl From<SavedBlock> for DiagBlock {
    fn from(s: SavedBlock) -> Self {
        let [loss, kl, grad, grad_max, q, q_max, weight, weight_min, terminal, beta] = s.bits.map(f64::from_bits);
        DiagBlock {
            steps: s.steps,
            last: s.last,
            kl_steps: s.kl_steps,
            loss,
            kl,
            grad,
            grad_max,
            q,
            q_max,
            weight,
            weight_min,
            terminal,
            beta,
        }
    }
}

/// Appends rows to `diagnostics.csv`, flushing each.
#[derive(Debug)]
pub struct DiagnosticsLog {
    path: PathBuf,
    file: File,
}

impl DiagnosticsLog {
    /// Creates `path` with the header (a fresh run).
    pub fn create(path: &Path) -> Result<DiagnosticsLog> {
        crate::fsutil::atomic_write(path, format!("{DIAGNOSTICS_HEADER}\n").as_bytes())?;
        Self::append_to(path)
    }

    /// Opens `path` for a run resumed at learner step `learner_steps`: rows of later steps (and a
    /// torn last line) are dropped, atomically. A run from before this file gets a fresh one.
    pub fn resume(path: &Path, learner_steps: u64) -> Result<DiagnosticsLog> {
        if !path.exists() {
            return Self::create(path);
        }
        let file = File::open(path).map_err(|e| Error::io("reading", path, e))?;
        let mut kept = String::new();
        for (i, line) in BufReader::new(file).lines().enumerate() {
            let line = line.map_err(|e| Error::io("reading", path, e))?;
            if i == 0 {
                if line != DIAGNOSTICS_HEADER {
                    return Err(Error::Checkpoint { path: path.into(), message: format!("unexpected header `{line}`") });
                }
            } else {
                let complete = line.split(',').count() == DIAGNOSTICS_HEADER.split(',').count();
                let step = line.split(',').next().and_then(|c| c.parse::<u64>().ok());
                match step {
                    Some(s) if complete && s <= learner_steps => {}
                    _ => break,
                }
            }
            kept.push_str(&line);
            kept.push('\n');
        }
        crate::fsutil::atomic_write(path, kept.as_bytes())?;
        Self::append_to(path)
    }

    fn append_to(path: &Path) -> Result<DiagnosticsLog> {
        let file = OpenOptions::new().append(true).open(path).map_err(|e| Error::io("opening", path, e))?;
        Ok(DiagnosticsLog { path: path.to_path_buf(), file })
    }

    /// Appends one row (a line from [`DiagBlock::row`]).
    pub fn write(&mut self, row: &str) -> Result<()> {
        writeln!(self.file, "{row}").map_err(|e| Error::io("writing", &self.path, e))?;
        self.file.flush().map_err(|e| Error::io("writing", &self.path, e))
    }

    /// Forces the rows to disk (before a checkpoint refers to them).
    pub fn sync(&mut self) -> Result<()> {
        self.file.sync_data().map_err(|e| Error::io("syncing", &self.path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(x: f64, kl: bool) -> LearnStats {
        LearnStats {
            loss: x as f32,
            loss_kl: kl.then_some(x / 2.0),
            grad_norm: 10.0 * x,
            q_mean: x,
            q_max: 2.0 * x as f32,
            is_weight_mean: 0.5,
            is_weight_min: x as f32 / 4.0,
            terminal_share: 0.25,
            beta: 0.4,
        }
    }

    #[test]
    fn a_row_holds_the_means_maxima_and_minima_of_its_block() {
        let mut b = DiagBlock::default();
        let end = BlockEnd { sigma_mean_abs: Some(0.5), online_target_diff: 0.001, lr: 0.00025 };
        assert_eq!(b.row(&end), None);
        b.add(&stats(1.0, true), 7, 100, 2);
        b.add(&stats(3.0, true), 8, 104, 3);
        assert_eq!(b.row(&end).unwrap(), "8,2,104,3,2,1,20,30,2,6,0.5,0.25,0.25,0.5,0.001,0.00025,0.4");
        let mut d = DiagBlock::default();
        d.add(&stats(1.0, false), 1, 5, 0);
        let end = BlockEnd { sigma_mean_abs: None, ..end };
        assert_eq!(d.row(&end).unwrap(), "1,1,5,0,1,,10,10,1,2,0.5,0.25,0.25,,0.001,0.00025,0.4");
        assert_eq!(DIAGNOSTICS_HEADER.split(',').count(), d.row(&end).unwrap().split(',').count());
    }

    #[test]
    fn the_block_survives_json_bit_for_bit() {
        let mut b = DiagBlock::default();
        b.add(&stats(0.1, true), 1, 2, 3);
        b.add(&stats(1.0 / 3.0, true), 2, 3, 3);
        let json = serde_json::to_string(&b).unwrap();
        let back: DiagBlock = serde_json::from_str(&json).unwrap();
        assert_eq!(back, b);
        let empty: DiagBlock = serde_json::from_str(&serde_json::to_string(&DiagBlock::default()).unwrap()).unwrap();
        assert_eq!(empty, DiagBlock::default(), "±∞ initial extremes survive too");
    }

    #[test]
    fn resume_keeps_rows_up_to_the_checkpoint_and_drops_a_torn_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("diagnostics.csv");
        let mut log = DiagnosticsLog::create(&path).unwrap();
        let end = BlockEnd { sigma_mean_abs: None, online_target_diff: 0.0, lr: 0.001 };
        for step in [100u64, 200, 300] {
            let mut b = DiagBlock::default();
            b.add(&stats(1.0, false), step, step * 4, 1);
            log.write(&b.row(&end).unwrap()).unwrap();
        }
        drop(log);
        let mut text = std::fs::read_to_string(&path).unwrap();
        text.push_str("400,3,1");
        std::fs::write(&path, &text).unwrap();
        drop(DiagnosticsLog::resume(&path, 250).unwrap());
        let kept = std::fs::read_to_string(&path).unwrap();
        let steps: Vec<&str> = kept.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
        assert_eq!(steps, ["100", "200"]);
        drop(DiagnosticsLog::resume(&path, 999).unwrap());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), kept, "nothing torn or later left to drop");
        let fresh = dir.path().join("none.csv");
        drop(DiagnosticsLog::resume(&fresh, 5).unwrap());
        assert_eq!(std::fs::read_to_string(&fresh).unwrap(), format!("{DIAGNOSTICS_HEADER}\n"));
    }
}
