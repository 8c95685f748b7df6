//! Forward kinematics against hand-computed poses.

use crate::kinematics_support::{lwr, mixed};
use nalgebra::{Isometry3, Matrix3, Rotation3, Vector3};
use perimo_adapt::{Chain, JointKind};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// Planar arm in the x-y plane: links 0.3, 0.2, 0.1 m, three joints about z.
const PLANAR3: &str = r#"<robot name="planar3">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3.2" upper="3.2" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><origin xyz="0.3 0 0"/><parent link="l1"/><child link="l2"/>
    <axis xyz="0 0 1"/><limit lower="-3.2" upper="3.2" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><origin xyz="0.2 0 0"/><parent link="l2"/><child link="l3"/>
    <axis xyz="0 0 1"/><limit lower="-3.2" upper="3.2" effort="1" velocity="1"/></joint>
  <joint name="tool" type="fixed"><origin xyz="0.1 0 0"/><parent link="l3"/><child link="tip"/></joint>
</robot>"#;

fn assert_pose(got: &Isometry3<f64>, p: Vector3<f64>, r: &Matrix3<f64>, tol: f64) {
    let dp = (got.translation.vector - p).amax();
    let dr = (got.rotation.to_rotation_matrix().matrix() - r).amax();
    assert!(
        dp <= tol,
        "position off by {dp:e}: got {:?}, want {p:?}",
        got.translation.vector
    );
    assert!(
        dr <= tol,
        "rotation off by {dr:e}: got {}, want {r}",
        got.rotation.to_rotation_matrix().matrix()
    );
}

fn rz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}
fn ry(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
fn rx(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

#[test]
fn planar_three_link_matches_hand_computed_poses() {
    let chain = Chain::from_urdf_str(PLANAR3, "base", "tip").unwrap();
    assert_eq!(chain.dof(), 3);
    assert_eq!(chain.joint_names(), ["j1", "j2", "j3"]);
    let mut ws = chain.workspace();
    let configs = [
        [0.0, 0.0, 0.0],
        [FRAC_PI_2, 0.0, 0.0],
        [0.0, FRAC_PI_2, -FRAC_PI_2],
        [0.3, -0.7, 1.1],
        [-2.5, 3.0, -0.4],
        [PI, -PI, PI],
    ];
    for q in configs {
        let (a1, a12, a123) = (q[0], q[0] + q[1], q[0] + q[1] + q[2]);
        let p = Vector3::new(
            0.3 * a1.cos() + 0.2 * a12.cos() + 0.1 * a123.cos(),
            0.3 * a1.sin() + 0.2 * a12.sin() + 0.1 * a123.sin(),
            0.0,
        );
        let pose = chain.forward_kinematics(&q, &mut ws).unwrap();
        assert_pose(&pose, p, &rz(a123), 1e-12);
    }
    // Stretched along x: exactly the sum of the link lengths.
    let pose = chain.forward_kinematics(&[0.0; 3], &mut ws).unwrap();
    assert!((pose.translation.x - 0.6).abs() < 1e-15);
}

#[test]
fn lwr_like_poses_at_hand_computed_configurations() {
    let chain = lwr();
    assert_eq!(chain.dof(), 7);
    let names: Vec<String> = (1..=7).map(|i| format!("joint_{i}")).collect();
    assert_eq!(chain.joint_names(), names.as_slice());
    assert_eq!(chain.base_link(), "base_link");
    assert_eq!(chain.tip_link(), "tool_tip");
    for (i, &(lo, hi)) in chain.joint_limits().iter().enumerate() {
        let deg = if i % 2 == 0 { 170.0_f64 } else { 120.0 };
        assert!((hi - deg.to_radians()).abs() < 1e-12 && (lo + deg.to_radians()).abs() < 1e-12);
    }
    let mut ws = chain.workspace();
    // Tip height: 0.11 + 4 * 0.20 + 0.19 + 0.078 + 0.035 + 0.05 + 0.03 m.
    let reach = 1.293;
    // Sensor mounted turned 45 deg about z.
    let mount = rz(FRAC_PI_4);

    let pose = chain.forward_kinematics(&[0.0; 7], &mut ws).unwrap();
    assert_pose(&pose, Vector3::new(0.0, 0.0, reach), &mount, 1e-12);

    // Joint 2 (about +y, at z = 0.31) at +90 deg: the arm above it points along +x.
    let q = [0.0, FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0];
    let pose = chain.forward_kinematics(&q, &mut ws).unwrap();
    assert_pose(
        &pose,
        Vector3::new(reach - 0.31, 0.0, 0.31),
        &(ry(FRAC_PI_2) * mount),
        1e-12,
    );

    // Joint 4 (about -y, at z = 0.71) at +90 deg: the forearm points along -x.
    let q = [0.0, 0.0, 0.0, FRAC_PI_2, 0.0, 0.0, 0.0];
    let pose = chain.forward_kinematics(&q, &mut ws).unwrap();
    assert_pose(
        &pose,
        Vector3::new(-(reach - 0.71), 0.0, 0.71),
        &(ry(-FRAC_PI_2) * mount),
        1e-12,
    );

    // Joint 1 at 90 deg, then joint 2 at 90 deg: arm along +y.
    let q = [FRAC_PI_2, FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.3];
    let pose = chain.forward_kinematics(&q, &mut ws).unwrap();
    let r = rz(FRAC_PI_2) * ry(FRAC_PI_2) * rz(0.3) * mount;
    assert_pose(&pose, Vector3::new(0.0, reach - 0.31, 0.31), &r, 1e-12);
}

#[test]
fn origin_rpy_is_fixed_axis_roll_pitch_yaw() {
    // R = Rz(yaw) Ry(pitch) Rx(roll), the URDF convention.
    let (roll, pitch, yaw) = (0.3, -0.7, 1.1);
    let urdf = format!(
        r#"<robot name="r"><link name="a"/><link name="b"/>
        <joint name="f" type="fixed"><origin xyz="0.1 0.2 0.3" rpy="{roll} {pitch} {yaw}"/>
        <parent link="a"/><child link="b"/></joint></robot>"#
    );
    let chain = Chain::from_urdf_str(&urdf, "a", "b").unwrap();
    assert_eq!(chain.dof(), 0);
    let pose = chain
        .forward_kinematics(&[], &mut chain.workspace())
        .unwrap();
    assert_pose(
        &pose,
        Vector3::new(0.1, 0.2, 0.3),
        &(rz(yaw) * ry(pitch) * rx(roll)),
        1e-15,
    );
}

#[test]
fn prismatic_joint_moves_along_its_normalised_axis() {
    let urdf = r#"<robot name="p"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="slide" type="prismatic"><origin xyz="0.1 0 0"/>
        <parent link="a"/><child link="b"/><axis xyz="2 2 0"/>
        <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>
        <joint name="t" type="fixed"><origin xyz="0 0 0.2" rpy="0 0 1.0"/>
        <parent link="b"/><child link="c"/></joint></robot>"#;
    let chain = Chain::from_urdf_str(urdf, "a", "c").unwrap();
    assert_eq!(chain.joint_kinds(), [JointKind::Prismatic]);
    assert_eq!(chain.joint_limits(), [(-0.5, 0.5)]);
    let mut ws = chain.workspace();
    let q = 0.25;
    let pose = chain.forward_kinematics(&[q], &mut ws).unwrap();
    let d = q / 2f64.sqrt();
    assert_pose(&pose, Vector3::new(0.1 + d, d, 0.2), &rz(1.0), 1e-15);
}

#[test]
fn chain_follows_one_branch_of_a_tree_from_a_mid_link() {
    // torso with two arms; the chain from `l_upper` to `l_tip` must take only
    // `l_elbow` (and the fixed `l_tool`), not the torso or right-arm joints.
    let urdf = r#"<robot name="tree">
      <link name="world"/><link name="torso"/><link name="l_upper"/><link name="l_fore"/>
      <link name="l_tip"/><link name="r_upper"/>
      <joint name="waist" type="continuous"><parent link="world"/><child link="torso"/><axis xyz="0 0 1"/></joint>
      <joint name="l_shoulder" type="revolute"><origin xyz="0 0.2 0.5"/><parent link="torso"/>
        <child link="l_upper"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="r_shoulder" type="revolute"><origin xyz="0 -0.2 0.5"/><parent link="torso"/>
        <child link="r_upper"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
      <joint name="l_elbow" type="revolute"><origin xyz="0 0 -0.3"/><parent link="l_upper"/>
        <child link="l_fore"/><axis xyz="1 0 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
      <joint name="l_tool" type="fixed"><origin xyz="0 0 -0.25"/><parent link="l_fore"/><child link="l_tip"/></joint>
    </robot>"#;
    let chain = Chain::from_urdf_str(urdf, "l_upper", "l_tip").unwrap();
    assert_eq!(chain.joint_names(), ["l_elbow"]);
    let pose = chain
        .forward_kinematics(&[FRAC_PI_2], &mut chain.workspace())
        .unwrap();
    // Rotating (0, 0, -0.25) by +90 deg about x gives (0, 0.25, 0).
    assert_pose(
        &pose,
        Vector3::new(0.0, 0.25, -0.3),
        &Rotation3::from_axis_angle(&Vector3::x_axis(), FRAC_PI_2).into_inner(),
        1e-15,
    );

    let whole = Chain::from_urdf_str(urdf, "world", "l_tip").unwrap();
    assert_eq!(whole.joint_names(), ["waist", "l_shoulder", "l_elbow"]);
    assert_eq!(whole.joint_limits()[0], (f64::NEG_INFINITY, f64::INFINITY));
    let pose = whole
        .forward_kinematics(&[FRAC_PI_2, 0.0, 0.0], &mut whole.workspace())
        .unwrap();
    assert_pose(&pose, Vector3::new(-0.2, 0.0, -0.05), &rz(FRAC_PI_2), 1e-15);

    // base == tip: no joints, identity pose.
    let none = Chain::from_urdf_str(urdf, "torso", "torso").unwrap();
    assert_eq!(none.dof(), 0);
    let pose = none.forward_kinematics(&[], &mut none.workspace()).unwrap();
    assert_pose(&pose, Vector3::zeros(), &Matrix3::identity(), 0.0);
}

#[test]
fn mixed_chain_loads_kinds_and_limits() {
    let chain = mixed();
    assert_eq!(chain.joint_names(), ["r1", "p2", "c3", "r4"]);
    assert_eq!(
        chain.joint_kinds(),
        [
            JointKind::Revolute,
            JointKind::Prismatic,
            JointKind::Continuous,
            JointKind::Revolute
        ]
    );
    assert_eq!(chain.joint_limits()[1], (-0.3, 0.4));
    assert_eq!(chain.joint_limits()[2], (f64::NEG_INFINITY, f64::INFINITY));
    assert!(chain.within_limits(&[0.0, 0.4, 100.0, -1.5]));
    assert!(!chain.within_limits(&[0.0, 0.41, 0.0, 0.0]));
    assert!(!chain.within_limits(&[0.0, f64::NAN, 0.0, 0.0]));
    let mut q = [5.0, -1.0, 7.0, 0.2];
    chain.clamp_to_limits(&mut q).unwrap();
    assert_eq!(q, [2.0, -0.3, 7.0, 0.2]);
}

#[test]
fn urdf_robot_and_file_constructors_agree_with_string() {
    let path = crate::kinematics_support::data_path("lwr_like.urdf");
    let xml = std::fs::read_to_string(&path).unwrap();
    let robot = urdf_rs::read_from_string(&xml).unwrap();
    let from_robot = Chain::from_urdf_robot(&robot, "base_link", "tool_tip").unwrap();
    let from_str = Chain::from_urdf_str(&xml, "base_link", "tool_tip").unwrap();
    let from_file = lwr();
    let q = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7];
    let mut ws = from_file.workspace();
    let a = from_robot.forward_kinematics(&q, &mut ws).unwrap();
    let b = from_str.forward_kinematics(&q, &mut ws).unwrap();
    let c = from_file.forward_kinematics(&q, &mut ws).unwrap();
    assert_eq!(a, b);
    assert_eq!(b, c);
    // Ending at the flange instead: 0.035 + 0.05 + 0.03 = 0.115 m short along the tool axis.
    let flange = Chain::from_urdf_file(&path, "base_link", "flange").unwrap();
    let f = flange.forward_kinematics(&q, &mut ws).unwrap();
    let tool_axis = f.rotation * Vector3::z();
    assert!(((c.translation.vector - f.translation.vector) - 0.115 * tool_axis).norm() < 1e-12);
}
