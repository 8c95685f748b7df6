//! The channels of the log and their JSON schemas: the official Foxglove
//! schemas, embedded verbatim from `third_party/foxglove-schemas/` (the
//! foxglove-sdk repository's `schemas/jsonschema/`, MIT; its README names the
//! commit), perimo's own `perimo.*` types, and `std_msgs/String` for
//! `/robot_description` (ROS's convention, which Foxglove's URDF layer reads).

use crate::records::CoachSource;
use serde_json::{Value, json};

/// The official `foxglove.*` JSON schemas, verbatim.
const FOXGLOVE_SCHEMAS: [(&str, &str); 5] = [
    (
        "foxglove.FrameTransforms",
        include_str!("../../../third_party/foxglove-schemas/FrameTransforms.json"),
    ),
    (
        "foxglove.JointStates",
        include_str!("../../../third_party/foxglove-schemas/JointStates.json"),
    ),
    (
        "foxglove.Log",
        include_str!("../../../third_party/foxglove-schemas/Log.json"),
    ),
    (
        "foxglove.PoseInFrame",
        include_str!("../../../third_party/foxglove-schemas/PoseInFrame.json"),
    ),
    (
        "foxglove.SceneUpdate",
        include_str!("../../../third_party/foxglove-schemas/SceneUpdate.json"),
    ),
];

pub(crate) fn time(description: &str) -> Value {
    json!({
        "type": "object", "title": "time", "description": description,
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
        },
        "required": ["sec", "nsec"]
    })
}

fn array(items: Value, description: &str) -> Value {
    json!({"type": "array", "items": items, "description": description})
}

fn object(title: &str, description: &str, properties: Value) -> Value {
    let required: Vec<String> = properties
        .as_object()
        .map(|m| m.keys().cloned().collect())
        .unwrap_or_default();
    json!({"title": title, "description": description, "type": "object",
           "properties": properties, "required": required})
}

fn numbers(description: &str) -> Value {
    array(json!({"type": "number"}), description)
}

pub(crate) fn force() -> Value {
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

pub(crate) fn phase() -> Value {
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

pub(crate) fn dmp_weights() -> Value {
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

pub(crate) fn adaptation() -> Value {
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

pub(crate) fn coach_input() -> Value {
    object(
        "perimo.CoachInput",
        "A coach input: a push, a gesture, markers, or a request for the original pattern",
        json!({
            "timestamp": time("Timestamp"),
            "source": {
                "type": "string",
                "enum": CoachSource::ALL.map(CoachSource::name)
            },
            "gesture": {"type": "string"},
            "hand": {"type": ["string", "null"]},
            "target": numbers("Target [x, y, z], m"),
            "force": numbers("Coaching force [x, y, z], N")
        }),
    )
}

/// `/robot_description`: the URDF as text, as ROS publishes it.
pub(crate) fn string_message() -> Value {
    json!({
        "title": "std_msgs/String",
        "description": "The robot's URDF (XML text), as ROS's /robot_description",
        "type": "object",
        "properties": {"data": {"type": "string", "description": "URDF XML"}},
        "required": ["data"]
    })
}

/// A channel of the log; the index into the logger's channel table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub(crate) enum Topic {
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
    RobotDescription,
}

pub(crate) const TOPIC_COUNT: usize = 13;

/// `(topic, schema name)` of every channel the logger registers.
pub const TOPICS: [(&str, &str); TOPIC_COUNT] = [
    ("/tool/pose", "foxglove.PoseInFrame"),
    ("/tool/desired_pose", "foxglove.PoseInFrame"),
    ("/tf", "foxglove.FrameTransforms"),
    ("/joint_states", "foxglove.JointStates"),
    ("/force", "perimo.Force"),
    ("/phase", "perimo.Phase"),
    ("/log", "foxglove.Log"),
    ("/dmp/weights", "perimo.DmpWeights"),
    ("/adaptation", "perimo.Adaptation"),
    ("/coach", "perimo.CoachInput"),
    ("/scene", "foxglove.SceneUpdate"),
    ("/scene/learned_path", "foxglove.SceneUpdate"),
    ("/robot_description", "std_msgs/String"),
];

/// The schema `name` as the bytes written into the log: an official
/// Foxglove schema verbatim, or perimo's own serialised.
pub(crate) fn schema_bytes(name: &str) -> Result<Vec<u8>, serde_json::Error> {
    if let Some((_, text)) = FOXGLOVE_SCHEMAS.iter().find(|(n, _)| *n == name) {
        return Ok(text.as_bytes().to_vec());
    }
    let v = match name {
        "perimo.Force" => force(),
        "perimo.Phase" => phase(),
        "perimo.DmpWeights" => dmp_weights(),
        "perimo.Adaptation" => adaptation(),
        "std_msgs/String" => string_message(),
        _ => coach_input(),
    };
    serde_json::to_vec(&v)
}
