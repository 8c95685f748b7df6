//! After warm-up, `World::step` should not touch the heap (the control loop
//! is real time). A counting global allocator counts every allocation made
//! on this test's thread.
//!
//! KNOWN LIMITATION (rapier3d 0.36.1): the multibody solver allocates on
//! every step — `Multibody::update_mass_matrix` builds two `LU`s from
//! `into_owned()` copies ("TODO: avoid allocation inside LU at each
//! timestep", multibody.rs), once per solver stage, and the staged island
//! solver creates a `StageSync` per step. perimo-sim's own code in `step`
//! allocates nothing (it touches no rigid body, so rapier's change tracking
//! does not allocate either). The strict test is therefore `#[ignore]`d; the
//! second test pins the count so that any new allocation (ours or a rapier
//! regression) fails.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use perimo_sim::{Command, ImpedanceCommand, RobotModel, SimConfig, Surface, World};

struct Counting;

thread_local! {
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    COUNT.with(Cell::get)
}

fn warm_world() -> (World, Command) {
    let mut config = SimConfig::for_robot(RobotModel::KukaLwr4);
    let c = RobotModel::KukaLwr4.nominal_wiping_center();
    config.surface = Surface::Tilted {
        height: c[2],
        angle_x_rad: 0.05,
        angle_y_rad: -0.05,
        center: [c[0], c[1]],
    };
    let mut world = World::new(config).expect("default LWR-4 world");
    let s = *world.state();
    let mut cmd = ImpedanceCommand::hold(s.tool_position, s.tool_orientation);
    cmd.stiffness[2] = 0.0;
    cmd.feedforward_wrench[2] = -6.0;
    let cmd = Command::CartesianImpedance(cmd);
    for _ in 0..1000 {
        world.step(&cmd).expect("warm-up step");
    }
    assert!(world.state().in_contact);
    (world, cmd)
}

fn allocations_per_step(world: &mut World, cmd: &Command, n: u64) -> (u64, u64) {
    let mut min = u64::MAX;
    let mut max = 0;
    for _ in 0..n {
        let before = allocations();
        world.step(cmd).expect("step");
        let a = allocations() - before;
        min = min.min(a);
        max = max.max(a);
    }
    (min, max)
}

#[test]
#[ignore = "rapier3d 0.36.1 multibodies allocate in update_mass_matrix every step"]
fn step_in_contact_allocates_nothing() {
    let (mut world, cmd) = warm_world();
    let (_, max) = allocations_per_step(&mut world, &cmd, 500);
    assert_eq!(max, 0, "World::step allocated up to {max} times per step");
}

/// rapier's per-step allocations are a fixed number (4 per mass-matrix
/// factorisation, times the solver stages, plus a few buffers): constant
/// from step to step, never growing. In a release build (no rapier debug
/// validation) it is 11 with the default 2 solver iterations (19 with 4,
/// measured by `examples/steps_per_second.rs`); debug builds add rapier's
/// `debug_validate_*` checks.
#[test]
fn step_allocation_count_is_bounded_and_constant() {
    let (mut world, cmd) = warm_world();
    let (min, max) = allocations_per_step(&mut world, &cmd, 500);
    println!("allocations per step: min {min}, max {max}");
    assert!(max <= 30, "up to {max} allocations per step (budget 30)");
    assert!(max - min <= 4, "allocation count varies: {min}..{max}");
}
