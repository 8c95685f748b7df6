//! `sin` and `cos` of one argument together, for the phase of the kernels
//! (`Kernels::activations`): straight-line code for `|x| ≤ SINCOS_MAX`, libm's
//! `sin_cos` elsewhere (and for NaN, ±∞).
//!
//! ```text
//! n = round(x · 2/π)                                (the 1.5·2^52 shift)
//! r = x − n π/2, as r_hi + r_lo                     (Cody–Waite: π/2 in 3 parts)
//! sin r, cos r by fdlibm's kernel polynomials       (|r| ≤ π/4, with the tail r_lo)
//! (sin x, cos x) = (sin r, cos r) turned by n quarter turns
//! ```
//!
//! The reduction is fdlibm's `__rem_pio2` for medium arguments with its
//! second step always taken: `π/2` as `PIO2_1 + PIO2_2 + PIO2_2T` (33 + 33 +
//! 53 bits), `n PIO2_1` and `n PIO2_2` exact for `|n| < 2^20`; for
//! `|x| ≤ 16` (`|n| ≤ 10`) the cancellation is at most about 60 bits (the
//! doubles nearest `k π/2`), which leaves the reduced argument exact to well
//! over 53 bits. The kernels are fdlibm's `__kernel_sin` and `__kernel_cos`
//! (error below 1 ulp each). Measured against libm (glibc) over dense grids
//! and around every `k π/2` in range: at most 1 ulp apart (unit tests below).

// fdlibm's kernel coefficients are written as published, with more digits
// than a double holds (each rounds to the intended double).
#![allow(clippy::excessive_precision)]

use std::f64::consts::FRAC_PI_4;

/// Largest `|x|` handled by the polynomial.
pub(crate) const SINCOS_MAX: f64 = 16.0;

/// 1.5·2^52: `x + SHIFT − SHIFT` rounds to an integer (see `exp.rs`).
const SHIFT: f64 = 6_755_399_441_055_744.0;
const INV_PIO2: f64 = f64::from_bits(0x3fe4_5f30_6dc9_c883); // 6.36619772367581382433e-01
const PIO2_1: f64 = f64::from_bits(0x3ff9_21fb_5440_0000); // 1.57079632673412561417e+00
const PIO2_2: f64 = f64::from_bits(0x3dd0_b461_1a60_0000); // 6.07710050630396597660e-11
const PIO2_2T: f64 = f64::from_bits(0x3ba3_198a_2e03_7073); // 2.02226624879595063154e-21

// fdlibm's __kernel_sin coefficients.
const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;
// fdlibm's __kernel_cos coefficients.
const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin x, cos x)`: the polynomial for `|x| ≤ SINCOS_MAX`, libm otherwise.
#[inline(always)]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > SINCOS_MAX {
        return x.sin_cos(); // large, ±∞, NaN
    }
    if x.abs() <= FRAC_PI_4 {
        return (kernel_sin(x, 0.0), kernel_cos(x, 0.0));
    }
    let t = x * INV_PIO2 + SHIFT;
    let n = t - SHIFT;
    // fdlibm's medium reduction, its second (118-bit) step directly.
    let r1 = x - n * PIO2_1; // exact
    let w = n * PIO2_2; // exact
    let r = r1 - w;
    let w = n * PIO2_2T - ((r1 - r) - w);
    let hi = r - w;
    let lo = (r - hi) - w;
    let (s, c) = (kernel_sin(hi, lo), kernel_cos(hi, lo));
    // The quadrant: the low bits of t hold n (two's complement).
    match t.to_bits() & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// fdlibm's `__kernel_sin(x, y, 1)`: `sin(x + y)` for `|x| ≤ π/4`, `|y|`
/// below half an ulp of `x`.
#[inline(always)]
fn kernel_sin(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    x - ((z * (0.5 * y - v * r) - y) - v * S1)
}

/// fdlibm's `__kernel_cos(x, y)` (musl's form): `cos(x + y)` for
/// `|x| ≤ π/4`.
#[inline(always)]
fn kernel_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in ulp (same sign, finite, or both zero).
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} vs {b}");
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    fn worst_at(x: f64, worst: &mut u64) {
        let (s, c) = sin_cos(x);
        let (ls, lc) = x.sin_cos();
        *worst = (*worst).max(ulps(s, ls)).max(ulps(c, lc));
    }

    #[test]
    fn within_one_ulp_of_libm_over_the_polynomial_s_range() {
        let mut worst = 0;
        let n = 2_000_000;
        for i in 0..=n {
            worst_at(
                -SINCOS_MAX + 2.0 * SINCOS_MAX * f64::from(i) / f64::from(n),
                &mut worst,
            );
        }
        // The DMP's phase range [0, 2π) more densely.
        for i in 0..n {
            worst_at(
                std::f64::consts::TAU * f64::from(i) / f64::from(n),
                &mut worst,
            );
        }
        // Around every k π/2 in range (the largest cancellation) and π/4
        // (the kernels' edge): the nearest doubles and 2000 ulp either side.
        for k in -10i32..=10 {
            for centre in [
                f64::from(k) * std::f64::consts::FRAC_PI_2,
                f64::from(k) * FRAC_PI_4,
            ] {
                let bits = centre.to_bits() as i64;
                for d in -2000i64..=2000 {
                    let x = f64::from_bits((bits + d) as u64);
                    if x.abs() <= SINCOS_MAX {
                        worst_at(x, &mut worst);
                    }
                }
            }
        }
        // Tiny arguments.
        for e in -1074..-1 {
            let x = 2f64.powi(e);
            worst_at(x, &mut worst);
            worst_at(-x, &mut worst);
        }
        assert!(worst <= 1, "{worst} ulp");
    }

    #[test]
    fn special_values_and_outside_the_range_are_libm_s() {
        assert_eq!(sin_cos(0.0).0.to_bits(), 0.0f64.to_bits());
        assert_eq!(sin_cos(-0.0).0.to_bits(), (-0.0f64).to_bits());
        assert_eq!(sin_cos(0.0).1, 1.0);
        for x in [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            16.000_000_000_000_004,
            -17.0,
            1e6,
            1e300,
        ] {
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            assert_eq!(
                (s.to_bits(), c.to_bits()),
                (ls.to_bits(), lc.to_bits()),
                "{x}"
            );
        }
        assert!(sin_cos(f64::NAN).0.is_nan() && sin_cos(f64::NAN).1.is_nan());
    }
}
