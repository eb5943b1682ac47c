//! The depth camera's geometry: a level pinhole mounted on the robot.
//!
//! Both renderers derive every ray from the numbers here, so that the GPU
//! projection and the CPU ray caster cannot disagree about where a pixel looks.
//!
//! Camera frame: forward is the robot's heading, right is forward rotated by
//! −90° about z, up is world z. A pixel (column `i`, row `j`, row 0 at the
//! top) looks along `forward + u_i·right + v_j·up` with
//! `u_i = (2(i + ½)/W − 1)·tan(hfov/2)` and `v_j = (1 − 2(j + ½)/H)·tan(hfov/2)·H/W`
//! (square pixels). Because the forward component of that direction is 1, the
//! ray parameter at a hit *is* the z-depth.

use crate::sim::Pose2;

/// Intrinsics and mounting of the depth camera.
///
/// Build it with [`CameraModel::turtlebot`] and change fields if needed;
/// every renderer reads all of them on every call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    /// Image width, pixels.
    pub width: usize,
    /// Image height, pixels.
    pub height: usize,
    /// Horizontal field of view, rad (58° for the Xtion PRO LIVE).
    pub hfov: f32,
    /// Height of the optical centre above the floor, m (0.30).
    pub mount_height: f32,
    /// Distance of the optical centre behind the robot's centre, m (0.087).
    pub mount_back: f32,
    /// Far limit of the renderers, m (z-depth): surfaces farther along the
    /// optical axis read 0 (no return). 8.0 = the `gazebo` profile's far clip.
    pub max_range: f32,
    /// Near limit of the renderers, m (z-depth): surfaces nearer are not seen
    /// (the GPU near plane; the CPU renderer skips them the same way).
    /// 0.01 m by default, far below anything visible from inside the robot's
    /// 0.176 m radius.
    pub near: f32,
}

impl CameraModel {
    /// The Turtlebot2's Xtion at `width`×`height`: 58° HFOV, square pixels,
    /// 0.30 m up, 0.087 m back, far limit 8 m, near limit 0.01 m.
    ///
    /// ```
    /// let cam = navrl::render::CameraModel::turtlebot(80, 64);
    /// assert!((cam.hfov.to_degrees() - 58.0).abs() < 1e-4);
    /// ```
    pub fn turtlebot(width: usize, height: usize) -> Self {
        CameraModel { width, height, hfov: 58f32.to_radians(), mount_height: 0.30, mount_back: 0.087, max_range: 8.0, near: 0.01 }
    }

    /// Pixels per image.
    pub fn pixels(&self) -> usize {
        self.width * self.height
    }

    /// tan(hfov/2): the horizontal extent of the image plane at unit depth.
    pub fn tan_half_h(&self) -> f32 {
        (0.5 * self.hfov).tan()
    }

    /// The vertical extent of the image plane at unit depth (square pixels).
    pub fn tan_half_v(&self) -> f32 {
        self.tan_half_h() * self.height as f32 / self.width as f32
    }

    /// Horizontal image-plane coordinate `u_i` of column `i`'s pixel centre
    /// (positive = right).
    pub fn u(&self, col: usize) -> f32 {
        (2.0 * (col as f32 + 0.5) / self.width as f32 - 1.0) * self.tan_half_h()
    }

    /// Vertical image-plane coordinate `v_j` of row `j`'s pixel centre
    /// (positive = up; row 0 is the top).
    pub fn v(&self, row: usize) -> f32 {
        (1.0 - 2.0 * (row as f32 + 0.5) / self.height as f32) * self.tan_half_v()
    }

    /// Checks the numbers a renderer relies on; `Err` names the bad field.
    pub fn validate(&self) -> crate::Result<()> {
        let bad = |what: &str| Err(crate::Error::Argument(format!("camera: {what}")));
        if self.width == 0 || self.height == 0 {
            return bad(&format!("size {}x{} must be at least 1x1", self.width, self.height));
        }
        if !(self.hfov > 0.0 && self.hfov < std::f32::consts::PI) {
            return bad(&format!("hfov {} rad must be in (0, pi)", self.hfov));
        }
        if !(self.near > 0.0 && self.max_range > self.near && self.max_range.is_finite()) {
            return bad(&format!("need 0 < near ({}) < max_range ({}), finite", self.near, self.max_range));
        }
        if !(self.mount_height.is_finite() && self.mount_back.is_finite()) {
            return bad("mount_height and mount_back must be finite");
        }
        Ok(())
    }

    /// The camera's pose for a robot pose.
    pub fn frame(&self, pose: Pose2) -> CameraFrame {
        let (s, c) = pose.yaw.sin_cos();
        CameraFrame {
            origin: [pose.x - self.mount_back * c, pose.y - self.mount_back * s, self.mount_height],
            forward: [c, s],
            right: [s, -c],
        }
    }
}

/// Where the camera is and where it looks, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraFrame {
    /// Optical centre (x, y, z), m.
    pub origin: [f32; 3],
    /// Unit optical axis in the floor plane (the camera is level).
    pub forward: [f32; 2],
    /// Unit image-right direction in the floor plane.
    pub right: [f32; 2],
}

impl CameraFrame {
    /// z-depth of a world point: its distance along the optical axis.
    pub fn depth_of(&self, p: [f32; 3]) -> f32 {
        (p[0] - self.origin[0]) * self.forward[0] + (p[1] - self.origin[1]) * self.forward[1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_behind_and_above_the_robot() {
        let cam = CameraModel::turtlebot(80, 64);
        let f = cam.frame(Pose2 { x: 1.0, y: 2.0, yaw: std::f32::consts::FRAC_PI_2 });
        assert!((f.origin[0] - 1.0).abs() < 1e-6);
        assert!((f.origin[1] - (2.0 - 0.087)).abs() < 1e-6);
        assert!((f.origin[2] - 0.30).abs() < 1e-6);
        // Looking along +y, right is +x.
        assert!((f.right[0] - 1.0).abs() < 1e-6 && f.right[1].abs() < 1e-6);
        assert!((f.depth_of([5.0, 4.0, 0.0]) - (2.0 + 0.087)).abs() < 1e-5);
    }

    #[test]
    fn pixel_centres_are_symmetric_and_square() {
        let cam = CameraModel::turtlebot(80, 64);
        assert!((cam.u(0) + cam.u(79)).abs() < 1e-6);
        assert!((cam.v(0) + cam.v(63)).abs() < 1e-6);
        // Square pixels: equal steps in u and v.
        let du = cam.u(1) - cam.u(0);
        let dv = cam.v(0) - cam.v(1);
        assert!((du - dv).abs() < 1e-6);
        assert!(cam.validate().is_ok());
        assert!(CameraModel { width: 0, ..cam }.validate().is_err());
    }
}
