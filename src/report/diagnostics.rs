//! Learning diagnostics: a run's `diagnostics.csv` against learner steps (losses, gradient norm,
//! Q, importance weights, σ), the bearings of its training collisions against the camera's field
//! of view, and an evaluation's predicted against realised returns.

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::data::{Calibration, Diagnostics};
use super::figure::{colour, de, size, text, tick, tick_si, DrawResult, Figure, GRID};

/// One line of a panel.
struct Series {
    label: &'static str,
    colour: RGBColor,
    points: Vec<(f64, f64)>,
}

/// One chart of the diagnostics figure.
struct Panel {
    title: &'static str,
    y_label: &'static str,
    series: Vec<Series>,
}

/// At most this many points per line: a 500k-step run has 5000 rows.
const MAX_POINTS: usize = 1500;

/// The learning diagnostics of one run against learner steps, one panel per quantity.
pub struct DiagnosticsFigure {
    /// Title (names the run).
    pub title: String,
    /// The run's `diagnostics.csv` rows.
    pub rows: Vec<Diagnostics>,
}

impl DiagnosticsFigure {
    fn panels(&self) -> Vec<Panel> {
        let stride = self.rows.len().div_ceil(MAX_POINTS).max(1);
        let last = self.rows.len().saturating_sub(1);
        let kept: Vec<&Diagnostics> = self.rows.iter().enumerate().filter(|(i, _)| i % stride == 0 || *i == last).map(|(_, r)| r).collect();
        let line = |label, i: usize, f: &dyn Fn(&Diagnostics) -> Option<f64>| Series {
            label,
            colour: colour(i),
            points: kept.iter().filter_map(|r| f(r).map(|y| (r.learner_step as f64, y))).collect(),
        };
        let rainbow = self.rows.iter().any(|r| r.loss_kl.is_some());
        let panels = vec![
            Panel {
                title: "Loss",
                y_label: "mean loss per sample",
                series: vec![
                    line(if rainbow { "cross-entropy" } else { "Huber loss" }, 0, &|r| Some(r.loss_ce)),
                    line("KL (CE − H(target))", 1, &|r| r.loss_kl),
                ],
            },
            Panel {
                title: "Gradient norm (before clipping)",
                y_label: "global L2 norm",
                series: vec![line("block mean", 0, &|r| Some(r.grad_norm)), line("block max", 3, &|r| Some(r.grad_norm_max))],
            },
            Panel {
                title: "Q of the taken actions",
                y_label: "Q",
                series: vec![line("batch mean", 0, &|r| Some(r.q_mean)), line("max", 3, &|r| Some(r.q_max))],
            },
            Panel {
                title: "PER importance weights",
                y_label: "weight",
                series: vec![line("batch mean", 0, &|r| Some(r.is_weight_mean)), line("min", 2, &|r| Some(r.is_weight_min))],
            },
            Panel { title: "Noisy layers' σ", y_label: "mean |σ|", series: vec![line("mean |σ|", 4, &|r| r.sigma_mean_abs)] },
        ];
        panels
            .into_iter()
            .map(|mut p| {
                p.series.retain(|s| !s.points.is_empty());
                p
            })
            .filter(|p| !p.series.is_empty())
            .collect()
    }

    fn grid(&self) -> (u32, u32) {
        (2, (self.panels().len() as u32).div_ceil(2).max(1))
    }
}

impl Figure for DiagnosticsFigure {
    fn size(&self) -> (u32, u32) {
        let (cols, rows) = self.grid();
        (cols * 600, rows * 340 + 50)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let (cols, rows) = self.grid();
        // ab_glyph draws glyphs slightly above the text box: keep the title off the edge.
        let body = root.margin(8, 0, 0, 0).titled(&self.title, text(size::TITLE)).map_err(de)?;
        let areas = body.split_evenly((rows as usize, cols as usize));
        for (area, panel) in areas.iter().zip(self.panels()) {
            draw_panel(area, &panel)?;
        }
        Ok(())
    }
}

/// Swatches and labels in a row across the top of `area` (the panel's own strip: no data hidden).
fn draw_inline_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, entries: &[(&str, RGBColor)]) -> DrawResult {
    let mut x = 80;
    for (label, c) in entries {
        area.draw(&PathElement::new(vec![(x, 11), (x + 24, 11)], c.stroke_width(3))).map_err(de)?;
        area.draw(&Text::new(label.to_string(), (x + 30, 3), text(size::TICK))).map_err(de)?;
        x += 30 + super::figure::text_width(label, size::TICK) as i32 + 24;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> DrawResult {
    let (_, h) = area.dim_in_pixel();
    let (chart_area, legend) = area.split_vertically(h.saturating_sub(24));
    let xs = p.series.iter().flat_map(|s| s.points.iter().map(|q| q.0));
    let x_max = xs.fold(1.0, f64::max);
    let ys: Vec<f64> = p.series.iter().flat_map(|s| s.points.iter().map(|q| q.1)).collect();
    let (lo, hi) = ys.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| (a.min(y), b.max(y)));
    let pad = ((hi - lo) * 0.05).max(1e-6 * hi.abs().max(lo.abs()).max(1e-9));
    let mut chart = ChartBuilder::on(&chart_area)
        .caption(p.title, text(size::AXIS + 1.0))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x_max, (lo - pad)..(hi + pad))
        .map_err(de)?;
    chart
        .configure_mesh()
        .x_desc("learner step")
        .y_desc(p.y_label)
        .axis_desc_style(text(size::AXIS))
        .label_style(text(size::TICK))
        .max_light_lines(1)
        .light_line_style(GRID)
        .bold_line_style(GRID)
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&tick_si)
        .y_label_formatter(&|v| fine_tick(*v, hi - lo))
        .draw()
        .map_err(de)?;
    for s in &p.series {
        chart.draw_series(LineSeries::new(s.points.iter().copied(), s.colour.stroke_width(2))).map_err(de)?;
        if s.points.len() == 1 {
            chart.draw_series(std::iter::once(Circle::new(s.points[0], 3, s.colour.filled()))).map_err(de)?;
        }
    }
    let entries: Vec<(&str, RGBColor)> = p.series.iter().map(|s| (s.label, s.colour)).collect();
    draw_inline_legend(&legend, &entries)
}

/// A tick label with enough decimals to tell ticks `span / 6` apart (σ moves in the 4th digit),
/// trailing zeros dropped.
fn fine_tick(v: f64, span: f64) -> String {
    let step = (span / 6.0).abs();
    if step.is_nan() || step <= 0.0 || step >= 0.5 {
        return tick(&v);
    }
    let decimals = ((-step.log10()).ceil() as usize + 1).min(9);
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// Width of the bearing histogram's bins, degrees.
pub const BEARING_BIN_DEG: f64 = 10.0;

/// Collisions per bearing bin: bins of [`BEARING_BIN_DEG`] centred on its multiples, −170 … 180
/// (the ±180° bin holds the bearings near straight behind from both sides).
pub fn bearing_histogram(bearings: &[f64]) -> Vec<(f64, usize)> {
    let n = (360.0 / BEARING_BIN_DEG).round() as usize;
    let mut counts = vec![0usize; n];
    for &b in bearings {
        let k = (b / BEARING_BIN_DEG).round() as i64;
        // Centres −170 … 180 map to 0 … n−1; −180 is the same bin as 180.
        let i = (k + n as i64 / 2 - 1).rem_euclid(n as i64) as usize;
        counts[i] += 1;
    }
    counts.into_iter().enumerate().map(|(i, c)| ((i as f64 + 1.0) * BEARING_BIN_DEG - 180.0, c)).collect()
}

/// Where a run's training collisions came from: a histogram of the nearest obstacle's bearing at
/// each episode's first collision, with the camera's horizontal field of view shaded.
pub struct BearingFigure {
    /// Title (names the run).
    pub title: String,
    /// Bearings, degrees in (−180, 180], 0 ahead, counter-clockwise positive.
    pub bearings: Vec<f64>,
    /// Of those, the collisions whose bearing the camera's view held (episodes.csv's
    /// `collision_in_fov`, computed in training with the camera's own numbers).
    pub in_fov: usize,
    /// Half the camera's horizontal field of view, degrees.
    pub half_fov_deg: f64,
    /// Bar colour index (the run's config colour).
    pub colour: usize,
}

impl Figure for BearingFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 540)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let bins = bearing_histogram(&self.bearings);
        let top = bins.iter().map(|b| b.1).max().unwrap_or(0).max(1) as f64;
        let share = 100.0 * self.in_fov as f64 / self.bearings.len().max(1) as f64;
        let subtitle = format!(
            "{} collisions, {share:.0} % of them within the camera's ±{:.0}° field of view",
            self.bearings.len(),
            self.half_fov_deg
        );
        let body = root.margin(8, 0, 0, 0).titled(&self.title, text(size::TITLE)).map_err(de)?;
        let mut chart = ChartBuilder::on(&body)
            .caption(subtitle, text(size::AXIS))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(-180.0..180.0, 0.0..top * 1.12)
            .map_err(de)?;
        chart
            .configure_mesh()
            .x_desc("bearing of the nearest obstacle at the first collision (°, 0 = ahead, + = left)")
            .y_desc("episodes")
            .axis_desc_style(text(size::AXIS))
            .label_style(text(size::TICK))
            .max_light_lines(1)
            .light_line_style(GRID)
            .bold_line_style(GRID)
            .x_labels(13)
            .y_labels(6)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .draw()
            .map_err(de)?;
        let fov = RGBColor(60, 160, 90);
        let h = self.half_fov_deg;
        chart.draw_series(std::iter::once(Rectangle::new([(-h, 0.0), (h, top * 1.12)], fov.mix(0.12).filled()))).map_err(de)?;
        let c = colour(self.colour);
        let half_bin = BEARING_BIN_DEG / 2.0;
        let mut bars = Vec::new();
        for &(centre, count) in &bins {
            let y = count as f64;
            if centre >= 180.0 {
                // The bin straight behind is drawn at both ends of the axis.
                bars.push(Rectangle::new([(180.0 - half_bin, 0.0), (180.0, y)], c.mix(0.85).filled()));
                bars.push(Rectangle::new([(-180.0, 0.0), (-180.0 + half_bin, y)], c.mix(0.85).filled()));
            } else {
                let mut r = Rectangle::new([(centre - half_bin, 0.0), (centre + half_bin, y)], c.mix(0.85).filled());
                r.set_margin(0, 0, 1, 1);
                bars.push(r);
            }
        }
        chart.draw_series(bars).map_err(de)?;
        for x in [-h, h] {
            chart
                .draw_series(std::iter::once(DashedPathElement::new(vec![(x, 0.0), (x, top * 1.12)], 6, 4, fov.stroke_width(2))))
                .map_err(de)?;
        }
        chart
            .draw_series(std::iter::once(Text::new(format!("camera FOV ±{h:.0}°"), (h + 2.0, top * 1.08), text(size::TICK).color(&fov))))
            .map_err(de)?;
        Ok(())
    }
}

/// An agent's predicted values of its start states against the discounted returns it obtained,
/// with the line y = x where the two agree.
pub struct CalibrationFigure {
    /// Title (agent and world).
    pub title: String,
    /// The calibration objects of the agent's evaluations (seeds pooled).
    pub calibrations: Vec<Calibration>,
    /// Point colour index (the agent's colour).
    pub colour: usize,
}

impl Figure for CalibrationFigure {
    fn size(&self) -> (u32, u32) {
        (820, 760)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let points: Vec<(f64, f64)> = self.calibrations.iter().flat_map(|c| c.episodes.iter().map(|e| (e.predicted, e.realised))).collect();
        let (lo, hi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0).min(p.1), b.max(p.0).max(p.1)));
        let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
        let pad = ((hi - lo) * 0.06).max(0.05);
        let (lo, hi) = (lo - pad, hi + pad);
        let n = self.calibrations.len() as f64;
        let mean = |f: fn(&Calibration) -> f64| self.calibrations.iter().map(f).sum::<f64>() / n.max(1.0);
        let gammas: Vec<String> = self.calibrations.iter().map(|c| tick(&c.gamma)).fold(Vec::new(), |mut v, g| {
            if !v.contains(&g) {
                v.push(g);
            }
            v
        });
        let subtitle = format!(
            "{} episodes, γ = {}: mean predicted {:.3}, realised {:.3}, difference {:+.3}; dashed: y = x",
            points.len(),
            gammas.join(", "),
            mean(|c| c.mean_predicted),
            mean(|c| c.mean_realised),
            mean(|c| c.mean_difference)
        );
        let body = root.margin(8, 0, 0, 0).titled(&self.title, text(size::TITLE)).map_err(de)?;
        let mut chart = ChartBuilder::on(&body)
            .caption(subtitle, text(size::TICK + 1.0))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(70)
            .build_cartesian_2d(lo..hi, lo..hi)
            .map_err(de)?;
        chart
            .configure_mesh()
            .x_desc("predicted value of the start state")
            .y_desc("realised discounted return")
            .axis_desc_style(text(size::AXIS))
            .label_style(text(size::TICK))
            .max_light_lines(1)
            .light_line_style(GRID)
            .bold_line_style(GRID)
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .draw()
            .map_err(de)?;
        let grey = RGBColor(110, 110, 110);
        chart.draw_series(std::iter::once(DashedPathElement::new(vec![(lo, lo), (hi, hi)], 8, 5, grey.stroke_width(2)))).map_err(de)?;
        let c = colour(self.colour);
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, c.mix(0.6).filled()))).map_err(de)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fine_ticks_show_the_digits_that_change() {
        assert_eq!(fine_tick(0.014196, 0.000006), "0.014196");
        assert_eq!(fine_tick(0.0141, 0.0006), "0.0141");
        assert_eq!(fine_tick(2.5, 3.0), "2.5");
        assert_eq!(fine_tick(-0.0, 0.01), "0");
    }

    #[test]
    fn bearing_bins_are_centred_and_wrap_behind() {
        let bins = bearing_histogram(&[0.0, 4.0, -4.0, 5.0, 29.0, 180.0, -179.0, 175.0, -90.0]);
        assert_eq!(bins.len(), 36);
        assert_eq!((bins[0].0, bins[35].0), (-170.0, 180.0));
        let count = |centre: f64| bins.iter().find(|b| b.0 == centre).unwrap().1;
        // 5.0 rounds away from zero, into the 10° bin.
        assert_eq!((count(0.0), count(10.0), count(30.0), count(180.0), count(-90.0)), (3, 1, 1, 3, 1));
        assert_eq!(bins.iter().map(|b| b.1).sum::<usize>(), 9);
    }
}
