//! The runtime's one error type: what can stop a scenario, the daemon or
//! the sim-server.

use std::path::PathBuf;

/// A scenario, the daemon or the sim-server failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The controller refused its configuration or the skill.
    #[error(transparent)]
    Config(#[from] perimo_controller::ConfigError),
    /// A configuration file could not be read or is invalid.
    #[error(transparent)]
    ConfigFile(#[from] crate::config::ConfigFileError),
    /// iceoryx2 ports could not be created.
    #[error("transport: {0}")]
    Transport(#[from] perimo_ipc::transport::TransportError),
    /// The simulator refused.
    #[error("simulator: {0}")]
    Sim(#[from] perimo_sim::SimError),
    /// Kinematics could not be loaded.
    #[error("kinematics: {0}")]
    Kinematics(#[from] perimo_adapt::AdaptError),
    /// The MCAP log failed.
    #[error("log: {0}")]
    Log(#[from] perimo_log::McapLogError),
    /// The skill could not be loaded or saved.
    #[error("skill: {0}")]
    Skill(#[from] perimo_dmp::DmpError),
    /// A file or directory could not be written, or a thread started.
    #[error("{path}: {source}")]
    Io {
        /// The file, directory or thread.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// Input refused before the first step (a skill for another arm, a
    /// robot prefix or an output directory in use, ...): the reason.
    #[error("{0}")]
    Refused(String),
    /// The demonstration did not converge in time.
    #[error("the demonstration did not converge within {0} s")]
    NoConvergence(f64),
}

impl Error {
    /// An I/O error about `path`.
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Error::Io { path, source }
    }
}
