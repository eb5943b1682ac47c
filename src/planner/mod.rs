//! The classical baseline: occupancy grid, Dijkstra/A*, QP path smoothing and a DWA
//! local planner — ROS's navigation stack, rebuilt on the known map.
//!
//! `grid` turns a [`crate::sim::Scene`] into a ROS-style inflated cost grid,
//! `search` finds the cost-optimal 8-connected path, `smooth` straightens it with
//! a clarabel QP inside the free corridor, `dwa` follows it at the control
//! period, and `baseline` ties them into a policy that drives an episode.
//! `kinematic` is a unicycle stand-in for the simulator, for tests and benchmarks. The
//! baseline's episode driver lives in `crate::eval::baseline` and its episodes are scored by the
//! agents' evaluation (`crate::eval::output`); this module depends on `sim` (and the leaf
//! modules) only.

pub mod baseline;
pub mod draw;
pub mod dwa;
pub mod grid;
pub mod kinematic;
pub mod search;
pub mod smooth;

pub use baseline::{Baseline, BaselineConfig, Envelope, EpisodePlan};
pub use dwa::{Dwa, DwaCommand, DwaParams};
pub use grid::{CostGrid, GridConfig};
pub use search::{Algorithm, GridPath, Search};
