//! Multi-DOF periodic DMP, eqs. (1)–(5).

use crate::error::{DmpError, Result, all_finite, check_len, finite, positive};
use crate::exp::LANES;
use crate::kernels::Kernels;
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// `steps` semi-implicit Euler sub-steps of eqs. (1)-(2) composed into one
/// affine map, shared by all DOFs.
///
/// One sub-step of length `h`, with the goal `g`, the forcing term `f` and the
/// coupling `C` held, in the deviation `u = y − g`:
///
/// ```text
/// ż  = Ω (α_z (β_z (g − y) − z) + f + C) = −A u − B z + E,
///      A = Ω α_z β_z,  B = Ω α_z,  E = Ω (f + C)
/// z' = z + h ż         = −h A u + (1 − h B) z + h E
/// u' = u + h Ω z'      = (1 − h² Ω A) u + h Ω (1 − h B) z + h² Ω E
/// ```
///
/// that is `s' = M s + b E` with `s = (u, z)`, `b = (h² Ω, h)`; `steps` of them
/// are `s_k = P s + R E`, `P = M^k`, `R = Σ_{j<k} M^j b`. The same arithmetic
/// in another order: the result differs from the sub-steps one after the
/// other by rounding (about 1e-15 of the state's magnitude, tests/vectorised.rs),
/// and the chain of dependent operations per DOF is 4 deep instead of 11 per
/// sub-step.
#[derive(Debug, Clone, Copy)]
struct SubSteps {
    /// The cycle `dt` and frequency `Ω` (bits) this is for.
    dt: u64,
    omega: u64,
    /// Sub-step length `h = dt / k`, `k = ceil(dt Ω α_z / 0.1)` in `[1, 1000]`.
    h: f64,
    /// Whether `k > 1`: `P`, `R` are those of the first `k − 1` sub-steps.
    composed: bool,
    p: [[f64; 2]; 2],
    r: [f64; 2],
}

impl SubSteps {
    /// The sub-steps of a cycle `dt` at frequency `omega` with gains `az`,
    /// `bz`, each at most `max_phase / (Ω α_z)` long.
    fn new(dt: f64, omega: f64, az: f64, bz: f64, max_phase: f64) -> Self {
        let k = (dt * omega * az / max_phase).ceil().clamp(1.0, 1000.0) as usize;
        let h = dt / k as f64;
        let a = omega * az * bz;
        let b = omega * az;
        let m = [
            [1.0 - h * h * omega * a, h * omega * (1.0 - h * b)],
            [-h * a, 1.0 - h * b],
        ];
        let bv = [h * h * omega, h];
        let mut p = [[1.0, 0.0], [0.0, 1.0]];
        let mut r = [0.0, 0.0];
        for _ in 1..k {
            p = [
                [
                    m[0][0] * p[0][0] + m[0][1] * p[1][0],
                    m[0][0] * p[0][1] + m[0][1] * p[1][1],
                ],
                [
                    m[1][0] * p[0][0] + m[1][1] * p[1][0],
                    m[1][0] * p[0][1] + m[1][1] * p[1][1],
                ],
            ];
            r = [
                m[0][0] * r[0] + m[0][1] * r[1] + bv[0],
                m[1][0] * r[0] + m[1][1] * r[1] + bv[1],
            ];
        }
        Self {
            dt: dt.to_bits(),
            omega: omega.to_bits(),
            h,
            composed: k > 1,
            p,
            r,
        }
    }

    fn is_for(&self, dt: f64, omega: f64) -> bool {
        self.dt == dt.to_bits() && self.omega == omega.to_bits()
    }
}

/// `Σ w_i Γ_i` of eq. (3) for each of the `B` weight rows, over the kernel
/// ranges `runs` of the activations `psi` (the kernels outside them are
/// exactly 0), in 4 lanes: lane `l` adds the terms of kernels `a + 4m + l` of
/// each run `(a, b)` in order (a run's last partial chunk into lanes 0, 1, 2),
/// from −0.0; the sum is `(s_0 + s_1) + (s_2 + s_3)`.
///
/// Not the kernel order of a plain sum: the result differs from it by
/// rounding (a few ulp of `Σ |w_i Γ_i|`), but it is the same on every
/// processor: [`weighted_sums_avx2`] is this code compiled for AVX2, the same
/// IEEE operations in the same order (no fused multiply-add), so 4 lanes are
/// one 256-bit instruction instead of two SSE2 ones.
///
/// Every run must lie within each row and `psi` (`Kernels` writes them so).
#[inline(always)]
fn weighted_sums<const B: usize>(
    rows: [&[f64]; B],
    psi: &[f64],
    runs: &[(usize, usize)],
) -> [f64; B] {
    let mut acc = [[-0.0f64; LANES]; B];
    for &(a, b) in runs {
        let p = &psi[a..b];
        let w: [&[f64]; B] = std::array::from_fn(|j| &rows[j][a..b]);
        let mut i = 0;
        while i < p.len() {
            // A whole chunk of 4, or the run's last kernels padded with 0
            // (0 · 0 adds +0 to the lane, as the AVX2 code's masked load).
            let lane = |v: &[f64], l: usize| v.get(i + l).copied().unwrap_or(0.0);
            let pv: [f64; LANES] = std::array::from_fn(|l| lane(p, l));
            for j in 0..B {
                for l in 0..LANES {
                    acc[j][l] += lane(w[j], l) * pv[l];
                }
            }
            i += LANES;
        }
    }
    acc.map(|s| (s[0] + s[1]) + (s[2] + s[3]))
}

/// [`weighted_sums`] in 256-bit AVX2 instructions: the same IEEE operations
/// in the same order on each lane (no fused multiply-add), so bit for bit
/// the same result (tested); a run's last partial chunk by a masked load,
/// which reads only the kernels of the run.
///
/// # Safety
/// The processor must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn weighted_sums_avx2<const B: usize>(
    rows: [&[f64]; B],
    psi: &[f64],
    runs: &[(usize, usize)],
) -> [f64; B] {
    use std::arch::x86_64::*;
    /// `MASK[4 − k..][..4]` selects the first `k` lanes.
    const MASK: [i64; 8] = [-1, -1, -1, -1, 0, 0, 0, 0];
    let mut acc = [_mm256_set1_pd(-0.0); B];
    // No closures or `array::from_fn` here: they would not be inlined into
    // this AVX2 function.
    let mut w = [std::ptr::null::<f64>(); B];
    for &(a, b) in runs {
        let p = &psi[a..b];
        let len = p.len();
        for j in 0..B {
            w[j] = rows[j][a..b].as_ptr(); // `len` entries, as `p`
        }
        let mut i = 0;
        while i + LANES <= len {
            // SAFETY: `i + 4 ≤ len`, and `p` and every `w[j]` have `len`
            // entries (all sliced `a..b`): the 4 loads are inside them.
            unsafe {
                let pv = _mm256_loadu_pd(p.as_ptr().add(i));
                for j in 0..B {
                    let wv = _mm256_loadu_pd(w[j].add(i));
                    acc[j] = _mm256_add_pd(acc[j], _mm256_mul_pd(wv, pv));
                }
            }
            i += LANES;
        }
        let rest = len - i; // 0 to 3
        if rest > 0 {
            // SAFETY: the mask enables lanes `0..rest`, which are inside `p`
            // and every `w[j]` (`i + rest = len`); the disabled lanes are not
            // read (and give 0). `MASK[4 − rest..]` has 4 + rest ≥ 4 entries.
            unsafe {
                let m = _mm256_loadu_si256(MASK[LANES - rest..].as_ptr().cast());
                let pv = _mm256_maskload_pd(p.as_ptr().add(i), m);
                for j in 0..B {
                    let wv = _mm256_maskload_pd(w[j].add(i), m);
                    acc[j] = _mm256_add_pd(acc[j], _mm256_mul_pd(wv, pv));
                }
            }
        }
    }
    let mut out = [0.0; B];
    let mut s = [0.0; LANES];
    for j in 0..B {
        // SAFETY: `s` is 4 `f64`s, 32 bytes.
        unsafe { _mm256_storeu_pd(s.as_mut_ptr(), acc[j]) };
        out[j] = (s[0] + s[1]) + (s[2] + s[3]);
    }
    out
}

/// Parameters of a [`PeriodicDmp`]: the fixed description, sized once.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DmpConfig {
    /// Number of degrees of freedom (task-space coordinates or joints).
    pub dof: usize,
    /// Number of kernels `N` of eq. (3).
    pub n_kernels: usize,
    /// Kernel width `h_i` of eq. (4); `None` gives the default `2.5 N`.
    pub kernel_width: Option<f64>,
    /// `α_z` of eq. (1).
    pub alpha_z: f64,
    /// `β_z` of eq. (1). `α_z = 4 β_z` is critically damped.
    pub beta_z: f64,
    /// Time constant, s, with which [`PeriodicDmp::set_goal`],
    /// [`PeriodicDmp::set_frequency`] and [`PeriodicDmp::set_amplitude`] take
    /// effect (first-order approach to the new value); 0 for immediate.
    pub modulation_time_constant: f64,
}

impl DmpConfig {
    /// `dof` DOFs and `n_kernels` kernels with the defaults: `h = 2.5 N`,
    /// `α_z = 48`, `β_z = 12` (critically damped, as Ude et al. 2010),
    /// modulation time constant 0.5 s.
    ///
    /// High gains keep the DMP's own lag (a critically damped pair at
    /// `Ω α_z / 2` rad/s) well above the harmonics the kernels can represent,
    /// which the force adaptation laws need to stay stable (see
    /// `perimo_adapt::adaptation`); [`PeriodicDmp::step`] sub-steps so that
    /// they integrate accurately at the control rate.
    #[must_use]
    pub fn new(dof: usize, n_kernels: usize) -> Self {
        Self {
            dof,
            n_kernels,
            kernel_width: None,
            alpha_z: 48.0,
            beta_z: 12.0,
            modulation_time_constant: 0.5,
        }
    }

    /// The kernel width actually used.
    #[must_use]
    pub fn width(&self) -> f64 {
        self.kernel_width
            .unwrap_or_else(|| Kernels::default_width(self.n_kernels))
    }

    /// Checks every parameter, naming the first that is wrong.
    pub fn validate(&self) -> Result<()> {
        if self.dof == 0 {
            return Err(DmpError::InvalidParameter {
                name: "dof",
                reason: "must be at least 1".into(),
            });
        }
        if self.n_kernels == 0 {
            return Err(DmpError::InvalidParameter {
                name: "n_kernels",
                reason: "must be at least 1".into(),
            });
        }
        if self.dof > 1024 || self.n_kernels > 4096 {
            return Err(DmpError::InvalidParameter {
                name: "n_kernels",
                reason: format!(
                    "at most 1024 DOFs and 4096 kernels, got {} x {}",
                    self.dof, self.n_kernels
                ),
            });
        }
        positive("kernel_width", self.width())?;
        positive("alpha_z", self.alpha_z)?;
        positive("beta_z", self.beta_z)?;
        crate::error::non_negative("modulation_time_constant", self.modulation_time_constant)?;
        Ok(())
    }
}

/// A periodic dynamic movement primitive with any number of DOFs sharing one
/// phase:
///
/// ```text
/// ż = Ω (α_z (β_z (g − y) − z) + f(φ) + C)     (1), with the coupling C of (23), (28)
/// ẏ = Ω z                                       (2)
/// f(φ) = r Σ w_i Γ_i(φ) / Σ Γ_i(φ)              (3)
/// φ̇ = Ω                                         (5)
/// ```
///
/// `y` is the position, `Ω z` the velocity; `g` the goal (centre of the
/// oscillation), `r` the amplitude, `Ω` the frequency in rad/s.
/// [`PeriodicDmp::step`] integrates one control cycle with semi-implicit Euler
/// (velocity first, then position with the new velocity), the forcing term
/// held over the cycle and the linear part in sub-steps of at most
/// `0.1 / (Ω α_z)` s (all but the last composed into one linear map, equal to
/// the sub-steps one after the other within rounding), and allocates nothing.
///
/// # Example
/// ```
/// use perimo_dmp::{DmpConfig, PeriodicDmp};
/// let mut dmp = PeriodicDmp::new(DmpConfig::new(2, 25), std::f64::consts::TAU).unwrap();
/// dmp.weights_mut()[0] = 1.0; // kernel 0 of DOF 0
/// for _ in 0..500 {
///     dmp.step(0.002, &[]).unwrap();
/// }
/// assert!(dmp.y().iter().all(|v| v.is_finite()));
/// ```
#[derive(Debug, Clone)]
pub struct PeriodicDmp {
    cfg: DmpConfig,
    kernels: Kernels,
    weights: Vec<f64>,
    goal: Vec<f64>,
    goal_target: Vec<f64>,
    amplitude: Vec<f64>,
    amplitude_target: Vec<f64>,
    omega: f64,
    omega_target: f64,
    phi: f64,
    y: Vec<f64>,
    z: Vec<f64>,
    zdot: Vec<f64>,
    forcing: Vec<f64>,
    psi: Vec<f64>,
    psi_sum: f64,
    /// Kernel index ranges outside of which `psi` is exactly 0 (at most one
    /// per chunk of 4 kernels; one or two in practice): eq. (3) sums over these.
    runs: Vec<(usize, usize)>,
    /// The sub-steps of the last `(dt, Ω)` (see [`SubSteps`]), reused while
    /// neither changes.
    substeps: SubSteps,
    /// The `dt` (bits) that `modulation_factor` was computed for.
    modulation_dt: u64,
    /// `1 − exp(−dt / τ)` for `modulation_dt` (`exp` is not called again
    /// while `dt` stays the same, as in a control loop).
    modulation_factor: f64,
    periods: u64,
}

impl PeriodicDmp {
    /// A DMP with all weights 0, goal 0, amplitude 1, at rest at phase 0,
    /// running at frequency `omega` (rad/s, > 0).
    pub fn new(config: DmpConfig, omega: f64) -> Result<Self> {
        config.validate()?;
        positive("omega", omega)?;
        let kernels = Kernels::new(config.n_kernels, config.width())?;
        let (d, n) = (config.dof, config.n_kernels);
        let mut dmp = Self {
            runs: Vec::with_capacity(kernels.chunks() + 1),
            kernels,
            weights: vec![0.0; d * n],
            goal: vec![0.0; d],
            goal_target: vec![0.0; d],
            amplitude: vec![1.0; d],
            amplitude_target: vec![1.0; d],
            omega,
            omega_target: omega,
            phi: 0.0,
            y: vec![0.0; d],
            z: vec![0.0; d],
            zdot: vec![0.0; d],
            forcing: vec![0.0; d],
            psi: vec![0.0; n],
            psi_sum: 0.0,
            substeps: SubSteps::new(0.0, f64::NAN, 1.0, 1.0, 1.0),
            modulation_dt: f64::NAN.to_bits(),
            modulation_factor: 0.0,
            periods: 0,
            cfg: config,
        };
        dmp.refresh_activations();
        Ok(dmp)
    }

    /// The parameters.
    #[must_use]
    pub fn config(&self) -> &DmpConfig {
        &self.cfg
    }

    /// The kernels of eq. (4).
    #[must_use]
    pub fn kernels(&self) -> &Kernels {
        &self.kernels
    }

    /// Number of DOFs.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.cfg.dof
    }

    /// Number of kernels `N`.
    #[must_use]
    pub fn n_kernels(&self) -> usize {
        self.cfg.n_kernels
    }

    /// The activations at the current phase, and the runs of kernels that
    /// are not exactly 0.
    fn refresh_activations(&mut self) {
        self.psi_sum = self
            .kernels
            .activations_runs(self.phi, &mut self.psi, Some(&mut self.runs));
    }

    /// Advances one control cycle of `dt` seconds. `coupling` is the external
    /// term `C` added inside eq. (1) per DOF (the force feedback `d(F)` of (23),
    /// the gesture field `C_y` of (28)); pass `&[]` for none. Invalid input is
    /// rejected and leaves the state unchanged.
    pub fn step(&mut self, dt: f64, coupling: &[f64]) -> Result<()> {
        positive("dt", dt)?;
        if !coupling.is_empty() {
            check_len("coupling", self.cfg.dof, coupling.len())?;
            all_finite("coupling", coupling)?;
        }
        // Smooth modulation of Ω, g, r towards their targets.
        if dt.to_bits() != self.modulation_dt {
            let tc = self.cfg.modulation_time_constant;
            self.modulation_factor = if tc > 0.0 {
                1.0 - (-dt / tc).exp()
            } else {
                1.0
            };
            self.modulation_dt = dt.to_bits();
        }
        let a = self.modulation_factor;
        self.omega += a * (self.omega_target - self.omega);
        // g and r approach their targets the same way, per block of DOFs in
        // `step_block`.
        let omega = self.omega;
        let inv_sum = 1.0 / self.psi_sum.max(f64::MIN_POSITIVE);
        if !self.substeps.is_for(dt, omega) {
            let (az, bz) = (self.cfg.alpha_z, self.cfg.beta_z);
            self.substeps = SubSteps::new(dt, omega, az, bz, 0.1);
        }
        // DOFs in blocks of 8, 6, 4, 2 or 1: within a block the DOFs' dependency
        // chains (the sum of eq. (3), the sub-steps of (1)-(2)) are
        // interleaved, so they run in parallel instead of one after the other.
        let mut d0 = 0;
        while d0 < self.cfg.dof {
            let left = self.cfg.dof - d0;
            d0 += if left >= 8 {
                self.step_block::<8>(d0, coupling, a, inv_sum)
            } else if left >= 6 {
                self.step_block::<6>(d0, coupling, a, inv_sum)
            } else if left >= 4 {
                self.step_block::<4>(d0, coupling, a, inv_sum)
            } else if left >= 2 {
                self.step_block::<2>(d0, coupling, a, inv_sum)
            } else {
                self.step_block::<1>(d0, coupling, a, inv_sum)
            };
        }
        self.phi += dt * omega; // (5)
        if self.phi >= TAU {
            self.phi -= TAU * (self.phi / TAU).floor();
            self.periods += 1;
        }
        self.refresh_activations();
        Ok(())
    }

    /// The modulation of g and r (factor `modulation`), eqs. (3), (1), (2)
    /// for the `B` DOFs from `d0`; returns `B`.
    ///
    /// Eq. (3), `f = r Σ w_i Γ_i / Σ Γ_i`, sums over the kernels whose
    /// activation is not exactly 0 (the `runs`), in 4 lanes
    /// ([`weighted_sums`]). (A non-finite weight of a kernel outside the runs
    /// is skipped instead of making the sum NaN.)
    ///
    /// Eqs. (1)-(2) with the forcing term held over the cycle: all sub-steps
    /// but the last through the composed map of [`SubSteps`], then the last
    /// one as written.
    #[inline(always)]
    fn step_block<const B: usize>(
        &mut self,
        d0: usize,
        coupling: &[f64],
        modulation: f64,
        inv_sum: f64,
    ) -> usize {
        let n = self.cfg.n_kernels;
        let omega = self.omega;
        let (az, bz) = (self.cfg.alpha_z, self.cfg.beta_z);
        let map = &self.substeps;
        let h = map.h;
        let psi = &self.psi[..n];
        let rows: [&[f64]; B] =
            std::array::from_fn(|j| &self.weights[(d0 + j) * n..(d0 + j + 1) * n]);
        #[cfg(target_arch = "x86_64")]
        let wsum = if self.kernels.has_avx2() {
            // SAFETY: `has_avx2` is true only where `is_x86_feature_detected!`
            // found AVX2 on this processor (`Kernels::with_widths`).
            unsafe { weighted_sums_avx2::<B>(rows, psi, &self.runs) }
        } else {
            weighted_sums::<B>(rows, psi, &self.runs)
        };
        #[cfg(not(target_arch = "x86_64"))]
        let wsum = weighted_sums::<B>(rows, psi, &self.runs);
        // The block's DOFs copied in (and out, below) with one slice each:
        // fixed-size copies, no check per DOF.
        let block = d0..d0 + B;
        let (mut r, mut g, mut rt, mut gt) = ([0.0; B], [0.0; B], [0.0; B], [0.0; B]);
        r.copy_from_slice(&self.amplitude[block.clone()]);
        g.copy_from_slice(&self.goal[block.clone()]);
        rt.copy_from_slice(&self.amplitude_target[block.clone()]);
        gt.copy_from_slice(&self.goal_target[block.clone()]);
        // Smooth modulation of g and r towards their targets.
        let a = modulation;
        for j in 0..B {
            g[j] += a * (gt[j] - g[j]);
            r[j] += a * (rt[j] - r[j]);
        }
        self.amplitude[block.clone()].copy_from_slice(&r);
        self.goal[block.clone()].copy_from_slice(&g);
        let (mut f, mut c, mut y, mut z) = ([0.0; B], [0.0; B], [0.0; B], [0.0; B]);
        if !coupling.is_empty() {
            c.copy_from_slice(&coupling[block.clone()]); // `dof` long (checked)
        }
        y.copy_from_slice(&self.y[block.clone()]);
        z.copy_from_slice(&self.z[block.clone()]);
        for j in 0..B {
            f[j] = r[j] * wsum[j] * inv_sum; // (3): r Σ w_i Γ_i / Σ Γ_i
        }
        if map.composed {
            let [[p00, p01], [p10, p11]] = map.p;
            let [r0, r1] = map.r;
            for j in 0..B {
                // In the deviation u = y − g from the goal (held over the
                // cycle), so that y and g cancel before the large gains
                // multiply them, as in the sub-steps.
                let e = omega * (f[j] + c[j]);
                let (u0, z0) = (y[j] - g[j], z[j]);
                let u = p00 * u0 + p01 * z0 + r0 * e;
                z[j] = p10 * u0 + p11 * z0 + r1 * e;
                y[j] = g[j] + u;
            }
        }
        let mut zd = [0.0; B];
        for j in 0..B {
            zd[j] = omega * (az * (bz * (g[j] - y[j]) - z[j]) + f[j] + c[j]); // (1)
            z[j] += h * zd[j];
            y[j] += h * omega * z[j]; // (2)
        }
        self.forcing[block.clone()].copy_from_slice(&f);
        self.zdot[block.clone()].copy_from_slice(&zd);
        self.z[block.clone()].copy_from_slice(&z);
        self.y[block].copy_from_slice(&y);
        B
    }

    /// Offline rollout of `out.len() / dof` steps of `dt` from a copy of the
    /// current state, positions written row-major (`out[k * dof + d]`); `self`
    /// is not changed. No coupling term.
    pub fn rollout(&self, dt: f64, out: &mut [f64]) -> Result<()> {
        positive("dt", dt)?;
        let d = self.cfg.dof;
        if !out.len().is_multiple_of(d) {
            return Err(DmpError::SizeMismatch {
                what: "rollout buffer (a multiple of dof)",
                expected: (out.len() / d + 1) * d,
                got: out.len(),
            });
        }
        let mut sim = self.clone();
        for row in out.chunks_exact_mut(d) {
            sim.step(dt, &[])?;
            row.copy_from_slice(&sim.y);
        }
        Ok(())
    }

    /// The forcing term `f(φ)` of DOF `dof` at any phase, eq. (3), without
    /// touching the state.
    #[must_use]
    pub fn forcing_at(&self, dof: usize, phase: f64, scratch: &mut [f64]) -> f64 {
        let n = self.cfg.n_kernels;
        let sum = self.kernels.activations(phase, &mut scratch[..n]);
        let w = &self.weights[dof * n..(dof + 1) * n];
        let wsum: f64 = w.iter().zip(scratch.iter()).map(|(w, p)| w * p).sum();
        self.amplitude[dof] * wsum / sum.max(f64::MIN_POSITIVE)
    }

    /// Positions `y`.
    #[must_use]
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// Scaled velocities `z` (the velocity is `Ω z`).
    #[must_use]
    pub fn z(&self) -> &[f64] {
        &self.z
    }

    /// Velocity of DOF `d`, `ẏ = Ω z`.
    #[must_use]
    pub fn velocity(&self, d: usize) -> f64 {
        self.omega * self.z[d]
    }

    /// Acceleration of DOF `d` at the last step, `ÿ = Ω ż`.
    #[must_use]
    pub fn acceleration(&self, d: usize) -> f64 {
        self.omega * self.zdot[d]
    }

    /// The forcing term `f` of each DOF at the last step.
    #[must_use]
    pub fn forcing(&self) -> &[f64] {
        &self.forcing
    }

    /// Sets the state `y`, `z` (e.g. to where the demonstration ended).
    pub fn set_state(&mut self, y: &[f64], z: &[f64]) -> Result<()> {
        check_len("y", self.cfg.dof, y.len())?;
        check_len("z", self.cfg.dof, z.len())?;
        all_finite("y", y)?;
        all_finite("z", z)?;
        self.y.copy_from_slice(y);
        self.z.copy_from_slice(z);
        Ok(())
    }

    /// Phase `φ` in `[0, 2π)`.
    #[must_use]
    pub fn phase(&self) -> f64 {
        self.phi
    }

    /// Completed periods since construction.
    #[must_use]
    pub fn periods(&self) -> u64 {
        self.periods
    }

    /// Sets the phase (wrapped into `[0, 2π)`), e.g. to follow an oscillator
    /// while learning.
    pub fn set_phase(&mut self, phase: f64) -> Result<()> {
        finite("phase", phase)?;
        // rem_euclid of a tiny negative number rounds to exactly 2π.
        let p = phase.rem_euclid(TAU);
        self.phi = if p >= TAU { 0.0 } else { p };
        self.refresh_activations();
        Ok(())
    }

    /// Kernel activations `Γ_i(φ)` at the current phase.
    #[must_use]
    pub fn activations(&self) -> &[f64] {
        &self.psi
    }

    /// `Σ Γ_i(φ)` at the current phase.
    #[must_use]
    pub fn activation_sum(&self) -> f64 {
        self.psi_sum
    }

    /// Current frequency `Ω`, rad/s.
    #[must_use]
    pub fn frequency(&self) -> f64 {
        self.omega
    }

    /// Sets the frequency target `Ω` (> 0, rad/s); reached smoothly.
    pub fn set_frequency(&mut self, omega: f64) -> Result<()> {
        self.omega_target = positive("omega", omega)?;
        Ok(())
    }

    /// Sets the frequency at once (no smoothing), e.g. while learning.
    pub fn set_frequency_immediate(&mut self, omega: f64) -> Result<()> {
        self.omega_target = positive("omega", omega)?;
        self.omega = omega;
        Ok(())
    }

    /// Current goal `g` per DOF.
    #[must_use]
    pub fn goal(&self) -> &[f64] {
        &self.goal
    }

    /// Sets the goal target `g` per DOF (the centre of the motion); reached smoothly.
    pub fn set_goal(&mut self, goal: &[f64]) -> Result<()> {
        check_len("goal", self.cfg.dof, goal.len())?;
        all_finite("goal", goal)?;
        self.goal_target.copy_from_slice(goal);
        Ok(())
    }

    /// Sets the goal at once.
    pub fn set_goal_immediate(&mut self, goal: &[f64]) -> Result<()> {
        self.set_goal(goal)?;
        self.goal.copy_from_slice(goal);
        Ok(())
    }

    /// Sets the goal of one DOF at once (used while learning; `g` is finite).
    pub(crate) fn set_goal_dof_immediate(&mut self, dof: usize, g: f64) {
        self.goal[dof] = g;
        self.goal_target[dof] = g;
    }

    /// Shifts DOF `dof` by `delta`: goal, goal target and position together, so
    /// the motion continues unchanged around a moved centre (no transient).
    pub fn shift_dof(&mut self, dof: usize, delta: f64) -> Result<()> {
        finite("delta", delta)?;
        if dof >= self.cfg.dof {
            return Err(DmpError::SizeMismatch {
                what: "dof index (must be < dof)",
                expected: self.cfg.dof,
                got: dof,
            });
        }
        self.goal[dof] += delta;
        self.goal_target[dof] += delta;
        self.y[dof] += delta;
        Ok(())
    }

    /// Current amplitude `r` per DOF.
    #[must_use]
    pub fn amplitude(&self) -> &[f64] {
        &self.amplitude
    }

    /// Sets the amplitude target `r` per DOF (finite, > 0); reached smoothly.
    pub fn set_amplitude(&mut self, r: &[f64]) -> Result<()> {
        check_len("amplitude", self.cfg.dof, r.len())?;
        for &v in r {
            positive("amplitude", v)?;
        }
        self.amplitude_target.copy_from_slice(r);
        Ok(())
    }

    /// Sets the amplitude at once.
    pub fn set_amplitude_immediate(&mut self, r: &[f64]) -> Result<()> {
        self.set_amplitude(r)?;
        self.amplitude.copy_from_slice(r);
        Ok(())
    }

    /// All weights, row-major: `weights()[d * N + i]` is `w_i` of DOF `d`.
    #[must_use]
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Mutable weights (row-major, see [`PeriodicDmp::weights`]).
    pub fn weights_mut(&mut self) -> &mut [f64] {
        &mut self.weights
    }

    /// One period of the DMP's limit cycle: the DMP (a copy; `self` is not
    /// changed) first runs `settle_periods` periods at its current frequency,
    /// then `out.len() / dof` samples equally spaced in phase over the next
    /// period are written row-major; sample `k` is at phase `2π k / samples`.
    pub fn limit_cycle(&self, settle_periods: usize, out: &mut [f64]) -> Result<()> {
        let d = self.cfg.dof;
        let samples = out.len() / d;
        if samples == 0 || !out.len().is_multiple_of(d) {
            return Err(DmpError::SizeMismatch {
                what: "limit cycle buffer (a positive multiple of dof)",
                expected: d * 100,
                got: out.len(),
            });
        }
        let mut sim = self.clone();
        sim.omega = sim.omega_target;
        sim.goal.copy_from_slice(&self.goal_target);
        sim.amplitude.copy_from_slice(&self.amplitude_target);
        // Sample spacing in time, integrated in sub-steps of at most 1 ms.
        let dt = TAU / (sim.omega * samples as f64);
        let sub = (dt / 1e-3).ceil().max(1.0) as usize;
        let h = dt / sub as f64;
        // Settle, then start exactly at phase 0.
        let settle =
            settle_periods * samples + ((TAU - sim.phi) / (sim.omega * dt)).round() as usize;
        for _ in 0..settle * sub {
            sim.step(h, &[])?;
        }
        sim.set_phase(0.0)?;
        for row in out.chunks_exact_mut(d) {
            row.copy_from_slice(&sim.y);
            for _ in 0..sub {
                sim.step(h, &[])?;
            }
        }
        Ok(())
    }

    /// The goal, amplitude and frequency the DMP runs towards (the
    /// targets of its modulation).
    pub(crate) fn targets(&self) -> (&[f64], &[f64], f64) {
        (&self.goal_target, &self.amplitude_target, self.omega_target)
    }

    /// The targets of [`PeriodicDmp::targets`], to set (finite, amplitude
    /// and frequency positive: the caller's values came from a DMP).
    pub(crate) fn targets_mut(&mut self) -> (&mut [f64], &mut [f64], &mut f64) {
        (
            &mut self.goal_target,
            &mut self.amplitude_target,
            &mut self.omega_target,
        )
    }

    /// The weights of one DOF.
    #[must_use]
    pub fn weights_of(&self, dof: usize) -> &[f64] {
        let n = self.cfg.n_kernels;
        &self.weights[dof * n..(dof + 1) * n]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (no dependency in unit tests).
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (*state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    fn check<const B: usize>(seed: u64) {
        let n = 50;
        let mut st = seed;
        let weights: Vec<f64> = (0..B * n).map(|_| 50.0 * lcg(&mut st)).collect();
        let psi: Vec<f64> = (0..n).map(|_| lcg(&mut st).abs()).collect();
        let rows: [&[f64]; B] = std::array::from_fn(|j| &weights[j * n..(j + 1) * n]);
        // Every run length 0..=17 at several offsets, one or two runs.
        for a in [0usize, 1, 3, 30, 33] {
            for len in 0..=17 {
                let b = (a + len).min(n);
                for runs in [vec![(a, b)], vec![(a, b), (0, len.min(7))]] {
                    let lanes = weighted_sums::<B>(rows, &psi, &runs);
                    for (j, &got) in lanes.iter().enumerate() {
                        let terms = runs.iter().flat_map(|&(a, b)| a..b);
                        let plain: f64 = terms.clone().map(|i| rows[j][i] * psi[i]).sum();
                        let size: f64 = terms.map(|i| (rows[j][i] * psi[i]).abs()).sum();
                        assert!((got - plain).abs() <= 4.0 * f64::EPSILON * size);
                    }
                    #[cfg(target_arch = "x86_64")]
                    if std::arch::is_x86_feature_detected!("avx2") {
                        // SAFETY: AVX2 was detected just above.
                        let avx = unsafe { weighted_sums_avx2::<B>(rows, &psi, &runs) };
                        assert_eq!(avx.map(f64::to_bits), lanes.map(f64::to_bits), "{runs:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_lane_sums_of_eq_3_are_the_plain_sums_within_rounding_and_the_same_with_avx2() {
        check::<1>(1);
        check::<2>(2);
        check::<4>(3);
        check::<6>(4);
        check::<8>(5);
    }

    #[test]
    fn a_non_finite_weight_outside_the_runs_is_not_read() {
        let mut w = [1.0; 12];
        w[5] = f64::NAN; // just past the run 0..5
        w[11] = f64::INFINITY;
        let psi = [0.5; 12];
        let runs = [(0, 5), (6, 11)];
        let plain = weighted_sums::<1>([&w], &psi, &runs);
        assert_eq!(plain, [5.0]);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 was detected just above.
            assert_eq!(unsafe { weighted_sums_avx2::<1>([&w], &psi, &runs) }, [5.0]);
        }
    }
}
