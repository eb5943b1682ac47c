//! What a training run writes besides checkpoints: `episodes.csv` and
//! `summary.json`, in the formats of `docs/FORMATS.md`.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::env::CollisionPoint;
use crate::error::{Error, Result};

/// Header of `episodes.csv` (docs/FORMATS.md).
pub const EPISODES_HEADER: &str = "episode,env_steps,return,length,collided,goal_reached,mean_loss,exploration,wall_time_s,steps_per_s,\
     collision_bearing_deg,collision_range_m,collision_in_fov";

/// The header before the collision columns: runs written by older versions, resumed by padding
/// their rows with empty collision cells.
const EPISODES_HEADER_V1: &str = "episode,env_steps,return,length,collided,goal_reached,mean_loss,exploration,wall_time_s,steps_per_s";

/// One row of `episodes.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeRow {
    /// 0-based episode index.
    pub episode: u64,
    /// Total env steps after this episode.
    pub env_steps: u64,
    /// Undiscounted sum of rewards.
    pub ret: f64,
    /// Steps in the episode.
    pub length: u64,
    /// The episode ended in a collision.
    pub collided: bool,
    /// The episode reached its goal.
    pub goal_reached: bool,
    /// Mean learner loss over the episode's learner steps (`None`: no learner step).
    pub mean_loss: Option<f64>,
    /// ε (D3QN) or mean |σ| (Rainbow) at the episode's end.
    pub exploration: f32,
    /// Seconds since the run started (including earlier sessions of a resumed run).
    pub wall_time_s: f64,
    /// Env steps per second over the episode.
    pub steps_per_s: f64,
    /// The nearest obstacle at the episode's first collision (`None`: no collision).
    pub collision: Option<CollisionPoint>,
}

impl EpisodeRow {
    /// The CSV line (no newline). Floats use Rust's shortest round-trip form,
    /// so equal values always print equal.
    pub fn to_csv(&self) -> String {
        let collision = match self.collision {
            Some(c) => format!("{},{},{}", c.bearing_deg, c.range_m, c.in_fov as u8),
            None => ",,".into(),
        };
        format!(
            "{},{},{},{},{},{},{},{},{:.3},{:.1},{collision}",
            self.episode,
            self.env_steps,
            self.ret as f32,
            self.length,
            self.collided as u8,
            self.goal_reached as u8,
            self.mean_loss.map(|l| (l as f32).to_string()).unwrap_or_default(),
            self.exploration,
            self.wall_time_s,
            self.steps_per_s
        )
    }
}

/// Appends rows to `episodes.csv`, flushing each so that a crash loses at
/// most the row being written.
#[derive(Debug)]
pub struct EpisodeLog {
    path: PathBuf,
    file: File,
}

impl EpisodeLog {
    /// Creates `path` with the header (a fresh run).
    pub fn create(path: &Path) -> Result<EpisodeLog> {
        crate::fsutil::atomic_write(path, format!("{EPISODES_HEADER}\n").as_bytes())?;
        Self::append_to(path)
    }

    /// Opens `path` for a resumed run whose checkpoint had `episodes` episodes:
    /// rows written after that checkpoint are dropped (rewritten atomically),
    /// so that the resumed run's rows follow on exactly. A file of an older version (without
    /// the collision columns) gets the current header and empty collision cells in its rows.
    pub fn resume(path: &Path, episodes: u64) -> Result<EpisodeLog> {
        let file = File::open(path).map_err(|e| Error::io("reading", path, e))?;
        let mut kept = String::new();
        let mut upgrade = false;
        for (i, line) in BufReader::new(file).lines().enumerate() {
            let line = line.map_err(|e| Error::io("reading", path, e))?;
            if i as u64 > episodes {
                break;
            }
            if i == 0 {
                if line != EPISODES_HEADER && line != EPISODES_HEADER_V1 {
                    return Err(Error::Checkpoint { path: path.into(), message: format!("unexpected header `{line}`") });
                }
                upgrade = line == EPISODES_HEADER_V1;
                kept.push_str(EPISODES_HEADER);
            } else {
                kept.push_str(&line);
                if upgrade {
                    kept.push_str(",,,");
                }
            }
            kept.push('\n');
        }
        let rows = kept.lines().count().saturating_sub(1) as u64;
        if rows < episodes {
            return Err(Error::Checkpoint {
                path: path.into(),
                message: format!("has {rows} episode rows but the checkpoint is at episode {episodes}"),
            });
        }
        crate::fsutil::atomic_write(path, kept.as_bytes())?;
        Self::append_to(path)
    }

    fn append_to(path: &Path) -> Result<EpisodeLog> {
        let file = OpenOptions::new().append(true).open(path).map_err(|e| Error::io("opening", path, e))?;
        Ok(EpisodeLog { path: path.to_path_buf(), file })
    }

    /// Appends one row.
    pub fn write(&mut self, row: &EpisodeRow) -> Result<()> {
        writeln!(self.file, "{}", row.to_csv()).map_err(|e| Error::io("writing", &self.path, e))?;
        self.file.flush().map_err(|e| Error::io("writing", &self.path, e))
    }

    /// Forces the rows to disk (before a checkpoint refers to them).
    pub fn sync(&mut self) -> Result<()> {
        self.file.sync_data().map_err(|e| Error::io("syncing", &self.path, e))
    }
}

/// How run directory `run` ended, from its `summary.json`'s `stopped` (`"budget"` when it
/// finished its budget); the reason there is none to read otherwise (no file: still training,
/// or killed).
pub fn how_stopped(run: &Path) -> std::result::Result<String, String> {
    let path = run.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|_| "no summary.json (still training, or stopped by a kill)".to_string())?;
    let summary: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("{} does not parse ({e})", path.display()))?;
    summary["stopped"].as_str().map(str::to_string).ok_or_else(|| format!("{} has no `stopped`", path.display()))
}

/// `summary.json` (docs/FORMATS.md), plus the learner throughput and how the run ended.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Config name (`simple_rainbow`).
    pub config: String,
    /// `d3qn` or `rainbow`.
    pub algo: String,
    /// Reward function name.
    pub reward: String,
    /// Training world.
    pub world: String,
    /// Run seed.
    pub seed: u64,
    /// Episodes completed.
    pub episodes: u64,
    /// Of those, episodes that began during the random warm-up.
    pub warmup_episodes: u64,
    /// Env steps taken.
    pub env_steps: u64,
    /// Learner steps taken.
    pub learner_steps: u64,
    /// Wall time of the whole run (all sessions), seconds.
    pub wall_time_s: f64,
    /// env_steps / wall_time_s, the whole training loop included.
    pub env_steps_per_s: f64,
    /// learner_steps / wall_time_s.
    pub learner_steps_per_s: f64,
    /// Collision % over the last `rolling_window` episodes.
    pub final_collision_pct: f64,
    /// Goal % over the last `rolling_window` episodes.
    pub final_goal_pct: f64,
    /// Mean return over the last `rolling_window` episodes.
    pub final_mean_return: f64,
    /// Episodes in those rolling figures.
    pub rolling_window: usize,
    /// `"budget"`, `"interrupted"` or `"non-finite: ..."`.
    pub stopped: String,
    /// The depth renderer used.
    pub renderer: String,
}

impl Summary {
    /// Writes it atomically as pretty JSON.
    pub fn write(&self, path: &Path) -> Result<()> {
        let json = serde_json::to_vec_pretty(self).map_err(|e| Error::Argument(format!("serialising summary: {e}")))?;
        crate::fsutil::atomic_write(path, &json)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(i: u64) -> EpisodeRow {
        EpisodeRow {
            episode: i,
            env_steps: 10 * (i + 1),
            ret: -9.5,
            length: 10,
            collided: true,
            goal_reached: false,
            mean_loss: (i > 0).then_some(0.25),
            exploration: 1.0,
            wall_time_s: 1.5,
            steps_per_s: 100.0,
            collision: (i == 1).then_some(CollisionPoint { bearing_deg: -12.0, range_m: 0.25, in_fov: true }),
        }
    }

    #[test]
    fn csv_rows_and_resume_truncation() {
        assert_eq!(row(0).to_csv(), "0,10,-9.5,10,1,0,,1,1.500,100.0,,,");
        assert_eq!(row(1).to_csv(), "1,20,-9.5,10,1,0,0.25,1,1.500,100.0,-12,0.25,1");
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("episodes.csv");
        let mut log = EpisodeLog::create(&path).unwrap();
        for i in 0..5 {
            log.write(&row(i)).unwrap();
        }
        drop(log);
        let mut log = EpisodeLog::resume(&path, 3).unwrap();
        log.write(&row(3)).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 5, "{text}");
        assert!(text.lines().last().unwrap().starts_with("3,40,"));
        assert!(EpisodeLog::resume(&path, 9).is_err(), "fewer rows than the checkpoint claims");
    }
}

#[cfg(test)]
mod upgrade_tests {
    use super::*;

    #[test]
    fn resuming_a_file_without_collision_columns_pads_its_rows() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("episodes.csv");
        std::fs::write(&path, format!("{EPISODES_HEADER_V1}\n0,10,-9.5,10,1,0,,1,1.500,100.0\n1,20,-9.5,10,1,0,,1,1.500,100.0\n")).unwrap();
        drop(EpisodeLog::resume(&path, 1).unwrap());
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text, format!("{EPISODES_HEADER}\n0,10,-9.5,10,1,0,,1,1.500,100.0,,,\n"));
    }
}
