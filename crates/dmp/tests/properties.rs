//! Property tests (seeded): random valid parameters give finite outputs;
//! random invalid ones are rejected, never panic.

use perimo_dmp::*;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

fn runner(cases: u32) -> TestRunner {
    TestRunner::new_with_rng(
        Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        },
        TestRng::from_seed(RngAlgorithm::ChaCha, &[7; 32]),
    )
}

#[test]
fn valid_parameters_give_finite_outputs() {
    let strategy = (
        1usize..6,
        1usize..60,
        0.5f64..200.0,
        0.5f64..40.0,
        0.3f64..12.0,
        0.95f64..=1.0,
        proptest::collection::vec(-100.0f64..100.0, 6),
        0.0005f64..0.02,
    );
    runner(64)
        .run(
            &strategy,
            |(dof, n, width, beta_z, omega, lambda, signal, dt)| {
                let cfg = DmpConfig {
                    kernel_width: Some(width),
                    alpha_z: 4.0 * beta_z,
                    beta_z,
                    ..DmpConfig::new(dof, n)
                };
                let mut dmp = PeriodicDmp::new(cfg, omega).unwrap();
                let mut ilwr = Ilwr::for_dmp(
                    &dmp,
                    IlwrConfig {
                        forgetting_factor: lambda,
                        ..IlwrConfig::default()
                    },
                )
                .unwrap();
                let y = &signal[..dof];
                for k in 0..300 {
                    ilwr.update_imitation(&mut dmp, y, y, y).unwrap();
                    ilwr.update_with_error(&mut dmp, k % dof, signal[k % 6])
                        .unwrap();
                    // Stable step sizes for these gains: the test keeps Ω α_z dt moderate.
                    let h = dt.min(0.5 / (omega * 4.0 * beta_z));
                    dmp.step(h, &signal[..dof]).unwrap();
                }
                prop_assert!(dmp.y().iter().all(|v| v.is_finite()));
                prop_assert!(dmp.weights().iter().all(|v| v.is_finite()));
                prop_assert!(ilwr.p().iter().all(|p| p.is_finite() && *p > 0.0));
                Ok(())
            },
        )
        .unwrap();
}

#[test]
fn oscillator_outputs_stay_finite_for_any_finite_input() {
    let strategy = (
        0.0f64..50.0,
        0.0f64..20.0,
        1usize..16, // order 0 is refused: no harmonic to lock to
        proptest::collection::vec(-1e6f64..1e6, 50),
        0.0001f64..0.05,
    );
    runner(64)
        .run(&strategy, |(k, eta, order, input, dt)| {
            let cfg = OscillatorConfig {
                coupling_strength: k,
                learning_rate: eta,
                order,
                ..OscillatorConfig::default()
            };
            let mut osc = AdaptiveOscillator::new(cfg.clone()).unwrap();
            for (i, &y) in input.iter().cycle().take(2000).enumerate() {
                osc.step(y * ((i as f64) * 0.1).sin(), dt).unwrap();
            }
            prop_assert!(
                osc.phase().is_finite() && (0.0..std::f64::consts::TAU).contains(&osc.phase())
            );
            prop_assert!(
                osc.frequency() >= cfg.min_frequency && osc.frequency() <= cfg.max_frequency
            );
            Ok(())
        })
        .unwrap();
}

#[test]
fn invalid_parameters_are_rejected_without_panic() {
    let any = prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-1.0),
        -1e9f64..1e9,
    ];
    let strategy = (
        0usize..3000,
        0usize..5000,
        any.clone(),
        any.clone(),
        any.clone(),
        any,
    );
    runner(256)
        .run(&strategy, |(dof, n, width, alpha, omega, lambda)| {
            let cfg = DmpConfig {
                kernel_width: Some(width),
                alpha_z: alpha,
                ..DmpConfig::new(dof, n)
            };
            let valid = (1..=1024).contains(&dof)
                && (1..=4096).contains(&n)
                && width.is_finite()
                && width > 0.0
                && alpha.is_finite()
                && alpha > 0.0
                && omega.is_finite()
                && omega > 0.0;
            match PeriodicDmp::new(cfg, omega) {
                Ok(_) => prop_assert!(valid),
                Err(e) => prop_assert!(!valid && !e.to_string().is_empty()),
            }
            let ok = Ilwr::new(
                1,
                1,
                IlwrConfig {
                    forgetting_factor: lambda,
                    ..IlwrConfig::default()
                },
            )
            .is_ok();
            prop_assert_eq!(ok, lambda > 0.0 && lambda <= 1.0);
            let osc = OscillatorConfig {
                coupling_strength: width,
                learning_rate: alpha,
                ..OscillatorConfig::default()
            };
            prop_assert_eq!(
                AdaptiveOscillator::new(osc).is_ok(),
                width.is_finite() && width >= 0.0 && alpha.is_finite() && alpha >= 0.0
            );
            Ok(())
        })
        .unwrap();
}

#[test]
fn random_text_never_panics_the_skill_and_csv_parsers() {
    let strategy = proptest::collection::vec(any::<u8>(), 0..400);
    runner(512)
        .run(&strategy, |bytes| {
            let text = String::from_utf8_lossy(&bytes);
            let _ = Skill::from_json(&text, std::path::Path::new("fuzz.json"));
            let _ = Demonstration::parse_csv(&text, std::path::Path::new("fuzz.csv"));
            Ok(())
        })
        .unwrap();
}
