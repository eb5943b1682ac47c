//! Action distributions of evaluations (the paper's Figs. "Distributions of
//! the chosen actions"): one horizontal bar per discrete action, labelled with
//! its (v, ω), length = share of all steps.
//!
//! Horizontal bars leave room for readable "(v, ω)" labels; a vertical chart
//! of 10 actions would need rotated or overlapping tick labels.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::data::ActionCount;
use super::figure::{colour, de, size, text, tick, DrawResult, Figure, GRID};

/// An action distribution.
pub struct ActionFigure {
    /// Figure title, e.g. "simple_rainbow on obstacles_eval".
    pub title: String,
    /// The actions, in index order.
    pub actions: Vec<ActionCount>,
    /// Bar colour index (the agent's colour elsewhere in the report).
    pub colour: usize,
}

/// Sums the counts of several evaluations of one agent (its seeds), by
/// action index; v and ω are taken from the first evaluation listing the index.
pub fn pool(lists: &[&[ActionCount]]) -> Vec<ActionCount> {
    let mut out: Vec<ActionCount> = Vec::new();
    for a in lists.iter().flat_map(|l| l.iter()) {
        match out.iter_mut().find(|o| o.index == a.index) {
            Some(o) => o.count += a.count,
            None => out.push(a.clone()),
        }
    }
    out.sort_by_key(|a| a.index);
    out
}

/// "(0.2 m/s, +0.52 rad/s)": the label of an action.
pub fn action_label(a: &ActionCount) -> String {
    format!("{}: ({:.2} m/s, {:+.2} rad/s)", a.index, a.v, a.omega)
}

impl Figure for ActionFigure {
    fn size(&self) -> (u32, u32) {
        (900, 140 + 36 * self.actions.len().max(1) as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let total: u64 = self.actions.iter().map(|a| a.count).sum();
        let shares: Vec<f64> = self.actions.iter().map(|a| if total == 0 { 0.0 } else { 100.0 * a.count as f64 / total as f64 }).collect();
        let top = shares.iter().copied().fold(0.0, f64::max);
        // Room at the right of the longest bar for its value label.
        let x_max = ((top * 1.18 / 5.0).ceil() * 5.0).max(5.0);
        let n = self.actions.len();
        let labels: Vec<String> = self.actions.iter().map(action_label).collect();
        let label_w = labels.iter().filter_map(|l| root.estimate_text_size(l, &text(size::TICK)).ok()).map(|(w, _)| w).max().unwrap_or(100);
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, text(size::TITLE))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(label_w + 16)
            // An integer range is inclusive of its end in plotters: 0..n-1 gives n segments.
            .build_cartesian_2d(0.0..x_max, (0..n.saturating_sub(1)).into_segmented())
            .map_err(de)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .x_desc(format!("share of the {total} evaluation steps (%)"))
            .y_desc("")
            .axis_desc_style(text(size::AXIS))
            .label_style(text(size::TICK))
            .y_labels(n.max(1))
            .x_label_formatter(&tick)
            .y_label_formatter(&|s| match s {
                SegmentValue::CenterOf(i) => labels.get(*i).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .max_light_lines(1)
            .light_line_style(GRID)
            .bold_line_style(GRID)
            .draw()
            .map_err(de)?;
        let c = colour(self.colour);
        chart
            .draw_series(shares.iter().enumerate().map(|(i, s)| {
                let mut bar = Rectangle::new([(0.0, SegmentValue::Exact(i)), (*s, SegmentValue::Exact(i + 1))], c.mix(0.85).filled());
                bar.set_margin(4, 4, 0, 0);
                bar
            }))
            .map_err(de)?;
        chart
            .draw_series(self.actions.iter().zip(&shares).enumerate().map(|(i, (a, s))| {
                Text::new(
                    format!("{s:.1} % ({})", a.count),
                    (*s + x_max * 0.01, SegmentValue::CenterOf(i)),
                    text(size::TICK).pos(plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Left,
                        plotters::style::text_anchor::VPos::Center,
                    )),
                )
            }))
            .map_err(de)?;
        Ok(())
    }
}
