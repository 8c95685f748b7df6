//! The scene shared by `steps_per_second` and `trajectory_digest`: the
//! arm's command at time `t` (6 N pressed in torque/impedance mode, a
//! 0.105 rad shoulder offset in joint-position mode, the target sliding
//! ±4 cm left–right at 0.5 Hz) and the tilted table under its wiping centre.

use perimo_sim::{
    Command, ControlMode, ImpedanceCommand, RobotModel, SimConfig, SimError, Surface, World,
};

/// The table tilted by 0.1 rad about y and 0.05 rad about x under the
/// arm's wiping centre.
pub fn tilted_table(config: &SimConfig) -> Surface {
    let c = match &config.robot {
        perimo_sim::Robot::Preset(m) => m.nominal_wiping_center(),
        perimo_sim::Robot::Urdf(_) => config.wiping_center.unwrap_or_default(),
    };
    Surface::Tilted {
        height: c[2],
        angle_x_rad: 0.05,
        angle_y_rad: 0.1,
        center: [c[0], c[1]],
    }
}

/// The arm's command at time `t`.
pub fn command(world: &World, t: f64) -> Command {
    let home = world.home_configuration();
    let y = 0.04 * (std::f64::consts::TAU * 0.5 * t).sin();
    match world.config().control {
        ControlMode::JointPosition { .. } => {
            let mut q = home;
            q[0] += 0.105;
            q[2] += y; // upper-arm rotation sweeps the tool sideways
            Command::JointPosition { q }
        }
        _ => {
            let p = world.kinematics().tool_tip_pose(&home);
            let q = p.rotation.quaternion();
            let mut cmd = ImpedanceCommand::hold(
                [p.translation.x, p.translation.y + y, p.translation.z],
                [q.i, q.j, q.k, q.w],
            );
            cmd.stiffness[2] = 0.0;
            cmd.feedforward_wrench[2] = -6.0;
            Command::CartesianImpedance(cmd)
        }
    }
}

/// The scenes' arms, each at rapier's 4 solver iterations and at the
/// default 1, at `rate_hz` over the tilted table: the presets, then the
/// published arms of `perimo_test_support::arms` when their URDFs are there
/// (`scripts/fetch-test-robots`, or `PERIMO_TEST_ROBOTS`).
pub fn configs(rate_hz: f64) -> Result<Vec<(String, u32, SimConfig)>, SimError> {
    let mut arms: Vec<(String, SimConfig)> = RobotModel::ALL
        .iter()
        .map(|r| (format!("{r:?}"), SimConfig::for_robot(*r)))
        .collect();
    let robots_there = std::env::var_os("PERIMO_TEST_ROBOTS").is_some()
        || std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../target/test-robots")
            .is_dir();
    if robots_there {
        for a in perimo_test_support::arms::PUBLISHED_ARMS {
            let spec = perimo_sim::ArmSpec::new(a.urdf_path(), a.base_link, a.flange_link);
            arms.push((a.name.to_string(), SimConfig::for_arm(spec)?));
        }
    }
    let mut out = Vec::new();
    for (name, base) in arms {
        for iterations in [4, 1] {
            let mut config = base.clone();
            config.rate_hz = rate_hz;
            config.solver_iterations = iterations;
            config.surface = tilted_table(&config);
            out.push((name.clone(), iterations, config));
        }
    }
    Ok(out)
}
