//! The log crate's error and the writer's options.

use std::path::PathBuf;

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
