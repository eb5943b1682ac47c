//! Experience replay: a prioritized n-step buffer that stores each depth frame once as u8.
//!
//! - [`SumTree`]: f64 prefix sums for proportional sampling.
//! - [`FrameStore`]: quantised frames and per-step goal features.
//! - [`n_step_target`]: n-step returns with termination vs truncation.
//! - [`PrioritizedReplay`]: the buffer (stratified sampling, IS weights,
//!   generation-checked priority updates, save/load).
//!
//! This module never imports `nn`: the learner consumes [`SampledBatch`]
//! and hands back per-sample losses.

mod config;
mod frame_store;
mod nstep;
mod persist;
mod prioritized;
mod sum_tree;

pub use config::{ReplayConfig, MAX_STACK};
pub use frame_store::{dequantise, quantise, FrameStore};
pub use nstep::{n_step_target, NStepTarget, StepRecord};
pub use prioritized::{PrioritizedReplay, SampledBatch, TransitionView};
pub use sum_tree::SumTree;
