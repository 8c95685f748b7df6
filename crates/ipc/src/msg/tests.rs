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
