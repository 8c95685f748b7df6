//! Reading an arm from its URDF: the chain between the base and the flange,
//! perimo's tool mounted at the flange, and the checks that let a published
//! URDF load or be refused with the element that is wrong.
//!
//! What a published URDF may contain and what becomes of it:
//! - the links above the base and the links not hanging from it are dropped;
//! - movable joints off the base → flange chain (fingers, mimic joints) are
//!   held still: they become fixed joints at their zero position;
//! - a `revolute` joint without limits (`lower = upper = 0`, urdf-rs's
//!   default when `<limit>` is missing) is read as `continuous`;
//! - mesh files are resolved (`package://NAME/…`, `file://…`, relative to
//!   the URDF, absolute) and must exist; collision meshes are not given to
//!   the physics (see [`prepare`]); visual meshes stay in the description
//!   for the log;
//! - arm links with (nearly) zero mass or inertia get a small floor
//!   ([`MIN_LINK_MASS_KG`], [`MIN_LINK_INERTIA`]) so that the articulated
//!   dynamics stay regular.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use rapier3d_urdf::urdf_rs;

use super::kinematics::{ArmKinematics, ChainJoint};
use super::{ArmSpec, MAX_DOF};
use crate::error::SimError;

/// Largest link mass accepted from a URDF, kg.
const MAX_LINK_MASS_KG: f64 = 1000.0;
/// Largest link inertia component accepted from a URDF, kg m².
const MAX_LINK_INERTIA: f64 = 1000.0;
/// Largest shape dimension accepted from a URDF, m.
const MAX_SHAPE_SIZE_M: f64 = 10.0;
/// Smallest mass of an arm link (the child of an arm joint), kg.
pub const MIN_LINK_MASS_KG: f64 = 0.01;
/// Smallest principal inertia of an arm link, kg m².
pub const MIN_LINK_INERTIA: f64 = 1.0e-5;
/// Diagonal inertia entries down to minus this (kg m²) are rounding, read as 0.
const INERTIA_ROUNDING: f64 = 1.0e-12;

/// Names of the tool's links and joints, mounted at the flange.
pub(crate) const FT_SENSOR: &str = "ft_sensor";
pub(crate) const SPONGE: &str = "sponge";
pub(crate) const TOOL_TIP: &str = "tool_tip";
pub(crate) const FT_SENSOR_JOINT: &str = "ft_sensor_joint";
pub(crate) const SPONGE_JOINT: &str = "sponge_joint";
pub(crate) const TOOL_TIP_JOINT: &str = "tool_tip_joint";

/// perimo's tool, the one the presets carry (robots/generate_urdf.py): a
/// wrist force/torque sensor body (r 0.04 m, 0.035 m, 0.25 kg) whose
/// measuring frame `ft_sensor` is at its outer face, the sponge link 0.01 m
/// beyond (0.08 × 0.05 × 0.04 m, 0.05 kg, mounting plate included), and
/// `tool_tip` at the centre of the sponge's uncompressed contact face.
/// `FLANGE` and `MOUNT` are filled in.
const TOOL_URDF: &str = r#"<robot name="perimo_tool">
  <link name="FLANGE"/>
  <link name="ft_sensor">
    <inertial>
      <origin xyz="0 0 -0.0175" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.00012552083333333333" ixy="0" ixz="0" iyy="0.00012552083333333333" iyz="0" izz="0.0002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.0175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.035"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 -0.0175" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.035"/></geometry>
    </collision>
  </link>
  <link name="sponge">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1.7083333333333336e-05" ixy="0" ixz="0" iyy="3.3333333333333335e-05" iyz="0" izz="3.708333333333334e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.08 0.05 0.04"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.08 0.05 0.04"/></geometry>
    </collision>
  </link>
  <link name="tool_tip"/>
  <joint name="ft_sensor_joint" type="fixed">
    <parent link="FLANGE"/>
    <child link="ft_sensor"/>
    <origin xyz="MOUNT_XYZ" rpy="MOUNT_RPY"/>
  </joint>
  <joint name="sponge_joint" type="fixed">
    <parent link="ft_sensor"/>
    <child link="sponge"/>
    <origin xyz="0 0 0.01" rpy="0 0 0"/>
  </joint>
  <joint name="tool_tip_joint" type="fixed">
    <parent link="sponge"/>
    <child link="tool_tip"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
  </joint>
</robot>"#;

/// An arm read from its URDF, with the tool mounted.
#[derive(Debug, Clone)]
pub(crate) struct PreparedArm {
    /// The description the physics loads: rooted at the base link, the
    /// tool at the flange, the joints off the arm's chain fixed, collision
    /// meshes removed, mesh paths resolved.
    pub(crate) robot: urdf_rs::Robot,
    /// The rigid chain base → tool_tip.
    pub(crate) kin: ArmKinematics,
    /// The arm joints' URDF names, base to flange.
    pub(crate) joint_names: Vec<String>,
    /// The base link, then the child link of each arm joint.
    pub(crate) link_names: Vec<String>,
}

/// The URDF `<origin>`: translation xyz, rotation Rz(yaw) Ry(pitch) Rx(roll).
pub(crate) fn pose_of(origin: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = origin.xyz.0;
    let [r, p, yaw] = origin.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yaw),
    )
}

/// Reads and parses a URDF file into urdf-rs structures, with clear errors.
pub(crate) fn read_urdf(path: &Path) -> Result<urdf_rs::Robot, SimError> {
    let text = std::fs::read_to_string(path).map_err(|source| SimError::UrdfIo {
        path: path.to_path_buf(),
        source,
    })?;
    parse_urdf(&text, path)
}

/// Parses URDF `text` (read from `path`), without the textures that name
/// no file: the schema allows `<texture />`, which urdfdom writes (the
/// vendored urdf-rs reads it as an empty name, PERIMO_PATCHES.md), and a
/// texture without a file is no texture.
fn parse_urdf(text: &str, path: &Path) -> Result<urdf_rs::Robot, SimError> {
    let mut robot = urdf_rs::read_from_string(text).map_err(|e| SimError::UrdfParse {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let link_materials = robot
        .links
        .iter_mut()
        .flat_map(|l| l.visual.iter_mut())
        .filter_map(|v| v.material.as_mut());
    for m in robot.materials.iter_mut().chain(link_materials) {
        if m.texture.as_ref().is_some_and(|t| t.filename.is_empty()) {
            m.texture = None;
        }
    }
    Ok(robot)
}

/// Builds the errors of one file.
struct Report<'a>(&'a Path);

impl Report<'_> {
    fn err(&self, element: impl Into<String>, reason: impl Into<String>) -> SimError {
        SimError::Urdf {
            path: self.0.to_path_buf(),
            element: element.into(),
            reason: reason.into(),
        }
    }

    fn finite(&self, element: &str, what: &str, values: &[f64]) -> Result<(), SimError> {
        match values.iter().find(|v| !v.is_finite()) {
            Some(v) => Err(self.err(element, format!("{what} is not finite ({v})"))),
            None => Ok(()),
        }
    }
}

/// Reads `spec`'s URDF (or `text`, labelled with its path) and makes it an
/// arm perimo can simulate: see the module documentation for what changes.
pub(crate) fn prepare(spec: &ArmSpec, text: Option<&str>) -> Result<PreparedArm, SimError> {
    let path = spec.urdf_path.as_path();
    let mut robot = match text {
        Some(t) => parse_urdf(t, path)?,
        None => read_urdf(path)?,
    };
    let rep = Report(path);
    for name in [&spec.base_link, &spec.flange_link] {
        if !robot.links.iter().any(|l| &l.name == name) {
            return Err(SimError::MissingFrame {
                path: path.to_path_buf(),
                kind: "link",
                name: name.clone(),
            });
        }
    }
    rep.finite("robot", "tool_mount", &spec.tool_mount)?;
    check_tree(&robot, &rep)?;
    keep_subtree(&mut robot, &spec.base_link);
    let carried_tool = robot.joints.iter().any(|j| j.name == SPONGE_JOINT);
    if !carried_tool {
        mount_tool(&mut robot, spec, &rep)?;
    }
    let arm_path = chain(&robot, &spec.base_link, &spec.flange_link, &rep)?;
    let tool_path = chain(&robot, &spec.flange_link, FT_SENSOR, &rep)?;
    for &j in &tool_path {
        if robot.joints[j].joint_type != urdf_rs::JointType::Fixed {
            return Err(rep.err(
                format!("joint `{}`", robot.joints[j].name),
                "lies between the flange and the sensor: it must be fixed",
            ));
        }
    }
    for name in [SPONGE_JOINT, TOOL_TIP_JOINT] {
        let j = robot
            .joints
            .iter()
            .find(|j| j.name == name)
            .ok_or_else(|| SimError::MissingFrame {
                path: path.to_path_buf(),
                kind: "joint",
                name: name.to_string(),
            })?;
        if j.joint_type != urdf_rs::JointType::Fixed {
            return Err(SimError::WrongJointType {
                joint: j.name.clone(),
                expected: "fixed",
            });
        }
    }
    // Joints off the arm's chain are held still.
    let on_chain: Vec<usize> = arm_path.iter().chain(&tool_path).copied().collect();
    for (i, j) in robot.joints.iter_mut().enumerate() {
        if !on_chain.contains(&i) && j.joint_type != urdf_rs::JointType::Fixed {
            j.joint_type = urdf_rs::JointType::Fixed;
            j.mimic = None;
        }
    }
    let (kin, joint_names, mut link_names) = read_chain(&mut robot, &arm_path, &tool_path, &rep)?;
    link_names.insert(0, spec.base_link.clone());
    // Links off the chain (a hand's fingers, a camera) are held still:
    // folded into the chain link they hang from, mass, inertia and shapes.
    let mut keep: Vec<String> = on_chain
        .iter()
        .map(|&i| robot.joints[i].child.link.clone())
        .collect();
    keep.extend([spec.base_link.clone(), SPONGE.into(), TOOL_TIP.into()]);
    check_tool_reach(&robot, &spec.flange_link, &keep, &rep)?;
    fold_off_chain(&mut robot, &keep);
    check_links(&mut robot, &link_names, spec, &rep)?;
    Ok(PreparedArm {
        robot,
        kin,
        joint_names,
        link_names,
    })
}

/// How far behind the sponge's face, along the tool axis, everything that
/// moves with the flange must stay, m.
const TOOL_CLEARANCE_M: f64 = 0.005;

/// Refuses a flange whose own collision shapes, or those of the links held
/// still on it (a hand's fingers), reach along the tool axis to within
/// [`TOOL_CLEARANCE_M`] of the sponge's face or beyond: they, not the
/// sponge, would meet the surface. (A Panda's fingers reach 11 cm past its
/// link 8, where a sponge mounted at the link would end 7 cm out.)
fn check_tool_reach(
    robot: &urdf_rs::Robot,
    flange: &str,
    keep: &[String],
    rep: &Report,
) -> Result<(), SimError> {
    let joint_to = |link: &str| robot.joints.iter().find(|j| j.child.link == link);
    let Some(mount_joint) = joint_to(FT_SENSOR) else {
        return Ok(());
    };
    let mount = pose_of(&mount_joint.origin);
    let mut tip = mount;
    for link in [SPONGE, TOOL_TIP] {
        if let Some(j) = joint_to(link) {
            tip *= pose_of(&j.origin);
        }
    }
    let axis = mount.rotation * Vector3::z();
    let face = (tip.translation.vector - mount.translation.vector).dot(&axis);
    // The furthest-reaching shape, and its link.
    let mut furthest: Option<(f64, &str)> = None;
    for link in &robot.links {
        // The pose in the flange's frame of a link that moves with it.
        let mut t = Isometry3::identity();
        let mut at = link.name.as_str();
        while at != flange && !keep.iter().any(|k| k == at) {
            let Some(j) = joint_to(at) else { break };
            t = pose_of(&j.origin) * t;
            at = j.parent.link.as_str();
        }
        if at != flange {
            continue;
        }
        for c in &link.collision {
            let pose = t * pose_of(&c.origin);
            let local = pose.rotation.inverse() * axis;
            let along = |v: f64, k: usize| v * local[k].abs();
            let half = match &c.geometry {
                urdf_rs::Geometry::Box { size } => (0..3).map(|k| along(size.0[k] / 2.0, k)).sum(),
                urdf_rs::Geometry::Sphere { radius } => *radius,
                urdf_rs::Geometry::Cylinder { radius, length }
                | urdf_rs::Geometry::Capsule { radius, length } => {
                    let cap = matches!(c.geometry, urdf_rs::Geometry::Capsule { .. });
                    along(length / 2.0, 2)
                        + if cap {
                            *radius
                        } else {
                            radius * (1.0 - local[2] * local[2]).max(0.0).sqrt()
                        }
                }
                // Not given to the physics (see `check_links`).
                urdf_rs::Geometry::Mesh { .. } => continue,
            };
            let reach = (pose.translation.vector - mount.translation.vector).dot(&axis) + half;
            if furthest.is_none_or(|(r, _)| reach > r) {
                furthest = Some((reach, link.name.as_str()));
            }
        }
    }
    if let Some((reach, link)) = furthest
        && reach > face - TOOL_CLEARANCE_M
    {
        // The mount moved out along the tool axis (the flange's z unless
        // the mount is turned), rounded up to the millimetre.
        let out = reach - face + TOOL_CLEARANCE_M;
        let moved = mount.translation.vector + axis * ((out + 0.0005) * 1000.0).ceil() / 1000.0;
        let [r, p, y] = mount_joint.origin.rpy.0;
        let fmt = |v: f64| {
            let t = format!("{v:.4}");
            let t = t.trim_end_matches('0').trim_end_matches('.');
            if t == "-0" {
                "0".to_string()
            } else {
                t.to_string()
            }
        };
        let remedy = [moved.x, moved.y, moved.z, r, p, y].map(fmt).join(" ");
        return Err(rep.err(
            format!("link `{link}`"),
            format!(
                "its collision shapes reach {reach:.3} m along the tool axis from the \
                 sensor's mounting face, past the sponge's face at {face:.3} m: they, \
                 not the sponge, would touch the surface. Mount the tool at least \
                 {out:.3} m further out (--tool-mount \"{remedy}\"), or at a link beyond them"
            ),
        ));
    }
    Ok(())
}

/// Folds every link not in `keep` into the nearest ancestor in `keep` (all
/// joints between them are fixed by now): its mass and inertia are added
/// (parallel-axis theorem), its shapes moved onto the ancestor, and the
/// kept links hanging from it re-attached to the ancestor. Rigidly
/// attached bodies are one body: fewer links for the articulated solver.
pub(crate) fn fold_off_chain(robot: &mut urdf_rs::Robot, keep: &[String]) {
    use nalgebra::Matrix3;
    let parent_joint =
        |robot: &urdf_rs::Robot, link: &str| robot.joints.iter().position(|j| j.child.link == link);
    let folded: Vec<String> = robot
        .links
        .iter()
        .filter(|l| !keep.contains(&l.name))
        .map(|l| l.name.clone())
        .collect();
    for name in &folded {
        // The ancestor in `keep` and the pose of this link in its frame.
        let mut t = Isometry3::identity();
        let mut at = name.clone();
        let mut steps = 0;
        while !keep.contains(&at) {
            let Some(j) = parent_joint(robot, &at) else {
                break;
            };
            t = pose_of(&robot.joints[j].origin) * t;
            at = robot.joints[j].parent.link.clone();
            steps += 1;
            if steps > robot.joints.len() {
                break;
            }
        }
        let (Some(li), Some(ai)) = (
            robot.links.iter().position(|l| &l.name == name),
            robot.links.iter().position(|l| l.name == at),
        ) else {
            continue;
        };
        if li == ai {
            continue;
        }
        let link = robot.links[li].clone();
        let inertia_of = |i: &urdf_rs::Inertia| {
            Matrix3::new(
                i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
            )
        };
        let host = &mut robot.links[ai];
        let (m1, m2) = (host.inertial.mass.value, link.inertial.mass.value);
        if m2 > 0.0 {
            let p1 = pose_of(&host.inertial.origin);
            let p2 = t * pose_of(&link.inertial.origin);
            let (c1, c2) = (p1.translation.vector, p2.translation.vector);
            let m = m1 + m2;
            let c = (c1 * m1 + c2 * m2) / m;
            let r1 = p1.rotation.to_rotation_matrix();
            let r2 = p2.rotation.to_rotation_matrix();
            let shift = |mass: f64, d: Vector3<f64>| {
                (Matrix3::identity() * d.dot(&d) - d * d.transpose()) * mass
            };
            let i = r1 * inertia_of(&host.inertial.inertia) * r1.transpose()
                + shift(m1, c1 - c)
                + r2 * inertia_of(&link.inertial.inertia) * r2.transpose()
                + shift(m2, c2 - c);
            host.inertial.mass.value = m;
            host.inertial.origin = urdf_rs::Pose {
                xyz: urdf_rs::Vec3([c.x, c.y, c.z]),
                rpy: urdf_rs::Vec3([0.0; 3]),
            };
            host.inertial.inertia = urdf_rs::Inertia {
                ixx: i[(0, 0)],
                ixy: i[(0, 1)],
                ixz: i[(0, 2)],
                iyy: i[(1, 1)],
                iyz: i[(1, 2)],
                izz: i[(2, 2)],
            };
        }
        let moved = |o: &urdf_rs::Pose| {
            let p = t * pose_of(o);
            let (r, pi, y) = p.rotation.euler_angles();
            let v = p.translation.vector;
            urdf_rs::Pose {
                xyz: urdf_rs::Vec3([v.x, v.y, v.z]),
                rpy: urdf_rs::Vec3([r, pi, y]),
            }
        };
        for mut v in link.visual {
            v.origin = moved(&v.origin);
            host.visual.push(v);
        }
        for mut c in link.collision {
            c.origin = moved(&c.origin);
            host.collision.push(c);
        }
        // A kept link hanging from this one (the sponge from the sensor)
        // hangs from the host now.
        for j in robot.joints.iter_mut() {
            if &j.parent.link == name && keep.contains(&j.child.link) {
                j.origin = moved(&j.origin);
                j.parent.link = at.clone();
            }
        }
    }
    robot.links.retain(|l| !folded.contains(&l.name));
    robot
        .joints
        .retain(|j| !folded.contains(&j.child.link) && !folded.contains(&j.parent.link));
}

/// Every joint names links of the file, no link is its own parent, no
/// link has two parents, and no link is its own ancestor (closed loops).
fn check_tree(robot: &urdf_rs::Robot, rep: &Report) -> Result<(), SimError> {
    let mut parent: HashMap<&str, &str> = HashMap::new();
    let mut up: HashMap<&str, &str> = HashMap::new();
    for j in &robot.joints {
        let element = format!("joint `{}`", j.name);
        for end in [&j.parent.link, &j.child.link] {
            if !robot.links.iter().any(|l| &l.name == end) {
                return Err(rep.err(
                    element,
                    format!("names link `{end}`, which is not in the file"),
                ));
            }
        }
        if j.parent.link == j.child.link {
            return Err(rep.err(element, "connects a link to itself"));
        }
        if let Some(other) = parent.insert(&j.child.link, &j.name) {
            return Err(rep.err(
                format!("link `{}`", j.child.link),
                format!(
                    "is the child of joints `{other}` and `{}`: a closed loop, which a serial arm cannot have",
                    j.name
                ),
            ));
        }
        up.insert(&j.child.link, &j.parent.link);
    }
    // One parent each, so a loop is a link whose parents lead back to it
    // (the tool's last joint naming the base as its child): within as many
    // steps as there are joints.
    for (&start, &joint) in &parent {
        let mut at = start;
        for _ in 0..robot.joints.len() {
            match up.get(at) {
                Some(&p) if p == start => {
                    return Err(rep.err(
                        format!("link `{start}`"),
                        format!(
                            "is its own ancestor through joint `{joint}`: a closed loop, which a \
                             serial arm cannot have"
                        ),
                    ));
                }
                Some(&p) => at = p,
                None => break,
            }
        }
    }
    Ok(())
}

/// Drops every link that does not hang from `base` and every joint that
/// touches one.
fn keep_subtree(robot: &mut urdf_rs::Robot, base: &str) {
    let mut keep = vec![base.to_string()];
    let mut i = 0;
    while i < keep.len() {
        let parent = keep[i].clone();
        for j in &robot.joints {
            if j.parent.link == parent && !keep.contains(&j.child.link) {
                keep.push(j.child.link.clone());
            }
        }
        i += 1;
    }
    robot.links.retain(|l| keep.contains(&l.name));
    robot
        .joints
        .retain(|j| keep.contains(&j.parent.link) && keep.contains(&j.child.link));
}

/// The joints (indices into `robot.joints`) from `from` down to `to`.
fn chain(
    robot: &urdf_rs::Robot,
    from: &str,
    to: &str,
    rep: &Report,
) -> Result<Vec<usize>, SimError> {
    let mut path = Vec::new();
    let mut link = to;
    while link != from {
        let Some(j) = robot.joints.iter().position(|j| j.child.link == link) else {
            return Err(rep.err(
                format!("link `{to}`"),
                format!("no chain of joints leads to it from link `{from}`"),
            ));
        };
        path.push(j);
        if path.len() > robot.joints.len() {
            return Err(rep.err(format!("link `{to}`"), "its chain of parents loops"));
        }
        link = &robot.joints[j].parent.link;
    }
    path.reverse();
    Ok(path)
}

/// Adds perimo's tool at the flange, `spec.tool_mount` from it.
fn mount_tool(robot: &mut urdf_rs::Robot, spec: &ArmSpec, rep: &Report) -> Result<(), SimError> {
    let taken_link = [FT_SENSOR, SPONGE, TOOL_TIP]
        .into_iter()
        .find(|n| robot.links.iter().any(|l| l.name == *n));
    let taken_joint = [FT_SENSOR_JOINT, TOOL_TIP_JOINT]
        .into_iter()
        .find(|n| robot.joints.iter().any(|j| j.name == *n));
    if let Some(n) = taken_link {
        return Err(rep.err(
            format!("link `{n}`"),
            "has the name of a link of perimo's tool, which is mounted at the flange",
        ));
    }
    if let Some(n) = taken_joint {
        return Err(rep.err(
            format!("joint `{n}`"),
            "has the name of a joint of perimo's tool, which is mounted at the flange",
        ));
    }
    let [x, y, z, r, p, yaw] = spec.tool_mount;
    let text = TOOL_URDF
        .replace("FLANGE", &spec.flange_link)
        .replace("MOUNT_XYZ", &format!("{x} {y} {z}"))
        .replace("MOUNT_RPY", &format!("{r} {p} {yaw}"));
    let tool = urdf_rs::read_from_string(&text)
        .map_err(|e| rep.err("robot", format!("mounting the tool: {e}")))?;
    robot.links.extend(
        tool.links
            .into_iter()
            .filter(|l| l.name != spec.flange_link),
    );
    robot.joints.extend(tool.joints);
    Ok(())
}

/// The arm's chain as [`ArmKinematics`], its joint names and the child link
/// of each joint. A revolute joint without limits becomes continuous.
fn read_chain(
    robot: &mut urdf_rs::Robot,
    arm_path: &[usize],
    tool_path: &[usize],
    rep: &Report,
) -> Result<(ArmKinematics, Vec<String>, Vec<String>), SimError> {
    use urdf_rs::JointType;
    let mut joints = Vec::new();
    let mut names = Vec::new();
    let mut links = Vec::new();
    let mut pending = Isometry3::identity();
    for &index in arm_path.iter().chain(tool_path) {
        let j = &mut robot.joints[index];
        let element = format!("joint `{}`", j.name);
        rep.finite(
            &element,
            "<origin>",
            &[j.origin.xyz.0, j.origin.rpy.0].concat(),
        )?;
        let origin = pose_of(&j.origin);
        match j.joint_type {
            JointType::Fixed => {
                pending *= origin;
                continue;
            }
            JointType::Revolute | JointType::Continuous => {}
            ref other => {
                return Err(rep.err(
                    element,
                    format!(
                        "is {other:?} on the arm's chain: perimo drives arms of revolute and continuous joints"
                    ),
                ));
            }
        }
        rep.finite(&element, "<axis>", &j.axis.xyz.0)?;
        let [ax, ay, az] = j.axis.xyz.0;
        let norm = (ax * ax + ay * ay + az * az).sqrt();
        if norm < 1e-9 {
            return Err(rep.err(element, "has a zero <axis>"));
        }
        let (lo, hi) = (j.limit.lower, j.limit.upper);
        if j.joint_type == JointType::Revolute && lo == 0.0 && hi == 0.0 {
            // No <limit> (urdf-rs reads 0, 0): a joint that turns freely.
            j.joint_type = JointType::Continuous;
        }
        let limits = if j.joint_type == JointType::Continuous {
            [f64::NEG_INFINITY, f64::INFINITY]
        } else {
            rep.finite(&element, "<limit>", &[lo, hi])?;
            if lo >= hi {
                return Err(rep.err(element, format!("has <limit> lower {lo} >= upper {hi}")));
            }
            [lo, hi]
        };
        joints.push((
            ChainJoint {
                origin: pending * origin,
                axis: Unit::new_normalize(Vector3::new(ax, ay, az)),
            },
            limits,
        ));
        names.push(j.name.clone());
        links.push(j.child.link.clone());
        pending = Isometry3::identity();
    }
    if !(6..=MAX_DOF).contains(&joints.len()) {
        return Err(rep.err(
            "robot",
            format!(
                "the chain from the base to the flange has {} movable joints; wiping needs 6 or {MAX_DOF} \
                 (the tool's position and orientation)",
                joints.len()
            ),
        ));
    }
    let mut kin = ArmKinematics::with_joints(&joints)?;
    kin.last_to_ft = pending;
    let origin_of = |name: &str| {
        robot
            .joints
            .iter()
            .find(|j| j.name == name)
            .map(|j| pose_of(&j.origin))
            .unwrap_or_else(Isometry3::identity)
    };
    for name in [SPONGE_JOINT, TOOL_TIP_JOINT] {
        if let Some(j) = robot.joints.iter().find(|j| j.name == name) {
            rep.finite(
                &format!("joint `{name}`"),
                "<origin>",
                &[j.origin.xyz.0, j.origin.rpy.0].concat(),
            )?;
        }
    }
    kin.ft_to_sponge = origin_of(SPONGE_JOINT);
    kin.sponge_to_tip = origin_of(TOOL_TIP_JOINT);
    Ok((kin, names, links))
}

/// The links' numbers and shapes: origins finite, primitive sizes in
/// (0, 10] m, masses and inertias finite, non-negative and below a tonne;
/// mesh files resolved and present. Collision meshes are removed (the
/// physics gets the primitives only); arm links get the mass floor.
fn check_links(
    robot: &mut urdf_rs::Robot,
    arm_links: &[String],
    spec: &ArmSpec,
    rep: &Report,
) -> Result<(), SimError> {
    for link in &mut robot.links {
        let element = format!("link `{}`", link.name);
        let inertial = &mut link.inertial;
        rep.finite(
            &element,
            "the inertial <origin>",
            &[inertial.origin.xyz.0, inertial.origin.rpy.0].concat(),
        )?;
        let m = inertial.mass.value;
        let i = &mut inertial.inertia;
        rep.finite(
            &element,
            "the mass or inertia",
            &[m, i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz],
        )?;
        // A diagonal entry a rounding below zero is zero (iCub's hips have
        // `ixx="-5.42101e-20"`, a massless link's 0 written by a tool).
        for d in [&mut i.ixx, &mut i.iyy, &mut i.izz] {
            if (-INERTIA_ROUNDING..0.0).contains(d) {
                *d = 0.0;
            }
        }
        if m < 0.0 || [i.ixx, i.iyy, i.izz].iter().any(|&d| d < 0.0) {
            return Err(SimError::InvalidMass {
                link: link.name.clone(),
                mass: m,
                inertia: [i.ixx, i.iyy, i.izz],
            });
        }
        if m > MAX_LINK_MASS_KG
            || [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz]
                .iter()
                .any(|v| v.abs() > MAX_LINK_INERTIA)
        {
            return Err(SimError::InvalidMass {
                link: link.name.clone(),
                mass: m,
                inertia: [i.ixx, i.iyy, i.izz],
            });
        }
        if arm_links[1..].contains(&link.name) || link.name == SPONGE {
            inertial.mass.value = m.max(MIN_LINK_MASS_KG);
            i.ixx = i.ixx.max(MIN_LINK_INERTIA);
            i.iyy = i.iyy.max(MIN_LINK_INERTIA);
            i.izz = i.izz.max(MIN_LINK_INERTIA);
        }
        if link.name == arm_links[0]
            && m == 0.0
            && link.visual.is_empty()
            && link.collision.is_empty()
        {
            // rapier-urdf splices links without inertial, visual and
            // collision away; the base must stay (it is the fixed root).
            inertial.mass.value = 1.0;
            i.ixx = 0.01;
            i.iyy = 0.01;
            i.izz = 0.01;
        }
        for (kind, origin, geometry) in link
            .collision
            .iter_mut()
            .map(|c| ("collision", &c.origin, &mut c.geometry))
            .chain(
                link.visual
                    .iter_mut()
                    .map(|v| ("visual", &v.origin, &mut v.geometry)),
            )
        {
            rep.finite(
                &element,
                &format!("a {kind} <origin>"),
                &[origin.xyz.0, origin.rpy.0].concat(),
            )?;
            check_geometry(geometry, kind, &element, spec, rep)?;
        }
        link.collision
            .retain(|c| !matches!(c.geometry, urdf_rs::Geometry::Mesh { .. }));
    }
    Ok(())
}

/// A primitive's sizes are in (0, 10] m; a mesh's scale is finite and
/// non-zero and its file exists (its filename is replaced by the resolved path).
fn check_geometry(
    geometry: &mut urdf_rs::Geometry,
    kind: &str,
    element: &str,
    spec: &ArmSpec,
    rep: &Report,
) -> Result<(), SimError> {
    use urdf_rs::Geometry;
    let sizes: Vec<(&str, f64)> = match geometry {
        Geometry::Box { size } => size.0.iter().map(|&v| ("box size", v)).collect(),
        Geometry::Cylinder { radius, length } => {
            vec![("cylinder radius", *radius), ("cylinder length", *length)]
        }
        Geometry::Capsule { radius, length } => {
            vec![("capsule radius", *radius), ("capsule length", *length)]
        }
        Geometry::Sphere { radius } => vec![("sphere radius", *radius)],
        Geometry::Mesh { filename, scale } => {
            if let Some(s) = scale
                && s.0
                    .iter()
                    .any(|v| !v.is_finite() || *v == 0.0 || v.abs() > 1.0e3)
            {
                return Err(rep.err(
                    element,
                    format!("a {kind} mesh scale {:?} must be finite and non-zero", s.0),
                ));
            }
            let resolved = resolve_mesh(filename, spec).map_err(|reason| {
                rep.err(element, format!("{kind} mesh `{filename}`: {reason}"))
            })?;
            *filename = format!("file://{}", resolved.display());
            return Ok(());
        }
    };
    for (what, v) in sizes {
        if !(v.is_finite() && v > 0.0 && v <= MAX_SHAPE_SIZE_M) {
            return Err(rep.err(
                element,
                format!("{kind} {what} = {v} must be in (0, {MAX_SHAPE_SIZE_M}] m"),
            ));
        }
    }
    Ok(())
}

/// The file a URDF mesh reference names: `package://NAME/REST` is looked
/// up in `spec.package_dirs`, `ROS_PACKAGE_PATH` and the URDF's own
/// ancestor directories (a directory called NAME, or one holding NAME);
/// `file://PATH` and absolute paths are taken as they are; anything else is
/// relative to the URDF's directory.
pub(crate) fn resolve_mesh(filename: &str, spec: &ArmSpec) -> Result<PathBuf, String> {
    let urdf_dir = spec
        .urdf_path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    if let Some(rest) = filename.strip_prefix("package://") {
        let (package, inner) = rest.split_once('/').unwrap_or((rest, ""));
        let mut roots: Vec<PathBuf> = spec.package_dirs.clone();
        if let Some(ros) = std::env::var_os("ROS_PACKAGE_PATH") {
            roots.extend(std::env::split_paths(&ros));
        }
        let absolute = std::fs::canonicalize(&urdf_dir).unwrap_or(urdf_dir);
        roots.extend(absolute.ancestors().map(Path::to_path_buf));
        for root in &roots {
            let candidates = [
                (root.file_name().is_some_and(|n| n == package)).then(|| root.join(inner)),
                Some(root.join(package).join(inner)),
            ];
            if let Some(found) = candidates.into_iter().flatten().find(|p| p.is_file()) {
                return Ok(found);
            }
        }
        return Err(format!(
            "package `{package}` holds no `{inner}` in the package directories given, \
             ROS_PACKAGE_PATH, or a directory above the URDF"
        ));
    }
    let plain = filename.strip_prefix("file://").unwrap_or(filename);
    let p = Path::new(plain);
    let full = if p.is_absolute() {
        p.to_path_buf()
    } else {
        urdf_dir.join(p)
    };
    if full.is_file() {
        Ok(full)
    } else {
        Err(format!("no such file {}", full.display()))
    }
}
