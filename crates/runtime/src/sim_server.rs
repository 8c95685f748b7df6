//! `perimo sim-server`: the built-in simulator as a separate robot-driver
//! process behind `{prefix}/robot/state` and `{prefix}/robot/command`.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use perimo_ipc::msg::{CommandMode, RobotCommandMsg, RobotStateMsg, monotonic_now_ns};
use perimo_ipc::transport::{Transport, TransportConfig};
use perimo_sim::{Command, ControlMode, ImpedanceCommand, RobotModel, World};
use serde::Serialize;

use crate::bridge::sim_config;
use crate::clock::{Pacer, node_name};
use crate::{Error, Role, SurfaceSpec};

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
    /// Set by SIGINT, SIGTERM, SIGHUP, SIGQUIT.
    pub stop: Arc<AtomicBool>,
}

impl SimServerOptions {
    /// Checks the options, the simulator's configuration (the rate among
    /// them) included; the error names the option.
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |key: &str, v: f64, range: &str| {
            Err(Error::Config(perimo_controller::ConfigError::new(
                key,
                format!("must be in {range}, got {v}"),
            )))
        };
        let d = self.damping_ratio;
        if !(d.is_finite() && d > 0.0 && d <= 10.0) {
            return bad("damping_ratio", d, "(0, 10]");
        }
        for (key, v) in [
            ("command_max_age_ms", self.command_max_age_ms),
            ("watchdog_ms", self.watchdog_ms),
        ] {
            if !(v.is_finite() && (1.0..=10_000.0).contains(&v)) {
                return bad(key, v, "[1, 10000] ms");
            }
        }
        crate::config::validate_prefix(&self.prefix)
            .map_err(|r| perimo_controller::ConfigError::new("prefix", r))?;
        sim_config(self.robot, self.surface, self.rate_hz, self.seed).validate()?;
        Ok(())
    }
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
pub fn run_sim_server(o: &SimServerOptions) -> Result<SimServerSummary, Error> {
    o.validate()?;
    let cfg = sim_config(o.robot, o.surface, o.rate_hz, o.seed);
    let position_mode = matches!(cfg.control, ControlMode::JointPosition { .. });
    let mut world = World::new(cfg)?;
    let transport = Transport::new(
        &node_name("sim-server"),
        TransportConfig::with_prefix(o.prefix.clone()),
    )?;
    // One driver per robot: the state service's one publisher slot, claimed
    // before any other port (a second sim-server on the prefix is refused
    // here, and the first one's daemon never sees its states).
    let mut state_pub = transport
        .publisher::<RobotStateMsg>()
        .map_err(Error::claim(&o.prefix, Role::Driver))?;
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
    let start = monotonic_now_ns();
    let mut pacer = Pacer::new((1e9 / o.rate_hz).round() as u64, start);
    let wall = Instant::now();
    let end = o
        .duration
        .map(|d| start.saturating_add(d.as_nanos() as u64));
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
                        orientation: m.target_orientation,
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
            tool_orientation: st.tool_orientation,
            wrench: st.wrench_base,
            ..RobotStateMsg::default()
        };
        seq += 1;
        if state_pub.publish(&msg).is_ok() {
            sum.states_published += 1;
        }
        sum.steps += 1;
        pacer.wait(monotonic_now_ns());
    }
    sum.deadline_misses = pacer.misses;
    let c = cmd_sub.counters();
    sum.commands_rejected = c.rejected + c.stale;
    sum.simulated_s = world.time();
    sum.wall_s = wall.elapsed().as_secs_f64();
    Ok(sum)
}
