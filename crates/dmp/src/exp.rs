//! `e^x` on a fixed-size chunk of lanes in straight-line `f64` arithmetic, so
//! that LLVM vectorises it on any x86-64 (SSE2 is enough) or aarch64 target
//! without `unsafe`, intrinsics or a dependency.
//!
//! ```text
//! n = round(x / ln 2)                 (the 1.5·2^52 shift: no rounding call)
//! r = (x − n ln2_hi) − n ln2_lo       |r| ≤ ln 2 / 2 + 2^-40 ≈ 0.3466
//! e^r = Σ_{k=0}^{13} r^k / k!          (Estrin; truncation ≤ r^14/14! ≈ 4e-18)
//! e^x = e^r · 2^n                     (2^n built from its bits, exact)
//! ```
//!
//! `ln2_hi` has 32 significant bits, so `n ln2_hi` is exact for `|n| < 2^21`
//! and `x − n ln2_hi` is exact as well (fdlibm's reduction). Error: the
//! truncation (0.04 ulp) plus the rounding of the polynomial's terms and of the final
//! product, measured at most 2 ulp against libm (unit tests below), i.e. a
//! relative error below `3e-16`.
//!
//! The chunk formula holds for `x ∈ [EXP_LO, EXP_HI]`, where `2^n` and the
//! result are normal numbers. Outside that range, and for NaN, the lane is
//! recomputed with libm's `exp` (underflow to subnormals and to 0, overflow to
//! `inf`, NaN stay exactly libm's); a kernel activation needs that only for
//! exponents below −708, which the cut-off of `Kernels::activations` removes
//! in every realistic configuration.

/// Lanes per chunk: 4 `f64` (two SSE2 or one AVX2 register).
pub(crate) const LANES: usize = 4;

/// Smallest argument handled by the chunk formula (`e^-708 ≈ 3.3e-308`, above
/// the smallest normal `2.2e-308`).
pub(crate) const EXP_LO: f64 = -708.0;
/// Largest argument handled by the chunk formula (`e^709 ≈ 8.2e307`).
pub(crate) const EXP_HI: f64 = 709.0;

const LOG2E: f64 = std::f64::consts::LOG2_E;
/// 1.5·2^52: `x + SHIFT − SHIFT` rounds `x` to an integer (ties to even) for
/// `|x| < 2^51`, and the low bits of `x + SHIFT` are that integer.
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// ln 2 split as in fdlibm: `LN2_HI` has its 21 low mantissa bits zero.
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000); // 6.93147180369123816490e-1
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76); // 1.90821492927058770002e-10

/// `1/k!` for `k = 0, …, 13`.
const C: [f64; 14] = [
    1.0,
    1.0,
    0.5,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5_040.0,
    1.0 / 40_320.0,
    1.0 / 362_880.0,
    1.0 / 3_628_800.0,
    1.0 / 39_916_800.0,
    1.0 / 479_001_600.0,
    1.0 / 6_227_020_800.0,
];

/// `e^x` for each lane of `x`; lanes outside `[EXP_LO, EXP_HI]` (and NaN)
/// are libm's `exp`.
#[inline(always)]
pub(crate) fn exp_chunk(x: [f64; LANES]) -> [f64; LANES] {
    let mut y = exp_chunk_in_range(x);
    let inside = x
        .iter()
        .fold(true, |ok, &v| ok & (EXP_LO..=EXP_HI).contains(&v));
    if !inside {
        for l in 0..LANES {
            if !(EXP_LO..=EXP_HI).contains(&x[l]) {
                y[l] = x[l].exp();
            }
        }
    }
    y
}

/// `e^x` for each lane of `x`, every lane in `[EXP_LO, EXP_HI]` or NaN (then
/// NaN); any other lane gets a wrong value (never UB: wrapping integer
/// arithmetic).
#[inline(always)]
pub(crate) fn exp_chunk_in_range(x: [f64; LANES]) -> [f64; LANES] {
    // The same straight-line code for every lane: LLVM packs the lanes into
    // vector instructions (SLP vectorisation).
    std::array::from_fn(|l| exp_formula(x[l]))
}

#[inline(always)]
fn exp_formula(x: f64) -> f64 {
    let t = x * LOG2E + SHIFT;
    let n = t - SHIFT;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    // Σ_{k=0}^{13} r^k / k! by Estrin's scheme: pairs c_2j + c_2j+1 r, then
    // pairs of pairs with r², r⁴, r⁸: 5 dependent multiply-adds instead of
    // Horner's 13, the same terms.
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let q0 = 1.0 + r;
    let q1 = C[2] + C[3] * r;
    let q2 = C[4] + C[5] * r;
    let q3 = C[6] + C[7] * r;
    let q4 = C[8] + C[9] * r;
    let q5 = C[10] + C[11] * r;
    let q6 = C[12] + C[13] * r;
    let lo = (q0 + q1 * r2) + (q2 + q3 * r2) * r4;
    let hi = (q4 + q5 * r2) + q6 * r4;
    let p = lo + hi * r8;
    // 2^n from its bits: n is in the low bits of t.
    let k = (t.to_bits() as i64).wrapping_sub(SHIFT.to_bits() as i64);
    p * f64::from_bits((k.wrapping_add(1023) as u64) << 52)
}

/// [`exp_chunk_in_range`] in 256-bit AVX2 instructions: the same IEEE
/// operations in the same order on each lane (no fused multiply-add), so the
/// result is bit for bit the same (tested); 4 lanes per instruction instead of
/// SSE2's 2, and 3-operand instructions.
///
/// # Safety
/// The processor must support AVX2; the caller checks it at run time.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) unsafe fn exp_chunk_in_range_avx2(x: [f64; LANES]) -> [f64; LANES] {
    use std::arch::x86_64::*;
    let mut y = [0.0; LANES];
    // SAFETY: `x` and `y` are 4 `f64`s, 32 bytes; AVX2 is the caller's promise.
    unsafe {
        _mm256_storeu_pd(
            y.as_mut_ptr(),
            exp_in_range_m256(_mm256_loadu_pd(x.as_ptr())),
        )
    };
    y
}

/// [`exp_chunk_in_range_avx2`] on a register, for callers that keep their
/// lanes in registers (the kernels' window).
///
/// # Safety
/// The processor must support AVX2; the caller checks it at run time.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub(crate) unsafe fn exp_in_range_m256(
    x: std::arch::x86_64::__m256d,
) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::*;
    // SAFETY: register arithmetic only; AVX2 is the caller's promise.
    unsafe {
        let c = |i: usize| _mm256_set1_pd(C[i]);
        let t = _mm256_add_pd(
            _mm256_mul_pd(x, _mm256_set1_pd(LOG2E)),
            _mm256_set1_pd(SHIFT),
        );
        let n = _mm256_sub_pd(t, _mm256_set1_pd(SHIFT));
        let r = _mm256_sub_pd(
            _mm256_sub_pd(x, _mm256_mul_pd(n, _mm256_set1_pd(LN2_HI))),
            _mm256_mul_pd(n, _mm256_set1_pd(LN2_LO)),
        );
        let r2 = _mm256_mul_pd(r, r);
        let r4 = _mm256_mul_pd(r2, r2);
        let r8 = _mm256_mul_pd(r4, r4);
        let pair = |i: usize| _mm256_add_pd(c(i), _mm256_mul_pd(c(i + 1), r));
        let q0 = _mm256_add_pd(_mm256_set1_pd(1.0), r);
        let (q1, q2, q3) = (pair(2), pair(4), pair(6));
        let (q4, q5, q6) = (pair(8), pair(10), pair(12));
        let lo = _mm256_add_pd(
            _mm256_add_pd(q0, _mm256_mul_pd(q1, r2)),
            _mm256_mul_pd(_mm256_add_pd(q2, _mm256_mul_pd(q3, r2)), r4),
        );
        let hi = _mm256_add_pd(
            _mm256_add_pd(q4, _mm256_mul_pd(q5, r2)),
            _mm256_mul_pd(q6, r4),
        );
        let p = _mm256_add_pd(lo, _mm256_mul_pd(hi, r8));
        let k = _mm256_sub_epi64(
            _mm256_castpd_si256(t),
            _mm256_set1_epi64x(SHIFT.to_bits() as i64),
        );
        let scale = _mm256_castsi256_pd(_mm256_slli_epi64::<52>(_mm256_add_epi64(
            k,
            _mm256_set1_epi64x(1023),
        )));
        _mm256_mul_pd(p, scale)
    }
}

/// `e^x` of one value through the chunk formula (the other lanes idle).
#[cfg(test)]
pub(crate) fn exp1(x: f64) -> f64 {
    exp_chunk([x; LANES])[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place (both positive, finite).
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn within_two_ulp_of_libm_over_the_whole_normal_range() {
        let mut worst = 0;
        let n = 2_000_000;
        for i in 0..=n {
            let x = EXP_LO + (EXP_HI - EXP_LO) * f64::from(i) / f64::from(n);
            worst = worst.max(ulps(exp1(x), x.exp()));
        }
        // The reduced argument's whole range, densely, and around 0.
        for i in 0..=n {
            let x = -0.75 + 1.5 * f64::from(i) / f64::from(n);
            worst = worst.max(ulps(exp1(x), x.exp()));
            let tiny = x * 1e-12;
            worst = worst.max(ulps(exp1(tiny), tiny.exp()));
        }
        assert!(worst <= 2, "{worst} ulp");
    }

    #[test]
    fn special_values_are_libm_s() {
        assert_eq!(exp1(0.0), 1.0);
        assert_eq!(exp1(-0.0), 1.0);
        assert!(ulps(exp1(1.0), std::f64::consts::E) <= 2);
        assert_eq!(exp1(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp1(f64::INFINITY), f64::INFINITY);
        assert!(exp1(f64::NAN).is_nan());
        // Below EXP_LO: subnormal, then exactly 0, as libm.
        for x in [-708.1, -708.4, -720.0, -745.0, -745.2, -746.0, -1e6, -1e300] {
            assert_eq!(exp1(x).to_bits(), x.exp().to_bits(), "{x}");
        }
        // Above EXP_HI: up to overflow.
        for x in [709.1, 709.7, 709.8, 710.0, 1e300] {
            assert_eq!(exp1(x).to_bits(), x.exp().to_bits(), "{x}");
        }
        // The boundaries themselves go through the formula.
        assert!(ulps(exp1(EXP_LO), EXP_LO.exp()) <= 2);
        assert!(ulps(exp1(EXP_HI), EXP_HI.exp()) <= 2);
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_build_is_bit_for_bit_the_portable_one() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return; // nothing to compare on this processor
        }
        let n = 400_000;
        for i in 0..n {
            let v = EXP_LO + (EXP_HI - EXP_LO) * f64::from(i) / f64::from(n);
            let x = [v, -v * 1e-3, v * 1e-9, -0.3466 + v * 1e-6];
            let x = x.map(|a| a.clamp(EXP_LO, EXP_HI));
            // SAFETY: AVX2 was detected above.
            let avx = unsafe { exp_chunk_in_range_avx2(x) };
            let portable = exp_chunk_in_range(x);
            assert_eq!(avx.map(f64::to_bits), portable.map(f64::to_bits), "{x:?}");
        }
        // NaN stays NaN.
        // SAFETY: as above.
        assert!(
            unsafe { exp_chunk_in_range_avx2([f64::NAN; LANES]) }
                .iter()
                .all(|v| v.is_nan())
        );
    }

    #[test]
    fn each_lane_is_independent_of_the_others() {
        let x = [-1.0, f64::NAN, -800.0, 3.0];
        let y = exp_chunk(x);
        assert!(ulps(y[0], (-1.0f64).exp()) <= 2);
        assert!(y[1].is_nan());
        assert_eq!(y[2], 0.0);
        assert!(ulps(y[3], 3.0f64.exp()) <= 2);
    }
}
