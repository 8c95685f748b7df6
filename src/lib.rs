//! perimo: a real-time controller that learns, adapts and lets a person coach
//! periodic motion primitives (Gams et al. 2016).
//!
//! This library holds the daemon's I/O infrastructure:
//!
//! - [`msg`]: `#[repr(C)]` shared-memory message types with validation,
//! - [`transport`]: typed, polling iceoryx2 publish–subscribe ports,
//! - [`rtqueue`]: a bounded lock-free queue from the real-time loop to a
//!   non-real-time thread,
//! - [`mcaplog`]: an MCAP logger with Foxglove-compatible JSON schemas.
#![warn(missing_docs)]

pub mod mcaplog;
pub mod msg;
pub mod rtqueue;
pub mod transport;
