//! Joint space (§4.3, eq. (37)): the joint DMP's step, the IK of the
//! demonstration, and [`JointCommander`] for position-controlled arms.

use crate::{
    CartesianCommand, ConfigError, Controller, Feedback, Inputs, Output, Phase, PushCoaching,
};
use perimo_adapt::{
    Chain, ChainWorkspace, GestureKind, IkOptions, JointSpaceMap, apply_coaching, gesture_coupling,
};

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
    pub(crate) fn solve(&mut self, p: &[f64; 3], o: [f64; 4], start: &[f64; 7]) -> bool {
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
    pub(crate) fn step_joint_space(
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
