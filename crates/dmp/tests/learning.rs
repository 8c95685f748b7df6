//! Learning a periodic DMP from a demonstration (paper §2.2): streaming and
//! offline, reconstruction error, CSV input.
#![allow(clippy::needless_range_loop)]

use crate::common::{Noise, half_range, harmonic};
use perimo_dmp::*;
use std::f64::consts::TAU;

/// A 3-DOF wiping-like demonstration: three harmonics per DOF, different
/// amplitudes, offsets and phase shifts.
fn demo3(t: f64, f: f64) -> [f64; 3] {
    [
        harmonic(t, f, 0.12, 0.55, 0.0),
        harmonic(t, f, 0.06, 0.05, 1.1),
        harmonic(t, f, 0.01, 0.20, 2.0),
    ]
}

const N_KERNELS: usize = 50;
const AMPS: [f64; 3] = [0.12, 0.06, 0.01];

/// Streams `periods` periods at `rate` Hz with `noise_rel` noise; returns the learner.
fn stream(f: f64, periods: f64, rate: f64, noise_rel: f64, cfg: LearnerConfig) -> Learner {
    let mut learner = Learner::new(cfg).unwrap();
    let mut noise = Noise::new(11, 1.0);
    let dt = 1.0 / rate;
    // The noise scale per DOF, computed once (half_range samples 10 000 points).
    let scale = AMPS.map(|a| noise_rel * half_range(f, a));
    for k in 0..(periods / f * rate) as usize {
        let t = k as f64 * dt;
        let mut y = demo3(t, f);
        for (d, v) in y.iter_mut().enumerate() {
            *v += scale[d] * noise.sample();
        }
        learner.update(&y, dt).unwrap();
    }
    learner
}

/// RMS error, per DOF and relative to each DOF's half range, between the
/// learned DMP's limit cycle and the clean signal, aligned by the oscillator's phase.
fn reconstruction(learner: &mut Learner, f: f64, rate: f64) -> [f64; 3] {
    let skill = learner.skill();
    let dmp = skill.to_dmp().unwrap();
    let samples = 1000;
    let mut cycle = vec![0.0; samples * 3];
    dmp.limit_cycle(3, &mut cycle).unwrap();
    // Keep streaming the clean signal for one more period to read the
    // oscillator's phase at each time, comparing the limit cycle there.
    let dt = 1.0 / rate;
    let t0 = learner.time();
    let n = (rate / f) as usize;
    let mut sq = [0.0; 3];
    let mut sqf = [0.0; 3];
    for k in 0..n {
        let t = t0 + k as f64 * dt;
        let y = demo3(t, f);
        let phase = learner.oscillator().phase();
        let pos = phase / TAU * samples as f64;
        let i0 = pos.floor() as usize % samples;
        let i1 = (i0 + 1) % samples;
        let a = pos - pos.floor();
        for d in 0..3 {
            let c = cycle[i0 * 3 + d] * (1.0 - a) + cycle[i1 * 3 + d] * a;
            sq[d] += (c - y[d]).powi(2);
        }
        learner.update(&y, dt).unwrap();
        let est = learner.estimate().0;
        for d in 0..3 {
            sqf[d] += (est[d] - y[d]).powi(2);
        }
    }
    if std::env::var("DIAG").is_ok() {
        eprintln!(
            "fourier-vs-true rel: {:?}",
            (0..3)
                .map(|d| (sqf[d] / n as f64).sqrt() / half_range(f, AMPS[d]))
                .collect::<Vec<_>>()
        );
    }
    let mut rel = [0.0; 3];
    for d in 0..3 {
        rel[d] = (sq[d] / n as f64).sqrt() / half_range(f, AMPS[d]);
    }
    rel
}

#[test]
fn three_dof_three_harmonics_reconstructed_within_two_percent() {
    for &(f, rate) in &[(0.7, 500.0), (1.2, 500.0), (0.9, 120.0)] {
        let mut learner = stream(f, 25.0, rate, 0.0, LearnerConfig::new(3, N_KERNELS));
        assert!(learner.ready(), "learner not ready at {f} Hz");
        assert!((learner.frequency() / TAU - f).abs() / f < 0.005);
        let rel = reconstruction(&mut learner, f, rate);
        for (d, e) in rel.iter().enumerate() {
            assert!(
                *e < 0.02,
                "f = {f} Hz @ {rate} Hz, DOF {d}: RMS error {:.2} % of amplitude",
                e * 100.0
            );
        }
    }
}

#[test]
fn noisy_demonstration_still_reconstructed_within_two_percent() {
    let f = 0.8;
    let mut learner = stream(f, 30.0, 500.0, 0.05, LearnerConfig::new(3, N_KERNELS));
    let rel = reconstruction(&mut learner, f, 500.0);
    for (d, e) in rel.iter().enumerate() {
        assert!(
            *e < 0.02,
            "DOF {d}: RMS error {:.2} % of amplitude",
            e * 100.0
        );
    }
}

#[test]
fn state_variable_filter_is_a_working_alternative() {
    let f = 0.8;
    let mut cfg = LearnerConfig::new(3, N_KERNELS);
    cfg.derivatives = DerivativeFilter::StateVariable { cutoff_hz: 15.0 };
    let mut learner = stream(f, 25.0, 500.0, 0.0, cfg);
    let rel = reconstruction(&mut learner, f, 500.0);
    // The filter lags (about 2/ω_c = 21 ms) and attenuates: a phase-shifted
    // copy of the motion, so the phase-aligned error is larger; still bounded.
    for (d, e) in rel.iter().enumerate() {
        assert!(
            *e < 0.25,
            "DOF {d}: RMS error {:.2} % of amplitude",
            e * 100.0
        );
    }
}

#[test]
fn largest_amplitude_dof_drives_the_oscillator() {
    let f = 1.0;
    let learner = stream(f, 15.0, 500.0, 0.0, LearnerConfig::new(3, N_KERNELS));
    assert_eq!(learner.drive_dof(), Some(0));
    let mut cfg = LearnerConfig::new(3, N_KERNELS);
    cfg.drive = DriveSignal::Dof(1);
    let learner = stream(f, 15.0, 500.0, 0.0, cfg);
    assert_eq!(learner.drive_dof(), Some(1));
    assert!((learner.frequency() / TAU - f).abs() < 0.01);
}

#[test]
fn offline_learning_from_a_csv_file() {
    let f = 0.6;
    let rate = 100.0;
    let mut text = String::from("# a synthetic demonstration\nt,x,y,z\n");
    for k in 0..(20.0 / f * rate) as usize {
        let t = k as f64 / rate;
        let y = demo3(t, f);
        text.push_str(&format!("{t:.4},{:.6},{:.6},{:.6}\n", y[0], y[1], y[2]));
    }
    let dir = std::env::temp_dir().join(format!("perimo-dmp-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("demo.csv");
    std::fs::write(&path, &text).unwrap();
    let demo = Demonstration::from_csv(&path).unwrap();
    assert_eq!(demo.dof, 3);
    assert_eq!(demo.labels, vec!["x", "y", "z"]);
    let report = learn_offline(&demo, &LearnerConfig::new(3, N_KERNELS)).unwrap();
    assert!(
        (report.frequency_hz - f).abs() / f < 0.01,
        "{}",
        report.frequency_hz
    );
    assert_eq!(report.drive_dof, 0);
    for (d, e) in report.reconstruction_rms.iter().enumerate() {
        assert!(e / half_range(f, AMPS[d]) < 0.03, "DOF {d}: {e}");
    }
    // The skill replays: its DMP's limit cycle spans the demonstrated range in x.
    let dmp = report.skill.to_dmp().unwrap();
    let mut cyc = vec![0.0; 300 * 3];
    dmp.limit_cycle(2, &mut cyc).unwrap();
    let xs: Vec<f64> = cyc.chunks(3).map(|r| r[0]).collect();
    let range =
        xs.iter().cloned().fold(f64::MIN, f64::max) - xs.iter().cloned().fold(f64::MAX, f64::min);
    assert!((range / 2.0 - half_range(f, 0.12)).abs() < 0.03 * half_range(f, 0.12));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn offline_learning_reports_a_demonstration_too_short_to_converge() {
    let times: Vec<f64> = (0..200).map(|k| k as f64 * 0.01).collect();
    let positions: Vec<f64> = times.iter().map(|t| (TAU * 0.5 * t).sin()).collect();
    let demo = Demonstration::new(times, positions, 1).unwrap();
    let err = learn_offline(&demo, &LearnerConfig::new(1, 10)).unwrap_err();
    assert!(err.to_string().contains("did not converge"), "{err}");
    // Long enough, but too small to be motion (0.5 mm against the default
    // 5 mm floor): said so, not "record more periods".
    let times: Vec<f64> = (0..6000).map(|k| k as f64 * 0.002).collect();
    let positions: Vec<f64> = times
        .iter()
        .flat_map(|t| [0.0005 * (TAU * 0.8 * t).sin(), 0.3])
        .collect();
    let demo = Demonstration::new(times, positions, 2).unwrap();
    let err = learn_offline(&demo, &LearnerConfig::new(2, 10)).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("nothing moved enough") && msg.contains("min_amplitude"),
        "{msg}"
    );
    // A person who speeds up from 0.7 to 0.9 Hz over 12 s: the pace, not
    // the length, is the problem, and the error says so.
    let times: Vec<f64> = (0..6250).map(|k| k as f64 * 0.002).collect();
    let positions: Vec<f64> = times
        .iter()
        .map(|&t| 0.1 * (TAU * (0.7 * t + 0.2 * t * t / (2.0 * 12.0))).sin())
        .collect();
    let demo = Demonstration::new(times, positions, 1).unwrap();
    let msg = learn_offline(&demo, &LearnerConfig::new(1, 10))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("did not converge") && msg.contains("steady pace"),
        "{msg}"
    );
}

#[test]
fn bad_csv_files_name_the_line() {
    let p = std::path::Path::new("demo.csv");
    let cases = [
        ("t,x\n0,1\n0.1,abc\n", "line 3", "not a number"),
        ("0,1,2\n0.1,1\n", "line 2", "expected 3 columns"),
        ("0,1\n0,2\n", "line 2", "does not increase"),
        ("0,1\n0.1,inf\n", "line 2", "non-finite"),
        ("t,x\n", "", "at least 2 samples"),
        ("0\n0.1\n", "line 1", "at least one position column"),
    ];
    for (text, line, what) in cases {
        let err = Demonstration::parse_csv(text, p).unwrap_err().to_string();
        assert!(err.contains(what), "{text:?}: {err}");
        if !line.is_empty() {
            assert!(
                err.contains(&format!("demo.csv:{}", &line[5..])),
                "{text:?}: {err}"
            );
        }
    }
    assert!(Demonstration::from_csv("/nonexistent/demo.csv").is_err());
}

#[test]
fn learner_rejects_bad_samples_without_changing_state() {
    let mut learner = Learner::new(LearnerConfig::new(2, 10)).unwrap();
    learner.update(&[0.1, 0.2], 0.01).unwrap();
    let t = learner.time();
    assert!(learner.update(&[0.1], 0.01).is_err());
    assert!(learner.update(&[0.1, f64::NAN], 0.01).is_err());
    assert!(learner.update(&[0.1, 0.2], -0.01).is_err());
    assert_eq!(learner.time(), t);
    let mut bad = LearnerConfig::new(2, 10);
    bad.drive = DriveSignal::Dof(5);
    assert!(Learner::new(bad).is_err());
    assert!(Learner::new(LearnerConfig::new(0, 10)).is_err());
    assert!(Learner::new(LearnerConfig::new(2, 0)).is_err());
}

/// A figure eight whose wider side is the one that repeats twice a period
/// (`x = 0.10 sin 2ωt`, `y = 0.03 sin ωt`): the motion's period is y's, so y
/// drives, streaming and offline, and both sides are reproduced. Locked on
/// the wide side (the largest variance) the phase ran twice per period:
/// 1.6 Hz learned of 0.8 Hz shown, and the narrow side, which does not
/// repeat at 1.6 Hz, reproduced with 36 % of its amplitude as error.
#[test]
fn a_figure_eight_is_learned_at_its_own_period() {
    for &(f, rate, amps) in &[
        (0.8, 500.0, [0.10, 0.03]),
        (0.5, 120.0, [0.08, 0.01]),
        (1.3, 250.0, [0.05, 0.04]),
    ] {
        let eight = |t: f64| {
            [
                amps[0] * (2.0 * TAU * f * t).sin(),
                amps[1] * (TAU * f * t).sin() + 0.2,
                0.0,
            ]
        };
        let dt = 1.0 / rate;
        let n = (20.0 / f * rate) as usize;
        let mut learner = Learner::new(LearnerConfig::new(3, N_KERNELS)).unwrap();
        for k in 0..n {
            learner.update(&eight(k as f64 * dt), dt).unwrap();
        }
        let label = format!("{f} Hz, amplitudes {amps:?}");
        assert_eq!(learner.drive_dof(), Some(1), "{label}");
        let learned = learner.frequency() / TAU;
        assert!((learned - f).abs() / f < 0.01, "{label}: {learned} Hz");
        let times: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let positions: Vec<f64> = times.iter().flat_map(|&t| eight(t)).collect();
        let demo = Demonstration::new(times, positions, 3).unwrap();
        let report = learn_offline(&demo, &LearnerConfig::new(3, N_KERNELS)).unwrap();
        assert_eq!(report.drive_dof, 1, "{label}");
        assert!(
            (report.frequency_hz - f).abs() / f < 0.005,
            "{label}: {}",
            report.frequency_hz
        );
        for d in 0..2 {
            let rel = report.reconstruction_rms[d] / amps[d];
            assert!(
                rel < 0.03,
                "{label}: DOF {d} reproduced within {:.1} %",
                rel * 100.0
            );
        }
    }
}

/// A circle (both sides at the motion's frequency) and the usual figure
/// eight (the wider side once a period) keep the largest side as the drive.
#[test]
fn a_circle_and_a_wide_figure_eight_keep_the_largest_side() {
    let f = 0.8;
    let rate = 500.0;
    let dt = 1.0 / rate;
    type Shape = fn(f64) -> [f64; 3];
    let shapes: [(&str, Shape, usize); 2] = [
        ("circle", |p| [0.06 * p.cos(), 0.1 * p.sin(), 0.0], 1),
        ("eight", |p| [0.1 * p.sin(), 0.04 * (2.0 * p).sin(), 0.0], 0),
    ];
    for (name, shape, drive) in shapes {
        let mut learner = Learner::new(LearnerConfig::new(3, N_KERNELS)).unwrap();
        for k in 0..(15.0 / f * rate) as usize {
            learner.update(&shape(TAU * f * k as f64 * dt), dt).unwrap();
        }
        assert_eq!(learner.drive_dof(), Some(drive), "{name}");
        let learned = learner.frequency() / TAU;
        assert!((learned - f).abs() / f < 0.01, "{name}: {learned} Hz");
        assert!(learner.ready(), "{name}");
    }
}

/// A person who wipes along y while drifting 25 cm along x: x has the
/// largest variance but never repeats; y, which does, drives (x drove
/// before, and the demonstration never converged).
#[test]
fn a_drift_larger_than_the_wipe_does_not_drive() {
    let (f, rate) = (0.8, 200.0);
    let sample = |t: f64| [0.25 * t / 20.0, 0.05 * (TAU * f * t).sin(), 0.1];
    let dt = 1.0 / rate;
    let n = (20.0 * rate) as usize;
    let mut learner = Learner::new(LearnerConfig::new(3, N_KERNELS)).unwrap();
    for k in 0..n {
        learner.update(&sample(k as f64 * dt), dt).unwrap();
    }
    assert_eq!(learner.drive_dof(), Some(1));
    let learned = learner.frequency() / TAU;
    assert!((learned - f).abs() / f < 0.01, "{learned} Hz");
    let times: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    let positions: Vec<f64> = times.iter().flat_map(|&t| sample(t)).collect();
    let demo = Demonstration::new(times, positions, 3).unwrap();
    let report = learn_offline(&demo, &LearnerConfig::new(3, N_KERNELS)).unwrap();
    assert_eq!(report.drive_dof, 1);
    assert!(
        (report.frequency_hz - f).abs() / f < 0.005,
        "{}",
        report.frequency_hz
    );
}
