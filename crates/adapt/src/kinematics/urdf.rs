//! Building a [`Chain`] from a URDF model: find the path base -> tip, fold
//! the fixed joints into the origins of the movable ones, validate everything.

use std::collections::HashMap;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use urdf_rs::JointType;

use super::{Chain, Joint, JointKind};
use crate::error::{AdaptError, Result};

/// Shorthand for a [`AdaptError::Urdf`] about `source`.
fn urdf_err(source: &str, reason: String) -> AdaptError {
    AdaptError::Urdf {
        source_name: source.to_owned(),
        reason,
    }
}

/// Parses URDF text; `source` names it in error messages.
pub(super) fn parse(xml: &str, source: &str) -> Result<urdf_rs::Robot> {
    urdf_rs::read_from_string(xml).map_err(|e| urdf_err(source, format!("malformed URDF: {e}")))
}

/// The transform of a URDF `<origin xyz rpy>`: translation xyz, rotation
/// R = Rz(yaw) * Ry(pitch) * Rx(roll) (URDF's fixed-axis roll-pitch-yaw,
/// which is what `UnitQuaternion::from_euler_angles(roll, pitch, yaw)` builds).
fn origin_transform(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

/// Builds the chain of all movable joints on the path `base_link -> tip_link`.
pub(super) fn build_chain(
    robot: &urdf_rs::Robot,
    base_link: &str,
    tip_link: &str,
    source: &str,
) -> Result<Chain> {
    check_names(robot, base_link, tip_link, source)?;
    let path = joint_path(robot, base_link, tip_link, source)?;
    let mut joints = Vec::new();
    let mut names = Vec::new();
    let mut limits = Vec::new();
    let mut kinds = Vec::new();
    // Transform accumulated since the last movable joint (fixed joints fold into it).
    let mut pending = Isometry3::identity();
    for &index in &path {
        let joint = &robot.joints[index];
        let name = &joint.name;
        if !joint
            .origin
            .xyz
            .iter()
            .chain(joint.origin.rpy.iter())
            .all(|v| v.is_finite())
        {
            return Err(urdf_err(
                source,
                format!("joint `{name}` has a non-finite <origin>"),
            ));
        }
        let origin = origin_transform(&joint.origin);
        let kind = match joint.joint_type {
            JointType::Fixed => {
                pending *= origin;
                continue;
            }
            JointType::Revolute => JointKind::Revolute,
            JointType::Continuous => JointKind::Continuous,
            JointType::Prismatic => JointKind::Prismatic,
            ref other => {
                return Err(urdf_err(
                    source,
                    format!(
                        "joint `{name}` is of type {other:?}: only revolute, continuous, \
                         prismatic and fixed joints are supported in a serial chain"
                    ),
                ));
            }
        };
        if let Some(mimic) = &joint.mimic {
            return Err(urdf_err(
                source,
                format!(
                    "joint `{name}` mimics joint `{}`: mimic joints are not supported",
                    mimic.joint
                ),
            ));
        }
        let axis = Vector3::from(joint.axis.xyz.0);
        if !axis.iter().all(|v| v.is_finite()) {
            return Err(urdf_err(
                source,
                format!("joint `{name}` has a non-finite <axis>"),
            ));
        }
        let Some(axis) = Unit::try_new(axis, 1e-12) else {
            return Err(urdf_err(
                source,
                format!("joint `{name}` has a zero <axis>"),
            ));
        };
        let limit = joint_limit(joint, kind, source)?;
        joints.push(Joint {
            origin: pending * origin,
            axis,
            kind,
        });
        names.push(name.clone());
        limits.push(limit);
        kinds.push(kind);
        pending = Isometry3::identity();
    }

    Ok(Chain {
        base_link: base_link.to_owned(),
        tip_link: tip_link.to_owned(),
        joints,
        names,
        limits,
        kinds,
        tip_offset: pending,
    })
}

/// Unique link and joint names (a tree needs them, and so do our error
/// messages), and both named links present.
fn check_names(
    robot: &urdf_rs::Robot,
    base_link: &str,
    tip_link: &str,
    source: &str,
) -> Result<()> {
    // Unique link and joint names: a tree needs them, and so do our error messages.
    let mut links: HashMap<&str, ()> = HashMap::with_capacity(robot.links.len());
    for link in &robot.links {
        if links.insert(link.name.as_str(), ()).is_some() {
            return Err(urdf_err(
                source,
                format!("link `{}` is defined more than once", link.name),
            ));
        }
    }
    let mut joint_names: HashMap<&str, ()> = HashMap::with_capacity(robot.joints.len());
    for joint in &robot.joints {
        if joint_names.insert(joint.name.as_str(), ()).is_some() {
            return Err(urdf_err(
                source,
                format!("joint `{}` is defined more than once", joint.name),
            ));
        }
    }
    for name in [base_link, tip_link] {
        if !links.contains_key(name) {
            return Err(AdaptError::UnknownFrame {
                name: name.to_owned(),
            });
        }
    }

    Ok(())
}

/// The joints on the path from `base_link` down to `tip_link`, in order.
fn joint_path(
    robot: &urdf_rs::Robot,
    base_link: &str,
    tip_link: &str,
    source: &str,
) -> Result<Vec<usize>> {
    // child link -> the one joint that has it as child.
    let mut parent_joint: HashMap<&str, usize> = HashMap::with_capacity(robot.joints.len());
    for (index, joint) in robot.joints.iter().enumerate() {
        if let Some(other) = parent_joint.insert(joint.child.link.as_str(), index) {
            return Err(urdf_err(
                source,
                format!(
                    "link `{}` is the child of two joints, `{}` and `{}`: not a tree",
                    joint.child.link, robot.joints[other].name, joint.name
                ),
            ));
        }
    }

    // Walk up from the tip to the base.
    let mut path: Vec<usize> = Vec::new();
    let mut current = tip_link;
    while current != base_link {
        let Some(&index) = parent_joint.get(current) else {
            return Err(urdf_err(
                source,
                format!(
                    "no kinematic path from base link `{base_link}` to tip link `{tip_link}`: \
                     walking up from `{tip_link}` reaches the root `{current}` without passing `{base_link}`"
                ),
            ));
        };
        path.push(index);
        if path.len() > robot.joints.len() {
            return Err(urdf_err(
                source,
                format!("the joints above link `{tip_link}` form a cycle"),
            ));
        }
        current = robot.joints[index].parent.link.as_str();
    }
    path.reverse();
    Ok(path)
}

/// The limits of a movable joint: none for a continuous one; finite, ordered
/// and not equal (a missing `<limit>` reads as 0..0) otherwise.
fn joint_limit(joint: &urdf_rs::Joint, kind: JointKind, source: &str) -> Result<(f64, f64)> {
    let name = &joint.name;
    Ok(match kind {
        JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
        JointKind::Revolute | JointKind::Prismatic => {
            let (lower, upper) = (joint.limit.lower, joint.limit.upper);
            if !lower.is_finite() || !upper.is_finite() {
                return Err(urdf_err(
                    source,
                    format!("joint `{name}` has a non-finite <limit>"),
                ));
            }
            if lower > upper {
                return Err(urdf_err(
                    source,
                    format!("joint `{name}` has lower limit {lower} > upper limit {upper}"),
                ));
            }
            if lower == upper {
                return Err(urdf_err(
                    source,
                    format!(
                        "joint `{name}` has lower limit == upper limit == {lower}: it cannot \
                         move (a missing <limit> element reads as 0..0); make it a fixed joint"
                    ),
                ));
            }
            (lower, upper)
        }
    })
}
