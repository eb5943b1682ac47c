//! The analytic CPU renderer: exact z-depth for the floor, yawed boxes, vertical
//! cylinders and spheres, in microseconds per view.
//!
//! Why it is fast and still exact: the camera is level and boxes and cylinders
//! are vertical prisms. Every pixel of image column `i` looks along
//! `d_i + v_j·up`, where `d_i = forward + u_i·right` is the same for the whole
//! column and has forward component 1, so a ray parameter *is* a z-depth. One
//! 2D intersection of the ray `o + s·d_i` with a prism's footprint gives the
//! interval `[s_in, s_out]` of z-depths inside it, and then, per pixel, the
//! first surface hit at z-depth `≥ near` is, in closed form:
//! - the side wall at `s_in`, for the rows whose height `h + s_in·v_j` lies in
//!   the prism's z-range `[z0, z1]` — one depth for a contiguous row span;
//! - the top cap at `(z1 − h)/v_j` for the rows whose ray crosses `z = z1` inside
//!   `[s_in, s_out]` (only when the camera is above the top), likewise the bottom cap;
//! - the back wall at `s_out`, only when `s_in < near` (the near plane cuts the
//!   prism, exactly as the GPU's near-plane clipping does).
//!
//! The floor depth `−h/v_j` depends on the row only; spheres are solved per
//! pixel of their projected bounding rectangle. The nearest surface wins. No
//! approximation is made anywhere, so this is the reference the GPU meshes are
//! compared against; `tests/render_reference.rs` also checks it against parry3d
//! ray casts ([`super::RefRenderer`]).

use super::{check_render_args, CameraModel, DepthRenderer};
use crate::sim::{Pose2, Scene, Shape};
use crate::Result;
use rayon::prelude::*;

/// A vertical prism's footprint.
#[derive(Debug, Clone, Copy)]
enum Footprint {
    /// A yawed rectangle: centre, (cos, sin) of the yaw, half extents.
    Rect { c: [f32; 2], cs: [f32; 2], half: [f32; 2] },
    /// A circle: centre and radius.
    Circle { c: [f32; 2], r: f32 },
}

/// A box or a cylinder: a footprint extruded over `[z0, z1]`.
#[derive(Debug, Clone, Copy)]
struct Prism {
    foot: Footprint,
    z0: f32,
    z1: f32,
}

/// A sphere: centre and radius.
#[derive(Debug, Clone, Copy)]
struct Ball {
    c: [f32; 3],
    r: f32,
}

/// Per-camera tables, rebuilt only when the camera changes.
#[derive(Debug, Default)]
struct Tables {
    camera: Option<CameraModel>,
    /// `u_i` per column.
    u: Vec<f32>,
    /// `v_j` per row.
    v: Vec<f32>,
    /// `1/v_j` per row (±inf on the horizon row of an odd height).
    inv_v: Vec<f32>,
}

impl Tables {
    fn update(&mut self, cam: &CameraModel) {
        if self.camera.as_ref() == Some(cam) {
            return;
        }
        self.u.clear();
        self.u.extend((0..cam.width).map(|i| cam.u(i)));
        self.v.clear();
        self.v.extend((0..cam.height).map(|j| cam.v(j)));
        self.inv_v.clear();
        self.inv_v.extend(self.v.iter().map(|v| 1.0 / v));
        self.camera = Some(*cam);
    }
}

/// The analytic CPU depth renderer (see the module docs).
///
/// Views of one batch are rendered in parallel on rayon's pool when there are
/// several; a single view runs on the calling thread. Nothing is allocated
/// per render once the camera tables exist.
#[derive(Debug, Default)]
pub struct CpuRenderer {
    prisms: Vec<Prism>,
    balls: Vec<Ball>,
    floor: bool,
    tables: Tables,
    /// Render batches on rayon's pool (default true).
    parallel: bool,
}

impl CpuRenderer {
    /// An empty renderer (no scene: every pixel reads 0 until [`DepthRenderer::set_scene`]).
    pub fn new() -> Self {
        CpuRenderer { parallel: true, ..Default::default() }
    }

    /// Whether batches of several views are spread over rayon's pool.
    /// `VecEnv` callers that parallelise themselves may switch it off.
    pub fn set_parallel(&mut self, parallel: bool) {
        self.parallel = parallel;
    }
}

impl DepthRenderer for CpuRenderer {
    fn name(&self) -> String {
        "cpu".to_string()
    }

    fn set_scene(&mut self, scene: &Scene) -> Result<()> {
        self.prisms.clear();
        self.balls.clear();
        self.floor = scene.floor;
        for s in &scene.solids {
            let [x, y, z] = s.center;
            match s.shape {
                Shape::Cuboid { half_extents: [hx, hy, hz] } => {
                    let (sn, cs) = s.yaw.sin_cos();
                    self.prisms.push(Prism {
                        foot: Footprint::Rect { c: [x, y], cs: [cs, sn], half: [hx, hy] },
                        z0: z - hz,
                        z1: z + hz,
                    });
                }
                Shape::Cylinder { radius, half_height } => self.prisms.push(Prism {
                    foot: Footprint::Circle { c: [x, y], r: radius },
                    z0: z - half_height,
                    z1: z + half_height,
                }),
                Shape::Sphere { radius } => self.balls.push(Ball { c: s.center, r: radius }),
            }
        }
        Ok(())
    }

    fn render(&mut self, camera: &CameraModel, poses: &[Pose2], out: &mut [f32]) -> Result<()> {
        check_render_args(camera, poses, out)?;
        self.tables.update(camera);
        let n = camera.pixels();
        let view = View { cam: camera, t: &self.tables, prisms: &self.prisms, balls: &self.balls, floor: self.floor };
        if self.parallel && poses.len() > 1 {
            out.par_chunks_mut(n).zip(poses.par_iter()).for_each(|(img, p)| view.draw(*p, img));
        } else {
            for (img, p) in out.chunks_mut(n).zip(poses) {
                view.draw(*p, img);
            }
        }
        Ok(())
    }
}

/// Everything one view needs, shared read-only between threads.
struct View<'a> {
    cam: &'a CameraModel,
    t: &'a Tables,
    prisms: &'a [Prism],
    balls: &'a [Ball],
    floor: bool,
}

impl View<'_> {
    /// Renders one robot pose into `img` ([H, W], row-major).
    fn draw(&self, pose: Pose2, img: &mut [f32]) {
        let cam = self.cam;
        let w = cam.width;
        let fr = cam.frame(pose);
        let (near, far) = (cam.near, cam.max_range);
        let hc = fr.origin[2];
        // Floor first: per row, z-depth −h/v (the plane z = 0 is below the camera when v < 0).
        for (row, &iv) in img.chunks_exact_mut(w).zip(&self.t.inv_v) {
            let s = -hc * iv;
            let d = if self.floor && s >= near { s } else { f32::INFINITY };
            row.fill(d);
        }
        let o = [fr.origin[0], fr.origin[1]];
        for (i, &u) in self.t.u.iter().enumerate() {
            let d = [fr.forward[0] + u * fr.right[0], fr.forward[1] + u * fr.right[1]];
            for p in self.prisms {
                let Some((s_in, s_out)) = p.foot.interval(o, d) else { continue };
                if s_out < near || s_in > far {
                    continue;
                }
                let (dz0, dz1) = (p.z0 - hc, p.z1 - hc);
                if s_in >= near {
                    // Side wall: rows with v in [dz0/s_in, dz1/s_in], depth s_in.
                    self.fill_const(img, i, dz0 / s_in, dz1 / s_in, s_in);
                } else {
                    // The near plane cuts the prism: the back wall is the first surface.
                    self.fill_const(img, i, dz0 / s_out, dz1 / s_out, s_out);
                }
                let a = s_in.max(near);
                if dz1 < 0.0 {
                    // Camera above the top: the top cap, rows with v in [dz1/a, dz1/s_out].
                    self.fill_cap(img, i, dz1 / a, dz1 / s_out, dz1);
                }
                if dz0 > 0.0 {
                    // Camera below the bottom: the bottom cap, v in [dz0/s_out, dz0/a].
                    self.fill_cap(img, i, dz0 / s_out, dz0 / a, dz0);
                }
            }
        }
        for b in self.balls {
            self.draw_ball(&fr, b, img);
        }
        // Beyond the far limit, or nothing at all: no return.
        for z in img.iter_mut() {
            if *z > far {
                *z = 0.0;
            }
        }
    }

    /// Rows whose pixel-centre `v_j` lies in `[lo, hi]`, clamped to the image.
    fn rows(&self, lo: f32, hi: f32) -> std::ops::RangeInclusive<usize> {
        let hh = 0.5 * self.cam.height as f32;
        let tv = self.cam.tan_half_v();
        // v_j = tv·(1 − (j + ½)/hh)  ⇔  j = hh·(1 − v/tv) − ½; v falls as j grows.
        let first = (hh * (1.0 - hi / tv) - 0.5).ceil().max(0.0);
        let last = (hh * (1.0 - lo / tv) - 0.5).floor().min(self.cam.height as f32 - 1.0);
        if !(first <= last) {
            #[allow(clippy::reversed_empty_ranges)]
            return 1..=0;
        }
        first as usize..=last as usize
    }

    /// min-writes `depth` into column `col` for rows with `v_j ∈ [lo, hi]`.
    fn fill_const(&self, img: &mut [f32], col: usize, lo: f32, hi: f32, depth: f32) {
        let w = self.cam.width;
        for j in self.rows(lo, hi) {
            let z = &mut img[j * w + col];
            if depth < *z {
                *z = depth;
            }
        }
    }

    /// min-writes a horizontal cap at height offset `dz` (depth `dz/v_j`) for rows with `v_j ∈ [lo, hi]`.
    fn fill_cap(&self, img: &mut [f32], col: usize, lo: f32, hi: f32, dz: f32) {
        let w = self.cam.width;
        let near = self.cam.near;
        for j in self.rows(lo, hi) {
            let depth = dz * self.t.inv_v[j];
            let z = &mut img[j * w + col];
            if depth >= near && depth < *z {
                *z = depth;
            }
        }
    }

    /// Per-pixel ray–sphere intersection inside the sphere's projected bounding rectangle.
    fn draw_ball(&self, fr: &super::CameraFrame, b: &Ball, img: &mut [f32]) {
        let cam = self.cam;
        let rel = [b.c[0] - fr.origin[0], b.c[1] - fr.origin[1]];
        // Sphere centre in camera coordinates (x right, y up, z forward).
        let zc = rel[0] * fr.forward[0] + rel[1] * fr.forward[1];
        let xc = rel[0] * fr.right[0] + rel[1] * fr.right[1];
        let yc = b.c[2] - fr.origin[2];
        let r = b.r;
        if zc + r < cam.near || zc - r > cam.max_range {
            return;
        }
        let (th, tv) = (cam.tan_half_h(), cam.tan_half_v());
        // Tangent planes x = u·z (resp. y = v·z) bound the silhouette when the sphere is in front.
        let (u_lo, u_hi, v_lo, v_hi) = if zc > r * 1.001 {
            let (a, b2) = tangent_slopes(xc, zc, r);
            let (c, d) = tangent_slopes(yc, zc, r);
            (a, b2, c, d)
        } else {
            (-th - 1.0, th + 1.0, -tv - 1.0, tv + 1.0)
        };
        let hw = 0.5 * cam.width as f32;
        let col0 = (hw * (1.0 + u_lo / th) - 0.5).floor().max(0.0) as usize;
        let col1 = ((hw * (1.0 + u_hi / th) - 0.5).ceil().max(0.0) as usize).min(cam.width - 1);
        let rows = self.rows(v_lo, v_hi);
        let oc2 = xc * xc + yc * yc + zc * zc - r * r;
        for j in rows {
            let v = self.t.v[j];
            for i in col0..=col1 {
                let u = self.t.u[i];
                // |s·(u, v, 1) − c|² = r²  →  A s² − 2 B s + C = 0.
                let a = u * u + v * v + 1.0;
                let bb = u * xc + v * yc + zc;
                let disc = bb * bb - a * oc2;
                if disc < 0.0 {
                    continue;
                }
                let sq = disc.sqrt();
                let mut s = (bb - sq) / a;
                if s < cam.near {
                    s = (bb + sq) / a;
                }
                let z = &mut img[j * cam.width + i];
                if s >= cam.near && s < *z {
                    *z = s;
                }
            }
        }
    }
}

/// Slopes `m` of the two lines `x = m·z` through the origin tangent to the
/// circle of radius `r` at `(x, z)` (requires `z > r`), smaller first.
fn tangent_slopes(x: f32, z: f32, r: f32) -> (f32, f32) {
    let ang = x.atan2(z);
    let half = (r / (x * x + z * z).sqrt()).min(1.0).asin();
    // Widen by a hair so a silhouette exactly on a pixel centre is still visited.
    ((ang - half).tan() - 1e-4, (ang + half).tan() + 1e-4)
}

impl Footprint {
    /// The parameter interval `[s_in, s_out]` of the 2D ray `o + s·d` inside the footprint.
    #[inline]
    fn interval(&self, o: [f32; 2], d: [f32; 2]) -> Option<(f32, f32)> {
        match *self {
            Footprint::Circle { c, r } => {
                let oc = [c[0] - o[0], c[1] - o[1]];
                let a = d[0] * d[0] + d[1] * d[1];
                let b = d[0] * oc[0] + d[1] * oc[1];
                let disc = b * b - a * (oc[0] * oc[0] + oc[1] * oc[1] - r * r);
                if disc < 0.0 {
                    return None;
                }
                let sq = disc.sqrt();
                Some(((b - sq) / a, (b + sq) / a))
            }
            Footprint::Rect { c, cs, half } => {
                // Into the box frame: rotate by −yaw.
                let q = [o[0] - c[0], o[1] - c[1]];
                let ol = [cs[0] * q[0] + cs[1] * q[1], -cs[1] * q[0] + cs[0] * q[1]];
                let dl = [cs[0] * d[0] + cs[1] * d[1], -cs[1] * d[0] + cs[0] * d[1]];
                let (mut t0, mut t1) = (f32::NEG_INFINITY, f32::INFINITY);
                for k in 0..2 {
                    if dl[k] == 0.0 {
                        if ol[k].abs() > half[k] {
                            return None;
                        }
                    } else {
                        let inv = 1.0 / dl[k];
                        let (a, b) = ((-half[k] - ol[k]) * inv, (half[k] - ol[k]) * inv);
                        let (a, b) = if a < b { (a, b) } else { (b, a) };
                        t0 = t0.max(a);
                        t1 = t1.min(b);
                    }
                }
                (t0 <= t1).then_some((t0, t1))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Solid;

    fn render_one(scene: &Scene, cam: &CameraModel, pose: Pose2) -> Vec<f32> {
        let mut r = CpuRenderer::new();
        r.set_scene(scene).unwrap();
        let mut out = vec![f32::NAN; cam.pixels()];
        r.render(cam, &[pose], &mut out).unwrap();
        out
    }

    #[test]
    fn wall_ahead_reads_its_z_depth_in_every_column() {
        // A wall 3 m ahead of the camera, perpendicular to the axis: constant z-depth, not ray length.
        let wall = Solid { shape: Shape::Cuboid { half_extents: [0.05, 10.0, 3.0] }, center: [3.0 + 0.05, 0.0, 0.0], yaw: 0.0 };
        let scene = Scene { bounds: [-10.0, -10.0, 10.0, 10.0], solids: vec![wall], floor: false };
        let cam = CameraModel::turtlebot(80, 64);
        let img = render_one(&scene, &cam, Pose2 { x: 0.087, y: 0.0, yaw: 0.0 });
        for z in &img {
            assert!((z - 3.0).abs() < 1e-5, "{z}");
        }
    }

    #[test]
    fn floor_row_depth_is_height_over_slope() {
        let scene = Scene { bounds: [-10.0, -10.0, 10.0, 10.0], solids: vec![], floor: true };
        let cam = CameraModel::turtlebot(80, 64);
        let img = render_one(&scene, &cam, Pose2::default());
        let j = 63;
        let want = 0.30 / -cam.v(j);
        assert!((img[j * 80 + 5] - want).abs() < 1e-5);
        // Top half looks up: no return.
        assert!(img[..32 * 80].iter().all(|&z| z == 0.0));
        // Rows just below the horizon are farther than 8 m: no return either.
        assert_eq!(img[32 * 80], 0.0);
    }

    #[test]
    fn low_box_shows_its_top_cap() {
        // A 0.2 m high box 1.5 m ahead: the camera (0.3 m) sees its top.
        let b = Solid { shape: Shape::Cuboid { half_extents: [0.5, 0.5, 0.1] }, center: [2.0, 0.0, 0.1], yaw: 0.3 };
        let scene = Scene { bounds: [-10.0, -10.0, 10.0, 10.0], solids: vec![b], floor: false };
        let cam = CameraModel::turtlebot(80, 64);
        let img = render_one(&scene, &cam, Pose2::default());
        let caps = (0..64).filter(|&j| {
            let z = img[j * 80 + 40];
            z > 0.0 && ((0.2 - 0.3) / cam.v(j) - z).abs() < 1e-5
        });
        assert!(caps.count() >= 2);
    }

    #[test]
    fn rejects_wrong_output_length() {
        let mut r = CpuRenderer::new();
        let cam = CameraModel::turtlebot(8, 4);
        assert!(r.render(&cam, &[Pose2::default()], &mut [0.0; 31]).is_err());
    }
}
