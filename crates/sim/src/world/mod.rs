//! The simulated robot: a rapier multibody arm with a compliant sponge tool.
//!
//! [`World`] and its commands and state are here; how it is built is in
//! `build`, the physics of a step (the drives, the impedance law, the
//! sensor) in `physics`.

use std::path::Path;

use nalgebra::{Isometry3, Matrix6, SMatrix, SVector, UnitQuaternion, Vector3, Vector6};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d::prelude::{
    ColliderBuilder, ColliderHandle, JointAxis, MotorModel, MultibodyIndex, PhysicsWorld,
    RigidBodyBuilder, RigidBodyHandle,
};
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot, urdf_rs};

use crate::config::{ControlMode, SimConfig, finite};
use crate::error::SimError;
use crate::robot::{Arm, ArmKinematics, MAX_DOF, Placement, Robot, ToolFrames};
use crate::surface::{SLAB_HALF_EXTENT, SLAB_HALF_THICKNESS, Surface};

mod build;
mod footprint;
mod physics;

use build::{
    apparent_tool_inertia, check_limits, load_arm, make_sponge_compliant, physics_world,
    pose_of_joint, soften_sponge,
};

/// A Cartesian impedance target at the `tool_tip` (base frame).
///
/// The law, evaluated every physics step, is
/// `F = K_p (x_d − x) − D_p ẋ + F_ff`, `τ = K_o θ(R_d Rᵀ) − D_o ω + τ_ff`,
/// with `D = 2ζ√(K m)` per direction (m = the robot's
/// [`crate::RobotModel::nominal_tool_inertia`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImpedanceCommand {
    /// Desired `tool_tip` position (m).
    pub position: [f64; 3],
    /// Desired `tool_tip` orientation, unit quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
    /// Stiffness per base-frame direction: x, y, z (N/m), then rx, ry, rz (N m/rad).
    /// Zero makes a direction fully compliant (coaching, §5.3).
    pub stiffness: [f64; 6],
    /// Damping ratio ζ.
    pub damping_ratio: f64,
    /// Feed-forward wrench the robot exerts at the `tool_tip` (N, N m, base
    /// frame): `[0, 0, −6, 0, 0, 0]` presses 6 N down.
    pub feedforward_wrench: [f64; 6],
}

impl ImpedanceCommand {
    /// Stiffness 1000 N/m and 50 N m/rad in every direction, ζ = 0.7, no feed-forward.
    #[must_use]
    pub fn hold(position: [f64; 3], orientation: [f64; 4]) -> Self {
        Self {
            position,
            orientation,
            stiffness: [1000.0, 1000.0, 1000.0, 50.0, 50.0, 50.0],
            damping_ratio: 0.7,
            feedforward_wrench: [0.0; 6],
        }
    }
}

/// One control cycle's command. Must match the world's [`ControlMode`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Command {
    /// Joint position targets (rad), within the URDF limits.
    JointPosition {
        /// Targets for the arm's joints, base to flange (entries beyond its
        /// joints are ignored).
        q: [f64; MAX_DOF],
    },
    /// A Cartesian impedance target.
    CartesianImpedance(ImpedanceCommand),
}

/// What the robot reports after each step.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct RobotState {
    /// Simulation time (s).
    pub time: f64,
    /// Joint angles (rad), base to flange; 0 beyond the arm's joints.
    pub q: [f64; MAX_DOF],
    /// Joint velocities (rad/s); 0 beyond the arm's joints.
    pub qd: [f64; MAX_DOF],
    /// `tool_tip` position (m, base frame), rigid chain (sponge uncompressed).
    pub tool_position: [f64; 3],
    /// `tool_tip` orientation, unit quaternion `[x, y, z, w]`.
    pub tool_orientation: [f64; 4],
    /// `tool_tip` twist: linear (m/s) then angular (rad/s), base frame.
    pub tool_velocity: [f64; 6],
    /// Measured wrench the environment (surface and coach) exerts on the
    /// tool, force (N) then torque (N m) about the `ft_sensor` origin, base
    /// axes. Pressing down on a table reads +z force.
    pub wrench_base: [f64; 6],
    /// The same measurement in `ft_sensor` axes.
    pub wrench_sensor: [f64; 6],
    /// The ideal (noise-, bias- and filter-free) value of `wrench_base`.
    pub wrench_true_base: [f64; 6],
    /// Compression of the sponge (m, ≥ 0 when pressed).
    pub sponge_compression_m: f64,
    /// Whether the sponge touches the surface.
    pub in_contact: bool,
}

/// The simulated robot and its environment.
///
/// One [`World::step`] per control cycle advances `1 / rate_hz` seconds.
///
/// # Example
/// ```
/// use perimo_sim::{Command, ImpedanceCommand, SimConfig, World};
/// let mut world = World::new(SimConfig::default()).unwrap(); // LWR-4, 500 Hz, table
/// let s = *world.state();
/// let mut cmd = ImpedanceCommand::hold(s.tool_position, s.tool_orientation);
/// cmd.stiffness[2] = 0.0; // compliant along z …
/// cmd.feedforward_wrench[2] = -6.0; // … and pressing 6 N down
/// for _ in 0..1500 {
///     world.step(&Command::CartesianImpedance(cmd)).unwrap();
/// }
/// let s = world.state();
/// assert!(s.in_contact);
/// assert!((s.wrench_base[2] - 6.0).abs() < 0.12); // 2 %
/// ```
pub struct World {
    config: SimConfig,
    arm: Arm,
    kin: ArmKinematics,
    /// Number of arm joints.
    dof: usize,
    /// Centre of the wiping area, where the surface lies (m).
    center: [f64; 3],
    physics: PhysicsWorld,
    multibody: MultibodyIndex,
    /// Multibody link ids of the arm joints.
    joint_links: [usize; MAX_DOF],
    /// Generalized-coordinate index of each arm joint.
    joint_dofs: [usize; MAX_DOF],
    sponge_link: usize,
    /// Rigid bodies of the base and of each arm joint's child link.
    link_bodies: [RigidBodyHandle; MAX_DOF + 1],
    sponge_collider: ColliderHandle,
    sponge_to_tip: Isometry3<f64>,
    surface_bodies: Vec<RigidBodyHandle>,
    /// The square pieces of the unbounded surface colliders (sphere, cylinder).
    footprints: Vec<footprint::Footprint>,
    moving_surface: Option<RigidBodyHandle>,
    external_force: Vector3<f64>,
    home: [f64; MAX_DOF],
    tool_inertia: (f64, f64),
    sensor_rng: StdRng,
    sensor_filtered: Vector6<f64>,
    sensor_primed: bool,
    /// The joint angles (bits) and tool frames of [`Self::kinematics_at`]'s
    /// last computation, whose Jacobian is `jacobian`.
    kinematics: Option<([u64; MAX_DOF], ToolFrames)>,
    jacobian: SMatrix<f64, 6, MAX_DOF>,
    state: RobotState,
    time: f64,
    physics_dt: f64,
    diverged: bool,
}

pub(super) fn to_rapier(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

pub(super) fn from_rapier(v: Vector) -> Vector3<f64> {
    Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

pub(crate) fn rapier_pose(p: &Isometry3<f64>) -> Pose {
    let q = p.rotation.quaternion();
    Pose::from_parts(
        to_rapier(&p.translation.vector),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

pub(super) fn from_rapier_pose(p: &Pose) -> Isometry3<f64> {
    let r = p.rotation;
    Isometry3::from_parts(
        from_rapier(p.translation).into(),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            f64::from(r.w),
            f64::from(r.x),
            f64::from(r.y),
            f64::from(r.z),
        )),
    )
}

/// `[x, y, z, w]`, the order of ROS, Foxglove, scipy and perimo's messages.
pub(super) fn quat_xyzw(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let q = q.quaternion();
    [q.i, q.j, q.k, q.w]
}

impl World {
    /// Builds the world: loads and checks the URDF, inserts the arm as one
    /// rapier multibody (fixed base, self-contacts off, gravity off = ideal
    /// gravity compensation), replaces the fixed `sponge_joint` by a
    /// prismatic spring–damper along the tool axis, places the arm at its
    /// start configuration and adds the surface.
    ///
    /// # Errors
    /// Any configuration or URDF problem as a [`SimError`], and
    /// [`SimError::SurfaceThroughArm`] for a surface that cuts through a link
    /// of the arm at its start posture.
    pub fn new(config: SimConfig) -> Result<Self, SimError> {
        config.validate()?;
        let arm = Arm::load(&config.robot)?;
        let kin = arm.kinematics().clone();
        let (center, home) = match &config.robot {
            Robot::Preset(m) => (
                config.wiping_center.unwrap_or(m.nominal_wiping_center()),
                m.home_configuration(),
            ),
            Robot::Urdf(_) => match (config.wiping_center, config.initial_q) {
                (Some(c), Some(q)) => (c, q),
                (Some(c), None) => (c, Placement::at(&arm, c)?.home_q),
                (None, q) => {
                    let p = Placement::find(&arm)?;
                    (p.wiping_center, q.unwrap_or(p.home_q))
                }
            },
        };
        let q0 = config.initial_q.unwrap_or(home);
        check_limits(&kin, arm.joint_names(), &q0, "initial_q")?;
        let mut robot = arm.prepared().robot.clone();
        make_sponge_compliant(&mut robot, config.sponge.travel_m);
        let (mut physics, physics_dt) = physics_world(&config);
        let arm_handles = load_arm(&robot, arm.prepared(), &mut physics)?;
        soften_sponge(
            &mut physics,
            arm_handles.sponge_collider,
            config.sponge.friction,
        );
        let tool_inertia = match &config.robot {
            Robot::Preset(m) => m.nominal_tool_inertia(),
            Robot::Urdf(_) => apparent_tool_inertia(&robot),
        };
        let mut world = Self {
            dof: kin.dof(),
            kin,
            center,
            arm,
            physics,
            multibody: arm_handles.multibody,
            joint_links: arm_handles.joint_links,
            joint_dofs: [0; MAX_DOF],
            sponge_link: arm_handles.sponge_link,
            link_bodies: arm_handles.link_bodies,
            sponge_collider: arm_handles.sponge_collider,
            sponge_to_tip: Isometry3::identity(),
            surface_bodies: Vec::new(),
            footprints: Vec::new(),
            moving_surface: None,
            external_force: Vector3::zeros(),
            home,
            tool_inertia,
            sensor_rng: StdRng::seed_from_u64(config.seed),
            sensor_filtered: Vector6::zeros(),
            sensor_primed: false,
            kinematics: None,
            jacobian: SMatrix::zeros(),
            state: RobotState::default(),
            time: 0.0,
            physics_dt,
            diverged: false,
            config,
        };
        world.sponge_to_tip = pose_of_joint(&robot, "tool_tip_joint");
        world.configure_multibody()?;
        world.set_configuration(&q0)?;
        let surface = world.checked_surface_colliders(&world.config.surface)?;
        world.insert_surface(surface);
        world.measure();
        Ok(world)
    }

    /// Teleports the arm to joint angles `q` (rad) at rest, sponge relaxed;
    /// position-mode targets are set to `q` as well.
    ///
    /// # Errors
    /// [`SimError::NonFinite`] or [`SimError::JointLimit`]; the world is
    /// unchanged then.
    pub fn set_configuration(&mut self, q: &[f64; MAX_DOF]) -> Result<(), SimError> {
        finite("configuration", q)?;
        check_limits(&self.kin, self.arm.joint_names(), q, "configuration")?;
        let mb = self
            .physics
            .multibody_joints
            .get_multibody_mut(self.multibody)
            .ok_or_else(|| SimError::MalformedChain {
                reason: "multibody vanished".into(),
            })?;
        let mut disp = vec![0.0f32; mb.ndofs()];
        for i in 0..self.dof {
            let link = mb
                .link(self.joint_links[i])
                .expect("link ids checked at build");
            disp[self.joint_dofs[i]] = (q[i] - f64::from(link.joint().coords()[3])) as f32;
        }
        let sponge = mb.link(self.sponge_link).expect("link id checked at build");
        disp[sponge.assembly_id()] = -sponge.joint().coords()[0];
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        for (&qi, &link_id) in q.iter().zip(&self.joint_links).take(self.dof) {
            if let Some(link) = mb.link_mut(link_id)
                && link
                    .joint
                    .data
                    .motor_axes
                    .contains(rapier3d::prelude::JointAxesMask::ANG_X)
            {
                let m = link.joint.data.motors[3];
                link.joint.data.set_motor_position(
                    JointAxis::AngX,
                    qi as f32,
                    m.stiffness,
                    m.damping,
                );
            }
        }
        mb.forward_kinematics(&self.physics.bodies, false);
        mb.update_rigid_bodies(&mut self.physics.bodies, true);
        self.sensor_primed = false;
        self.measure();
        Ok(())
    }

    /// The configuration this world was built from (with the current surface).
    #[must_use]
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The robot's rigid kinematic model (f64).
    #[must_use]
    pub fn kinematics(&self) -> &ArmKinematics {
        &self.kin
    }

    /// The arm as the simulator loaded it: its mounted description, joint
    /// names and kinematics.
    #[must_use]
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// Number of arm joints (6 or 7).
    #[must_use]
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Centre of the wiping area, where the surface lies (m, base frame).
    #[must_use]
    pub fn wiping_center(&self) -> [f64; 3] {
        self.center
    }

    /// The state after the last step.
    #[must_use]
    pub fn state(&self) -> &RobotState {
        &self.state
    }

    /// Simulation time (s).
    #[must_use]
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Control period (s).
    #[must_use]
    pub fn dt(&self) -> f64 {
        self.config.dt()
    }

    /// The home configuration of the robot (rad).
    #[must_use]
    pub fn home_configuration(&self) -> [f64; MAX_DOF] {
        self.home
    }

    /// Rebuilds the world at t = 0 from its configuration (keeping the
    /// current surface).
    ///
    /// # Errors
    /// As [`World::new`].
    pub fn reset(&mut self) -> Result<(), SimError> {
        *self = World::new(self.config.clone())?;
        Ok(())
    }

    /// Replaces the surface (e.g. [`Surface::None`] to drop the table mid-run).
    ///
    /// # Errors
    /// [`SimError::NonFinite`] / [`SimError::OutOfRange`], and
    /// [`SimError::SurfaceThroughArm`] for a surface that cuts through a
    /// link of the arm where it is now; the old surface stays then.
    pub fn set_surface(&mut self, surface: Surface) -> Result<(), SimError> {
        surface.validate()?;
        let colliders = self.checked_surface_colliders(&surface)?;
        for h in self.surface_bodies.drain(..) {
            self.physics.bodies.remove(
                h,
                &mut self.physics.islands,
                &mut self.physics.colliders,
                &mut self.physics.impulse_joints,
                &mut self.physics.multibody_joints,
                &mut self.physics.soft_bodies,
                true,
            );
        }
        self.moving_surface = None;
        self.footprints.clear();
        self.insert_surface(colliders);
        self.config.surface = surface;
        Ok(())
    }

    /// The push of a coach (N, base frame), applied to the sponge at the
    /// `tool_tip` point from the next step on until changed. It acts
    /// distal to the wrist sensor, so the sensor measures it (paper Fig. 9).
    ///
    /// # Errors
    /// [`SimError::NonFinite`]; the force is unchanged then.
    pub fn set_external_force(&mut self, force_base: [f64; 3]) -> Result<(), SimError> {
        finite("external force", &force_base)?;
        self.external_force = Vector3::from(force_base);
        Ok(())
    }

    /// Pose of the `tool_tip` as rapier's (f32) bodies place it: the last
    /// arm link's body pose times the fixed tool transform. Differs from
    /// [`RobotState::tool_position`] (f64 kinematics) by f32 rounding only.
    #[must_use]
    pub fn simulated_tool_tip_pose(&self) -> Isometry3<f64> {
        let last = from_rapier_pose(self.physics.bodies[self.link_bodies[self.dof]].position());
        last * self.kin.last_link_to_ft_sensor() * self.kin.ft_sensor_to_tool_tip()
    }

    /// Advances one control period under `command`.
    ///
    /// # Errors
    /// A bad command ([`SimError::NonFinite`], [`SimError::OutOfRange`],
    /// [`SimError::CommandMismatch`]) leaves the world unchanged.
    /// [`SimError::Diverged`] if the physics produced non-finite numbers;
    /// the last good state is kept and every further step fails.
    pub fn step(&mut self, command: &Command) -> Result<(), SimError> {
        if self.diverged {
            return Err(SimError::Diverged {
                time: self.time,
                quantity: "state (earlier divergence)",
            });
        }
        self.validate_command(command)?;
        if let Command::JointPosition { q } = command {
            self.set_position_targets(q);
        }
        for _ in 0..self.config.substeps {
            self.apply_forces(command);
            let t_next = self.time + self.physics_dt;
            if let Some(h) = self.moving_surface {
                let z = self.config.surface.moving_height(t_next) - SLAB_HALF_THICKNESS;
                if let Some(rb) = self.physics.bodies.get_mut(h) {
                    rb.set_next_kinematic_translation(Vector::new(0.0, 0.0, z as f32));
                }
            }
            self.physics
                .step_with_events(&footprint::FootprintHooks(&self.footprints), &());
            self.time = t_next;
        }
        let previous = self.state;
        self.measure();
        if let Some(quantity) = self.non_finite() {
            self.state = previous;
            self.diverged = true;
            return Err(SimError::Diverged {
                time: self.time,
                quantity,
            });
        }
        Ok(())
    }
}
