//! `perimo run`: the controller as a fixed-rate daemon, and `perimo sim-server`:
//! the built-in simulator as a separate robot-driver process.
//!
//! # The control loop ([`run_daemon`])
//!
//! One cycle every `1 / controller.rate_hz` seconds of CLOCK_MONOTONIC: the
//! loop sleeps (`std::thread::sleep`) until about 100 µs before the deadline
//! and spins for the rest. A cycle whose work ends after the next deadline
//! is a deadline miss: it is counted, and the missed deadlines are skipped
//! (the loop keeps its phase on the wall clock; the controller's own clock
//! advances one `dt` per cycle).
//!
//! Each cycle:
//! 1. the robot's state: the built-in [`World`] (driver = simulator), or the
//!    newest valid `RobotStateMsg` (driver = external). Without a valid state
//!    for `transport.robot_timeout_ms` after the first one, the controller
//!    goes to hold ("robot driver timed out") and the hold command keeps
//!    being published;
//! 2. the inputs: the newest `GestureMsg` and `MarkersMsg` while younger than
//!    their maximum age, and during the demonstration the `DemoPoseMsg`
//!    stream or the built-in [`Demonstrator`] (see [`DemoSource`]);
//! 3. one [`Controller::step`];
//! 4. the command: a step of the built-in simulator, or a published
//!    `RobotCommandMsg` (joint positions through [`JointCommander`] for a
//!    position-controlled arm, a Cartesian impedance target otherwise);
//! 5. a `StateMsg` pushed into the [`rtqueue`] of the thread that publishes
//!    it on `{prefix}/state`, and log records into the queue of the MCAP
//!    logger thread (never blocking; a full queue drops and counts). Phase
//!    transitions go through a third queue to a thread that prints them.
//!
//! The loop stops when the `stop` flag is set (SIGINT, SIGTERM) or after
//! `--duration`; then the log is finished, the skill saved atomically
//! ([`Skill::save`]) and `summary.json` written — also when the loop ended
//! with an error.
//!
//! # Allocation
//!
//! The loop's own code allocates nothing per cycle (the controller step is
//! proven so by `tests/controller_alloc.rs`, the queues by
//! `tests/rtqueue_alloc.rs`, receiving by `tests/transport_alloc.rs`).
//! iceoryx2 0.10's `publish` allocates once per message (see
//! [`crate::transport`]): the states are therefore published by a
//! non-real-time thread, and the one message the loop itself publishes is an
//! external robot's command, which must leave within the cycle (one small
//! allocation per cycle, a thread-cache hit in glibc). The built-in
//! simulator's step is rapier's, which allocates (see perimo-sim's
//! `tests/step_allocates_nothing.rs`).

use crate::config::{DaemonConfig, DemoSource, Driver};
use crate::controller::{Controller, Feedback, Inputs, JointCommander, Output, Phase, Transition};
use crate::mcaplog::{
    AdaptationRecord, ForceRecord, JointStateRecord, LogLevel, LogRecord, LoggerThread,
    MAX_LOG_WEIGHTS, McapLogStats, McapLogger, McapLoggerOptions, PhaseRecord, PoseRecord,
    TransitionRecord, WeightsRecord,
};
use crate::msg::{
    CommandMode, DemoPoseMsg, GestureMsg, MAX_JOINTS, MAX_MARKERS, MarkersMsg, RobotCommandMsg,
    RobotStateMsg, STIFFNESS_LIMIT, StateMsg, monotonic_now_ns,
};
use crate::rtqueue;
use crate::scenario::{SurfaceSpec, robot_name};
use crate::stats::{ForcePeriods, ForceSummary, LatencyHistogram, LatencySummary};
use crate::transport::{Publisher, Subscriber, Transport, TransportConfig, TransportError};
use perimo_adapt::{Chain, ChainWorkspace, GestureFrame, GestureKind};
use perimo_dmp::Skill;
use perimo_sim::{
    Command, ControlMode, Demonstrator, ImpedanceCommand, RobotModel, WipingPattern, World,
};
use serde::Serialize;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The daemon or the sim-server failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DaemonError {
    /// The controller refused its configuration or the skill.
    #[error(transparent)]
    Config(#[from] crate::controller::ConfigError),
    /// iceoryx2 ports could not be created.
    #[error("transport: {0}")]
    Transport(#[from] TransportError),
    /// The simulator refused.
    #[error("simulator: {0}")]
    Sim(#[from] perimo_sim::SimError),
    /// Kinematics could not be loaded.
    #[error("kinematics: {0}")]
    Kinematics(#[from] perimo_adapt::AdaptError),
    /// The MCAP log failed.
    #[error("log: {0}")]
    Log(#[from] crate::mcaplog::McapLogError),
    /// The skill could not be loaded or saved.
    #[error("skill: {0}")]
    Skill(#[from] perimo_dmp::DmpError),
    /// A file or directory could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
}

/// How a run is bounded.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Stop after this much wall-clock time (`--duration`); `None` runs until `stop`.
    pub duration: Option<Duration>,
    /// Set by the signal handler (SIGINT, SIGTERM): the loop stops at the next cycle.
    pub stop: Arc<AtomicBool>,
    /// Print phase transitions to stderr (from a non-real-time thread).
    pub progress: bool,
    /// Free-running (soak tests): the loop never sleeps; a deadline miss is
    /// then a cycle whose work alone took longer than the period; the
    /// controller clock still advances one `dt` per cycle, and `duration`
    /// counts controller time (cycles × dt) instead of wall-clock time.
    pub free_run: bool,
}

/// What a run did (`summary.json` in `log.out_dir`, and `perimo run`'s output).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct DaemonSummary {
    /// `simulator` or `external`.
    pub driver: String,
    /// The arm.
    pub robot: String,
    /// Control cycles run.
    pub cycles: u64,
    /// Controller steps (cycles with a valid robot state).
    pub controller_steps: u64,
    /// Controller time at the end, s.
    pub controller_time_s: f64,
    /// Wall-clock time of the loop, s.
    pub wall_s: f64,
    /// Cycles whose work ended after the next deadline.
    pub deadline_misses: u64,
    /// Longest cycle (work only, without the sleep), µs.
    pub max_cycle_us: f64,
    /// The phase at the end.
    pub final_phase: String,
    /// Why the controller holds, if it does.
    pub hold_reason: Option<String>,
    /// Every transition: (controller time s, from, to, reason).
    pub transitions: Vec<(f64, String, String, String)>,
    /// Where the demonstration came from: `external`, `simulator`, `skill`
    /// (loaded) or `none` (still waiting).
    pub demo_source: String,
    /// Demonstration samples given to the learner.
    pub demo_samples: u64,
    /// Valid robot states received (driver = external).
    pub robot_states_received: u64,
    /// Robot states rejected (invalid or stale; driver = external).
    pub robot_states_rejected: u64,
    /// Robot commands published (driver = external).
    pub robot_commands_published: u64,
    /// Robot commands dropped (driver = external).
    pub robot_commands_dropped: u64,
    /// `StateMsg`s published.
    pub states_published: u64,
    /// `StateMsg`s dropped because the queue to the publishing thread was full.
    pub states_dropped: u64,
    /// Valid gestures received.
    pub gestures_received: u64,
    /// Age of each new gesture when the loop took it (CLOCK_MONOTONIC now −
    /// the message's `timestamp_ns`): the publisher's send to the
    /// controller's use, i.e. the transport plus the wait for the next cycle
    /// (at most one control period).
    pub gesture_age_at_use: LatencySummary,
    /// Force error per period of contact, from the measured force.
    pub force: ForceSummary,
    /// Valid marker messages received.
    pub markers_received: u64,
    /// Log records dropped because the queue was full.
    pub log_records_dropped: u64,
    /// MCAP messages written.
    pub log_messages: u64,
    /// The MCAP file, if written.
    pub log_file: Option<PathBuf>,
    /// The saved skill, if saved.
    pub skill_saved: Option<PathBuf>,
    /// Whether the skill was learned (the demonstration converged, or it was loaded).
    pub skill_learned: bool,
    /// `signal`, `duration` or `error: …`.
    pub stopped_by: String,
}

/// The robot the loop drives.
enum Robot {
    Sim(Box<World>),
    External(Box<ExternalRobot>),
}

/// An external driver's ports and what the loop knows of it.
struct ExternalRobot {
    cmd: Publisher<RobotCommandMsg>,
    state: Subscriber<RobotStateMsg>,
    last: Option<RobotStateMsg>,
    last_ns: u64,
    seq: u64,
    timed_out: bool,
    chain: Chain,
    ws: ChainWorkspace,
}

/// Where the demonstration samples come from (decided at run time for
/// [`DemoSource::Auto`]: the first of a `demo/pose` sample or `demo.wait_s`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DemoFrom {
    /// Not decided yet (waiting for a publisher).
    Nothing,
    /// `{prefix}/demo/pose`.
    External,
    /// The built-in demonstrator.
    Simulator,
    /// No demonstration: a skill was loaded.
    Skill,
}

impl DemoFrom {
    fn name(self) -> &'static str {
        match self {
            DemoFrom::Nothing => "none",
            DemoFrom::External => "external",
            DemoFrom::Simulator => "simulator",
            DemoFrom::Skill => "skill",
        }
    }
}

fn ns_of(t: f64) -> u64 {
    (t.max(0.0) * 1e9) as u64
}

fn xyzw_to_wxyz(q: [f64; 4]) -> [f64; 4] {
    [q[3], q[0], q[1], q[2]]
}

use crate::scenario::{phase_estimate, quat_xyzw as wxyz_to_xyzw, sim_config, to_sim_command};

fn to_adapt_gesture(m: &GestureMsg) -> GestureFrame {
    // The recogniser names the gesturing hand; the coupling uses it (the
    // other hand's positions may be anything, zeros for instance).
    let hand = m.gesturing_hand().map(|h| match h {
        crate::msg::Hand::Left => perimo_adapt::Hand::Left,
        crate::msg::Hand::Right => perimo_adapt::Hand::Right,
    });
    GestureFrame {
        left_wrist: m.left_wrist,
        left_elbow: m.left_elbow,
        right_wrist: m.right_wrist,
        right_elbow: m.right_elbow,
        kind: match m.gesture_kind() {
            Some(crate::msg::GestureKind::OneFingerPoint) => GestureKind::OneFingerPoint,
            Some(crate::msg::GestureKind::TwoFingerPull) => GestureKind::TwoFingerPull,
            Some(crate::msg::GestureKind::FistPush) => GestureKind::FistPush,
            Some(crate::msg::GestureKind::OpenHand) => GestureKind::OpenHand,
            Some(crate::msg::GestureKind::None) | None => GestureKind::None,
        },
        target: m.target,
        hand,
    }
}

/// Sleeps until `deadline_ns` (CLOCK_MONOTONIC): `thread::sleep` until about
/// 100 µs before, then spins.
fn sleep_until(deadline_ns: u64) {
    loop {
        let now = monotonic_now_ns();
        if now >= deadline_ns {
            return;
        }
        let rem = deadline_ns - now;
        if rem > 200_000 {
            std::thread::sleep(Duration::from_nanos(rem - 100_000));
        } else {
            std::hint::spin_loop();
        }
    }
}

/// Unique per process: iceoryx2 node names.
fn node_name(what: &str) -> String {
    format!("perimo-{what}-{}", std::process::id())
}

fn unix_now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// Runs the daemon until `opts.stop` is set or `opts.duration` has passed.
/// The log is finished, the skill saved and `summary.json` written however
/// the loop ends; a loop error is returned after that.
pub fn run_daemon(cfg: &DaemonConfig, opts: &RunOptions) -> Result<DaemonSummary, DaemonError> {
    cfg.validate()?;
    let rate = cfg.controller.rate_hz;
    let dt = 1.0 / rate;
    let robot_model = cfg.robot.model;
    let out_dir = cfg.log.out_dir.clone();
    std::fs::create_dir_all(&out_dir).map_err(|source| DaemonError::Io {
        path: out_dir.clone(),
        source,
    })?;

    // The controller, from a skill or learning.
    let loaded = match &cfg.skill.load {
        Some(p) => Some(Skill::load(p)?),
        None => None,
    };
    let mut controller = match &loaded {
        Some(s) => Controller::from_skill(cfg.controller.clone(), s)?,
        None => Controller::new(cfg.controller.clone())?,
    };

    // Kinematics (IK for position-controlled arms, tool velocity from q̇,
    // and the joint-space mode's FK, IK and J†).
    let sim_cfg = sim_config(robot_model, cfg.robot.surface, rate, cfg.robot.seed);
    let chain = Chain::from_urdf_file(sim_cfg.urdf(), "base_link", "tool_tip")?;
    controller = controller.with_kinematics(chain.clone())?;
    let position_mode = matches!(
        robot_model.default_control_mode(),
        ControlMode::JointPosition { .. }
    );
    let mut joints = if position_mode {
        Some(JointCommander::new(chain.clone())?)
    } else {
        None
    };

    // Transport.
    let transport = Transport::new(
        &node_name("daemon"),
        TransportConfig::with_prefix(cfg.transport.prefix.clone()),
    )?;
    let ms = |v: f64| (v * 1e6) as u64;
    // `{prefix}/state` is published from a non-real-time thread (iceoryx2's
    // publish allocates): the loop pushes each state into a bounded queue.
    let state_pub = transport.publisher::<StateMsg>()?;
    let (mut state_tx, state_rx) = rtqueue::channel::<StateMsg>(1024);
    let state_thread = spawn_state_publisher(state_pub, state_rx)?;
    let mut gesture_sub =
        transport.subscriber::<GestureMsg>(ms(cfg.transport.gesture_max_age_ms))?;
    let mut markers_sub =
        transport.subscriber::<MarkersMsg>(ms(cfg.transport.markers_max_age_ms))?;
    let mut demo_sub = transport.subscriber::<DemoPoseMsg>(ms(cfg.transport.demo_max_age_ms))?;
    let robot_timeout_ns = ms(cfg.transport.robot_timeout_ms);
    let mut robot = match cfg.robot.driver {
        Driver::Simulator => Robot::Sim(Box::new(World::new(sim_cfg.clone())?)),
        Driver::External => Robot::External(Box::new(ExternalRobot {
            cmd: transport.publisher::<RobotCommandMsg>()?,
            // A state older than the timeout is as good as none.
            state: transport.subscriber::<RobotStateMsg>(robot_timeout_ns)?,
            last: None,
            last_ns: 0,
            seq: 0,
            timed_out: false,
            ws: chain.workspace(),
            chain: chain.clone(),
        })),
    };

    // The built-in demonstrator: a left–right wipe 3 cm above the wiping centre.
    let c = robot_model.nominal_wiping_center();
    let mut demonstrator = Demonstrator::new(
        WipingPattern::LeftRight,
        [c[0], c[1], c[2] + 0.03],
        [0.0, cfg.demo.amplitude_m],
        cfg.demo.frequency_hz,
    )?
    .with_imperfections(0.03, 20.0, 0.001, cfg.demo.sample_rate_hz, cfg.robot.seed)?;

    // Logging and progress: non-real-time threads fed by bounded queues.
    let (mut log_tx, log_rx) = rtqueue::channel::<LogRecord>(cfg.log.queue_capacity);
    let log_file = out_dir.join("run.mcap");
    let logger = if cfg.log.mcap {
        let opts = McapLoggerOptions {
            joint_names: perimo_sim::JOINT_NAMES
                .iter()
                .map(|s| s.to_string())
                .collect(),
            time_offset_ns: unix_now_ns(),
            ..McapLoggerOptions::default()
        };
        let l = McapLogger::create_with_options(&log_file, opts)?;
        Some(LoggerThread::spawn(l, log_rx, Duration::from_millis(20))?)
    } else {
        drop(log_rx);
        None
    };
    let (mut ev_tx, mut ev_rx) = rtqueue::channel::<Transition>(256);
    let progress = opts.progress;
    let printer = std::thread::Builder::new()
        .name("perimo-events".into())
        .spawn(move || {
            loop {
                let done = ev_rx.is_abandoned();
                while let Some(tr) = ev_rx.pop() {
                    if progress {
                        eprintln!(
                            "[{:8.3} s] {} -> {}: {}",
                            tr.time,
                            tr.from.name(),
                            tr.to.name(),
                            tr.reason
                        );
                    }
                }
                if done {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
        })
        .map_err(|source| DaemonError::Io {
            path: "perimo-events thread".into(),
            source,
        })?;

    // Loop state.
    let mut out = Output::default();
    let mut transitions: Vec<(f64, String, String, String)> = Vec::with_capacity(64);
    let mut transition_log: Vec<Transition> = Vec::with_capacity(1024);
    let mut demo_mode = match (&loaded, cfg.demo.source) {
        (Some(_), _) => DemoFrom::Skill,
        (None, DemoSource::Simulator) => DemoFrom::Simulator,
        (None, _) => DemoFrom::Nothing,
    };
    let mut demo_t0 = 0.0;
    let mut next_demo = 0.0;
    let mut last_demo_t: Option<f64> = None;
    let mut last_ext_demo_ns: Option<u64> = None;
    let mut demo_samples = 0u64;
    let mut gesture: Option<(GestureFrame, u64)> = None;
    let mut markers = [[0.0; 3]; MAX_MARKERS];
    let mut markers_n = 0usize;
    let mut markers_ns = 0u64;
    let gesture_age = ms(cfg.transport.gesture_max_age_ms);
    let markers_age = ms(cfg.transport.markers_max_age_ms);
    let mut gestures_received = 0u64;
    let mut gesture_age_hist = LatencyHistogram::default();
    // Room for some 3 hours of periods at 0.8 Hz; beyond, the last is kept.
    let mut force_periods = ForcePeriods::new(8192, cfg.controller.adaptation.contact_threshold_n);
    let mut force_period_index = u64::MAX;
    let mut markers_received = 0u64;
    let mut cycles = 0u64;
    let mut steps = 0u64;
    let mut misses = 0u64;
    let mut max_cycle_ns = 0u64;
    let mut last_period = 0u64;
    let mut fb = Feedback::default();
    let mut qd = [0.0; 7];
    let every = u64::from(cfg.log.every_n_cycles);
    let period_ns = (1e9 / rate).round() as u64;
    let start_ns = monotonic_now_ns();
    let wall = Instant::now();
    let end_ns = opts
        .duration
        .map(|d| start_ns.saturating_add(d.as_nanos() as u64));
    let mut next_ns = start_ns;
    let mut stopped_by = String::from("signal");
    let mut learned = false;

    let result: Result<(), DaemonError> = (|| {
        loop {
            if opts.stop.load(Ordering::Relaxed) {
                stopped_by = "signal".into();
                return Ok(());
            }
            let now = monotonic_now_ns();
            let over = match opts.duration {
                Some(d) if opts.free_run => cycles as f64 * dt >= d.as_secs_f64(),
                _ => end_ns.is_some_and(|e| now >= e),
            };
            if over {
                stopped_by = "duration".into();
                return Ok(());
            }
            cycles += 1;

            // 1. The robot's state.
            let t = steps as f64 * dt;
            let have_state = match &mut robot {
                Robot::Sim(world) => {
                    let st = world.state();
                    fb = Feedback::from_sim(world.time(), st);
                    qd = st.qd;
                    true
                }
                Robot::External(ext) => {
                    let ExternalRobot {
                        state,
                        last,
                        last_ns,
                        timed_out,
                        chain,
                        ws,
                        ..
                    } = &mut **ext;
                    if let Some(m) = state.latest(now) {
                        *last = Some(m);
                        *last_ns = now;
                    }
                    match last {
                        Some(m) if now.saturating_sub(*last_ns) <= robot_timeout_ns => {
                            let mut q = [0.0; 7];
                            let n = (m.dof as usize).min(MAX_JOINTS);
                            q[..n].copy_from_slice(&m.q[..n]);
                            // Tool velocity: the first three rows of J(q) q̇.
                            let mut v = [0.0; 3];
                            if n == 7
                                && let Ok(j) = chain.jacobian(&q, ws)
                            {
                                for (r, vr) in v.iter_mut().enumerate() {
                                    *vr = (0..7).map(|i| j[(r, i)] * m.qd[i]).sum();
                                }
                            }
                            fb = Feedback {
                                time: t,
                                tool_position: m.tool_position,
                                tool_orientation: xyzw_to_wxyz(m.tool_orientation),
                                tool_velocity: v,
                                wrench: m.wrench,
                                q,
                            };
                            qd = [0.0; 7];
                            qd[..n].copy_from_slice(&m.qd[..n]);
                            true
                        }
                        Some(_) => {
                            if !*timed_out {
                                *timed_out = true;
                                controller.hold("robot driver timed out", &mut out);
                            }
                            false
                        }
                        // No state yet: the controller has not started.
                        None => false,
                    }
                }
            };

            // 2. Inputs.
            if let Some(m) = gesture_sub.latest(now) {
                gesture = Some((to_adapt_gesture(&m), m.timestamp_ns));
                gestures_received += 1;
                gesture_age_hist.record(monotonic_now_ns().saturating_sub(m.timestamp_ns));
            }
            if let Some(m) = markers_sub.latest(now) {
                let n = m.markers().len();
                markers[..n].copy_from_slice(m.markers());
                markers_n = n;
                markers_ns = m.timestamp_ns;
                markers_received += 1;
            }
            let g = gesture
                .as_ref()
                .filter(|(_, ts)| now.saturating_sub(*ts) <= gesture_age)
                .map(|(f, _)| f);
            let mk = (markers_n > 0 && now.saturating_sub(markers_ns) <= markers_age)
                .then_some(&markers[..markers_n]);
            let mut demo_in = None;
            if controller.phase() == Phase::Demonstrate && have_state {
                if demo_mode != DemoFrom::Simulator
                    && cfg.demo.source != DemoSource::Simulator
                    && let Some(m) = demo_sub.latest(now)
                {
                    demo_mode = DemoFrom::External;
                    let gap = match last_ext_demo_ns {
                        Some(p) if m.timestamp_ns > p => Some((m.timestamp_ns - p) as f64 * 1e-9),
                        Some(_) => None,
                        None => Some(1.0 / cfg.demo.sample_rate_hz),
                    };
                    if let Some(gap) = gap {
                        last_ext_demo_ns = Some(m.timestamp_ns);
                        demo_in = Some((m.position, gap.min(0.1)));
                    }
                }
                if demo_mode == DemoFrom::Nothing
                    && cfg.demo.source == DemoSource::Auto
                    && fb.time >= cfg.demo.wait_s
                {
                    demo_mode = DemoFrom::Simulator;
                    demo_t0 = fb.time;
                    next_demo = fb.time;
                }
                if demo_mode == DemoFrom::Simulator && fb.time >= next_demo {
                    let s = demonstrator.sample(fb.time - demo_t0);
                    let gap = last_demo_t.map_or(1.0 / cfg.demo.sample_rate_hz, |p| fb.time - p);
                    demo_in = Some((s, gap));
                    last_demo_t = Some(fb.time);
                    next_demo += 1.0 / cfg.demo.sample_rate_hz;
                }
                if demo_in.is_some() {
                    demo_samples += 1;
                }
            }

            // 3. One controller step.
            if have_state {
                let inputs = Inputs {
                    demo: demo_in,
                    gesture: g,
                    markers: mk,
                };
                controller.step(&fb, &inputs, &mut out);
                steps += 1;
                // Force statistics per DMP period of contact.
                let periods = controller.dmp().periods();
                if matches!(controller.phase(), Phase::Adapt | Phase::Coach) {
                    if periods != force_period_index {
                        if force_period_index != u64::MAX {
                            force_periods.end_period(controller.phase().name());
                        }
                        force_period_index = periods;
                    }
                    force_periods.sample(fb.wrench[2], out.desired_force);
                } else if force_period_index != u64::MAX {
                    // Contact left (seeking again, hold): that period is cut short.
                    force_periods.discard_current();
                    force_period_index = u64::MAX;
                }
            }
            if let Some(tr) = out.transition.take() {
                learned |= tr.from == Phase::Demonstrate && tr.to == Phase::Reproduce;
                if transition_log.len() < transition_log.capacity() {
                    transition_log.push(tr);
                }
                ev_tx.push(tr);
                log_tx.push(LogRecord::Transition(TransitionRecord {
                    timestamp_ns: ns_of(tr.time),
                    from: tr.from.to_msg(),
                    to: tr.to.to_msg(),
                    reason: tr.reason,
                    level: if tr.to == Phase::Hold {
                        LogLevel::Warning
                    } else {
                        LogLevel::Info
                    },
                }));
            }

            // 4. The command.
            match &mut robot {
                Robot::Sim(world) => {
                    let q = world.state().q;
                    world.step(&to_sim_command(&out, joints.as_mut(), &q))?;
                }
                Robot::External(ext) => {
                    let ExternalRobot { cmd, seq, last, .. } = &mut **ext;
                    if let Some(st) = last {
                        let mut q = [0.0; 7];
                        q.copy_from_slice(&st.q[..7]);
                        let msg = to_command_msg(&out, joints.as_mut(), &q, now, *seq);
                        *seq += 1;
                        let _ = cmd.publish(&msg);
                    }
                }
            }

            // 5. Published state and log.
            let tlog = ns_of(fb.time);
            let dmp = controller.dmp();
            // The oscillator's estimate while learning, the DMP's after.
            let estimate = phase_estimate(&controller);
            let state = StateMsg {
                // Idle until the controller has had a robot state to step on.
                phase: if steps == 0 {
                    crate::msg::ControllerPhase::Idle
                } else {
                    controller.phase().to_msg()
                } as u32,
                timestamp_ns: now,
                time_s: fb.time,
                phi: estimate.0,
                omega: estimate.1,
                tool_position: fb.tool_position,
                desired_position: out.command.position,
                force: [fb.wrench[0], fb.wrench[1], fb.wrench[2]],
                desired_force: out.desired_force,
                period_index: dmp.periods(),
                deadline_misses: misses,
                dropped_log_records: log_tx.dropped(),
                ..StateMsg::default()
            };
            state_tx.push(state);
            if have_state && steps.is_multiple_of(every) {
                let q4 = wxyz_to_xyzw(fb.tool_orientation);
                log_tx.push(LogRecord::ToolPose(PoseRecord {
                    timestamp_ns: tlog,
                    position: fb.tool_position,
                    orientation: q4,
                }));
                log_tx.push(LogRecord::DesiredPose(PoseRecord {
                    timestamp_ns: tlog,
                    position: out.command.position,
                    orientation: q4,
                }));
                log_tx.push(LogRecord::Force(ForceRecord {
                    timestamp_ns: tlog,
                    measured: [fb.wrench[0], fb.wrench[1], fb.wrench[2]],
                    desired: [0.0, 0.0, out.desired_force],
                }));
                log_tx.push(LogRecord::Phase(PhaseRecord {
                    timestamp_ns: tlog,
                    controller_phase: controller.phase().to_msg(),
                    phi: estimate.0,
                    omega: estimate.1,
                    period_index: dmp.periods(),
                }));
                log_tx.push(LogRecord::JointState(JointStateRecord {
                    timestamp_ns: tlog,
                    dof: 7,
                    position: fb.q,
                    velocity: qd,
                }));
                let fbk = controller.law().feedback();
                let total = (out.command.position[2] - out.feedforward[2]).abs()
                    + out.feedforward[2].abs().max(1e-9);
                log_tx.push(LogRecord::Adaptation(AdaptationRecord {
                    timestamp_ns: tlog,
                    force_error: out.force_error,
                    offset: [fbk[0], fbk[1], fbk[2]],
                    feedback_share: ((out.command.position[2] - out.feedforward[2]).abs() / total)
                        .min(1.0),
                }));
            }
            if dmp.periods() != last_period && controller.phase() != Phase::Demonstrate {
                last_period = dmp.periods();
                for d in 0..3 {
                    let w = dmp.weights_of(d);
                    let n = w.len().min(MAX_LOG_WEIGHTS);
                    let mut weights = [0.0; MAX_LOG_WEIGHTS];
                    weights[..n].copy_from_slice(&w[..n]);
                    log_tx.push(LogRecord::DmpWeights(WeightsRecord {
                        timestamp_ns: tlog,
                        period_index: last_period,
                        dof: d as u8,
                        count: n as u8,
                        weights,
                    }));
                }
            }

            // 6. Wait for the next deadline.
            let done = monotonic_now_ns();
            max_cycle_ns = max_cycle_ns.max(done - now);
            if opts.free_run {
                // No deadline to wait for: a miss is a cycle whose work alone
                // took longer than the period.
                misses += u64::from(done - now > period_ns);
                continue;
            }
            next_ns += period_ns;
            if done > next_ns {
                misses += 1;
                let behind = done - next_ns;
                next_ns += behind.div_ceil(period_ns) * period_ns;
            }
            sleep_until(next_ns);
        }
    })();
    if let Err(e) = &result {
        stopped_by = format!("error: {e}");
    }

    // Shut down: the log, the skill, the summary — whatever happened above.
    let wall_s = wall.elapsed().as_secs_f64();
    let states_dropped = state_tx.dropped();
    drop(state_tx);
    let states_published = state_thread.join().unwrap_or(0);
    drop(ev_tx);
    let _ = printer.join();
    let log_records_dropped = log_tx.dropped();
    drop(log_tx);
    let stats: McapLogStats = match logger {
        Some(l) => l.finish()?,
        None => McapLogStats::default(),
    };
    // Learned: loaded, or the demonstration converged (the controller left
    // Demonstrate for Reproduce). A skill that was never learned must not
    // overwrite a good one: it goes beside it, as `<name>.partial`.
    let skill_learned = loaded.is_some() || learned;
    let skill = controller.skill();
    let skill_saved = match &cfg.skill.save {
        Some(p) => {
            let p = &if skill_learned {
                p.clone()
            } else {
                let mut name = p.file_name().unwrap_or_default().to_os_string();
                name.push(".partial");
                p.with_file_name(name)
            };
            if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|source| DaemonError::Io {
                    path: dir.to_path_buf(),
                    source,
                })?;
            }
            skill.save(p)?;
            Some(p.clone())
        }
        None => None,
    };
    for tr in &transition_log {
        transitions.push((
            tr.time,
            tr.from.name().into(),
            tr.to.name().into(),
            tr.reason.into(),
        ));
    }
    let (states_received, states_rejected, cmds_published, cmds_dropped) = match &robot {
        Robot::Sim(_) => (0, 0, 0, 0),
        Robot::External(ext) => {
            let ExternalRobot { cmd, state, .. } = &**ext;
            let s = state.counters();
            let valid = s.received - s.rejected - s.stale;
            (
                valid,
                s.rejected + s.stale,
                cmd.counters().published,
                cmd.counters().dropped,
            )
        }
    };
    let summary = DaemonSummary {
        driver: match cfg.robot.driver {
            Driver::Simulator => "simulator".into(),
            Driver::External => "external".into(),
        },
        robot: robot_name(robot_model).into(),
        cycles,
        controller_steps: steps,
        controller_time_s: fb.time,
        wall_s,
        deadline_misses: misses,
        max_cycle_us: max_cycle_ns as f64 / 1e3,
        final_phase: controller.phase().name().into(),
        hold_reason: controller.hold_reason().map(str::to_string),
        transitions,
        demo_source: demo_mode.name().into(),
        demo_samples,
        robot_states_received: states_received,
        robot_states_rejected: states_rejected,
        robot_commands_published: cmds_published,
        robot_commands_dropped: cmds_dropped,
        states_published,
        states_dropped,
        gestures_received,
        gesture_age_at_use: gesture_age_hist.summary(),
        force: force_periods.summary(),
        markers_received,
        log_records_dropped,
        log_messages: stats.messages,
        log_file: cfg.log.mcap.then_some(log_file),
        skill_saved,
        skill_learned,
        stopped_by,
    };
    let path = out_dir.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).expect("the summary is plain data");
    std::fs::write(&path, json + "\n").map_err(|source| DaemonError::Io { path, source })?;
    result.map(|()| summary)
}

/// The thread that publishes the loop's states on `{prefix}/state`: it wakes
/// every 0.5 ms and publishes every queued state in order; it returns the
/// number published once the loop's end of the queue is gone.
fn spawn_state_publisher(
    mut publisher: Publisher<StateMsg>,
    mut rx: rtqueue::Consumer<StateMsg>,
) -> Result<std::thread::JoinHandle<u64>, DaemonError> {
    std::thread::Builder::new()
        .name("perimo-state".into())
        .spawn(move || {
            loop {
                let done = rx.is_abandoned();
                while let Some(m) = rx.pop() {
                    let _ = publisher.publish(&m);
                }
                if done {
                    return publisher.counters().published;
                }
                std::thread::sleep(Duration::from_micros(500));
            }
        })
        .map_err(|source| DaemonError::Io {
            path: "perimo-state thread".into(),
            source,
        })
}

/// The summary as a person reads it at the end of `perimo run`.
#[must_use]
pub fn summary_text(s: &DaemonSummary) -> String {
    let mut t = format!(
        "perimo run — {} on the {} driver, stopped by {}\n",
        s.robot, s.driver, s.stopped_by
    );
    t += &format!(
        "  cycles             {} ({} controller steps) in {:.2} s wall, controller time {:.2} s\n",
        s.cycles, s.controller_steps, s.wall_s, s.controller_time_s
    );
    t += &format!(
        "  timing             {} deadline misses, longest cycle {:.1} us\n",
        s.deadline_misses, s.max_cycle_us
    );
    t += &format!(
        "  phase              {}{}\n",
        s.final_phase,
        s.hold_reason
            .as_deref()
            .map(|r| format!(" ({r})"))
            .unwrap_or_default()
    );
    t += &format!(
        "  demonstration      {} ({} samples)\n",
        s.demo_source, s.demo_samples
    );
    if s.driver == "external" {
        t += &format!(
            "  robot driver       {} states received, {} rejected; {} commands published, {} dropped\n",
            s.robot_states_received,
            s.robot_states_rejected,
            s.robot_commands_published,
            s.robot_commands_dropped
        );
    }
    t += &format!(
        "  coach              {} gestures, {} marker sets\n",
        s.gestures_received, s.markers_received
    );
    if s.gesture_age_at_use.count > 0 {
        let g = &s.gesture_age_at_use;
        t += &format!(
            "  gesture age        p50 {:.0} us, p99 {:.0} us, max {:.0} us (send to use)\n",
            g.p50_us, g.p99_us, g.max_us
        );
    }
    if let Some(p) = &s.force.last_period {
        t += &format!(
            "  force              {} periods in contact; last: mean |F-F0| {:.3} N, RMS {:.3} N, contact {:.1} %, peak {:.2} N\n",
            s.force.periods_completed,
            p.force_mean_error_n,
            p.force_rms_error_n,
            100.0 * p.contact_fraction,
            p.peak_force_n
        );
    }
    t += &format!("  published          {} states\n", s.states_published);
    for (time, from, to, why) in &s.transitions {
        t += &format!("  [{time:8.3} s] {from} -> {to}: {why}\n");
    }
    if let Some(f) = &s.log_file {
        t += &format!(
            "  log                {} ({} messages, {} records dropped)\n",
            f.display(),
            s.log_messages,
            s.log_records_dropped
        );
    }
    match &s.skill_saved {
        Some(p) if s.skill_learned => {
            t += &format!("  skill              saved to {}", p.display())
        }
        Some(p) => {
            t += &format!(
                "  skill              saved to {} (not learned yet: the demonstration had not converged)",
                p.display()
            )
        }
        None => t += "  skill              not saved (no skill.save)",
    }
    t
}

fn to_command_msg(
    out: &Output,
    joints: Option<&mut JointCommander>,
    q: &[f64; 7],
    now: u64,
    seq: u64,
) -> RobotCommandMsg {
    let cmd = &out.command;
    let mut m = RobotCommandMsg {
        timestamp_ns: now,
        sequence: seq,
        dof: 7,
        target_position: cmd.position,
        target_orientation: wxyz_to_xyzw(cmd.orientation),
        ..RobotCommandMsg::default()
    };
    for (s, c) in m.stiffness.iter_mut().zip(&cmd.stiffness) {
        *s = c.clamp(0.0, STIFFNESS_LIMIT);
    }
    match joints {
        Some(j) => {
            m.mode = CommandMode::JointPosition as u32;
            // Joint space: the controller's own joint angles; else the IK.
            m.q = out.joint_position.unwrap_or_else(|| j.solve(cmd, q));
        }
        None => {
            m.mode = CommandMode::CartesianImpedance as u32;
            m.q = *q;
        }
    }
    m
}

/// Settings of `perimo sim-server`.
#[derive(Debug, Clone)]
pub struct SimServerOptions {
    /// The arm.
    pub robot: RobotModel,
    /// The surface.
    pub surface: SurfaceSpec,
    /// Steps per second, Hz.
    pub rate_hz: f64,
    /// Service prefix.
    pub prefix: String,
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Damping ratio of the impedance law (the command message carries none).
    pub damping_ratio: f64,
    /// Commands older than this are ignored, ms.
    pub command_max_age_ms: f64,
    /// Watchdog: without a valid command for this long (after the first
    /// one), the arm stops: 1 cm up from where the tool is (impedance
    /// mode), or at its joint angles (position mode), ms.
    pub watchdog_ms: f64,
    /// Stop after this long; `None` runs until `stop`.
    pub duration: Option<Duration>,
    /// Set by SIGINT/SIGTERM.
    pub stop: Arc<AtomicBool>,
}

/// What the sim-server did.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SimServerSummary {
    /// Simulator steps.
    pub steps: u64,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Wall-clock time, s.
    pub wall_s: f64,
    /// Robot states published.
    pub states_published: u64,
    /// Valid commands received (and applied, when of the robot's mode).
    pub commands_received: u64,
    /// Commands rejected by validation (stale included).
    pub commands_rejected: u64,
    /// Valid commands of the other control mode (ignored).
    pub commands_wrong_mode: u64,
    /// Steps that ended after the next deadline.
    pub deadline_misses: u64,
    /// Times the watchdog stopped the arm (the commands had stopped).
    pub watchdog_holds: u64,
}

/// Runs the simulator behind `{prefix}/robot/state` (published after each
/// step) and `{prefix}/robot/command` (the newest valid command is applied;
/// until the first one the arm holds its initial pose, and a driver that
/// goes silent leaves the last command in force, as a real robot's driver
/// does).
pub fn run_sim_server(o: &SimServerOptions) -> Result<SimServerSummary, DaemonError> {
    let cfg = sim_config(o.robot, o.surface, o.rate_hz, o.seed);
    cfg.validate()?;
    let position_mode = matches!(cfg.control, ControlMode::JointPosition { .. });
    let mut world = World::new(cfg)?;
    let transport = Transport::new(
        &node_name("sim-server"),
        TransportConfig::with_prefix(o.prefix.clone()),
    )?;
    let mut state_pub = transport.publisher::<RobotStateMsg>()?;
    let mut cmd_sub =
        transport.subscriber::<RobotCommandMsg>((o.command_max_age_ms * 1e6) as u64)?;
    let s0 = *world.state();
    let mut command = if position_mode {
        Command::JointPosition { q: s0.q }
    } else {
        Command::CartesianImpedance(ImpedanceCommand::hold(
            s0.tool_position,
            s0.tool_orientation,
        ))
    };
    let mut sum = SimServerSummary {
        steps: 0,
        simulated_s: 0.0,
        wall_s: 0.0,
        states_published: 0,
        commands_received: 0,
        commands_rejected: 0,
        commands_wrong_mode: 0,
        deadline_misses: 0,
        watchdog_holds: 0,
    };
    let watchdog_ns = (o.watchdog_ms * 1e6) as u64;
    let mut last_cmd_ns: Option<u64> = None;
    let mut holding = false;
    let period_ns = (1e9 / o.rate_hz).round() as u64;
    let start = monotonic_now_ns();
    let wall = Instant::now();
    let end = o
        .duration
        .map(|d| start.saturating_add(d.as_nanos() as u64));
    let mut next = start;
    let mut seq = 0u64;
    while !o.stop.load(Ordering::Relaxed) {
        let now = monotonic_now_ns();
        if end.is_some_and(|e| now >= e) {
            break;
        }
        if let Some(m) = cmd_sub.latest(now) {
            sum.commands_received += 1;
            last_cmd_ns = Some(now);
            holding = false;
            match (CommandMode::from_u32(m.mode), position_mode) {
                (Some(CommandMode::JointPosition), true) => {
                    command = Command::JointPosition { q: m.q }
                }
                (Some(CommandMode::CartesianImpedance), false) => {
                    command = Command::CartesianImpedance(ImpedanceCommand {
                        position: m.target_position,
                        orientation: xyzw_to_wxyz(m.target_orientation),
                        stiffness: m.stiffness,
                        damping_ratio: o.damping_ratio,
                        feedforward_wrench: [0.0; 6],
                    })
                }
                _ => sum.commands_wrong_mode += 1,
            }
        } else if let Some(t) = last_cmd_ns
            && !holding
            && now.saturating_sub(t) > watchdog_ns
        {
            // The controller is gone: stop. In impedance mode the target is
            // the tool's pose 1 cm up (as the controller's own hold backs
            // off), so the arm stops pushing and the sponge relaxes; in
            // position mode the joints stay where they are.
            let st = world.state();
            command = if position_mode {
                Command::JointPosition { q: st.q }
            } else {
                let mut up = st.tool_position;
                up[2] += 0.01;
                Command::CartesianImpedance(ImpedanceCommand::hold(up, st.tool_orientation))
            };
            holding = true;
            sum.watchdog_holds += 1;
        }
        world.step(&command)?;
        let st = world.state();
        let msg = RobotStateMsg {
            timestamp_ns: monotonic_now_ns(),
            sequence: seq,
            q: st.q,
            qd: st.qd,
            tool_position: st.tool_position,
            tool_orientation: wxyz_to_xyzw(st.tool_orientation),
            wrench: st.wrench_base,
            ..RobotStateMsg::default()
        };
        seq += 1;
        if state_pub.publish(&msg).is_ok() {
            sum.states_published += 1;
        }
        sum.steps += 1;
        let done = monotonic_now_ns();
        next += period_ns;
        if done > next {
            sum.deadline_misses += 1;
            next += (done - next).div_ceil(period_ns) * period_ns;
        }
        sleep_until(next);
    }
    let c = cmd_sub.counters();
    sum.commands_rejected = c.rejected + c.stale;
    sum.simulated_s = world.time();
    sum.wall_s = wall.elapsed().as_secs_f64();
    Ok(sum)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::Message;

    #[test]
    fn the_gesturing_hand_reaches_the_coupling() {
        use crate::msg::{GestureKind as K, GestureMsg, Hand as H};
        // A right-hand fist 0.6 m from the tool, the left hand's positions
        // left at zero (nearer the tool): the right hand is the active one.
        let m = GestureMsg {
            gesture: K::FistPush as u32,
            hand: H::Right as u32,
            right_wrist: [0.5, 0.6, 0.1],
            right_elbow: [0.5, 0.85, 0.1],
            ..GestureMsg::default()
        };
        let f = to_adapt_gesture(&m);
        assert_eq!(f.hand, Some(perimo_adapt::Hand::Right));
        assert_eq!(f.kind, GestureKind::FistPush);
        let cfg = perimo_adapt::GestureConfig::new(3);
        let c = perimo_adapt::gesture_coupling(&cfg, &f, &[0.5, 0.0, 0.1], &[0.0; 3])
            .unwrap()
            .expect("a field of the right hand");
        assert_eq!(c.hand, perimo_adapt::Hand::Right);
        assert!(c.c_y[1] < 0.0, "pushed towards -y: {c:?}");
    }

    #[test]
    fn quaternion_conversions_are_inverse() {
        let q = [0.1, 0.2, 0.3, 0.9];
        assert_eq!(xyzw_to_wxyz(wxyz_to_xyzw(q)), q);
        assert_eq!(wxyz_to_xyzw([1.0, 0.0, 0.0, 0.0]), [0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn command_messages_validate() {
        use crate::controller::CartesianCommand;
        let cmd = CartesianCommand {
            position: [0.5, 0.0, 0.2],
            orientation: [0.0, 1.0, 0.0, 0.0],
            stiffness: [2e5; 6],
            damping_ratio: 0.9,
        };
        let out = Output {
            command: cmd,
            ..Output::default()
        };
        let m = to_command_msg(&out, None, &[0.0; 7], 1_000, 3);
        m.validate(1_000, 1_000_000).unwrap();
        assert_eq!(m.mode, CommandMode::CartesianImpedance as u32);
        assert_eq!(m.stiffness, [STIFFNESS_LIMIT; 6]);
    }
}
