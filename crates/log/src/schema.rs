//! The channels of the log and their JSON schemas: fragments of the Foxglove
//! message types used here, following the field layouts of
//! <https://github.com/foxglove/schemas>, and perimo's own types.

use serde_json::{Value, json};

pub(crate) fn time(description: &str) -> Value {
    json!({
        "type": "object", "title": "time", "description": description,
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
        }
    })
}

pub(crate) fn duration(description: &str) -> Value {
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

pub(crate) fn vector3(description: &str) -> Value {
    xyz("foxglove.Vector3", description)
}

pub(crate) fn point3(description: &str) -> Value {
    xyz("foxglove.Point3", description)
}

pub(crate) fn quaternion(description: &str) -> Value {
    json!({
        "type": "object", "title": "foxglove.Quaternion", "description": description,
        "properties": {
            "x": {"type": "number"}, "y": {"type": "number"},
            "z": {"type": "number"}, "w": {"type": "number"}
        }
    })
}

pub(crate) fn pose(description: &str) -> Value {
    json!({
        "type": "object", "title": "foxglove.Pose", "description": description,
        "properties": {
            "position": vector3("Point denoting position in 3D space"),
            "orientation": quaternion("Quaternion denoting orientation in 3D space")
        }
    })
}

pub(crate) fn color(description: &str) -> Value {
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

pub(crate) fn pose_in_frame() -> Value {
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

pub(crate) fn frame_transforms() -> Value {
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

pub(crate) fn log() -> Value {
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

pub(crate) fn scene_update() -> Value {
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

pub(crate) fn joint_state() -> Value {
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
        "A coach input: a push, a gesture or markers",
        json!({
            "timestamp": time("Timestamp"),
            "source": {"type": "string", "enum": ["push", "gesture", "markers"]},
            "gesture": {"type": "string"},
            "hand": {"type": ["string", "null"]},
            "target": numbers("Target [x, y, z], m"),
            "force": numbers("Coaching force [x, y, z], N")
        }),
    )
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
}

pub(crate) const TOPIC_COUNT: usize = 12;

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

pub(crate) fn schema_for(name: &str) -> Value {
    match name {
        "foxglove.PoseInFrame" => pose_in_frame(),
        "foxglove.FrameTransforms" => frame_transforms(),
        "foxglove.Log" => log(),
        "foxglove.SceneUpdate" => scene_update(),
        "perimo.JointState" => joint_state(),
        "perimo.Force" => force(),
        "perimo.Phase" => phase(),
        "perimo.DmpWeights" => dmp_weights(),
        "perimo.Adaptation" => adaptation(),
        _ => coach_input(),
    }
}
