//! Learning a periodic DMP from a demonstration (§2): streaming, sample by
//! sample, with the oscillator and the regression running together, or
//! offline from a recorded array or CSV file.

use crate::dmp::{DmpConfig, PeriodicDmp};
use crate::error::{DmpError, Result, all_finite, check_len, positive};
use crate::ilwr::{Ilwr, IlwrConfig};
use crate::oscillator::{AdaptiveOscillator, Bootstrap, OscillatorConfig};
use crate::skill::Skill;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use std::path::Path;

/// Which signal drives the [`AdaptiveOscillator`]; its phase is shared by all DOFs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DriveSignal {
    /// This DOF drives the oscillator (for a left–right wipe along x: 0).
    Dof(usize),
    /// The DOF with the largest variance, unless another DOF that moves
    /// (at least a tenth of its standard deviation) repeats 1.3–3.5 times
    /// more slowly: then that one, whose period is the motion's (a figure
    /// eight's wider side repeats twice per period); and a largest DOF
    /// that never repeats (a drift) gives way to the largest moving one
    /// that does. Offline, it is chosen
    /// from the whole recording. Streaming, the first
    /// [`LearnerConfig::drive_selection_s`] seconds only measure each DOF's
    /// variance; then the choice is made once the largest DOF's crossing
    /// detector has its period (and, when another DOF moves, theirs, for at
    /// most 8 of the largest's periods): nothing is learned before the
    /// oscillator has a period either way.
    LargestAmplitude,
}

/// How the velocity and acceleration of the demonstration that enter eq. (12)
/// are estimated online from the sampled positions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DerivativeFilter {
    /// A phase-locked adaptive Fourier series per DOF (eqs. (9)–(11) of each DOF,
    /// on the oscillator's phase), differentiated analytically:
    /// `ẏ = Ω Σ a (β_a cos aφ − α_a sin aφ)`, `ÿ = −Ω² Σ a² (α_a cos aφ + β_a sin aφ)`.
    /// No lag and no noise amplification; it passes the harmonics up to order
    /// `M` and rejects the rest (sensor noise included). The position fitted is
    /// the series' estimate too.
    FourierSeries,
    /// A critically damped second-order state-variable filter of the position
    /// with this cutoff (Hz): `x'' = ω_c² (y − x) − 2 ω_c x'`, giving `x, x', x''`.
    /// Lags by about `2/ω_c` s and attenuates the harmonics near the cutoff.
    StateVariable {
        /// Cutoff frequency, Hz.
        cutoff_hz: f64,
    },
}

/// Parameters of a [`Learner`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnerConfig {
    /// The DMP to learn (its DOF count is the demonstration's).
    pub dmp: DmpConfig,
    /// The frequency extractor.
    pub oscillator: OscillatorConfig,
    /// The regression.
    pub ilwr: IlwrConfig,
    /// Which signal drives the oscillator.
    pub drive: DriveSignal,
    /// Derivative estimator for eq. (12).
    pub derivatives: DerivativeFilter,
    /// Seconds of variance measurement before the drive DOF is chosen
    /// (streaming with [`DriveSignal::LargestAmplitude`] only).
    pub drive_selection_s: f64,
    /// Periods learned after the frequency has converged before
    /// [`Learner::ready`] says the skill is complete.
    pub min_learned_periods: u64,
    /// Smallest standard deviation of the drive DOF (in its units) that counts
    /// as motion: below it the oscillator is not run, so a demonstrator who
    /// stands still (or a sensor that only sees noise) teaches nothing.
    #[serde(default = "default_min_amplitude")]
    pub min_amplitude: f64,
}

fn default_min_amplitude() -> f64 {
    0.005
}

impl LearnerConfig {
    /// Defaults for `dof` DOFs and `n_kernels` kernels.
    #[must_use]
    pub fn new(dof: usize, n_kernels: usize) -> Self {
        Self {
            dmp: DmpConfig::new(dof, n_kernels),
            oscillator: OscillatorConfig::default(),
            ilwr: IlwrConfig::default(),
            drive: DriveSignal::LargestAmplitude,
            derivatives: DerivativeFilter::FourierSeries,
            drive_selection_s: 1.0,
            min_learned_periods: 1,
            min_amplitude: default_min_amplitude(),
        }
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<()> {
        self.dmp.validate()?;
        self.oscillator.validate()?;
        self.ilwr.validate()?;
        if let DriveSignal::Dof(d) = self.drive
            && d >= self.dmp.dof
        {
            return Err(DmpError::InvalidParameter {
                name: "drive",
                reason: format!("DOF {d} does not exist (dof = {})", self.dmp.dof),
            });
        }
        if let DerivativeFilter::StateVariable { cutoff_hz } = self.derivatives {
            positive("cutoff_hz", cutoff_hz)?;
        }
        crate::error::non_negative("drive_selection_s", self.drive_selection_s)?;
        crate::error::non_negative("min_amplitude", self.min_amplitude)?;
        Ok(())
    }
}

/// Streaming learner: feed one demonstration sample per call to
/// [`Learner::update`]; the oscillator extracts `Ω` and `φ`, and the regression
/// fits the DMP weights at that phase, as in the paper's online learning.
/// Allocation-free per sample after construction.
#[derive(Debug, Clone)]
pub struct Learner {
    cfg: LearnerConfig,
    osc: AdaptiveOscillator,
    dmp: PeriodicDmp,
    ilwr: Ilwr,
    order: usize,
    /// Per-DOF Fourier coefficients (dof × (M+1)) for the derivative filter.
    alpha: Vec<f64>,
    beta: Vec<f64>,
    /// State-variable filter state per DOF: x, x'.
    svf: Vec<[f64; 2]>,
    y: Vec<f64>,
    yd: Vec<f64>,
    ydd: Vec<f64>,
    last_sample: Vec<f64>,
    /// Running mean and variance per DOF (for the drive selection).
    mean: Vec<f64>,
    var: Vec<f64>,
    drive: Option<usize>,
    /// One crossing detector per DOF while the drive is being chosen, so
    /// the chosen one's oscillator starts with what its detector saw.
    boots: Vec<Bootstrap>,
    /// The drive choice's standard deviations and periods per DOF.
    std: Vec<f64>,
    periods: Vec<Option<f64>>,
    time: f64,
    was_bootstrapping: bool,
    converged_at: Option<f64>,
    periods_at_convergence: u64,
    samples: u64,
}

impl Learner {
    /// A learner with nothing learned yet.
    pub fn new(config: LearnerConfig) -> Result<Self> {
        config.validate()?;
        let d = config.dmp.dof;
        let m = config.oscillator.order + 1;
        let osc = AdaptiveOscillator::new(config.oscillator.clone())?;
        let dmp = PeriodicDmp::new(config.dmp.clone(), osc.frequency())?;
        let ilwr = Ilwr::for_dmp(&dmp, config.ilwr.clone())?;
        let drive = match config.drive {
            DriveSignal::Dof(i) => Some(i),
            DriveSignal::LargestAmplitude if config.drive_selection_s == 0.0 => Some(0),
            DriveSignal::LargestAmplitude => None,
        };
        Ok(Self {
            osc,
            dmp,
            ilwr,
            order: config.oscillator.order,
            alpha: vec![0.0; d * m],
            beta: vec![0.0; d * m],
            svf: vec![[0.0; 2]; d],
            y: vec![0.0; d],
            yd: vec![0.0; d],
            ydd: vec![0.0; d],
            last_sample: vec![0.0; d],
            mean: vec![0.0; d],
            var: vec![0.0; d],
            drive,
            boots: vec![Bootstrap::new(); d],
            std: vec![0.0; d],
            periods: vec![None; d],
            time: 0.0,
            was_bootstrapping: true,
            converged_at: None,
            periods_at_convergence: 0,
            samples: 0,
            cfg: config,
        })
    }

    /// The parameters.
    #[must_use]
    pub fn config(&self) -> &LearnerConfig {
        &self.cfg
    }

    /// Feeds one demonstration sample `y` (one value per DOF) taken `dt`
    /// seconds after the previous one. Bad input is rejected and changes nothing.
    pub fn update(&mut self, y: &[f64], dt: f64) -> Result<()> {
        let dof = self.cfg.dmp.dof;
        check_len("demonstration sample", dof, y.len())?;
        all_finite("demonstration sample", y)?;
        positive("dt", dt)?;
        self.time += dt;
        self.samples += 1;
        self.last_sample.copy_from_slice(y);
        // Running statistics (always, cheap).
        let n = self.samples as f64;
        for d in 0..dof {
            let delta = y[d] - self.mean[d];
            self.mean[d] += delta / n;
            self.var[d] += (delta * (y[d] - self.mean[d]) - self.var[d]) / n;
        }
        let Some(drive) = self.drive else {
            let cutoff = self.osc.config().max_frequency;
            for d in 0..dof {
                if self.var[d].sqrt() >= self.cfg.min_amplitude {
                    self.boots[d].feed(y[d], dt, cutoff);
                }
            }
            if self.time >= self.cfg.drive_selection_s
                && let Some(d) = self.choose_drive()
            {
                self.drive = Some(d);
                if self.boots[d].done() || self.var[d].sqrt() >= self.cfg.min_amplitude {
                    self.osc.adopt_bootstrap(self.boots[d]);
                }
            }
            return Ok(());
        };

        if self.osc.bootstrapping() && self.var[drive].sqrt() < self.cfg.min_amplitude {
            // No motion yet: nothing to learn from.
            return Ok(());
        }
        let phi = self.osc.phase();
        let omega = self.osc.frequency();
        if self.was_bootstrapping && !self.osc.bootstrapping() {
            // The oscillator has just been seeded: restart the fits.
            self.was_bootstrapping = false;
            self.alpha.iter_mut().for_each(|v| *v = 0.0);
            self.beta.iter_mut().for_each(|v| *v = 0.0);
            let m = self.order + 1;
            for d in 0..dof {
                self.alpha[d * m] = self.mean[d];
                self.svf[d] = [y[d], 0.0];
            }
            self.ilwr.reset();
            self.dmp.weights_mut().iter_mut().for_each(|w| *w = 0.0);
        }
        if !self.osc.bootstrapping() {
            self.estimate_derivatives(y, phi, omega, dt);
            self.dmp.set_frequency_immediate(omega)?;
            self.dmp.set_phase(phi)?;
            let m = self.order + 1;
            for d in 0..dof {
                // The goal is the mean of the motion: the series' a = 0 term.
                self.dmp.set_goal_dof_immediate(d, self.alpha[d * m]);
            }
            let (yy, yd, ydd) = (&self.y, &self.yd, &self.ydd);
            self.ilwr.update_imitation(&mut self.dmp, yy, yd, ydd)?;
        }
        self.osc.step(y[drive], dt)?;
        if self.converged_at.is_none() && self.osc.converged() {
            self.converged_at = Some(self.time);
            self.periods_at_convergence = self.osc.periods();
        }
        Ok(())
    }

    /// The drive DOF once it can be told ([`fundamental_dof`]): once the
    /// largest DOF's crossing detector has its period (until then the
    /// oscillator would only be bootstrapping: nothing is learned either
    /// way), and, when other DOFs move by [`FUNDAMENTAL_MIN_RATIO`] of it,
    /// theirs, or [`FUNDAMENTAL_WAIT_PERIODS`] of its periods have passed.
    /// Without a period after [`FUNDAMENTAL_MAX_WAIT_S`], the largest.
    fn choose_drive(&mut self) -> Option<usize> {
        for (s, v) in self.std.iter_mut().zip(&self.var) {
            *s = v.sqrt();
        }
        for (p, b) in self.periods.iter_mut().zip(&self.boots) {
            *p = b.period();
        }
        let (std, periods) = (&self.std, &self.periods);
        let top = argmax(std);
        let others = |d: usize| d != top && moving(std, top, d, self.cfg.min_amplitude);
        let Some(p_top) = periods[top] else {
            // No period on the largest DOF yet: it may be slower than the
            // others (then it comes), or not periodic at all (a drift):
            // after as long as a slower one would take, a moving DOF that
            // has a period drives ([`fundamental_dof`]).
            let shortest = (0..std.len())
                .filter(|&d| others(d))
                .filter_map(|d| periods[d])
                .fold(f64::INFINITY, f64::min);
            let waited = self.time - self.cfg.drive_selection_s;
            let late =
                waited >= FUNDAMENTAL_MAX_WAIT_S || waited >= FUNDAMENTAL_WAIT_PERIODS * shortest;
            return late.then(|| fundamental_dof(std, periods, self.cfg.min_amplitude));
        };
        let waiting = (0..std.len()).any(|d| others(d) && !self.boots[d].done());
        if waiting && self.time < self.cfg.drive_selection_s + FUNDAMENTAL_WAIT_PERIODS * p_top {
            return None;
        }
        Some(fundamental_dof(std, periods, self.cfg.min_amplitude))
    }

    fn estimate_derivatives(&mut self, y: &[f64], phi: f64, omega: f64, dt: f64) {
        let dof = self.cfg.dmp.dof;
        match self.cfg.derivatives {
            DerivativeFilter::FourierSeries => {
                let m = self.order + 1;
                let osc_cfg = self.osc.config();
                let eta = if osc_cfg.normalise {
                    osc_cfg.learning_rate * omega / TAU
                } else {
                    osc_cfg.learning_rate
                };
                let (s1, c1) = phi.sin_cos();
                for d in 0..dof {
                    let al = &mut self.alpha[d * m..(d + 1) * m];
                    let be = &mut self.beta[d * m..(d + 1) * m];
                    let (mut ca, mut sa) = (1.0, 0.0);
                    let (mut p, mut v, mut acc) = (0.0, 0.0, 0.0);
                    for a in 0..m {
                        let af = a as f64;
                        p += al[a] * ca + be[a] * sa;
                        v += af * (be[a] * ca - al[a] * sa);
                        acc -= af * af * (al[a] * ca + be[a] * sa);
                        let c_next = ca * c1 - sa * s1;
                        sa = sa * c1 + ca * s1;
                        ca = c_next;
                    }
                    let e = y[d] - p;
                    let (mut ca, mut sa) = (1.0, 0.0);
                    for a in 0..m {
                        al[a] += eta * dt * ca * e;
                        be[a] += eta * dt * sa * e;
                        let c_next = ca * c1 - sa * s1;
                        sa = sa * c1 + ca * s1;
                        ca = c_next;
                    }
                    self.y[d] = p;
                    self.yd[d] = omega * v;
                    self.ydd[d] = omega * omega * acc;
                }
            }
            DerivativeFilter::StateVariable { cutoff_hz } => {
                let wc = TAU * cutoff_hz;
                // Sub-steps keep the explicit filter stable for any sample rate.
                let sub = (dt * wc / 0.2).ceil().max(1.0) as usize;
                let h = dt / sub as f64;
                for d in 0..dof {
                    let [mut x, mut xd] = self.svf[d];
                    let mut xdd = 0.0;
                    for _ in 0..sub {
                        xdd = wc * wc * (y[d] - x) - 2.0 * wc * xd;
                        xd += h * xdd;
                        x += h * xd;
                    }
                    self.svf[d] = [x, xd];
                    self.y[d] = x;
                    self.yd[d] = xd;
                    self.ydd[d] = xdd;
                }
            }
        }
    }

    /// The filtered demonstration at the last sample: position, velocity and
    /// acceleration estimates that entered eq. (12).
    #[must_use]
    pub fn estimate(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.y, &self.yd, &self.ydd)
    }

    /// The oscillator.
    #[must_use]
    pub fn oscillator(&self) -> &AdaptiveOscillator {
        &self.osc
    }

    /// The DMP being learned.
    #[must_use]
    pub fn dmp(&self) -> &PeriodicDmp {
        &self.dmp
    }

    /// The regression.
    #[must_use]
    pub fn ilwr(&self) -> &Ilwr {
        &self.ilwr
    }

    /// The DOF that drives the oscillator, once chosen.
    #[must_use]
    pub fn drive_dof(&self) -> Option<usize> {
        self.drive
    }

    /// Frequency estimate, rad/s.
    #[must_use]
    pub fn frequency(&self) -> f64 {
        self.osc.frequency()
    }

    /// True once the oscillator's frequency has converged.
    #[must_use]
    pub fn converged(&self) -> bool {
        self.osc.converged()
    }

    /// Time (s from the first sample) at which the frequency first converged.
    #[must_use]
    pub fn converged_at(&self) -> Option<f64> {
        self.converged_at
    }

    /// Periods encoded since the frequency converged.
    #[must_use]
    pub fn learned_periods(&self) -> u64 {
        match self.converged_at {
            Some(_) => self.osc.periods() - self.periods_at_convergence,
            None => 0,
        }
    }

    /// True when the frequency has converged and at least
    /// `min_learned_periods` periods have been encoded since.
    #[must_use]
    pub fn ready(&self) -> bool {
        self.converged_at.is_some() && self.learned_periods() >= self.cfg.min_learned_periods
    }

    /// Seconds of demonstration seen.
    #[must_use]
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The skill learned so far. Its start state is the last estimated
    /// position and velocity at the current phase, so replay continues the
    /// demonstration smoothly.
    #[must_use]
    pub fn skill(&self) -> Skill {
        let omega = self.osc.frequency();
        let m = self.order + 1;
        let dof = self.cfg.dmp.dof;
        let goal = (0..dof).map(|d| self.alpha[d * m]).collect();
        let start_z = self.yd.iter().map(|v| v / omega).collect();
        Skill::from_parts(
            self.cfg.dmp.clone(),
            omega,
            goal,
            self.dmp.amplitude().to_vec(),
            self.dmp.weights().to_vec(),
            self.osc.phase(),
            self.y.clone(),
            start_z,
        )
    }
}

/// Offline, a demonstration whose frequency estimate moved by more than this
/// fraction over its last three periods without converging is reported as
/// a changing pace (the simulated person drifts by 3 % over 20 s).
const PACE_CHANGE: f64 = 0.03;

/// Another DOF counts for the choice of the drive when it moves by at least
/// this fraction of the largest one's standard deviation.
const FUNDAMENTAL_MIN_RATIO: f64 = 0.1;
/// The periods, as multiples of the largest DOF's, that make another DOF's
/// motion the fundamental of the largest's (2:1 and 3:1, with margin).
const FUNDAMENTAL_PERIOD_RATIO: [f64; 2] = [1.3, 3.5];
/// How long, in the largest DOF's periods after the drive selection time,
/// the learner waits for the other moving DOFs' periods (a 3:1 one needs
/// about 6 for its detector).
const FUNDAMENTAL_WAIT_PERIODS: f64 = 8.0;
/// How long after the drive selection time the learner waits for the
/// largest DOF's period before it takes that DOF anyway, s.
const FUNDAMENTAL_MAX_WAIT_S: f64 = 10.0;

/// DOF `d` moves enough to count for the drive choice: at least
/// [`FUNDAMENTAL_MIN_RATIO`] of the largest DOF `top`'s standard deviation,
/// and at least `min_amplitude`.
fn moving(std: &[f64], top: usize, d: usize, min_amplitude: f64) -> bool {
    std[d] >= FUNDAMENTAL_MIN_RATIO * std[top] && std[d] >= min_amplitude
}

/// The standard deviation of DOF `d` over the whole recording.
fn dof_std(demo: &Demonstration, d: usize) -> f64 {
    let n = demo.len() as f64;
    let mean = (0..demo.len()).map(|k| demo.sample(k)[d]).sum::<f64>() / n;
    let var = (0..demo.len())
        .map(|k| (demo.sample(k)[d] - mean).powi(2))
        .sum::<f64>()
        / n;
    var.sqrt()
}

/// The DOF that drives the oscillator: the one with the largest standard
/// deviation `std`, unless another moving DOF (at least
/// [`FUNDAMENTAL_MIN_RATIO`] of it) has a period (from its crossing
/// detector) 1.3–3.5 times the largest's, or the largest has none (it
/// drifted, it did not repeat) and another moving DOF has one. Then the
/// motion's period is that one's: a figure eight `x = a sin 2φ`,
/// `y = b sin φ` with `a > b` repeats once per period of y, and locked on x
/// the shared phase would run twice per period (0.8 Hz shown, 1.6 Hz
/// learned, y not reproducible); the longest such period drives.
fn fundamental_dof(std: &[f64], periods: &[Option<f64>], min_amplitude: f64) -> usize {
    let top = argmax(std);
    let moving = |d: usize| moving(std, top, d, min_amplitude);
    let Some(p_top) = periods.get(top).copied().flatten() else {
        // The largest DOF never repeated (a drift, a slow reach): the
        // largest moving DOF that does.
        return (0..std.len())
            .filter(|&d| moving(d) && periods.get(d).copied().flatten().is_some())
            .max_by(|&a, &b| std[a].total_cmp(&std[b]))
            .unwrap_or(top);
    };
    let [lo, hi] = FUNDAMENTAL_PERIOD_RATIO;
    let mut best = top;
    let mut best_period = p_top;
    for (d, p) in periods.iter().enumerate() {
        let Some(p) = *p else { continue };
        if d != top && moving(d) && (lo * p_top..=hi * p_top).contains(&p) && p > best_period {
            best = d;
            best_period = p;
        }
    }
    best
}

fn argmax(v: &[f64]) -> usize {
    let mut best = 0;
    for (i, &x) in v.iter().enumerate() {
        if x > v[best] {
            best = i;
        }
    }
    best
}

/// A recorded demonstration: sample times and positions.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    /// Sample times, s, strictly increasing.
    pub times: Vec<f64>,
    /// Positions, row-major: `positions[k * dof + d]`.
    pub positions: Vec<f64>,
    /// Number of DOFs.
    pub dof: usize,
    /// Column names from a CSV header, if there was one (without the time column).
    pub labels: Vec<String>,
}

impl Demonstration {
    /// Builds and validates a demonstration from arrays.
    pub fn new(times: Vec<f64>, positions: Vec<f64>, dof: usize) -> Result<Self> {
        let demo = Self {
            times,
            positions,
            dof,
            labels: Vec::new(),
        };
        demo.validate()?;
        Ok(demo)
    }

    /// Number of samples.
    #[must_use]
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// True when there are no samples.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Sample `k`.
    #[must_use]
    pub fn sample(&self, k: usize) -> &[f64] {
        &self.positions[k * self.dof..(k + 1) * self.dof]
    }

    /// Checks sizes, finiteness and that time increases.
    pub fn validate(&self) -> Result<()> {
        if self.dof == 0 {
            return Err(DmpError::Demonstration {
                reason: "no position columns".into(),
            });
        }
        if self.positions.len() != self.times.len() * self.dof {
            return Err(DmpError::SizeMismatch {
                what: "positions (samples × dof)",
                expected: self.times.len() * self.dof,
                got: self.positions.len(),
            });
        }
        if self.times.len() < 2 {
            return Err(DmpError::Demonstration {
                reason: format!("needs at least 2 samples, got {}", self.times.len()),
            });
        }
        all_finite("demonstration times", &self.times)?;
        all_finite("demonstration positions", &self.positions)?;
        if let Some(k) = self.times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(DmpError::Demonstration {
                reason: format!(
                    "time must increase: sample {} at {} s follows {} s",
                    k + 1,
                    self.times[k + 1],
                    self.times[k]
                ),
            });
        }
        Ok(())
    }

    /// Reads a CSV file: one row per sample, the first column time in seconds,
    /// then one column per DOF. Separators: comma, semicolon, tab or spaces.
    /// Blank lines and lines starting with `#` are skipped; a first row that is
    /// not numeric is taken as the header.
    pub fn from_csv(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| DmpError::Io {
            action: "reading",
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse_csv(&text, path)
    }

    /// Parses CSV text (see [`Demonstration::from_csv`]); `path` names it in errors.
    pub fn parse_csv(text: &str, path: &Path) -> Result<Self> {
        let err = |line: usize, reason: String| DmpError::Csv {
            path: path.to_path_buf(),
            line,
            reason,
        };
        let mut times = Vec::new();
        let mut positions = Vec::new();
        let mut labels = Vec::new();
        let mut cols: Option<usize> = None;
        for (i, raw) in text.lines().enumerate() {
            let line_no = i + 1;
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = line
                .split([',', ';', '\t', ' '])
                .filter(|f| !f.is_empty())
                .collect();
            let parsed: std::result::Result<Vec<f64>, _> =
                fields.iter().map(|f| f.parse::<f64>()).collect();
            match parsed {
                Err(_) if cols.is_none() && labels.is_empty() && times.is_empty() => {
                    if fields.len() < 2 {
                        return Err(err(
                            line_no,
                            "header needs a time column and at least one position column".into(),
                        ));
                    }
                    labels = fields[1..].iter().map(|s| s.to_string()).collect();
                    cols = Some(fields.len());
                }
                Err(_) => {
                    let bad = fields
                        .iter()
                        .find(|f| f.parse::<f64>().is_err())
                        .unwrap_or(&"");
                    return Err(err(line_no, format!("`{bad}` is not a number")));
                }
                Ok(values) => {
                    let n = *cols.get_or_insert(values.len());
                    if values.len() != n {
                        return Err(err(
                            line_no,
                            format!("expected {n} columns, got {}", values.len()),
                        ));
                    }
                    if n < 2 {
                        return Err(err(
                            line_no,
                            "needs a time column and at least one position column".into(),
                        ));
                    }
                    if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                        return Err(err(line_no, format!("non-finite value {v}")));
                    }
                    if let Some(&last) = times.last()
                        && values[0] <= last
                    {
                        return Err(err(
                            line_no,
                            format!("time {} does not increase (previous {last})", values[0]),
                        ));
                    }
                    times.push(values[0]);
                    positions.extend_from_slice(&values[1..]);
                }
            }
        }
        let dof = cols.unwrap_or(0).saturating_sub(1);
        if times.len() < 2 {
            return Err(err(
                text.lines().count().max(1),
                format!("needs at least 2 samples, got {}", times.len()),
            ));
        }
        let demo = Self {
            times,
            positions,
            dof,
            labels,
        };
        demo.validate()?;
        Ok(demo)
    }
}

/// What offline learning found.
#[derive(Debug, Clone)]
pub struct LearnReport {
    /// The learned skill.
    pub skill: Skill,
    /// Frequency found, Hz.
    pub frequency_hz: f64,
    /// Seconds of demonstration until the frequency converged.
    pub converged_at_s: f64,
    /// The DOF that drove the oscillator.
    pub drive_dof: usize,
    /// RMS difference, per DOF, between the last period of the demonstration
    /// and the learned DMP's limit cycle at the oscillator's phase.
    pub reconstruction_rms: Vec<f64>,
}

/// Learns a skill offline from a whole recording: the samples are streamed
/// through a [`Learner`] in order. With [`DriveSignal::LargestAmplitude`] the
/// drive DOF is chosen from the variance of the whole recording.
pub fn learn_offline(demo: &Demonstration, config: &LearnerConfig) -> Result<LearnReport> {
    demo.validate()?;
    check_len("demonstration dof", config.dmp.dof, demo.dof)?;
    let mut cfg = config.clone();
    if cfg.drive == DriveSignal::LargestAmplitude {
        // The whole recording's spread and each DOF's period (the
        // streaming learner's crossing detector run over it).
        let cutoff = cfg.oscillator.max_frequency;
        let period = |d: usize| {
            let mut boot = Bootstrap::new();
            for k in 1..demo.len() {
                boot.feed(demo.sample(k)[d], demo.times[k] - demo.times[k - 1], cutoff);
                if boot.done() {
                    break;
                }
            }
            boot.period()
        };
        let std: Vec<f64> = (0..demo.dof).map(|d| dof_std(demo, d)).collect();
        let periods: Vec<Option<f64>> = (0..demo.dof).map(period).collect();
        cfg.drive = DriveSignal::Dof(fundamental_dof(&std, &periods, cfg.min_amplitude));
    }
    let mut learner = Learner::new(cfg)?;
    let mut phases = Vec::with_capacity(demo.len());
    let mut estimates = Vec::with_capacity(demo.len());
    for k in 0..demo.len() {
        let dt = if k == 0 {
            demo.times[1] - demo.times[0]
        } else {
            demo.times[k] - demo.times[k - 1]
        };
        phases.push(learner.oscillator().phase());
        learner.update(demo.sample(k), dt)?;
        estimates.push(learner.oscillator().frequency_hz());
    }
    let Some(converged_at_s) = learner.converged_at() else {
        let drive = learner.drive_dof().unwrap_or(0);
        let std = dof_std(demo, drive);
        if std < learner.config().min_amplitude {
            return Err(DmpError::Demonstration {
                reason: format!(
                    "nothing moved enough to learn from: the largest motion (DOF {drive}) has a \
                     standard deviation of {std:.3e}, below min_amplitude = {:.3e} (in the \
                     recording's units)",
                    learner.config().min_amplitude
                ),
            });
        }
        // A pace that kept changing (the estimate followed it over the last
        // three periods) is not helped by a longer recording.
        let now = learner.oscillator().frequency_hz();
        let t_end = demo.times[demo.len() - 1];
        let window = (3.0 / now).max(2.0);
        let then = (0..demo.len())
            .rev()
            .find(|&k| t_end - demo.times[k] >= window)
            .map(|k| estimates[k]);
        if let Some(then) = then
            && !learner.oscillator().bootstrapping()
            && (now - then).abs() > PACE_CHANGE * now
        {
            return Err(DmpError::Demonstration {
                reason: format!(
                    "the frequency did not converge in {:.1} s of demonstration: the pace kept \
                     changing, from {then:.3} to {now:.3} Hz over the last {window:.1} s; \
                     demonstrate at a steady pace",
                    learner.time()
                ),
            });
        }
        return Err(DmpError::Demonstration {
            reason: format!(
                "the frequency did not converge in {:.1} s of demonstration (estimate {:.3} Hz); record more periods",
                learner.time(),
                learner.oscillator().frequency_hz()
            ),
        });
    };
    let mut skill = learner.skill();
    // Offline the whole recording is known: the frequency is the
    // oscillator's mean over the part after convergence, its phase advance
    // over the time (the lock makes it the demonstration's), which the
    // ripple of (7) within a period does not move. The instantaneous Ω at
    // the end is off by up to 0.2 %, and the DMP's α_z β_z turns a fit over
    // many periods at a frequency 0.01 % off into a start transient.
    let t0 = demo.times[0];
    if let Some(k0) = (0..demo.len()).find(|&k| demo.times[k] - t0 >= converged_at_s) {
        let span = demo.times[demo.len() - 1] - demo.times[k0];
        if span >= TAU / skill.frequency {
            let advance: f64 = phases[k0..]
                .windows(2)
                .map(|w| {
                    (w[1] - w[0] + std::f64::consts::PI).rem_euclid(TAU) - std::f64::consts::PI
                })
                .sum();
            // `phases[k]` is the phase before sample k: the advance runs
            // from sample k0 to the last sample.
            if advance.is_finite() && advance > 0.0 {
                skill.frequency = advance / span;
            }
        }
    }
    // Reconstruction: last period of the demonstration against the limit cycle.
    let dmp = skill.to_dmp()?;
    let samples = 512;
    let mut cycle = vec![0.0; samples * demo.dof];
    dmp.limit_cycle(3, &mut cycle)?;
    let period = TAU / skill.frequency;
    let t_end = *demo.times.last().expect("validated: at least 2 samples");
    let mut sq = vec![0.0; demo.dof];
    let mut count = 0usize;
    for k in (0..demo.len()).rev() {
        if t_end - demo.times[k] > period {
            break;
        }
        let pos = phases[k] / TAU * samples as f64;
        let i0 = (pos.floor() as usize) % samples;
        let i1 = (i0 + 1) % samples;
        let frac = pos - pos.floor();
        for d in 0..demo.dof {
            let c = cycle[i0 * demo.dof + d] * (1.0 - frac) + cycle[i1 * demo.dof + d] * frac;
            sq[d] += (c - demo.sample(k)[d]).powi(2);
        }
        count += 1;
    }
    let reconstruction_rms = sq
        .iter()
        .map(|s| (s / count.max(1) as f64).sqrt())
        .collect();
    Ok(LearnReport {
        frequency_hz: skill.frequency / TAU,
        converged_at_s,
        drive_dof: learner.drive_dof().unwrap_or(0),
        reconstruction_rms,
        skill,
    })
}
