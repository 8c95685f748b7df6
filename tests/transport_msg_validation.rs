//! Property tests of message validation: messages built from random field
//! values (NaN, infinities, huge numbers, unknown enums, bad counts, random
//! versions and timestamps) never make `validate` panic, and `validate`
//! accepts exactly the messages an independent statement of the rules
//! accepts.

use perimo_ipc::msg::*;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

const NOW: u64 = 5_000_000_000_000;
const MAX_AGE: u64 = 200_000_000;

fn config() -> Config {
    Config {
        cases: 2000,
        rng_seed: RngSeed::Fixed(0x9e37_79b9),
        ..Config::default()
    }
}

fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        150 => -2.0..2.0f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(1.0e300),
        1 => -200.0..200.0f64,
        1 => any::<f64>(),
    ]
}

fn v3() -> impl Strategy<Value = [f64; 3]> {
    [float(), float(), float()]
}

fn v6() -> impl Strategy<Value = [f64; 6]> {
    [float(), float(), float(), float(), float(), float()]
}

fn v7() -> impl Strategy<Value = [f64; 7]> {
    [
        float(),
        float(),
        float(),
        float(),
        float(),
        float(),
        float(),
    ]
}

fn quat() -> impl Strategy<Value = [f64; 4]> {
    prop_oneof![
        3 => [-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64].prop_filter_map(
            "zero quaternion",
            |q| {
                let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
                (n > 1e-3).then(|| q.map(|c| c / n))
            }
        ),
        1 => [float(), float(), float(), float()],
    ]
}

fn version() -> impl Strategy<Value = u32> {
    prop_oneof![8 => Just(MSG_VERSION), 1 => any::<u32>()]
}

fn reserved() -> impl Strategy<Value = u32> {
    prop_oneof![8 => Just(0u32), 1 => any::<u32>()]
}

fn small_or_any(max: u32) -> impl Strategy<Value = u32> {
    prop_oneof![8 => 0..=max + 1, 1 => any::<u32>()]
}

fn timestamp() -> impl Strategy<Value = u64> {
    prop_oneof![
        8 => (NOW - 2 * MAX_AGE)..(NOW + 2 * FUTURE_TOLERANCE_NS),
        1 => Just(0u64),
        1 => Just(u64::MAX),
        1 => any::<u64>(),
    ]
}

// --- The rules, stated independently of the implementation -----------------

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn position_ok(p: &[f64; 3]) -> bool {
    finite(p) && p.iter().all(|x| x.abs() <= POSITION_LIMIT_M)
}

fn quat_ok(q: &[f64; 4]) -> bool {
    finite(q)
        && ((q.iter().map(|c| c * c).sum::<f64>()).sqrt() - 1.0).abs() <= QUATERNION_NORM_TOLERANCE
}

fn time_ok(t: u64) -> bool {
    t <= NOW + FUTURE_TOLERANCE_NS && NOW.saturating_sub(t) <= MAX_AGE
}

fn gesture_ok(m: &GestureMsg) -> bool {
    m.version == MSG_VERSION
        && time_ok(m.timestamp_ns)
        && m.gesture <= 4
        && m.hand <= 1
        && m.reserved0 == 0
        && [
            m.left_wrist,
            m.left_elbow,
            m.right_wrist,
            m.right_elbow,
            m.target,
        ]
        .iter()
        .all(position_ok)
}

fn markers_ok(m: &MarkersMsg) -> bool {
    m.version == MSG_VERSION
        && time_ok(m.timestamp_ns)
        && (m.count as usize) <= MAX_MARKERS
        && m.positions[..m.count as usize].iter().all(position_ok)
}

fn demo_ok(m: &DemoPoseMsg) -> bool {
    m.version == MSG_VERSION
        && time_ok(m.timestamp_ns)
        && m.reserved0 == 0
        && position_ok(&m.position)
        && quat_ok(&m.orientation)
}

fn state_ok(m: &StateMsg) -> bool {
    m.version == MSG_VERSION
        && time_ok(m.timestamp_ns)
        && m.phase <= 6
        && finite(&[m.time_s, m.phi, m.omega, m.desired_force])
        && position_ok(&m.tool_position)
        && position_ok(&m.desired_position)
        && finite(&m.force)
}

fn robot_state_ok(m: &RobotStateMsg) -> bool {
    let n = m.dof as usize;
    m.version == MSG_VERSION
        && time_ok(m.timestamp_ns)
        && (1..=MAX_JOINTS).contains(&n)
        && finite(&m.q[..n])
        && finite(&m.qd[..n])
        && position_ok(&m.tool_position)
        && quat_ok(&m.tool_orientation)
        && finite(&m.wrench)
}

fn command_ok(m: &RobotCommandMsg) -> bool {
    let n = m.dof as usize;
    m.version == MSG_VERSION
        && time_ok(m.timestamp_ns)
        && m.mode <= 1
        && (1..=MAX_JOINTS).contains(&n)
        && m.reserved0 == 0
        && finite(&m.q[..n])
        && position_ok(&m.target_position)
        && quat_ok(&m.target_orientation)
        && m.stiffness
            .iter()
            .all(|k| k.is_finite() && (0.0..=STIFFNESS_LIMIT).contains(k))
}

// --- Strategies for whole messages ------------------------------------------

prop_compose! {
    fn gesture_msg()(version in version(), gesture in small_or_any(4), timestamp_ns in timestamp(),
                     hand in small_or_any(1), reserved0 in reserved(), left_wrist in v3(),
                     left_elbow in v3(), right_wrist in v3(), right_elbow in v3(), target in v3())
                     -> GestureMsg {
        GestureMsg { version, gesture, timestamp_ns, hand, reserved0, left_wrist, left_elbow,
                     right_wrist, right_elbow, target }
    }
}

prop_compose! {
    fn markers_msg()(version in version(), count in small_or_any(MAX_MARKERS as u32),
                     timestamp_ns in timestamp(),
                     positions in [v3(), v3(), v3(), v3(), v3(), v3(), v3(), v3()]) -> MarkersMsg {
        MarkersMsg { version, count, timestamp_ns, positions }
    }
}

prop_compose! {
    fn demo_msg()(version in version(), reserved0 in reserved(), timestamp_ns in timestamp(),
                  sequence in any::<u64>(), position in v3(), orientation in quat()) -> DemoPoseMsg {
        DemoPoseMsg { version, reserved0, timestamp_ns, sequence, position, orientation }
    }
}

prop_compose! {
    fn state_msg()(version in version(), phase in small_or_any(6), timestamp_ns in timestamp(),
                   scalars in [float(), float(), float(), float()], tool_position in v3(),
                   desired_position in v3(), force in v3(),
                   counters in [any::<u64>(), any::<u64>(), any::<u64>()]) -> StateMsg {
        StateMsg { version, phase, timestamp_ns, time_s: scalars[0], phi: scalars[1],
                   omega: scalars[2], tool_position, desired_position, force,
                   desired_force: scalars[3], period_index: counters[0],
                   deadline_misses: counters[1], dropped_log_records: counters[2] }
    }
}

prop_compose! {
    fn robot_state_msg()(version in version(), dof in small_or_any(MAX_JOINTS as u32),
                         timestamp_ns in timestamp(), sequence in any::<u64>(), q in v7(),
                         qd in v7(), tool_position in v3(), tool_orientation in quat(),
                         wrench in v6()) -> RobotStateMsg {
        RobotStateMsg { version, dof, timestamp_ns, sequence, q, qd, tool_position,
                        tool_orientation, wrench }
    }
}

fn stiffness() -> impl Strategy<Value = [f64; 6]> {
    prop_oneof![
        3 => [0.0..2000.0f64, 0.0..2000.0f64, 0.0..2000.0f64, 0.0..200.0f64, 0.0..200.0f64, 0.0..200.0f64],
        1 => v6(),
        1 => Just([STIFFNESS_LIMIT * 1.5; 6]),
    ]
}

prop_compose! {
    fn command_msg()(version in version(), mode in small_or_any(1), timestamp_ns in timestamp(),
                     sequence in any::<u64>(), dof in small_or_any(MAX_JOINTS as u32),
                     reserved0 in reserved(), q in v7(), target_position in v3(),
                     target_orientation in quat(), stiffness in stiffness()) -> RobotCommandMsg {
        RobotCommandMsg { version, mode, timestamp_ns, sequence, dof, reserved0, q,
                          target_position, target_orientation, stiffness }
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn gesture_validation_matches_the_rules(m in gesture_msg()) {
        prop_assert_eq!(m.validate(NOW, MAX_AGE).is_ok(), gesture_ok(&m), "{:?}", m);
    }

    #[test]
    fn markers_validation_matches_the_rules(m in markers_msg()) {
        prop_assert_eq!(m.validate(NOW, MAX_AGE).is_ok(), markers_ok(&m), "{:?}", m);
    }

    #[test]
    fn demo_pose_validation_matches_the_rules(m in demo_msg()) {
        prop_assert_eq!(m.validate(NOW, MAX_AGE).is_ok(), demo_ok(&m), "{:?}", m);
    }

    #[test]
    fn state_validation_matches_the_rules(m in state_msg()) {
        prop_assert_eq!(m.validate(NOW, MAX_AGE).is_ok(), state_ok(&m), "{:?}", m);
    }

    #[test]
    fn robot_state_validation_matches_the_rules(m in robot_state_msg()) {
        prop_assert_eq!(m.validate(NOW, MAX_AGE).is_ok(), robot_state_ok(&m), "{:?}", m);
    }

    #[test]
    fn command_validation_matches_the_rules(m in command_msg()) {
        prop_assert_eq!(m.validate(NOW, MAX_AGE).is_ok(), command_ok(&m), "{:?}", m);
    }

    /// Any `now` and `max_age` (including 0 and u64::MAX) never panic.
    #[test]
    fn extreme_clocks_never_panic(m in robot_state_msg(), now in any::<u64>(), age in any::<u64>()) {
        let _ = m.validate(now, age);
        let _ = m.validate(0, 0);
        let _ = m.validate(u64::MAX, u64::MAX);
    }
}

/// Both outcomes must actually occur, or the properties above prove little.
#[test]
fn the_strategies_produce_valid_and_invalid_messages() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::new(config());
    let (mut ok, mut bad) = (0, 0);
    for _ in 0..500 {
        let m = robot_state_msg().new_tree(&mut runner).unwrap().current();
        let g = gesture_msg().new_tree(&mut runner).unwrap().current();
        let c = command_msg().new_tree(&mut runner).unwrap().current();
        for valid in [robot_state_ok(&m), gesture_ok(&g), command_ok(&c)] {
            if valid {
                ok += 1;
            } else {
                bad += 1;
            }
        }
    }
    assert!(ok > 100 && bad > 100, "valid {ok}, invalid {bad}");
}
