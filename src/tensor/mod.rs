//! The tensor kernels under the networks: scalar types, a thread pool, GEMM and convolution.
//!
//! Everything here works on plain contiguous slices with explicit shapes (f32 in the product,
//! f64 in gradient checks, see [`Real`]). Weights use PyTorch's layouts (OIHW convolutions,
//! `[out, in]` linear layers) so that they move to and from PyTorch without transposes;
//! activations between convolutions are channels-last internally (see [`conv`]).
//! This module imports nothing else of navrl.

pub mod alloc;
pub mod conv;
pub mod gemm;
pub mod gradcheck;
pub mod pool;
pub mod real;

pub use gemm::{gemm, MatMut, MatRef};
pub use pool::{Par, SharedMut, ThreadPool};
pub use real::Real;
