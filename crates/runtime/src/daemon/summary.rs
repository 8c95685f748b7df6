//! What a daemon run did: [`DaemonSummary`] (`summary.json`) and the text
//! `perimo run` prints.

use crate::stats::{CONTACT_TOLERANCE, FORCE_TOLERANCE_N, ForceSummary, LatencySummary};
use serde::Serialize;
use std::path::PathBuf;

/// What a run did (`summary.json` in `log.out_dir`, and `perimo run`'s output).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct DaemonSummary {
    /// `simulator` or `external`.
    pub driver: String,
    /// The arm.
    pub robot: String,
    /// Control cycles run.
    pub cycles: u64,
    /// Controller steps (cycles with a valid robot state).
    pub controller_steps: u64,
    /// Controller time at the end, s.
    pub controller_time_s: f64,
    /// Wall-clock time of the loop, s.
    pub wall_s: f64,
    /// Cycles whose work ended after the next deadline.
    pub deadline_misses: u64,
    /// Longest cycle (work only, without the sleep), µs.
    pub max_cycle_us: f64,
    /// The phase at the end.
    pub final_phase: String,
    /// Why the controller holds, if it does.
    pub hold_reason: Option<String>,
    /// Every transition: (controller time s, from, to, reason).
    pub transitions: Vec<(f64, String, String, String)>,
    /// Where the demonstration came from: `external`, `simulator`, `skill`
    /// (loaded) or `none` (still waiting).
    pub demo_source: String,
    /// Demonstration samples given to the learner.
    pub demo_samples: u64,
    /// Valid robot states received (driver = external).
    pub robot_states_received: u64,
    /// Robot states rejected (invalid or stale; driver = external).
    pub robot_states_rejected: u64,
    /// Robot commands published (driver = external).
    pub robot_commands_published: u64,
    /// Robot commands dropped (driver = external).
    pub robot_commands_dropped: u64,
    /// `StateMsg`s published.
    pub states_published: u64,
    /// `StateMsg`s dropped because the queue to the publishing thread was full.
    pub states_dropped: u64,
    /// Valid gestures received.
    pub gestures_received: u64,
    /// Age of each new gesture when the loop took it (CLOCK_MONOTONIC now −
    /// the message's `timestamp_ns`): the publisher's send to the
    /// controller's use, i.e. the transport plus the wait for the next cycle
    /// (at most one control period).
    pub gesture_age_at_use: LatencySummary,
    /// Force error per period of contact, from the measured force.
    pub force: ForceSummary,
    /// Valid marker messages received.
    pub markers_received: u64,
    /// Cycles in which a valid request for the original pattern arrived on
    /// `{prefix}/coach/restore` (several in one cycle are one request).
    pub restore_requests: u64,
    /// Controller time of each restore of the original pattern, s (the
    /// first 1024).
    pub restores: Vec<f64>,
    /// Restore requests refused because there was no original yet (the
    /// skill was not running).
    pub restores_refused: u64,
    /// Messages on `{prefix}/coach/restore` refused as invalid or stale.
    pub restore_messages_rejected: u64,
    /// Log records dropped because the queue was full.
    pub log_records_dropped: u64,
    /// MCAP messages written.
    pub log_messages: u64,
    /// The MCAP file, if written.
    pub log_file: Option<PathBuf>,
    /// The saved skill, if saved.
    pub skill_saved: Option<PathBuf>,
    /// Whether the skill was learned (the demonstration converged, or it was loaded).
    pub skill_learned: bool,
    /// `signal`, `duration` or `error: …`.
    pub stopped_by: String,
    /// Writes that failed at the end (the log, the skill, the summary:
    /// this file then lies in the system's temporary directory), each with
    /// where its content went instead. Empty when every write succeeded.
    pub write_failures: Vec<String>,
}

/// The summary as a person reads it at the end of `perimo run`.
#[must_use]
pub fn summary_text(s: &DaemonSummary) -> String {
    let mut t = format!(
        "perimo run — {} on the {} driver, stopped by {}\n",
        s.robot, s.driver, s.stopped_by
    );
    t += &format!(
        "  cycles             {} ({} controller steps) in {:.2} s wall, controller time {:.2} s\n",
        s.cycles, s.controller_steps, s.wall_s, s.controller_time_s
    );
    t += &format!(
        "  timing             {} deadline misses, longest cycle {:.1} us\n",
        s.deadline_misses, s.max_cycle_us
    );
    t += &format!(
        "  phase              {}{}\n",
        s.final_phase,
        s.hold_reason
            .as_deref()
            .map(|r| format!(" ({r})"))
            .unwrap_or_default()
    );
    t += &format!(
        "  demonstration      {} ({} samples)\n",
        s.demo_source, s.demo_samples
    );
    if s.driver == "external" {
        t += &format!(
            "  robot driver       {} states received, {} rejected; {} commands published, {} dropped\n",
            s.robot_states_received,
            s.robot_states_rejected,
            s.robot_commands_published,
            s.robot_commands_dropped
        );
    }
    t += &format!(
        "  coach              {} gestures, {} marker sets\n",
        s.gestures_received, s.markers_received
    );
    if s.restore_requests + s.restore_messages_rejected > 0 {
        let at: Vec<String> = s.restores.iter().map(|t| format!("{t:.2} s")).collect();
        t += &format!(
            "  original pattern   {} restores{}; {} requests refused (not running yet), {} messages rejected\n",
            s.restores.len(),
            if at.is_empty() {
                String::new()
            } else {
                format!(" (at {})", at.join(", "))
            },
            s.restores_refused,
            s.restore_messages_rejected
        );
    }
    if s.gesture_age_at_use.count > 0 {
        let g = &s.gesture_age_at_use;
        t += &format!(
            "  gesture age        p50 {:.0} us, p99 {:.0} us, max {:.0} us (send to use)\n",
            g.p50_us, g.p99_us, g.max_us
        );
    }
    if let Some(p) = &s.force.last_period {
        t += &format!(
            "  force              {} periods in contact; last: mean |F-F0| {:.3} N, RMS {:.3} N, contact {:.1} %, peak {:.2} N\n",
            s.force.periods_completed,
            p.force_mean_error_n,
            p.force_rms_error_n,
            100.0 * p.contact_fraction,
            p.peak_force_n
        );
        let or_never = |v: Option<String>| v.unwrap_or_else(|| "never".into());
        t += &format!(
            "                     within {FORCE_TOLERANCE_N} N (contact >= {:.0} %) from period {} on; largest peak after period 3: {}\n",
            100.0 * CONTACT_TOLERANCE,
            or_never(s.force.periods_to_force_tolerance.map(|k| k.to_string())),
            or_never(
                s.force
                    .max_peak_after_period_3_n
                    .map(|p| format!("{p:.2} N"))
            )
        );
    }
    t += &format!("  published          {} states\n", s.states_published);
    for (time, from, to, why) in &s.transitions {
        t += &format!("  [{time:8.3} s] {from} -> {to}: {why}\n");
    }
    if let Some(f) = &s.log_file {
        t += &format!(
            "  log                {} ({} messages, {} records dropped)\n",
            f.display(),
            s.log_messages,
            s.log_records_dropped
        );
    }
    match &s.skill_saved {
        Some(p) if s.skill_learned => {
            t += &format!("  skill              saved to {}", p.display())
        }
        Some(p) => {
            t += &format!(
                "  skill              saved to {} (not learned yet: the demonstration had not converged)",
                p.display()
            )
        }
        None => t += "  skill              not saved (no skill.save)",
    }
    t
}
