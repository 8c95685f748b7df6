//! Diagnostic: the backtrace of every heap allocation made during warm
//! `World::step`s (after 1000 steps of warm-up pressing on a tilted table),
//! printed on stderr.
//!
//! `cargo run -p perimo-sim --example alloc_trace -- [lwr|cbi|armar3] [steps] [moving] [push] [slide]`
//!
//! `moving` puts the arm on [`Surface::Moving`]; `push` adds a coach's push;
//! `slide` (impedance mode) slides the pressed sponge ±4 cm along y at 0.5 Hz.
//! With the patched rapier3d in `third_party/rapier3d` (see its
//! `PERIMO_PATCHES.md`) it prints nothing after the first line: a warm step
//! allocates nothing, dev or release, any surface. Kept to find the culprit
//! should an allocation come back. What it showed with the unpatched
//! rapier3d 0.36.1 (per step, 2 solver iterations): 4 per solver iteration in
//! `Multibody::update_mass_matrix` (two `LU`s of `into_owned` copies, each
//! with its permutation vector), 2 `DVector`s in the staged solver's
//! `init_solver_buffers`, 1 `StageSync::new`; in a dev build 3 more from
//! rapier's `debug_validate_*`; with a moving surface 1 more (rapier's
//! body-change list, taken and dropped every step). None in perimo-sim's own
//! code.

use perimo_sim::{Command, ImpedanceCommand, RobotModel, SimConfig, Surface, World};
use perimo_test_support::alloc::{Counting, set_tracing, untraced};

// Prints the backtrace of every allocation while tracing is on.
#[global_allocator]
static A: Counting = Counting;

fn main() -> Result<(), perimo_sim::SimError> {
    let args: Vec<String> = std::env::args().collect();
    let robot = match args.get(1).map(String::as_str) {
        Some("armar3") => RobotModel::Armar3,
        Some("cbi") => RobotModel::Cbi,
        _ => RobotModel::KukaLwr4,
    };
    let steps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let flag = |name: &str| args.iter().any(|a| a == name);
    let mut config = SimConfig::for_robot(robot);
    let c = robot.nominal_wiping_center();
    config.surface = if flag("moving") {
        Surface::Moving {
            height: c[2],
            amplitude: 0.01,
            period_s: 4.0,
        }
    } else {
        Surface::Tilted {
            height: c[2],
            angle_x_rad: 0.05,
            angle_y_rad: -0.05,
            center: [c[0], c[1]],
        }
    };
    let mut world = World::new(config)?;
    let s = *world.state();
    let cmd = match world.config().control {
        perimo_sim::ControlMode::JointPosition { .. } => {
            let mut q = robot.home_configuration();
            q[0] += 0.105;
            Command::JointPosition { q }
        }
        _ => {
            let mut cmd = ImpedanceCommand::hold(s.tool_position, s.tool_orientation);
            cmd.stiffness[2] = 0.0;
            cmd.feedforward_wrench[2] = -6.0;
            Command::CartesianImpedance(cmd)
        }
    };
    if flag("push") {
        world.set_external_force([3.0, -2.0, 1.0])?;
    }
    for _ in 0..1000 {
        world.step(&cmd)?;
    }
    eprintln!("{robot:?}, in contact: {}", world.state().in_contact);
    let slide = |world: &World| match cmd {
        Command::CartesianImpedance(mut c) if flag("slide") => {
            c.position[1] += 0.04 * (std::f64::consts::PI * world.time()).sin();
            Command::CartesianImpedance(c)
        }
        _ => cmd,
    };
    for _ in 0..1000 {
        let c = slide(&world);
        world.step(&c)?;
    }
    set_tracing(true);
    for k in 0..steps {
        let c = slide(&world);
        if flag("slide") {
            untraced(|| eprintln!("--- step {k}"));
        }
        world.step(&c)?;
    }
    set_tracing(false);
    Ok(())
}
