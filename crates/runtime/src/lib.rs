//! What joins perimo's parts along the data path: the controller
//! (`perimo-controller`), a robot (the built-in simulator of `perimo-sim`, or
//! a driver over `perimo-ipc`) and the log (`perimo-log`).
//!
//! - [`bridge`]: the simulator's or a driver's state as the controller's
//!   feedback, and the controller's output as their command,
//! - [`wipe`]: the `perimo wipe` scenario on the built-in simulator, and its metrics,
//! - [`daemon`]: `perimo run`, the fixed-rate daemon,
//! - [`sim_server`]: `perimo sim-server`, the simulator as a robot driver,
//! - [`config`]: the daemon's TOML configuration file,
//! - [`out_dir`]: a run's output directory, held by one process and never
//!   overwritten silently,
//! - [`spec`]: the surfaces and coaches a scenario names,
//! - [`skills`]: the checks before a run starts from a skill, saving with a fallback,
//! - [`exit`]: exit codes, and output that never panics,
//! - [`sweep`]: a grid of `wipe` scenarios on every core, and the table of their metrics,
//! - [`stats`]: allocation-free force-error and latency statistics of the loop,
//! - [`Error`]: what can stop any of them.
#![warn(missing_docs)]

pub mod bridge;
mod clock;
pub mod config;
mod cycle_log;
pub mod daemon;
mod error;
pub mod exit;
pub mod out_dir;
pub mod sim_server;
pub mod skills;
pub mod spec;
pub mod stats;
pub mod sweep;
pub mod wipe;

pub use error::{Error, Role};
pub use spec::{CoachSpec, RobotArgs, SurfaceSpec, robot_of};
