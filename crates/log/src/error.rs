//! The log crate's error and the writer's options.

use std::collections::BTreeMap;
use std::path::PathBuf;

use crate::RobotDescription;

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
    /// The robot's URDF ([`McapLoggerOptions::robot`]) could not be read.
    #[error("the log's robot description: {reason}")]
    Urdf {
        /// What is wrong with it.
        reason: String,
    },
    /// A log could not be read.
    #[error("{path}: {reason}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
}

/// Settings of an [`McapLogger`](crate::McapLogger); [`Default`] gives the production values.
#[derive(Debug, Clone, PartialEq)]
pub struct McapLoggerOptions {
    /// Close a chunk (and flush it to the OS) once this much log time has
    /// passed since its first message, ns; default 500 ms.
    pub flush_interval_ns: u64,
    /// Close a chunk once it holds this many uncompressed bytes; default
    /// 1 MiB.
    pub chunk_size: u64,
    /// Compress chunks with zstd (default: level 1, on the logger thread)
    /// or store them uncompressed.
    pub compress: bool,
    /// Added to every record's `timestamp_ns` for MCAP `log_time`,
    /// `publish_time` and the in-message timestamps; default 0.
    pub time_offset_ns: u64,
    /// Joint names for `/joint_states`; joints beyond the list are named
    /// `joint_<i>`.
    pub joint_names: Vec<String>,
    /// Frame id of every pose and scene entity; default `world`.
    pub frame_id: String,
    /// The robot: its URDF is attached and written once on
    /// `/robot_description`, and every joint state is turned into `/tf`,
    /// one transform per URDF joint (`frame_id` → the root link, then
    /// parent link → child link). `None` (default): `/tf` carries
    /// `frame_id` → `tool` from the measured tool pose.
    pub robot: Option<RobotDescription>,
    /// The log's `perimo` metadata record (what identifies the run); empty
    /// (default): none.
    pub metadata: BTreeMap<String, String>,
    /// Attachments written at the start (e.g. the run's configuration).
    pub attachments: Vec<LogAttachment>,
}

/// A file attached to the log (an MCAP attachment).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogAttachment {
    /// Its name, e.g. `config.toml`.
    pub name: String,
    /// Its media type, e.g. `application/toml`.
    pub media_type: String,
    /// Its content.
    pub data: Vec<u8>,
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
            robot: None,
            metadata: BTreeMap::new(),
            attachments: Vec::new(),
        }
    }
}
