//! Proves that pushing into (and popping from) the real-time queue
//! allocates nothing: a counting global allocator (installed in `main.rs`)
//! wraps the system one and
//! counts the allocations of the test's own thread (the test harness's
//! other threads may allocate meanwhile, e.g. on a loaded machine).

use perimo_controller::rtqueue::channel;
use perimo_log::{ForceRecord, LogRecord};
use perimo_test_support::alloc::allocations;

#[test]
fn hundred_thousand_pushes_allocate_nothing() {
    let (mut tx, mut rx) = channel::<LogRecord>(1024);
    let rec = |i: u64| {
        LogRecord::Force(ForceRecord {
            timestamp_ns: i,
            measured: [i as f64, 0.0, -1.0],
            desired: [0.0, 0.0, 6.0],
        })
    };
    // Warm up.
    assert!(tx.push(rec(0)));
    assert!(rx.pop().is_some());

    let before = allocations();
    let mut pushed = 0u64;
    let mut popped = 0u64;
    for i in 0..100_000u64 {
        if tx.push(rec(i)) {
            pushed += 1;
        }
        // Drain every 2048 pushes: half the pushes in between hit a full
        // queue, which must not allocate either.
        if i % 2048 == 2047 {
            while rx.pop().is_some() {
                popped += 1;
            }
        }
    }
    let after = allocations();
    assert_eq!(after - before, 0, "push/pop allocated");
    assert!(tx.dropped() > 0, "the full-queue path was not exercised");
    assert_eq!(pushed + tx.dropped(), 100_000);
    assert!(popped <= pushed);
}
