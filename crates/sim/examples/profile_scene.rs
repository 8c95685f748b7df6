//! One scene of `steps_per_second` for a profiler: `profile_scene ARM ITERS
//! STEPS` (ARM as printed by `steps_per_second`, e.g. `KukaLwr4`), run under
//! `valgrind --tool=callgrind` to count the instructions of each stage.

#[path = "common/scene.rs"]
mod scene;

use perimo_sim::World;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let arm = args.get(1).map_or("KukaLwr4", String::as_str);
    let iterations: u32 = args.get(2).map_or(Ok(2), |s| s.parse())?;
    let steps: usize = args.get(3).map_or(Ok(2000), |s| s.parse())?;
    let (_, _, config) = scene::configs(1000.0)?
        .into_iter()
        .find(|(n, i, _)| n == arm && *i == iterations)
        .ok_or("no such arm and iteration count in the scenes")?;
    let mut world = World::new(config)?;
    for _ in 0..steps {
        let cmd = scene::command(&world, world.time());
        world.step(&cmd)?;
    }
    println!("{:?}", world.state().wrench_base);
    Ok(())
}
