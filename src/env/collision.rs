//! Where a collision came from: the nearest laser beam's bearing and range, and whether
//! that bearing is one the depth camera sees.

/// The nearest obstacle of one laser scan, in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CollisionPoint {
    /// Bearing of the nearest beam, degrees in (−180, 180]: 0 straight ahead, counter-clockwise
    /// (to the robot's left) positive.
    pub bearing_deg: f32,
    /// That beam's range, m.
    pub range_m: f32,
    /// The bearing lies within the camera's horizontal field of view (|bearing| ≤ half-FOV).
    pub in_fov: bool,
}

/// The nearest beam of `laser` (ranges, m, beams evenly spaced counter-clockwise from beam 0
/// straight ahead, as [`crate::env::Env::laser`] gives them) and whether its bearing lies within
/// `half_fov_rad` of straight ahead (the camera's half horizontal FOV,
/// [`crate::render::CameraModel::hfov`] / 2).
///
/// The first of equally near beams wins, so a scan from inside an obstacle (all ranges 0) gives
/// bearing 0. The bearing is from the robot's centre: the camera sits on the same axis, a few
/// centimetres behind it (`CameraModel::mount_back`), which this test ignores. An empty scan has
/// no nearest beam: range +∞, bearing 0, not in the FOV.
///
/// ```
/// use navrl::env::collision_point;
/// let mut laser = vec![5.0f32; 360];
/// laser[350] = 0.2; // 10° to the right
/// let c = collision_point(&laser, 29f32.to_radians());
/// assert_eq!((c.bearing_deg, c.range_m, c.in_fov), (-10.0, 0.2, true));
/// ```
pub fn collision_point(laser: &[f32], half_fov_rad: f32) -> CollisionPoint {
    let Some((k, &range)) = laser.iter().enumerate().reduce(|best, b| if b.1 < best.1 { b } else { best }) else {
        return CollisionPoint { bearing_deg: 0.0, range_m: f32::INFINITY, in_fov: false };
    };
    let deg = k as f64 * 360.0 / laser.len() as f64;
    let bearing = if deg > 180.0 { deg - 360.0 } else { deg };
    let bearing = bearing as f32;
    // In f32, as the camera's FOV is: the Turtlebot's ±29° beams lie exactly on its edge, inside.
    CollisionPoint { bearing_deg: bearing, range_m: range, in_fov: bearing.abs().to_radians() <= half_fov_rad }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_range(k: usize) -> Vec<f32> {
        let mut l = vec![3.0f32; 360];
        l[k] = 1.0;
        l
    }

    #[test]
    fn bearings_wrap_into_the_half_open_interval() {
        let half = 29f32.to_radians();
        let at = |k: usize| collision_point(&at_range(k), half);
        assert_eq!(at(0).bearing_deg, 0.0);
        assert_eq!(at(90).bearing_deg, 90.0);
        assert_eq!(at(180).bearing_deg, 180.0);
        assert_eq!(at(181).bearing_deg, -179.0);
        assert_eq!(at(270).bearing_deg, -90.0);
        assert!(at(29).in_fov && at(331).in_fov && !at(30).in_fov && !at(330).in_fov);
        let turtlebot = 0.5 * crate::render::CameraModel::turtlebot(80, 64).hfov;
        assert!(collision_point(&at_range(29), turtlebot).in_fov && !collision_point(&at_range(30), turtlebot).in_fov);
        assert_eq!(collision_point(&[0.0; 360], half).bearing_deg, 0.0, "inside an obstacle: first beam");
        assert_eq!(collision_point(&[], half).range_m, f32::INFINITY);
    }
}
