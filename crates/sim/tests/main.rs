//! perimo-sim's integration tests, linked into one binary (one link of
//! rapier instead of seven): each module below was a test binary of its own
//! and keeps its file. `autotests = false` in Cargo.toml: a new test file is
//! a `mod` here.

// The counting allocator of `step_allocates_nothing`; it counts per thread,
// so the other tests running meanwhile do not disturb it.
#[global_allocator]
static A: perimo_test_support::alloc::Counting = perimo_test_support::alloc::Counting;

mod common;
mod contact;
mod control;
mod errors;
mod fk_matches_adapt;
mod human;
mod kinematics;
mod published_arms;
mod rapier_patches;
mod step_allocates_nothing;
mod surfaces;
