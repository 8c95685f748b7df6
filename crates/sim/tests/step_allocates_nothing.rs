//! After warm-up, `World::step` does not touch the heap (the control loop
//! is real time). A counting global allocator (installed in `main.rs`)
//! counts every allocation made on this test's thread.
//!
//! This holds because the workspace builds rapier3d 0.36.1 from the patched
//! copy in `third_party/rapier3d` (`[patch.crates-io]` in the root
//! `Cargo.toml`; `third_party/rapier3d/PERIMO_PATCHES.md` lists the
//! changes). Unpatched, rapier allocated 11 times per step in a release build
//! (1 substep, 2 solver iterations, every arm in contact; 19 with 4
//! iterations), as traced by `examples/alloc_trace.rs`:
//! - 4 per solver iteration: `Multibody::update_mass_matrix` built two
//!   `LU`s from `into_owned()` copies of the mass matrix, each with a fresh
//!   permutation vector; now decomposed into kept storage (`ReusableLU`);
//! - 2: `init_solver_buffers` re-created the two multibody solver velocity
//!   `DVector`s; now zeroed in place;
//! - 1: `init_and_solve` built a fresh `StageSync` (a `Vec` of cache-padded
//!   cursors) for every step with an awake island, even for a single free
//!   rigid body; now reset in place.
//!
//! A dev build added 3 more (rapier's `debug_validate_*` shadow checks,
//! behind `debug_assertions`, which the dev profile keeps on), now run on
//! kept buffers; and [`Surface::Moving`] added 1 (moving its kinematic body
//! needs `RigidBodySet::get_mut`, and rapier dropped that change list every
//! step), now handed back for reuse; as it moves, it also makes a new
//! broad-phase pair now and then (1 allocation on that step), now collected
//! into a kept buffer. With joints faster than `10⁻³ / dt` rad/s (0.5 rad/s
//! at 500 Hz) rapier's energy guard on the implicit Coriolis solve built 9
//! vectors per step; they are kept now too. perimo-sim's own per-step code
//! never allocated. The tests below run in the dev profile, so they cover the
//! debug-assertion checks too; `examples/steps_per_second.rs` prints the
//! release count (0).

use perimo_sim::{Command, ControlMode, ImpedanceCommand, RobotModel, SimConfig, Surface, World};
use perimo_test_support::alloc::allocations;

/// `robot` in its paper control mode on a tilted table (`tweak` may change
/// the configuration), 1000 steps pressing (6 N in impedance mode, a
/// 0.105 rad shoulder offset in position mode), with `push` (N, base frame)
/// from a coach if given.
fn warm_world_of(
    robot: RobotModel,
    push: Option<[f64; 3]>,
    tweak: impl FnOnce(&mut SimConfig),
) -> (World, Command) {
    let mut config = SimConfig::for_robot(robot);
    let c = robot.nominal_wiping_center();
    config.surface = Surface::Tilted {
        height: c[2],
        angle_x_rad: 0.05,
        angle_y_rad: -0.05,
        center: [c[0], c[1]],
    };
    tweak(&mut config);
    let mut world = World::new(config).expect("default world");
    let s = *world.state();
    let cmd = match world.config().control {
        ControlMode::JointPosition { .. } => {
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
    if let Some(f) = push {
        world.set_external_force(f).expect("push");
    }
    for _ in 0..1000 {
        world.step(&cmd).expect("warm-up step");
    }
    assert!(world.state().in_contact, "{robot:?} not in contact");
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

/// The requirement: every arm, in contact, with a coach's push, at
/// the configured 1 substep and 1 solver iteration.
#[test]
fn step_in_contact_allocates_nothing() {
    for robot in RobotModel::ALL {
        let config = SimConfig::for_robot(robot);
        assert_eq!((config.substeps, config.solver_iterations), (1, 1));
        let (mut world, cmd) = warm_world_of(robot, Some([3.0, -2.0, 1.0]), |_| {});
        let (min, max) = allocations_per_step(&mut world, &cmd, 500);
        assert_eq!(
            max, 0,
            "{robot:?}: World::step allocated {min}..{max} times per step"
        );
    }
}

/// Fast joints: above `dt · max |q̇| ≥ 10⁻³` (0.5 rad/s at 500 Hz) rapier's
/// `Multibody::update_acceleration` runs its energy guard on the implicit
/// Coriolis solve, which built eight `DVector`s per step
/// (`third_party/rapier3d/PERIMO_PATCHES.md`, 14). Each arm is sent a
/// joint-space jump of 0.08 rad on every joint, back and forth in free space,
/// which moves its joints at 1–2 rad/s (its URDF's limits are 2 rad/s); after
/// the first jump (the kept vectors sized) no step allocates.
#[test]
fn fast_joints_allocate_nothing() {
    for robot in RobotModel::ALL {
        let mut config = SimConfig::for_robot(robot);
        config.surface = Surface::None;
        config.control = ControlMode::JointPosition {
            stiffness_nm_per_rad: 400.0,
            damping_nms_per_rad: 20.0,
        };
        let dt = 1.0 / config.rate_hz;
        let mut world = World::new(config).expect("world");
        let dof = world.dof();
        let home = robot.home_configuration();
        let mut far = home;
        for (i, q) in far.iter_mut().enumerate().take(dof) {
            *q += if i % 2 == 0 { 0.08 } else { -0.08 };
        }
        let (hold, jump) = (
            Command::JointPosition { q: home },
            Command::JointPosition { q: far },
        );
        for cmd in [&hold, &jump, &hold] {
            for _ in 0..300 {
                world.step(cmd).expect("warm-up step");
            }
        }
        let (mut fast_steps, mut max, mut peak) = (0, 0, 0.0f64);
        for cmd in [&jump, &hold] {
            for _ in 0..300 {
                let before = allocations();
                world.step(cmd).expect("step");
                let a = allocations() - before;
                let s = world.state();
                let speed = s.qd[..dof].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                peak = peak.max(speed);
                if speed * dt >= 1e-3 {
                    fast_steps += 1;
                    max = max.max(a);
                }
            }
        }
        assert!(
            fast_steps > 20 && peak <= 2.0,
            "{robot:?}: {fast_steps} fast steps, at most {peak} rad/s"
        );
        assert_eq!(max, 0, "{robot:?}: a fast step allocated {max} times");
    }
}

/// More physics substeps and rapier's own default of 4 solver iterations:
/// still nothing (the LUs are redone every iteration on the same storage).
#[test]
fn step_with_more_substeps_and_iterations_allocates_nothing() {
    let (mut world, cmd) = warm_world_of(RobotModel::KukaLwr4, None, |c| {
        c.substeps = 2;
        c.solver_iterations = 4;
    });
    let (min, max) = allocations_per_step(&mut world, &cmd, 300);
    assert_eq!(max, 0, "World::step allocated {min}..{max} times per step");
}

/// A [`Surface::Moving`] moves a kinematic rigid body every step, which goes
/// through rapier's body-change list: its buffer is reused too.
#[test]
fn step_on_moving_surface_allocates_nothing() {
    let (mut world, cmd) = warm_world_of(RobotModel::KukaLwr4, None, |c| {
        let z = c.robot.preset().unwrap().nominal_wiping_center()[2];
        c.surface = Surface::Moving {
            height: z,
            amplitude: 0.01,
            period_s: 4.0,
        };
    });
    let (min, max) = allocations_per_step(&mut world, &cmd, 500);
    assert_eq!(max, 0, "World::step allocated {min}..{max} times per step");
}

/// Wiping: the pressed sponge slides ±4 cm over the tilted table and the
/// curved surface (a sphere), so rapier redoes the full contact update every
/// few steps. parry3d 0.31.1 cloned the old contact points into a new `Vec`
/// on each of those updates (0.1 allocations per step); the patched copy in
/// `third_party/parry3d` keeps them on the stack.
#[test]
fn sliding_in_contact_allocates_nothing() {
    for robot in [RobotModel::KukaLwr4, RobotModel::Cbi] {
        for curved in [false, true] {
            let (mut world, cmd) = warm_world_of(robot, None, |c| {
                if curved {
                    let w = c.robot.preset().unwrap().nominal_wiping_center();
                    c.surface = Surface::Sphere {
                        radius: 0.5,
                        center: [w[0], w[1]],
                        top_height: w[2],
                    };
                }
            });
            let Command::CartesianImpedance(hold) = cmd else {
                unreachable!("impedance arms")
            };
            let slide = |t: f64| {
                let mut c = hold;
                c.position[1] += 0.04 * (std::f64::consts::PI * t).sin();
                Command::CartesianImpedance(c)
            };
            // One period of sliding to warm up, then two measured.
            for _ in 0..2000 {
                world.step(&slide(world.time())).expect("warm-up step");
            }
            let mut max = 0;
            let mut total = 0;
            for _ in 0..4000 {
                let c = slide(world.time());
                let before = allocations();
                world.step(&c).expect("step");
                let a = allocations() - before;
                max = max.max(a);
                total += a;
            }
            assert!(
                world.state().in_contact,
                "{robot:?} curved={curved}: no contact"
            );
            assert_eq!(
                max, 0,
                "{robot:?} curved={curved}: {total} allocations in 4000 sliding steps"
            );
        }
    }
}

/// The floor under `World::step`: a world holding nothing but one free
/// dynamic rigid body. Unpatched rapier3d 0.36.1 allocated on every step of
/// it (`StageSync::new`; a dev build added `debug_validate_*`); the patched
/// copy does not. If this fails while the tests above pass, the patch has
/// been lost (e.g. the `[patch.crates-io]` entry dropped for an upstream
/// rapier that still allocates).
#[test]
fn rapier_step_allocates_nothing_for_a_single_rigid_body() {
    use rapier3d::prelude::{ColliderBuilder, PhysicsWorld, RigidBodyBuilder, Vector};
    let mut physics = PhysicsWorld {
        gravity: Vector::ZERO,
        ..PhysicsWorld::default()
    };
    let body = physics.bodies.insert(
        RigidBodyBuilder::dynamic()
            .can_sleep(false)
            .angvel(Vector::new(0.1, 0.0, 0.0)),
    );
    physics.colliders.insert_with_parent(
        ColliderBuilder::cuboid(0.05, 0.05, 0.05),
        body,
        &mut physics.bodies,
    );
    for _ in 0..100 {
        physics.step();
    }
    let mut max = 0;
    for _ in 0..100 {
        let before = allocations();
        physics.step();
        max = max.max(allocations() - before);
    }
    assert_eq!(
        max, 0,
        "rapier allocated up to {max} times per step for a plain rigid body"
    );
}

/// Arms from their published URDFs (6 and 7 joints, continuous joints, a
/// hand folded into the flange): in contact and pushed, nothing either.
#[test]
fn published_arms_step_allocates_nothing() {
    for a in perimo_test_support::arms::PUBLISHED_ARMS {
        let spec = perimo_sim::ArmSpec::new(a.urdf_path(), a.base_link, a.flange_link);
        let mut config = SimConfig::for_arm(spec).expect("placed");
        let c = world_center(&config);
        config.surface = Surface::Tilted {
            height: c[2],
            angle_x_rad: 0.05,
            angle_y_rad: -0.05,
            center: [c[0], c[1]],
        };
        let mut world = World::new(config).expect("world");
        world.set_external_force([3.0, -2.0, 1.0]).expect("push");
        let s = *world.state();
        let mut cmd = ImpedanceCommand::hold(s.tool_position, s.tool_orientation);
        cmd.stiffness[2] = 0.0;
        cmd.feedforward_wrench[2] = -6.0;
        let cmd = Command::CartesianImpedance(cmd);
        for _ in 0..1000 {
            world.step(&cmd).expect("warm-up step");
        }
        assert!(world.state().in_contact, "{} not in contact", a.name);
        let (min, max) = allocations_per_step(&mut world, &cmd, 500);
        assert_eq!(
            max, 0,
            "{}: World::step allocated {min}..{max} times per step",
            a.name
        );
    }
}

fn world_center(c: &SimConfig) -> [f64; 3] {
    c.wiping_center.expect("an arm from its URDF is placed")
}
