//! Von Mises basis functions of the periodic forcing term, eq. (4).

use crate::error::{DmpError, Result, positive};
use std::f64::consts::TAU;

/// `N` von Mises kernels `Γ_i(φ) = exp(h_i (cos(φ − c_i) − 1))`, eq. (4), with
/// centres `c_i = 2π i / N` spread equally over `[0, 2π)`.
///
/// Evaluation uses `cos(φ − c_i) = cos φ cos c_i + sin φ sin c_i`: one `sin`/`cos`
/// of the phase per call, then `N` exponentials.
#[derive(Debug, Clone, PartialEq)]
pub struct Kernels {
    widths: Vec<f64>,
    cos_c: Vec<f64>,
    sin_c: Vec<f64>,
}

impl Kernels {
    /// The default kernel width `h = 2.5 N` used when none is given.
    #[must_use]
    pub fn default_width(n: usize) -> f64 {
        2.5 * n as f64
    }

    /// `n` kernels of equal width `h` (`h > 0`).
    pub fn new(n: usize, width: f64) -> Result<Self> {
        if n == 0 {
            return Err(DmpError::InvalidParameter {
                name: "n_kernels",
                reason: "must be at least 1".into(),
            });
        }
        positive("kernel_width", width)?;
        Self::with_widths(vec![width; n])
    }

    /// Kernels with one width `h_i > 0` each; `N = widths.len()`.
    pub fn with_widths(widths: Vec<f64>) -> Result<Self> {
        if widths.is_empty() {
            return Err(DmpError::InvalidParameter {
                name: "n_kernels",
                reason: "must be at least 1".into(),
            });
        }
        for &h in &widths {
            positive("kernel_width", h)?;
        }
        let n = widths.len();
        let (cos_c, sin_c) = (0..n)
            .map(|i| {
                let c = TAU * i as f64 / n as f64;
                (c.cos(), c.sin())
            })
            .unzip();
        Ok(Self {
            widths,
            cos_c,
            sin_c,
        })
    }

    /// Number of kernels `N`.
    #[must_use]
    pub fn len(&self) -> usize {
        self.widths.len()
    }

    /// Always false: there is at least one kernel.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The widths `h_i`.
    #[must_use]
    pub fn widths(&self) -> &[f64] {
        &self.widths
    }

    /// The centre `c_i = 2π i / N` of kernel `i`.
    #[must_use]
    pub fn centre(&self, i: usize) -> f64 {
        TAU * i as f64 / self.len() as f64
    }

    /// Writes `Γ_i(φ)` into `out` (length `N`) and returns `Σ Γ_i`.
    ///
    /// A kernel whose exponent `h_i (cos(φ − c_i) − 1)` is more than
    /// [`Kernels::NEGLIGIBLE_LOG`] below the largest one is written as exactly
    /// 0 without evaluating its exponential: it is below `e^-40 ≈ 4e-18` of the
    /// largest activation, under the rounding of `Σ Γ_i` and of every
    /// regression update it would weigh. With the default width `h = 2.5 N`
    /// that leaves about a quarter of the kernels to evaluate, and the
    /// exponentials are most of the cost of a DMP step.
    ///
    /// `out` must have length `N`; this is checked in debug builds only because
    /// every caller in this crate sizes the buffer at construction.
    pub fn activations(&self, phase: f64, out: &mut [f64]) -> f64 {
        debug_assert_eq!(out.len(), self.len());
        let (s, c) = phase.sin_cos();
        // Pass 1: the exponents (no transcendental call) and their maximum,
        // kept in 4 running maxima so that the comparisons do not wait on
        // each other (max is exact: the order does not change the result).
        let mut tops = [f64::NEG_INFINITY; 4];
        for (k, (((o, &h), &cc), &sc)) in out
            .iter_mut()
            .zip(&self.widths)
            .zip(&self.cos_c)
            .zip(&self.sin_c)
            .enumerate()
        {
            let a = h * (c * cc + s * sc - 1.0);
            *o = a;
            tops[k & 3] = tops[k & 3].max(a);
        }
        let top = tops[0].max(tops[1]).max(tops[2].max(tops[3]));
        // Pass 2: the exponentials that matter. A NaN exponent (NaN phase)
        // fails `<` and stays NaN, as before.
        let cut = top - Self::NEGLIGIBLE_LOG;
        let mut sum = 0.0;
        for o in out.iter_mut() {
            if *o < cut {
                *o = 0.0; // adding it to the sum would change nothing
            } else {
                let g = o.exp();
                *o = g;
                sum += g;
            }
        }
        sum
    }

    /// How far (in the exponent) below the largest activation a kernel is
    /// taken as 0 by [`Kernels::activations`]: `e^-40 ≈ 4.2e-18`.
    pub const NEGLIGIBLE_LOG: f64 = 40.0;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernels_match_the_direct_formula() {
        let k = Kernels::new(7, 3.0).unwrap();
        let mut out = vec![0.0; 7];
        for &phi in &[0.0, 0.3, 2.0, 5.9, -1.0, 40.0] {
            let sum = k.activations(phi, &mut out);
            let mut s2 = 0.0;
            for (i, &o) in out.iter().enumerate() {
                let direct = (3.0 * ((phi - k.centre(i)).cos() - 1.0)).exp();
                assert!((o - direct).abs() < 1e-12, "kernel {i} at {phi}");
                s2 += direct;
            }
            assert!((sum - s2).abs() < 1e-12);
        }
    }

    #[test]
    fn negligible_kernels_are_exactly_zero_and_change_nothing_that_matters() {
        // Default width: most kernels are beyond the cut-off at any phase.
        let n = 50;
        let k = Kernels::new(n, Kernels::default_width(n)).unwrap();
        let mut out = vec![0.0; n];
        for step in 0..1000 {
            let phi = std::f64::consts::TAU * f64::from(step) / 1000.0 + 1e-3;
            let sum = k.activations(phi, &mut out);
            // Every exponential, evaluated as before the cut-off existed.
            let (s, c) = phi.sin_cos();
            let full: Vec<f64> = (0..n)
                .map(|i| (k.widths[i] * (c * k.cos_c[i] + s * k.sin_c[i] - 1.0)).exp())
                .collect();
            let top = full.iter().copied().fold(0.0, f64::max);
            let s2: f64 = full.iter().sum();
            assert!((sum - s2).abs() <= 2.0 * f64::EPSILON * s2, "sum at {phi}");
            for (i, (&o, &d)) in out.iter().zip(&full).enumerate() {
                if o == 0.0 {
                    assert!(d < 5e-18 * top, "kernel {i} at {phi} dropped at {d}");
                } else {
                    assert_eq!(o, d, "kernel {i} at {phi}");
                }
            }
            assert!(out.iter().filter(|&&o| o != 0.0).count() < n / 2);
        }
        // A NaN phase still gives NaN, not silently 0.
        assert!(k.activations(f64::NAN, &mut out).is_nan());
    }

    #[test]
    fn a_kernel_peaks_at_its_centre() {
        let k = Kernels::new(10, Kernels::default_width(10)).unwrap();
        let mut out = vec![0.0; 10];
        k.activations(k.centre(3), &mut out);
        assert!((out[3] - 1.0).abs() < 1e-12);
        assert!(out.iter().enumerate().all(|(i, &v)| i == 3 || v < 1.0));
    }

    #[test]
    fn invalid_kernels_are_rejected() {
        assert!(Kernels::new(0, 1.0).is_err());
        assert!(Kernels::new(3, 0.0).is_err());
        assert!(Kernels::new(3, f64::NAN).is_err());
        assert!(Kernels::with_widths(vec![1.0, -1.0]).is_err());
    }
}
