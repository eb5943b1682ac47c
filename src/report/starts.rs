//! Per-start results of a world's evaluations: which starts an agent fails,
//! read against the oracle's ceiling and the random floor on the same starts.
//!
//! One group of bars per start pose, one bar per evaluation (agent, oracle,
//! random, baseline), height = the world's rate on the episodes from that
//! start, with its 95 % Wilson interval as a whisker.

use std::fmt::Write as _;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::data::Eval;
use super::figure::{colour, de, size, text, tick, DrawResult, Figure, GRID};
use super::tables::Rate;

/// One series of a [`StartsFigure`]: label, colour index, and (rate, Wilson interval) per start.
pub type StartsSeries = (String, usize, Vec<(f64, [f64; 2])>);

/// The per-start chart of one world.
pub struct StartsFigure {
    /// Figure title.
    pub title: String,
    /// The rate shown.
    pub rate: Rate,
    /// Per series: label, colour index, and (rate, Wilson interval) per start.
    pub series: Vec<StartsSeries>,
    /// Number of starts.
    pub starts: usize,
}

impl StartsFigure {
    /// The chart of the evaluations in `evals` that carry per-start results, all of one world;
    /// `colour_of` gives each evaluation's colour. `None` if none has per-start results.
    pub fn of(world: &str, rate: Rate, evals: &[&Eval], mut colour_of: impl FnMut(&Eval) -> usize) -> Option<StartsFigure> {
        let with: Vec<&&Eval> = evals.iter().filter(|e| !e.per_start.is_empty()).collect();
        let starts = with.iter().map(|e| e.per_start.len()).max()?;
        // The seeds of one agent (same label) pool their episodes per start.
        let mut labels: Vec<String> = Vec::new();
        for e in &with {
            if !labels.contains(&e.label()) {
                labels.push(e.label());
            }
        }
        let series = labels
            .into_iter()
            .map(|label| {
                let mine: Vec<&&&Eval> = with.iter().filter(|e| e.label() == label).collect();
                let c = colour_of(mine[0]);
                let values = (0..starts)
                    .map(|i| {
                        let (mut k, mut n) = (0.0f64, 0usize);
                        for e in &mine {
                            if let Some(r) = e.per_start.get(i) {
                                k += rate.of_start(r) / 100.0 * r.episodes as f64;
                                n += r.episodes;
                            }
                        }
                        let pct = if n == 0 { 0.0 } else { 100.0 * k / n as f64 };
                        (pct, crate::eval::wilson_pct(k.round() as usize, n))
                    })
                    .collect();
                (label, c, values)
            })
            .collect();
        Some(StartsFigure { title: format!("{} per start in {world}", rate.heading()), rate, series, starts })
    }

    /// The same numbers as a Markdown table: one row per start, one column per series.
    pub fn markdown(&self, evals: &[&Eval]) -> String {
        let mut s = String::from("| start (x m, y m, yaw °) |");
        for (label, _, _) in &self.series {
            let _ = write!(s, " {label} |");
        }
        s += "\n|---|";
        s += &"---:|".repeat(self.series.len());
        s += "\n";
        for i in 0..self.starts {
            let pose = evals.iter().find_map(|e| e.per_start.get(i)).map(|r| format!("{i} ({:.2}, {:.2}, {:.0})", r.x, r.y, r.yaw_deg));
            let _ = write!(s, "| {} |", pose.unwrap_or_else(|| i.to_string()));
            for (_, _, values) in &self.series {
                let (v, ci) = values[i];
                let _ = write!(s, " {v:.1} [{:.1}, {:.1}] |", ci[0], ci[1]);
            }
            s += "\n";
        }
        s
    }
}

impl Figure for StartsFigure {
    fn size(&self) -> (u32, u32) {
        // ~25 px per bar, at least the width of the other figures.
        let w = 160 + 25 * self.starts.max(1) * self.series.len().max(1) + 40 * self.starts;
        ((w as u32).clamp(900, 2400), 480)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let n = self.starts.max(1);
        let k = self.series.len().max(1);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, text(size::TITLE))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..n as f64, 0.0..130.0)
            .map_err(de)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_desc("start")
            .y_desc(format!("{} (95 % Wilson interval)", self.rate.heading()))
            .axis_desc_style(text(size::AXIS))
            .label_style(text(size::TICK))
            .x_labels(n + 1)
            .x_label_formatter(&|x| if x.fract() == 0.0 && (*x as usize) < n { format!("     {}", *x as usize) } else { String::new() })
            .y_labels(14)
            .y_label_formatter(&|v| if *v <= 100.0 { tick(v) } else { String::new() })
            .light_line_style(GRID)
            .bold_line_style(GRID)
            .draw()
            .map_err(de)?;
        let width = 0.8 / k as f64;
        for (j, (label, c, values)) in self.series.iter().enumerate() {
            let col = colour(*c);
            let x0 = |i: usize| i as f64 + 0.1 + j as f64 * width;
            chart
                .draw_series(
                    values
                        .iter()
                        .enumerate()
                        .map(|(i, (v, _))| Rectangle::new([(x0(i), 0.0), (x0(i) + width * 0.9, *v)], col.mix(0.85).filled())),
                )
                .map_err(de)?
                .label(label.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], col.filled()));
            chart
                .draw_series(values.iter().enumerate().map(|(i, (_, ci))| {
                    let xm = x0(i) + width * 0.45;
                    PathElement::new(vec![(xm, ci[0]), (xm, ci[1])], BLACK.stroke_width(1))
                }))
                .map_err(de)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(text(size::TICK))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .draw()
            .map_err(de)?;
        Ok(())
    }
}
