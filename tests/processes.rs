//! The daemon as real processes (`perimo run`, `perimo sim-server`) over
//! real iceoryx2 shared memory, at 500 Hz or 1 kHz, linked into one binary:
//! each module below was a test binary of its own and keeps its file. A
//! test takes its module's [`support::group`] first, so that, as before,
//! the real-time tests of one module never run beside another module's.
//! `autotests = false` in Cargo.toml: a new test file is a `mod` here or in
//! `tests/e2e.rs`.

mod support;

mod daemon_external;
mod daemon_sim;
mod fault_daemon;
mod ownership;
mod soak;
