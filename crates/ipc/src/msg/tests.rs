//! Unit tests of the messages.
use super::*;

const NOW: u64 = 1_000_000_000_000;
const MAX_AGE: u64 = 100_000_000;

#[test]
fn type_names_match_the_derive_attribute() {
    // SAFETY: type_name() is unsafe only because a wrong implementation
    // could lie; calling it has no preconditions.
    unsafe {
        assert_eq!(GestureMsg::type_name(), GestureMsg::TYPE_NAME);
        assert_eq!(MarkersMsg::type_name(), MarkersMsg::TYPE_NAME);
        assert_eq!(RestoreMsg::type_name(), RestoreMsg::TYPE_NAME);
        assert_eq!(DemoPoseMsg::type_name(), DemoPoseMsg::TYPE_NAME);
        assert_eq!(StateMsg::type_name(), StateMsg::TYPE_NAME);
        assert_eq!(RobotStateMsg::type_name(), RobotStateMsg::TYPE_NAME);
        assert_eq!(RobotCommandMsg::type_name(), RobotCommandMsg::TYPE_NAME);
    }
}

#[test]
fn defaults_are_valid_when_fresh() {
    let mut g = GestureMsg {
        timestamp_ns: NOW,
        ..Default::default()
    };
    assert_eq!(g.validate(NOW, MAX_AGE), Ok(()));
    g.gesture = 5;
    assert_eq!(
        g.validate(NOW, MAX_AGE),
        Err(MsgError::InvalidEnum {
            field: "gesture",
            value: 5,
            max: 4
        })
    );
    let m = MarkersMsg {
        timestamp_ns: NOW,
        ..Default::default()
    };
    assert_eq!(m.validate(NOW, MAX_AGE), Ok(()));
    let mut q = RestoreMsg {
        timestamp_ns: NOW,
        ..Default::default()
    };
    assert_eq!(q.validate(NOW, MAX_AGE), Ok(()));
    q.reserved0 = 1;
    assert_eq!(
        q.validate(NOW, MAX_AGE),
        Err(MsgError::ReservedNonZero {
            field: "reserved0",
            value: 1
        })
    );
    q.reserved0 = 0;
    assert!(matches!(
        q.validate(NOW + 2 * MAX_AGE, MAX_AGE),
        Err(MsgError::Stale { .. })
    ));
    let d = DemoPoseMsg {
        timestamp_ns: NOW,
        ..Default::default()
    };
    assert_eq!(d.validate(NOW, MAX_AGE), Ok(()));
    let s = StateMsg {
        timestamp_ns: NOW,
        ..Default::default()
    };
    assert_eq!(s.validate(NOW, MAX_AGE), Ok(()));
    let r = RobotStateMsg {
        timestamp_ns: NOW,
        ..Default::default()
    };
    assert_eq!(r.validate(NOW, MAX_AGE), Ok(()));
    let c = RobotCommandMsg {
        timestamp_ns: NOW,
        ..Default::default()
    };
    assert_eq!(c.validate(NOW, MAX_AGE), Ok(()));
}

#[test]
fn timestamps_outside_the_window_are_rejected() {
    let mut d = DemoPoseMsg {
        timestamp_ns: NOW - MAX_AGE - 1,
        ..Default::default()
    };
    assert_eq!(
        d.validate(NOW, MAX_AGE),
        Err(MsgError::Stale {
            age_ns: MAX_AGE + 1,
            max_age_ns: MAX_AGE
        })
    );
    d.timestamp_ns = NOW - MAX_AGE;
    assert_eq!(d.validate(NOW, MAX_AGE), Ok(()));
    d.timestamp_ns = NOW + FUTURE_TOLERANCE_NS;
    assert_eq!(d.validate(NOW, MAX_AGE), Ok(()));
    d.timestamp_ns = NOW + FUTURE_TOLERANCE_NS + 1;
    assert_eq!(
        d.validate(NOW, MAX_AGE),
        Err(MsgError::FromTheFuture {
            ahead_ns: FUTURE_TOLERANCE_NS + 1,
            tolerance_ns: FUTURE_TOLERANCE_NS
        })
    );
}

#[test]
fn specific_errors_name_the_field() {
    let mut r = RobotStateMsg {
        timestamp_ns: NOW,
        ..Default::default()
    };
    r.wrench[4] = f64::NAN;
    assert_eq!(
        r.validate(NOW, MAX_AGE),
        Err(MsgError::NonFinite {
            field: "wrench",
            index: 4
        })
    );
    r.wrench[4] = 0.0;
    r.dof = 3;
    r.q[5] = f64::INFINITY; // beyond dof: ignored
    assert_eq!(r.validate(NOW, MAX_AGE), Ok(()));
    r.tool_orientation = [0.0, 0.0, 0.0, 2.0];
    assert!(matches!(
        r.validate(NOW, MAX_AGE),
        Err(MsgError::NotUnitQuaternion {
            field: "tool_orientation",
            ..
        })
    ));
    let mut c = RobotCommandMsg {
        timestamp_ns: NOW,
        ..Default::default()
    };
    c.stiffness[0] = -1.0;
    assert_eq!(
        c.validate(NOW, MAX_AGE),
        Err(MsgError::OutOfRange {
            field: "stiffness",
            index: 0,
            value: -1.0,
            min: 0.0,
            max: STIFFNESS_LIMIT
        })
    );
    let mut m = MarkersMsg {
        timestamp_ns: NOW,
        ..Default::default()
    };
    m.count = 9;
    assert_eq!(
        m.validate(NOW, MAX_AGE).map_err(|e| e.reason()),
        Err(RejectReason::CountOutOfRange)
    );
    let mut w = DemoPoseMsg {
        timestamp_ns: NOW,
        ..Default::default()
    };
    w.version = 2;
    assert_eq!(
        w.validate(NOW, MAX_AGE),
        Err(MsgError::WrongVersion {
            expected: 1,
            got: 2
        })
    );
}

#[test]
fn reject_reason_indices_are_dense() {
    for (i, r) in RejectReason::ALL.iter().enumerate() {
        assert_eq!(r.index(), i);
    }
}

#[test]
fn monotonic_clock_advances() {
    let a = monotonic_now_ns();
    let b = monotonic_now_ns();
    assert!(a > 0 && b >= a);
}

#[test]
fn the_gesturing_hand_reaches_the_coupling() {
    use perimo_adapt::{GestureFrame, GestureKind, Hand};
    // A right-hand fist 0.6 m from the tool, the left hand's positions
    // left at zero (nearer the tool): the right hand is the active one.
    let m = GestureMsg {
        gesture: codes::gesture(GestureKind::FistPush),
        hand: codes::hand(Hand::Right),
        right_wrist: [0.5, 0.6, 0.1],
        right_elbow: [0.5, 0.85, 0.1],
        ..GestureMsg::default()
    };
    let f = GestureFrame::from(&m);
    assert_eq!(f.hand, Some(Hand::Right));
    assert_eq!(f.kind, GestureKind::FistPush);
    let cfg = perimo_adapt::GestureConfig::new(3);
    let c = perimo_adapt::gesture_coupling(&cfg, &f, &[0.5, 0.0, 0.1], &[0.0; 3])
        .unwrap()
        .expect("a field of the right hand");
    assert_eq!(c.hand, Hand::Right);
    assert!(c.c_y[1] < 0.0, "pushed towards -y: {c:?}");
}

#[test]
fn wire_codes_round_trip_the_domain_types() {
    use perimo_adapt::{GestureKind, Hand};
    use perimo_controller::Phase;
    for p in Phase::ALL {
        assert_eq!(codes::phase_of(codes::phase(p)), Some(p));
        assert_ne!(codes::phase(p), codes::PHASE_IDLE);
        assert!(codes::phase(p) <= codes::PHASE_MAX);
    }
    assert_eq!(codes::phase_of(codes::PHASE_IDLE), None);
    for k in GestureKind::ALL {
        assert_eq!(codes::gesture_of(codes::gesture(k)), Some(k));
        assert!(codes::gesture(k) <= codes::GESTURE_MAX);
    }
    for h in [Hand::Left, Hand::Right] {
        assert_eq!(codes::hand_of(codes::hand(h)), Some(h));
    }
    assert_eq!(codes::gesture_of(codes::GESTURE_MAX + 1), None);
    assert_eq!(codes::hand_of(codes::HAND_MAX + 1), None);
}
