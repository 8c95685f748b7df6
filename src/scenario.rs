//! The main job: a whole wiping scenario on the built-in simulator — a
//! simulated person demonstrates, the arm learns, finds the surface, holds
//! the contact force, is coached, and the run is measured and logged.

use crate::controller::{
    Controller, ControllerConfig, Feedback, Inputs, JointCommander, Output, Phase,
};
use crate::mcaplog::{
    AdaptationRecord, ForceRecord, JointStateRecord, LogLevel, LogRecord, LoggerThread,
    MAX_LOG_WEIGHTS, McapLogger, McapLoggerOptions, PathPointRecord, PhaseRecord, PoseRecord,
    SceneRecord, SurfaceRecord, TransitionRecord, WeightsRecord,
};
use crate::rtqueue;
use perimo_adapt::{Chain, GestureFrame, GestureKind, Method};
use perimo_sim::{
    Command, ControlMode, Demonstrator, GestureCoach, GestureSegment, Hand, ImpedanceCommand,
    PushCoach, PushPulse, RobotModel, SimConfig, Surface, WipingPattern, World,
};
use serde::Serialize;
use std::f64::consts::TAU;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// The surface of a scenario, as on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum SurfaceSpec {
    /// A horizontal table.
    Flat,
    /// A table tilted about the x axis (its height changes along the left–right wipe), degrees.
    Tilted {
        /// Tilt, degrees.
        degrees: f64,
    },
    /// A curved surface under the wiping motion (a sphere whose top is at the
    /// wiping centre), radius in m.
    Curved {
        /// Radius, m.
        radius_m: f64,
    },
    /// A step across the motion at the centre, height in m.
    Step {
        /// Step height, m.
        height_m: f64,
    },
}

impl std::str::FromStr for SurfaceSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let num = |v: &str, what: &str| -> Result<f64, String> {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("`{v}` is not a number ({what})"))
        };
        match s.split_once(':') {
            None if s == "flat" => Ok(SurfaceSpec::Flat),
            Some(("tilted", v)) => {
                let d = num(v, "degrees")?;
                if d.abs() > 30.0 {
                    return Err(format!("tilt {d}° is outside ±30°"));
                }
                Ok(SurfaceSpec::Tilted { degrees: d })
            }
            Some(("curved", v)) => {
                let r = num(v, "radius in m")?;
                if !(0.2..=10.0).contains(&r) {
                    return Err(format!("radius {r} m is outside 0.2–10 m"));
                }
                Ok(SurfaceSpec::Curved { radius_m: r })
            }
            Some(("step", v)) => {
                let h = num(v, "height in m")?;
                if h.abs() > 0.05 {
                    return Err(format!("step {h} m is outside ±0.05 m"));
                }
                Ok(SurfaceSpec::Step { height_m: h })
            }
            _ => Err(format!(
                "`{s}` is not one of flat, tilted:DEG, curved:RADIUS_M, step:HEIGHT_M"
            )),
        }
    }
}

impl std::fmt::Display for SurfaceSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SurfaceSpec::Flat => write!(f, "flat"),
            SurfaceSpec::Tilted { degrees } => write!(f, "tilted:{degrees}"),
            SurfaceSpec::Curved { radius_m } => write!(f, "curved:{radius_m}"),
            SurfaceSpec::Step { height_m } => write!(f, "step:{height_m}"),
        }
    }
}

/// Who coaches during a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CoachSpec {
    /// Nobody.
    None,
    /// Pushes on the wrist at a part of the period (Figs. 8–9).
    Force,
    /// Gestures: a pull, pointing to a new centre, an open hand (Figs. 10, 12).
    Gesture,
    /// Motion-capture markers near the tool (eq. (27)).
    Markers,
}

impl std::str::FromStr for CoachSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(CoachSpec::None),
            "force" => Ok(CoachSpec::Force),
            "gesture" => Ok(CoachSpec::Gesture),
            "markers" => Ok(CoachSpec::Markers),
            _ => Err(format!("`{s}` is not one of none, force, gesture, markers")),
        }
    }
}

/// Robot names on the command line.
pub fn parse_robot(s: &str) -> Result<RobotModel, String> {
    match s {
        "kuka-lwr4" | "lwr4" | "kuka" => Ok(RobotModel::KukaLwr4),
        "armar3" | "armar-iii" => Ok(RobotModel::Armar3),
        "cbi" | "cb-i" => Ok(RobotModel::Cbi),
        _ => Err(format!("`{s}` is not one of kuka-lwr4, armar3, cbi")),
    }
}

/// The command-line name of a robot.
#[must_use]
pub fn robot_name(r: RobotModel) -> &'static str {
    match r {
        RobotModel::KukaLwr4 => "kuka-lwr4",
        RobotModel::Armar3 => "armar3",
        RobotModel::Cbi => "cbi",
    }
}

/// A whole scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The arm.
    pub robot: RobotModel,
    /// The surface.
    pub surface: SurfaceSpec,
    /// The adaptation law.
    pub method: Method,
    /// Desired force, N.
    pub force_n: f64,
    /// Periods of adaptation after contact (before coaching and the feed-forward check).
    pub periods: usize,
    /// The coach.
    pub coach: CoachSpec,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Seed of the demonstrator's and the sensor's noise.
    pub seed: u64,
    /// Output directory (run.mcap, metrics.json, skill.json); `None` writes nothing.
    pub out_dir: Option<PathBuf>,
    /// The controller's configuration (method, force and rate are set from the fields above).
    pub controller: ControllerConfig,
    /// Frequency of the demonstration, Hz.
    pub demo_frequency_hz: f64,
    /// Print progress to stderr.
    pub progress: bool,
    /// Start from this skill instead of a demonstration.
    pub skill: Option<perimo_dmp::Skill>,
    /// The robot's URDF, if not the one in the source tree's `robots/`
    /// (e.g. a copy installed with the Python package); same frame names.
    pub urdf_path: Option<PathBuf>,
}

impl Scenario {
    /// A scenario for `robot` on `surface` with `method`: 6 N, 15 periods of
    /// adaptation, no coach, 500 Hz, seed 1, nothing written. (`perimo wipe`
    /// defaults to the LWR-4 on a 10° tilted table with a force coach.)
    #[must_use]
    pub fn new(robot: RobotModel, surface: SurfaceSpec, method: Method) -> Self {
        Self {
            robot,
            surface,
            method,
            force_n: 6.0,
            periods: 15,
            coach: CoachSpec::None,
            rate_hz: 500.0,
            seed: 1,
            out_dir: None,
            controller: ControllerConfig::new(method, 500.0),
            demo_frequency_hz: 0.8,
            progress: false,
            skill: None,
            urdf_path: None,
        }
    }

    /// The sim's surface for this scenario, placed under the robot's wiping centre.
    #[must_use]
    pub fn sim_surface(&self) -> Surface {
        let c = self.robot.nominal_wiping_center();
        match self.surface {
            SurfaceSpec::Flat => Surface::Flat { height: c[2] },
            // The wipe runs along y: tilt about x, and lay the cylinder's axis
            // along x, so that the height changes along the motion.
            SurfaceSpec::Tilted { degrees } => Surface::Tilted {
                height: c[2],
                angle_x_rad: degrees.to_radians(),
                angle_y_rad: 0.0,
                center: [c[0], c[1]],
            },
            // A sphere: along the wipe (x constant) it curves the path exactly
            // as a cylinder across it would, and its contact with the sponge
            // is a single smooth point (parry's cylinder–box contact switches
            // between polygonal features and makes the force jump).
            SurfaceSpec::Curved { radius_m } => Surface::Sphere {
                radius: radius_m,
                center: [c[0], c[1]],
                top_height: c[2],
            },
            SurfaceSpec::Step { height_m } => Surface::Step {
                height: c[2],
                step_height: height_m,
                edge_x: c[0],
            },
        }
    }
}

/// Metrics of one period of adaptation (`metrics.json`, `periods`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PeriodMetrics {
    /// Period index from first contact.
    pub index: usize,
    /// Controller phase at the period's end.
    pub phase: String,
    /// Mean of |F − F_0| over the period, N.
    pub force_mean_error_n: f64,
    /// RMS of F − F_0, N.
    pub force_rms_error_n: f64,
    /// Fraction of the period in contact.
    pub contact_fraction: f64,
    /// Largest force, N.
    pub peak_force_n: f64,
}

/// The final figures (`metrics.json`, `final`).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct FinalMetrics {
    /// Mean |F − F_0| over the last adaptation period, N.
    pub force_mean_error_n: f64,
    /// RMS force error over the last adaptation period, N.
    pub force_rms_error_n: f64,
    /// Contact fraction over the last adaptation period.
    pub contact_fraction: f64,
    /// RMS force error over a period replayed with force feedback (and
    /// learning) switched off after learning: the learned feed-forward alone, N.
    pub feedforward_only_force_rms_error_n: f64,
    /// Peak force within 1 s of the first contact, N.
    pub first_contact_peak_force_n: f64,
}

/// What coaching did (`metrics.json`, `coaching`).
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct CoachingMetrics {
    /// The coach (`none`, `force`, `gesture`, `markers`).
    pub kind: String,
    /// What was coached, in words.
    pub description: String,
    /// Largest change of the motion (limit cycle) inside the coached part of the period, m.
    pub change_inside_m: f64,
    /// Largest change outside the coached part, m.
    pub change_outside_m: f64,
    /// Movement of the centre of the motion (goal), m, for one-finger pointing.
    pub goal_shift_m: [f64; 3],
    /// Lowest frequency / learned frequency while the open hand was shown.
    pub slow_down_ratio: f64,
    /// Mean displacement of the motion towards the pulling hand, m.
    pub pull_shift_m: f64,
}

/// Control step timing (`metrics.json`, `control_step_us`).
#[derive(Debug, Clone, Serialize, PartialEq, Default)]
pub struct StepTiming {
    /// Median, µs.
    pub median: f64,
    /// 99th percentile, µs.
    pub p99: f64,
    /// Largest, µs.
    pub max: f64,
}

/// Everything `metrics.json` holds.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Metrics {
    /// Robot.
    pub robot: String,
    /// Surface.
    pub surface: String,
    /// Adaptation law.
    pub method: String,
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// Desired force, N.
    pub force_target_n: f64,
    /// True (mean) frequency of the demonstration, Hz.
    pub demo_frequency_hz: f64,
    /// Frequency the controller learned, Hz.
    pub learned_frequency_hz: f64,
    /// Seconds of demonstration until the frequency converged.
    pub demo_converged_s: f64,
    /// Per period of adaptation.
    pub periods: Vec<PeriodMetrics>,
    /// The final figures.
    #[serde(rename = "final")]
    pub final_: FinalMetrics,
    /// Coaching.
    pub coaching: CoachingMetrics,
    /// Control steps that took longer than one control period.
    pub deadline_misses: u64,
    /// Control step timing.
    pub control_step_us: StepTiming,
    /// Every phase transition: (time s, from, to, reason).
    pub transitions: Vec<(f64, String, String, String)>,
    /// Log records dropped because the log queue was full.
    pub log_records_dropped: u64,
    /// Simulated seconds.
    pub simulated_s: f64,
    /// Wall-clock seconds of the run.
    pub wall_s: f64,
    /// Why the run ended early, if it did.
    pub aborted: Option<String>,
}

/// A scenario failed before or while running.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] crate::controller::ConfigError),
    /// The simulator refused.
    #[error("simulator: {0}")]
    Sim(#[from] perimo_sim::SimError),
    /// Kinematics could not be loaded.
    #[error("kinematics: {0}")]
    Kinematics(#[from] perimo_adapt::AdaptError),
    /// The log could not be written.
    #[error("log: {0}")]
    Log(#[from] crate::mcaplog::McapLogError),
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// The skill could not be saved.
    #[error("skill: {0}")]
    Skill(#[from] perimo_dmp::DmpError),
    /// The demonstration did not converge in time.
    #[error("the demonstration did not converge within {0} s")]
    NoConvergence(f64),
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
}

/// The phase and frequency (rad/s) of the motion: the oscillator's estimate
/// while the controller learns from the demonstration, the DMP's after.
pub(crate) fn phase_estimate(c: &Controller) -> (f64, f64) {
    if c.phase() == Phase::Demonstrate {
        (c.learner().oscillator().phase(), c.learner().frequency())
    } else {
        (c.dmp().phase(), c.dmp().frequency())
    }
}

/// The simulator of a scenario (and of the daemon's built-in simulator and
/// the sim-server): `robot` at `rate_hz` with the surface under its wiping
/// centre, 0.05 N of sensor noise and a 100 Hz low-pass on the sensor.
#[must_use]
pub fn sim_config(robot: RobotModel, surface: SurfaceSpec, rate_hz: f64, seed: u64) -> SimConfig {
    let mut c = SimConfig::for_robot(robot);
    c.rate_hz = rate_hz;
    c.seed = seed;
    c.surface = Scenario::new(robot, surface, Method::ChangeReference).sim_surface();
    c.sensor.noise_std_n = 0.05;
    c.sensor.lowpass_cutoff_hz = 100.0;
    c
}

/// The full-scale duration of the demonstration before giving up, s.
const MAX_DEMO_S: f64 = 60.0;

/// Runs a scenario to the end (or until `stop` is set, e.g. by SIGINT: the
/// log is then finished and the skill saved all the same).
pub fn run_scenario(
    sc: &Scenario,
    stop: Option<Arc<AtomicBool>>,
) -> Result<RunResult, ScenarioError> {
    let wall = Instant::now();
    let mut ccfg = sc.controller.clone();
    ccfg.rate_hz = sc.rate_hz;
    ccfg.force_target_n = sc.force_n;
    ccfg.adaptation.method = sc.method;
    ccfg.force_limit_n = ccfg.force_limit_n.max(3.0 * sc.force_n);
    let mut sim_cfg = sim_config(sc.robot, sc.surface, sc.rate_hz, sc.seed);
    if let Some(p) = &sc.urdf_path {
        sim_cfg.urdf_path = Some(p.clone());
    }
    let position_mode = matches!(sim_cfg.control, ControlMode::JointPosition { .. });
    let mut world = World::new(sim_cfg.clone())?;
    let chain = Chain::from_urdf_file(sim_cfg.urdf(), "base_link", "tool_tip")?;
    let mut joints = if position_mode {
        Some(JointCommander::new(chain.clone())?)
    } else {
        None
    };
    let mut controller = match &sc.skill {
        Some(s) => Controller::from_skill(ccfg.clone(), s)?,
        None => Controller::new(ccfg.clone())?,
    }
    .with_kinematics(chain.clone())?;

    // The person: a left–right wipe (along y) 3 cm above the surface's centre.
    let c = sc.robot.nominal_wiping_center();
    let mut demo = Demonstrator::new(
        WipingPattern::LeftRight,
        [c[0], c[1], c[2] + 0.03],
        [0.0, 0.08],
        sc.demo_frequency_hz,
    )?
    .with_imperfections(0.03, 20.0, 0.001, 120.0, sc.seed)?;
    let push = PushCoach::new(
        vec![PushPulse {
            direction: [1.0, 0.0, 0.0],
            magnitude_n: 15.0,
            phase_start: 0.15,
            phase_end: 0.35,
        }],
        0,
        4,
    )?;
    let gestures = gesture_script(sc.robot);

    // Logging: records go through a bounded queue to the logger thread.
    let (mut log_tx, log_rx) = rtqueue::channel::<LogRecord>(1 << 14);
    let logger = match &sc.out_dir {
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(|source| ScenarioError::Io {
                path: dir.clone(),
                source,
            })?;
            let opts = McapLoggerOptions {
                joint_names: perimo_sim::JOINT_NAMES
                    .iter()
                    .map(|s| s.to_string())
                    .collect(),
                ..McapLoggerOptions::default()
            };
            let l = McapLogger::create_with_options(dir.join("run.mcap"), opts)?;
            Some(LoggerThread::spawn(
                l,
                log_rx,
                std::time::Duration::from_millis(20),
            )?)
        }
        None => None,
    };
    let link_chains: Vec<Chain> = (1..=7)
        .map(|i| Chain::from_urdf_file(sim_cfg.urdf(), "base_link", &format!("link_{i}")))
        .collect::<Result<_, _>>()?;
    let mut link_ws: Vec<_> = link_chains.iter().map(Chain::workspace).collect();
    let mut tool_ws = chain.workspace();
    let surface_rec = surface_record(&sim_cfg.surface, c);

    let dt = 1.0 / sc.rate_hz;
    let ns = |t: f64| (t * 1e9) as u64;
    let mut out = Output::default();
    let mut next_demo = 0.0;
    let mut last_demo_t = 0.0;
    let mut step_us: Vec<f64> = Vec::with_capacity(200_000);
    let mut deadline_misses = 0u64;
    let mut transitions = Vec::new();
    let mut result_trace = Trace::default();
    let mut aborted = None;
    let mut contact_time: Option<f64> = None;
    let mut first_contact_peak: f64 = 0.0;
    let mut stage = Stage::Adapting;
    let mut ff_rms = f64::NAN;
    let mut before_coach: Vec<f64> = Vec::new();
    let mut coaching = CoachingMetrics {
        kind: format!("{:?}", sc.coach).to_lowercase(),
        ..CoachingMetrics::default()
    };
    let mut min_freq_ratio: f64 = 1.0;
    // From a skill the controller starts in Reproduce: the skill's frequency.
    let mut learned_omega = if sc.skill.is_some() {
        controller.dmp().frequency()
    } else {
        0.0
    };
    let mut goal_before = [0.0; 3];
    let coach_periods = 4u64;
    let settle_after_coach = 3u64;
    let mut last_period_seen = 0u64;
    let marker_offsets = [[-0.02, 0.0, 0.03], [-0.02, 0.0, 0.0]];

    loop {
        if stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed)) {
            aborted = Some("stopped by signal".into());
            break;
        }
        let t = world.time();
        let st = *world.state();
        // Inputs.
        let mut demo_in = None;
        if controller.phase() == Phase::Demonstrate {
            if t >= next_demo {
                let s = demo.sample(t);
                let gap = if last_demo_t == 0.0 {
                    1.0 / 120.0
                } else {
                    t - last_demo_t
                };
                demo_in = Some((s, gap));
                last_demo_t = t;
                next_demo += 1.0 / 120.0;
            }
            if t > MAX_DEMO_S {
                return Err(ScenarioError::NoConvergence(MAX_DEMO_S));
            }
        }
        let adapted = controller.adapted_periods();
        let in_contact_phase = matches!(controller.phase(), Phase::Adapt | Phase::Coach);
        let coaching_now = in_contact_phase && matches!(stage, Stage::Coaching { .. });
        // Coach input.
        let mut gframe: Option<GestureFrame> = None;
        let mut markers_buf = [[0.0; 3]; 2];
        let mut markers_in: Option<&[[f64; 3]]> = None;
        let mut ext = [0.0; 3];
        if coaching_now {
            let k = match stage {
                Stage::Coaching { start } => adapted.saturating_sub(start),
                _ => 0,
            };
            let frac = controller.dmp().phase() / TAU;
            match sc.coach {
                CoachSpec::Force => ext = push.force_at(t, (k as f64 + frac) * TAU),
                CoachSpec::Gesture => {
                    let local_t = (k as f64 + frac) / coach_periods as f64; // 0..1 over the coaching
                    let f = gestures.sample(local_t * 12.0);
                    if f.active_hand.is_some() {
                        gframe = Some(to_adapt_frame(&f));
                    }
                }
                CoachSpec::Markers => {
                    if (0.2..0.35).contains(&frac) {
                        for (m, o) in markers_buf.iter_mut().zip(&marker_offsets) {
                            *m = [
                                st.tool_position[0] + o[0],
                                st.tool_position[1] + o[1],
                                st.tool_position[2] + o[2],
                            ];
                        }
                        markers_in = Some(&markers_buf);
                    }
                }
                CoachSpec::None => {}
            }
        }
        world.set_external_force(ext)?;
        let fb = Feedback::from_sim(t, &st);
        let inputs = Inputs {
            demo: demo_in,
            gesture: gframe.as_ref(),
            markers: markers_in,
        };
        let t0 = Instant::now();
        controller.step(&fb, &inputs, &mut out);
        let us = t0.elapsed().as_secs_f64() * 1e6;
        step_us.push(us);
        if us > dt * 1e6 {
            deadline_misses += 1;
        }
        if let Some(tr) = out.transition {
            transitions.push((
                tr.time,
                tr.from.name().to_string(),
                tr.to.name().to_string(),
                tr.reason.to_string(),
            ));
            log_tx.push(LogRecord::Transition(TransitionRecord {
                timestamp_ns: ns(tr.time),
                from: tr.from.to_msg(),
                to: tr.to.to_msg(),
                reason: tr.reason,
                level: if tr.to == Phase::Hold {
                    LogLevel::Warning
                } else {
                    LogLevel::Info
                },
            }));
            if sc.progress {
                eprintln!(
                    "[{:7.2} s] {} -> {}: {}",
                    tr.time,
                    tr.from.name(),
                    tr.to.name(),
                    tr.reason
                );
            }
            if tr.to == Phase::Reproduce {
                learned_omega = controller.dmp().frequency();
            }
            if tr.to == Phase::Adapt && contact_time.is_none() {
                contact_time = Some(tr.time);
            }
            if tr.to == Phase::Hold {
                aborted = Some(format!("hold: {}", tr.reason));
            }
        }
        let cmd = to_sim_command(&out, joints.as_mut(), &st.q);
        world.step(&cmd)?;
        let st2 = world.state();
        let f_true = st2.wrench_true_base[2];
        if let Some(tc) = contact_time
            && st2.time - tc <= 1.0
        {
            first_contact_peak = first_contact_peak.max(f_true);
        }
        result_trace.push(
            st2.time,
            f_true,
            out.desired_force,
            st2.tool_position,
            controller.phase(),
            controller.dmp().phase(),
            controller.dmp().frequency() / TAU,
            st2.in_contact,
        );

        // Logging (every 4th cycle for the dense topics; it is a queue, it never blocks).
        let k = step_us.len();
        if k.is_multiple_of(4) {
            let q4 = quat_xyzw(st2.tool_orientation);
            log_tx.push(LogRecord::ToolPose(PoseRecord {
                timestamp_ns: ns(st2.time),
                position: st2.tool_position,
                orientation: q4,
            }));
            log_tx.push(LogRecord::DesiredPose(PoseRecord {
                timestamp_ns: ns(st2.time),
                position: out.command.position,
                orientation: q4,
            }));
            log_tx.push(LogRecord::Force(ForceRecord {
                timestamp_ns: ns(st2.time),
                measured: [st2.wrench_base[0], st2.wrench_base[1], st2.wrench_base[2]],
                desired: [0.0, 0.0, out.desired_force],
            }));
            let estimate = phase_estimate(&controller);
            log_tx.push(LogRecord::Phase(PhaseRecord {
                timestamp_ns: ns(st2.time),
                controller_phase: controller.phase().to_msg(),
                phi: estimate.0,
                omega: estimate.1,
                period_index: controller.dmp().periods(),
            }));
            log_tx.push(LogRecord::JointState(JointStateRecord {
                timestamp_ns: ns(st2.time),
                dof: 7,
                position: st2.q,
                velocity: st2.qd,
            }));
            let fbk = controller.law().feedback();
            let total = (out.command.position[2] - out.feedforward[2]).abs()
                + out.feedforward[2].abs().max(1e-9);
            log_tx.push(LogRecord::Adaptation(AdaptationRecord {
                timestamp_ns: ns(st2.time),
                force_error: out.force_error,
                offset: [fbk[0], fbk[1], fbk[2]],
                feedback_share: ((out.command.position[2] - out.feedforward[2]).abs() / total)
                    .min(1.0),
            }));
        }
        if k.is_multiple_of(25) {
            let mut links = [[0.0; 3]; 10];
            for (i, (ch, ws)) in link_chains.iter().zip(link_ws.iter_mut()).enumerate() {
                if let Ok(p) = ch.forward_kinematics(&st2.q, ws) {
                    links[i + 1] = [p.translation.x, p.translation.y, p.translation.z];
                }
            }
            if let Ok(p) = chain.forward_kinematics(&st2.q, &mut tool_ws) {
                links[8] = [p.translation.x, p.translation.y, p.translation.z];
            }
            log_tx.push(LogRecord::Scene(SceneRecord {
                timestamp_ns: ns(st2.time),
                link_count: 9,
                links,
                surface: Some(surface_rec),
            }));
        }

        // Once per DMP period: weights, the learned path, progress, and the schedule.
        let period = controller.dmp().periods();
        if period != last_period_seen && controller.phase() != Phase::Demonstrate {
            last_period_seen = period;
            log_weights(&mut log_tx, controller.dmp(), period, ns(st2.time));
            log_path(&mut log_tx, controller.dmp(), ns(st2.time));
            let adapted = controller.adapted_periods();
            if sc.progress && contact_time.is_some() {
                let pm = result_trace.last_period_metrics(sc.rate_hz, controller.dmp().frequency());
                // A bar over the adaptation periods (then the feed-forward
                // check and the coaching follow).
                let total = sc.periods.max(1) as u64;
                let width = 20;
                let k = (adapted.min(total) * width / total) as usize;
                eprintln!(
                    "[{}{}] period {:3}  {:>12}  |F-F0| mean {:5.2} N  rms {:5.2} N  contact {:5.1} %",
                    "#".repeat(k),
                    ".".repeat(width as usize - k),
                    adapted,
                    controller.phase().name(),
                    pm.0,
                    pm.1,
                    100.0 * pm.2
                );
            }
            if contact_time.is_some() {
                match stage {
                    Stage::Adapting if adapted >= sc.periods as u64 => {
                        // The adaptation's result, then one period of the learned
                        // feed-forward alone (force feedback and learning off, §6).
                        result_trace.mark_final(sc.rate_hz, controller.dmp().frequency());
                        controller.set_feedback(false);
                        stage = Stage::FeedForward {
                            start: adapted,
                            time: st2.time,
                        };
                    }
                    Stage::FeedForward { start, time } if adapted > start => {
                        ff_rms = result_trace.rms_after(time);
                        controller.set_feedback(true);
                        if sc.coach == CoachSpec::None {
                            break;
                        }
                        before_coach = limit_cycle(controller.dmp(), sc.coach);
                        goal_before = [
                            controller.dmp().goal()[0],
                            controller.dmp().goal()[1],
                            controller.dmp().goal()[2],
                        ];
                        stage = Stage::Coaching { start: adapted };
                    }
                    Stage::Coaching { start } if adapted >= start + coach_periods => {
                        stage = Stage::Settling { start: adapted };
                    }
                    Stage::Settling { start } if adapted >= start + settle_after_coach => {
                        let after = limit_cycle(controller.dmp(), sc.coach);
                        fill_coaching(
                            &mut coaching,
                            sc.coach,
                            &before_coach,
                            &after,
                            &goal_before,
                            controller.dmp().goal(),
                        );
                        break;
                    }
                    _ => {}
                }
            }
        }
        if sc.coach == CoachSpec::Gesture && coaching_now && learned_omega > 0.0 {
            min_freq_ratio = min_freq_ratio.min(controller.dmp().frequency() / learned_omega);
        }
        if controller.phase() == Phase::Hold {
            break;
        }
        if st2.time > MAX_DEMO_S + 200.0 {
            aborted = Some("time limit".into());
            break;
        }
    }
    if sc.coach == CoachSpec::Gesture {
        coaching.slow_down_ratio = min_freq_ratio;
    }

    // Metrics.
    let omega = controller.dmp().frequency();
    let periods = result_trace.period_metrics(sc.rate_hz, omega, &controller);
    let (fm, fr, fc) = result_trace
        .final_metrics
        .unwrap_or((f64::NAN, f64::NAN, 0.0));
    step_us.sort_by(f64::total_cmp);
    let pct = |p: f64| {
        if step_us.is_empty() {
            0.0
        } else {
            step_us[((step_us.len() - 1) as f64 * p) as usize]
        }
    };
    let metrics = Metrics {
        robot: robot_name(sc.robot).into(),
        surface: sc.surface.to_string(),
        method: sc.method.name().into(),
        rate_hz: sc.rate_hz,
        force_target_n: sc.force_n,
        demo_frequency_hz: sc.demo_frequency_hz,
        learned_frequency_hz: learned_omega / TAU,
        demo_converged_s: controller.learner().converged_at().unwrap_or(f64::NAN),
        periods,
        final_: FinalMetrics {
            force_mean_error_n: fm,
            force_rms_error_n: fr,
            contact_fraction: fc,
            feedforward_only_force_rms_error_n: ff_rms,
            first_contact_peak_force_n: first_contact_peak,
        },
        coaching,
        deadline_misses,
        control_step_us: StepTiming {
            median: pct(0.5),
            p99: pct(0.99),
            max: pct(1.0),
        },
        transitions,
        log_records_dropped: log_tx.dropped(),
        simulated_s: world.time(),
        wall_s: wall.elapsed().as_secs_f64(),
        aborted,
    };
    let skill = controller.skill();
    drop(log_tx);
    if let Some(lt) = logger {
        lt.finish()?;
    }
    if let Some(dir) = &sc.out_dir {
        skill.save(dir.join("skill.json"))?;
        let json = serde_json::to_string_pretty(&metrics).expect("metrics are plain data");
        let path = dir.join("metrics.json");
        std::fs::write(&path, json + "\n").map_err(|source| ScenarioError::Io { path, source })?;
    }
    Ok(RunResult {
        metrics,
        skill,
        time: result_trace.time,
        force: result_trace.force,
        desired_force: result_trace.desired,
        position: result_trace.position,
        phase: result_trace.phase,
        phi: result_trace.phi,
        frequency_hz: result_trace.freq,
    })
}

/// The simulator command for a Cartesian command: joint angles through IK
/// for a position-controlled arm, the impedance target otherwise.
/// The simulator's command for a controller's output: the joint angles for a
/// position-controlled arm (the controller's own in joint space, else the IK
/// of its Cartesian command), the Cartesian impedance target otherwise.
pub(crate) fn to_sim_command(
    out: &Output,
    joints: Option<&mut JointCommander>,
    q: &[f64; 7],
) -> Command {
    let cmd = &out.command;
    match joints {
        Some(_) if out.joint_position.is_some() => Command::JointPosition {
            q: out.joint_position.unwrap_or(*q),
        },
        Some(j) => Command::JointPosition { q: j.solve(cmd, q) },
        None => Command::CartesianImpedance(ImpedanceCommand {
            position: cmd.position,
            orientation: cmd.orientation,
            stiffness: cmd.stiffness,
            damping_ratio: cmd.damping_ratio,
            feedforward_wrench: [0.0; 6],
        }),
    }
}

/// `[w, x, y, z]` (perimo) to `[x, y, z, w]` (Foxglove, the messages).
pub(crate) fn quat_xyzw(q: [f64; 4]) -> [f64; 4] {
    [q[1], q[2], q[3], q[0]]
}

fn surface_record(s: &Surface, c: [f64; 3]) -> SurfaceRecord {
    let (angle_x, height) = match *s {
        Surface::Tilted {
            angle_x_rad,
            height,
            ..
        } => (angle_x_rad, height),
        Surface::Flat { height } => (0.0, height),
        Surface::Cylinder { top_height, .. } | Surface::Sphere { top_height, .. } => {
            (0.0, top_height)
        }
        Surface::Step { height, .. } => (0.0, height),
        _ => (0.0, c[2]),
    };
    let half = angle_x / 2.0;
    SurfaceRecord {
        center: [c[0], c[1], height - 0.005],
        orientation: [half.sin(), 0.0, 0.0, half.cos()],
        size: [0.7, 0.7, 0.01],
    }
}

fn log_weights(
    tx: &mut rtqueue::Producer<LogRecord>,
    dmp: &perimo_dmp::PeriodicDmp,
    period: u64,
    t: u64,
) {
    for d in 0..3 {
        let w = dmp.weights_of(d);
        let n = w.len().min(MAX_LOG_WEIGHTS);
        let mut weights = [0.0; MAX_LOG_WEIGHTS];
        weights[..n].copy_from_slice(&w[..n]);
        tx.push(LogRecord::DmpWeights(WeightsRecord {
            timestamp_ns: t,
            period_index: period,
            dof: d as u8,
            count: n as u8,
            weights,
        }));
    }
}

fn log_path(tx: &mut rtqueue::Producer<LogRecord>, dmp: &perimo_dmp::PeriodicDmp, t: u64) {
    let n = 100usize;
    let mut cyc = vec![0.0; n * 3];
    if dmp.limit_cycle(1, &mut cyc).is_ok() {
        for (i, p) in cyc.chunks(3).enumerate() {
            tx.push(LogRecord::PathPoint(PathPointRecord {
                timestamp_ns: t,
                index: i as u16,
                count: n as u16,
                point: [p[0], p[1], p[2]],
            }));
        }
    }
}

/// The limit cycle of the coached DOF (x: across the left–right wipe), 200 samples.
fn limit_cycle(dmp: &perimo_dmp::PeriodicDmp, _coach: CoachSpec) -> Vec<f64> {
    let d = 0;
    let mut cyc = vec![0.0; 200 * 3];
    let _ = dmp.limit_cycle(3, &mut cyc);
    cyc.chunks(3).map(|r| r[d]).collect()
}

fn fill_coaching(
    m: &mut CoachingMetrics,
    coach: CoachSpec,
    before: &[f64],
    after: &[f64],
    g0: &[f64; 3],
    g1: &[f64],
) {
    let n = before.len();
    let (lo, hi) = match coach {
        CoachSpec::Force => (0.15, 0.35),
        CoachSpec::Markers => (0.2, 0.35),
        _ => (0.0, 1.0),
    };
    let inside = |k: usize| {
        let f = k as f64 / n as f64;
        f >= lo - 0.05 && f < hi + 0.1
    };
    let diff: Vec<f64> = before.iter().zip(after).map(|(b, a)| a - b).collect();
    m.change_inside_m = (0..n)
        .filter(|&k| inside(k))
        .map(|k| diff[k].abs())
        .fold(0.0, f64::max);
    m.change_outside_m = (0..n)
        .filter(|&k| !inside(k))
        .map(|k| diff[k].abs())
        .fold(0.0, f64::max);
    m.goal_shift_m = [g1[0] - g0[0], g1[1] - g0[1], g1[2] - g0[2]];
    m.pull_shift_m = diff.iter().sum::<f64>() / n as f64;
    m.description = match coach {
        CoachSpec::Force => "15 N pushes along +x (across the wipe) at 15-35 % of the period for 4 periods (Fig. 9)".into(),
        CoachSpec::Gesture => "left hand pulls (two fingers), points to a new centre (one finger), then an open hand (Figs. 10, 12)".into(),
        CoachSpec::Markers => "two markers 6 cm beside the tool at 20-35 % of the period for 4 periods (eq. 27)".into(),
        CoachSpec::None => String::new(),
    };
}

/// The coaching session of `--coach gesture`, on a 12 s clock: the coach
/// stands across the table (at +x); the left hand pulls with two fingers,
/// then one finger points to a centre 5 cm towards +y, then the open hand
/// slows the motion.
fn gesture_script(robot: RobotModel) -> GestureCoach {
    let c = robot.nominal_wiping_center();
    let wrist = [c[0] + 0.3, c[1], c[2] + 0.05];
    let elbow = [c[0] + 0.55, c[1], c[2] + 0.15];
    let seg = |start_s: f64, end_s: f64, gesture, target| GestureSegment {
        start_s,
        end_s,
        hand: Hand::Left,
        gesture,
        wrist,
        elbow,
        target,
    };
    GestureCoach::new(vec![
        seg(1.0, 3.0, perimo_sim::GestureKind::TwoFingerPull, None),
        seg(
            5.0,
            8.0,
            perimo_sim::GestureKind::OneFingerPoint,
            Some([c[0], c[1] + 0.05, c[2]]),
        ),
        seg(8.0, 11.0, perimo_sim::GestureKind::OpenHand, None),
    ])
    .expect("the script's numbers are finite and ordered")
}

fn to_adapt_frame(f: &perimo_sim::GestureFrame) -> GestureFrame {
    GestureFrame {
        left_wrist: f.left_wrist,
        left_elbow: f.left_elbow,
        right_wrist: f.right_wrist,
        right_elbow: f.right_elbow,
        kind: match f.gesture {
            perimo_sim::GestureKind::None => GestureKind::None,
            perimo_sim::GestureKind::OneFingerPoint => GestureKind::OneFingerPoint,
            perimo_sim::GestureKind::TwoFingerPull => GestureKind::TwoFingerPull,
            perimo_sim::GestureKind::FistPush => GestureKind::FistPush,
            perimo_sim::GestureKind::OpenHand => GestureKind::OpenHand,
        },
        target: f.target.unwrap_or(f.left_wrist),
        hand: f.active_hand.map(|h| match h {
            perimo_sim::Hand::Left => perimo_adapt::Hand::Left,
            perimo_sim::Hand::Right => perimo_adapt::Hand::Right,
        }),
    }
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
}

/// Per-step traces, and period bookkeeping.
#[derive(Debug, Default)]
struct Trace {
    time: Vec<f64>,
    force: Vec<f64>,
    desired: Vec<f64>,
    position: Vec<[f64; 3]>,
    phase: Vec<Phase>,
    phi: Vec<f64>,
    freq: Vec<f64>,
    contact: Vec<bool>,
    final_metrics: Option<(f64, f64, f64)>,
}

impl Trace {
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        t: f64,
        f: f64,
        f0: f64,
        p: [f64; 3],
        ph: Phase,
        phi: f64,
        hz: f64,
        contact: bool,
    ) {
        self.time.push(t);
        self.force.push(f);
        self.desired.push(f0);
        self.position.push(p);
        self.phase.push(ph);
        self.phi.push(phi);
        self.freq.push(hz);
        self.contact.push(contact);
    }

    /// (mean |e|, rms e, contact fraction, peak) over the samples `a..b`.
    fn window(&self, a: usize, b: usize) -> (f64, f64, f64, f64) {
        let n = (b - a).max(1) as f64;
        let (mut m, mut s, mut c, mut pk) = (0.0, 0.0, 0.0, 0.0f64);
        for k in a..b {
            let e = self.force[k] - self.desired[k];
            m += e.abs();
            s += e * e;
            c += f64::from(u8::from(self.contact[k]));
            pk = pk.max(self.force[k]);
        }
        (m / n, (s / n).sqrt(), c / n, pk)
    }

    fn last_period_metrics(&self, rate: f64, omega: f64) -> (f64, f64, f64) {
        let n = ((TAU / omega) * rate) as usize;
        let b = self.time.len();
        let a = b.saturating_sub(n);
        let w = self.window(a, b);
        (w.0, w.1, w.2)
    }

    fn mark_final(&mut self, rate: f64, omega: f64) {
        self.final_metrics = Some(self.last_period_metrics(rate, omega));
    }

    fn rms_after(&self, t0: f64) -> f64 {
        let a = self.time.partition_point(|&t| t < t0);
        self.window(a, self.time.len()).1
    }

    /// Splits the contact part of the run into DMP periods (by wraps of φ).
    fn period_metrics(&self, _rate: f64, _omega: f64, _c: &Controller) -> Vec<PeriodMetrics> {
        let start = self.phase.iter().position(|p| matches!(p, Phase::Adapt));
        let Some(start) = start else {
            return Vec::new();
        };
        let mut out = Vec::new();
        let mut a = start;
        for k in start + 1..self.phi.len() {
            if self.phi[k] < self.phi[k - 1] - 1.0 {
                let w = self.window(a, k);
                out.push(PeriodMetrics {
                    index: out.len(),
                    phase: self.phase[k - 1].name().into(),
                    force_mean_error_n: w.0,
                    force_rms_error_n: w.1,
                    contact_fraction: w.2,
                    peak_force_n: w.3,
                });
                a = k;
            }
        }
        out
    }
}

/// Writes the summary table a person reads at the end of `perimo wipe`.
#[must_use]
pub fn summary_table(m: &Metrics, out_dir: Option<&Path>) -> String {
    let mut s = String::new();
    let f = &m.final_;
    s.push_str(&format!(
        "perimo wipe — {} on a {} surface, {} method, F0 = {} N, {} Hz\n",
        m.robot, m.surface, m.method, m.force_target_n, m.rate_hz
    ));
    s.push_str(&format!(
        "  demonstration      {:.3} Hz shown, {:.3} Hz learned (converged after {:.1} s)\n",
        m.demo_frequency_hz, m.learned_frequency_hz, m.demo_converged_s
    ));
    s.push_str(&format!(
        "  first contact      peak force {:.2} N ({:.1} x F0)\n",
        f.first_contact_peak_force_n,
        f.first_contact_peak_force_n / m.force_target_n
    ));
    s.push_str("  period  mean|F-F0| N  rms N  contact %  peak N\n");
    let n = m.periods.len();
    for p in &m.periods {
        if p.index < 3 || p.index + 3 >= n || p.index % 5 == 0 {
            s.push_str(&format!(
                "  {:>6}  {:>11.3}  {:>5.3}  {:>9.1}  {:>6.2}  {}\n",
                p.index,
                p.force_mean_error_n,
                p.force_rms_error_n,
                100.0 * p.contact_fraction,
                p.peak_force_n,
                p.phase
            ));
        }
    }
    s.push_str(&format!(
        "  final              mean |F-F0| {:.3} N, RMS {:.3} N, contact {:.1} %\n",
        f.force_mean_error_n,
        f.force_rms_error_n,
        100.0 * f.contact_fraction
    ));
    s.push_str(&format!(
        "  feed-forward only  RMS {:.3} N (force feedback off after learning)\n",
        f.feedforward_only_force_rms_error_n
    ));
    if !m.coaching.description.is_empty() {
        let c = &m.coaching;
        s.push_str(&format!("  coaching           {}\n", c.description));
        s.push_str(&format!(
            "                     motion changed {:.1} mm inside the coached part of the period, {:.1} mm outside\n",
            1e3 * c.change_inside_m,
            1e3 * c.change_outside_m
        ));
        if c.kind == "gesture" {
            s.push_str(&format!(
                "                     pull moved the motion {:.1} mm towards the coach; centre moved ({:.1}, {:.1}) mm; slowest {:.0} % of the learned frequency\n",
                1e3 * c.pull_shift_m,
                1e3 * c.goal_shift_m[0],
                1e3 * c.goal_shift_m[1],
                100.0 * c.slow_down_ratio
            ));
        }
    }
    s.push_str(&format!(
        "  control step       median {:.2} us, p99 {:.2} us, max {:.1} us; {} deadline misses\n",
        m.control_step_us.median, m.control_step_us.p99, m.control_step_us.max, m.deadline_misses
    ));
    s.push_str(&format!(
        "  simulated {:.1} s in {:.1} s wall clock",
        m.simulated_s, m.wall_s
    ));
    if let Some(a) = &m.aborted {
        s.push_str(&format!("\n  ENDED EARLY: {a}"));
    }
    if let Some(d) = out_dir {
        s.push_str(&format!(
            "\n  wrote {0}/run.mcap, {0}/metrics.json, {0}/skill.json",
            d.display()
        ));
    }
    s
}
