//! The wipe scenario's surfaces on every preset arm: steps, and spheres and
//! cylinders of up to 10 m radius and beyond, with the sponge pressing 6 N
//! and wiping along y across the surface's centre, as `perimo wipe` does.
//!
//! Both used to diverge on the LWR-4 (issue 13): the step's lower slab
//! reached 0.7 m back from the edge, through the robot's `link_1`, and a
//! sphere of more than about 3 m radius reached under the base; rapier's
//! contact impulse on `link_1` (which can only turn about the vertical)
//! grew to ~10¹⁸ within the first steps that joint 1 turned.

use crate::common::impedance_config;
use perimo_sim::{Command, ImpedanceCommand, RobotModel, Surface, World};

/// Presses 6 N on `surface` and wipes ±8 cm along y at 0.4 Hz for 3 s
/// (from rest: contact within the first 0.5 s). Over the last 1.5 s every
/// step is in contact and the true contact force is within ±1 N of 6 N,
/// and within 0.2 N on average.
fn wipe_and_check(robot: RobotModel, surface: Surface) {
    wipe_and_check_from(robot, surface.clone(), surface);
}

/// [`wipe_and_check`] in a world built on `start` whose surface is then set
/// to `surface` before the first step.
fn wipe_and_check_from(robot: RobotModel, start: Surface, surface: Surface) {
    let rate = 500.0;
    let mut config = impedance_config(robot);
    config.rate_hz = rate;
    config.surface = start;
    let mut world = World::new(config).expect("world");
    world.set_surface(surface.clone()).expect("surface");
    let s0 = *world.state();
    let mut cmd = ImpedanceCommand::hold(s0.tool_position, s0.tool_orientation);
    cmd.stiffness[2] = 0.0;
    cmd.feedforward_wrench[2] = -6.0;
    let n = (3.0 * rate) as usize;
    let mut sum = 0.0;
    let mut count = 0;
    for k in 0..n {
        let t = k as f64 / rate;
        cmd.position[1] = s0.tool_position[1] + 0.08 * (std::f64::consts::TAU * 0.4 * t).sin();
        if let Err(e) = world.step(&Command::CartesianImpedance(cmd)) {
            panic!("{robot} on {surface:?}: {e}");
        }
        if k >= n / 2 {
            let s = world.state();
            let f = s.wrench_true_base[2];
            assert!(
                s.in_contact,
                "{robot} on {surface:?}: no contact at t = {t}"
            );
            assert!(
                (f - 6.0).abs() <= 1.0,
                "{robot} on {surface:?}: {f} N at t = {t}"
            );
            sum += f;
            count += 1;
        }
    }
    let mean = sum / count as f64;
    assert!(
        (mean - 6.0).abs() <= 0.2,
        "{robot} on {surface:?}: mean {mean} N"
    );
}

#[test]
fn steps_under_the_wiping_centre_on_every_arm() {
    for robot in RobotModel::ALL {
        let c = robot.nominal_wiping_center();
        for step_height in [-0.05, -0.02, -0.01, 0.01, 0.02] {
            wipe_and_check(
                robot,
                Surface::Step {
                    height: c[2],
                    step_height,
                    edge_x: c[0],
                },
            );
        }
    }
}

#[test]
fn large_spheres_and_cylinders_on_every_arm() {
    for robot in RobotModel::ALL {
        let c = robot.nominal_wiping_center();
        for radius in [10.0, 100.0] {
            wipe_and_check(
                robot,
                Surface::Sphere {
                    radius,
                    center: [c[0], c[1]],
                    top_height: c[2],
                },
            );
        }
        // The axis along x: the height changes along the wipe.
        wipe_and_check(
            robot,
            Surface::Cylinder {
                radius: 10.0,
                axis_yaw_rad: 0.0,
                center: [c[0], c[1]],
                top_height: c[2],
            },
        );
    }
}

/// A large sphere or cylinder set on a world built on a slab clips the
/// arm's contacts to its square as one built on it: the arm's links carry
/// the footprint hook only while a surface has a footprint (without it a
/// 10 m sphere reaches under the LWR-4's base), and a slab set after a
/// sphere drops it again.
#[test]
fn a_surface_set_later_clips_the_arm_s_contacts_as_one_built_on() {
    for robot in RobotModel::ALL {
        let c = robot.nominal_wiping_center();
        let flat = Surface::Flat { height: c[2] };
        let sphere = Surface::Sphere {
            radius: 10.0,
            center: [c[0], c[1]],
            top_height: c[2],
        };
        let cylinder = Surface::Cylinder {
            radius: 10.0,
            axis_yaw_rad: 0.0,
            center: [c[0], c[1]],
            top_height: c[2],
        };
        wipe_and_check_from(robot, flat.clone(), sphere.clone());
        wipe_and_check_from(robot, Surface::None, cylinder);
        wipe_and_check_from(robot, sphere, flat);
    }
}

/// The table of a step is the 0.7 m square around the wiping centre,
/// whichever side of it the edge is: an edge beyond the square leaves one
/// slab (a flat table), and the LWR-4 runs at any edge position.
#[test]
fn a_step_edge_anywhere_keeps_the_table_off_the_base() {
    let robot = RobotModel::KukaLwr4;
    let c = robot.nominal_wiping_center();
    for edge_x in [c[0] - 0.5, c[0] - 0.2, c[0] + 0.06] {
        wipe_and_check(
            robot,
            Surface::Step {
                height: c[2],
                step_height: 0.02,
                edge_x,
            },
        );
    }
}
