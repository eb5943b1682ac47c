//! Triangle meshes of a [`Scene`]'s solids, for the GPU renderer.
//!
//! Boxes are exact (12 triangles). Cylinders and spheres are tessellated
//! finely enough that no point of the mesh is farther than [`SURFACE_TOL`]
//! from the true surface: vertices are pushed out to the "mid radius", so the
//! polygon's error is split evenly between its vertices (outside) and its
//! edge/face centres (inside). The floor is not meshed here: the GPU draws it
//! per view around the camera.

use crate::sim::{Scene, Shape, Solid};
use std::f32::consts::{PI, TAU};

/// Largest distance between a tessellated surface and the true one, m (0.5 mm).
///
/// With it, a ray meeting a curved surface at incidence θ sees a depth error of
/// at most about `SURFACE_TOL / cos θ`, within 1 cm for all but the outermost
/// ~0.1 % of a silhouette's width (cos θ < 0.05).
pub const SURFACE_TOL: f32 = 5e-4;

/// An indexed triangle list in world coordinates.
#[derive(Debug, Default, Clone)]
pub struct Mesh {
    /// Vertex positions (x, y, z), m.
    pub positions: Vec<[f32; 3]>,
    /// Three indices per triangle.
    pub indices: Vec<u32>,
}

impl Mesh {
    /// Meshes every solid of `scene`.
    pub fn from_scene(scene: &Scene) -> Mesh {
        let mut m = Mesh::default();
        for s in &scene.solids {
            m.add_solid(s);
        }
        m
    }

    /// Appends one solid.
    pub fn add_solid(&mut self, s: &Solid) {
        match s.shape {
            Shape::Cuboid { half_extents } => self.add_box(s.center, s.yaw, half_extents),
            Shape::Cylinder { radius, half_height } => self.add_cylinder(s.center, radius, half_height),
            Shape::Sphere { radius } => self.add_sphere(s.center, radius),
        }
    }

    fn base(&self) -> u32 {
        self.positions.len() as u32
    }

    fn add_box(&mut self, c: [f32; 3], yaw: f32, h: [f32; 3]) {
        let b = self.base();
        let (sn, cs) = yaw.sin_cos();
        for k in 0..8 {
            let lx = if k & 1 == 0 { -h[0] } else { h[0] };
            let ly = if k & 2 == 0 { -h[1] } else { h[1] };
            let lz = if k & 4 == 0 { -h[2] } else { h[2] };
            self.positions.push([c[0] + cs * lx - sn * ly, c[1] + sn * lx + cs * ly, c[2] + lz]);
        }
        // Faces as quads of corner indices (bit 0 = +x, bit 1 = +y, bit 2 = +z).
        const QUADS: [[u32; 4]; 6] = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]];
        for q in QUADS {
            self.indices.extend([b + q[0], b + q[1], b + q[2], b + q[0], b + q[2], b + q[3]]);
        }
    }

    fn add_cylinder(&mut self, c: [f32; 3], r: f32, hh: f32) {
        let n = cylinder_segments(r);
        // Mid radius: vertices at 2r/(1 + cos(π/n)), so the polygon straddles the circle.
        let half = PI / n as f32;
        let rv = 2.0 * r / (1.0 + half.cos());
        let b = self.base();
        for k in 0..n {
            let a = TAU * k as f32 / n as f32;
            let (x, y) = (c[0] + rv * a.cos(), c[1] + rv * a.sin());
            self.positions.push([x, y, c[2] - hh]);
            self.positions.push([x, y, c[2] + hh]);
        }
        let centres = self.base();
        self.positions.push([c[0], c[1], c[2] - hh]);
        self.positions.push([c[0], c[1], c[2] + hh]);
        for k in 0..n {
            let (i0, i1) = (b + 2 * k, b + 2 * ((k + 1) % n));
            self.indices.extend([i0, i1, i1 + 1, i0, i1 + 1, i0 + 1]);
            self.indices.extend([centres, i0, i1, centres + 1, i1 + 1, i0 + 1]);
        }
    }

    fn add_sphere(&mut self, c: [f32; 3], r: f32) {
        let n = sphere_segments(r);
        let rings = n.div_ceil(2).max(2);
        // Faces span at most ~√2·π/n rad; push vertices out so the error is split.
        let alpha = std::f32::consts::SQRT_2 * PI / n as f32;
        let rv = 2.0 * r / (1.0 + alpha.cos());
        let b = self.base();
        for i in 0..=rings {
            let phi = PI * i as f32 / rings as f32; // from the north pole
            let (sp, cp) = phi.sin_cos();
            for k in 0..n {
                let a = TAU * k as f32 / n as f32;
                self.positions.push([c[0] + rv * sp * a.cos(), c[1] + rv * sp * a.sin(), c[2] + rv * cp]);
            }
        }
        for i in 0..rings {
            for k in 0..n {
                let (k1, row, next) = ((k + 1) % n, b + i * n, b + (i + 1) * n);
                self.indices.extend([row + k, next + k, next + k1, row + k, next + k1, row + k1]);
            }
        }
    }
}

/// Segments of a circle of radius `r` with mid-radius error ≤ [`SURFACE_TOL`]:
/// the error is `r·tan²(π/2n)`.
pub fn cylinder_segments(r: f32) -> u32 {
    let n = PI / (2.0 * (SURFACE_TOL / r.max(1e-6)).sqrt().atan());
    (n.ceil() as u32).clamp(12, 1024)
}

/// Longitude segments of a sphere of radius `r` (twice the latitude rings).
pub fn sphere_segments(r: f32) -> u32 {
    let alpha = 2.0 * (SURFACE_TOL / r.max(1e-6)).sqrt().atan();
    ((std::f32::consts::SQRT_2 * PI / alpha).ceil() as u32).clamp(12, 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tessellated_vertices_stay_within_tolerance() {
        for r in [0.05f32, 0.3, 1.0, 2.5] {
            let mut m = Mesh::default();
            m.add_cylinder([0.0; 3], r, 0.5);
            m.add_sphere([0.0; 3], r);
            for p in &m.positions {
                let rc = (p[0] * p[0] + p[1] * p[1]).sqrt();
                let rs = (rc * rc + p[2] * p[2]).sqrt();
                assert!(rc < 1e-6 || (rc - r).abs() <= SURFACE_TOL * 1.01 || (rs - r).abs() <= SURFACE_TOL * 1.01);
            }
            // Edge midpoint of the cylinder polygon: inside by at most the tolerance.
            let n = cylinder_segments(r) as f32;
            let mid = 2.0 * r / (1.0 + (PI / n).cos()) * (PI / n).cos();
            assert!(r - mid <= SURFACE_TOL * 1.01, "r {r}: {}", r - mid);
        }
    }

    #[test]
    fn box_has_twelve_triangles() {
        let mut m = Mesh::default();
        m.add_box([1.0, 2.0, 0.5], 0.4, [0.5, 0.25, 0.5]);
        assert_eq!((m.positions.len(), m.indices.len()), (8, 36));
        assert!(m.indices.iter().all(|&i| i < 8));
    }
}
