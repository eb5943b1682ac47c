//! The reference renderer: one parry3d ray cast per pixel per solid.
//!
//! Slow (≈ W·H·solids ray casts) and kept only to check [`super::CpuRenderer`]'s
//! closed forms against an independent implementation. Rays start on the near
//! plane and are cast non-solid, so a camera whose near plane cuts a solid sees
//! the inside of its far wall — the same rule as GPU near-plane clipping.

use super::{check_render_args, CameraModel, DepthRenderer};
use crate::sim::{Pose2, Scene, Shape};
use crate::Result;
use parry3d::math::{Pose, Vector};
use parry3d::query::Ray;
use parry3d::shape::{Ball, Cuboid, Cylinder, HalfSpace, SharedShape};

/// Per-pixel parry3d ray casting (tests only; see the module docs).
#[derive(Default)]
pub struct RefRenderer {
    shapes: Vec<(Pose, SharedShape)>,
}

impl RefRenderer {
    /// An empty renderer.
    pub fn new() -> Self {
        Self::default()
    }
}

impl DepthRenderer for RefRenderer {
    fn name(&self) -> String {
        "parry3d reference".to_string()
    }

    fn set_scene(&mut self, scene: &Scene) -> Result<()> {
        self.shapes.clear();
        if scene.floor {
            self.shapes.push((Pose::IDENTITY, SharedShape::new(HalfSpace::new(Vector::Z))));
        }
        for s in &scene.solids {
            let t = Vector::new(s.center[0], s.center[1], s.center[2]);
            let (pose, shape) = match s.shape {
                Shape::Cuboid { half_extents: [x, y, z] } => {
                    (Pose::new(t, Vector::new(0.0, 0.0, s.yaw)), SharedShape::new(Cuboid::new(Vector::new(x, y, z))))
                }
                // parry's cylinder axis is local y: turn it onto z.
                Shape::Cylinder { radius, half_height } => {
                    (Pose::new(t, Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0)), SharedShape::new(Cylinder::new(half_height, radius)))
                }
                Shape::Sphere { radius } => (Pose::from_translation(t), SharedShape::new(Ball::new(radius))),
            };
            self.shapes.push((pose, shape));
        }
        Ok(())
    }

    fn render(&mut self, camera: &CameraModel, poses: &[Pose2], out: &mut [f32]) -> Result<()> {
        check_render_args(camera, poses, out)?;
        let (w, near, far) = (camera.width, camera.near, camera.max_range);
        for (img, p) in out.chunks_mut(camera.pixels()).zip(poses) {
            let fr = camera.frame(*p);
            for (k, z) in img.iter_mut().enumerate() {
                let (u, v) = (camera.u(k % w), camera.v(k / w));
                // Forward component 1: the ray parameter is the z-depth.
                let d = Vector::new(fr.forward[0] + u * fr.right[0], fr.forward[1] + u * fr.right[1], v);
                let o = Vector::new(fr.origin[0], fr.origin[1], fr.origin[2]) + d * near;
                let ray = Ray::new(o, d);
                let best =
                    self.shapes.iter().filter_map(|(pose, sh)| sh.cast_ray(pose, &ray, far - near, false)).fold(f32::INFINITY, f32::min);
                *z = if best.is_finite() { near + best } else { 0.0 };
            }
        }
        Ok(())
    }
}
