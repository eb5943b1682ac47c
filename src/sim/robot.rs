//! The Turtlebot2's dimensions and limits, shared by the physics,
//! the sensors, the world validation and the planner.

/// Collision radius of the whole robot (Kobuki base), m.
pub const ROBOT_RADIUS: f32 = 0.176;
/// Height of the robot's collision cylinder (base plus plates), m. Obstacle
/// parts entirely above this (a table top) do not touch the robot.
pub const ROBOT_HEIGHT: f32 = 0.42;
/// Height of the Kobuki base, m (for drawing; the collider uses [`ROBOT_HEIGHT`]).
pub const BASE_HEIGHT: f32 = 0.109;
/// Wheel separation, m.
pub const WHEEL_SEPARATION: f32 = 0.23;
/// Wheel radius, m.
pub const WHEEL_RADIUS: f32 = 0.035;
/// Largest linear speed, m/s.
pub const MAX_LINEAR_SPEED: f32 = 0.7;
/// Largest angular speed, rad/s (110 °/s).
pub const MAX_ANGULAR_SPEED: f32 = 1.92;
/// Linear acceleration limit of the velocity smoother, m/s².
pub const MAX_LINEAR_ACCEL: f32 = 1.0;
/// Angular acceleration limit of the velocity smoother, rad/s².
pub const MAX_ANGULAR_ACCEL: f32 = 2.0;
/// Control period: one env step, s (assumed).
pub const CONTROL_PERIOD: f32 = 0.2;
/// Height of the collision-sensing laser's scan plane above the floor, m
/// (assumed: just above the base, so that every obstacle standing on the
/// floor cuts the plane).
pub const LASER_HEIGHT: f32 = 0.15;
/// Number of laser beams, evenly spread over 360°, beam 0 straight ahead, counter-clockwise.
pub const LASER_BEAMS: usize = 360;
/// Laser maximum range, m; beams that hit nothing read this.
pub const LASER_MAX_RANGE: f32 = 10.0;
