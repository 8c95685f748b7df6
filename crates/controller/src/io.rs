//! What goes into a control cycle ([`Feedback`], [`Inputs`]) and what comes
//! out ([`Output`], [`CartesianCommand`]).

use crate::Transition;
use perimo_adapt::GestureFrame;

/// What the robot reports each cycle (base frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Feedback {
    /// Time, s.
    pub time: f64,
    /// Tool (sponge face) position, m.
    pub tool_position: [f64; 3],
    /// Tool orientation, unit quaternion `[x, y, z, w]`.
    pub tool_orientation: [f64; 4],
    /// Tool linear velocity, m/s.
    pub tool_velocity: [f64; 3],
    /// Force (N) and torque (N m) that the environment exerts on the tool.
    pub wrench: [f64; 6],
    /// Joint angles, rad.
    pub q: [f64; 7],
}

/// Coach and demonstrator inputs of one cycle (all optional).
#[derive(Debug, Clone, Copy, Default)]
pub struct Inputs<'a> {
    /// A new demonstration sample (tool position, m) and the time since the previous one, s.
    pub demo: Option<([f64; 3], f64)>,
    /// The latest valid gesture, if a coach is seen.
    pub gesture: Option<&'a GestureFrame>,
    /// The coach's markers (marker field), if seen.
    pub markers: Option<&'a [[f64; 3]]>,
}

/// The command for the robot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CartesianCommand {
    /// Tool position, m.
    pub position: [f64; 3],
    /// Tool orientation, unit quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
    /// Stiffness per direction (x, y, z in N/m, rotations in N m/rad).
    pub stiffness: [f64; 6],
    /// Damping ratio.
    pub damping_ratio: f64,
}

/// What a cycle produced.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Output {
    /// The command.
    pub command: CartesianCommand,
    /// The DMP's output (the learned feed-forward), m.
    pub feedforward: [f64; 3],
    /// Desired force along z, N.
    pub desired_force: f64,
    /// Clamped force error along z, N.
    pub force_error: f64,
    /// True when a coach acted this cycle.
    pub coaching: bool,
    /// The transition of this cycle, if any.
    pub transition: Option<Transition>,
    /// True when the wrench was rejected this cycle (non-finite or frozen).
    pub sensor_rejected: bool,
    /// True when the command was clamped to the workspace box.
    pub workspace_clamped: bool,
    /// Joint-space mode: the DMP's joint angles, rad (the Cartesian
    /// `command` is their forward kinematics); `None` in task space.
    pub joint_position: Option<[f64; 7]>,
}
