//! Configuration of a [`crate::World`]: robot, rate, surface, sponge, sensor, control.

use std::path::PathBuf;

use crate::error::SimError;
use crate::robot::{Arm, ArmSpec, MAX_DOF, Placement, Robot, RobotModel};
use crate::surface::Surface;

/// How the arm is driven. Fixed for the lifetime of a [`crate::World`]; the
/// [`crate::Command`] given to [`crate::World::step`] must match it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum ControlMode {
    /// Stiff joint PD servo tracking [`crate::Command::JointPosition`], as
    /// the position-controlled ARMAR-III. Realised as rapier joint motors
    /// (force based, solved implicitly as soft constraints): each joint
    /// feels `τ = K (q_d − q) − D q̇`.
    JointPosition {
        /// Servo stiffness K (N m/rad), the same on every joint.
        stiffness_nm_per_rad: f64,
        /// Servo damping D (N m s/rad).
        damping_nms_per_rad: f64,
    },
    /// Joint torque control with a Cartesian impedance law at the tool tip
    /// ([`crate::Command::CartesianImpedance`]), as the torque-controlled
    /// LWR-4 and CB-i. Besides the Cartesian law each joint gets a viscous
    /// damping and a null-space stiffness towards the home configuration
    /// projected so that it exerts no wrench at the tool.
    TorqueImpedance {
        /// Viscous joint damping (N m s/rad), implicit (rapier motor).
        joint_damping: f64,
        /// Null-space joint stiffness (N m/rad) towards the home posture.
        nullspace_stiffness: f64,
    },
}

impl ControlMode {
    /// A stiff servo of 5000 N m/rad (a geared, position-controlled arm:
    /// 6 N at 0.5 m deflects it by 0.6 mrad) with 100 N m s/rad damping.
    #[must_use]
    pub const fn default_joint_position() -> Self {
        ControlMode::JointPosition {
            stiffness_nm_per_rad: 5000.0,
            damping_nms_per_rad: 100.0,
        }
    }

    /// 0.5 N m s/rad joint damping, 2 N m/rad null-space stiffness.
    #[must_use]
    pub const fn default_torque_impedance() -> Self {
        ControlMode::TorqueImpedance {
            joint_damping: 0.5,
            nullspace_stiffness: 2.0,
        }
    }
}

/// How an arm from its URDF is driven: the kind of [`ControlMode`], with
/// its default gains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArmControl {
    /// Joint torques with a Cartesian impedance at the tool
    /// ([`ControlMode::default_torque_impedance`]).
    #[default]
    TorqueImpedance,
    /// A stiff joint position servo
    /// ([`ControlMode::default_joint_position`]).
    JointPosition,
}

impl ArmControl {
    /// The name in configuration files and on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ArmControl::TorqueImpedance => "torque-impedance",
            ArmControl::JointPosition => "joint-position",
        }
    }

    /// The control mode, with the default gains.
    #[must_use]
    pub fn mode(self) -> ControlMode {
        match self {
            ArmControl::TorqueImpedance => ControlMode::default_torque_impedance(),
            ArmControl::JointPosition => ControlMode::default_joint_position(),
        }
    }
}

impl std::fmt::Display for ArmControl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ArmControl {
    type Err = String;
    /// `torque-impedance` or `joint-position` (`_` for `-` too).
    fn from_str(s: &str) -> Result<Self, String> {
        match s.replace('_', "-").as_str() {
            "torque-impedance" => Ok(ArmControl::TorqueImpedance),
            "joint-position" => Ok(ArmControl::JointPosition),
            _ => Err(format!(
                "control `{s}` is not one of torque-impedance, joint-position"
            )),
        }
    }
}

/// The compliant sponge on the tool: a prismatic spring–damper along the
/// tool axis at `sponge_joint`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SpongeParams {
    /// k_env (N/m). Default 2000 N/m: 6 N compresses the sponge 3 mm.
    pub stiffness_n_per_m: f64,
    /// d_env (N s/m). Default 20 N s/m (about critical for the 0.05 kg sponge).
    pub damping_ns_per_m: f64,
    /// Coulomb friction coefficient between sponge and surface. Default 0.5.
    pub friction: f64,
    /// Compression travel before the sponge bottoms out (m). Default 0.02.
    pub travel_m: f64,
}

impl Default for SpongeParams {
    fn default() -> Self {
        Self {
            stiffness_n_per_m: 2000.0,
            damping_ns_per_m: 20.0,
            friction: 0.5,
            travel_m: 0.02,
        }
    }
}

/// The wrist force/torque sensor's imperfections. Default: ideal.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SensorParams {
    /// Standard deviation of white noise on each force axis (N).
    pub noise_std_n: f64,
    /// Standard deviation of white noise on each torque axis (N m).
    pub noise_std_nm: f64,
    /// Constant bias added in the sensor frame (force N, then torque N m).
    pub bias: [f64; 6],
    /// First-order low-pass cutoff (Hz); 0 disables the filter.
    pub lowpass_cutoff_hz: f64,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            noise_std_n: 0.0,
            noise_std_nm: 0.0,
            bias: [0.0; 6],
            lowpass_cutoff_hz: 0.0,
        }
    }
}

/// Everything needed to build a [`crate::World`].
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimConfig {
    /// Which arm: a preset, or an arm from its URDF.
    pub robot: Robot,
    /// Centre of the wiping area (m, base frame): where the surface lies.
    /// `None`: a preset's [`RobotModel::nominal_wiping_center`], or the
    /// [`Placement`] found for an arm from its URDF.
    pub wiping_center: Option<[f64; 3]>,
    /// Control rate (Hz): one [`crate::World::step`] advances `1/rate_hz` s.
    pub rate_hz: f64,
    /// Physics steps per control step (the command is held, the impedance
    /// law re-evaluated each physics step).
    pub substeps: u32,
    /// rapier solver iterations (its internal substeps) per physics step.
    /// Default 1 (rapier's own default is 4): each iteration rebuilds the
    /// arm's mass matrix and its two LU factorisations, so one iteration
    /// is one factorisation per step, as MuJoCo's step. The force,
    /// compression, tracking, friction and stiffness tolerances of the
    /// tests hold with it, and the default wipe's metrics move by at most
    /// 0.5 N in a period's peak (README "Choices", *The simulator's speed*).
    pub solver_iterations: u32,
    /// The surface in front of the robot.
    pub surface: Surface,
    /// The sponge.
    pub sponge: SpongeParams,
    /// The wrist sensor.
    pub sensor: SensorParams,
    /// The control mode.
    pub control: ControlMode,
    /// Start configuration (rad; the arm's joints, then zeros); `None` = a
    /// preset's [`RobotModel::home_configuration`], or the posture of the
    /// [`Placement`] of an arm from its URDF.
    pub initial_q: Option<[f64; MAX_DOF]>,
    /// Seed of the sensor noise.
    pub seed: u64,
}

impl Default for SimConfig {
    /// LWR-4 at 500 Hz (as in the paper) over a flat table at the height of
    /// its [`RobotModel::nominal_wiping_center`], torque/impedance control.
    fn default() -> Self {
        Self::for_robot(RobotModel::KukaLwr4)
    }
}

impl SimConfig {
    /// The default configuration for `robot`: 500 Hz, one substep, a flat
    /// table at the height of its wiping centre, its paper control mode.
    #[must_use]
    pub fn for_robot(robot: RobotModel) -> Self {
        Self {
            robot: Robot::Preset(robot),
            wiping_center: None,
            rate_hz: 500.0,
            substeps: 1,
            solver_iterations: 1,
            surface: Surface::Flat {
                height: robot.nominal_wiping_center()[2],
            },
            sponge: SpongeParams::default(),
            sensor: SensorParams::default(),
            control: robot.default_control_mode(),
            initial_q: None,
            seed: 0,
        }
    }

    /// The default configuration for an arm from its URDF: reads it, finds
    /// its [`Placement`] (the wiping centre and a posture with the tool
    /// pointing down), and puts a flat table there; torque control with
    /// Cartesian impedance, 500 Hz.
    ///
    /// # Errors
    /// The URDF's problem, or [`crate::SimError::Unreachable`].
    pub fn for_arm(spec: ArmSpec) -> Result<Self, crate::SimError> {
        let robot = Robot::Urdf(spec);
        let arm = Arm::load(&robot)?;
        let placement = Placement::find(&arm)?;
        let mut c = Self::for_robot(RobotModel::KukaLwr4);
        c.control = robot.default_control_mode();
        c.robot = robot;
        c.surface = Surface::Flat {
            height: placement.wiping_center[2],
        };
        c.wiping_center = Some(placement.wiping_center);
        c.initial_q = Some(placement.home_q);
        Ok(c)
    }

    /// The URDF file this configuration loads.
    #[must_use]
    pub fn urdf(&self) -> PathBuf {
        self.robot.urdf_path()
    }

    /// Control period (s).
    #[must_use]
    pub fn dt(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// Checks every number.
    ///
    /// # Errors
    /// [`SimError::NonFinite`] or [`SimError::OutOfRange`] naming the field.
    pub fn validate(&self) -> Result<(), SimError> {
        range("rate_hz", self.rate_hz, 50.0, 20_000.0)?;
        range("substeps", f64::from(self.substeps), 1.0, 100.0)?;
        range(
            "solver_iterations",
            f64::from(self.solver_iterations),
            1.0,
            64.0,
        )?;
        let s = &self.sponge;
        range("sponge.stiffness_n_per_m", s.stiffness_n_per_m, 10.0, 1.0e6)?;
        range("sponge.damping_ns_per_m", s.damping_ns_per_m, 0.0, 1.0e4)?;
        range("sponge.friction", s.friction, 0.0, 10.0)?;
        range("sponge.travel_m", s.travel_m, 1.0e-4, 0.2)?;
        let n = &self.sensor;
        range("sensor.noise_std_n", n.noise_std_n, 0.0, 1.0e3)?;
        range("sensor.noise_std_nm", n.noise_std_nm, 0.0, 1.0e3)?;
        range(
            "sensor.lowpass_cutoff_hz",
            n.lowpass_cutoff_hz,
            0.0,
            self.rate_hz / 2.0,
        )?;
        finite("sensor.bias", &n.bias)?;
        match self.control {
            ControlMode::JointPosition {
                stiffness_nm_per_rad,
                damping_nms_per_rad,
            } => {
                range("stiffness_nm_per_rad", stiffness_nm_per_rad, 1.0, 1.0e6)?;
                range("damping_nms_per_rad", damping_nms_per_rad, 0.0, 1.0e5)?;
            }
            ControlMode::TorqueImpedance {
                joint_damping,
                nullspace_stiffness,
            } => {
                range("joint_damping", joint_damping, 0.0, 1.0e3)?;
                range("nullspace_stiffness", nullspace_stiffness, 0.0, 1.0e3)?;
            }
        }
        if let Some(q) = &self.initial_q {
            finite("initial_q", q)?;
        }
        if let Some(c) = &self.wiping_center {
            finite("wiping_center", c)?;
        }
        self.surface.validate()
    }
}

pub(crate) fn range(what: &'static str, value: f64, min: f64, max: f64) -> Result<(), SimError> {
    if !value.is_finite() {
        return Err(SimError::NonFinite {
            what,
            index: 0,
            value,
        });
    }
    if value < min || value > max {
        return Err(SimError::OutOfRange {
            what,
            value,
            min,
            max,
        });
    }
    Ok(())
}

pub(crate) fn finite(what: &'static str, values: &[f64]) -> Result<(), SimError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(SimError::NonFinite {
            what,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}
