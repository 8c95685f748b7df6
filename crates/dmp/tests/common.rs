//! Shared test signals.
#![allow(clippy::needless_range_loop)]
#![allow(dead_code)]

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::TAU;

/// A 3-harmonic signal of fundamental `f` Hz and amplitude scale `amp`, offset `off`.
pub fn harmonic(t: f64, f: f64, amp: f64, off: f64, shift: f64) -> f64 {
    let w = TAU * f;
    off + amp
        * ((w * t + shift).sin()
            + 0.4 * (2.0 * (w * t + shift) + 0.5).sin()
            + 0.2 * (3.0 * (w * t + shift) + 1.0).cos())
}

/// Peak-to-peak / 2 of `harmonic`'s shape, computed numerically.
pub fn half_range(f: f64, amp: f64) -> f64 {
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for k in 0..10_000 {
        let v = harmonic(k as f64 / 10_000.0 / f, f, amp, 0.0, 0.0);
        lo = lo.min(v);
        hi = hi.max(v);
    }
    0.5 * (hi - lo)
}

/// Gaussian noise source.
pub struct Noise {
    rng: StdRng,
    dist: Normal<f64>,
}

impl Noise {
    pub fn new(seed: u64, std: f64) -> Self {
        Self {
            rng: StdRng::seed_from_u64(seed),
            dist: Normal::new(0.0, std.max(0.0)).unwrap(),
        }
    }
    pub fn sample(&mut self) -> f64 {
        self.dist.sample(&mut self.rng)
    }
}
