//! A bounded, lock-free, single-producer single-consumer ring buffer from
//! the real-time control loop to a non-real-time thread.
//!
//! [`channel`] allocates the ring once; after that [`Producer::push`] never
//! blocks, never allocates and never makes a system call: when the ring is
//! full it drops the record and counts it ([`Producer::dropped`]). Records are
//! `Copy` (fixed-size, no heap data), so a dropped or never-read record needs
//! no destructor.
//!
//! The ring is the classic Lamport queue with monotonically increasing
//! indices: the producer owns `tail`, the consumer owns `head`; each side
//! publishes its index with `Release` and reads the other's with `Acquire`,
//! and keeps a cached copy of the other index so that the fast path touches
//! only its own cache line.
//!
//! # Example
//!
//! ```
//! let (mut tx, mut rx) = perimo_controller::rtqueue::channel::<u64>(2);
//! assert!(tx.push(1));
//! assert!(tx.push(2));
//! assert!(!tx.push(3)); // full: dropped and counted
//! assert_eq!(tx.dropped(), 1);
//! assert_eq!(rx.pop(), Some(1));
//! assert_eq!(rx.pop(), Some(2));
//! assert_eq!(rx.pop(), None);
//! ```

use core::cell::UnsafeCell;
use core::mem::MaybeUninit;
use core::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;

/// Keeps the producer's and the consumer's indices on separate cache lines
/// (128 bytes covers adjacent-line prefetching on x86 and Apple M-series).
#[repr(align(128))]
struct CachePadded<T>(T);

struct Shared<T> {
    /// Next slot the consumer reads; written only by the consumer.
    head: CachePadded<AtomicUsize>,
    /// Next slot the producer writes; written only by the producer.
    tail: CachePadded<AtomicUsize>,
    /// Records the producer dropped because the ring was full.
    dropped: CachePadded<AtomicU64>,
    /// `capacity - 1`; the capacity is a power of two.
    mask: usize,
    slots: Box<[UnsafeCell<MaybeUninit<T>>]>,
}

// SAFETY: a slot is written only by the producer while it is outside
// [head, tail) and read only by the consumer while it is inside; the
// Release/Acquire pairs on `tail` and `head` order those accesses. `T: Send`
// because values move from the producer's thread to the consumer's.
unsafe impl<T: Send> Sync for Shared<T> {}
// SAFETY: as above; the shared state itself holds only atomics and slots.
unsafe impl<T: Send> Send for Shared<T> {}

impl<T> Shared<T> {
    fn capacity(&self) -> usize {
        self.mask + 1
    }
}

/// The sending half, owned by the real-time thread.
pub struct Producer<T> {
    shared: Arc<Shared<T>>,
    tail: usize,
    cached_head: usize,
}

/// The receiving half, owned by the non-real-time thread.
pub struct Consumer<T> {
    shared: Arc<Shared<T>>,
    head: usize,
    cached_tail: usize,
}

/// Creates a ring holding at least `capacity` records (rounded up to a power
/// of two, minimum 1). This is the only call that allocates.
///
/// # Panics
///
/// If the rounded capacity overflows `usize`.
#[must_use]
pub fn channel<T: Copy + Send>(capacity: usize) -> (Producer<T>, Consumer<T>) {
    let capacity = capacity
        .max(1)
        .checked_next_power_of_two()
        .expect("rtqueue capacity overflows usize");
    let slots = (0..capacity)
        .map(|_| UnsafeCell::new(MaybeUninit::uninit()))
        .collect::<Vec<_>>()
        .into_boxed_slice();
    let shared = Arc::new(Shared {
        head: CachePadded(AtomicUsize::new(0)),
        tail: CachePadded(AtomicUsize::new(0)),
        dropped: CachePadded(AtomicU64::new(0)),
        mask: capacity - 1,
        slots,
    });
    (
        Producer {
            shared: Arc::clone(&shared),
            tail: 0,
            cached_head: 0,
        },
        Consumer {
            shared,
            head: 0,
            cached_tail: 0,
        },
    )
}

impl<T: Copy + Send> Producer<T> {
    /// Appends `value` if there is room and returns `true`; otherwise drops
    /// it, increments [`dropped`](Self::dropped) and returns `false`. Never
    /// blocks, never allocates.
    pub fn push(&mut self, value: T) -> bool {
        let capacity = self.shared.capacity();
        if self.tail.wrapping_sub(self.cached_head) >= capacity {
            self.cached_head = self.shared.head.0.load(Ordering::Acquire);
            if self.tail.wrapping_sub(self.cached_head) >= capacity {
                self.shared.dropped.0.fetch_add(1, Ordering::Relaxed);
                return false;
            }
        }
        let slot = &self.shared.slots[self.tail & self.shared.mask];
        // SAFETY: the slot index is outside [head, tail): the consumer does
        // not read it until the Release store below publishes it.
        unsafe {
            (*slot.get()).write(value);
        }
        self.tail = self.tail.wrapping_add(1);
        self.shared.tail.0.store(self.tail, Ordering::Release);
        true
    }

    /// Number of records dropped because the ring was full, since creation.
    #[must_use]
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.0.load(Ordering::Relaxed)
    }

    /// Capacity of the ring (a power of two).
    #[must_use]
    pub fn capacity(&self) -> usize {
        self.shared.capacity()
    }

    /// Records currently queued (exact for the producer's own pushes, a lower
    /// bound on free space).
    #[must_use]
    pub fn len(&self) -> usize {
        self.tail
            .wrapping_sub(self.shared.head.0.load(Ordering::Acquire))
    }

    /// Whether the ring is currently empty.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl<T: Copy + Send> Consumer<T> {
    /// Removes and returns the oldest record, or `None` if the ring is empty.
    pub fn pop(&mut self) -> Option<T> {
        if self.head == self.cached_tail {
            self.cached_tail = self.shared.tail.0.load(Ordering::Acquire);
            if self.head == self.cached_tail {
                return None;
            }
        }
        let slot = &self.shared.slots[self.head & self.shared.mask];
        // SAFETY: head < tail, so the producer wrote this slot and published
        // it with the Release store the Acquire load above synchronised with;
        // it will not overwrite it before the Release store of `head` below.
        let value = unsafe { (*slot.get()).assume_init_read() };
        self.head = self.head.wrapping_add(1);
        self.shared.head.0.store(self.head, Ordering::Release);
        Some(value)
    }

    /// Number of records the producer dropped because the ring was full.
    #[must_use]
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.0.load(Ordering::Relaxed)
    }

    /// Capacity of the ring (a power of two).
    #[must_use]
    pub fn capacity(&self) -> usize {
        self.shared.capacity()
    }

    /// Records currently queued (a lower bound: the producer may be adding).
    #[must_use]
    pub fn len(&self) -> usize {
        self.shared
            .tail
            .0
            .load(Ordering::Acquire)
            .wrapping_sub(self.head)
    }

    /// Whether the ring is currently empty.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether the producer has been dropped (nothing more will arrive once
    /// the ring is drained).
    #[must_use]
    pub fn is_abandoned(&self) -> bool {
        Arc::strong_count(&self.shared) == 1
    }
}

impl<T> core::fmt::Debug for Producer<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Producer")
            .field("capacity", &self.shared.capacity())
            .field("tail", &self.tail)
            .field("dropped", &self.shared.dropped.0.load(Ordering::Relaxed))
            .finish()
    }
}

impl<T> core::fmt::Debug for Consumer<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Consumer")
            .field("capacity", &self.shared.capacity())
            .field("head", &self.head)
            .field("dropped", &self.shared.dropped.0.load(Ordering::Relaxed))
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capacity_rounds_up_to_a_power_of_two() {
        let (tx, rx) = channel::<u8>(5);
        assert_eq!(tx.capacity(), 8);
        assert_eq!(rx.capacity(), 8);
        let (tx, _rx) = channel::<u8>(0);
        assert_eq!(tx.capacity(), 1);
    }

    #[test]
    fn indices_wrap_around_the_ring_many_times() {
        let (mut tx, mut rx) = channel::<u32>(4);
        for i in 0..1000 {
            assert!(tx.push(i));
            assert!(tx.push(i + 1));
            assert_eq!(rx.pop(), Some(i));
            assert_eq!(rx.pop(), Some(i + 1));
            assert_eq!(rx.pop(), None);
        }
        assert_eq!(tx.dropped(), 0);
    }
}
