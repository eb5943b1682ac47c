//! navrl: deep-reinforcement-learning navigation of a simulated Turtlebot2 from depth images.
//!
//! One crate holds the simulator (`sim`, `render`, `env`), the hand-written
//! tensor/CNN library (`tensor`, `nn`), the RL algorithms (`replay`, `agent`),
//! the training and evaluation loops (`train`, `eval`), the classical baseline
//! (`planner`) and the reports (`report`). Dependencies flow one way:
//! `tensor <- nn <- agent <- train`, `replay <- agent`, `sim <- render <- env`;
//! `shipped` (the built-in configs and worlds) sits below `config` and `sim`.
#![warn(missing_docs)]

pub mod agent;
pub mod cli;
pub mod config;
pub mod env;
pub mod error;
pub mod eval;
pub mod fsutil;
pub mod nn;
pub mod planner;
pub mod render;
pub mod replay;
pub mod report;
pub mod resources;
pub mod shipped;
pub mod sim;
pub mod tensor;
pub mod train;

pub use error::{Error, Result};
