//! The simulated demonstrator and coaches.
#![allow(clippy::needless_range_loop)] // index loops over several parallel arrays

use perimo_adapt::{GestureKind, Hand};
use perimo_sim::{
    Demonstrator, GestureCoach, GestureSegment, MarkerHand, PushCoach, PushPulse, WipingPattern,
};

#[test]
fn demonstrator_frequency_drift_and_noise() {
    let d = Demonstrator::new(WipingPattern::LeftRight, [0.55, 0.0, 0.15], [0.0, 0.1], 1.0)
        .expect("valid")
        .with_imperfections(0.05, 20.0, 0.002, 100.0, 42)
        .expect("valid");
    // f(t) = f0 (1 + δ sin(2π t / T)): max at T/4.
    assert!((d.true_frequency_hz(5.0) - 1.05).abs() < 1e-12);
    assert!((d.true_frequency_hz(15.0) - 0.95).abs() < 1e-12);
    // Phase is the integral of 2π f (finite-difference check).
    let h = 1e-5;
    for t in [0.3, 4.0, 11.7] {
        let dphi = (d.true_phase(t + h) - d.true_phase(t - h)) / (2.0 * h);
        assert!((dphi - std::f64::consts::TAU * d.true_frequency_hz(t)).abs() < 1e-6);
    }
    let mut d2 = d.clone();
    let rec = d2.record(10.0);
    assert_eq!(rec.times.len(), 1000);
    assert!((rec.times[1] - 0.01).abs() < 1e-12);
    // Noise: residual std ≈ 2 mm per axis.
    let mut sum2 = 0.0;
    for (t, p) in rec.times.iter().zip(&rec.positions) {
        let truth = d.true_position(*t);
        sum2 += (0..3).map(|a| (p[a] - truth[a]).powi(2)).sum::<f64>();
    }
    let std = (sum2 / (3.0 * rec.times.len() as f64)).sqrt();
    assert!((std - 0.002).abs() < 0.0002, "noise std {std}");
    // Left–right stays on the line x = cx within the noise.
    assert!(rec.positions.iter().all(|p| (p[0] - 0.55).abs() < 0.01));
}

#[test]
fn patterns_have_their_shape() {
    let c = [0.5, 0.1, 0.2];
    for pattern in [
        WipingPattern::LeftRight,
        WipingPattern::Circle,
        WipingPattern::FigureEight,
    ] {
        let d = Demonstrator::new(pattern, c, [0.05, 0.1], 0.8)
            .expect("valid")
            .with_imperfections(0.0, 10.0, 0.0, 120.0, 0)
            .expect("valid");
        let period = 1.0 / 0.8;
        for k in 0..10 {
            let t = k as f64 * 0.11;
            let (a, b) = (d.true_position(t), d.true_position(t + period));
            for i in 0..3 {
                assert!((a[i] - b[i]).abs() < 1e-12, "{pattern:?} not periodic");
            }
        }
        let p = d.true_position(period / 4.0);
        match pattern {
            WipingPattern::LeftRight => assert!((p[1] - 0.2).abs() < 1e-12),
            WipingPattern::Circle => {
                assert!((p[0] - 0.5).abs() < 1e-12 && (p[1] - 0.2).abs() < 1e-12)
            }
            WipingPattern::FigureEight => {
                assert!((p[0] - 0.5).abs() < 1e-12 && (p[1] - 0.2).abs() < 1e-12)
            }
        }
    }
    assert!(Demonstrator::new(WipingPattern::Circle, c, [0.1, 0.1], f64::NAN).is_err());
    assert!(Demonstrator::new(WipingPattern::Circle, c, [-0.1, 0.1], 1.0).is_err());
}

#[test]
fn push_coach_pulses_in_their_phase_window() {
    let coach = PushCoach::new(
        vec![PushPulse {
            direction: [2.0, 0.0, 0.0],
            magnitude_n: 10.0,
            phase_start: 0.2,
            phase_end: 0.3,
        }],
        2,
        4,
    )
    .expect("valid");
    let tau = std::f64::consts::TAU;
    // Period 2, middle of the window: full magnitude along +x (normalised).
    let f = coach.force_at(0.0, tau * 2.25);
    assert!((f[0] - 10.0).abs() < 1e-9 && f[1] == 0.0 && f[2] == 0.0);
    // Outside the window, before the first and after the last period: zero.
    assert_eq!(coach.force_at(0.0, tau * 2.5), [0.0; 3]);
    assert_eq!(coach.force_at(0.0, tau * 1.25), [0.0; 3]);
    assert_eq!(coach.force_at(0.0, tau * 4.25), [0.0; 3]);
    // Half-sine: at a quarter of the window, magnitude · sin(π/4).
    let f = coach.force_at(0.0, tau * 3.225);
    assert!((f[0] - 10.0 * (std::f64::consts::PI / 4.0).sin()).abs() < 1e-9);
    // A window wrapping past the period end.
    let wrap = PushCoach::new(
        vec![PushPulse {
            direction: [0.0, 1.0, 0.0],
            magnitude_n: 4.0,
            phase_start: 0.9,
            phase_end: 0.1,
        }],
        0,
        10,
    )
    .expect("valid");
    assert!((wrap.force_at(0.0, tau * 3.0)[1] - 4.0).abs() < 1e-9);
    assert!(
        PushCoach::new(
            vec![PushPulse {
                direction: [0.0; 3],
                magnitude_n: 1.0,
                phase_start: 0.0,
                phase_end: 0.5
            }],
            0,
            1
        )
        .is_err()
    );
}

#[test]
fn gesture_coach_script() {
    let seg = GestureSegment {
        start_s: 5.0,
        end_s: 10.0,
        hand: Hand::Left,
        gesture: GestureKind::TwoFingerPull,
        wrist: [0.8, -0.1, 0.0],
        elbow: [1.0, -0.15, -0.1],
        target: None,
    };
    let point = GestureSegment {
        start_s: 12.0,
        end_s: 14.0,
        hand: Hand::Right,
        gesture: GestureKind::OneFingerPoint,
        wrist: [0.9, 0.2, 0.0],
        elbow: [1.1, 0.25, -0.1],
        target: Some([0.6, 0.05, 0.15]),
    };
    let coach = GestureCoach::new(vec![seg, point]).expect("valid");
    let f = coach.sample(1.0);
    assert_eq!(f.kind, GestureKind::None);
    assert_eq!(f.hand, None);
    let f = coach.sample(7.0);
    assert_eq!(f.hand, Some(Hand::Left));
    assert_eq!(f.kind, GestureKind::TwoFingerPull);
    assert_eq!(f.left_wrist, seg.wrist);
    assert_eq!(f.right_wrist, coach.rest_right.0);
    let f = coach.sample(13.0);
    assert_eq!(f.target, [0.6, 0.05, 0.15]);
    assert_eq!(coach.sample(10.0).kind, GestureKind::None); // end exclusive
    let mut bad = seg;
    bad.wrist[0] = f64::NAN;
    assert!(GestureCoach::new(vec![bad]).is_err());
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

/// With `move_s`, a hand reaches its pose from rest (showing its gesture on
/// the way), goes straight on to the next segment's pose when one follows,
/// and after the last one returns to rest showing no gesture.
#[test]
fn gesture_hands_approach_and_withdraw() {
    let pull = GestureSegment {
        start_s: 1.0,
        end_s: 4.0,
        hand: Hand::Left,
        gesture: GestureKind::TwoFingerPull,
        wrist: [0.8, -0.1, 0.0],
        elbow: [1.0, -0.15, -0.1],
        target: None,
    };
    let open = GestureSegment {
        start_s: 4.0,
        end_s: 6.0,
        gesture: GestureKind::OpenHand,
        wrist: [0.7, -0.1, 0.1],
        ..pull
    };
    let coach = GestureCoach::new(vec![pull, open])
        .unwrap()
        .with_moves(0.5)
        .unwrap();
    let rest = coach.rest_left.0;
    assert_eq!(coach.sample(0.9).hand, None);
    // On the way in: the gesture is shown, the wrist between rest and pose,
    // moving monotonically closer.
    let mut last = dist(rest, pull.wrist);
    for t in [1.0, 1.1, 1.25, 1.4, 1.5] {
        let f = coach.sample(t);
        assert_eq!(f.kind, GestureKind::TwoFingerPull);
        let d = dist(f.left_wrist, pull.wrist);
        assert!(d <= last + 1e-12, "t {t}: {d} after {last}");
        last = d;
    }
    assert!(dist(coach.sample(1.0).left_wrist, rest) < 1e-12);
    assert!(dist(coach.sample(1.25).left_wrist, rest) > 0.1);
    assert_eq!(coach.sample(2.0).left_wrist, pull.wrist);
    // From one pose to the next, not through rest.
    let mid = coach.sample(4.25).left_wrist;
    assert!(dist(mid, pull.wrist) < 0.15 && dist(mid, open.wrist) < 0.15);
    assert_eq!(coach.sample(4.25).kind, GestureKind::OpenHand);
    assert_eq!(coach.sample(5.0).left_wrist, open.wrist);
    // Going back: tracked, no gesture, reaching rest after move_s.
    let f = coach.sample(6.25);
    assert_eq!((f.hand, f.kind), (Some(Hand::Left), GestureKind::None));
    assert!(dist(f.left_wrist, rest) > 0.05 && dist(f.left_wrist, open.wrist) > 0.05);
    assert_eq!(coach.sample(6.5).hand, None);
    assert_eq!(coach.sample(6.5).left_wrist, rest);
    assert!(coach.clone().with_moves(-1.0).is_err());
    assert!(coach.with_moves(f64::NAN).is_err());
}

/// The marker hand: nothing before it sets off, on its way for `move_s`,
/// still at its pose, back to rest, then nothing.
#[test]
fn marker_hand_reaches_holds_and_withdraws() {
    let h = MarkerHand {
        rest: [1.0, 0.0, -0.3],
        pose: [0.55, 0.1, 0.05],
        offsets: [[0.0, 0.0, 0.0], [0.0, 0.0, -0.03]],
        start_s: 0.0,
        end_s: 3.5,
        move_s: 0.5,
    };
    h.validate().unwrap();
    assert!(h.markers_at(-0.1).is_none());
    assert_eq!(h.markers_at(0.0).unwrap()[0], h.rest);
    let half = h.markers_at(0.25).unwrap()[0];
    assert!((dist(half, h.rest) - dist(half, h.pose)).abs() < 1e-9);
    for t in [0.5, 2.0, 3.49] {
        let m = h.markers_at(t).unwrap();
        assert_eq!(m[0], h.pose);
        assert!((m[1][2] - (h.pose[2] - 0.03)).abs() < 1e-12);
    }
    let back = h.markers_at(3.75).unwrap()[0];
    assert!((dist(back, h.rest) - dist(back, h.pose)).abs() < 1e-9);
    assert!(h.markers_at(4.0).is_none());
    let bad = MarkerHand { end_s: -1.0, ..h };
    assert!(bad.validate().is_err());
    let bad = MarkerHand {
        pose: [f64::NAN, 0.0, 0.0],
        ..h
    };
    assert!(bad.validate().is_err());
}
