//! The adaptive frequency oscillator locks to noisy multi-harmonic signals and
//! follows a change of frequency (paper §2.1, eqs. (6)–(11)).
#![allow(clippy::needless_range_loop)]

use crate::common::{Noise, half_range, harmonic};
use perimo_dmp::{AdaptiveOscillator, OscillatorConfig};

/// Relative frequency error after `periods` periods of a signal of `f` Hz with
/// 5 % noise, sampled at `rate` Hz.
fn lock_error(f: f64, periods: f64, rate: f64, seed: u64) -> f64 {
    let amp = 0.1;
    let mut noise = Noise::new(seed, 0.05 * half_range(f, amp));
    let mut osc = AdaptiveOscillator::new(OscillatorConfig::default()).unwrap();
    let dt = 1.0 / rate;
    let n = (periods / f * rate) as usize;
    for k in 0..n {
        let t = k as f64 * dt;
        osc.step(
            harmonic(t, f, amp, 0.4, 0.3 * seed as f64) + noise.sample(),
            dt,
        )
        .unwrap();
    }
    (osc.frequency_hz() - f).abs() / f
}

#[test]
fn locks_within_one_percent_in_ten_periods_across_human_frequencies() {
    // Fundamentals over 0.3–2 Hz, two noise seeds each, control-rate and
    // motion-capture-rate sampling.
    for &f in &[0.3, 0.45, 0.6, 0.8, 1.0, 1.25, 1.5, 1.75, 2.0] {
        for seed in 1..=2 {
            for &rate in &[500.0, 120.0] {
                let err = lock_error(f, 10.0, rate, seed);
                assert!(
                    err < 0.01,
                    "f = {f} Hz, seed {seed}, {rate} Hz sampling: relative error {err:.4}"
                );
            }
        }
    }
}

#[test]
fn reports_convergence_and_a_good_estimate() {
    let f = 0.9;
    let mut osc = AdaptiveOscillator::new(OscillatorConfig::default()).unwrap();
    let dt = 0.002;
    let mut noise = Noise::new(7, 0.005);
    for k in 0..(12.0 / f / dt) as usize {
        let t = k as f64 * dt;
        let y = harmonic(t, f, 0.1, 0.0, 0.0) + noise.sample();
        osc.step(y, dt).unwrap();
    }
    assert!(osc.converged());
    assert!(osc.periods() >= 8);
    // ŷ tracks the signal: the error is of the order of the noise.
    let mut sq = 0.0;
    let n = (1.0 / f / dt) as usize;
    for k in 0..n {
        let t = 12.0 / f + k as f64 * dt;
        let y = harmonic(t, f, 0.1, 0.0, 0.0);
        osc.step(y, dt).unwrap();
        sq += osc.error().powi(2);
    }
    let rms = (sq / n as f64).sqrt();
    assert!(
        rms < 0.1 * half_range(f, 0.1),
        "Fourier series RMS error {rms}"
    );
}

#[test]
fn follows_a_thirty_percent_step_of_frequency() {
    for &(f0, factor) in &[(0.8, 1.3), (1.2, 0.7), (0.5, 1.3)] {
        let f1 = f0 * factor;
        let mut osc = AdaptiveOscillator::new(OscillatorConfig::default()).unwrap();
        let dt = 0.002;
        let mut noise = Noise::new(3, 0.05 * half_range(f0, 0.1));
        // 15 periods at f0, then 20 periods at f1 (phase-continuous).
        let t_switch = 15.0 / f0;
        let t_end = t_switch + 20.0 / f1;
        let mut phase = 0.0;
        let mut t = 0.0;
        while t < t_end {
            let f = if t < t_switch { f0 } else { f1 };
            phase += std::f64::consts::TAU * f * dt;
            let y = harmonic(phase / (std::f64::consts::TAU * 1.0), 1.0, 0.1, 0.2, 0.0)
                + noise.sample();
            osc.step(y, dt).unwrap();
            t += dt;
        }
        let err = (osc.frequency_hz() - f1).abs() / f1;
        assert!(err < 0.01, "{f0} Hz -> {f1} Hz: relative error {err:.4}");
    }
}

#[test]
fn frequency_stays_in_the_configured_range() {
    let cfg = OscillatorConfig {
        min_frequency: 2.0,
        max_frequency: 8.0,
        initial_frequency: 4.0,
        ..OscillatorConfig::default()
    };
    let mut osc = AdaptiveOscillator::new(cfg).unwrap();
    // A 0.1 Hz signal is far below the range; a 5 Hz one far above.
    for k in 0..200_000 {
        let t = k as f64 * 0.001;
        let y = if t < 100.0 {
            (0.6 * t).sin()
        } else {
            (31.0 * t).sin()
        };
        osc.step(y, 0.001).unwrap();
        assert!((2.0..=8.0).contains(&osc.frequency()));
    }
}

#[test]
fn bad_input_is_rejected_and_changes_nothing() {
    let mut osc = AdaptiveOscillator::new(OscillatorConfig::default()).unwrap();
    osc.step(0.3, 0.002).unwrap();
    let (phi, omega) = (osc.phase(), osc.frequency());
    assert!(osc.step(f64::NAN, 0.002).is_err());
    assert!(osc.step(0.1, 0.0).is_err());
    assert!(osc.step(0.1, -1.0).is_err());
    assert!(osc.step(0.1, f64::INFINITY).is_err());
    assert_eq!((osc.phase(), osc.frequency()), (phi, omega));
    for bad in [
        OscillatorConfig {
            coupling_strength: -1.0,
            ..Default::default()
        },
        OscillatorConfig {
            min_frequency: 5.0,
            max_frequency: 1.0,
            ..Default::default()
        },
        OscillatorConfig {
            initial_frequency: 100.0,
            ..Default::default()
        },
        OscillatorConfig {
            max_substep: 0.0,
            ..Default::default()
        },
        OscillatorConfig {
            learning_rate: f64::NAN,
            ..Default::default()
        },
        OscillatorConfig {
            convergence_periods: 0,
            ..Default::default()
        },
    ] {
        assert!(AdaptiveOscillator::new(bad).is_err());
    }
}

/// Order 0 leaves only the mean of the Fourier series (9): refused, not a
/// run in which the arm barely moves.
#[test]
fn order_zero_is_refused() {
    let cfg = OscillatorConfig {
        order: 0,
        ..OscillatorConfig::default()
    };
    let e = AdaptiveOscillator::new(cfg).unwrap_err().to_string();
    assert!(e.contains("order"), "{e}");
}
