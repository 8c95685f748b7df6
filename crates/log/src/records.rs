//! The log records: small fixed-size `Copy` values the control loop pushes
//! through a queue, one kind per topic.

use perimo_adapt::{GestureKind, Hand};
use perimo_controller::{MAX_JOINTS, Phase};

/// Largest number of DMP weights in one [`WeightsRecord`] (one DOF).
pub const MAX_LOG_WEIGHTS: usize = 64;

/// Largest number of link points in one [`SceneRecord`].
pub const MAX_SCENE_LINKS: usize = 10;

/// Largest number of points of the learned path ([`PathPointRecord`]).
pub const MAX_PATH_POINTS: usize = 4096;

// ----------------------------------------------------------------------------
// Records
// ----------------------------------------------------------------------------

/// A tool pose (measured or desired).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseRecord {
    /// Log time, ns (see [`McapLoggerOptions::time_offset_ns`](crate::McapLoggerOptions::time_offset_ns)).
    pub timestamp_ns: u64,
    /// Position, m, in frame `world` (the robot base).
    pub position: [f64; 3],
    /// Orientation, unit quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
}

/// Joint positions and velocities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointStateRecord {
    /// Log time, ns.
    pub timestamp_ns: u64,
    /// Number of valid joints, at most [`MAX_JOINTS`].
    pub dof: u8,
    /// Joint positions, rad.
    pub position: [f64; MAX_JOINTS],
    /// Joint velocities, rad/s.
    pub velocity: [f64; MAX_JOINTS],
}

/// Measured and desired force on the tool.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceRecord {
    /// Log time, ns.
    pub timestamp_ns: u64,
    /// Measured force, N, base frame.
    pub measured: [f64; 3],
    /// Desired force, N, base frame.
    pub desired: [f64; 3],
}

/// Oscillator phase and frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseRecord {
    /// Log time, ns.
    pub timestamp_ns: u64,
    /// Controller phase.
    pub controller_phase: Phase,
    /// Oscillator phase φ, rad (eq. (6)).
    pub phi: f64,
    /// Oscillator frequency Ω, rad/s (eq. (7)).
    pub omega: f64,
    /// Completed periods.
    pub period_index: u64,
}

/// A transition of the controller phase, logged as `foxglove.Log`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransitionRecord {
    /// Log time, ns.
    pub timestamp_ns: u64,
    /// Phase before.
    pub from: Phase,
    /// Phase after.
    pub to: Phase,
    /// Why (a static string, so the record needs no allocation).
    pub reason: &'static str,
    /// Severity.
    pub level: LogLevel,
}

/// Severity of a `foxglove.Log` message (Foxglove's numbering).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum LogLevel {
    /// Debug.
    Debug = 1,
    /// Info.
    Info = 2,
    /// Warning.
    Warning = 3,
    /// Error.
    Error = 4,
    /// Fatal.
    Fatal = 5,
}

/// DMP weights of one degree of freedom, once per period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightsRecord {
    /// Log time, ns.
    pub timestamp_ns: u64,
    /// Period after which the weights were taken.
    pub period_index: u64,
    /// Degree of freedom the weights belong to.
    pub dof: u8,
    /// Number of valid weights, at most [`MAX_LOG_WEIGHTS`].
    pub count: u8,
    /// Weights w_i of eq. (1).
    pub weights: [f64; MAX_LOG_WEIGHTS],
}

/// The adaptation law's error and feedback.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdaptationRecord {
    /// Log time, ns.
    pub timestamp_ns: u64,
    /// Force error F_d − F along the adaptation direction, N.
    pub force_error: f64,
    /// Reference offset the adaptation has learned so far, m, base frame.
    pub offset: [f64; 3],
    /// Share of the feedback term in the commanded correction, 0..1 (§6:
    /// it shrinks as the feed-forward learns).
    pub feedback_share: f64,
}

/// A coach input (gesture, physical push, markers, or a request for the
/// original pattern).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoachRecord {
    /// Log time, ns.
    pub timestamp_ns: u64,
    /// What the coach did.
    pub source: CoachSource,
    /// Recognised gesture ([`GestureKind::None`] for a push or markers).
    pub gesture: GestureKind,
    /// Gesturing hand, if the recogniser named one.
    pub hand: Option<Hand>,
    /// Pointed target (a gesture) or the first marker, m, base frame.
    pub target: [f64; 3],
    /// Coaching force (a physical push), N, base frame.
    pub force: [f64; 3],
}

/// What a coach did, in a [`CoachRecord`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoachSource {
    /// A physical push on the arm.
    Push,
    /// A gesture.
    Gesture,
    /// Motion-capture markers (the marker field (27)).
    Markers,
    /// The coach asked for the original pattern, and the motion was
    /// switched back to it (Fig. 10).
    Restore,
    /// The coach asked for the original pattern while there was none (the
    /// skill was not running yet): nothing changed.
    RestoreRefused,
}

impl CoachSource {
    /// Every source, in the order of [`CoachSource::name`]'s list.
    pub const ALL: [CoachSource; 5] = [
        CoachSource::Push,
        CoachSource::Gesture,
        CoachSource::Markers,
        CoachSource::Restore,
        CoachSource::RestoreRefused,
    ];

    /// `push`, `gesture`, `markers`, `restore` or `restore-refused`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            CoachSource::Push => "push",
            CoachSource::Gesture => "gesture",
            CoachSource::Markers => "markers",
            CoachSource::Restore => "restore",
            CoachSource::RestoreRefused => "restore-refused",
        }
    }
}

/// Surface geometry, drawn as a thin box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceRecord {
    /// Box centre, m, base frame.
    pub center: [f64; 3],
    /// Box orientation, unit quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
    /// Box edge lengths, m.
    pub size: [f64; 3],
}

/// The arm (link origins from base to tool) and the surface, for the 3D view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneRecord {
    /// Log time, ns.
    pub timestamp_ns: u64,
    /// Number of valid link points, at most [`MAX_SCENE_LINKS`].
    pub link_count: u8,
    /// Link origins, m, base frame; the last one is the tool.
    pub links: [[f64; 3]; MAX_SCENE_LINKS],
    /// The surface, if known.
    pub surface: Option<SurfaceRecord>,
}

/// One point of the learned path (one period of the DMP's output). The
/// logger collects points `0..count`; when point `count - 1` arrives it
/// writes the whole path as a `LinePrimitive`. Point 0 starts a new path; a
/// point out of order (a record was dropped) is ignored, and that path is
/// not written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPointRecord {
    /// Log time, ns.
    pub timestamp_ns: u64,
    /// Index of this point.
    pub index: u16,
    /// Number of points in the path, at most [`MAX_PATH_POINTS`].
    pub count: u16,
    /// The point, m, base frame.
    pub point: [f64; 3],
}

/// One log record: what the control loop pushes through the queue.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LogRecord {
    /// Measured tool pose → `/tool/pose` and `/tf`.
    ToolPose(PoseRecord),
    /// Desired tool pose → `/tool/desired_pose`.
    DesiredPose(PoseRecord),
    /// Joint state → `/joint_states`.
    JointState(JointStateRecord),
    /// Force → `/force`.
    Force(ForceRecord),
    /// Phase and frequency → `/phase`.
    Phase(PhaseRecord),
    /// Phase transition → `/log`.
    Transition(TransitionRecord),
    /// DMP weights → `/dmp/weights`.
    DmpWeights(WeightsRecord),
    /// Adaptation error → `/adaptation`.
    Adaptation(AdaptationRecord),
    /// Coach input → `/coach`.
    Coach(CoachRecord),
    /// Arm and surface → `/scene`.
    Scene(SceneRecord),
    /// Learned path point → `/scene/learned_path` when complete.
    PathPoint(PathPointRecord),
}

impl LogRecord {
    /// The record's log time, ns (before the offset).
    #[must_use]
    pub fn timestamp_ns(&self) -> u64 {
        match self {
            LogRecord::ToolPose(r) | LogRecord::DesiredPose(r) => r.timestamp_ns,
            LogRecord::JointState(r) => r.timestamp_ns,
            LogRecord::Force(r) => r.timestamp_ns,
            LogRecord::Phase(r) => r.timestamp_ns,
            LogRecord::Transition(r) => r.timestamp_ns,
            LogRecord::DmpWeights(r) => r.timestamp_ns,
            LogRecord::Adaptation(r) => r.timestamp_ns,
            LogRecord::Coach(r) => r.timestamp_ns,
            LogRecord::Scene(r) => r.timestamp_ns,
            LogRecord::PathPoint(r) => r.timestamp_ns,
        }
    }
}
