//! A counting global allocator. A test (or benchmark) binary installs it
//!
//! ```ignore
//! #[global_allocator]
//! static A: perimo_test_support::alloc::Counting = perimo_test_support::alloc::Counting;
//! ```
//!
//! and counts the allocations of its own thread ([`allocations`],
//! [`count`]), which the test harness's other threads cannot disturb, or of
//! every thread ([`total_allocations`], for benchmarks).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

/// Counts `alloc`, `alloc_zeroed` and `realloc` calls, per thread and in
/// total, and forwards everything to [`System`].
pub struct Counting;

thread_local! {
    static THREAD: Cell<u64> = const { Cell::new(0) };
}
static TOTAL: AtomicU64 = AtomicU64::new(0);

fn counted() {
    TOTAL.fetch_add(1, Ordering::Relaxed);
    // `try_with`: a thread's own destructors may allocate after its
    // thread-local is gone.
    let _ = THREAD.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every call is forwarded unchanged to the system allocator; the
// counters are a relaxed atomic and a const-initialised thread-local `Cell`,
// neither of which allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        counted();
        // SAFETY: the caller's contract for `alloc`, passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        counted();
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        counted();
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Allocations (reallocations included) of the calling thread so far.
#[must_use]
pub fn allocations() -> u64 {
    THREAD.with(Cell::get)
}

/// Allocations of every thread so far.
#[must_use]
pub fn total_allocations() -> u64 {
    TOTAL.load(Ordering::Relaxed)
}

/// Runs `f` and returns its result with the allocations the calling thread
/// made meanwhile.
pub fn count<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = allocations();
    let r = f();
    (r, allocations() - before)
}
