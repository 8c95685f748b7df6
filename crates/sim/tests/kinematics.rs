//! Forward kinematics: the f64 model against hand-computed poses, and
//! rapier's (f32) simulated tool frame against the f64 model.
#![allow(clippy::needless_range_loop)] // index loops over several parallel arrays

use nalgebra::Vector3;
use perimo_sim::{ArmKinematics, RobotModel, SimConfig, Surface, World};
use rand::{Rng, SeedableRng, rngs::StdRng};

const TOOL: f64 = 0.035 + 0.01 + 0.04; // ft_sensor + plate + sponge

fn kin(robot: RobotModel) -> ArmKinematics {
    ArmKinematics::from_urdf_file(&robot.urdf_path()).expect("URDF")
}

#[test]
fn lwr4_hand_computed_poses() {
    let k = kin(RobotModel::KukaLwr4);
    // Straight up.
    let p = k.tool_tip_pose(&[0.0; 7]);
    let up = 0.31 + 0.40 + 0.39 + 0.078 + TOOL;
    assert!((p.translation.vector - Vector3::new(0.0, 0.0, up)).norm() < 1e-12);
    // Joint 2 at +90°: the arm lies along +x at the shoulder height 0.31 m.
    let p = k.tool_tip_pose(&[0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0]);
    let reach = 0.40 + 0.39 + 0.078 + TOOL;
    assert!((p.translation.vector - Vector3::new(reach, 0.0, 0.31)).norm() < 1e-12);
    // Joint 1 at 90° turns that onto +y; tool axis along +y.
    let p = k.tool_tip_pose(&[
        std::f64::consts::FRAC_PI_2,
        std::f64::consts::FRAC_PI_2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
    ]);
    assert!((p.translation.vector - Vector3::new(0.0, reach, 0.31)).norm() < 1e-12);
    assert!((p.rotation * Vector3::z() - Vector3::y()).norm() < 1e-12);
    // Elbow at 90°: upper arm up, forearm + tool along +x at the elbow height.
    let p = k.tool_tip_pose(&[0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0]);
    let fore = 0.39 + 0.078 + TOOL;
    assert!((p.translation.vector - Vector3::new(fore, 0.0, 0.71)).norm() < 1e-12);
}

#[test]
fn human_arms_hand_computed_poses() {
    for (robot, shoulder_y, upper, fore, hand) in [
        (RobotModel::Armar3, -0.23, 0.311, 0.276, 0.05),
        (RobotModel::Cbi, -0.21, 0.30, 0.27, 0.06),
    ] {
        let k = kin(robot);
        // Hanging: the tool is the palm normal, −x of link_7 = −x of base.
        let f = k.frames(&[0.0; 7]);
        let tip = f.tool_tip.translation.vector;
        let want = Vector3::new(-TOOL, shoulder_y, -(upper + fore + hand));
        assert!(
            (tip - want).norm() < 1e-12,
            "{robot:?}: {tip:?} vs {want:?}"
        );
        assert!(
            (f.ft_sensor.rotation * Vector3::z() + Vector3::x()).norm() < 1e-12,
            "{robot:?}"
        );
    }
}

#[test]
fn home_points_down_above_the_wiping_centre() {
    for robot in RobotModel::ALL {
        let k = kin(robot);
        let p = k.tool_tip_pose(&robot.home_configuration());
        let c = Vector3::from(robot.nominal_wiping_center());
        let above = c + Vector3::new(0.0, 0.0, 0.05);
        assert!(
            (p.translation.vector - above).norm() < 1e-9,
            "{robot:?} {p:?}"
        );
        assert!(
            (p.rotation * Vector3::z() + Vector3::z()).norm() < 1e-9,
            "{robot:?}"
        );
        for (q, lim) in robot.home_configuration().iter().zip(k.limits()) {
            assert!(
                lim[0] < *q && *q < lim[1],
                "{robot:?} home outside the limits"
            );
        }
    }
}

#[test]
fn jacobian_matches_finite_differences() {
    let mut rng = StdRng::seed_from_u64(3);
    for robot in RobotModel::ALL {
        let k = kin(robot);
        let mut q = [0.0; 7];
        for (qi, lim) in q.iter_mut().zip(k.limits()) {
            *qi = rng.random_range(lim[0]..lim[1]);
        }
        let mut j = nalgebra::SMatrix::<f64, 6, 7>::zeros();
        k.jacobian(&q, &mut j);
        let h = 1e-6;
        for c in 0..7 {
            let mut qp = q;
            let mut qm = q;
            qp[c] += h;
            qm[c] -= h;
            let (pp, pm) = (k.tool_tip_pose(&qp), k.tool_tip_pose(&qm));
            let v = (pp.translation.vector - pm.translation.vector) / (2.0 * h);
            let w = (pp.rotation * pm.rotation.inverse()).scaled_axis() / (2.0 * h);
            for r in 0..3 {
                assert!((j[(r, c)] - v[r]).abs() < 1e-7);
                assert!((j[(r + 3, c)] - w[r]).abs() < 1e-7);
            }
        }
    }
}

/// rapier places its bodies in f32: the simulated tool_tip (link_7 body pose
/// times the fixed tool transform) agrees with the f64 chain to f32
/// rounding. Positions of order 1 m carry ~6e-8 m per rounding and the
/// chain composes about 12 poses: the measured worst case over 200 random
/// configurations per arm is ≈ 4.5e-7 m (printed), so 1e-6 m holds with a
/// margin of 2; rotations ≈ 5e-7 rad.
#[test]
fn simulated_tool_frame_matches_f64_kinematics() {
    let mut rng = StdRng::seed_from_u64(11);
    for robot in RobotModel::ALL {
        let mut config = SimConfig::for_robot(robot);
        config.surface = Surface::None;
        let mut world = World::new(config).expect("world");
        let mut worst: f64 = 0.0;
        let mut worst_rot: f64 = 0.0;
        for _ in 0..200 {
            let mut q = [0.0; 7];
            for (qi, lim) in q.iter_mut().zip(world.kinematics().limits()) {
                *qi = rng.random_range(lim[0]..lim[1]);
            }
            world.set_configuration(&q).expect("within limits");
            let sim = world.simulated_tool_tip_pose();
            let model = world.kinematics().tool_tip_pose(&q);
            worst = worst.max((sim.translation.vector - model.translation.vector).norm());
            worst_rot = worst_rot.max(sim.rotation.angle_to(&model.rotation));
            // The reported state is the f64 model of the measured joints.
            let s = world.state();
            let reported = Vector3::from(s.tool_position);
            assert!(
                (reported - world.kinematics().tool_tip_pose(&s.q).translation.vector).norm()
                    < 1e-12
            );
        }
        println!("{robot:?}: max |rapier − f64| = {worst:.2e} m, {worst_rot:.2e} rad");
        assert!(worst < 1e-6, "{robot:?}: {worst}");
        assert!(worst_rot < 2e-6, "{robot:?}: {worst_rot}");
    }
}
