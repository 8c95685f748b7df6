//! Helpers shared by the integration tests.
#![allow(dead_code)]

use perimo_sim::{Command, ImpedanceCommand, RobotModel, SimConfig, World};

/// An impedance command that holds the current pose, compliant along z and
/// pressing `force_n` down.
pub fn press_command(world: &World, force_n: f64) -> Command {
    let s = *world.state();
    let mut cmd = ImpedanceCommand::hold(s.tool_position, s.tool_orientation);
    cmd.stiffness[2] = 0.0;
    cmd.feedforward_wrench[2] = -force_n;
    Command::CartesianImpedance(cmd)
}

/// Steps `n` times with the same command.
pub fn run(world: &mut World, cmd: &Command, n: usize) {
    for _ in 0..n {
        world.step(cmd).expect("step");
    }
}

/// Default config of `robot` in torque/impedance mode.
pub fn impedance_config(robot: RobotModel) -> SimConfig {
    let mut c = SimConfig::for_robot(robot);
    c.control = perimo_sim::ControlMode::default_torque_impedance();
    c
}

/// A unique temporary file path for this test process.
pub fn temp_path(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("perimo-sim-{}-{name}", std::process::id()))
}
