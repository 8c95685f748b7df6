//! The robot protocol's messages (state and command) and the controller's published state.

use super::checks::*;
use super::{CommandMode, MAX_JOINTS, MSG_VERSION, Message, MsgError, STIFFNESS_LIMIT, codes};
use iceoryx2::prelude::ZeroCopySend;

// ----------------------------------------------------------------------------
// StateMsg
// ----------------------------------------------------------------------------

/// The controller's published state (service `perimo/state`), once per
/// control cycle. 144 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("perimo::StateMsg")]
#[repr(C)]
pub struct StateMsg {
    /// Offset 0: [`MSG_VERSION`].
    pub version: u32,
    /// Offset 4: controller phase, a [`codes::phase`] code.
    pub phase: u32,
    /// Offset 8: CLOCK_MONOTONIC time of the control cycle, ns.
    pub timestamp_ns: u64,
    /// Offset 16: controller time since start, s.
    pub time_s: f64,
    /// Offset 24: oscillator phase φ, rad (paper eq. (6)).
    pub phi: f64,
    /// Offset 32: oscillator frequency Ω, rad/s (paper eq. (7)).
    pub omega: f64,
    /// Offset 40: measured tool position, m, base frame.
    pub tool_position: [f64; 3],
    /// Offset 64: desired tool position, m, base frame.
    pub desired_position: [f64; 3],
    /// Offset 88: measured force on the tool, N, base frame.
    pub force: [f64; 3],
    /// Offset 112: desired contact force (magnitude along the surface
    /// normal), N.
    pub desired_force: f64,
    /// Offset 120: number of completed periods of the motion.
    pub period_index: u64,
    /// Offset 128: control cycles that missed their deadline since start.
    pub deadline_misses: u64,
    /// Offset 136: log records dropped because the log queue was full.
    pub dropped_log_records: u64,
}

impl Default for StateMsg {
    fn default() -> Self {
        Self {
            version: MSG_VERSION,
            phase: codes::PHASE_IDLE,
            timestamp_ns: 0,
            time_s: 0.0,
            phi: 0.0,
            omega: 0.0,
            tool_position: [0.0; 3],
            desired_position: [0.0; 3],
            force: [0.0; 3],
            desired_force: 0.0,
            period_index: 0,
            deadline_misses: 0,
            dropped_log_records: 0,
        }
    }
}

impl Message for StateMsg {
    const SERVICE: &'static str = "state";
    const TYPE_NAME: &'static str = "perimo::StateMsg";

    fn timestamp_ns(&self) -> u64 {
        self.timestamp_ns
    }

    fn validate(&self, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError> {
        check_version(self.version)?;
        check_time(self.timestamp_ns, now_ns, max_age_ns)?;
        check_enum("phase", self.phase, codes::PHASE_MAX)?;
        check_finite("time_s", &[self.time_s])?;
        check_finite("phi", &[self.phi])?;
        check_finite("omega", &[self.omega])?;
        check_position("tool_position", &self.tool_position)?;
        check_position("desired_position", &self.desired_position)?;
        check_finite("force", &self.force)?;
        check_finite("desired_force", &[self.desired_force])?;
        Ok(())
    }
}

// ----------------------------------------------------------------------------
// RobotStateMsg
// ----------------------------------------------------------------------------

/// Measured state of the robot from an external driver (service
/// `perimo/robot/state`). 240 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("perimo::RobotStateMsg")]
#[repr(C)]
pub struct RobotStateMsg {
    /// Offset 0: [`MSG_VERSION`].
    pub version: u32,
    /// Offset 4: number of joints, 1..=[`MAX_JOINTS`]; entries of `q`/`qd`
    /// beyond it are ignored (not validated).
    pub dof: u32,
    /// Offset 8: CLOCK_MONOTONIC sampling time, ns.
    pub timestamp_ns: u64,
    /// Offset 16: driver's sequence number, +1 per message.
    pub sequence: u64,
    /// Offset 24: joint positions, rad (or m for prismatic joints).
    pub q: [f64; MAX_JOINTS],
    /// Offset 80: joint velocities, rad/s (or m/s).
    pub qd: [f64; MAX_JOINTS],
    /// Offset 136: tool position, m, base frame.
    pub tool_position: [f64; 3],
    /// Offset 160: tool orientation, unit quaternion `[x, y, z, w]`.
    pub tool_orientation: [f64; 4],
    /// Offset 192: wrench the environment exerts on the tool, base frame:
    /// `[fx, fy, fz, tx, ty, tz]` in N and Nm.
    pub wrench: [f64; 6],
}

impl Default for RobotStateMsg {
    fn default() -> Self {
        Self {
            version: MSG_VERSION,
            dof: MAX_JOINTS as u32,
            timestamp_ns: 0,
            sequence: 0,
            q: [0.0; MAX_JOINTS],
            qd: [0.0; MAX_JOINTS],
            tool_position: [0.0; 3],
            tool_orientation: [0.0, 0.0, 0.0, 1.0],
            wrench: [0.0; 6],
        }
    }
}

impl Message for RobotStateMsg {
    const SERVICE: &'static str = "robot/state";
    const TYPE_NAME: &'static str = "perimo::RobotStateMsg";
    const SINGLE_PUBLISHER: bool = true;

    fn timestamp_ns(&self) -> u64 {
        self.timestamp_ns
    }

    fn validate(&self, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError> {
        check_version(self.version)?;
        check_time(self.timestamp_ns, now_ns, max_age_ns)?;
        let n = check_count("dof", self.dof, 1, MAX_JOINTS)?;
        check_finite("q", &self.q[..n])?;
        check_finite("qd", &self.qd[..n])?;
        check_position("tool_position", &self.tool_position)?;
        check_quaternion("tool_orientation", &self.tool_orientation)?;
        check_finite("wrench", &self.wrench)?;
        Ok(())
    }
}

// ----------------------------------------------------------------------------
// RobotCommandMsg
// ----------------------------------------------------------------------------

/// Command to an external robot driver (service `perimo/robot/command`).
/// 192 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("perimo::RobotCommandMsg")]
#[repr(C)]
pub struct RobotCommandMsg {
    /// Offset 0: [`MSG_VERSION`].
    pub version: u32,
    /// Offset 4: a [`CommandMode`] (0 joint position, 1 Cartesian impedance).
    pub mode: u32,
    /// Offset 8: CLOCK_MONOTONIC time of the control cycle, ns.
    pub timestamp_ns: u64,
    /// Offset 16: controller's sequence number, +1 per command.
    pub sequence: u64,
    /// Offset 24: number of joints, 1..=[`MAX_JOINTS`]; entries of `q` beyond
    /// it are ignored (not validated).
    pub dof: u32,
    /// Offset 28: padding, must be 0.
    pub reserved0: u32,
    /// Offset 32: joint position targets (joint position mode), rad or m.
    pub q: [f64; MAX_JOINTS],
    /// Offset 88: Cartesian target position (impedance mode), m, base frame.
    pub target_position: [f64; 3],
    /// Offset 112: Cartesian target orientation (impedance mode), unit
    /// quaternion `[x, y, z, w]`.
    pub target_orientation: [f64; 4],
    /// Offset 144: Cartesian stiffness `[kx, ky, kz, krx, kry, krz]`, N/m and
    /// Nm/rad, each in 0..=[`STIFFNESS_LIMIT`].
    pub stiffness: [f64; 6],
}

impl Default for RobotCommandMsg {
    fn default() -> Self {
        Self {
            version: MSG_VERSION,
            mode: CommandMode::JointPosition as u32,
            timestamp_ns: 0,
            sequence: 0,
            dof: MAX_JOINTS as u32,
            reserved0: 0,
            q: [0.0; MAX_JOINTS],
            target_position: [0.0; 3],
            target_orientation: [0.0, 0.0, 0.0, 1.0],
            stiffness: [0.0; 6],
        }
    }
}

impl Message for RobotCommandMsg {
    const SERVICE: &'static str = "robot/command";
    const TYPE_NAME: &'static str = "perimo::RobotCommandMsg";
    const SINGLE_PUBLISHER: bool = true;

    fn timestamp_ns(&self) -> u64 {
        self.timestamp_ns
    }

    fn validate(&self, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError> {
        check_version(self.version)?;
        check_time(self.timestamp_ns, now_ns, max_age_ns)?;
        check_enum("mode", self.mode, CommandMode::MAX)?;
        let n = check_count("dof", self.dof, 1, MAX_JOINTS)?;
        check_reserved("reserved0", self.reserved0.into())?;
        check_finite("q", &self.q[..n])?;
        check_position("target_position", &self.target_position)?;
        check_quaternion("target_orientation", &self.target_orientation)?;
        check_range("stiffness", &self.stiffness, 0.0, STIFFNESS_LIMIT)?;
        Ok(())
    }
}
