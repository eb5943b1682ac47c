//! The static geometry of a world, as every consumer sees it.
//!
//! A world file is resolved into a [`Scene`]: the arena and a flat list of
//! [`Solid`]s (walls and every part of every compound obstacle) in the world
//! frame. The physics, both depth renderers, the laser, the planner's
//! occupancy grid and the report's maps all read this one description, so
//! they cannot disagree about where an obstacle is.
//!
//! Frame: x forward/east, y left/north, z up, metres, radians; the floor is
//! the plane z = 0 and the robot drives on it.

/// A primitive shape, centred on its [`Solid::center`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// An axis-aligned box before the solid's yaw is applied; half extents (x, y, z) in m.
    Cuboid {
        /// Half extents along the solid's local x, y, z, m.
        half_extents: [f32; 3],
    },
    /// A vertical cylinder (axis along z).
    Cylinder {
        /// Radius, m.
        radius: f32,
        /// Half of the height, m.
        half_height: f32,
    },
    /// A sphere.
    Sphere {
        /// Radius, m.
        radius: f32,
    },
}

/// One primitive placed in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solid {
    /// The shape.
    pub shape: Shape,
    /// Centre in the world frame (x, y, z), m.
    pub center: [f32; 3],
    /// Rotation about the world z axis, rad (boxes only change with it).
    pub yaw: f32,
}

/// The static geometry of a world.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The arena's extent in x and y: [x_min, y_min, x_max, y_max], m.
    /// Walls, when the world has them, are ordinary [`Solid`]s in `solids`.
    pub bounds: [f32; 4],
    /// Every primitive: walls and obstacle parts.
    pub solids: Vec<Solid>,
    /// Whether the floor plane z = 0 is drawn by the depth camera (it always
    /// supports the robot).
    pub floor: bool,
}

/// `a` wrapped into (−π, π]. Angles within ±3π (a sum or difference of two wrapped angles, the
/// hot laser and physics loops) take one add, no `fmod`; both paths give the same bits there.
pub fn wrap_angle(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    let a = if a.abs() < 3.0 * PI { a } else { a % TAU };
    if a > PI {
        a - TAU
    } else if a <= -PI {
        a + TAU
    } else {
        a
    }
}

/// A robot pose on the floor: position (x, y) in m and heading yaw in rad
/// (counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose2 {
    /// x, m.
    pub x: f32,
    /// y, m.
    pub y: f32,
    /// Heading, rad.
    pub yaw: f32,
}

#[cfg(test)]
mod tests {
    use super::wrap_angle;
    use std::f32::consts::{PI, TAU};

    #[test]
    fn wrap_angle_lands_in_the_half_open_interval() {
        assert_eq!(wrap_angle(0.5), 0.5);
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert_eq!(wrap_angle(1.5 * PI), 1.5 * PI - TAU);
        assert_eq!(wrap_angle(-1.5 * PI), -1.5 * PI + TAU);
        // beyond ±3π the fmod path: 7.25π is 1.25π past three turns, so −0.75π
        assert!((wrap_angle(7.25 * PI) + 0.75 * PI).abs() < 1e-5);
        assert!((wrap_angle(-7.25 * PI) - 0.75 * PI).abs() < 1e-5);
    }

    #[test]
    fn wrap_angle_fast_path_equals_fmod_bit_for_bit() {
        // below 3π one add gives exactly what a % TAU and one add give (Sterbenz: a − 2π is exact)
        for k in -30_000..=30_000 {
            let a = k as f32 * (3.0 * PI / 30_001.0);
            let r = a % TAU;
            let slow = if r > PI {
                r - TAU
            } else if r <= -PI {
                r + TAU
            } else {
                r
            };
            assert_eq!(wrap_angle(a).to_bits(), slow.to_bits(), "a = {a}");
        }
    }
}
