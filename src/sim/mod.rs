//! The simulator: world files, the rapier world, the differential-drive robot and the laser.

pub mod scene;

pub use scene::{Pose2, Scene, Shape, Solid};
