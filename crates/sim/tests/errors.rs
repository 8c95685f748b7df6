//! Bad inputs give clear errors, never a panic or a silent NaN; a
//! simulation that goes non-finite is detected and reported.

use crate::common;

use perimo_sim::{
    ArmSpec, Command, ImpedanceCommand, RobotModel, SimConfig, SimError, Surface, World,
};

fn config_with_urdf(text: &str, name: &str) -> SimConfig {
    let path = common::temp_path(name);
    std::fs::write(&path, text).expect("temp file");
    let mut c = SimConfig::for_robot(RobotModel::KukaLwr4);
    c.robot = ArmSpec::new(path, "base_link", "flange").into();
    c.wiping_center = Some(RobotModel::KukaLwr4.nominal_wiping_center());
    c.initial_q = Some(RobotModel::KukaLwr4.home_configuration());
    c
}

fn lwr_text() -> String {
    std::fs::read_to_string(RobotModel::KukaLwr4.urdf_path()).expect("URDF")
}

#[test]
fn missing_file() {
    let mut c = SimConfig::for_robot(RobotModel::KukaLwr4);
    c.robot = ArmSpec::new("/nonexistent/perimo/arm.urdf", "base_link", "flange").into();
    match World::new(c) {
        Err(SimError::UrdfIo { path, .. }) => assert!(path.ends_with("arm.urdf")),
        other => panic!("expected UrdfIo, got {:?}", other.err()),
    }
}

#[test]
fn not_a_urdf() {
    let c = config_with_urdf("<robot name=\"x\"><link name=\"a\"></robot>", "bad.urdf");
    assert!(matches!(World::new(c), Err(SimError::UrdfParse { .. })));
    let c = config_with_urdf("this is not xml", "garbage.urdf");
    assert!(matches!(World::new(c), Err(SimError::UrdfParse { .. })));
}

#[test]
fn zero_mass_link_loads_and_negative_mass_is_refused() {
    // link_3 is the first link of mass 2.5 kg. Published URDFs have
    // massless links: they get the floor mass and the arm loads.
    let text = lwr_text().replacen("<mass value=\"2.5\"/>", "<mass value=\"0\"/>", 1);
    let mut world = World::new(config_with_urdf(&text, "zero-mass.urdf")).expect("loads");
    let cmd = common::press_command(&world, 6.0);
    common::run(&mut world, &cmd, 200);
    assert!(world.state().q.iter().all(|v| v.is_finite()));
    let text = lwr_text().replacen("<mass value=\"2.5\"/>", "<mass value=\"-1\"/>", 1);
    match World::new(config_with_urdf(&text, "negative-mass.urdf")) {
        Err(SimError::InvalidMass { link, mass, .. }) => {
            assert_eq!(link, "link_3");
            assert_eq!(mass, -1.0);
        }
        other => panic!("expected InvalidMass, got {:?}", other.err()),
    }
    // A diagonal inertia a rounding below zero (iCub's hips: -5.42101e-20)
    // is zero, raised to the floor; a negative one is refused.
    let first = r#"ixx="0.011430000000000003""#;
    assert!(lwr_text().contains(first));
    let text = lwr_text().replacen(first, r#"ixx="-5.42101e-20""#, 1);
    World::new(config_with_urdf(&text, "rounding-inertia.urdf")).expect("loads");
    let text = lwr_text().replacen(first, r#"ixx="-1e-6""#, 1);
    match World::new(config_with_urdf(&text, "negative-inertia.urdf")) {
        Err(SimError::InvalidMass { inertia, .. }) => assert_eq!(inertia[0], -1e-6),
        other => panic!("expected InvalidMass, got {:?}", other.err()),
    }
}

#[test]
fn missing_frame_and_wrong_joint_type() {
    let text = lwr_text().replace("<link name=\"tool_tip\"/>", "");
    let c = config_with_urdf(&text, "no-tip.urdf");
    let e = World::new(c).err().expect("must fail");
    assert!(
        matches!(&e, SimError::Urdf { element, reason, .. }
            if element == "joint `tool_tip_joint`" && reason.contains("`tool_tip`")),
        "{e}"
    );
    let text = lwr_text().replace(
        "<joint name=\"joint_4\" type=\"revolute\">",
        "<joint name=\"joint_4\" type=\"prismatic\">",
    );
    let c = config_with_urdf(&text, "prismatic.urdf");
    let e = World::new(c).err().expect("must fail");
    assert!(
        matches!(&e, SimError::Urdf { element, .. } if element == "joint `joint_4`"),
        "{e}"
    );
    // A continuous joint is an arm joint like any other.
    let text = lwr_text().replace(
        "<joint name=\"joint_7\" type=\"revolute\">",
        "<joint name=\"joint_7\" type=\"continuous\">",
    );
    let world = World::new(config_with_urdf(&text, "continuous.urdf")).expect("loads");
    assert_eq!(
        world.kinematics().limits()[6],
        [f64::NEG_INFINITY, f64::INFINITY]
    );
}

#[test]
fn non_finite_number_in_urdf() {
    let text = lwr_text().replacen("xyz=\"0 0 0.2\"", "xyz=\"0 0 NaN\"", 1);
    let c = config_with_urdf(&text, "nan.urdf");
    let e = World::new(c).err().expect("must fail");
    assert!(
        matches!(e, SimError::Urdf { .. } | SimError::UrdfParse { .. }),
        "{e}"
    );
}

#[test]
fn bad_configuration() {
    let mut c = SimConfig::for_robot(RobotModel::KukaLwr4);
    c.rate_hz = 0.0;
    assert!(matches!(
        c.validate(),
        Err(SimError::OutOfRange {
            what: "rate_hz",
            ..
        })
    ));
    let mut c = SimConfig::for_robot(RobotModel::KukaLwr4);
    c.sponge.stiffness_n_per_m = f64::NAN;
    assert!(matches!(World::new(c), Err(SimError::NonFinite { .. })));
    let mut c = SimConfig::for_robot(RobotModel::KukaLwr4);
    c.surface = Surface::Sphere {
        radius: -1.0,
        center: [0.5, 0.0],
        top_height: 0.1,
    };
    assert!(matches!(World::new(c), Err(SimError::OutOfRange { .. })));
    let mut c = SimConfig::for_robot(RobotModel::KukaLwr4);
    c.initial_q = Some([0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]); // joint 2 limit ±120°
    assert!(matches!(
        World::new(c),
        Err(SimError::JointLimit { ref joint, .. }) if joint == "joint_2"
    ));
}

#[test]
fn bad_commands_leave_the_world_unchanged() {
    let mut world = World::new(SimConfig::default()).expect("world");
    let cmd = common::press_command(&world, 6.0);
    common::run(&mut world, &cmd, 10);
    let before = *world.state();
    let t = world.time();

    let Command::CartesianImpedance(good) = cmd else {
        unreachable!()
    };
    let mut nan = good;
    nan.position[1] = f64::NAN;
    let e = world.step(&Command::CartesianImpedance(nan)).unwrap_err();
    assert!(matches!(e, SimError::NonFinite { index: 1, .. }), "{e}");
    let mut inf = good;
    inf.feedforward_wrench[2] = f64::INFINITY;
    assert!(world.step(&Command::CartesianImpedance(inf)).is_err());
    let mut neg = good;
    neg.stiffness[0] = -10.0;
    assert!(matches!(
        world.step(&Command::CartesianImpedance(neg)),
        Err(SimError::OutOfRange { .. })
    ));
    assert!(matches!(
        world.step(&Command::JointPosition { q: [0.0; 7] }),
        Err(SimError::CommandMismatch { .. })
    ));
    assert!(world.set_external_force([f64::NAN, 0.0, 0.0]).is_err());
    assert_eq!(world.time(), t);
    assert_eq!(*world.state(), before);
    // Still steps fine afterwards.
    world.step(&cmd).expect("good command");
}

#[test]
fn joint_command_outside_limits() {
    let mut world = World::new(SimConfig::for_robot(RobotModel::Armar3)).expect("world");
    let mut q = RobotModel::Armar3.home_configuration();
    q[3] = 1.0; // elbow limit is [−150°, 5°]
    assert!(matches!(
        world.step(&Command::JointPosition { q }),
        Err(SimError::JointLimit { ref joint, .. }) if joint == "joint_4"
    ));
    q[3] = f64::NAN;
    assert!(matches!(
        world.step(&Command::JointPosition { q }),
        Err(SimError::NonFinite { index: 3, .. })
    ));
}

#[test]
fn divergence_is_detected_and_sticky() {
    let mut world = World::new(SimConfig::default()).expect("world");
    let s = *world.state();
    let cmd =
        Command::CartesianImpedance(ImpedanceCommand::hold(s.tool_position, s.tool_orientation));
    common::run(&mut world, &cmd, 5);
    // A finite but absurd push (1e30 N) blows the f32 physics up.
    world
        .set_external_force([1.0e30, 0.0, 0.0])
        .expect("finite");
    let mut err = None;
    for _ in 0..50 {
        if let Err(e) = world.step(&cmd) {
            err = Some(e);
            break;
        }
    }
    let e = err.expect("divergence must be reported");
    assert!(matches!(e, SimError::Diverged { .. }), "{e}");
    // The last good state is kept and it is finite.
    let s = world.state();
    assert!(s.q.iter().chain(&s.wrench_base).all(|v| v.is_finite()));
    // Every further step fails.
    world.set_external_force([0.0; 3]).expect("finite");
    assert!(matches!(world.step(&cmd), Err(SimError::Diverged { .. })));
    // reset() recovers.
    world.reset().expect("reset");
    world.step(&cmd).expect("after reset");
}

/// A surface through the arm is refused, at construction and when set, with
/// the link it cuts and the heights; the old surface stays. A surface that
/// only presses into the sponge, or lies anywhere below the tool, is taken.
/// (Above the hanging arms of ARMAR-III and CB-i a table 0.4 m or more over
/// the wiping centre is beside the upper arm, not through it.)
#[test]
fn a_surface_through_the_arm_is_refused_with_the_link_and_the_heights() {
    for robot in RobotModel::ALL {
        let c = robot.nominal_wiping_center();
        for above in [0.15, 0.3] {
            for surface in [
                Surface::Flat {
                    height: c[2] + above,
                },
                Surface::Tilted {
                    height: c[2] + above,
                    angle_x_rad: 0.1,
                    angle_y_rad: 0.0,
                    center: [c[0], c[1]],
                },
                Surface::Sphere {
                    radius: 2.0,
                    center: [c[0], c[1]],
                    top_height: c[2] + above,
                },
            ] {
                let mut config = common::impedance_config(robot);
                config.surface = surface.clone();
                match World::new(config) {
                    Err(SimError::SurfaceThroughArm { link, reason, .. }) => {
                        assert!(!link.is_empty() && link != "sponge", "{robot} {surface:?}");
                        assert!(reason.contains("base frame"), "{reason}");
                    }
                    other => panic!("{robot} {surface:?}: {:?}", other.err()),
                }
                let mut config = common::impedance_config(robot);
                config.surface = Surface::Flat { height: c[2] };
                let mut world = World::new(config).expect("world");
                let cmd = common::press_command(&world, 6.0);
                common::run(&mut world, &cmd, 600);
                assert!(world.state().in_contact, "{robot}");
                let err = world.set_surface(surface.clone()).unwrap_err();
                assert!(
                    err.to_string().contains("cuts through the arm's link"),
                    "{robot} {surface:?}: {err}"
                );
                assert_eq!(world.config().surface, Surface::Flat { height: c[2] });
                common::run(&mut world, &cmd, 10);
                assert!(world.state().in_contact, "{robot}: the old table is gone");
            }
        }
    }
    // Under the tool at the centre, but steep enough to reach the wrist.
    let c = RobotModel::KukaLwr4.nominal_wiping_center();
    let mut config = common::impedance_config(RobotModel::KukaLwr4);
    config.surface = Surface::Tilted {
        height: c[2],
        angle_x_rad: 1.2,
        angle_y_rad: 0.0,
        center: [c[0], c[1]],
    };
    let e = World::new(config)
        .err()
        .expect("a 69° table reaches the wrist");
    assert!(
        e.to_string().contains("rises to the link beside the tool"),
        "{e}"
    );
    for robot in RobotModel::ALL {
        let c = robot.nominal_wiping_center();
        // Into the sponge (its 4 cm) and below the tool: taken.
        for below in [-0.02, 0.0, 0.05, 0.3] {
            let mut config = common::impedance_config(robot);
            config.surface = Surface::Flat {
                height: c[2] - below,
            };
            World::new(config).unwrap_or_else(|e| panic!("{robot} at -{below}: {e}"));
        }
    }
}

/// A URDF joint that closes a loop (a link that is its own child, a chain
/// link that is also the child of a later one, the base the child of the
/// tool's last joint) is refused, and never makes `World::new` walk the
/// links forever.
#[test]
fn a_joint_that_closes_a_loop_never_hangs_the_world() {
    for extra in [
        r#"<joint name="self_loop" type="fixed"><parent link="link_3"/><child link="link_3"/><origin xyz="0 0 0"/></joint>"#,
        r#"<joint name="back_loop" type="fixed"><parent link="link_5"/><child link="link_2"/><origin xyz="0 0 0"/></joint>"#,
        // The fuzzing's case: the tool's last joint names the base as its
        // child (every link then has one parent, and the links' walk from
        // the base never ended).
        "base_link",
    ] {
        let text = if extra == "base_link" {
            let t = lwr_text();
            let at = t
                .find("<joint name=\"tool_tip_joint\"")
                .expect("tool_tip_joint");
            let child =
                at + t[at..].find("<child link=\"").expect("child") + "<child link=\"".len();
            let end = child + t[child..].find('"').expect("quote");
            format!("{}base_link{}", &t[..child], &t[end..])
        } else {
            lwr_text().replace("</robot>", &format!("{extra}</robot>"))
        };
        let c = config_with_urdf(&text, "loop.urdf");
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = tx.send(World::new(c).map(|_| ()).map_err(|e| e.to_string()));
        });
        let got = rx
            .recv_timeout(std::time::Duration::from_secs(60))
            .unwrap_or_else(|_| panic!("World::new did not return with {extra}"));
        let e = got.expect_err("a closed loop is refused");
        assert!(e.contains("closed loop") || e.contains("to itself"), "{e}");
    }
}
