//! The coaches of the `wipe` scenario (a push, a gesture session, markers)
//! and what their coaching did to the learned motion.

use super::metrics::CoachingMetrics;
use crate::CoachSpec;
use perimo_adapt::{GestureKind, Hand};
use perimo_sim::{GestureCoach, GestureSegment, MarkerHand, PushCoach, PushPulse};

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

/// Samples of the limit cycle over a period; also the parts of the period
/// the gesture field is told by.
pub(crate) const CYCLE_SAMPLES: usize = 200;

/// Half the length of the demonstrated stroke (along y), m.
pub(crate) const STROKE_HALF_M: f64 = 0.08;

/// The limit cycle of the coached DOF (x: across the left–right wipe),
/// [`CYCLE_SAMPLES`] samples.
pub(crate) fn limit_cycle(dmp: &perimo_dmp::PeriodicDmp) -> Vec<f64> {
    let d = 0;
    let mut cyc = vec![0.0; CYCLE_SAMPLES * 3];
    let _ = dmp.limit_cycle(3, &mut cyc);
    cyc.chunks(3).map(|r| r[d]).collect()
}

/// The marker hand of `--coach markers`, on a clock of periods from the
/// start of coaching: it reaches in half a period from the coach's side
/// (0.5 m towards +x, 0.3 m lower) to 3 cm beyond the +y end of the path,
/// with its markers 1 and 4 cm above it; holds still there while the tool
/// comes and goes, and withdraws in the last half period. The field (27)
/// then acts where the tool passes within 10 cm of the lower marker, about
/// the third of the period around the end of the stroke, strongest at the
/// end (3.2 cm). The upper marker is the hand's first: the branch of (27)
/// that moves the motion along +x (towards the coach), with no step at
/// the field's 10 cm edge.
pub(crate) fn marker_hand(dmp: &perimo_dmp::PeriodicDmp) -> MarkerHand {
    let mut cyc = vec![0.0; CYCLE_SAMPLES * 3];
    let _ = dmp.limit_cycle(3, &mut cyc);
    // The +y end of the stroke: the limit cycle's sample of largest y,
    // wherever the oscillator's phase put it.
    let end = (0..CYCLE_SAMPLES)
        .max_by(|&a, &b| cyc[3 * a + 1].total_cmp(&cyc[3 * b + 1]))
        .unwrap_or(0);
    let k = 3 * end;
    let pose = [cyc[k], cyc[k + 1] + 0.03, cyc[k + 2] + 0.04];
    MarkerHand {
        rest: [pose[0] + 0.5, pose[1], pose[2] - 0.3],
        pose,
        offsets: [[0.0, 0.0, 0.0], [0.0, 0.0, -0.03]],
        start_s: 0.0,
        end_s: super::COACH_PERIODS as f64 - 0.5,
        move_s: 0.5,
    }
}

pub(crate) fn fill_coaching(
    m: &mut CoachingMetrics,
    coach: CoachSpec,
    before: &[f64],
    after: &[f64],
    g0: &[f64; 3],
    g1: &[f64],
    field_by_phase: &[f64],
) {
    let n = before.len();
    // The coached part of the period, from 5 % before to 10 % after where
    // the coach acted (the motion answers a little late): the pushes' and
    // for gestures and markers, where their field was at least 10 % of its
    // largest (the gesture field falls off as exp(−βϕ) with the angle, the
    // markers' as 1/p², so a little further they are far weaker still).
    let (lo, hi) = match coach {
        CoachSpec::Force | CoachSpec::PositionError => (0.15, 0.35),
        _ => (0.0, 1.0),
    };
    let strongest = field_by_phase.iter().fold(0.0f64, |m, v| m.max(*v));
    let acted = |j: usize| {
        field_by_phase.len() == n && strongest > 0.0 && field_by_phase[j] >= 0.1 * strongest
    };
    let inside = |k: usize| {
        let f = k as f64 / n as f64;
        if matches!(coach, CoachSpec::Gesture | CoachSpec::Markers) {
            let (before, after) = (n / 10, n / 20);
            (0..=before + after).any(|i| acted((k + n + i - before) % n))
        } else {
            f >= lo - 0.05 && f < hi + 0.1
        }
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
    m.coached_fraction = (0..n).filter(|&k| inside(k)).count() as f64 / n as f64;
    m.goal_shift_m = [g1[0] - g0[0], g1[1] - g0[1], g1[2] - g0[2]];
    m.pull_shift_m = diff.iter().sum::<f64>() / n as f64;
    m.description = match coach {
        CoachSpec::Force => "15 N pushes along +x (across the wipe) at 15-35 % of the period for 4 periods (Fig. 9)".into(),
        CoachSpec::Gesture => "left hand reaches beside the end of the stroke and pulls (two fingers), points to a new centre (one finger), shows an open hand and withdraws (Figs. 10, 12)".into(),
        CoachSpec::PositionError => "15 N pushes along +x at 15-35 % of the period for 4 periods, the arm compliant along x, learned from its displacement (eq. 32, Fig. 8 right)".into(),
        CoachSpec::Markers => "a hand with two markers reaches from the coach's side to 2.5 cm beside the path near the +y end of the stroke, holds still there for 3 periods and withdraws; the path gives way from it (eq. 27)".into(),
        CoachSpec::None => String::new(),
    };
}

/// The coaching session of `--coach gesture`, on a 12 s clock over its six
/// periods (2 s a period): the coach
/// stands across the table (at +x). The left hand, two fingers out, is held
/// beside the −y end of the stroke, the forearm pointing down at the robot,
/// so that the field centre (36) lies `reach_m` beyond the end, at the
/// surface: the field (29) pulls the stroke back from that end towards the
/// coach (there the tool moves straight away from the centre, ϕ ≈ π) and
/// leaves the stroke towards it alone (ϕ ≈ 0, `e^{−10}` of that). Then one
/// finger points to a centre 5 cm towards +y, then the open hand slows the
/// motion, and the hand goes back to rest. The hand takes
/// [`GESTURE_MOVE_S`] (a quarter period) to reach from rest, showing its
/// gesture on the way, and as long to withdraw, showing none. `xi_m` is the controller's `ξ_L`; `held` is the gesture the hand
/// shows beside the stroke (a fist pushes from the same place; `none`
/// coaches nothing).
/// How long the coach's hand takes to reach its pose and to withdraw, s of
/// the gesture script's clock (2 s a period).
const GESTURE_MOVE_S: f64 = 0.5;

pub(crate) fn gesture_script(
    c: [f64; 3],
    reach_m: f64,
    xi_m: f64,
    held: GestureKind,
) -> GestureCoach {
    let centre = [c[0], c[1] - STROKE_HALF_M - reach_m, c[2]];
    // d_L (34), towards the coach and up; o_L = x_w − ξ_L d_L (36).
    let n = (0.25f64 * 0.25 + 0.1 * 0.1).sqrt();
    let d = [0.25 / n, 0.0, 0.1 / n];
    let wrist = [centre[0] + xi_m * d[0], centre[1], centre[2] + xi_m * d[2]];
    let elbow = [wrist[0] + 0.25, wrist[1], wrist[2] + 0.1];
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
        seg(0.25, 8.0, held, None),
        seg(
            8.0,
            10.0,
            GestureKind::OneFingerPoint,
            Some([c[0], c[1] + 0.05, c[2]]),
        ),
        seg(10.0, 11.5, GestureKind::OpenHand, None),
    ])
    .and_then(|g| g.with_moves(GESTURE_MOVE_S))
    .expect("the script's numbers are finite and ordered")
}
