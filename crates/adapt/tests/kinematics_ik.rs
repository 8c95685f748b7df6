//! Inverse kinematics: round trips, limits, position-only, failure reports.

use crate::kinematics_support::{lwr, mixed, random_q, rng, rotation_log};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use perimo_adapt::{AdaptError, Chain, IkOptions};
use rand::Rng;

/// The accuracy the controller asks for: 1 µm, 10 µrad.
fn tight() -> IkOptions {
    IkOptions {
        position_tolerance: 1e-6,
        orientation_tolerance: 1e-5,
        ..IkOptions::default()
    }
}

/// Random q within 90 % of the limits -> FK -> IK from q perturbed by up to
/// ±`perturbation` rad per joint (clamped into the limits). Checks the pose
/// of the returned q independently by FK, and the limits.
fn round_trip(
    chain: &Chain,
    seed: u64,
    cases: usize,
    perturbation: f64,
    options: &IkOptions,
) -> usize {
    let mut rng = rng(seed);
    let mut ws = chain.workspace();
    let mut q_out = vec![0.0; chain.dof()];
    let mut total_iterations = 0;
    for case in 0..cases {
        let q_true = random_q(chain, &mut rng, 0.9);
        let target = chain.forward_kinematics(&q_true, &mut ws).unwrap();
        let mut q_init: Vec<f64> = q_true
            .iter()
            .map(|q| q + rng.random_range(-perturbation..=perturbation))
            .collect();
        chain.clamp_to_limits(&mut q_init).unwrap();
        let report = chain
            .inverse_kinematics(&target, &q_init, options, &mut ws, &mut q_out)
            .unwrap_or_else(|e| panic!("case {case}: {e}; q_true {q_true:?}, q_init {q_init:?}"));
        let reached = chain.forward_kinematics(&q_out, &mut ws).unwrap();
        let pos = (reached.translation.vector - target.translation.vector).norm();
        let ori = rotation_log(&target, &reached).norm();
        assert!(pos <= 1e-6, "case {case}: position error {pos:e} m");
        assert!((pos - report.position_error).abs() < 1e-12);
        if !options.position_only {
            assert!(ori <= 1e-5, "case {case}: orientation error {ori:e} rad");
            assert!((ori - report.orientation_error).abs() < 1e-12);
        }
        assert!(
            chain.within_limits(&q_out),
            "case {case}: {q_out:?} outside the limits"
        );
        assert!(report.iterations <= options.max_iterations);
        total_iterations += report.iterations;
    }
    total_iterations
}

#[test]
fn lwr_ik_round_trip_reaches_the_pose_within_limits() {
    let iterations = round_trip(&lwr(), 21, 100, 0.3, &tight());
    // Near the solution the error-scaled damping vanishes and the step is
    // Gauss–Newton: a handful of iterations per case, far below the budget.
    assert!(
        iterations < 100 * 15,
        "{iterations} iterations for 100 cases"
    );
}

#[test]
fn lwr_ik_round_trip_from_far_starts() {
    // ±1 rad per joint: the damping and step limit keep it from diverging.
    round_trip(
        &lwr(),
        22,
        50,
        1.0,
        &IkOptions {
            max_iterations: 300,
            ..tight()
        },
    );
}

#[test]
fn mixed_chain_ik_position_only() {
    // 4 DOF cannot reach arbitrary 6-D poses but can reach positions.
    let options = IkOptions {
        position_only: true,
        ..tight()
    };
    round_trip(&mixed(), 23, 50, 0.3, &options);
}

#[test]
fn ik_with_zero_base_damping_and_other_weights() {
    round_trip(
        &lwr(),
        24,
        30,
        0.3,
        &IkOptions {
            damping: 0.0,
            orientation_weight: 0.2,
            ..tight()
        },
    );
}

#[test]
fn ik_from_the_solution_takes_no_iterations() {
    let chain = lwr();
    let mut ws = chain.workspace();
    let q = [0.1, 0.5, -0.2, -1.0, 0.3, 0.6, 0.0];
    let target = chain.forward_kinematics(&q, &mut ws).unwrap();
    let mut q_out = [9.0; 7];
    let report = chain
        .inverse_kinematics(&target, &q, &tight(), &mut ws, &mut q_out)
        .unwrap();
    assert_eq!(report.iterations, 0);
    assert_eq!(q_out, q);
}

/// One revolute joint about z with limits ±0.5 rad and a 1 m link.
fn limited_arm() -> Chain {
    Chain::from_urdf_str(
        r#"<robot name="one"><link name="b"/><link name="l"/><link name="t"/>
        <joint name="j" type="revolute"><parent link="b"/><child link="l"/><axis xyz="0 0 1"/>
        <limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>
        <joint name="tool" type="fixed"><origin xyz="1 0 0"/><parent link="l"/><child link="t"/></joint></robot>"#,
        "b",
        "t",
    )
    .unwrap()
}

#[test]
fn target_beyond_a_joint_limit_stops_at_the_limit_and_reports() {
    let chain = limited_arm();
    let mut ws = chain.workspace();
    // Pose at 1.0 rad: reachable only beyond the 0.5 rad limit.
    let target = Isometry3::from_parts(
        Translation3::new(1.0_f64.cos(), 1.0_f64.sin(), 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.0),
    );
    let mut q_out = [0.0];
    let err = chain
        .inverse_kinematics(&target, &[0.0], &tight(), &mut ws, &mut q_out)
        .unwrap_err();
    let AdaptError::IkNotConverged {
        position_error_m,
        orientation_error_rad,
        iterations,
    } = err
    else {
        panic!("expected IkNotConverged, got {err:?}");
    };
    // One 0.5 rad step lands on the limit; then the joint is frozen and the
    // search stops as stalled instead of spinning through its budget.
    assert_eq!(iterations, 1);
    // Best is the limit itself: chord 2 sin(0.25) m, angle 0.5 rad.
    assert_eq!(q_out, [0.5]);
    assert!(
        (position_error_m - 2.0 * 0.25_f64.sin()).abs() < 1e-9,
        "{position_error_m}"
    );
    assert!((orientation_error_rad - 0.5).abs() < 1e-9);
}

#[test]
fn start_outside_the_limits_is_clamped() {
    let chain = limited_arm();
    let mut ws = chain.workspace();
    let target = chain.forward_kinematics(&[0.2], &mut ws).unwrap();
    let mut q_out = [0.0];
    chain
        .inverse_kinematics(&target, &[3.0], &tight(), &mut ws, &mut q_out)
        .unwrap();
    assert!((q_out[0] - 0.2).abs() < 1e-6);
}

#[test]
fn unreachable_target_returns_best_effort_within_limits() {
    let chain = lwr();
    let mut ws = chain.workspace();
    // 3 m away at shoulder height: the arm reaches 1.293 - 0.31 = 0.983 m
    // from the shoulder, so the best position error is 3 - 0.983 m, reached
    // stretched towards the target.
    let target = Isometry3::translation(3.0, 0.0, 0.31);
    let q_init = [0.1, 0.5, 0.0, -0.5, 0.0, 0.5, 0.0];
    let best_possible = 3.0 - 0.983;
    for position_only in [true, false] {
        let options = IkOptions {
            position_only,
            ..tight()
        };
        let mut q_out = [0.0; 7];
        let err = chain
            .inverse_kinematics(&target, &q_init, &options, &mut ws, &mut q_out)
            .unwrap_err();
        let AdaptError::IkNotConverged {
            position_error_m,
            orientation_error_rad,
            ..
        } = err
        else {
            panic!("expected IkNotConverged, got {err:?}");
        };
        assert!(chain.within_limits(&q_out));
        let reached = chain.forward_kinematics(&q_out, &mut ws).unwrap();
        let actual = (reached.translation.vector - target.translation.vector).norm();
        assert!(
            (actual - position_error_m).abs() < 1e-12,
            "report {position_error_m} vs actual {actual}"
        );
        assert!((rotation_log(&target, &reached).norm() - orientation_error_rad).abs() < 1e-12);
        if position_only {
            assert!(
                position_error_m < best_possible + 1e-3,
                "{position_error_m}"
            );
        } else {
            // The pose cost |e_p|² + |e_o|² trades position for keeping the
            // tool upright: worse in position, never worse in total cost than
            // the stretched arm (orientation error π/2 there).
            let stretched_cost = best_possible.powi(2) + std::f64::consts::FRAC_PI_2.powi(2);
            let cost = position_error_m.powi(2) + orientation_error_rad.powi(2);
            assert!(cost < stretched_cost, "{cost} vs {stretched_cost}");
        }
    }
}

#[test]
fn options_validate_rejects_each_bad_field() {
    assert!(IkOptions::default().validate().is_ok());
    let bad = [
        (
            "max_iterations",
            IkOptions {
                max_iterations: 0,
                ..IkOptions::default()
            },
        ),
        (
            "position_tolerance",
            IkOptions {
                position_tolerance: 0.0,
                ..IkOptions::default()
            },
        ),
        (
            "orientation_tolerance",
            IkOptions {
                orientation_tolerance: f64::NAN,
                ..IkOptions::default()
            },
        ),
        (
            "orientation_weight",
            IkOptions {
                orientation_weight: -1.0,
                ..IkOptions::default()
            },
        ),
        (
            "damping",
            IkOptions {
                damping: -0.1,
                ..IkOptions::default()
            },
        ),
        (
            "damping",
            IkOptions {
                damping: f64::INFINITY,
                ..IkOptions::default()
            },
        ),
    ];
    let chain = lwr();
    let mut ws = chain.workspace();
    let mut q_out = [0.0; 7];
    for (field, options) in bad {
        match options.validate() {
            Err(AdaptError::InvalidParameter { name, .. }) => assert_eq!(name, field),
            other => panic!("{field}: expected InvalidParameter, got {other:?}"),
        }
        let err = chain
            .inverse_kinematics(
                &Isometry3::identity(),
                &[0.0; 7],
                &options,
                &mut ws,
                &mut q_out,
            )
            .unwrap_err();
        assert!(matches!(err, AdaptError::InvalidParameter { name, .. } if name == field));
    }
}

#[test]
fn ik_rejects_bad_sizes_and_non_finite_targets() {
    let chain = lwr();
    let mut ws = chain.workspace();
    let options = IkOptions::default();
    let target = Isometry3::identity();
    let mut q_out = [0.0; 7];
    let err = chain
        .inverse_kinematics(&target, &[0.0; 6], &options, &mut ws, &mut q_out)
        .unwrap_err();
    assert!(matches!(
        err,
        AdaptError::SizeMismatch {
            what: "q_init",
            expected: 7,
            got: 6
        }
    ));
    let err = chain
        .inverse_kinematics(&target, &[0.0; 7], &options, &mut ws, &mut [0.0; 8])
        .unwrap_err();
    assert!(matches!(
        err,
        AdaptError::SizeMismatch {
            what: "q_out",
            expected: 7,
            got: 8
        }
    ));
    let mut q = [0.0; 7];
    q[3] = f64::NAN;
    let err = chain
        .inverse_kinematics(&target, &q, &options, &mut ws, &mut q_out)
        .unwrap_err();
    assert!(matches!(err, AdaptError::NonFinite { what: "q_init" }));
    let nan_target = Isometry3::translation(f64::NAN, 0.0, 0.0);
    let err = chain
        .inverse_kinematics(&nan_target, &[0.0; 7], &options, &mut ws, &mut q_out)
        .unwrap_err();
    assert!(matches!(err, AdaptError::NonFinite { what: "target" }));
}
