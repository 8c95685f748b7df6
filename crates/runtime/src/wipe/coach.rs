//! The coaches of the `wipe` scenario (a push, a gesture session, markers)
//! and what their coaching did to the learned motion.

use super::metrics::CoachingMetrics;
use crate::CoachSpec;
use perimo_adapt::{GestureKind, Hand};
use perimo_sim::{GestureCoach, GestureSegment, PushCoach, PushPulse, RobotModel};

/// The push of `--coach force`: 15 N along +x (across the wipe) at 15–35 %
/// of the period, for 4 periods (Fig. 9).
pub(crate) fn push_coach() -> PushCoach {
    PushCoach::new(
        vec![PushPulse {
            direction: [1.0, 0.0, 0.0],
            magnitude_n: 15.0,
            phase_start: 0.15,
            phase_end: 0.35,
        }],
        0,
        4,
    )
    .expect("the pulse's numbers are finite and ordered")
}

/// The limit cycle of the coached DOF (x: across the left–right wipe), 200 samples.
pub(crate) fn limit_cycle(dmp: &perimo_dmp::PeriodicDmp) -> Vec<f64> {
    let d = 0;
    let mut cyc = vec![0.0; 200 * 3];
    let _ = dmp.limit_cycle(3, &mut cyc);
    cyc.chunks(3).map(|r| r[d]).collect()
}

pub(crate) fn fill_coaching(
    m: &mut CoachingMetrics,
    coach: CoachSpec,
    before: &[f64],
    after: &[f64],
    g0: &[f64; 3],
    g1: &[f64],
) {
    let n = before.len();
    let (lo, hi) = match coach {
        CoachSpec::Force => (0.15, 0.35),
        CoachSpec::Markers => (0.2, 0.35),
        _ => (0.0, 1.0),
    };
    let inside = |k: usize| {
        let f = k as f64 / n as f64;
        f >= lo - 0.05 && f < hi + 0.1
    };
    let diff: Vec<f64> = before.iter().zip(after).map(|(b, a)| a - b).collect();
    m.change_inside_m = (0..n)
        .filter(|&k| inside(k))
        .map(|k| diff[k].abs())
        .fold(0.0, f64::max);
    m.change_outside_m = (0..n)
        .filter(|&k| !inside(k))
        .map(|k| diff[k].abs())
        .fold(0.0, f64::max);
    m.goal_shift_m = [g1[0] - g0[0], g1[1] - g0[1], g1[2] - g0[2]];
    m.pull_shift_m = diff.iter().sum::<f64>() / n as f64;
    m.description = match coach {
        CoachSpec::Force => "15 N pushes along +x (across the wipe) at 15-35 % of the period for 4 periods (Fig. 9)".into(),
        CoachSpec::Gesture => "left hand pulls (two fingers), points to a new centre (one finger), then an open hand (Figs. 10, 12)".into(),
        CoachSpec::Markers => "two markers 6 cm beside the tool at 20-35 % of the period for 4 periods (eq. 27)".into(),
        CoachSpec::None => String::new(),
    };
}

/// The coaching session of `--coach gesture`, on a 12 s clock: the coach
/// stands across the table (at +x); the left hand pulls with two fingers,
/// then one finger points to a centre 5 cm towards +y, then the open hand
/// slows the motion.
pub(crate) fn gesture_script(robot: RobotModel) -> GestureCoach {
    let c = robot.nominal_wiping_center();
    let wrist = [c[0] + 0.3, c[1], c[2] + 0.05];
    let elbow = [c[0] + 0.55, c[1], c[2] + 0.15];
    let seg = |start_s: f64, end_s: f64, gesture, target| GestureSegment {
        start_s,
        end_s,
        hand: Hand::Left,
        gesture,
        wrist,
        elbow,
        target,
    };
    GestureCoach::new(vec![
        seg(1.0, 3.0, GestureKind::TwoFingerPull, None),
        seg(
            5.0,
            8.0,
            GestureKind::OneFingerPoint,
            Some([c[0], c[1] + 0.05, c[2]]),
        ),
        seg(8.0, 11.0, GestureKind::OpenHand, None),
    ])
    .expect("the script's numbers are finite and ordered")
}
