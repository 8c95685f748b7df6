//! Semantics of the real-time SPSC queue: order, drop counting when full,
//! and a two-thread stress test.

use perimo_controller::rtqueue::channel;

/// A fixed-size record like the controller's log records.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rec {
    seq: u64,
    payload: [f64; 6],
}

#[test]
fn single_thread_fifo_order() {
    let (mut tx, mut rx) = channel::<Rec>(8);
    assert!(rx.is_empty());
    for seq in 0..8 {
        assert!(tx.push(Rec {
            seq,
            payload: [seq as f64; 6]
        }));
    }
    assert_eq!(tx.len(), 8);
    assert_eq!(rx.len(), 8);
    for seq in 0..8 {
        assert_eq!(
            rx.pop(),
            Some(Rec {
                seq,
                payload: [seq as f64; 6]
            })
        );
    }
    assert_eq!(rx.pop(), None);
    assert_eq!(tx.dropped(), 0);
}

#[test]
fn full_queue_drops_new_records_and_counts_them() {
    let (mut tx, mut rx) = channel::<u32>(4);
    for i in 0..4 {
        assert!(tx.push(i));
    }
    for i in 4..10 {
        assert!(!tx.push(i), "push {i} into a full queue must fail");
    }
    assert_eq!(tx.dropped(), 6);
    assert_eq!(rx.dropped(), 6);
    // The oldest records survive; the dropped ones are the new ones.
    assert_eq!(rx.pop(), Some(0));
    assert!(tx.push(100));
    assert_eq!(
        std::iter::from_fn(|| rx.pop()).collect::<Vec<_>>(),
        vec![1, 2, 3, 100]
    );
    assert_eq!(tx.dropped(), 6);
}

#[test]
fn consumer_sees_abandoned_producer() {
    let (tx, rx) = channel::<u8>(2);
    assert!(!rx.is_abandoned());
    drop(tx);
    assert!(rx.is_abandoned());
}

#[test]
fn two_threads_one_million_items_in_order_without_loss() {
    const N: u64 = 1_000_000;
    let (mut tx, mut rx) = channel::<Rec>(1024);
    let producer = std::thread::spawn(move || {
        let mut seq = 0;
        while seq < N {
            // The consumer keeps up, so a full queue is only momentary: retry
            // (the real-time loop would drop instead; here we test order and
            // loss under contention). Each failed attempt is counted.
            if tx.push(Rec {
                seq,
                payload: [seq as f64; 6],
            }) {
                seq += 1;
            } else {
                std::hint::spin_loop();
            }
        }
        tx.dropped()
    });
    let mut expected = 0;
    while expected < N {
        match rx.pop() {
            Some(r) => {
                assert_eq!(r.seq, expected, "out of order");
                assert_eq!(r.payload, [expected as f64; 6], "torn record");
                expected += 1;
            }
            None => std::hint::spin_loop(),
        }
    }
    let failed_attempts = producer.join().unwrap();
    assert_eq!(rx.pop(), None);
    // Every item arrived exactly once; failed attempts were retried, so the
    // drop counter counts attempts, not lost items.
    assert_eq!(expected, N);
    assert_eq!(rx.dropped(), failed_attempts);
}

#[test]
fn producer_that_never_retries_loses_nothing_while_the_consumer_keeps_up() {
    // Like the control loop, the producer never retries: it pushes bursts of
    // at most the capacity and waits (outside the "real-time" part) until the
    // consumer has drained the previous burst. No scheduling assumption: the
    // wait stands for "the consumer keeps up".
    const N: u64 = 1_000_000;
    const CAP: usize = 1024;
    let (mut tx, mut rx) = channel::<u64>(CAP);
    let consumer = std::thread::spawn(move || {
        let mut next = 0u64;
        while next < N {
            match rx.pop() {
                Some(v) => {
                    assert_eq!(v, next, "out of order");
                    next += 1;
                }
                None => std::hint::spin_loop(),
            }
        }
        rx.dropped()
    });
    let mut i = 0u64;
    while i < N {
        while !tx.is_empty() {
            std::thread::yield_now();
        }
        for _ in 0..CAP {
            if i == N {
                break;
            }
            assert!(tx.push(i), "push {i} failed with room in the queue");
            i += 1;
        }
    }
    assert_eq!(consumer.join().unwrap(), 0);
    assert_eq!(tx.dropped(), 0);
}
