//! The robot of a log: its URDF (attached, and on `/robot_description`) and
//! the link tree the logger thread turns every joint state into `/tf` with,
//! one transform per URDF joint (parent link → child link), as ROS's
//! `robot_state_publisher` does. Frame ids are the URDF's link names, so
//! Foxglove's URDF layer lines up with them.

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::McapLogError;

/// A robot's URDF, for [`McapLoggerOptions::robot`](crate::McapLoggerOptions::robot).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotDescription {
    /// The URDF, XML text.
    pub urdf: String,
    /// Name of the URDF's attachment, e.g. `kuka_lwr4.urdf`.
    pub file_name: String,
}

/// How a URDF joint moves its child link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Motion {
    Fixed,
    Rotation,
    Translation,
}

/// One URDF joint: its parent and child links, its fixed origin, and which
/// joint position moves it.
#[derive(Debug, Clone)]
pub(crate) struct TreeJoint {
    pub(crate) parent: String,
    pub(crate) child: String,
    origin: Isometry3<f64>,
    axis: Unit<Vector3<f64>>,
    motion: Motion,
    /// Index into a joint state's positions (`None` for a fixed joint).
    q_index: Option<usize>,
}

/// The link tree of a URDF: its root link and every joint.
#[derive(Debug, Clone)]
pub(crate) struct LinkTree {
    pub(crate) robot_name: String,
    pub(crate) root: String,
    pub(crate) joints: Vec<TreeJoint>,
}

fn urdf_err(reason: String) -> McapLogError {
    McapLogError::Urdf { reason }
}

impl LinkTree {
    /// The tree of `urdf`; a movable joint is moved by the joint state's
    /// position at its index in `joint_names` (or, without names, by the
    /// movable joints' order in the file).
    pub(crate) fn from_urdf(urdf: &str, joint_names: &[String]) -> Result<LinkTree, McapLogError> {
        let robot = urdf_rs::read_from_string(urdf)
            .map_err(|e| urdf_err(format!("malformed URDF: {e}")))?;
        let mut joints = Vec::with_capacity(robot.joints.len());
        let mut movable = 0;
        for j in &robot.joints {
            let name = &j.name;
            let motion = match j.joint_type {
                urdf_rs::JointType::Fixed => Motion::Fixed,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Motion::Rotation,
                urdf_rs::JointType::Prismatic => Motion::Translation,
                ref other => {
                    return Err(urdf_err(format!(
                        "joint `{name}` is of type {other:?}: the log's /tf supports revolute, \
                         continuous, prismatic and fixed joints"
                    )));
                }
            };
            let [x, y, z] = j.origin.xyz.0;
            let [roll, pitch, yaw] = j.origin.rpy.0;
            let axis = Vector3::from(j.axis.xyz.0);
            let finite = [x, y, z, roll, pitch, yaw]
                .iter()
                .chain(axis.iter())
                .all(|v| v.is_finite());
            if !finite {
                return Err(urdf_err(format!(
                    "joint `{name}` has a non-finite origin or axis"
                )));
            }
            let axis = match (motion, Unit::try_new(axis, 1e-12)) {
                (_, Some(a)) => a,
                (Motion::Fixed, None) => Vector3::z_axis(),
                (_, None) => return Err(urdf_err(format!("joint `{name}` has a zero <axis>"))),
            };
            let q_index = match motion {
                Motion::Fixed => None,
                _ => {
                    let i = if joint_names.is_empty() {
                        Some(movable)
                    } else {
                        joint_names.iter().position(|n| n == name)
                    };
                    movable += 1;
                    i
                }
            };
            joints.push(TreeJoint {
                parent: j.parent.link.clone(),
                child: j.child.link.clone(),
                origin: Isometry3::from_parts(
                    Translation3::new(x, y, z),
                    UnitQuaternion::from_euler_angles(roll, pitch, yaw),
                ),
                axis,
                motion,
                q_index,
            });
        }
        let root = robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .find(|l| !joints.iter().any(|j| j.child == *l))
            .ok_or_else(|| urdf_err("no root link (every link is a joint's child)".into()))?
            .to_owned();
        Ok(LinkTree {
            robot_name: robot.name,
            root,
            joints,
        })
    }

    /// The transform parent → child of joint `j` at joint positions `q`:
    /// translation `[x, y, z]` and rotation `[x, y, z, w]`; `None` when `q`
    /// does not hold the joint's position or it is not finite.
    pub(crate) fn local(&self, j: &TreeJoint, q: &[f64]) -> Option<([f64; 3], [f64; 4])> {
        let motion = match (j.motion, j.q_index) {
            (Motion::Fixed, _) => Isometry3::identity(),
            (m, Some(i)) => {
                let v = *q.get(i)?;
                if !v.is_finite() {
                    return None;
                }
                if m == Motion::Rotation {
                    Isometry3::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(&j.axis, v),
                    )
                } else {
                    Isometry3::from_parts(
                        Translation3::from(j.axis.into_inner() * v),
                        UnitQuaternion::identity(),
                    )
                }
            }
            (_, None) => return None,
        };
        let t = j.origin * motion;
        let p = t.translation.vector;
        let r = t.rotation.quaternion();
        Some(([p.x, p.y, p.z], [r.i, r.j, r.k, r.w]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const URDF: &str = r#"<robot name="two">
      <link name="base"/><link name="upper"/><link name="tip"/>
      <joint name="a" type="revolute"><parent link="base"/><child link="upper"/>
        <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
        <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
      <joint name="t" type="fixed"><parent link="upper"/><child link="tip"/>
        <origin xyz="0.2 0 0"/></joint>
    </robot>"#;

    #[test]
    fn a_joint_state_moves_its_link() {
        let tree = LinkTree::from_urdf(URDF, &["a".to_owned()]).unwrap();
        assert_eq!(tree.root, "base");
        assert_eq!(tree.robot_name, "two");
        let (p, r) = tree
            .local(&tree.joints[0], &[std::f64::consts::FRAC_PI_2])
            .unwrap();
        assert_eq!(p, [0.0, 0.0, 0.1]);
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!(
            (r[2] - s).abs() < 1e-12 && (r[3] - s).abs() < 1e-12,
            "{r:?}"
        );
        assert_eq!(tree.local(&tree.joints[1], &[]).unwrap().0, [0.2, 0.0, 0.0]);
        // No position for the joint, or a NaN: no transform.
        assert!(tree.local(&tree.joints[0], &[]).is_none());
        assert!(tree.local(&tree.joints[0], &[f64::NAN]).is_none());
        assert!(LinkTree::from_urdf("<robot", &[]).is_err());
    }
}
