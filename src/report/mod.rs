//! Reports: the paper's figures and tables for any set of runs and evaluations.
//!
//! [`write_report`] reads training run directories and evaluation JSONs
//! (docs/FORMATS.md) and writes, into one output directory, PNG + SVG figures
//! and a `report.md` that embeds them:
//!
//! - training curves (return, loss, collision %, steps, goal %) with the
//!   paper's 100-episode moving average, one curve per config, several seeds
//!   of a config as a mean line with a min–max band ([`curves`]);
//! - per world, a results table in the paper's form with the paper's numbers
//!   beside navrl's, IQM over seeds with a bootstrap CI ([`tables`]);
//! - per world, a to-scale trajectory map of every agent (and the baseline) ([`maps`]);
//! - per evaluation, the action distribution with (v, ω) labels ([`actions`]);
//! - per run, its learning diagnostics against learner steps and the bearings of its
//!   training collisions; per evaluation with a `calibration`, predicted against realised
//!   returns ([`diagnostics`]).
//!
//! Everything is deterministic: the same inputs give the same files.

pub mod actions;
pub mod csv;
pub mod curves;
pub mod data;
pub mod diagnostics;
pub mod figure;
pub mod maps;
mod markdown;
pub mod starts;
pub mod stats;
pub mod tables;

use std::path::{Path, PathBuf};

pub use data::{Eval, Run};
pub use figure::FigureFiles;
pub use maps::MapWorld;

use crate::error::{Error, Result};

/// Knobs of a report; [`ReportOptions::default`] is what `navrl report` uses.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    /// Moving-average window of the training curves, episodes (paper: 100).
    pub window: usize,
    /// Trajectories drawn per agent on a map (the first ones of its first evaluation).
    pub map_episodes: usize,
    /// Bootstrap resamples for the tables' 95 % intervals.
    pub bootstrap_resamples: usize,
    /// Seed of the bootstrap RNG (fixed, so that reports are reproducible).
    pub bootstrap_seed: u64,
    /// Tabulate each run's checkpoint that `navrl select` chose (its `select-<world>.json`)
    /// instead of its final checkpoint: that checkpoint's evaluations only, labelled with the
    /// validation world, whose own (selection-biased) rate is left out.
    pub selected: bool,
    /// Loads a world by name for the maps. Defaults to [`load_world`]; tests
    /// pass a constructed scene.
    pub world_loader: fn(&str) -> Result<MapWorld>,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            window: 100,
            map_episodes: 20,
            bootstrap_resamples: 2000,
            bootstrap_seed: 0,
            selected: false,
            world_loader: load_world,
        }
    }
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone)]
pub struct ReportSummary {
    /// The output directory.
    pub out_dir: PathBuf,
    /// `out_dir/report.md`.
    pub report_md: PathBuf,
    /// Every figure written (each as PNG and SVG).
    pub figures: Vec<FigureFiles>,
    /// Things the reader should know (skipped rows, worlds that could not be loaded...),
    /// also listed at the end of report.md.
    pub notes: Vec<String>,
}

/// Loads a world for a map through the simulator's world files
/// ([`crate::sim::World::load`]: `worlds/<name>.toml` here, else the shipped world).
pub fn load_world(name: &str) -> Result<MapWorld> {
    let w = crate::sim::World::load(name)?;
    Ok(MapWorld { name: w.name, scene: w.scene, starts: w.starts, goals: w.goals, goal_radius: w.rules.goal_radius })
}

/// Where `navrl report` writes by default: `RUN_DIR/figures` for one run
/// (the run directory's `figures/` of docs/FORMATS.md), else `./report`.
pub fn default_out_dir(runs: &[PathBuf]) -> PathBuf {
    match runs {
        [one] => one.join("figures"),
        _ => PathBuf::from("report"),
    }
}

/// Writes figures and `report.md` for `runs` (run directories) and `evals`
/// (evaluation JSON files) into `out`, with [`ReportOptions::default`].
///
/// Evaluation JSONs named `eval.json` anywhere under a run directory (up to
/// three levels down) are included too. Fails, naming the file and line, on
/// a missing or malformed input; never leaves a half-written file.
pub fn write_report(runs: &[PathBuf], evals: &[PathBuf], out: &Path) -> Result<ReportSummary> {
    write_report_with(runs, evals, out, &ReportOptions::default())
}

/// [`write_report`] with explicit options.
pub fn write_report_with(runs: &[PathBuf], evals: &[PathBuf], out: &Path, opts: &ReportOptions) -> Result<ReportSummary> {
    if runs.is_empty() && evals.is_empty() {
        return Err(Error::Argument("report: no run directories and no evaluation files given".into()));
    }
    let runs: Vec<Run> = runs.iter().map(|d| Run::read(d)).collect::<Result<_>>()?;
    // Each path with the validation world its checkpoint was chosen on (`--selected`).
    let mut eval_paths: Vec<(PathBuf, Option<String>)> = evals.iter().map(|p| (p.clone(), None)).collect();
    for run in &runs {
        let mut found = Vec::new();
        let chosen_on = if opts.selected {
            let (dir, world) = selected_checkpoint(&run.dir)?;
            find_evals(&dir, 3, &mut found);
            Some(world)
        } else {
            find_evals(&run.dir, 3, &mut found);
            None
        };
        eval_paths.extend(found.into_iter().map(|p| (p, chosen_on.clone())));
    }
    let mut seen = Vec::new();
    eval_paths.retain(|(p, _)| {
        let key = std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
        let fresh = !seen.contains(&key);
        seen.push(key);
        fresh
    });
    let mut evals = Vec::with_capacity(eval_paths.len());
    for (path, chosen_on) in &eval_paths {
        let mut eval = Eval::read(path)?;
        if chosen_on.as_deref() == Some(eval.world.as_str()) {
            continue; // the rate it was chosen by: the best of several, so biased upwards
        }
        eval.chosen_on = chosen_on.clone();
        evals.push(eval);
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io("creating directory", out, e))?;
    markdown::build(&runs, &evals, out, opts)
}

/// The checkpoint `navrl select` chose in `run` (a snapshot's directory, or the run's own for
/// its final checkpoint) and the validation world it was chosen on, from the run's one
/// `select-<world>.json`.
fn selected_checkpoint(run: &Path) -> Result<(PathBuf, String)> {
    #[derive(serde::Deserialize)]
    struct Candidate {
        checkpoint: PathBuf,
    }
    #[derive(serde::Deserialize)]
    struct Selection {
        world: String,
        chosen: usize,
        candidates: Vec<Candidate>,
    }
    let entries = std::fs::read_dir(run).map_err(|e| Error::io("reading directory", run, e))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_name().map(|n| n.to_string_lossy()).is_some_and(|n| n.starts_with("select-") && n.ends_with(".json")))
        .collect();
    files.sort();
    let file = match files.as_slice() {
        [one] => one,
        [] => {
            return Err(Error::Argument(format!(
                "{}: no select-<world>.json to report the chosen checkpoint of; run `navrl select --run {}` first, or report without --selected",
                run.display(),
                run.display()
            )))
        }
        several => {
            let names: Vec<String> = several.iter().filter_map(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned()).collect();
            return Err(Error::Argument(format!(
                "{}: several selections ({}); keep the one whose choice to report",
                run.display(),
                names.join(", ")
            )));
        }
    };
    let selection: Selection = data::read_json(file)?;
    let invalid = |message: String| Error::Invalid { path: file.clone(), line: None, field: "chosen".into(), message };
    let chosen = selection
        .candidates
        .get(selection.chosen)
        .ok_or_else(|| invalid(format!("{} is no index into its {} candidates", selection.chosen, selection.candidates.len())))?;
    // The recorded path is relative to where `navrl select` ran; its last part names the checkpoint.
    let name = chosen.checkpoint.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let dir = if crate::checkpoint::snapshot_episodes(&name).is_some() { run.join("checkpoints").join(&name) } else { run.to_path_buf() };
    if !dir.is_dir() {
        return Err(invalid(format!("the chosen checkpoint {} is not there", dir.display())));
    }
    Ok((dir, selection.world))
}

/// Appends `dir/**/eval.json` (to `depth` levels) to `out`, in sorted order.
fn find_evals(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        if p.is_dir() {
            // A report's own output and checkpoints never hold evaluations.
            let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            if depth > 0 && name != "checkpoints" && name != "figures" {
                find_evals(&p, depth - 1, out);
            }
        } else if p.file_name().is_some_and(|n| n == "eval.json") {
            out.push(p);
        }
    }
}

/// A file-name-safe version of `s`.
pub(crate) fn slug(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
}
