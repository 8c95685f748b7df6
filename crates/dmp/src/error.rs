//! The one error type of `perimo-dmp`.

use std::path::PathBuf;

/// Everything that can go wrong in `perimo-dmp`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DmpError {
    /// A parameter is outside its valid range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// The parameter's name, in the paper's words where it has one.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A slice has the wrong length.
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
    /// A demonstration is unusable (too short, not increasing in time, ...).
    #[error("demonstration: {reason}")]
    Demonstration {
        /// What is wrong with it.
        reason: String,
    },
    /// A CSV demonstration file could not be parsed.
    #[error("{path}:{line}: {reason}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong on that line.
        reason: String,
    },
    /// A skill file is malformed, of another version, or inconsistent.
    #[error("skill file {path}: {reason}")]
    SkillFile {
        /// The file (or `<string>` for text given directly).
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A file could not be read or written.
    #[error("{action} {path}: {source}")]
    Io {
        /// What was being done (`reading`, `writing`, `renaming`).
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
}

/// Result alias of `perimo-dmp`.
pub type Result<T, E = DmpError> = std::result::Result<T, E>;

/// Checks that `value` is finite, or names it in the error.
pub(crate) fn finite(what: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(DmpError::NonFinite { what })
    }
}

/// Checks that every element of `values` is finite.
pub(crate) fn all_finite(what: &'static str, values: &[f64]) -> Result<()> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(DmpError::NonFinite { what })
    }
}

/// Checks a slice length.
pub(crate) fn check_len(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if expected == got {
        Ok(())
    } else {
        Err(DmpError::SizeMismatch {
            what,
            expected,
            got,
        })
    }
}

/// Checks `value` is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(DmpError::InvalidParameter {
            name,
            reason: format!("must be finite and > 0, got {value}"),
        })
    }
}

/// Checks `value` is finite and non-negative.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(DmpError::InvalidParameter {
            name,
            reason: format!("must be finite and >= 0, got {value}"),
        })
    }
}
