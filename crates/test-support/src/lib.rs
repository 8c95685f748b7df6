//! What perimo's tests and benchmarks share (a dev-only crate, not
//! published):
//!
//! - [`alloc`]: a counting global allocator, to prove a step allocation-free;
//! - [`fixtures`] (feature `controller`): a point robot on an elastic table;
#![warn(missing_docs)]

pub mod alloc;
#[cfg(feature = "controller")]
pub mod fixtures;
