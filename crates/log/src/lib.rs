//! perimo's MCAP logs: the writer, with Foxglove-compatible JSON schemas,
//! and the reader.
//!
//! The control loop builds small fixed-size [`LogRecord`]s (`Copy`, no heap
//! data) and pushes them through an `perimo_controller::rtqueue`; the
//! [`McapLogger`] runs on a non-real-time thread, pops them, formats JSON and
//! writes MCAP. All formatting allocations happen on the logger thread.
//!
//! # Topics
//!
//! | topic | schema | from |
//! | --- | --- | --- |
//! | `/tool/pose` | `foxglove.PoseInFrame` | [`LogRecord::ToolPose`] |
//! | `/tool/desired_pose` | `foxglove.PoseInFrame` | [`LogRecord::DesiredPose`] |
//! | `/tf` | `foxglove.FrameTransforms` | with a robot ([`McapLoggerOptions::robot`]): [`LogRecord::JointState`], one transform per URDF joint (`world` → `base_link` → `link_1` … → `flange` → … → `tool_tip`, frame ids the URDF's link names); without one, [`LogRecord::ToolPose`] (`world` → `tool`) |
//! | `/joint_states` | `foxglove.JointStates` | [`LogRecord::JointState`] (`joints[]`: `name`, `position`, `velocity`) |
//! | `/robot_description` | `std_msgs/String` (`{"data": URDF}`) | [`McapLoggerOptions::robot`], once, with the first record |
//! | `/force` | `perimo.Force` | [`LogRecord::Force`] |
//! | `/phase` | `perimo.Phase` | [`LogRecord::Phase`] |
//! | `/log` | `foxglove.Log` | [`LogRecord::Transition`], dropped-record warnings |
//! | `/dmp/weights` | `perimo.DmpWeights` | [`LogRecord::DmpWeights`] |
//! | `/adaptation` | `perimo.Adaptation` | [`LogRecord::Adaptation`] |
//! | `/coach` | `perimo.CoachInput` | [`LogRecord::Coach`] |
//! | `/scene` | `foxglove.SceneUpdate` | [`LogRecord::Scene`] (arm, surface) |
//! | `/scene/learned_path` | `foxglove.SceneUpdate` | [`LogRecord::PathPoint`]s, once a path is complete |
//!
//! The `foxglove.*` schemas are the official ones, embedded verbatim from
//! `third_party/foxglove-schemas/` (foxglove-sdk's `schemas/jsonschema/`,
//! MIT); every message the writer emits validates against its schema
//! (`python/tests/test_log_foxglove.py` checks a whole run).
//!
//! Besides the messages, a log holds a `perimo` metadata record
//! ([`McapLoggerOptions::metadata`]: robot, surface, method, rate, force,
//! seed, version, wall-clock start, ...) and attachments: the robot's URDF,
//! the run's configuration ([`McapLoggerOptions::attachments`]) and, at the
//! end, the skill ([`LoggerThread::finish_with`]).
//!
//! Every message is JSON (`message_encoding = "json"`, schema encoding
//! `jsonschema`); timestamps inside messages are `{"sec", "nsec"}` objects as
//! Foxglove expects. The MCAP `log_time` and `publish_time` are the record's
//! `timestamp_ns` plus [`McapLoggerOptions::time_offset_ns`] (set it to
//! `UNIX time − CLOCK_MONOTONIC` at start-up if the records carry monotonic
//! time and Foxglove should show wall-clock dates; the runtime's
//! `log.wall_clock` stamps the records with UNIX time instead).
//!
//! # Crash safety
//!
//! Messages are written in zstd-compressed chunks (level 1, compressed on
//! the logger thread, without zstd's worker threads). A chunk is closed and the
//! file buffer flushed to the OS whenever [`McapLoggerOptions::flush_interval_ns`]
//! of log time (default 0.5 s) has passed since the chunk's first message, or
//! the chunk reaches [`McapLoggerOptions::chunk_size`] bytes. A process that
//! is killed loses at most the open chunk; the file is readable up to the
//! last closed chunk with `mcap::MessageStream` and `Options::IgnoreEndMagic`.
//! [`McapLogger::finish`] writes the summary and index.

#![warn(missing_docs)]

mod error;
#[cfg(test)]
mod format_tests;
mod messages;
pub mod reader;
mod records;
mod robot;
mod schema;
mod thread;
mod writer;

pub use error::{LogAttachment, McapLogError, McapLoggerOptions};
pub use records::*;
pub use robot::RobotDescription;
pub use schema::TOPICS;
pub use thread::LoggerThread;
pub use writer::{McapLogStats, McapLogger};

#[cfg(test)]
mod tests {
    use crate::schema::{TOPIC_COUNT, schema_bytes};
    use crate::{LogRecord, TOPICS};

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
            let v: serde_json::Value =
                serde_json::from_slice(&schema_bytes(name).unwrap()).unwrap();
            assert_eq!(v["title"], name);
        }
    }
}
