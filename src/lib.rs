//! perimo: a real-time controller that learns, adapts and lets a person coach
//! periodic motion primitives (Gams et al. 2016).
//!
//! - [`controller`]: the controller (phases, safety, one allocation-free step per cycle),
//! - [`config`]: the daemon's TOML configuration file,
//! - [`daemon`]: `perimo run` (the fixed-rate daemon) and `perimo sim-server`,
//! - [`scenario`]: the `perimo wipe` scenario on the built-in simulator, and its metrics,
//!
//! - [`msg`]: `#[repr(C)]` shared-memory message types with validation,
//! - [`transport`]: typed, polling iceoryx2 publish–subscribe ports,
//! - [`rtqueue`]: a bounded lock-free queue from the real-time loop to a
//!   non-real-time thread,
//! - [`mcaplog`]: an MCAP logger with Foxglove-compatible JSON schemas,
//! - [`stats`]: allocation-free force-error and latency statistics of the loop.
#![warn(missing_docs)]

pub mod config;
pub mod controller;
pub mod daemon;
pub mod mcaplog;
pub mod msg;
pub mod rtqueue;
pub mod scenario;
pub mod stats;
pub mod transport;
