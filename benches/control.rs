//! Per-cycle cost of the adaptation laws, the coaching laws, one full
//! controller cycle, and one simulator step per arm in contact.
//!
//! ```text
//! cargo bench --bench control                        # everything
//! cargo bench --bench control -- law/                # the adaptation laws only
//! cargo bench --bench control -- controller          # the controller cycles
//! cargo bench --bench control -- 'sim step'          # the simulator
//! ```
//!
//! Inputs are seeded; states are warmed up (in contact, on the limit cycle)
//! before timing. As in `benches/dmp.rs`, a worst-case pass after the
//! criterion groups times single calls and prints median, p99, p99.99, max
//! and heap allocations per call (the counting global allocator of
//! `perimo_test_support::alloc`, all threads).
//!
//! What is timed (see `benches/README.md` for the table):
//! * `law/<method>/6dof_50k_Sz_hot`: one `ForceAdaptation::update` on a
//!   6-DOF × 50-kernel DMP (it steps the DMP itself, so this is the whole
//!   6 × 50 control cycle without an oscillator) adapting z; the state is
//!   the one of the previous call (in cache, as in a control loop), the
//!   force sample comes from a seeded table (the `iter_batched` setup).
//! * `law/derived/6dof_50k_Sall_hot`: the same with all 6 DOFs selected
//!   (the most expensive law at its most expensive).
//! * `law/<method>/6dof_50k_Sz_cold`: the first variant from a fresh clone
//!   of the state each call (`iter_batched_ref`, cloned outside the timing):
//!   the cost when the state is not in cache.
//! * `controller/<method>/lwr4_sim`: `Controller::step` (3 DOF × 40 kernels,
//!   the adapt phase) fed by the rapier LWR-4 pressing on a 10°-tilted table
//!   at 500 Hz; only `Controller::step` is timed (`iter_custom`), the
//!   simulator step between two cycles is not.
//! * `controller/<method>/point_robot`: the same cycle against a point robot
//!   on an elastic table (nothing but the controller runs).
//! * `sim step 1 kHz, in contact, 10° tilted table/<arm>`: `World::step` of
//!   each arm pressing its sponge on the table while sliding sideways.
//!
//! `PERIMO_BENCH_DRIFT=1` replaces the worst-case pass by a check that the
//! hot Derived law's cost does not drift with its state (2 M calls in chunks).

use std::f64::consts::TAU;
use std::hint::black_box;
use std::time::{Duration, Instant};

use perimo_test_support::alloc;
use perimo_test_support::fixtures::{ElasticTable, step_demo, wipe_demo};
#[path = "common/latency.rs"]
mod samples;
use samples::{Latency, summarise};

#[global_allocator]
static A: alloc::Counting = alloc::Counting;

use criterion::measurement::WallTime;
use criterion::{BatchSize, BenchmarkGroup, Criterion, criterion_group, criterion_main};
use perimo_adapt::{
    AdaptationConfig, Chain, ForceAdaptation, ForceSample, GestureCoach, GestureConfig,
    GestureFrame, GestureKind, Method,
};
use perimo_controller::{
    CartesianCommand, Controller, ControllerConfig, Feedback, Inputs, JointCommander, Output, Phase,
};
use perimo_dmp::{DmpConfig, Ilwr, IlwrConfig, PeriodicDmp, Skill};
use perimo_sim::{Command, ControlMode, ImpedanceCommand, RobotModel, SimConfig, Surface, World};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Control period (500 Hz), s.
const DT: f64 = 0.002;
/// The surface tilt of the contact benchmarks: 10° about x.
const TILT_DEG: f64 = 10.0;
/// Rows of precomputed force samples; a power of two (the index is a mask).
const TABLE: usize = 1024;

fn rng(stream: u64) -> StdRng {
    StdRng::seed_from_u64(0x7065_7269_6d6f ^ stream)
}

// ---------------------------------------------------------------------------
// The laws on a 6-DOF x 50-kernel DMP.

/// Which DOFs a law adapts.
#[derive(Clone, Copy)]
enum Selected {
    /// z only (a table).
    Z,
    /// All 6 DOFs (the worst case).
    All,
}

impl Selected {
    fn mask(self) -> Vec<bool> {
        match self {
            Selected::Z => vec![false, false, true, false, false, false],
            Selected::All => vec![true; 6],
        }
    }
    fn name(self) -> &'static str {
        match self {
            Selected::Z => "Sz",
            Selected::All => "Sall",
        }
    }
}

/// A 6-DOF × 50-kernel DMP that has imitated a two-harmonic motion for
/// 4 periods, its regression, and a law on it, already in contact and
/// adapting (500 untimed cycles on the force table).
fn law_setup(method: Method, sel: Selected) -> (PeriodicDmp, Ilwr, ForceAdaptation, Vec<f64>) {
    let mut dmp = PeriodicDmp::new(DmpConfig::new(6, 50), TAU).unwrap();
    let mut ilwr = Ilwr::for_dmp(&dmp, IlwrConfig::default()).unwrap();
    let (mut y, mut yd, mut ydd) = ([0.0; 6], [0.0; 6], [0.0; 6]);
    for _ in 0..2000 {
        dmp.step(DT, &[]).unwrap();
        let p = dmp.phase();
        for d in 0..6 {
            let a = 0.05 / (d + 1) as f64;
            y[d] = a * p.sin() + 0.3 * a * (2.0 * p).cos();
            yd[d] = TAU * a * (p.cos() - 0.6 * (2.0 * p).sin());
            ydd[d] = TAU * TAU * a * (-p.sin() - 1.2 * (2.0 * p).cos());
        }
        ilwr.update_imitation(&mut dmp, &y, &yd, &ydd).unwrap();
    }
    let mut cfg = AdaptationConfig::new(6, method);
    cfg.selection = sel.mask();
    let mut law = ForceAdaptation::new(cfg, 6).unwrap();
    let forces = force_table(sel, 11);
    let desired = [6.0; 6];
    for k in 0..500 {
        let m = &forces[(k & (TABLE - 1)) * 6..][..6];
        let f = ForceSample {
            measured: m,
            desired: &desired,
        };
        law.update(&mut dmp, &mut ilwr, &f, &[], DT).unwrap();
    }
    (dmp, ilwr, law, forces)
}

/// `TABLE` rows of 6 measured forces: 6 ± 2.5 N on the selected DOFs (in
/// contact, errors of both signs), ±0.5 N on the others. Each column's
/// error is made exactly zero-mean over the table, so that cycling through
/// it does not integrate into a drift of the hot state.
fn force_table(sel: Selected, seed: u64) -> Vec<f64> {
    let mut r = rng(seed);
    let mask = sel.mask();
    let mut t: Vec<f64> = (0..TABLE)
        .flat_map(|_| mask.clone())
        .map(|s| {
            if s {
                r.random_range(-2.5..2.5)
            } else {
                r.random_range(-0.5..0.5)
            }
        })
        .collect();
    for (d, &s) in mask.iter().enumerate() {
        let mean = (0..TABLE).map(|k| t[k * 6 + d]).sum::<f64>() / TABLE as f64;
        for k in 0..TABLE {
            t[k * 6 + d] += if s { 6.0 } else { 0.0 } - mean;
        }
    }
    t
}

fn laws(c: &mut Criterion) {
    let desired = [6.0; 6];
    let mut g = c.benchmark_group("law");
    let variants = [
        (Method::ChangeReference, Selected::Z),
        (Method::Direct, Selected::Z),
        (Method::Derived, Selected::Z),
        (Method::Derived, Selected::All),
    ];
    for (method, sel) in variants {
        // Hot: the state carries over from call to call (in cache, as in the
        // control loop); the setup hands each call its force row.
        let (mut dmp, mut ilwr, mut law, forces) = law_setup(method, sel);
        let mut k = 0usize;
        g.bench_function(format!("{method}/6dof_50k_{}_hot", sel.name()), |b| {
            b.iter_batched(
                || {
                    k = k.wrapping_add(1);
                    k & (TABLE - 1)
                },
                |row| {
                    let f = ForceSample {
                        measured: &forces[row * 6..][..6],
                        desired: &desired,
                    };
                    black_box(law.update(&mut dmp, &mut ilwr, &f, &[], DT).unwrap());
                },
                BatchSize::SmallInput,
            )
        });
        assert!(dmp.y().iter().all(|v| v.is_finite()));
    }
    for method in Method::ALL {
        // Cold: a fresh clone of the same state every call (cloned in the
        // setup, outside the timing; dropped outside it too).
        let (dmp, ilwr, law, forces) = law_setup(method, Selected::Z);
        let mut k = 0usize;
        g.bench_function(format!("{method}/6dof_50k_Sz_cold"), |b| {
            b.iter_batched_ref(
                || {
                    k = k.wrapping_add(1);
                    (dmp.clone(), ilwr.clone(), law.clone(), k & (TABLE - 1))
                },
                |(d, i, l, row)| {
                    let f = ForceSample {
                        measured: &forces[*row * 6..][..6],
                        desired: &desired,
                    };
                    black_box(l.update(d, i, &f, &[], DT).unwrap());
                },
                BatchSize::SmallInput,
            )
        });
    }
    g.finish();

    let mut dmp = PeriodicDmp::new(DmpConfig::new(3, 50), 5.0).unwrap();
    let mut coach = GestureCoach::new(GestureConfig::new(3), 3).unwrap();
    let frame = GestureFrame {
        left_wrist: [0.85, 0.0, 0.15],
        left_elbow: [1.1, 0.0, 0.25],
        right_wrist: [2.0, 0.5, 0.0],
        right_elbow: [2.2, 0.5, 0.0],
        kind: GestureKind::TwoFingerPull,
        target: [0.0; 3],
        hand: None,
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

// ---------------------------------------------------------------------------
// The controller against a point robot on an elastic table.

/// The point robot's elastic table (1000 N/m at z = 0.1, no friction).
const POINT_TABLE: ElasticTable = ElasticTable::at(0.1);

/// A controller driven to the adapt phase against a point robot on an elastic table.
fn adapting_controller(method: Method) -> (Controller, Feedback, [f64; 3]) {
    let mut c = Controller::new(ControllerConfig::new(method, 500.0)).unwrap();
    let mut out = Output::default();
    let mut pos = [0.55, 0.0, 0.15];
    let mut fb = Feedback::default();
    for k in 0..100_000usize {
        let t = (k + 1) as f64 * DT;
        fb = POINT_TABLE.feedback(t, pos, [0.0; 3], 0.0);
        step_demo(&mut c, &fb, wipe_demo(k, DT, 0.13), &mut out);
        pos = out.command.position;
        if c.phase() == Phase::Adapt && c.adapted_periods() >= 3 {
            break;
        }
    }
    assert_eq!(c.phase(), Phase::Adapt, "{method}: {:?}", c.hold_reason());
    (c, fb, pos)
}

/// The next cycle's feedback of a point robot at the commanded position on
/// the elastic table of [`adapting_controller`] (the force loop is closed).
fn close_loop(fb: &mut Feedback, pos: [f64; 3]) {
    fb.time += DT;
    fb.tool_position = pos;
    fb.wrench[2] = POINT_TABLE.normal_force(pos[2]);
}

/// The controller of [`adapting_controller`] and its point robot.
struct PointRobot {
    ctl: Controller,
    fb: Feedback,
    pos: [f64; 3],
    out: Output,
    ctl_allocs: u64,
}

/// A controller loop that the benchmarks time in the adapt phase.
trait AdaptingLoop: Sized {
    /// The loop for `method`, adapting.
    fn new(method: Method) -> Self;
    /// Its controller.
    fn controller(&self) -> &Controller;
    /// One cycle; returns the time `Controller::step` took.
    fn cycle(&mut self) -> Duration;
    /// Heap allocations made inside `Controller::step` so far.
    fn ctl_allocs(&self) -> u64;

    /// One cycle in the adapt phase: if the controller has left it (a hold
    /// or a lost contact), the loop is rebuilt first, untimed, and
    /// `restarts` counts it; a cycle outside the adapt phase is never timed.
    fn adapting_cycle(&mut self, method: Method, restarts: &mut u32) -> Duration {
        if !matches!(self.controller().phase(), Phase::Adapt | Phase::Coach) {
            *self = Self::new(method);
            *restarts += 1;
        }
        self.cycle()
    }
}

impl AdaptingLoop for PointRobot {
    fn new(method: Method) -> Self {
        let (ctl, fb, pos) = adapting_controller(method);
        Self {
            ctl,
            fb,
            pos,
            out: Output::default(),
            ctl_allocs: 0,
        }
    }

    fn controller(&self) -> &Controller {
        &self.ctl
    }

    fn ctl_allocs(&self) -> u64 {
        self.ctl_allocs
    }

    fn cycle(&mut self) -> Duration {
        close_loop(&mut self.fb, self.pos);
        let a0 = alloc::total_allocations();
        let t0 = Instant::now();
        self.ctl.step(&self.fb, &Inputs::default(), &mut self.out);
        let d = t0.elapsed();
        self.ctl_allocs += alloc::total_allocations() - a0;
        self.pos = black_box(self.out.command.position);
        d
    }
}

// ---------------------------------------------------------------------------
// The controller fed by the simulated LWR-4 on a tilted table.

/// The LWR-4 world at `rate_hz` over the 10°-tilted table through its wiping centre.
fn tilted_world(robot: RobotModel, rate_hz: f64) -> World {
    let centre = robot.nominal_wiping_center();
    let mut cfg = SimConfig::for_robot(robot);
    cfg.rate_hz = rate_hz;
    cfg.surface = Surface::Tilted {
        height: centre[2],
        angle_x_rad: TILT_DEG.to_radians(),
        angle_y_rad: 0.0,
        center: [centre[0], centre[1]],
    };
    World::new(cfg).unwrap()
}

/// A 3-DOF × 40-kernel wiping skill (±6 cm along y at 0.5 Hz, 1 cm above
/// the LWR-4's wiping centre), learned by imitation of the analytic motion.
fn wiping_skill() -> Skill {
    let c = RobotModel::KukaLwr4.nominal_wiping_center();
    let omega = TAU * 0.5;
    let (a, dz) = (0.06, 0.01);
    let mut dmp = PeriodicDmp::new(DmpConfig::new(3, 40), omega).unwrap();
    dmp.set_goal_immediate(&[c[0], c[1], c[2] + dz]).unwrap();
    let mut ilwr = Ilwr::for_dmp(&dmp, IlwrConfig::default()).unwrap();
    for _ in 0..(6.0 * TAU / omega / DT) as usize {
        dmp.step(DT, &[]).unwrap();
        let p = dmp.phase();
        ilwr.update_imitation(
            &mut dmp,
            &[c[0], c[1] + a * p.sin(), c[2] + dz],
            &[0.0, a * omega * p.cos(), 0.0],
            &[0.0, -a * omega * omega * p.sin(), 0.0],
        )
        .unwrap();
    }
    Skill::from_dmp(&dmp)
}

fn feedback(world: &World) -> Feedback {
    let s = world.state();
    Feedback {
        time: s.time,
        tool_position: s.tool_position,
        tool_orientation: s.tool_orientation,
        tool_velocity: [s.tool_velocity[0], s.tool_velocity[1], s.tool_velocity[2]],
        wrench: s.wrench_base,
        q: s.q,
    }
}

fn impedance(cmd: &CartesianCommand) -> Command {
    Command::CartesianImpedance(ImpedanceCommand {
        position: cmd.position,
        orientation: cmd.orientation,
        stiffness: cmd.stiffness,
        damping_ratio: cmd.damping_ratio,
        feedforward_wrench: [0.0; 6],
    })
}

/// The controller (from [`wiping_skill`]) and the simulated LWR-4, run until
/// the controller has adapted 3 periods in contact with the tilted table.
struct Lwr4Loop {
    ctl: Controller,
    world: World,
    out: Output,
    /// Heap allocations made inside `Controller::step` so far (rapier's
    /// own, in `World::step`, are not counted here).
    ctl_allocs: u64,
}

impl AdaptingLoop for Lwr4Loop {
    fn new(method: Method) -> Self {
        let world = tilted_world(RobotModel::KukaLwr4, 500.0);
        let ctl =
            Controller::from_skill(ControllerConfig::new(method, 500.0), &wiping_skill()).unwrap();
        let mut lp = Self {
            ctl,
            world,
            out: Output::default(),
            ctl_allocs: 0,
        };
        for _ in 0..(60.0 / DT) as usize {
            lp.cycle();
            if lp.ctl.phase() == Phase::Adapt && lp.ctl.adapted_periods() >= 3 {
                break;
            }
        }
        assert_eq!(
            lp.ctl.phase(),
            Phase::Adapt,
            "{method} on the LWR-4: {:?}",
            lp.ctl.hold_reason()
        );
        lp
    }

    fn controller(&self) -> &Controller {
        &self.ctl
    }

    fn ctl_allocs(&self) -> u64 {
        self.ctl_allocs
    }

    fn cycle(&mut self) -> Duration {
        let fb = feedback(&self.world);
        let a0 = alloc::total_allocations();
        let t0 = Instant::now();
        self.ctl.step(&fb, &Inputs::default(), &mut self.out);
        let dt = t0.elapsed();
        self.ctl_allocs += alloc::total_allocations() - a0;
        self.world
            .step(&impedance(&self.out.command))
            .expect("the simulation stays finite");
        dt
    }
}

fn controller(c: &mut Criterion) {
    let mut g = c.benchmark_group("controller");
    for method in Method::ALL {
        bench_adapting::<Lwr4Loop>(&mut g, "lwr4_sim", method);
    }
    for method in Method::ALL {
        bench_adapting::<PointRobot>(&mut g, "point_robot", method);
    }
    g.finish();
}

/// `controller/{method}/{name}`: one loop that keeps adapting as it is timed
/// (its state advances call after call, as in the control loop).
fn bench_adapting<L: AdaptingLoop>(
    g: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    method: Method,
) {
    let mut lp = L::new(method);
    let mut restarts = 0;
    g.bench_function(format!("{method}/{name}"), |b| {
        b.iter_custom(|iters| {
            (0..iters)
                .map(|_| lp.adapting_cycle(method, &mut restarts))
                .sum()
        })
    });
    if restarts > 0 {
        eprintln!("controller/{method}/{name}: rebuilt {restarts} times (left the adapt phase)");
    }
}

/// Single-call latency of `n` adapt-phase cycles of loop `L` (after `n / 10`
/// untimed ones), the allocations counted inside `Controller::step`, and
/// how often the loop was rebuilt.
fn adapting_latency<L: AdaptingLoop>(method: Method, n: usize) -> (Latency, u32) {
    let mut lp = L::new(method);
    let mut restarts = 0;
    for _ in 0..n / 10 {
        lp.adapting_cycle(method, &mut restarts);
    }
    let mut allocs = 0;
    let ns = (0..n)
        .map(|_| {
            let a0 = lp.ctl_allocs();
            let d = lp.adapting_cycle(method, &mut restarts);
            allocs += lp.ctl_allocs() - a0;
            d.as_nanos() as u64
        })
        .collect();
    (summarise(ns, allocs), restarts)
}

// ---------------------------------------------------------------------------
// The simulator.

/// An arm pressing its sponge on the 10°-tilted table at 1 kHz while its
/// target slides ±4 cm along y at 0.5 Hz, warmed up 2 s, in contact.
struct Pressing {
    world: World,
    commander: Option<JointCommander>,
    orientation: [f64; 4],
    centre: [f64; 3],
}

impl Pressing {
    fn new(robot: RobotModel) -> Self {
        let world = tilted_world(robot, 1000.0);
        let joint = matches!(world.config().control, ControlMode::JointPosition { .. });
        let commander = joint.then(|| {
            let chain = Chain::from_urdf_file(world.config().urdf(), "base_link", "tool_tip")
                .expect("the arm's URDF loads");
            JointCommander::new(chain).unwrap()
        });
        let mut p = Self {
            orientation: world.state().tool_orientation,
            centre: robot.nominal_wiping_center(),
            world,
            commander,
        };
        for _ in 0..2000 {
            p.step();
        }
        assert!(
            p.world.state().in_contact,
            "{robot:?} not in contact for the benchmark"
        );
        p
    }

    /// The tool target at time `t`: on the sliding line, 6 mm into the table.
    fn target(&self, t: f64) -> [f64; 3] {
        let c = self.centre;
        let y = c[1] + 0.04 * (TAU * 0.5 * t).sin();
        let z = c[2] + TILT_DEG.to_radians().tan() * (y - c[1]) - 0.006;
        [c[0], y, z]
    }

    fn step(&mut self) {
        let p = self.target(self.world.time());
        let cmd = match &mut self.commander {
            Some(jc) => {
                let cart = CartesianCommand {
                    position: p,
                    orientation: self.orientation,
                    stiffness: [0.0; 6],
                    damping_ratio: 1.0,
                };
                Command::JointPosition {
                    q: jc.solve(&cart, &self.world.state().q),
                }
            }
            None => Command::CartesianImpedance(ImpedanceCommand {
                position: p,
                orientation: self.orientation,
                stiffness: [2000.0, 2000.0, 2000.0, 150.0, 150.0, 150.0],
                damping_ratio: 0.9,
                feedforward_wrench: [0.0; 6],
            }),
        };
        self.world.step(&cmd).unwrap();
    }
}

fn sim(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim step 1 kHz, in contact, 10° tilted table");
    group.sample_size(20);
    for robot in RobotModel::ALL {
        let mut p = Pressing::new(robot);
        group.bench_function(format!("{robot:?}"), |b| {
            b.iter(|| {
                p.step();
                black_box(p.world.state().wrench_base[2]);
            })
        });
    }
    group.finish();
}

// ---------------------------------------------------------------------------
// Worst case: single calls timed with Instant, and their allocations.

/// Times `calls` single calls of `op` (index → duration of the timed part),
/// after `calls / 10` untimed warm-up calls; the buffer is allocated first.
fn latency(calls: usize, mut op: impl FnMut(usize) -> Duration) -> Latency {
    for i in 0..calls / 10 {
        op(i);
    }
    let mut ns = vec![0u64; calls];
    let a0 = alloc::total_allocations();
    for (i, slot) in ns.iter_mut().enumerate() {
        *slot = op(i).as_nanos() as u64;
    }
    let allocs = alloc::total_allocations() - a0;
    summarise(ns, allocs)
}

/// Times the whole closure.
fn timed(f: impl FnOnce()) -> Duration {
    let t0 = Instant::now();
    f();
    t0.elapsed()
}

/// `PERIMO_BENCH_DRIFT=1`: the cost of the hot law over 2 M calls in
/// chunks, to see whether the state drifts into a slower regime.
fn drift() {
    let desired = [6.0; 6];
    let (mut dmp, mut ilwr, mut law, forces) = law_setup(Method::Derived, Selected::Z);
    for chunk in 0..20 {
        let t0 = Instant::now();
        for i in 0..100_000usize {
            let f = ForceSample {
                measured: &forces[(i & (TABLE - 1)) * 6..][..6],
                desired: &desired,
            };
            black_box(law.update(&mut dmp, &mut ilwr, &f, &[], DT).unwrap());
        }
        let ns = t0.elapsed().as_nanos() as f64 / 1e5;
        let wmax = dmp.weights().iter().fold(0.0f64, |m, w| m.max(w.abs()));
        let pmin = ilwr.p().iter().fold(f64::MAX, |m, p| m.min(*p));
        eprintln!(
            "chunk {chunk}: {ns:.0} ns/call, y {:?}, |w|max {wmax:.3e}, P min {pmin:.3e}, phase {:.3}",
            dmp.y(),
            dmp.phase()
        );
    }
}

fn worst_case(_: &mut Criterion) {
    if std::env::var_os("PERIMO_BENCH_DRIFT").is_some() {
        drift();
        return;
    }
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--list") {
        return;
    }
    let quick = args.iter().any(|a| a == "--test");
    let scale = |n: usize| if quick { 1000.min(n) } else { n };
    let timer = latency(scale(100_000), |i| {
        timed(|| {
            black_box(i);
        })
    });
    eprintln!();
    eprintln!(
        "worst case: single calls, ns (incl. one Instant::now pair: median {} ns); allocs = heap allocations per call",
        timer.median
    );
    eprintln!(
        "{:<52} {:>7} {:>8} {:>8} {:>8} {:>8} {:>7}",
        "operation", "calls", "median", "p99", "p99.99", "max", "allocs"
    );
    let report = |name: &str, calls: usize, l: Latency| {
        eprintln!(
            "{name:<52} {calls:>7} {:>8} {:>8} {:>8} {:>8} {:>7.2}",
            l.median, l.p99, l.p9999, l.max, l.allocs_per_call
        );
    };

    let desired = [6.0; 6];
    for (method, sel) in [
        (Method::ChangeReference, Selected::Z),
        (Method::Direct, Selected::Z),
        (Method::Derived, Selected::Z),
        (Method::Derived, Selected::All),
    ] {
        let (mut dmp, mut ilwr, mut law, forces) = law_setup(method, sel);
        let n = scale(100_000);
        let l = latency(n, |i| {
            let f = ForceSample {
                measured: &forces[(i & (TABLE - 1)) * 6..][..6],
                desired: &desired,
            };
            timed(|| {
                black_box(law.update(&mut dmp, &mut ilwr, &f, &[], DT).unwrap());
            })
        });
        report(&format!("law/{method}/6dof_50k_{}_hot", sel.name()), n, l);
    }

    let report_adapting = |name: &str, n: usize, (l, restarts): (Latency, u32)| {
        report(name, n, l);
        if restarts > 0 {
            eprintln!("    (rebuilt {restarts} times: the controller left the adapt phase)");
        }
    };
    for method in Method::ALL {
        let n = scale(50_000);
        let name = format!("controller/{method}/lwr4_sim");
        report_adapting(&name, n, adapting_latency::<Lwr4Loop>(method, n));
    }
    for method in Method::ALL {
        let n = scale(200_000);
        let name = format!("controller/{method}/point_robot");
        report_adapting(&name, n, adapting_latency::<PointRobot>(method, n));
    }

    for robot in RobotModel::ALL {
        let mut p = Pressing::new(robot);
        let n = scale(20_000);
        let l = latency(n, |_| timed(|| p.step()));
        report(&format!("sim step 1 kHz tilted 10°/{robot:?}"), n, l);
    }
}

criterion_group!(benches, laws, controller, sim, worst_case);
criterion_main!(benches);
