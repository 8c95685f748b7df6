//! How a run ends, as a process exit code a script can use, and output that
//! never panics.
//!
//! | code | meaning |
//! |---|---|
//! | 0 | the run did what it was asked |
//! | 1 | it failed while running (the simulation diverged, a driver or the transport failed) |
//! | 2 | input refused before the first step (a flag, the configuration, the skill, a busy robot or directory) |
//! | 3 | it ended early: the time limit, or the demonstration never converged |
//! | 4 | the controller held for safety (force limit, workspace, sensor) |
//! | 5 | a write failed (log, skill, summary); what could be saved was saved elsewhere and printed |
//! | 128 + N | stopped by signal N (130 SIGINT, 143 SIGTERM, 129 SIGHUP, 131 SIGQUIT, 141 closed output), log finished and skill saved |
//! | 101 | a bug (a panic): please report it |

use std::fmt;
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// The run did what it was asked.
pub const OK: u8 = 0;
/// It failed while running.
pub const FAILED: u8 = 1;
/// Input was refused before the first step.
pub const REFUSED: u8 = 2;
/// It ended early (time limit, no convergence).
pub const ENDED_EARLY: u8 = 3;
/// The controller held for safety.
pub const HELD: u8 = 4;
/// A write failed.
pub const IO_FAILED: u8 = 5;
/// Stopped because its output was closed (128 + SIGPIPE).
pub const OUTPUT_CLOSED: u8 = 141;

/// The exit code of a run stopped by signal `signo`.
#[must_use]
pub fn stopped_by_signal(signo: i32) -> u8 {
    u8::try_from(128 + signo).unwrap_or(FAILED)
}

impl crate::Error {
    /// The exit code of a run that this error ended.
    #[must_use]
    pub fn exit_code(&self) -> u8 {
        use crate::Error as E;
        if self.is_refusal() {
            return REFUSED;
        }
        match self {
            E::Config(_) | E::ConfigFile(_) | E::Refused(_) => REFUSED,
            E::Io { .. } | E::Log(_) => IO_FAILED,
            E::Skill(perimo_dmp::DmpError::Io { .. }) => IO_FAILED,
            E::Skill(_) => REFUSED,
            E::NoConvergence(_) => ENDED_EARLY,
            _ => FAILED,
        }
    }
}

/// Set when stdout or stderr turned out to be closed (a pipe whose reader
/// left, `perimo wipe | head -1`) or full: nothing more is written there.
static OUTPUT_GONE: AtomicBool = AtomicBool::new(false);
/// Set with it, so that the run ends as after a signal (log finished, skill saved).
static STOP_ON_CLOSED: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// Makes a closed stdout or stderr set `stop` (once per process).
pub fn stop_when_output_closes(stop: Arc<AtomicBool>) {
    let _ = STOP_ON_CLOSED.set(stop);
}

/// Whether the output was found closed.
#[must_use]
pub fn output_closed() -> bool {
    OUTPUT_GONE.load(Ordering::Relaxed)
}

fn write_to(mut w: impl Write, args: fmt::Arguments<'_>) {
    if OUTPUT_GONE.load(Ordering::Relaxed) {
        return;
    }
    if w.write_fmt(args).and_then(|()| w.flush()).is_err() {
        // A closed pipe (EPIPE: Rust ignores SIGPIPE) or a full device: the
        // reader is gone, so stop writing and end the run cleanly.
        OUTPUT_GONE.store(true, Ordering::Relaxed);
        if let Some(stop) = STOP_ON_CLOSED.get() {
            stop.store(true, Ordering::Relaxed);
        }
    }
}

/// Writes to stdout; never panics (see [`output_closed`]).
pub fn out(args: fmt::Arguments<'_>) {
    write_to(std::io::stdout().lock(), args);
}

/// Writes to stderr; never panics (see [`output_closed`]).
pub fn err(args: fmt::Arguments<'_>) {
    write_to(std::io::stderr().lock(), args);
}

/// `println!` that never panics: [`out`].
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => { $crate::exit::out(format_args!("{}\n", format_args!($($t)*))) };
}

/// `eprintln!` that never panics: [`err`].
#[macro_export]
macro_rules! esay {
    ($($t:tt)*) => { $crate::exit::err(format_args!("{}\n", format_args!($($t)*))) };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A writer that is always closed.
    struct Closed;
    impl Write for Closed {
        fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
            Err(std::io::ErrorKind::BrokenPipe.into())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_surface_through_the_arm_is_a_refusal_and_a_divergence_a_failure() {
        let through = crate::Error::Sim(perimo_sim::SimError::SurfaceThroughArm {
            surface: "the tilted table at z = 0.088 m".into(),
            link: "arm_tool_link".into(),
            reason: "it rises to the link beside the tool".into(),
        });
        assert_eq!(through.exit_code(), REFUSED);
        let diverged = crate::Error::Sim(perimo_sim::SimError::Diverged {
            time: 1.0,
            quantity: "q",
        });
        assert_eq!(diverged.exit_code(), FAILED);
    }

    #[test]
    fn a_closed_output_stops_the_run_instead_of_panicking() {
        let stop = Arc::new(AtomicBool::new(false));
        stop_when_output_closes(stop.clone());
        write_to(Closed, format_args!("summary\n"));
        assert!(output_closed());
        assert!(stop.load(Ordering::Relaxed));
        // And from then on nothing is written, nothing panics.
        write_to(Closed, format_args!("more\n"));
    }

    #[test]
    fn signals_give_128_plus_their_number() {
        assert_eq!(stopped_by_signal(2), 130);
        assert_eq!(stopped_by_signal(15), 143);
        assert_eq!(stopped_by_signal(1), 129);
    }
}
