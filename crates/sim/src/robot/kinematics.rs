//! The rigid chain from the base to the tool, in f64.

use nalgebra::{Isometry3, Matrix6x1, SMatrix, Unit, UnitQuaternion, Vector3};

use super::MAX_DOF;
use crate::error::SimError;

/// A revolute (or continuous) joint of the rigid chain, in f64.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ChainJoint {
    /// Pose of the joint frame in the previous joint's moved frame (or the
    /// base link) at q = 0, with the fixed joints in between folded in.
    pub(crate) origin: Isometry3<f64>,
    /// Rotation axis in the joint frame (unit).
    pub(crate) axis: Unit<Vector3<f64>>,
}

impl ChainJoint {
    fn idle() -> Self {
        Self {
            origin: Isometry3::identity(),
            axis: Vector3::z_axis(),
        }
    }
}

/// The rigid chain `base → last arm joint → ft_sensor → tool_tip` of an arm
/// with [`ArmKinematics::dof`] joints (6 or 7), evaluated in f64 (rapier
/// itself runs in f32).
///
/// This is the robot's own kinematic model: [`crate::RobotState`] reports the
/// tool pose computed here from the simulated joint angles, as a real robot
/// controller reports its Cartesian pose from its encoders.
///
/// Joint arrays have [`MAX_DOF`] entries; an arm with fewer joints uses the
/// first [`ArmKinematics::dof`] and ignores the rest (its Jacobian columns
/// there are zero).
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
    pub(crate) dof: usize,
    pub(crate) joints: [ChainJoint; MAX_DOF],
    pub(crate) limits: [[f64; 2]; MAX_DOF],
    /// The last arm joint's moved frame to `ft_sensor`.
    pub(crate) last_to_ft: Isometry3<f64>,
    pub(crate) ft_to_sponge: Isometry3<f64>,
    pub(crate) sponge_to_tip: Isometry3<f64>,
}

/// Poses of the tool frames for one configuration (base frame).
#[derive(Debug, Clone, Copy)]
pub struct ToolFrames {
    /// The frame of the last arm joint (the child link of `joint_7` on the
    /// presets), moved by its angle.
    pub last_link: Isometry3<f64>,
    /// `ft_sensor` frame (the sensor's measurement frame).
    pub ft_sensor: Isometry3<f64>,
    /// `tool_tip` frame with the sponge uncompressed.
    pub tool_tip: Isometry3<f64>,
}

impl ArmKinematics {
    /// An empty chain, filled by the URDF reader.
    pub(crate) fn with_joints(joints: &[(ChainJoint, [f64; 2])]) -> Result<Self, SimError> {
        if joints.is_empty() || joints.len() > MAX_DOF {
            return Err(SimError::MalformedChain {
                reason: format!(
                    "the arm has {} movable joints; perimo drives arms of 1 to {MAX_DOF}",
                    joints.len()
                ),
            });
        }
        let mut k = Self {
            dof: joints.len(),
            joints: [ChainJoint::idle(); MAX_DOF],
            limits: [[0.0; 2]; MAX_DOF],
            last_to_ft: Isometry3::identity(),
            ft_to_sponge: Isometry3::identity(),
            sponge_to_tip: Isometry3::identity(),
        };
        for (i, (j, l)) in joints.iter().enumerate() {
            k.joints[i] = *j;
            k.limits[i] = *l;
        }
        Ok(k)
    }

    /// Reads the chain from a URDF file that carries perimo's tool (a
    /// preset's: `base_link` to `flange`), validated as [`crate::World::new`] does.
    ///
    /// # Errors
    /// [`SimError::UrdfIo`], [`SimError::UrdfParse`], or a problem of the
    /// chain ([`SimError::MissingFrame`], [`SimError::Urdf`], …).
    pub fn from_urdf_file(path: &std::path::Path) -> Result<Self, SimError> {
        let spec = super::ArmSpec::new(path, "base_link", "flange");
        Ok(super::urdf::prepare(&spec, None)?.kin)
    }

    /// Number of arm joints.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Joint limits `[lower, upper]` (rad) from the URDF; ±∞ for a
    /// continuous joint. Entries beyond [`Self::dof`] are `[0, 0]`.
    #[must_use]
    pub fn limits(&self) -> &[[f64; 2]; MAX_DOF] {
        &self.limits
    }

    /// Pose of the `ft_sensor` frame in the last arm joint's moved frame.
    #[must_use]
    pub fn last_link_to_ft_sensor(&self) -> Isometry3<f64> {
        self.last_to_ft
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

    /// Poses of the last arm link, `ft_sensor` and `tool_tip` for joint
    /// angles `q` (rad; entries beyond [`Self::dof`] are ignored).
    #[must_use]
    pub fn frames(&self, q: &[f64; MAX_DOF]) -> ToolFrames {
        let mut t = Isometry3::identity();
        for (j, &qi) in self.joints[..self.dof].iter().zip(q) {
            t = t * j.origin * UnitQuaternion::from_axis_angle(&j.axis, qi);
        }
        let ft = t * self.last_to_ft;
        ToolFrames {
            last_link: t,
            ft_sensor: ft,
            tool_tip: ft * self.ft_sensor_to_tool_tip(),
        }
    }

    /// Pose of the uncompressed `tool_tip` in the base frame.
    #[must_use]
    pub fn tool_tip_pose(&self, q: &[f64; MAX_DOF]) -> Isometry3<f64> {
        self.frames(q).tool_tip
    }

    /// Geometric Jacobian of the `tool_tip` point in the base frame: rows
    /// 0–2 linear velocity, rows 3–5 angular velocity, one column per joint
    /// (zero beyond [`Self::dof`]).
    pub fn jacobian(&self, q: &[f64; MAX_DOF], out: &mut SMatrix<f64, 6, MAX_DOF>) {
        self.frames_and_jacobian(q, out);
    }

    /// [`Self::frames`] and [`Self::jacobian`] from one pass along the
    /// chain, each bit for bit as on its own.
    pub(crate) fn frames_and_jacobian(
        &self,
        q: &[f64; MAX_DOF],
        out: &mut SMatrix<f64, 6, MAX_DOF>,
    ) -> ToolFrames {
        let mut axes = [Vector3::zeros(); MAX_DOF];
        let mut origins = [Vector3::zeros(); MAX_DOF];
        let mut t = Isometry3::identity();
        for (i, (j, &qi)) in self.joints[..self.dof].iter().zip(q).enumerate() {
            // `t * origin * rotation`, as `frames`, with the joint's axis
            // and origin taken between the two.
            t *= j.origin;
            axes[i] = t.rotation * j.axis.into_inner();
            origins[i] = t.translation.vector;
            t *= UnitQuaternion::from_axis_angle(&j.axis, qi);
        }
        let ft = t * self.last_to_ft;
        let frames = ToolFrames {
            last_link: t,
            ft_sensor: ft,
            tool_tip: ft * self.ft_sensor_to_tool_tip(),
        };
        let tip = frames.tool_tip.translation.vector;
        out.fill(0.0);
        for i in 0..self.dof {
            let lin = axes[i].cross(&(tip - origins[i]));
            let col = Matrix6x1::new(lin.x, lin.y, lin.z, axes[i].x, axes[i].y, axes[i].z);
            out.set_column(i, &col);
        }
        frames
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RobotModel;

    #[test]
    fn the_one_pass_gives_the_frames_bit_for_bit() {
        let bits = |t: &Isometry3<f64>| {
            let (v, r) = (t.translation.vector, t.rotation.coords);
            [v.x, v.y, v.z, r.x, r.y, r.z, r.w].map(f64::to_bits)
        };
        for robot in RobotModel::ALL {
            let k = ArmKinematics::from_urdf_file(&robot.urdf_path()).expect("URDF");
            for i in 0..200 {
                let q = std::array::from_fn(|j| ((i * 7 + j * 13) % 37) as f64 * 0.17 - 3.0);
                let mut j1 = SMatrix::zeros();
                let both = k.frames_and_jacobian(&q, &mut j1);
                let alone = k.frames(&q);
                assert_eq!(bits(&both.last_link), bits(&alone.last_link), "{robot}");
                assert_eq!(bits(&both.ft_sensor), bits(&alone.ft_sensor), "{robot}");
                assert_eq!(bits(&both.tool_tip), bits(&alone.tool_tip), "{robot}");
            }
        }
    }
}
