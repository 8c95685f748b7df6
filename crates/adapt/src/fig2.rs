//! The paper's §5.1 experiment (Fig. 2): a 1-DOF elastic environment with a
//! tilted surface, on which the three adaptation methods are compared.
//!
//! The robot follows its command exactly. The surface height under the tool
//! along one period is a triangle ("saw") wave: a tilted table under a
//! left–right sweep at constant speed. The contact force is
//! `F = k_env (y_0 − y)` when the tool is below the surface height `y_0` and 0
//! otherwise; the goal is the force `F_0`, i.e. the position
//! `y* = y_0 − F_0 / k_env`. The DMP starts with the flat motion `y = y*`'s
//! mean, so the robot starts in contact with an error that follows the saw.

use crate::adaptation::{AdaptationConfig, ForceAdaptation, ForceSample, Method};
use crate::error::Result;
use perimo_dmp::{DmpConfig, Ilwr, IlwrConfig, PeriodicDmp};
use std::f64::consts::TAU;

/// Parameters of the experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct Fig2Config {
    /// Frequency of the wiping motion, Hz.
    pub frequency_hz: f64,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Periods to run.
    pub periods: usize,
    /// Amplitude of the saw (half its peak-to-peak), m.
    pub saw_amplitude: f64,
    /// Environment stiffness `k_env`, N/m.
    pub k_env: f64,
    /// Desired force `F_0`, N.
    pub force: f64,
    /// Kernels of the 1-DOF DMP.
    pub n_kernels: usize,
    /// Standard deviation of white noise added to the measured force, N.
    pub force_noise_std: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for Fig2Config {
    fn default() -> Self {
        Self {
            frequency_hz: 0.5,
            rate_hz: 500.0,
            periods: 30,
            saw_amplitude: 0.02,
            k_env: 2000.0,
            force: 6.0,
            n_kernels: 50,
            force_noise_std: 0.0,
            seed: 1,
        }
    }
}

/// Gains used for each method in the experiment.
#[must_use]
pub fn fig2_gains(method: Method) -> AdaptationConfig {
    let mut cfg = AdaptationConfig::new(1, method);
    cfg.selection = vec![true];
    cfg.max_force_error = 50.0;
    cfg.approach_speed = 0.2;
    match method {
        Method::ChangeReference => {
            cfg.k_i = vec![2.5e-3];
            cfg.k_p = vec![1e-4];
        }
        // 0.5 mm/N of position change with the default α_z β_z = 576.
        Method::Derived => cfg.k_l = 0.288,
        Method::Direct => {}
    }
    cfg
}

/// The surface height under the tool at phase `phi`: a triangle wave of
/// amplitude `a` around 0.
#[must_use]
pub fn saw(phi: f64, a: f64) -> f64 {
    let x = phi.rem_euclid(TAU) / TAU; // 0..1
    a * (4.0 * (x - 0.5).abs() - 1.0)
}

/// Result of one run: the RMS position error `y − y*` per period, m, and the
/// RMS force error per period, N.
#[derive(Debug, Clone, PartialEq)]
pub struct Fig2Run {
    /// The method (`None`: no adaptation).
    pub method: Option<Method>,
    /// RMS of `y − y*` in each period, m.
    pub position_rms: Vec<f64>,
    /// RMS of `F_0 − F` in each period, N.
    pub force_rms: Vec<f64>,
    /// One sample per control step of the last period: (phase, y*, y).
    pub last_period: Vec<(f64, f64, f64)>,
}

/// Runs one method (or none) for `cfg.periods` periods.
pub fn run_fig2(method: Option<Method>, cfg: &Fig2Config) -> Result<Fig2Run> {
    let omega = TAU * cfg.frequency_hz;
    let dt = 1.0 / cfg.rate_hz;
    let mut dmp = PeriodicDmp::new(DmpConfig::new(1, cfg.n_kernels), omega)?;
    let mut ilwr = Ilwr::for_dmp(
        &dmp,
        IlwrConfig {
            forgetting_factor: 0.999,
            ..IlwrConfig::default()
        },
    )?;
    // The robot starts at the ideal position's mean: in contact, on average at F_0.
    let y_mean = -cfg.force / cfg.k_env;
    dmp.set_goal_immediate(&[y_mean])?;
    dmp.set_state(&[y_mean], &[0.0])?;
    // The robot has learned its (flat) motion before: a few periods of
    // imitation bring the regression's P_i to their steady state.
    let steps = (cfg.rate_hz / cfg.frequency_hz).round() as usize;
    for _ in 0..3 * steps {
        dmp.step(dt, &[])?;
        ilwr.update_imitation(&mut dmp, &[y_mean], &[0.0], &[0.0])?;
    }
    let mut law = ForceAdaptation::new(fig2_gains(method.unwrap_or(Method::Direct)), 1)?;
    if method.is_none() {
        law.set_enabled(false, false);
    }
    let mut rng = Lcg(cfg.seed.wrapping_mul(6364136223846793005).wrapping_add(1));
    let mut run = Fig2Run {
        method,
        position_rms: Vec::with_capacity(cfg.periods),
        force_rms: Vec::with_capacity(cfg.periods),
        last_period: Vec::with_capacity(steps),
    };
    let mut y_cmd = y_mean;
    for p in 0..cfg.periods {
        let (mut sq_y, mut sq_f) = (0.0, 0.0);
        for _ in 0..steps {
            let phi = dmp.phase();
            let y0 = saw(phi, cfg.saw_amplitude);
            let f_true = if y_cmd < y0 {
                cfg.k_env * (y0 - y_cmd)
            } else {
                0.0
            };
            let f_meas = f_true + cfg.force_noise_std * rng.gauss();
            let force = ForceSample {
                measured: &[f_meas],
                desired: &[cfg.force],
            };
            law.update(&mut dmp, &mut ilwr, &force, &[], dt)?;
            y_cmd = law.command()[0];
            // Error at the new phase, against the new command.
            let phi_n = dmp.phase();
            let y_star = saw(phi_n, cfg.saw_amplitude) - cfg.force / cfg.k_env;
            let f_n = if y_cmd < y_star + cfg.force / cfg.k_env {
                cfg.k_env * (y_star + cfg.force / cfg.k_env - y_cmd)
            } else {
                0.0
            };
            sq_y += (y_cmd - y_star).powi(2);
            sq_f += (cfg.force - f_n).powi(2);
            if p + 1 == cfg.periods {
                run.last_period.push((phi_n, y_star, y_cmd));
            }
        }
        run.position_rms.push((sq_y / steps as f64).sqrt());
        run.force_rms.push((sq_f / steps as f64).sqrt());
    }
    Ok(run)
}

/// A small deterministic Gaussian source (the experiment must not depend on
/// a random-number crate).
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn gauss(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (TAU * u2).cos()
    }
}
