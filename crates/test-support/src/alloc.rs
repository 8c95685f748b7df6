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
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Counts `alloc`, `alloc_zeroed` and `realloc` calls, per thread and in
/// total, and forwards everything to [`System`].
pub struct Counting;

thread_local! {
    static THREAD: Cell<u64> = const { Cell::new(0) };
    // Set while this thread prints a trace (or runs `untraced`): printing
    // allocates, and must not trace itself.
    static QUIET: Cell<bool> = const { Cell::new(false) };
}
static TOTAL: AtomicU64 = AtomicU64::new(0);
static TRACING: AtomicBool = AtomicBool::new(false);

fn counted(size: usize) {
    TOTAL.fetch_add(1, Ordering::Relaxed);
    // `try_with`: a thread's own destructors may allocate after its
    // thread-local is gone.
    let _ = THREAD.try_with(|c| c.set(c.get() + 1));
    if TRACING.load(Ordering::Relaxed) {
        trace(size);
    }
}

fn trace(size: usize) {
    let _ = QUIET.try_with(|quiet| {
        if !quiet.get() {
            quiet.set(true);
            let bt = std::backtrace::Backtrace::force_capture();
            eprintln!("=== allocation of {size} bytes\n{bt}");
            quiet.set(false);
        }
    });
}

// SAFETY: every call is forwarded unchanged to the system allocator; the
// counters are a relaxed atomic and a const-initialised thread-local `Cell`,
// neither of which allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        counted(layout.size());
        // SAFETY: the caller's contract for `alloc`, passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        counted(layout.size());
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        counted(new_size);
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

/// While `on`, every allocation (of any thread) prints its size and
/// backtrace on stderr.
pub fn set_tracing(on: bool) {
    TRACING.store(on, Ordering::Relaxed);
}

/// Runs `f` without tracing its allocations on this thread (e.g. to print
/// a marker between traces).
pub fn untraced<R>(f: impl FnOnce() -> R) -> R {
    let was = QUIET.with(|q| q.replace(true));
    let r = f();
    QUIET.with(|q| q.set(was));
    r
}
