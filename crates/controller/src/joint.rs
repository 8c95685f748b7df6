//! Joint space (§4.3, eq. (37)): the joint DMP's step, the IK of the
//! demonstration, and [`JointCommander`] for position-controlled arms.

use crate::coach::coaching_error;
use crate::{
    CartesianCommand, ConfigError, Controller, ControllerConfig, Feedback, Inputs, Output, Phase,
};
use perimo_adapt::{
    Chain, ChainWorkspace, GestureKind, IkOptions, JointSpaceMap, apply_coaching, gesture_coupling,
};
use perimo_dmp::{Ilwr, PeriodicDmp};

/// The joint-space mode's kinematics and buffers (allocated once).
#[derive(Debug, Clone)]
pub(crate) struct JointSpace {
    pub(crate) map: JointSpaceMap,
    pub(crate) ws: ChainWorkspace,
    pub(crate) ik: IkOptions,
    /// The last demonstration sample's joint angles (the IK's start).
    pub(crate) demo_q: Option<[f64; 7]>,
    pub(crate) q_buf: [f64; 7],
    pub(crate) c_q: [f64; 7],
    pub(crate) e_q: [f64; 7],
    /// The frequency before the open hand, while it is shown.
    pub(crate) nominal_frequency: Option<f64>,
}

/// The tool pose at position `p` (m) and orientation `o` (`[x, y, z, w]`).
fn target_pose(p: &[f64; 3], o: [f64; 4]) -> nalgebra::Isometry3<f64> {
    let [x, y, z, w] = o;
    let rot = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    nalgebra::Isometry3::from_parts(nalgebra::Translation3::new(p[0], p[1], p[2]), rot)
}

impl JointSpace {
    /// The arm's joints (the first entries of the joint arrays).
    pub(crate) fn dof(&self) -> usize {
        self.map.chain().dof()
    }

    /// IK of the tool position `p` at orientation `o` (`[x, y, z, w]`) from
    /// `start`, into `q_buf`. False if it failed (non-finite input); a
    /// configuration that did not fully converge is kept (the best found
    /// within the joint limits).
    pub(crate) fn solve(&mut self, p: &[f64; 3], o: [f64; 4], start: &[f64; 7]) -> bool {
        let target = target_pose(p, o);
        let n = self.dof();
        matches!(
            self.map.chain().inverse_kinematics(
                &target,
                &start[..n],
                &self.ik,
                &mut self.ws,
                &mut self.q_buf[..n],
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
    pub(crate) fn step_joint_space(
        &mut self,
        fb: &Feedback,
        inputs: &Inputs<'_>,
        wrench: &[f64; 6],
        out: &mut Output,
    ) {
        if fb.time >= self.reproduce_until {
            // Coaching becomes possible: the original pattern, for good.
            self.fix_original();
        }
        let Some(j) = self.joint.as_deref_mut() else {
            return;
        };
        let x = fb.tool_position;
        let settled = fb.time >= self.reproduce_until;
        let (c_y, err, coached) = if settled {
            let (c_y, mut coached) = j.gesture_terms(
                &mut self.dmp,
                &self.cfg,
                self.orientation,
                inputs,
                &x,
                &fb.tool_velocity,
            );
            let mut err = [0.0; 3];
            if self.feedback_enabled {
                let measured = [wrench[0], wrench[1], wrench[2]];
                let (e, c) = coaching_error(
                    &self.cfg,
                    c_y,
                    &measured,
                    &out.command.position,
                    &x,
                    inputs.markers,
                );
                err = e;
                coached |= c;
            }
            (c_y, err, coached)
        } else {
            ([0.0; 3], [0.0; 3], false)
        };
        j.learn(
            &mut self.dmp,
            &mut self.ilwr,
            &fb.q,
            (&c_y, &err),
            self.dt,
            settled,
        );
        // The command: the DMP's joint angles and their forward kinematics.
        let n = j.dof();
        let mut qd = [0.0; 7];
        qd[..n].copy_from_slice(self.dmp.y());
        out.joint_position = Some(qd);
        let (p, o) = match j.map.chain().forward_kinematics(&qd[..n], &mut j.ws) {
            Ok(t) => {
                let r = t.rotation.quaternion();
                (
                    [t.translation.x, t.translation.y, t.translation.z],
                    [r.i, r.j, r.k, r.w],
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

impl JointSpace {
    /// The gestures once the motion has settled: the open hand slows the
    /// DMP down (anything else restores its frequency), one finger moves the
    /// joint goal to the IK of the target, a pull or push gives the field's
    /// `C_y`. Returns `C_y` and whether a gesture coached.
    fn gesture_terms(
        &mut self,
        dmp: &mut PeriodicDmp,
        cfg: &ControllerConfig,
        orientation: [f64; 4],
        inputs: &Inputs<'_>,
        x: &[f64; 3],
        xd: &[f64; 3],
    ) -> ([f64; 3], bool) {
        let kind = inputs.gesture.map_or(GestureKind::None, |g| g.kind);
        match (kind, self.nominal_frequency) {
            (GestureKind::OpenHand, None) => {
                let nominal = dmp.frequency();
                self.nominal_frequency = Some(nominal);
                let _ = dmp.set_frequency(nominal * cfg.gesture.slow_down_factor);
            }
            (GestureKind::OpenHand, Some(_)) => {}
            (_, Some(nominal)) => {
                let _ = dmp.set_frequency(nominal);
                self.nominal_frequency = None;
            }
            (_, None) => {}
        }
        let Some(g) = inputs.gesture else {
            return ([0.0; 3], false);
        };
        match g.kind {
            GestureKind::OpenHand => ([0.0; 3], true),
            GestureKind::OneFingerPoint if g.target.iter().all(|v| v.is_finite()) => {
                // The joint goal whose tool position is the target in the
                // selected directions (the others keep the goal's).
                let n = self.dof();
                let mut start = [0.0; 7];
                start[..n].copy_from_slice(dmp.goal());
                if let Ok(tip) = self
                    .map
                    .chain()
                    .forward_kinematics(&start[..n], &mut self.ws)
                {
                    let mut p = [tip.translation.x, tip.translation.y, tip.translation.z];
                    for (k, sel) in cfg.gesture.goal_selection.iter().enumerate() {
                        if *sel && k < 3 {
                            p[k] = g.target[k];
                        }
                    }
                    if self.solve(&p, orientation, &start) {
                        let _ = dmp.set_goal(&self.q_buf[..n]);
                    }
                }
                ([0.0; 3], true)
            }
            GestureKind::TwoFingerPull | GestureKind::FistPush => {
                match gesture_coupling(&cfg.gesture, g, x, xd) {
                    Ok(Some(f)) => (f.c_y, true),
                    _ => ([0.0; 3], false),
                }
            }
            _ => ([0.0; 3], false),
        }
    }

    /// One step of the joint DMP with the coupling `J† C_y` (37), and the
    /// learning: before the motion settled, P settles on the DMP's own
    /// output (as in task space); after, the coaching error `J† e` is learned.
    fn learn(
        &mut self,
        dmp: &mut PeriodicDmp,
        ilwr: &mut Ilwr,
        q: &[f64; 7],
        (c_y, err): (&[f64; 3], &[f64; 3]),
        dt: f64,
        settled: bool,
    ) {
        // Eq. (37): C_q = J† C_y, for the coupling and for the learning error.
        let n = self.dof();
        let ok = self.map.map(&q[..n], c_y, &mut self.c_q[..n]).is_ok()
            && self.map.map(&q[..n], err, &mut self.e_q[..n]).is_ok();
        if !ok {
            self.c_q = [0.0; 7];
            self.e_q = [0.0; 7];
        }
        let _ = dmp.step(dt, &self.c_q[..n]);
        if !settled {
            let mut y = [0.0; 7];
            let mut yd = [0.0; 7];
            let mut ydd = [0.0; 7];
            for k in 0..n {
                y[k] = dmp.y()[k];
                yd[k] = dmp.velocity(k);
                ydd[k] = dmp.acceleration(k);
            }
            let _ = ilwr.update_imitation(dmp, &y[..n], &yd[..n], &ydd[..n]);
        } else if self.e_q[..n].iter().any(|e| *e != 0.0) {
            let _ = apply_coaching(dmp, ilwr, &self.e_q[..n]);
        }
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
    /// For `chain` (base to tool) of 6 or 7 joints; the joint arrays of
    /// [`JointCommander::solve`] are [`crate::MAX_JOINTS`] long, a 6-joint
    /// arm's in the first six (the seventh is 0).
    pub fn new(chain: Chain) -> Result<Self, ConfigError> {
        if !(6..=crate::MAX_JOINTS).contains(&chain.dof()) {
            return Err(ConfigError::new(
                "robot",
                format!(
                    "joint-position control needs a chain of 6 or 7 joints, got {}",
                    chain.dof()
                ),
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
        let n = self.chain.dof();
        match self.chain.inverse_kinematics(
            &target,
            &q_now[..n],
            &self.options,
            &mut self.ws,
            &mut self.q[..n],
        ) {
            Ok(_) | Err(perimo_adapt::AdaptError::IkNotConverged { .. }) => self.q,
            Err(_) => *q_now,
        }
    }
}
