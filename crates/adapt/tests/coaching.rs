//! Coaching (§4, §5.3, §5.4): a push changes the part of the period where it
//! happened and the change stays; gestures pull, push, move the goal and slow
//! the motion; joint-space coaching through J† (37).

use perimo_adapt::*;
use perimo_dmp::{DmpConfig, Ilwr, IlwrConfig, PeriodicDmp};
use std::f64::consts::{PI, TAU};

const F: f64 = 0.5; // Hz
const DT: f64 = 0.002;
const STEPS: usize = 1000; // one period

/// A 3-DOF DMP that has learned a left–right wipe x = 0.5 + 0.1 sin φ.
fn wiping_dmp() -> (PeriodicDmp, Ilwr) {
    let omega = TAU * F;
    let mut dmp = PeriodicDmp::new(DmpConfig::new(3, 40), omega).unwrap();
    let mut ilwr = Ilwr::for_dmp(
        &dmp,
        IlwrConfig {
            forgetting_factor: 0.999,
            ..IlwrConfig::default()
        },
    )
    .unwrap();
    dmp.set_goal_immediate(&[0.5, 0.0, 0.1]).unwrap();
    for _ in 0..5 * STEPS {
        let phi = dmp.phase();
        let y = [0.5 + 0.1 * phi.sin(), 0.0, 0.1];
        let yd = [0.1 * omega * phi.cos(), 0.0, 0.0];
        let ydd = [-0.1 * omega * omega * phi.sin(), 0.0, 0.0];
        ilwr.update_imitation(&mut dmp, &y, &yd, &ydd).unwrap();
        dmp.step(DT, &[]).unwrap();
    }
    (dmp, ilwr)
}

fn cycle(dmp: &PeriodicDmp) -> Vec<f64> {
    let mut c = vec![0.0; 200 * 3];
    dmp.limit_cycle(4, &mut c).unwrap();
    c.chunks(3).map(|r| r[0]).collect()
}

#[test]
fn a_push_changes_only_that_part_of_the_period_and_the_change_persists() {
    let (mut dmp, mut ilwr) = wiping_dmp();
    let before = cycle(&dmp);
    let coach = ForceCoaching::new(3);
    let mut e = [0.0; 3];
    // Push with 15 N along +x while the phase is in [0.25, 0.35] of the period, for 8 periods (Fig. 9).
    for _ in 0..8 * STEPS {
        let frac = dmp.phase() / TAU;
        let push = if (0.25..0.35).contains(&frac) {
            15.0
        } else {
            0.0
        };
        coach.error(&[push, 2.0, 6.0], &mut e).unwrap(); // 2 N of friction in y, contact in z
        dmp.step(DT, &[]).unwrap();
        apply_coaching(&mut dmp, &mut ilwr, &e).unwrap();
    }
    // The coach has left: the DMP runs on; the change stays.
    for _ in 0..3 * STEPS {
        dmp.step(DT, &[]).unwrap();
    }
    let after = cycle(&dmp);
    let inside: f64 = (50..70)
        .map(|k| after[k] - before[k])
        .fold(f64::MIN, f64::max);
    let outside: f64 = (0..200)
        .filter(|k| !(40..85).contains(k))
        .map(|k| (after[k] - before[k]).abs())
        .fold(0.0, f64::max);
    println!("change inside the pushed part {inside:.4} m, outside {outside:.5} m");
    assert!(inside > 0.01, "the pushed part moved only {inside} m");
    assert!(
        outside < 0.1 * inside,
        "outside the pushed part the motion changed by {outside} m"
    );
    // Friction below the dead band did not coach y; z, the contact direction, is never coached.
    let w_y = dmp.weights_of(1);
    assert!(w_y.iter().all(|w| w.abs() < 1e-6));
}

#[test]
fn position_error_coaching_follows_the_compliant_displacement() {
    let (mut dmp, mut ilwr) = wiping_dmp();
    let before = cycle(&dmp);
    let coach = PositionErrorCoaching::new(3);
    let mut e = [0.0; 3];
    for _ in 0..6 * STEPS {
        let frac = dmp.phase() / TAU;
        // The compliant robot is held 3 cm towards −x in the first quarter.
        let dx = if frac < 0.25 { -0.03 } else { 0.0 };
        let desired = [dmp.y()[0], dmp.y()[1], dmp.y()[2]];
        let actual = [desired[0] + dx, desired[1], desired[2]];
        coach.error(&desired, &actual, &mut e).unwrap();
        dmp.step(DT, &[]).unwrap();
        apply_coaching(&mut dmp, &mut ilwr, &e).unwrap();
    }
    let after = cycle(&dmp);
    let moved = (10..40)
        .map(|k| after[k] - before[k])
        .fold(f64::MAX, f64::min);
    assert!(moved < -0.01, "the coached quarter moved by {moved} m");
    let far = (120..180)
        .map(|k| (after[k] - before[k]).abs())
        .fold(0.0, f64::max);
    assert!(far < 0.005, "far from the coached part: {far} m");
}

#[test]
fn marker_field_matches_eq_27() {
    let m = MarkerField {
        gain: 1.0,
        ..MarkerField::default()
    };
    let tool = [0.0, 0.0, 0.0];
    // Out of range.
    assert_eq!(
        m.error(&tool, &[[0.2, 0.0, 0.0], [0.3, 0.0, 0.0]]).unwrap(),
        0.0
    );
    // p = 0.05, marker 1 above marker 2: (0.001/0.0025 − 0.1)/40 = 0.0075.
    let e = m
        .error(&tool, &[[0.0, 0.05, 0.02], [0.0, 0.08, 0.0]])
        .unwrap();
    let p: f64 = (0.05f64 * 0.05 + 0.02 * 0.02).sqrt();
    assert!((e - (0.001 / (p * p) - 0.1) / 40.0).abs() < 1e-12);
    // Otherwise: the other branch, negative.
    let e2 = m
        .error(&tool, &[[0.0, 0.05, -0.02], [0.0, 0.08, 0.0]])
        .unwrap();
    assert!((e2 - (-0.001 / (p * p) - 0.1) / 40.0).abs() < 1e-12);
    // At the tool: large but finite.
    assert!(
        m.error(&tool, &[[0.0, 0.0, 0.0], [0.0, 0.0, -0.1]])
            .unwrap()
            .is_finite()
    );
    assert!(
        m.error(&[f64::NAN, 0.0, 0.0], &[[0.0; 3], [0.0; 3]])
            .is_err()
    );
    assert_eq!(m.error(&tool, &[[0.0; 3]]).unwrap(), 0.0);
}

fn frame(kind: GestureKind, left: bool) -> GestureFrame {
    // The coach stands at +y; the active hand's forearm points towards −y (at the robot).
    let far = [5.0, 5.0, 5.0];
    let (wrist, elbow) = ([0.5, 0.35, 0.1], [0.5, 0.6, 0.1]);
    GestureFrame {
        left_wrist: if left { wrist } else { far },
        left_elbow: if left { elbow } else { far },
        right_wrist: if left { far } else { wrist },
        right_elbow: if left { far } else { elbow },
        kind,
        target: [0.6, 0.1, 0.1],
        hand: None,
    }
}

/// `γ s(r) exp(−βϕ)` of (29), (31) with the paper's constants, before the
/// normalisation (a constant factor, `e^{10}` for `β = −10/π`).
fn printed_magnitude(r: f64, phi: f64) -> f64 {
    10.0 / (1.0 + (10.0 * (r - 0.15)).exp()) * (10.0 / PI * phi).exp()
}

#[test]
fn gesture_coupling_matches_eqs_29_to_36() {
    let cfg = GestureConfig::new(3);
    let x = [0.5, 0.0, 0.1];
    let norm_by = (10.0f64).exp(); // the angle term's largest value, e^{−βπ}
    // Right hand, a fist: push along the forearm, d_R = (0, −1, 0) (33),
    // centre o_R = x_w + ξ d_R = (0.5, 0.25, 0.1) (35).
    let c = gesture_coupling(
        &cfg,
        &frame(GestureKind::FistPush, false),
        &x,
        &[0.0, 0.1, 0.0],
    )
    .unwrap()
    .unwrap();
    assert_eq!(c.hand, Hand::Right);
    assert!(!c.pull);
    assert!((c.distance - 0.25).abs() < 1e-12);
    // Moving straight at the centre: ϕ = 0 (30), so C = γ s(r) d / e^{10}.
    assert!(c.angle.abs() < 1e-9);
    let want = printed_magnitude(0.25, 0.0) / norm_by;
    assert!(
        (c.c_y[1] + want).abs() < 1e-12 * want.max(1.0),
        "{:?}",
        c.c_y
    );
    assert!(c.c_y[0].abs() < 1e-12 && c.c_y[2].abs() < 1e-12);
    // Left hand, two fingers: pull towards the coach, d_L = −(x_w − x_e)/‖·‖
    // = (0, +1, 0) (34), o_L = x_w − ξ d_L = (0.5, 0.25, 0.1) (36); moving
    // sideways: ϕ = π/2.
    let c = gesture_coupling(
        &cfg,
        &frame(GestureKind::TwoFingerPull, true),
        &x,
        &[0.1, 0.0, 0.0],
    )
    .unwrap()
    .unwrap();
    assert_eq!(c.hand, Hand::Left);
    assert!(c.pull && c.c_y[1] > 0.0);
    assert!((c.angle - PI / 2.0).abs() < 1e-9);
    let want = printed_magnitude(0.25, PI / 2.0) / norm_by;
    assert!((c.c_y[1] - want).abs() < 1e-12, "{:?} vs {want}", c.c_y);
    // §5.4: a fist pushes and two fingers pull, whatever the hand.
    let fist = gesture_coupling(&cfg, &frame(GestureKind::FistPush, true), &x, &[0.0; 3])
        .unwrap()
        .unwrap();
    assert!(!fist.pull && fist.c_y[1] < 0.0);
    let two = gesture_coupling(
        &cfg,
        &frame(GestureKind::TwoFingerPull, false),
        &x,
        &[0.0; 3],
    )
    .unwrap()
    .unwrap();
    assert!(two.pull && two.c_y[1] > 0.0);
    // Pointing and the open hand are not fields.
    for kind in [GestureKind::OneFingerPoint, GestureKind::OpenHand] {
        assert!(
            gesture_coupling(&cfg, &frame(kind, true), &x, &[0.0; 3])
                .unwrap()
                .is_none()
        );
    }
    // Far away the field vanishes (s → 0).
    let mut far = frame(GestureKind::FistPush, false);
    far.right_wrist = [3.0, 3.0, 0.1];
    far.right_elbow = [3.0, 3.3, 0.1];
    let c = gesture_coupling(&cfg, &far, &x, &[0.0, 0.0, 0.0])
        .unwrap()
        .unwrap();
    assert!(c.c_y.iter().map(|v| v.abs()).sum::<f64>() < 1e-6);
    let mut bad = frame(GestureKind::TwoFingerPull, false);
    bad.left_wrist[0] = f64::NAN;
    assert!(gesture_coupling(&cfg, &bad, &x, &[0.0; 3]).is_err());
}

/// A two-finger pull whose field centre lies `r` from the tool along +y
/// (the left forearm points along −y: d_L = +y, o_L = x_w − 0.1 d_L).
fn pull_at(r: f64) -> GestureFrame {
    let o = [0.5, r, 0.1];
    let wrist = [o[0], o[1] + 0.1, o[2]];
    GestureFrame {
        left_wrist: wrist,
        left_elbow: [wrist[0], wrist[1] + 0.25, wrist[2]],
        right_wrist: [5.0, 5.0, 5.0],
        right_elbow: [5.0, 5.3, 5.0],
        kind: GestureKind::TwoFingerPull,
        target: wrist,
        hand: None,
    }
}

fn norm3(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The field keeps the shape of (29)–(31): with the field centre 0.1, 0.3,
/// 0.6 and 1.0 m from the tool, `‖C_y‖` falls as `s(r)/s(0.1)`, and with the
/// tool moving towards (ϕ = 0), across (π/2) and away (π) it changes as
/// `exp(−βϕ)`; a hand near the tool pulls far harder than one half a metre away.
#[test]
fn the_gesture_field_keeps_the_shape_of_eqs_29_to_31() {
    let cfg = GestureConfig::new(3);
    let x = [0.5, 0.0, 0.1];
    let s = |r: f64| 1.0 / (1.0 + (10.0 * (r - 0.15)).exp());
    let strength = |r: f64, xdot: [f64; 3]| {
        let c = gesture_coupling(&cfg, &pull_at(r), &x, &xdot)
            .unwrap()
            .unwrap();
        assert!((c.distance - r).abs() < 1e-12, "{c:?}");
        assert!(c.pull && c.c_y[1] > 0.0, "{c:?}");
        (norm3(&c.c_y), c.angle)
    };
    // Moving away from the centre (−y): ϕ = π, the angle term at its largest.
    let away = [0.0, -0.1, 0.0];
    let (near, phi) = strength(0.1, away);
    assert!((phi - PI).abs() < 1e-9);
    // ‖C_y‖ = γ s(0.1) exactly: the normalisation divides exp(−βϕ) by e^{10}.
    assert!((near - 10.0 * s(0.1)).abs() < 1e-9, "{near}");
    let mut norms = vec![];
    for r in [0.3, 0.6, 1.0] {
        let (n, _) = strength(r, away);
        let want = s(r) / s(0.1);
        println!(
            "r = {r} m: ||C_y|| = {n:.6e}, ratio {:.6e} (s(r)/s(0.1) = {want:.6e})",
            n / near
        );
        assert!(
            (n / near - want).abs() < 1e-9 * want,
            "r = {r}: {} vs {want}",
            n / near
        );
        norms.push(n);
    }
    // 0.6 m away pulls with about 1 % of the pull at 0.1 m, not as hard.
    assert!(norms[1] < 0.02 * near, "{} vs {near}", norms[1]);
    // The angle: towards (ϕ = 0) and across (ϕ = π/2) against away (ϕ = π).
    let (towards, phi0) = strength(0.1, [0.0, 0.1, 0.0]);
    let (across, phi1) = strength(0.1, [0.1, 0.0, 0.0]);
    assert!(phi0.abs() < 1e-9 && (phi1 - PI / 2.0).abs() < 1e-9);
    let beta = -10.0 / PI;
    for (n, phi) in [(towards, 0.0), (across, PI / 2.0)] {
        let want = (-beta * phi).exp() / (-beta * PI).exp();
        assert!(
            (n / near - want).abs() < 1e-9 * want,
            "ϕ = {phi}: {} vs {want}",
            n / near
        );
    }
    // Any two (r, ϕ): the printed ratio.
    let (a, _) = strength(0.3, [0.1, 0.0, 0.0]);
    let want = printed_magnitude(0.3, PI / 2.0) / printed_magnitude(0.1, PI);
    assert!((a / near - want).abs() < 1e-9 * want);
    // Bounded: ‖C_y‖ ≤ γ s(0) < γ, even on the field centre moving away.
    let (top, _) = strength(1e-3, away);
    assert!(top <= 10.0 * s(0.0) + 1e-12 && top < cfg.gamma, "{top}");
    // The safety limit still caps when set below the field.
    let capped = GestureConfig {
        max_coupling: 1.0,
        ..GestureConfig::new(3)
    };
    let c = gesture_coupling(&capped, &pull_at(0.1), &x, &away)
        .unwrap()
        .unwrap();
    assert!((norm3(&c.c_y) - 1.0).abs() < 1e-12 && c.c_y[1] > 0.0);
}

/// Tracked hands without a recognised gesture do not coach: a body tracker
/// sees people who are not coaching.
#[test]
fn tracked_hands_without_a_gesture_give_no_coupling() {
    let cfg = GestureConfig::new(3);
    let x = [0.5, 0.0, 0.1];
    for left in [true, false] {
        let f = frame(GestureKind::None, left);
        assert_eq!(
            gesture_coupling(&cfg, &f, &x, &[0.0, -0.1, 0.0]).unwrap(),
            None
        );
        let mut named = f;
        named.hand = Some(if left { Hand::Left } else { Hand::Right });
        assert_eq!(
            gesture_coupling(&cfg, &named, &x, &[0.1, 0.0, 0.0]).unwrap(),
            None
        );
    }
    // The same hand on the tool's path with two fingers does couple.
    let mut pull = pull_at(0.1);
    assert!(
        gesture_coupling(&cfg, &pull, &x, &[0.0, -0.1, 0.0])
            .unwrap()
            .is_some()
    );
    // The coach: no coupling term, nothing learned.
    pull.kind = GestureKind::None;
    let (mut dmp, mut ilwr) = wiping_dmp();
    let w0: Vec<f64> = (0..3).flat_map(|j| dmp.weights_of(j).to_vec()).collect();
    let mut coach = GestureCoach::new(GestureConfig::new(3), 3).unwrap();
    for _ in 0..STEPS {
        let x = [dmp.y()[0], dmp.y()[1], dmp.y()[2]];
        let xd = [dmp.velocity(0), dmp.velocity(1), dmp.velocity(2)];
        assert_eq!(coach.update(&mut dmp, Some(&pull), &x, &xd).unwrap(), None);
        assert!(coach.coupling().iter().all(|c| *c == 0.0));
        let c = coach.coupling().to_vec();
        dmp.step(DT, &c).unwrap();
        apply_coaching(&mut dmp, &mut ilwr, &c).unwrap();
    }
    let w1: Vec<f64> = (0..3).flat_map(|j| dmp.weights_of(j).to_vec()).collect();
    assert_eq!(w0, w1);
}

/// A recogniser that says which hand gestures is believed, even when the
/// other hand is nearer the tool (a publisher that sends one hand's
/// positions leaves the other's at the base origin, 0.5 m from the tool).
/// Without a name the nearer hand is active, as the paper has it.
#[test]
fn the_named_gesturing_hand_is_the_active_one() {
    let cfg = GestureConfig::new(3);
    let x = [0.5, 0.0, 0.1];
    // The right hand gestures 0.6 m from the tool; the left hand's
    // positions are all zero, 0.51 m from it.
    let mut f = frame(GestureKind::FistPush, false);
    f.right_wrist = [0.5, 0.6, 0.1];
    f.right_elbow = [0.5, 0.85, 0.1];
    f.left_wrist = [0.0; 3];
    f.left_elbow = [0.0; 3];
    // Unnamed, the zero hand is the nearer one: it has no forearm, no field.
    assert_eq!(gesture_coupling(&cfg, &f, &x, &[0.0; 3]).unwrap(), None);
    f.hand = Some(Hand::Right);
    let c = gesture_coupling(&cfg, &f, &x, &[0.0; 3]).unwrap().unwrap();
    assert_eq!(c.hand, Hand::Right);
    // A push from +y: the centre o_R = x_w + ξ d_R = (0.5, 0.5, 0.1), the
    // motion pushed towards −y.
    assert!(!c.pull && c.c_y[1] < 0.0, "{c:?}");
    assert!((c.distance - 0.5).abs() < 1e-12, "{c:?}");
    // No gesture: no field, whichever hand is named.
    let mut none = frame(GestureKind::None, false);
    none.hand = Some(Hand::Left);
    assert_eq!(gesture_coupling(&cfg, &none, &x, &[0.0; 3]).unwrap(), None);
    // Naming the far hand of the usual frame uses that hand's (far) field.
    let mut named = frame(GestureKind::TwoFingerPull, true);
    named.hand = Some(Hand::Right);
    named.right_elbow = [5.0, 5.3, 5.0];
    let c = gesture_coupling(&cfg, &named, &x, &[0.0; 3])
        .unwrap()
        .unwrap();
    assert_eq!(c.hand, Hand::Right);
    assert!(c.distance > 5.0, "{c:?}");
}

#[test]
fn gestures_pull_push_move_the_goal_and_slow_down() {
    let (dmp0, ilwr0) = wiping_dmp();
    let mean_y = |dmp: &PeriodicDmp| {
        let mut c = vec![0.0; 200 * 3];
        dmp.limit_cycle(4, &mut c).unwrap();
        c.chunks(3).map(|r| r[1]).sum::<f64>() / 200.0
    };
    for (kind, sign) in [
        (GestureKind::TwoFingerPull, 1.0),
        (GestureKind::FistPush, -1.0),
    ] {
        let (mut dmp, mut ilwr) = (dmp0.clone(), ilwr0.clone());
        let mut coach = GestureCoach::new(GestureConfig::new(3), 3).unwrap();
        // The coach (at +y) holds the hand beside the +x end of the wipe,
        // forearm towards −y: the field centre o = x_w − 0.1 (0, 1, 0) =
        // (0.62, 0, 0.1) lies just beyond the end, so the field acts on the
        // stroke back from it (moving away from o, ϕ ≈ π).
        let mut f = frame(kind, true);
        f.left_wrist = [0.62, 0.1, 0.1];
        f.left_elbow = [0.62, 0.35, 0.1];
        for _ in 0..6 * STEPS {
            let x = [dmp.y()[0], dmp.y()[1], dmp.y()[2]];
            let xd = [dmp.velocity(0), dmp.velocity(1), dmp.velocity(2)];
            coach.update(&mut dmp, Some(&f), &x, &xd).unwrap();
            let c = coach.coupling().to_vec();
            dmp.step(DT, &c).unwrap();
            apply_coaching(&mut dmp, &mut ilwr, &c).unwrap();
        }
        // The coach leaves; the motion keeps the change, towards (pull) or away from (push) the coach at +y.
        coach.update(&mut dmp, None, &[0.0; 3], &[0.0; 3]).unwrap();
        let shift = mean_y(&dmp) - mean_y(&dmp0);
        println!("{kind:?}: mean y moved {shift:.4} m");
        assert!(
            sign * shift > 0.01,
            "{kind:?} moved the motion by {shift} m"
        );
    }
    // One finger: the goal (centre of wiping) moves to the target's x, y, smoothly.
    let (mut dmp, _) = (dmp0.clone(), ilwr0.clone());
    let mut coach = GestureCoach::new(GestureConfig::new(3), 3).unwrap();
    let f = frame(GestureKind::OneFingerPoint, true);
    coach
        .update(&mut dmp, Some(&f), &[0.5, 0.0, 0.1], &[0.0; 3])
        .unwrap();
    dmp.step(DT, &[]).unwrap();
    assert!((dmp.goal()[0] - 0.5).abs() < 0.01, "goal jumped");
    for _ in 0..2000 {
        dmp.step(DT, &[]).unwrap();
    }
    assert!((dmp.goal()[0] - 0.6).abs() < 1e-3 && (dmp.goal()[1] - 0.1).abs() < 1e-3);
    assert!(
        (dmp.goal()[2] - 0.1).abs() < 1e-12,
        "z of the goal must not move"
    );
    // Open hand: the frequency falls smoothly to half, then returns.
    let (mut dmp, _) = (dmp0.clone(), ilwr0.clone());
    let omega = dmp.frequency();
    let mut coach = GestureCoach::new(GestureConfig::new(3), 3).unwrap();
    let open = frame(GestureKind::OpenHand, true);
    let mut last = omega;
    for _ in 0..2000 {
        coach
            .update(&mut dmp, Some(&open), &[0.5, 0.0, 0.1], &[0.0; 3])
            .unwrap();
        dmp.step(DT, &[]).unwrap();
        assert!((dmp.frequency() - last).abs() < 0.01 * omega);
        last = dmp.frequency();
    }
    assert!((dmp.frequency() - 0.5 * omega).abs() < 0.01 * omega);
    for _ in 0..2000 {
        coach
            .update(&mut dmp, None, &[0.5, 0.0, 0.1], &[0.0; 3])
            .unwrap();
        dmp.step(DT, &[]).unwrap();
    }
    assert!((dmp.frequency() - omega).abs() < 0.01 * omega);
}

#[test]
fn joint_space_coaching_maps_through_the_pseudo_inverse() {
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../../robots/kuka_lwr4.urdf");
    let chain = Chain::from_urdf_file(urdf, "base_link", "tool_tip").unwrap();
    let mut map = JointSpaceMap::new(chain.clone(), 0.0).unwrap();
    let q = [0.1, 0.6, -0.2, -1.2, 0.1, 0.9, 0.2];
    let c_y = [0.3, -0.2, 0.1];
    let mut c_q = [0.0; 7];
    map.map(&q, &c_y, &mut c_q).unwrap();
    // J_p C_q = C_y (damping 0, non-singular configuration).
    let mut ws = chain.workspace();
    let j = chain.jacobian(&q, &mut ws).unwrap();
    for r in 0..3 {
        let v: f64 = (0..7).map(|k| j[(r, k)] * c_q[k]).sum();
        assert!((v - c_y[r]).abs() < 1e-9, "row {r}: {v} vs {}", c_y[r]);
    }
    // A joint-space DMP coached with C_q moves its tool in the direction of C_y.
    let mut dmp = PeriodicDmp::new(DmpConfig::new(7, 20), TAU * F).unwrap();
    let mut ilwr = Ilwr::for_dmp(&dmp, IlwrConfig::default()).unwrap();
    dmp.set_goal_immediate(&q).unwrap();
    dmp.set_state(&q, &[0.0; 7]).unwrap();
    let p0 = chain
        .forward_kinematics(&q, &mut ws)
        .unwrap()
        .translation
        .vector;
    for _ in 0..2 * STEPS {
        let qq: Vec<f64> = dmp.y().to_vec();
        map.map(&qq, &[0.0, 3.0, 0.0], &mut c_q).unwrap();
        dmp.step(DT, &c_q).unwrap();
        apply_coaching(&mut dmp, &mut ilwr, &c_q).unwrap();
    }
    let p1 = chain
        .forward_kinematics(dmp.y(), &mut ws)
        .unwrap()
        .translation
        .vector;
    assert!(p1.y - p0.y > 0.01, "tool moved {:?}", p1 - p0);
    assert!((p1.x - p0.x).abs() < 0.3 * (p1.y - p0.y) && (p1.z - p0.z).abs() < 0.3 * (p1.y - p0.y));
    assert!(JointSpaceMap::new(chain, -1.0).is_err());
}

#[test]
fn coaching_parameters_are_validated() {
    assert!(ForceCoaching::new(3).validate(2).is_err());
    assert!(
        ForceCoaching {
            k_l: -1.0,
            ..ForceCoaching::new(3)
        }
        .validate(3)
        .is_err()
    );
    assert!(
        PositionErrorCoaching {
            gain: f64::NAN,
            ..PositionErrorCoaching::new(3)
        }
        .validate(3)
        .is_err()
    );
    assert!(
        MarkerField {
            range: 0.0,
            ..MarkerField::default()
        }
        .validate()
        .is_err()
    );
    assert!(GestureCoach::new(GestureConfig::new(2), 2).is_err());
    assert!(
        GestureCoach::new(
            GestureConfig {
                slow_down_factor: 0.0,
                ..GestureConfig::new(3)
            },
            3
        )
        .is_err()
    );
    assert!(
        GestureCoach::new(
            GestureConfig {
                max_coupling: -1.0,
                ..GestureConfig::new(3)
            },
            3
        )
        .is_err()
    );
    let c = ForceCoaching::new(3);
    assert!(c.error(&[1.0, f64::NAN, 0.0], &mut [0.0; 3]).is_err());
    assert!(c.error(&[1.0, 0.0, 0.0], &mut [0.0; 2]).is_err());
}
