//! The coach's and demonstrator's messages: gestures, markers, the return
//! to the original pattern, demonstration poses.

use super::checks::*;
use super::{MAX_MARKERS, MSG_VERSION, Message, MsgError, codes};
use iceoryx2::prelude::ZeroCopySend;
use perimo_adapt::{GestureKind, Hand};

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
            gesture: codes::gesture(GestureKind::None),
            timestamp_ns: 0,
            hand: codes::hand(Hand::Left),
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
        codes::gesture_of(self.gesture)
    }

    /// The gesturing hand as an enum; `None` if the raw value is unknown.
    #[must_use]
    pub fn gesturing_hand(&self) -> Option<Hand> {
        codes::hand_of(self.hand)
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
        check_enum("gesture", self.gesture, codes::GESTURE_MAX)?;
        check_enum("hand", self.hand, codes::HAND_MAX)?;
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
// RestoreMsg
// ----------------------------------------------------------------------------

/// The coach's request to switch the motion back to its original pattern,
/// the learned skill before coaching (service `perimo/coach/restore`; the
/// paper's Fig. 10: "switched back to the original motion pattern"). One
/// message is one request: the controller acts on it once, in the next
/// cycle; several in one cycle are one restore. Stale after
/// `transport.gesture_max_age_ms`, as a gesture. 24 bytes, alignment 8.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("perimo::RestoreMsg")]
#[repr(C)]
pub struct RestoreMsg {
    /// Offset 0: [`MSG_VERSION`].
    pub version: u32,
    /// Offset 4: padding, must be 0.
    pub reserved0: u32,
    /// Offset 8: CLOCK_MONOTONIC time of the request, ns.
    pub timestamp_ns: u64,
    /// Offset 16: the sender's number of the request (logged with it).
    pub sequence: u64,
}

impl Default for RestoreMsg {
    fn default() -> Self {
        Self {
            version: MSG_VERSION,
            reserved0: 0,
            timestamp_ns: 0,
            sequence: 0,
        }
    }
}

impl Message for RestoreMsg {
    const SERVICE: &'static str = "coach/restore";
    const TYPE_NAME: &'static str = "perimo::RestoreMsg";

    fn timestamp_ns(&self) -> u64 {
        self.timestamp_ns
    }

    fn validate(&self, now_ns: u64, max_age_ns: u64) -> Result<(), MsgError> {
        check_version(self.version)?;
        check_time(self.timestamp_ns, now_ns, max_age_ns)?;
        check_reserved("reserved0", self.reserved0.into())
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

impl From<&GestureMsg> for perimo_adapt::GestureFrame {
    /// The domain's gesture frame of a (validated) message. The recogniser
    /// names the gesturing hand; the coupling uses it (the other hand's
    /// positions may be anything, zeros for instance). An unknown gesture
    /// code reads as no gesture.
    fn from(m: &GestureMsg) -> Self {
        Self {
            left_wrist: m.left_wrist,
            left_elbow: m.left_elbow,
            right_wrist: m.right_wrist,
            right_elbow: m.right_elbow,
            kind: m.gesture_kind().unwrap_or(GestureKind::None),
            target: m.target,
            hand: m.gesturing_hand(),
        }
    }
}
