//! The vectorised kernel evaluation and the composed sub-steps of
//! `PeriodicDmp::step` (issue 19) against the scalar libm implementation they
//! replaced, which is reproduced here as the reference.
//!
//! **Stated tolerance: 1e-12 relative.** Each kernel activation `Γ_i` and
//! `Σ Γ_i` within `1e-12 ·` the reference value. Each DOF's `y`, `z` and
//! forcing term within `1e-12 ·` the largest magnitude that quantity has
//! reached on that DOF so far (a value crossing 0 has no relative error of
//! its own, and the forcing term `Σ w_i Γ_i` of weights of both signs
//! cancels); `ż` within `1e-12 ·` the largest size of the terms it is the
//! sum of. The phase and the period count exactly. Measured: activations
//! within 2.0e-13 (the phase's `sin`/`cos` within 1 ulp of libm's, times a
//! width up to 1000; 1e-15 at widths above 1000, which keep libm's), the
//! state within 2.7e-14.
#![allow(clippy::needless_range_loop)]

use perimo_dmp::{DmpConfig, Kernels, PeriodicDmp};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::f64::consts::TAU;

const TOL: f64 = 1e-12;

/// The kernel activations as evaluated before issue 19: libm's `sin_cos` of
/// the phase, the exponents, the cut-off 40 below the largest, libm's `exp`
/// of the rest, summed in kernel order.
fn reference_activations(widths: &[f64], phase: f64, out: &mut [f64]) -> f64 {
    let n = widths.len();
    let (s, c) = phase.sin_cos();
    let mut top = f64::NEG_INFINITY;
    for i in 0..n {
        let ci = TAU * i as f64 / n as f64;
        out[i] = widths[i] * (c * ci.cos() + s * ci.sin() - 1.0);
        top = top.max(out[i]);
    }
    let cut = top - Kernels::NEGLIGIBLE_LOG;
    let mut sum = 0.0;
    for o in out.iter_mut() {
        if *o < cut {
            *o = 0.0;
        } else {
            *o = o.exp();
            sum += *o;
        }
    }
    sum
}

fn check_kernels(k: &Kernels, phase: f64, out: &mut [f64], reference: &mut [f64]) -> f64 {
    let sum = k.activations(phase, out);
    let rsum = reference_activations(k.widths(), phase, reference);
    let ctx = || format!("N = {}, h = {:?}, phase {phase}", k.len(), &k.widths()[..1]);
    assert!(
        (sum - rsum).abs() <= TOL * rsum,
        "sum {sum} vs {rsum}: {}",
        ctx()
    );
    let mut worst: f64 = 0.0;
    for (i, (&o, &r)) in out.iter().zip(reference.iter()).enumerate() {
        assert!(
            (o - r).abs() <= TOL * r,
            "kernel {i}: {o:e} vs {r:e}: {}",
            ctx()
        );
        if r > 0.0 {
            worst = worst.max((o - r).abs() / r);
        }
    }
    worst
}

#[test]
fn kernel_activations_equal_the_libm_evaluation_within_1e_12() {
    let mut worst: f64 = 0.0;
    // Widths: the default 2.5 N of every configuration below, and the range
    // DmpConfig::validate allows (any finite h > 0), from very wide kernels
    // to ones so narrow that most exponentials underflow.
    let mut widths: Vec<f64> = (0..=50)
        .map(|k| 10f64.powf(-3.0 + 9.0 * f64::from(k) / 50.0))
        .collect();
    for n in [1usize, 2, 3, 4, 5, 7, 25, 40, 50, 64, 100, 257] {
        widths.push(Kernels::default_width(n));
    }
    for n in [1usize, 2, 3, 4, 5, 6, 7, 8, 9, 13, 25, 40, 50, 64, 100, 257] {
        let mut out = vec![0.0; n];
        let mut reference = vec![0.0; n];
        for &h in &widths {
            let k = Kernels::new(n, h).unwrap();
            // A dense grid over three periods (phases outside [0, 2π) too, and
            // far outside), and every kernel centre exactly and just beside it.
            let phases = (0..=1500)
                .map(|j| -TAU + 3.0 * TAU * f64::from(j) / 1500.0)
                .chain([-1e3, -20.0, 3.0 * TAU, 1e3 + 0.1, 1e9]);
            let centres = (0..n).flat_map(|i| {
                let c = k.centre(i);
                [c, c + 1e-9, c - 1e-9, c + 0.5 * TAU / n as f64]
            });
            for phase in phases.chain(centres) {
                worst = worst.max(check_kernels(&k, phase, &mut out, &mut reference));
            }
        }
    }
    // Mixed widths, one per kernel (Kernels::with_widths).
    let mut rng = StdRng::seed_from_u64(19);
    for n in [3usize, 17, 50] {
        let mut out = vec![0.0; n];
        let mut reference = vec![0.0; n];
        for _ in 0..20 {
            let w: Vec<f64> = (0..n)
                .map(|_| 10f64.powf(rng.random_range(-2.0..4.0)))
                .collect();
            let k = Kernels::with_widths(w).unwrap();
            for j in 0..500 {
                let phase = TAU * f64::from(j) / 500.0;
                worst = worst.max(check_kernels(&k, phase, &mut out, &mut reference));
            }
        }
    }
    // Measured 2.0e-13 (1e-15 before the phase's sin/cos were trig.rs's
    // polynomial): a 1-ulp difference from libm's sin/cos moves an exponent
    // by up to h · 2.3e-16, and the polynomial is used up to h = 1000.
    assert!(worst < 3e-13, "worst relative difference {worst:e}");
}

#[test]
fn kernel_edge_cases_underflow_and_nan_as_libm() {
    // So narrow that every activation, even the largest, underflows: libm
    // gives subnormals or 0, and so does the vectorised evaluation, bit for bit.
    let k = Kernels::new(3, 1e4).unwrap();
    let (mut out, mut reference) = (vec![0.0; 3], vec![0.0; 3]);
    let sum = k.activations(1.0, &mut out);
    let rsum = reference_activations(k.widths(), 1.0, &mut reference);
    assert_eq!(sum.to_bits(), rsum.to_bits());
    for (o, r) in out.iter().zip(&reference) {
        assert_eq!(o.to_bits(), r.to_bits());
    }
    // Around the limit of the vectorised formula (exponent −708).
    for h in [1400.0, 1416.0, 1417.0, 1420.0, 1490.0, 1500.0] {
        let k = Kernels::new(2, h).unwrap();
        let (mut out, mut reference) = (vec![0.0; 2], vec![0.0; 2]);
        for j in 0..200 {
            let phase = 0.5 * std::f64::consts::PI + 0.02 * f64::from(j) - 2.0;
            check_kernels(&k, phase, &mut out, &mut reference);
        }
    }
    for phase in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let k = Kernels::new(50, Kernels::default_width(50)).unwrap();
        let mut out = vec![0.0; 50];
        assert!(k.activations(phase, &mut out).is_nan());
        assert!(out.iter().all(|v| v.is_nan()));
    }
}

/// `PeriodicDmp::step` as it was before issue 19, state and all.
struct ReferenceDmp {
    cfg: DmpConfig,
    widths: Vec<f64>,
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
    periods: u64,
}

impl ReferenceDmp {
    fn new(cfg: DmpConfig, omega: f64) -> Self {
        let (d, n) = (cfg.dof, cfg.n_kernels);
        let mut r = Self {
            widths: vec![cfg.width(); n],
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
            periods: 0,
            cfg,
        };
        r.psi_sum = reference_activations(&r.widths, r.phi, &mut r.psi);
        r
    }

    fn step(&mut self, dt: f64, coupling: &[f64]) {
        let tc = self.cfg.modulation_time_constant;
        let a = if tc > 0.0 {
            1.0 - (-dt / tc).exp()
        } else {
            1.0
        };
        self.omega += a * (self.omega_target - self.omega);
        for d in 0..self.cfg.dof {
            self.goal[d] += a * (self.goal_target[d] - self.goal[d]);
            self.amplitude[d] += a * (self.amplitude_target[d] - self.amplitude[d]);
        }
        let (omega, az, bz) = (self.omega, self.cfg.alpha_z, self.cfg.beta_z);
        let inv_sum = 1.0 / self.psi_sum.max(f64::MIN_POSITIVE);
        let sub = (dt * omega * az / 0.1).ceil().clamp(1.0, 1000.0) as usize;
        let h = dt / sub as f64;
        let n = self.cfg.n_kernels;
        for d in 0..self.cfg.dof {
            let w = &self.weights[d * n..(d + 1) * n];
            let wsum: f64 = w.iter().zip(&self.psi).map(|(w, p)| w * p).sum();
            let f = self.amplitude[d] * wsum * inv_sum;
            let c = coupling.get(d).copied().unwrap_or(0.0);
            let (g, mut y, mut z, mut zd) = (self.goal[d], self.y[d], self.z[d], 0.0);
            for _ in 0..sub {
                zd = omega * (az * (bz * (g - y) - z) + f + c);
                z += h * zd;
                y += h * omega * z;
            }
            self.forcing[d] = f;
            self.zdot[d] = zd;
            self.z[d] = z;
            self.y[d] = y;
        }
        self.phi += dt * omega;
        if self.phi >= TAU {
            self.phi -= TAU * (self.phi / TAU).floor();
            self.periods += 1;
        }
        self.psi_sum = reference_activations(&self.widths, self.phi, &mut self.psi);
    }
}

/// Largest magnitude seen so far, per DOF and quantity.
struct Scale(Vec<[f64; 4]>);

impl Scale {
    /// `got` against `want`, relative to the largest `magnitude` so far.
    #[allow(clippy::too_many_arguments)]
    fn check(
        &mut self,
        d: usize,
        q: usize,
        what: &str,
        got: f64,
        want: f64,
        magnitude: f64,
        step: usize,
    ) -> f64 {
        let s = &mut self.0[d][q];
        *s = s.max(magnitude);
        let err = (got - want).abs();
        assert!(
            err <= TOL * *s,
            "step {step}, DOF {d}: {what} {got:e} vs {want:e} (scale {:e})",
            *s
        );
        if *s > 0.0 { err / *s } else { 0.0 }
    }
}

fn run_against_reference(dof: usize, n: usize, width: Option<f64>, steps: usize, seed: u64) -> f64 {
    let mut cfg = DmpConfig::new(dof, n);
    cfg.kernel_width = width;
    let mut rng = StdRng::seed_from_u64(seed);
    let omega = TAU * 0.8;
    let mut dmp = PeriodicDmp::new(cfg.clone(), omega).unwrap();
    let mut reference = ReferenceDmp::new(cfg, omega);
    for (w, r) in dmp
        .weights_mut()
        .iter_mut()
        .zip(reference.weights.iter_mut())
    {
        *w = rng.random_range(-50.0..50.0);
        *r = *w;
    }
    let mut scale = Scale(vec![[0.0; 4]; dof]);
    let mut worst: f64 = 0.0;
    let mut coupling = vec![0.0; dof];
    for k in 0..steps {
        // Every 2 s new targets for Ω, g and r (approached smoothly); now
        // and then another dt (other sub-step counts: 1 to 19).
        if k % 1000 == 0 {
            let om = TAU * rng.random_range(0.2..3.0);
            dmp.set_frequency(om).unwrap();
            reference.omega_target = om;
            let g: Vec<f64> = (0..dof).map(|_| rng.random_range(-1.0..1.0)).collect();
            let r: Vec<f64> = (0..dof).map(|_| rng.random_range(0.2..2.0)).collect();
            dmp.set_goal(&g).unwrap();
            dmp.set_amplitude(&r).unwrap();
            reference.goal_target.copy_from_slice(&g);
            reference.amplitude_target.copy_from_slice(&r);
        }
        let dt = match k % 97 {
            0 => 0.0005,
            1 => 0.004,
            2 => 0.01,
            _ => 0.002,
        };
        for c in coupling.iter_mut() {
            *c = rng.random_range(-5.0..5.0);
        }
        let cpl: &[f64] = if k % 5 == 0 { &[] } else { &coupling };
        dmp.step(dt, cpl).unwrap();
        reference.step(dt, cpl);
        assert_eq!(
            dmp.phase().to_bits(),
            reference.phi.to_bits(),
            "phase at step {k}"
        );
        assert_eq!(dmp.periods(), reference.periods);
        let rs = reference.psi_sum;
        assert!(
            (dmp.activation_sum() - rs).abs() <= TOL * rs,
            "Σ Γ at step {k}"
        );
        for (i, (&a, &r)) in dmp.activations().iter().zip(&reference.psi).enumerate() {
            assert!(
                (a - r).abs() <= TOL * r,
                "Γ_{i} at step {k}: {a:e} vs {r:e}"
            );
        }
        let (az, bz) = (reference.cfg.alpha_z, reference.cfg.beta_z);
        for d in 0..dof {
            let r = &reference;
            // ż = Ω (α_z (β_z (g − y) − z) + f + C) is a sum of terms that
            // nearly cancel: its rounding is relative to their size.
            let c = cpl.get(d).copied().unwrap_or(0.0);
            let zdot_terms = r.omega
                * (az * bz * (r.goal[d] - r.y[d]).abs()
                    + az * r.z[d].abs()
                    + r.forcing[d].abs()
                    + c.abs());
            let acc = dmp.acceleration(d) / dmp.frequency();
            worst = worst
                .max(scale.check(d, 0, "y", dmp.y()[d], r.y[d], r.y[d].abs(), k))
                .max(scale.check(d, 1, "z", dmp.z()[d], r.z[d], r.z[d].abs(), k))
                .max(scale.check(d, 2, "zdot", acc, r.zdot[d], zdot_terms, k))
                .max(scale.check(
                    d,
                    3,
                    "forcing",
                    dmp.forcing()[d],
                    r.forcing[d],
                    r.forcing[d].abs(),
                    k,
                ));
        }
    }
    worst
}

#[test]
fn dmp_step_equals_the_scalar_reference_within_1e_12_over_a_long_run() {
    // 6 × 50 and 3 × 25 at the default width; odd sizes (a partial chunk of
    // kernels, a partial chunk of DOFs, more than one chunk of DOFs), wide
    // and narrow kernels. 100 000 steps are 200 s at 500 Hz.
    let mut worst: f64 = 0.0;
    worst = worst.max(run_against_reference(6, 50, None, 100_000, 1));
    worst = worst.max(run_against_reference(3, 25, None, 20_000, 2));
    worst = worst.max(run_against_reference(1, 1, None, 5_000, 3));
    worst = worst.max(run_against_reference(11, 13, Some(3.0), 10_000, 4));
    worst = worst.max(run_against_reference(2, 7, Some(400.0), 10_000, 5));
    // Measured: 2.7e-14 (z near its zero crossings early in a run; 2.0e-14
    // with libm's sin/cos of the phase and eq. (3) in kernel order).
    assert!(worst < 1e-13, "worst difference {worst:e} of the scale");
}

#[test]
fn a_nan_weight_still_poisons_the_motion_within_one_period() {
    // The forcing term sums only over kernels with a non-zero activation, so
    // a NaN weight no longer shows at every step; it still makes the state
    // NaN once its kernel is active, within one period.
    let mut dmp = PeriodicDmp::new(DmpConfig::new(2, 50), TAU).unwrap();
    dmp.weights_mut()[25] = f64::NAN; // DOF 0, kernel 25 (centre π)
    for _ in 0..500 {
        dmp.step(0.002, &[]).unwrap();
    }
    assert!(dmp.y()[0].is_nan());
    assert!(dmp.y()[1].is_finite());
}
