//! Round trips over real iceoryx2 shared memory: every message type across
//! threads and processes, validation counters, late subscribers, and a
//! publisher process killed with SIGKILL.
//!
//! Every test uses its own service prefix so parallel tests never share a
//! service.

use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use perimo_adapt::{GestureKind, Hand};
use perimo_controller::Phase;
use perimo_ipc::msg::*;
use perimo_ipc::transport::*;

const MAX_AGE_NS: u64 = 1_000_000_000;

fn prefix(test: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "perimo/test-{}-{}-{}",
        std::process::id(),
        test,
        N.fetch_add(1, Ordering::Relaxed)
    )
}

fn node_name(test: &str) -> String {
    format!("{test}-{}", std::process::id())
}

/// Polls `sub` until a valid message arrives or `timeout` passes.
fn wait_latest<T: Message>(sub: &mut Subscriber<T>, timeout: Duration) -> Option<T> {
    let end = Instant::now() + timeout;
    while Instant::now() < end {
        if let Some(m) = sub.latest(monotonic_now_ns()) {
            return Some(m);
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    None
}

/// Publishes `make(now)` from another thread with its own node; the message
/// must arrive unchanged.
fn roundtrip_thread<T: Message + PartialEq>(test: &str, make: fn(u64) -> T) {
    let config = TransportConfig::with_prefix(prefix(test));
    let rx_transport = Transport::new(&node_name(&format!("{test}-rx")), config.clone()).unwrap();
    let mut sub = rx_transport.subscriber::<T>(MAX_AGE_NS).unwrap();
    let name = node_name(&format!("{test}-tx"));
    let sent = std::thread::spawn(move || {
        let tx_transport = Transport::new(&name, config).unwrap();
        let mut publisher = tx_transport.publisher::<T>().unwrap();
        let msg = make(monotonic_now_ns());
        publisher.publish(&msg).unwrap();
        assert_eq!(publisher.counters().published, 1);
        // Keep the publisher alive until the subscriber had time to read.
        std::thread::sleep(Duration::from_millis(300));
        msg
    });
    let got = wait_latest(&mut sub, Duration::from_secs(5));
    let sent = sent.join().unwrap();
    assert_eq!(got, Some(sent), "{test}: message changed or lost");
    let c = sub.counters();
    assert_eq!((c.received, c.rejected, c.stale), (1, 0, 0));
}

fn gesture(now: u64) -> GestureMsg {
    GestureMsg {
        gesture: codes::gesture(GestureKind::TwoFingerPull),
        timestamp_ns: now,
        hand: codes::hand(Hand::Right),
        left_wrist: [0.1, 0.2, 0.3],
        left_elbow: [0.4, 0.5, 0.6],
        right_wrist: [-0.1, -0.2, 1.3],
        right_elbow: [-0.4, -0.5, 1.1],
        target: [0.7, 0.0, 0.9],
        ..Default::default()
    }
}

fn markers(now: u64) -> MarkersMsg {
    let mut m = MarkersMsg {
        count: 3,
        timestamp_ns: now,
        ..Default::default()
    };
    for (i, p) in m.positions.iter_mut().take(3).enumerate() {
        *p = [i as f64, 0.5 * i as f64, 1.0];
    }
    m
}

fn demo_pose(now: u64) -> DemoPoseMsg {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    DemoPoseMsg {
        timestamp_ns: now,
        sequence: 42,
        position: [0.5, -0.25, 0.75],
        orientation: [0.0, 0.0, h, h],
        ..Default::default()
    }
}

fn state(now: u64) -> StateMsg {
    StateMsg {
        phase: codes::phase(Phase::Adapt),
        timestamp_ns: now,
        time_s: 12.5,
        phi: 1.25,
        omega: 6.5,
        tool_position: [0.5, 0.0, 0.2],
        desired_position: [0.5, 0.01, 0.19],
        force: [0.1, -0.2, -6.0],
        desired_force: 6.0,
        period_index: 17,
        deadline_misses: 2,
        dropped_log_records: 3,
        ..Default::default()
    }
}

fn robot_state(now: u64) -> RobotStateMsg {
    RobotStateMsg {
        timestamp_ns: now,
        sequence: 9,
        q: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7],
        qd: [-0.1, -0.2, -0.3, -0.4, -0.5, -0.6, -0.7],
        tool_position: [0.4, 0.1, 0.3],
        wrench: [1.0, 2.0, -6.0, 0.1, 0.2, 0.3],
        ..Default::default()
    }
}

fn robot_command(now: u64) -> RobotCommandMsg {
    RobotCommandMsg {
        mode: CommandMode::CartesianImpedance as u32,
        timestamp_ns: now,
        sequence: 10,
        dof: 7,
        q: [0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1],
        target_position: [0.45, 0.05, 0.25],
        stiffness: [1000.0, 1000.0, 500.0, 50.0, 50.0, 50.0],
        ..Default::default()
    }
}

#[test]
fn gesture_roundtrip() {
    roundtrip_thread("gesture", gesture);
}

#[test]
fn markers_roundtrip() {
    roundtrip_thread("markers", markers);
}

#[test]
fn demo_pose_roundtrip() {
    roundtrip_thread("demo", demo_pose);
}

#[test]
fn state_roundtrip() {
    roundtrip_thread("state", state);
}

#[test]
fn robot_state_roundtrip() {
    roundtrip_thread("rstate", robot_state);
}

#[test]
fn robot_command_roundtrip() {
    roundtrip_thread("rcmd", robot_command);
}

#[test]
fn ports_are_send() {
    fn assert_send<T: Send>() {}
    assert_send::<Publisher<GestureMsg>>();
    assert_send::<Subscriber<RobotStateMsg>>();
    assert_send::<Transport>();
}

#[test]
fn service_names_carry_the_prefix() {
    let config = TransportConfig::with_prefix("perimo/instance-7");
    assert_eq!(
        config.service_name::<GestureMsg>(),
        "perimo/instance-7/coach/gesture"
    );
    assert_eq!(
        TransportConfig::default().service_name::<RobotCommandMsg>(),
        "perimo/robot/command"
    );
    assert_eq!(
        TransportConfig::default().service_name::<StateMsg>(),
        "perimo/state"
    );
}

#[test]
fn invalid_and_stale_messages_are_rejected_and_counted() {
    let config = TransportConfig {
        subscriber_buffer_size: 16,
        ..TransportConfig::with_prefix(prefix("invalid"))
    };
    let t = Transport::new(&node_name("invalid"), config).unwrap();
    let mut sub = t.subscriber::<DemoPoseMsg>(MAX_AGE_NS).unwrap();
    let mut publisher = t.publisher::<DemoPoseMsg>().unwrap();
    let now = monotonic_now_ns();
    let good = demo_pose(now);
    let bad = [
        DemoPoseMsg {
            timestamp_ns: now - 2 * MAX_AGE_NS,
            ..good
        },
        DemoPoseMsg { version: 7, ..good },
        DemoPoseMsg {
            position: [f64::NAN, 0.0, 0.0],
            ..good
        },
        DemoPoseMsg {
            orientation: [0.0, 0.0, 0.0, 0.0],
            ..good
        },
        DemoPoseMsg {
            timestamp_ns: now + 10 * FUTURE_TOLERANCE_NS,
            ..good
        },
        DemoPoseMsg {
            reserved0: 1,
            ..good
        },
    ];
    publisher.publish(&good).unwrap();
    for b in &bad {
        publisher.publish(b).unwrap();
    }
    // The valid message came first, the invalid ones after: latest() still
    // returns the valid one.
    assert_eq!(sub.latest(now), Some(good));
    let c = sub.counters();
    assert_eq!(c.received, 7);
    assert_eq!(c.stale, 1);
    assert_eq!(c.rejected, 5);
    assert_eq!(c.rejected_for(RejectReason::Stale), 1);
    assert_eq!(c.rejected_for(RejectReason::WrongVersion), 1);
    assert_eq!(c.rejected_for(RejectReason::NonFinite), 1);
    assert_eq!(c.rejected_for(RejectReason::NotUnitQuaternion), 1);
    assert_eq!(c.rejected_for(RejectReason::FromTheFuture), 1);
    assert_eq!(c.rejected_for(RejectReason::ReservedNonZero), 1);
    // Only invalid messages: nothing is returned.
    for b in &bad {
        publisher.publish(b).unwrap();
    }
    assert_eq!(sub.latest(now), None);
    assert_eq!(sub.counters().received, 13);
    assert_eq!(sub.latest(now), None);
}

#[test]
fn latest_returns_the_newest_of_several() {
    let config = TransportConfig {
        subscriber_buffer_size: 8,
        ..TransportConfig::with_prefix(prefix("newest"))
    };
    let t = Transport::new(&node_name("newest"), config).unwrap();
    let mut sub = t.subscriber::<GestureMsg>(MAX_AGE_NS).unwrap();
    let mut publisher = t.publisher::<GestureMsg>().unwrap();
    let now = monotonic_now_ns();
    for k in 0..3u64 {
        let mut g = gesture(now - 1000 * (3 - k));
        g.target = [k as f64, 0.0, 0.0];
        publisher.publish(&g).unwrap();
    }
    let got = sub.latest(now).unwrap();
    assert_eq!(got.target, [2.0, 0.0, 0.0]);
    assert_eq!(sub.counters().superseded, 2);
    assert_eq!(sub.latest(now), None, "drained: nothing new");
}

#[test]
fn subscriber_created_after_the_publisher_receives() {
    let config = TransportConfig::with_prefix(prefix("late"));
    let t = Transport::new(&node_name("late"), config).unwrap();
    let mut publisher = t.publisher::<StateMsg>().unwrap();
    // Publishing with nobody listening neither blocks nor fails.
    publisher.publish(&state(monotonic_now_ns())).unwrap();
    let mut sub = t.subscriber::<StateMsg>(MAX_AGE_NS).unwrap();
    // history_size is 0: what was sent before is not replayed.
    assert_eq!(sub.latest(monotonic_now_ns()), None);
    let msg = state(monotonic_now_ns());
    publisher.publish(&msg).unwrap();
    assert_eq!(sub.latest(monotonic_now_ns()), Some(msg));
    assert_eq!(publisher.counters().published, 2);
}

#[test]
fn publishing_to_a_subscriber_that_never_reads_does_not_block() {
    let config = TransportConfig::with_prefix(prefix("full"));
    let t = Transport::new(&node_name("full"), config).unwrap();
    let _sub = t.subscriber::<StateMsg>(MAX_AGE_NS).unwrap();
    let mut publisher = t.publisher::<StateMsg>().unwrap();
    let start = Instant::now();
    for _ in 0..1000 {
        publisher.publish(&state(monotonic_now_ns())).unwrap();
    }
    // 1000 publishes into a buffer of 4: the oldest are overwritten.
    assert_eq!(publisher.counters().published, 1000);
    assert!(start.elapsed() < Duration::from_secs(5));
}

#[test]
fn mismatched_type_on_the_same_service_is_refused() {
    // A service exists for GestureMsg; opening it as another type must fail
    // (iceoryx2 compares type name, size and alignment).
    use iceoryx2::prelude::ZeroCopySend;
    #[derive(Debug, Clone, Copy, ZeroCopySend)]
    #[type_name("perimo::NotAGesture")]
    #[repr(C)]
    struct Other {
        a: u64,
    }
    impl Message for Other {
        const SERVICE: &'static str = "coach/gesture";
        const TYPE_NAME: &'static str = "perimo::NotAGesture";
        fn timestamp_ns(&self) -> u64 {
            self.a
        }
        fn validate(&self, _: u64, _: u64) -> Result<(), MsgError> {
            Ok(())
        }
    }
    let config = TransportConfig::with_prefix(prefix("mismatch"));
    let t = Transport::new(&node_name("mismatch"), config).unwrap();
    let _sub = t.subscriber::<GestureMsg>(MAX_AGE_NS).unwrap();
    let err = t.subscriber::<Other>(MAX_AGE_NS).unwrap_err();
    assert!(
        matches!(err, TransportError::Service { .. }),
        "unexpected {err:?}"
    );
}

// ---------------------------------------------------------------------------
// Other processes
// ---------------------------------------------------------------------------

const CHILD_PREFIX: &str = "PERIMO_TEST_CHILD_PREFIX";
const CHILD_NODE: &str = "PERIMO_TEST_CHILD_NODE";
const CHILD_COUNT: &str = "PERIMO_TEST_CHILD_COUNT";

/// Not a test of its own: the body of the child publisher process, run by
/// the tests below as `<this test binary> --exact child_publisher` with the
/// environment variables set. Without them it returns at once.
#[test]
fn child_publisher() {
    let (Ok(prefix), Ok(node)) = (std::env::var(CHILD_PREFIX), std::env::var(CHILD_NODE)) else {
        return;
    };
    let count: u64 = std::env::var(CHILD_COUNT)
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(u64::MAX);
    let t = Transport::new(
        &node,
        TransportConfig {
            max_publishers: 1,
            ..TransportConfig::with_prefix(prefix)
        },
    )
    .unwrap();
    let mut publisher = t.publisher::<RobotStateMsg>().unwrap();
    println!("CHILD READY");
    let mut seq = 0;
    while seq < count {
        let mut m = robot_state(monotonic_now_ns());
        m.sequence = seq;
        let _ = publisher.publish(&m);
        seq += 1;
        std::thread::sleep(Duration::from_millis(2));
    }
    // Finite runs linger so the parent can read the last messages.
    std::thread::sleep(Duration::from_millis(500));
}

fn spawn_child(prefix: &str, node: &str, count: Option<u64>) -> std::process::Child {
    let mut cmd = Command::new(std::env::current_exe().unwrap());
    cmd.args([
        "--exact",
        // The test's name in the merged binary (tests/e2e.rs).
        "transport_roundtrip::child_publisher",
        "--nocapture",
        "--test-threads=1",
    ])
    .env(CHILD_PREFIX, prefix)
    .env(CHILD_NODE, node)
    .stdout(Stdio::null())
    .stderr(Stdio::null());
    if let Some(c) = count {
        cmd.env(CHILD_COUNT, c.to_string());
    }
    cmd.spawn().unwrap()
}

#[test]
fn robot_state_from_another_process() {
    let p = prefix("proc");
    let config = TransportConfig {
        max_publishers: 1,
        ..TransportConfig::with_prefix(p.clone())
    };
    let t = Transport::new(&node_name("proc-rx"), config).unwrap();
    let mut sub = t.subscriber::<RobotStateMsg>(MAX_AGE_NS).unwrap();
    let mut child = spawn_child(&p, &node_name("proc-tx"), Some(50));
    let got = wait_latest(&mut sub, Duration::from_secs(10)).expect("nothing from the child");
    assert_eq!(got.q, robot_state(0).q);
    assert_eq!(got.wrench, robot_state(0).wrench);
    assert!(child.wait().unwrap().success());
}

#[test]
fn a_killed_publisher_never_stalls_the_subscriber_and_its_slot_is_reclaimed() {
    let p = prefix("kill");
    let config = TransportConfig {
        max_publishers: 1,
        ..TransportConfig::with_prefix(p.clone())
    };
    let t = Transport::new(&node_name("kill-rx"), config.clone()).unwrap();
    let mut sub = t.subscriber::<RobotStateMsg>(MAX_AGE_NS).unwrap();
    let child_node = node_name("kill-tx");
    let mut child = spawn_child(&p, &child_node, None);

    // The child publishes every 2 ms; see its sequence advance.
    let first = wait_latest(&mut sub, Duration::from_secs(10)).expect("nothing from the child");
    std::thread::sleep(Duration::from_millis(50));
    let second = wait_latest(&mut sub, Duration::from_secs(2)).expect("child stopped early");
    assert!(second.sequence > first.sequence);

    child.kill().unwrap(); // SIGKILL: no cleanup in the child
    child.wait().unwrap();

    // Polling after the publisher died returns at once, every time.
    let mut worst = Duration::ZERO;
    for _ in 0..100 {
        let start = Instant::now();
        let _ = sub.latest(monotonic_now_ns());
        worst = worst.max(start.elapsed());
    }
    assert!(worst < Duration::from_millis(50), "latest() took {worst:?}");
    std::thread::sleep(Duration::from_millis(20));
    assert_eq!(sub.latest(monotonic_now_ns()), None);

    // The dead node is removed by the cleanup (or was already removed by a
    // node another test created meanwhile: iceoryx2 cleans up on creation).
    // The cleanup covers every dead node on the machine, so a failure may
    // be another test's node racing another cleanup (seen twice in the
    // merged binary, `failed == 1`, once with no other suite running):
    // what is asserted is this node, gone after at most a few attempts.
    for attempt in 1.. {
        let report = t.cleanup_dead_nodes();
        if t.dead_nodes_named(&child_node) == 0 {
            break;
        }
        assert!(
            attempt < 5,
            "the dead publisher's node is still listed after {attempt} cleanups ({report:?})"
        );
        std::thread::sleep(Duration::from_millis(20));
    }

    // The single publisher slot is free again: a new publisher connects and
    // reaches the old subscriber.
    let t2 = Transport::new(&node_name("kill-tx2"), config).unwrap();
    let mut publisher = t2.publisher::<RobotStateMsg>().unwrap();
    let msg = robot_state(monotonic_now_ns());
    publisher.publish(&msg).unwrap();
    assert_eq!(wait_latest(&mut sub, Duration::from_secs(2)), Some(msg));
}
