//! Top-down raster of a plan: the cost grid (inflation shaded), the grid path,
//! the smoothed path and the driven trajectory.

use image::{Rgb, RgbImage};

use super::grid::{CostGrid, INSCRIBED, LETHAL};
use crate::sim::Pose2;

/// Colours of the drawing, for the legend printed by `navrl plan`.
pub const LEGEND: &str = "black: obstacle; grey: inscribed (robot would touch); blue shades: inflation cost; \
     orange: grid path (A*/Dijkstra); green: QP-smoothed path; red: driven trajectory; \
     magenta circle: goal radius; cyan: start";

const OBSTACLE: Rgb<u8> = Rgb([20, 20, 20]);
const INSCRIBED_C: Rgb<u8> = Rgb([150, 150, 150]);
const GRID_PATH: Rgb<u8> = Rgb([255, 150, 0]);
const SMOOTH: Rgb<u8> = Rgb([0, 170, 0]);
const DRIVEN: Rgb<u8> = Rgb([220, 0, 0]);
const GOAL: Rgb<u8> = Rgb([200, 0, 200]);
const START: Rgb<u8> = Rgb([0, 200, 220]);

/// What to draw on top of the grid.
#[derive(Debug, Clone, Copy, Default)]
pub struct Overlay<'a> {
    /// Grid path cell centres, m.
    pub grid_path: &'a [[f32; 2]],
    /// Smoothed path, m.
    pub smooth: &'a [[f32; 2]],
    /// Driven poses.
    pub driven: &'a [Pose2],
    /// Start pose.
    pub start: Option<Pose2>,
    /// Goal and its radius, m.
    pub goal: Option<([f32; 2], f32)>,
}

/// Draws `grid` at `scale` pixels per cell with `overlay`; north (+y) is up.
pub fn draw(grid: &CostGrid, overlay: &Overlay<'_>, scale: u32) -> RgbImage {
    let scale = scale.max(1);
    let (w, h) = (grid.width as u32 * scale, grid.height as u32 * scale);
    let mut img = RgbImage::new(w, h);
    let costs = grid.costs();
    for py in 0..h {
        for px in 0..w {
            let (col, row) = ((px / scale) as usize, grid.height - 1 - (py / scale) as usize);
            let c = costs[row * grid.width + col];
            let colour = match c {
                LETHAL => OBSTACLE,
                INSCRIBED => INSCRIBED_C,
                0 => Rgb([255, 255, 255]),
                c => {
                    // 1..252 → white to a saturated blue.
                    let t = c as f32 / 252.0;
                    Rgb([(255.0 * (1.0 - 0.75 * t)) as u8, (255.0 * (1.0 - 0.55 * t)) as u8, 255])
                }
            };
            img.put_pixel(px, py, colour);
        }
    }
    let to_px = |x: f32, y: f32| -> (f32, f32) {
        let r = grid.config.resolution;
        ((x - grid.origin[0]) / r * scale as f32, h as f32 - (y - grid.origin[1]) / r * scale as f32)
    };
    let mut polyline = |pts: &mut dyn Iterator<Item = [f32; 2]>, colour: Rgb<u8>, width: f32| {
        let mut prev: Option<(f32, f32)> = None;
        for [x, y] in pts {
            let p = to_px(x, y);
            if let Some(q) = prev {
                line(&mut img, q, p, width, colour);
            }
            prev = Some(p);
        }
    };
    polyline(&mut overlay.grid_path.iter().copied(), GRID_PATH, 2.0);
    polyline(&mut overlay.smooth.iter().copied(), SMOOTH, 2.0);
    polyline(&mut overlay.driven.iter().map(|p| [p.x, p.y]), DRIVEN, 1.5);
    if let Some(([gx, gy], radius)) = overlay.goal {
        let c = to_px(gx, gy);
        let rp = radius / grid.config.resolution * scale as f32;
        let n = 96;
        for k in 0..n {
            let (a0, a1) = (k as f32 / n as f32 * std::f32::consts::TAU, (k + 1) as f32 / n as f32 * std::f32::consts::TAU);
            line(&mut img, (c.0 + rp * a0.cos(), c.1 - rp * a0.sin()), (c.0 + rp * a1.cos(), c.1 - rp * a1.sin()), 1.5, GOAL);
        }
        disc(&mut img, c, 3.0, GOAL);
    }
    if let Some(s) = overlay.start {
        let c = to_px(s.x, s.y);
        disc(&mut img, c, 4.0, START);
        let tip = to_px(s.x + 0.3 * s.yaw.cos(), s.y + 0.3 * s.yaw.sin());
        line(&mut img, c, tip, 2.0, START);
    }
    img
}

fn disc(img: &mut RgbImage, (cx, cy): (f32, f32), r: f32, colour: Rgb<u8>) {
    let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
    let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (dx, dy) = (x as f32 + 0.5 - cx, y as f32 + 0.5 - cy);
            if dx * dx + dy * dy <= r * r && x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
                img.put_pixel(x as u32, y as u32, colour);
            }
        }
    }
}

fn line(img: &mut RgbImage, a: (f32, f32), b: (f32, f32), width: f32, colour: Rgb<u8>) {
    let len = (b.0 - a.0).hypot(b.1 - a.1);
    let n = (len * 2.0).ceil().max(1.0) as usize;
    for k in 0..=n {
        let t = k as f32 / n as f32;
        disc(img, (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)), width * 0.5 + 0.3, colour);
    }
}
