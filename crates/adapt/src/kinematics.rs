//! Serial-chain kinematics: forward kinematics, geometric Jacobian, damped
//! pseudo-inverse J† (eq. (37): C_q = J† C_y) and damped least-squares IK.
//!
//! Model apart from workspace (pinocchio's `Model`/`Data`): a [`Chain`] is the
//! immutable description read from URDF; a [`ChainWorkspace`] is the scratch
//! one caller needs, sized once by [`Chain::workspace`]. After that, every
//! per-cycle call ([`Chain::forward_kinematics`], [`Chain::jacobian`],
//! [`Chain::map_task_to_joint`], [`Chain::damped_pseudo_inverse`],
//! [`Chain::inverse_kinematics`], and the free [`damped_least_squares`],
//! [`damped_pseudo_inverse`], [`damped_pseudo_inverse_position`]) allocates
//! nothing (`tests/alloc_kinematics.rs` proves it with a counting allocator).
//! Every call checks its inputs (sizes, finiteness, ranges) and returns an
//! [`AdaptError`] instead of panicking.
//!
//! Frames: joint i's frame is its parent link's frame moved by the joint's
//! fixed URDF `<origin>` (translation xyz, rotation Rz(yaw)·Ry(pitch)·Rx(roll))
//! and by the fixed joints before it, which are folded into that origin at
//! construction. Its motion is a rotation by q_i about the unit axis a_i
//! (revolute, continuous) or a translation by q_i along it (prismatic):
//!
//! ```text
//! T_tip(q) = Π_i [ O_i · M_i(q_i) ] · O_tip
//! M_i(q_i) = Rot(a_i, q_i)  or  Trans(a_i q_i)
//! ```

mod ik;
mod pinv;
mod urdf;

use std::path::Path;

use nalgebra::{Isometry3, Matrix6xX, MatrixXx6, Unit, UnitQuaternion, Vector3};

use crate::error::{AdaptError, Result};

pub use ik::{IkOptions, IkReport};
pub use pinv::{damped_least_squares, damped_pseudo_inverse, damped_pseudo_inverse_position};

/// How a movable joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum JointKind {
    /// Rotation about the axis within (lower, upper) limits, rad.
    Revolute,
    /// Rotation about the axis without limits, rad.
    Continuous,
    /// Translation along the axis within (lower, upper) limits, m.
    Prismatic,
}

/// One movable joint, with the fixed transforms before it folded in.
#[derive(Debug, Clone)]
struct Joint {
    /// Transform from the previous movable joint's moved frame (or the base
    /// link) to this joint's frame at q = 0.
    origin: Isometry3<f64>,
    /// Unit joint axis in this joint's frame.
    axis: Unit<Vector3<f64>>,
    kind: JointKind,
}

/// Joint axes and origins in the base frame, from the last forward pass.
#[derive(Debug, Clone)]
struct Frames {
    /// a_i in the base frame (unit).
    axes: Vec<Vector3<f64>>,
    /// Origin of joint i's frame in the base frame, m.
    origins: Vec<Vector3<f64>>,
}

/// An immutable serial kinematic chain: the movable joints on the URDF path
/// from a base link to a tip link, in order from the base.
///
/// # Example
///
/// A planar two-link arm (links 0.3 m and 0.2 m, both joints about z):
///
/// ```
/// use perimo_adapt::kinematics::Chain;
///
/// let urdf = r#"
/// <robot name="planar">
///   <link name="base"/> <link name="upper"/> <link name="fore"/> <link name="tip"/>
///   <joint name="shoulder" type="revolute">
///     <parent link="base"/> <child link="upper"/> <axis xyz="0 0 1"/>
///     <limit lower="-3" upper="3" effort="1" velocity="1"/>
///   </joint>
///   <joint name="elbow" type="revolute">
///     <origin xyz="0.3 0 0"/>
///     <parent link="upper"/> <child link="fore"/> <axis xyz="0 0 1"/>
///     <limit lower="-3" upper="3" effort="1" velocity="1"/>
///   </joint>
///   <joint name="tool" type="fixed">
///     <origin xyz="0.2 0 0"/> <parent link="fore"/> <child link="tip"/>
///   </joint>
/// </robot>"#;
/// let chain = Chain::from_urdf_str(urdf, "base", "tip")?;
/// assert_eq!(chain.dof(), 2);
/// assert_eq!(chain.joint_names(), ["shoulder", "elbow"]);
///
/// let mut ws = chain.workspace(); // sized once; reuse it every cycle
/// let q = [std::f64::consts::FRAC_PI_2, 0.0];
/// let pose = chain.forward_kinematics(&q, &mut ws)?;
/// // Arm pointing along +y: tip at (0, 0.5, 0).
/// assert!((pose.translation.vector - nalgebra::Vector3::new(0.0, 0.5, 0.0)).norm() < 1e-12);
///
/// // Joint velocities that move the tip at 0.1 m/s along -x (position rows only):
/// let mut qdot = [0.0; 2];
/// chain.map_task_to_joint(&q, &[-0.1, 0.0, 0.0], 0.0, &mut ws, &mut qdot)?;
/// let j = chain.jacobian(&q, &mut ws)?;
/// assert!((j[(0, 0)] * qdot[0] + j[(0, 1)] * qdot[1] + 0.1).abs() < 1e-12);
/// # Ok::<(), perimo_adapt::AdaptError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Chain {
    base_link: String,
    tip_link: String,
    joints: Vec<Joint>,
    names: Vec<String>,
    limits: Vec<(f64, f64)>,
    kinds: Vec<JointKind>,
    /// Fixed transform from the last movable joint's moved frame (or the
    /// base, for a chain without movable joints) to the tip link.
    tip_offset: Isometry3<f64>,
}

/// Per-caller scratch of a [`Chain`]: joint frames, the 6 x dof Jacobian, the
/// dof x 6 pseudo-inverse and the IK iterate, all sized once by
/// [`Chain::workspace`]. Holds no state between calls that affects results.
#[derive(Debug, Clone)]
pub struct ChainWorkspace {
    frames: Frames,
    jacobian: Matrix6xX<f64>,
    pinv: MatrixXx6<f64>,
    q: Vec<f64>,
    q_best: Vec<f64>,
    dq: Vec<f64>,
    locked: Vec<bool>,
}

impl ChainWorkspace {
    /// The number of joints this workspace is sized for.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.q.len()
    }
}

impl Chain {
    /// Reads a chain from URDF text: all movable joints (revolute, continuous,
    /// prismatic) on the path `base_link -> tip_link`, in order; fixed joints
    /// on the path are folded into the next joint's origin (or the tip offset).
    ///
    /// # Errors
    /// [`AdaptError::Urdf`] for malformed XML, no path from base to tip, a
    /// floating/planar/spherical or mimic joint on the path, a zero or
    /// non-finite axis, non-finite origins or limits, lower > upper or
    /// lower == upper; [`AdaptError::UnknownFrame`] when `base_link` or
    /// `tip_link` is not a link of the model. Messages name the link or joint.
    pub fn from_urdf_str(xml: &str, base_link: &str, tip_link: &str) -> Result<Chain> {
        const SOURCE: &str = "<string>";
        let robot = urdf::parse(xml, SOURCE)?;
        urdf::build_chain(&robot, base_link, tip_link, SOURCE)
    }

    /// Reads a chain from a URDF file; see [`Chain::from_urdf_str`].
    ///
    /// # Errors
    /// [`AdaptError::Io`] when the file cannot be read, otherwise as
    /// [`Chain::from_urdf_str`] with the path in the message.
    pub fn from_urdf_file(
        path: impl AsRef<Path>,
        base_link: &str,
        tip_link: &str,
    ) -> Result<Chain> {
        let path = path.as_ref();
        let xml = std::fs::read_to_string(path).map_err(|source| AdaptError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let source = path.display().to_string();
        let robot = urdf::parse(&xml, &source)?;
        urdf::build_chain(&robot, base_link, tip_link, &source)
    }

    /// Builds a chain from an already parsed URDF model (the same urdf-rs
    /// that `rapier3d_urdf` re-exports); see [`Chain::from_urdf_str`].
    ///
    /// # Errors
    /// As [`Chain::from_urdf_str`], except malformed XML.
    pub fn from_urdf_robot(
        robot: &urdf_rs::Robot,
        base_link: &str,
        tip_link: &str,
    ) -> Result<Chain> {
        let source = format!("robot `{}`", robot.name);
        urdf::build_chain(robot, base_link, tip_link, &source)
    }

    /// Number of movable joints.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Names of the movable joints, from the base to the tip.
    #[must_use]
    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    /// (lower, upper) limit of each movable joint, rad or m; continuous
    /// joints have (-inf, inf).
    #[must_use]
    pub fn joint_limits(&self) -> &[(f64, f64)] {
        &self.limits
    }

    /// How each movable joint moves.
    #[must_use]
    pub fn joint_kinds(&self) -> &[JointKind] {
        &self.kinds
    }

    /// The base link: every pose and Jacobian is expressed in its frame.
    #[must_use]
    pub fn base_link(&self) -> &str {
        &self.base_link
    }

    /// The tip link whose pose and velocity the chain computes.
    #[must_use]
    pub fn tip_link(&self) -> &str {
        &self.tip_link
    }

    /// Whether every q_i is within its limits (inclusive); `false` for a
    /// wrong size or NaN.
    #[must_use]
    pub fn within_limits(&self, q: &[f64]) -> bool {
        q.len() == self.dof()
            && q.iter()
                .zip(&self.limits)
                .all(|(&v, &(lo, hi))| v >= lo && v <= hi)
    }

    /// Clamps each q_i into its limits in place.
    ///
    /// # Errors
    /// [`AdaptError::SizeMismatch`] / [`AdaptError::NonFinite`] for a bad `q`.
    pub fn clamp_to_limits(&self, q: &mut [f64]) -> Result<()> {
        self.check_q(q, "q")?;
        for (v, &(lo, hi)) in q.iter_mut().zip(&self.limits) {
            *v = v.clamp(lo, hi);
        }
        Ok(())
    }

    /// A scratch workspace sized for this chain (the only allocating call).
    #[must_use]
    pub fn workspace(&self) -> ChainWorkspace {
        let n = self.dof();
        ChainWorkspace {
            frames: Frames {
                axes: vec![Vector3::zeros(); n],
                origins: vec![Vector3::zeros(); n],
            },
            jacobian: Matrix6xX::zeros(n),
            pinv: MatrixXx6::zeros(n),
            q: vec![0.0; n],
            q_best: vec![0.0; n],
            dq: vec![0.0; n],
            locked: vec![false; n],
        }
    }

    /// Pose of the tip link in the base link's frame, T_tip(q). Allocation-free.
    ///
    /// # Errors
    /// [`AdaptError::SizeMismatch`] when `q.len() != dof` or the workspace
    /// belongs to a chain of another size, [`AdaptError::NonFinite`] for a
    /// non-finite q, [`AdaptError::NumericalFailure`] on overflow.
    pub fn forward_kinematics(&self, q: &[f64], ws: &mut ChainWorkspace) -> Result<Isometry3<f64>> {
        self.check_workspace(ws)?;
        self.check_q(q, "q")?;
        self.compute_frames(q, &mut ws.frames)
    }

    /// Geometric Jacobian J(q) (6 x dof) of the tip link, in the base frame:
    /// [v; ω] = J q̇, with v the linear velocity of the tip frame's origin
    /// (rows 0..3, m/s) and ω the angular velocity (rows 3..6, rad/s).
    ///
    /// ```text
    /// revolute:  J_i = [ a_i × (p_tip - p_i) ; a_i ]
    /// prismatic: J_i = [ a_i                 ; 0   ]
    /// ```
    ///
    /// with a_i and p_i joint i's axis and origin in the base frame. The
    /// matrix lives in the workspace. Allocation-free.
    ///
    /// # Errors
    /// As [`Chain::forward_kinematics`].
    pub fn jacobian<'w>(
        &self,
        q: &[f64],
        ws: &'w mut ChainWorkspace,
    ) -> Result<&'w Matrix6xX<f64>> {
        let tip = self.forward_kinematics(q, ws)?;
        self.fill_jacobian(&tip, ws);
        Ok(&ws.jacobian)
    }

    /// The damped pseudo-inverse J† = Jᵀ (J Jᵀ + damping² I₆)⁻¹ (dof x 6) of
    /// the full Jacobian at q; see [`damped_pseudo_inverse`]. The matrix
    /// lives in the workspace. Allocation-free.
    ///
    /// # Errors
    /// As [`Chain::forward_kinematics`], and
    /// [`AdaptError::InvalidParameter`] for a negative or non-finite damping.
    pub fn damped_pseudo_inverse<'w>(
        &self,
        q: &[f64],
        damping: f64,
        ws: &'w mut ChainWorkspace,
    ) -> Result<&'w MatrixXx6<f64>> {
        pinv::check_damping(damping)?;
        self.jacobian(q, ws)?;
        damped_pseudo_inverse(&ws.jacobian, damping, &mut ws.pinv)?;
        Ok(&ws.pinv)
    }

    /// Damped least-squares map of a task-space vector v to joint space,
    /// out = Jᵀ (J Jᵀ + damping² I)⁻¹ v, without forming J†: the Jacobian at
    /// q followed by [`damped_least_squares`].
    ///
    /// `task.len()` is 3 (v is a tip linear velocity or position offset, m/s
    /// or m: only the position rows of J are used, as in eq. (37)
    /// C_q = J† C_y) or 6 (v = [v; ω], a full twist in the base frame). With
    /// `damping = 0` away from singularities J·out = v exactly; at a
    /// singularity it is the minimum-norm least-squares solution J⁺ v.
    /// Allocation-free.
    ///
    /// # Errors
    /// [`AdaptError::SizeMismatch`] for `task` not of length 3 or 6 (reported
    /// as expected 6) or `out.len() != dof`, [`AdaptError::NonFinite`] for a
    /// non-finite `task`, and as [`Chain::damped_pseudo_inverse`].
    pub fn map_task_to_joint(
        &self,
        q: &[f64],
        task: &[f64],
        damping: f64,
        ws: &mut ChainWorkspace,
        out: &mut [f64],
    ) -> Result<()> {
        pinv::check_damping(damping)?;
        self.jacobian(q, ws)?;
        damped_least_squares(&ws.jacobian, task, damping, out)
    }

    /// Checks `q.len() == dof` and finiteness.
    fn check_q(&self, q: &[f64], what: &'static str) -> Result<()> {
        if q.len() != self.dof() {
            return Err(AdaptError::SizeMismatch {
                what,
                expected: self.dof(),
                got: q.len(),
            });
        }
        if !q.iter().all(|v| v.is_finite()) {
            return Err(AdaptError::NonFinite { what });
        }
        Ok(())
    }

    /// Checks that `ws` was sized for a chain with this many joints.
    fn check_workspace(&self, ws: &ChainWorkspace) -> Result<()> {
        if ws.dof() != self.dof() {
            return Err(AdaptError::SizeMismatch {
                what: "workspace (from another chain)",
                expected: self.dof(),
                got: ws.dof(),
            });
        }
        Ok(())
    }

    /// Forward pass: stores each joint's base-frame axis and origin in
    /// `frames` and returns the tip pose. Inputs must be checked already.
    fn compute_frames(&self, q: &[f64], frames: &mut Frames) -> Result<Isometry3<f64>> {
        let mut t = Isometry3::identity();
        for (i, (joint, &qi)) in self.joints.iter().zip(q).enumerate() {
            t *= joint.origin;
            let axis = t.rotation * joint.axis.into_inner();
            frames.axes[i] = axis;
            frames.origins[i] = t.translation.vector;
            match joint.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    t.rotation *= UnitQuaternion::from_axis_angle(&joint.axis, qi);
                }
                JointKind::Prismatic => t.translation.vector += axis * qi,
            }
        }
        t *= self.tip_offset;
        let finite = t.translation.vector.iter().all(|v| v.is_finite())
            && t.rotation.coords.iter().all(|v| v.is_finite());
        if finite {
            Ok(t)
        } else {
            Err(AdaptError::NumericalFailure {
                what: "forward kinematics (overflow)",
            })
        }
    }

    /// Fills `ws.jacobian` from the frames of the last forward pass.
    fn fill_jacobian(&self, tip: &Isometry3<f64>, ws: &mut ChainWorkspace) {
        let p_tip = tip.translation.vector;
        for (i, joint) in self.joints.iter().enumerate() {
            let a = ws.frames.axes[i];
            let (linear, angular) = match joint.kind {
                JointKind::Revolute | JointKind::Continuous => {
                    (a.cross(&(p_tip - ws.frames.origins[i])), a)
                }
                JointKind::Prismatic => (a, Vector3::zeros()),
            };
            let mut col = ws.jacobian.column_mut(i);
            col.fixed_rows_mut::<3>(0).copy_from(&linear);
            col.fixed_rows_mut::<3>(3).copy_from(&angular);
        }
    }
}
