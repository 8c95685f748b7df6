//! Damped least-squares inverse kinematics with joint-limit clamping.

use nalgebra::{Isometry3, Vector3, Vector6};

use super::pinv::{Gram, check_damping, transpose_mul};
use super::{Chain, ChainWorkspace};
use crate::error::{AdaptError, Result};

/// Largest joint step of one IK iteration, rad (or m for prismatic joints).
/// Steps are scaled down uniformly to respect it, so the first iterations far
/// from the target cannot jump across the workspace.
const MAX_STEP: f64 = 0.5;

/// Settings of [`Chain::inverse_kinematics`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkOptions {
    /// Iteration budget (≥ 1).
    pub max_iterations: usize,
    /// Converged when the tip position error |p_target - p| is at most this, m (> 0).
    pub position_tolerance: f64,
    /// Converged when the tip orientation error |log(R_target Rᵀ)| is at most
    /// this, rad (> 0). Ignored when `position_only`.
    pub orientation_tolerance: f64,
    /// Base damping λ₀ of the least-squares step (finite, ≥ 0); see
    /// [`Chain::inverse_kinematics`] for how it enters.
    pub damping: f64,
    /// Solve for the tip position only (3 task rows); the orientation is free.
    pub position_only: bool,
    /// Weight w of the orientation rows relative to the position rows, m/rad
    /// (finite, > 0): 1 rad of orientation error counts like w metres of
    /// position error. Ignored when `position_only`.
    pub orientation_weight: f64,
}

impl Default for IkOptions {
    /// 100 iterations, 1e-6 m, 1e-6 rad, λ₀ = 1e-3, full pose, w = 1 m/rad.
    fn default() -> Self {
        Self {
            max_iterations: 100,
            position_tolerance: 1e-6,
            orientation_tolerance: 1e-6,
            damping: 1e-3,
            position_only: false,
            orientation_weight: 1.0,
        }
    }
}

impl IkOptions {
    /// Checks every field's range.
    ///
    /// # Errors
    /// [`AdaptError::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(AdaptError::InvalidParameter {
                    name,
                    reason: format!("must be finite and > 0, got {v}"),
                })
            }
        };
        if self.max_iterations == 0 {
            return Err(AdaptError::InvalidParameter {
                name: "max_iterations",
                reason: "must be at least 1".to_owned(),
            });
        }
        positive("position_tolerance", self.position_tolerance)?;
        positive("orientation_tolerance", self.orientation_tolerance)?;
        positive("orientation_weight", self.orientation_weight)?;
        check_damping(self.damping)
    }
}

/// Outcome of a converged [`Chain::inverse_kinematics`] call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkReport {
    /// Joint updates performed (0 when `q_init` already met the tolerances).
    pub iterations: usize,
    /// Final tip position error |p_target - p|, m.
    pub position_error: f64,
    /// Final tip orientation error |log(R_target Rᵀ)|, rad.
    pub orientation_error: f64,
}

/// Pose error of `tip` relative to `target`, both in the base frame:
/// e_p = p_target - p (m) and e_o = log(R_target Rᵀ) as a rotation vector
/// (rad), the rotation that takes the current orientation to the target.
pub(super) fn pose_error(
    target: &Isometry3<f64>,
    tip: &Isometry3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let e_p = target.translation.vector - tip.translation.vector;
    let e_o = (target.rotation * tip.rotation.inverse()).scaled_axis();
    (e_p, e_o)
}

impl Chain {
    /// Damped least-squares inverse kinematics with joint-limit clamping.
    ///
    /// Starting from `q_init` (clamped into the joint limits), each iteration
    /// computes the pose error e = [e_p; w·e_o] (see [`IkOptions`]), the
    /// weighted Jacobian J_w = diag(1, 1, 1, w, w, w)·J (rows 0..3 only when
    /// `position_only`), and the step
    ///
    /// ```text
    /// Δq = J_wᵀ (J_w J_wᵀ + λ² I)⁻¹ e,   λ² = λ₀² + ½ |e|²
    /// ```
    ///
    /// (the error-dependent damping of Sugihara's Levenberg–Marquardt IK: strong
    /// far from the target, vanishing near it so convergence becomes
    /// Gauss–Newton fast). A joint sitting on a limit whose step points outward
    /// is frozen for that iteration (its column is removed and Δq re-solved),
    /// the step is scaled so no joint moves more than 0.5 rad (m), and
    /// q ← clamp(q + Δq). It stops when |e_p| ≤ `position_tolerance` and
    /// (unless `position_only`) |e_o| ≤ `orientation_tolerance`.
    ///
    /// On success `q_out` holds the solution. On failure `q_out` holds the
    /// best configuration found (smallest |e|), which is within the limits;
    /// the search also stops early, as failed, when no joint can move (all
    /// useful joints on their limits).
    /// Allocation-free. After the call the workspace's Jacobian is scratch.
    ///
    /// # Errors
    /// [`AdaptError::InvalidParameter`] for bad `options`,
    /// [`AdaptError::SizeMismatch`] / [`AdaptError::NonFinite`] for `q_init`,
    /// `q_out`, `target` or a foreign workspace,
    /// [`AdaptError::IkNotConverged`] when the budget runs out (with the best
    /// errors reached and the joint updates made), [`AdaptError::NumericalFailure`] on overflow.
    ///
    /// # Example
    ///
    /// ```
    /// use nalgebra::Isometry3;
    /// use perimo_adapt::{Chain, IkOptions};
    ///
    /// // A planar 2-link arm (0.3 m, 0.2 m) reaching a point: position only.
    /// let urdf = r#"<robot name="p"><link name="b"/><link name="l1"/><link name="l2"/><link name="t"/>
    ///   <joint name="j1" type="revolute"><parent link="b"/><child link="l1"/><axis xyz="0 0 1"/>
    ///     <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
    ///   <joint name="j2" type="revolute"><origin xyz="0.3 0 0"/><parent link="l1"/><child link="l2"/>
    ///     <axis xyz="0 0 1"/><limit lower="0" upper="3" effort="1" velocity="1"/></joint>
    ///   <joint name="tool" type="fixed"><origin xyz="0.2 0 0"/><parent link="l2"/><child link="t"/></joint>
    /// </robot>"#;
    /// let chain = Chain::from_urdf_str(urdf, "b", "t")?;
    /// let mut ws = chain.workspace();
    /// let target = Isometry3::translation(0.2, 0.3, 0.0);
    /// let options = IkOptions { position_only: true, ..IkOptions::default() };
    /// let mut q = [0.0; 2];
    /// let report = chain.inverse_kinematics(&target, &[0.1, 0.5], &options, &mut ws, &mut q)?;
    /// assert!(report.position_error <= 1e-6);
    /// let reached = chain.forward_kinematics(&q, &mut ws)?;
    /// assert!((reached.translation.vector - target.translation.vector).norm() <= 1e-6);
    /// assert!(q[1] >= 0.0); // elbow limit respected
    /// # Ok::<(), perimo_adapt::AdaptError>(())
    /// ```
    pub fn inverse_kinematics(
        &self,
        target: &Isometry3<f64>,
        q_init: &[f64],
        options: &IkOptions,
        ws: &mut ChainWorkspace,
        q_out: &mut [f64],
    ) -> Result<IkReport> {
        options.validate()?;
        self.check_workspace(ws)?;
        self.check_q(q_init, "q_init")?;
        if q_out.len() != self.dof() {
            return Err(AdaptError::SizeMismatch {
                what: "q_out",
                expected: self.dof(),
                got: q_out.len(),
            });
        }
        let t = &target.translation.vector;
        let r = &target.rotation;
        if !(t.iter().all(|v| v.is_finite()) && r.coords.iter().all(|v| v.is_finite())) {
            return Err(AdaptError::NonFinite { what: "target" });
        }

        let w = options.orientation_weight;
        let n = self.dof();
        for ((q, &q0), &(lo, hi)) in ws.q.iter_mut().zip(q_init).zip(&self.limits) {
            *q = q0.clamp(lo, hi);
        }
        let mut best_cost = f64::INFINITY;
        let mut best_errors = (f64::INFINITY, f64::INFINITY);
        let mut iterations_used = 0;

        for iteration in 0..=options.max_iterations {
            let tip = self.compute_frames(&ws.q, &mut ws.frames)?;
            let (e_p, e_o) = pose_error(target, &tip);
            let (pos_err, ori_err) = (e_p.norm(), e_o.norm());
            let cost = if options.position_only {
                pos_err * pos_err
            } else {
                pos_err * pos_err + w * w * ori_err * ori_err
            };
            if cost < best_cost {
                best_cost = cost;
                best_errors = (pos_err, ori_err);
                ws.q_best.copy_from_slice(&ws.q);
            }
            if pos_err <= options.position_tolerance
                && (options.position_only || ori_err <= options.orientation_tolerance)
            {
                q_out.copy_from_slice(&ws.q);
                return Ok(IkReport {
                    iterations: iteration,
                    position_error: pos_err,
                    orientation_error: ori_err,
                });
            }
            if iteration == options.max_iterations {
                break;
            }

            self.fill_jacobian(&tip, ws);
            if !options.position_only {
                for mut col in ws.jacobian.column_iter_mut() {
                    for row in 3..6 {
                        col[row] *= w;
                    }
                }
            }
            let lambda_squared = options.damping * options.damping + 0.5 * cost;
            ws.locked.fill(false);
            // At most n re-solves: each one freezes at least one more joint.
            for _ in 0..=n {
                if options.position_only {
                    let gram = Gram::new(&ws.jacobian, lambda_squared)?;
                    transpose_mul(&ws.jacobian, &gram.solve(&e_p), &mut ws.dq)?;
                } else {
                    let e = Vector6::new(e_p.x, e_p.y, e_p.z, w * e_o.x, w * e_o.y, w * e_o.z);
                    let gram = Gram::new(&ws.jacobian, lambda_squared)?;
                    transpose_mul(&ws.jacobian, &gram.solve(&e), &mut ws.dq)?;
                }
                let mut newly_locked = false;
                for i in 0..n {
                    let (lo, hi) = self.limits[i];
                    let pushes_out =
                        (ws.q[i] <= lo && ws.dq[i] < 0.0) || (ws.q[i] >= hi && ws.dq[i] > 0.0);
                    if ws.locked[i] || pushes_out {
                        ws.dq[i] = 0.0;
                        if !ws.locked[i] {
                            ws.locked[i] = true;
                            newly_locked = true;
                            ws.jacobian.column_mut(i).fill(0.0);
                        }
                    }
                }
                if !newly_locked {
                    break;
                }
            }
            let largest = ws.dq.iter().fold(0.0_f64, |m, d| m.max(d.abs()));
            if largest == 0.0 {
                // Stalled: every joint that could help is on a limit.
                break;
            }
            iterations_used = iteration + 1;
            let scale = if largest > MAX_STEP {
                MAX_STEP / largest
            } else {
                1.0
            };
            for ((q, &dq), &(lo, hi)) in ws.q.iter_mut().zip(&ws.dq).zip(&self.limits) {
                *q = (*q + scale * dq).clamp(lo, hi);
            }
        }

        q_out.copy_from_slice(&ws.q_best);
        Err(AdaptError::IkNotConverged {
            position_error_m: best_errors.0,
            orientation_error_rad: best_errors.1,
            iterations: iterations_used,
        })
    }
}
