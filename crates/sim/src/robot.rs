//! The three arms, their URDF files, and the rigid 7-DOF kinematics read from them.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix6x1, SMatrix, Translation3, Unit, UnitQuaternion, Vector3};
use rapier3d_urdf::urdf_rs;

use crate::config::ControlMode;
use crate::error::SimError;

/// Number of arm joints; all three arms have seven.
pub const DOF: usize = 7;

/// Names of the links every perimo URDF must have, root to tip.
pub const LINK_NAMES: [&str; 12] = [
    "base_link",
    "link_1",
    "link_2",
    "link_3",
    "link_4",
    "link_5",
    "link_6",
    "link_7",
    "flange",
    "ft_sensor",
    "sponge",
    "tool_tip",
];

/// Names of the revolute arm joints, base to wrist.
pub const JOINT_NAMES: [&str; DOF] = [
    "joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6", "joint_7",
];

/// Names of the fixed tool joints after `joint_7`, in chain order.
pub const TOOL_JOINT_NAMES: [&str; 4] = [
    "flange_joint",
    "ft_sensor_joint",
    "sponge_joint",
    "tool_tip_joint",
];

/// One of the robots of the paper. Its id ([`RobotModel::name`]) is
/// `kuka-lwr4`, `armar3` or `cbi` everywhere: the CLI, configuration files,
/// metrics, logs and Python.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RobotModel {
    /// KUKA LWR-4, torque controlled (paper §5.2–5.3, force coaching).
    KukaLwr4,
    /// ARMAR-III right arm, position controlled (paper §5.4).
    Armar3,
    /// Sarcos CB-i right arm, torque controlled (paper §5.3, gesture coaching).
    Cbi,
}

impl std::fmt::Display for RobotModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for RobotModel {
    type Err = String;
    /// A robot's id, or an alias of it (`lwr4`, `kuka`, `armar-iii`, `cb-i`);
    /// `_` may stand for `-` (`kuka_lwr4`).
    fn from_str(s: &str) -> Result<Self, String> {
        match s.replace('_', "-").as_str() {
            "kuka-lwr4" | "lwr4" | "kuka" => Ok(RobotModel::KukaLwr4),
            "armar3" | "armar-iii" => Ok(RobotModel::Armar3),
            "cbi" | "cb-i" => Ok(RobotModel::Cbi),
            _ => Err(format!("`{s}` is not one of kuka-lwr4, armar3, cbi")),
        }
    }
}

impl RobotModel {
    /// All models, for loops in tests and benchmarks.
    pub const ALL: [RobotModel; 3] = [RobotModel::KukaLwr4, RobotModel::Armar3, RobotModel::Cbi];

    /// The robot's id: `kuka-lwr4`, `armar3`, `cbi`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            RobotModel::KukaLwr4 => "kuka-lwr4",
            RobotModel::Armar3 => "armar3",
            RobotModel::Cbi => "cbi",
        }
    }

    /// The workspace `robots/` directory (found at compile time from this crate's manifest).
    #[must_use]
    pub fn robots_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots")
    }

    /// File name of the model's URDF inside [`Self::robots_dir`].
    #[must_use]
    pub fn urdf_file_name(self) -> &'static str {
        match self {
            RobotModel::KukaLwr4 => "kuka_lwr4.urdf",
            RobotModel::Armar3 => "armar3_right_arm.urdf",
            RobotModel::Cbi => "cbi_right_arm.urdf",
        }
    }

    /// Full path of the model's URDF file. A custom file can be given with
    /// [`crate::SimConfig::urdf_path`].
    #[must_use]
    pub fn urdf_path(self) -> PathBuf {
        Self::robots_dir().join(self.urdf_file_name())
    }

    /// Number of arm joints (7 for all three).
    #[must_use]
    pub const fn dof(self) -> usize {
        DOF
    }

    /// Joint angles (rad) with the tool pointing straight down (−z), its
    /// `tool_tip` 0.05 m above [`Self::nominal_wiping_center`].
    ///
    /// LWR-4: elbow up, arm in the x–z plane (closed-form 2-link solution in
    /// `robots/generate_urdf.py`). ARMAR-III and CB-i: shoulder flexion −30°,
    /// elbow −60° (forearm horizontal, pointing forward), wrist 0 (palm and
    /// sponge facing down).
    #[must_use]
    pub fn home_configuration(self) -> [f64; DOF] {
        match self {
            RobotModel::KukaLwr4 => [
                0.0,
                0.691_383_370_129_145_3,
                0.0,
                1.592_564_071_447_348,
                0.0,
                0.857_645_212_013_3,
                0.0,
            ],
            RobotModel::Armar3 | RobotModel::Cbi => [
                -std::f64::consts::FRAC_PI_6,
                0.0,
                0.0,
                -std::f64::consts::FRAC_PI_3,
                0.0,
                0.0,
                0.0,
            ],
        }
    }

    /// Centre of the wiping area on the default table (m, base frame): the
    /// point 0.05 m below the `tool_tip` of [`Self::home_configuration`].
    ///
    /// LWR-4 (0.55, 0, 0.15): a table in front of a floor-mounted arm.
    /// ARMAR-III (0.4815, −0.23, −0.404) and CB-i (0.48, −0.21, −0.395): a
    /// table in front of the right shoulder, about 0.4 m below it.
    #[must_use]
    pub fn nominal_wiping_center(self) -> [f64; 3] {
        // Human arms: x = upper·sin 30° + forearm + hand, z = −upper·cos 30° − tool − 0.05.
        match self {
            RobotModel::KukaLwr4 => [0.55, 0.0, 0.15],
            RobotModel::Armar3 => [
                0.311 * 0.5 + 0.276 + 0.05,
                -0.23,
                -0.311 * 0.866_025_403_784_438_6 - 0.085 - 0.05,
            ],
            RobotModel::Cbi => [
                0.30 * 0.5 + 0.27 + 0.06,
                -0.21,
                -0.30 * 0.866_025_403_784_438_6 - 0.085 - 0.05,
            ],
        }
    }

    /// The control mode the real robot used in the paper: joint position
    /// for ARMAR-III, torque with Cartesian impedance for the LWR-4 and CB-i.
    #[must_use]
    pub fn default_control_mode(self) -> ControlMode {
        match self {
            RobotModel::Armar3 => ControlMode::default_joint_position(),
            RobotModel::KukaLwr4 | RobotModel::Cbi => ControlMode::default_torque_impedance(),
        }
    }

    /// Apparent mass (kg) and rotational inertia (kg m²) at the tool, used to
    /// turn a damping ratio into Cartesian damping (D = 2ζ√(K m)).
    #[must_use]
    pub fn nominal_tool_inertia(self) -> (f64, f64) {
        match self {
            RobotModel::KukaLwr4 => (3.0, 0.02),
            RobotModel::Armar3 => (2.0, 0.01),
            RobotModel::Cbi => (2.5, 0.015),
        }
    }
}

/// A revolute joint of the rigid chain, in f64.
#[derive(Debug, Clone, Copy)]
struct ChainJoint {
    /// Pose of the joint frame in the parent link frame at q = 0.
    origin: Isometry3<f64>,
    /// Rotation axis in the joint frame (unit).
    axis: Unit<Vector3<f64>>,
}

/// The rigid 7-DOF chain `base_link → link_7 → ft_sensor → tool_tip` read
/// from a URDF, evaluated in f64 (rapier itself runs in f32).
///
/// This is the robot's own kinematic model: [`crate::RobotState`] reports the
/// tool pose computed here from the simulated joint angles, as a real robot
/// controller reports its Cartesian pose from its encoders.
///
/// # Example
/// ```
/// use perimo_sim::{ArmKinematics, RobotModel};
/// let kin = ArmKinematics::from_urdf_file(&RobotModel::KukaLwr4.urdf_path()).unwrap();
/// let tip = kin.tool_tip_pose(&[0.0; 7]);
/// // Straight up: 0.31 + 0.40 + 0.39 + 0.078 m flange, + 0.085 m tool.
/// assert!((tip.translation.z - 1.263).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct ArmKinematics {
    joints: [ChainJoint; DOF],
    limits: [[f64; 2]; DOF],
    link7_to_ft: Isometry3<f64>,
    ft_to_sponge: Isometry3<f64>,
    sponge_to_tip: Isometry3<f64>,
}

/// Poses of the tool frames for one configuration (base frame).
#[derive(Debug, Clone, Copy)]
pub struct ToolFrames {
    /// `link_7` frame.
    pub link_7: Isometry3<f64>,
    /// `ft_sensor` frame (the sensor's measurement frame).
    pub ft_sensor: Isometry3<f64>,
    /// `tool_tip` frame with the sponge uncompressed.
    pub tool_tip: Isometry3<f64>,
}

pub(crate) fn pose_of(origin: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = origin.xyz.0;
    let [r, p, yaw] = origin.rpy.0;
    // URDF rpy: fixed-axis roll–pitch–yaw, R = Rz(yaw) Ry(pitch) Rx(roll).
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yaw),
    )
}

fn find_joint<'a>(
    robot: &'a urdf_rs::Robot,
    path: &Path,
    name: &str,
) -> Result<&'a urdf_rs::Joint, SimError> {
    robot
        .joints
        .iter()
        .find(|j| j.name == name)
        .ok_or_else(|| SimError::MissingFrame {
            path: path.to_path_buf(),
            kind: "joint",
            name: name.to_string(),
        })
}

fn check_finite(what: &'static str, values: &[f64]) -> Result<(), SimError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(SimError::NonFinite {
            what,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Reads and parses a URDF file into urdf-rs structures, with clear errors.
pub(crate) fn read_urdf(path: &Path) -> Result<urdf_rs::Robot, SimError> {
    let text = std::fs::read_to_string(path).map_err(|source| SimError::UrdfIo {
        path: path.to_path_buf(),
        source,
    })?;
    parse_urdf(&text, path)
}

/// Parses URDF text; `path` only labels errors.
pub(crate) fn parse_urdf(text: &str, path: &Path) -> Result<urdf_rs::Robot, SimError> {
    urdf_rs::read_from_string(text).map_err(|e| SimError::UrdfParse {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Checks the frame contract and the physical sanity of a parsed URDF.
/// Largest link mass accepted from a URDF, kg.
const MAX_LINK_MASS_KG: f64 = 1000.0;
/// Largest link inertia component accepted from a URDF, kg m².
const MAX_LINK_INERTIA: f64 = 1000.0;
/// Largest shape dimension accepted from a URDF, m.
const MAX_SHAPE_SIZE_M: f64 = 10.0;

/// The inertial, collision and visual origins of a link are finite, and its
/// primitive shapes have sizes in (0, 10] m (rapier and parry assert on
/// others instead of returning an error).
fn check_link_geometry(link: &urdf_rs::Link) -> Result<(), SimError> {
    let bad = |reason: String| SimError::InvalidGeometry {
        link: link.name.clone(),
        reason,
    };
    let origin_ok = |o: &urdf_rs::Pose| o.xyz.0.iter().chain(&o.rpy.0).all(|v| v.is_finite());
    if !origin_ok(&link.inertial.origin) {
        return Err(bad("the inertial origin is not finite".into()));
    }
    let shapes = link
        .collision
        .iter()
        .map(|c| ("collision", &c.origin, &c.geometry))
        .chain(
            link.visual
                .iter()
                .map(|v| ("visual", &v.origin, &v.geometry)),
        );
    for (kind, origin, geometry) in shapes {
        if !origin_ok(origin) {
            return Err(bad(format!("a {kind} origin is not finite")));
        }
        let sizes: Vec<(&str, f64)> = match geometry {
            urdf_rs::Geometry::Box { size } => vec![
                ("box size", size.0[0]),
                ("box size", size.0[1]),
                ("box size", size.0[2]),
            ],
            urdf_rs::Geometry::Cylinder { radius, length } => {
                vec![("cylinder radius", *radius), ("cylinder length", *length)]
            }
            urdf_rs::Geometry::Capsule { radius, length } => {
                vec![("capsule radius", *radius), ("capsule length", *length)]
            }
            urdf_rs::Geometry::Sphere { radius } => vec![("sphere radius", *radius)],
            urdf_rs::Geometry::Mesh { scale, .. } => scale
                .iter()
                .flat_map(|s| s.0)
                .map(|v| ("mesh scale", v))
                .collect(),
        };
        for (what, v) in sizes {
            if !(v.is_finite() && v > 0.0 && v <= MAX_SHAPE_SIZE_M) {
                return Err(bad(format!(
                    "{kind} {what} = {v} must be in (0, {MAX_SHAPE_SIZE_M}] m"
                )));
            }
        }
    }
    Ok(())
}

pub(crate) fn validate_robot(robot: &urdf_rs::Robot, path: &Path) -> Result<(), SimError> {
    for name in LINK_NAMES {
        if !robot.links.iter().any(|l| l.name == name) {
            return Err(SimError::MissingFrame {
                path: path.to_path_buf(),
                kind: "link",
                name: name.to_string(),
            });
        }
    }
    for (i, name) in JOINT_NAMES.iter().enumerate() {
        let j = find_joint(robot, path, name)?;
        if j.joint_type != urdf_rs::JointType::Revolute {
            return Err(SimError::WrongJointType {
                joint: j.name.clone(),
                expected: "revolute",
            });
        }
        if j.parent.link != LINK_NAMES[i] || j.child.link != LINK_NAMES[i + 1] {
            return Err(SimError::MalformedChain {
                reason: format!(
                    "joint `{}` connects `{}` → `{}`, expected `{}` → `{}`",
                    j.name,
                    j.parent.link,
                    j.child.link,
                    LINK_NAMES[i],
                    LINK_NAMES[i + 1]
                ),
            });
        }
        check_finite("URDF joint axis", &j.axis.xyz.0)?;
        if j.axis.xyz.0.iter().map(|a| a * a).sum::<f64>() < 1e-12 {
            return Err(SimError::MalformedChain {
                reason: format!("joint `{}` has a zero axis", j.name),
            });
        }
        check_finite("URDF joint limit", &[j.limit.lower, j.limit.upper])?;
        if j.limit.lower >= j.limit.upper {
            return Err(SimError::MalformedChain {
                reason: format!(
                    "joint `{}` has limits lower {} >= upper {}",
                    j.name, j.limit.lower, j.limit.upper
                ),
            });
        }
    }
    for (i, name) in TOOL_JOINT_NAMES.iter().enumerate() {
        let j = find_joint(robot, path, name)?;
        if j.joint_type != urdf_rs::JointType::Fixed {
            return Err(SimError::WrongJointType {
                joint: j.name.clone(),
                expected: "fixed",
            });
        }
        if j.parent.link != LINK_NAMES[7 + i] || j.child.link != LINK_NAMES[8 + i] {
            return Err(SimError::MalformedChain {
                reason: format!(
                    "joint `{}` connects `{}` → `{}`, expected `{}` → `{}`",
                    j.name,
                    j.parent.link,
                    j.child.link,
                    LINK_NAMES[7 + i],
                    LINK_NAMES[8 + i]
                ),
            });
        }
    }
    for j in &robot.joints {
        check_finite("URDF joint origin xyz", &j.origin.xyz.0)?;
        check_finite("URDF joint origin rpy", &j.origin.rpy.0)?;
    }
    for link in &robot.links {
        check_link_geometry(link)?;
    }
    // Moving bodies must have mass and inertia: link_1..link_7 and the sponge
    // (it rides on the compliant prismatic joint). flange/ft_sensor may be
    // massless frames; base_link is fixed.
    for link in &robot.links {
        let inertial = &link.inertial;
        let m = inertial.mass.value;
        let i = &inertial.inertia;
        let diag = [i.ixx, i.iyy, i.izz];
        check_finite(
            "URDF link mass/inertia",
            &[m, i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz],
        )?;
        let must_have_mass = link.name.starts_with("link_") || link.name == "sponge";
        let bad = if must_have_mass {
            m <= 0.0 || diag.iter().any(|&d| d <= 0.0)
        } else {
            m < 0.0 || diag.iter().any(|&d| d < 0.0)
        };
        // Bounds of a robot arm's link (the physics engine asserts on
        // absurd values): at most a tonne, at most 1000 kg m².
        let bad = bad
            || m > MAX_LINK_MASS_KG
            || [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz]
                .iter()
                .any(|v| v.abs() > MAX_LINK_INERTIA);
        if bad {
            return Err(SimError::InvalidMass {
                link: link.name.clone(),
                mass: m,
                inertia: diag,
            });
        }
    }
    Ok(())
}

impl ArmKinematics {
    /// Reads the chain from a URDF file (validated as [`crate::World::new`] does).
    ///
    /// # Errors
    /// [`SimError::UrdfIo`], [`SimError::UrdfParse`], or a contract violation
    /// ([`SimError::MissingFrame`], [`SimError::WrongJointType`], …).
    pub fn from_urdf_file(path: &Path) -> Result<Self, SimError> {
        let robot = read_urdf(path)?;
        validate_robot(&robot, path)?;
        Self::from_robot(&robot, path)
    }

    pub(crate) fn from_robot(robot: &urdf_rs::Robot, path: &Path) -> Result<Self, SimError> {
        let mut joints = [ChainJoint {
            origin: Isometry3::identity(),
            axis: Vector3::z_axis(),
        }; DOF];
        let mut limits = [[0.0; 2]; DOF];
        for (i, name) in JOINT_NAMES.iter().enumerate() {
            let j = find_joint(robot, path, name)?;
            let [ax, ay, az] = j.axis.xyz.0;
            joints[i] = ChainJoint {
                origin: pose_of(&j.origin),
                axis: Unit::new_normalize(Vector3::new(ax, ay, az)),
            };
            limits[i] = [j.limit.lower, j.limit.upper];
        }
        let fixed = |name: &str| find_joint(robot, path, name).map(|j| pose_of(&j.origin));
        Ok(Self {
            joints,
            limits,
            link7_to_ft: fixed("flange_joint")? * fixed("ft_sensor_joint")?,
            ft_to_sponge: fixed("sponge_joint")?,
            sponge_to_tip: fixed("tool_tip_joint")?,
        })
    }

    /// Joint limits `[lower, upper]` (rad) from the URDF.
    #[must_use]
    pub fn limits(&self) -> &[[f64; 2]; DOF] {
        &self.limits
    }

    /// Pose of the `ft_sensor` frame in the `link_7` frame.
    #[must_use]
    pub fn link7_to_ft_sensor(&self) -> Isometry3<f64> {
        self.link7_to_ft
    }

    /// Pose of the uncompressed `tool_tip` in the `ft_sensor` frame.
    #[must_use]
    pub fn ft_sensor_to_tool_tip(&self) -> Isometry3<f64> {
        self.ft_to_sponge * self.sponge_to_tip
    }

    /// Pose of the `sponge` frame in the `ft_sensor` frame (sponge uncompressed).
    #[must_use]
    pub fn ft_sensor_to_sponge(&self) -> Isometry3<f64> {
        self.ft_to_sponge
    }

    /// Poses of `link_7`, `ft_sensor` and `tool_tip` for joint angles `q` (rad).
    #[must_use]
    pub fn frames(&self, q: &[f64; DOF]) -> ToolFrames {
        let mut t = Isometry3::identity();
        for (j, &qi) in self.joints.iter().zip(q) {
            t = t * j.origin * UnitQuaternion::from_axis_angle(&j.axis, qi);
        }
        let ft = t * self.link7_to_ft;
        ToolFrames {
            link_7: t,
            ft_sensor: ft,
            tool_tip: ft * self.ft_sensor_to_tool_tip(),
        }
    }

    /// Pose of the uncompressed `tool_tip` in the base frame.
    #[must_use]
    pub fn tool_tip_pose(&self, q: &[f64; DOF]) -> Isometry3<f64> {
        self.frames(q).tool_tip
    }

    /// Geometric Jacobian of the `tool_tip` point in the base frame: rows
    /// 0–2 linear velocity, rows 3–5 angular velocity, one column per joint.
    pub fn jacobian(&self, q: &[f64; DOF], out: &mut SMatrix<f64, 6, DOF>) {
        let mut axes = [Vector3::zeros(); DOF];
        let mut origins = [Vector3::zeros(); DOF];
        let mut t = Isometry3::identity();
        for (i, (j, &qi)) in self.joints.iter().zip(q).enumerate() {
            t *= j.origin;
            axes[i] = t.rotation * j.axis.into_inner();
            origins[i] = t.translation.vector;
            t *= UnitQuaternion::from_axis_angle(&j.axis, qi);
        }
        let tip = (t * self.link7_to_ft * self.ft_sensor_to_tool_tip())
            .translation
            .vector;
        for i in 0..DOF {
            let lin = axes[i].cross(&(tip - origins[i]));
            let col = Matrix6x1::new(lin.x, lin.y, lin.z, axes[i].x, axes[i].y, axes[i].z);
            out.set_column(i, &col);
        }
    }
}

#[cfg(test)]
mod id_tests {
    use super::RobotModel;

    #[test]
    fn a_robot_id_is_spelled_one_way() {
        for r in RobotModel::ALL {
            assert_eq!(r.to_string().parse::<RobotModel>(), Ok(r));
            assert_eq!(
                serde_json::to_value(r).unwrap(),
                serde_json::Value::from(r.name())
            );
        }
        // Aliases are accepted; they are printed as the id.
        assert_eq!(
            "kuka_lwr4".parse::<RobotModel>().unwrap().name(),
            "kuka-lwr4"
        );
        assert_eq!("cb-i".parse::<RobotModel>(), Ok(RobotModel::Cbi));
        assert!("panda".parse::<RobotModel>().is_err());
    }
}
