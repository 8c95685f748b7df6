//! Adaptation of periodic DMPs to the environment through force feedback,
//! coaching laws, and serial-chain kinematics (Gams et al. 2016, §3–§4).
//!
//! - [`ForceAdaptation`]: the three laws of Table 1 — changing the reference
//!   (16)–(21), Direct (22)–(23), Derived (24) — one call per control cycle.
//! - [`coaching`]: force (26), position error (32), marker field (27),
//!   gestures (28)–(36) with the gesture kinds of §5.4, joint space (37).
//! - [`Chain`]: forward kinematics, geometric Jacobian, damped pseudo-inverse
//!   and inverse kinematics of a serial chain from URDF.
//! - [`fig2`]: the paper's 1-DOF comparison of the three laws (§5.1).
#![warn(missing_docs)]

pub mod adaptation;
pub mod coaching;
pub mod error;
pub mod fig2;
pub mod kinematics;

pub use adaptation::{
    AdaptStatus, AdaptationConfig, DerivativeFilter, ForceAdaptation, ForceSample, Method,
};
pub use coaching::{
    ForceCoaching, GestureCoach, GestureConfig, GestureCoupling, GestureFrame, GestureKind, Hand,
    JointSpaceMap, MarkerField, PositionErrorCoaching, apply_coaching, gesture_coupling,
};
pub use error::{AdaptError, Result};
pub use kinematics::{
    Chain, ChainWorkspace, IkOptions, IkReport, JointKind, damped_least_squares,
    damped_pseudo_inverse, damped_pseudo_inverse_position,
};
