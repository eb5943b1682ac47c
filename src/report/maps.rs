//! Trajectory maps: the world from above, to scale (1 m is the same number of
//! pixels along x and y), with obstacles, start poses, goals and goal radius,
//! and each agent's evaluation paths in its own colour (the baseline in black),
//! as in the paper's comparison with the ROS navigation stack.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::data::Trajectory;
use super::figure::{de, draw_legend, legend_width, size, text, tick, DrawResult, Figure, BASELINE, GRID};
use crate::sim::{Pose2, Scene, Shape, Solid};

/// What a map needs to know about a world.
#[derive(Debug, Clone, PartialEq)]
pub struct MapWorld {
    /// World name, for the title.
    pub name: String,
    /// Geometry.
    pub scene: Scene,
    /// Start poses.
    pub starts: Vec<Pose2>,
    /// Goal positions (x, y), m.
    pub goals: Vec<[f32; 2]>,
    /// Goal radius, m (drawn around each goal when there are goals).
    pub goal_radius: f32,
}

/// One agent's paths on the map.
#[derive(Debug, Clone)]
pub struct MapSeries {
    /// Legend label.
    pub label: String,
    /// Line colour.
    pub colour: RGBColor,
    /// The episodes drawn.
    pub paths: Vec<Trajectory>,
}

/// A trajectory map.
pub struct MapFigure {
    /// Title.
    pub title: String,
    /// The world, when it could be loaded; otherwise only the paths are drawn
    /// (with bounds from the paths) and the title says so.
    pub world: Option<MapWorld>,
    /// Paths per agent.
    pub series: Vec<MapSeries>,
}

/// Longest side of the plotting area, px.
const SIDE: f64 = 680.0;
const MARGIN: u32 = 14;
const X_LABELS: u32 = 44;
const Y_LABELS: u32 = 56;
const TITLE_H: u32 = 40;

impl MapFigure {
    /// The drawn extent [x0, y0, x1, y1], m.
    fn bounds(&self) -> [f64; 4] {
        if let Some(w) = &self.world {
            // The arena, grown to hold every goal circle (they may reach past the walls).
            let mut b = w.scene.bounds.map(f64::from);
            let r = w.goal_radius as f64;
            for g in &w.goals {
                let (x, y) = (g[0] as f64, g[1] as f64);
                b = [b[0].min(x - r), b[1].min(y - r), b[2].max(x + r), b[3].max(y + r)];
            }
            return [b[0] - 0.2, b[1] - 0.2, b[2] + 0.2, b[3] + 0.2];
        }
        let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
        for p in self.series.iter().flat_map(|s| s.paths.iter().flat_map(|t| t.points.iter())) {
            b = [b[0].min(p.0), b[1].min(p.1), b[2].max(p.0), b[3].max(p.1)];
        }
        if !b[0].is_finite() {
            return [-1.0, -1.0, 1.0, 1.0];
        }
        [b[0] - 0.5, b[1] - 0.5, b[2] + 0.5, b[3] + 0.5]
    }

    /// Plot-area size in px with equal metres per pixel on both axes.
    fn plot_px(&self) -> (u32, u32) {
        let b = self.bounds();
        let (w, h) = (b[2] - b[0], b[3] - b[1]);
        let scale = SIDE / w.max(h);
        ((w * scale).round() as u32, (h * scale).round() as u32)
    }
}

impl MapFigure {
    /// Legend entries: the world's symbols, then one per agent.
    fn legend(&self) -> Vec<(String, RGBColor, bool)> {
        let mut legend: Vec<(String, RGBColor, bool)> = Vec::new();
        if let Some(world) = &self.world {
            legend.push(("obstacle (reaches floor)".into(), RGBColor(90, 90, 90), false));
            if world.scene.solids.iter().any(|s| bottom(s) > RAISED) {
                legend.push(("raised part (e.g. table top)".into(), RGBColor(185, 185, 185), false));
            }
            legend.push(("start pose (robot to scale, line = heading)".into(), START, false));
            if !world.goals.is_empty() {
                legend.push((format!("goal, radius {:.2} m", world.goal_radius), RGBColor(200, 0, 120), false));
            }
        }
        for s in &self.series {
            let n = s.paths.len();
            legend.push((format!("{} ({n} episode{})", s.label, if n == 1 { "" } else { "s" }), s.colour, false));
        }
        if self.series.iter().any(|s| s.paths.iter().any(|t| t.collided)) {
            legend.push(("× = first collision of an episode".into(), RGBColor(60, 60, 60), false));
        }
        legend
    }

    fn legend_w(&self) -> u32 {
        legend_width("", &self.legend().into_iter().map(|l| l.0).collect::<Vec<_>>())
    }
}

impl Figure for MapFigure {
    fn size(&self) -> (u32, u32) {
        let (pw, ph) = self.plot_px();
        (pw + Y_LABELS + 2 * MARGIN + self.legend_w(), (ph + X_LABELS + 2 * MARGIN + TITLE_H).max(420))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let (w, _) = root.dim_in_pixel();
        let (pw, ph) = self.plot_px();
        let b = self.bounds();
        let (main, legend_area) = root.split_horizontally(w - self.legend_w());
        // ab_glyph draws glyphs slightly above the text box: keep the title off the edge.
        let titled = main.margin(8, 0, 0, 0).titled(&self.title, text(size::TITLE)).map_err(de)?;
        // Top-left of a block exactly the plot's size plus its label areas, so
        // that the scale is the same on both axes whatever the figure height.
        let plot = titled.margin(0, 0, 0, 0).shrink((0, 0), (pw + Y_LABELS + 2 * MARGIN, ph + X_LABELS + 2 * MARGIN));
        let mut chart = ChartBuilder::on(&plot)
            .margin(MARGIN)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(b[0]..b[2], b[1]..b[3])
            .map_err(de)?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .axis_desc_style(text(size::AXIS))
            .label_style(text(size::TICK))
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .max_light_lines(1)
            .light_line_style(GRID)
            .bold_line_style(GRID)
            .draw()
            .map_err(de)?;

        let legend = self.legend();
        if let Some(world) = &self.world {
            draw_world(&mut chart, world)?;
        }
        for s in &self.series {
            // Translucent so that overlapping paths show density; black (the
            // baseline) would turn a neutral grey at the same opacity.
            let alpha = if s.colour == BASELINE { 0.8 } else { 0.55 };
            for t in &s.paths {
                chart.draw_series(std::iter::once(PathElement::new(t.points.clone(), s.colour.mix(alpha).stroke_width(2)))).map_err(de)?;
                if let Some(hit) = t.first_collision.and_then(|i| t.points.get(i)) {
                    chart.draw_series(std::iter::once(Cross::new(*hit, 5, s.colour.stroke_width(2)))).map_err(de)?;
                }
            }
        }
        draw_legend(&legend_area.margin(50, 0, 0, 0), "", &legend)
    }
}

/// Start poses: a neutral dark blue-grey, outside the agents' palette.
const START: RGBColor = RGBColor(40, 55, 90);

/// Turtlebot2 footprint radius, m.
const ROBOT_RADIUS: f64 = 0.176;

/// Parts whose bottom is above this height (m) do not touch the floor: drawn lighter.
const RAISED: f32 = 0.05;

fn bottom(s: &Solid) -> f32 {
    let half = match s.shape {
        Shape::Cuboid { half_extents } => half_extents[2],
        Shape::Cylinder { half_height, .. } => half_height,
        Shape::Sphere { radius } => radius,
    };
    s.center[2] - half
}

/// The footprint of a solid on the floor, as a polygon in world coordinates.
pub fn footprint(s: &Solid) -> Vec<(f64, f64)> {
    let (cx, cy) = (s.center[0] as f64, s.center[1] as f64);
    match s.shape {
        Shape::Cuboid { half_extents: [hx, hy, _] } => {
            let (c, sn) = ((s.yaw as f64).cos(), (s.yaw as f64).sin());
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .iter()
                .map(|(a, b)| {
                    let (lx, ly) = (a * hx as f64, b * hy as f64);
                    (cx + c * lx - sn * ly, cy + sn * lx + c * ly)
                })
                .collect()
        }
        Shape::Cylinder { radius, .. } | Shape::Sphere { radius } => circle((cx, cy), radius as f64, 48),
    }
}

fn circle(c: (f64, f64), r: f64, n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            (c.0 + r * a.cos(), c.1 + r * a.sin())
        })
        .collect()
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>;

fn draw_world<DB: DrawingBackend>(chart: &mut Chart<'_, DB>, world: &MapWorld) -> DrawResult {
    let goal_colour = RGBColor(200, 0, 120);
    let rings: Vec<Vec<(f64, f64)>> = world
        .goals
        .iter()
        .map(|g| {
            let mut ring = circle((g[0] as f64, g[1] as f64), world.goal_radius as f64, 64);
            ring.push(ring[0]);
            ring
        })
        .collect();
    // Goal areas under the obstacles, their outlines and centres above them.
    for ring in &rings {
        chart.draw_series(std::iter::once(Polygon::new(ring.clone(), goal_colour.mix(0.06).filled()))).map_err(de)?;
    }
    // Raised parts first, so that legs and walls that reach the floor stay visible on top.
    let mut solids: Vec<&Solid> = world.scene.solids.iter().collect();
    solids.sort_by_key(|s| bottom(s) <= RAISED);
    for s in solids {
        let fill = if bottom(s) > RAISED { RGBColor(185, 185, 185) } else { RGBColor(90, 90, 90) };
        chart.draw_series(std::iter::once(Polygon::new(footprint(s), fill.filled()))).map_err(de)?;
    }
    for (ring, g) in rings.into_iter().zip(&world.goals) {
        chart.draw_series(std::iter::once(PathElement::new(ring, goal_colour.mix(0.7).stroke_width(1)))).map_err(de)?;
        chart.draw_series(std::iter::once(Circle::new((g[0] as f64, g[1] as f64), 5, goal_colour.filled()))).map_err(de)?;
    }
    for p in &world.starts {
        // The Turtlebot2's footprint to scale, and a heading line twice its radius long.
        let (x, y, yaw) = (p.x as f64, p.y as f64, p.yaw as f64);
        let mut body = circle((x, y), ROBOT_RADIUS, 32);
        body.push(body[0]);
        let nose = (x + 2.0 * ROBOT_RADIUS * yaw.cos(), y + 2.0 * ROBOT_RADIUS * yaw.sin());
        chart
            .draw_series([PathElement::new(body, START.stroke_width(2)), PathElement::new(vec![(x, y), nose], START.stroke_width(2))])
            .map_err(de)?;
    }
    Ok(())
}
