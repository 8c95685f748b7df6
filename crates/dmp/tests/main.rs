//! perimo-dmp's integration tests, linked into one binary (one link instead
//! of eight): each module below was a test binary of its own and keeps its
//! file. `autotests = false` in Cargo.toml: a new test file is a `mod` here.

// The counting allocator of `alloc_free`; it counts per thread, so the
// other tests running meanwhile do not disturb it.
#[global_allocator]
static A: perimo_test_support::alloc::Counting = perimo_test_support::alloc::Counting;

mod alloc_free;
mod common;
mod fuzz_files;
mod learning;
mod lock_time;
mod oscillator;
mod properties;
mod regression_and_dmp;
mod skill_files;
mod vectorised;
