//! The simulator: world files, the rapier world, the differential-drive robot and the laser.

pub mod laser;
pub mod physics;
pub mod procedural;
pub mod robot;
pub mod scene;
pub mod section;
pub mod world;
mod world_file;

pub use laser::Laser;
pub use physics::{Physics, PhysicsConfig};
pub use scene::{wrap_angle, Pose2, Scene, Shape, Solid};
pub use section::Section;
pub use world::{EpisodeRules, StartJitter, World};
