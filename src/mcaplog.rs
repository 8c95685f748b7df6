//! MCAP logging with Foxglove-compatible JSON schemas.
//!
//! The control loop builds small fixed-size [`LogRecord`]s (`Copy`, no heap
//! data) and pushes them through an [`rtqueue`](crate::rtqueue); the
//! [`McapLogger`] runs on a non-real-time thread, pops them, formats JSON and
//! writes MCAP. All formatting allocations happen on the logger thread.
//!
//! # Topics
//!
//! | topic | schema | from |
//! | --- | --- | --- |
//! | `/tool/pose` | `foxglove.PoseInFrame` | [`LogRecord::ToolPose`] |
//! | `/tool/desired_pose` | `foxglove.PoseInFrame` | [`LogRecord::DesiredPose`] |
//! | `/tf` | `foxglove.FrameTransforms` | [`LogRecord::ToolPose`] (`world` → `tool`) |
//! | `/joint_states` | `perimo.JointState` | [`LogRecord::JointState`] |
//! | `/force` | `perimo.Force` | [`LogRecord::Force`] |
//! | `/phase` | `perimo.Phase` | [`LogRecord::Phase`] |
//! | `/log` | `foxglove.Log` | [`LogRecord::Transition`], dropped-record warnings |
//! | `/dmp/weights` | `perimo.DmpWeights` | [`LogRecord::DmpWeights`] |
//! | `/adaptation` | `perimo.Adaptation` | [`LogRecord::Adaptation`] |
//! | `/coach` | `perimo.CoachInput` | [`LogRecord::Coach`] |
//! | `/scene` | `foxglove.SceneUpdate` | [`LogRecord::Scene`] (arm, surface) |
//! | `/scene/learned_path` | `foxglove.SceneUpdate` | [`LogRecord::PathPoint`]s, once a path is complete |
//!
//! Every message is JSON (`message_encoding = "json"`, schema encoding
//! `jsonschema`); timestamps inside messages are `{"sec", "nsec"}` objects as
//! Foxglove expects. The MCAP `log_time` and `publish_time` are the record's
//! `timestamp_ns` plus [`McapLoggerOptions::time_offset_ns`] (set it to
//! `UNIX time − CLOCK_MONOTONIC` at start-up if the records carry monotonic
//! time and Foxglove should show wall-clock dates).
//!
//! # Crash safety
//!
//! Messages are written in zstd-compressed chunks. A chunk is closed and the
//! file buffer flushed to the OS whenever [`McapLoggerOptions::flush_interval_ns`]
//! of log time (default 0.5 s) has passed since the chunk's first message, or
//! the chunk reaches [`McapLoggerOptions::chunk_size`] bytes. A process that
//! is killed loses at most the open chunk; the file is readable up to the
//! last closed chunk with `mcap::MessageStream` and `Options::IgnoreEndMagic`.
//! [`McapLogger::finish`] writes the summary and index.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use serde_json::{Value, json};

use crate::msg::{ControllerPhase, GestureKind, Hand, MAX_JOINTS};
use crate::rtqueue::Consumer;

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
    /// Log time, ns (see [`McapLoggerOptions::time_offset_ns`]).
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
    pub controller_phase: ControllerPhase,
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
    pub from: ControllerPhase,
    /// Phase after.
    pub to: ControllerPhase,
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

/// A coach input (gesture or physical push).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoachRecord {
    /// Log time, ns.
    pub timestamp_ns: u64,
    /// Recognised gesture.
    pub gesture: GestureKind,
    /// Gesturing hand.
    pub hand: Hand,
    /// Pointed target or hand position used for coupling, m, base frame.
    pub target: [f64; 3],
    /// Coaching force (physical push), N, base frame.
    pub force: [f64; 3],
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

// ----------------------------------------------------------------------------
// Errors and options
// ----------------------------------------------------------------------------

/// Errors of the MCAP logger.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum McapLogError {
    /// The file could not be created or written.
    #[error("cannot write MCAP file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("MCAP writer failed on {path}: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The writer's error.
        #[source]
        source: mcap::McapError,
    },
    /// A JSON payload could not be serialised.
    #[error("cannot serialise a JSON payload: {0}")]
    Json(#[from] serde_json::Error),
    /// The logger thread could not be started.
    #[error("cannot start the logger thread: {0}")]
    Spawn(#[source] std::io::Error),
    /// The logger thread panicked.
    #[error("the logger thread panicked")]
    ThreadPanicked,
}

/// Settings of an [`McapLogger`]; [`Default`] gives the production values.
#[derive(Debug, Clone, PartialEq)]
pub struct McapLoggerOptions {
    /// Close a chunk (and flush it to the OS) once this much log time has
    /// passed since its first message, ns; default 500 ms.
    pub flush_interval_ns: u64,
    /// Close a chunk once it holds this many uncompressed bytes; default
    /// 1 MiB.
    pub chunk_size: u64,
    /// Compress chunks with zstd (default) or store them uncompressed.
    pub compress: bool,
    /// Added to every record's `timestamp_ns` for MCAP `log_time`,
    /// `publish_time` and the in-message timestamps; default 0.
    pub time_offset_ns: u64,
    /// Joint names for `/joint_states`; joints beyond the list are named
    /// `joint_<i>`.
    pub joint_names: Vec<String>,
    /// Frame id of every pose and scene entity; default `world`.
    pub frame_id: String,
}

impl Default for McapLoggerOptions {
    fn default() -> Self {
        Self {
            flush_interval_ns: 500_000_000,
            chunk_size: 1 << 20,
            compress: true,
            time_offset_ns: 0,
            joint_names: Vec::new(),
            frame_id: "world".to_owned(),
        }
    }
}

// ----------------------------------------------------------------------------
// Schemas
// ----------------------------------------------------------------------------

/// JSON Schema fragments of the Foxglove message types used here, following
/// the field layouts of <https://github.com/foxglove/schemas>.
mod schema {
    use serde_json::{Value, json};

    pub fn time(description: &str) -> Value {
        json!({
            "type": "object", "title": "time", "description": description,
            "properties": {
                "sec": {"type": "integer", "minimum": 0},
                "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
            }
        })
    }

    pub fn duration(description: &str) -> Value {
        json!({
            "type": "object", "title": "duration", "description": description,
            "properties": {
                "sec": {"type": "integer"},
                "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
            }
        })
    }

    fn xyz(title: &str, description: &str) -> Value {
        json!({
            "type": "object", "title": title, "description": description,
            "properties": {
                "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}
            }
        })
    }

    pub fn vector3(description: &str) -> Value {
        xyz("foxglove.Vector3", description)
    }

    pub fn point3(description: &str) -> Value {
        xyz("foxglove.Point3", description)
    }

    pub fn quaternion(description: &str) -> Value {
        json!({
            "type": "object", "title": "foxglove.Quaternion", "description": description,
            "properties": {
                "x": {"type": "number"}, "y": {"type": "number"},
                "z": {"type": "number"}, "w": {"type": "number"}
            }
        })
    }

    pub fn pose(description: &str) -> Value {
        json!({
            "type": "object", "title": "foxglove.Pose", "description": description,
            "properties": {
                "position": vector3("Point denoting position in 3D space"),
                "orientation": quaternion("Quaternion denoting orientation in 3D space")
            }
        })
    }

    pub fn color(description: &str) -> Value {
        json!({
            "type": "object", "title": "foxglove.Color", "description": description,
            "properties": {
                "r": {"type": "number", "minimum": 0, "maximum": 1},
                "g": {"type": "number", "minimum": 0, "maximum": 1},
                "b": {"type": "number", "minimum": 0, "maximum": 1},
                "a": {"type": "number", "minimum": 0, "maximum": 1}
            }
        })
    }

    fn array(items: Value, description: &str) -> Value {
        json!({"type": "array", "items": items, "description": description})
    }

    pub fn pose_in_frame() -> Value {
        json!({
            "title": "foxglove.PoseInFrame",
            "description": "A timestamped pose for an object or reference frame in 3D space",
            "type": "object",
            "properties": {
                "timestamp": time("Timestamp of pose"),
                "frame_id": {"type": "string", "description": "Frame of reference for pose position and orientation"},
                "pose": pose("Pose in 3D space")
            }
        })
    }

    pub fn frame_transforms() -> Value {
        json!({
            "title": "foxglove.FrameTransforms",
            "description": "An array of FrameTransform messages",
            "type": "object",
            "properties": {
                "transforms": array(json!({
                    "title": "foxglove.FrameTransform",
                    "type": "object",
                    "properties": {
                        "timestamp": time("Timestamp of transform"),
                        "parent_frame_id": {"type": "string", "description": "Name of the parent frame"},
                        "child_frame_id": {"type": "string", "description": "Name of the child frame"},
                        "translation": vector3("Translation component of the transform"),
                        "rotation": quaternion("Rotation component of the transform")
                    }
                }), "Array of transforms")
            }
        })
    }

    pub fn log() -> Value {
        json!({
            "title": "foxglove.Log",
            "description": "A log message",
            "type": "object",
            "properties": {
                "timestamp": time("Timestamp of log message"),
                "level": {
                    "title": "foxglove.LogLevel", "description": "Log level",
                    "oneOf": [
                        {"title": "UNKNOWN", "const": 0},
                        {"title": "DEBUG", "const": 1},
                        {"title": "INFO", "const": 2},
                        {"title": "WARNING", "const": 3},
                        {"title": "ERROR", "const": 4},
                        {"title": "FATAL", "const": 5}
                    ]
                },
                "message": {"type": "string", "description": "Log message"},
                "name": {"type": "string", "description": "Process or node name"},
                "file": {"type": "string", "description": "Filename"},
                "line": {"type": "integer", "minimum": 0, "description": "Line number in the file"}
            }
        })
    }

    fn primitive_with_size(title: &str) -> Value {
        json!({
            "title": title, "type": "object",
            "properties": {
                "pose": pose("Position of the center and orientation"),
                "size": vector3("Size along each axis"),
                "color": color("Color")
            }
        })
    }

    fn line_primitive() -> Value {
        json!({
            "title": "foxglove.LinePrimitive", "type": "object",
            "properties": {
                "type": {
                    "title": "foxglove.LineType", "description": "Drawing primitive to use for lines",
                    "oneOf": [
                        {"title": "LINE_STRIP", "const": 0},
                        {"title": "LINE_LOOP", "const": 1},
                        {"title": "LINE_LIST", "const": 2}
                    ]
                },
                "pose": pose("Origin of lines relative to reference frame"),
                "thickness": {"type": "number", "minimum": 0, "description": "Line thickness"},
                "scale_invariant": {"type": "boolean", "description": "Thickness in pixels instead of metres"},
                "points": array(point3("Point"), "Points along the line"),
                "color": color("Solid color to use for the whole line"),
                "colors": array(color("Color"), "Per-point colors"),
                "indices": array(json!({"type": "integer", "minimum": 0}), "Indices into points")
            }
        })
    }

    pub fn scene_update() -> Value {
        let any_array = |d: &str| array(json!({"type": "object"}), d);
        json!({
            "title": "foxglove.SceneUpdate",
            "description": "An update to the entities displayed in a 3D scene",
            "type": "object",
            "properties": {
                "deletions": array(json!({
                    "title": "foxglove.SceneEntityDeletion", "type": "object",
                    "properties": {
                        "timestamp": time("Timestamp of the deletion"),
                        "type": {
                            "title": "foxglove.SceneEntityDeletionType",
                            "oneOf": [{"title": "MATCHING_ID", "const": 0}, {"title": "ALL", "const": 1}]
                        },
                        "id": {"type": "string", "description": "Identifier of the entity to delete"}
                    }
                }), "Scene entities to delete"),
                "entities": array(json!({
                    "title": "foxglove.SceneEntity", "type": "object",
                    "properties": {
                        "timestamp": time("Timestamp of the entity"),
                        "frame_id": {"type": "string", "description": "Frame of reference"},
                        "id": {"type": "string", "description": "Identifier for the entity"},
                        "lifetime": duration("Length of time (relative to timestamp) after which the entity should be deleted; zero means forever"),
                        "frame_locked": {"type": "boolean", "description": "Whether the entity moves with its frame"},
                        "metadata": array(json!({
                            "title": "foxglove.KeyValuePair", "type": "object",
                            "properties": {"key": {"type": "string"}, "value": {"type": "string"}}
                        }), "Additional user-provided metadata"),
                        "arrows": any_array("Arrow primitives"),
                        "cubes": array(primitive_with_size("foxglove.CubePrimitive"), "Cube primitives"),
                        "spheres": array(primitive_with_size("foxglove.SpherePrimitive"), "Sphere primitives"),
                        "cylinders": any_array("Cylinder primitives"),
                        "lines": array(line_primitive(), "Line primitives"),
                        "triangles": any_array("Triangle list primitives"),
                        "texts": any_array("Text primitives"),
                        "models": any_array("Model primitives")
                    }
                }), "Scene entities to add or replace")
            }
        })
    }

    fn object(title: &str, description: &str, properties: Value) -> Value {
        json!({"title": title, "description": description, "type": "object", "properties": properties})
    }

    fn numbers(description: &str) -> Value {
        array(json!({"type": "number"}), description)
    }

    pub fn joint_state() -> Value {
        object(
            "perimo.JointState",
            "Joint positions and velocities",
            json!({
                "timestamp": time("Timestamp"),
                "name": array(json!({"type": "string"}), "Joint names"),
                "position": numbers("Joint positions, rad"),
                "velocity": numbers("Joint velocities, rad/s")
            }),
        )
    }

    pub fn force() -> Value {
        object(
            "perimo.Force",
            "Measured and desired force on the tool, N, base frame",
            json!({
                "timestamp": time("Timestamp"),
                "measured": numbers("Measured force [x, y, z], N"),
                "desired": numbers("Desired force [x, y, z], N")
            }),
        )
    }

    pub fn phase() -> Value {
        object(
            "perimo.Phase",
            "Controller phase, oscillator phase and frequency",
            json!({
                "timestamp": time("Timestamp"),
                "controller_phase": {"type": "string", "description": "Controller state-machine phase"},
                "phi": {"type": "number", "description": "Oscillator phase, rad (eq. 6)"},
                "omega": {"type": "number", "description": "Oscillator frequency, rad/s (eq. 7)"},
                "period_index": {"type": "integer", "description": "Completed periods"}
            }),
        )
    }

    pub fn dmp_weights() -> Value {
        object(
            "perimo.DmpWeights",
            "DMP weights of one degree of freedom after a period",
            json!({
                "timestamp": time("Timestamp"),
                "period_index": {"type": "integer"},
                "dof": {"type": "integer"},
                "weights": numbers("Weights w_i (eq. 1)")
            }),
        )
    }

    pub fn adaptation() -> Value {
        object(
            "perimo.Adaptation",
            "Adaptation error and learned offset",
            json!({
                "timestamp": time("Timestamp"),
                "force_error": {"type": "number", "description": "F_d - F, N"},
                "offset": numbers("Learned reference offset [x, y, z], m"),
                "feedback_share": {"type": "number", "description": "Share of feedback in the correction"}
            }),
        )
    }

    pub fn coach_input() -> Value {
        object(
            "perimo.CoachInput",
            "A coach input: gesture or push",
            json!({
                "timestamp": time("Timestamp"),
                "gesture": {"type": "string"},
                "hand": {"type": "string"},
                "target": numbers("Target [x, y, z], m"),
                "force": numbers("Coaching force [x, y, z], N")
            }),
        )
    }
}

// ----------------------------------------------------------------------------
// Logger
// ----------------------------------------------------------------------------

/// A channel of the log; the index into the logger's channel table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
enum Topic {
    ToolPose = 0,
    DesiredPose,
    Tf,
    JointStates,
    Force,
    Phase,
    Log,
    DmpWeights,
    Adaptation,
    Coach,
    Scene,
    LearnedPath,
}

const TOPIC_COUNT: usize = 12;

/// `(topic, schema name)` of every channel the logger registers.
pub const TOPICS: [(&str, &str); TOPIC_COUNT] = [
    ("/tool/pose", "foxglove.PoseInFrame"),
    ("/tool/desired_pose", "foxglove.PoseInFrame"),
    ("/tf", "foxglove.FrameTransforms"),
    ("/joint_states", "perimo.JointState"),
    ("/force", "perimo.Force"),
    ("/phase", "perimo.Phase"),
    ("/log", "foxglove.Log"),
    ("/dmp/weights", "perimo.DmpWeights"),
    ("/adaptation", "perimo.Adaptation"),
    ("/coach", "perimo.CoachInput"),
    ("/scene", "foxglove.SceneUpdate"),
    ("/scene/learned_path", "foxglove.SceneUpdate"),
];

fn schema_for(name: &str) -> Value {
    match name {
        "foxglove.PoseInFrame" => schema::pose_in_frame(),
        "foxglove.FrameTransforms" => schema::frame_transforms(),
        "foxglove.Log" => schema::log(),
        "foxglove.SceneUpdate" => schema::scene_update(),
        "perimo.JointState" => schema::joint_state(),
        "perimo.Force" => schema::force(),
        "perimo.Phase" => schema::phase(),
        "perimo.DmpWeights" => schema::dmp_weights(),
        "perimo.Adaptation" => schema::adaptation(),
        _ => schema::coach_input(),
    }
}

/// What a finished log holds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct McapLogStats {
    /// MCAP messages written (a record may produce two, or none).
    pub messages: u64,
    /// Records consumed.
    pub records: u64,
    /// Chunks closed by the flush policy, [`McapLogger::flush`] or
    /// [`McapLogger::finish`] (chunks the size limit closed are not counted).
    pub chunks: u64,
    /// Records the real-time side dropped because the queue was full, as far
    /// as the logger has seen.
    pub dropped_records: u64,
}

/// Writes [`LogRecord`]s to an MCAP file; runs on a non-real-time thread.
pub struct McapLogger {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    path: PathBuf,
    options: McapLoggerOptions,
    channel_ids: [u16; TOPIC_COUNT],
    sequences: [u32; TOPIC_COUNT],
    chunk_start_ns: Option<u64>,
    path_points: Vec<[f64; 3]>,
    joint_names: Vec<String>,
    buf: Vec<u8>,
    stats: McapLogStats,
}

impl core::fmt::Debug for McapLogger {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("McapLogger")
            .field("path", &self.path)
            .field("stats", &self.stats)
            .finish()
    }
}

fn stamp(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn vec3(p: &[f64; 3]) -> Value {
    json!({"x": p[0], "y": p[1], "z": p[2]})
}

fn quat(q: &[f64; 4]) -> Value {
    json!({"x": q[0], "y": q[1], "z": q[2], "w": q[3]})
}

fn pose(p: &[f64; 3], q: &[f64; 4]) -> Value {
    json!({"position": vec3(p), "orientation": quat(q)})
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

fn entity(ts: Value, frame_id: &str, id: &str) -> serde_json::Map<String, Value> {
    let mut e = serde_json::Map::new();
    e.insert("timestamp".into(), ts);
    e.insert("frame_id".into(), frame_id.into());
    e.insert("id".into(), id.into());
    e.insert("lifetime".into(), json!({"sec": 0, "nsec": 0}));
    e.insert("frame_locked".into(), false.into());
    for k in [
        "metadata",
        "arrows",
        "cubes",
        "spheres",
        "cylinders",
        "lines",
        "triangles",
        "texts",
        "models",
    ] {
        e.insert(k.into(), json!([]));
    }
    e
}

fn line_strip(points: &[[f64; 3]], thickness: f64, color: Value) -> Value {
    json!({
        "type": 0,
        "pose": pose(&[0.0; 3], &IDENTITY),
        "thickness": thickness,
        "scale_invariant": false,
        "points": points.iter().map(vec3).collect::<Vec<_>>(),
        "color": color,
        "colors": [],
        "indices": []
    })
}

/// Name of a controller phase for logs.
#[must_use]
pub fn phase_name(p: ControllerPhase) -> &'static str {
    match p {
        ControllerPhase::Idle => "idle",
        ControllerPhase::Demonstrate => "demonstrate",
        ControllerPhase::Reproduce => "reproduce",
        ControllerPhase::SeekContact => "seek_contact",
        ControllerPhase::Adapt => "adapt",
        ControllerPhase::Coach => "coach",
        ControllerPhase::Hold => "hold",
    }
}

fn gesture_name(g: GestureKind) -> &'static str {
    match g {
        GestureKind::None => "none",
        GestureKind::OneFingerPoint => "one_finger_point",
        GestureKind::TwoFingerPull => "two_finger_pull",
        GestureKind::FistPush => "fist_push",
        GestureKind::OpenHand => "open_hand",
    }
}

impl McapLogger {
    /// Creates `path` with the default [`McapLoggerOptions`] and registers
    /// every schema and channel.
    pub fn create(path: impl AsRef<Path>) -> Result<McapLogger, McapLogError> {
        Self::create_with_options(path, McapLoggerOptions::default())
    }

    /// Creates `path` with `options` and registers every schema and channel.
    pub fn create_with_options(
        path: impl AsRef<Path>,
        options: McapLoggerOptions,
    ) -> Result<McapLogger, McapLogError> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|source| McapLogError::Io {
            path: path.clone(),
            source,
        })?;
        let mcap_err = |source| McapLogError::Mcap {
            path: path.clone(),
            source,
        };
        let mut writer = mcap::WriteOptions::new()
            .profile("")
            .library(concat!("perimo ", env!("CARGO_PKG_VERSION")))
            .compression(options.compress.then_some(mcap::Compression::Zstd))
            .chunk_size(Some(options.chunk_size.max(1024)))
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;
        let mut schema_ids: BTreeMap<&str, u16> = BTreeMap::new();
        let mut channel_ids = [0u16; TOPIC_COUNT];
        for (i, (topic, schema_name)) in TOPICS.iter().enumerate() {
            let schema_id = match schema_ids.get(schema_name) {
                Some(id) => *id,
                None => {
                    let data = serde_json::to_vec(&schema_for(schema_name))?;
                    let id = writer
                        .add_schema(schema_name, "jsonschema", &data)
                        .map_err(mcap_err)?;
                    schema_ids.insert(schema_name, id);
                    id
                }
            };
            channel_ids[i] = writer
                .add_channel(schema_id, topic, "json", &BTreeMap::new())
                .map_err(mcap_err)?;
        }
        let joint_names = (0..MAX_JOINTS)
            .map(|i| {
                options
                    .joint_names
                    .get(i)
                    .cloned()
                    .unwrap_or_else(|| format!("joint_{i}"))
            })
            .collect();
        Ok(McapLogger {
            writer: Some(writer),
            path,
            options,
            channel_ids,
            sequences: [0; TOPIC_COUNT],
            chunk_start_ns: None,
            path_points: Vec::with_capacity(256),
            joint_names,
            buf: Vec::with_capacity(4096),
            stats: McapLogStats::default(),
        })
    }

    /// The file being written.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What has been written so far.
    #[must_use]
    pub fn stats(&self) -> McapLogStats {
        self.stats
    }

    fn mcap_err(&self, source: mcap::McapError) -> McapLogError {
        McapLogError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    fn emit(&mut self, topic: Topic, log_time: u64, value: &Value) -> Result<(), McapLogError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, value)?;
        let i = topic as usize;
        let header = mcap::records::MessageHeader {
            channel_id: self.channel_ids[i],
            sequence: self.sequences[i],
            log_time,
            publish_time: log_time,
        };
        self.sequences[i] = self.sequences[i].wrapping_add(1);
        let Some(writer) = self.writer.as_mut() else {
            return Ok(());
        };
        let result = writer.write_to_known_channel(&header, &self.buf);
        result.map_err(|e| self.mcap_err(e))?;
        self.stats.messages += 1;
        self.chunk_start_ns.get_or_insert(log_time);
        Ok(())
    }

    /// Formats and writes one record, closing the chunk when the flush
    /// interval has passed.
    pub fn write(&mut self, record: &LogRecord) -> Result<(), McapLogError> {
        let t = record
            .timestamp_ns()
            .saturating_add(self.options.time_offset_ns);
        self.stats.records += 1;
        let ts = stamp(t);
        let frame = self.options.frame_id.clone();
        match record {
            LogRecord::ToolPose(r) => {
                let v = json!({"timestamp": ts, "frame_id": frame, "pose": pose(&r.position, &r.orientation)});
                self.emit(Topic::ToolPose, t, &v)?;
                let tf = json!({"transforms": [{
                    "timestamp": stamp(t), "parent_frame_id": frame, "child_frame_id": "tool",
                    "translation": vec3(&r.position), "rotation": quat(&r.orientation)
                }]});
                self.emit(Topic::Tf, t, &tf)?;
            }
            LogRecord::DesiredPose(r) => {
                let v = json!({"timestamp": ts, "frame_id": frame, "pose": pose(&r.position, &r.orientation)});
                self.emit(Topic::DesiredPose, t, &v)?;
            }
            LogRecord::JointState(r) => {
                let n = usize::from(r.dof).min(MAX_JOINTS);
                let v = json!({
                    "timestamp": ts,
                    "name": &self.joint_names[..n],
                    "position": &r.position[..n],
                    "velocity": &r.velocity[..n],
                });
                self.emit(Topic::JointStates, t, &v)?;
            }
            LogRecord::Force(r) => {
                let v = json!({"timestamp": ts, "measured": r.measured, "desired": r.desired});
                self.emit(Topic::Force, t, &v)?;
            }
            LogRecord::Phase(r) => {
                let v = json!({
                    "timestamp": ts, "controller_phase": phase_name(r.controller_phase),
                    "phi": r.phi, "omega": r.omega, "period_index": r.period_index
                });
                self.emit(Topic::Phase, t, &v)?;
            }
            LogRecord::Transition(r) => {
                let message = format!(
                    "phase {} -> {}: {}",
                    phase_name(r.from),
                    phase_name(r.to),
                    r.reason
                );
                self.emit_log(t, r.level, &message)?;
            }
            LogRecord::DmpWeights(r) => {
                let n = usize::from(r.count).min(MAX_LOG_WEIGHTS);
                let v = json!({
                    "timestamp": ts, "period_index": r.period_index, "dof": r.dof,
                    "weights": &r.weights[..n]
                });
                self.emit(Topic::DmpWeights, t, &v)?;
            }
            LogRecord::Adaptation(r) => {
                let v = json!({
                    "timestamp": ts, "force_error": r.force_error, "offset": r.offset,
                    "feedback_share": r.feedback_share
                });
                self.emit(Topic::Adaptation, t, &v)?;
            }
            LogRecord::Coach(r) => {
                let hand = match r.hand {
                    Hand::Left => "left",
                    Hand::Right => "right",
                };
                let v = json!({
                    "timestamp": ts, "gesture": gesture_name(r.gesture), "hand": hand,
                    "target": r.target, "force": r.force
                });
                self.emit(Topic::Coach, t, &v)?;
            }
            LogRecord::Scene(r) => {
                let v = self.scene_update(t, r);
                self.emit(Topic::Scene, t, &v)?;
            }
            LogRecord::PathPoint(r) => {
                let count = usize::from(r.count).min(MAX_PATH_POINTS);
                if r.index == 0 {
                    self.path_points.clear();
                }
                if usize::from(r.index) == self.path_points.len() && self.path_points.len() < count
                {
                    self.path_points.push(r.point);
                    if self.path_points.len() == count {
                        let mut e = entity(stamp(t), &frame, "learned_path");
                        e.insert(
                            "lines".into(),
                            json!([line_strip(
                                &self.path_points,
                                0.004,
                                rgba(0.1, 0.8, 0.2, 1.0)
                            )]),
                        );
                        let v = json!({"deletions": [], "entities": [Value::Object(e)]});
                        self.emit(Topic::LearnedPath, t, &v)?;
                    }
                }
            }
        }
        self.maybe_close_chunk(t)
    }

    fn emit_log(&mut self, t: u64, level: LogLevel, message: &str) -> Result<(), McapLogError> {
        let v = json!({
            "timestamp": stamp(t), "level": level as u8, "message": message,
            "name": "perimo", "file": "", "line": 0
        });
        self.emit(Topic::Log, t, &v)
    }

    fn scene_update(&self, t: u64, r: &SceneRecord) -> Value {
        let frame = &self.options.frame_id;
        let n = usize::from(r.link_count).min(MAX_SCENE_LINKS);
        let links = &r.links[..n];
        let mut arm = entity(stamp(t), frame, "arm");
        arm.insert(
            "lines".into(),
            json!([line_strip(links, 0.03, rgba(1.0, 0.55, 0.0, 1.0))]),
        );
        let spheres: Vec<Value> = links
            .iter()
            .map(|p| {
                json!({"pose": pose(p, &IDENTITY), "size": vec3(&[0.06; 3]),
                       "color": rgba(0.3, 0.3, 0.35, 1.0)})
            })
            .collect();
        arm.insert("spheres".into(), Value::Array(spheres));
        let mut entities = vec![Value::Object(arm)];
        if let Some(s) = &r.surface {
            let mut surface = entity(stamp(t), frame, "surface");
            surface.insert(
                "cubes".into(),
                json!([{"pose": pose(&s.center, &s.orientation), "size": vec3(&s.size),
                        "color": rgba(0.4, 0.6, 0.9, 0.6)}]),
            );
            entities.push(Value::Object(surface));
        }
        json!({"deletions": [], "entities": entities})
    }

    fn maybe_close_chunk(&mut self, t: u64) -> Result<(), McapLogError> {
        if let Some(start) = self.chunk_start_ns
            && t.saturating_sub(start) >= self.options.flush_interval_ns
        {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the current chunk and flushes the file buffer to the OS: every
    /// message written so far survives a crash of this process.
    pub fn flush(&mut self) -> Result<(), McapLogError> {
        if let Some(writer) = self.writer.as_mut() {
            let result = writer.flush();
            result.map_err(|e| self.mcap_err(e))?;
            if self.chunk_start_ns.take().is_some() {
                self.stats.chunks += 1;
            }
        }
        Ok(())
    }

    /// Writes every record available in `queue` and, if the real-time side
    /// dropped records since the last call, a `foxglove.Log` warning with the
    /// count. Returns the number of records written.
    pub fn drain(&mut self, queue: &mut Consumer<LogRecord>) -> Result<usize, McapLogError> {
        let mut n = 0;
        let mut last_t = None;
        while let Some(record) = queue.pop() {
            last_t = Some(record.timestamp_ns());
            self.write(&record)?;
            n += 1;
        }
        let dropped = queue.dropped();
        if dropped > self.stats.dropped_records {
            let new = dropped - self.stats.dropped_records;
            self.stats.dropped_records = dropped;
            let t = last_t
                .unwrap_or(0)
                .saturating_add(self.options.time_offset_ns);
            let message = format!("{new} log records dropped (queue full), {dropped} in total");
            self.emit_log(t, LogLevel::Warning, &message)?;
        }
        Ok(n)
    }

    /// Writes the summary section (schemas, channels, statistics, chunk and
    /// message indexes) and the footer, and closes the file.
    pub fn finish(mut self) -> Result<McapLogStats, McapLogError> {
        if let Some(mut writer) = self.writer.take() {
            let result = writer.finish();
            result.map_err(|e| self.mcap_err(e))?;
            let file = writer.into_inner();
            file.into_inner()
                .map_err(|e| McapLogError::Io {
                    path: self.path.clone(),
                    source: e.into_error(),
                })?
                .sync_all()
                .map_err(|source| McapLogError::Io {
                    path: self.path.clone(),
                    source,
                })?;
            if self.chunk_start_ns.take().is_some() {
                self.stats.chunks += 1;
            }
        }
        Ok(self.stats)
    }
}

/// A non-real-time thread that drains a log queue into an [`McapLogger`]
/// every `poll_period` until [`LoggerThread::finish`] is called or the
/// producer is dropped, then writes the remaining records and the summary.
///
/// # Example
///
/// ```no_run
/// use perimo::mcaplog::{LogRecord, LoggerThread, McapLogger};
/// use std::time::Duration;
///
/// let (mut tx, rx) = perimo::rtqueue::channel::<LogRecord>(4096);
/// let logger = McapLogger::create("run.mcap")?;
/// let thread = LoggerThread::spawn(logger, rx, Duration::from_millis(20))?;
/// // ... the control loop calls tx.push(record) ...
/// let stats = thread.finish()?;
/// # Ok::<(), perimo::mcaplog::McapLogError>(())
/// ```
#[derive(Debug)]
pub struct LoggerThread {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<Result<McapLogStats, McapLogError>>,
}

impl LoggerThread {
    /// Starts the thread (named `perimo-mcap`).
    pub fn spawn(
        mut logger: McapLogger,
        mut queue: Consumer<LogRecord>,
        poll_period: Duration,
    ) -> Result<LoggerThread, McapLogError> {
        let stop = Arc::new(AtomicBool::new(false));
        let stop_flag = Arc::clone(&stop);
        let handle = std::thread::Builder::new()
            .name("perimo-mcap".to_owned())
            .spawn(move || {
                loop {
                    let stopping = stop_flag.load(Ordering::Acquire) || queue.is_abandoned();
                    logger.drain(&mut queue)?;
                    if stopping {
                        // The final drain above ran after the stop was seen.
                        logger.drain(&mut queue)?;
                        return logger.finish();
                    }
                    std::thread::sleep(poll_period);
                }
            })
            .map_err(McapLogError::Spawn)?;
        Ok(LoggerThread { stop, handle })
    }

    /// Asks the thread to write what is queued, finish the file and exit;
    /// waits for it and returns the log's statistics.
    pub fn finish(self) -> Result<McapLogStats, McapLogError> {
        self.stop.store(true, Ordering::Release);
        self.handle
            .join()
            .map_err(|_| McapLogError::ThreadPanicked)?
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_records_stay_small_enough_for_a_queue_slot() {
        // The largest variant is WeightsRecord (64 weights); a queue of 4096
        // records is then about 2.2 MB.
        assert!(core::mem::size_of::<LogRecord>() <= 544);
        assert_eq!(TOPICS.len(), TOPIC_COUNT);
    }

    #[test]
    fn schemas_are_titled_with_their_names() {
        for (_, name) in TOPICS {
            assert_eq!(schema_for(name)["title"], name);
        }
    }
}
