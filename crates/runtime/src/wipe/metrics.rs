//! What a `wipe` run measures: `metrics.json`'s types, the per-step
//! [`Trace`] they are computed from, and the summary table.

use perimo_controller::Phase;
use serde::Serialize;
use std::f64::consts::TAU;
use std::path::Path;

/// Metrics of one period of adaptation (`metrics.json`, `periods`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PeriodMetrics {
    /// Period index from first contact.
    pub index: usize,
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
