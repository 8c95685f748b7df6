//! Incremental locally weighted regression of the DMP weights, eqs. (12)–(15).

use crate::dmp::PeriodicDmp;
use crate::error::{DmpError, Result, all_finite, check_len, finite, positive};
use serde::{Deserialize, Serialize};

/// Parameters of [`Ilwr`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IlwrConfig {
    /// Forgetting factor `λ ∈ (0, 1]` of eq. (14); useful 0.97–1. Below 1,
    /// recent data weigh more.
    pub forgetting_factor: f64,
    /// Initial inverse covariance `P_i` (the paper starts at 1).
    pub initial_p: f64,
    /// Floor of `P_i`: with `λ = 1`, `P_i` falls like `1/n` and adaptation
    /// would freeze (paper §3.2); it never goes below this.
    pub p_floor: f64,
    /// Ceiling of `P_i`: with `λ < 1`, a kernel that is never visited would
    /// see `P_i` grow like `λ^-n`; it never goes above this.
    pub p_ceiling: f64,
}

impl Default for IlwrConfig {
    fn default() -> Self {
        Self {
            forgetting_factor: 0.998,
            initial_p: 1.0,
            p_floor: 1e-3,
            p_ceiling: 1e3,
        }
    }
}

impl IlwrConfig {
    /// Checks every parameter, naming the first that is wrong.
    pub fn validate(&self) -> Result<()> {
        let l = self.forgetting_factor;
        if !(l.is_finite() && l > 0.0 && l <= 1.0) {
            return Err(DmpError::InvalidParameter {
                name: "forgetting_factor",
                reason: format!("must be in (0, 1], got {l}"),
            });
        }
        positive("initial_p", self.initial_p)?;
        positive("p_floor", self.p_floor)?;
        positive("p_ceiling", self.p_ceiling)?;
        if self.p_floor > self.p_ceiling {
            return Err(DmpError::InvalidParameter {
                name: "p_floor",
                reason: format!(
                    "must not exceed p_ceiling ({} > {})",
                    self.p_floor, self.p_ceiling
                ),
            });
        }
        Ok(())
    }
}

/// Per-kernel recursive least squares on the weights of a [`PeriodicDmp`].
///
/// For kernel `i` of a DOF with amplitude `r`, at activation `Γ_i`:
///
/// ```text
/// P_i ← P_i / (λ + Γ_i r² P_i)           (14)
/// w_i ← w_i + Γ_i P_i r e                (13)
/// e   = f_targ − w_i r   (imitation, 15)  or any error signal e_j
/// ```
///
/// Eq. (14) as printed reads `(P − P² r² / (Γ_i + P r²)) / λ`; the weighted
/// recursive least-squares derivation (and Ude et al. 2010) give `λ/Γ_i` in
/// place of `Γ_i` in that denominator, which is the form above after
/// simplification. It also needs no division by `Γ_i`, so kernels far from the
/// phase (`Γ_i → 0`) are safe. `P_i` is kept in `[p_floor, p_ceiling]`.
///
/// `Ilwr` holds the `P_i`; the weights live in the DMP so that it can run.
#[derive(Debug, Clone)]
pub struct Ilwr {
    cfg: IlwrConfig,
    dof: usize,
    n: usize,
    p: Vec<f64>,
    psi: Vec<f64>,
    /// The phase (bits) at which `psi` was evaluated by
    /// [`Ilwr::update_with_error_at_phase`], and the kernel widths it was
    /// evaluated with: a later call at the same phase with the same kernels
    /// (the Derived law, one call per adapted DOF each cycle) reuses it.
    /// `None` when `psi` holds something else.
    psi_phase: Option<u64>,
    psi_widths: Vec<f64>,
    /// λ per DOF (the configuration's, unless set otherwise).
    lambda: Vec<f64>,
}

impl Ilwr {
    /// Regression state for a DMP of `dof` DOFs and `n_kernels` kernels.
    pub fn new(dof: usize, n_kernels: usize, config: IlwrConfig) -> Result<Self> {
        config.validate()?;
        if dof == 0 || n_kernels == 0 {
            return Err(DmpError::InvalidParameter {
                name: "n_kernels",
                reason: "dof and n_kernels must be at least 1".into(),
            });
        }
        Ok(Self {
            p: vec![config.initial_p; dof * n_kernels],
            psi: vec![0.0; n_kernels],
            psi_phase: None,
            psi_widths: vec![0.0; n_kernels],
            lambda: vec![config.forgetting_factor; dof],
            cfg: config,
            dof,
            n: n_kernels,
        })
    }

    /// Regression state sized for `dmp`.
    pub fn for_dmp(dmp: &PeriodicDmp, config: IlwrConfig) -> Result<Self> {
        Self::new(dmp.dof(), dmp.n_kernels(), config)
    }

    /// The parameters.
    #[must_use]
    pub fn config(&self) -> &IlwrConfig {
        &self.cfg
    }

    /// Inverse covariances `P_i`, row-major like the DMP's weights.
    #[must_use]
    pub fn p(&self) -> &[f64] {
        &self.p
    }

    /// Gives DOF `dof` its own forgetting factor λ (in (0, 1]), instead of
    /// the configuration's.
    ///
    /// # Errors
    /// [`DmpError::InvalidParameter`] for a DOF out of range or a λ outside (0, 1].
    pub fn set_forgetting_factor(&mut self, dof: usize, lambda: f64) -> Result<()> {
        IlwrConfig {
            forgetting_factor: lambda,
            ..self.cfg.clone()
        }
        .validate()?;
        let slot = self.lambda.get_mut(dof).ok_or(DmpError::InvalidParameter {
            name: "dof",
            reason: format!("DOF {dof} of {}", self.dof),
        })?;
        *slot = lambda;
        Ok(())
    }

    /// The forgetting factor λ of DOF `dof` (the configuration's unless set).
    #[must_use]
    pub fn forgetting_factor(&self, dof: usize) -> f64 {
        self.lambda
            .get(dof)
            .copied()
            .unwrap_or(self.cfg.forgetting_factor)
    }

    /// Restarts the regression (`P_i` back to the initial value); weights are untouched.
    pub fn reset(&mut self) {
        self.p.iter_mut().for_each(|p| *p = self.cfg.initial_p);
    }

    fn check_dof(&self, dmp: &PeriodicDmp, dof: usize) -> Result<()> {
        self.check(dmp)?;
        if dof < self.dof {
            Ok(())
        } else {
            Err(DmpError::SizeMismatch {
                what: "dof index (must be < dof)",
                expected: self.dof,
                got: dof,
            })
        }
    }

    fn check(&self, dmp: &PeriodicDmp) -> Result<()> {
        check_len("dmp dof", self.dof, dmp.dof())?;
        check_len("dmp n_kernels", self.n, dmp.n_kernels())
    }

    /// The target of the forcing term for imitation, eq. (12):
    /// `f_targ = ÿ/Ω² − α_z (β_z (g − y) − ẏ/Ω)`, using the DMP's `Ω`, `g` and gains.
    #[must_use]
    pub fn forcing_target(dmp: &PeriodicDmp, dof: usize, y: f64, yd: f64, ydd: f64) -> f64 {
        let c = dmp.config();
        let omega = dmp.frequency();
        ydd / (omega * omega) - c.alpha_z * (c.beta_z * (dmp.goal()[dof] - y) - yd / omega)
    }

    /// Imitation, eqs. (12)–(15), for every DOF at the DMP's current phase:
    /// `y`, `yd`, `ydd` are the demonstrated position, velocity and acceleration.
    pub fn update_imitation(
        &mut self,
        dmp: &mut PeriodicDmp,
        y: &[f64],
        yd: &[f64],
        ydd: &[f64],
    ) -> Result<()> {
        self.check(dmp)?;
        check_len("y", self.dof, y.len())?;
        check_len("yd", self.dof, yd.len())?;
        check_len("ydd", self.dof, ydd.len())?;
        all_finite("y", y)?;
        all_finite("yd", yd)?;
        all_finite("ydd", ydd)?;
        for d in 0..self.dof {
            let f_targ = Self::forcing_target(dmp, d, y[d], yd[d], ydd[d]);
            self.update_dof(dmp, d, Target::Imitation(f_targ));
        }
        Ok(())
    }

    /// Imitation, eqs. (12)–(15), for one DOF only (the others are untouched):
    /// used by the Changing-the-reference method, which learns the resolved
    /// reference in the directions that `S_F` selects.
    pub fn update_imitation_dof(
        &mut self,
        dmp: &mut PeriodicDmp,
        dof: usize,
        y: f64,
        yd: f64,
        ydd: f64,
    ) -> Result<()> {
        let f_targ = self.imitation_target(dmp, dof, y, yd, ydd)?;
        self.update_dof(dmp, dof, Target::Imitation(f_targ));
        Ok(())
    }

    /// The checks of one DOF's imitation sample, and its forcing target.
    fn imitation_target(
        &self,
        dmp: &PeriodicDmp,
        dof: usize,
        y: f64,
        yd: f64,
        ydd: f64,
    ) -> Result<f64> {
        self.check_dof(dmp, dof)?;
        finite("y", y)?;
        finite("yd", yd)?;
        finite("ydd", ydd)?;
        Ok(Self::forcing_target(dmp, dof, y, yd, ydd))
    }

    /// Eqs. (13)–(14) with an error signal `e_j` in place of (15) for one DOF:
    /// the hook of the Direct (22) and Derived (24) methods and of coaching
    /// (25), (26), (32), (37). With `e = 0` the weights do not change.
    pub fn update_with_error(&mut self, dmp: &mut PeriodicDmp, dof: usize, e: f64) -> Result<()> {
        self.check_dof(dmp, dof)?;
        finite("e", e)?;
        self.update_dof(dmp, dof, Target::Error(e));
        Ok(())
    }

    /// Like [`Ilwr::update_imitation_dof`], but the sample is attributed to
    /// the kernels at `phase` instead of the DMP's current phase.
    pub fn update_imitation_dof_at_phase(
        &mut self,
        dmp: &mut PeriodicDmp,
        dof: usize,
        y: f64,
        yd: f64,
        ydd: f64,
        phase: f64,
    ) -> Result<()> {
        finite("phase", phase)?;
        let f_targ = self.imitation_target(dmp, dof, y, yd, ydd)?;
        self.update_dof_at(dmp, dof, Target::Imitation(f_targ), phase);
        Ok(())
    }

    /// Like [`Ilwr::update_with_error`], but the error is attributed to the
    /// kernels at `phase` instead of the DMP's current phase: for an error
    /// that was measured earlier in the period, or comes out of a filter with
    /// a known delay (the Derived method compensates its derivative filter's
    /// delay this way).
    pub fn update_with_error_at_phase(
        &mut self,
        dmp: &mut PeriodicDmp,
        dof: usize,
        e: f64,
        phase: f64,
    ) -> Result<()> {
        self.check_dof(dmp, dof)?;
        finite("e", e)?;
        finite("phase", phase)?;
        self.update_dof_at(dmp, dof, Target::Error(e), phase);
        Ok(())
    }

    /// The activations at `phase` into `self.psi` (kept while the phase and
    /// the widths stay the same).
    fn activations_at(&mut self, dmp: &PeriodicDmp, phase: f64) {
        let widths = dmp.kernels().widths();
        if self.psi_phase != Some(phase.to_bits()) || self.psi_widths != widths {
            dmp.kernels().activations(phase, &mut self.psi);
            self.psi_widths.copy_from_slice(widths);
            self.psi_phase = Some(phase.to_bits());
        }
    }

    fn update_dof(&mut self, dmp: &mut PeriodicDmp, d: usize, target: Target) {
        self.apply_at(dmp, d, target, true);
    }

    /// [`Self::update_dof`] with the activations at `phase`.
    fn update_dof_at(&mut self, dmp: &mut PeriodicDmp, d: usize, target: Target, phase: f64) {
        self.activations_at(dmp, phase);
        self.apply_at(dmp, d, target, false);
    }

    /// Eqs. (13)–(14) for DOF `d`, with the activations at the DMP's current
    /// phase (`current`) or those already in `self.psi`.
    fn apply_at(&mut self, dmp: &mut PeriodicDmp, d: usize, target: Target, current: bool) {
        if current {
            self.psi.copy_from_slice(dmp.activations());
            self.psi_phase = None;
        }
        let n = self.n;
        let r = dmp.amplitude()[d];
        let r2 = r * r;
        let lambda = self.lambda[d];
        let (lo, hi) = (self.cfg.p_floor, self.cfg.p_ceiling);
        let w = &mut dmp.weights_mut()[d * n..(d + 1) * n];
        let p = &mut self.p[d * n..(d + 1) * n];
        for ((wi, pi), &g) in w.iter_mut().zip(p.iter_mut()).zip(&self.psi) {
            let pn = (*pi / (lambda + g * r2 * *pi)).clamp(lo, hi); // (14)
            *pi = pn;
            let e = match target {
                Target::Imitation(f) => f - *wi * r, // (15)
                Target::Error(e) => e,
            };
            *wi += g * pn * r * e; // (13)
        }
    }
}

#[derive(Clone, Copy)]
enum Target {
    Imitation(f64),
    Error(f64),
}
