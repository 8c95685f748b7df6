//! Steps per second of each arm in contact with a tilted table at 1 kHz:
//! the three presets, then the published arms of
//! `perimo_test_support::arms` when their URDFs are there
//! (`scripts/fetch-test-robots`, or `PERIMO_TEST_ROBOTS`).
//!
//! Run in release: `cargo run --release -p perimo-sim --example steps_per_second`
//!
//! Each arm presses its sponge (6 N in torque/impedance mode; a 0.105 rad
//! shoulder offset in ARMAR-III's position mode) on a table tilted by
//! 0.1 rad about y and 0.05 rad about x, while its target slides ±4 cm
//! left–right at 0.5 Hz, so friction is sliding. Timed: 10 s of simulated
//! time after 1 s of warm-up. Two rows per arm: the default of 1 rapier solver
//! iteration and rapier's own default of 4. Also prints heap allocations
//! per step: 0 with the patched rapier3d in `third_party/rapier3d` (the
//! unpatched 0.36.1 made 11 and 19, inside rapier: multibody mass-matrix
//! LUs, solver buffers and one `StageSync`; see
//! `tests/step_allocates_nothing.rs`). The counting allocator is
//! `perimo_test_support::alloc`'s.

use std::time::Instant;

#[path = "common/scene.rs"]
mod scene;

use perimo_sim::World;
use perimo_test_support::alloc::{Counting, total_allocations};

#[global_allocator]
static A: Counting = Counting;

fn main() -> Result<(), perimo_sim::SimError> {
    let rate = 1000.0;
    println!("arm        iters  steps/s   x real time  allocs/step  mean |F| (N)  contact");
    for (name, iterations, config) in scene::configs(rate)? {
        let mut world = World::new(config)?;
        let warm = rate as usize;
        for _ in 0..warm {
            let cmd = scene::command(&world, world.time());
            world.step(&cmd)?;
        }
        let n = 10 * rate as usize;
        let mut force = 0.0;
        let mut contact = 0usize;
        let a0 = total_allocations();
        let start = Instant::now();
        for _ in 0..n {
            let cmd = scene::command(&world, world.time());
            world.step(&cmd)?;
            let s = world.state();
            force += s.wrench_base[..3].iter().map(|f| f * f).sum::<f64>().sqrt();
            contact += usize::from(s.in_contact);
        }
        let elapsed = start.elapsed().as_secs_f64();
        let allocs = (total_allocations() - a0) as f64 / n as f64;
        let sps = n as f64 / elapsed;
        println!(
            "{:<10} {:>5}  {:>8.0}   {:>10.1}  {:>11.1}  {:>12.2}  {:>6.1} %",
            name,
            iterations,
            sps,
            sps / rate,
            allocs,
            force / n as f64,
            100.0 * contact as f64 / n as f64
        );
    }
    Ok(())
}
