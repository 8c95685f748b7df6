//! The arms: the three presets of the paper and any serial arm from its
//! URDF ([`ArmSpec`]), the rigid kinematics read from them, and where an arm
//! wipes ([`placement`](crate::Placement)).

mod kinematics;
mod placement;
pub(crate) mod urdf;

use std::path::{Path, PathBuf};

use crate::config::{ArmControl, ControlMode};

pub use kinematics::{ArmKinematics, ToolFrames};
pub(crate) use placement::link_inside;
pub use placement::{PATTERN_HALF_EXTENT_M, Placement};
pub use urdf::{MIN_LINK_INERTIA, MIN_LINK_MASS_KG};

/// Most arm joints perimo drives; joint arrays have this many entries, and
/// an arm with fewer (6) uses the first ones.
pub const MAX_DOF: usize = 7;

/// Names of the links of the presets' URDFs, root to tip.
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

/// Names of the presets' revolute arm joints, base to wrist.
pub const JOINT_NAMES: [&str; MAX_DOF] = [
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

    /// Full path of the model's URDF file in the source tree.
    #[must_use]
    pub fn urdf_path(self) -> PathBuf {
        Self::robots_dir().join(self.urdf_file_name())
    }

    /// The model's URDF text, compiled in: a preset loads where the
    /// source tree is not (an installed binary or wheel).
    #[must_use]
    pub fn urdf_text(self) -> &'static str {
        match self {
            RobotModel::KukaLwr4 => include_str!("../../../../robots/kuka_lwr4.urdf"),
            RobotModel::Armar3 => include_str!("../../../../robots/armar3_right_arm.urdf"),
            RobotModel::Cbi => include_str!("../../../../robots/cbi_right_arm.urdf"),
        }
    }

    /// Number of arm joints (7 for all three).
    #[must_use]
    pub const fn dof(self) -> usize {
        MAX_DOF
    }

    /// Joint angles (rad) with the tool pointing straight down (−z), its
    /// `tool_tip` 0.05 m above [`Self::nominal_wiping_center`].
    ///
    /// LWR-4: elbow up, arm in the x–z plane (closed-form 2-link solution in
    /// `robots/generate_urdf.py`). ARMAR-III and CB-i: shoulder flexion −30°,
    /// elbow −60° (forearm horizontal, pointing forward), wrist 0 (palm and
    /// sponge facing down).
    #[must_use]
    pub fn home_configuration(self) -> [f64; MAX_DOF] {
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

/// A serial arm from its URDF: the file, the link it stands on, and the
/// link at whose face the wrist sensor and the sponge are mounted.
///
/// The simulator mounts perimo's tool (the presets' sensor and sponge) at
/// the flange, `tool_mount` from it; the URDF does not need to know about
/// it. A URDF that already carries the tool (a `sponge_joint`, as the
/// presets' files do) is used as it is.
///
/// # Example
/// ```no_run
/// use perimo_sim::{ArmSpec, SimConfig, World};
/// let panda = ArmSpec::new("panda_description/urdf/panda.urdf", "panda_link0", "panda_link8");
/// let config = SimConfig::for_arm(panda)?; // finds where it wipes, and its posture
/// let world = World::new(config)?;
/// # Ok::<(), perimo_sim::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// The URDF file.
    pub urdf_path: PathBuf,
    /// The link the arm stands on (the world frame of the simulation).
    pub base_link: String,
    /// The link whose frame is the mounting face for the sensor and sponge.
    pub flange_link: String,
    /// Pose of the sensor's mounting face in the flange frame: x, y, z (m),
    /// roll, pitch, yaw (rad, URDF convention). Default: at the flange.
    #[serde(default)]
    pub tool_mount: [f64; 6],
    /// Directories where `package://NAME/…` mesh references are looked up
    /// (besides `ROS_PACKAGE_PATH` and the directories above the URDF).
    #[serde(default)]
    pub package_dirs: Vec<PathBuf>,
    /// How the arm is driven: torque with a Cartesian impedance (default),
    /// or a joint position servo (the commands then go through IK).
    #[serde(default)]
    pub control: ArmControl,
}

impl ArmSpec {
    /// An arm of `urdf_path` from `base_link` to `flange_link`, the tool at
    /// the flange.
    pub fn new(urdf_path: impl Into<PathBuf>, base_link: &str, flange_link: &str) -> Self {
        Self {
            urdf_path: urdf_path.into(),
            base_link: base_link.to_string(),
            flange_link: flange_link.to_string(),
            tool_mount: [0.0; 6],
            package_dirs: Vec::new(),
            control: ArmControl::default(),
        }
    }
}

/// Which arm: a preset of the paper, or any serial arm from its URDF.
///
/// In configuration files a preset is its id (`robot = "kuka-lwr4"`), an
/// arm a table of [`ArmSpec`]'s fields.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum Robot {
    /// One of the paper's arms, with its placement and control mode.
    Preset(RobotModel),
    /// An arm from its URDF.
    Urdf(ArmSpec),
}

impl From<RobotModel> for Robot {
    fn from(m: RobotModel) -> Self {
        Robot::Preset(m)
    }
}

impl From<ArmSpec> for Robot {
    fn from(s: ArmSpec) -> Self {
        Robot::Urdf(s)
    }
}

impl std::fmt::Display for Robot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name())
    }
}

impl Robot {
    /// The name in metrics and logs: a preset's id, or the URDF file's stem.
    #[must_use]
    pub fn name(&self) -> String {
        match self {
            Robot::Preset(m) => m.name().to_string(),
            Robot::Urdf(s) => s
                .urdf_path
                .file_stem()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "arm".into()),
        }
    }

    /// The preset, if this is one.
    #[must_use]
    pub fn preset(&self) -> Option<RobotModel> {
        match self {
            Robot::Preset(m) => Some(*m),
            Robot::Urdf(_) => None,
        }
    }

    /// The URDF and the names: a preset's file from `base_link` to `flange`.
    #[must_use]
    pub fn spec(&self) -> ArmSpec {
        match self {
            Robot::Preset(m) => ArmSpec::new(m.urdf_path(), "base_link", "flange"),
            Robot::Urdf(s) => s.clone(),
        }
    }

    /// The URDF file.
    #[must_use]
    pub fn urdf_path(&self) -> PathBuf {
        match self {
            Robot::Preset(m) => m.urdf_path(),
            Robot::Urdf(s) => s.urdf_path.clone(),
        }
    }

    /// A preset's control mode in the paper; an arm from its URDF's
    /// [`ArmSpec::control`].
    #[must_use]
    pub fn default_control_mode(&self) -> ControlMode {
        match self {
            Robot::Preset(m) => m.default_control_mode(),
            Robot::Urdf(s) => s.control.mode(),
        }
    }
}

/// An arm read from its URDF with the tool mounted: the description the
/// simulator loads (and the log shows), its joints and its kinematics.
#[derive(Debug, Clone)]
pub struct Arm {
    name: String,
    spec: ArmSpec,
    prepared: urdf::PreparedArm,
    urdf_text: String,
}

impl Arm {
    /// Reads the arm of `robot`.
    ///
    /// # Errors
    /// A [`crate::SimError`] naming the file, the element and the reason.
    pub fn load(robot: &Robot) -> Result<Self, crate::SimError> {
        let spec = robot.spec();
        let embedded = match robot {
            Robot::Preset(m) if !spec.urdf_path.is_file() => Some(m.urdf_text()),
            _ => None,
        };
        let prepared = urdf::prepare(&spec, embedded)?;
        let urdf_text = rapier3d_urdf::urdf_rs::write_to_string(&prepared.robot).map_err(|e| {
            crate::SimError::UrdfParse {
                path: spec.urdf_path.clone(),
                message: format!("writing the mounted description: {e}"),
            }
        })?;
        Ok(Self {
            name: robot.name(),
            spec,
            prepared,
            urdf_text,
        })
    }

    /// The robot's name.
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The file and the names it was read with.
    #[must_use]
    pub fn spec(&self) -> &ArmSpec {
        &self.spec
    }

    /// The description as the simulator has it, URDF text: rooted at the
    /// base, the tool (`ft_sensor`, `sponge`, `tool_tip`) at the flange,
    /// joints off the arm's chain fixed, mesh paths resolved to files.
    #[must_use]
    pub fn urdf(&self) -> &str {
        &self.urdf_text
    }

    /// Number of arm joints (6 or 7).
    #[must_use]
    pub fn dof(&self) -> usize {
        self.prepared.kin.dof()
    }

    /// The arm joints' URDF names, base to flange.
    #[must_use]
    pub fn joint_names(&self) -> &[String] {
        &self.prepared.joint_names
    }

    /// The base link, then the child link of each arm joint.
    #[must_use]
    pub fn link_names(&self) -> &[String] {
        &self.prepared.link_names
    }

    /// The rigid chain base → tool_tip.
    #[must_use]
    pub fn kinematics(&self) -> &ArmKinematics {
        &self.prepared.kin
    }

    /// The base → `tool_tip` chain of perimo-adapt (for IK and the Jacobian
    /// pseudo-inverse), read from [`Self::urdf`].
    ///
    /// # Errors
    /// If perimo-adapt refuses the chain (it reads the same description).
    pub fn tool_chain(&self) -> Result<perimo_adapt::Chain, perimo_adapt::AdaptError> {
        perimo_adapt::Chain::from_urdf_str(&self.urdf_text, &self.spec.base_link, urdf::TOOL_TIP)
    }

    pub(crate) fn prepared(&self) -> &urdf::PreparedArm {
        &self.prepared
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
