//! Adaptive frequency oscillator with an adaptive Fourier series, eqs. (6)–(11)
//! (Petrič et al. 2011, as used by Gams et al. 2016 §2.1).

use crate::error::{DmpError, Result, finite, non_negative, positive};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// Parameters of an [`AdaptiveOscillator`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OscillatorConfig {
    /// Coupling strength `K` of eqs. (6)–(7) (per period when
    /// [`OscillatorConfig::normalise`] is on, 1/s otherwise).
    pub coupling_strength: f64,
    /// Learning constant `η` of eqs. (10)–(11) (per period when
    /// [`OscillatorConfig::normalise`] is on, 1/s otherwise).
    pub learning_rate: f64,
    /// Order `M` of the Fourier series (9): harmonics `a = 0..=M`.
    pub order: usize,
    /// Initial frequency estimate `Ω(0)`, rad/s.
    pub initial_frequency: f64,
    /// Lowest frequency the estimate may take, rad/s.
    pub min_frequency: f64,
    /// Highest frequency the estimate may take, rad/s.
    pub max_frequency: f64,
    /// Longest Euler sub-step, s. A call to [`AdaptiveOscillator::step`] with a
    /// longer `dt` (a 100 Hz motion-capture sample, say) is integrated in
    /// `ceil(dt / max_substep)` equal sub-steps, holding the input constant.
    pub max_substep: f64,
    /// Converged when `Ω` stays within this fraction over a period (its
    /// range within the period, relative to its value at the period's end).
    pub convergence_tolerance: f64,
    /// ... for this many consecutive periods.
    pub convergence_periods: usize,
    /// Make `K` and `η` independent of the signal's units and frequency:
    /// the error `e_o` of eq. (8) that drives (6)–(7) is divided by a running
    /// estimate of the input's amplitude, and `K`, `η` are taken per period
    /// (multiplied by `Ω / 2π`; in (7) also by [`FREQUENCY_COUPLING`] `Ω`),
    /// so the lock-in takes the same number of
    /// periods at 0.3 Hz as at 2 Hz and the same for metres or radians. The
    /// Fourier coefficients stay in the signal's units. With `false` the
    /// equations are used exactly as printed (`K`, `η` in 1/s).
    pub normalise: bool,
    /// Seed `Ω` from the signal before adapting it. The oscillator of eqs.
    /// (6)–(11) is a local method: started far from the true frequency it can
    /// lock to a harmonic or run into the frequency limits. With `bootstrap`,
    /// the first periods of the input are watched by a peak-tracking crossing
    /// detector (hysteresis at ±30 % of the tracked amplitude). The half
    /// period between two crossings of the band (one up, one down, at a
    /// steady envelope) seeds `Ω`; the crossing seeds `φ`, and the series is
    /// reset to the tracked mean and the fundamental at that phase, so `ŷ`
    /// starts near the input. Then eqs. (6)–(11) run, the gain of (7) ramped
    /// from 0 over the first period. With `false`, `Ω` starts at
    /// `initial_frequency` and adapts from the first sample, as in the paper.
    pub bootstrap: bool,
}

impl Default for OscillatorConfig {
    fn default() -> Self {
        Self {
            coupling_strength: 5.0,
            learning_rate: 2.0,
            order: 10,
            initial_frequency: TAU * 1.0,
            min_frequency: TAU * 0.1,
            max_frequency: TAU * 5.0,
            max_substep: 1e-3,
            convergence_tolerance: 0.02,
            convergence_periods: 2,
            normalise: true,
            bootstrap: true,
        }
    }
}

impl OscillatorConfig {
    /// Checks every parameter, naming the first that is wrong.
    pub fn validate(&self) -> Result<()> {
        non_negative("coupling_strength", self.coupling_strength)?;
        non_negative("learning_rate", self.learning_rate)?;
        positive("min_frequency", self.min_frequency)?;
        positive("max_frequency", self.max_frequency)?;
        positive("max_substep", self.max_substep)?;
        positive("convergence_tolerance", self.convergence_tolerance)?;
        if self.order == 0 || self.order > 64 {
            // Order 0 leaves only the mean a_0 of (9): no harmonic whose
            // phase the oscillator could lock to.
            return Err(DmpError::InvalidParameter {
                name: "order",
                reason: format!("must be 1 to 64 harmonics, got {}", self.order),
            });
        }
        if self.min_frequency >= self.max_frequency {
            return Err(DmpError::InvalidParameter {
                name: "min_frequency",
                reason: format!(
                    "must be below max_frequency ({} >= {})",
                    self.min_frequency, self.max_frequency
                ),
            });
        }
        finite("initial_frequency", self.initial_frequency)?;
        if !(self.min_frequency..=self.max_frequency).contains(&self.initial_frequency) {
            return Err(DmpError::InvalidParameter {
                name: "initial_frequency",
                reason: format!(
                    "{} rad/s is outside [{}, {}]",
                    self.initial_frequency, self.min_frequency, self.max_frequency
                ),
            });
        }
        if self.convergence_periods == 0 {
            return Err(DmpError::InvalidParameter {
                name: "convergence_periods",
                reason: "must be at least 1".into(),
            });
        }
        Ok(())
    }
}

/// Extracts the frequency and phase of a periodic signal online.
///
/// ```text
/// φ̇  = Ω − K e_o sin φ                    (6)
/// Ω̇  = −K e_o sin φ                       (7)
/// e_o = y_demo − ŷ                          (8)
/// ŷ  = Σ_{a=0..M} α_a cos(aφ) + β_a sin(aφ) (9)
/// α̇_a = η cos(aφ) e_o,  β̇_a = η sin(aφ) e_o (10), (11)
/// ```
///
/// Integrated with explicit Euler at the call rate, in sub-steps no longer than
/// [`OscillatorConfig::max_substep`]. `Ω` is clamped to the configured range.
/// The harmonics `cos(aφ), sin(aφ)` come from one `sin_cos` per sub-step by the
/// angle-addition recurrence, so a step allocates nothing.
///
/// For a multi-DOF demonstration one signal drives the oscillator (see
/// [`crate::DriveSignal`]); the phase it produces is shared by all DOFs.
///
/// # Example
/// ```
/// use perimo_dmp::{AdaptiveOscillator, OscillatorConfig};
/// let mut osc = AdaptiveOscillator::new(OscillatorConfig::default()).unwrap();
/// let f = 0.8; // Hz
/// let dt = 0.002;
/// for k in 0..20_000 {
///     let t = k as f64 * dt;
///     osc.step((std::f64::consts::TAU * f * t).sin(), dt).unwrap();
/// }
/// assert!((osc.frequency_hz() - f).abs() / f < 0.01);
/// ```
#[derive(Debug, Clone)]
pub struct AdaptiveOscillator {
    cfg: OscillatorConfig,
    phi: f64,
    omega: f64,
    alpha: Vec<f64>,
    beta: Vec<f64>,
    estimate: f64,
    error: f64,
    scale: f64,
    periods: u64,
    omega_at_last_wrap: f64,
    /// Running mean square of the normalised error `ê` over about a period.
    residual_ms: f64,
    /// Lowest and highest `Ω` since the last wrap.
    omega_range: [f64; 2],
    calm_periods: usize,
    converged: bool,
    boot: Bootstrap,
    /// Seconds since the bootstrap seeded `Ω`, for the ramp of (7)'s gain.
    since_seed: f64,
}

/// Peak-tracking crossing detector that seeds `Ω` and `φ` (see
/// `OscillatorConfig::bootstrap`). It also runs outside an oscillator: the
/// [`crate::Learner`] watches every DOF with one while it measures which
/// drives, and hands the chosen one to its oscillator.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Bootstrap {
    started: bool,
    done: bool,
    t: f64,
    hi: f64,
    lo: f64,
    /// +1 after an upward crossing of the hysteresis band, −1 after a
    /// downward one, 0 before the first.
    side: i8,
    crossings: u32,
    /// Times of the last two crossings (the latest last).
    last_crossings: [f64; 2],
    span_at_crossing: f64,
    lp: [f64; 2],
    /// The seed once found: period (s), the signal's phase at the last
    /// crossing (rad, its fundamental as `sin`), the time since then (s),
    /// mean and amplitude.
    seed: Option<Seed>,
}

/// What [`Bootstrap`] found.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Seed {
    period: f64,
    phase_at_crossing: f64,
    since_crossing: f64,
    mean: f64,
    amplitude: f64,
}

/// With [`OscillatorConfig::normalise`], eq. (7) is taken per period like
/// (6): `Ω̇ = −K (Ω/2π) · c Ω · ê sin φ` with this `c`, so that `Ω` changes
/// by the same fraction per period at any frequency. With `K Ω/2π` alone,
/// as for (6), (7) was five times weaker at 0.8 Hz than at 4 Hz, and `Ω`
/// lagged a drifting person by about 1.4 s whatever `K` (1.1–1.3 % behind
/// the simulated person's 3 % drift). Streaming a person drifting 3 % over
/// 20 s (0.5, 0.8 and 1.2 Hz, four drift phases, a sine and a stroke with a
/// second harmonic; `tests/lock_time.rs`): at `c` = 0.7 `Ω` rang by ±5 %
/// for three periods after the seed (locked in 4.1–6.5 periods at 0.8 Hz),
/// at 0.35 it lagged the 0.5 Hz person by more than 1 % (never locked in
/// three of the eight), at 0.5 it locked in 3.0–6.0 periods at 0.8 Hz and
/// 3.4–7.9 at 0.5 Hz.
pub const FREQUENCY_COUPLING: f64 = 0.5;

/// The normalised residual (RMS of `ê` over about a period) up to which (7)
/// takes the whole [`FREQUENCY_COUPLING`]; above it the gain falls in
/// proportion, down to half, so a noisy input moves `Ω` less. The
/// simulated person (1 mm
/// of noise on a ±8 cm stroke, sampled at 120 Hz) leaves 0.025–0.06 once
/// locked, a 3-harmonic signal with 5 % noise about 0.1: at the whole gain
/// that one's `Ω` wandered by up to 1.7 % (0.6–2 Hz), at half it stays
/// within 0.9 % (`tests/oscillator.rs`). Without the floor of a half, a
/// 30 % step of frequency (1.2 to 0.84 Hz) left a residual that held the
/// gain low and `Ω` 9.9 % off 20 periods later.
pub const RESIDUAL_REFERENCE: f64 = 0.05;

/// The hysteresis band of the crossing detector, as a fraction of the
/// tracked half-span.
const BOOT_BAND: f64 = 0.3;

impl Bootstrap {
    /// A detector that has not seen a sample.
    pub(crate) fn new() -> Self {
        Self::default()
    }

    /// Feeds one sample. Once a period between two crossings of the band
    /// the same way at a steady envelope has been seen, the seed is kept (see
    /// [`Bootstrap::seed`]) and `done` is set.
    pub(crate) fn feed(&mut self, y_raw: f64, dt: f64, cutoff: f64) {
        const DECAY_S: f64 = 10.0;
        if self.done {
            if let Some(s) = &mut self.seed {
                s.since_crossing += dt;
            }
            return;
        }
        if !self.started {
            self.started = true;
            self.hi = y_raw;
            self.lo = y_raw;
            self.lp = [y_raw, y_raw];
        }
        // Two cascaded first-order low-passes at the highest allowed frequency:
        // the detector needs the fundamental only, not the sensor noise.
        let a = 1.0 - (-cutoff * dt).exp();
        self.lp[0] += a * (y_raw - self.lp[0]);
        self.lp[1] += a * (self.lp[0] - self.lp[1]);
        let y = self.lp[1];
        self.t += dt;
        let span = self.hi - self.lo;
        self.hi = y.max(self.hi - span * dt / DECAY_S);
        self.lo = y.min(self.lo + span * dt / DECAY_S);
        let mid = 0.5 * (self.hi + self.lo);
        let band = BOOT_BAND * 0.5 * (self.hi - self.lo);
        if band <= 0.0 {
            return;
        }
        let side = if y > mid + band {
            1
        } else if y < mid - band {
            -1
        } else {
            return;
        };
        if side == self.side {
            return;
        }
        let first = self.side == 0;
        self.side = side;
        if first {
            // The first excursion only arms the detector.
            return;
        }
        // A crossing seen while the envelope was still growing is not to be
        // trusted (the first swings, noise on a small band): start over.
        let span = self.hi - self.lo;
        if span > 1.2 * self.span_at_crossing {
            self.crossings = 0;
        }
        self.span_at_crossing = span;
        self.crossings += 1;
        // One period: from the crossing before last, the same way (an up and
        // a down crossing are half a period apart only for a symmetric stroke).
        let period = self.t - self.last_crossings[0];
        self.last_crossings = [self.last_crossings[1], self.t];
        if self.crossings >= 3 {
            // The low-passes delay the fundamental by 2 atan(Ω/ω_c); the band
            // is crossed asin(0.3) after the mid-line.
            let omega = TAU / period;
            let lag = 2.0 * (omega / cutoff).atan();
            let gain = 1.0 / (1.0 + (omega / cutoff).powi(2));
            let up = if side > 0 { 0.0 } else { std::f64::consts::PI };
            self.seed = Some(Seed {
                period,
                phase_at_crossing: up + BOOT_BAND.asin() + lag,
                since_crossing: 0.0,
                mean: mid,
                amplitude: 0.5 * span / gain,
            });
            self.done = true;
        }
    }

    /// True once a seed was found.
    pub(crate) fn done(&self) -> bool {
        self.done
    }

    /// The period found (s), until an oscillator takes the seed.
    pub(crate) fn period(&self) -> Option<f64> {
        self.seed.map(|s| s.period)
    }
}

impl AdaptiveOscillator {
    /// A new oscillator at phase 0, frequency `initial_frequency`, all
    /// Fourier coefficients 0.
    pub fn new(config: OscillatorConfig) -> Result<Self> {
        config.validate()?;
        let m = config.order + 1;
        Ok(Self {
            phi: 0.0,
            omega: config.initial_frequency,
            alpha: vec![0.0; m],
            beta: vec![0.0; m],
            estimate: 0.0,
            error: 0.0,
            scale: 0.0,
            periods: 0,
            omega_at_last_wrap: config.initial_frequency,
            omega_range: [config.initial_frequency; 2],
            residual_ms: 0.0,
            calm_periods: 0,
            converged: false,
            boot: Bootstrap {
                done: !config.bootstrap,
                ..Bootstrap::default()
            },
            since_seed: 0.0,
            cfg: config,
        })
    }

    /// The parameters.
    #[must_use]
    pub fn config(&self) -> &OscillatorConfig {
        &self.cfg
    }

    /// Advances by `dt` seconds with input `y_demo`. Non-finite input or a
    /// non-positive `dt` is rejected and leaves the state unchanged.
    pub fn step(&mut self, y_demo: f64, dt: f64) -> Result<()> {
        finite("y_demo", y_demo)?;
        positive("dt", dt)?;
        if !self.boot.done {
            self.boot.feed(y_demo, dt, self.cfg.max_frequency);
            self.seed_from_bootstrap();
        }
        let n = (dt / self.cfg.max_substep).ceil().clamp(1.0, 1e6) as usize;
        let h = dt / n as f64;
        for _ in 0..n {
            self.substep(y_demo, h);
        }
        Ok(())
    }

    /// Takes over a detector that watched this oscillator's input from its
    /// first sample (the learner's, while it chose the drive DOF); seeds
    /// at once if it has found the period already.
    pub(crate) fn adopt_bootstrap(&mut self, boot: Bootstrap) {
        if !self.cfg.bootstrap || self.boot.done {
            return;
        }
        self.boot = boot;
        self.seed_from_bootstrap();
    }

    /// When the detector has just found the period: `Ω` from it, and `φ`
    /// and the series' mean and fundamental from the crossing, so that
    /// `ŷ` starts close to the input and eqs. (6)–(11) run from there. The
    /// series' fundamental is put in `cos φ`, where the coupling (6)–(7)
    /// holds it (its `sin φ` part gives no coupling).
    fn seed_from_bootstrap(&mut self) {
        let Some(seed) = self.boot.seed.take() else {
            return;
        };
        self.omega = (TAU / seed.period).clamp(self.cfg.min_frequency, self.cfg.max_frequency);
        self.omega_at_last_wrap = self.omega;
        self.omega_range = [self.omega; 2];
        self.alpha.iter_mut().for_each(|a| *a = 0.0);
        self.beta.iter_mut().for_each(|b| *b = 0.0);
        self.alpha[0] = seed.mean;
        self.alpha[1] = seed.amplitude;
        self.scale = seed.amplitude;
        // The input is mean + A sin θ = mean + A cos(θ − π/2).
        let theta = seed.phase_at_crossing + self.omega * seed.since_crossing;
        self.phi = (theta - 0.5 * std::f64::consts::PI).rem_euclid(TAU);
        self.calm_periods = 0;
        self.converged = false;
        self.since_seed = 0.0;
    }

    /// True while the bootstrap is still looking for the first periods.
    #[must_use]
    pub fn bootstrapping(&self) -> bool {
        !self.boot.done
    }

    fn substep(&mut self, y: f64, h: f64) {
        let (s1, c1) = self.phi.sin_cos();
        // ŷ, eq. (9), with cos(aφ), sin(aφ) by recurrence.
        let (mut ca, mut sa) = (1.0, 0.0);
        let mut yhat = 0.0;
        for (a, b) in self.alpha.iter().zip(&self.beta) {
            yhat += a * ca + b * sa;
            let c_next = ca * c1 - sa * s1;
            sa = sa * c1 + ca * s1;
            ca = c_next;
        }
        let e = y - yhat; // eq. (8)
        self.estimate = yhat;
        self.error = e;
        // Running amplitude of the oscillating part, for the normalisation.
        let dev = (y - self.alpha[0]).abs();
        if self.scale == 0.0 {
            self.scale = dev;
        }
        let rate = (h * 0.5 * self.omega / TAU).min(1.0);
        self.scale += rate * (dev - self.scale);
        let en = if self.cfg.normalise {
            // The floor keeps a constant input from dividing by zero.
            e / self.scale.max(1e-9 * (1.0 + self.alpha[0].abs()))
        } else {
            e
        };
        if self.boot.done {
            let r = (h * self.omega / TAU).min(1.0);
            self.residual_ms += r * (en * en - self.residual_ms);
        }
        // During the bootstrap Ω is held; the phase and series still run.
        let k = if !self.boot.done {
            0.0
        } else if self.cfg.normalise {
            self.cfg.coupling_strength * self.omega / TAU
        } else {
            self.cfg.coupling_strength
        };
        // (7) per period: Ω changes by the same fraction per period at any
        // frequency (`K f · FREQUENCY_COUPLING Ω`, see the constant), its
        // gain ramped in over the first period after the seed and lowered
        // for a noisy input (`RESIDUAL_REFERENCE`).
        self.since_seed += h;
        let ramp = if self.cfg.bootstrap {
            (self.since_seed * self.omega / TAU).min(1.0)
        } else {
            1.0
        };
        let k_omega = if self.cfg.normalise {
            ramp * k * FREQUENCY_COUPLING * self.noise_factor() * self.omega
        } else {
            k
        };
        let dphi = self.omega - k * en * s1; // (6)
        let domega = -k_omega * en * s1; // (7)
        let eta = if self.cfg.normalise {
            self.cfg.learning_rate * self.omega / TAU
        } else {
            self.cfg.learning_rate
        } * h
            * e;
        let (mut ca, mut sa) = (1.0, 0.0);
        for (a, b) in self.alpha.iter_mut().zip(self.beta.iter_mut()) {
            *a += eta * ca; // (10)
            *b += eta * sa; // (11)
            let c_next = ca * c1 - sa * s1;
            sa = sa * c1 + ca * s1;
            ca = c_next;
        }
        self.omega =
            (self.omega + h * domega).clamp(self.cfg.min_frequency, self.cfg.max_frequency);
        self.omega_range = [
            self.omega_range[0].min(self.omega),
            self.omega_range[1].max(self.omega),
        ];
        self.phi += h * dphi;
        if self.phi >= TAU {
            self.phi -= TAU * (self.phi / TAU).floor();
            self.on_period();
        } else if self.phi < 0.0 {
            self.phi -= TAU * (self.phi / TAU).floor();
        }
    }

    fn on_period(&mut self) {
        self.periods += 1;
        // How far Ω moved within the period, not only between its ends: a
        // ringing after the seed can end a period where it began.
        let [lo, hi] = self.omega_range;
        let change = (hi - lo).max((self.omega - self.omega_at_last_wrap).abs()) / self.omega;
        self.omega_at_last_wrap = self.omega;
        self.omega_range = [self.omega; 2];
        let pinned = self.omega <= self.cfg.min_frequency || self.omega >= self.cfg.max_frequency;
        if self.boot.done && !pinned && change < self.cfg.convergence_tolerance {
            self.calm_periods += 1;
        } else {
            self.calm_periods = 0;
        }
        self.converged = self.calm_periods >= self.cfg.convergence_periods;
    }

    /// Phase `φ` in `[0, 2π)`, rad.
    #[must_use]
    pub fn phase(&self) -> f64 {
        self.phi
    }

    /// Frequency estimate `Ω`, rad/s.
    #[must_use]
    pub fn frequency(&self) -> f64 {
        self.omega
    }

    /// Frequency estimate in Hz, `Ω / 2π`.
    #[must_use]
    pub fn frequency_hz(&self) -> f64 {
        self.omega / TAU
    }

    /// The Fourier series' estimate `ŷ` of the input at the last step, eq. (9).
    #[must_use]
    pub fn estimate(&self) -> f64 {
        self.estimate
    }

    /// The share of [`FREQUENCY_COUPLING`] that (7) uses: 1 while the
    /// normalised residual is at most [`RESIDUAL_REFERENCE`], less in
    /// proportion above it, and at least a half (a large residual is also
    /// what a frequency far off leaves, which the gain must still correct).
    fn noise_factor(&self) -> f64 {
        let r = self.residual_ms.sqrt();
        (RESIDUAL_REFERENCE / r.max(RESIDUAL_REFERENCE)).max(0.5)
    }

    /// RMS of the normalised error `ê` (the error of eq. (8) over the
    /// input's amplitude) over about the last period.
    #[must_use]
    pub fn residual_rms(&self) -> f64 {
        self.residual_ms.sqrt()
    }

    /// The error `e_o = y_demo − ŷ` at the last step, eq. (8).
    #[must_use]
    pub fn error(&self) -> f64 {
        self.error
    }

    /// Fourier coefficients `α_a`, `a = 0..=M`.
    #[must_use]
    pub fn alpha(&self) -> &[f64] {
        &self.alpha
    }

    /// Fourier coefficients `β_a`, `a = 0..=M`.
    #[must_use]
    pub fn beta(&self) -> &[f64] {
        &self.beta
    }

    /// Completed periods (wraps of `φ` through 2π) since construction.
    #[must_use]
    pub fn periods(&self) -> u64 {
        self.periods
    }

    /// True once the relative change of `Ω` over a period has stayed below
    /// `convergence_tolerance` for `convergence_periods` consecutive periods.
    #[must_use]
    pub fn converged(&self) -> bool {
        self.converged
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        *self = Self::new(self.cfg.clone()).expect("config was validated at construction");
    }
}
