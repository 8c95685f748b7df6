//! Von Mises basis functions of the periodic forcing term, eq. (4).

use crate::error::{DmpError, Result, positive};
use crate::exp::{EXP_HI, EXP_LO, LANES, exp_chunk, exp_chunk_in_range};
use std::f64::consts::TAU;

/// `N` von Mises kernels `Γ_i(φ) = exp(h_i (cos(φ − c_i) − 1))`, eq. (4), with
/// centres `c_i = 2π i / N` spread equally over `[0, 2π)`.
///
/// Evaluation uses `cos(φ − c_i) = cos φ cos c_i + sin φ sin c_i`: one `sin`/`cos`
/// of the phase per call (`trig.rs`), then the exponentials of the kernels that are not
/// negligible, a chunk of them at a time (see [`Kernels::activations`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Kernels {
    widths: Vec<f64>,
    cos_c: Vec<f64>,
    sin_c: Vec<f64>,
    /// For equal widths: the half-width `K` (in kernels) of the window around
    /// the kernel nearest to the phase outside which every kernel is cut off
    /// (see [`Kernels::activations`]); `None` for unequal widths or when the
    /// window would hold (nearly) every kernel.
    window: Option<usize>,
    /// With a window: `cos c_i`, `sin c_i` for `i` in `0 .. N + MAX_WINDOW`,
    /// index `i mod N`, so that any window's centres are contiguous (empty
    /// without a window).
    cos_wrapped: Vec<f64>,
    sin_wrapped: Vec<f64>,
    /// Whether this processor has AVX2: then the evaluation runs in code
    /// compiled for it, with the same result.
    avx2: bool,
    /// Whether every width is at most [`MAX_POLY_WIDTH`]: then `sin`/`cos`
    /// of the phase are `trig::sin_cos`'s polynomial instead of libm's.
    poly_sincos: bool,
}

/// Widest kernels (`h_i`) for which the phase's `sin`/`cos` are the
/// polynomial of `trig.rs` (within 1 ulp of libm's): a 1-ulp difference
/// moves an exponent `h_i (cos φ cos c_i + sin φ sin c_i − 1)` by at most
/// `h_i · 2.3e-16`, so at most `2.3e-13` relative in the activation, under
/// the stated 1e-12. Narrower kernels (larger `h_i`) keep libm's `sin_cos`,
/// bit for bit the evaluation before.
const MAX_POLY_WIDTH: f64 = 1000.0;

/// Largest window `2K + 1` evaluated on the stack.
const MAX_WINDOW: usize = 32;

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
        let window = Self::window_half_width(&widths);
        let wrapped = |v: &Vec<f64>| -> Vec<f64> {
            match window {
                Some(_) => (0..n + MAX_WINDOW).map(|i| v[i % n]).collect(),
                None => Vec::new(),
            }
        };
        let (cos_wrapped, sin_wrapped) = (wrapped(&cos_c), wrapped(&sin_c));
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
        let poly_sincos = widths.iter().all(|&h| h <= MAX_POLY_WIDTH);
        Ok(Self {
            widths,
            cos_c,
            sin_c,
            window,
            cos_wrapped,
            sin_wrapped,
            avx2,
            poly_sincos,
        })
    }

    /// For `N` kernels of one width `h`, centres `δ = 2π/N` apart: the
    /// smallest `K` such that every kernel more than `K` centres away from the
    /// one nearest to the phase is cut off.
    ///
    /// The nearest kernel is at most `δ/2` from the phase (`δ` with the
    /// rounding of finding it), so the largest exponent is at least
    /// `h (cos δ − 1)`; a kernel `K + 1` or more centres away is at least
    /// `K δ` from the phase, its exponent at most `h (cos(K δ) − 1)` while
    /// `K δ ≤ π`. `h (cos δ − cos(K δ)) > NEGLIGIBLE_LOG + 1` puts it below
    /// the cut-off with a margin of 1 for the rounding of the exponents.
    fn window_half_width(widths: &[f64]) -> Option<usize> {
        let n = widths.len();
        let h = widths[0];
        if widths.iter().any(|&w| w != h) {
            return None;
        }
        let delta = TAU / n as f64;
        let k = (1..n / 2)
            .take_while(|&k| k as f64 * delta <= std::f64::consts::PI)
            .find(|&k| h * (delta.cos() - (k as f64 * delta).cos()) > Self::NEGLIGIBLE_LOG + 1.0)?;
        (2 * k < MAX_WINDOW.min(n - 1)).then_some(k)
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
    /// 0: it is below `e^-40 ≈ 4e-18` of the largest activation, under the
    /// rounding of `Σ Γ_i` and of every regression update it would weigh.
    /// With the default width `h = 2.5 N` that leaves about a quarter of the
    /// kernels.
    ///
    /// With equal widths only the `2K + 1` kernels around the one nearest to
    /// the phase are evaluated (`K` from the width at construction, such that
    /// every other kernel is certainly below the cut-off; 15 of 50 at the
    /// default width); with unequal widths every exponent, and the chunks of
    /// 4 kernels that are not all cut off. The exponentials are evaluated 4
    /// at a time by a vectorised `exp` (range reduction and a degree-13
    /// polynomial in straight-line `f64` code, within 2 ulp of libm's; see
    /// `exp.rs`).
    ///
    /// `sin φ`, `cos φ` are the polynomial of `trig.rs` (within 1 ulp of
    /// libm's) when every width is at most 1000, libm's otherwise.
    ///
    /// **Tolerance:** every `Γ_i` is within `1e-15` relative of
    /// `exp(h_i (cos φ cos c_i + sin φ sin c_i − 1))` with libm's `exp` and
    /// the same `sin φ`, `cos φ`, and within `h_i · 2.3e-16` (at most
    /// `2.3e-13`) of it with libm's `sin_cos` (the evaluation before issue
    /// 19); the cut-off kernels exactly 0 as before, and `Σ Γ_i` within the
    /// same bounds (it is summed per lane, not in kernel order);
    /// `tests/vectorised.rs` asserts `1e-12` over a dense grid of phases and
    /// widths (measured: 2.0e-13).
    ///
    /// `out` must have length `N`; this is checked in debug builds only because
    /// every caller in this crate sizes the buffer at construction.
    pub fn activations(&self, phase: f64, out: &mut [f64]) -> f64 {
        self.activations_runs(phase, out, None)
    }

    /// [`Kernels::activations`], also writing to `runs` (if given; capacity
    /// [`Kernels::chunks`] + 1) index ranges outside of which every
    /// activation is exactly 0. With `runs`, `out` must hold what the call
    /// that wrote `runs` left in it (0 outside those runs; initially all 0
    /// with no runs): only the entries that change are written.
    pub(crate) fn activations_runs(
        &self,
        phase: f64,
        out: &mut [f64],
        runs: Option<&mut Vec<(usize, usize)>>,
    ) -> f64 {
        debug_assert_eq!(out.len(), self.len());
        let (s, c) = if self.poly_sincos {
            crate::trig::sin_cos(phase)
        } else {
            phase.sin_cos()
        };
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only where `is_x86_feature_detected!`
            // found AVX2 on this processor (`Kernels::with_widths`).
            return unsafe { self.evaluate_avx2(phase, s, c, out, runs) };
        }
        self.evaluate::<false>(phase, s, c, out, runs)
    }

    /// [`Kernels::evaluate`] compiled for AVX2, with the exponentials in
    /// 256-bit instructions (`exp_chunk_in_range_avx2`), and a window's
    /// exponents, maximum and cut-off too
    /// ([`Kernels::window_activations_avx2`]): bit for bit the result of the
    /// portable code (same operations, no fused multiply-add).
    ///
    /// # Safety
    /// The processor must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn evaluate_avx2(
        &self,
        phase: f64,
        s: f64,
        c: f64,
        out: &mut [f64],
        runs: Option<&mut Vec<(usize, usize)>>,
    ) -> f64 {
        self.evaluate::<true>(phase, s, c, out, runs)
    }

    /// The body of [`Kernels::activations_runs`], after `sin_cos` of the phase.
    /// `AVX2` only from [`Kernels::evaluate_avx2`].
    #[inline(always)]
    fn evaluate<const AVX2: bool>(
        &self,
        phase: f64,
        s: f64,
        c: f64,
        out: &mut [f64],
        runs: Option<&mut Vec<(usize, usize)>>,
    ) -> f64 {
        if let Some(k) = self.window {
            // The window is found from the phase in [0, 2π) (the DMP's) or
            // one period beside it; elsewhere (and NaN) the general path.
            let p = if (0.0..TAU).contains(&phase) {
                phase
            } else if (-TAU..0.0).contains(&phase) {
                phase + TAU
            } else if (TAU..2.0 * TAU).contains(&phase) {
                phase - TAU
            } else {
                f64::NAN
            };
            if p.is_finite() {
                #[cfg(target_arch = "x86_64")]
                if AVX2 {
                    // SAFETY: AVX2 is true only in code reached from
                    // `Kernels::evaluate_avx2`, called only where AVX2 was detected.
                    return unsafe { self.window_activations_avx2(p, s, c, k, out, runs) };
                }
                return self.window_activations::<AVX2>(p, s, c, k, out, runs);
            }
        }
        self.all_activations::<AVX2>(s, c, out, runs)
    }

    /// The window of the phase `p` in `[0, 2π)`: its first kernel `start`,
    /// `K` before (mod `N`) the kernel nearest to the phase, which is
    /// `floor(p N / 2π + 1/2)` with `N` taken as 0 (no integer division:
    /// `K < N`); its length `2K + 1`; and how many of its kernels come before
    /// the wrap: `start .. start + first`, then `0 .. len − first`.
    #[inline(always)]
    fn window_span(&self, p: f64, k: usize) -> (usize, usize, usize) {
        let n = self.len();
        let len = 2 * k + 1;
        let nearest = (p * (n as f64 / TAU) + 0.5) as usize; // 0 ..= N
        let nearest = if nearest >= n { nearest - n } else { nearest };
        let start = nearest + n - k; // N − K .. 2N − K
        let start = if start >= n { start - n } else { start };
        (start, len, len.min(n - start))
    }

    /// Equal widths: only the `2K + 1` kernels around the nearest one.
    #[inline(always)]
    fn window_activations<const AVX2: bool>(
        &self,
        p: f64,
        s: f64,
        c: f64,
        k: usize,
        out: &mut [f64],
        runs: Option<&mut Vec<(usize, usize)>>,
    ) -> f64 {
        let (start, len, first) = self.window_span(p, k);
        // The window's exponents in order, in one or two contiguous pieces,
        // padded to whole chunks with −∞ (below any cut-off).
        let len4 = len.div_ceil(LANES) * LANES;
        let mut x = [0.0; MAX_WINDOW];
        let exponents = |x: &mut [f64], from: usize| {
            let to = from + x.len();
            let (h, cc, sc) = (
                &self.widths[from..to],
                &self.cos_c[from..to],
                &self.sin_c[from..to],
            );
            for (((xj, &h), &cc), &sc) in x.iter_mut().zip(h).zip(cc).zip(sc) {
                *xj = h * (c * cc + s * sc - 1.0);
            }
        };
        exponents(&mut x[..first], start);
        exponents(&mut x[first..len], 0);
        x[len..len4].fill(f64::NEG_INFINITY);
        let mut tops = [f64::NEG_INFINITY; LANES];
        for chunk in x[..len4].chunks_exact(LANES) {
            for l in 0..LANES {
                tops[l] = if chunk[l] > tops[l] {
                    chunk[l]
                } else {
                    tops[l]
                };
            }
        }
        let top = tops[0].max(tops[1]).max(tops[2].max(tops[3]));
        let cut = top - Self::NEGLIGIBLE_LOG;
        let mut sums = [0.0; LANES];
        for chunk in x[..len4].chunks_exact_mut(LANES) {
            let xs: [f64; LANES] = std::array::from_fn(|l| chunk[l]);
            let g = live_chunk::<AVX2>(xs, cut, &mut sums, None).unwrap_or([0.0; LANES]);
            chunk.copy_from_slice(&g);
        }
        Self::place_window(&x[..len], start, first, out, runs);
        (sums[0] + sums[1]) + (sums[2] + sums[3])
    }

    /// [`Kernels::window_activations`] with the window's exponents, their
    /// maximum, the cut-off and the exponentials in 256-bit registers, from
    /// the wrapped centres (one contiguous piece): the same IEEE operations
    /// per lane in the same order, so bit for bit the same result (tested).
    /// A cut-off beyond the vectorised `exp`'s range (widths far from any
    /// realistic one) takes the portable window instead.
    ///
    /// # Safety
    /// The processor must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn window_activations_avx2(
        &self,
        p: f64,
        s: f64,
        c: f64,
        k: usize,
        out: &mut [f64],
        runs: Option<&mut Vec<(usize, usize)>>,
    ) -> f64 {
        use std::arch::x86_64::*;
        let (start, len, first) = self.window_span(p, k);
        let len4 = len.div_ceil(LANES) * LANES; // ≤ MAX_WINDOW
        // `start < N` and `len4 ≤ MAX_WINDOW`: inside the wrapped tables.
        let cw = &self.cos_wrapped[start..start + len4];
        let sw = &self.sin_wrapped[start..start + len4];
        let mut x = [0.0; MAX_WINDOW];
        let top;
        // SAFETY: every load and store is of 4 lanes at `j < len4` (a
        // multiple of 4) in `cw`, `sw` (`len4` long) or `x` (`MAX_WINDOW ≥
        // len4`); AVX2 is the caller's promise.
        unsafe {
            let (hv, cv, sv) = (
                _mm256_set1_pd(self.widths[0]),
                _mm256_set1_pd(c),
                _mm256_set1_pd(s),
            );
            let (one, neg_inf) = (_mm256_set1_pd(1.0), _mm256_set1_pd(f64::NEG_INFINITY));
            let lane = _mm256_setr_pd(0.0, 1.0, 2.0, 3.0);
            let lenv = _mm256_set1_pd(len as f64);
            let mut tops = neg_inf;
            let mut j = 0;
            while j < len4 {
                let cc = _mm256_loadu_pd(cw.as_ptr().add(j));
                let sc = _mm256_loadu_pd(sw.as_ptr().add(j));
                // h (c cos c_i + s sin c_i − 1), as the portable window.
                let e = _mm256_mul_pd(
                    hv,
                    _mm256_sub_pd(
                        _mm256_add_pd(_mm256_mul_pd(cv, cc), _mm256_mul_pd(sv, sc)),
                        one,
                    ),
                );
                // Lanes past the window: −∞ (below any cut-off).
                let past = _mm256_cmp_pd::<_CMP_GE_OQ>(
                    _mm256_add_pd(lane, _mm256_set1_pd(j as f64)),
                    lenv,
                );
                let e = _mm256_blendv_pd(e, neg_inf, past);
                // `e > top ? e : top` per lane, as the portable window.
                tops = _mm256_max_pd(e, tops);
                _mm256_storeu_pd(x.as_mut_ptr().add(j), e);
                j += LANES;
            }
            let mut t = [0.0; LANES];
            _mm256_storeu_pd(t.as_mut_ptr(), tops);
            top = t[0].max(t[1]).max(t[2].max(t[3]));
        }
        let cut = top - Self::NEGLIGIBLE_LOG;
        if !(cut >= EXP_LO && cut + Self::NEGLIGIBLE_LOG <= EXP_HI) {
            return self.window_activations::<true>(p, s, c, k, out, runs);
        }
        let mut sum = [0.0; LANES];
        // SAFETY: as above.
        unsafe {
            let cutv = _mm256_set1_pd(cut);
            let mut sums = _mm256_setzero_pd();
            let mut j = 0;
            while j < len4 {
                let e = _mm256_loadu_pd(x.as_ptr().add(j));
                // Live lanes (`x ≥ cut`; the exponents are finite here): the
                // others are evaluated at 0 and written and summed as +0,
                // which leaves the sums as the portable window's.
                let live = _mm256_cmp_pd::<_CMP_GE_OQ>(e, cutv);
                let g = _mm256_and_pd(crate::exp::exp_in_range_m256(_mm256_and_pd(e, live)), live);
                sums = _mm256_add_pd(sums, g);
                _mm256_storeu_pd(x.as_mut_ptr().add(j), g);
                j += LANES;
            }
            _mm256_storeu_pd(sum.as_mut_ptr(), sums);
        }
        Self::place_window(&x[..len], start, first, out, runs);
        (sum[0] + sum[1]) + (sum[2] + sum[3])
    }

    /// Writes the window's activations `g` (kernels `start ..`, wrapping
    /// after `first`) into `out`, zeroing what the previous call left
    /// outside it (its `runs`, or all of `out` without them), and records
    /// the window as the new runs.
    #[inline(always)]
    fn place_window(
        g: &[f64],
        start: usize,
        first: usize,
        out: &mut [f64],
        runs: Option<&mut Vec<(usize, usize)>>,
    ) {
        let len = g.len();
        match runs.as_deref() {
            // `out` is what the previous call left (the caller's promise):
            // zero outside its runs.
            Some(prev) => {
                for &(a, b) in prev {
                    out[a..b].fill(0.0);
                }
            }
            None => out.fill(0.0),
        }
        out[start..start + first].copy_from_slice(&g[..first]);
        out[..len - first].copy_from_slice(&g[first..len]);
        if let Some(r) = runs {
            r.clear();
            r.push((start, start + first));
            if first < len {
                r.push((0, len - first));
            }
        }
    }

    /// Any widths: every exponent, then the exponentials of the chunks of 4
    /// that are not cut off.
    #[inline(always)]
    fn all_activations<const AVX2: bool>(
        &self,
        s: f64,
        c: f64,
        out: &mut [f64],
        mut runs: Option<&mut Vec<(usize, usize)>>,
    ) -> f64 {
        if let Some(r) = runs.as_deref_mut() {
            r.clear(); // every entry of `out` is written below
        }
        let n = self.len();
        let full = n - n % LANES;
        // Pass 1: the exponents (no transcendental call) and their maximum,
        // kept per lane so that the comparisons do not wait on each other
        // (max is exact: the order does not change the result; a NaN
        // exponent fails `>` and is not the maximum, as with `f64::max`).
        let mut tops = [f64::NEG_INFINITY; LANES];
        let exponent = |h: f64, cc: f64, sc: f64| h * (c * cc + s * sc - 1.0);
        for (((o, h), cc), sc) in out[..full]
            .chunks_exact_mut(LANES)
            .zip(self.widths.chunks_exact(LANES))
            .zip(self.cos_c.chunks_exact(LANES))
            .zip(self.sin_c.chunks_exact(LANES))
        {
            for l in 0..LANES {
                let a = exponent(h[l], cc[l], sc[l]);
                o[l] = a;
                tops[l] = if a > tops[l] { a } else { tops[l] };
            }
        }
        for i in full..n {
            let a = exponent(self.widths[i], self.cos_c[i], self.sin_c[i]);
            out[i] = a;
            tops[0] = if a > tops[0] { a } else { tops[0] };
        }
        let top = tops[0].max(tops[1]).max(tops[2].max(tops[3]));
        // Pass 2: the exponentials of the chunks that matter. A NaN exponent
        // (NaN phase) fails `<` and gives NaN, as libm's exp.
        let cut = top - Self::NEGLIGIBLE_LOG;
        let mut sums = [0.0; LANES];
        for (j, chunk) in out[..full].chunks_exact_mut(LANES).enumerate() {
            let x: [f64; LANES] = std::array::from_fn(|l| chunk[l]);
            match live_chunk::<AVX2>(x, cut, &mut sums, runs.as_deref_mut().map(|r| (r, j))) {
                Some(g) => chunk.copy_from_slice(&g),
                None => chunk.copy_from_slice(&[0.0; LANES]),
            }
        }
        if full < n {
            let tail = &mut out[full..];
            let mut x = [f64::NEG_INFINITY; LANES];
            x[..tail.len()].copy_from_slice(tail);
            let g = live_chunk::<AVX2>(
                x,
                cut,
                &mut sums,
                runs.as_deref_mut().map(|r| (r, full / LANES)),
            )
            .unwrap_or([0.0; LANES]);
            tail.copy_from_slice(&g[..tail.len()]);
        }
        if let Some(r) = runs {
            for run in r.iter_mut() {
                run.1 = run.1.min(n);
            }
        }
        (sums[0] + sums[1]) + (sums[2] + sums[3])
    }

    /// Whether this processor has AVX2 (detected at construction): then the
    /// evaluation, and the DMP's sums of eq. (3), run in code compiled for it.
    pub(crate) fn has_avx2(&self) -> bool {
        self.avx2
    }

    /// Number of chunks of 4 kernels, the last one possibly partial:
    /// `ceil(N / 4)`.
    pub(crate) fn chunks(&self) -> usize {
        self.len().div_ceil(LANES)
    }

    /// How far (in the exponent) below the largest activation a kernel is
    /// taken as 0 by [`Kernels::activations`]: `e^-40 ≈ 4.2e-18`.
    pub const NEGLIGIBLE_LOG: f64 = 40.0;
}

/// The activations of one chunk of exponents `x`, `None` if all are below
/// `cut` (then all are 0); the live ones are added to `sums` per lane. With
/// `runs`, a chunk `j` that is not all 0 extends the last run or opens one.
#[inline(always)]
fn live_chunk<const AVX2: bool>(
    x: [f64; LANES],
    cut: f64,
    sums: &mut [f64; LANES],
    runs: Option<(&mut Vec<(usize, usize)>, usize)>,
) -> Option<[f64; LANES]> {
    let any = x
        .iter()
        .fold(false, |any, &a| any | (a >= cut) | a.is_nan());
    if !any {
        return None;
    }
    if let Some((r, j)) = runs {
        let (a, b) = (j * LANES, (j + 1) * LANES);
        match r.last_mut() {
            Some(last) if last.1 == a => last.1 = b,
            _ => r.push((a, b)), // within capacity: at most one run per chunk
        }
    }
    // Cut-off lanes (and padding) are evaluated at 0 instead, so that they
    // never take exp_chunk's slow path; their result is discarded. The
    // others are at least `cut` and at most `cut + NEGLIGIBLE_LOG` (or NaN):
    // when that is inside the range of the vectorised formula (any realistic
    // width), no lane needs checking.
    let xs = std::array::from_fn(|l| if x[l] < cut { 0.0 } else { x[l] });
    let e = if cut >= EXP_LO && cut + Kernels::NEGLIGIBLE_LOG <= EXP_HI {
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            // SAFETY: AVX2 is true only in code reached from
            // `Kernels::evaluate_avx2`, called only where AVX2 was detected.
            unsafe { crate::exp::exp_chunk_in_range_avx2(xs) }
        } else {
            exp_chunk_in_range(xs)
        }
        #[cfg(not(target_arch = "x86_64"))]
        exp_chunk_in_range(xs)
    } else {
        exp_chunk(xs)
    };
    let mut g = [0.0; LANES];
    for l in 0..LANES {
        // Adding a cut-off kernel to the sum would change nothing.
        g[l] = if x[l] < cut { 0.0 } else { e[l] };
        sums[l] += g[l];
    }
    Some(g)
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
            // Within 1e-13, not 1e-15: the phase's sin/cos are trig.rs's
            // polynomial, within 1 ulp of libm's, which moves an exponent by
            // up to h · 2.3e-16 = 2.9e-14 at h = 125.
            assert!((sum - s2).abs() <= 1e-13 * s2, "sum at {phi}");
            for (i, (&o, &d)) in out.iter().zip(&full).enumerate() {
                if o == 0.0 {
                    assert!(d < 5e-18 * top, "kernel {i} at {phi} dropped at {d}");
                } else {
                    assert!((o - d).abs() <= 1e-13 * d, "kernel {i} at {phi}");
                }
            }
            assert!(out.iter().filter(|&&o| o != 0.0).count() < n / 2);
        }
        // A NaN phase still gives NaN, not silently 0.
        assert!(k.activations(f64::NAN, &mut out).is_nan());
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_avx2_window_is_bit_for_bit_the_portable_one() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return; // nothing to compare on this processor
        }
        let mut windows = 0;
        // Small N with narrow kernels put the window's padding lanes on
        // kernels beside the nearest one again (N = 2K + 2, 2K + 3).
        let ns = (4..=14).chain([25, 50, 51, 100, 257]);
        for n in ns {
            let widths = [
                1.0,
                10.0,
                30.0,
                100.0,
                300.0,
                2.5 * n as f64,
                40.0 * n as f64,
                1e4,
                1e6,
            ];
            for width in widths {
                let k = Kernels::new(n, width).unwrap();
                windows += usize::from(k.window.is_some());
                let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
                let (mut ra, mut rb) = (
                    Vec::with_capacity(k.chunks() + 1),
                    Vec::with_capacity(k.chunks() + 1),
                );
                for step in 0..1500 {
                    // Three periods and a little beside them.
                    let phi = -0.5 + (3.0 * TAU + 1.0) * f64::from(step) / 1500.0;
                    let (s, c) = crate::trig::sin_cos(phi);
                    let sa = k.evaluate::<false>(phi, s, c, &mut a, Some(&mut ra));
                    // SAFETY: AVX2 was detected above.
                    let sb = unsafe { k.evaluate_avx2(phi, s, c, &mut b, Some(&mut rb)) };
                    assert_eq!(sa.to_bits(), sb.to_bits(), "sum, n {n}, h {width}, {phi}");
                    assert_eq!(ra, rb, "runs, n {n}, h {width}, {phi}");
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&a), bits(&b), "n {n}, h {width}, {phi}");
                }
            }
        }
        assert!(windows >= 40, "{windows} configurations with a window");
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
