//! perimo's inter-process communication: the `#[repr(C)]` shared-memory
//! messages ([`msg`]) and typed, polling iceoryx2 publish–subscribe ports
//! ([`transport`]).
//!
//! The services, under a prefix (default `perimo`):
//! - the robot protocol: `{prefix}/robot/state` ([`msg::RobotStateMsg`],
//!   from the driver) and `{prefix}/robot/command` ([`msg::RobotCommandMsg`],
//!   from the controller), each with one publisher at most: one driver
//!   serves a robot and one controller commands it
//!   ([`msg::Message::SINGLE_PUBLISHER`]);
//! - the coach and demonstrator: `{prefix}/coach/gesture`,
//!   `{prefix}/coach/markers`, `{prefix}/demo/pose`;
//! - the controller's state: `{prefix}/state`.
//!
//! The messages carry the domain's enumerations (phases, gestures, hands) as
//! `u32` codes; [`msg::codes`] is the one place that converts them.
#![warn(missing_docs)]

pub mod msg;
pub mod transport;
