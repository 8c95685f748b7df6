//! # perimo-sim — the simulated robot for perimo
//!
//! A rapier3d world that plays the robot of Gams et al. 2016 for the
//! controller: the KUKA LWR-4, ARMAR-III and Sarcos CB-i arms loaded from the
//! URDF files in the workspace `robots/` directory, holding a compliant
//! sponge behind a wrist force/torque sensor, over flat, tilted, curved,
//! stepped or moving surfaces; plus a simulated demonstrator and coaches.
//!
//! ## Physical model
//! - **Arm**: one rapier multibody (reduced coordinates) from the URDF, fixed
//!   base, self-contacts off. Gravity is off for the whole world: *ideal
//!   gravity compensation* of arm and tool (the sensor reads contact and
//!   coach forces only, as a tool-weight-compensated sensor).
//! - **Sponge**: the URDF's fixed `sponge_joint` is replaced by a prismatic
//!   joint along the tool axis (+z of `ft_sensor`) with rapier's implicit
//!   joint spring k_env and joint damping d_env, travel ±`travel_m`. The
//!   sponge box collides with the surface with Coulomb friction; the
//!   surface is rigid, so the measured compression is `F / k_env`.
//! - **Sensor**: the wrench on the tool is the sum of the contact impulses
//!   the solver applied to the sponge collider (normal and friction) divided
//!   by dt, plus the coach's push; torques about the `ft_sensor` origin.
//!   Then bias, white noise and a first-order low-pass in sensor axes.
//! - **Control**: joint position mode uses rapier joint motors (force based,
//!   implicit PD of 5000 N m/rad by default). Torque mode evaluates the
//!   Cartesian impedance law `τ = Jᵀ(K(x_d − x) + W_ff − D ẋ)` plus joint
//!   damping and a projected null-space posture stiffness each physics step;
//!   the diagonal of `Jᵀ K J` and `Jᵀ D J` is integrated implicitly (rapier
//!   joint springs and joint damping) so low-inertia directions stay stable
//!   at 500 Hz. The coach's push acts on the sponge at its contact face.
//! - **Precision**: physics runs in f32 (rapier3d, there is no rapier3d-f64
//!   URDF loader); rapier's tool frame agrees with the f64 model to
//!   ~5e-7 m. The reported tool pose comes from the f64 [`ArmKinematics`] of
//!   the measured joint angles, as a real robot reports its pose.
//! - **Allocation**: after warm-up, [`World::step`] allocates nothing (dev
//!   or release, any surface, with a coach's push). perimo-sim's own per-step
//!   code never did; rapier3d 0.36.1 allocated 11 times per step (release,
//!   2 solver iterations; 19 with 4; more in a dev build or on a
//!   [`Surface::Moving`]), so the workspace builds a patched copy of it,
//!   `third_party/rapier3d` (its `PERIMO_PATCHES.md` lists the changes, meant
//!   for upstream). See `tests/step_allocates_nothing.rs`.
//!
//! ## Arms and frames
//! The presets' URDFs name their frames `base_link`, `link_1` … `link_7`,
//! `flange`, `ft_sensor`, `sponge`, `tool_tip` ([`LINK_NAMES`]). Any other
//! serial arm of 6 or 7 joints loads from its URDF with its base and flange
//! links ([`ArmSpec`]): the simulator mounts the same `ft_sensor`, `sponge`
//! and `tool_tip` at the flange and finds where it wipes ([`Placement`]).
//! The tool axis is +z of `ft_sensor` and `tool_tip`. The world frame is
//! the base link, z up.
#![warn(missing_docs)]

mod config;
mod error;
mod human;
mod robot;
mod surface;
mod world;

pub use config::{ArmControl, ControlMode, SensorParams, SimConfig, SpongeParams};
pub use error::SimError;
pub use human::{
    Demonstrator, GestureCoach, GestureSegment, MarkerHand, PushCoach, PushPulse, Recording,
    WipingPattern,
};
pub use robot::{
    Arm, ArmKinematics, ArmSpec, JOINT_NAMES, LINK_NAMES, MAX_DOF, MIN_LINK_INERTIA,
    MIN_LINK_MASS_KG, PATTERN_HALF_EXTENT_M, Placement, Robot, RobotModel, TOOL_JOINT_NAMES,
    ToolFrames,
};
pub use surface::Surface;
pub use world::{Command, ImpedanceCommand, RobotState, World};
