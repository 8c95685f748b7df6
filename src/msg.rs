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
use core::mem::{align_of, offset_of, size_of};

use iceoryx2::prelude::ZeroCopySend;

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
pub const MAX_JOINTS: usize = 7;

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

    /// The sender's CLOCK_MONOTONIC sampling time in ns.
    fn timestamp_ns(&self) -> u64;

    /// Checks the message as received at `now_ns` (CLOCK_MONOTONIC ns),
    /// accepting it only if it is at most `max_age_ns` old and every field is
    /// in range. Never panics, whatever the field values.
    fn validate(&self, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError>;
}

// ----------------------------------------------------------------------------
// Enumerations carried as u32
// ----------------------------------------------------------------------------

/// Gesture recognised by the coach's camera (`GestureMsg::gesture`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum GestureKind {
    /// No gesture: the hands are tracked but do not coach.
    None = 0,
    /// One finger pointing: move the goal (centre of the motion) to `target`.
    OneFingerPoint = 1,
    /// Two fingers: pull the trajectory towards the hand (paper eqs. (28)-(31)).
    TwoFingerPull = 2,
    /// Fist: push the trajectory away from the hand.
    FistPush = 3,
    /// Open hand: slow the motion down.
    OpenHand = 4,
}

impl GestureKind {
    /// Largest valid raw value.
    pub const MAX: u32 = 4;

    /// The gesture for a raw value, `None` if unknown.
    #[must_use]
    pub const fn from_u32(v: u32) -> Option<Self> {
        match v {
            0 => Some(GestureKind::None),
            1 => Some(GestureKind::OneFingerPoint),
            2 => Some(GestureKind::TwoFingerPull),
            3 => Some(GestureKind::FistPush),
            4 => Some(GestureKind::OpenHand),
            _ => None,
        }
    }
}

/// Which hand makes the gesture (`GestureMsg::hand`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum Hand {
    /// The coach's left hand.
    Left = 0,
    /// The coach's right hand.
    Right = 1,
}

impl Hand {
    /// Largest valid raw value.
    pub const MAX: u32 = 1;

    /// The hand for a raw value, `None` if unknown.
    #[must_use]
    pub const fn from_u32(v: u32) -> Option<Self> {
        match v {
            0 => Some(Hand::Left),
            1 => Some(Hand::Right),
            _ => None,
        }
    }
}

/// Phase of the controller's state machine (`StateMsg::phase`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum ControllerPhase {
    /// Not started or stopped.
    Idle = 0,
    /// Recording a demonstration.
    Demonstrate = 1,
    /// Replaying the learned skill in free space.
    Reproduce = 2,
    /// Approaching the surface at limited speed until contact.
    SeekContact = 3,
    /// In contact, adapting to the surface by force feedback.
    Adapt = 4,
    /// Being coached by a person.
    Coach = 5,
    /// Safe stop: holds the last safe command until reset.
    Hold = 6,
}

impl ControllerPhase {
    /// Largest valid raw value.
    pub const MAX: u32 = 6;

    /// The phase for a raw value, `None` if unknown.
    #[must_use]
    pub const fn from_u32(v: u32) -> Option<Self> {
        match v {
            0 => Some(ControllerPhase::Idle),
            1 => Some(ControllerPhase::Demonstrate),
            2 => Some(ControllerPhase::Reproduce),
            3 => Some(ControllerPhase::SeekContact),
            4 => Some(ControllerPhase::Adapt),
            5 => Some(ControllerPhase::Coach),
            6 => Some(ControllerPhase::Hold),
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

// ----------------------------------------------------------------------------
// Validation helpers
// ----------------------------------------------------------------------------

fn check_version(got: u32) -> Result<(), MsgError> {
    if got == MSG_VERSION {
        Ok(())
    } else {
        Err(MsgError::WrongVersion {
            expected: MSG_VERSION,
            got,
        })
    }
}

fn check_time(timestamp_ns: u64, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError> {
    if timestamp_ns > now_ns {
        let ahead_ns = timestamp_ns - now_ns;
        if ahead_ns > FUTURE_TOLERANCE_NS {
            return Err(MsgError::FromTheFuture {
                ahead_ns,
                tolerance_ns: FUTURE_TOLERANCE_NS,
            });
        }
        return Ok(());
    }
    let age_ns = now_ns - timestamp_ns;
    if age_ns > max_age_ns {
        return Err(MsgError::Stale { age_ns, max_age_ns });
    }
    Ok(())
}

fn check_reserved(field: &'static str, value: u64) -> Result<(), MsgError> {
    if value == 0 {
        Ok(())
    } else {
        Err(MsgError::ReservedNonZero { field, value })
    }
}

fn check_enum(field: &'static str, value: u32, max: u32) -> Result<(), MsgError> {
    if value <= max {
        Ok(())
    } else {
        Err(MsgError::InvalidEnum { field, value, max })
    }
}

fn check_count(field: &'static str, value: u32, min: usize, max: usize) -> Result<usize, MsgError> {
    let n = value as usize;
    if (min..=max).contains(&n) {
        Ok(n)
    } else {
        Err(MsgError::CountOutOfRange {
            field,
            value,
            min: min as u32,
            max: max as u32,
        })
    }
}

fn check_finite(field: &'static str, values: &[f64]) -> Result<(), MsgError> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(MsgError::NonFinite { field, index }),
    }
}

fn check_range(field: &'static str, values: &[f64], min: f64, max: f64) -> Result<(), MsgError> {
    check_finite(field, values)?;
    match values.iter().position(|v| *v < min || *v > max) {
        None => Ok(()),
        Some(index) => Err(MsgError::OutOfRange {
            field,
            index,
            value: values[index],
            min,
            max,
        }),
    }
}

fn check_position(field: &'static str, p: &[f64; 3]) -> Result<(), MsgError> {
    check_range(field, p, -POSITION_LIMIT_M, POSITION_LIMIT_M)
}

fn check_quaternion(field: &'static str, q: &[f64; 4]) -> Result<(), MsgError> {
    check_finite(field, q)?;
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    if (norm - 1.0).abs() <= QUATERNION_NORM_TOLERANCE {
        Ok(())
    } else {
        Err(MsgError::NotUnitQuaternion { field, norm })
    }
}

// ----------------------------------------------------------------------------
// GestureMsg
// ----------------------------------------------------------------------------

/// Hand tracking and gesture of the coach (service `perimo/coach/gesture`),
/// sent by the camera process. 144 bytes, alignment 8.
///
/// The gesturing hand is stated explicitly in `hand` (not derived from the
/// positions), because the recogniser knows which hand made the gesture: the
/// pull and push fields are that hand's, whatever the other hand's positions.
/// With gesture 0 (none) both hands are fields and the one nearer the tool
/// is active, as in the paper (§5.3).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("perimo::GestureMsg")]
#[repr(C)]
pub struct GestureMsg {
    /// Offset 0: [`MSG_VERSION`].
    pub version: u32,
    /// Offset 4: the gesture, a [`GestureKind`] (0 none, 1 one-finger point,
    /// 2 two-finger pull, 3 fist push, 4 open hand).
    pub gesture: u32,
    /// Offset 8: CLOCK_MONOTONIC sampling time, ns.
    pub timestamp_ns: u64,
    /// Offset 16: the gesturing hand, a [`Hand`] (0 left, 1 right).
    pub hand: u32,
    /// Offset 20: padding, must be 0.
    pub reserved0: u32,
    /// Offset 24: left wrist position, m, base frame.
    pub left_wrist: [f64; 3],
    /// Offset 48: left elbow position, m, base frame.
    pub left_elbow: [f64; 3],
    /// Offset 72: right wrist position, m, base frame.
    pub right_wrist: [f64; 3],
    /// Offset 96: right elbow position, m, base frame.
    pub right_elbow: [f64; 3],
    /// Offset 120: the pointed target (for one-finger pointing), m, base
    /// frame; zeros when there is none.
    pub target: [f64; 3],
}

impl Default for GestureMsg {
    fn default() -> Self {
        Self {
            version: MSG_VERSION,
            gesture: GestureKind::None as u32,
            timestamp_ns: 0,
            hand: Hand::Left as u32,
            reserved0: 0,
            left_wrist: [0.0; 3],
            left_elbow: [0.0; 3],
            right_wrist: [0.0; 3],
            right_elbow: [0.0; 3],
            target: [0.0; 3],
        }
    }
}

impl GestureMsg {
    /// The gesture as an enum; `None` if the raw value is unknown.
    #[must_use]
    pub fn gesture_kind(&self) -> Option<GestureKind> {
        GestureKind::from_u32(self.gesture)
    }

    /// The gesturing hand as an enum; `None` if the raw value is unknown.
    #[must_use]
    pub fn gesturing_hand(&self) -> Option<Hand> {
        Hand::from_u32(self.hand)
    }
}

impl Message for GestureMsg {
    const SERVICE: &'static str = "coach/gesture";
    const TYPE_NAME: &'static str = "perimo::GestureMsg";

    fn timestamp_ns(&self) -> u64 {
        self.timestamp_ns
    }

    fn validate(&self, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError> {
        check_version(self.version)?;
        check_time(self.timestamp_ns, now_ns, max_age_ns)?;
        check_enum("gesture", self.gesture, GestureKind::MAX)?;
        check_enum("hand", self.hand, Hand::MAX)?;
        check_reserved("reserved0", self.reserved0.into())?;
        check_position("left_wrist", &self.left_wrist)?;
        check_position("left_elbow", &self.left_elbow)?;
        check_position("right_wrist", &self.right_wrist)?;
        check_position("right_elbow", &self.right_elbow)?;
        check_position("target", &self.target)?;
        Ok(())
    }
}

// ----------------------------------------------------------------------------
// MarkersMsg
// ----------------------------------------------------------------------------

/// Positions of the coach's markers (service `perimo/coach/markers`), the
/// marker field of paper eq. (27). 208 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("perimo::MarkersMsg")]
#[repr(C)]
pub struct MarkersMsg {
    /// Offset 0: [`MSG_VERSION`].
    pub version: u32,
    /// Offset 4: number of valid entries at the start of `positions`,
    /// 0..=[`MAX_MARKERS`]. The entries beyond are ignored (not validated).
    pub count: u32,
    /// Offset 8: CLOCK_MONOTONIC sampling time, ns.
    pub timestamp_ns: u64,
    /// Offset 16: marker positions, m, base frame.
    pub positions: [[f64; 3]; MAX_MARKERS],
}

impl Default for MarkersMsg {
    fn default() -> Self {
        Self {
            version: MSG_VERSION,
            count: 0,
            timestamp_ns: 0,
            positions: [[0.0; 3]; MAX_MARKERS],
        }
    }
}

impl MarkersMsg {
    /// The valid marker positions (`count` clamped to the capacity).
    #[must_use]
    pub fn markers(&self) -> &[[f64; 3]] {
        &self.positions[..(self.count as usize).min(MAX_MARKERS)]
    }
}

impl Message for MarkersMsg {
    const SERVICE: &'static str = "coach/markers";
    const TYPE_NAME: &'static str = "perimo::MarkersMsg";

    fn timestamp_ns(&self) -> u64 {
        self.timestamp_ns
    }

    fn validate(&self, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError> {
        check_version(self.version)?;
        check_time(self.timestamp_ns, now_ns, max_age_ns)?;
        let n = check_count("count", self.count, 0, MAX_MARKERS)?;
        for p in &self.positions[..n] {
            check_position("positions", p)?;
        }
        Ok(())
    }
}

// ----------------------------------------------------------------------------
// DemoPoseMsg
// ----------------------------------------------------------------------------

/// Tool pose of a human demonstration from motion capture (service
/// `perimo/demo/pose`). 80 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("perimo::DemoPoseMsg")]
#[repr(C)]
pub struct DemoPoseMsg {
    /// Offset 0: [`MSG_VERSION`].
    pub version: u32,
    /// Offset 4: padding, must be 0.
    pub reserved0: u32,
    /// Offset 8: CLOCK_MONOTONIC sampling time, ns.
    pub timestamp_ns: u64,
    /// Offset 16: sender's sequence number, +1 per message.
    pub sequence: u64,
    /// Offset 24: tool position, m, base frame.
    pub position: [f64; 3],
    /// Offset 48: tool orientation, unit quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
}

impl Default for DemoPoseMsg {
    fn default() -> Self {
        Self {
            version: MSG_VERSION,
            reserved0: 0,
            timestamp_ns: 0,
            sequence: 0,
            position: [0.0; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
        }
    }
}

impl Message for DemoPoseMsg {
    const SERVICE: &'static str = "demo/pose";
    const TYPE_NAME: &'static str = "perimo::DemoPoseMsg";

    fn timestamp_ns(&self) -> u64 {
        self.timestamp_ns
    }

    fn validate(&self, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError> {
        check_version(self.version)?;
        check_time(self.timestamp_ns, now_ns, max_age_ns)?;
        check_reserved("reserved0", self.reserved0.into())?;
        check_position("position", &self.position)?;
        check_quaternion("orientation", &self.orientation)?;
        Ok(())
    }
}

// ----------------------------------------------------------------------------
// StateMsg
// ----------------------------------------------------------------------------

/// The controller's published state (service `perimo/state`), once per
/// control cycle. 144 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("perimo::StateMsg")]
#[repr(C)]
pub struct StateMsg {
    /// Offset 0: [`MSG_VERSION`].
    pub version: u32,
    /// Offset 4: controller phase, a [`ControllerPhase`].
    pub phase: u32,
    /// Offset 8: CLOCK_MONOTONIC time of the control cycle, ns.
    pub timestamp_ns: u64,
    /// Offset 16: controller time since start, s.
    pub time_s: f64,
    /// Offset 24: oscillator phase φ, rad (paper eq. (6)).
    pub phi: f64,
    /// Offset 32: oscillator frequency Ω, rad/s (paper eq. (7)).
    pub omega: f64,
    /// Offset 40: measured tool position, m, base frame.
    pub tool_position: [f64; 3],
    /// Offset 64: desired tool position, m, base frame.
    pub desired_position: [f64; 3],
    /// Offset 88: measured force on the tool, N, base frame.
    pub force: [f64; 3],
    /// Offset 112: desired contact force (magnitude along the surface
    /// normal), N.
    pub desired_force: f64,
    /// Offset 120: number of completed periods of the motion.
    pub period_index: u64,
    /// Offset 128: control cycles that missed their deadline since start.
    pub deadline_misses: u64,
    /// Offset 136: log records dropped because the log queue was full.
    pub dropped_log_records: u64,
}

impl Default for StateMsg {
    fn default() -> Self {
        Self {
            version: MSG_VERSION,
            phase: ControllerPhase::Idle as u32,
            timestamp_ns: 0,
            time_s: 0.0,
            phi: 0.0,
            omega: 0.0,
            tool_position: [0.0; 3],
            desired_position: [0.0; 3],
            force: [0.0; 3],
            desired_force: 0.0,
            period_index: 0,
            deadline_misses: 0,
            dropped_log_records: 0,
        }
    }
}

impl Message for StateMsg {
    const SERVICE: &'static str = "state";
    const TYPE_NAME: &'static str = "perimo::StateMsg";

    fn timestamp_ns(&self) -> u64 {
        self.timestamp_ns
    }

    fn validate(&self, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError> {
        check_version(self.version)?;
        check_time(self.timestamp_ns, now_ns, max_age_ns)?;
        check_enum("phase", self.phase, ControllerPhase::MAX)?;
        check_finite("time_s", &[self.time_s])?;
        check_finite("phi", &[self.phi])?;
        check_finite("omega", &[self.omega])?;
        check_position("tool_position", &self.tool_position)?;
        check_position("desired_position", &self.desired_position)?;
        check_finite("force", &self.force)?;
        check_finite("desired_force", &[self.desired_force])?;
        Ok(())
    }
}

// ----------------------------------------------------------------------------
// RobotStateMsg
// ----------------------------------------------------------------------------

/// Measured state of the robot from an external driver (service
/// `perimo/robot/state`). 240 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("perimo::RobotStateMsg")]
#[repr(C)]
pub struct RobotStateMsg {
    /// Offset 0: [`MSG_VERSION`].
    pub version: u32,
    /// Offset 4: number of joints, 1..=[`MAX_JOINTS`]; entries of `q`/`qd`
    /// beyond it are ignored (not validated).
    pub dof: u32,
    /// Offset 8: CLOCK_MONOTONIC sampling time, ns.
    pub timestamp_ns: u64,
    /// Offset 16: driver's sequence number, +1 per message.
    pub sequence: u64,
    /// Offset 24: joint positions, rad (or m for prismatic joints).
    pub q: [f64; MAX_JOINTS],
    /// Offset 80: joint velocities, rad/s (or m/s).
    pub qd: [f64; MAX_JOINTS],
    /// Offset 136: tool position, m, base frame.
    pub tool_position: [f64; 3],
    /// Offset 160: tool orientation, unit quaternion `[x, y, z, w]`.
    pub tool_orientation: [f64; 4],
    /// Offset 192: wrench the environment exerts on the tool, base frame:
    /// `[fx, fy, fz, tx, ty, tz]` in N and Nm.
    pub wrench: [f64; 6],
}

impl Default for RobotStateMsg {
    fn default() -> Self {
        Self {
            version: MSG_VERSION,
            dof: MAX_JOINTS as u32,
            timestamp_ns: 0,
            sequence: 0,
            q: [0.0; MAX_JOINTS],
            qd: [0.0; MAX_JOINTS],
            tool_position: [0.0; 3],
            tool_orientation: [0.0, 0.0, 0.0, 1.0],
            wrench: [0.0; 6],
        }
    }
}

impl Message for RobotStateMsg {
    const SERVICE: &'static str = "robot/state";
    const TYPE_NAME: &'static str = "perimo::RobotStateMsg";

    fn timestamp_ns(&self) -> u64 {
        self.timestamp_ns
    }

    fn validate(&self, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError> {
        check_version(self.version)?;
        check_time(self.timestamp_ns, now_ns, max_age_ns)?;
        let n = check_count("dof", self.dof, 1, MAX_JOINTS)?;
        check_finite("q", &self.q[..n])?;
        check_finite("qd", &self.qd[..n])?;
        check_position("tool_position", &self.tool_position)?;
        check_quaternion("tool_orientation", &self.tool_orientation)?;
        check_finite("wrench", &self.wrench)?;
        Ok(())
    }
}

// ----------------------------------------------------------------------------
// RobotCommandMsg
// ----------------------------------------------------------------------------

/// Command to an external robot driver (service `perimo/robot/command`).
/// 192 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("perimo::RobotCommandMsg")]
#[repr(C)]
pub struct RobotCommandMsg {
    /// Offset 0: [`MSG_VERSION`].
    pub version: u32,
    /// Offset 4: a [`CommandMode`] (0 joint position, 1 Cartesian impedance).
    pub mode: u32,
    /// Offset 8: CLOCK_MONOTONIC time of the control cycle, ns.
    pub timestamp_ns: u64,
    /// Offset 16: controller's sequence number, +1 per command.
    pub sequence: u64,
    /// Offset 24: number of joints, 1..=[`MAX_JOINTS`]; entries of `q` beyond
    /// it are ignored (not validated).
    pub dof: u32,
    /// Offset 28: padding, must be 0.
    pub reserved0: u32,
    /// Offset 32: joint position targets (joint position mode), rad or m.
    pub q: [f64; MAX_JOINTS],
    /// Offset 88: Cartesian target position (impedance mode), m, base frame.
    pub target_position: [f64; 3],
    /// Offset 112: Cartesian target orientation (impedance mode), unit
    /// quaternion `[x, y, z, w]`.
    pub target_orientation: [f64; 4],
    /// Offset 144: Cartesian stiffness `[kx, ky, kz, krx, kry, krz]`, N/m and
    /// Nm/rad, each in 0..=[`STIFFNESS_LIMIT`].
    pub stiffness: [f64; 6],
}

impl Default for RobotCommandMsg {
    fn default() -> Self {
        Self {
            version: MSG_VERSION,
            mode: CommandMode::JointPosition as u32,
            timestamp_ns: 0,
            sequence: 0,
            dof: MAX_JOINTS as u32,
            reserved0: 0,
            q: [0.0; MAX_JOINTS],
            target_position: [0.0; 3],
            target_orientation: [0.0, 0.0, 0.0, 1.0],
            stiffness: [0.0; 6],
        }
    }
}

impl Message for RobotCommandMsg {
    const SERVICE: &'static str = "robot/command";
    const TYPE_NAME: &'static str = "perimo::RobotCommandMsg";

    fn timestamp_ns(&self) -> u64 {
        self.timestamp_ns
    }

    fn validate(&self, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError> {
        check_version(self.version)?;
        check_time(self.timestamp_ns, now_ns, max_age_ns)?;
        check_enum("mode", self.mode, CommandMode::MAX)?;
        let n = check_count("dof", self.dof, 1, MAX_JOINTS)?;
        check_reserved("reserved0", self.reserved0.into())?;
        check_finite("q", &self.q[..n])?;
        check_position("target_position", &self.target_position)?;
        check_quaternion("target_orientation", &self.target_orientation)?;
        check_range("stiffness", &self.stiffness, 0.0, STIFFNESS_LIMIT)?;
        Ok(())
    }
}

// ----------------------------------------------------------------------------
// Layouts
// ----------------------------------------------------------------------------

/// One field of a message layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct FieldLayout {
    /// Field name (the same in the ctypes mirror).
    pub name: &'static str,
    /// Byte offset from the start of the struct.
    pub offset: usize,
    /// Size in bytes.
    pub size: usize,
}

/// Size, alignment and field offsets of a message type, for checking a
/// foreign (ctypes) mirror.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct MessageLayout {
    /// Rust struct name (the ctypes class name).
    pub name: &'static str,
    /// iceoryx2 type name.
    pub type_name: &'static str,
    /// Service name below the transport prefix.
    pub service: &'static str,
    /// `size_of` in bytes.
    pub size: usize,
    /// `align_of` in bytes.
    pub align: usize,
    /// Every field in declaration order.
    pub fields: &'static [FieldLayout],
}

macro_rules! layout {
    ($ty:ident { $($field:ident : $fty:ty),* $(,)? }) => {{
        const FIELDS: &[FieldLayout] = &[
            $(FieldLayout {
                name: stringify!($field),
                offset: offset_of!($ty, $field),
                size: size_of::<$fty>(),
            }),*
        ];
        MessageLayout {
            name: stringify!($ty),
            type_name: <$ty as Message>::TYPE_NAME,
            service: <$ty as Message>::SERVICE,
            size: size_of::<$ty>(),
            align: align_of::<$ty>(),
            fields: FIELDS,
        }
    }};
}

const LAYOUTS: [MessageLayout; 6] = [
    layout!(GestureMsg {
        version: u32,
        gesture: u32,
        timestamp_ns: u64,
        hand: u32,
        reserved0: u32,
        left_wrist: [f64; 3],
        left_elbow: [f64; 3],
        right_wrist: [f64; 3],
        right_elbow: [f64; 3],
        target: [f64; 3],
    }),
    layout!(MarkersMsg {
        version: u32,
        count: u32,
        timestamp_ns: u64,
        positions: [[f64; 3]; MAX_MARKERS],
    }),
    layout!(DemoPoseMsg {
        version: u32,
        reserved0: u32,
        timestamp_ns: u64,
        sequence: u64,
        position: [f64; 3],
        orientation: [f64; 4],
    }),
    layout!(StateMsg {
        version: u32,
        phase: u32,
        timestamp_ns: u64,
        time_s: f64,
        phi: f64,
        omega: f64,
        tool_position: [f64; 3],
        desired_position: [f64; 3],
        force: [f64; 3],
        desired_force: f64,
        period_index: u64,
        deadline_misses: u64,
        dropped_log_records: u64,
    }),
    layout!(RobotStateMsg {
        version: u32,
        dof: u32,
        timestamp_ns: u64,
        sequence: u64,
        q: [f64; MAX_JOINTS],
        qd: [f64; MAX_JOINTS],
        tool_position: [f64; 3],
        tool_orientation: [f64; 4],
        wrench: [f64; 6],
    }),
    layout!(RobotCommandMsg {
        version: u32,
        mode: u32,
        timestamp_ns: u64,
        sequence: u64,
        dof: u32,
        reserved0: u32,
        q: [f64; MAX_JOINTS],
        target_position: [f64; 3],
        target_orientation: [f64; 4],
        stiffness: [f64; 6],
    }),
];

/// The layouts of all message types, in declaration order.
#[must_use]
pub fn layouts() -> &'static [MessageLayout] {
    &LAYOUTS
}

/// Compile-time proof that a layout has no implicit padding: the fields tile
/// the struct exactly, in order.
const fn tiles_exactly(layout: &MessageLayout) -> bool {
    let mut end = 0;
    let mut i = 0;
    while i < layout.fields.len() {
        if layout.fields[i].offset != end {
            return false;
        }
        end += layout.fields[i].size;
        i += 1;
    }
    end == layout.size
}

const _: () = {
    assert!(size_of::<GestureMsg>() == 144);
    assert!(size_of::<MarkersMsg>() == 208);
    assert!(size_of::<DemoPoseMsg>() == 80);
    assert!(size_of::<StateMsg>() == 144);
    assert!(size_of::<RobotStateMsg>() == 240);
    assert!(size_of::<RobotCommandMsg>() == 192);
    assert!(offset_of!(GestureMsg, timestamp_ns) == 8);
    assert!(offset_of!(GestureMsg, left_wrist) == 24);
    assert!(offset_of!(GestureMsg, target) == 120);
    assert!(offset_of!(MarkersMsg, positions) == 16);
    assert!(offset_of!(DemoPoseMsg, orientation) == 48);
    assert!(offset_of!(StateMsg, force) == 88);
    assert!(offset_of!(StateMsg, dropped_log_records) == 136);
    assert!(offset_of!(RobotStateMsg, qd) == 80);
    assert!(offset_of!(RobotStateMsg, wrench) == 192);
    assert!(offset_of!(RobotCommandMsg, q) == 32);
    assert!(offset_of!(RobotCommandMsg, stiffness) == 144);
    let mut i = 0;
    while i < LAYOUTS.len() {
        assert!(LAYOUTS[i].align == 8);
        assert!(tiles_exactly(&LAYOUTS[i]));
        i += 1;
    }
};

#[cfg(test)]
mod tests {
    use super::*;

    const NOW: u64 = 1_000_000_000_000;
    const MAX_AGE: u64 = 100_000_000;

    #[test]
    fn type_names_match_the_derive_attribute() {
        // SAFETY: type_name() is unsafe only because a wrong implementation
        // could lie; calling it has no preconditions.
        unsafe {
            assert_eq!(GestureMsg::type_name(), GestureMsg::TYPE_NAME);
            assert_eq!(MarkersMsg::type_name(), MarkersMsg::TYPE_NAME);
            assert_eq!(DemoPoseMsg::type_name(), DemoPoseMsg::TYPE_NAME);
            assert_eq!(StateMsg::type_name(), StateMsg::TYPE_NAME);
            assert_eq!(RobotStateMsg::type_name(), RobotStateMsg::TYPE_NAME);
            assert_eq!(RobotCommandMsg::type_name(), RobotCommandMsg::TYPE_NAME);
        }
    }

    #[test]
    fn defaults_are_valid_when_fresh() {
        let mut g = GestureMsg {
            timestamp_ns: NOW,
            ..Default::default()
        };
        assert_eq!(g.validate(NOW, MAX_AGE), Ok(()));
        g.gesture = 5;
        assert_eq!(
            g.validate(NOW, MAX_AGE),
            Err(MsgError::InvalidEnum {
                field: "gesture",
                value: 5,
                max: 4
            })
        );
        let m = MarkersMsg {
            timestamp_ns: NOW,
            ..Default::default()
        };
        assert_eq!(m.validate(NOW, MAX_AGE), Ok(()));
        let d = DemoPoseMsg {
            timestamp_ns: NOW,
            ..Default::default()
        };
        assert_eq!(d.validate(NOW, MAX_AGE), Ok(()));
        let s = StateMsg {
            timestamp_ns: NOW,
            ..Default::default()
        };
        assert_eq!(s.validate(NOW, MAX_AGE), Ok(()));
        let r = RobotStateMsg {
            timestamp_ns: NOW,
            ..Default::default()
        };
        assert_eq!(r.validate(NOW, MAX_AGE), Ok(()));
        let c = RobotCommandMsg {
            timestamp_ns: NOW,
            ..Default::default()
        };
        assert_eq!(c.validate(NOW, MAX_AGE), Ok(()));
    }

    #[test]
    fn timestamps_outside_the_window_are_rejected() {
        let mut d = DemoPoseMsg {
            timestamp_ns: NOW - MAX_AGE - 1,
            ..Default::default()
        };
        assert_eq!(
            d.validate(NOW, MAX_AGE),
            Err(MsgError::Stale {
                age_ns: MAX_AGE + 1,
                max_age_ns: MAX_AGE
            })
        );
        d.timestamp_ns = NOW - MAX_AGE;
        assert_eq!(d.validate(NOW, MAX_AGE), Ok(()));
        d.timestamp_ns = NOW + FUTURE_TOLERANCE_NS;
        assert_eq!(d.validate(NOW, MAX_AGE), Ok(()));
        d.timestamp_ns = NOW + FUTURE_TOLERANCE_NS + 1;
        assert_eq!(
            d.validate(NOW, MAX_AGE),
            Err(MsgError::FromTheFuture {
                ahead_ns: FUTURE_TOLERANCE_NS + 1,
                tolerance_ns: FUTURE_TOLERANCE_NS
            })
        );
    }

    #[test]
    fn specific_errors_name_the_field() {
        let mut r = RobotStateMsg {
            timestamp_ns: NOW,
            ..Default::default()
        };
        r.wrench[4] = f64::NAN;
        assert_eq!(
            r.validate(NOW, MAX_AGE),
            Err(MsgError::NonFinite {
                field: "wrench",
                index: 4
            })
        );
        r.wrench[4] = 0.0;
        r.dof = 3;
        r.q[5] = f64::INFINITY; // beyond dof: ignored
        assert_eq!(r.validate(NOW, MAX_AGE), Ok(()));
        r.tool_orientation = [0.0, 0.0, 0.0, 2.0];
        assert!(matches!(
            r.validate(NOW, MAX_AGE),
            Err(MsgError::NotUnitQuaternion {
                field: "tool_orientation",
                ..
            })
        ));
        let mut c = RobotCommandMsg {
            timestamp_ns: NOW,
            ..Default::default()
        };
        c.stiffness[0] = -1.0;
        assert_eq!(
            c.validate(NOW, MAX_AGE),
            Err(MsgError::OutOfRange {
                field: "stiffness",
                index: 0,
                value: -1.0,
                min: 0.0,
                max: STIFFNESS_LIMIT
            })
        );
        let mut m = MarkersMsg {
            timestamp_ns: NOW,
            ..Default::default()
        };
        m.count = 9;
        assert_eq!(
            m.validate(NOW, MAX_AGE).map_err(|e| e.reason()),
            Err(RejectReason::CountOutOfRange)
        );
        let mut w = DemoPoseMsg {
            timestamp_ns: NOW,
            ..Default::default()
        };
        w.version = 2;
        assert_eq!(
            w.validate(NOW, MAX_AGE),
            Err(MsgError::WrongVersion {
                expected: 1,
                got: 2
            })
        );
    }

    #[test]
    fn reject_reason_indices_are_dense() {
        for (i, r) in RejectReason::ALL.iter().enumerate() {
            assert_eq!(r.index(), i);
        }
    }

    #[test]
    fn monotonic_clock_advances() {
        let a = monotonic_now_ns();
        let b = monotonic_now_ns();
        assert!(a > 0 && b >= a);
    }
}
