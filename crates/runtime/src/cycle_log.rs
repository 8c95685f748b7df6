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

/// A phase transition → `/log` (a hold as a warning).
pub(crate) fn push_transition(tx: &mut Producer<LogRecord>, tr: &Transition) {
    tx.push(LogRecord::Transition(TransitionRecord {
        timestamp_ns: ns_of(tr.time),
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
