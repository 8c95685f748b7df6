//! Shared-memory message types exchanged over iceoryx2.
//!
//! Every message is a `#[repr(C)]`, `Copy` struct of plain `u32`, `u64` and
//! `f64` fields (and fixed arrays of them) with explicit padding, so that a
//! Python `ctypes.Structure` with the same fields in the same order has the
//! same size, alignment and field offsets. The layouts are pinned by `const`
//! assertions below and listed at run time by [`layouts`]; the Python mirrors
//! live in `python/perimo/_msgs.py`.
//!
//! # Conventions
//!
//! - Field 0 is always `version: u32` and must equal [`MSG_VERSION`].
//! - `timestamp_ns: u64` is **CLOCK_MONOTONIC** in nanoseconds (the clock of
//!   [`monotonic_now_ns`]; in Python `time.monotonic_ns()` on Linux). It is the
//!   time the sender sampled the data, not the time it was sent.
//! - Fields named `reserved*` are explicit padding and must be zero (ctypes
//!   zero-initialises structures, so Python senders get this for free).
//! - Positions are metres in the robot base frame; quaternions are unit
//!   quaternions ordered `[x, y, z, w]` (Foxglove/ROS order); forces are
//!   newtons, torques newton-metres, stiffnesses N/m and Nm/rad.
//! - The iceoryx2 type name of every message is `perimo::<StructName>`
//!   (`#[type_name(..)]`, the same string as [`Message::TYPE_NAME`]); a Python
//!   ctypes mirror must return exactly this string from a `type_name()`
//!   static method, or iceoryx2 refuses to connect the two sides.
//!
//! Inbound messages are checked with [`Message::validate`] before use: wrong
//! version, non-finite numbers, out-of-range enumerations and counts,
//! non-zero padding, non-unit quaternions and stale or future timestamps are
//! rejected with a specific [`MsgError`].

use core::fmt::Debug;

use iceoryx2::prelude::ZeroCopySend;

mod checks;
mod coach;
mod layout;
mod robot;
#[cfg(test)]
mod tests;

pub use coach::{DemoPoseMsg, GestureMsg, MarkersMsg, RestoreMsg};
pub use layout::{FieldLayout, MessageLayout, layouts};
pub use robot::{RobotCommandMsg, RobotStateMsg, StateMsg};

/// Version of the message layouts in this module. A change of any layout
/// increments it; receivers reject messages of another version.
pub const MSG_VERSION: u32 = 1;

/// Largest accepted distance of any position from the base frame origin, in
/// metres, per coordinate. Anything beyond is a unit or frame error.
pub const POSITION_LIMIT_M: f64 = 100.0;

/// Largest accepted translational or rotational stiffness in a command, in
/// N/m or Nm/rad.
pub const STIFFNESS_LIMIT: f64 = 1.0e5;

/// Tolerated deviation of a quaternion's norm from 1.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1.0e-3;

/// How far in the future a timestamp may lie before it is rejected, in ns.
/// Sender and receiver read the same CLOCK_MONOTONIC, but a sender may stamp
/// a message after the receiver sampled `now_ns` for its current cycle.
pub const FUTURE_TOLERANCE_NS: u64 = 5_000_000;

/// Maximum number of markers in a [`MarkersMsg`].
pub const MAX_MARKERS: usize = 8;

/// Maximum number of joints in robot state and command messages.
pub use perimo_controller::MAX_JOINTS;

/// Current CLOCK_MONOTONIC time in nanoseconds: the clock of every
/// `timestamp_ns` field. Python: `time.monotonic_ns()` (Linux).
#[must_use]
pub fn monotonic_now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always
    // exists on Linux, so the call cannot fail.
    unsafe {
        libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts);
    }
    (ts.tv_sec as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(ts.tv_nsec as u64)
}

/// Why an inbound message was rejected.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MsgError {
    /// The `version` field is not [`MSG_VERSION`].
    #[error("message version {got}, expected {expected}")]
    WrongVersion {
        /// The version this build understands.
        expected: u32,
        /// The version in the message.
        got: u32,
    },
    /// A floating-point field is NaN or infinite.
    #[error("{field}[{index}] is not finite")]
    NonFinite {
        /// Name of the field.
        field: &'static str,
        /// Element index within the field (0 for a scalar).
        index: usize,
    },
    /// A floating-point field is finite but outside its accepted range.
    #[error("{field}[{index}] = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// Name of the field.
        field: &'static str,
        /// Element index within the field (0 for a scalar).
        index: usize,
        /// The offending value.
        value: f64,
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// An enumeration field holds an unknown value.
    #[error("{field} = {value} is not a known value (0..={max})")]
    InvalidEnum {
        /// Name of the field.
        field: &'static str,
        /// The offending value.
        value: u32,
        /// Largest known value.
        max: u32,
    },
    /// A count field is below its minimum or exceeds the capacity of its
    /// array.
    #[error("{field} = {value} is outside {min}..={max}")]
    CountOutOfRange {
        /// Name of the field.
        field: &'static str,
        /// The offending count.
        value: u32,
        /// Smallest accepted count.
        min: u32,
        /// Capacity of the array.
        max: u32,
    },
    /// A reserved (padding) field is not zero.
    #[error("reserved field {field} = {value}, must be 0")]
    ReservedNonZero {
        /// Name of the field.
        field: &'static str,
        /// The offending value.
        value: u64,
    },
    /// A quaternion is not of unit length.
    #[error("{field} has norm {norm}, not a unit quaternion")]
    NotUnitQuaternion {
        /// Name of the field.
        field: &'static str,
        /// Its Euclidean norm.
        norm: f64,
    },
    /// The message is older than the receiver accepts.
    #[error("stale message: age {age_ns} ns exceeds {max_age_ns} ns")]
    Stale {
        /// `now_ns - timestamp_ns`.
        age_ns: u64,
        /// Largest accepted age.
        max_age_ns: u64,
    },
    /// The message is stamped in the future.
    #[error("timestamp {ahead_ns} ns in the future (tolerance {tolerance_ns} ns)")]
    FromTheFuture {
        /// `timestamp_ns - now_ns`.
        ahead_ns: u64,
        /// [`FUTURE_TOLERANCE_NS`].
        tolerance_ns: u64,
    },
}

/// The reason of a [`MsgError`] without its data: an index for per-reason
/// rejection counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(usize)]
pub enum RejectReason {
    /// [`MsgError::WrongVersion`].
    WrongVersion = 0,
    /// [`MsgError::NonFinite`].
    NonFinite,
    /// [`MsgError::OutOfRange`].
    OutOfRange,
    /// [`MsgError::InvalidEnum`].
    InvalidEnum,
    /// [`MsgError::CountOutOfRange`].
    CountOutOfRange,
    /// [`MsgError::ReservedNonZero`].
    ReservedNonZero,
    /// [`MsgError::NotUnitQuaternion`].
    NotUnitQuaternion,
    /// [`MsgError::Stale`].
    Stale,
    /// [`MsgError::FromTheFuture`].
    FromTheFuture,
}

impl RejectReason {
    /// Number of reasons: the length of a per-reason counter array.
    pub const COUNT: usize = 9;
    /// All reasons in index order.
    pub const ALL: [RejectReason; Self::COUNT] = [
        RejectReason::WrongVersion,
        RejectReason::NonFinite,
        RejectReason::OutOfRange,
        RejectReason::InvalidEnum,
        RejectReason::CountOutOfRange,
        RejectReason::ReservedNonZero,
        RejectReason::NotUnitQuaternion,
        RejectReason::Stale,
        RejectReason::FromTheFuture,
    ];

    /// Index of this reason in a `[u64; RejectReason::COUNT]` counter array.
    #[must_use]
    pub const fn index(self) -> usize {
        self as usize
    }
}

impl MsgError {
    /// The data-free reason of this error.
    #[must_use]
    pub const fn reason(&self) -> RejectReason {
        match self {
            MsgError::WrongVersion { .. } => RejectReason::WrongVersion,
            MsgError::NonFinite { .. } => RejectReason::NonFinite,
            MsgError::OutOfRange { .. } => RejectReason::OutOfRange,
            MsgError::InvalidEnum { .. } => RejectReason::InvalidEnum,
            MsgError::CountOutOfRange { .. } => RejectReason::CountOutOfRange,
            MsgError::ReservedNonZero { .. } => RejectReason::ReservedNonZero,
            MsgError::NotUnitQuaternion { .. } => RejectReason::NotUnitQuaternion,
            MsgError::Stale { .. } => RejectReason::Stale,
            MsgError::FromTheFuture { .. } => RejectReason::FromTheFuture,
        }
    }
}

/// A message type that travels over the [`transport`](crate::transport).
pub trait Message: Copy + Debug + ZeroCopySend + Send + 'static {
    /// Service name below the transport prefix, e.g. `coach/gesture` for the
    /// service `perimo/coach/gesture`.
    const SERVICE: &'static str;
    /// The iceoryx2 type name (equal to the `#[type_name]` attribute); a
    /// Python ctypes mirror returns it from its `type_name()` static method.
    const TYPE_NAME: &'static str;
    /// Whether the service takes one publisher at most: true for the robot
    /// protocol, whose `robot/command` has one controller and whose
    /// `robot/state` has one driver. The [`transport`](crate::transport)
    /// opens such a service with `max_publishers(1)` (whatever
    /// `TransportConfig::max_publishers`), refuses one that exists with more
    /// publisher slots, and refuses a second publisher, naming the first.
    const SINGLE_PUBLISHER: bool = false;

    /// The sender's CLOCK_MONOTONIC sampling time in ns.
    fn timestamp_ns(&self) -> u64;

    /// Checks the message as received at `now_ns` (CLOCK_MONOTONIC ns),
    /// accepting it only if it is at most `max_age_ns` old and every field is
    /// in range. Never panics, whatever the field values.
    fn validate(&self, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError>;
}

// ----------------------------------------------------------------------------
// Enumerations carried as u32: the wire codes of the domain types
// ----------------------------------------------------------------------------

/// The wire codes of the domain's enumerations (`perimo_controller::Phase`,
/// `perimo_adapt::GestureKind`, `perimo_adapt::Hand`): the one place where a
/// message's `u32` becomes a domain value and back.
pub mod codes {
    use perimo_adapt::{GestureKind, Hand};
    use perimo_controller::Phase;

    /// `StateMsg::phase` of a controller that has not started (no [`Phase`]).
    pub const PHASE_IDLE: u32 = 0;
    /// Largest valid phase code.
    pub const PHASE_MAX: u32 = 6;
    /// Largest valid gesture code.
    pub const GESTURE_MAX: u32 = 4;
    /// Largest valid hand code.
    pub const HAND_MAX: u32 = 1;

    /// The code of a phase: 1 demonstrate, 2 reproduce, 3 seek-contact,
    /// 4 adapt, 5 coach, 6 hold (0 is [`PHASE_IDLE`]).
    #[must_use]
    pub const fn phase(p: Phase) -> u32 {
        match p {
            Phase::Demonstrate => 1,
            Phase::Reproduce => 2,
            Phase::SeekContact => 3,
            Phase::Adapt => 4,
            Phase::Coach => 5,
            Phase::Hold => 6,
        }
    }

    /// The phase of a code; `None` for [`PHASE_IDLE`] or an unknown code.
    #[must_use]
    pub const fn phase_of(code: u32) -> Option<Phase> {
        match code {
            1 => Some(Phase::Demonstrate),
            2 => Some(Phase::Reproduce),
            3 => Some(Phase::SeekContact),
            4 => Some(Phase::Adapt),
            5 => Some(Phase::Coach),
            6 => Some(Phase::Hold),
            _ => None,
        }
    }

    /// The code of a gesture: 0 none, 1 one-finger point, 2 two-finger
    /// pull, 3 fist push, 4 open hand.
    #[must_use]
    pub const fn gesture(k: GestureKind) -> u32 {
        match k {
            GestureKind::None => 0,
            GestureKind::OneFingerPoint => 1,
            GestureKind::TwoFingerPull => 2,
            GestureKind::FistPush => 3,
            GestureKind::OpenHand => 4,
        }
    }

    /// The gesture of a code; `None` if unknown.
    #[must_use]
    pub const fn gesture_of(code: u32) -> Option<GestureKind> {
        match code {
            0 => Some(GestureKind::None),
            1 => Some(GestureKind::OneFingerPoint),
            2 => Some(GestureKind::TwoFingerPull),
            3 => Some(GestureKind::FistPush),
            4 => Some(GestureKind::OpenHand),
            _ => None,
        }
    }

    /// The code of a hand: 0 left, 1 right.
    #[must_use]
    pub const fn hand(h: Hand) -> u32 {
        match h {
            Hand::Left => 0,
            Hand::Right => 1,
        }
    }

    /// The hand of a code; `None` if unknown.
    #[must_use]
    pub const fn hand_of(code: u32) -> Option<Hand> {
        match code {
            0 => Some(Hand::Left),
            1 => Some(Hand::Right),
            _ => None,
        }
    }
}

/// How the robot driver interprets a [`RobotCommandMsg`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum CommandMode {
    /// Track the joint positions `q`.
    JointPosition = 0,
    /// Cartesian impedance about `target_position`/`target_orientation` with
    /// `stiffness`.
    CartesianImpedance = 1,
}

impl CommandMode {
    /// Largest valid raw value.
    pub const MAX: u32 = 1;

    /// The mode for a raw value, `None` if unknown.
    #[must_use]
    pub const fn from_u32(v: u32) -> Option<Self> {
        match v {
            0 => Some(CommandMode::JointPosition),
            1 => Some(CommandMode::CartesianImpedance),
            _ => None,
        }
    }
}
