//! The bridge between the controller and a robot: the built-in simulator's
//! state as the controller's [`Feedback`], the controller's [`Output`] as
//! the simulator's command or a driver's [`RobotCommandMsg`], and the
//! simulator every scenario, the daemon and the sim-server share.

use crate::SurfaceSpec;
use perimo_controller::{Controller, Feedback, JointCommander, MAX_JOINTS, Output, Phase};
use perimo_ipc::msg::{CommandMode, RobotCommandMsg, RobotStateMsg, STIFFNESS_LIMIT};
use perimo_sim::{Command, ImpedanceCommand, Robot, RobotModel, RobotState, SimConfig};

/// What the built-in simulator's robot reports at `time` (its wrist
/// sensor's wrench in the base frame).
#[must_use]
pub fn feedback_from_sim(time: f64, st: &RobotState) -> Feedback {
    Feedback {
        time,
        tool_position: st.tool_position,
        tool_orientation: st.tool_orientation,
        tool_velocity: [
            st.tool_velocity[0],
            st.tool_velocity[1],
            st.tool_velocity[2],
        ],
        wrench: st.wrench_base,
        q: st.q,
    }
}

/// What an external driver's state message reports at controller time
/// `time`, with the tool velocity `v` (m/s, from the Jacobian and `q̇`).
/// Joints beyond the message's `dof` are 0.
#[must_use]
pub fn feedback_from_msg(time: f64, m: &RobotStateMsg, v: [f64; 3]) -> Feedback {
    Feedback {
        time,
        tool_position: m.tool_position,
        tool_orientation: m.tool_orientation,
        tool_velocity: v,
        wrench: m.wrench,
        q: joints_of(&m.q, m.dof),
    }
}

/// The first `dof` entries of a message's joint array, the rest 0.
#[must_use]
pub fn joints_of(q: &[f64; MAX_JOINTS], dof: u32) -> [f64; MAX_JOINTS] {
    let n = (dof as usize).min(MAX_JOINTS);
    let mut out = [0.0; MAX_JOINTS];
    out[..n].copy_from_slice(&q[..n]);
    out
}

/// The cut-off of the simulated sensor's low-pass filter, Hz.
pub const SENSOR_LOWPASS_HZ: f64 = 100.0;

/// The simulator of a scenario (and of the daemon's built-in simulator and
/// the sim-server): `robot` at `rate_hz` with the surface under its wiping
/// centre, 0.05 N of sensor noise and a low-pass on the sensor at 100 Hz, or
/// at a quarter of the rate below 400 Hz (a cut-off must stay below the
/// Nyquist frequency, half the rate: 100 Hz refused every rate under 200 Hz).
#[must_use]
pub fn sim_config(robot: RobotModel, surface: SurfaceSpec, rate_hz: f64, seed: u64) -> SimConfig {
    with_scene(
        SimConfig::for_robot(robot),
        robot.nominal_wiping_center(),
        surface,
        rate_hz,
        seed,
    )
}

/// [`sim_config`] for any arm: a preset's, or one from its URDF placed by
/// [`perimo_sim::Placement::find`] (the surface then lies at its wiping
/// centre).
///
/// # Errors
/// The URDF's problem, or an arm that cannot wipe in front of itself.
pub fn sim_config_for(
    robot: &Robot,
    surface: SurfaceSpec,
    rate_hz: f64,
    seed: u64,
) -> Result<SimConfig, perimo_sim::SimError> {
    match robot {
        Robot::Preset(m) => Ok(sim_config(*m, surface, rate_hz, seed)),
        Robot::Urdf(spec) => {
            let c = SimConfig::for_arm(spec.clone())?;
            let center = c.wiping_center.unwrap_or_default();
            Ok(with_scene(c, center, surface, rate_hz, seed))
        }
    }
}

fn with_scene(
    mut c: SimConfig,
    center: [f64; 3],
    surface: SurfaceSpec,
    rate_hz: f64,
    seed: u64,
) -> SimConfig {
    c.rate_hz = rate_hz;
    c.seed = seed;
    c.surface = surface.sim_surface(center);
    c.sensor.noise_std_n = 0.05;
    c.sensor.lowpass_cutoff_hz = SENSOR_LOWPASS_HZ.min(rate_hz / 4.0);
    c
}

/// The simulator's command for a controller's output: the joint angles for a
/// position-controlled arm (the controller's own in joint space, else the IK
/// of its Cartesian command), the Cartesian impedance target otherwise.
pub fn sim_command(out: &Output, joints: Option<&mut JointCommander>, q: &[f64; 7]) -> Command {
    let cmd = &out.command;
    match joints {
        Some(_) if out.joint_position.is_some() => Command::JointPosition {
            q: out.joint_position.unwrap_or(*q),
        },
        Some(j) => Command::JointPosition { q: j.solve(cmd, q) },
        None => Command::CartesianImpedance(ImpedanceCommand {
            position: cmd.position,
            orientation: cmd.orientation,
            stiffness: cmd.stiffness,
            damping_ratio: cmd.damping_ratio,
            feedforward_wrench: [0.0; 6],
        }),
    }
}

/// A driver's command message for a controller's output, as
/// [`sim_command`] decides it: joint positions for a position-controlled
/// arm, a Cartesian impedance target (stiffness clamped to what a message
/// may carry) otherwise; for an arm of `dof` joints.
pub fn command_msg(
    out: &Output,
    joints: Option<&mut JointCommander>,
    q: &[f64; 7],
    dof: u32,
    now_ns: u64,
    sequence: u64,
) -> RobotCommandMsg {
    let cmd = &out.command;
    let mut m = RobotCommandMsg {
        timestamp_ns: now_ns,
        sequence,
        dof,
        target_position: cmd.position,
        target_orientation: cmd.orientation,
        ..RobotCommandMsg::default()
    };
    for (s, c) in m.stiffness.iter_mut().zip(&cmd.stiffness) {
        *s = c.clamp(0.0, STIFFNESS_LIMIT);
    }
    match joints {
        Some(j) => {
            m.mode = CommandMode::JointPosition as u32;
            // Joint space: the controller's own joint angles; else the IK.
            m.q = out.joint_position.unwrap_or_else(|| j.solve(cmd, q));
        }
        None => {
            m.mode = CommandMode::CartesianImpedance as u32;
            m.q = *q;
        }
    }
    m
}

/// The phase and frequency (rad/s) of the motion: the oscillator's estimate
/// while the controller learns from the demonstration, the DMP's after.
#[must_use]
pub fn phase_estimate(c: &Controller) -> (f64, f64) {
    if c.phase() == Phase::Demonstrate {
        (c.learner().oscillator().phase(), c.learner().frequency())
    } else {
        (c.dmp().phase(), c.dmp().frequency())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use perimo_controller::CartesianCommand;
    use perimo_ipc::msg::Message;

    #[test]
    fn command_messages_validate() {
        let cmd = CartesianCommand {
            position: [0.5, 0.0, 0.2],
            orientation: [1.0, 0.0, 0.0, 0.0],
            stiffness: [2e5; 6],
            damping_ratio: 0.9,
        };
        let out = Output {
            command: cmd,
            ..Output::default()
        };
        let m = command_msg(&out, None, &[0.0; 7], 7, 1_000, 3);
        m.validate(1_000, 1_000_000).unwrap();
        assert_eq!(m.mode, CommandMode::CartesianImpedance as u32);
        assert_eq!(m.stiffness, [STIFFNESS_LIMIT; 6]);
    }
}
