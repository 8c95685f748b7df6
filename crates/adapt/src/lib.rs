//! Adaptation of periodic DMPs to the environment through force feedback,
//! coaching laws, and serial-chain kinematics (Gams et al. 2016, §3–§4).
#![warn(missing_docs)]

pub mod error;
pub mod kinematics;

pub use error::{AdaptError, Result};
pub use kinematics::{
    Chain, ChainWorkspace, IkOptions, IkReport, JointKind, damped_least_squares,
    damped_pseudo_inverse, damped_pseudo_inverse_position,
};
