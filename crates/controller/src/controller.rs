//! The controller: demonstrate → reproduce → seek contact → adapt ⇄ coach,
//! and hold (safe stop), one allocation-free [`Controller::step`] per cycle.

use crate::coach::{coaching_error, in_surface_frame, normal_of_slope};
use crate::joint::JointSpace;
use crate::{
    CartesianCommand, ConfigError, ControllerConfig, Feedback, Inputs, JOINT_DOFS,
    JOINT_SPACE_DAMPING, MotionSpace, Output, Phase, PushCoaching, Transition,
};
use perimo_adapt::{
    Chain, ForceAdaptation, ForceSample, GestureCoach, GestureKind, IkOptions, JointSpaceMap,
    apply_coaching,
};
use perimo_dmp::{Ilwr, IlwrConfig, Learner, Pattern, PeriodicDmp, Skill};

/// The controller. Construct with [`Controller::new`], call [`Controller::step`]
/// once per cycle; nothing allocates after construction.
#[derive(Debug, Clone)]
pub struct Controller {
    pub(crate) cfg: ControllerConfig,
    pub(crate) dt: f64,
    pub(crate) phase: Phase,
    pub(crate) time: f64,
    pub(crate) learner: Learner,
    pub(crate) dmp: PeriodicDmp,
    pub(crate) ilwr: Ilwr,
    pub(crate) law: ForceAdaptation,
    pub(crate) gesture: GestureCoach,
    pub(crate) coach_err: [f64; 3],
    pub(crate) hold_position: [f64; 3],
    pub(crate) orientation: [f64; 4],
    pub(crate) reproduce_until: f64,
    pub(crate) reproduce_started: bool,
    /// The running DMP holds a skill (learned, or loaded).
    pub(crate) has_skill: bool,
    pub(crate) no_contact_since: Option<f64>,
    /// Since when the contact has held without a break (adapt and coach).
    pub(crate) contact_since: Option<f64>,
    /// The contact has held for a whole period since it was last found:
    /// from then on `contact_loss_s` without contact is a lost surface;
    /// before, one period is (only part of the stroke may touch yet).
    pub(crate) full_contact: bool,
    /// The surface's normal (task space) where the tool touches it, for
    /// telling the contact's force from a coach's push.
    pub(crate) surface_normal: [f64; 3],
    /// The running DMP's weights when the contact was last lost (sized at
    /// construction): a surface that stays lost takes back what the laws
    /// learned without it (see [`Controller::step_contact`]).
    pub(crate) weights_at_loss: Vec<f64>,
    pub(crate) last_coach: f64,
    pub(crate) last_good_wrench: [f64; 6],
    pub(crate) last_wrench: [f64; 6],
    pub(crate) bad_sensor_since: Option<f64>,
    pub(crate) periods_at_adapt: u64,
    pub(crate) feedback_enabled: bool,
    pub(crate) hold_reason: Option<&'static str>,
    pub(crate) joint: Option<Box<JointSpace>>,
    /// The original pattern (see [`Controller::restore_original`]), sized
    /// at construction; valid once `has_original`, final once
    /// `original_fixed` (coaching became possible).
    pub(crate) original: Pattern,
    pub(crate) has_original: bool,
    pub(crate) original_fixed: bool,
}

/// The regression of the running DMP: the adaptation's forgetting factor
/// on the DOFs the force law adapts (task space), the coaching's on the
/// others, each per cycle at the control rate.
fn running_ilwr(cfg: &ControllerConfig, dmp: &PeriodicDmp) -> Result<Ilwr, ConfigError> {
    let mut ilwr = Ilwr::for_dmp(
        dmp,
        IlwrConfig {
            forgetting_factor: cfg.forgetting_per_cycle(cfg.coaching_forgetting_factor),
            ..cfg.learner.ilwr.clone()
        },
    )
    .map_err(|e| ConfigError::new("coaching_forgetting_factor", e.to_string()))?;
    if cfg.space == MotionSpace::Task {
        for (d, adapted) in cfg.adaptation.selection.iter().enumerate() {
            if *adapted && d < dmp.dof() {
                ilwr.set_forgetting_factor(
                    d,
                    cfg.forgetting_per_cycle(cfg.adaptation_forgetting_factor),
                )
                .map_err(|e| ConfigError::new("adaptation_forgetting_factor", e.to_string()))?;
            }
        }
    }
    Ok(ilwr)
}

impl Controller {
    /// A controller that starts by learning from a demonstration.
    pub fn new(config: ControllerConfig) -> Result<Self, ConfigError> {
        let mut cfg = config;
        cfg.learner.dmp.n_kernels = cfg.n_kernels;
        cfg.learner.dmp.dof = cfg.space.dof();
        Self::build(cfg)
    }

    /// The controller of `cfg`, its learner and DMP of
    /// `cfg.learner.dmp.dof` DOFs.
    fn build(cfg: ControllerConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        let learner = Learner::new(cfg.learner.clone())
            .map_err(|e| ConfigError::new("learner", e.to_string()))?;
        let dmp = PeriodicDmp::new(cfg.learner.dmp.clone(), learner.frequency())
            .map_err(|e| ConfigError::new("learner.dmp", e.to_string()))?;
        let ilwr = running_ilwr(&cfg, &dmp)?;
        let law = ForceAdaptation::new(cfg.adaptation.clone(), 3)
            .map_err(|e| ConfigError::new("adaptation", e.to_string()))?;
        let gesture = GestureCoach::new(cfg.gesture.clone(), 3)
            .map_err(|e| ConfigError::new("gesture", e.to_string()))?;
        Ok(Self {
            weights_at_loss: dmp.weights().to_vec(),
            original: Pattern::of(&dmp),
            has_original: false,
            original_fixed: false,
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
            orientation: [0.0, 0.0, 0.0, 1.0],
            reproduce_until: 0.0,
            reproduce_started: false,
            has_skill: false,
            no_contact_since: None,
            contact_since: None,
            full_contact: false,
            surface_normal: [0.0, 0.0, 1.0],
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

    /// Gives the controller the arm's kinematics (base to tool, 6 or 7
    /// joints), which [`MotionSpace::Joint`] needs: inverse kinematics of the
    /// demonstration, forward kinematics of the command, and `J†` of eq. (37).
    /// The joint DMP gets one DOF per joint (a controller from a skill: the
    /// skill's must match). A joint-space controller without it holds at its
    /// first step; a task-space controller ignores it.
    pub fn with_kinematics(mut self, chain: Chain) -> Result<Self, ConfigError> {
        if self.cfg.space == MotionSpace::Task {
            // The task-space controller commands tool positions: nothing to map.
            return Ok(self);
        }
        let n = chain.dof();
        if !JOINT_DOFS.contains(&n) {
            return Err(ConfigError::new(
                "robot",
                format!("joint space needs a chain of 6 or 7 joints, got {n}"),
            ));
        }
        if self.dmp.dof() != n {
            if self.has_skill {
                return Err(ConfigError::new(
                    "skill",
                    format!(
                        "the joint-space skill has {} joints, the arm {n}",
                        self.dmp.dof()
                    ),
                ));
            }
            // Set-up, not the loop: the learner and the DMP for n joints.
            let mut cfg = self.cfg.clone();
            cfg.learner.dmp.dof = n;
            let fresh = Self::build(cfg)?;
            (self.learner, self.dmp, self.ilwr) = (fresh.learner, fresh.dmp, fresh.ilwr);
            self.original = fresh.original;
            self.weights_at_loss = fresh.weights_at_loss;
            self.cfg.learner.dmp.dof = n;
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
        let fits = match c.cfg.space {
            MotionSpace::Task => skill.dmp.dof == c.cfg.space.dof(),
            // The arm's kinematics, given next, must have as many joints.
            MotionSpace::Joint => JOINT_DOFS.contains(&skill.dmp.dof),
        };
        if !fits {
            return Err(ConfigError::new(
                "skill",
                format!(
                    "a {} skill has {} DOFs, this one has {}",
                    match c.cfg.space {
                        MotionSpace::Task => "task-space",
                        MotionSpace::Joint => "joint-space",
                    },
                    match c.cfg.space {
                        MotionSpace::Task => "3",
                        MotionSpace::Joint => "6 or 7",
                    },
                    skill.dmp.dof
                ),
            ));
        }
        c.cfg.learner.dmp.dof = skill.dmp.dof;
        let dmp = skill
            .to_dmp()
            .map_err(|e| ConfigError::new("skill", e.to_string()))?;
        c.ilwr = running_ilwr(&c.cfg, &dmp)?;
        c.original = Pattern::of(&dmp);
        c.weights_at_loss = dmp.weights().to_vec();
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

    /// Switches the motion back to its original pattern, as the coach of
    /// the paper's Fig. 10 does after coaching ("switched back to the
    /// original motion pattern"). The original is the skill as it was when
    /// coaching became possible, before any coach: at the first contact in
    /// task space (the learned or loaded skill, after the free-space
    /// reproduction and the approach), when the reproduction has settled
    /// in joint space; until then, the skill as it started to run. Only the DOFs that
    /// coaching changes are restored: in task space those the force law does
    /// not adapt (`adaptation.selection` false: x and y for a table), so
    /// that the adaptation to the surface is neither undone nor stopped; in
    /// joint space every joint. Their weights change at once (the DMP's
    /// dynamics smooth the motion), their goal, amplitude and the frequency
    /// glide back with the modulation time constant.
    ///
    /// Returns false, changing nothing, while there is no original (before
    /// the skill runs: demonstrating, or a hold that came first). Copies
    /// into buffers sized at construction: allocation-free, callable between
    /// any two steps of a control loop; a later coach's input changes the
    /// restored motion again.
    pub fn restore_original(&mut self) -> bool {
        if !self.has_original {
            return false;
        }
        let n = self.dmp.dof();
        let mut dofs = [true; crate::MAX_JOINTS];
        if self.cfg.space == MotionSpace::Task {
            for (on, adapted) in dofs.iter_mut().zip(&self.cfg.adaptation.selection) {
                *on = !adapted;
            }
        }
        self.original.restore(&mut self.dmp, &dofs[..n]).is_ok()
    }

    /// The original pattern that [`Controller::restore_original`] returns
    /// to, once the skill runs.
    #[must_use]
    pub fn original(&self) -> Option<&Pattern> {
        self.has_original.then_some(&self.original)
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

    pub(crate) fn transition(&mut self, to: Phase, reason: &'static str, out: &mut Output) {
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

    pub(crate) fn enter_hold(&mut self, reason: &'static str, out: &mut Output) {
        if self.phase != Phase::Hold {
            self.hold_reason = Some(reason);
            self.transition(Phase::Hold, reason, out);
        }
        out.command.position = self.hold_position;
    }

    pub(crate) fn base_command(&self, position: [f64; 3]) -> CartesianCommand {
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
        self.begin_cycle(fb, out);
        let Some(wrench) = self.accept_wrench(fb, out) else {
            return;
        };
        if self.guard(fb, &wrench, out) {
            return;
        }
        match self.phase {
            Phase::Demonstrate => {
                self.step_demonstrate(fb, inputs, out);
                return;
            }
            Phase::Reproduce if !self.reproduce_started => self.start_reproduce(fb),
            _ => {}
        }
        if self.joint.is_some() {
            self.step_joint_space(fb, inputs, &wrench, out);
            return;
        }
        self.step_task_space(fb, inputs, &wrench, out);
    }

    /// Clears the per-cycle flags of `out` and takes the first pose as the
    /// hold position and the orientation the tool keeps.
    fn begin_cycle(&mut self, fb: &Feedback, out: &mut Output) {
        out.transition = None;
        out.coaching = false;
        out.sensor_rejected = false;
        out.workspace_clamped = false;
        out.joint_position = None;
        let first = self.time == 0.0;
        self.time = fb.time;
        if first && pose_is_finite(fb) {
            self.hold_position = fb.tool_position;
            self.orientation = fb.tool_orientation;
        }
    }

    /// The wrench of this cycle, or `None` when the reading is rejected
    /// (non-finite or frozen): the last safe command is then kept, and after
    /// `sensor_timeout_s` the controller holds.
    fn accept_wrench(&mut self, fb: &Feedback, out: &mut Output) -> Option<[f64; 6]> {
        // Frozen means bit-identical for consecutive cycles while in contact
        // and while the tool moves (a live sensor's reading changes as the
        // contact slides; a noise-free one may legitimately repeat while the
        // tool is still).
        let finite = fb.wrench.iter().all(|v| v.is_finite());
        let speed2: f64 = fb.tool_velocity.iter().map(|v| v * v).sum();
        let frozen = finite
            && fb.wrench == self.last_wrench
            && fb.wrench[2].abs() > 1e-3
            && speed2 > 1e-6
            && !matches!(self.phase, Phase::Demonstrate | Phase::Hold);
        self.last_wrench = fb.wrench;
        if finite && !frozen && pose_is_finite(fb) {
            self.bad_sensor_since = None;
            self.last_good_wrench = fb.wrench;
            return Some(fb.wrench);
        }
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
        None
    }

    /// The safety checks before the motion: a joint-space controller without
    /// kinematics, a hold, a force above the limit. True when the cycle ends here.
    fn guard(&mut self, fb: &Feedback, wrench: &[f64; 6], out: &mut Output) -> bool {
        if self.cfg.space == MotionSpace::Joint && self.joint.is_none() {
            self.enter_hold("joint-space mode without the arm's kinematics", out);
        }
        if self.phase == Phase::Hold {
            out.command = self.base_command(self.hold_position);
            return true;
        }
        if wrench[..3].iter().map(|f| f * f).sum::<f64>().sqrt() > self.cfg.force_limit_n {
            self.hold_position = fb.tool_position;
            self.hold_position[2] += 0.01; // back off 1 cm
            self.enter_hold("force above force_limit_n", out);
            out.command = self.base_command(self.hold_position);
            return true;
        }
        false
    }

    /// Learning from the demonstration; the arm holds still meanwhile.
    fn step_demonstrate(&mut self, fb: &Feedback, inputs: &Inputs<'_>, out: &mut Output) {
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
                        let _ = self.learner.update(&j.q_buf[..j.dof()], dt);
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
    }

    /// The task-space DMP runs: reproduce, seek, adapt or coach.
    fn step_task_space(
        &mut self,
        fb: &Feedback,
        inputs: &Inputs<'_>,
        wrench: &[f64; 6],
        out: &mut Output,
    ) {
        let phi = self.dmp.phase();
        let f0 = self.cfg.force_target_n * (1.0 + self.cfg.force_modulation * phi.sin());
        out.desired_force = f0;
        let measured = [wrench[0], wrench[1], wrench[2]];
        let x = fb.tool_position;
        // Coaching inputs (only once the motion is in contact).
        let coaching_allowed = matches!(self.phase, Phase::Adapt | Phase::Coach);
        let (coupling, mut coached) = if coaching_allowed {
            self.gesture_field(inputs, &x, &fb.tool_velocity)
        } else {
            ([0.0; 3], false)
        };
        if self.phase == Phase::Reproduce {
            self.step_reproduce(fb, out);
        } else {
            self.step_contact(fb, &measured, &[0.0, 0.0, f0], &coupling, out);
        }
        out.feedforward = [self.dmp.y()[0], self.dmp.y()[1], self.dmp.y()[2]];
        // The normal of the plane the law fitted to the tool's positions in
        // contact; ẑ until the contact has spanned enough of it.
        self.surface_normal = match self.law.surface_slope(2) {
            Some(s) if coaching_allowed => normal_of_slope(s),
            _ => [0.0, 0.0, 1.0],
        };
        if coaching_allowed && self.feedback_enabled {
            let contact_frame = if self.cfg.adaptation.selection[2] {
                in_surface_frame(&measured, &self.surface_normal)
            } else {
                measured
            };
            coached |= self.learn_coaching(inputs, &contact_frame, &x, coupling, out);
        }
        self.update_coach_phase(coached, fb.time, out);
        self.finish_command(out);
    }

    /// The gesture field's coupling term `C_y` (28)–(36), with z left to the
    /// contact, and whether a gesture coached this cycle.
    fn gesture_field(
        &mut self,
        inputs: &Inputs<'_>,
        x: &[f64; 3],
        xd: &[f64; 3],
    ) -> ([f64; 3], bool) {
        let (field, coached) = match self.gesture.update(&mut self.dmp, inputs.gesture, x, xd) {
            Ok(f) => {
                let goal_or_speed = inputs.gesture.is_some_and(|g| {
                    matches!(g.kind, GestureKind::OneFingerPoint | GestureKind::OpenHand)
                });
                (f, f.is_some() || goal_or_speed)
            }
            Err(_) => (None, false),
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
        (coupling, coached)
    }

    /// Free space: replay, and let the regression's P settle on the DMP's
    /// own output (no change of the weights), so adaptation starts from a
    /// steady state; then seek contact.
    fn step_reproduce(&mut self, fb: &Feedback, out: &mut Output) {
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
    }

    /// Seeking, adapting or coached: one step of the force adaptation law,
    /// and the phase changes that contact found or lost makes.
    fn step_contact(
        &mut self,
        fb: &Feedback,
        measured: &[f64; 3],
        desired: &[f64; 3],
        coupling: &[f64; 3],
        out: &mut Output,
    ) {
        let force = ForceSample { measured, desired };
        self.law.set_measured_position(&fb.tool_position);
        if self.no_contact_since.is_none()
            && matches!(self.phase, Phase::Adapt | Phase::Coach)
            && self.weights_at_loss.len() == self.dmp.weights().len()
        {
            // The weights as the contact leaves them, should this cycle be
            // the first without it (same size: a copy, no allocation).
            self.weights_at_loss.copy_from_slice(self.dmp.weights());
        }
        match self
            .law
            .update(&mut self.dmp, &mut self.ilwr, &force, coupling, self.dt)
        {
            Ok(status) => {
                out.force_error = status.force_error;
                let contact = status.in_contact;
                match self.phase {
                    Phase::SeekContact if contact => {
                        self.fix_original();
                        self.periods_at_adapt = self.dmp.periods();
                        self.no_contact_since = None;
                        self.contact_since = Some(fb.time);
                        self.full_contact = false;
                        self.transition(Phase::Adapt, "contact found", out);
                    }
                    Phase::Adapt | Phase::Coach if !contact => {
                        self.contact_since = None;
                        let since = *self.no_contact_since.get_or_insert(fb.time);
                        // Until the contact has held for a whole period, a
                        // part of the stroke off the surface (a tilted
                        // table's downhill end) is no lost surface: the law
                        // adapts it. A period without contact is.
                        let period = std::f64::consts::TAU / self.dmp.frequency();
                        let limit = if self.full_contact {
                            self.cfg.contact_loss_s
                        } else {
                            self.cfg.contact_loss_s.max(period)
                        };
                        if fb.time - since > limit {
                            self.no_contact_since = None;
                            self.full_contact = false;
                            // Without contact the laws learned the force
                            // error F_0 as a dent of the adapted DOFs (the
                            // changed reference descending at the approach
                            // speed plus k_p F_0: 10 mm in 0.5 s); replayed
                            // while seeking it would plunge the tool at
                            // several times the approach speed. The surface
                            // is gone: forget what was learned without it.
                            self.forget_learning_since_loss();
                            self.law.seek_again();
                            self.transition(
                                Phase::SeekContact,
                                "contact lost longer than contact_loss_s",
                                out,
                            );
                        }
                    }
                    Phase::Adapt | Phase::Coach => {
                        self.no_contact_since = None;
                        let since = *self.contact_since.get_or_insert(fb.time);
                        let period = std::f64::consts::TAU / self.dmp.frequency();
                        self.full_contact |= fb.time - since >= period;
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

    /// The adapted DOFs' weights back to [`Self::weights_at_loss`] (task
    /// space; the coached DOFs keep theirs).
    fn forget_learning_since_loss(&mut self) {
        let n = self.dmp.n_kernels();
        let w = self.dmp.weights_mut();
        if w.len() != self.weights_at_loss.len() {
            return;
        }
        for (d, adapted) in self.cfg.adaptation.selection.iter().enumerate() {
            if *adapted && (d + 1) * n <= w.len() {
                w[d * n..(d + 1) * n].copy_from_slice(&self.weights_at_loss[d * n..(d + 1) * n]);
            }
        }
    }

    /// Coaching learning: the gesture field, the push (26) or (32), the
    /// marker field (27), learned into the DMP. True when a push or the
    /// markers coached this cycle.
    fn learn_coaching(
        &mut self,
        inputs: &Inputs<'_>,
        measured: &[f64; 3],
        x: &[f64; 3],
        coupling: [f64; 3],
        out: &Output,
    ) -> bool {
        let (err, coached) = coaching_error(
            &self.cfg,
            coupling,
            measured,
            &out.command.position,
            x,
            inputs.markers,
        );
        self.coach_err = err;
        // Never coach the contact direction (it carries the contact force).
        if self.cfg.adaptation.selection[2] {
            self.coach_err[2] = 0.0;
        }
        if self.coach_err.iter().any(|e| *e != 0.0) {
            let _ = apply_coaching(&mut self.dmp, &mut self.ilwr, &self.coach_err);
        }
        coached
    }

    /// Adapt ⇄ coach: coaching starts with a coach's input and ends
    /// `coach_release_s` after the last one.
    fn update_coach_phase(&mut self, coached: bool, time: f64, out: &mut Output) {
        if coached {
            self.last_coach = time;
            out.coaching = true;
            if self.phase == Phase::Adapt {
                self.transition(Phase::Coach, "coach input present", out);
            }
        } else if self.phase == Phase::Coach && time - self.last_coach > self.cfg.coach_release_s {
            self.transition(Phase::Adapt, "coach input gone", out);
        }
    }

    /// The last checks on the command: never a non-finite one, and kept
    /// inside the workspace box.
    fn finish_command(&mut self, out: &mut Output) {
        // A non-finite command (a DMP overflowed by a skill with extreme,
        // finite numbers) is never sent: hold at the last finite command.
        if out.command.position.iter().any(|v| !v.is_finite()) {
            out.command = self.base_command(self.hold_position);
            self.enter_hold("command not finite", out);
            return;
        }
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
            &fb.q[..n]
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
        // The original pattern, until coaching becomes possible: the skill
        // as it starts to run (same sizes: a copy, no allocation).
        self.has_original = self.original.capture(&self.dmp).is_ok();
    }

    /// Coaching becomes possible (first contact; in joint space, the
    /// reproduction settled): the skill as it is now is the original, for
    /// good (a copy, no allocation).
    pub(crate) fn fix_original(&mut self) {
        if self.reproduce_started && !self.original_fixed {
            self.has_original = self.original.capture(&self.dmp).is_ok();
            self.original_fixed = true;
        }
    }
}

/// True when the reported tool pose and velocity are finite.
fn pose_is_finite(fb: &Feedback) -> bool {
    fb.tool_position
        .iter()
        .chain(&fb.tool_velocity)
        .chain(&fb.tool_orientation)
        .all(|v| v.is_finite())
}
