//! The end-to-end tests that run in this process (the controller, the
//! simulator, files, messages over shared memory; a few start a child
//! process), linked into one binary: each module below was a test binary of
//! its own and keeps its file. The daemon's real-time process tests are
//! `tests/processes.rs`. `autotests = false` in Cargo.toml: a new test file
//! is a `mod` here or there.

// The counting allocator of the `*_alloc` tests; it counts per thread, so
// the other tests running meanwhile do not disturb them.
#[global_allocator]
static A: perimo_test_support::alloc::Counting = perimo_test_support::alloc::Counting;

mod support;

mod cli_exits;
mod config_file;
mod controller_alloc;
mod controller_restore;
mod controller_safety;
mod fault_sim;
mod fuzz_config_skill;
mod fuzz_messages;
mod fuzz_urdf;
mod joint_space;
mod mcap_crash;
mod mcap_roundtrip;
mod python_ctypes_layout;
mod rtqueue_alloc;
mod rtqueue_semantics;
mod sweep;
mod transport_alloc;
mod transport_msg_validation;
mod transport_roundtrip;
mod wipe_scenarios;
