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
//! compared against; `tests/suite/render_reference.rs` also checks it against parry3d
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
    /// tan(hfov/2) and its vertical counterpart (libm's tan is too slow per span).
    th: f32,
    tv: f32,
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
        self.th = cam.tan_half_h();
        self.tv = cam.tan_half_v();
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
    /// Column-major depth scratch, one `[W, H]` image per view of the largest batch so far.
    scratch: Vec<f32>,
    /// Why this renderer was chosen, when `auto` chose it over an adapter: a few words
    /// (shown by `name`) and the long reason (`detail`).
    note: Option<(String, String)>,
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

    /// A renderer whose [`DepthRenderer::name`] also says in a few words why it was picked,
    /// and [`DepthRenderer::detail`] at length.
    pub fn with_note(note: impl Into<String>, detail: impl Into<String>) -> Self {
        CpuRenderer { note: Some((note.into(), detail.into())), ..Self::new() }
    }
}

impl DepthRenderer for CpuRenderer {
    fn name(&self) -> String {
        match &self.note {
            Some((note, _)) => format!("cpu ({note})"),
            None => "cpu".to_string(),
        }
    }

    fn detail(&self) -> Option<String> {
        self.note.as_ref().map(|(_, d)| d.clone())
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
                    self.prisms.push(Prism { foot: Footprint::Rect { c: [x, y], cs: [cs, sn], half: [hx, hy] }, z0: z - hz, z1: z + hz });
                }
                Shape::Cylinder { radius, half_height } => {
                    self.prisms.push(Prism { foot: Footprint::Circle { c: [x, y], r: radius }, z0: z - half_height, z1: z + half_height })
                }
                Shape::Sphere { radius } => self.balls.push(Ball { c: s.center, r: radius }),
            }
        }
        Ok(())
    }

    fn render(&mut self, camera: &CameraModel, poses: &[Pose2], out: &mut [f32]) -> Result<()> {
        check_render_args(camera, poses, out)?;
        self.tables.update(camera);
        let n = camera.pixels();
        let parallel = self.parallel && poses.len() > 1;
        let need = if parallel { out.len() } else { n };
        if self.scratch.len() < need {
            self.scratch.resize(need, 0.0);
        }
        let view = View { cam: camera, t: &self.tables, prisms: &self.prisms, balls: &self.balls, floor: self.floor };
        if parallel {
            (out.par_chunks_mut(n), self.scratch[..need].par_chunks_mut(n), poses.par_iter())
                .into_par_iter()
                .for_each(|(img, buf, p)| view.draw(*p, buf, img));
        } else {
            let buf = &mut self.scratch[..n];
            for (img, p) in out.chunks_mut(n).zip(poses) {
                view.draw(*p, buf, img);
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
    /// Renders one robot pose into `img` ([H, W], row-major), through the
    /// column-major scratch `buf` ([W, H]) so that every span is contiguous.
    fn draw(&self, pose: Pose2, buf: &mut [f32], img: &mut [f32]) {
        let cam = self.cam;
        let (w, h) = (cam.width, cam.height);
        let fr = cam.frame(pose);
        let (near, far) = (cam.near, cam.max_range);
        let hc = fr.origin[2];
        // Floor first: per row, z-depth −h/v (the plane z = 0 is below the camera when v < 0);
        // the same profile in every column.
        let (first, rest) = buf.split_at_mut(h);
        for (z, &iv) in first.iter_mut().zip(&self.t.inv_v) {
            let s = -hc * iv;
            *z = if self.floor && s >= near { s } else { f32::INFINITY };
        }
        for col in rest.chunks_exact_mut(h) {
            col.copy_from_slice(first);
        }
        let o = [fr.origin[0], fr.origin[1]];
        for p in self.prisms {
            // Cull by the footprint's bounding circle: behind, beyond far, or outside the
            // horizontal FOV; otherwise visit only the columns its tangents span.
            let (c, bound) = p.foot.bounding_circle();
            let rel = [c[0] - o[0], c[1] - o[1]];
            let zc = rel[0] * fr.forward[0] + rel[1] * fr.forward[1];
            let xc = rel[0] * fr.right[0] + rel[1] * fr.right[1];
            if zc + bound < near || zc - bound > far {
                continue;
            }
            let Some((c0, c1)) = self.columns(xc, zc, bound) else { continue };
            let foot = p.foot.for_view(o, fr.forward, fr.right);
            let (dz0, dz1) = (p.z0 - hc, p.z1 - hc);
            for i in c0..=c1 {
                let Some((s_in, s_out)) = foot.interval(self.t.u[i]) else { continue };
                if s_out < near || s_in > far {
                    continue;
                }
                let col = &mut buf[i * h..(i + 1) * h];
                if s_in >= near {
                    // Side wall: rows with v in [dz0/s_in, dz1/s_in], depth s_in.
                    self.fill_const(col, dz0 / s_in, dz1 / s_in, s_in);
                } else {
                    // The near plane cuts the prism: the back wall is the first surface.
                    self.fill_const(col, dz0 / s_out, dz1 / s_out, s_out);
                }
                let a = s_in.max(near);
                if dz1 < 0.0 {
                    // Camera above the top: the top cap, rows with v in [dz1/a, dz1/s_out].
                    self.fill_cap(col, dz1 / a, dz1 / s_out, dz1);
                }
                if dz0 > 0.0 {
                    // Camera below the bottom: the bottom cap, v in [dz0/s_out, dz0/a].
                    self.fill_cap(col, dz0 / s_out, dz0 / a, dz0);
                }
            }
        }
        for b in self.balls {
            self.draw_ball(&fr, b, buf);
        }
        // Transpose into the row-major output; beyond the far limit, or nothing at all: no return.
        transpose_clip(buf, img, w, h, far);
    }

    /// Columns spanned by a circle of radius `r` at camera coordinates (x, z)
    /// in the floor plane; all columns when it reaches the camera, None when
    /// it is outside the horizontal FOV.
    fn columns(&self, x: f32, z: f32, r: f32) -> Option<(usize, usize)> {
        let w = self.cam.width;
        if z <= r * 1.001 {
            return Some((0, w - 1));
        }
        let (lo, hi) = tangent_slopes(x, z, r);
        let (th, hw) = (self.t.th, 0.5 * w as f32);
        let (c0, c1) = (floor_i(hw * (1.0 + lo / th) - 0.5), ceil_i(hw * (1.0 + hi / th) - 0.5));
        if c1 < 0 || c0 > w as i64 - 1 {
            return None;
        }
        Some((c0.max(0) as usize, (c1 as usize).min(w - 1)))
    }

    /// Rows whose pixel-centre `v_j` lies in `[lo, hi]`, clamped to the image.
    fn rows(&self, lo: f32, hi: f32) -> std::ops::Range<usize> {
        let hh = 0.5 * self.cam.height as f32;
        let k = hh / self.t.tv;
        // v_j = tv·(1 − (j + ½)/hh)  ⇔  j = hh − k·v − ½; v falls as j grows.
        let first = ceil_i(hh - k * hi - 0.5).max(0);
        let end = (floor_i(hh - k * lo - 0.5) + 1).min(self.cam.height as i64);
        if first >= end {
            return 0..0;
        }
        first as usize..end as usize
    }

    /// min-writes `depth` into the rows of column `col` with `v_j ∈ [lo, hi]`.
    #[inline]
    fn fill_const(&self, col: &mut [f32], lo: f32, hi: f32, depth: f32) {
        for z in &mut col[self.rows(lo, hi)] {
            *z = if depth < *z { depth } else { *z };
        }
    }

    /// min-writes a horizontal cap at height offset `dz` (depth `dz/v_j`) for rows with `v_j ∈ [lo, hi]`.
    #[inline]
    fn fill_cap(&self, col: &mut [f32], lo: f32, hi: f32, dz: f32) {
        let near = self.cam.near;
        let r = self.rows(lo, hi);
        for (z, &iv) in col[r.clone()].iter_mut().zip(&self.t.inv_v[r]) {
            let depth = dz * iv;
            *z = if depth >= near && depth < *z { depth } else { *z };
        }
    }

    /// Per-pixel ray–sphere intersection inside the sphere's projected bounding
    /// rectangle; `buf` is column-major.
    fn draw_ball(&self, fr: &super::CameraFrame, b: &Ball, buf: &mut [f32]) {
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
        let Some((c0, c1)) = self.columns(xc, zc, r) else { return };
        // Tangent planes y = v·z bound the silhouette vertically when the sphere is in front.
        let rows = if zc > r * 1.001 {
            let (lo, hi) = tangent_slopes(yc, zc, r);
            self.rows(lo, hi)
        } else {
            0..cam.height
        };
        let h = cam.height;
        let oc2 = xc * xc + yc * yc + zc * zc - r * r;
        for i in c0..=c1 {
            let u = self.t.u[i];
            let col = &mut buf[i * h..(i + 1) * h];
            for j in rows.clone() {
                let v = self.t.v[j];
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
                let z = &mut col[j];
                if s >= cam.near && s < *z {
                    *z = s;
                }
            }
        }
    }
}

/// `dst[j·w + i] = clip(src[i·h + j])`: `src` is `[w, h]` (column-major),
/// `dst` is `[h, w]` (row-major), and depths beyond `far` (or infinite) become
/// 0. 8×8 blocks with fixed-size arrays, so that the compiler drops bounds
/// checks and uses vector compares; the ragged edges go one element at a time.
fn transpose_clip(src: &[f32], dst: &mut [f32], w: usize, h: usize, far: f32) {
    let clip = |z: f32| if z > far { 0.0 } else { z };
    let (wb, hb) = (w / 8 * 8, h / 8 * 8);
    for i0 in (0..wb).step_by(8) {
        let cols: &[f32] = &src[i0 * h..(i0 + 8) * h];
        for j0 in (0..hb).step_by(8) {
            let mut blk = [[0f32; 8]; 8];
            for (a, b) in blk.iter_mut().enumerate() {
                let c: &[f32; 8] = cols[a * h + j0..a * h + j0 + 8].try_into().expect("8 floats");
                *b = c.map(clip);
            }
            for b in 0..8 {
                let row: &mut [f32; 8] = (&mut dst[(j0 + b) * w + i0..(j0 + b) * w + i0 + 8]).try_into().expect("8 floats");
                *row = std::array::from_fn(|a| blk[a][b]);
            }
        }
        for j in hb..h {
            for a in 0..8 {
                dst[j * w + i0 + a] = clip(cols[a * h + j]);
            }
        }
    }
    for i in wb..w {
        for j in 0..h {
            dst[j * w + i] = clip(src[i * h + j]);
        }
    }
}

/// ⌊x⌋ as an integer without a libm call (saturating for huge or infinite x).
#[inline]
fn floor_i(x: f32) -> i64 {
    let t = x as i64;
    if (t as f32) > x {
        t - 1
    } else {
        t
    }
}

/// ⌈x⌉ as an integer without a libm call.
#[inline]
fn ceil_i(x: f32) -> i64 {
    -floor_i(-x)
}

/// Slopes `m` of the two lines `x = m·z` through the origin tangent to the
/// circle of radius `r` at `(x, z)` (requires `z > r`), smaller first:
/// the roots of `(z² − r²)m² − 2xz·m + x² − r² = 0`.
fn tangent_slopes(x: f32, z: f32, r: f32) -> (f32, f32) {
    let a = z * z - r * r;
    let sq = r * (x * x + a).max(0.0).sqrt();
    // Widen by a hair so a silhouette exactly on a pixel centre is still visited.
    ((x * z - sq) / a - 1e-4, (x * z + sq) / a + 1e-4)
}

/// A footprint seen from one camera: the 2D ray of column `u` is
/// `o + s·(forward + u·right)`, so everything but `u` is precomputed.
#[derive(Debug, Clone, Copy)]
enum ViewFoot {
    /// Box frame: ray origin, forward and right directions, half extents.
    Rect { ol: [f32; 2], lf: [f32; 2], lr: [f32; 2], half: [f32; 2] },
    /// Circle centre in camera coordinates (z forward, x right) and |oc|² − r².
    Circle { zc: f32, xc: f32, c: f32 },
}

impl Footprint {
    /// Centre and radius of a circle containing the footprint.
    fn bounding_circle(&self) -> ([f32; 2], f32) {
        match *self {
            Footprint::Rect { c, half, .. } => (c, (half[0] * half[0] + half[1] * half[1]).sqrt()),
            Footprint::Circle { c, r } => (c, r),
        }
    }

    /// The per-view precomputation for [`ViewFoot::interval`].
    fn for_view(&self, o: [f32; 2], f: [f32; 2], r: [f32; 2]) -> ViewFoot {
        match *self {
            Footprint::Circle { c, r: rad } => {
                let oc = [c[0] - o[0], c[1] - o[1]];
                ViewFoot::Circle {
                    zc: oc[0] * f[0] + oc[1] * f[1],
                    xc: oc[0] * r[0] + oc[1] * r[1],
                    c: oc[0] * oc[0] + oc[1] * oc[1] - rad * rad,
                }
            }
            Footprint::Rect { c, cs, half } => {
                // Into the box frame: rotate by −yaw.
                let rot = |v: [f32; 2]| [cs[0] * v[0] + cs[1] * v[1], -cs[1] * v[0] + cs[0] * v[1]];
                ViewFoot::Rect { ol: rot([o[0] - c[0], o[1] - c[1]]), lf: rot(f), lr: rot(r), half }
            }
        }
    }
}

impl ViewFoot {
    /// The interval `[s_in, s_out]` of z-depths inside the footprint along column `u`'s ray.
    #[inline]
    fn interval(&self, u: f32) -> Option<(f32, f32)> {
        match *self {
            ViewFoot::Circle { zc, xc, c } => {
                // d = forward + u·right, |d|² = 1 + u², d·oc = zc + u·xc.
                let a = 1.0 + u * u;
                let b = zc + u * xc;
                let disc = b * b - a * c;
                if disc < 0.0 {
                    return None;
                }
                let sq = disc.sqrt();
                let inv = 1.0 / a;
                Some(((b - sq) * inv, (b + sq) * inv))
            }
            ViewFoot::Rect { ol, lf, lr, half } => {
                let dl = [lf[0] + u * lr[0], lf[1] + u * lr[1]];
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
