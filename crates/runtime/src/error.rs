//! The runtime's one error type: what can stop a scenario, the daemon or
//! the sim-server.

use std::path::PathBuf;

use perimo_ipc::transport::TransportError;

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
    Transport(#[from] TransportError),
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
    /// Another process already owns the robot of this prefix: another
    /// controller commands it (`{prefix}/robot/command`), or another driver
    /// serves it (`{prefix}/robot/state`).
    #[error(
        "prefix {prefix:?}: another {role} {} this robot ({source}); one {role} per robot: \
         stop the other one first, or use another prefix",
        role.verb()
    )]
    Owned {
        /// The service prefix.
        prefix: String,
        /// What this process would have been.
        role: Role,
        /// The transport's refusal ([`TransportError::Owned`] or
        /// [`TransportError::NotSinglePublisher`]).
        #[source]
        source: TransportError,
    },
    /// Another running process writes into this output directory.
    #[error(
        "{}: output directory in use by another running process{}; use another directory",
        dir.display(),
        owner.as_ref().map(|o| format!(", {o}")).unwrap_or_default()
    )]
    OutDirInUse {
        /// The directory.
        dir: PathBuf,
        /// The holder, as it wrote itself into the lock file (`pid N (perimo run)`).
        owner: Option<String>,
    },
    /// The output directory holds the files of an earlier run.
    #[error(
        "{}: holds an earlier run ({found}), which is not overwritten silently; choose another \
         directory, or {how_to_overwrite} to replace it",
        dir.display()
    )]
    OutDirHasRun {
        /// The directory.
        dir: PathBuf,
        /// The run's files found, e.g. `run.mcap, summary.json`.
        found: String,
        /// How to overwrite, e.g. `pass --overwrite`.
        how_to_overwrite: &'static str,
    },
}

/// Which side of the robot protocol a process is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Commands the robot (`perimo run`): the one publisher of
    /// `{prefix}/robot/command`.
    Controller,
    /// Serves the robot (`perimo sim-server`, a robot's driver): the one
    /// publisher of `{prefix}/robot/state`.
    Driver,
}

impl Role {
    fn verb(self) -> &'static str {
        match self {
            Role::Controller => "commands",
            Role::Driver => "serves",
        }
    }
}

impl core::fmt::Display for Role {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Role::Controller => "controller",
            Role::Driver => "driver",
        })
    }
}

impl Error {
    /// An I/O error about `path`.
    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Error::Io { path, source }
    }

    /// The error of claiming the robot of `prefix` as `role`: an owned (or
    /// not single-publisher) robot service becomes [`Error::Owned`], any
    /// other transport error stays [`Error::Transport`].
    pub(crate) fn claim(prefix: &str, role: Role) -> impl FnOnce(TransportError) -> Self {
        let prefix = prefix.to_owned();
        move |source| match source {
            TransportError::Owned { .. } | TransportError::NotSinglePublisher { .. } => {
                Error::Owned {
                    prefix,
                    role,
                    source,
                }
            }
            other => Error::Transport(other),
        }
    }

    /// Whether the run was refused before it started because something it
    /// needs is another process's: the robot ([`Error::Owned`]) or the
    /// output directory ([`Error::OutDirInUse`], [`Error::OutDirHasRun`]);
    /// or because the simulator refused the surface, which cuts through the
    /// arm where it starts. The CLI exits with 2 then, as for invalid input.
    #[must_use]
    pub fn is_refusal(&self) -> bool {
        matches!(
            self,
            Error::Owned { .. }
                | Error::OutDirInUse { .. }
                | Error::OutDirHasRun { .. }
                | Error::Transport(
                    TransportError::Owned { .. } | TransportError::NotSinglePublisher { .. }
                )
                | Error::Sim(perimo_sim::SimError::SurfaceThroughArm { .. })
        )
    }
}
