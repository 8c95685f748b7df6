//! The log records of a control cycle, as the `wipe` scenario and the daemon
//! both write them: pushed into the logger's queue, never blocking.

use perimo_adapt::GestureKind;
use perimo_controller::rtqueue::Producer;
use perimo_controller::{Controller, Feedback, Inputs, Output, Phase, Transition};
use perimo_dmp::PeriodicDmp;
use perimo_log::{
    AdaptationRecord, CoachRecord, CoachSource, ForceRecord, JointStateRecord, LogLevel, LogRecord,
    MAX_LOG_WEIGHTS, PhaseRecord, PoseRecord, TransitionRecord, WeightsRecord,
};

use crate::bridge::phase_estimate;

/// Log time of controller time `t` (s), ns.
#[must_use]
pub(crate) fn ns_of(t: f64) -> u64 {
    (t.max(0.0) * 1e9) as u64
}

/// The clock of the log's times (`log.wall_clock`, `perimo wipe
/// --wall-clock`): the run's own time (controller time; the simulator's
/// for `wipe`), or UNIX wall-clock time when the record is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum LogClock {
    /// The run's time: [`ns_of`] the controller's time (plus the logger's
    /// `time_offset_ns`).
    Run,
    /// UNIX time, ns, read when the record is made (a vDSO call; no
    /// allocation).
    Wall,
}

impl LogClock {
    /// `Wall` if `wall_clock`, else `Run`.
    pub(crate) fn wall_if(wall_clock: bool) -> LogClock {
        if wall_clock {
            LogClock::Wall
        } else {
            LogClock::Run
        }
    }

    /// The log time of a record made at controller time `t` (s), ns.
    pub(crate) fn ns(self, t: f64) -> u64 {
        match self {
            LogClock::Run => ns_of(t),
            LogClock::Wall => crate::clock::unix_now_ns(),
        }
    }
}

/// The robot's URDF for the log (attached, on `/robot_description`, and
/// the link tree of `/tf`).
pub(crate) fn robot_description(arm: &perimo_sim::Arm) -> perimo_log::RobotDescription {
    let file_name = arm
        .spec()
        .urdf_path
        .file_name()
        .map_or_else(|| "robot.urdf".into(), |n| n.to_string_lossy().into_owned());
    perimo_log::RobotDescription {
        urdf: arm.urdf().to_string(),
        file_name,
    }
}

/// The log's `perimo` metadata record: `pairs` (robot, surface, method,
/// rate_hz, force_target_n, seed, ...), the perimo version, the log's clock
/// and the wall-clock start (RFC 3339, UTC) `start_unix_ns`.
pub(crate) fn run_metadata(
    pairs: &[(&str, String)],
    clock: LogClock,
    start_unix_ns: u64,
) -> std::collections::BTreeMap<String, String> {
    let mut m: std::collections::BTreeMap<String, String> = pairs
        .iter()
        .map(|(k, v)| ((*k).to_owned(), v.clone()))
        .collect();
    m.insert("perimo_version".into(), env!("CARGO_PKG_VERSION").into());
    m.insert(
        "wall_clock_start".into(),
        crate::clock::rfc3339_utc(start_unix_ns),
    );
    m.insert(
        "log_clock".into(),
        match clock {
            LogClock::Run => "run",
            LogClock::Wall => "wall",
        }
        .into(),
    );
    m
}

/// A phase transition → `/log` (a hold as a warning), at log time `t_ns`.
pub(crate) fn push_transition(tx: &mut Producer<LogRecord>, tr: &Transition, t_ns: u64) {
    tx.push(LogRecord::Transition(TransitionRecord {
        timestamp_ns: t_ns,
        from: tr.from,
        to: tr.to,
        reason: tr.reason,
        level: if tr.to == Phase::Hold {
            LogLevel::Warning
        } else {
            LogLevel::Info
        },
    }));
}

/// The dense topics of one cycle at log time `t_ns`: the measured and the
/// desired tool pose, the force, the phase, the joints and the adaptation.
pub(crate) fn push_dense(
    tx: &mut Producer<LogRecord>,
    t_ns: u64,
    fb: &Feedback,
    qd: &[f64; 7],
    out: &Output,
    controller: &Controller,
) {
    let q4 = fb.tool_orientation;
    tx.push(LogRecord::ToolPose(PoseRecord {
        timestamp_ns: t_ns,
        position: fb.tool_position,
        orientation: q4,
    }));
    tx.push(LogRecord::DesiredPose(PoseRecord {
        timestamp_ns: t_ns,
        position: out.command.position,
        orientation: q4,
    }));
    tx.push(LogRecord::Force(ForceRecord {
        timestamp_ns: t_ns,
        measured: [fb.wrench[0], fb.wrench[1], fb.wrench[2]],
        desired: [0.0, 0.0, out.desired_force],
    }));
    let (phi, omega) = phase_estimate(controller);
    tx.push(LogRecord::Phase(PhaseRecord {
        timestamp_ns: t_ns,
        controller_phase: controller.phase(),
        phi,
        omega,
        period_index: controller.dmp().periods(),
    }));
    tx.push(LogRecord::JointState(JointStateRecord {
        timestamp_ns: t_ns,
        dof: 7,
        position: fb.q,
        velocity: *qd,
    }));
    let fbk = controller.law().feedback();
    let feedback = (out.command.position[2] - out.feedforward[2]).abs();
    let total = feedback + out.feedforward[2].abs().max(1e-9);
    tx.push(LogRecord::Adaptation(AdaptationRecord {
        timestamp_ns: t_ns,
        force_error: out.force_error,
        offset: [fbk[0], fbk[1], fbk[2]],
        feedback_share: (feedback / total).min(1.0),
    }));
}

/// The DMP's weights of the task-space DOFs (x, y, z) → `/dmp/weights`.
pub(crate) fn push_weights(
    tx: &mut Producer<LogRecord>,
    dmp: &PeriodicDmp,
    period: u64,
    t_ns: u64,
) {
    for d in 0..3 {
        let w = dmp.weights_of(d);
        let n = w.len().min(MAX_LOG_WEIGHTS);
        let mut weights = [0.0; MAX_LOG_WEIGHTS];
        weights[..n].copy_from_slice(&w[..n]);
        tx.push(LogRecord::DmpWeights(WeightsRecord {
            timestamp_ns: t_ns,
            period_index: period,
            dof: d as u8,
            count: n as u8,
            weights,
        }));
    }
}

/// What the coach gave the controller this cycle → `/coach`: the gesture,
/// the markers (the first one's position), and a push of `push_n` (N, base
/// frame; zero when there is none or it is not known).
pub(crate) fn push_coach(
    tx: &mut Producer<LogRecord>,
    t_ns: u64,
    inputs: &Inputs<'_>,
    push_n: [f64; 3],
) {
    let record = |source, gesture, hand, target, force| {
        LogRecord::Coach(CoachRecord {
            timestamp_ns: t_ns,
            source,
            gesture,
            hand,
            target,
            force,
        })
    };
    if let Some(g) = inputs.gesture {
        tx.push(record(
            CoachSource::Gesture,
            g.kind,
            g.hand,
            g.target,
            [0.0; 3],
        ));
    }
    if let Some(m) = inputs.markers.and_then(<[[f64; 3]]>::first) {
        tx.push(record(
            CoachSource::Markers,
            GestureKind::None,
            None,
            *m,
            [0.0; 3],
        ));
    }
    if push_n != [0.0; 3] {
        tx.push(record(
            CoachSource::Push,
            GestureKind::None,
            None,
            [0.0; 3],
            push_n,
        ));
    }
}

/// A coach's request for the original pattern on `/coach` (and the log
/// panel): `restored`, or refused because there was none yet.
pub(crate) fn push_restore(tx: &mut Producer<LogRecord>, t_ns: u64, restored: bool) {
    tx.push(LogRecord::Coach(CoachRecord {
        timestamp_ns: t_ns,
        source: if restored {
            CoachSource::Restore
        } else {
            CoachSource::RestoreRefused
        },
        gesture: GestureKind::None,
        hand: None,
        target: [0.0; 3],
        force: [0.0; 3],
    }));
}

/// Says on stderr, once, that the logger thread failed to write (a full
/// disk): the run goes on without its log. Polled by the loops; an atomic
/// load while nothing has failed.
pub(crate) fn say_log_failure_once(
    logger: Option<&perimo_log::LoggerThread>,
    said: &mut bool,
    time: f64,
) {
    if *said {
        return;
    }
    if let Some(l) = logger.filter(|l| l.has_failed()) {
        *said = true;
        crate::esay!(
            "error: log: {} (at t = {time:.2} s; the run goes on, run.mcap ends here)",
            l.failure().unwrap_or_default()
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_log_clock_is_the_runs_time_or_unix_time() {
        assert_eq!(LogClock::Run.ns(1.5), 1_500_000_000);
        let before = crate::clock::unix_now_ns();
        let t = LogClock::Wall.ns(1.5);
        assert!(t >= before && t - before < 1_000_000_000, "{t} vs {before}");
        let m = run_metadata(&[("robot", "cbi".into())], LogClock::Wall, 0);
        assert_eq!(m["robot"], "cbi");
        assert_eq!(m["log_clock"], "wall");
        assert_eq!(m["wall_clock_start"], "1970-01-01T00:00:00.000Z");
        assert_eq!(m["perimo_version"], env!("CARGO_PKG_VERSION"));
    }
}
