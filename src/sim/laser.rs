//! The collision-sensing laser: 360 beams in the plane z = [`LASER_HEIGHT`],
//! cast exactly against the scene's cross-sections.
//!
//! Every solid cut by the scan plane is a disc or a rotated rectangle
//! ([`Section`]). Each is tested only against the beams inside the angular
//! interval it subtends from the robot (computed from its bounding circle or
//! its corners), so a scan costs a few hundred exact 2D ray tests instead of
//! 360 × solids 3D ray casts.

use std::f32::consts::{PI, TAU};

use super::robot::{LASER_BEAMS, LASER_HEIGHT, LASER_MAX_RANGE};
use super::scene::{wrap_angle, Pose2, Scene};
use super::section::Section;

/// A 360-beam laser bound to one scene.
#[derive(Debug, Clone)]
pub struct Laser {
    sections: Vec<Section>,
    /// Unit beam directions in the robot frame, beam 0 straight ahead, counter-clockwise.
    beams: Vec<[f32; 2]>,
    ranges: Vec<f32>,
}

impl Laser {
    /// A laser for `scene`: precomputes the scan-plane sections.
    pub fn new(scene: &Scene) -> Laser {
        let sections = scene.solids.iter().filter_map(|s| s.section_at(LASER_HEIGHT)).collect();
        let step = TAU / LASER_BEAMS as f32;
        let beams = (0..LASER_BEAMS).map(|k| [(k as f32 * step).cos(), (k as f32 * step).sin()]).collect();
        Laser { sections, beams, ranges: vec![LASER_MAX_RANGE; LASER_BEAMS] }
    }

    /// Scans from `pose` (robot centre) and returns the ranges, m, one per beam
    /// (beam k at yaw + k·1°); [`LASER_MAX_RANGE`] where nothing is hit, 0 when
    /// the centre is inside an obstacle.
    pub fn scan(&mut self, pose: Pose2) -> &[f32] {
        self.ranges.fill(LASER_MAX_RANGE);
        let o = [pose.x, pose.y];
        let (c, s) = (pose.yaw.cos(), pose.yaw.sin());
        let n = LASER_BEAMS as i64;
        let step = TAU / LASER_BEAMS as f32;
        for sec in &self.sections {
            // Angular interval [centre + lo, centre + hi] (world frame) that the section subtends.
            let (centre, lo, hi) = match *sec {
                Section::Circle { center, radius } => {
                    let (dx, dy) = (center[0] - o[0], center[1] - o[1]);
                    let d = (dx * dx + dy * dy).sqrt();
                    if d <= radius {
                        (0.0, -PI, PI)
                    } else {
                        let half = (radius / d).asin();
                        (dy.atan2(dx), -half, half)
                    }
                }
                Section::Rect { center, half, cos, sin } => {
                    if sec.signed_distance(o) <= 0.0 {
                        (0.0, -PI, PI)
                    } else {
                        let phi = (center[1] - o[1]).atan2(center[0] - o[0]);
                        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
                        for (sx, sy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                            let (lx, ly) = (sx * half[0], sy * half[1]);
                            let px = center[0] + cos * lx - sin * ly - o[0];
                            let py = center[1] + sin * lx + cos * ly - o[1];
                            let a = wrap_angle(py.atan2(px) - phi);
                            lo = lo.min(a);
                            hi = hi.max(a);
                        }
                        (phi, lo, hi)
                    }
                }
            };
            // Beam indices covering the interval, with one beam of slack against rounding.
            let rel = wrap_angle(centre - pose.yaw);
            let (k0, k1) = if hi - lo >= TAU - 2.0 * step {
                (0, n - 1)
            } else {
                (((rel + lo) / step).floor() as i64 - 1, ((rel + hi) / step).ceil() as i64 + 1)
            };
            match *sec {
                Section::Circle { center, radius } => {
                    // |o + t·d − c|² = r²: t² + 2bt + q = 0 with b = (o − c)·d, q = |o − c|² − r².
                    let (ox, oy) = (o[0] - center[0], o[1] - center[1]);
                    let q = ox * ox + oy * oy - radius * radius;
                    for k in k0..=k1 {
                        let k = k.rem_euclid(n) as usize;
                        let t = if q <= 0.0 {
                            0.0
                        } else {
                            let u = self.beams[k];
                            let b = ox * (c * u[0] - s * u[1]) + oy * (s * u[0] + c * u[1]);
                            let disc = b * b - q;
                            if b >= 0.0 || disc < 0.0 {
                                continue;
                            }
                            q / (-b + disc.sqrt())
                        };
                        if t < self.ranges[k] {
                            self.ranges[k] = t;
                        }
                    }
                }
                Section::Rect { center, half, cos, sin } => {
                    // Everything in the rectangle's frame: origin once, beams by one rotation.
                    let (dx, dy) = (o[0] - center[0], o[1] - center[1]);
                    let lo_ = [cos * dx + sin * dy, -sin * dx + cos * dy];
                    // Rotation from the robot frame to the rectangle frame: yaw − rect yaw.
                    let (rc, rs) = (c * cos + s * sin, s * cos - c * sin);
                    for k in k0..=k1 {
                        let k = k.rem_euclid(n) as usize;
                        let u = self.beams[k];
                        let d = [rc * u[0] - rs * u[1], rs * u[0] + rc * u[1]];
                        let mut t_near = f32::NEG_INFINITY;
                        let mut t_far = f32::INFINITY;
                        let mut miss = false;
                        for a in 0..2 {
                            if d[a].abs() < 1e-12 {
                                miss |= lo_[a].abs() > half[a];
                            } else {
                                let inv = 1.0 / d[a];
                                let (t0, t1) = ((-half[a] - lo_[a]) * inv, (half[a] - lo_[a]) * inv);
                                t_near = t_near.max(t0.min(t1));
                                t_far = t_far.min(t0.max(t1));
                            }
                        }
                        if miss || t_near > t_far || t_far < 0.0 {
                            continue;
                        }
                        let t = t_near.max(0.0);
                        if t < self.ranges[k] {
                            self.ranges[k] = t;
                        }
                    }
                }
            }
        }
        &self.ranges
    }

    /// The ranges of the last scan, m.
    pub fn ranges(&self) -> &[f32] {
        &self.ranges
    }

    /// The smallest range of the last scan, m.
    pub fn min_range(&self) -> f32 {
        self.ranges.iter().copied().fold(LASER_MAX_RANGE, f32::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::scene::{Shape, Solid};

    /// The culled scan equals a brute-force scan (every beam against every section).
    #[test]
    fn culling_matches_brute_force() {
        let mut solids = Vec::new();
        for i in 0..8 {
            let a = i as f32 * 0.8;
            let center = [2.0 * a.cos(), 1.5 * a.sin(), 0.25];
            solids.push(if i % 2 == 0 {
                Solid { shape: Shape::Cuboid { half_extents: [0.4, 0.1 + 0.05 * i as f32, 0.25] }, center, yaw: a }
            } else {
                Solid { shape: Shape::Cylinder { radius: 0.2, half_height: 0.25 }, center, yaw: 0.0 }
            });
        }
        solids.push(Solid { shape: Shape::Cuboid { half_extents: [5.0, 0.05, 0.25] }, center: [0.0, 3.0, 0.25], yaw: 0.0 });
        let scene = Scene { bounds: [-4.0, -4.0, 4.0, 4.0], solids, floor: true };
        let mut laser = Laser::new(&scene);
        for (j, pose) in [(0.1, 0.2, 0.3), (-0.5, 0.0, 3.0), (1.0, -1.0, -2.0), (0.0, 2.5, 1.57)].iter().enumerate() {
            let pose = Pose2 { x: pose.0, y: pose.1, yaw: pose.2 };
            let got = laser.scan(pose).to_vec();
            assert_eq!(got.len(), LASER_BEAMS);
            for (k, &g) in got.iter().enumerate() {
                let a = pose.yaw + k as f32 * TAU / LASER_BEAMS as f32;
                let dir = [a.cos(), a.sin()];
                let want = laser.sections.iter().filter_map(|s| s.ray([pose.x, pose.y], dir)).fold(LASER_MAX_RANGE, f32::min);
                assert!((g - want).abs() < 1e-4, "pose {j} beam {k}: {g} vs {want}");
            }
        }
    }
}
