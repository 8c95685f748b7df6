//! Control modes: joint position tracking within 1 mrad; Cartesian
//! impedance stiffness within 5 % (push test).
#![allow(clippy::needless_range_loop)] // index loops over several parallel arrays

use crate::common;

use perimo_sim::{Command, ControlMode, ImpedanceCommand, RobotModel, SimConfig, Surface, World};

fn track(robot: RobotModel, offset: [f64; 7]) {
    let mut config = SimConfig::for_robot(robot);
    config.control = ControlMode::default_joint_position();
    config.surface = Surface::None;
    let mut world = World::new(config).expect("world");
    let home = robot.home_configuration();
    let mut target = home;
    for (t, o) in target.iter_mut().zip(offset) {
        *t += o;
    }
    let cmd = Command::JointPosition { q: target };
    common::run(&mut world, &cmd, 1500);
    let s = world.state();
    for i in 0..7 {
        let e = (s.q[i] - target[i]).abs();
        assert!(e < 1e-3, "{robot:?} joint {i}: error {e} rad");
    }
}

#[test]
fn armar3_tracks_joint_positions_within_1_mrad() {
    track(
        RobotModel::Armar3,
        [0.1, 0.05, -0.1, -0.2, 0.1, 0.05, -0.05],
    );
}

#[test]
fn lwr4_position_mode_tracks_within_1_mrad() {
    track(RobotModel::KukaLwr4, [0.2, -0.1, 0.3, 0.1, -0.2, 0.1, 0.3]);
}

#[test]
fn position_mode_holds_against_contact_within_1_mrad() {
    // ARMAR-III at home is 5 cm above the table: lowering the shoulder by
    // 0.105 rad presses the sponge by a few mm (several N); the 5000 N m/rad
    // servo deflects by τ/K < 1 mrad under that load.
    let robot = RobotModel::Armar3;
    let mut world = World::new(SimConfig::for_robot(robot)).expect("world");
    let mut q = robot.home_configuration();
    q[0] += 0.105;
    let cmd = Command::JointPosition { q };
    common::run(&mut world, &cmd, 1500);
    let s = world.state();
    assert!(s.in_contact);
    assert!(
        s.wrench_base[2] > 2.0,
        "pressing force {}",
        s.wrench_base[2]
    );
    // Contact force and spring agree.
    assert!(
        (2000.0 * s.sponge_compression_m - s.wrench_base[2]).abs()
            < 0.05 * s.wrench_base[2].abs().max(1.0)
    );
    for i in 0..7 {
        assert!((s.q[i] - q[i]).abs() < 1e-3, "joint {i}: {}", s.q[i] - q[i]);
    }
}

/// Pushes with `force` (N) on the tool in free space and compares the
/// steady displacement with F / K.
fn push(robot: RobotModel, stiffness: [f64; 6], force: [f64; 3]) {
    let mut config = common::impedance_config(robot);
    config.surface = Surface::None;
    let mut world = World::new(config).expect("world");
    let s0 = *world.state();
    let mut imp = ImpedanceCommand::hold(s0.tool_position, s0.tool_orientation);
    imp.stiffness = stiffness;
    let cmd = Command::CartesianImpedance(imp);
    common::run(&mut world, &cmd, 100);
    world.set_external_force(force).expect("force");
    common::run(&mut world, &cmd, 2500);
    let s = world.state();
    for a in 0..3 {
        if force[a] == 0.0 {
            continue;
        }
        let d = s.tool_position[a] - s0.tool_position[a];
        let k = force[a] / d;
        assert!(
            (k - stiffness[a]).abs() <= 0.05 * stiffness[a],
            "{robot:?} axis {a}: stiffness {k} N/m, commanded {}",
            stiffness[a]
        );
    }
    // The sensor measures the push.
    for a in 0..3 {
        assert!((s.wrench_base[a] - force[a]).abs() < 1e-6);
    }
}

#[test]
fn lwr4_impedance_stiffness_x() {
    push(
        RobotModel::KukaLwr4,
        [1000.0, 1000.0, 1000.0, 50.0, 50.0, 50.0],
        [10.0, 0.0, 0.0],
    );
}

#[test]
fn lwr4_compliant_y_for_coaching() {
    push(
        RobotModel::KukaLwr4,
        [1500.0, 200.0, 1500.0, 50.0, 50.0, 50.0],
        [0.0, 5.0, 0.0],
    );
}

#[test]
fn lwr4_impedance_stiffness_z() {
    push(
        RobotModel::KukaLwr4,
        [1000.0, 1000.0, 800.0, 50.0, 50.0, 50.0],
        [0.0, 0.0, -8.0],
    );
}

#[test]
fn cbi_impedance_stiffness_x() {
    push(
        RobotModel::Cbi,
        [600.0, 1000.0, 1000.0, 40.0, 40.0, 40.0],
        [6.0, 0.0, 0.0],
    );
}
