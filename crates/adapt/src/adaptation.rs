//! Adaptation of a periodic DMP to the environment through force feedback
//! (Gams et al. 2016, §3, Table 1): changing the reference (16)–(21), the
//! Direct method (22)–(23) and the Derived method (24).
//!
//! # Sign convention
//!
//! perimo measures the force that the *environment exerts on the tool*, in
//! the base frame, with `z` up: pressing down on a table reads `+z`. The
//! desired force `F_0` is given the same way (6 N of contact on a table is
//! `F_0 = (0, 0, 6)`). Moving the tool against the measured force (along
//! `−F`) increases the contact force. The paper writes its laws with `z_p`
//! pointing *into* the surface (Fig. 4: "p_z direction (downwards)"), so its
//! `+k (F_0 − F)` correction is `−k (F_0 − F)` here. Each law below says which
//! sign it uses; the tests check that every law is stabilising.
//!
//! # One call per control cycle
//!
//! Every law has the same shape: [`ForceAdaptation::update`] advances the DMP
//! one cycle (it calls [`PeriodicDmp::step`] itself, adding any extra coupling
//! the caller passes, e.g. a coaching term), applies the force feedback,
//! updates the weights through [`Ilwr`], and leaves the position to command in
//! [`ForceAdaptation::command`]. Buffers are sized at construction: a cycle
//! allocates nothing.

use crate::error::{AdaptError, Result};
use perimo_dmp::{Ilwr, PeriodicDmp};
use serde::{Deserialize, Serialize};

/// Which adaptation law (Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Changing the reference of DMP learning, velocity-resolved admittance (16)–(21).
    ChangeReference,
    /// Force error as the learning error, (22), with optional feedback (23).
    Direct,
    /// Force error turned into the accelerations of the DMP's spring–mass system, (24).
    Derived,
}

impl Method {
    /// The three methods, in the paper's order.
    pub const ALL: [Method; 3] = [Method::ChangeReference, Method::Direct, Method::Derived];

    /// The name used on the command line and in logs.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Method::ChangeReference => "change-reference",
            Method::Direct => "direct",
            Method::Derived => "derived",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = AdaptError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "change-reference" | "changing-the-reference" | "chgref" => Ok(Method::ChangeReference),
            "direct" => Ok(Method::Direct),
            "derived" => Ok(Method::Derived),
            other => Err(AdaptError::InvalidParameter {
                name: "method",
                reason: format!("`{other}` is not one of change-reference, direct, derived"),
            }),
        }
    }
}

/// Parameters shared by the three laws, and each law's gains. Per-DOF vectors
/// have one entry per DMP DOF (3 for a tool position, 6 with orientation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptationConfig {
    /// The law.
    pub method: Method,
    /// Force selection `S_F`: the DOFs whose motion is adapted to the force.
    /// For a table: only `z`.
    pub selection: Vec<bool>,
    /// Largest force error fed back, N: `|F_0 − F_m|` is clamped to this in
    /// every law (paper §3.1: "limited the force feedback to a maximum absolute value").
    pub max_force_error: f64,
    /// Changing the reference: integral gain `k_i` per DOF, m/(N s), eq. (19).
    pub k_i: Vec<f64>,
    /// Changing the reference: proportional gain `k_p` per DOF, m/N, eq. (19).
    pub k_p: Vec<f64>,
    /// Changing the reference: the fastest the integral part may move the
    /// reference, m/s; without contact it moves at this speed against `F_0`
    /// (the limited approach speed of §5.2).
    pub approach_speed: f64,
    /// Contact is taken as made along a selected DOF when `|F_m|` there exceeds
    /// this, N. Without contact no law learns: the command moves against `F_0`
    /// at exactly `approach_speed` (seeking contact), and Direct and Derived
    /// fold that approach offset into the DMP's goal when contact is made.
    pub contact_threshold_n: f64,
    /// Direct and Derived: learning gain `k_l` of eqs. (22) and (24), in
    /// forcing-term units per N for both. Direct learns `k_l (F_0 − F)`;
    /// Derived asks for the position change `k_l (F_0 − F) / (α_z β_z)` (m),
    /// the change that forcing error would make in steady state, so one
    /// value means the same for both laws (`α_z β_z / k_env` would ask for
    /// the whole change at once).
    pub k_l: f64,
    /// Direct: gain `k_fb` of the acceleration-level feedback `d(F)` of eq. (23); 0 for none.
    pub k_fb: f64,
    /// Cutoff of the critically damped second-order filter, Hz: for Derived
    /// and Changing the reference it gives the first and second derivatives
    /// of the noisy signal they differentiate; for Direct it low-passes the
    /// force error that the weights learn, so that harmonics the loop cannot
    /// follow are not learned (they would grow, period after period).
    pub derivative_cutoff_hz: f64,
}

impl AdaptationConfig {
    /// Defaults for a `dof`-DOF task-space DMP adapting its `z` (DOF 2, or the
    /// last DOF when `dof < 3`) with `method`.
    ///
    /// The gains suit a contact of about 2 kN/m, a DMP with the default gains
    /// and the regression's default forgetting, at 500 Hz: `k_i = 2e-3 m/(N s)`
    /// (6 N of error moves the reference at 12 mm/s), `k_p = 2e-4 m/N`,
    /// `k_l = 0.15` (Direct and Derived: for Derived 0.26 mm/N of position
    /// change with the DMP's default `α_z β_z` = 576), approach speed 10 mm/s,
    /// force error clamped to 10 N, derivative filter at 5 Hz. They are the
    /// gains of the Fig. 2 experiment (`fig2`, where Derived's `k_l` is
    /// 0.288), where each method is stable and shows the paper's behaviour.
    #[must_use]
    pub fn new(dof: usize, method: Method) -> Self {
        let mut selection = vec![false; dof];
        if dof > 0 {
            selection[2.min(dof - 1)] = true;
        }
        Self {
            method,
            selection,
            max_force_error: 10.0,
            k_i: vec![2e-3; dof],
            k_p: vec![2e-4; dof],
            approach_speed: 0.01,
            contact_threshold_n: 1.0,
            k_l: 0.15,
            k_fb: 0.0,
            derivative_cutoff_hz: 5.0,
        }
    }

    /// Checks every parameter against a DMP of `dof` DOFs.
    pub fn validate(&self, dof: usize) -> Result<()> {
        let len = |what: &'static str, got: usize| {
            if got == dof {
                Ok(())
            } else {
                Err(AdaptError::SizeMismatch {
                    what,
                    expected: dof,
                    got,
                })
            }
        };
        len("selection", self.selection.len())?;
        len("k_i", self.k_i.len())?;
        len("k_p", self.k_p.len())?;
        nonneg_vec("k_i", &self.k_i)?;
        nonneg_vec("k_p", &self.k_p)?;
        positive("max_force_error", self.max_force_error)?;
        positive("approach_speed", self.approach_speed)?;
        nonneg("contact_threshold_n", self.contact_threshold_n)?;
        nonneg("k_l", self.k_l)?;
        nonneg("k_fb", self.k_fb)?;
        positive("derivative_cutoff_hz", self.derivative_cutoff_hz)?;
        Ok(())
    }
}

pub(crate) fn positive(name: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(AdaptError::InvalidParameter {
            name,
            reason: format!("must be finite and > 0, got {v}"),
        })
    }
}

pub(crate) fn nonneg(name: &'static str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(AdaptError::InvalidParameter {
            name,
            reason: format!("must be finite and >= 0, got {v}"),
        })
    }
}

fn nonneg_vec(name: &'static str, v: &[f64]) -> Result<()> {
    v.iter().try_for_each(|&x| nonneg(name, x))
}

pub(crate) fn check_input(what: &'static str, expected: usize, v: &[f64]) -> Result<()> {
    if v.len() != expected {
        return Err(AdaptError::SizeMismatch {
            what,
            expected,
            got: v.len(),
        });
    }
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(AdaptError::NonFinite { what })
    }
}

/// Critically damped second-order state-variable filter giving a smoothed
/// signal and its first two derivatives:
///
/// ```text
/// x'' = ω_c² (u − x) − 2 ω_c x'
/// ```
///
/// Its transfer function to `x` is `ω_c² / (s + ω_c)²`: unit gain at DC, a lag
/// of about `2/ω_c` s, and noise above `ω_c` attenuated by 40 dB/decade in `x`,
/// 20 dB/decade in `x'`, and passed flat (not amplified without bound, as a
/// finite difference would) in `x''`. Integrated in sub-steps of at most
/// `0.1/ω_c` so it is stable for any control rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DerivativeFilter {
    wc: f64,
    x: f64,
    xd: f64,
    xdd: f64,
    primed: bool,
}

impl DerivativeFilter {
    /// A filter with cutoff `cutoff_hz` (> 0).
    pub fn new(cutoff_hz: f64) -> Result<Self> {
        positive("derivative_cutoff_hz", cutoff_hz)?;
        Ok(Self {
            wc: std::f64::consts::TAU * cutoff_hz,
            x: 0.0,
            xd: 0.0,
            xdd: 0.0,
            primed: false,
        })
    }

    /// Feeds one sample `u` after `dt` s; returns `(x, x', x'')`.
    pub fn update(&mut self, u: f64, dt: f64) -> (f64, f64, f64) {
        if !self.primed {
            self.primed = true;
            self.x = u;
        }
        let sub = (dt * self.wc / 0.1).ceil().clamp(1.0, 1000.0) as usize;
        let h = dt / sub as f64;
        for _ in 0..sub {
            self.xdd = self.wc * self.wc * (u - self.x) - 2.0 * self.wc * self.xd;
            self.xd += h * self.xdd;
            self.x += h * self.xd;
        }
        (self.x, self.xd, self.xdd)
    }

    /// The filter's lag at low frequencies, `2/ω_c` s.
    #[must_use]
    pub fn delay_s(&self) -> f64 {
        2.0 / self.wc
    }

    /// Back to unprimed (the next sample initialises the state).
    pub fn reset(&mut self) {
        self.x = 0.0;
        self.xd = 0.0;
        self.xdd = 0.0;
        self.primed = false;
    }
}

/// One force sample for [`ForceAdaptation::update`]: measured and desired
/// force per DMP DOF, N, in the convention of the module docs.
#[derive(Debug, Clone, Copy)]
pub struct ForceSample<'a> {
    /// Measured force `F_m` per DOF (the environment on the tool).
    pub measured: &'a [f64],
    /// Desired force `F_0` per DOF; may vary along the period (Fig. 7).
    pub desired: &'a [f64],
}

/// What a cycle did, for logs and monitors.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AdaptStatus {
    /// True when every selected DOF is in contact (see `contact_threshold_n`).
    pub in_contact: bool,
    /// Largest clamped force error `|F_0 − F_m|` over the selected DOFs, N.
    pub force_error: f64,
    /// Largest learning error `e_j` fed to the regression this cycle.
    pub learning_error: f64,
    /// True when a force error hit the clamp.
    pub clamped: bool,
}

/// A force adaptation law (Table 1) bound to one DMP size.
///
/// # Example
/// ```
/// use perimo_adapt::{AdaptationConfig, ForceAdaptation, ForceSample, Method};
/// use perimo_dmp::{DmpConfig, Ilwr, IlwrConfig, PeriodicDmp};
///
/// let mut dmp = PeriodicDmp::new(DmpConfig::new(3, 25), 6.0).unwrap();
/// let mut ilwr = Ilwr::for_dmp(&dmp, IlwrConfig::default()).unwrap();
/// let cfg = AdaptationConfig::new(3, Method::ChangeReference);
/// let mut law = ForceAdaptation::new(cfg, 3).unwrap();
/// // In contact (4 N) but below the desired 6 N: the command moves down (−z).
/// let force = ForceSample { measured: &[0.0, 0.0, 4.0], desired: &[0.0, 0.0, 6.0] };
/// law.update(&mut dmp, &mut ilwr, &force, &[], 0.002).unwrap();
/// assert!(law.command()[2] < dmp.y()[2]);
/// ```
#[derive(Debug, Clone)]
pub struct ForceAdaptation {
    cfg: AdaptationConfig,
    dof: usize,
    /// Integral term per DOF, m (Changing the reference).
    integral: Vec<f64>,
    /// Feedback offset added to the DMP output, m (Changing the reference).
    offset: Vec<f64>,
    filters: Vec<DerivativeFilter>,
    seeking: Vec<bool>,
    /// DOFs that have touched the surface since the last reset.
    touched: Vec<bool>,
    /// How long each DOF has been out of contact since it last touched, s.
    out_of_contact_s: Vec<f64>,
    /// Direct and Derived: time since the approach into the contact ended
    /// per DOF, s, while the first-contact relief acts (see
    /// [`first_contact_relief`]); negative when it does not.
    relief_s: Vec<f64>,
    /// Per DOF: the surface as far as it was touched (see [`SurfaceFit`]).
    surface: Vec<SurfaceFit>,
    /// The measured tool position per DOF ([`Self::set_measured_position`]).
    measured_position: Vec<f64>,
    has_measured_position: bool,
    coupling: Vec<f64>,
    command: Vec<f64>,
    /// The previous cycle's command.
    last_command: Vec<f64>,
    feedback_on: bool,
    learning_on: bool,
}

impl ForceAdaptation {
    /// A law for a DMP of `dof` DOFs; the configuration is validated.
    pub fn new(config: AdaptationConfig, dof: usize) -> Result<Self> {
        config.validate(dof)?;
        let filter = DerivativeFilter::new(config.derivative_cutoff_hz)?;
        Ok(Self {
            dof,
            integral: vec![0.0; dof],
            offset: vec![0.0; dof],
            filters: vec![filter; dof],
            seeking: vec![false; dof],
            touched: vec![false; dof],
            out_of_contact_s: vec![0.0; dof],
            relief_s: vec![-1.0; dof],
            surface: vec![SurfaceFit::default(); dof],
            measured_position: vec![0.0; dof],
            has_measured_position: false,
            coupling: vec![0.0; dof],
            command: vec![0.0; dof],
            last_command: vec![0.0; dof],
            feedback_on: true,
            learning_on: true,
            cfg: config,
        })
    }

    /// The parameters.
    #[must_use]
    pub fn config(&self) -> &AdaptationConfig {
        &self.cfg
    }

    /// The law.
    #[must_use]
    pub fn method(&self) -> Method {
        self.cfg.method
    }

    /// Switches the force feedback (the offset of Changing the reference, the
    /// `d(F)` term of Direct) and the learning on or off. With both off the
    /// command is the DMP's feed-forward output alone, as in the paper's §6
    /// check that the learned feed-forward keeps contact by itself.
    pub fn set_enabled(&mut self, feedback: bool, learning: bool) {
        self.feedback_on = feedback;
        self.learning_on = learning;
        if !feedback {
            self.offset.iter_mut().for_each(|v| *v = 0.0);
        }
    }

    /// The tool's measured position per DOF for the next
    /// [`Self::update`] (its first DOFs: a task-space DMP's x, y, z). With
    /// it, the law knows where it touched the surface, and a part of the
    /// period that has not touched it yet is brought down to where the
    /// touched part says the surface is (see `SurfaceFit` in the module source); without it
    /// (never called) that part is adapted by the law alone. Copies, no
    /// allocation; non-finite values are ignored.
    pub fn set_measured_position(&mut self, position: &[f64]) {
        let n = position.len().min(self.dof);
        if position[..n].iter().all(|v| v.is_finite()) {
            self.measured_position[..n].copy_from_slice(&position[..n]);
            self.has_measured_position = n >= 3.min(self.dof);
        }
    }

    /// The slope of the surface touched so far along DOF `j`'s two
    /// regressors (for `z` of a task-space DMP: `∂z/∂x`, `∂z/∂y`), from the
    /// plane fitted to the tool's positions in contact (`SurfaceFit`);
    /// `None` before the contact has spanned 2 mm, for a slope above tan
    /// 30°, for a DOF beyond the first three, or without
    /// [`Self::set_measured_position`].
    #[must_use]
    pub fn surface_slope(&self, j: usize) -> Option<[f64; 2]> {
        if j >= 3 || j >= self.dof {
            return None;
        }
        self.surface[j].plane().map(|(_, _, s)| s)
    }

    /// The surface is lost (the caller decides: the controller after
    /// `contact_loss_s` without contact): the DOFs out of contact seek it
    /// again at the approach speed, learning nothing, until they touch it.
    pub fn seek_again(&mut self) {
        self.touched.iter_mut().for_each(|s| *s = false);
        // The surface may have moved: what was touched says nothing more.
        self.surface.iter_mut().for_each(SurfaceFit::clear);
    }

    /// Forgets the feedback state (integral, filters); the DMP's weights stay.
    pub fn reset(&mut self) {
        self.integral.iter_mut().for_each(|v| *v = 0.0);
        self.offset.iter_mut().for_each(|v| *v = 0.0);
        self.filters.iter_mut().for_each(DerivativeFilter::reset);
        self.seeking.iter_mut().for_each(|s| *s = false);
        self.touched.iter_mut().for_each(|s| *s = false);
        self.out_of_contact_s.iter_mut().for_each(|s| *s = 0.0);
        self.relief_s.iter_mut().for_each(|s| *s = -1.0);
        self.surface.iter_mut().for_each(SurfaceFit::clear);
    }

    /// The position to command, per DOF: the DMP output plus, for Changing the
    /// reference, the feedback offset.
    #[must_use]
    pub fn command(&self) -> &[f64] {
        &self.command
    }

    /// The feedback share of the command per DOF, m (command − DMP output).
    #[must_use]
    pub fn feedback(&self) -> &[f64] {
        &self.offset
    }

    /// One control cycle of `dt` s: steps the DMP (with `extra_coupling` added
    /// inside eq. (1), `&[]` for none), applies the law and updates the weights.
    /// Input of the wrong size or non-finite is rejected and changes nothing.
    pub fn update(
        &mut self,
        dmp: &mut PeriodicDmp,
        ilwr: &mut Ilwr,
        force: &ForceSample<'_>,
        extra_coupling: &[f64],
        dt: f64,
    ) -> Result<AdaptStatus> {
        self.check_update(dmp, force, extra_coupling, dt)?;
        let d = self.dof;
        let mut status = AdaptStatus::default();
        self.last_command.copy_from_slice(&self.command);
        let max = self.cfg.max_force_error;

        // Acceleration-level feedback d(F) = k_fb (F_0 − F) of (23), Direct
        // only, against the measured force (see the module's sign convention).
        for j in 0..d {
            let mut c = extra_coupling.get(j).copied().unwrap_or(0.0);
            if self.cfg.method == Method::Direct && self.feedback_on && self.cfg.selection[j] {
                let e = (force.desired[j] - force.measured[j]).clamp(-max, max);
                c -= self.cfg.k_fb * e;
            }
            self.coupling[j] = c;
        }
        dmp.step(dt, &self.coupling).map_err(dmp_error)?;
        let period = std::f64::consts::TAU / dmp.frequency();

        status.in_contact = true;
        for j in 0..d {
            self.command[j] = dmp.y()[j];
            if !self.cfg.selection[j] {
                continue;
            }
            let raw = force.desired[j] - force.measured[j];
            let e_f = raw.clamp(-max, max); // (17), (20), clamped
            status.clamped |= raw.abs() > max;
            status.force_error = status.force_error.max(e_f.abs());
            let contact = force.measured[j].abs() > self.cfg.contact_threshold_n;
            status.in_contact &= contact;
            if !self.feedback_on {
                continue;
            }
            if self.relief_s[j] >= 0.0 {
                self.relief_s[j] += dt;
            }
            // Out of contact: before the first touch, for longer than a
            // period, or after `seek_again` (the surface is gone), seek it
            // without learning; a part of the period off the surface (a
            // tilted table's downhill end) is adapted by the law like the
            // rest: its force error is F_0, learned at those phases only.
            if contact {
                self.touched[j] = true;
                self.out_of_contact_s[j] = 0.0;
            } else {
                self.out_of_contact_s[j] += dt;
                if self.out_of_contact_s[j] > period {
                    self.touched[j] = false;
                    self.surface[j].clear();
                }
            }
            if !contact && !self.touched[j] {
                self.seek(dmp, j, force.desired[j], e_f, dt);
                continue;
            }

            // Off the surface, or (Direct and Derived) touching it lightly,
            // where the part touched so far says it lies further on. Off
            // it, the approach replaces the law; touching it, the law
            // learns its force error as well (alone, the approach's last
            // steps before its margin held the LWR-4's downhill end at
            // 1.5-3 N for six periods: where its target is off by the
            // arm's own tracking error, the law is what knows the force).
            let weight = approach_weight(
                self.cfg.method,
                contact,
                force.measured[j],
                force.desired[j],
            );
            if weight > 0.0 && self.touched[j] {
                let approached =
                    self.approach_touched_surface(dmp, ilwr, j, force.desired[j], weight)?;
                if approached && !contact {
                    continue;
                }
            }
            if self.seeking[j] {
                // Direct and Derived: the approach goes on into the contact
                // until the force is within PRESS_UNTIL of F_0, at k_i e_f (slowing down as
                // it nears F_0) and at most the approach speed, learning
                // nothing; Changing the reference's integral does the same
                // by its law (16)-(21).
                // A reading back under the contact threshold for a few
                // cycles (the sensor's noise as the force rises through
                // it) does not end the press.
                let dir = if force.desired[j] >= 0.0 { 1.0 } else { -1.0 };
                let pressing = contact && dir * e_f > PRESS_UNTIL * force.desired[j].abs();
                let flicker = !contact && self.out_of_contact_s[j] < PRESS_FLICKER_S;
                if self.cfg.method != Method::ChangeReference && (pressing || flicker) {
                    let v = self.cfg.approach_speed;
                    self.integral[j] += (self.cfg.k_i[j] * e_f).clamp(-v, v) * dt;
                    self.offset[j] = -self.integral[j];
                    self.command[j] = dmp.y()[j] + self.offset[j];
                    continue;
                }
                // Contact made: the approach offset becomes part of the DMP
                // (goal and state move together, no jump), so that every law
                // starts adapting from the height where contact was found.
                self.seeking[j] = false;
                self.transfer_offset(dmp, j)?;
                self.command[j] = dmp.y()[j];
                if self.cfg.method != Method::ChangeReference {
                    self.relief_s[j] = 0.0;
                }
            }
            let e_j = self.law_error(dmp, ilwr, j, e_f, dt)?;
            if self.relief_s[j] >= 0.0 {
                match first_contact_relief(self.relief_s[j], period) {
                    // Over F_0 only (e_f < 0): away from the surface.
                    Some(w) => self.command[j] -= w * self.cfg.k_p[j] * e_f.min(0.0),
                    None => self.relief_s[j] = -1.0,
                }
            }
            if contact
                && self.has_measured_position
                && let Some(u) = surface_regressors(&self.measured_position, j)
            {
                // Where the tool would be at F_0: the contact compressed by
                // the difference, at the compliance the gains are tuned for;
                // and how far the command was beyond the tool at this force
                // (the impedance's deflection, in proportion to the force).
                // The command is the previous cycle's (what pressed it there).
                let tool = self.measured_position[j];
                let at = tool + (force.measured[j] - force.desired[j]) * SURFACE_COMPLIANCE_M_PER_N;
                let deflection = self.last_command[j] - tool;
                self.surface[j].add(u, at, deflection, force.measured[j].abs(), dt);
            }
            status.learning_error = status.learning_error.max(e_j.abs());
            if self.learning_on {
                self.learn_error(dmp, ilwr, j, e_j, dt)?;
            }
        }
        Ok(status)
    }

    /// The checks of [`ForceAdaptation::update`]'s input.
    fn check_update(
        &self,
        dmp: &PeriodicDmp,
        force: &ForceSample<'_>,
        extra_coupling: &[f64],
        dt: f64,
    ) -> Result<()> {
        let d = self.dof;
        if dmp.dof() != d {
            return Err(AdaptError::SizeMismatch {
                what: "dmp dof",
                expected: d,
                got: dmp.dof(),
            });
        }
        check_input("measured force", d, force.measured)?;
        check_input("desired force", d, force.desired)?;
        if !extra_coupling.is_empty() {
            check_input("coupling", d, extra_coupling)?;
        }
        positive("dt", dt)
    }

    /// Out of contact on DOF `j` at a part of the period the surface has
    /// not been touched at yet (a tilted table's downhill end), after it
    /// was touched elsewhere: where the surface touched so far
    /// ([`SurfaceFit`]) says it lies more than [`SURFACE_MARGIN_M`] beyond
    /// the DMP's output, the DMP learns to go there (the forcing change
    /// `α_z β_z Δ` of the static offset `Δ`, or for Changing the reference
    /// `y + Δ` as the reference), with the feedback offset held, `Δ`
    /// scaled by `weight` ([`approach_weight`]). Returns
    /// false (the law's own rule applies) without a fit, or within the
    /// margin: the last millimetres are the law's.
    fn approach_touched_surface(
        &mut self,
        dmp: &mut PeriodicDmp,
        ilwr: &mut Ilwr,
        j: usize,
        f0: f64,
        weight: f64,
    ) -> Result<bool> {
        let Some(u) = surface_regressors(dmp.y(), j) else {
            return Ok(false);
        };
        let Some(surface) = self.surface[j].predict(u, f0.abs()) else {
            return Ok(false);
        };
        // Towards the surface is against F_0 (module docs).
        let dir = if f0 >= 0.0 { 1.0 } else { -1.0 };
        let y = dmp.y()[j];
        let gap = (dir * (y - surface)).min(SURFACE_MAX_SHIFT_M);
        if gap <= SURFACE_MARGIN_M {
            return Ok(false);
        }
        let shift = -dir * weight * SURFACE_APPROACH_GAIN * (gap - SURFACE_MARGIN_M);
        self.command[j] = y + self.offset[j];
        if self.feedback_on && self.learning_on {
            match self.cfg.method {
                Method::ChangeReference => {
                    let (yd, ydd) = (dmp.velocity(j), dmp.acceleration(j));
                    ilwr.update_imitation_dof(dmp, j, y + shift, yd, ydd)
                        .map_err(dmp_error)?;
                }
                Method::Direct | Method::Derived => {
                    let c = dmp.config();
                    let e = c.alpha_z * c.beta_z * shift;
                    ilwr.update_with_error(dmp, j, e).map_err(dmp_error)?;
                }
            }
        }
        Ok(true)
    }

    /// Out of contact on DOF `j`: move against the desired force `f0` at the
    /// approach speed, learn nothing.
    fn seek(&mut self, dmp: &PeriodicDmp, j: usize, f0: f64, e_f: f64, dt: f64) {
        self.seeking[j] = true;
        let dir = if f0 >= 0.0 { 1.0 } else { -1.0 };
        self.integral[j] += dir * self.cfg.approach_speed * dt;
        let p = if self.cfg.method == Method::ChangeReference {
            self.cfg.k_p[j] * e_f
        } else {
            0.0
        };
        self.offset[j] = -(self.integral[j] + p);
        self.command[j] = dmp.y()[j] + self.offset[j];
    }

    /// In contact on DOF `j`: the law's command and the error it learns,
    /// from the clamped force error `e_f`: the changed reference (16)–(21),
    /// or the forcing error of Direct (22) or Derived (24).
    fn law_error(
        &mut self,
        dmp: &mut PeriodicDmp,
        ilwr: &mut Ilwr,
        j: usize,
        e_f: f64,
        dt: f64,
    ) -> Result<f64> {
        Ok(match self.cfg.method {
            Method::ChangeReference => {
                // (18)/(21): y_r = y + S_F (∫ k_i e_f dt + k_p e_f), with the
                // integral's rate limited to the approach speed. Sign: see
                // the module docs (the paper's z_p points into the surface).
                let rate = (self.cfg.k_i[j] * e_f)
                    .clamp(-self.cfg.approach_speed, self.cfg.approach_speed);
                self.integral[j] += rate * dt;
                self.offset[j] = -(self.integral[j] + self.cfg.k_p[j] * e_f);
                self.command[j] = dmp.y()[j] + self.offset[j];
                if self.learning_on {
                    // y_r takes the place of y_demo in (12): its velocity and
                    // acceleration are the DMP's own plus the filtered
                    // derivatives of the offset.
                    let (_, od, odd) = self.filters[j].update(self.offset[j], dt);
                    let y_r = self.command[j];
                    let yd = dmp.velocity(j) + od;
                    let ydd = dmp.acceleration(j) + odd;
                    // Attributed to the phase of the command that caused
                    // the force error (`LOOP_DELAY_CYCLES`).
                    let phase = phase_before(dmp, LOOP_DELAY_CYCLES * dt);
                    ilwr.update_imitation_dof_at_phase(dmp, j, y_r, yd, ydd, phase)
                        .map_err(dmp_error)?;
                }
                // As the DMP learns y_r, the contact moves with it, the force
                // error turns and the integral bleeds off: in steady state
                // the offset (the feedback share) is zero and the DMP alone
                // holds the contact (§6).
                self.offset[j]
            }
            Method::Direct | Method::Derived => {
                if self.cfg.method == Method::Direct {
                    // (22), sign of the module docs, on the force error
                    // low-passed by the derivative filter (see the
                    // learning step below for why).
                    let (e_lp, _, _) = self.filters[j].update(e_f, dt);
                    -self.cfg.k_l * e_lp
                } else {
                    // (24): the force error as a position change, k_2 ȳ = k_l k_env (y_0 − y),
                    // which for an elastic contact is q = k_l (F_0 − F) / (α_z β_z) up to
                    // the sign convention (k_l in forcing units per N, as for Direct;
                    // see the README's "Choices"), turned into the forcing increment that moves the
                    // DMP's output by q: δf = q̈/Ω² + α_z q̇/Ω + α_z β_z q (from (1)–(2)
                    // by linearity; the paper's g − k_2 ȳ with g = 0, since q is a change).
                    let c = dmp.config();
                    let q_raw = -self.cfg.k_l * e_f / (c.alpha_z * c.beta_z);
                    let (q, qd, qdd) = self.filters[j].update(q_raw, dt);
                    let omega = dmp.frequency();
                    qdd / (omega * omega) + c.alpha_z * qd / omega + c.alpha_z * c.beta_z * q
                }
            }
        })
    }

    /// Learns the error `e_j` of DOF `j` (Direct and Derived; the changed
    /// reference is learned in [`Self::law_error`]).
    fn learn_error(
        &self,
        dmp: &mut PeriodicDmp,
        ilwr: &mut Ilwr,
        j: usize,
        e_j: f64,
        dt: f64,
    ) -> Result<()> {
        match self.cfg.method {
            Method::ChangeReference => {}
            Method::Direct => {
                // Learning from period to period is iterative learning
                // control: a harmonic of the error whose response lags
                // by more than a quarter of its period is learned with
                // the wrong sign and grows. Applied at the current
                // phase, (22) let the 6th-8th harmonics grow 3-5 % a
                // period on the LWR-4 and the CB-i (the LWR-4 hit the
                // force limit after 70 periods).
                // So the error is low-passed (the filter above) and
                // given to the kernels of the phase whose forcing
                // term caused it: the filter's delay 2/ω_c plus the
                // DMP's own, 2/ω_n with ω_n = Ω √(α_z β_z) (its
                // transformation system is critically damped), plus the
                // loop's (`LOOP_DELAY_CYCLES`).
                let c = dmp.config();
                let omega = dmp.frequency();
                let delay = self.filters[j].delay_s()
                    + 2.0 / (omega * (c.alpha_z * c.beta_z).sqrt())
                    + LOOP_DELAY_CYCLES * dt;
                let phase = phase_before(dmp, delay);
                ilwr.update_with_error_at_phase(dmp, j, e_j, phase)
                    .map_err(dmp_error)?;
            }
            Method::Derived => {
                // The derivative filter delays q by about 2/ω_c, the loop
                // by `LOOP_DELAY_CYCLES`: give the correction to the
                // kernels of the phase it was measured at. (Derived's δf
                // already inverts the DMP's dynamics.)
                let delay = self.filters[j].delay_s() + LOOP_DELAY_CYCLES * dt;
                let phase = phase_before(dmp, delay);
                ilwr.update_with_error_at_phase(dmp, j, e_j, phase)
                    .map_err(dmp_error)?;
            }
        }
        Ok(())
    }

    /// Moves DOF `j`'s approach offset into the DMP's goal and state.
    fn transfer_offset(&mut self, dmp: &mut PeriodicDmp, j: usize) -> Result<()> {
        let off = self.offset[j];
        dmp.shift_dof(j, off).map_err(dmp_error)?;
        self.offset[j] = 0.0;
        self.integral[j] = 0.0;
        Ok(())
    }
}

pub(crate) fn dmp_error(e: perimo_dmp::DmpError) -> AdaptError {
    AdaptError::Dmp(e)
}

/// Direct and Derived, the weight of the first-contact relief `s` seconds
/// after their approach into the contact ended: 1 over the first period,
/// then down to 0 over the next; `None` after that. The relief adds
/// Changing the reference's proportional term `−k_p e_f` of (21) to their
/// command where the force is above `F_0`: until the law has passed over
/// the whole period once, a part of the stroke higher than where the
/// contact was found is pressed with the arm's whole stiffness (ARMAR-III
/// on the 5° tilt, seed 2: 11.9 N = 1.97 F_0 at the uphill end, found at
/// the downhill end), and neither (22) nor (24) acts before the next pass.
fn first_contact_relief(s: f64, period: f64) -> Option<f64> {
    if s < period {
        Some(1.0)
    } else if s < 2.0 * period {
        Some(2.0 - s / period)
    } else {
        None
    }
}

/// How much of the approach of a touched surface acts on a DOF whose
/// measured force is `f` (N) against the desired `f0`: all of it out of
/// contact. In contact only Direct and Derived use it, all of it up to
/// `F_0 / 2` and then less in proportion, to none at `F_0`. Changing the
/// reference's own law (16)-(21) is its approach in contact: with the
/// approach too, the LWR-4 on the 8°-15° tilts hit the force limit at
/// 30-35 N (the approach's imitated reference jumped 35 mm at the first
/// touch), and ended at 0.44-0.54 N instead of 0.28-0.35 N at 20-25 N.
/// The fade is continuous in `f`: an approach switched off at `F_0 / 2`
/// turned the contact's 7 Hz ring into a square wave of learning errors,
/// which the kernels kept (the LWR-4 on the 12° tilt at 30 N held a
/// 7 Hz ripple of ±2 N in its weights, 1.27 N mean error after 16
/// periods; with the fade 0.25 N).
fn approach_weight(method: Method, contact: bool, f: f64, f0: f64) -> f64 {
    if !contact {
        1.0
    } else if method == Method::ChangeReference {
        0.0
    } else {
        (2.0 * (1.0 - f.abs() / f0.abs())).clamp(0.0, 1.0)
    }
}

/// The control loop's delay from a command to the force read for it, in
/// cycles: the command computed in a cycle is held by the robot over the
/// next one and its force read at that cycle's end, and the DMP holds its
/// forcing term over a cycle (half a cycle each, on average). Every law
/// learns at the phase this much before the DMP's current one, on top of
/// its filters' delays: the force error of a cycle was caused by the
/// command of one and a half cycles before. Learned at the current phase,
/// Changing the reference's path lagged by that much: at 100 Hz (15 ms)
/// the LWR-4 on the 15° tilt ended at 0.51 N mean error (0.24 N at
/// 500 Hz, 0.17 N at 1 kHz), now 0.12 N and 0.16 N at 100 and 500 Hz, the
/// CB-i and ARMAR-III alike; Direct and Derived over 36 scenarios at
/// 100 Hz: at most 0.34 → 0.31 N (issue 17).
const LOOP_DELAY_CYCLES: f64 = 1.5;

/// The DMP's phase `delay_s` seconds ago, at its current frequency: where a
/// law attributes what it learns (its filters' and the loop's delays).
fn phase_before(dmp: &PeriodicDmp, delay_s: f64) -> f64 {
    dmp.phase() - dmp.frequency() * delay_s
}

/// Direct and Derived approach into the contact until the force is within
/// this fraction of `F_0` (the rest is the law's: at `k_i e_f` the last
/// part would take ever longer).
const PRESS_UNTIL: f64 = 0.1;

/// Direct and Derived: a loss of contact shorter than this, s, does not
/// end their approach into the contact (measured: the LWR-4 on the 0.35 m
/// cylinder, seed 2, read under 1 N for one cycle at 1.3 N of contact,
/// and then learned the other 4.7 N over six periods).
const PRESS_FLICKER_S: f64 = 0.05;

/// Beyond the surface touched so far by more than this, a part of the
/// period out of contact is brought there by learning
/// ([`ForceAdaptation`]'s approach of a touched surface), m; within it the
/// law approaches at its own rate.
pub const SURFACE_MARGIN_M: f64 = 0.002;
/// The approach of a touched surface asks the regression for this many
/// times the gap (the regression moves a kernel's weight a fraction of its
/// error per pass, about a fifth in a period at λ = 0.998): the gap is
/// geometry, not a force, and shrinks as the DMP moves, so the loop has no
/// contact in it to make unstable.
const SURFACE_APPROACH_GAIN: f64 = 2.0;
/// The largest approach `SurfaceFit` asks for at once, m.
pub const SURFACE_MAX_SHIFT_M: f64 = 0.05;
/// The contact's compliance [`SurfaceFit`] assumes, m/N: the 2 kN/m the
/// default gains are tuned for (`AdaptationConfig::new`). A sample pressed
/// by `F` lies `(F − F_0) × this` below where the tool is at `F_0`.
const SURFACE_COMPLIANCE_M_PER_N: f64 = 0.5e-3;
/// The bound on [`SurfaceFit`]'s deflection at F0 is at least this, m: the
/// lag that fed on itself needs a large F0 to reach tens of millimetres
/// (scaled up to 6×), while at the default 6 N the LWR-4's impedance
/// deflects up to 7 mm at the 15° tilt's uphill end, and the 3 mm of
/// `F0 × 0.5 mm/N` aimed the downhill end short: Direct and Derived took a
/// period more to the tolerance there (5 instead of 4, seed 1; 3-4 with
/// this floor).
const SURFACE_MIN_DEFLECTION_BOUND_M: f64 = 0.005;
/// The most [`SurfaceFit`] scales the deflection measured at the mean
/// force in contact up to F0 (the contact threshold's 1 N against 6 N).
const SURFACE_MAX_FORCE_RATIO: f64 = 6.0;
/// How long [`SurfaceFit`] remembers a contact sample, s.
const SURFACE_MEMORY_S: f64 = 5.0;
/// Ridge on the fit's slopes: a spread of positions this small (m, std)
/// halves the slope the fit gives, so a few millimetres of contact do not
/// make a slope.
const SURFACE_RIDGE_M: f64 = 0.001;
/// The fit predicts nothing until its samples span this much (m, std of
/// the positions), or with a slope above [`SURFACE_MAX_SLOPE`].
const SURFACE_MIN_SPREAD_M: f64 = 0.002;
/// Largest slope the fit believes (tan 30°, twice the steepest tilt the
/// scenarios accept).
const SURFACE_MAX_SLOPE: f64 = 0.58;

/// The positions a surface height is a function of: for an adapted DOF `j`
/// among the first three of a task-space position `y` (the DMP's output or
/// the tool's), the other two; `None` otherwise.
fn surface_regressors(y: &[f64], j: usize) -> Option<[f64; 2]> {
    if j >= 3 || y.len() < 3 {
        return None;
    }
    let (a, b) = match j {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    Some([y[a], y[b]])
}

/// Where the tool was while in contact, as a plane over the other two
/// positions (`z = a + b·u`, `u = (x, y)` for `z`), fitted by
/// exponentially forgetting least squares with a ridge on the slopes, and
/// the mean difference between the command and the tool then (the sponge's
/// compression and the impedance's deflection at the contact force): what
/// the controller knows of the surface's height and slope from the part of
/// the period it has touched, and what to command there. Allocation-free,
/// fixed size.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct SurfaceFit {
    w: f64,
    su: [f64; 2],
    sz: f64,
    /// Sum of command − tool.
    sd: f64,
    /// Sum of |F|.
    sf: f64,
    suu: [[f64; 2]; 2],
    suz: [f64; 2],
}

impl SurfaceFit {
    fn clear(&mut self) {
        *self = Self::default();
    }

    /// One contact sample of weight `dt` (s): the tool at `u` and `z`, the
    /// command `d` beyond it while the force was `f` (N, > 0).
    fn add(&mut self, u: [f64; 2], z: f64, d: f64, f: f64, dt: f64) {
        let keep = (-dt / SURFACE_MEMORY_S).exp();
        self.w = keep * self.w + dt;
        self.sz = keep * self.sz + dt * z;
        self.sd = keep * self.sd + dt * d;
        self.sf = keep * self.sf + dt * f;
        for a in 0..2 {
            self.su[a] = keep * self.su[a] + dt * u[a];
            self.suz[a] = keep * self.suz[a] + dt * u[a] * z;
            for b in 0..2 {
                self.suu[a][b] = keep * self.suu[a][b] + dt * u[a] * u[b];
            }
        }
    }

    /// The fitted plane: the mean position `m`, the mean height and the
    /// slopes, once the samples span enough of the positions and the
    /// slope is believable.
    fn plane(&self) -> Option<([f64; 2], f64, [f64; 2])> {
        if self.w <= 0.0 {
            return None;
        }
        let m = [self.su[0] / self.w, self.su[1] / self.w];
        let mz = self.sz / self.w;
        let r = SURFACE_RIDGE_M * SURFACE_RIDGE_M;
        let c = |a: usize, b: usize| self.suu[a][b] / self.w - m[a] * m[b];
        let (cxx, cxy, cyy) = (c(0, 0), c(0, 1), c(1, 1));
        if cxx + cyy < SURFACE_MIN_SPREAD_M * SURFACE_MIN_SPREAD_M {
            return None;
        }
        let cz = [
            self.suz[0] / self.w - m[0] * mz,
            self.suz[1] / self.w - m[1] * mz,
        ];
        let (a, b, d) = (cxx + r, cxy, cyy + r);
        let det = a * d - b * b;
        if det.is_nan() || det <= 0.0 {
            return None;
        }
        let s0 = (d * cz[0] - b * cz[1]) / det;
        let s1 = (a * cz[1] - b * cz[0]) / det;
        if s0.hypot(s1).is_nan() || s0.hypot(s1) > SURFACE_MAX_SLOPE {
            return None;
        }
        Some((m, mz, [s0, s1]))
    }

    /// The command that presses the fitted surface at `u` with `f0` (N,
    /// its magnitude): the plane (where the tool is at `f0`) plus the
    /// command's mean deflection beyond the tool scaled from the mean
    /// force in contact to `f0` (an impedance deflects in proportion to
    /// the force: unscaled, the mean deflection at the 1-3 N of a first
    /// light contact aimed the approach 2.5 mm short of F0 on the LWR-4),
    /// at most `f0` × [`SURFACE_COMPLIANCE_M_PER_N`] or
    /// [`SURFACE_MIN_DEFLECTION_BOUND_M`], the larger (an impedance as stiff
    /// as the contact the gains are tuned for: a larger mean deflection is
    /// the impedance lagging the command while the approach moves it, and
    /// scaled to `f0` it fed the approach's own movement back into its
    /// target: the LWR-4 on the 15° tilt at 35 N measured 1.7 mm/N as the
    /// command came down, the command dropped 50 mm in 80 ms and the force
    /// passed the limit; 0.3–0.7 mm/N in steady wiping at 30 N), once the
    /// samples span enough of the positions and the slope is believable.
    fn predict(&self, u: [f64; 2], f0: f64) -> Option<f64> {
        let (m, mz, [s0, s1]) = self.plane()?;
        let deflection = if self.sf > 0.0 {
            self.sd * (f0 / self.sf).min(SURFACE_MAX_FORCE_RATIO / self.w)
        } else {
            self.sd / self.w
        };
        let most = (SURFACE_COMPLIANCE_M_PER_N * f0).max(SURFACE_MIN_DEFLECTION_BOUND_M);
        let deflection = deflection.clamp(-most, most);
        let z = mz + s0 * (u[0] - m[0]) + s1 * (u[1] - m[1]) + deflection;
        z.is_finite().then_some(z)
    }
}
