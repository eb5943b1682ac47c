//! navrl: deep-reinforcement-learning navigation of a simulated Turtlebot2 from depth images.
//!
//! One crate holds the simulator (`sim`, `render`, `env`), the hand-written
//! tensor/CNN library (`tensor`, `nn`), the RL algorithms (`replay`, `agent`),
//! the training and evaluation loops (`train`, `eval`), the classical baseline
//! (`planner`) and the reports (`report`). Dependencies flow one way; each module imports
//! only modules before it in this order (checked by `tests/suite/layers.rs`, drawn in
//! docs/ARCHITECTURE.md): `error`, `fsutil`, `resources`, `tomlfile`, `shipped`, `tensor`,
//! `checkpoint`, `sim`, `planner`, `render`, `env`, `nn`, `replay`, `config`, `agent`,
//! `episodes`, `eval`, `export`, `report`, `train`, `sweep`, `cli`.
#![warn(missing_docs)]

pub mod agent;
pub mod checkpoint;
pub mod cli;
pub mod config;
pub mod env;
pub mod episodes;
pub mod error;
pub mod eval;
pub mod export;
pub mod fsutil;
pub mod nn;
pub mod planner;
pub mod render;
pub mod replay;
pub mod report;
pub mod resources;
pub mod shipped;
pub mod sim;
pub mod sweep;
pub mod tensor;
pub mod tomlfile;
pub mod train;

pub use error::{Error, Result};
