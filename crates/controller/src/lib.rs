//! The perimo controller: demonstrate → reproduce → seek contact → adapt ⇄
//! coach, and hold (safe stop), one allocation-free [`Controller::step`] per
//! control cycle (Gams et al. 2016, §5).
//!
//! The controller is robot-agnostic: it reads [`Feedback`] (tool pose and
//! velocity, the wrist wrench, joint angles) and writes a
//! [`CartesianCommand`] (tool position, orientation, stiffness) that a
//! torque-controlled arm tracks with its impedance law, or that
//! [`JointCommander`] turns into joint angles for a position-controlled arm.
//! It depends on the laws (`perimo-dmp`, `perimo-adapt`) only: neither a
//! physics engine nor the IPC.
//!
//! By default ([`MotionSpace::Task`]) the DMP is 3-DOF, on the tool position
//! in the robot's base frame; the tool keeps the orientation it had when the
//! controller started (pointing down). In [`MotionSpace::Joint`] the DMP
//! encodes the arm's 6 or 7 joint angles (§4.3): the demonstration's tool
//! positions are turned into joint angles by inverse kinematics (as if the
//! arm had been guided kinesthetically), and the coach's task-space coupling
//! and coaching errors reach the joint DMP through the damped pseudo-inverse
//! of the Jacobian, `C_q = J† C_y`, eq. (37). The joint-space motion runs in
//! free space (there is no force adaptation in joint space: the laws of §3
//! act on the tool position), as the paper's Fig. 10 on the CB-i arm.
//!
//! - [`config`]: [`ControllerConfig`], every parameter and its range,
//! - [`phase`]: [`Phase`] and [`Transition`],
//! - [`io`]: a cycle's [`Feedback`], [`Inputs`] and [`Output`],
//! - [`controller`]: [`Controller`] and its step, stage by stage,
//! - [`joint`]: joint space and [`JointCommander`],
//! - [`rtqueue`]: the bounded lock-free queue from the loop to a
//!   non-real-time thread (logs, published state).
#![warn(missing_docs)]

/// Joints of the arms the controller commands (the size of every joint
/// array: feedback, commands, messages and logs).
pub const MAX_JOINTS: usize = 7;

mod coach;
pub mod config;
pub mod controller;
pub mod io;
pub mod joint;
pub mod phase;
pub mod rtqueue;

pub use config::{
    ConfigError, ControllerConfig, FORGETTING_REFERENCE_RATE_HZ, JOINT_DOFS, JOINT_SPACE_DAMPING,
    KERNEL_NEIGHBOUR_OVERLAP, MAX_FORCE_TARGET_N, MAX_STIFFNESS_N_PER_M, MAX_STIFFNESS_NM_PER_RAD,
    MotionSpace, PushCoaching, RATE_RANGE_HZ, kernel_width_range,
};
pub use controller::Controller;
pub use io::{CartesianCommand, Feedback, Inputs, Output};
pub use joint::JointCommander;
pub use phase::{Phase, Transition};
