//! Each adaptation law on its own: signs, clamps, approach speed, the
//! feed-forward after learning, a reference force that varies (Fig. 7),
//! and rejected parameters.

use perimo_adapt::{AdaptError, AdaptationConfig, ForceAdaptation, ForceSample, Method};
use perimo_dmp::{DmpConfig, Ilwr, IlwrConfig, PeriodicDmp};
use std::f64::consts::TAU;

fn setup(method: Method) -> (PeriodicDmp, Ilwr, ForceAdaptation) {
    let mut dmp = PeriodicDmp::new(DmpConfig::new(3, 30), TAU * 0.5).unwrap();
    dmp.set_goal_immediate(&[0.5, 0.0, 0.1]).unwrap();
    dmp.set_state(&[0.5, 0.0, 0.1], &[0.0; 3]).unwrap();
    let mut ilwr = Ilwr::for_dmp(
        &dmp,
        IlwrConfig {
            forgetting_factor: 0.999,
            ..IlwrConfig::default()
        },
    )
    .unwrap();
    for _ in 0..3000 {
        dmp.step(0.002, &[]).unwrap();
        ilwr.update_imitation(&mut dmp, &[0.5, 0.0, 0.1], &[0.0; 3], &[0.0; 3])
            .unwrap();
    }
    let law = ForceAdaptation::new(AdaptationConfig::new(3, method), 3).unwrap();
    (dmp, ilwr, law)
}

/// A flat elastic table at height `h` (k = 2000 N/m) under the tool, 1-DOF in z.
fn table(z: f64, h: f64) -> f64 {
    if z < h { 2000.0 * (h - z) } else { 0.0 }
}

#[test]
fn no_contact_moves_the_reference_down_at_the_approach_speed() {
    let (mut dmp, mut ilwr, mut law) = setup(Method::ChangeReference);
    let z0 = dmp.y()[2];
    let f = ForceSample {
        measured: &[0.0; 3],
        desired: &[0.0, 0.0, 6.0],
    };
    let steps = 500;
    for _ in 0..steps {
        law.update(&mut dmp, &mut ilwr, &f, &[], 0.002).unwrap();
    }
    let moved = z0 - law.command()[2];
    // 1 s at the approach speed, plus ChangeRef's proportional step k_p F_0.
    let expected = law.config().approach_speed * steps as f64 * 0.002 + 2e-4 * 6.0;
    assert!(
        (moved - expected).abs() < 1e-6,
        "moved {moved}, expected {expected}"
    );
    // Nothing was learned in free space: the DMP itself has not moved.
    assert!((dmp.y()[2] - z0).abs() < 1e-9);
    // x and y are not selected: their command is the DMP's.
    assert_eq!(law.command()[0], dmp.y()[0]);
    // Direct and Derived seek at the same speed.
    for m in [Method::Direct, Method::Derived] {
        let (mut dmp, mut ilwr, mut law) = setup(m);
        for _ in 0..steps {
            law.update(&mut dmp, &mut ilwr, &f, &[], 0.002).unwrap();
        }
        let moved = z0 - law.command()[2];
        let expected = law.config().approach_speed * steps as f64 * 0.002;
        assert!(
            (moved - expected).abs() < 1e-6,
            "{m}: moved {moved}, expected {expected}"
        );
    }
}

#[test]
fn every_law_finds_and_holds_the_contact_force_and_the_feedforward_then_suffices() {
    for method in Method::ALL {
        let (mut dmp, mut ilwr, mut law) = setup(method);
        let h = 0.095; // table 5 mm below the DMP's height
        let mut z = dmp.y()[2];
        let mut last_period_err = 0.0;
        let steps = 1000; // one period at 0.5 Hz and 500 Hz
        for p in 0..25 {
            let mut sq = 0.0;
            for _ in 0..steps {
                let f = table(z, h);
                law.update(
                    &mut dmp,
                    &mut ilwr,
                    &ForceSample {
                        measured: &[0.0, 0.0, f],
                        desired: &[0.0, 0.0, 6.0],
                    },
                    &[],
                    0.002,
                )
                .unwrap();
                z = law.command()[2];
                sq += (6.0 - table(z, h)).powi(2);
            }
            if p == 24 {
                last_period_err = (sq / steps as f64).sqrt();
            }
        }
        assert!(
            last_period_err < 0.3,
            "{method}: RMS force error {last_period_err} N after 25 periods"
        );
        // Feed-forward alone (feedback and learning off) keeps the contact (§6).
        law.set_enabled(false, false);
        let mut sq = 0.0;
        for _ in 0..steps {
            let f = table(z, h);
            law.update(
                &mut dmp,
                &mut ilwr,
                &ForceSample {
                    measured: &[0.0, 0.0, f],
                    desired: &[0.0, 0.0, 6.0],
                },
                &[],
                0.002,
            )
            .unwrap();
            z = law.command()[2];
            assert_eq!(z, dmp.y()[2]);
            sq += (6.0 - table(z, h)).powi(2);
        }
        let ff = (sq / steps as f64).sqrt();
        assert!(
            ff < 0.5,
            "{method}: feed-forward alone RMS force error {ff} N"
        );
    }
}

#[test]
fn force_error_is_clamped() {
    for method in Method::ALL {
        let (mut dmp, mut ilwr, mut law) = setup(method);
        let f = ForceSample {
            measured: &[0.0, 0.0, 500.0],
            desired: &[0.0, 0.0, 6.0],
        };
        let st = law.update(&mut dmp, &mut ilwr, &f, &[], 0.002).unwrap();
        assert!(st.clamped);
        assert_eq!(st.force_error, law.config().max_force_error);
    }
}

#[test]
fn direct_tracks_a_sinusoidal_reference_force() {
    // Fig. 7: the robot starts in contact; the reference force is 6 + 2 sin φ N.
    let (mut dmp, mut ilwr, mut law) = setup(Method::Direct);
    let h = 0.1 + 6.0 / 2000.0; // in contact at 6 N at the start
    let mut z = dmp.y()[2];
    let steps = 1000;
    let mut first = 0.0;
    let mut last = 0.0;
    for p in 0..30 {
        let mut sq = 0.0;
        for _ in 0..steps {
            let f0 = 6.0 + 2.0 * dmp.phase().sin();
            let f = table(z, h);
            law.update(
                &mut dmp,
                &mut ilwr,
                &ForceSample {
                    measured: &[0.0, 0.0, f],
                    desired: &[0.0, 0.0, f0],
                },
                &[],
                0.002,
            )
            .unwrap();
            z = law.command()[2];
            sq += (6.0 + 2.0 * dmp.phase().sin() - table(z, h)).powi(2);
        }
        let rms = (sq / steps as f64).sqrt();
        if p == 0 {
            first = rms;
        }
        last = rms;
    }
    assert!(first > 1.0, "first period {first}");
    assert!(
        last < 0.3,
        "after 30 periods the sinusoidal force is tracked within {last} N RMS"
    );
}

#[test]
fn direct_feedback_term_reacts_at_once() {
    let mut cfg = AdaptationConfig::new(3, Method::Direct);
    cfg.k_fb = 5.0;
    let (mut dmp, mut ilwr, _) = setup(Method::Direct);
    let mut with_fb = ForceAdaptation::new(cfg, 3).unwrap();
    let (mut dmp2, mut ilwr2, mut without) = setup(Method::Direct);
    with_fb.set_enabled(true, false);
    without.set_enabled(true, false);
    // In contact (3 N) but below the desired 6 N.
    let f = ForceSample {
        measured: &[0.0, 0.0, 3.0],
        desired: &[0.0, 0.0, 6.0],
    };
    for _ in 0..50 {
        with_fb.update(&mut dmp, &mut ilwr, &f, &[], 0.002).unwrap();
        without
            .update(&mut dmp2, &mut ilwr2, &f, &[], 0.002)
            .unwrap();
    }
    // d(F) pushes the DMP down within 0.1 s; without it and without learning nothing moves.
    assert!(with_fb.command()[2] < without.command()[2] - 1e-4);
    assert!((without.command()[2] - 0.1).abs() < 1e-9);
}

#[test]
fn bad_parameters_and_inputs_are_rejected() {
    let bad = |f: fn(&mut AdaptationConfig)| {
        let mut c = AdaptationConfig::new(3, Method::Direct);
        f(&mut c);
        ForceAdaptation::new(c, 3).unwrap_err()
    };
    assert!(matches!(
        bad(|c| c.selection = vec![true]),
        AdaptError::SizeMismatch {
            what: "selection",
            ..
        }
    ));
    assert!(matches!(
        bad(|c| c.k_i[0] = -1.0),
        AdaptError::InvalidParameter { name: "k_i", .. }
    ));
    assert!(matches!(
        bad(|c| c.k_l = f64::NAN),
        AdaptError::InvalidParameter { name: "k_l", .. }
    ));
    assert!(matches!(
        bad(|c| c.max_force_error = 0.0),
        AdaptError::InvalidParameter {
            name: "max_force_error",
            ..
        }
    ));
    assert!(matches!(
        bad(|c| c.approach_speed = f64::INFINITY),
        AdaptError::InvalidParameter { .. }
    ));
    assert!(matches!(
        bad(|c| c.derivative_cutoff_hz = -5.0),
        AdaptError::InvalidParameter { .. }
    ));
    let (mut dmp, mut ilwr, mut law) = setup(Method::Derived);
    let y = dmp.y().to_vec();
    let nan = ForceSample {
        measured: &[0.0, 0.0, f64::NAN],
        desired: &[0.0, 0.0, 6.0],
    };
    assert!(matches!(
        law.update(&mut dmp, &mut ilwr, &nan, &[], 0.002),
        Err(AdaptError::NonFinite { .. })
    ));
    let short = ForceSample {
        measured: &[0.0],
        desired: &[0.0, 0.0, 6.0],
    };
    assert!(matches!(
        law.update(&mut dmp, &mut ilwr, &short, &[], 0.002),
        Err(AdaptError::SizeMismatch { .. })
    ));
    let ok = ForceSample {
        measured: &[0.0; 3],
        desired: &[0.0, 0.0, 6.0],
    };
    assert!(law.update(&mut dmp, &mut ilwr, &ok, &[1.0], 0.002).is_err());
    assert!(law.update(&mut dmp, &mut ilwr, &ok, &[], 0.0).is_err());
    assert_eq!(dmp.y(), &y[..], "rejected input changed the DMP");
    assert!("sideways".parse::<Method>().is_err());
    assert_eq!("derived".parse::<Method>().unwrap(), Method::Derived);
}
