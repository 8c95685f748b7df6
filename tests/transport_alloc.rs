//! What the control loop's transport calls allocate after start-up, counted
//! by a counting global allocator around the system one (installed in
//! `main.rs`; this test's thread only):
//!
//! - `Subscriber::latest` allocates nothing, with and without samples;
//! - `Publisher::publish` allocates exactly once per message: iceoryx2 0.10
//!   wraps every loaned sample's shared state in a new `Arc`
//!   (`ChunkMutSharedState::new` in `port/details/chunk_mut_shared_state.rs`),
//!   for every service variant (`ipc`, `ipc_threadsafe`, `local`). This test
//!   pins that fact: if a future iceoryx2 stops allocating, it fails and the
//!   docs of `Publisher::publish` should be updated.

use perimo_ipc::msg::*;
use perimo_ipc::transport::{Transport, TransportConfig};
use perimo_test_support::alloc::allocations;

#[test]
fn publish_and_latest_allocate_nothing_after_start_up() {
    let prefix = format!("perimo/test-alloc-{}", std::process::id());
    let t = Transport::new(
        &format!("alloc-{}", std::process::id()),
        TransportConfig::with_prefix(prefix),
    )
    .unwrap();
    let mut state_pub = t.publisher::<StateMsg>().unwrap();
    let mut state_sub = t.subscriber::<StateMsg>(1_000_000_000).unwrap();
    let mut cmd_pub = t.publisher::<RobotCommandMsg>().unwrap();
    let mut robot_sub = t.subscriber::<RobotStateMsg>(1_000_000_000).unwrap();

    // Warm up: connections between the ports are established lazily.
    for _ in 0..10 {
        let now = monotonic_now_ns();
        state_pub
            .publish(&StateMsg {
                timestamp_ns: now,
                ..Default::default()
            })
            .unwrap();
        let _ = state_sub.latest(now);
        let _ = robot_sub.latest(now);
    }

    let mut publish_allocs = 0;
    let mut latest_allocs = 0;
    let mut received = 0;
    for i in 0..10_000u64 {
        let now = monotonic_now_ns();
        let a = allocations();
        state_pub
            .publish(&StateMsg {
                timestamp_ns: now,
                period_index: i,
                ..Default::default()
            })
            .unwrap();
        cmd_pub
            .publish(&RobotCommandMsg {
                timestamp_ns: now,
                sequence: i,
                ..Default::default()
            })
            .unwrap();
        let b = allocations();
        if state_sub.latest(now).is_some() {
            received += 1;
        }
        let _ = robot_sub.latest(now); // nothing published: the empty path
        let c = allocations();
        publish_allocs += b - a;
        latest_allocs += c - b;
    }
    assert_eq!(received, 10_000);
    assert_eq!(latest_allocs, 0, "Subscriber::latest allocated");
    assert_eq!(
        publish_allocs, 20_000,
        "expected exactly one iceoryx2-internal allocation per publish"
    );
}
