//! Training curves: the paper's "Return / Loss / Collision / Steps / Goals
//! Comparison" figures, one moving-averaged curve per config, seeds of one
//! config as a mean line with a shaded min–max band.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::data::{Episode, Run};
use super::figure::{colour, de, draw_legend, legend_width, size, text, tick, tick_si, DrawResult, Figure, GRID};
use super::stats::{band, moving_average, BandPoint};

/// A training metric drawn against the episode index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// Undiscounted episode return.
    Return,
    /// Mean learner loss of the episode.
    Loss,
    /// Collision rate, % of episodes.
    Collision,
    /// Steps per episode.
    Steps,
    /// Goal-reached rate, % of episodes.
    Goal,
}

impl Metric {
    /// All metrics, in the paper's order.
    pub const ALL: [Metric; 5] = [Metric::Return, Metric::Loss, Metric::Collision, Metric::Steps, Metric::Goal];

    /// The paper's panel title.
    pub fn title(self) -> &'static str {
        match self {
            Metric::Return => "Return Comparison",
            Metric::Loss => "Loss Comparison",
            Metric::Collision => "Collision Comparison",
            Metric::Steps => "Steps Comparison",
            Metric::Goal => "Goals Comparison",
        }
    }

    /// Y-axis description with units.
    pub fn y_label(self) -> &'static str {
        match self {
            Metric::Return => "return (sum of rewards)",
            Metric::Loss => "mean learner loss",
            Metric::Collision => "collisions (% of episodes)",
            Metric::Steps => "steps per episode",
            Metric::Goal => "goal reached (% of episodes)",
        }
    }

    /// File stem of the figure.
    pub fn stem(self) -> &'static str {
        match self {
            Metric::Return => "train_return",
            Metric::Loss => "train_loss",
            Metric::Collision => "train_collision",
            Metric::Steps => "train_steps",
            Metric::Goal => "train_goal",
        }
    }

    /// The per-episode value (a rate's 0/1 is scaled to %, so that its moving
    /// average reads directly as a percentage).
    pub fn value(self, e: &Episode) -> Option<f64> {
        match self {
            Metric::Return => Some(e.ret),
            Metric::Loss => e.mean_loss,
            Metric::Collision => Some(if e.collided { 100.0 } else { 0.0 }),
            Metric::Steps => Some(e.length),
            Metric::Goal => Some(if e.goal_reached { 100.0 } else { 0.0 }),
        }
    }

    fn fixed_range(self) -> Option<(f64, f64)> {
        match self {
            // A little past 0 and 100 so that a rate stuck at either is not hidden by the frame.
            Metric::Collision | Metric::Goal => Some((-2.0, 102.0)),
            _ => None,
        }
    }
}

/// What the x axis counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum XAxis {
    /// Episode index (the paper's choice).
    Episode,
    /// Env steps so far; for several seeds, their mean env-step count at each
    /// episode (the band is still over seeds at the same episode).
    EnvSteps,
}

impl XAxis {
    fn label(self) -> &'static str {
        match self {
            XAxis::Episode => "episode",
            XAxis::EnvSteps => "env steps (mean over seeds at each episode)",
        }
    }
}

/// The runs of one config: one curve (a band when there are several seeds).
#[derive(Debug, Clone)]
pub struct Group {
    /// Config name.
    pub config: String,
    /// Seeds, in input order (`None` for a run without summary.json).
    pub seeds: Vec<Option<u64>>,
    /// Index into the palette.
    pub colour: usize,
    /// The runs' episodes.
    pub runs: Vec<Vec<Episode>>,
}

impl Group {
    /// Legend label: the config and how many seeds.
    pub fn label(&self) -> String {
        match self.seeds.as_slice() {
            [Some(s)] => format!("{} (seed {s})", self.config),
            [_] => self.config.clone(),
            many => format!("{} ({} seeds)", self.config, many.len()),
        }
    }

    /// Per-episode mean/min/max over seeds of the `window`-episode moving average.
    pub fn curve(&self, metric: Metric, window: usize) -> Vec<Option<BandPoint>> {
        let per_seed: Vec<Vec<Option<f64>>> =
            self.runs.iter().map(|eps| moving_average(&eps.iter().map(|e| metric.value(e)).collect::<Vec<_>>(), window)).collect();
        band(&per_seed)
    }
}

/// Groups runs by config name, in order of first appearance.
pub fn group_runs(runs: &[Run]) -> Vec<Group> {
    let mut groups: Vec<Group> = Vec::new();
    for run in runs {
        match groups.iter_mut().find(|g| g.config == run.config) {
            Some(g) => {
                g.seeds.push(run.seed);
                g.runs.push(run.episodes.clone());
            }
            None => {
                let colour = groups.len();
                groups.push(Group { config: run.config.clone(), seeds: vec![run.seed], colour, runs: vec![run.episodes.clone()] })
            }
        }
    }
    groups
}

/// At most this many points per drawn series: the moving average is smooth,
/// and 25 000-episode runs would otherwise make multi-megabyte SVGs.
const MAX_POINTS: usize = 1500;

struct Prepared {
    label: String,
    colour: RGBColor,
    many: bool,
    points: Vec<(f64, BandPoint)>,
}

fn prepare(groups: &[Group], metric: Metric, window: usize, x: XAxis) -> Vec<Prepared> {
    groups
        .iter()
        .map(|g| {
            let curve = g.curve(metric, window);
            let xs: Vec<f64> = match x {
                XAxis::Episode => (0..curve.len()).map(|i| i as f64).collect(),
                XAxis::EnvSteps => {
                    (0..curve.len()).map(|i| g.runs.iter().map(|r| r[i].env_steps as f64).sum::<f64>() / g.runs.len() as f64).collect()
                }
            };
            let stride = curve.len().div_ceil(MAX_POINTS).max(1);
            let last = curve.len().saturating_sub(1);
            let points = curve
                .iter()
                .enumerate()
                .filter(|(i, _)| i % stride == 0 || *i == last)
                .filter_map(|(i, p)| p.map(|p| (xs[i], p)))
                .collect();
            Prepared { label: g.label(), colour: colour(g.colour), many: g.runs.len() > 1, points }
        })
        .collect()
}

/// Draws one metric's chart (no legend) into `area`.
fn draw_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    metric: Metric,
    series: &[Prepared],
    window: usize,
    compact: bool,
    x: XAxis,
) -> DrawResult {
    let x_max = series.iter().filter_map(|s| s.points.last().map(|p| p.0)).fold(1.0, f64::max);
    let (y_lo, y_hi) = metric.fixed_range().unwrap_or_else(|| {
        let lo = series.iter().flat_map(|s| s.points.iter().map(|p| p.1.min)).fold(f64::INFINITY, f64::min);
        let hi = series.iter().flat_map(|s| s.points.iter().map(|p| p.1.max)).fold(f64::NEG_INFINITY, f64::max);
        if !lo.is_finite() {
            return (0.0, 1.0);
        }
        let lo = if metric == Metric::Loss || metric == Metric::Steps { lo.min(0.0) } else { lo };
        let pad = ((hi - lo) * 0.05).max(1e-3 * hi.abs().max(1.0));
        (lo - if lo == 0.0 { 0.0 } else { pad }, hi + pad)
    });
    let title = if compact { metric.title().to_string() } else { format!("{} ({window}-episode moving average)", metric.title()) };
    let mut chart = ChartBuilder::on(area)
        .caption(title, text(if compact { size::AXIS + 1.0 } else { size::TITLE }))
        .margin(12)
        .x_label_area_size(if compact { 40 } else { 48 })
        .y_label_area_size(if compact { 64 } else { 78 })
        .build_cartesian_2d(0.0..x_max, y_lo..y_hi)
        .map_err(de)?;
    chart
        .configure_mesh()
        .x_desc(x.label())
        .y_desc(metric.y_label())
        .axis_desc_style(text(size::AXIS))
        .label_style(text(size::TICK))
        .max_light_lines(1)
        .light_line_style(GRID)
        .bold_line_style(GRID)
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(&tick_si)
        .y_label_formatter(&tick)
        .draw()
        .map_err(de)?;
    for s in series.iter().filter(|s| s.many && s.points.len() > 1) {
        let mut poly: Vec<(f64, f64)> = s.points.iter().map(|(x, p)| (*x, p.max)).collect();
        poly.extend(s.points.iter().rev().map(|(x, p)| (*x, p.min)));
        chart.draw_series(std::iter::once(Polygon::new(poly, s.colour.mix(0.22).filled()))).map_err(de)?;
    }
    for s in series {
        chart.draw_series(LineSeries::new(s.points.iter().map(|(x, p)| (*x, p.mean)), s.colour.stroke_width(2))).map_err(de)?;
    }
    Ok(())
}

/// One metric, full size, legend on the right.
pub struct CurveFigure {
    /// Which metric.
    pub metric: Metric,
    /// The configs' curves.
    pub groups: Vec<Group>,
    /// Moving-average window, episodes.
    pub window: usize,
    /// What the x axis counts.
    pub x: XAxis,
}

impl Figure for CurveFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let series = prepare(&self.groups, self.metric, self.window, self.x);
        draw_with_legend(root, &series, |area| draw_chart(area, self.metric, &series, self.window, false, self.x))
    }
}

/// All chosen metrics as panels of one figure with a shared legend.
pub struct OverviewFigure {
    /// Panels, in order.
    pub metrics: Vec<Metric>,
    /// The configs' curves.
    pub groups: Vec<Group>,
    /// Moving-average window, episodes.
    pub window: usize,
}

impl OverviewFigure {
    fn grid(&self) -> (u32, u32) {
        let cols = if self.metrics.len() <= 1 { 1 } else { 2 };
        (cols, (self.metrics.len() as u32).div_ceil(cols).max(1))
    }
}

impl Figure for OverviewFigure {
    fn size(&self) -> (u32, u32) {
        let (cols, rows) = self.grid();
        (cols * 560 + 260, rows * 380 + 50)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let prepared: Vec<Vec<Prepared>> = self.metrics.iter().map(|m| prepare(&self.groups, *m, self.window, XAxis::Episode)).collect();
        let Some(first) = prepared.first() else { return Ok(()) };
        // ab_glyph draws glyphs slightly above the text box: keep the title off the edge.
        let body = root
            .margin(8, 0, 0, 0)
            .titled(&format!("Training performance ({}-episode moving average)", self.window), text(size::TITLE))
            .map_err(de)?;
        draw_with_legend(&body, first, |area| {
            let (cols, rows) = self.grid();
            let panels = area.split_evenly((rows as usize, cols as usize));
            for ((panel, metric), series) in panels.iter().zip(&self.metrics).zip(&prepared) {
                draw_chart(panel, *metric, series, self.window, true, XAxis::Episode)?;
            }
            Ok(())
        })
    }
}

/// Splits off a legend panel at the right of `root`, sized to the labels, and
/// hands the rest to `body`.
fn draw_with_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    series: &[Prepared],
    body: impl FnOnce(&DrawingArea<DB, Shift>) -> DrawResult,
) -> DrawResult {
    let labels: Vec<String> = series.iter().map(|s| s.label.clone()).collect();
    let any_band = series.iter().any(|s| s.many);
    let title = if any_band { "config (band: min–max over seeds)" } else { "config" };
    let (w, _) = root.dim_in_pixel();
    let lw = legend_width(title, &labels).min(w / 2);
    let (chart, legend) = root.split_horizontally(w - lw);
    body(&chart)?;
    let entries: Vec<(String, RGBColor, bool)> = series.iter().map(|s| (s.label.clone(), s.colour, s.many)).collect();
    draw_legend(&legend.margin(40, 0, 0, 4), title, &entries)
}
