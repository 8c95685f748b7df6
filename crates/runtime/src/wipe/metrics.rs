//! What a `wipe` run measures: `metrics.json`'s types, the per-step
//! [`Trace`] they are computed from, and the summary table.

use crate::stats::{CONTACT_TOLERANCE, FORCE_TOLERANCE_N, PeriodWatch, Settling};
use perimo_controller::Phase;
use serde::Serialize;
use std::f64::consts::TAU;
use std::path::Path;

/// Metrics of one period of adaptation (`metrics.json`, `periods`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PeriodMetrics {
    /// Period index from first contact.
    pub index: usize,
    /// Time of the period's first sample, s (the run's clock: `perimo
    /// wipe`'s simulated time from the first demonstration sample, the
    /// daemon's controller time).
    pub start_s: f64,
    /// Controller phase at the period's end.
    pub phase: String,
    /// Mean of |F − F_0| over the period, N.
    pub force_mean_error_n: f64,
    /// RMS of F − F_0, N.
    pub force_rms_error_n: f64,
    /// Fraction of the period in contact.
    pub contact_fraction: f64,
    /// Largest force, N.
    pub peak_force_n: f64,
}

/// The final figures (`metrics.json`, `final`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FinalMetrics {
    /// Mean |F − F_0| over the last adaptation period, N.
    pub force_mean_error_n: f64,
    /// RMS force error over the last adaptation period, N.
    pub force_rms_error_n: f64,
    /// Contact fraction over the last adaptation period.
    pub contact_fraction: f64,
    /// RMS force error over a period replayed with force feedback (and
    /// learning) switched off after learning: the learned feed-forward alone, N.
    pub feedforward_only_force_rms_error_n: f64,
    /// Peak force within 1 s of the first contact, N.
    pub first_contact_peak_force_n: f64,
}

/// What coaching did (`metrics.json`, `coaching`).
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct CoachingMetrics {
    /// The coach (`none`, `force`, `gesture`, `markers`).
    pub kind: String,
    /// What was coached, in words.
    pub description: String,
    /// Largest change of the motion (limit cycle) inside the coached part of the period, m.
    pub change_inside_m: f64,
    /// Largest change outside the coached part, m.
    pub change_outside_m: f64,
    /// The share of the period counted as the coached part: the pushes'
    /// or the markers' window, or where the gesture field acted (each
    /// widened by 5 % before and 10 % after).
    pub coached_fraction: f64,
    /// Movement of the centre of the motion (goal), m, for one-finger pointing.
    pub goal_shift_m: [f64; 3],
    /// Lowest frequency / learned frequency while the open hand was shown.
    pub slow_down_ratio: f64,
    /// Mean displacement of the motion towards the pulling hand, m.
    pub pull_shift_m: f64,
    /// With `--restore-after-coaching`: the largest distance in the
    /// surface's plane (x, y) over the period between the limit cycle
    /// before coaching and the one after coaching and settling, just
    /// before the restore, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub coached_distance_m: Option<f64>,
    /// With `--restore-after-coaching`: controller time of the restore, s
    /// (`null`: there was nothing to restore).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub restored_at_s: Option<f64>,
    /// With `--restore-after-coaching`: the same distance for the restored
    /// motion, `RESTORED_PERIODS` periods after the restore, m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub restored_distance_m: Option<f64>,
}

/// Samples of [`limit_cycle_xyz`] over a period.
const CYCLE_XYZ_SAMPLES: usize = 200;

/// The DMP's limit cycle (its first 3 DOFs: the tool position of a
/// task-space DMP), [`CYCLE_XYZ_SAMPLES`] samples from phase 0, settled
/// from phase 0 on a copy: two cycles are sampled at exactly the same
/// phases, whatever the phase of the DMP when each was taken.
pub(crate) fn limit_cycle_xyz(dmp: &perimo_dmp::PeriodicDmp) -> Vec<[f64; 3]> {
    let d = dmp.dof();
    let mut cyc = vec![0.0; CYCLE_XYZ_SAMPLES * d];
    let mut from_zero = dmp.clone();
    let _ = from_zero.set_phase(0.0);
    let _ = from_zero.limit_cycle(3, &mut cyc);
    cyc.chunks(d).map(|r| [r[0], r[1], r[2]]).collect()
}

/// The largest distance in the surface's plane (x, y: the DOFs the coach
/// changes and the restore brings back; z is the force law's) between two
/// limit cycles sampled at the same phases, m; NaN for cycles of
/// different lengths.
pub(crate) fn planar_distance(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    if a.len() != b.len() || a.is_empty() {
        return f64::NAN;
    }
    a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .fold(0.0, f64::max)
}

/// The oscillator is locked to the demonstration when its frequency is
/// within this fraction of the demonstrator's true frequency.
pub const DEMO_LOCK_TOLERANCE: f64 = 0.01;

/// How soon the robot was ready (issue 17; top-level keys of
/// `metrics.json`). A period holds the force when its mean |F − F_0| ≤
/// [`FORCE_TOLERANCE_N`] with contact ≥ [`CONTACT_TOLERANCE`]
/// ([`PeriodMetrics::within_force_tolerance`]); "and stays so" means every
/// later period of the same stretch does too. `null` where it never
/// happened or does not apply.
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct TaskMetrics {
    /// Periods of the demonstrator's wiping (its true phase / 2π, counted
    /// from the first demonstration sample; fractional) until the
    /// oscillator's frequency is within [`DEMO_LOCK_TOLERANCE`] (1 %) of the
    /// demonstrator's true instantaneous frequency (0.8 Hz ± 3 % drift) at
    /// every later demonstration sample until the demonstration ends.
    /// `null` without a demonstration, or if it was not within 1 % at the end.
    pub demo_periods_to_lock: Option<f64>,
    /// The index (from first contact, 0-based: the periods before it) of
    /// the first adaptation period that holds the force and from which every
    /// later adaptation period does (before the feed-forward check and
    /// coaching).
    pub periods_to_force_tolerance: Option<usize>,
    /// From the first demonstration sample to the start of that period, s.
    pub time_to_task_s: Option<f64>,
    /// Periods after coaching ended until one holds the force and every
    /// later one of the run does (0: the first period after coaching). The
    /// run goes on 3 periods after coaching, so this is 0, 1, 2 or `null`
    /// (no coaching, or not back in time).
    pub recovery_periods_after_coaching: Option<usize>,
    /// Peak force within 1 s of first contact, N (the same measurement as
    /// `final.first_contact_peak_force_n`, beside the other targets).
    pub first_contact_peak_n: Option<f64>,
    /// The largest `peak_force_n` of the periods after period 3 (index ≥ 4)
    /// of the adaptation and after coaching (not the feed-forward check's
    /// nor the coached periods), N.
    pub max_peak_after_period_3_n: Option<f64>,
}

/// When the stages after the adaptation began, s (`None`: not reached):
/// the feed-forward check (which the coaching follows), and the periods
/// after coaching.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct StageStarts {
    pub(crate) feed_forward_s: Option<f64>,
    pub(crate) after_coaching_s: Option<f64>,
}

/// One demonstration sample, for [`TaskMetrics::demo_periods_to_lock`]:
/// the demonstrator's periods since the first sample, and whether the
/// oscillator's frequency was then within [`DEMO_LOCK_TOLERANCE`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct DemoLockSample {
    pub(crate) periods: f64,
    pub(crate) locked: bool,
}

impl TaskMetrics {
    /// The figures of a run from its periods (`Trace::period_metrics`),
    /// when its stages began, its demonstration samples, when the first
    /// was taken (s) and the first contact's peak (N).
    pub(crate) fn of(
        periods: &[PeriodMetrics],
        stages: StageStarts,
        demo: &[DemoLockSample],
        first_demo_s: Option<f64>,
        first_contact_peak_n: Option<f64>,
    ) -> Self {
        let adaptation: Vec<&PeriodMetrics> = periods
            .iter()
            .filter(|p| stages.feed_forward_s.is_none_or(|t| p.start_s < t))
            .collect();
        let after_coaching: Vec<&PeriodMetrics> = match stages.after_coaching_s {
            Some(t) => periods.iter().filter(|p| p.start_s >= t).collect(),
            None => Vec::new(),
        };
        let k = PeriodWatch::of(adaptation.iter().copied()).periods_to_force_tolerance();
        let recovery = match stages.after_coaching_s {
            Some(_) => Settling::of(after_coaching.iter().map(|p| p.within_force_tolerance())),
            None => None,
        };
        let peaks = PeriodWatch::of(adaptation.iter().chain(&after_coaching).copied());
        Self {
            demo_periods_to_lock: Settling::of(demo.iter().map(|d| d.locked))
                .map(|i| demo[i].periods),
            periods_to_force_tolerance: k,
            time_to_task_s: k
                .zip(first_demo_s)
                .map(|(k, t0)| adaptation[k].start_s - t0),
            recovery_periods_after_coaching: recovery,
            first_contact_peak_n,
            max_peak_after_period_3_n: peaks.max_peak_after_period_3_n(),
        }
    }
}

/// Control step timing (`metrics.json`, `control_step_us`).
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct StepTiming {
    /// Median, µs.
    pub median: f64,
    /// 99th percentile, µs.
    pub p99: f64,
    /// Largest, µs.
    pub max: f64,
}

impl StepTiming {
    /// The median, p99 and largest of the step times `us` (sorted in place).
    pub(crate) fn of(us: &mut [f64]) -> Self {
        us.sort_by(f64::total_cmp);
        let pct = |p: f64| {
            if us.is_empty() {
                0.0
            } else {
                us[((us.len() - 1) as f64 * p) as usize]
            }
        };
        Self {
            median: pct(0.5),
            p99: pct(0.99),
            max: pct(1.0),
        }
    }
}

/// Everything `metrics.json` holds.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Metrics {
    /// Robot.
    pub robot: String,
    /// Surface.
    pub surface: String,
    /// Adaptation law.
    pub method: String,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Desired force, N.
    pub force_target_n: f64,
    /// True (mean) frequency of the demonstration, Hz.
    pub demo_frequency_hz: f64,
    /// Frequency the controller learned, Hz.
    pub learned_frequency_hz: f64,
    /// Seconds of demonstration until the frequency converged.
    pub demo_converged_s: f64,
    /// How soon the robot was ready: `demo_periods_to_lock`,
    /// `periods_to_force_tolerance`, `time_to_task_s`,
    /// `recovery_periods_after_coaching`, `first_contact_peak_n`,
    /// `max_peak_after_period_3_n` (top-level keys).
    #[serde(flatten)]
    pub task: TaskMetrics,
    /// Per period of adaptation.
    pub periods: Vec<PeriodMetrics>,
    /// The final figures.
    #[serde(rename = "final")]
    pub final_: FinalMetrics,
    /// Coaching.
    pub coaching: CoachingMetrics,
    /// Control steps that took longer than one control period.
    pub deadline_misses: u64,
    /// Control step timing.
    pub control_step_us: StepTiming,
    /// Every phase transition: (time s, from, to, reason).
    pub transitions: Vec<(f64, String, String, String)>,
    /// Log records dropped because the log queue was full.
    pub log_records_dropped: u64,
    /// Simulated seconds.
    pub simulated_s: f64,
    /// Wall-clock seconds of the run.
    pub wall_s: f64,
    /// Why the run ended early, if it did.
    pub aborted: Option<String>,
}

/// Per-step traces, and period bookkeeping.
#[derive(Debug, Default)]
pub(crate) struct Trace {
    pub(crate) time: Vec<f64>,
    pub(crate) force: Vec<f64>,
    pub(crate) desired: Vec<f64>,
    pub(crate) position: Vec<[f64; 3]>,
    pub(crate) phase: Vec<Phase>,
    pub(crate) phi: Vec<f64>,
    pub(crate) freq: Vec<f64>,
    pub(crate) contact: Vec<bool>,
    pub(crate) final_metrics: Option<(f64, f64, f64)>,
}

impl Trace {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn push(
        &mut self,
        t: f64,
        f: f64,
        f0: f64,
        p: [f64; 3],
        ph: Phase,
        phi: f64,
        hz: f64,
        contact: bool,
    ) {
        self.time.push(t);
        self.force.push(f);
        self.desired.push(f0);
        self.position.push(p);
        self.phase.push(ph);
        self.phi.push(phi);
        self.freq.push(hz);
        self.contact.push(contact);
    }

    /// (mean |e|, rms e, contact fraction, peak) over the samples `a..b`.
    pub(crate) fn window(&self, a: usize, b: usize) -> (f64, f64, f64, f64) {
        let n = (b - a).max(1) as f64;
        let (mut m, mut s, mut c, mut pk) = (0.0, 0.0, 0.0, 0.0f64);
        for k in a..b {
            let e = self.force[k] - self.desired[k];
            m += e.abs();
            s += e * e;
            c += f64::from(u8::from(self.contact[k]));
            pk = pk.max(self.force[k]);
        }
        (m / n, (s / n).sqrt(), c / n, pk)
    }

    pub(crate) fn last_period_metrics(&self, rate: f64, omega: f64) -> (f64, f64, f64) {
        let n = ((TAU / omega) * rate) as usize;
        let b = self.time.len();
        let a = b.saturating_sub(n);
        let w = self.window(a, b);
        (w.0, w.1, w.2)
    }

    pub(crate) fn mark_final(&mut self, rate: f64, omega: f64) {
        self.final_metrics = Some(self.last_period_metrics(rate, omega));
    }

    pub(crate) fn rms_after(&self, t0: f64) -> f64 {
        let a = self.time.partition_point(|&t| t < t0);
        self.window(a, self.time.len()).1
    }

    /// Splits the contact part of the run into DMP periods (by wraps of φ).
    pub(crate) fn period_metrics(&self) -> Vec<PeriodMetrics> {
        let start = self.phase.iter().position(|p| matches!(p, Phase::Adapt));
        let Some(start) = start else {
            return Vec::new();
        };
        let mut out = Vec::new();
        let mut a = start;
        for k in start + 1..self.phi.len() {
            if self.phi[k] < self.phi[k - 1] - 1.0 {
                let w = self.window(a, k);
                out.push(PeriodMetrics {
                    index: out.len(),
                    start_s: self.time[a],
                    phase: self.phase[k - 1].name().into(),
                    force_mean_error_n: w.0,
                    force_rms_error_n: w.1,
                    contact_fraction: w.2,
                    peak_force_n: w.3,
                });
                a = k;
            }
        }
        out
    }
}

/// Writes the summary table a person reads at the end of `perimo wipe`.
#[must_use]
pub fn summary_table(m: &Metrics, out_dir: Option<&Path>) -> String {
    let mut s = String::new();
    let f = &m.final_;
    s.push_str(&format!(
        "perimo wipe — {} on a {} surface, {} method, F0 = {} N, {} Hz\n",
        m.robot, m.surface, m.method, m.force_target_n, m.rate_hz
    ));
    s.push_str(&format!(
        "  demonstration      {:.3} Hz shown, {:.3} Hz learned (converged after {:.1} s)\n",
        m.demo_frequency_hz, m.learned_frequency_hz, m.demo_converged_s
    ));
    s.push_str(&format!(
        "  first contact      peak force {:.2} N ({:.1} x F0)\n",
        f.first_contact_peak_force_n,
        f.first_contact_peak_force_n / m.force_target_n
    ));
    let t = &m.task;
    let or_never = |v: Option<String>| v.unwrap_or_else(|| "never".into());
    s.push_str(&format!(
        "  time to task       oscillator within {:.0} % of the person's frequency: {}\n",
        100.0 * DEMO_LOCK_TOLERANCE,
        or_never(
            t.demo_periods_to_lock
                .map(|p| format!("after {p:.1} demonstration periods"))
        )
    ));
    s.push_str(&format!(
        "                     mean |F-F0| <= {FORCE_TOLERANCE_N} N with contact >= {:.0} % from period {} on, {} after the first demonstration sample\n",
        100.0 * CONTACT_TOLERANCE,
        or_never(t.periods_to_force_tolerance.map(|k| k.to_string())),
        or_never(t.time_to_task_s.map(|s| format!("{s:.1} s")))
    ));
    if !m.coaching.description.is_empty() {
        s.push_str(&format!(
            "                     back within it {} periods after coaching\n",
            or_never(t.recovery_periods_after_coaching.map(|k| k.to_string()))
        ));
    }
    s.push_str(&format!(
        "                     largest peak after period 3: {}\n",
        or_never(
            t.max_peak_after_period_3_n
                .map(|p| format!("{p:.2} N ({:.1} x F0)", p / m.force_target_n))
        )
    ));
    s.push_str("  period  mean|F-F0| N  rms N  contact %  peak N\n");
    let n = m.periods.len();
    for p in &m.periods {
        if p.index < 3 || p.index + 3 >= n || p.index % 5 == 0 {
            s.push_str(&format!(
                "  {:>6}  {:>11.3}  {:>5.3}  {:>9.1}  {:>6.2}  {}\n",
                p.index,
                p.force_mean_error_n,
                p.force_rms_error_n,
                100.0 * p.contact_fraction,
                p.peak_force_n,
                p.phase
            ));
        }
    }
    s.push_str(&format!(
        "  final              mean |F-F0| {:.3} N, RMS {:.3} N, contact {:.1} %\n",
        f.force_mean_error_n,
        f.force_rms_error_n,
        100.0 * f.contact_fraction
    ));
    s.push_str(&format!(
        "  feed-forward only  RMS {:.3} N (force feedback off after learning)\n",
        f.feedforward_only_force_rms_error_n
    ));
    if !m.coaching.description.is_empty() {
        let c = &m.coaching;
        s.push_str(&format!("  coaching           {}\n", c.description));
        s.push_str(&format!(
            "                     motion changed {:.1} mm inside the coached part of the period ({:.0} % of it), {:.1} mm outside\n",
            1e3 * c.change_inside_m,
            100.0 * c.coached_fraction,
            1e3 * c.change_outside_m
        ));
        if c.kind == "gesture" {
            s.push_str(&format!(
                "                     pull moved the motion {:.1} mm towards the coach; centre moved ({:.1}, {:.1}) mm; slowest {:.0} % of the learned frequency\n",
                1e3 * c.pull_shift_m,
                1e3 * c.goal_shift_m[0],
                1e3 * c.goal_shift_m[1],
                100.0 * c.slow_down_ratio
            ));
        }
        if let (Some(coached), Some(restored)) = (c.coached_distance_m, c.restored_distance_m) {
            s.push_str(&format!(
                "  original pattern   restored after coaching: {:.2} mm from the motion before coaching (coached: {:.1} mm; x-y, whole period)\n",
                1e3 * restored,
                1e3 * coached
            ));
        }
    }
    s.push_str(&format!(
        "  control step       median {:.2} us, p99 {:.2} us, max {:.1} us; {} deadline misses\n",
        m.control_step_us.median, m.control_step_us.p99, m.control_step_us.max, m.deadline_misses
    ));
    s.push_str(&format!(
        "  simulated {:.1} s in {:.1} s wall clock",
        m.simulated_s, m.wall_s
    ));
    if let Some(a) = &m.aborted {
        s.push_str(&format!("\n  ENDED EARLY: {a}"));
    }
    if let Some(d) = out_dir {
        s.push_str(&format!(
            "\n  wrote {0}/run.mcap, {0}/metrics.json, {0}/skill.json",
            d.display()
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn period(index: usize, mean: f64, peak: f64) -> PeriodMetrics {
        PeriodMetrics {
            index,
            start_s: 20.0 + index as f64,
            phase: "adapt".into(),
            force_mean_error_n: mean,
            force_rms_error_n: mean,
            contact_fraction: 1.0,
            peak_force_n: peak,
        }
    }

    /// Adaptation 0..=5 (in from 2, out at 3, in from 4), the feed-forward
    /// check 6, coached 7..=8 (peaks that do not count), after coaching
    /// 9..=11 (back from 10).
    #[test]
    fn task_metrics_split_the_run_by_its_stages() {
        let means = [2.0, 0.9, 0.3, 0.7, 0.4, 0.2, 1.5, 3.0, 2.0, 0.8, 0.3, 0.2];
        let peaks = [
            9.0, 8.0, 7.0, 6.5, 7.2, 6.4, 20.0, 30.0, 25.0, 8.5, 6.6, 6.3,
        ];
        let periods: Vec<_> = (0..12).map(|k| period(k, means[k], peaks[k])).collect();
        let stages = StageStarts {
            feed_forward_s: Some(26.0),
            after_coaching_s: Some(29.0),
        };
        let lock = |periods, locked| DemoLockSample { periods, locked };
        let demo = [
            lock(0.0, false),
            lock(1.0, true),
            lock(2.0, false),
            lock(3.5, true),
            lock(4.0, true),
        ];
        let t = TaskMetrics::of(&periods, stages, &demo, Some(0.5), Some(7.9));
        assert_eq!(t.demo_periods_to_lock, Some(3.5));
        assert_eq!(t.periods_to_force_tolerance, Some(4));
        assert_eq!(t.time_to_task_s, Some(23.5));
        assert_eq!(t.recovery_periods_after_coaching, Some(1));
        assert_eq!(t.first_contact_peak_n, Some(7.9));
        assert_eq!(t.max_peak_after_period_3_n, Some(8.5));
        // No coaching: the run ends after the feed-forward check.
        let t = TaskMetrics::of(
            &periods[..7],
            StageStarts {
                after_coaching_s: None,
                ..stages
            },
            &[],
            None,
            None,
        );
        assert_eq!(t.recovery_periods_after_coaching, None);
        assert_eq!(t.demo_periods_to_lock, None);
        assert_eq!(t.time_to_task_s, None); // no demonstration (a skill)
        assert_eq!(t.periods_to_force_tolerance, Some(4));
        assert_eq!(t.max_peak_after_period_3_n, Some(7.2));
        // Never within, and a run that ended while adapting.
        let t = TaskMetrics::of(
            &periods[..2],
            StageStarts::default(),
            &demo[..3],
            Some(0.0),
            None,
        );
        assert_eq!(
            (
                t.periods_to_force_tolerance,
                t.time_to_task_s,
                t.demo_periods_to_lock
            ),
            (None, None, None)
        );
    }
}
