//! The one error type of `perimo-adapt`.

use std::path::PathBuf;

/// Everything that can go wrong in `perimo-adapt`: bad parameters, bad sizes,
/// non-finite inputs, and robot models that cannot be loaded.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AdaptError {
    /// A parameter is outside its valid range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// The parameter's name, in the paper's words where it has one.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A slice, vector or matrix has the wrong size.
    #[error("size mismatch for `{what}`: expected {expected}, got {got}")]
    SizeMismatch {
        /// What has the wrong size.
        what: &'static str,
        /// The size that was expected.
        expected: usize,
        /// The size that was given.
        got: usize,
    },
    /// An input contains NaN or an infinity.
    #[error("non-finite value in `{what}`")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// A URDF file could not be read or parsed, or does not describe a usable chain.
    #[error("URDF {source_name}: {reason}")]
    Urdf {
        /// The file path, or `<string>` for URDF text given directly.
        source_name: String,
        /// What is wrong.
        reason: String,
    },
    /// A link or frame named by the caller does not exist in the model.
    #[error("unknown frame `{name}`")]
    UnknownFrame {
        /// The name that was asked for.
        name: String,
    },
    /// A file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// An error from the DMP crate (a size or value the DMP rejected).
    #[error(transparent)]
    Dmp(perimo_dmp::DmpError),
    /// Inverse kinematics did not reach the target within its iteration budget.
    #[error(
        "inverse kinematics did not converge: position error {position_error_m} m, orientation error {orientation_error_rad} rad after {iterations} iterations"
    )]
    IkNotConverged {
        /// Remaining position error, m.
        position_error_m: f64,
        /// Remaining orientation error, rad.
        orientation_error_rad: f64,
        /// Iterations used.
        iterations: usize,
    },
    /// A numerical routine failed on finite input: an eigen-decomposition did
    /// not converge, or a result overflowed to a non-finite value.
    #[error("numerical failure in {what}")]
    NumericalFailure {
        /// Which computation failed.
        what: &'static str,
    },
}

impl From<perimo_dmp::DmpError> for AdaptError {
    fn from(e: perimo_dmp::DmpError) -> Self {
        AdaptError::Dmp(e)
    }
}

/// Result alias of `perimo-adapt`.
pub type Result<T, E = AdaptError> = std::result::Result<T, E>;
