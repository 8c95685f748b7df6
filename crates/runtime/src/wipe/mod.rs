//! The main job: a whole wiping scenario on the built-in simulator — a
//! simulated person demonstrates, the arm learns, finds the surface, holds
//! the contact force, is coached, and the run is measured and logged.
//!
//! [`run_scenario`] sets up a [`Scenario`] (simulator, controller, the
//! person, the log), then runs one control cycle after another (inputs →
//! controller step → simulator step → log → the schedule of §5 once per
//! period), and at the end writes `metrics.json`, `skill.json` and
//! `run.mcap`.

mod coach;
mod metrics;
mod scene;

pub use metrics::{
    CoachingMetrics, DEMO_LOCK_TOLERANCE, FinalMetrics, Metrics, PeriodMetrics, StepTiming,
    TaskMetrics, summary_table,
};

use std::f64::consts::TAU;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use perimo_adapt::{
    GestureConfig, GestureFrame, GestureKind, MarkerField, Method, gesture_coupling,
};
use perimo_controller::rtqueue::{self, Producer};
use perimo_controller::{
    Controller, ControllerConfig, Inputs, JointCommander, Output, Phase, PushCoaching, Transition,
};
use perimo_log::{LogRecord, LoggerThread, McapLogger, McapLoggerOptions};
use perimo_sim::{
    ControlMode, Demonstrator, GestureCoach, MarkerHand, PushCoach, Robot, RobotState,
    WipingPattern, World,
};

use crate::bridge::{feedback_from_sim, sim_command, sim_config_for};
use crate::cycle_log::{
    LogClock, push_coach, push_dense, push_restore, push_transition, push_weights,
    robot_description, run_metadata, say_log_failure_once,
};
use crate::out_dir::OutDir;
use crate::{CoachSpec, Error, SurfaceSpec};
use metrics::{DemoLockSample, StageStarts, Trace};
use scene::SceneLog;

/// Periods of adaptation a scenario accepts.
pub const PERIODS_RANGE: std::ops::RangeInclusive<usize> = 1..=1000;

/// A whole scenario. The controller's configuration is the one source of
/// the method, the desired force and the control rate.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The arm: a preset, or one from its URDF.
    pub robot: Robot,
    /// The surface.
    pub surface: SurfaceSpec,
    /// Periods of adaptation after contact (before coaching and the feed-forward check).
    pub periods: usize,
    /// The coach.
    pub coach: CoachSpec,
    /// Seed of the demonstrator's and the sensor's noise.
    pub seed: u64,
    /// Output directory (run.mcap, metrics.json, skill.json); `None` writes
    /// nothing. Held by this run alone, and refused if it holds an earlier
    /// run (see [`crate::out_dir`]) unless `overwrite`.
    pub out_dir: Option<PathBuf>,
    /// Replace an earlier run's files in `out_dir` (`perimo wipe --overwrite`).
    pub overwrite: bool,
    /// The controller's configuration: the method (`adaptation.method`),
    /// the desired force (`force_target_n`) and the rate (`rate_hz`) too.
    pub controller: ControllerConfig,
    /// Frequency of the demonstration, Hz.
    pub demo_frequency_hz: f64,
    /// Print progress to stderr.
    pub progress: bool,
    /// Start from this skill instead of a demonstration.
    pub skill: Option<perimo_dmp::Skill>,
    /// Start from `skill` even if it was learned on another arm, does not
    /// say, or its learning did not finish ([`crate::skills::check`]).
    pub allow_foreign_skill: bool,
    /// Stamp the log with UNIX wall-clock time (MCAP `log_time`,
    /// `publish_time` and the messages' `timestamp`, read when each record
    /// is made) instead of the simulated time from 0 (`perimo wipe
    /// --wall-clock`; default false).
    pub log_wall_clock: bool,
    /// `--coach gesture`: how far the field centre of the coach's pulling
    /// hand lies beyond the end of the stroke (along the stroke, at the
    /// surface), m, in [0, 2]. The hand itself is `ξ_L` = 0.1 m further
    /// out, towards the coach. 0.02 (default): a person holding the hand just
    /// beside the sponge's turning point; 0.6 and more: a person who does
    /// not reach the robot (the field of (31) is then about 1 % as strong).
    pub gesture_reach_m: f64,
    /// `--coach gesture`: what that hand shows while it is held beside the
    /// stroke: [`GestureKind::TwoFingerPull`] (default), or
    /// [`GestureKind::FistPush`]; [`GestureKind::None`] is a hand the
    /// tracker sees that makes no gesture (it coaches nothing). Pointing and
    /// the open hand follow it as scripted.
    pub gesture_held: GestureKind,
    /// After the coaching and its settling, switch the motion back to the
    /// original pattern ([`Controller::restore_original`], Fig. 10), run
    /// [`RESTORED_PERIODS`] more periods and measure how far the motion is
    /// from the one before coaching (`metrics.json`: `coaching`,
    /// `coached_distance_m` and `restored_distance_m`); `perimo wipe
    /// --restore-after-coaching`. Default false.
    pub restore_after_coaching: bool,
}

/// The error of a scenario value outside its range, naming the key.
fn out_of_range<T: std::fmt::Display>(
    key: &'static str,
    range: &std::ops::RangeInclusive<T>,
    got: T,
    unit: &str,
) -> perimo_controller::ConfigError {
    perimo_controller::ConfigError::new(
        key,
        format!(
            "must be in {}..={}{unit}, got {got}",
            range.start(),
            range.end()
        ),
    )
}

/// The range of [`Scenario::gesture_reach_m`], m.
pub const GESTURE_REACH_RANGE: std::ops::RangeInclusive<f64> = 0.0..=2.0;

impl Scenario {
    /// A scenario for `robot` on `surface` with `method`: 6 N, 15 periods of
    /// adaptation, no coach, 500 Hz, seed 1, nothing written. (`perimo wipe`
    /// defaults to the LWR-4 on a 10° tilted table with a force coach.)
    #[must_use]
    pub fn new(robot: impl Into<Robot>, surface: SurfaceSpec, method: Method) -> Self {
        Self {
            robot: robot.into(),
            surface,
            periods: 15,
            coach: CoachSpec::None,
            seed: 1,
            out_dir: None,
            overwrite: false,
            controller: ControllerConfig::new(method, 500.0),
            demo_frequency_hz: 0.8,
            progress: false,
            skill: None,
            allow_foreign_skill: false,
            log_wall_clock: false,
            gesture_reach_m: 0.02,
            gesture_held: GestureKind::TwoFingerPull,
            restore_after_coaching: false,
        }
    }

    /// The adaptation law.
    #[must_use]
    pub fn method(&self) -> Method {
        self.controller.adaptation.method
    }

    /// The desired force, N.
    #[must_use]
    pub fn force_n(&self) -> f64 {
        self.controller.force_target_n
    }

    /// The control rate, Hz.
    #[must_use]
    pub fn rate_hz(&self) -> f64 {
        self.controller.rate_hz
    }

    /// Checks the scenario's own values, the controller's configuration,
    /// the simulator's set-up and the skill: everything the run would
    /// refuse; the error names the key.
    pub fn validate(&self) -> Result<(), perimo_controller::ConfigError> {
        if !PERIODS_RANGE.contains(&self.periods) {
            return Err(out_of_range("periods", &PERIODS_RANGE, self.periods, ""));
        }
        if matches!(
            self.gesture_held,
            GestureKind::OneFingerPoint | GestureKind::OpenHand
        ) {
            return Err(perimo_controller::ConfigError::new(
                "gesture_held",
                format!(
                    "must be two-finger-pull, fist-push or none, got {}",
                    self.gesture_held
                ),
            ));
        }
        if !GESTURE_REACH_RANGE.contains(&self.gesture_reach_m) {
            return Err(out_of_range(
                "gesture_reach_m",
                &GESTURE_REACH_RANGE,
                self.gesture_reach_m,
                " m",
            ));
        }
        let controller = self.effective_controller();
        controller.validate()?;
        let sim = sim_config_for(&self.robot, self.surface, self.rate_hz(), self.seed)
            .and_then(|c| c.validate().map(|()| c))
            .map_err(|e| {
                perimo_controller::ConfigError::new(
                    "robot",
                    format!("the simulator refuses it: {e}"),
                )
            })?;
        if controller.push_coaching == PushCoaching::PositionError
            && matches!(sim.control, ControlMode::JointPosition { .. })
        {
            return Err(perimo_controller::ConfigError::new(
                "push_coaching",
                format!(
                    "position-error coaching (eq. 32) needs an arm that gives way under \
                     impedance control; {} is position-controlled: coach it by force",
                    self.robot.name()
                ),
            ));
        }
        if let Some(skill) = &self.skill {
            crate::skills::check(
                skill,
                &self.robot.name(),
                &self.controller,
                self.allow_foreign_skill,
            )
            .map_err(|r| perimo_controller::ConfigError::new("skill", r))?;
        }
        Ok(())
    }

    /// The controller the run uses: [`Scenario::controller`] with the force
    /// limit raised to at least 3 F_0, so that a large desired force is not
    /// refused for the default limit of 30 N (the limit guards against an
    /// impact, well above what the contact is asked to hold); with
    /// [`CoachSpec::PositionError`] the push is learned by (32).
    #[must_use]
    pub fn effective_controller(&self) -> ControllerConfig {
        let mut c = self.controller.clone();
        c.force_limit_n = c.force_limit_n.max(3.0 * c.force_target_n);
        if self.coach == CoachSpec::PositionError {
            c.push_coaching = PushCoaching::PositionError;
        }
        c
    }

    /// The longest a run may take, simulated s: the demonstration, then
    /// every period of the schedule twice over (a slowed-down or
    /// re-seeking period takes longer), and a minute to find the surface.
    #[must_use]
    pub fn time_limit_s(&self) -> f64 {
        let restored = if self.restore_after_coaching {
            RESTORED_PERIODS
        } else {
            0
        };
        let periods =
            (self.periods as u64 + 1 + coach_periods(self.coach) + SETTLE_AFTER_COACH + restored)
                as f64;
        let f = match &self.skill {
            Some(s) => (s.frequency / TAU).min(self.demo_frequency_hz),
            None => self.demo_frequency_hz,
        };
        MAX_DEMO_S + 60.0 + 2.0 * periods / f
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Ending {
    /// It did all it was asked: the adaptation, the feed-forward check,
    /// and the coaching if there was a coach.
    Completed,
    /// It hit [`Scenario::time_limit_s`] before that.
    TimeLimit,
    /// The controller held for safety: the reason.
    Held(String),
    /// `stop` was set (a signal, or a closed output).
    Stopped,
    /// An error ended it (the simulation diverged, the demonstration did
    /// not converge): the error. The log, the skill and the metrics are
    /// written all the same, and [`run_scenario`] returns the error.
    Failed(String),
}

impl Ending {
    /// What `metrics.json` says in `aborted` (`None` when completed).
    #[must_use]
    pub fn aborted(&self) -> Option<String> {
        match self {
            Ending::Completed => None,
            Ending::TimeLimit => Some("time limit".into()),
            Ending::Held(r) => Some(format!("hold: {r}")),
            Ending::Stopped => Some("stopped by signal".into()),
            Ending::Failed(e) => Some(format!("error: {e}")),
        }
    }
}

/// The result of a run: metrics plus per-step traces for plots and tests.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The metrics (as in `metrics.json`).
    pub metrics: Metrics,
    /// The skill at the end.
    pub skill: perimo_dmp::Skill,
    /// Per control step: time, s.
    pub time: Vec<f64>,
    /// Per step: measured (true) force z, N.
    pub force: Vec<f64>,
    /// Per step: desired force, N.
    pub desired_force: Vec<f64>,
    /// Per step: tool position, m.
    pub position: Vec<[f64; 3]>,
    /// Per step: phase.
    pub phase: Vec<Phase>,
    /// Per step: oscillator/DMP phase φ, rad.
    pub phi: Vec<f64>,
    /// Per step: DMP frequency, Hz.
    pub frequency_hz: Vec<f64>,
    /// How the run ended.
    pub ending: Ending,
    /// Files that could not be written where they belong (`skill.json`,
    /// `metrics.json`, `run.mcap`): the error, and where the content went
    /// instead (`None`: nowhere). Empty when every write succeeded.
    pub write_failures: Vec<(String, Option<PathBuf>)>,
}

/// The full-scale duration of the demonstration before giving up, s.
const MAX_DEMO_S: f64 = 60.0;
/// Periods the coach acts, and periods the motion runs on after it before
/// the change is measured.
const COACH_PERIODS: u64 = 4;
/// Periods of the gesture session: the pull (about 4 periods), pointing and
/// the open hand (a period each).
const GESTURE_COACH_PERIODS: u64 = 6;

/// Periods the coach acts.
fn coach_periods(coach: CoachSpec) -> u64 {
    match coach {
        CoachSpec::Gesture => GESTURE_COACH_PERIODS,
        _ => COACH_PERIODS,
    }
}
const SETTLE_AFTER_COACH: u64 = 3;
/// Periods the restored motion runs before it is measured
/// ([`Scenario::restore_after_coaching`]).
pub const RESTORED_PERIODS: u64 = 2;
/// The dense topics are logged every 4th cycle, the scene every 25th.
const LOG_EVERY: usize = 4;
const SCENE_EVERY: usize = 25;

/// Runs a scenario to the end (or until `stop` is set, e.g. by SIGINT: the
/// log is then finished and the skill saved all the same).
pub fn run_scenario(sc: &Scenario, stop: Option<Arc<AtomicBool>>) -> Result<RunResult, Error> {
    let wall = Instant::now();
    sc.validate()?;
    let mut run = WipeRun::new(sc)?;
    let failure = loop {
        if stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed)) {
            run.ending = Some(Ending::Stopped);
            break None;
        }
        match run.cycle() {
            Ok(Flow::Continue) => {}
            Ok(Flow::Stop) => break None,
            Err(e) => break Some(e),
        }
    };
    match failure {
        // The log is finished, the skill and the metrics written all the same.
        Some(e) => {
            run.ending = Some(Ending::Failed(e.to_string()));
            let _ = run.finish(wall);
            Err(e)
        }
        None => run.finish(wall),
    }
}

/// Whether the run goes on after a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Flow {
    Continue,
    Stop,
}

/// Where a scenario is in its schedule (counted in DMP periods after contact).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    /// Adapting to the surface for `Scenario::periods` periods.
    Adapting,
    /// One period with the force feedback off.
    FeedForward { start: u64, time: f64 },
    /// The coach acts.
    Coaching { start: u64 },
    /// The coach has left; the motion runs on before it is measured.
    Settling { start: u64 },
    /// Switched back to the original pattern; it runs on before it is measured.
    Restored { start: u64 },
}

/// The simulated person's demonstration, sampled at 120 Hz.
struct DemoFeed {
    demonstrator: Demonstrator,
    next: f64,
    last: f64,
    /// When the first sample was taken, s.
    first: Option<f64>,
    /// Per sample: whether the oscillator was locked to the person.
    lock: Vec<DemoLockSample>,
}

/// The coaches of the scenario.
struct Coaches {
    push: PushCoach,
    gestures: GestureCoach,
    /// The hand with the markers, placed beside the path when coaching
    /// starts.
    markers: Option<MarkerHand>,
    /// The gesture and marker fields' parameters (the controller's), to
    /// tell where in the period the fields acted.
    gesture_cfg: GestureConfig,
    marker_field: MarkerField,
}

/// What the schedule measures: the feed-forward check, and the motion
/// before and after coaching.
struct Schedule {
    stage: Stage,
    ff_rms: f64,
    before_coach: Vec<f64>,
    /// With [`Scenario::restore_after_coaching`]: the whole limit cycle
    /// before coaching.
    before_coach_xyz: Vec<[f64; 3]>,
    goal_before: [f64; 3],
    coaching: CoachingMetrics,
    /// Per part of the period (as many as the limit cycle's samples): the
    /// largest `‖C_y‖` in the surface's plane the gesture field gave while
    /// coaching.
    field_by_phase: Vec<f64>,
    min_freq_ratio: f64,
    last_period_seen: u64,
    starts: StageStarts,
}

/// A running scenario.
struct WipeRun<'a> {
    sc: &'a Scenario,
    world: World,
    controller: Controller,
    joints: Option<JointCommander>,
    demo: DemoFeed,
    coaches: Coaches,
    log_tx: Producer<LogRecord>,
    logger: Option<LoggerThread>,
    /// The clock of the log's times.
    clock: LogClock,
    /// `out_dir`, held until the last file is written.
    _out_dir: Option<OutDir>,
    scene: SceneLog,
    out: Output,
    step_us: Vec<f64>,
    deadline_misses: u64,
    transitions: Vec<(f64, String, String, String)>,
    trace: Trace,
    ending: Option<Ending>,
    time_limit_s: f64,
    log_failure_said: bool,
    contact_time: Option<f64>,
    first_contact_peak: f64,
    learned_omega: f64,
    schedule: Schedule,
}

impl<'a> WipeRun<'a> {
    /// The simulator, the controller, the person and the log of `sc`.
    fn new(sc: &'a Scenario) -> Result<Self, Error> {
        let ccfg = sc.effective_controller();
        let gesture_cfg = ccfg.gesture.clone();
        let marker_field = ccfg.markers;
        let sim_cfg = sim_config_for(&sc.robot, sc.surface, sc.rate_hz(), sc.seed)?;
        let position_mode = matches!(sim_cfg.control, ControlMode::JointPosition { .. });
        let world = World::new(sim_cfg.clone())?;
        let chain = world.arm().tool_chain()?;
        let joints = if position_mode {
            Some(JointCommander::new(chain.clone())?)
        } else {
            None
        };
        let controller = match &sc.skill {
            Some(s) => Controller::from_skill(ccfg, s)?,
            None => Controller::new(ccfg)?,
        }
        .with_kinematics(chain.clone())?;
        // The person: a left–right wipe (along y) 3 cm above the surface's centre.
        let c = world.wiping_center();
        let demonstrator = Demonstrator::new(
            WipingPattern::LeftRight,
            [c[0], c[1], c[2] + 0.03],
            [0.0, coach::STROKE_HALF_M],
            sc.demo_frequency_hz,
        )?
        .with_imperfections(0.03, 20.0, 0.001, 120.0, sc.seed)?;
        let (log_tx, logger, out_dir) = start_log(sc, world.arm())?;
        let scene = SceneLog::new(world.arm(), &chain, &sim_cfg.surface, c)?;
        // From a skill the controller starts in Reproduce: the skill's frequency.
        let learned_omega = if sc.skill.is_some() {
            controller.dmp().frequency()
        } else {
            0.0
        };
        Ok(Self {
            sc,
            world,
            controller,
            joints,
            demo: DemoFeed {
                demonstrator,
                next: 0.0,
                last: 0.0,
                first: None,
                lock: Vec::with_capacity((MAX_DEMO_S * 121.0) as usize),
            },
            coaches: Coaches {
                push: coach::push_coach(),
                gestures: coach::gesture_script(
                    c,
                    sc.gesture_reach_m,
                    gesture_cfg.xi_left,
                    sc.gesture_held,
                ),
                markers: None,
                gesture_cfg,
                marker_field,
            },
            log_tx,
            logger,
            clock: LogClock::wall_if(sc.log_wall_clock),
            _out_dir: out_dir,
            scene,
            out: Output::default(),
            step_us: Vec::with_capacity(200_000),
            deadline_misses: 0,
            transitions: Vec::new(),
            trace: Trace::default(),
            ending: None,
            time_limit_s: sc.time_limit_s(),
            log_failure_said: false,
            contact_time: None,
            first_contact_peak: 0.0,
            learned_omega,
            schedule: Schedule {
                stage: Stage::Adapting,
                ff_rms: f64::NAN,
                before_coach: Vec::new(),
                before_coach_xyz: Vec::new(),
                goal_before: [0.0; 3],
                coaching: CoachingMetrics {
                    kind: sc.coach.name().into(),
                    ..CoachingMetrics::default()
                },
                field_by_phase: vec![0.0; coach::CYCLE_SAMPLES],
                min_freq_ratio: 1.0,
                last_period_seen: 0,
                starts: StageStarts::default(),
            },
        })
    }

    /// One control cycle: inputs, the controller's step, the simulator's
    /// step, the log and the schedule.
    fn cycle(&mut self) -> Result<Flow, Error> {
        let t = self.world.time();
        let st = *self.world.state();
        let demo_in = self.demo_input(t)?;
        let coaching_now = matches!(self.controller.phase(), Phase::Adapt | Phase::Coach)
            && matches!(self.schedule.stage, Stage::Coaching { .. });
        let mut markers = [[0.0; 3]; 2];
        let (ext, gesture, with_markers) = if coaching_now {
            self.coach_input(&st, &mut markers)
        } else {
            ([0.0; 3], None, false)
        };
        self.world.set_external_force(ext)?;
        if let Some(g) = &gesture {
            self.note_field(g, &st);
        }
        if with_markers {
            let e = self.coaches.marker_field.error(&st.tool_position, &markers);
            self.note_field_value(e.unwrap_or(0.0).abs());
        }
        let inputs = Inputs {
            demo: demo_in,
            gesture: gesture.as_ref(),
            markers: with_markers.then_some(&markers[..]),
        };
        self.control(&feedback_from_sim(t, &st), &inputs);
        if demo_in.is_some() {
            self.note_lock(t);
        }
        if self.step_us.len().is_multiple_of(LOG_EVERY) {
            push_coach(&mut self.log_tx, self.clock.ns(t), &inputs, ext);
        }
        let cmd = sim_command(&self.out, self.joints.as_mut(), &st.q);
        self.world.step(&cmd)?;
        let st2 = *self.world.state();
        self.observe(&st2);
        let flow = self.end_of_period(&st2);
        if self.sc.coach == CoachSpec::Gesture && coaching_now && self.learned_omega > 0.0 {
            let ratio = self.controller.dmp().frequency() / self.learned_omega;
            self.schedule.min_freq_ratio = self.schedule.min_freq_ratio.min(ratio);
        }
        if flow == Flow::Stop || self.controller.phase() == Phase::Hold {
            return Ok(Flow::Stop);
        }
        if st2.time > self.time_limit_s {
            self.ending = Some(Ending::TimeLimit);
            return Ok(Flow::Stop);
        }
        Ok(Flow::Continue)
    }

    /// A new demonstration sample (at 120 Hz) while the controller learns.
    fn demo_input(&mut self, t: f64) -> Result<Option<([f64; 3], f64)>, Error> {
        if self.controller.phase() != Phase::Demonstrate {
            return Ok(None);
        }
        let mut sample = None;
        let d = &mut self.demo;
        if t >= d.next {
            let s = d.demonstrator.sample(t);
            let gap = if d.last == 0.0 {
                1.0 / 120.0
            } else {
                t - d.last
            };
            sample = Some((s, gap));
            d.last = t;
            d.next += 1.0 / 120.0;
        }
        if t > MAX_DEMO_S {
            return Err(Error::NoConvergence(MAX_DEMO_S));
        }
        Ok(sample)
    }

    /// After the controller took the demonstration sample of time `t`:
    /// whether the oscillator's frequency is within [`DEMO_LOCK_TOLERANCE`]
    /// of the person's true frequency then.
    fn note_lock(&mut self, t: f64) {
        let d = &mut self.demo;
        let t0 = *d.first.get_or_insert(t);
        let person = &d.demonstrator;
        let truth = person.true_frequency_hz(t);
        let osc = self.controller.learner().frequency() / TAU;
        d.lock.push(DemoLockSample {
            periods: (person.true_phase(t) - person.true_phase(t0)) / TAU,
            locked: (osc - truth).abs() <= DEMO_LOCK_TOLERANCE * truth,
        });
    }

    /// The coach's input of this cycle: an external force on the wrist, a
    /// gesture, or the markers (written into `markers`; true when seen).
    fn coach_input(
        &self,
        st: &RobotState,
        markers: &mut [[f64; 3]; 2],
    ) -> ([f64; 3], Option<GestureFrame>, bool) {
        let k = match self.schedule.stage {
            Stage::Coaching { start } => self.controller.dmp().periods().saturating_sub(start),
            _ => 0,
        };
        let frac = self.controller.dmp().phase() / TAU;
        match self.sc.coach {
            CoachSpec::Force | CoachSpec::PositionError => (
                self.coaches.push.force_at(st.time, (k as f64 + frac) * TAU),
                None,
                false,
            ),
            CoachSpec::Gesture => {
                // 0..1 over the coaching, on the script's 12 s clock.
                let local_t = (k as f64 + frac) / GESTURE_COACH_PERIODS as f64;
                let f = self.coaches.gestures.sample(local_t * 12.0);
                ([0.0; 3], f.hand.is_some().then_some(f), false)
            }
            CoachSpec::Markers => match self
                .coaches
                .markers
                .and_then(|h| h.markers_at(k as f64 + frac))
            {
                Some(m) => {
                    *markers = m;
                    ([0.0; 3], None, true)
                }
                None => ([0.0; 3], None, false),
            },
            CoachSpec::None => ([0.0; 3], None, false),
        }
    }

    /// Where in the period the gesture field acts: `‖C_y‖` in x, y at the
    /// tool (what the controller's coach computes from the same frame); the
    /// marker field's `|e|` (27) likewise.
    fn note_field(&mut self, g: &GestureFrame, st: &RobotState) {
        let v = [
            st.tool_velocity[0],
            st.tool_velocity[1],
            st.tool_velocity[2],
        ];
        let Ok(Some(f)) = gesture_coupling(&self.coaches.gesture_cfg, g, &st.tool_position, &v)
        else {
            return;
        };
        self.note_field_value(f.c_y[0].hypot(f.c_y[1]));
    }

    /// The strongest coaching field seen at this part of the period.
    fn note_field_value(&mut self, c: f64) {
        let n = self.schedule.field_by_phase.len();
        let frac = self.controller.dmp().phase() / TAU;
        let k = ((frac * n as f64) as usize).min(n - 1);
        let slot = &mut self.schedule.field_by_phase[k];
        *slot = slot.max(c);
    }

    /// One timed controller step, and what its transition changes.
    fn control(&mut self, fb: &perimo_controller::Feedback, inputs: &Inputs<'_>) {
        let t0 = Instant::now();
        self.controller.step(fb, inputs, &mut self.out);
        let us = t0.elapsed().as_secs_f64() * 1e6;
        self.step_us.push(us);
        if us > 1e6 / self.sc.rate_hz() {
            self.deadline_misses += 1;
        }
        if let Some(tr) = self.out.transition {
            self.on_transition(&tr);
        }
    }

    fn on_transition(&mut self, tr: &Transition) {
        self.transitions.push((
            tr.time,
            tr.from.name().to_string(),
            tr.to.name().to_string(),
            tr.reason.to_string(),
        ));
        push_transition(&mut self.log_tx, tr, self.clock.ns(tr.time));
        if self.sc.progress {
            crate::esay!(
                "[{:7.2} s] {} -> {}: {}",
                tr.time,
                tr.from,
                tr.to,
                tr.reason
            );
        }
        if tr.to == Phase::Reproduce {
            self.learned_omega = self.controller.dmp().frequency();
        }
        if tr.to == Phase::Adapt && self.contact_time.is_none() {
            self.contact_time = Some(tr.time);
        }
        if tr.to == Phase::Hold {
            self.ending = Some(Ending::Held(tr.reason.to_string()));
        }
    }

    /// The state after the simulator's step: the trace, the first contact's
    /// peak, and the log.
    fn observe(&mut self, st: &RobotState) {
        let f_true = st.wrench_true_base[2];
        if let Some(tc) = self.contact_time
            && st.time - tc <= 1.0
        {
            self.first_contact_peak = self.first_contact_peak.max(f_true);
        }
        let dmp = self.controller.dmp();
        self.trace.push(
            st.time,
            f_true,
            self.out.desired_force,
            st.tool_position,
            self.controller.phase(),
            dmp.phase(),
            dmp.frequency() / TAU,
            st.in_contact,
        );
        // It is a queue: logging never blocks.
        let k = self.step_us.len();
        let t_ns = self.clock.ns(st.time);
        if k.is_multiple_of(LOG_EVERY) {
            let fb = feedback_from_sim(st.time, st);
            push_dense(
                &mut self.log_tx,
                t_ns,
                &fb,
                &st.qd,
                &self.out,
                &self.controller,
            );
        }
        if k.is_multiple_of(SCENE_EVERY) {
            self.scene.push_scene(&mut self.log_tx, &st.q, t_ns);
            say_log_failure_once(self.logger.as_ref(), &mut self.log_failure_said, st.time);
        }
    }

    /// Once per DMP period: the weights, the learned path, progress, and
    /// the schedule of the run (adapt, the feed-forward check, coaching,
    /// settling).
    fn end_of_period(&mut self, st: &RobotState) -> Flow {
        let period = self.controller.dmp().periods();
        if period == self.schedule.last_period_seen || self.controller.phase() == Phase::Demonstrate
        {
            return Flow::Continue;
        }
        self.schedule.last_period_seen = period;
        let t_ns = self.clock.ns(st.time);
        push_weights(&mut self.log_tx, self.controller.dmp(), period, t_ns);
        self.scene
            .push_path(&mut self.log_tx, self.controller.dmp(), t_ns);
        if self.contact_time.is_none() {
            return Flow::Continue;
        }
        if self.sc.progress {
            self.print_progress();
        }
        self.advance_schedule(st.time)
    }

    fn print_progress(&self) {
        let adapted = self.controller.adapted_periods();
        let pm = self
            .trace
            .last_period_metrics(self.sc.rate_hz(), self.controller.dmp().frequency());
        // A bar over the adaptation periods (then the feed-forward check and
        // the coaching follow).
        let total = self.sc.periods.max(1) as u64;
        let width = 20;
        let k = (adapted.min(total) * width / total) as usize;
        crate::esay!(
            "[{}{}] period {:3}  {:>12}  |F-F0| mean {:5.2} N  rms {:5.2} N  contact {:5.1} %",
            "#".repeat(k),
            ".".repeat(width as usize - k),
            adapted,
            self.controller.phase().name(),
            pm.0,
            pm.1,
            100.0 * pm.2
        );
    }

    fn advance_schedule(&mut self, time: f64) -> Flow {
        let adapted = self.controller.adapted_periods();
        // The stages after adaptation count DMP periods, not adapted ones:
        // a period that loses contact (the feed-forward check after too
        // few periods) starts the adaptation's count again, and the stage
        // would then never end.
        let period = self.controller.dmp().periods();
        let omega = self.controller.dmp().frequency();
        let s = &mut self.schedule;
        match s.stage {
            Stage::Adapting if adapted >= self.sc.periods as u64 => {
                // The adaptation's result, then one period of the learned
                // feed-forward alone (force feedback and learning off, §6).
                self.trace.mark_final(self.sc.rate_hz(), omega);
                self.controller.set_feedback(false);
                s.starts.feed_forward_s = Some(time);
                s.stage = Stage::FeedForward {
                    start: period,
                    time,
                };
            }
            Stage::FeedForward { start, time } if period > start => {
                s.ff_rms = self.trace.rms_after(time);
                self.controller.set_feedback(true);
                if self.sc.coach == CoachSpec::None {
                    return Flow::Stop;
                }
                let dmp = self.controller.dmp();
                s.before_coach = coach::limit_cycle(dmp);
                if self.sc.restore_after_coaching {
                    s.before_coach_xyz = metrics::limit_cycle_xyz(dmp);
                }
                s.goal_before = [dmp.goal()[0], dmp.goal()[1], dmp.goal()[2]];
                if self.sc.coach == CoachSpec::Markers {
                    self.coaches.markers = Some(coach::marker_hand(dmp));
                }
                s.stage = Stage::Coaching { start: period };
            }
            Stage::Coaching { start } if period >= start + coach_periods(self.sc.coach) => {
                s.starts.after_coaching_s = Some(time);
                s.stage = Stage::Settling { start: period };
            }
            Stage::Settling { start } if period >= start + SETTLE_AFTER_COACH => {
                let dmp = self.controller.dmp();
                let after = coach::limit_cycle(dmp);
                coach::fill_coaching(
                    &mut s.coaching,
                    self.sc.coach,
                    &s.before_coach,
                    &after,
                    &s.goal_before,
                    dmp.goal(),
                    &s.field_by_phase,
                );
                if !self.sc.restore_after_coaching {
                    return Flow::Stop;
                }
                // Fig. 10: "switched back to the original motion pattern".
                s.coaching.coached_distance_m = Some(metrics::planar_distance(
                    &s.before_coach_xyz,
                    &metrics::limit_cycle_xyz(dmp),
                ));
                let restored = self.controller.restore_original();
                push_restore(&mut self.log_tx, self.clock.ns(time), restored);
                s.coaching.restored_at_s = restored.then_some(time);
                s.stage = Stage::Restored { start: period };
            }
            Stage::Restored { start } if period >= start + RESTORED_PERIODS => {
                s.coaching.restored_distance_m = Some(metrics::planar_distance(
                    &s.before_coach_xyz,
                    &metrics::limit_cycle_xyz(self.controller.dmp()),
                ));
                return Flow::Stop;
            }
            _ => {}
        }
        Flow::Continue
    }

    /// The metrics, the skill, and the files of the run.
    fn finish(mut self, wall: Instant) -> Result<RunResult, Error> {
        let sc = self.sc;
        let ending = self.ending.take().unwrap_or(Ending::Completed);
        if sc.coach == CoachSpec::Gesture {
            self.schedule.coaching.slow_down_ratio = self.schedule.min_freq_ratio;
        }
        let periods = self.trace.period_metrics();
        let (fm, fr, fc) = self
            .trace
            .final_metrics
            .unwrap_or((f64::NAN, f64::NAN, 0.0));
        let metrics = Metrics {
            robot: sc.robot.name(),
            surface: sc.surface.to_string(),
            method: sc.method().name().into(),
            rate_hz: sc.rate_hz(),
            force_target_n: sc.force_n(),
            demo_frequency_hz: sc.demo_frequency_hz,
            learned_frequency_hz: self.learned_omega / TAU,
            demo_converged_s: self.controller.learner().converged_at().unwrap_or(f64::NAN),
            task: TaskMetrics::of(
                &periods,
                self.schedule.starts,
                &self.demo.lock,
                self.demo.first,
                self.contact_time.map(|_| self.first_contact_peak),
            ),
            periods,
            final_: FinalMetrics {
                force_mean_error_n: fm,
                force_rms_error_n: fr,
                contact_fraction: fc,
                feedforward_only_force_rms_error_n: self.schedule.ff_rms,
                first_contact_peak_force_n: self.first_contact_peak,
            },
            coaching: self.schedule.coaching,
            deadline_misses: self.deadline_misses,
            control_step_us: StepTiming::of(&mut self.step_us),
            transitions: self.transitions,
            log_records_dropped: self.log_tx.dropped(),
            simulated_s: self.world.time(),
            wall_s: wall.elapsed().as_secs_f64(),
            aborted: ending.aborted(),
        };
        let mut skill = self.controller.skill();
        // Learned: from a demonstration that converged, or from a skill.
        skill.origin = Some(crate::skills::origin(
            &sc.robot.name(),
            sc.controller.space,
            self.learned_omega > 0.0,
        ));
        // Every file is attempted whatever happened to the others.
        let mut write_failures = Vec::new();
        drop(self.log_tx);
        // The skill the run saves, attached to its log.
        let skill_attachment = perimo_log::LogAttachment {
            name: "skill.json".into(),
            media_type: "application/json".into(),
            data: skill.to_json().into_bytes(),
        };
        if let Some(lt) = self.logger
            && let Err(e) = lt.finish_with(vec![skill_attachment])
        {
            write_failures.push((format!("log: {e}"), None));
        }
        if let Some(dir) = &sc.out_dir {
            let (saved, err) = crate::skills::save_with_fallback(&skill, &dir.join("skill.json"));
            if let Some(e) = err {
                write_failures.push((e.to_string(), saved));
            }
            let json = serde_json::to_string_pretty(&metrics).expect("metrics are plain data");
            let (saved, err) =
                crate::skills::write_with_fallback(&(json + "\n"), &dir.join("metrics.json"));
            if let Some(e) = err {
                write_failures.push((e.to_string(), saved));
            }
        }
        let t = self.trace;
        Ok(RunResult {
            metrics,
            skill,
            time: t.time,
            force: t.force,
            desired_force: t.desired,
            position: t.position,
            phase: t.phase,
            phi: t.phi,
            frequency_hz: t.freq,
            ending,
            write_failures,
        })
    }
}

/// The log queue, its logger thread writing `dir/run.mcap` and `dir` held
/// for this run (none without a directory: the queue then only counts what
/// it drops). The log carries the robot (`urdf`), the run's metadata and
/// its configuration (`scenario.json`).
#[allow(clippy::type_complexity)]
fn start_log(
    sc: &Scenario,
    arm: &perimo_sim::Arm,
) -> Result<(Producer<LogRecord>, Option<LoggerThread>, Option<OutDir>), Error> {
    let (tx, rx) = rtqueue::channel::<LogRecord>(1 << 14);
    let Some(dir) = sc.out_dir.as_deref() else {
        // Nobody reads: the queue fills and counts what it drops.
        drop(rx);
        return Ok((tx, None, None));
    };
    let held = OutDir::claim(dir, sc.overwrite, "pass --overwrite", "perimo wipe")?;
    let clock = LogClock::wall_if(sc.log_wall_clock);
    let config = serde_json::json!({
        "robot": sc.robot.name(),
        "surface": sc.surface.to_string(),
        "periods": sc.periods,
        "coach": sc.coach.name(),
        "seed": sc.seed,
        "demo_frequency_hz": sc.demo_frequency_hz,
        "from_skill": sc.skill.is_some(),
        "allow_foreign_skill": sc.allow_foreign_skill,
        "log_wall_clock": sc.log_wall_clock,
        "gesture_reach_m": sc.gesture_reach_m,
        "gesture_held": sc.gesture_held.name(),
        "restore_after_coaching": sc.restore_after_coaching,
        "controller": sc.effective_controller(),
    });
    let metadata = run_metadata(
        &[
            ("command", "perimo wipe".into()),
            ("robot", sc.robot.name()),
            ("surface", sc.surface.to_string()),
            ("method", sc.method().name().into()),
            ("rate_hz", sc.rate_hz().to_string()),
            ("force_target_n", sc.force_n().to_string()),
            ("seed", sc.seed.to_string()),
            ("periods", sc.periods.to_string()),
            ("coach", sc.coach.name().into()),
            ("demo_frequency_hz", sc.demo_frequency_hz.to_string()),
            ("from_skill", sc.skill.is_some().to_string()),
        ],
        clock,
        crate::clock::unix_now_ns(),
    );
    let opts = McapLoggerOptions {
        joint_names: arm.joint_names().to_vec(),
        robot: Some(robot_description(arm)),
        metadata,
        attachments: vec![perimo_log::LogAttachment {
            name: "scenario.json".into(),
            media_type: "application/json".into(),
            data: serde_json::to_vec_pretty(&config).unwrap_or_default(),
        }],
        ..McapLoggerOptions::default()
    };
    let l = McapLogger::create_with_options(dir.join("run.mcap"), opts)?;
    let thread = LoggerThread::spawn(l, rx, std::time::Duration::from_millis(20))?;
    Ok((tx, Some(thread), Some(held)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use perimo_log::reader::{Column, read_columns};

    /// A coached run writes what the coach did on `/coach`: the pushes of
    /// `--coach force`, with their force, inside the coached part of the run.
    #[test]
    fn a_coached_run_logs_the_coach() {
        let dir = std::env::temp_dir().join(format!("perimo-coach-log-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut sc = Scenario::new(
            perimo_sim::RobotModel::KukaLwr4,
            SurfaceSpec::Flat,
            Method::ChangeReference,
        );
        sc.periods = 2;
        sc.coach = CoachSpec::Force;
        sc.out_dir = Some(dir.clone());
        let r = run_scenario(&sc, None).unwrap();
        assert!(r.metrics.aborted.is_none(), "{:?}", r.metrics.aborted);
        let log = read_columns(&dir.join("run.mcap")).unwrap();
        let coach = log.get("/coach").expect("a /coach topic with messages");
        let col = |name: &str| &coach.iter().find(|(k, _)| k == name).unwrap().1;
        let Column::Texts(source) = col("source") else {
            panic!("source is not text");
        };
        assert!(source.iter().all(|s| s == "push"), "{source:?}");
        let Column::Vectors(force, 3) = col("force") else {
            panic!("force is not (N, 3)");
        };
        // 15 N half-sine pulses along +x.
        let peak = force.chunks(3).map(|f| f[0]).fold(0.0, f64::max);
        assert!((peak - 15.0).abs() < 0.5, "peak push {peak} N");
        assert!(force.chunks(3).all(|f| f[1] == 0.0 && f[2] == 0.0));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
