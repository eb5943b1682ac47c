//! Draws every figure and assembles `report.md` around them.

use std::fmt::Write as _;
use std::path::Path;

use plotters::style::RGBColor;

use super::actions::{pool, ActionFigure};
use super::curves::{group_runs, CurveFigure, Group, Metric, OverviewFigure, XAxis};
use super::data::{read_trajectories, Eval, Run};
use super::diagnostics::{BearingFigure, CalibrationFigure, DiagnosticsFigure};
use super::figure::{self, save, FigureFiles, BASELINE};
use super::maps::{MapFigure, MapSeries};
use super::stats::moving_average;
use super::tables::build_tables;
use super::{slug, ReportOptions, ReportSummary};
use crate::error::Result;
use crate::fsutil::atomic_write;

/// Colour of an agent everywhere in the report: the colour of its config's
/// training curve when the config was also given as a run, black for the baseline.
struct Colours {
    names: Vec<String>,
}

impl Colours {
    fn index(&mut self, name: &str) -> usize {
        match self.names.iter().position(|n| n == name) {
            Some(i) => i,
            None => {
                self.names.push(name.to_string());
                self.names.len() - 1
            }
        }
    }

    fn of(&mut self, e: &Eval) -> RGBColor {
        if e.is_baseline() {
            BASELINE
        } else {
            figure::colour(self.index(&e.agent))
        }
    }
}

fn img(md: &mut String, alt: &str, f: &FigureFiles) {
    let name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let _ = writeln!(md, "![{alt}]({})\n\n[SVG]({})\n", name(&f.png), name(&f.svg));
}

fn last_window_rate(eps: &[super::data::Episode], window: usize, f: impl Fn(&super::data::Episode) -> f64) -> String {
    let v: Vec<Option<f64>> = eps.iter().map(|e| Some(f(e))).collect();
    moving_average(&v, window).last().copied().flatten().map_or("–".into(), |x| format!("{x:.1}"))
}

pub(super) fn build(runs: &[Run], evals: &[Eval], out: &Path, opts: &ReportOptions) -> Result<ReportSummary> {
    let mut figures = Vec::new();
    let mut notes: Vec<String> = runs.iter().flat_map(|r| r.notes.iter().cloned()).collect();
    let mut md = String::from("# navrl report\n\n");
    let groups = group_runs(runs);
    let mut colours = Colours { names: groups.iter().map(|g| g.config.clone()).collect() };

    if !runs.is_empty() {
        md += &runs_section(runs, opts.window);
        md += &curves_section(&groups, runs, out, opts, &mut figures)?;
        md += &diagnostics_section(runs, out, &mut colours, &mut figures)?;
    }
    if !evals.is_empty() {
        md += "## Evaluations\n\n";
        let _ = writeln!(
            md,
            "Evaluation results, one table per world, in the paper's form (agent, rate, average steps) with \
             the paper's own numbers beside navrl's; an agent evaluated in another act mode than greedy \
             (noisy, epsilon) has a row of its own. Where an agent has several evaluations (one per training seed) \
             a cell shows their interquartile mean (mean of the middle 50 %) and, in brackets, a 95 % \
             percentile-bootstrap interval over the seeds ({} resamples, seed {}); a single evaluation shows, in \
             brackets, the 95 % Wilson score interval over its episodes. The `interval` column says which.\n",
            opts.bootstrap_resamples, opts.bootstrap_seed
        );
        for table in build_tables(evals, opts.bootstrap_resamples, opts.bootstrap_seed) {
            let _ = writeln!(md, "### World `{}`\n\n{}", table.world, table.markdown());
            let here: Vec<&Eval> = evals.iter().filter(|e| e.world == table.world).collect();
            if let Some(fig) = super::starts::StartsFigure::of(&table.world, table.rate, &here, |e| colours.index(&e.label())) {
                let f = save(&fig, out, &format!("starts_{}", slug(&table.world)))?;
                let _ = writeln!(
                    md,
                    "Per start ({} per start, seeds pooled, 95 % Wilson interval over the pooled episodes in brackets):\n\n{}",
                    table.rate.heading(),
                    fig.markdown(&here)
                );
                img(&mut md, &format!("per-start results in {}", table.world), &f);
                figures.push(f);
            }
            if let Some(f) = map_figure(&table.world, &here, out, opts, &mut colours, &mut notes)? {
                img(&mut md, &format!("trajectories in {}", table.world), &f);
                figures.push(f);
            }
            let mut agents: Vec<&str> = Vec::new();
            for e in &here {
                if !e.actions.is_empty() && !agents.contains(&e.agent.as_str()) {
                    agents.push(&e.agent);
                }
            }
            for agent in agents {
                let mine: Vec<&&Eval> = here.iter().filter(|e| e.agent == agent && !e.actions.is_empty()).collect();
                let episodes: u64 = mine.iter().map(|e| e.episodes).sum();
                let pooled = if mine.len() > 1 { format!(", pooled over {} evaluations", mine.len()) } else { String::new() };
                let fig = ActionFigure {
                    title: format!("Actions of {agent} in {} ({episodes} episodes{pooled})", table.world),
                    actions: pool(&mine.iter().map(|e| e.actions.as_slice()).collect::<Vec<_>>()),
                    colour: colours.index(agent),
                };
                let f = save(&fig, out, &format!("actions_{}_{}", slug(&table.world), slug(agent)))?;
                img(&mut md, &format!("action distribution of {agent} in {}", table.world), &f);
                figures.push(f);
            }
            md += &calibration_figures(&table.world, &here, out, &mut colours, &mut figures)?;
        }
        md += "Evaluation files:\n\n";
        for e in evals {
            let _ = writeln!(md, "- `{}`", e.path.display());
        }
        md += "\n";
    }
    if !notes.is_empty() {
        md += "## Notes\n\n";
        for n in &notes {
            let _ = writeln!(md, "- {n}");
        }
    }
    let report_md = out.join("report.md");
    atomic_write(&report_md, md.as_bytes())?;
    Ok(ReportSummary { out_dir: out.to_path_buf(), report_md, figures, notes })
}

fn runs_section(runs: &[Run], window: usize) -> String {
    let mut md = String::from("## Runs\n\n");
    md += &format!(
        "| run | config | seed | algo | reward | world | episodes | env steps | wall time (s) | env steps/s | \
         return (last {window}) | collision % (last {window}) | goal % (last {window}) |\n\
         |---|---|---:|---|---|---|---:|---:|---:|---:|---:|---:|---:|\n"
    );
    for r in runs {
        let s = r.summary.as_ref();
        let text = |f: fn(&super::data::Summary) -> &String| s.map(|s| f(s).clone()).unwrap_or_else(|| "–".into());
        let num = |v: Option<f64>, d: usize| v.map_or("–".into(), |v| format!("{v:.d$}"));
        let _ = writeln!(
            md,
            "| `{}` | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.dir.display(),
            r.config,
            r.seed.map_or("–".into(), |s| s.to_string()),
            text(|s| &s.algo),
            text(|s| &s.reward),
            text(|s| &s.world),
            r.episodes.len(),
            r.episodes.last().map_or(0, |e| e.env_steps),
            num(s.and_then(|s| s.wall_time_s), 0),
            num(s.and_then(|s| s.env_steps_per_s), 0),
            last_window_rate(&r.episodes, window, |e| e.ret),
            last_window_rate(&r.episodes, window, |e| if e.collided { 100.0 } else { 0.0 }),
            last_window_rate(&r.episodes, window, |e| if e.goal_reached { 100.0 } else { 0.0 }),
        );
    }
    md + "\n"
}

/// The metrics worth drawing: loss only once some run has learned, goals only for goal tasks.
fn metrics_for(runs: &[Run]) -> Vec<Metric> {
    let has_loss = runs.iter().any(|r| r.episodes.iter().any(|e| e.mean_loss.is_some()));
    let goal_task = runs.iter().any(|r| {
        r.episodes.iter().any(|e| e.goal_reached)
            || r.summary.as_ref().is_some_and(|s| s.reward == "negative" || s.reward == "positive" || s.world.starts_with("navigation"))
    });
    Metric::ALL
        .into_iter()
        .filter(|m| match m {
            Metric::Loss => has_loss,
            Metric::Goal => goal_task,
            _ => true,
        })
        .collect()
}

fn curves_section(groups: &[Group], runs: &[Run], out: &Path, opts: &ReportOptions, figures: &mut Vec<FigureFiles>) -> Result<String> {
    let metrics = metrics_for(runs);
    let mut md = String::from("## Training curves\n\n");
    let _ = writeln!(
        md,
        "Each curve is a {w}-episode trailing moving average (over the episodes so far for the first {w}), as in \
         the paper. Runs with the same config name are seeds of one experiment: the line is their mean and the \
         shaded band spans their minimum to maximum (drawn up to the shortest seed's length).{}\n",
        if metrics.contains(&Metric::Loss) { "" } else { " No run has learner steps yet, so there is no loss curve." },
        w = opts.window
    );
    let overview = OverviewFigure { metrics: metrics.clone(), groups: groups.to_vec(), window: opts.window };
    let f = save(&overview, out, "training_overview")?;
    img(&mut md, "training overview", &f);
    figures.push(f);
    for m in metrics {
        let fig = CurveFigure { metric: m, groups: groups.to_vec(), window: opts.window, x: XAxis::Episode };
        let f = save(&fig, out, m.stem())?;
        let _ = writeln!(md, "### {}\n", m.title());
        img(&mut md, m.title(), &f);
        figures.push(f);
    }
    // Sample efficiency: the same return against env steps, since configs
    // whose episodes last longer see more data per episode.
    let fig = CurveFigure { metric: Metric::Return, groups: groups.to_vec(), window: opts.window, x: XAxis::EnvSteps };
    let f = save(&fig, out, "train_return_env_steps")?;
    md += "### Return against env steps\n\n";
    img(&mut md, "return against env steps", &f);
    figures.push(f);
    Ok(md)
}

/// Per run: its diagnostics.csv against learner steps, and where its training collisions came
/// from. Runs without diagnostics.csv (older versions) or without collision bearings get neither.
fn diagnostics_section(runs: &[Run], out: &Path, colours: &mut Colours, figures: &mut Vec<FigureFiles>) -> Result<String> {
    let bearings_of = |r: &Run| -> Vec<(f64, bool)> {
        r.episodes.iter().filter_map(|e| e.collision_bearing_deg.map(|b| (b, e.collision_in_fov.unwrap_or(false)))).collect()
    };
    if runs.iter().all(|r| r.diagnostics.is_empty() && bearings_of(r).is_empty()) {
        return Ok(String::new());
    }
    let mut md = String::from(
        "## Learning diagnostics

",
    );
    md += "From each run's `diagnostics.csv` (docs/FORMATS.md): every point is a mean over a block of learner steps            (max/min: the extreme of the block), against the block's last learner step. The gradient norm is the            global L2 norm over all online parameters before any clipping; Q is the online net's value of the            batch's taken actions; KL = cross-entropy − entropy of the target distribution (Rainbow). The collision            histogram counts, per training episode with a collision, the bearing of the nearest laser beam at its            first collision; the shaded band is the depth camera's horizontal field of view.

";
    // The field of view does not depend on the image size.
    let half_fov_deg = (0.5 * crate::render::CameraModel::turtlebot(80, 64).hfov).to_degrees() as f64;
    for run in runs {
        let name = run.dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| run.config.clone());
        let colour = colours.index(&run.config);
        if !run.diagnostics.is_empty() {
            let fig = DiagnosticsFigure { title: format!("Learning diagnostics of {}", run.label()), rows: run.diagnostics.clone() };
            let f = save(&fig, out, &format!("diagnostics_{}", slug(&name)))?;
            let _ = writeln!(
                md,
                "### {}
",
                run.label()
            );
            img(&mut md, &format!("learning diagnostics of {}", run.label()), &f);
            figures.push(f);
        }
        let bearings = bearings_of(run);
        if !bearings.is_empty() {
            let fig = BearingFigure {
                title: format!("Where the training collisions of {} came from", run.label()),
                in_fov: bearings.iter().filter(|b| b.1).count(),
                bearings: bearings.iter().map(|b| b.0).collect(),
                half_fov_deg,
                colour,
            };
            let f = save(&fig, out, &format!("collision_bearings_{}", slug(&name)))?;
            img(&mut md, &format!("collision bearings of {}", run.label()), &f);
            figures.push(f);
        }
    }
    Ok(md)
}

/// Per agent with a `calibration` in its evaluations of `world` (seeds pooled): predicted
/// against realised returns.
fn calibration_figures(world: &str, evals: &[&Eval], out: &Path, colours: &mut Colours, figures: &mut Vec<FigureFiles>) -> Result<String> {
    let mut md = String::new();
    let mut agents: Vec<&str> = Vec::new();
    for e in evals {
        if e.calibration.as_ref().is_some_and(|c| !c.episodes.is_empty()) && !agents.contains(&e.agent.as_str()) {
            agents.push(&e.agent);
        }
    }
    for agent in agents {
        let calibrations: Vec<_> = evals.iter().filter(|e| e.agent == agent).filter_map(|e| e.calibration.clone()).collect();
        let pooled = if calibrations.len() > 1 { format!(" ({} evaluations pooled)", calibrations.len()) } else { String::new() };
        let fig = CalibrationFigure {
            title: format!("Value calibration of {agent} in {world}{pooled}"),
            calibrations,
            colour: colours.index(agent),
        };
        let f = save(&fig, out, &format!("calibration_{}_{}", slug(world), slug(agent)))?;
        img(&mut md, &format!("predicted against realised returns of {agent} in {world}"), &f);
        figures.push(f);
    }
    Ok(md)
}

fn map_figure(
    world: &str,
    evals: &[&Eval],
    out: &Path,
    opts: &ReportOptions,
    colours: &mut Colours,
    notes: &mut Vec<String>,
) -> Result<Option<FigureFiles>> {
    let mut series: Vec<MapSeries> = Vec::new();
    for e in evals {
        let Some(path) = e.trajectories_path() else { continue };
        if !path.is_file() {
            // Committed results keep eval.json but not the (large) trajectories beside it.
            notes.push(format!("{} on `{world}`: no {} beside its eval.json, so it is not on the map", e.label(), path.display()));
            continue;
        }
        let label = if e.is_baseline() { format!("{} (classical)", e.agent) } else { e.agent.clone() };
        if series.iter().any(|s| s.label == label) {
            continue; // one evaluation per agent on a map: more seeds would only hide each other
        }
        let mut paths = read_trajectories(&path)?;
        paths.truncate(opts.map_episodes);
        series.push(MapSeries { label, colour: colours.of(e), paths });
    }
    if series.is_empty() {
        return Ok(None);
    }
    let loaded = match (opts.world_loader)(world) {
        Ok(w) => Some(w),
        Err(err) => {
            notes.push(format!("map of `{world}` drawn without obstacles: {err}"));
            None
        }
    };
    let title = match &loaded {
        Some(_) => format!("Trajectories in {world} (first {} episodes per agent)", opts.map_episodes),
        None => format!("Trajectories in {world} (world not loaded)"),
    };
    let fig = MapFigure { title, world: loaded, series };
    Ok(Some(save(&fig, out, &format!("map_{}", slug(world)))?))
}
