//! The sponge pressed on surfaces: the measured force equals the commanded
//! force within 2 %, and the compression equals force / k_env.
#![allow(clippy::needless_range_loop)] // index loops over several parallel arrays

use crate::common::{impedance_config, press_command, run};
use perimo_sim::{Command, ImpedanceCommand, RobotModel, Surface, World};

/// Presses `force` N on the default table and checks sensor and compression.
fn press_and_check(robot: RobotModel, rate_hz: f64, force: f64, k_env: f64) {
    let mut config = impedance_config(robot);
    config.rate_hz = rate_hz;
    config.sponge.stiffness_n_per_m = k_env;
    let mut world = World::new(config).expect("world");
    let cmd = press_command(&world, force);
    // 3 s: approach (0.05 m gap), impact, settle.
    run(&mut world, &cmd, (3.0 * rate_hz) as usize);
    let s = world.state();
    assert!(s.in_contact, "{robot:?}: no contact");
    let fz = s.wrench_base[2];
    // 2 %: the sensor measures the commanded push once settled (ideal
    // gravity compensation, no sponge weight, static friction only lateral).
    assert!(
        (fz - force).abs() <= 0.02 * force,
        "{robot:?} @ {rate_hz} Hz: sensor z force {fz} N, commanded {force} N"
    );
    // The contact force equals the spring's k_env · compression (rigid table).
    let spring = k_env * s.sponge_compression_m;
    assert!(
        (spring - fz).abs() <= 0.02 * force,
        "{robot:?}: k_env·compression = {spring} N, contact {fz} N"
    );
    // The sensor frame reads the same force: along −z of ft_sensor (tool axis down).
    let fs = s.wrench_sensor;
    let norm_b = s.wrench_base[..3].iter().map(|v| v * v).sum::<f64>().sqrt();
    let norm_s = fs[..3].iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((norm_b - norm_s).abs() < 1e-9);
    assert!(fs[2] < -0.98 * force, "sensor-frame z {}", fs[2]);
    // The compressed face rests on the table top: the rigid (uncompressed)
    // tool_tip is `compression` below it, the tool pointing down.
    let table = robot.nominal_wiping_center()[2];
    let face = s.tool_position[2] + s.sponge_compression_m;
    assert!(
        (face - table).abs() < 1e-3,
        "{robot:?}: face at {face}, table at {table}"
    );
}

#[test]
fn lwr4_press_6n_500hz() {
    press_and_check(RobotModel::KukaLwr4, 500.0, 6.0, 2000.0);
}

#[test]
fn lwr4_press_6n_1khz() {
    press_and_check(RobotModel::KukaLwr4, 1000.0, 6.0, 2000.0);
}

#[test]
fn lwr4_press_10n_stiffer_sponge() {
    press_and_check(RobotModel::KukaLwr4, 500.0, 10.0, 5000.0);
}

#[test]
fn cbi_press_6n() {
    press_and_check(RobotModel::Cbi, 500.0, 6.0, 2000.0);
}

#[test]
fn armar3_press_6n() {
    press_and_check(RobotModel::Armar3, 500.0, 6.0, 2000.0);
}

#[test]
fn tilted_surface_contact_at_analytic_height() {
    let robot = RobotModel::KukaLwr4;
    let c = robot.nominal_wiping_center();
    let mut config = impedance_config(robot);
    let surface = Surface::Tilted {
        height: c[2],
        angle_x_rad: 0.1,
        angle_y_rad: -0.08,
        center: [c[0], c[1]],
    };
    config.surface = surface.clone();
    let mut world = World::new(config).expect("world");
    let cmd = press_command(&world, 6.0);
    run(&mut world, &cmd, 1500);
    let s = world.state();
    assert!(s.in_contact);
    // Normal force 6 N along the surface normal: |F·n| ≈ total z push. The
    // z component of the contact force balances the 6 N push.
    assert!(
        (s.wrench_base[2] - 6.0).abs() < 0.12,
        "fz {}",
        s.wrench_base[2]
    );
    // The sponge face (centre) lies on the plane within the box's tilt
    // (half width 0.04 m · sin 0.1 rad ≈ 4 mm).
    let face = s.tool_position[2] + s.sponge_compression_m;
    let h = surface
        .height_at(s.tool_position[0], s.tool_position[1], s.time)
        .expect("plane");
    assert!((face - h).abs() < 5e-3, "face {face}, plane {h}");
}

#[test]
fn dropping_the_table_releases_the_contact() {
    let mut world = World::new(impedance_config(RobotModel::KukaLwr4)).expect("world");
    let cmd = press_command(&world, 6.0);
    run(&mut world, &cmd, 1000);
    assert!(world.state().in_contact);
    world.set_surface(Surface::None).expect("surface");
    run(&mut world, &cmd, 5);
    let s = world.state();
    assert!(!s.in_contact);
    assert_eq!(s.wrench_true_base, [0.0; 6]);
}

#[test]
fn moving_table_pushes_the_compliant_tool() {
    let robot = RobotModel::KukaLwr4;
    let c = robot.nominal_wiping_center();
    let mut config = impedance_config(robot);
    config.surface = Surface::Moving {
        height: c[2],
        amplitude: 0.01,
        period_s: 4.0,
    };
    let mut world = World::new(config.clone()).expect("world");
    let cmd = press_command(&world, 6.0);
    let mut min_z = f64::INFINITY;
    let mut max_z = f64::NEG_INFINITY;
    for i in 0..4000 {
        world.step(&cmd).expect("step");
        if i >= 1000 {
            let s = world.state();
            assert!(s.in_contact, "lost contact at t = {}", s.time);
            let face = s.tool_position[2] + s.sponge_compression_m;
            min_z = min_z.min(face);
            max_z = max_z.max(face);
        }
    }
    // The tool follows the table's ±10 mm motion (compliant z).
    assert!(max_z - min_z > 0.015, "travel {}", max_z - min_z);
}

#[test]
fn sensor_noise_bias_and_filter() {
    let mut config = impedance_config(RobotModel::KukaLwr4);
    config.sensor.noise_std_n = 0.5;
    config.sensor.bias = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
    config.sensor.lowpass_cutoff_hz = 5.0;
    config.seed = 7;
    let mut world = World::new(config).expect("world");
    let cmd = press_command(&world, 6.0);
    run(&mut world, &cmd, 1500);
    let mut sum = 0.0;
    let mut sum2 = 0.0;
    let n = 1000;
    for _ in 0..n {
        world.step(&cmd).expect("step");
        let s = world.state();
        // Bias +1 N along sensor z = −1 N along base z (tool points down).
        let e = s.wrench_base[2] - (s.wrench_true_base[2] - 1.0);
        sum += e;
        sum2 += e * e;
    }
    let mean = sum / n as f64;
    let std = (sum2 / n as f64 - mean * mean).sqrt();
    // A 5 Hz first-order filter at 500 Hz passes a variance share of
    // α/(2−α) with α = 1 − exp(−2π·5/500) ≈ 0.061: std ≈ 0.5·√0.0316 ≈ 0.089 N.
    assert!(mean.abs() < 0.05, "mean error {mean}");
    assert!((0.05..0.14).contains(&std), "filtered noise std {std}");
}

#[test]
fn sliding_friction_is_mu_times_normal_force() {
    // Press 6 N and drag the target along y at 5 cm/s: once sliding, the
    // friction force on the tool opposes the motion with |F_y| = μ F_z.
    let robot = RobotModel::KukaLwr4;
    let mut world = World::new(impedance_config(robot)).expect("world");
    let perimo_sim::Command::CartesianImpedance(mut cmd) = press_command(&world, 6.0) else {
        unreachable!()
    };
    let y0 = cmd.position[1];
    for i in 0..2500 {
        let t = i as f64 * world.dt();
        if t > 1.5 {
            cmd.position[1] = y0 + 0.05 * (t - 1.5);
        }
        world
            .step(&perimo_sim::Command::CartesianImpedance(cmd))
            .expect("step");
    }
    let s = world.state();
    assert!(s.in_contact);
    assert!(
        s.tool_velocity[1] > 0.04,
        "not sliding: {}",
        s.tool_velocity[1]
    );
    let mu = 0.5;
    let expected = -mu * s.wrench_base[2];
    assert!(
        (s.wrench_base[1] - expected).abs() < 0.1 * expected.abs(),
        "friction {} N, μ·F_n = {} N",
        s.wrench_base[1],
        -expected
    );
}

#[test]
fn pressing_on_a_sphere_and_a_cylinder() {
    let robot = RobotModel::KukaLwr4;
    let c = robot.nominal_wiping_center();
    for surface in [
        Surface::Sphere {
            radius: 0.3,
            center: [c[0], c[1]],
            top_height: c[2],
        },
        Surface::Cylinder {
            radius: 0.2,
            axis_yaw_rad: 0.3,
            center: [c[0], c[1]],
            top_height: c[2],
        },
    ] {
        let mut config = impedance_config(robot);
        config.surface = surface.clone();
        let mut world = World::new(config).expect("world");
        let cmd = press_command(&world, 6.0);
        run(&mut world, &cmd, 1500);
        let s = world.state();
        assert!(s.in_contact, "{surface:?}");
        assert!(
            (s.wrench_base[2] - 6.0).abs() < 0.12,
            "{surface:?}: {}",
            s.wrench_base[2]
        );
        let face = s.tool_position[2] + s.sponge_compression_m;
        let top = surface
            .height_at(s.tool_position[0], s.tool_position[1], s.time)
            .expect("on the surface");
        assert!(
            (face - top).abs() < 2e-3,
            "{surface:?}: face {face}, top {top}"
        );
    }
}

#[test]
fn substeps_keep_the_control_period() {
    let mut config = impedance_config(RobotModel::KukaLwr4);
    config.substeps = 3;
    let mut world = World::new(config).expect("world");
    assert!((world.dt() - 0.002).abs() < 1e-15);
    let cmd = press_command(&world, 6.0);
    run(&mut world, &cmd, 1500);
    assert!((world.time() - 3.0).abs() < 1e-9);
    let s = world.state();
    assert!(
        (s.wrench_base[2] - 6.0).abs() < 0.12,
        "{}",
        s.wrench_base[2]
    );
}

/// An impedance command at `position`, compliant along z, pressing `force` N.
fn press_at(position: [f64; 3], orientation: [f64; 4], force: f64) -> Command {
    let mut c = ImpedanceCommand::hold(position, orientation);
    c.stiffness[2] = 0.0;
    c.feedforward_wrench[2] = -force;
    Command::CartesianImpedance(c)
}

/// Wiping-like motion: the sponge slides 6 cm back and forth under a force
/// that changes between 2 and 10 N, then lifts 1 cm straight up. The sensor
/// must read the sponge spring's force all along (contact points that the
/// solver stopped using once held their old impulses, and summing them read
/// 5.3 N for 2 N), and exactly nothing once the tool is off.
#[test]
fn sliding_and_lifting_off_reads_only_live_contacts() {
    let k_env = 2000.0;
    let mut config = impedance_config(RobotModel::KukaLwr4);
    config.rate_hz = 1000.0;
    config.sponge.stiffness_n_per_m = k_env;
    let mut world = World::new(config).expect("world");
    let s0 = *world.state();
    run(
        &mut world,
        &press_at(s0.tool_position, s0.tool_orientation, 6.0),
        2000,
    );
    let damping = world.config().sponge.damping_ns_per_m;
    let mut c_prev = world.state().sponge_compression_m;
    let mut worst: f64 = 0.0;
    for k in 0..3000 {
        let t = k as f64 / 1000.0;
        let mut p = s0.tool_position;
        p[0] += 0.06 * (t / 3.0 * std::f64::consts::TAU).sin();
        p[1] += 0.03 * (t / 1.5 * std::f64::consts::TAU).sin();
        let force = 6.0 + 4.0 * (t / 0.7).sin();
        world
            .step(&press_at(p, s0.tool_orientation, force))
            .unwrap();
        let s = world.state();
        assert!(s.in_contact, "lost contact at t = {t}");
        // The contact force is the sponge's spring and damper force, within
        // 0.3 N (the worst seen is 0.18 N: the sponge's own inertia and the
        // solver's contact softness).
        let c = s.sponge_compression_m;
        let spring = k_env * c + damping * (c - c_prev) * 1000.0;
        c_prev = c;
        let err = (s.wrench_true_base[2] - spring).abs();
        worst = worst.max(err);
        assert!(
            err <= 0.3,
            "t = {t}: contact z {} N, spring {spring} N",
            s.wrench_true_base[2]
        );
    }
    assert!(worst > 0.0, "the force was never compared");
    let s = *world.state();
    let mut up = s.tool_position;
    up[2] += 0.01;
    let hold = Command::CartesianImpedance(ImpedanceCommand::hold(up, s.tool_orientation));
    run(&mut world, &hold, 500);
    for _ in 0..1500 {
        world.step(&hold).unwrap();
        let s = world.state();
        assert!(!s.in_contact, "still in contact 1 cm up");
        assert_eq!(s.wrench_true_base, [0.0; 6], "a force 1 cm up");
    }
}
