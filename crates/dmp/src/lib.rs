//! Periodic dynamic movement primitives, as in Gams, Petrič, Do, Nemec,
//! Morimoto, Asfour and Ude, *Adaptation and coaching of periodic motion
//! primitives through physical and visual interaction* (RAS 2016), §2.
//!
//! - [`AdaptiveOscillator`]: frequency and phase of a demonstration, online, eqs. (6)–(11).
//! - [`PeriodicDmp`]: a multi-DOF periodic DMP sharing one phase, eqs. (1)–(5).
//! - [`Ilwr`]: incremental locally weighted regression of its weights, eqs. (12)–(15),
//!   with a generic error-signal entry point for adaptation and coaching.
//! - [`Learner`] / [`learn_offline`]: learning from a demonstration, streaming or recorded.
//! - [`Skill`]: the result, saved and loaded as versioned JSON.
//! - [`Pattern`]: a DMP's motion pattern kept aside and put back (Fig. 10's
//!   return to the original pattern after coaching).
//!
//! Everything called once per control cycle ([`PeriodicDmp::step`],
//! [`Ilwr::update_imitation`], [`Ilwr::update_with_error`],
//! [`AdaptiveOscillator::step`], [`Learner::update`]) allocates nothing.
#![warn(missing_docs)]
// Per-DOF loops index several parallel arrays at once; index loops read
// closer to the paper's equations than four-way zips.
#![allow(clippy::needless_range_loop)]

pub mod dmp;
pub mod error;
mod exp;
pub mod ilwr;
pub mod kernels;
pub mod learn;
pub mod oscillator;
pub mod pattern;
pub mod skill;
mod trig;

pub use dmp::{DmpConfig, PeriodicDmp};
pub use error::{DmpError, Result};
pub use ilwr::{Ilwr, IlwrConfig};
pub use kernels::Kernels;
pub use learn::{
    Demonstration, DerivativeFilter, DriveSignal, LearnReport, Learner, LearnerConfig,
    learn_offline,
};
pub use oscillator::{
    AdaptiveOscillator, FREQUENCY_COUPLING, OscillatorConfig, RESIDUAL_REFERENCE,
};
pub use pattern::Pattern;
pub use skill::{Origin, SKILL_FORMAT, SKILL_VERSION, Skill};
