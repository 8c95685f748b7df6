//! The controller: demonstrate → reproduce → seek contact → adapt ⇄ coach,
//! and hold (safe stop), one allocation-free [`Controller::step`] per cycle.
//!
//! The controller is robot-agnostic: it reads [`Feedback`] (tool pose and
//! velocity, the wrist wrench, joint angles) and writes a Cartesian
//! [`CartesianCommand`] (tool position, orientation, stiffness) that a
//! torque-controlled arm tracks with its impedance law, or that
//! [`JointCommander`] turns into joint angles for a position-controlled arm.
//!
//! By default ([`MotionSpace::Task`]) the DMP is 3-DOF, on the tool position
//! in the robot's base frame; the tool keeps the orientation it had when the
//! controller started (pointing down). In [`MotionSpace::Joint`] the DMP
//! encodes the arm's 7 joint angles (§4.3): the demonstration's tool
//! positions are turned into joint angles by inverse kinematics (as if the
//! arm had been guided kinesthetically), and the coach's task-space coupling
//! and coaching errors reach the joint DMP through the damped pseudo-inverse
//! of the Jacobian, `C_q = J† C_y`, eq. (37). The joint-space motion runs in
//! free space (there is no force adaptation in joint space: the laws of §3
//! act on the tool position), as the paper's Fig. 10 on the CB-i arm.

use crate::msg::ControllerPhase;
use perimo_adapt::{
    AdaptationConfig, Chain, ChainWorkspace, ForceAdaptation, ForceCoaching, ForceSample,
    GestureCoach, GestureConfig, GestureFrame, GestureKind, IkOptions, JointSpaceMap, MarkerField,
    Method, PositionErrorCoaching, apply_coaching, gesture_coupling,
};
use perimo_dmp::{Ilwr, IlwrConfig, Learner, LearnerConfig, PeriodicDmp, Skill};
use serde::{Deserialize, Serialize};

/// How the coach's physical push is turned into a coaching error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PushCoaching {
    /// The measured force, eq. (26).
    Force,
    /// The displacement of the compliant robot, eq. (32).
    PositionError,
}

/// What the DMP encodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MotionSpace {
    /// The tool position x, y, z (3 DOFs), with force adaptation (§3).
    #[default]
    Task,
    /// The 7 joint angles, coached through `C_q = J† C_y` (eq. (37)), in free
    /// space. Needs the arm's kinematics: [`Controller::with_kinematics`].
    Joint,
}

impl MotionSpace {
    /// DOFs of the DMP.
    #[must_use]
    pub fn dof(self) -> usize {
        match self {
            Self::Task => 3,
            Self::Joint => 7,
        }
    }
}

/// Damping λ of the pseudo-inverse `Jᵀ(JJᵀ + λ²I)⁻¹` of eq. (37), m.
pub const JOINT_SPACE_DAMPING: f64 = 0.01;

/// Everything the controller needs to know, validated by [`ControllerConfig::validate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// Control rate, Hz.
    pub rate_hz: f64,
    /// What the DMP encodes: the tool position (default) or the joint angles.
    #[serde(default)]
    pub space: MotionSpace,
    /// Kernels of the DMP.
    pub n_kernels: usize,
    /// Learning from the demonstration (oscillator, regression, filters).
    pub learner: LearnerConfig,
    /// Forgetting factor of the regression while adapting and coaching.
    pub adaptation_forgetting_factor: f64,
    /// Desired contact force along −z, N (F_0).
    pub force_target_n: f64,
    /// Optional variation of F_0 along the period: F_0 (1 + a sin φ) (Fig. 7); 0 for none.
    pub force_modulation: f64,
    /// The force adaptation law and its gains (3 DOF: x, y, z).
    pub adaptation: AdaptationConfig,
    /// Above this measured force the controller holds, N.
    pub force_limit_n: f64,
    /// Contact lost for this long sends the controller back to seeking, s.
    pub contact_loss_s: f64,
    /// Invalid or frozen force readings for this long make the controller hold, s.
    pub sensor_timeout_s: f64,
    /// Periods replayed in free space before seeking contact.
    pub reproduce_periods: f64,
    /// Lower corner of the box the commanded tool position is kept in, m.
    pub workspace_min: [f64; 3],
    /// Upper corner of that box, m.
    pub workspace_max: [f64; 3],
    /// Cartesian stiffness of the commanded impedance: x, y, z (N/m), rotations (N m/rad).
    pub stiffness: [f64; 6],
    /// Stiffness of the coached axis x while position-error coaching, N/m (§5.3).
    pub compliant_stiffness: f64,
    /// Damping ratio of the commanded impedance.
    pub damping_ratio: f64,
    /// Physical coaching mode.
    pub push_coaching: PushCoaching,
    /// Force coaching (26).
    pub force_coaching: ForceCoaching,
    /// Position-error coaching (32).
    pub position_coaching: PositionErrorCoaching,
    /// Gesture coaching (28)–(36).
    pub gesture: GestureConfig,
    /// Marker field (27).
    pub markers: MarkerField,
    /// The DOF the marker field coaches (its error is a scalar, §4).
    pub marker_dof: usize,
    /// Coaching ends this long after the last coaching input, s.
    pub coach_release_s: f64,
}

impl ControllerConfig {
    /// The defaults for a method at a control rate: 40 kernels, F_0 = 6 N,
    /// force limit 30 N, and the adaptation gains of `AdaptationConfig::new`
    /// (tuned for a 2 kN/m contact) scaled for the contact the arm feels here:
    /// the 2 kN/m sponge in series with the 2 kN/m commanded impedance, about
    /// 1 kN/m, so the gains are doubled.
    #[must_use]
    pub fn new(method: Method, rate_hz: f64) -> Self {
        let contact_stiffness = 1000.0;
        let scale = 2000.0 / contact_stiffness;
        let mut adaptation = AdaptationConfig::new(3, method);
        adaptation.k_i.iter_mut().for_each(|k| *k *= scale);
        adaptation.k_p.iter_mut().for_each(|k| *k *= scale);
        adaptation.k_l *= scale;
        let mut learner = LearnerConfig::new(3, 40);
        learner.drive = perimo_dmp::DriveSignal::LargestAmplitude;
        learner.ilwr.forgetting_factor = 0.995;
        Self {
            rate_hz,
            space: MotionSpace::Task,
            n_kernels: 40,
            learner,
            adaptation_forgetting_factor: 0.999,
            force_target_n: 6.0,
            force_modulation: 0.0,
            adaptation,
            force_limit_n: 30.0,
            contact_loss_s: 0.5,
            sensor_timeout_s: 0.1,
            reproduce_periods: 2.0,
            workspace_min: [-1.5, -1.5, -1.5],
            workspace_max: [1.5, 1.5, 1.5],
            stiffness: [2000.0, 2000.0, 2000.0, 150.0, 150.0, 150.0],
            compliant_stiffness: 200.0,
            damping_ratio: 0.9,
            push_coaching: PushCoaching::Force,
            force_coaching: ForceCoaching::new(3),
            position_coaching: PositionErrorCoaching::new(3),
            gesture: GestureConfig::new(3),
            markers: MarkerField::default(),
            marker_dof: 0,
            coach_release_s: 0.5,
        }
    }

    /// Checks everything; the error names the key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = |key: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ConfigError::new(
                    key,
                    format!("must be finite and > 0, got {v}"),
                ))
            }
        };
        pos("rate_hz", self.rate_hz)?;
        if !(50.0..=10_000.0).contains(&self.rate_hz) {
            return Err(ConfigError::new(
                "rate_hz",
                format!("must be in [50, 10000] Hz, got {}", self.rate_hz),
            ));
        }
        if self.n_kernels == 0 || self.n_kernels > 200 {
            return Err(ConfigError::new(
                "n_kernels",
                format!("must be in 1..=200, got {}", self.n_kernels),
            ));
        }
        // `space` sets the DOFs and `n_kernels` the kernels of the learner's DMP.
        let mut learner = self.learner.clone();
        learner.dmp.dof = self.space.dof();
        learner.dmp.n_kernels = self.n_kernels;
        learner
            .validate()
            .map_err(|e| ConfigError::new("learner", e.to_string()))?;
        let lam = self.adaptation_forgetting_factor;
        if !(lam > 0.0 && lam <= 1.0) {
            return Err(ConfigError::new(
                "adaptation_forgetting_factor",
                format!("must be in (0, 1], got {lam}"),
            ));
        }
        pos("force_target_n", self.force_target_n)?;
        if !(self.force_modulation.is_finite() && (0.0..1.0).contains(&self.force_modulation)) {
            return Err(ConfigError::new(
                "force_modulation",
                format!("must be in [0, 1), got {}", self.force_modulation),
            ));
        }
        self.adaptation
            .validate(3)
            .map_err(|e| ConfigError::new("adaptation", e.to_string()))?;
        pos("force_limit_n", self.force_limit_n)?;
        if self.force_limit_n <= self.force_target_n * (1.0 + self.force_modulation) {
            return Err(ConfigError::new(
                "force_limit_n",
                "must exceed the desired force".into(),
            ));
        }
        pos("contact_loss_s", self.contact_loss_s)?;
        pos("sensor_timeout_s", self.sensor_timeout_s)?;
        pos("reproduce_periods", self.reproduce_periods)?;
        for k in 0..3 {
            if !(self.workspace_min[k].is_finite() && self.workspace_max[k].is_finite())
                || self.workspace_min[k] >= self.workspace_max[k]
            {
                return Err(ConfigError::new(
                    "workspace_min",
                    "each lower corner must be finite and below the upper".into(),
                ));
            }
        }
        for &s in &self.stiffness {
            pos("stiffness", s)?;
        }
        pos("compliant_stiffness", self.compliant_stiffness)?;
        pos("damping_ratio", self.damping_ratio)?;
        self.force_coaching
            .validate(3)
            .map_err(|e| ConfigError::new("force_coaching", e.to_string()))?;
        self.position_coaching
            .validate(3)
            .map_err(|e| ConfigError::new("position_coaching", e.to_string()))?;
        self.gesture
            .validate(3)
            .map_err(|e| ConfigError::new("gesture", e.to_string()))?;
        self.markers
            .validate()
            .map_err(|e| ConfigError::new("markers", e.to_string()))?;
        if self.marker_dof >= 3 {
            return Err(ConfigError::new(
                "marker_dof",
                format!("must be 0, 1 or 2, got {}", self.marker_dof),
            ));
        }
        pos("coach_release_s", self.coach_release_s)?;
        Ok(())
    }
}

/// A configuration value is wrong; `key` names it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("configuration key `{key}`: {reason}")]
pub struct ConfigError {
    /// The key, dotted for nested tables.
    pub key: String,
    /// What is wrong.
    pub reason: String,
}

impl ConfigError {
    /// A new error for `key`.
    #[must_use]
    pub fn new(key: &str, reason: String) -> Self {
        Self {
            key: key.into(),
            reason,
        }
    }
}

/// The phases of §5 (and a safe stop).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Learning from the demonstration stream.
    Demonstrate,
    /// Replaying the learned skill in free space.
    Reproduce,
    /// Moving against the desired force at a limited speed until contact.
    SeekContact,
    /// In contact, adapting to the surface.
    Adapt,
    /// Being coached.
    Coach,
    /// Safe stop: holding the last safe position, no feedback, no learning.
    Hold,
}

impl Phase {
    /// The name used in logs.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Phase::Demonstrate => "demonstrate",
            Phase::Reproduce => "reproduce",
            Phase::SeekContact => "seek-contact",
            Phase::Adapt => "adapt",
            Phase::Coach => "coach",
            Phase::Hold => "hold",
        }
    }

    /// The shared-memory / log enumeration.
    #[must_use]
    pub fn to_msg(self) -> ControllerPhase {
        match self {
            Phase::Demonstrate => ControllerPhase::Demonstrate,
            Phase::Reproduce => ControllerPhase::Reproduce,
            Phase::SeekContact => ControllerPhase::SeekContact,
            Phase::Adapt => ControllerPhase::Adapt,
            Phase::Coach => ControllerPhase::Coach,
            Phase::Hold => ControllerPhase::Hold,
        }
    }
}

/// A change of phase and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Controller time, s.
    pub time: f64,
    /// Phase before.
    pub from: Phase,
    /// Phase after.
    pub to: Phase,
    /// Why (static, so a transition allocates nothing).
    pub reason: &'static str,
}

/// What the robot reports each cycle (base frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Feedback {
    /// Time, s.
    pub time: f64,
    /// Tool (sponge face) position, m.
    pub tool_position: [f64; 3],
    /// Tool orientation, unit quaternion `[w, x, y, z]`.
    pub tool_orientation: [f64; 4],
    /// Tool linear velocity, m/s.
    pub tool_velocity: [f64; 3],
    /// Force (N) and torque (N m) that the environment exerts on the tool.
    pub wrench: [f64; 6],
    /// Joint angles, rad.
    pub q: [f64; 7],
}

impl Feedback {
    /// What the built-in simulator's robot reports at `time` (its wrist
    /// sensor's wrench in the base frame).
    #[must_use]
    pub fn from_sim(time: f64, st: &perimo_sim::RobotState) -> Self {
        Self {
            time,
            tool_position: st.tool_position,
            tool_orientation: st.tool_orientation,
            tool_velocity: [
                st.tool_velocity[0],
                st.tool_velocity[1],
                st.tool_velocity[2],
            ],
            wrench: st.wrench_base,
            q: st.q,
        }
    }
}

/// Coach and demonstrator inputs of one cycle (all optional).
#[derive(Debug, Clone, Copy, Default)]
pub struct Inputs<'a> {
    /// A new demonstration sample (tool position, m) and the time since the previous one, s.
    pub demo: Option<([f64; 3], f64)>,
    /// The latest valid gesture, if a coach is seen.
    pub gesture: Option<&'a GestureFrame>,
    /// The coach's markers (marker field), if seen.
    pub markers: Option<&'a [[f64; 3]]>,
}

/// The command for the robot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CartesianCommand {
    /// Tool position, m.
    pub position: [f64; 3],
    /// Tool orientation, `[w, x, y, z]`.
    pub orientation: [f64; 4],
    /// Stiffness per direction (x, y, z in N/m, rotations in N m/rad).
    pub stiffness: [f64; 6],
    /// Damping ratio.
    pub damping_ratio: f64,
}

/// What a cycle produced.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Output {
    /// The command.
    pub command: CartesianCommand,
    /// The DMP's output (the learned feed-forward), m.
    pub feedforward: [f64; 3],
    /// Desired force along z, N.
    pub desired_force: f64,
    /// Clamped force error along z, N.
    pub force_error: f64,
    /// True when a coach acted this cycle.
    pub coaching: bool,
    /// The transition of this cycle, if any.
    pub transition: Option<Transition>,
    /// True when the wrench was rejected this cycle (non-finite or frozen).
    pub sensor_rejected: bool,
    /// True when the command was clamped to the workspace box.
    pub workspace_clamped: bool,
    /// Joint-space mode: the DMP's joint angles, rad (the Cartesian
    /// `command` is their forward kinematics); `None` in task space.
    pub joint_position: Option<[f64; 7]>,
}

/// The controller. Construct with [`Controller::new`], call [`Controller::step`]
/// once per cycle; nothing allocates after construction.
#[derive(Debug, Clone)]
pub struct Controller {
    cfg: ControllerConfig,
    dt: f64,
    phase: Phase,
    time: f64,
    learner: Learner,
    dmp: PeriodicDmp,
    ilwr: Ilwr,
    law: ForceAdaptation,
    gesture: GestureCoach,
    coach_err: [f64; 3],
    hold_position: [f64; 3],
    orientation: [f64; 4],
    reproduce_until: f64,
    reproduce_started: bool,
    /// The running DMP holds a skill (learned, or loaded).
    has_skill: bool,
    no_contact_since: Option<f64>,
    last_coach: f64,
    last_good_wrench: [f64; 6],
    last_wrench: [f64; 6],
    bad_sensor_since: Option<f64>,
    periods_at_adapt: u64,
    feedback_enabled: bool,
    hold_reason: Option<&'static str>,
    joint: Option<Box<JointSpace>>,
}

/// The joint-space mode's kinematics and buffers (allocated once).
#[derive(Debug, Clone)]
struct JointSpace {
    map: JointSpaceMap,
    ws: ChainWorkspace,
    ik: IkOptions,
    /// The last demonstration sample's joint angles (the IK's start).
    demo_q: Option<[f64; 7]>,
    q_buf: [f64; 7],
    c_q: [f64; 7],
    e_q: [f64; 7],
    /// The frequency before the open hand, while it is shown.
    nominal_frequency: Option<f64>,
}

impl Controller {
    /// A controller that starts by learning from a demonstration.
    pub fn new(config: ControllerConfig) -> Result<Self, ConfigError> {
        let mut cfg = config;
        cfg.learner.dmp.n_kernels = cfg.n_kernels;
        cfg.learner.dmp.dof = cfg.space.dof();
        cfg.validate()?;
        let learner = Learner::new(cfg.learner.clone())
            .map_err(|e| ConfigError::new("learner", e.to_string()))?;
        let dmp = PeriodicDmp::new(cfg.learner.dmp.clone(), learner.frequency())
            .map_err(|e| ConfigError::new("learner.dmp", e.to_string()))?;
        let ilwr = Ilwr::for_dmp(
            &dmp,
            IlwrConfig {
                forgetting_factor: cfg.adaptation_forgetting_factor,
                ..cfg.learner.ilwr.clone()
            },
        )
        .map_err(|e| ConfigError::new("adaptation_forgetting_factor", e.to_string()))?;
        let law = ForceAdaptation::new(cfg.adaptation.clone(), 3)
            .map_err(|e| ConfigError::new("adaptation", e.to_string()))?;
        let gesture = GestureCoach::new(cfg.gesture.clone(), 3)
            .map_err(|e| ConfigError::new("gesture", e.to_string()))?;
        Ok(Self {
            dt: 1.0 / cfg.rate_hz,
            phase: Phase::Demonstrate,
            time: 0.0,
            learner,
            dmp,
            ilwr,
            law,
            gesture,
            coach_err: [0.0; 3],
            hold_position: [0.0; 3],
            orientation: [1.0, 0.0, 0.0, 0.0],
            reproduce_until: 0.0,
            reproduce_started: false,
            has_skill: false,
            no_contact_since: None,
            last_coach: f64::NEG_INFINITY,
            last_good_wrench: [0.0; 6],
            last_wrench: [f64::NAN; 6],
            bad_sensor_since: None,
            periods_at_adapt: 0,
            feedback_enabled: true,
            hold_reason: None,
            joint: None,
            cfg,
        })
    }

    /// Gives the controller the arm's kinematics (base to tool, 7 joints),
    /// which [`MotionSpace::Joint`] needs: inverse kinematics of the
    /// demonstration, forward kinematics of the command, and `J†` of eq. (37).
    /// A joint-space controller without it holds at its first step; a
    /// task-space controller ignores it.
    pub fn with_kinematics(mut self, chain: Chain) -> Result<Self, ConfigError> {
        if self.cfg.space == MotionSpace::Task {
            // The task-space controller commands tool positions: nothing to map.
            return Ok(self);
        }
        if chain.dof() != 7 {
            return Err(ConfigError::new(
                "robot",
                format!("expected a 7-DOF chain, got {}", chain.dof()),
            ));
        }
        let ws = chain.workspace();
        let map = JointSpaceMap::new(chain, JOINT_SPACE_DAMPING)
            .map_err(|e| ConfigError::new("robot", e.to_string()))?;
        self.joint = Some(Box::new(JointSpace {
            map,
            ws,
            ik: IkOptions {
                max_iterations: 30,
                position_tolerance: 1e-6,
                orientation_tolerance: 1e-5,
                ..IkOptions::default()
            },
            demo_q: None,
            q_buf: [0.0; 7],
            c_q: [0.0; 7],
            e_q: [0.0; 7],
            nominal_frequency: None,
        }));
        Ok(self)
    }

    /// A controller that starts from a skill learned earlier (no demonstration).
    pub fn from_skill(config: ControllerConfig, skill: &Skill) -> Result<Self, ConfigError> {
        let mut c = Self::new(config)?;
        if skill.dmp.dof != c.cfg.space.dof() {
            return Err(ConfigError::new(
                "skill",
                format!(
                    "a {} skill has {} DOFs, this one has {}",
                    match c.cfg.space {
                        MotionSpace::Task => "task-space",
                        MotionSpace::Joint => "joint-space",
                    },
                    c.cfg.space.dof(),
                    skill.dmp.dof
                ),
            ));
        }
        let dmp = skill
            .to_dmp()
            .map_err(|e| ConfigError::new("skill", e.to_string()))?;
        c.ilwr = Ilwr::for_dmp(
            &dmp,
            IlwrConfig {
                forgetting_factor: c.cfg.adaptation_forgetting_factor,
                ..c.cfg.learner.ilwr.clone()
            },
        )
        .map_err(|e| ConfigError::new("skill", e.to_string()))?;
        c.dmp = dmp;
        c.phase = Phase::Reproduce;
        c.has_skill = true;
        Ok(c)
    }

    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }

    /// The current phase.
    #[must_use]
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The learner (demonstration phase).
    #[must_use]
    pub fn learner(&self) -> &Learner {
        &self.learner
    }

    /// The DMP that runs the motion.
    #[must_use]
    pub fn dmp(&self) -> &PeriodicDmp {
        &self.dmp
    }

    /// The adaptation law.
    #[must_use]
    pub fn law(&self) -> &ForceAdaptation {
        &self.law
    }

    /// The skill as it is now: the learned and adapted DMP once it runs, or
    /// what the learner has so far while demonstrating (also after a hold
    /// that came before the demonstration converged).
    #[must_use]
    pub fn skill(&self) -> Skill {
        if self.has_skill {
            Skill::from_dmp(&self.dmp)
        } else {
            self.learner.skill()
        }
    }

    /// Periods completed since adaptation started.
    #[must_use]
    pub fn adapted_periods(&self) -> u64 {
        self.dmp.periods().saturating_sub(self.periods_at_adapt)
    }

    /// Why the controller holds, if it does.
    #[must_use]
    pub fn hold_reason(&self) -> Option<&'static str> {
        self.hold_reason
    }

    /// Switches the force feedback and learning off (or back on): the command
    /// is then the learned feed-forward alone (§6).
    pub fn set_feedback(&mut self, enabled: bool) {
        self.feedback_enabled = enabled;
        self.law.set_enabled(enabled, enabled);
    }

    /// Goes to [`Phase::Hold`] (e.g. an operator's stop, a lost robot driver).
    pub fn hold(&mut self, reason: &'static str, out: &mut Output) {
        self.enter_hold(reason, out);
    }

    fn transition(&mut self, to: Phase, reason: &'static str, out: &mut Output) {
        if self.phase != to {
            out.transition = Some(Transition {
                time: self.time,
                from: self.phase,
                to,
                reason,
            });
            self.phase = to;
        }
    }

    fn enter_hold(&mut self, reason: &'static str, out: &mut Output) {
        if self.phase != Phase::Hold {
            self.hold_reason = Some(reason);
            self.transition(Phase::Hold, reason, out);
        }
        out.command.position = self.hold_position;
    }

    fn base_command(&self, position: [f64; 3]) -> CartesianCommand {
        let mut stiffness = self.cfg.stiffness;
        if self.cfg.push_coaching == PushCoaching::PositionError
            && matches!(self.phase, Phase::Adapt | Phase::Coach)
        {
            stiffness[0] = self.cfg.compliant_stiffness;
        }
        CartesianCommand {
            position,
            orientation: self.orientation,
            stiffness,
            damping_ratio: self.cfg.damping_ratio,
        }
    }

    /// One control cycle. Never fails: bad feedback is rejected (the last
    /// safe command is kept, and after `sensor_timeout_s` the controller
    /// holds); everything that happened is in `out`.
    pub fn step(&mut self, fb: &Feedback, inputs: &Inputs<'_>, out: &mut Output) {
        out.transition = None;
        out.coaching = false;
        out.sensor_rejected = false;
        out.workspace_clamped = false;
        out.joint_position = None;
        let first = self.time == 0.0;
        self.time = fb.time;
        let pose_ok = fb
            .tool_position
            .iter()
            .chain(&fb.tool_velocity)
            .chain(&fb.tool_orientation)
            .all(|v| v.is_finite());
        if first && pose_ok {
            self.hold_position = fb.tool_position;
            self.orientation = fb.tool_orientation;
        }
        // The wrench: non-finite or frozen readings are rejected. Frozen means
        // bit-identical for consecutive cycles while in contact and while the
        // tool moves (a live sensor's reading changes as the contact slides;
        // a noise-free one may legitimately repeat while the tool is still).
        let finite = fb.wrench.iter().all(|v| v.is_finite());
        let speed2: f64 = fb.tool_velocity.iter().map(|v| v * v).sum();
        let frozen = finite
            && fb.wrench == self.last_wrench
            && fb.wrench[2].abs() > 1e-3
            && speed2 > 1e-6
            && !matches!(self.phase, Phase::Demonstrate | Phase::Hold);
        self.last_wrench = fb.wrench;
        let wrench = if finite && !frozen && pose_ok {
            self.bad_sensor_since = None;
            self.last_good_wrench = fb.wrench;
            fb.wrench
        } else {
            out.sensor_rejected = true;
            let since = *self.bad_sensor_since.get_or_insert(fb.time);
            if fb.time - since > self.cfg.sensor_timeout_s && self.phase != Phase::Demonstrate {
                self.enter_hold(
                    "force sensor invalid or frozen longer than sensor_timeout_s",
                    out,
                );
            }
            // Keep the last safe command this cycle.
            out.command = self.base_command(out.command.position);
            if out.command.position == [0.0; 3] {
                out.command.position = self.hold_position;
            }
            return;
        };
        if self.cfg.space == MotionSpace::Joint && self.joint.is_none() {
            self.enter_hold("joint-space mode without the arm's kinematics", out);
        }
        if self.phase == Phase::Hold {
            out.command = self.base_command(self.hold_position);
            return;
        }
        if wrench[..3].iter().map(|f| f * f).sum::<f64>().sqrt() > self.cfg.force_limit_n {
            self.hold_position = fb.tool_position;
            self.hold_position[2] += 0.01; // back off 1 cm
            self.enter_hold("force above force_limit_n", out);
            out.command = self.base_command(self.hold_position);
            return;
        }
        match self.phase {
            Phase::Demonstrate => {
                if let Some((sample, dt)) = inputs.demo
                    && sample.iter().all(|v| v.is_finite())
                    && dt.is_finite()
                    && dt > 0.0
                {
                    // A rejected sample is dropped; the learner's state is unchanged.
                    match self.joint.as_deref_mut() {
                        None => {
                            let _ = self.learner.update(&sample, dt);
                        }
                        Some(j) => {
                            // Joint space: the sample's joint angles (IK from
                            // the previous sample's, at the start orientation).
                            let start = j.demo_q.unwrap_or(fb.q);
                            if j.solve(&sample, self.orientation, &start) {
                                let _ = self.learner.update(&j.q_buf, dt);
                                j.demo_q = Some(j.q_buf);
                            }
                        }
                    }
                }
                if self.learner.ready() {
                    self.start_reproduce(fb);
                    self.transition(
                        Phase::Reproduce,
                        "frequency converged and one period encoded",
                        out,
                    );
                }
                out.command = self.base_command(self.hold_position);
                out.feedforward = self.hold_position;
                return;
            }
            Phase::Reproduce if !self.reproduce_started => self.start_reproduce(fb),
            _ => {}
        }
        if self.joint.is_some() {
            self.step_joint_space(fb, inputs, &wrench, out);
            return;
        }

        // The DMP runs: reproduce, seek, adapt or coach.
        let phi = self.dmp.phase();
        let f0 = self.cfg.force_target_n * (1.0 + self.cfg.force_modulation * phi.sin());
        out.desired_force = f0;
        let measured = [wrench[0], wrench[1], wrench[2]];
        let desired = [0.0, 0.0, f0];
        let x = fb.tool_position;
        let xd = fb.tool_velocity;

        // Coaching inputs (only once the motion is in contact or reproducing).
        let coaching_allowed = matches!(self.phase, Phase::Adapt | Phase::Coach);
        let mut coached = false;
        let field = if coaching_allowed {
            match self.gesture.update(&mut self.dmp, inputs.gesture, &x, &xd) {
                Ok(f) => {
                    coached |= f.is_some()
                        || inputs.gesture.is_some_and(|g| {
                            matches!(g.kind, GestureKind::OneFingerPoint | GestureKind::OpenHand)
                        });
                    f
                }
                Err(_) => None,
            }
        } else {
            None
        };
        let mut coupling = match field {
            Some(f) => f.c_y,
            None => [0.0; 3],
        };
        // Coaching and contact are decoupled by direction (§4): the gesture
        // field acts in the surface's plane when z carries the contact.
        if self.cfg.adaptation.selection[2] {
            coupling[2] = 0.0;
        }

        let in_reproduce = self.phase == Phase::Reproduce;
        if in_reproduce {
            // Free space: replay, and let the regression's P settle on the
            // DMP's own output (no change of the weights), so adaptation starts
            // from a steady state.
            let _ = self.dmp.step(self.dt, &[]);
            let y = [self.dmp.y()[0], self.dmp.y()[1], self.dmp.y()[2]];
            let yd = [
                self.dmp.velocity(0),
                self.dmp.velocity(1),
                self.dmp.velocity(2),
            ];
            let ydd = [
                self.dmp.acceleration(0),
                self.dmp.acceleration(1),
                self.dmp.acceleration(2),
            ];
            let _ = self.ilwr.update_imitation(&mut self.dmp, &y, &yd, &ydd);
            out.command = self.base_command(y);
            if fb.time >= self.reproduce_until {
                self.law.reset();
                self.transition(
                    Phase::SeekContact,
                    "reproduced the skill in free space",
                    out,
                );
            }
        } else {
            let force = ForceSample {
                measured: &measured,
                desired: &desired,
            };
            match self
                .law
                .update(&mut self.dmp, &mut self.ilwr, &force, &coupling, self.dt)
            {
                Ok(status) => {
                    out.force_error = status.force_error;
                    let contact = status.in_contact;
                    match self.phase {
                        Phase::SeekContact if contact => {
                            self.periods_at_adapt = self.dmp.periods();
                            self.no_contact_since = None;
                            self.transition(Phase::Adapt, "contact found", out);
                        }
                        Phase::Adapt | Phase::Coach if !contact => {
                            let since = *self.no_contact_since.get_or_insert(fb.time);
                            if fb.time - since > self.cfg.contact_loss_s {
                                self.no_contact_since = None;
                                self.transition(
                                    Phase::SeekContact,
                                    "contact lost longer than contact_loss_s",
                                    out,
                                );
                            }
                        }
                        _ if contact => self.no_contact_since = None,
                        _ => {}
                    }
                }
                Err(_) => self.enter_hold("adaptation law rejected its input", out),
            }
            let c = self.law.command();
            out.command = self.base_command([c[0], c[1], c[2]]);
        }
        out.feedforward = [self.dmp.y()[0], self.dmp.y()[1], self.dmp.y()[2]];

        // Coaching learning: the gesture field, the push, the marker field.
        if coaching_allowed && self.feedback_enabled {
            self.coach_err = coupling;
            let push_active = match self.cfg.push_coaching {
                PushCoaching::Force => {
                    let mut e = [0.0; 3];
                    let a = self
                        .cfg
                        .force_coaching
                        .error(&measured, &mut e)
                        .unwrap_or(false);
                    for (c, e) in self.coach_err.iter_mut().zip(e) {
                        *c += e;
                    }
                    a
                }
                PushCoaching::PositionError => {
                    let mut e = [0.0; 3];
                    let a = self
                        .cfg
                        .position_coaching
                        .error(&out.command.position, &x, &mut e)
                        .unwrap_or(false);
                    for (c, e) in self.coach_err.iter_mut().zip(e) {
                        *c += e;
                    }
                    a
                }
            };
            coached |= push_active;
            if let Some(markers) = inputs.markers
                && let Ok(e) = self.cfg.markers.error(&x, markers)
                && e != 0.0
            {
                self.coach_err[self.cfg.marker_dof] += e;
                coached = true;
            }
            // Never coach the contact direction (it carries the contact force).
            if self.cfg.adaptation.selection[2] {
                self.coach_err[2] = 0.0;
            }
            if self.coach_err.iter().any(|e| *e != 0.0) {
                let _ = apply_coaching(&mut self.dmp, &mut self.ilwr, &self.coach_err);
            }
        }
        if coached {
            self.last_coach = fb.time;
            out.coaching = true;
            if self.phase == Phase::Adapt {
                self.transition(Phase::Coach, "coach input present", out);
            }
        } else if self.phase == Phase::Coach && fb.time - self.last_coach > self.cfg.coach_release_s
        {
            self.transition(Phase::Adapt, "coach input gone", out);
        }

        // A non-finite command (a DMP overflowed by a skill with extreme,
        // finite numbers) is never sent: hold at the last finite command.
        if out.command.position.iter().any(|v| !v.is_finite()) {
            out.command = self.base_command(self.hold_position);
            self.enter_hold("command not finite", out);
            return;
        }
        // Workspace box.
        for k in 0..3 {
            let p = out.command.position[k];
            let c = p.clamp(self.cfg.workspace_min[k], self.cfg.workspace_max[k]);
            if c != p {
                out.workspace_clamped = true;
                out.command.position[k] = c;
            }
        }
        if out.workspace_clamped
            && matches!(
                self.phase,
                Phase::Reproduce | Phase::Adapt | Phase::Coach | Phase::SeekContact
            )
        {
            // Hold at the last command inside the box: a jump out of it (a
            // DMP overflowed by an extreme skill) is not followed to the wall.
            self.enter_hold("command left the workspace box", out);
        }
        if self.phase != Phase::Hold {
            self.hold_position = out.command.position;
        }
    }

    fn start_reproduce(&mut self, fb: &Feedback) {
        let n = self.dmp.dof();
        // Where the arm is: the tool position, or the joint angles.
        let here: &[f64] = if self.joint.is_some() {
            &fb.q
        } else {
            &fb.tool_position
        };
        let mut g = [0.0; 7];
        if self.learner.converged_at().is_some() {
            // Copy the learned weights, frequency and centre into the running
            // DMP (same sizes: no allocation).
            let src = self.learner.dmp();
            self.dmp.weights_mut().copy_from_slice(src.weights());
            let _ = self.dmp.set_frequency_immediate(self.learner.frequency());
            let _ = self.dmp.set_phase(self.learner.oscillator().phase());
            g[..n].copy_from_slice(self.learner.dmp().goal());
        } else {
            // From a saved skill: start at the tool and glide to the skill's goal.
            g[..n].copy_from_slice(self.dmp.goal());
        }
        // Start where the arm is, with the amplitude small, and move smoothly
        // (DMP modulation) to the learned centre and amplitude.
        let _ = self.dmp.set_goal_immediate(here);
        let _ = self.dmp.set_state(here, &[0.0; 7][..n]);
        let _ = self.dmp.set_amplitude_immediate(&[1e-3; 7][..n]);
        let _ = self.dmp.set_goal(&g[..n]);
        let _ = self.dmp.set_amplitude(&[1.0; 7][..n]);
        let period = std::f64::consts::TAU / self.dmp.frequency();
        self.reproduce_until = fb.time + self.cfg.reproduce_periods * period;
        self.reproduce_started = true;
        self.has_skill = true;
    }
}

/// The tool pose at position `p` (m) and orientation `o` (`[w, x, y, z]`).
fn target_pose(p: &[f64; 3], o: [f64; 4]) -> nalgebra::Isometry3<f64> {
    let [w, x, y, z] = o;
    let rot = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    nalgebra::Isometry3::from_parts(nalgebra::Translation3::new(p[0], p[1], p[2]), rot)
}

impl JointSpace {
    /// IK of the tool position `p` at orientation `o` (`[w, x, y, z]`) from
    /// `start`, into `q_buf`. False if it failed (non-finite input); a
    /// configuration that did not fully converge is kept (the best found
    /// within the joint limits).
    fn solve(&mut self, p: &[f64; 3], o: [f64; 4], start: &[f64; 7]) -> bool {
        let target = target_pose(p, o);
        matches!(
            self.map.chain().inverse_kinematics(
                &target,
                start,
                &self.ik,
                &mut self.ws,
                &mut self.q_buf,
            ),
            Ok(_) | Err(perimo_adapt::AdaptError::IkNotConverged { .. })
        )
    }
}

impl Controller {
    /// One cycle of the joint-space motion (after the demonstration): the
    /// joint DMP runs in free space, `Reproduce` ⇄ `Coach`. The coach's
    /// task-space coupling `C_y` (pull, push: eqs. (28)–(36)) and coaching
    /// errors (push force (26), markers (27)) reach the joints as
    /// `J†(q) C_y` (37), both as the DMP's coupling term and as the
    /// regression's error (13)–(14); pointing moves the joint goal to the
    /// IK of the target, and the open hand lowers the frequency.
    fn step_joint_space(
        &mut self,
        fb: &Feedback,
        inputs: &Inputs<'_>,
        wrench: &[f64; 6],
        out: &mut Output,
    ) {
        let Some(j) = self.joint.as_deref_mut() else {
            return;
        };
        let dt = self.dt;
        let x = fb.tool_position;
        let xd = fb.tool_velocity;
        let settled = fb.time >= self.reproduce_until;
        let kind = inputs.gesture.map_or(GestureKind::None, |g| g.kind);
        let mut coached = false;
        let mut c_y = [0.0; 3];
        let mut err = [0.0; 3];
        if settled {
            // The open hand slows down; anything else restores the frequency.
            match (kind, j.nominal_frequency) {
                (GestureKind::OpenHand, None) => {
                    let nominal = self.dmp.frequency();
                    j.nominal_frequency = Some(nominal);
                    let _ = self
                        .dmp
                        .set_frequency(nominal * self.cfg.gesture.slow_down_factor);
                }
                (GestureKind::OpenHand, Some(_)) => {}
                (_, Some(nominal)) => {
                    let _ = self.dmp.set_frequency(nominal);
                    j.nominal_frequency = None;
                }
                (_, None) => {}
            }
            if let Some(g) = inputs.gesture {
                match g.kind {
                    GestureKind::OpenHand => coached = true,
                    GestureKind::OneFingerPoint if g.target.iter().all(|v| v.is_finite()) => {
                        // The joint goal whose tool position is the target in
                        // the selected directions (the others keep the goal's).
                        let mut start = [0.0; 7];
                        start.copy_from_slice(self.dmp.goal());
                        if let Ok(tip) = j.map.chain().forward_kinematics(&start, &mut j.ws) {
                            let mut p = [tip.translation.x, tip.translation.y, tip.translation.z];
                            for (k, sel) in self.cfg.gesture.goal_selection.iter().enumerate() {
                                if *sel && k < 3 {
                                    p[k] = g.target[k];
                                }
                            }
                            if j.solve(&p, self.orientation, &start) {
                                let _ = self.dmp.set_goal(&j.q_buf);
                            }
                        }
                        coached = true;
                    }
                    GestureKind::TwoFingerPull | GestureKind::FistPush => {
                        if let Ok(Some(f)) = gesture_coupling(&self.cfg.gesture, g, &x, &xd) {
                            c_y = f.c_y;
                            coached = true;
                        }
                    }
                    _ => {}
                }
            }
            if self.feedback_enabled {
                err = c_y;
                let measured = [wrench[0], wrench[1], wrench[2]];
                let mut e = [0.0; 3];
                let push = match self.cfg.push_coaching {
                    PushCoaching::Force => self
                        .cfg
                        .force_coaching
                        .error(&measured, &mut e)
                        .unwrap_or(false),
                    PushCoaching::PositionError => self
                        .cfg
                        .position_coaching
                        .error(&out.command.position, &x, &mut e)
                        .unwrap_or(false),
                };
                coached |= push;
                for (a, b) in err.iter_mut().zip(e) {
                    *a += b;
                }
                if let Some(markers) = inputs.markers
                    && let Ok(e) = self.cfg.markers.error(&x, markers)
                    && e != 0.0
                {
                    err[self.cfg.marker_dof] += e;
                    coached = true;
                }
            }
        }
        // Eq. (37): C_q = J† C_y, for the coupling and for the learning error.
        let ok = j.map.map(&fb.q, &c_y, &mut j.c_q).is_ok()
            && j.map.map(&fb.q, &err, &mut j.e_q).is_ok();
        if !ok {
            j.c_q = [0.0; 7];
            j.e_q = [0.0; 7];
        }
        let _ = self.dmp.step(dt, &j.c_q);
        if !settled {
            // As in task space: let P settle on the DMP's own output.
            let mut y = [0.0; 7];
            let mut yd = [0.0; 7];
            let mut ydd = [0.0; 7];
            for k in 0..7 {
                y[k] = self.dmp.y()[k];
                yd[k] = self.dmp.velocity(k);
                ydd[k] = self.dmp.acceleration(k);
            }
            let _ = self.ilwr.update_imitation(&mut self.dmp, &y, &yd, &ydd);
        } else if j.e_q.iter().any(|e| *e != 0.0) {
            let _ = apply_coaching(&mut self.dmp, &mut self.ilwr, &j.e_q);
        }
        // The command: the DMP's joint angles and their forward kinematics.
        let mut qd = [0.0; 7];
        qd.copy_from_slice(self.dmp.y());
        out.joint_position = Some(qd);
        let pose = j.map.chain().forward_kinematics(&qd, &mut j.ws);
        let (p, o) = match pose {
            Ok(t) => {
                let r = t.rotation.quaternion();
                (
                    [t.translation.x, t.translation.y, t.translation.z],
                    [r.w, r.i, r.j, r.k],
                )
            }
            Err(_) => (self.hold_position, self.orientation),
        };
        out.command = self.base_command(p);
        out.command.orientation = o;
        out.feedforward = p;
        out.desired_force = 0.0;
        out.force_error = 0.0;
        if coached {
            self.last_coach = fb.time;
            out.coaching = true;
            if self.phase == Phase::Reproduce {
                self.transition(Phase::Coach, "coach input present", out);
            }
        } else if self.phase == Phase::Coach && fb.time - self.last_coach > self.cfg.coach_release_s
        {
            self.transition(Phase::Reproduce, "coach input gone", out);
        }
        // Workspace box, on the tool position of the command.
        out.workspace_clamped = p
            .iter()
            .zip(self.cfg.workspace_min.iter().zip(&self.cfg.workspace_max))
            .any(|(v, (lo, hi))| v < lo || v > hi);
        if out.workspace_clamped {
            self.hold_position = fb.tool_position;
            self.enter_hold("command left the workspace box", out);
            out.command = self.base_command(self.hold_position);
            out.joint_position = Some(fb.q);
            return;
        }
        self.hold_position = p;
    }
}

/// Turns Cartesian commands into joint angles for a position-controlled arm
/// (damped least-squares IK from the current joint angles).
#[derive(Debug, Clone)]
pub struct JointCommander {
    chain: Chain,
    ws: ChainWorkspace,
    options: IkOptions,
    q: [f64; 7],
}

impl JointCommander {
    /// For `chain` (7 DOF, base to tool).
    pub fn new(chain: Chain) -> Result<Self, ConfigError> {
        if chain.dof() != 7 {
            return Err(ConfigError::new(
                "robot",
                format!("expected a 7-DOF chain, got {}", chain.dof()),
            ));
        }
        let ws = chain.workspace();
        let options = IkOptions {
            max_iterations: 20,
            position_tolerance: 1e-5,
            orientation_tolerance: 1e-4,
            ..IkOptions::default()
        };
        Ok(Self {
            chain,
            ws,
            options,
            q: [0.0; 7],
        })
    }

    /// Joint angles that put the tool at `cmd`, starting from `q_now`. When
    /// IK does not converge the best configuration found is returned (within
    /// the joint limits).
    pub fn solve(&mut self, cmd: &CartesianCommand, q_now: &[f64; 7]) -> [f64; 7] {
        let target = target_pose(&cmd.position, cmd.orientation);
        match self.chain.inverse_kinematics(
            &target,
            q_now,
            &self.options,
            &mut self.ws,
            &mut self.q,
        ) {
            Ok(_) | Err(perimo_adapt::AdaptError::IkNotConverged { .. }) => self.q,
            Err(_) => *q_now,
        }
    }
}
