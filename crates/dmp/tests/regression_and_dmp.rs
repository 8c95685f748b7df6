//! The DMP (eqs. (1)–(5)) and the regression (13)–(15) on their own.
#![allow(clippy::needless_range_loop)]

use perimo_dmp::*;
use std::f64::consts::TAU;

fn learned_dmp(dof: usize, n: usize) -> PeriodicDmp {
    // Fit y_d(φ) = 0.1 d + 0.05 sin(φ + d) by imitation with the exact derivatives.
    let omega = TAU;
    let mut dmp = PeriodicDmp::new(DmpConfig::new(dof, n), omega).unwrap();
    let mut ilwr = Ilwr::for_dmp(&dmp, IlwrConfig::default()).unwrap();
    let goal: Vec<f64> = (0..dof).map(|d| 0.1 * d as f64).collect();
    dmp.set_goal_immediate(&goal).unwrap();
    let (mut y, mut yd, mut ydd) = (vec![0.0; dof], vec![0.0; dof], vec![0.0; dof]);
    let dt = 0.002;
    for k in 0..5000 {
        let phi = (k as f64 * dt * omega) % TAU;
        dmp.set_phase(phi).unwrap();
        for d in 0..dof {
            let a = phi + d as f64;
            y[d] = goal[d] + 0.05 * a.sin();
            yd[d] = 0.05 * omega * a.cos();
            ydd[d] = -0.05 * omega * omega * a.sin();
        }
        ilwr.update_imitation(&mut dmp, &y, &yd, &ydd).unwrap();
    }
    dmp
}

#[test]
fn imitation_reproduces_a_sine_and_its_centre() {
    let dmp = learned_dmp(2, 30);
    let mut cyc = vec![0.0; 400 * 2];
    dmp.limit_cycle(3, &mut cyc).unwrap();
    for (k, row) in cyc.chunks(2).enumerate() {
        let phi = TAU * k as f64 / 400.0;
        for d in 0..2 {
            let want = 0.1 * d as f64 + 0.05 * (phi + d as f64).sin();
            assert!(
                (row[d] - want).abs() < 0.002,
                "phase {phi:.2} DOF {d}: {} vs {want}",
                row[d]
            );
        }
    }
}

#[test]
fn zero_error_leaves_the_weights_unchanged() {
    let mut dmp = learned_dmp(2, 20);
    let mut ilwr = Ilwr::for_dmp(&dmp, IlwrConfig::default()).unwrap();
    let before = dmp.weights().to_vec();
    for k in 0..10_000 {
        dmp.set_phase(k as f64 * 0.01).unwrap();
        ilwr.update_with_error(&mut dmp, 0, 0.0).unwrap();
        ilwr.update_with_error(&mut dmp, 1, 0.0).unwrap();
    }
    assert_eq!(dmp.weights(), &before[..]);
}

#[test]
fn the_p_floor_keeps_adaptation_alive_after_a_million_updates() {
    let cfg = IlwrConfig {
        forgetting_factor: 1.0,
        p_floor: 1e-3,
        ..IlwrConfig::default()
    };
    let mut dmp = PeriodicDmp::new(DmpConfig::new(1, 10), TAU).unwrap();
    let mut ilwr = Ilwr::for_dmp(&dmp, cfg.clone()).unwrap();
    for k in 0..1_000_000u64 {
        dmp.set_phase(k as f64 * 0.013).unwrap();
        ilwr.update_with_error(&mut dmp, 0, 0.0).unwrap();
    }
    assert!(ilwr.p().iter().all(|&p| p >= cfg.p_floor), "{:?}", ilwr.p());
    assert!(
        ilwr.p().iter().all(|&p| p <= 1.001 * cfg.p_floor),
        "P should sit on the floor: {:?}",
        ilwr.p()
    );
    // An error still moves the weight of the active kernel by Γ P r e.
    dmp.set_phase(0.0).unwrap();
    let w0 = dmp.weights()[0];
    ilwr.update_with_error(&mut dmp, 0, 1.0).unwrap();
    let dw = dmp.weights()[0] - w0;
    assert!((dw - cfg.p_floor).abs() < 1e-9, "dw = {dw}");
    // Without the floor, P would be ~1/(Σ Γ r²) ≈ 1e-5 and falling.
    let mut no_floor = Ilwr::for_dmp(
        &dmp,
        IlwrConfig {
            forgetting_factor: 1.0,
            p_floor: 1e-12,
            ..IlwrConfig::default()
        },
    )
    .unwrap();
    for k in 0..100_000u64 {
        dmp.set_phase(k as f64 * 0.013).unwrap();
        no_floor.update_with_error(&mut dmp, 0, 0.0).unwrap();
    }
    assert!(no_floor.p()[0] < 1e-3);
}

#[test]
fn p_follows_the_weighted_rls_recursion() {
    // One kernel at its centre (Γ = 1), r = 1: P_{j+1} = P_j / (λ + P_j).
    let mut dmp = PeriodicDmp::new(DmpConfig::new(1, 1), TAU).unwrap();
    let lambda = 0.98;
    let mut ilwr = Ilwr::for_dmp(
        &dmp,
        IlwrConfig {
            forgetting_factor: lambda,
            p_floor: 1e-9,
            ..IlwrConfig::default()
        },
    )
    .unwrap();
    let mut p: f64 = 1.0;
    let mut w: f64 = 0.0;
    for j in 0..50 {
        // A demonstrated position that changes every sample, so the forcing
        // target f_targ = −α_z β_z (g − y) (12) changes too and w moves.
        let target = 1.0 + 0.1 * j as f64;
        ilwr.update_imitation(&mut dmp, &[target], &[0.0], &[0.0])
            .unwrap();
        p /= lambda + p;
        let f_targ = Ilwr::forcing_target(&dmp, 0, target, 0.0, 0.0);
        let c = dmp.config();
        assert!((f_targ - c.alpha_z * c.beta_z * target).abs() < 1e-9 * f_targ.abs());
        w += p * (f_targ - w);
        assert!((ilwr.p()[0] - p).abs() < 1e-12);
        assert!(
            (dmp.weights()[0] - w).abs() < 1e-9 * w.abs(),
            "sample {j}: w = {} vs {w}",
            dmp.weights()[0]
        );
    }
    // The weight followed the targets: far from its start, near the latest.
    let last = Ilwr::forcing_target(&dmp, 0, 5.9, 0.0, 0.0);
    assert!(w > 0.5 * last, "w = {w}, latest target {last}");
}

#[test]
fn goal_change_shifts_the_motion_and_frequency_change_is_smooth() {
    let mut dmp = learned_dmp(1, 30);
    let mut cyc0 = vec![0.0; 200];
    dmp.limit_cycle(3, &mut cyc0).unwrap();
    dmp.set_goal(&[0.3]).unwrap();
    // The limit cycle with the new goal is the old one shifted by 0.3.
    let mut cyc1 = vec![0.0; 200];
    dmp.limit_cycle(5, &mut cyc1).unwrap();
    for (a, b) in cyc0.iter().zip(&cyc1) {
        assert!((b - a - 0.3).abs() < 1e-3, "{a} {b}");
    }
    // The goal moves smoothly (first order, 0.5 s) during stepping.
    let dt = 0.002;
    dmp.step(dt, &[]).unwrap();
    assert!(dmp.goal()[0] < 0.01, "goal jumped: {}", dmp.goal()[0]);
    for _ in 0..2000 {
        dmp.step(dt, &[]).unwrap();
    }
    assert!((dmp.goal()[0] - 0.3).abs() < 1e-3);
    // Frequency: halve it; the phase rate follows smoothly, never jumps.
    dmp.set_frequency(TAU * 0.5).unwrap();
    let mut last = dmp.frequency();
    for _ in 0..5000 {
        dmp.step(dt, &[]).unwrap();
        assert!((dmp.frequency() - last).abs() < 0.02 * TAU);
        last = dmp.frequency();
    }
    assert!((dmp.frequency() - TAU * 0.5).abs() < 1e-3);
}

#[test]
fn amplitude_scales_the_oscillation_and_coupling_pushes_it() {
    let mut dmp = learned_dmp(1, 30);
    let half = |dmp: &PeriodicDmp| {
        let mut c = vec![0.0; 300];
        dmp.limit_cycle(4, &mut c).unwrap();
        0.5 * (c.iter().cloned().fold(f64::MIN, f64::max)
            - c.iter().cloned().fold(f64::MAX, f64::min))
    };
    let a1 = half(&dmp);
    dmp.set_amplitude_immediate(&[2.0]).unwrap();
    let a2 = half(&dmp);
    assert!((a2 / a1 - 2.0).abs() < 0.01, "{a1} {a2}");
    // A constant coupling C shifts the centre by C / (α_z β_z).
    let mut dmp = learned_dmp(1, 30);
    let c = 1.6;
    let mut mean0 = 0.0;
    let mut mean1 = 0.0;
    let n = 5000;
    let mut d2 = dmp.clone();
    for _ in 0..3 * n {
        dmp.step(0.001, &[]).unwrap();
        d2.step(0.001, &[c]).unwrap();
    }
    for _ in 0..n {
        dmp.step(0.001, &[]).unwrap();
        d2.step(0.001, &[c]).unwrap();
        mean0 += dmp.y()[0] / n as f64;
        mean1 += d2.y()[0] / n as f64;
    }
    let cfg = dmp.config();
    assert!(
        ((mean1 - mean0) - c / (cfg.alpha_z * cfg.beta_z)).abs() < 2e-3,
        "{}",
        mean1 - mean0
    );
}

#[test]
fn rollout_matches_stepping_and_leaves_the_dmp_alone() {
    let mut dmp = learned_dmp(2, 15);
    let before = (dmp.phase(), dmp.y().to_vec());
    let mut out = vec![0.0; 100 * 2];
    dmp.rollout(0.002, &mut out).unwrap();
    assert_eq!((dmp.phase(), dmp.y().to_vec()), before);
    for k in 0..100 {
        dmp.step(0.002, &[]).unwrap();
        assert_eq!(&out[k * 2..k * 2 + 2], dmp.y());
    }
    assert!(dmp.rollout(0.002, &mut [0.0; 3]).is_err());
}

#[test]
fn bad_arguments_are_rejected() {
    assert!(PeriodicDmp::new(DmpConfig::new(0, 5), 1.0).is_err());
    assert!(PeriodicDmp::new(DmpConfig::new(1, 0), 1.0).is_err());
    assert!(PeriodicDmp::new(DmpConfig::new(1, 5), 0.0).is_err());
    assert!(PeriodicDmp::new(DmpConfig::new(1, 5), f64::NAN).is_err());
    assert!(
        PeriodicDmp::new(
            DmpConfig {
                alpha_z: -1.0,
                ..DmpConfig::new(1, 5)
            },
            1.0
        )
        .is_err()
    );
    assert!(
        PeriodicDmp::new(
            DmpConfig {
                kernel_width: Some(0.0),
                ..DmpConfig::new(1, 5)
            },
            1.0
        )
        .is_err()
    );
    let mut dmp = PeriodicDmp::new(DmpConfig::new(2, 5), 1.0).unwrap();
    assert!(dmp.step(0.0, &[]).is_err());
    assert!(dmp.step(0.01, &[1.0]).is_err());
    assert!(dmp.step(0.01, &[1.0, f64::NAN]).is_err());
    assert!(dmp.set_goal(&[1.0]).is_err());
    assert!(dmp.set_amplitude(&[1.0, 0.0]).is_err());
    assert!(dmp.set_frequency(-1.0).is_err());
    assert!(dmp.set_phase(f64::INFINITY).is_err());
    assert!(dmp.set_state(&[0.0, 0.0], &[0.0]).is_err());
    let mut ilwr = Ilwr::for_dmp(&dmp, IlwrConfig::default()).unwrap();
    assert!(ilwr.update_with_error(&mut dmp, 2, 1.0).is_err());
    assert!(ilwr.update_with_error(&mut dmp, 0, f64::NAN).is_err());
    assert!(
        ilwr.update_imitation(&mut dmp, &[0.0], &[0.0], &[0.0])
            .is_err()
    );
    for lambda in [0.0, -0.5, 1.01, f64::NAN] {
        assert!(
            Ilwr::new(
                1,
                1,
                IlwrConfig {
                    forgetting_factor: lambda,
                    ..IlwrConfig::default()
                }
            )
            .is_err()
        );
    }
    assert!(
        Ilwr::new(
            1,
            1,
            IlwrConfig {
                p_floor: 10.0,
                p_ceiling: 1.0,
                ..IlwrConfig::default()
            }
        )
        .is_err()
    );
    let mut small = PeriodicDmp::new(DmpConfig::new(2, 4), 1.0).unwrap();
    assert!(ilwr.update_with_error(&mut small, 0, 1.0).is_err());
}

/// Regression: `set_phase(-1.8e-140)` gave exactly 2π (rem_euclid rounds a
/// tiny negative up to the modulus), outside the documented [0, 2π).
#[test]
fn set_phase_of_a_tiny_negative_stays_below_two_pi() {
    let mut dmp = PeriodicDmp::new(DmpConfig::new(1, 5), 1.0).unwrap();
    for p in [-1.8e-140, -f64::MIN_POSITIVE, -1e-17, -0.0, TAU, 2.0 * TAU] {
        dmp.set_phase(p).unwrap();
        assert!((0.0..TAU).contains(&dmp.phase()), "{p} -> {}", dmp.phase());
    }
}
