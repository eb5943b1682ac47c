//! Pictures for people: a depth image as greyscale, and a top-down map of a world.
//!
//! Used by `navrl render` (and available to reports). The map is drawn by
//! testing each map pixel against every solid's footprint, so it shows exactly
//! the geometry the renderers and the physics use.

use super::CameraModel;
use crate::sim::{Pose2, Scene, Shape, Solid};
use image::{GrayImage, Luma, Rgb, RgbImage};

/// Normalised depth `[H, W]` → greyscale, each pixel upscaled to `scale × scale`
/// (nearest neighbour). No return (0) is black; valid depths run from white
/// (nearest) to dark grey (the far clip), so "nothing" and "far" stay apart.
pub fn depth_image(norm: &[f32], width: usize, height: usize, scale: usize) -> GrayImage {
    assert_eq!(norm.len(), width * height, "depth_image: {} values for {width}x{height}", norm.len());
    let s = scale.max(1);
    GrayImage::from_fn((width * s) as u32, (height * s) as u32, |x, y| {
        let v = norm[(y as usize / s) * width + x as usize / s];
        Luma([if v > 0.0 { (255.0 - 215.0 * v.clamp(0.0, 1.0)).round() as u8 } else { 0 }])
    })
}

/// What to draw on a map besides the scene.
#[derive(Debug, Clone, Copy)]
pub struct MapMarks<'a> {
    /// Start poses: green rings with a heading tick.
    pub starts: &'a [Pose2],
    /// Goals: red rings of radius `goal_radius` around a red dot.
    pub goals: &'a [[f32; 2]],
    /// Goal radius, m.
    pub goal_radius: f32,
    /// The robot (orange disc of radius `robot_radius`, heading, camera FOV wedge).
    pub robot: Option<Pose2>,
    /// Robot radius, m.
    pub robot_radius: f32,
    /// Camera whose FOV wedge is drawn from the robot (length 2 m).
    pub camera: &'a CameraModel,
}

const FLOOR: Rgb<u8> = Rgb([245, 245, 240]);
const OUTSIDE: Rgb<u8> = Rgb([200, 200, 200]);

/// Colour of a solid on the map: boxes grey (darker = taller), cylinders blue, spheres brown.
fn solid_colour(s: &Solid) -> Rgb<u8> {
    let top = match s.shape {
        Shape::Cuboid { half_extents } => s.center[2] + half_extents[2],
        Shape::Cylinder { half_height, .. } => s.center[2] + half_height,
        Shape::Sphere { radius } => s.center[2] + radius,
    };
    let k = 1.0 - (top / 1.5).clamp(0.0, 1.0) * 0.6;
    match s.shape {
        Shape::Cuboid { .. } => Rgb([(120.0 * k) as u8, (120.0 * k) as u8, (130.0 * k) as u8]),
        Shape::Cylinder { .. } => Rgb([(60.0 * k) as u8, (110.0 * k) as u8, (200.0 * k) as u8]),
        Shape::Sphere { .. } => Rgb([(170.0 * k) as u8, (110.0 * k) as u8, (60.0 * k) as u8]),
    }
}

/// Whether the footprint of `s` (its widest horizontal section) covers (x, y).
fn covers(s: &Solid, x: f32, y: f32) -> bool {
    let (dx, dy) = (x - s.center[0], y - s.center[1]);
    match s.shape {
        Shape::Cuboid { half_extents: [hx, hy, _] } => {
            let (sn, cs) = s.yaw.sin_cos();
            (cs * dx + sn * dy).abs() <= hx && (-sn * dx + cs * dy).abs() <= hy
        }
        Shape::Cylinder { radius, .. } | Shape::Sphere { radius } => dx * dx + dy * dy <= radius * radius,
    }
}

/// A top-down map of `scene` at `px_per_m` pixels per metre, north (+y) up,
/// with a 0.25 m margin around the arena bounds.
pub fn draw_map(scene: &Scene, marks: &MapMarks, px_per_m: f32) -> RgbImage {
    let [x0, y0, x1, y1] = scene.bounds;
    let margin = 0.25;
    let (ox, oy) = (x0 - margin, y1 + margin);
    let w = ((x1 - x0 + 2.0 * margin) * px_per_m).ceil().max(1.0) as u32;
    let h = ((y1 - y0 + 2.0 * margin) * px_per_m).ceil().max(1.0) as u32;
    let to_world = |px: f32, py: f32| (ox + (px + 0.5) / px_per_m, oy - (py + 0.5) / px_per_m);
    // Lower solids first, so a table top hides the legs' colour under it only where it is higher.
    let mut order: Vec<&Solid> = scene.solids.iter().collect();
    order.sort_by(|a, b| a.center[2].total_cmp(&b.center[2]));
    let mut img = RgbImage::from_fn(w, h, |px, py| {
        let (x, y) = to_world(px as f32, py as f32);
        let inside = x >= x0 && x <= x1 && y >= y0 && y <= y1;
        let mut c = if inside { FLOOR } else { OUTSIDE };
        for s in &order {
            if covers(s, x, y) {
                c = solid_colour(s);
            }
        }
        c
    });
    let to_px = |x: f32, y: f32| ((x - ox) * px_per_m - 0.5, (oy - y) * px_per_m - 0.5);
    let mut pen = Pen { img: &mut img, to_px: &to_px, px_per_m };
    for g in marks.goals {
        pen.disc(g[0], g[1], marks.goal_radius, Rgb([230, 60, 50]), false);
        pen.disc(g[0], g[1], 0.06, Rgb([230, 60, 50]), true);
    }
    for s in marks.starts {
        pen.disc(s.x, s.y, 0.12, Rgb([40, 170, 60]), false);
        pen.line(s.x, s.y, s.x + 0.25 * s.yaw.cos(), s.y + 0.25 * s.yaw.sin(), Rgb([40, 170, 60]));
    }
    if let Some(r) = marks.robot {
        let cam = marks.camera.frame(r);
        let (cx, cy) = (cam.origin[0], cam.origin[1]);
        let len = 2.0f32.min(marks.camera.max_range);
        for side in [-1.0f32, 1.0] {
            let u = side * marks.camera.tan_half_h();
            let (dx, dy) = (cam.forward[0] + u * cam.right[0], cam.forward[1] + u * cam.right[1]);
            pen.line(cx, cy, cx + len * dx, cy + len * dy, Rgb([240, 150, 0]));
        }
        pen.disc(r.x, r.y, marks.robot_radius, Rgb([240, 150, 0]), true);
        let tip = (r.x + marks.robot_radius * r.yaw.cos(), r.y + marks.robot_radius * r.yaw.sin());
        pen.line(r.x, r.y, tip.0, tip.1, Rgb([20, 20, 20]));
    }
    img
}

/// Draws world-coordinate marks on the map.
struct Pen<'a, F: Fn(f32, f32) -> (f32, f32)> {
    img: &'a mut RgbImage,
    to_px: &'a F,
    px_per_m: f32,
}

impl<F: Fn(f32, f32) -> (f32, f32)> Pen<'_, F> {
    fn put(&mut self, px: f32, py: f32, c: Rgb<u8>) {
        let (x, y) = (px.round(), py.round());
        if x >= 0.0 && y >= 0.0 && (x as u32) < self.img.width() && (y as u32) < self.img.height() {
            self.img.put_pixel(x as u32, y as u32, c);
        }
    }

    /// A 2-pixel-wide segment, sampled every half pixel.
    fn line(&mut self, x0: f32, y0: f32, x1: f32, y1: f32, c: Rgb<u8>) {
        let (a, b) = ((self.to_px)(x0, y0), (self.to_px)(x1, y1));
        let steps = (2.0 * ((b.0 - a.0).abs().max((b.1 - a.1).abs()))).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let t = k as f32 / steps as f32;
            let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
            self.put(x, y, c);
            self.put(x + 0.6, y, c);
            self.put(x, y + 0.6, c);
        }
    }

    /// A filled disc or a ring of world radius `r`.
    fn disc(&mut self, x: f32, y: f32, r: f32, c: Rgb<u8>, filled: bool) {
        let (cx, cy) = (self.to_px)(x, y);
        let rp = (r * self.px_per_m).max(1.5);
        let n = rp.ceil() as i32 + 1;
        for dy in -n..=n {
            for dx in -n..=n {
                let d = ((dx * dx + dy * dy) as f32).sqrt();
                if d <= rp && (filled || d >= rp - 1.6) {
                    self.put(cx + dx as f32, cy + dy as f32, c);
                }
            }
        }
    }
}
