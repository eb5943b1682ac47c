//! Reading what `navrl train` and `navrl eval` wrote (docs/FORMATS.md).
//!
//! Everything is validated on the way in, with file and line in the error, so
//! that the drawing code can trust its input.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::csv::Table;
use crate::error::{Error, Result};

/// One training episode: a row of `episodes.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// 0-based episode index.
    pub episode: u64,
    /// Total env steps after this episode.
    pub env_steps: u64,
    /// Undiscounted return.
    pub ret: f64,
    /// Steps in the episode.
    pub length: f64,
    /// Whether it ended in a collision.
    pub collided: bool,
    /// Whether it reached the goal.
    pub goal_reached: bool,
    /// Mean learner loss over the episode's learner steps; `None` before learning starts.
    pub mean_loss: Option<f64>,
    /// Bearing of the nearest obstacle at the first collision, degrees (0 ahead, counter-clockwise
    /// positive); `None` without a collision or in files from before the column.
    pub collision_bearing_deg: Option<f64>,
    /// Whether the camera's field of view held that bearing.
    pub collision_in_fov: Option<bool>,
}

/// The fields of `summary.json` the report uses (the file has more).
#[derive(Debug, Clone, Deserialize, PartialEq)]
pub struct Summary {
    /// Config name, e.g. `simple_rainbow`: runs with the same one are seeds of one experiment.
    pub config: String,
    /// `d3qn` or `rainbow`.
    #[serde(default)]
    pub algo: String,
    /// Reward name (`simple`, `behaviour`, `negative`, `positive`).
    #[serde(default)]
    pub reward: String,
    /// Training world.
    #[serde(default)]
    pub world: String,
    /// Training seed.
    pub seed: u64,
    /// Wall-clock seconds of the run.
    #[serde(default)]
    pub wall_time_s: Option<f64>,
    /// Mean env steps per second.
    #[serde(default)]
    pub env_steps_per_s: Option<f64>,
}

/// A training run directory, read.
#[derive(Debug, Clone)]
pub struct Run {
    /// The run directory.
    pub dir: PathBuf,
    /// Config name (from `summary.json`, else from the directory name).
    pub config: String,
    /// Seed, when `summary.json` exists.
    pub seed: Option<u64>,
    /// `summary.json`, absent while a run is still going.
    pub summary: Option<Summary>,
    /// Episodes in order.
    pub episodes: Vec<Episode>,
    /// Rows of `diagnostics.csv`; empty for runs without the file (older versions).
    pub diagnostics: Vec<Diagnostics>,
    /// Notes for the report (e.g. a torn last line skipped).
    pub notes: Vec<String>,
}

/// One row of `diagnostics.csv`: means over a block of learner steps (docs/FORMATS.md).
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnostics {
    /// Last learner step of the block.
    pub learner_step: u64,
    /// Mean loss (Rainbow: cross-entropy; D3QN: Huber).
    pub loss_ce: f64,
    /// Rainbow's mean KL(m ‖ p); `None` for D3QN.
    pub loss_kl: Option<f64>,
    /// Mean gradient L2 norm before clipping.
    pub grad_norm: f64,
    /// Largest gradient norm of the block.
    pub grad_norm_max: f64,
    /// Mean Q of the taken actions.
    pub q_mean: f64,
    /// Largest Q of the taken actions.
    pub q_max: f64,
    /// Mean PER importance weight.
    pub is_weight_mean: f64,
    /// Smallest PER importance weight.
    pub is_weight_min: f64,
    /// Mean |σ| of the noisy layers; `None` for D3QN.
    pub sigma_mean_abs: Option<f64>,
}

/// Columns of `diagnostics.csv` the report needs (the file has more).
pub const DIAGNOSTICS_COLUMNS: [&str; 10] = [
    "learner_step",
    "loss_ce",
    "loss_kl",
    "grad_norm",
    "grad_norm_max",
    "q_mean",
    "q_max",
    "is_weight_mean",
    "is_weight_min",
    "sigma_mean_abs",
];

/// Reads `diagnostics.csv` (a torn last line is skipped with a note).
pub fn read_diagnostics(path: &Path, notes: &mut Vec<String>) -> Result<Vec<Diagnostics>> {
    let table = Table::read(path, &DIAGNOSTICS_COLUMNS)?;
    if let Some(line) = table.torn_last_line {
        notes.push(format!("{}:{line}: incomplete last row skipped (run still writing?)", path.display()));
    }
    let c: Vec<usize> = DIAGNOSTICS_COLUMNS.iter().map(|n| table.column(n)).collect::<Result<_>>()?;
    let name = |i: usize| DIAGNOSTICS_COLUMNS[i];
    table
        .rows()
        .map(|row| {
            let f = |i: usize| row.f64(c[i], name(i));
            Ok(Diagnostics {
                learner_step: row.u64(c[0], name(0))?,
                loss_ce: f(1)?,
                loss_kl: row.opt_f64(c[2], name(2))?,
                grad_norm: f(3)?,
                grad_norm_max: f(4)?,
                q_mean: f(5)?,
                q_max: f(6)?,
                is_weight_mean: f(7)?,
                is_weight_min: f(8)?,
                sigma_mean_abs: row.opt_f64(c[9], name(9))?,
            })
        })
        .collect()
}

/// Column names of `episodes.csv`, in the order FORMATS.md writes them.
pub const EPISODE_COLUMNS: [&str; 10] =
    ["episode", "env_steps", "return", "length", "collided", "goal_reached", "mean_loss", "exploration", "wall_time_s", "steps_per_s"];

impl Run {
    /// Reads `dir/episodes.csv` and, when present, `dir/summary.json`.
    pub fn read(dir: &Path) -> Result<Run> {
        if !dir.is_dir() {
            return Err(Error::Argument(format!("run directory {} does not exist", dir.display())));
        }
        let csv_path = dir.join("episodes.csv");
        let table = Table::read(&csv_path, &EPISODE_COLUMNS)?;
        let mut notes = Vec::new();
        if let Some(line) = table.torn_last_line {
            notes.push(format!("{}:{line}: incomplete last row skipped (run still writing?)", csv_path.display()));
        }
        let c = |n: &str| table.column(n);
        let (ce, cs, cr, cl, cc, cg, cm) =
            (c("episode")?, c("env_steps")?, c("return")?, c("length")?, c("collided")?, c("goal_reached")?, c("mean_loss")?);
        // Later columns: files from before them lack them.
        let (cb, cf) = (c("collision_bearing_deg").ok(), c("collision_in_fov").ok());
        let mut episodes = Vec::with_capacity(table.len());
        for row in table.rows() {
            let ep = Episode {
                episode: row.u64(ce, "episode")?,
                env_steps: row.u64(cs, "env_steps")?,
                ret: row.f64(cr, "return")?,
                length: row.u64(cl, "length")? as f64,
                collided: row.flag(cc, "collided")?,
                goal_reached: row.flag(cg, "goal_reached")?,
                mean_loss: row.opt_f64(cm, "mean_loss")?,
                collision_bearing_deg: match cb {
                    Some(i) => row.opt_f64(i, "collision_bearing_deg")?,
                    None => None,
                },
                collision_in_fov: match cf {
                    Some(i) => row.opt_flag(i, "collision_in_fov")?,
                    None => None,
                },
            };
            if ep.episode != episodes.len() as u64 {
                return Err(Error::Invalid {
                    path: csv_path.clone(),
                    line: Some(row.line()),
                    field: "episode".into(),
                    message: format!("expected episode {}, found {}", episodes.len(), ep.episode),
                });
            }
            episodes.push(ep);
        }
        let diagnostics_path = dir.join("diagnostics.csv");
        let diagnostics = if diagnostics_path.exists() { read_diagnostics(&diagnostics_path, &mut notes)? } else { Vec::new() };
        let summary_path = dir.join("summary.json");
        let summary: Option<Summary> = if summary_path.exists() { Some(read_json(&summary_path)?) } else { None };
        let config = match &summary {
            Some(s) => s.config.clone(),
            None => {
                notes.push(format!("{}: no summary.json; config name taken from the directory name", dir.display()));
                config_from_dir_name(dir)
            }
        };
        Ok(Run { dir: dir.to_path_buf(), config, seed: summary.as_ref().map(|s| s.seed), summary, episodes, diagnostics, notes })
    }

    /// A short label: the config and the seed.
    pub fn label(&self) -> String {
        match self.seed {
            Some(s) => format!("{} (seed {s})", self.config),
            None => self.config.clone(),
        }
    }
}

/// `simple_rainbow-20261213T001500` -> `simple_rainbow`: the part before the
/// first `-` that is followed by a digit (config names use underscores).
pub fn config_from_dir_name(dir: &Path) -> String {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let bytes = name.as_bytes();
    for (i, b) in bytes.iter().enumerate() {
        if *b == b'-' && bytes.get(i + 1).is_some_and(|d| d.is_ascii_digit()) {
            return name[..i].to_string();
        }
    }
    name
}

/// Reads a JSON file into `T`, with the file, line and column on error.
pub fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io("reading", path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })
}

/// One action's count in an evaluation.
#[derive(Debug, Clone, Deserialize, PartialEq)]
pub struct ActionCount {
    /// Action index.
    pub index: usize,
    /// Linear velocity, m/s.
    pub v: f64,
    /// Angular velocity, rad/s.
    pub omega: f64,
    /// Times chosen.
    pub count: u64,
}

/// One start's row of an evaluation's `per_start`.
#[derive(Debug, Clone, Deserialize, PartialEq)]
pub struct StartRow {
    /// Index into the world's starts.
    pub start: usize,
    /// Listed pose, m and °.
    pub x: f64,
    /// See `x`.
    pub y: f64,
    /// See `x`.
    pub yaw_deg: f64,
    /// Episodes from this start.
    pub episodes: usize,
    /// Collision %, and its 95 % Wilson interval.
    pub collision_pct: f64,
    /// See `collision_pct`.
    pub collision_ci95: [f64; 2],
    /// Goal %, and its 95 % Wilson interval.
    pub goal_pct: f64,
    /// See `goal_pct`.
    pub goal_ci95: [f64; 2],
}

/// An evaluation JSON (`navrl eval --json` / `eval.json`).
#[derive(Debug, Clone, Deserialize, PartialEq)]
pub struct Eval {
    /// Agent name (usually the config name); `baseline` for the classical planner.
    pub agent: String,
    /// `d3qn`, `rainbow` or `baseline`.
    pub policy: String,
    /// Evaluation world.
    pub world: String,
    /// Episodes evaluated.
    pub episodes: u64,
    /// Evaluation seed.
    #[serde(default)]
    pub seed: Option<u64>,
    /// Collision rate, %.
    pub collision_pct: f64,
    /// Goal-reached rate, %.
    pub goal_pct: f64,
    /// Timeout rate, %.
    #[serde(default)]
    pub timeout_pct: Option<f64>,
    /// Mean steps per episode.
    pub avg_steps: f64,
    /// Mean path length, m.
    #[serde(default)]
    pub avg_path_length_m: Option<f64>,
    /// Success weighted by path length, for worlds with goals.
    #[serde(default)]
    pub spl: Option<f64>,
    /// Action distribution; empty for a continuous-command policy (the baseline).
    #[serde(default)]
    pub actions: Vec<ActionCount>,
    /// Trajectories file, relative to the JSON.
    #[serde(default)]
    pub trajectories_csv: Option<String>,
    /// How an agent acted (`greedy`, `noisy`, `epsilon=E`; `-` or absent for other policies).
    #[serde(default)]
    pub act: Option<String>,
    /// The other checkpoints of an ensemble evaluation (`navrl eval --checkpoint A B ...`).
    #[serde(default)]
    pub ensemble: Vec<String>,
    /// How that ensemble chose: `mean-q` (also when absent, as in files before the rule was
    /// recorded) or `vote`.
    #[serde(default)]
    pub ensemble_rule: Option<String>,
    /// 95 % Wilson interval of `collision_pct` over the episodes (absent in older files).
    #[serde(default)]
    pub collision_ci95: Option<[f64; 2]>,
    /// 95 % Wilson interval of `goal_pct`.
    #[serde(default)]
    pub goal_ci95: Option<[f64; 2]>,
    /// Results per start pose (absent in older files).
    #[serde(default)]
    pub per_start: Vec<StartRow>,
    /// Predicted against realised returns, when the evaluation measured them (absent or null: none).
    #[serde(default)]
    pub calibration: Option<Calibration>,
    /// The laser arc that counted a collision, ° (absent in older files: the whole ring).
    #[serde(default)]
    pub collision_arc_deg: Option<f32>,
    /// A procedural world's layouts: `suite` or `training` (the run's own; absent: a fixed world or an older file).
    #[serde(default)]
    pub layouts: Option<String>,
    /// The JSON file this was read from (not in the file).
    #[serde(skip)]
    pub path: PathBuf,
    /// The validation world its checkpoint was chosen on, when reported as the run's chosen
    /// checkpoint (`navrl report --selected`; not in the file).
    #[serde(skip)]
    pub chosen_on: Option<String>,
}

impl Eval {
    /// Reads an evaluation JSON and checks its percentages.
    pub fn read(path: &Path) -> Result<Eval> {
        let mut eval: Eval = read_json(path)?;
        eval.path = path.to_path_buf();
        for (field, v) in [("collision_pct", eval.collision_pct), ("goal_pct", eval.goal_pct)] {
            if !(0.0..=100.0).contains(&v) {
                return Err(Error::Invalid {
                    path: path.to_path_buf(),
                    line: None,
                    field: field.into(),
                    message: format!("{v} is not a percentage in [0, 100]"),
                });
            }
        }
        Ok(eval)
    }

    /// The name a table row and a chart show: the agent, with its act mode when not greedy and
    /// its collision arc when not the whole ring (a different count, so a different row).
    pub fn label(&self) -> String {
        let mut label = match self.act.as_deref() {
            None | Some("-") | Some("greedy") => self.agent.clone(),
            Some(mode) => format!("{} ({mode})", self.agent),
        };
        let vote = self.ensemble_rule.as_deref() == Some(crate::eval::EnsembleRule::Vote.name());
        if !self.ensemble.is_empty() {
            let how = if vote { "vote" } else { "mean Q" };
            label += &format!(" ({how} of {} checkpoints)", self.ensemble.len() + 1);
        } else if vote {
            // One checkpoint of an `[agent] ensemble` run, its networks voting.
            label += " (its networks voting)";
        }
        if let Some(arc) = self.collision_arc_deg.filter(|&a| a < 360.0) {
            label += &format!(" (collisions on a {arc}° arc)");
        }
        if let Some(world) = &self.chosen_on {
            label += &format!(" (checkpoint chosen on {world})");
        }
        label
    }

    /// Whether this evaluation replayed the layouts its agent trained on (`navrl eval --layouts training`).
    pub fn on_training_layouts(&self) -> bool {
        self.layouts.as_deref() == Some("training")
    }

    /// Whether this is the classical baseline rather than a learned agent.
    pub fn is_baseline(&self) -> bool {
        self.policy == "baseline"
    }

    /// The trajectories file, resolved against the JSON's directory.
    pub fn trajectories_path(&self) -> Option<PathBuf> {
        let rel = self.trajectories_csv.as_ref()?;
        Some(self.path.parent().unwrap_or(Path::new(".")).join(rel))
    }
}

/// How well an agent's values predict its returns: the `calibration` object of an evaluation JSON.
#[derive(Debug, Clone, Deserialize, PartialEq)]
pub struct Calibration {
    /// Discount of the realised returns.
    pub gamma: f64,
    /// Mean predicted value of the start states.
    pub mean_predicted: f64,
    /// Mean discounted return obtained.
    pub mean_realised: f64,
    /// mean_predicted − mean_realised.
    pub mean_difference: f64,
    /// One entry per evaluated episode.
    #[serde(default)]
    pub episodes: Vec<CalibrationEpisode>,
}

/// One episode of a [`Calibration`].
#[derive(Debug, Clone, Deserialize, PartialEq)]
pub struct CalibrationEpisode {
    /// Episode index.
    pub episode: u64,
    /// Start index in the world's list.
    #[serde(default)]
    pub start: Option<u64>,
    /// The agent's value of the start state.
    pub predicted: f64,
    /// The discounted return actually obtained.
    pub realised: f64,
}

/// One evaluation episode's path.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Episode index.
    pub episode: u64,
    /// Poses (x, y), m, from the start pose on.
    pub points: Vec<(f64, f64)>,
    /// Whether a collision happened in the episode.
    pub collided: bool,
    /// Index in `points` of the first pose flagged as colliding (episodes in
    /// worlds where a collision does not end the episode go on after it).
    pub first_collision: Option<usize>,
    /// Whether the goal was reached.
    pub goal_reached: bool,
    /// The episode's goal, for worlds with goals.
    pub goal: Option<(f64, f64)>,
}

/// Column names of the trajectories CSV.
pub const TRAJECTORY_COLUMNS: [&str; 10] = ["episode", "step", "x", "y", "yaw", "action", "collided", "goal_reached", "goal_x", "goal_y"];

/// Reads a trajectories CSV into per-episode paths, in episode order of appearance.
pub fn read_trajectories(path: &Path) -> Result<Vec<Trajectory>> {
    let table = Table::read(path, &TRAJECTORY_COLUMNS)?;
    let c = |n: &str| table.column(n);
    let (ce, cs, cx, cy, cc, cg, cgx, cgy) =
        (c("episode")?, c("step")?, c("x")?, c("y")?, c("collided")?, c("goal_reached")?, c("goal_x")?, c("goal_y")?);
    let mut out: Vec<Trajectory> = Vec::new();
    for row in table.rows() {
        let episode = row.u64(ce, "episode")?;
        let step = row.u64(cs, "step")?;
        let p = (row.f64(cx, "x")?, row.f64(cy, "y")?);
        let goal = match (row.opt_f64(cgx, "goal_x")?, row.opt_f64(cgy, "goal_y")?) {
            (Some(x), Some(y)) => Some((x, y)),
            _ => None,
        };
        let (collided, reached) = (row.flag(cc, "collided")?, row.flag(cg, "goal_reached")?);
        let continues = out.last().is_some_and(|t| t.episode == episode);
        if continues {
            let t = out.last_mut().expect("checked above");
            if step as usize != t.points.len() {
                return Err(Error::Invalid {
                    path: path.to_path_buf(),
                    line: Some(row.line()),
                    field: "step".into(),
                    message: format!("expected step {} of episode {episode}, found {step}", t.points.len()),
                });
            }
            t.points.push(p);
            if collided && !t.collided {
                t.first_collision = Some(t.points.len() - 1);
            }
            t.collided |= collided;
            t.goal_reached |= reached;
        } else {
            if step != 0 {
                return Err(Error::Invalid {
                    path: path.to_path_buf(),
                    line: Some(row.line()),
                    field: "step".into(),
                    message: format!("episode {episode} starts at step {step}; expected 0 (the start pose)"),
                });
            }
            let first_collision = collided.then_some(0);
            out.push(Trajectory { episode, points: vec![p], collided, first_collision, goal_reached: reached, goal });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectories_split_by_episode_and_mark_the_first_collision() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        let rows = "episode,step,x,y,yaw,action,collided,goal_reached,goal_x,goal_y\n\
                    0,0,0,0,0,,0,0,1,2\n0,1,0.1,0,0,3,1,0,1,2\n0,2,0.1,0,0,3,1,0,1,2\n0,3,0.2,0,0,3,0,1,1,2\n\
                    4,0,5,5,0,,0,0,,\n";
        std::fs::write(&path, rows).unwrap();
        let t = read_trajectories(&path).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!((t[0].points.len(), t[0].first_collision, t[0].collided, t[0].goal_reached), (4, Some(1), true, true));
        assert_eq!(t[0].goal, Some((1.0, 2.0)));
        assert_eq!((t[1].episode, t[1].points.clone(), t[1].first_collision, t[1].goal), (4, vec![(5.0, 5.0)], None, None));
    }

    #[test]
    fn config_name_from_directory() {
        assert_eq!(config_from_dir_name(Path::new("runs/simple_rainbow-20261213T001500")), "simple_rainbow");
        assert_eq!(config_from_dir_name(Path::new("runs/simple_rainbow_l-2026-12-13")), "simple_rainbow_l");
        assert_eq!(config_from_dir_name(Path::new("runs/simple_d3qn_reduced")), "simple_d3qn_reduced");
    }
}
