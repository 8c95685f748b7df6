//! The robot the daemon drives: the built-in simulator, stepped in the
//! loop, or an external driver over the robot protocol.

use perimo_adapt::{Chain, ChainWorkspace};
use perimo_controller::{Controller, Feedback, JointCommander, MAX_JOINTS, Output};
use perimo_ipc::msg::{RobotCommandMsg, RobotStateMsg};
use perimo_ipc::transport::{Publisher, Subscriber};
use perimo_sim::World;

use crate::Error;
use crate::bridge::{command_msg, feedback_from_msg, feedback_from_sim, joints_of, sim_command};

/// The robot the loop drives.
pub(crate) enum Robot {
    Sim(Box<World>),
    External(Box<ExternalRobot>),
}

/// An external driver's ports and what the loop knows of it.
pub(crate) struct ExternalRobot {
    pub(crate) cmd: Publisher<RobotCommandMsg>,
    pub(crate) state: Subscriber<RobotStateMsg>,
    pub(crate) last: Option<RobotStateMsg>,
    pub(crate) last_ns: u64,
    pub(crate) seq: u64,
    pub(crate) timed_out: bool,
    pub(crate) chain: Chain,
    pub(crate) ws: ChainWorkspace,
}

impl ExternalRobot {
    /// The driver's ports, with the arm's chain for the tool velocity.
    pub(crate) fn new(
        cmd: Publisher<RobotCommandMsg>,
        state: Subscriber<RobotStateMsg>,
        chain: &Chain,
    ) -> Self {
        Self {
            cmd,
            state,
            last: None,
            last_ns: 0,
            seq: 0,
            timed_out: false,
            ws: chain.workspace(),
            chain: chain.clone(),
        }
    }
}

impl Robot {
    /// The robot's state at `now` (CLOCK_MONOTONIC, ns) as the controller's
    /// feedback at controller time `t`, and the joint velocities; `None`
    /// without a valid state. A driver silent for `timeout_ns` after its
    /// first state makes the controller hold, once.
    pub(crate) fn read(
        &mut self,
        now: u64,
        t: f64,
        timeout_ns: u64,
        controller: &mut Controller,
        out: &mut Output,
    ) -> Option<(Feedback, [f64; MAX_JOINTS])> {
        match self {
            Robot::Sim(world) => {
                let st = world.state();
                Some((feedback_from_sim(world.time(), st), st.qd))
            }
            Robot::External(ext) => {
                if let Some(m) = ext.state.latest(now) {
                    ext.last = Some(m);
                    ext.last_ns = now;
                }
                let n = ext.chain.dof();
                match ext.last {
                    Some(m) if m.dof as usize != n => {
                        // A driver of another arm: its joints mean nothing here.
                        controller.hold("robot driver's joint count is not the arm's", out);
                        None
                    }
                    Some(m) if now.saturating_sub(ext.last_ns) <= timeout_ns => {
                        let q = joints_of(&m.q, m.dof);
                        // Tool velocity: the first three rows of J(q) q̇.
                        let mut v = [0.0; 3];
                        if let Ok(j) = ext.chain.jacobian(&q[..n], &mut ext.ws) {
                            for (r, vr) in v.iter_mut().enumerate() {
                                *vr = (0..n).map(|i| j[(r, i)] * m.qd[i]).sum();
                            }
                        }
                        Some((feedback_from_msg(t, &m, v), joints_of(&m.qd, m.dof)))
                    }
                    Some(_) => {
                        if !ext.timed_out {
                            ext.timed_out = true;
                            controller.hold("robot driver timed out", out);
                        }
                        None
                    }
                    // No state yet: the controller has not started.
                    None => None,
                }
            }
        }
    }

    /// Sends the controller's output: a step of the built-in simulator, or
    /// a command message to the driver (once it has sent a state).
    pub(crate) fn command(
        &mut self,
        out: &Output,
        joints: Option<&mut JointCommander>,
        now: u64,
    ) -> Result<(), Error> {
        match self {
            Robot::Sim(world) => {
                let q = world.state().q;
                world.step(&sim_command(out, joints, &q))?;
            }
            Robot::External(ext) => {
                if let Some(st) = &ext.last {
                    let dof = ext.chain.dof() as u32;
                    let msg = command_msg(out, joints, &st.q, dof, now, ext.seq);
                    ext.seq += 1;
                    let _ = ext.cmd.publish(&msg);
                }
            }
        }
        Ok(())
    }

    /// Driver counters: valid states received, states rejected, commands
    /// published, commands dropped (zeros for the built-in simulator).
    pub(crate) fn counters(&self) -> (u64, u64, u64, u64) {
        match self {
            Robot::Sim(_) => (0, 0, 0, 0),
            Robot::External(ext) => {
                let s = ext.state.counters();
                let valid = s.received - s.rejected - s.stale;
                (
                    valid,
                    s.rejected + s.stale,
                    ext.cmd.counters().published,
                    ext.cmd.counters().dropped,
                )
            }
        }
    }
}
