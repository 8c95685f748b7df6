//! Damped pseudo-inverse of a Jacobian, J† of eq. (37).
//!
//! For a task Jacobian J (r x n, r = 3 or 6) and damping λ ≥ 0:
//!
//! ```text
//! J† = Jᵀ (J Jᵀ + λ² I)⁻¹            (r x r solve, r ≤ 6: stack types)
//! ```
//!
//! This equals (Jᵀ J + λ² I)⁻¹ Jᵀ for λ > 0, is the Moore–Penrose
//! pseudo-inverse J⁺ for λ = 0 and J of full row rank, and shrinks the joint
//! motion near singularities for λ > 0 (the step along a singular direction of
//! singular value σ is scaled by σ / (σ² + λ²) instead of 1 / σ).
//!
//! The Gram matrix A = J Jᵀ + λ² I is factored by Cholesky. When that fails or
//! a pivot is below the rank tolerance (λ = 0 at, or numerically at, a
//! singular configuration) the solve falls back to a symmetric
//! eigen-decomposition A = U diag(μ) Uᵀ that drops the eigenvalues μ_i below
//! the tolerance, so λ = 0 at a singularity yields J⁺ (the minimum-norm
//! least-squares solution) instead of an error or infinities.

use nalgebra::allocator::Allocator;
use nalgebra::{
    Cholesky, DefaultAllocator, DimDiff, DimName, DimSub, Matrix6xX, MatrixXx3, MatrixXx6, OMatrix,
    OVector, SymmetricEigen, U1, U3, U6, Vector3, Vector6,
};

use crate::error::{AdaptError, Result};

/// Relative rank tolerance on the eigenvalues (squared singular values) of
/// J Jᵀ: forming J Jᵀ loses about r·eps of its largest eigenvalue to
/// rounding, so anything below a small multiple of that is noise.
const RANK_TOLERANCE: f64 = 64.0 * f64::EPSILON;

/// Iteration cap of the eigen-decomposition fallback (it needs a few dozen
/// sweeps on a 6 x 6 matrix; the cap only guards against non-termination).
const EIGEN_MAX_ITERATIONS: usize = 10_000;

/// A factored Gram matrix A = J_r J_rᵀ + λ² I.
pub(super) enum Gram<D>
where
    D: DimName,
    DefaultAllocator: Allocator<D, D> + Allocator<D>,
{
    /// A is well conditioned.
    Cholesky(Cholesky<f64, D>),
    /// A is (numerically) singular: eigenvalues below `tolerance` are dropped.
    Eigen {
        /// A = U diag(μ) Uᵀ.
        eigen: SymmetricEigen<f64, D>,
        /// Eigenvalues at or below this are treated as zero.
        tolerance: f64,
    },
}

/// Checks a damping factor: finite and ≥ 0.
pub(super) fn check_damping(damping: f64) -> Result<()> {
    if !damping.is_finite() || damping < 0.0 {
        return Err(AdaptError::InvalidParameter {
            name: "damping",
            reason: format!("must be finite and >= 0, got {damping}"),
        });
    }
    Ok(())
}

impl<D> Gram<D>
where
    D: DimName + DimSub<U1>,
    DefaultAllocator:
        Allocator<D, D> + Allocator<D> + Allocator<DimDiff<D, U1>> + Allocator<D, DimDiff<D, U1>>,
{
    /// Forms and factors A = J_r J_rᵀ + λ² I from the first r = D rows of `j`.
    pub(super) fn new(j: &Matrix6xX<f64>, lambda_squared: f64) -> Result<Self> {
        let r = D::DIM;
        let mut a = OMatrix::<f64, D, D>::zeros();
        // Lower triangle of Σ_k c_k c_kᵀ over the columns c_k of J_r.
        for col in j.column_iter() {
            for b in 0..r {
                let cb = col[b];
                for row in b..r {
                    a[(row, b)] += col[row] * cb;
                }
            }
        }
        for b in 0..r {
            for row in (b + 1)..r {
                a[(b, row)] = a[(row, b)];
            }
            a[(b, b)] += lambda_squared;
        }
        let trace = a.trace();
        if !trace.is_finite() {
            return Err(AdaptError::NumericalFailure {
                what: "Jacobian Gram matrix J J^T (overflow)",
            });
        }
        let tolerance = RANK_TOLERANCE * trace;
        if let Some(chol) = Cholesky::new(a.clone()) {
            let l = chol.l_dirty();
            let min_pivot_sq = (0..r)
                .map(|i| l[(i, i)] * l[(i, i)])
                .fold(f64::INFINITY, f64::min);
            if min_pivot_sq > tolerance {
                return Ok(Gram::Cholesky(chol));
            }
        }
        let eigen = SymmetricEigen::try_new(a, f64::EPSILON, EIGEN_MAX_ITERATIONS).ok_or(
            AdaptError::NumericalFailure {
                what: "eigen-decomposition of J J^T",
            },
        )?;
        Ok(Gram::Eigen { eigen, tolerance })
    }

    /// y = A⁻¹ v (or A⁺ v when A is singular).
    pub(super) fn solve(&self, v: &OVector<f64, D>) -> OVector<f64, D> {
        match self {
            Gram::Cholesky(chol) => {
                let mut y = v.clone();
                chol.solve_mut(&mut y);
                y
            }
            Gram::Eigen { eigen, tolerance } => {
                let mut y = OVector::<f64, D>::zeros();
                for (i, &mu) in eigen.eigenvalues.iter().enumerate() {
                    if mu > *tolerance {
                        let u = eigen.eigenvectors.column(i);
                        y.axpy(u.dot(v) / mu, &u, 1.0);
                    }
                }
                y
            }
        }
    }

    /// A⁻¹ (or A⁺ when A is singular).
    pub(super) fn inverse(&self) -> OMatrix<f64, D, D> {
        match self {
            Gram::Cholesky(chol) => chol.inverse(),
            Gram::Eigen { eigen, tolerance } => {
                let mut inv = OMatrix::<f64, D, D>::zeros();
                for (i, &mu) in eigen.eigenvalues.iter().enumerate() {
                    if mu > *tolerance {
                        let u = eigen.eigenvectors.column(i);
                        inv.ger(1.0 / mu, &u, &u, 1.0);
                    }
                }
                inv
            }
        }
    }
}

/// out = J_rᵀ y for the first r = D rows of `j`, into a caller's slice.
pub(super) fn transpose_mul<D>(
    j: &Matrix6xX<f64>,
    y: &OVector<f64, D>,
    out: &mut [f64],
) -> Result<()>
where
    D: DimName,
    DefaultAllocator: Allocator<D>,
{
    for (o, col) in out.iter_mut().zip(j.column_iter()) {
        let mut sum = 0.0;
        for (row, &yr) in y.iter().enumerate() {
            sum += col[row] * yr;
        }
        *o = sum;
    }
    if out.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(AdaptError::NumericalFailure {
            what: "damped least-squares solve (overflow)",
        })
    }
}

/// out = J_rᵀ A⁻¹ (n x r), A = J_r J_rᵀ + λ² I.
fn pseudo_inverse_into<D>(
    j: &Matrix6xX<f64>,
    damping: f64,
    out: &mut OMatrix<f64, nalgebra::Dyn, D>,
) -> Result<()>
where
    D: DimName + DimSub<U1>,
    DefaultAllocator: Allocator<D, D>
        + Allocator<D>
        + Allocator<DimDiff<D, U1>>
        + Allocator<D, DimDiff<D, U1>>
        + Allocator<nalgebra::Dyn, D>,
{
    check_damping(damping)?;
    if !j.iter().all(|v| v.is_finite()) {
        return Err(AdaptError::NonFinite { what: "jacobian" });
    }
    if out.nrows() != j.ncols() {
        return Err(AdaptError::SizeMismatch {
            what: "pseudo-inverse output rows",
            expected: j.ncols(),
            got: out.nrows(),
        });
    }
    let inv = Gram::<D>::new(j, damping * damping)?.inverse();
    let r = D::DIM;
    for (k, col) in j.column_iter().enumerate() {
        for c in 0..r {
            let mut sum = 0.0;
            for row in 0..r {
                sum += col[row] * inv[(row, c)];
            }
            out[(k, c)] = sum;
        }
    }
    if out.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(AdaptError::NumericalFailure {
            what: "damped pseudo-inverse (overflow)",
        })
    }
}

/// The damped pseudo-inverse of a full 6 x n geometric Jacobian, written into
/// a caller's n x 6 buffer:
///
/// ```text
/// out = Jᵀ (J Jᵀ + damping² I₆)⁻¹
/// ```
///
/// With `damping = 0` this is the Moore–Penrose pseudo-inverse J⁺ (also at
/// singular configurations, where directions with squared singular value below
/// 64·eps·trace(J Jᵀ) are dropped). Allocation-free.
///
/// # Errors
/// [`AdaptError::InvalidParameter`] for a negative or non-finite `damping`,
/// [`AdaptError::NonFinite`] for a non-finite `j`,
/// [`AdaptError::SizeMismatch`] when `out` does not have `j.ncols()` rows,
/// [`AdaptError::NumericalFailure`] on overflow.
pub fn damped_pseudo_inverse(
    j: &Matrix6xX<f64>,
    damping: f64,
    out: &mut MatrixXx6<f64>,
) -> Result<()> {
    pseudo_inverse_into::<U6>(j, damping, out)
}

/// The damped pseudo-inverse of the position rows (0..3) of a 6 x n geometric
/// Jacobian J_p, written into a caller's n x 3 buffer: the J† of eq. (37)
/// `C_q = J† C_y` when the coupling term C_y is a position:
///
/// ```text
/// out = J_pᵀ (J_p J_pᵀ + damping² I₃)⁻¹
/// ```
///
/// Same conventions and errors as [`damped_pseudo_inverse`].
pub fn damped_pseudo_inverse_position(
    j: &Matrix6xX<f64>,
    damping: f64,
    out: &mut MatrixXx3<f64>,
) -> Result<()> {
    pseudo_inverse_into::<U3>(j, damping, out)
}

/// Damped least-squares map of a task-space vector v through a Jacobian the
/// caller already has, without forming J†:
///
/// ```text
/// out = J_rᵀ (J_r J_rᵀ + damping² I_r)⁻¹ v,   r = v.len() ∈ {3, 6}
/// ```
///
/// with J_r the first r rows of `j` (r = 3: position rows, eq. (37)
/// C_q = J† C_y for a position coupling term; r = 6: full twist).
/// [`Chain::map_task_to_joint`](super::Chain::map_task_to_joint) is this at
/// the chain's Jacobian. Allocation-free.
///
/// # Errors
/// [`AdaptError::SizeMismatch`] for `task` not of length 3 or 6 (reported as
/// expected 6) or `out.len() != j.ncols()`, [`AdaptError::NonFinite`] for a
/// non-finite `task` or `j`, [`AdaptError::InvalidParameter`] for a negative
/// or non-finite `damping`, [`AdaptError::NumericalFailure`] on overflow.
pub fn damped_least_squares(
    j: &Matrix6xX<f64>,
    task: &[f64],
    damping: f64,
    out: &mut [f64],
) -> Result<()> {
    check_damping(damping)?;
    if task.len() != 3 && task.len() != 6 {
        return Err(AdaptError::SizeMismatch {
            what: "task (3 or 6 entries)",
            expected: 6,
            got: task.len(),
        });
    }
    if !task.iter().all(|v| v.is_finite()) {
        return Err(AdaptError::NonFinite { what: "task" });
    }
    if out.len() != j.ncols() {
        return Err(AdaptError::SizeMismatch {
            what: "out",
            expected: j.ncols(),
            got: out.len(),
        });
    }
    if !j.iter().all(|v| v.is_finite()) {
        return Err(AdaptError::NonFinite { what: "jacobian" });
    }
    let lambda_squared = damping * damping;
    if task.len() == 3 {
        let v = Vector3::from_column_slice(task);
        let y = Gram::<U3>::new(j, lambda_squared)?.solve(&v);
        transpose_mul(j, &y, out)
    } else {
        let v = Vector6::from_column_slice(task);
        let y = Gram::<U6>::new(j, lambda_squared)?.solve(&v);
        transpose_mul(j, &y, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two columns, both along x: rank 1 in every row count.
    fn rank_one() -> Matrix6xX<f64> {
        let mut j = Matrix6xX::zeros(2);
        j[(0, 0)] = 1.0;
        j[(0, 1)] = 1.0;
        j
    }

    #[test]
    fn full_rank_uses_cholesky_and_singular_uses_eigen() {
        let mut j = Matrix6xX::zeros(6);
        j.fill_with_identity();
        assert!(matches!(
            Gram::<U6>::new(&j, 0.0).unwrap(),
            Gram::Cholesky(_)
        ));
        assert!(matches!(
            Gram::<U6>::new(&rank_one(), 0.0).unwrap(),
            Gram::Eigen { .. }
        ));
        // Damping makes any Gram matrix positive definite.
        assert!(matches!(
            Gram::<U3>::new(&rank_one(), 1e-2).unwrap(),
            Gram::Cholesky(_)
        ));
    }

    #[test]
    fn singular_undamped_solve_is_minimum_norm_least_squares() {
        // v = (1, 2, 3): only x is reachable; J⁺ v splits x equally over both joints.
        let j = rank_one();
        let mut out = [0.0; 2];
        damped_least_squares(&j, &[1.0, 2.0, 3.0], 0.0, &mut out).unwrap();
        assert!(
            (out[0] - 0.5).abs() < 1e-15 && (out[1] - 0.5).abs() < 1e-15,
            "{out:?}"
        );
        let mut pinv = MatrixXx6::zeros(2);
        damped_pseudo_inverse(&j, 0.0, &mut pinv).unwrap();
        assert!((pinv[(0, 0)] - 0.5).abs() < 1e-15 && pinv.column(1).norm() == 0.0);
        // Damped: σ = √2 along (1, 1)/√2, so out = (σ / (σ² + λ²)) / √2 per joint.
        let lambda: f64 = 0.5;
        damped_least_squares(&j, &[1.0, 0.0, 0.0], lambda, &mut out).unwrap();
        let expected = 1.0 / (2.0 + lambda * lambda);
        assert!((out[0] - expected).abs() < 1e-15 && (out[1] - expected).abs() < 1e-15);
    }

    #[test]
    fn zero_jacobian_maps_to_zero() {
        let j = Matrix6xX::zeros(3);
        let mut out = [1.0; 3];
        damped_least_squares(&j, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 0.0, &mut out).unwrap();
        assert_eq!(out, [0.0; 3]);
    }
}
