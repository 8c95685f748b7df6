//! `perimo run`: the controller as a fixed-rate daemon.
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
//! 1. the robot's state: the built-in [`World`] (driver =
//!    simulator), or the newest valid `RobotStateMsg` (driver = external).
//!    Without a valid state for `transport.robot_timeout_ms` after the first
//!    one, the controller goes to hold ("robot driver timed out") and the
//!    hold command keeps being published;
//! 2. the inputs: the newest `GestureMsg` and `MarkersMsg` while younger than
//!    their maximum age, and during the demonstration the `DemoPoseMsg`
//!    stream or the built-in demonstrator (see [`DemoSource`]); a
//!    `RestoreMsg` on `{prefix}/coach/restore` switches the motion back to
//!    its original pattern ([`Controller::restore_original`]) before the
//!    step, logged on `/coach` and in the summary;
//! 3. one [`Controller::step`];
//! 4. the command: a step of the built-in simulator, or a published
//!    `RobotCommandMsg` (joint positions through [`JointCommander`] for a
//!    position-controlled arm, a Cartesian impedance target otherwise);
//! 5. a `StateMsg` pushed into the queue of the thread that publishes it on
//!    `{prefix}/state`, and log records into the queue of the MCAP logger
//!    thread (never blocking; a full queue drops and counts). Phase
//!    transitions go through a third queue to a thread that prints them.
//!
//! # Ownership
//!
//! Before anything else the daemon claims its robot: the one publisher slot
//! of `{prefix}/robot/command` (held unused with the built-in simulator),
//! so a second daemon on the prefix is refused ([`Error::Owned`]) without
//! disturbing the first; then its `log.out_dir` ([`OutDir`]).
//!
//! The loop stops when the `stop` flag is set (SIGINT, SIGTERM, SIGHUP, SIGQUIT) or after
//! `--duration`; then the log is finished, the skill saved atomically
//! ([`Skill::save`](perimo_dmp::Skill::save)) and `summary.json` written — also when the loop ended
//! with an error.
//!
//! # Allocation
//!
//! The loop's own code allocates nothing per cycle (the controller step is
//! proven so by `tests/controller_alloc.rs`, the queues by
//! `tests/rtqueue_alloc.rs`, receiving by `tests/transport_alloc.rs`).
//! iceoryx2 0.10's `publish` allocates once per message (see
//! [`perimo_ipc::transport`]): the states are therefore published by a
//! non-real-time thread, and the one message the loop itself publishes is an
//! external robot's command, which must leave within the cycle (one small
//! allocation per cycle, a thread-cache hit in glibc).

mod inputs;
mod robot;
mod summary;

pub use summary::{DaemonSummary, summary_text};

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use perimo_controller::rtqueue::{self, Producer};
use perimo_controller::{
    Controller, Feedback, Inputs, JointCommander, MAX_JOINTS, Output, Phase, Transition,
};
use perimo_ipc::msg::{RobotCommandMsg, StateMsg, codes, monotonic_now_ns};
use perimo_ipc::transport::{Publisher, Transport, TransportConfig};
use perimo_log::{LogRecord, LoggerThread, McapLogStats, McapLogger, McapLoggerOptions};
use perimo_sim::{ControlMode, Demonstrator, WipingPattern, World};

use crate::bridge::{phase_estimate, sim_config_for};
use crate::clock::{Pacer, node_name, unix_now_ns};
use crate::config::{DaemonConfig, DemoSource, Driver};
use crate::cycle_log::{
    LogClock, push_coach, push_dense, push_restore, push_transition, push_weights,
    robot_description, run_metadata, say_log_failure_once,
};
use crate::out_dir::OutDir;
use crate::stats::ForcePeriods;
use crate::{Error, Role};
use inputs::{CoachFeed, DemoFeed, DemoFrom};
use robot::{ExternalRobot, Robot};

/// How a run is bounded.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Stop after this much wall-clock time (`--duration`); `None` runs until `stop`.
    pub duration: Option<Duration>,
    /// Set by the signal handler (SIGINT, SIGTERM, SIGHUP, SIGQUIT): the
    /// loop stops at the next cycle.
    pub stop: Arc<AtomicBool>,
    /// Print phase transitions to stderr (from a non-real-time thread).
    pub progress: bool,
    /// Free-running (soak tests): the loop never sleeps; a deadline miss is
    /// then a cycle whose work alone took longer than the period; the
    /// controller clock still advances one `dt` per cycle, and `duration`
    /// counts controller time (cycles × dt) instead of wall-clock time.
    pub free_run: bool,
}

/// Runs the daemon until `opts.stop` is set or `opts.duration` has passed.
/// The log is finished, the skill saved and `summary.json` written however
/// the loop ends; a loop error is returned after that.
pub fn run_daemon(cfg: &DaemonConfig, opts: &RunOptions) -> Result<DaemonSummary, Error> {
    cfg.validate()?;
    let mut d = Daemon::start(cfg, opts)?;
    let result = d.run(opts);
    d.shut_down(result)
}

/// The non-real-time threads fed by the loop's queues.
struct Threads {
    state_tx: Producer<StateMsg>,
    state: JoinHandle<u64>,
    log_tx: Producer<LogRecord>,
    logger: Option<LoggerThread>,
    events_tx: Producer<Transition>,
    printer: JoinHandle<()>,
}

/// Counters of the loop.
#[derive(Debug, Default)]
struct Counts {
    cycles: u64,
    steps: u64,
    max_cycle_ns: u64,
    misses: u64,
}

/// A running daemon.
struct Daemon<'a> {
    cfg: &'a DaemonConfig,
    dt: f64,
    loaded: bool,
    controller: Controller,
    joints: Option<JointCommander>,
    robot: Robot,
    robot_timeout_ns: u64,
    coach: CoachFeed,
    demo: DemoFeed,
    threads: Threads,
    /// The iceoryx2 node of the ports above (kept alive with them).
    _transport: Transport,
    /// With the built-in simulator: the robot's command service's one
    /// publisher slot, held (never published on) so that no second
    /// controller runs on this prefix. (An external robot's `cmd` holds it.)
    _robot_claim: Option<Publisher<RobotCommandMsg>>,
    /// `log.out_dir`, held until the summary is written.
    _out_dir: OutDir,
    out: Output,
    fb: Feedback,
    qd: [f64; MAX_JOINTS],
    transition_log: Vec<Transition>,
    /// Controller times of the restores of the original pattern.
    restores: Vec<f64>,
    /// Restore requests that came while there was no original.
    restores_refused: u64,
    learned: bool,
    force_periods: ForcePeriods,
    force_period_index: u64,
    last_period: u64,
    counts: Counts,
    wall: Instant,
    stopped_by: String,
    log_failure_said: bool,
    /// The clock of the log's times (`log.wall_clock`).
    clock: LogClock,
}

/// ms to ns.
fn ms(v: f64) -> u64 {
    (v * 1e6) as u64
}

impl<'a> Daemon<'a> {
    /// The controller, the robot, the ports and the threads of `cfg`.
    fn start(cfg: &'a DaemonConfig, opts: &RunOptions) -> Result<Self, Error> {
        // The skill, checked before anything is claimed or written.
        let loaded = cfg
            .skill
            .load
            .as_deref()
            .map(|p| {
                crate::skills::load_checked(
                    p,
                    &cfg.robot.robot().name(),
                    &cfg.controller,
                    cfg.skill.allow_foreign,
                )
            })
            .transpose()?;
        // Then the robot: one controller per robot. The command service's
        // one publisher slot is claimed before any other port exists, with
        // the built-in simulator too; a second daemon on this prefix is
        // refused here, before it has touched anything.
        let transport = Transport::new(
            &node_name("daemon"),
            TransportConfig::with_prefix(cfg.transport.prefix.clone()),
        )?;
        let cmd = transport
            .publisher::<RobotCommandMsg>()
            .map_err(Error::claim(&cfg.transport.prefix, Role::Controller))?;
        // Then the output directory: one process at a time, no finished run
        // overwritten unless log.overwrite.
        let out_dir = OutDir::claim(
            &cfg.log.out_dir,
            cfg.log.overwrite,
            "set log.overwrite = true",
            "perimo run",
        )?;
        let controller = match &loaded {
            Some(s) => Controller::from_skill(cfg.controller.clone(), s)?,
            None => Controller::new(cfg.controller.clone())?,
        };
        // Kinematics (IK for position-controlled arms, tool velocity from q̇,
        // and the joint-space mode's FK, IK and J†).
        let rate = cfg.controller.rate_hz;
        let sim_cfg = sim_config_for(&cfg.robot.robot(), cfg.robot.surface, rate, cfg.robot.seed)?;
        let arm = perimo_sim::Arm::load(&sim_cfg.robot)?;
        let chain = arm.tool_chain()?;
        let controller = controller.with_kinematics(chain.clone())?;
        let position_mode = matches!(sim_cfg.control, ControlMode::JointPosition { .. });
        let joints = if position_mode {
            Some(JointCommander::new(chain.clone())?)
        } else {
            None
        };

        let t = &cfg.transport;
        let coach = CoachFeed::new(
            transport.subscriber(ms(t.gesture_max_age_ms))?,
            transport.subscriber(ms(t.markers_max_age_ms))?,
            // A restore request is a coach's input: as old as a gesture may be.
            transport.subscriber(ms(t.gesture_max_age_ms))?,
            ms(t.gesture_max_age_ms),
            ms(t.markers_max_age_ms),
        );
        let robot_timeout_ns = ms(t.robot_timeout_ms);
        let (robot, robot_claim) = match cfg.robot.driver {
            Driver::Simulator => (
                Robot::Sim(Box::new(World::new(sim_cfg.clone())?)),
                Some(cmd),
            ),
            Driver::External => (
                Robot::External(Box::new(ExternalRobot::new(
                    cmd,
                    // A state older than the timeout is as good as none.
                    transport.subscriber(robot_timeout_ns)?,
                    &chain,
                ))),
                None,
            ),
        };
        // The built-in demonstrator: a left–right wipe 3 cm above the wiping centre.
        let c = sim_cfg
            .wiping_center
            .unwrap_or_else(|| cfg.robot.model.nominal_wiping_center());
        let demonstrator = Demonstrator::new(
            WipingPattern::LeftRight,
            [c[0], c[1], c[2] + 0.03],
            [0.0, cfg.demo.amplitude_m],
            cfg.demo.frequency_hz,
        )?
        .with_imperfections(0.03, 20.0, 0.001, cfg.demo.sample_rate_hz, cfg.robot.seed)?;
        let mode = match (&loaded, cfg.demo.source) {
            (Some(_), _) => DemoFrom::Skill,
            (None, DemoSource::Simulator) => DemoFrom::Simulator,
            (None, _) => DemoFrom::Nothing,
        };
        let demo = DemoFeed::new(
            transport.subscriber(ms(t.demo_max_age_ms))?,
            demonstrator,
            mode,
        );
        let threads = start_threads(cfg, &transport, opts.progress, &arm)?;
        Ok(Self {
            cfg,
            dt: 1.0 / rate,
            loaded: loaded.is_some(),
            controller,
            joints,
            robot,
            robot_timeout_ns,
            coach,
            demo,
            threads,
            _transport: transport,
            _robot_claim: robot_claim,
            _out_dir: out_dir,
            out: Output::default(),
            fb: Feedback::default(),
            qd: [0.0; MAX_JOINTS],
            transition_log: Vec::with_capacity(1024),
            restores: Vec::with_capacity(1024),
            restores_refused: 0,
            learned: false,
            // Room for some 3 hours of periods at 0.8 Hz; beyond, the last is kept.
            force_periods: ForcePeriods::new(8192, cfg.controller.adaptation.contact_threshold_n),
            force_period_index: u64::MAX,
            last_period: 0,
            counts: Counts::default(),
            wall: Instant::now(),
            stopped_by: "signal".into(),
            log_failure_said: false,
            clock: LogClock::wall_if(cfg.log.wall_clock),
        })
    }

    /// The loop, until the stop flag or the duration.
    fn run(&mut self, opts: &RunOptions) -> Result<(), Error> {
        let period_ns = (1e9 / self.cfg.controller.rate_hz).round() as u64;
        let start_ns = monotonic_now_ns();
        self.wall = Instant::now();
        let end_ns = opts
            .duration
            .map(|d| start_ns.saturating_add(d.as_nanos() as u64));
        let mut pacer = Pacer::new(period_ns, start_ns);
        loop {
            if opts.stop.load(Ordering::Relaxed) {
                self.stopped_by = "signal".into();
                return Ok(());
            }
            let now = monotonic_now_ns();
            let over = match opts.duration {
                Some(d) if opts.free_run => self.counts.cycles as f64 * self.dt >= d.as_secs_f64(),
                _ => end_ns.is_some_and(|e| now >= e),
            };
            if over {
                self.stopped_by = "duration".into();
                return Ok(());
            }
            self.counts.cycles += 1;
            self.cycle(now)?;
            // Wait for the next deadline.
            let done = monotonic_now_ns();
            self.counts.max_cycle_ns = self.counts.max_cycle_ns.max(done - now);
            if opts.free_run {
                // No deadline to wait for: a miss is a cycle whose work alone
                // took longer than the period.
                self.counts.misses += u64::from(done - now > period_ns);
            } else {
                pacer.wait(done);
                self.counts.misses = pacer.misses;
            }
        }
    }

    /// One cycle at `now` (CLOCK_MONOTONIC, ns).
    fn cycle(&mut self, now: u64) -> Result<(), Error> {
        // 1. The robot's state.
        let t = self.counts.steps as f64 * self.dt;
        let state = self.robot.read(
            now,
            t,
            self.robot_timeout_ns,
            &mut self.controller,
            &mut self.out,
        );
        let have_state = state.is_some();
        if let Some((fb, qd)) = state {
            self.fb = fb;
            self.qd = qd;
        }
        // 2. Inputs.
        self.coach.receive(now);
        if self.coach.take_restore() {
            self.restore();
        }
        let demo_in = if self.controller.phase() == Phase::Demonstrate && have_state {
            self.demo.sample(&self.cfg.demo, now, self.fb.time)
        } else {
            None
        };
        // 3. One controller step.
        if have_state {
            let inputs = Inputs {
                demo: demo_in,
                gesture: self.coach.gesture(now),
                markers: self.coach.markers(now),
            };
            self.controller.step(&self.fb, &inputs, &mut self.out);
            self.counts.steps += 1;
            if self
                .counts
                .steps
                .is_multiple_of(u64::from(self.cfg.log.every_n_cycles))
            {
                push_coach(
                    &mut self.threads.log_tx,
                    self.clock.ns(self.fb.time),
                    &inputs,
                    [0.0; 3],
                );
            }
            self.force_statistics();
        }
        if let Some(tr) = self.out.transition.take() {
            self.learned |= tr.from == Phase::Demonstrate && tr.to == Phase::Reproduce;
            if self.transition_log.len() < self.transition_log.capacity() {
                self.transition_log.push(tr);
            }
            self.threads.events_tx.push(tr);
            push_transition(&mut self.threads.log_tx, &tr, self.clock.ns(tr.time));
        }
        // 4. The command.
        self.robot.command(&self.out, self.joints.as_mut(), now)?;
        // 5. Published state and log.
        self.publish(now, have_state);
        Ok(())
    }

    /// The coach asked for the original pattern: switch back to it if there
    /// is one, and log what happened (allocation-free: the list of restores
    /// keeps its first 1024).
    fn restore(&mut self) {
        let restored = self.controller.restore_original();
        if !restored {
            self.restores_refused += 1;
        } else if self.restores.len() < self.restores.capacity() {
            self.restores.push(self.fb.time);
        }
        push_restore(
            &mut self.threads.log_tx,
            self.clock.ns(self.fb.time),
            restored,
        );
    }

    /// Force statistics per DMP period of contact.
    fn force_statistics(&mut self) {
        let periods = self.controller.dmp().periods();
        if matches!(self.controller.phase(), Phase::Adapt | Phase::Coach) {
            if periods != self.force_period_index {
                if self.force_period_index != u64::MAX {
                    self.force_periods
                        .end_period(self.controller.phase().name());
                }
                self.force_period_index = periods;
            }
            self.force_periods
                .sample(self.fb.time, self.fb.wrench[2], self.out.desired_force);
        } else if self.force_period_index != u64::MAX {
            // Contact left (seeking again, hold): that period is cut short.
            self.force_periods.discard_current();
            self.force_period_index = u64::MAX;
        }
    }

    /// The state on `{prefix}/state`, and the log records of the cycle.
    fn publish(&mut self, now: u64, have_state: bool) {
        let fb = &self.fb;
        let out = &self.out;
        let th = &mut self.threads;
        let t_ns = self.clock.ns(fb.time);
        let dmp = self.controller.dmp();
        // The oscillator's estimate while learning, the DMP's after.
        let (phi, omega) = phase_estimate(&self.controller);
        th.state_tx.push(StateMsg {
            // Idle until the controller has had a robot state to step on.
            phase: if self.counts.steps == 0 {
                codes::PHASE_IDLE
            } else {
                codes::phase(self.controller.phase())
            },
            timestamp_ns: now,
            time_s: fb.time,
            phi,
            omega,
            tool_position: fb.tool_position,
            desired_position: out.command.position,
            force: [fb.wrench[0], fb.wrench[1], fb.wrench[2]],
            desired_force: out.desired_force,
            period_index: dmp.periods(),
            deadline_misses: self.counts.misses,
            dropped_log_records: th.log_tx.dropped(),
            ..StateMsg::default()
        });
        let every = u64::from(self.cfg.log.every_n_cycles);
        if have_state && self.counts.steps.is_multiple_of(every) {
            push_dense(&mut th.log_tx, t_ns, fb, &self.qd, out, &self.controller);
        }
        if dmp.periods() != self.last_period && self.controller.phase() != Phase::Demonstrate {
            self.last_period = dmp.periods();
            push_weights(&mut th.log_tx, dmp, self.last_period, t_ns);
            say_log_failure_once(th.logger.as_ref(), &mut self.log_failure_said, fb.time);
        }
    }

    /// Shut down: the log, the skill, the summary — whatever happened in
    /// the loop (`result`), which is returned after that.
    fn shut_down(self, result: Result<(), Error>) -> Result<DaemonSummary, Error> {
        let cfg = self.cfg;
        let stopped_by = match &result {
            Err(e) => format!("error: {e}"),
            Ok(()) => self.stopped_by.clone(),
        };
        let wall_s = self.wall.elapsed().as_secs_f64();
        let th = self.threads;
        let states_dropped = th.state_tx.dropped();
        drop(th.state_tx);
        let states_published = th.state.join().unwrap_or(0);
        drop(th.events_tx);
        let _ = th.printer.join();
        let log_records_dropped = th.log_tx.dropped();
        drop(th.log_tx);
        // Learned: loaded, or the demonstration converged (the controller left
        // Demonstrate for Reproduce).
        let skill_learned = self.loaded || self.learned;
        let mut skill = self.controller.skill();
        skill.origin = Some(crate::skills::origin(
            &cfg.robot.robot().name(),
            cfg.controller.space,
            skill_learned,
        ));
        // Every file is attempted whatever happened to the others: a failed
        // log does not lose the skill or the summary.
        let mut write_failures: Vec<String> = Vec::new();
        // The skill the daemon saves, attached to its log.
        let attachments = if cfg.skill.save.is_some() {
            vec![perimo_log::LogAttachment {
                name: "skill.json".into(),
                media_type: "application/json".into(),
                data: skill.to_json().into_bytes(),
            }]
        } else {
            Vec::new()
        };
        let stats: McapLogStats = match th.logger.map(|l| l.finish_with(attachments)) {
            Some(Ok(s)) => s,
            Some(Err(e)) => {
                write_failures.push(format!("log: {e}"));
                McapLogStats::default()
            }
            None => McapLogStats::default(),
        };
        let skill_saved = match cfg.skill.save.as_deref() {
            None => None,
            Some(p) => {
                let (saved, err) =
                    crate::skills::save_with_fallback(&skill, &skill_path(p, skill_learned));
                if let Some(e) = err {
                    write_failures.push(match &saved {
                        Some(f) => format!("{e} (the skill was saved to {} instead)", f.display()),
                        None => format!("{e} (the skill could not be saved anywhere)"),
                    });
                }
                saved
            }
        };
        let transitions = self
            .transition_log
            .iter()
            .map(|tr| {
                (
                    tr.time,
                    tr.from.name().into(),
                    tr.to.name().into(),
                    tr.reason.into(),
                )
            })
            .collect();
        let (states_received, states_rejected, cmds_published, cmds_dropped) =
            self.robot.counters();
        let c = &self.counts;
        let summary = DaemonSummary {
            driver: match cfg.robot.driver {
                Driver::Simulator => "simulator".into(),
                Driver::External => "external".into(),
            },
            robot: cfg.robot.robot().name(),
            cycles: c.cycles,
            controller_steps: c.steps,
            controller_time_s: self.fb.time,
            wall_s,
            deadline_misses: c.misses,
            max_cycle_us: c.max_cycle_ns as f64 / 1e3,
            final_phase: self.controller.phase().name().into(),
            hold_reason: self.controller.hold_reason().map(str::to_string),
            transitions,
            demo_source: self.demo.mode.name().into(),
            demo_samples: self.demo.samples,
            robot_states_received: states_received,
            robot_states_rejected: states_rejected,
            robot_commands_published: cmds_published,
            robot_commands_dropped: cmds_dropped,
            states_published,
            states_dropped,
            gestures_received: self.coach.gestures_received,
            gesture_age_at_use: self.coach.gesture_age.summary(),
            force: self.force_periods.summary(),
            markers_received: self.coach.markers_received,
            restore_requests: self.coach.restore_requests,
            restores: self.restores.clone(),
            restores_refused: self.restores_refused,
            restore_messages_rejected: self.coach.restores_rejected(),
            log_records_dropped,
            log_messages: stats.messages,
            log_file: cfg.log.mcap.then(|| cfg.log.out_dir.join("run.mcap")),
            skill_saved,
            skill_learned,
            stopped_by,
            // The log's and the skill's; the summary's own, if it fails,
            // can only be said on stderr and by the exit code.
            write_failures: write_failures.clone(),
        };
        let path = cfg.log.out_dir.join("summary.json");
        let json = serde_json::to_string_pretty(&summary).expect("the summary is plain data");
        let (saved, err) = crate::skills::write_with_fallback(&(json + "\n"), &path);
        if let Some(e) = err {
            write_failures.push(match saved {
                Some(f) => format!("{e} (the summary was written to {} instead)", f.display()),
                None => format!("{e} (the summary could not be written anywhere)"),
            });
        }
        let mut summary = summary;
        summary.write_failures = write_failures;
        for w in &summary.write_failures {
            crate::esay!("error: {w}");
        }
        result.map(|()| summary)
    }
}

/// Where the skill goes: `save`, or beside it as `<name>.partial` for a
/// skill that was never learned (it must not overwrite a good one).
fn skill_path(save: &Path, learned: bool) -> PathBuf {
    if learned {
        save.to_path_buf()
    } else {
        let mut name = save.file_name().unwrap_or_default().to_os_string();
        name.push(".partial");
        save.with_file_name(name)
    }
}

/// The state publisher, the MCAP logger and the transition printer.
fn start_threads(
    cfg: &DaemonConfig,
    transport: &Transport,
    progress: bool,
    arm: &perimo_sim::Arm,
) -> Result<Threads, Error> {
    // `{prefix}/state` is published from a non-real-time thread (iceoryx2's
    // publish allocates): the loop pushes each state into a bounded queue.
    let (state_tx, state_rx) = rtqueue::channel::<StateMsg>(1024);
    let state = spawn_state_publisher(transport.publisher()?, state_rx)?;
    let (log_tx, log_rx) = rtqueue::channel::<LogRecord>(cfg.log.queue_capacity);
    let logger = if cfg.log.mcap {
        let start = unix_now_ns();
        let clock = LogClock::wall_if(cfg.log.wall_clock);
        let metadata = run_metadata(
            &[
                ("command", "perimo run".into()),
                ("robot", cfg.robot.robot().name()),
                ("surface", cfg.robot.surface.to_string()),
                ("method", cfg.controller.adaptation.method.name().into()),
                ("rate_hz", cfg.controller.rate_hz.to_string()),
                ("force_target_n", cfg.controller.force_target_n.to_string()),
                ("seed", cfg.robot.seed.to_string()),
                (
                    "driver",
                    match cfg.robot.driver {
                        Driver::Simulator => "simulator",
                        Driver::External => "external",
                    }
                    .into(),
                ),
                ("transport_prefix", cfg.transport.prefix.clone()),
                (
                    "skill_load",
                    cfg.skill
                        .load
                        .as_ref()
                        .map(|p| p.display().to_string())
                        .unwrap_or_default(),
                ),
            ],
            clock,
            start,
        );
        let opts = McapLoggerOptions {
            joint_names: arm.joint_names().to_vec(),
            // The run's clock: controller time from the daemon's start (on
            // the wall clock); with log.wall_clock the records carry UNIX
            // time themselves.
            time_offset_ns: if clock == LogClock::Run { start } else { 0 },
            robot: Some(robot_description(arm)),
            metadata,
            attachments: vec![perimo_log::LogAttachment {
                name: "config.toml".into(),
                media_type: "application/toml".into(),
                data: toml::to_string(cfg).unwrap_or_default().into_bytes(),
            }],
            ..McapLoggerOptions::default()
        };
        let l = McapLogger::create_with_options(cfg.log.out_dir.join("run.mcap"), opts)?;
        Some(LoggerThread::spawn(l, log_rx, Duration::from_millis(20))?)
    } else {
        drop(log_rx);
        None
    };
    let (events_tx, mut events_rx) = rtqueue::channel::<Transition>(256);
    let printer = std::thread::Builder::new()
        .name("perimo-events".into())
        .spawn(move || {
            loop {
                let done = events_rx.is_abandoned();
                while let Some(tr) = events_rx.pop() {
                    if progress {
                        crate::esay!(
                            "[{:8.3} s] {} -> {}: {}",
                            tr.time,
                            tr.from,
                            tr.to,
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
        .map_err(Error::io("perimo-events thread"))?;
    Ok(Threads {
        state_tx,
        state,
        log_tx,
        logger,
        events_tx,
        printer,
    })
}

/// The thread that publishes the loop's states on `{prefix}/state`: it wakes
/// every 0.5 ms and publishes every queued state in order; it returns the
/// number published once the loop's end of the queue is gone.
fn spawn_state_publisher(
    mut publisher: Publisher<StateMsg>,
    mut rx: rtqueue::Consumer<StateMsg>,
) -> Result<JoinHandle<u64>, Error> {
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
        .map_err(Error::io("perimo-state thread"))
}
