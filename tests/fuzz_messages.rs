//! Fuzzing the iceoryx2 messages of `perimo_ipc::msg` at the byte level (the
//! field-level rules are `tests/transport_msg_validation.rs`):
//!
//! - random bytes reinterpreted as each message struct, and valid messages
//!   with random bytes, words and fields overwritten (NaN, ±inf, huge,
//!   subnormal, wrong version, out-of-range enums and counts): `validate`
//!   never panics, a wrong version is always the error reported, and every
//!   message it accepts has finite, in-range values where the receiver
//!   reads them;
//! - the same messages through a real publisher and subscriber: every
//!   invalid sample is rejected and counted, and `latest` never hands one
//!   out;
//! - a running daemon fed only invalid robot states, gestures, markers and
//!   demonstration samples between valid robot states: it counts the
//!   rejected states, takes none of the invalid inputs, and nothing of them
//!   reaches the controller (every published `StateMsg` carries the valid
//!   robot state).

use perimo_adapt::{GestureKind, Hand};
use perimo_controller::Phase;
use perimo_ipc::msg::*;
use perimo_ipc::transport::{Publisher, Subscriber, Transport, TransportConfig};
use perimo_test_support::fuzz::config;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use std::mem::size_of;
use std::time::{Duration, Instant};

use crate::support::*;

/// Names this test crate in scratch directories and service prefixes.
const TAG: &str = "fuzzmsg";

const NOW: u64 = 7_000_000_000_000;
const MAX_AGE: u64 = 200_000_000;

/// `T` from its bytes: every message is plain `u32`/`u64`/`f64` without
/// implicit padding, so every bit pattern is a value.
fn from_bytes<T: Message>(bytes: &[u8]) -> T {
    assert_eq!(bytes.len(), size_of::<T>());
    // SAFETY: the length matches, the read is unaligned, and every bit
    // pattern is a valid value of the plain-number message types.
    unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) }
}

fn to_bytes<T: Message>(m: &T) -> Vec<u8> {
    // SAFETY: a message is `size_of::<T>()` initialised bytes (no padding,
    // pinned by the const assertions in perimo_ipc::msg).
    unsafe { std::slice::from_raw_parts((m as *const T).cast::<u8>(), size_of::<T>()).to_vec() }
}

/// Valid messages of each type at `now`.
fn gesture(now: u64) -> GestureMsg {
    GestureMsg {
        gesture: codes::gesture(GestureKind::TwoFingerPull),
        hand: codes::hand(Hand::Right),
        timestamp_ns: now,
        left_wrist: [0.7, 0.1, 0.3],
        left_elbow: [0.9, 0.2, 0.2],
        right_wrist: [0.6, -0.1, 0.25],
        right_elbow: [0.9, -0.2, 0.2],
        target: [0.55, 0.05, 0.15],
        ..GestureMsg::default()
    }
}

fn markers(now: u64) -> MarkersMsg {
    let mut m = MarkersMsg {
        count: 3,
        timestamp_ns: now,
        ..MarkersMsg::default()
    };
    m.positions[..3].copy_from_slice(&[[0.5, 0.0, 0.2], [0.5, 0.1, 0.2], [0.6, 0.0, 0.1]]);
    m
}

fn demo(now: u64) -> DemoPoseMsg {
    DemoPoseMsg {
        timestamp_ns: now,
        sequence: 3,
        position: [0.55, 0.02, 0.18],
        orientation: [1.0, 0.0, 0.0, 0.0],
        ..DemoPoseMsg::default()
    }
}

fn state(now: u64) -> StateMsg {
    StateMsg {
        phase: codes::phase(Phase::Adapt),
        timestamp_ns: now,
        time_s: 12.0,
        phi: 1.0,
        omega: 5.0,
        tool_position: [0.55, 0.0, 0.15],
        desired_position: [0.55, 0.0, 0.14],
        force: [0.0, 0.0, 6.0],
        desired_force: 6.0,
        ..StateMsg::default()
    }
}

fn robot_state(now: u64) -> RobotStateMsg {
    RobotStateMsg {
        timestamp_ns: now,
        sequence: 9,
        q: [0.1, 0.5, 0.0, -1.2, 0.0, 0.6, 0.0],
        tool_position: [0.55, 0.0, 0.2],
        tool_orientation: [1.0, 0.0, 0.0, 0.0],
        wrench: [0.1, -0.1, 5.0, 0.0, 0.01, 0.0],
        ..RobotStateMsg::default()
    }
}

fn command(now: u64) -> RobotCommandMsg {
    RobotCommandMsg {
        mode: CommandMode::CartesianImpedance as u32,
        timestamp_ns: now,
        target_position: [0.55, 0.0, 0.14],
        target_orientation: [1.0, 0.0, 0.0, 0.0],
        stiffness: [2000.0, 2000.0, 2000.0, 150.0, 150.0, 150.0],
        ..RobotCommandMsg::default()
    }
}

// --- What a receiver relies on once `validate` said yes ----------------------

fn pos_ok(p: &[f64; 3]) -> bool {
    p.iter()
        .all(|v| v.is_finite() && v.abs() <= POSITION_LIMIT_M)
}

fn quat_ok(q: &[f64; 4]) -> bool {
    q.iter().all(|v| v.is_finite())
        && (q.iter().map(|c| c * c).sum::<f64>().sqrt() - 1.0).abs() <= QUATERNION_NORM_TOLERANCE
}

fn fresh(t: u64) -> bool {
    t <= NOW + FUTURE_TOLERANCE_NS && NOW.saturating_sub(t) <= MAX_AGE
}

/// The receiver's guarantees for an accepted message (version 1, fresh,
/// known enums, zero padding, and finite, bounded numbers where it reads).
trait Accepted: Message {
    fn usable(&self) -> bool;
    fn version(&self) -> u32;
}

impl Accepted for GestureMsg {
    fn usable(&self) -> bool {
        self.gesture_kind().is_some()
            && self.gesturing_hand().is_some()
            && self.reserved0 == 0
            && [
                self.left_wrist,
                self.left_elbow,
                self.right_wrist,
                self.right_elbow,
                self.target,
            ]
            .iter()
            .all(pos_ok)
    }
    fn version(&self) -> u32 {
        self.version
    }
}

impl Accepted for MarkersMsg {
    fn usable(&self) -> bool {
        self.count as usize <= MAX_MARKERS
            && self.markers().len() == self.count as usize
            && self.markers().iter().all(pos_ok)
    }
    fn version(&self) -> u32 {
        self.version
    }
}

impl Accepted for RestoreMsg {
    fn usable(&self) -> bool {
        self.reserved0 == 0
    }
    fn version(&self) -> u32 {
        self.version
    }
}

impl Accepted for DemoPoseMsg {
    fn usable(&self) -> bool {
        self.reserved0 == 0 && pos_ok(&self.position) && quat_ok(&self.orientation)
    }
    fn version(&self) -> u32 {
        self.version
    }
}

impl Accepted for StateMsg {
    fn usable(&self) -> bool {
        (self.phase == codes::PHASE_IDLE || codes::phase_of(self.phase).is_some())
            && [self.time_s, self.phi, self.omega, self.desired_force]
                .iter()
                .all(|v| v.is_finite())
            && pos_ok(&self.tool_position)
            && pos_ok(&self.desired_position)
            && self.force.iter().all(|v| v.is_finite())
    }
    fn version(&self) -> u32 {
        self.version
    }
}

impl Accepted for RobotStateMsg {
    fn usable(&self) -> bool {
        let n = self.dof as usize;
        (1..=MAX_JOINTS).contains(&n)
            && self.q[..n]
                .iter()
                .chain(&self.qd[..n])
                .all(|v| v.is_finite())
            && pos_ok(&self.tool_position)
            && quat_ok(&self.tool_orientation)
            && self.wrench.iter().all(|v| v.is_finite())
    }
    fn version(&self) -> u32 {
        self.version
    }
}

impl Accepted for RobotCommandMsg {
    fn usable(&self) -> bool {
        let n = self.dof as usize;
        CommandMode::from_u32(self.mode).is_some()
            && (1..=MAX_JOINTS).contains(&n)
            && self.reserved0 == 0
            && self.q[..n].iter().all(|v| v.is_finite())
            && pos_ok(&self.target_position)
            && quat_ok(&self.target_orientation)
            && self
                .stiffness
                .iter()
                .all(|k| k.is_finite() && (0.0..=STIFFNESS_LIMIT).contains(k))
    }
    fn version(&self) -> u32 {
        self.version
    }
}

/// Checks `validate` on one message: no panic, a wrong version is reported
/// as such, an accepted message is usable. Returns whether it was accepted.
fn check<T: Accepted>(m: &T) -> Result<bool, TestCaseError> {
    let r = m.validate(NOW, MAX_AGE);
    if m.version() != MSG_VERSION {
        prop_assert!(
            matches!(r, Err(MsgError::WrongVersion { .. })),
            "version {} gave {r:?}",
            m.version()
        );
    }
    match r {
        Ok(()) => {
            prop_assert!(fresh(m.timestamp_ns()), "{m:?}");
            prop_assert!(m.usable(), "accepted but unusable: {m:?}");
        }
        // The error prints (the daemon logs it) without panicking.
        Err(e) => prop_assert!(!e.to_string().is_empty()),
    }
    Ok(r.is_ok())
}

/// Special values written over an 8-byte word.
fn special_word() -> impl Strategy<Value = [u8; 8]> {
    prop_oneof![
        Just(f64::NAN.to_ne_bytes()),
        Just(f64::INFINITY.to_ne_bytes()),
        Just(f64::NEG_INFINITY.to_ne_bytes()),
        Just(1.0e300f64.to_ne_bytes()),
        Just((-1.0e300f64).to_ne_bytes()),
        Just(f64::MIN_POSITIVE.to_ne_bytes()),
        Just(5e-324f64.to_ne_bytes()),
        Just((-0.0f64).to_ne_bytes()),
        Just(101.0f64.to_ne_bytes()),
        Just(u64::MAX.to_ne_bytes()),
        any::<[u8; 8]>(),
        any::<f64>().prop_map(f64::to_ne_bytes),
    ]
}

/// A valid message's bytes with random damage: bytes flipped, 8-byte words
/// (one f64, or two u32) overwritten with special values, a u32 set.
fn mutate(
    mut bytes: Vec<u8>,
    flips: &[(usize, u8)],
    words: &[(usize, [u8; 8])],
    u32s: &[(usize, u32)],
) -> Vec<u8> {
    let n = bytes.len();
    for &(at, x) in flips {
        bytes[at % n] ^= x;
    }
    for (at, w) in words {
        let at = (at % (n / 8)) * 8;
        bytes[at..at + 8].copy_from_slice(w);
    }
    for &(at, v) in u32s {
        let at = (at % (n / 4)) * 4;
        bytes[at..at + 4].copy_from_slice(&v.to_ne_bytes());
    }
    bytes
}

/// Byte flips, 8-byte words and u32 values to write: the arguments of [`mutate`].
type Damage = (Vec<(usize, u8)>, Vec<(usize, [u8; 8])>, Vec<(usize, u32)>);

fn damage() -> impl Strategy<Value = Damage> {
    (
        prop::collection::vec((any::<usize>(), 1u8..=255), 0..3),
        prop::collection::vec((any::<usize>(), special_word()), 0..3),
        prop::collection::vec(
            (
                any::<usize>(),
                prop_oneof![0u32..10, Just(u32::MAX), any::<u32>()],
            ),
            0..2,
        ),
    )
}

proptest! {
    #![proptest_config(config(256, 0xf022_0001))]

    #[test]
    fn random_bytes_as_any_message_never_panic(bytes in prop::collection::vec(any::<u8>(), 240)) {
        check(&from_bytes::<GestureMsg>(&bytes[..size_of::<GestureMsg>()]))?;
        check(&from_bytes::<MarkersMsg>(&bytes[..size_of::<MarkersMsg>()]))?;
        check(&from_bytes::<RestoreMsg>(&bytes[..size_of::<RestoreMsg>()]))?;
        check(&from_bytes::<DemoPoseMsg>(&bytes[..size_of::<DemoPoseMsg>()]))?;
        check(&from_bytes::<StateMsg>(&bytes[..size_of::<StateMsg>()]))?;
        check(&from_bytes::<RobotStateMsg>(&bytes[..size_of::<RobotStateMsg>()]))?;
        check(&from_bytes::<RobotCommandMsg>(&bytes[..size_of::<RobotCommandMsg>()]))?;
    }

    /// Random bytes after a valid header (version 1, a fresh timestamp): the
    /// checks past the header decide.
    #[test]
    fn random_bodies_never_panic(bytes in prop::collection::vec(any::<u8>(), 240), ahead in 0u64..2 * FUTURE_TOLERANCE_NS) {
        fn header<T: Accepted>(b: &[u8], ts: u64) -> T {
            let mut b = b[..size_of::<T>()].to_vec();
            b[0..4].copy_from_slice(&MSG_VERSION.to_ne_bytes());
            b[8..16].copy_from_slice(&ts.to_ne_bytes());
            from_bytes(&b)
        }
        let ts = NOW - MAX_AGE + ahead;
        check(&header::<GestureMsg>(&bytes, ts))?;
        check(&header::<MarkersMsg>(&bytes, ts))?;
        check(&header::<RestoreMsg>(&bytes, ts))?;
        check(&header::<DemoPoseMsg>(&bytes, ts))?;
        check(&header::<StateMsg>(&bytes, ts))?;
        check(&header::<RobotStateMsg>(&bytes, ts))?;
        check(&header::<RobotCommandMsg>(&bytes, ts))?;
    }

    #[test]
    fn damaged_valid_messages_are_rejected_or_usable((f, w, u) in damage()) {
        let hit = |b: Vec<u8>| mutate(b, &f, &w, &u);
        check(&from_bytes::<GestureMsg>(&hit(to_bytes(&gesture(NOW)))))?;
        check(&from_bytes::<MarkersMsg>(&hit(to_bytes(&markers(NOW)))))?;
        check(&from_bytes::<RestoreMsg>(&hit(to_bytes(&RestoreMsg { timestamp_ns: NOW, sequence: 7, ..RestoreMsg::default() }))))?;
        check(&from_bytes::<DemoPoseMsg>(&hit(to_bytes(&demo(NOW)))))?;
        check(&from_bytes::<StateMsg>(&hit(to_bytes(&state(NOW)))))?;
        check(&from_bytes::<RobotStateMsg>(&hit(to_bytes(&robot_state(NOW)))))?;
        check(&from_bytes::<RobotCommandMsg>(&hit(to_bytes(&command(NOW)))))?;
    }

    #[test]
    fn any_other_version_is_a_version_error(v in any::<u32>().prop_filter("not 1", |v| *v != MSG_VERSION), (f, w, u) in damage()) {
        fn with_version<T: Accepted>(m: T, v: u32, hit: &dyn Fn(Vec<u8>) -> Vec<u8>) -> T {
            let mut b = hit(to_bytes(&m));
            b[0..4].copy_from_slice(&v.to_ne_bytes());
            from_bytes(&b)
        }
        let hit = |b: Vec<u8>| mutate(b, &f, &w, &u);
        for ok in [
            check(&with_version(gesture(NOW), v, &hit))?,
            check(&with_version(markers(NOW), v, &hit))?,
            check(&with_version(demo(NOW), v, &hit))?,
            check(&with_version(state(NOW), v, &hit))?,
            check(&with_version(robot_state(NOW), v, &hit))?,
            check(&with_version(command(NOW), v, &hit))?,
        ] {
            prop_assert!(!ok);
        }
    }
}

#[test]
fn the_valid_messages_are_valid_and_the_damage_reaches_every_check() {
    assert!(check(&gesture(NOW)).unwrap());
    assert!(check(&markers(NOW)).unwrap());
    assert!(check(&demo(NOW)).unwrap());
    assert!(check(&state(NOW)).unwrap());
    assert!(check(&robot_state(NOW)).unwrap());
    assert!(check(&command(NOW)).unwrap());
    // Random damage of the robot state rejects for every reason but one
    // that needs a count (it has only `dof`), and accepts some.
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let mut reasons = std::collections::BTreeSet::new();
    let mut accepted = 0;
    for _ in 0..5000 {
        let word = (
            rng.random_range(0..30usize),
            match rng.random_range(0..4) {
                0 => f64::NAN.to_ne_bytes(),
                1 => 1e300f64.to_ne_bytes(),
                2 => rng.random::<u64>().to_ne_bytes(),
                _ => (rng.random_range(0..12u64)).to_ne_bytes(),
            },
        );
        let b = mutate(to_bytes(&robot_state(NOW)), &[], &[word], &[]);
        match from_bytes::<RobotStateMsg>(&b).validate(NOW, MAX_AGE) {
            Ok(()) => accepted += 1,
            Err(e) => {
                reasons.insert(format!("{:?}", e.reason()));
            }
        }
    }
    assert!(accepted > 0);
    for r in [
        "WrongVersion",
        "NonFinite",
        "OutOfRange",
        "CountOutOfRange",
        "NotUnitQuaternion",
        "Stale",
        "FromTheFuture",
    ] {
        assert!(reasons.contains(r), "{r} never hit: {reasons:?}");
    }
}

// --- Through the transport ---------------------------------------------------

/// Sends damaged copies of `good` one by one; checks the counters and that
/// `latest` returns exactly the valid ones.
fn through_transport<T: Accepted + PartialEq>(
    t: &Transport,
    good: fn(u64) -> T,
    rng: &mut rand::rngs::StdRng,
) {
    let mut publisher: Publisher<T> = t.publisher().unwrap();
    let mut sub: Subscriber<T> = t.subscriber(MAX_AGE).unwrap();
    let (mut sent, mut invalid) = (0u64, 0u64);
    for k in 0..256 {
        let now = monotonic_now_ns();
        let flips: Vec<(usize, u8)> = (0..rng.random_range(0..3))
            .map(|_| (rng.random::<u32>() as usize, rng.random_range(1..=255)))
            .collect();
        let words: Vec<(usize, [u8; 8])> = (0..rng.random_range(0..2))
            .map(|_| {
                let w = match rng.random_range(0..3) {
                    0 => f64::NAN.to_ne_bytes(),
                    1 => f64::INFINITY.to_ne_bytes(),
                    _ => rng.random::<[u8; 8]>(),
                };
                (rng.random::<u32>() as usize, w)
            })
            .collect();
        let m: T = from_bytes(&mutate(to_bytes(&good(now)), &flips, &words, &[]));
        let valid = m.validate(now, MAX_AGE).is_ok();
        publisher.publish(&m).unwrap();
        sent += 1;
        invalid += u64::from(!valid);
        let got = sub.latest(now);
        if valid {
            assert_eq!(got.map(|g| to_bytes(&g)), Some(to_bytes(&m)), "case {k}");
        } else {
            assert!(got.is_none(), "case {k}: an invalid message came out");
        }
    }
    let c = sub.counters();
    assert_eq!(c.received, sent);
    assert_eq!(c.rejected + c.stale, invalid);
    assert_eq!(c.by_reason.iter().sum::<u64>(), invalid);
    assert!(
        invalid > 50 && invalid < sent,
        "{invalid} of {sent} invalid"
    );
}

#[test]
fn damaged_messages_through_shared_memory_are_rejected_and_counted() {
    let p = prefix(TAG, "transport");
    let t = Transport::new(
        &format!("fuzzmsg-transport-{}", std::process::id()),
        TransportConfig::with_prefix(p),
    )
    .unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(0xf022);
    through_transport(&t, gesture, &mut rng);
    through_transport(&t, markers, &mut rng);
    through_transport(&t, demo, &mut rng);
    through_transport(&t, state, &mut rng);
    through_transport(&t, robot_state, &mut rng);
    through_transport(&t, command, &mut rng);
}

// --- Into a running daemon ---------------------------------------------------

/// A damaged copy of `m` that `validate` rejects at `now` (not for age).
fn invalid_copy<T: Accepted>(m: T, now: u64, rng: &mut rand::rngs::StdRng) -> T {
    loop {
        let words = [(
            rng.random_range(1..size_of::<T>() / 8),
            match rng.random_range(0..4) {
                0 => f64::NAN.to_ne_bytes(),
                1 => f64::NEG_INFINITY.to_ne_bytes(),
                2 => 1e300f64.to_ne_bytes(),
                _ => rng.random::<[u8; 8]>(),
            },
        )];
        let flips = [(
            rng.random_range(16..size_of::<T>()),
            rng.random_range(1..=255u8),
        )];
        let x: T = from_bytes(&mutate(to_bytes(&m), &flips, &words, &[]));
        if matches!(
            x.validate(now, MAX_AGE),
            Err(e) if !matches!(e.reason(), RejectReason::Stale | RejectReason::FromTheFuture)
        ) {
            return x;
        }
    }
}

#[test]
fn a_daemon_fed_invalid_inputs_counts_them_and_never_uses_them() {
    let dir = scratch(TAG, "daemon");
    let p = prefix(TAG, "daemon");
    let cfg = write_config(
        &dir,
        &p,
        &[
            ("driver", "driver = \"external\"".into()),
            ("source", "source = \"external\"".into()),
            // This test is about the inputs, not the driver's timing.
            ("robot_timeout_ms", "robot_timeout_ms = 2000.0".into()),
        ],
    );
    let t = Transport::new(
        &format!("fuzzmsg-daemon-tx-{}", std::process::id()),
        TransportConfig::with_prefix(p.clone()),
    )
    .unwrap();
    let mut robot: Publisher<RobotStateMsg> = t.publisher().unwrap();
    let mut gestures: Publisher<GestureMsg> = t.publisher().unwrap();
    let mut marker_pub: Publisher<MarkersMsg> = t.publisher().unwrap();
    let mut demo_pub: Publisher<DemoPoseMsg> = t.publisher().unwrap();
    let (_ts, mut states) = state_subscriber(TAG, "daemon", &p);
    let mut run = spawn_run(&dir, &cfg, None);
    let mut rng = rand::rngs::StdRng::seed_from_u64(0xdae);
    let good = robot_state(0).tool_position;
    let (mut invalid_sent, mut seen_states) = (0u64, 0u64);
    let start = Instant::now();
    let mut seq = 0;
    while start.elapsed() < Duration::from_secs(3) || seen_states < 100 {
        assert!(start.elapsed() < Duration::from_secs(30), "no daemon state");
        let now = monotonic_now_ns();
        let valid = RobotStateMsg {
            sequence: seq,
            ..robot_state(now)
        };
        seq += 1;
        robot.publish(&valid).unwrap();
        robot.publish(&invalid_copy(valid, now, &mut rng)).unwrap();
        invalid_sent += 1;
        gestures
            .publish(&invalid_copy(gesture(now), now, &mut rng))
            .unwrap();
        marker_pub
            .publish(&invalid_copy(markers(now), now, &mut rng))
            .unwrap();
        demo_pub
            .publish(&invalid_copy(demo(now), now, &mut rng))
            .unwrap();
        // The daemon's state: only ever the valid robot's, never NaN.
        while let Some(s) = states.latest(monotonic_now_ns()) {
            if s.phase != codes::PHASE_IDLE {
                seen_states += 1;
                assert_eq!(
                    s.tool_position, good,
                    "an invalid robot state reached the controller"
                );
                assert_eq!(codes::phase_of(s.phase), Some(Phase::Demonstrate));
                assert!(s.desired_position.iter().all(|v| v.is_finite()));
            }
        }
        std::thread::sleep(Duration::from_millis(4));
    }
    run.signal(libc::SIGTERM);
    let status = run.wait_for(Duration::from_secs(15));
    assert!(status.success(), "{status:?}\n{}", outputs(&dir));
    let sm = summary(&dir);
    assert_eq!(sm["hold_reason"], serde_json::Value::Null, "{sm}");
    assert_eq!(sm["gestures_received"], 0, "{sm}");
    assert_eq!(sm["markers_received"], 0, "{sm}");
    assert_eq!(sm["demo_samples"], 0, "{sm}");
    // Every invalid state the daemon took from shared memory was counted
    // (its buffer holds 4 per publisher: a few may be overwritten unread
    // when this machine is loaded).
    let rejected = sm["robot_states_rejected"].as_u64().unwrap();
    assert!(
        rejected <= invalid_sent && rejected as f64 >= 0.8 * invalid_sent as f64,
        "{rejected} rejected of {invalid_sent} sent\n{sm}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
