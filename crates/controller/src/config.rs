//! The controller's configuration ([`ControllerConfig`]): every parameter,
//! its unit, and its range, checked once in [`ControllerConfig::validate`].

use perimo_adapt::{
    AdaptationConfig, ForceCoaching, GestureConfig, MarkerField, Method, PositionErrorCoaching,
};
use perimo_dmp::LearnerConfig;
use serde::{Deserialize, Serialize};
use std::ops::RangeInclusive;

/// The control rates the controller accepts, Hz: the one range of a control
/// rate, for the CLI, the configuration file and Python alike.
pub const RATE_RANGE_HZ: RangeInclusive<f64> = 100.0..=2000.0;

/// The control rate at which [`ControllerConfig::adaptation_forgetting_factor`]
/// and [`ControllerConfig::coaching_forgetting_factor`] are given, Hz.
pub const FORGETTING_REFERENCE_RATE_HZ: f64 = 500.0;

/// The largest desired contact force the controller accepts, N. At 50 N
/// every preset arm ended in a hold (the sponge bottoms out and the force
/// passes 3 F_0 on impact); 35 N runs to the end on all three
/// (`benches/option_grid.py`).
pub const MAX_FORCE_TARGET_N: f64 = 35.0;

/// The largest translational stiffness the controller commands, N/m (the
/// built-in simulator's impedance law accepts up to this, and a stiffer
/// wrist than 20 kN/m is beyond the torque-controlled arms it models).
pub const MAX_STIFFNESS_N_PER_M: f64 = 2.0e4;

/// The largest rotational stiffness the controller commands, N m/rad.
pub const MAX_STIFFNESS_NM_PER_RAD: f64 = 500.0;

/// How much a kernel of eq. (4) may overlap its neighbour: the value
/// `Γ_i(c_{i+1}) = exp(h (cos(2π/N) − 1))` of a kernel at the next kernel's
/// centre must lie in this range. Above it the kernels are so wide that
/// their normalised mixture (3) is nearly flat and cannot hold the shape of
/// the motion (`kernel_width = 1e-300` made the arm wipe 0.5 mm instead of
/// 122 mm); below it they are so narrow that the phase between two centres
/// is covered by no kernel. The default `h = 2.5 N` gives 0.29 for any N ≥ 10.
pub const KERNEL_NEIGHBOUR_OVERLAP: RangeInclusive<f64> = 1.0e-6..=0.95;

/// The range of kernel widths `h` that [`KERNEL_NEIGHBOUR_OVERLAP`] allows
/// for `n` kernels (any width for a single kernel).
#[must_use]
pub fn kernel_width_range(n: usize) -> RangeInclusive<f64> {
    if n < 2 {
        return f64::MIN_POSITIVE..=f64::MAX;
    }
    let gap = 1.0 - (std::f64::consts::TAU / n as f64).cos();
    let lo = -KERNEL_NEIGHBOUR_OVERLAP.end().ln() / gap;
    let hi = -KERNEL_NEIGHBOUR_OVERLAP.start().ln() / gap;
    lo..=hi
}

/// How the coach's physical push is turned into a coaching error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PushCoaching {
    /// The measured force, eq. (26).
    Force,
    /// The displacement of the compliant robot, eq. (32).
    PositionError,
}

/// What the DMP encodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MotionSpace {
    /// The tool position x, y, z (3 DOFs), with force adaptation (§3).
    #[default]
    Task,
    /// The 7 joint angles, coached through `C_q = J† C_y` (eq. (37)), in free
    /// space. Needs the arm's kinematics: [`Controller::with_kinematics`](crate::Controller::with_kinematics).
    Joint,
}

impl MotionSpace {
    /// DOFs of the DMP: 3, or in joint space 7 until the arm's kinematics
    /// give its joint count ([`crate::Controller::with_kinematics`]).
    #[must_use]
    pub fn dof(self) -> usize {
        match self {
            Self::Task => 3,
            Self::Joint => 7,
        }
    }
}

fn default_coaching_forgetting_factor() -> f64 {
    0.999
}

/// The joint counts joint space takes.
pub const JOINT_DOFS: std::ops::RangeInclusive<usize> = 6..=7;

/// Damping λ of the pseudo-inverse `Jᵀ(JJᵀ + λ²I)⁻¹` of eq. (37), m.
pub const JOINT_SPACE_DAMPING: f64 = 0.01;

/// Everything the controller needs to know, validated by [`ControllerConfig::validate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// What the DMP encodes: the tool position (default) or the joint angles.
    #[serde(default)]
    pub space: MotionSpace,
    /// Kernels of the DMP.
    pub n_kernels: usize,
    /// Learning from the demonstration (oscillator, regression, filters).
    pub learner: LearnerConfig,
    /// Forgetting factor λ of the regression on the DOFs the force law
    /// adapts (z on a table), while adapting, per cycle at
    /// [`FORGETTING_REFERENCE_RATE_HZ`]: at another rate the controller
    /// uses [`ControllerConfig::forgetting_per_cycle`] of it, the same
    /// memory in seconds.
    pub adaptation_forgetting_factor: f64,
    /// Forgetting factor λ of the regression on the other DOFs, which only
    /// coaching changes (x, y on a table; every joint in joint space), per
    /// cycle at [`FORGETTING_REFERENCE_RATE_HZ`] as above.
    /// Files written before it existed get the default, 0.999.
    #[serde(default = "default_coaching_forgetting_factor")]
    pub coaching_forgetting_factor: f64,
    /// Desired contact force along −z, N (F_0).
    pub force_target_n: f64,
    /// Optional variation of F_0 along the period: F_0 (1 + a sin φ) (Fig. 7); 0 for none.
    pub force_modulation: f64,
    /// The force adaptation law and its gains (3 DOF: x, y, z).
    pub adaptation: AdaptationConfig,
    /// Above this measured force the controller holds, N.
    pub force_limit_n: f64,
    /// Contact lost for this long sends the controller back to seeking, s.
    pub contact_loss_s: f64,
    /// Invalid or frozen force readings for this long make the controller hold, s.
    pub sensor_timeout_s: f64,
    /// Periods replayed in free space before seeking contact.
    pub reproduce_periods: f64,
    /// Lower corner of the box the commanded tool position is kept in, m.
    pub workspace_min: [f64; 3],
    /// Upper corner of that box, m.
    pub workspace_max: [f64; 3],
    /// Cartesian stiffness of the commanded impedance: x, y, z (N/m), rotations (N m/rad).
    pub stiffness: [f64; 6],
    /// Stiffness of the coached axis x while position-error coaching, N/m (§5.3).
    pub compliant_stiffness: f64,
    /// Damping ratio of the commanded impedance.
    pub damping_ratio: f64,
    /// Physical coaching mode.
    pub push_coaching: PushCoaching,
    /// Force coaching (26).
    pub force_coaching: ForceCoaching,
    /// Position-error coaching (32).
    pub position_coaching: PositionErrorCoaching,
    /// Gesture coaching (28)–(36).
    pub gesture: GestureConfig,
    /// Marker field (27).
    pub markers: MarkerField,
    /// The DOF the marker field coaches (its error is a scalar, §4).
    pub marker_dof: usize,
    /// Coaching ends this long after the last coaching input, s.
    pub coach_release_s: f64,
}

impl ControllerConfig {
    /// A forgetting factor given per cycle at
    /// [`FORGETTING_REFERENCE_RATE_HZ`], per cycle at this configuration's
    /// rate: `λ^(500 / rate_hz)`, which forgets as much per second (the
    /// regression multiplies its memory by λ every cycle). The same λ at
    /// 2 kHz would forget 4 × faster and, with Changing the reference's
    /// `k_p`, made the default wipe ring at 4 N RMS.
    #[must_use]
    pub fn forgetting_per_cycle(&self, lambda: f64) -> f64 {
        let ratio = FORGETTING_REFERENCE_RATE_HZ / self.rate_hz;
        if ratio == 1.0 {
            lambda
        } else {
            lambda.powf(ratio)
        }
    }

    /// The defaults for a method at a control rate: 40 kernels, F_0 = 6 N,
    /// force limit 30 N, and the adaptation gains of `AdaptationConfig::new`
    /// (tuned for a 2 kN/m contact) scaled for the contact the arm feels here:
    /// the 2 kN/m sponge in series with the 2 kN/m commanded impedance, about
    /// 1 kN/m, so the gains are doubled; `k_p` is doubled once more
    /// (`k_i` 4 mm/(N s), `k_p` 0.8 mm/N), for Changing the reference to
    /// converge in a few periods.
    #[must_use]
    pub fn new(method: Method, rate_hz: f64) -> Self {
        let contact_stiffness = 1000.0;
        let scale = 2000.0 / contact_stiffness;
        let mut adaptation = AdaptationConfig::new(3, method);
        // k_p twice more: Changing the reference's learned correction lags
        // the error by atan(k_i / (k_p Ω)), 44° at 0.8 Hz here instead of
        // 63° with k_p as scaled (README "Choices"). k_i stays: twice it,
        // the integral's rate k_i e_f reached a 30 mm/s approach speed's
        // clamp from 3.75 N of error and the force rang at 2.1-2.8 N RMS
        // per period over an external driver (tests/ownership.rs).
        adaptation.k_i.iter_mut().for_each(|k| *k *= scale);
        adaptation.k_p.iter_mut().for_each(|k| *k *= 2.0 * scale);
        adaptation.k_l *= scale;
        let mut learner = LearnerConfig::new(3, 40);
        learner.drive = perimo_dmp::DriveSignal::LargestAmplitude;
        learner.ilwr.forgetting_factor = 0.995;
        Self {
            rate_hz,
            space: MotionSpace::Task,
            n_kernels: 40,
            learner,
            adaptation_forgetting_factor: 0.998,
            coaching_forgetting_factor: default_coaching_forgetting_factor(),
            force_target_n: 6.0,
            force_modulation: 0.0,
            adaptation,
            force_limit_n: 30.0,
            contact_loss_s: 0.5,
            sensor_timeout_s: 0.1,
            reproduce_periods: 2.0,
            workspace_min: [-1.5, -1.5, -1.5],
            workspace_max: [1.5, 1.5, 1.5],
            stiffness: [2000.0, 2000.0, 2000.0, 150.0, 150.0, 150.0],
            compliant_stiffness: 100.0,
            damping_ratio: 0.9,
            push_coaching: PushCoaching::Force,
            force_coaching: ForceCoaching::new(3),
            position_coaching: PositionErrorCoaching::new(3),
            gesture: GestureConfig::new(3),
            markers: MarkerField::default(),
            marker_dof: 0,
            coach_release_s: 0.5,
        }
    }

    /// Checks everything; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = |key: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ConfigError::new(
                    key,
                    format!("must be finite and > 0, got {v}"),
                ))
            }
        };
        pos("rate_hz", self.rate_hz)?;
        if !RATE_RANGE_HZ.contains(&self.rate_hz) {
            return Err(ConfigError::new(
                "rate_hz",
                format!(
                    "must be in [{}, {}] Hz, got {}",
                    RATE_RANGE_HZ.start(),
                    RATE_RANGE_HZ.end(),
                    self.rate_hz
                ),
            ));
        }
        if self.n_kernels == 0 || self.n_kernels > 200 {
            return Err(ConfigError::new(
                "n_kernels",
                format!("must be in 1..=200, got {}", self.n_kernels),
            ));
        }
        // `space` sets the DOFs and `n_kernels` the kernels of the learner's DMP.
        let mut learner = self.learner.clone();
        learner.dmp.dof = self.space.dof();
        learner.dmp.n_kernels = self.n_kernels;
        learner
            .validate()
            .map_err(|e| ConfigError::new("learner", e.to_string()))?;
        let widths = kernel_width_range(self.n_kernels);
        let h = learner.dmp.width();
        if !widths.contains(&h) {
            return Err(ConfigError::new(
                "learner.dmp.kernel_width",
                format!(
                    "{h} is outside [{:.3}, {:.1}] for {} kernels: the kernels of eq. (4) would \
                     overlap their neighbours {} (allowed: a kernel's value at the next \
                     kernel's centre in [{}, {}])",
                    widths.start(),
                    widths.end(),
                    self.n_kernels,
                    if h < *widths.start() {
                        "almost completely, so the forcing term is flat"
                    } else {
                        "too little, leaving gaps between them"
                    },
                    KERNEL_NEIGHBOUR_OVERLAP.start(),
                    KERNEL_NEIGHBOUR_OVERLAP.end(),
                ),
            ));
        }
        for (key, lam) in [
            (
                "adaptation_forgetting_factor",
                self.adaptation_forgetting_factor,
            ),
            (
                "coaching_forgetting_factor",
                self.coaching_forgetting_factor,
            ),
        ] {
            if !(lam > 0.0 && lam <= 1.0) {
                return Err(ConfigError::new(
                    key,
                    format!("must be in (0, 1], got {lam}"),
                ));
            }
        }
        pos("force_target_n", self.force_target_n)?;
        if self.force_target_n > MAX_FORCE_TARGET_N {
            return Err(ConfigError::new(
                "force_target_n",
                format!(
                    "must be in (0, {MAX_FORCE_TARGET_N}] N, got {}",
                    self.force_target_n
                ),
            ));
        }
        if !(self.force_modulation.is_finite() && (0.0..1.0).contains(&self.force_modulation)) {
            return Err(ConfigError::new(
                "force_modulation",
                format!("must be in [0, 1), got {}", self.force_modulation),
            ));
        }
        // A desired force the contact detection cannot see is a contact
        // the controller keeps losing (1e-9 N re-sought it every period).
        let lowest = self.force_target_n * (1.0 - self.force_modulation);
        let threshold = self.adaptation.contact_threshold_n;
        if lowest < threshold {
            return Err(ConfigError::new(
                "force_target_n",
                format!(
                    "the desired force at its lowest, F_0 (1 - M) = {} N x (1 - {}) = {lowest:.4} N, \
                     must be at least the contact threshold adaptation.contact_threshold_n = \
                     {threshold} N",
                    self.force_target_n, self.force_modulation
                ),
            ));
        }
        self.adaptation
            .validate(3)
            .map_err(|e| ConfigError::new("adaptation", e.to_string()))?;
        pos("force_limit_n", self.force_limit_n)?;
        if self.force_limit_n <= self.force_target_n * (1.0 + self.force_modulation) {
            return Err(ConfigError::new(
                "force_limit_n",
                "must exceed the desired force".into(),
            ));
        }
        pos("contact_loss_s", self.contact_loss_s)?;
        pos("sensor_timeout_s", self.sensor_timeout_s)?;
        pos("reproduce_periods", self.reproduce_periods)?;
        for k in 0..3 {
            if !(self.workspace_min[k].is_finite() && self.workspace_max[k].is_finite())
                || self.workspace_min[k] >= self.workspace_max[k]
            {
                return Err(ConfigError::new(
                    "workspace_min",
                    "each lower corner must be finite and below the upper".into(),
                ));
            }
        }
        for (k, &s) in self.stiffness.iter().enumerate() {
            let (max, unit) = if k < 3 {
                (MAX_STIFFNESS_N_PER_M, "N/m")
            } else {
                (MAX_STIFFNESS_NM_PER_RAD, "N m/rad")
            };
            if !(s.is_finite() && s > 0.0 && s <= max) {
                return Err(ConfigError::new(
                    &format!("stiffness[{k}]"),
                    format!("must be in (0, {max}] {unit}, got {s}"),
                ));
            }
        }
        let c = self.compliant_stiffness;
        if !(c.is_finite() && c > 0.0 && c <= MAX_STIFFNESS_N_PER_M) {
            return Err(ConfigError::new(
                "compliant_stiffness",
                format!("must be in (0, {MAX_STIFFNESS_N_PER_M}] N/m, got {c}"),
            ));
        }
        pos("damping_ratio", self.damping_ratio)?;
        self.force_coaching
            .validate(3)
            .map_err(|e| ConfigError::new("force_coaching", e.to_string()))?;
        self.position_coaching
            .validate(3)
            .map_err(|e| ConfigError::new("position_coaching", e.to_string()))?;
        self.gesture
            .validate(3)
            .map_err(|e| ConfigError::new("gesture", e.to_string()))?;
        self.markers
            .validate()
            .map_err(|e| ConfigError::new("markers", e.to_string()))?;
        if self.marker_dof >= 3 {
            return Err(ConfigError::new(
                "marker_dof",
                format!("must be 0, 1 or 2, got {}", self.marker_dof),
            ));
        }
        pos("coach_release_s", self.coach_release_s)?;
        Ok(())
    }
}

/// A configuration value is wrong; `key` names it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("configuration key `{key}`: {reason}")]
pub struct ConfigError {
    /// The key, dotted for nested tables.
    pub key: String,
    /// What is wrong.
    pub reason: String,
}

impl ConfigError {
    /// A new error for `key`.
    #[must_use]
    pub fn new(key: &str, reason: String) -> Self {
        Self {
            key: key.into(),
            reason,
        }
    }
}
