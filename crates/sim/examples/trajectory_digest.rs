//! The arm's state every second of the scenes of `steps_per_second` (the
//! presets and the published arms, 1 and 4 solver iterations, 6 s at 1 kHz
//! pressing a tilted table while sliding), printed in full precision: run it
//! from two builds (e.g. with and without a rapier patch) and compare the
//! outputs. `third_party/rapier3d/PERIMO_PATCHES.md` (7) gives the result.
//!
//! `cargo run --release -p perimo-sim --example trajectory_digest > a.txt`

#[path = "common/scene.rs"]
mod scene;

use perimo_sim::World;

fn main() -> Result<(), perimo_sim::SimError> {
    let rate = 1000.0;
    for (name, iterations, config) in scene::configs(rate)? {
        let mut world = World::new(config)?;
        for k in 0..6000 {
            let cmd = scene::command(&world, world.time());
            world.step(&cmd)?;
            if k % 1000 == 999 {
                let s = world.state();
                println!(
                    "{name} {iterations} {k} q={:?} F={:?}",
                    &s.q[..3],
                    &s.wrench_base[..3]
                );
            }
        }
    }
    Ok(())
}
