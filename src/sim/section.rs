//! Horizontal cross-sections of the scene's solids, and exact 2D queries on them.
//!
//! Every solid in a [`Scene`](super::Scene) is a vertical prism (box rotated
//! about z, vertical cylinder) or a sphere, so its intersection with a
//! horizontal plane is a rotated rectangle or a disc. The laser (a fan of rays
//! in one plane), the start/goal validation and the solvability check only
//! need these 2D shapes, which gives exact answers at a fraction of the cost of
//! 3D ray casting.

use super::scene::{Shape, Solid};

/// A solid's cross-section in a horizontal plane, world frame (x, y), m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Section {
    /// A disc.
    Circle {
        /// Centre (x, y), m.
        center: [f32; 2],
        /// Radius, m.
        radius: f32,
    },
    /// A rectangle rotated by `yaw` about its centre.
    Rect {
        /// Centre (x, y), m.
        center: [f32; 2],
        /// Half extents along the rectangle's local x and y, m.
        half: [f32; 2],
        /// cos(yaw), kept to avoid recomputing it per query.
        cos: f32,
        /// sin(yaw).
        sin: f32,
    },
}

impl Solid {
    /// Lowest and highest z of the solid, m.
    pub fn z_range(&self) -> (f32, f32) {
        let h = match self.shape {
            Shape::Cuboid { half_extents } => half_extents[2],
            Shape::Cylinder { half_height, .. } => half_height,
            Shape::Sphere { radius } => radius,
        };
        (self.center[2] - h, self.center[2] + h)
    }

    /// The cross-section in the plane at height `z`, or `None` if the plane misses the solid.
    pub fn section_at(&self, z: f32) -> Option<Section> {
        self.footprint(z, z)
    }

    /// The union of the cross-sections over the band `z_lo..=z_hi` (the
    /// solid's shadow on the floor, restricted to that band), or `None` if the
    /// band misses the solid.
    ///
    /// For prisms every section is the same; for a sphere it is the widest one
    /// inside the band.
    pub fn footprint(&self, z_lo: f32, z_hi: f32) -> Option<Section> {
        let (lo, hi) = self.z_range();
        if z_hi < lo || z_lo > hi {
            return None;
        }
        let center = [self.center[0], self.center[1]];
        Some(match self.shape {
            Shape::Cuboid { half_extents } => {
                Section::Rect { center, half: [half_extents[0], half_extents[1]], cos: self.yaw.cos(), sin: self.yaw.sin() }
            }
            Shape::Cylinder { radius, .. } => Section::Circle { center, radius },
            Shape::Sphere { radius } => {
                let cz = self.center[2];
                let dz = if cz < z_lo {
                    z_lo - cz
                } else if cz > z_hi {
                    cz - z_hi
                } else {
                    0.0
                };
                Section::Circle { center, radius: (radius * radius - dz * dz).max(0.0).sqrt() }
            }
        })
    }
}

impl Section {
    /// Signed distance from point `p` to the section's boundary, m: negative inside.
    pub fn signed_distance(&self, p: [f32; 2]) -> f32 {
        match *self {
            Section::Circle { center, radius } => {
                let (dx, dy) = (p[0] - center[0], p[1] - center[1]);
                (dx * dx + dy * dy).sqrt() - radius
            }
            Section::Rect { center, half, cos, sin } => {
                let (dx, dy) = (p[0] - center[0], p[1] - center[1]);
                // Into the rectangle's frame: rotate by -yaw.
                let lx = (cos * dx + sin * dy).abs() - half[0];
                let ly = (-sin * dx + cos * dy).abs() - half[1];
                let outside = (lx.max(0.0).powi(2) + ly.max(0.0).powi(2)).sqrt();
                outside + lx.max(ly).min(0.0)
            }
        }
    }

    /// Distance along the ray `origin + t·dir` (|dir| = 1) to the first boundary
    /// point with t ≥ 0, or `None` if the ray misses. An origin inside the
    /// section returns `Some(0.0)`: the sensor is inside an obstacle.
    pub fn ray(&self, origin: [f32; 2], dir: [f32; 2]) -> Option<f32> {
        match *self {
            Section::Circle { center, radius } => {
                let (ox, oy) = (origin[0] - center[0], origin[1] - center[1]);
                let c = ox * ox + oy * oy - radius * radius;
                if c <= 0.0 {
                    return Some(0.0);
                }
                let b = ox * dir[0] + oy * dir[1];
                if b >= 0.0 {
                    return None;
                }
                let disc = b * b - c;
                if disc < 0.0 {
                    return None;
                }
                // Numerically stable form of -b - sqrt(disc): c / (-b + sqrt(disc)).
                Some(c / (-b + disc.sqrt()))
            }
            Section::Rect { center, half, cos, sin } => {
                let (dx, dy) = (origin[0] - center[0], origin[1] - center[1]);
                let o = [cos * dx + sin * dy, -sin * dx + cos * dy];
                let d = [cos * dir[0] + sin * dir[1], -sin * dir[0] + cos * dir[1]];
                // Slab method in the rectangle's frame.
                let mut t_near = f32::NEG_INFINITY;
                let mut t_far = f32::INFINITY;
                for k in 0..2 {
                    if d[k].abs() < 1e-12 {
                        if o[k].abs() > half[k] {
                            return None;
                        }
                    } else {
                        let inv = 1.0 / d[k];
                        let (a, b) = ((-half[k] - o[k]) * inv, (half[k] - o[k]) * inv);
                        let (a, b) = if a < b { (a, b) } else { (b, a) };
                        t_near = t_near.max(a);
                        t_far = t_far.min(b);
                    }
                }
                if t_near > t_far || t_far < 0.0 {
                    None
                } else {
                    Some(t_near.max(0.0))
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(yaw: f32) -> Section {
        Solid { shape: Shape::Cuboid { half_extents: [1.0, 0.5, 0.3] }, center: [2.0, 0.0, 0.3], yaw }.section_at(0.1).unwrap()
    }

    #[test]
    fn rect_ray_and_distance() {
        let r = rect(0.0);
        assert!((r.ray([0.0, 0.0], [1.0, 0.0]).unwrap() - 1.0).abs() < 1e-6);
        assert_eq!(r.ray([0.0, 0.0], [-1.0, 0.0]), None);
        assert!((r.signed_distance([0.0, 0.0]) - 1.0).abs() < 1e-6);
        assert!((r.signed_distance([2.0, 0.0]) + 0.5).abs() < 1e-6);
        // Rotated by 90°: the long side now lies along y, so the near face is 0.5 m closer.
        let r = rect(std::f32::consts::FRAC_PI_2);
        assert!((r.ray([0.0, 0.0], [1.0, 0.0]).unwrap() - 1.5).abs() < 1e-5);
        assert!((r.signed_distance([2.0, 2.0]) - 1.0).abs() < 1e-5);
    }

    #[test]
    fn circle_ray_and_sphere_band() {
        let s = Solid { shape: Shape::Sphere { radius: 0.5 }, center: [3.0, 0.0, 0.5], yaw: 0.0 };
        // At z = 0.2 the sphere's section has radius sqrt(0.25 - 0.09) = 0.4.
        let c = s.section_at(0.2).unwrap();
        assert!((c.ray([0.0, 0.0], [1.0, 0.0]).unwrap() - 2.6).abs() < 1e-5);
        assert_eq!(c.ray([0.0, 1.0], [1.0, 0.0]), None);
        assert_eq!(s.section_at(1.1), None);
        // A band that contains the centre gives the full radius.
        assert_eq!(s.footprint(0.0, 0.6), Some(Section::Circle { center: [3.0, 0.0], radius: 0.5 }));
        assert_eq!(c.ray([3.0, 0.0], [1.0, 0.0]), Some(0.0));
    }
}
