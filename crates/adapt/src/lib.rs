//! Adaptation of periodic DMPs to the environment through force feedback,
//! coaching laws, and serial-chain kinematics (Gams et al. 2016, §3–§4).
#![warn(missing_docs)]

pub mod error;
pub mod kinematics;

pub use error::{AdaptError, Result};
