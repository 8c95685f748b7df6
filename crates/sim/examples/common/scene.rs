//! The scene shared by `steps_per_second` and `trajectory_digest`: the
//! arm's command at time `t` (6 N pressed in torque/impedance mode, a
//! 0.105 rad shoulder offset in joint-position mode, the target sliding
//! ±4 cm left–right at 0.5 Hz) and the tilted table under its wiping centre.

use perimo_sim::{Command, ControlMode, ImpedanceCommand, SimConfig, Surface, World};

/// The table tilted by 0.1 rad about y and 0.05 rad about x under the
/// arm's wiping centre.
pub fn tilted_table(config: &SimConfig) -> Surface {
    let c = match &config.robot {
        perimo_sim::Robot::Preset(m) => m.nominal_wiping_center(),
        perimo_sim::Robot::Urdf(_) => config.wiping_center.unwrap_or_default(),
    };
    Surface::Tilted {
        height: c[2],
        angle_x_rad: 0.05,
        angle_y_rad: 0.1,
        center: [c[0], c[1]],
    }
}

/// The arm's command at time `t`.
pub fn command(world: &World, t: f64) -> Command {
    let home = world.home_configuration();
    let y = 0.04 * (std::f64::consts::TAU * 0.5 * t).sin();
    match world.config().control {
        ControlMode::JointPosition { .. } => {
            let mut q = home;
            q[0] += 0.105;
            q[2] += y; // upper-arm rotation sweeps the tool sideways
            Command::JointPosition { q }
        }
        _ => {
            let p = world.kinematics().tool_tip_pose(&home);
            let q = p.rotation.quaternion();
            let mut cmd = ImpedanceCommand::hold(
                [p.translation.x, p.translation.y + y, p.translation.z],
                [q.i, q.j, q.k, q.w],
            );
            cmd.stiffness[2] = 0.0;
            cmd.feedforward_wrench[2] = -6.0;
            Command::CartesianImpedance(cmd)
        }
    }
}
