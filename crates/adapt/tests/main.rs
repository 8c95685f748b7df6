//! perimo-adapt's integration tests, linked into one binary (one link
//! instead of ten): each module below was a test binary of its own and keeps
//! its file. `autotests = false` in Cargo.toml: a new test file is a `mod`
//! here.

// The counting allocator of the `alloc_*` tests; it counts per thread, so
// the other tests running meanwhile do not disturb them.
#[global_allocator]
static A: perimo_test_support::alloc::Counting = perimo_test_support::alloc::Counting;

mod alloc_kinematics;
mod alloc_laws;
mod approach;
mod coaching;
mod fig2_experiment;
mod kinematics_errors;
mod kinematics_fk;
mod kinematics_ik;
mod kinematics_jacobian;
mod kinematics_proptest;
mod kinematics_support;
mod laws;
