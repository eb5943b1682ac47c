//! The neural-network layer: layers, heads, losses, Adam, the Q-networks and the learner.
//!
//! Built on [`crate::tensor`]. Every layer is generic over [`crate::tensor::Real`] and is
//! gradient-checked in f64; the whole networks match PyTorch (`tests/suite/nn_golden.rs`, produced by
//! `benches/pytorch_golden.py`). Checkpoints are safetensors with PyTorch `state_dict` names
//! (see `docs/PYTORCH.md`).

pub mod adam;
pub mod checkpoint;
pub mod dense;
pub mod head;
pub mod learner;
pub mod params;
pub mod qnet;

pub use learner::{Learner, LearnerConfig};
pub use qnet::{Algo, QNet, QNetConfig};
