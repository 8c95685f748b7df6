//! Per-cycle cost of the adaptation laws, the coaching laws, one full
//! controller cycle, and one simulator step per arm in contact.
//!
//! ```text
//! cargo bench --bench control                  # everything
//! cargo bench --bench control -- law           # the three laws only
//! ```
//!
//! Inputs are seeded; states are warmed up (in contact, on the limit cycle)
//! before timing. As in `benches/dmp.rs`, a worst-case pass after the
//! criterion groups times single calls and prints median, p99, p99.99 and max.

use std::hint::black_box;
use std::time::Instant;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use perimo::controller::{Controller, ControllerConfig, Feedback, Inputs, Output, Phase};
use perimo_adapt::{
    AdaptationConfig, ForceAdaptation, ForceSample, GestureCoach, GestureConfig, GestureFrame,
    GestureKind, Method,
};
use perimo_dmp::{DmpConfig, Ilwr, IlwrConfig, PeriodicDmp};
use perimo_sim::{Command, ImpedanceCommand, RobotModel, SimConfig, Surface, World};

const DT: f64 = 0.002;

/// A 6-DOF × 50-kernel DMP and a law on it, adapting z against an elastic table.
fn law_setup(method: Method) -> (PeriodicDmp, Ilwr, ForceAdaptation) {
    let mut dmp = PeriodicDmp::new(DmpConfig::new(6, 50), 5.0).unwrap();
    let mut ilwr = Ilwr::for_dmp(&dmp, IlwrConfig::default()).unwrap();
    for _ in 0..2000 {
        dmp.step(DT, &[]).unwrap();
        ilwr.update_imitation(&mut dmp, &[0.1; 6], &[0.0; 6], &[0.0; 6])
            .unwrap();
    }
    let mut cfg = AdaptationConfig::new(6, method);
    cfg.selection = vec![false, false, true, false, false, false];
    let law = ForceAdaptation::new(cfg, 6).unwrap();
    (dmp, ilwr, law)
}

fn force_at(k: usize) -> [f64; 6] {
    [
        0.3,
        -0.2,
        6.0 + 2.0 * ((k as f64) * 0.01).sin(),
        0.0,
        0.0,
        0.0,
    ]
}

fn laws(c: &mut Criterion) {
    let desired = [0.0, 0.0, 6.0, 0.0, 0.0, 0.0];
    for method in Method::ALL {
        let (dmp, ilwr, law) = law_setup(method);
        let mut k = 0usize;
        c.bench_function(&format!("law {method} 6dof x 50"), |b| {
            b.iter_batched_ref(
                || (dmp.clone(), ilwr.clone(), law.clone()),
                |(d, i, l)| {
                    k += 1;
                    let m = force_at(k);
                    let f = ForceSample {
                        measured: &m,
                        desired: &desired,
                    };
                    black_box(l.update(d, i, &f, &[], DT).unwrap());
                },
                BatchSize::SmallInput,
            )
        });
    }
    let mut dmp = PeriodicDmp::new(DmpConfig::new(3, 50), 5.0).unwrap();
    let mut coach = GestureCoach::new(GestureConfig::new(3), 3).unwrap();
    let frame = GestureFrame {
        left_wrist: [0.85, 0.0, 0.15],
        left_elbow: [1.1, 0.0, 0.25],
        right_wrist: [2.0, 0.5, 0.0],
        right_elbow: [2.2, 0.5, 0.0],
        kind: GestureKind::TwoFingerPull,
        target: [0.0; 3],
    };
    c.bench_function("gesture coupling (28)-(36)", |b| {
        b.iter(|| {
            black_box(
                coach
                    .update(
                        &mut dmp,
                        Some(&frame),
                        &[0.55, 0.02, 0.15],
                        &[0.0, 0.3, 0.0],
                    )
                    .unwrap(),
            )
        })
    });
}

/// A controller driven to the adapt phase against a point robot on an elastic table.
fn adapting_controller() -> (Controller, Feedback, [f64; 3]) {
    let mut c = Controller::new(ControllerConfig::new(Method::ChangeReference, 500.0)).unwrap();
    let mut out = Output::default();
    let mut pos = [0.55, 0.0, 0.15];
    let mut fb = Feedback::default();
    for k in 0..100_000usize {
        let t = (k + 1) as f64 * DT;
        let demo = k.is_multiple_of(4).then(|| {
            (
                [0.55, 0.08 * (std::f64::consts::TAU * 0.8 * t).sin(), 0.13],
                4.0 * DT,
            )
        });
        let fz = if pos[2] < 0.1 {
            1000.0 * (0.1 - pos[2])
        } else {
            0.0
        };
        fb = Feedback {
            time: t,
            tool_position: pos,
            tool_orientation: [0.0, 1.0, 0.0, 0.0],
            tool_velocity: [0.0; 3],
            wrench: [0.0, 0.0, fz, 0.0, 0.0, 0.0],
            q: [0.0; 7],
        };
        c.step(
            &fb,
            &Inputs {
                demo,
                ..Inputs::default()
            },
            &mut out,
        );
        pos = out.command.position;
        if c.phase() == Phase::Adapt && c.adapted_periods() >= 3 {
            break;
        }
    }
    assert_eq!(c.phase(), Phase::Adapt);
    (c, fb, pos)
}

/// The next cycle's feedback of a point robot at the commanded position on
/// the elastic table of [`adapting_controller`] (the force loop is closed).
fn close_loop(fb: &mut Feedback, pos: [f64; 3]) {
    fb.time += DT;
    fb.tool_position = pos;
    fb.wrench[2] = if pos[2] < 0.1 {
        1000.0 * (0.1 - pos[2])
    } else {
        0.0
    };
}

/// Fails the benchmark if the controller left adaptation (a bench of the
/// hold path would look fast and mean nothing).
fn assert_adapting(c: &Controller) {
    assert!(
        matches!(c.phase(), Phase::Adapt | Phase::Coach),
        "controller in {:?}: {:?}",
        c.phase(),
        c.hold_reason()
    );
}

fn controller(c: &mut Criterion) {
    // One controller that keeps adapting as it is timed (its state advances
    // call after call, as in the control loop).
    let (mut ctl, mut fb, mut pos) = adapting_controller();
    let mut out = Output::default();
    c.bench_function(
        "controller cycle (3 dof x 40, change-reference, adapting)",
        |b| {
            b.iter(|| {
                close_loop(&mut fb, pos);
                ctl.step(&fb, &Inputs::default(), &mut out);
                pos = black_box(out.command.position);
            })
        },
    );
    assert_adapting(&ctl);
}

fn sim(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim step 1 kHz, in contact, tilted table");
    group.sample_size(20);
    for robot in RobotModel::ALL {
        let centre = robot.nominal_wiping_center();
        let mut cfg = SimConfig::for_robot(robot);
        cfg.rate_hz = 1000.0;
        cfg.surface = Surface::Tilted {
            height: centre[2],
            angle_x_rad: 0.17,
            angle_y_rad: 0.0,
            center: [centre[0], centre[1]],
        };
        let mut world = World::new(cfg).unwrap();
        let orientation = world.state().tool_orientation;
        let press = |t: f64| {
            let y = centre[1] + 0.04 * (std::f64::consts::TAU * 0.5 * t).sin();
            let z = centre[2] + 0.17f64.tan() * (y - centre[1]) - 0.006;
            [centre[0], y, z]
        };
        let joint = matches!(
            world.config().control,
            perimo_sim::ControlMode::JointPosition { .. }
        );
        let chain =
            perimo_adapt::Chain::from_urdf_file(world.config().urdf(), "base_link", "tool_tip")
                .unwrap();
        let mut jc = perimo::controller::JointCommander::new(chain).unwrap();
        let mut command = |world: &World| {
            let p = press(world.time());
            if joint {
                let cmd = perimo::controller::CartesianCommand {
                    position: p,
                    orientation,
                    stiffness: [0.0; 6],
                    damping_ratio: 1.0,
                };
                Command::JointPosition {
                    q: jc.solve(&cmd, &world.state().q),
                }
            } else {
                Command::CartesianImpedance(ImpedanceCommand {
                    position: p,
                    orientation,
                    stiffness: [2000.0, 2000.0, 2000.0, 150.0, 150.0, 150.0],
                    damping_ratio: 0.9,
                    feedforward_wrench: [0.0; 6],
                })
            }
        };
        for _ in 0..2000 {
            let cmd = command(&world);
            world.step(&cmd).unwrap();
        }
        assert!(
            world.state().in_contact,
            "{robot:?} not in contact for the benchmark"
        );
        group.bench_function(format!("{robot:?}"), |b| {
            b.iter(|| {
                let cmd = command(&world);
                world.step(&cmd).unwrap();
                black_box(world.state().wrench_base[2]);
            })
        });
    }
    group.finish();
}

/// Single-call timing of the full controller cycle: median, p99, p99.99, max.
fn worst_case(_: &mut Criterion) {
    let (mut ctl, mut fb, mut pos) = adapting_controller();
    let mut out = Output::default();
    let n = if std::env::args().any(|a| a == "--test") {
        1000
    } else {
        200_000
    };
    let mut ns = Vec::with_capacity(n);
    for _ in 0..n {
        close_loop(&mut fb, pos);
        let t0 = Instant::now();
        ctl.step(&fb, &Inputs::default(), &mut out);
        ns.push(t0.elapsed().as_nanos() as f64);
        pos = black_box(out.command.position);
    }
    ns.sort_by(f64::total_cmp);
    let q = |p: f64| ns[((ns.len() - 1) as f64 * p) as usize];
    assert_adapting(&ctl);
    eprintln!(
        "controller cycle, {n} single calls: median {:.0} ns, p99 {:.0} ns, p99.99 {:.0} ns, max {:.0} ns",
        q(0.5),
        q(0.99),
        q(0.9999),
        q(1.0)
    );
}

criterion_group!(benches, laws, controller, sim, worst_case);
criterion_main!(benches);
