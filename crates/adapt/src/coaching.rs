//! Coaching: a person changes parts of the learned periodic motion by pushing
//! the robot or by gestures (Gams et al. 2016, §4, §5.3, §5.4).
//!
//! Every coaching input becomes an error signal `e_j = C(input)` (25) that
//! replaces the imitation error in the regression (13)–(14). The regression
//! updates only the kernels active at the current phase, so only the part of
//! the period where the coach acted changes, and the change is in the
//! weights: it persists after the coach leaves.
//!
//! Each law here only computes its error or coupling term per DOF into a
//! caller's buffer; [`apply_coaching`] feeds such a buffer to the regression.
//! None of them allocates.

use crate::adaptation::{check_input, dmp_error, nonneg, positive};
use crate::error::{AdaptError, Result};
use crate::kinematics::{Chain, ChainWorkspace};
use perimo_dmp::{Ilwr, PeriodicDmp};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Feeds a coaching error per DOF to the regression, eqs. (13)–(14) with
/// (25): DOFs whose error is exactly 0 are left alone (their `P_i` too).
pub fn apply_coaching(dmp: &mut PeriodicDmp, ilwr: &mut Ilwr, errors: &[f64]) -> Result<()> {
    check_input("coaching error", dmp.dof(), errors)?;
    for (j, &e) in errors.iter().enumerate() {
        if e != 0.0 {
            ilwr.update_with_error(dmp, j, e).map_err(dmp_error)?;
        }
    }
    Ok(())
}

/// Force coaching, eq. (26): `e_j = k_l F` for the coached DOFs.
///
/// The coach's force is told apart from the contact and friction forces by
/// direction: only the DOFs in `selection` are coached (for wiping a table,
/// `x` and `y`, while `z` carries the contact), and a dead band larger than
/// the friction of the sponge on the surface keeps the friction of wiping
/// from coaching the motion. The dead band is `deadband_n + μ |F_c|`, with
/// `F_c` the force along the DOFs that are not coached (the contact) and `μ`
/// an upper bound of the friction coefficient (`friction_coefficient`):
/// `e_j = k_l (F_j − sign(F_j) band)` when `|F_j| > band`, else 0.
/// The force is the one the coach exerts on the tool (base frame): a push
/// towards `+x` moves that part of the motion towards `+x`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceCoaching {
    /// The coached DOFs.
    pub selection: Vec<bool>,
    /// Gain `k_l` of eq. (26), 1/N.
    pub k_l: f64,
    /// Forces below this (plus the friction allowance) are not coaching, N.
    pub deadband_n: f64,
    /// Upper bound of the sponge's friction coefficient on the surface.
    pub friction_coefficient: f64,
}

impl ForceCoaching {
    /// Coaching in `x` and `y` of a `dof`-DOF task-space DMP, `k_l = 1`, dead
    /// band 2 N plus 0.7 times the contact force (6 N of contact: 6.2 N).
    #[must_use]
    pub fn new(dof: usize) -> Self {
        Self {
            selection: (0..dof).map(|j| j < 2).collect(),
            k_l: 1.0,
            deadband_n: 2.0,
            friction_coefficient: 0.7,
        }
    }

    /// Checks the parameters against `dof`.
    pub fn validate(&self, dof: usize) -> Result<()> {
        if self.selection.len() != dof {
            return Err(AdaptError::SizeMismatch {
                what: "selection",
                expected: dof,
                got: self.selection.len(),
            });
        }
        nonneg("k_l", self.k_l)?;
        nonneg("deadband_n", self.deadband_n)?;
        nonneg("friction_coefficient", self.friction_coefficient)
    }

    /// Writes `e_j` per DOF into `out` from the measured `force`; returns
    /// true when any DOF is being coached.
    pub fn error(&self, force: &[f64], out: &mut [f64]) -> Result<bool> {
        let d = self.selection.len();
        check_input("force", d, force)?;
        if out.len() != d {
            return Err(AdaptError::SizeMismatch {
                what: "out",
                expected: d,
                got: out.len(),
            });
        }
        let contact: f64 = (0..d)
            .filter(|&j| !self.selection[j])
            .map(|j| force[j] * force[j])
            .sum::<f64>()
            .sqrt();
        let band = self.deadband_n + self.friction_coefficient * contact;
        let mut active = false;
        for j in 0..d {
            let f = force[j];
            out[j] = if self.selection[j] && f.abs() > band {
                active = true;
                self.k_l * (f - f.signum() * band)
            } else {
                0.0
            };
        }
        Ok(active)
    }
}

/// Position-error coaching, eq. (32): the robot is compliant in the coached
/// directions (impedance control), the coach moves it, and the difference
/// between where it is and where the DMP wanted it becomes the error.
///
/// The paper prints `e_j = x_des − x_act`; with the regression's convention
/// (a positive error raises the trajectory) that would move the motion away
/// from where the coach put it, so perimo uses `e_j = k (x_act − x_des)`, which
/// makes the trajectory follow the coach, as the experiment of Fig. 8 shows.
/// `k` scales metres into the forcing term's units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PositionErrorCoaching {
    /// The coached (compliant) DOFs.
    pub selection: Vec<bool>,
    /// Gain `k`, 1/m in forcing units.
    pub gain: f64,
    /// Displacements below this are tracking error, not coaching, m.
    pub deadband_m: f64,
}

impl PositionErrorCoaching {
    /// Coaching along `x` only (the compliant axis of §5.3), gain 3000, dead
    /// band 2 mm.
    #[must_use]
    pub fn new(dof: usize) -> Self {
        Self {
            selection: (0..dof).map(|j| j == 0).collect(),
            gain: 3000.0,
            deadband_m: 0.002,
        }
    }

    /// Checks the parameters against `dof`.
    pub fn validate(&self, dof: usize) -> Result<()> {
        if self.selection.len() != dof {
            return Err(AdaptError::SizeMismatch {
                what: "selection",
                expected: dof,
                got: self.selection.len(),
            });
        }
        nonneg("gain", self.gain)?;
        nonneg("deadband_m", self.deadband_m)
    }

    /// Writes `e_j` per DOF; returns true when any DOF is being coached.
    pub fn error(&self, desired: &[f64], actual: &[f64], out: &mut [f64]) -> Result<bool> {
        let d = self.selection.len();
        check_input("desired position", d, desired)?;
        check_input("actual position", d, actual)?;
        if out.len() != d {
            return Err(AdaptError::SizeMismatch {
                what: "out",
                expected: d,
                got: out.len(),
            });
        }
        let mut active = false;
        for j in 0..d {
            let dx = actual[j] - desired[j];
            out[j] = if self.selection[j] && dx.abs() > self.deadband_m {
                active = true;
                self.gain * (dx - dx.signum() * self.deadband_m)
            } else {
                0.0
            };
        }
        Ok(active)
    }
}

/// The marker field of eq. (27), with the paper's constants as defaults:
///
/// ```text
/// e(p) = 0                          p > 0.1 m
///      = ( 0.001/p² − 0.1) / 40     p ≤ 0.1, p_1z > p_2z
///      = (−0.001/p² − 0.1) / 40     otherwise
/// ```
///
/// `p` is the distance from the tool to the nearest marker on the coach's
/// hand; which of the two markers is higher decides the branch (push or
/// pull). The field grows like `1/p²`: `p` is floored at `min_distance` so a
/// marker on the tool gives a large but finite error. The result is scaled by
/// `gain` (see there).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerField {
    /// Range of the field, m (0.1).
    pub range: f64,
    /// Strength of the `1/p²` term, m² (0.001).
    pub strength: f64,
    /// Offset (0.1).
    pub offset: f64,
    /// Divisor (40).
    pub divisor: f64,
    /// Smallest distance used, m.
    pub min_distance: f64,
    /// Multiplies the field's value into the regression's error. The
    /// constants above are the paper's and give errors of order 0.01; perimo's
    /// forcing term is in units of `α_z β_z` times metres (576 with the
    /// default gains), so the default gain of 100 makes a marker 2–4 cm from the
    /// tool move the motion by millimetres per period. 1 is eq. (27) as printed.
    pub gain: f64,
}

impl Default for MarkerField {
    fn default() -> Self {
        Self {
            range: 0.1,
            strength: 0.001,
            offset: 0.1,
            divisor: 40.0,
            min_distance: 0.005,
            gain: 100.0,
        }
    }
}

impl MarkerField {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        positive("range", self.range)?;
        nonneg("strength", self.strength)?;
        nonneg("offset", self.offset)?;
        positive("divisor", self.divisor)?;
        positive("min_distance", self.min_distance)?;
        nonneg("gain", self.gain)
    }

    /// The error of eq. (27) for the tool at `tool` and the coach's markers
    /// (`markers[0]` is marker 1, `markers[1]` marker 2, more are allowed and
    /// only count for the nearest distance). Fewer than two markers: 0.
    pub fn error(&self, tool: &[f64; 3], markers: &[[f64; 3]]) -> Result<f64> {
        if !tool.iter().all(|v| v.is_finite()) {
            return Err(AdaptError::NonFinite {
                what: "tool position",
            });
        }
        if markers.iter().flatten().any(|v| !v.is_finite()) {
            return Err(AdaptError::NonFinite { what: "markers" });
        }
        if markers.len() < 2 {
            return Ok(0.0);
        }
        let p = markers
            .iter()
            .map(|m| dist(m, tool))
            .fold(f64::INFINITY, f64::min);
        if p > self.range {
            return Ok(0.0);
        }
        let p = p.max(self.min_distance);
        let field = self.strength / (p * p);
        Ok(self.gain
            * if markers[0][2] > markers[1][2] {
                (field - self.offset) / self.divisor
            } else {
                (-field - self.offset) / self.divisor
            })
    }
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The coach's gesture (§5.4, Fig. 11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GestureKind {
    /// No gesture recognised: no coaching, whatever the hands do (a body
    /// tracker sees people who are not coaching).
    #[default]
    None,
    /// One finger pointing: the pointed target becomes the new goal (centre of wiping).
    OneFingerPoint,
    /// Two fingers pointing: pull the motion towards the hand.
    TwoFingerPull,
    /// A fist: push the motion away from the hand.
    FistPush,
    /// An open hand: slow the motion down.
    OpenHand,
}

impl GestureKind {
    /// Every gesture, in the order of their wire codes.
    pub const ALL: [GestureKind; 5] = [
        GestureKind::None,
        GestureKind::OneFingerPoint,
        GestureKind::TwoFingerPull,
        GestureKind::FistPush,
        GestureKind::OpenHand,
    ];

    /// The name used everywhere: configuration, logs, the CLI and Python.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            GestureKind::None => "none",
            GestureKind::OneFingerPoint => "one-finger-point",
            GestureKind::TwoFingerPull => "two-finger-pull",
            GestureKind::FistPush => "fist-push",
            GestureKind::OpenHand => "open-hand",
        }
    }
}

impl std::fmt::Display for GestureKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for GestureKind {
    type Err = String;
    /// A gesture's name; `_` may stand for `-` (`two_finger_pull`).
    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.replace('_', "-");
        GestureKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                format!(
                    "`{s}` is not one of none, one-finger-point, two-finger-pull, fist-push, open-hand"
                )
            })
    }
}

/// What the body tracker sees, in the robot's base frame, m.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GestureFrame {
    /// Left wrist `x_w,L`.
    pub left_wrist: [f64; 3],
    /// Left elbow `x_e,L`.
    pub left_elbow: [f64; 3],
    /// Right wrist `x_w,R`.
    pub right_wrist: [f64; 3],
    /// Right elbow `x_e,R`.
    pub right_elbow: [f64; 3],
    /// The gesture.
    pub kind: GestureKind,
    /// The pointed target (for [`GestureKind::OneFingerPoint`]).
    pub target: [f64; 3],
    /// The hand making the gesture, when the recogniser says which one (as
    /// a camera's gesture recogniser does). `None`: the hand whose wrist is
    /// nearer the tool is the active one, the paper's rule (§5.3).
    pub hand: Option<Hand>,
}

/// Which hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Hand {
    /// Left hand.
    Left,
    /// Right hand.
    Right,
}

impl Hand {
    /// The name used everywhere: `left` or `right`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Hand::Left => "left",
            Hand::Right => "right",
        }
    }
}

impl std::fmt::Display for Hand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Hand {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "left" => Ok(Hand::Left),
            "right" => Ok(Hand::Right),
            _ => Err(format!("`{s}` is not one of left, right")),
        }
    }
}

/// Parameters of the gesture coupling (28)–(31), (33)–(36) and the gesture
/// kinds of §5.4; defaults are the paper's constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GestureConfig {
    /// `γ` of (29).
    pub gamma: f64,
    /// `η` of (31), 1/m.
    pub eta: f64,
    /// `r_m` of (31), m.
    pub r_m: f64,
    /// `β` of (29), 1/rad (the paper's −10/π).
    pub beta: f64,
    /// `ξ_L` of (36): the left hand's field centre lies this far in front of it, m.
    pub xi_left: f64,
    /// `ξ_R` of (35), m.
    pub xi_right: f64,
    /// Safety limit of `‖C_y‖`. The field itself is bounded by its
    /// normalisation (see [`gesture_coupling`]): `‖C_y‖ ≤ γ s(0) < γ`, so
    /// the default, `γ = 10`, never binds with the paper's constants; a
    /// smaller value caps the coupling (the direction is kept) and then
    /// flattens the field's shape where it binds.
    pub max_coupling: f64,
    /// Frequency factor while the open hand is shown (§5.4), in (0, 1].
    pub slow_down_factor: f64,
    /// DOFs of the goal that one-finger pointing moves (for wiping: `x`, `y`).
    pub goal_selection: Vec<bool>,
}

impl GestureConfig {
    /// Paper defaults for a `dof`-DOF task-space DMP: `γ = 10`, `η = 10`,
    /// `r_m = 0.15`, `β = −10/π`, `ξ = 0.1 m`, the safety limit `‖C_y‖ ≤ 10`
    /// (= γ, not reached by the normalised field), slow-down to 50 %,
    /// pointing moves `x` and `y` of the goal.
    #[must_use]
    pub fn new(dof: usize) -> Self {
        Self {
            gamma: 10.0,
            eta: 10.0,
            r_m: 0.15,
            beta: -10.0 / PI,
            xi_left: 0.1,
            xi_right: 0.1,
            max_coupling: 10.0,
            slow_down_factor: 0.5,
            goal_selection: (0..dof).map(|j| j < 2).collect(),
        }
    }

    /// Checks the parameters against `dof` (at least 3: the field is Cartesian).
    pub fn validate(&self, dof: usize) -> Result<()> {
        if dof < 3 {
            return Err(AdaptError::InvalidParameter {
                name: "dof",
                reason: format!("gesture coaching needs a Cartesian position (3 DOFs), got {dof}"),
            });
        }
        if self.goal_selection.len() != dof {
            return Err(AdaptError::SizeMismatch {
                what: "goal_selection",
                expected: dof,
                got: self.goal_selection.len(),
            });
        }
        nonneg("gamma", self.gamma)?;
        nonneg("eta", self.eta)?;
        nonneg("r_m", self.r_m)?;
        if !self.beta.is_finite() {
            return Err(AdaptError::InvalidParameter {
                name: "beta",
                reason: "must be finite".into(),
            });
        }
        nonneg("xi_left", self.xi_left)?;
        nonneg("xi_right", self.xi_right)?;
        positive("max_coupling", self.max_coupling)?;
        if !(self.slow_down_factor > 0.0 && self.slow_down_factor <= 1.0) {
            return Err(AdaptError::InvalidParameter {
                name: "slow_down_factor",
                reason: format!("must be in (0, 1], got {}", self.slow_down_factor),
            });
        }
        Ok(())
    }
}

/// What the gesture coupling computed this cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GestureCoupling {
    /// The coupling term `C_y` of (29), normalised (see [`gesture_coupling`]).
    pub c_y: [f64; 3],
    /// The active hand: the gesturing hand if the frame names it, else the
    /// one nearer the tool.
    pub hand: Hand,
    /// True for a pull (towards the hand), false for a push.
    pub pull: bool,
    /// Distance from the tool to the field centre `‖o − x‖`, m.
    pub distance: f64,
    /// The angle `ϕ` of (30), rad.
    pub angle: f64,
}

/// The coupling term of eqs. (29)–(31) for the tool at `x` moving at `xdot`:
///
/// ```text
/// C_y = γ s(‖o − x‖) exp(−β ϕ) / exp(max(0, −β π)) d       (29), normalised
/// ϕ   = arccos((o − x)ᵀ ẋ / (‖o − x‖ ‖ẋ‖))                 (30)
/// s(r) = 1 / (1 + exp(η (r − r_m)))                        (31)
/// d_R = (x_w,R − x_e,R)/‖·‖,  o_R = x_w,R + ξ_R d_R         (33), (35)  push
/// d_L = −(x_w,L − x_e,L)/‖·‖, o_L = x_w,L − ξ_L d_L         (34), (36)  pull
/// ```
///
/// The normalisation divides the angle term by its largest value over
/// `ϕ ∈ [0, π]` (`e^{−βπ}` for `β < 0`, 1 for `β ≥ 0`): a constant factor,
/// so the field keeps the shape of (29)–(31) exactly (the ratio of `‖C_y‖`
/// between any two distances and angles is the printed one) and
/// `‖C_y‖ ≤ γ s(0) < γ`. With the paper's `β = −10/π` the printed field
/// reaches `γ e^{10} ≈ 220 000` (150–1560 along the wipe where the earlier
/// scripted coach of `perimo wipe` held its hand), far beyond what the DMP can follow (`α_z β_z = 576` per metre); the
/// normalised one is strongest (≈ γ s(r)) when the tool moves straight away
/// from the field centre and `e^{−10}` of that when it moves towards it.
/// [`GestureConfig::max_coupling`] is only a safety limit on top.
///
/// A fist makes the active hand push and two fingers make it pull, whichever
/// hand it is (§5.4). The active hand is the one that makes the gesture when
/// the frame names it ([`GestureFrame::hand`]), and otherwise the one whose
/// wrist is nearer the tool (§5.3). When the tool is (nearly) at rest the
/// angle is taken as π/2. Returns `None` without a recognised gesture
/// ([`GestureKind::None`]: tracked hands alone do not coach), for the
/// gestures that are not a field (one finger, open hand), and when the
/// active hand's wrist and elbow coincide (no direction).
pub fn gesture_coupling(
    cfg: &GestureConfig,
    frame: &GestureFrame,
    x: &[f64; 3],
    xdot: &[f64; 3],
) -> Result<Option<GestureCoupling>> {
    let all = [
        frame.left_wrist,
        frame.left_elbow,
        frame.right_wrist,
        frame.right_elbow,
        frame.target,
        *x,
        *xdot,
    ];
    if all.iter().flatten().any(|v| !v.is_finite()) {
        return Err(AdaptError::NonFinite {
            what: "gesture frame or tool state",
        });
    }
    let pull = match frame.kind {
        GestureKind::TwoFingerPull => true,
        GestureKind::FistPush => false,
        GestureKind::None | GestureKind::OneFingerPoint | GestureKind::OpenHand => {
            return Ok(None);
        }
    };
    let hand = frame.hand.unwrap_or(
        if dist(&frame.left_wrist, x) <= dist(&frame.right_wrist, x) {
            Hand::Left
        } else {
            Hand::Right
        },
    );
    let (wrist, elbow) = match hand {
        Hand::Left => (frame.left_wrist, frame.left_elbow),
        Hand::Right => (frame.right_wrist, frame.right_elbow),
    };
    let arm = sub(&wrist, &elbow);
    let len = norm(&arm);
    if len < 1e-6 {
        return Ok(None);
    }
    let pointing = scale(&arm, 1.0 / len);
    let xi = if hand == Hand::Left {
        cfg.xi_left
    } else {
        cfg.xi_right
    };
    // Push: d along the forearm, centre in front of the hand (33), (35).
    // Pull: d against it, the centre again in front of the hand (34), (36).
    let (d, o) = if pull {
        let d = scale(&pointing, -1.0);
        (d, sub(&wrist, &scale(&d, xi)))
    } else {
        (pointing, add(&wrist, &scale(&pointing, xi)))
    };
    let ox = sub(&o, x);
    let r = norm(&ox);
    let speed = norm(xdot);
    let angle = if r < 1e-9 || speed < 1e-6 {
        PI / 2.0
    } else {
        (dot(&ox, xdot) / (r * speed)).clamp(-1.0, 1.0).acos()
    };
    let s = 1.0 / (1.0 + (cfg.eta * (r - cfg.r_m)).exp());
    // exp(−βϕ) / max over ϕ ∈ [0, π] of exp(−βϕ), in one exponent: ≤ 1.
    let angle_term = (-cfg.beta * angle - (-cfg.beta * PI).max(0.0)).exp();
    let mag = (cfg.gamma * s * angle_term).min(cfg.max_coupling);
    Ok(Some(GestureCoupling {
        c_y: scale(&d, mag),
        hand,
        pull,
        distance: r,
        angle,
    }))
}

/// The gesture coach of §5.4 on a task-space DMP: per cycle it turns the
/// coach's gesture into the coupling term (pull/push), a new goal (one finger)
/// or a lower frequency (open hand), smoothly through the DMP's modulation.
#[derive(Debug, Clone)]
pub struct GestureCoach {
    cfg: GestureConfig,
    coupling: Vec<f64>,
    nominal_frequency: Option<f64>,
    goal: Vec<f64>,
}

impl GestureCoach {
    /// A coach for a `dof`-DOF task-space DMP (positions first).
    pub fn new(config: GestureConfig, dof: usize) -> Result<Self> {
        config.validate(dof)?;
        Ok(Self {
            coupling: vec![0.0; dof],
            goal: vec![0.0; dof],
            nominal_frequency: None,
            cfg: config,
        })
    }

    /// The parameters.
    #[must_use]
    pub fn config(&self) -> &GestureConfig {
        &self.cfg
    }

    /// The coupling term of the last cycle per DOF (0 beyond the first 3):
    /// pass it to the DMP step and, as the coaching error, to [`apply_coaching`].
    #[must_use]
    pub fn coupling(&self) -> &[f64] {
        &self.coupling
    }

    /// One cycle: `frame` is the latest gesture (or `None` when no coach is
    /// seen), `x`/`xdot` the tool's position and velocity. Sets the goal or the
    /// frequency target of `dmp` for pointing and the open hand, and the
    /// coupling term for pull and push. Returns the field when one acted.
    pub fn update(
        &mut self,
        dmp: &mut PeriodicDmp,
        frame: Option<&GestureFrame>,
        x: &[f64; 3],
        xdot: &[f64; 3],
    ) -> Result<Option<GestureCoupling>> {
        if dmp.dof() != self.coupling.len() {
            return Err(AdaptError::SizeMismatch {
                what: "dmp dof",
                expected: self.coupling.len(),
                got: dmp.dof(),
            });
        }
        self.coupling.iter_mut().for_each(|c| *c = 0.0);
        let kind = frame.map_or(GestureKind::None, |f| f.kind);
        // Open hand: slow down; anything else: back to the nominal frequency.
        match (kind, self.nominal_frequency) {
            (GestureKind::OpenHand, None) => {
                let nominal = dmp.frequency();
                self.nominal_frequency = Some(nominal);
                dmp.set_frequency(nominal * self.cfg.slow_down_factor)
                    .map_err(dmp_error)?;
            }
            (GestureKind::OpenHand, Some(_)) => {}
            (_, Some(nominal)) => {
                dmp.set_frequency(nominal).map_err(dmp_error)?;
                self.nominal_frequency = None;
            }
            (_, None) => {}
        }
        let Some(frame) = frame else {
            return Ok(None);
        };
        if kind == GestureKind::OneFingerPoint {
            if frame.target.iter().any(|v| !v.is_finite()) {
                return Err(AdaptError::NonFinite {
                    what: "pointed target",
                });
            }
            self.goal.copy_from_slice(dmp.goal());
            for (j, sel) in self.cfg.goal_selection.iter().enumerate() {
                if *sel && j < 3 {
                    self.goal[j] = frame.target[j];
                }
            }
            dmp.set_goal(&self.goal).map_err(dmp_error)?;
            return Ok(None);
        }
        let field = gesture_coupling(&self.cfg, frame, x, xdot)?;
        if let Some(f) = &field {
            self.coupling[..3].copy_from_slice(&f.c_y);
        }
        Ok(field)
    }

    /// The frequency the DMP returns to after the open hand, while it is shown.
    #[must_use]
    pub fn nominal_frequency(&self) -> Option<f64> {
        self.nominal_frequency
    }
}

/// Task-space coaching of a joint-space DMP, eq. (37): `C_q = J† C_y`, with
/// the damped pseudo-inverse of the position rows of the Jacobian.
#[derive(Debug, Clone)]
pub struct JointSpaceMap {
    chain: Chain,
    ws: ChainWorkspace,
    damping: f64,
}

impl JointSpaceMap {
    /// A map for `chain` with damping `λ ≥ 0` (m) of `Jᵀ(JJᵀ + λ²I)⁻¹`.
    pub fn new(chain: Chain, damping: f64) -> Result<Self> {
        nonneg("damping", damping)?;
        let ws = chain.workspace();
        Ok(Self { chain, ws, damping })
    }

    /// The chain.
    #[must_use]
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// Writes `C_q = J†(q) C_y` (one entry per joint) for a Cartesian `c_y`.
    pub fn map(&mut self, q: &[f64], c_y: &[f64; 3], c_q: &mut [f64]) -> Result<()> {
        self.chain
            .map_task_to_joint(q, c_y, self.damping, &mut self.ws, c_q)
    }
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: &[f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: &[f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

#[cfg(test)]
mod name_tests {
    use super::{GestureKind, Hand};

    #[test]
    fn gestures_and_hands_are_spelled_one_way() {
        for k in GestureKind::ALL {
            assert_eq!(k.to_string().parse::<GestureKind>(), Ok(k));
        }
        assert_eq!(
            "two_finger_pull".parse::<GestureKind>(),
            Ok(GestureKind::TwoFingerPull)
        );
        for h in [Hand::Left, Hand::Right] {
            assert_eq!(h.to_string().parse::<Hand>(), Ok(h));
        }
    }
}
