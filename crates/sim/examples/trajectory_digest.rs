//! The arm's state every second of the scenes of `steps_per_second` (the
//! presets and the published arms, 2 and 4 solver iterations, 6 s at 1 kHz
//! pressing a tilted table while sliding), printed in full precision: run it
//! from two builds (e.g. with and without a rapier patch) and compare the
//! outputs. `third_party/rapier3d/PERIMO_PATCHES.md` (7) gives the result.
//!
//! `cargo run --release -p perimo-sim --example trajectory_digest > a.txt`

#[path = "common/scene.rs"]
mod scene;

use perimo_sim::{RobotModel, SimConfig, World};

fn main() -> Result<(), perimo_sim::SimError> {
    let rate = 1000.0;
    let mut arms: Vec<(String, SimConfig)> = RobotModel::ALL
        .iter()
        .map(|r| (format!("{r:?}"), SimConfig::for_robot(*r)))
        .collect();
    for a in perimo_test_support::arms::PUBLISHED_ARMS {
        let spec = perimo_sim::ArmSpec::new(a.urdf_path(), a.base_link, a.flange_link);
        arms.push((a.name.to_string(), SimConfig::for_arm(spec)?));
    }
    for ((name, base), iterations) in arms.iter().flat_map(|a| [(a, 4), (a, 2)]) {
        let mut config = base.clone();
        config.rate_hz = rate;
        config.solver_iterations = iterations;
        config.surface = scene::tilted_table(&config);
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
