//! The simulated robot: a rapier multibody arm with a compliant sponge tool.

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
use crate::robot::{ArmKinematics, DOF, JOINT_NAMES, read_urdf, validate_robot};
use crate::surface::{SLAB_HALF_EXTENT, SLAB_HALF_THICKNESS, Surface};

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
    /// Desired `tool_tip` orientation, unit quaternion (w, x, y, z).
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
        /// Targets for `joint_1` … `joint_7`.
        q: [f64; DOF],
    },
    /// A Cartesian impedance target.
    CartesianImpedance(ImpedanceCommand),
}

/// What the robot reports after each step.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct RobotState {
    /// Simulation time (s).
    pub time: f64,
    /// Joint angles (rad).
    pub q: [f64; DOF],
    /// Joint velocities (rad/s).
    pub qd: [f64; DOF],
    /// `tool_tip` position (m, base frame), rigid chain (sponge uncompressed).
    pub tool_position: [f64; 3],
    /// `tool_tip` orientation, unit quaternion (w, x, y, z).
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
    kin: ArmKinematics,
    physics: PhysicsWorld,
    multibody: MultibodyIndex,
    /// Multibody link ids of joint_1..joint_7.
    joint_links: [usize; DOF],
    /// Generalized-coordinate index of each arm joint.
    joint_dofs: [usize; DOF],
    sponge_link: usize,
    /// Rigid bodies of base_link, link_1 … link_7.
    link_bodies: [RigidBodyHandle; DOF + 1],
    sponge_collider: ColliderHandle,
    sponge_to_tip: Isometry3<f64>,
    surface_bodies: Vec<RigidBodyHandle>,
    moving_surface: Option<RigidBodyHandle>,
    external_force: Vector3<f64>,
    home: [f64; DOF],
    tool_inertia: (f64, f64),
    sensor_rng: StdRng,
    sensor_filtered: Vector6<f64>,
    sensor_primed: bool,
    jacobian: SMatrix<f64, 6, DOF>,
    state: RobotState,
    time: f64,
    physics_dt: f64,
    diverged: bool,
}

fn to_rapier(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

fn from_rapier(v: Vector) -> Vector3<f64> {
    Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

fn rapier_pose(p: &Isometry3<f64>) -> Pose {
    let q = p.rotation.quaternion();
    Pose::from_parts(
        to_rapier(&p.translation.vector),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

fn from_rapier_pose(p: &Pose) -> Isometry3<f64> {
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

fn quat_wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let q = q.quaternion();
    [q.w, q.i, q.j, q.k]
}

impl World {
    /// Builds the world: loads and checks the URDF, inserts the arm as one
    /// rapier multibody (fixed base, self-contacts off, gravity off = ideal
    /// gravity compensation), replaces the fixed `sponge_joint` by a
    /// prismatic spring–damper along the tool axis, places the arm at its
    /// start configuration and adds the surface.
    ///
    /// # Errors
    /// Any configuration or URDF problem as a [`SimError`].
    pub fn new(config: SimConfig) -> Result<Self, SimError> {
        config.validate()?;
        let path = config.urdf();
        let mut robot = read_urdf(&path)?;
        validate_robot(&robot, &path)?;
        let kin = ArmKinematics::from_robot(&robot, &path)?;
        let home = config.robot.home_configuration();
        let q0 = config.initial_q.unwrap_or(home);
        check_limits(&kin, &q0, "initial_q")?;

        // The compliant sponge: the URDF's fixed sponge_joint becomes a
        // prismatic joint along the tool axis (+z of ft_sensor).
        let travel = config.sponge.travel_m;
        if let Some(j) = robot.joints.iter_mut().find(|j| j.name == "sponge_joint") {
            j.joint_type = urdf_rs::JointType::Prismatic;
            j.axis = urdf_rs::Axis {
                xyz: urdf_rs::Vec3([0.0, 0.0, 1.0]),
            };
            j.limit = urdf_rs::JointLimit {
                lower: -travel,
                upper: travel,
                effort: 1.0e4,
                velocity: 10.0,
            };
        }
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            ..UrdfLoaderOptions::default()
        };
        let urdf_robot = UrdfRobot::from_robot(&robot, options, Path::new("."));
        let link_names: Vec<String> = urdf_robot
            .links
            .iter()
            .map(|l| robot.links[l.urdf_link_index].name.clone())
            .collect();
        let joint_names: Vec<String> = urdf_robot
            .joints
            .iter()
            .map(|j| robot.joints[j.urdf_joint_index].name.clone())
            .collect();

        let mut physics = PhysicsWorld {
            gravity: Vector::ZERO,
            ..PhysicsWorld::default()
        };
        let physics_dt = 1.0 / (config.rate_hz * f64::from(config.substeps));
        physics.integration_parameters.dt = physics_dt as f32;
        physics.integration_parameters.num_solver_iterations = config.solver_iterations as usize;
        // rapier keeps a touching pair's contact points while the pair's
        // relative pose drifts less than this (5 cm by default), solving on
        // the old contact geometry. On a curved surface 5 cm of sliding puts
        // the old point millimetres off the surface, as much as the sponge is
        // compressed. At 1 mm (a full update every few steps while wiping)
        // the step time did not measurably change, and the error on a 30 cm
        // sphere is a few micrometres.
        physics
            .integration_parameters
            .normalized_contact_recycle_distance = 1e-3;
        let handles = urdf_robot.insert_using_multibody_joints(
            &mut physics.bodies,
            &mut physics.colliders,
            &mut physics.multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let body_of = |name: &str| -> Result<RigidBodyHandle, SimError> {
            link_names
                .iter()
                .position(|n| n == name)
                .map(|i| handles.links[i].body)
                .ok_or_else(|| SimError::MalformedChain {
                    reason: format!("link `{name}` has no body after loading"),
                })
        };
        let mut link_bodies = [body_of("base_link")?; DOF + 1];
        for (i, b) in link_bodies.iter_mut().enumerate().skip(1) {
            *b = body_of(&format!("link_{i}"))?;
        }
        let sponge_body = body_of("sponge")?;
        let sponge_collider = handles.links
            [link_names.iter().position(|n| n == "sponge").unwrap_or(0)]
        .colliders
        .first()
        .map(|c| c.handle)
        .ok_or_else(|| SimError::MalformedChain {
            reason: "link `sponge` has no collision shape".into(),
        })?;
        if !joint_names.iter().any(|n| n == "sponge_joint") {
            return Err(SimError::MalformedChain {
                reason: "sponge_joint was not loaded".into(),
            });
        }
        let link_id = |b: RigidBodyHandle| {
            physics
                .multibody_joints
                .rigid_body_link(b)
                .copied()
                .ok_or_else(|| SimError::MalformedChain {
                    reason: "arm body is not part of the multibody".into(),
                })
        };
        let multibody = link_id(link_bodies[1])?.multibody;
        let mut joint_links = [0; DOF];
        for i in 0..DOF {
            let l = link_id(link_bodies[i + 1])?;
            if l.multibody != multibody {
                return Err(SimError::MalformedChain {
                    reason: "the arm is not one multibody".into(),
                });
            }
            joint_links[i] = l.id;
        }
        let sponge_link = link_id(sponge_body)?.id;

        // Friction on the sponge; the surface gets the same coefficient.
        if let Some(c) = physics.colliders.get_mut(sponge_collider) {
            c.set_friction(config.sponge.friction as f32);
            c.set_restitution(0.0);
            // A sponge's edges are soft: round the box's edges (same outer
            // size, 7 mm border radius), so that on a curved surface the
            // contact rolls along the edge instead of jumping between the
            // corners of a sharp box.
            if let Some(cub) = c.shape().as_cuboid() {
                let he = cub.half_extents;
                let r = 0.007f32.min(he.x).min(he.y).min(he.z) * 0.999;
                c.set_shape(rapier3d::geometry::SharedShape::round_cuboid(
                    he.x - r,
                    he.y - r,
                    he.z - r,
                    r,
                ));
            }
        }

        let mut world = Self {
            kin,
            physics,
            multibody,
            joint_links,
            joint_dofs: [0; DOF],
            sponge_link,
            link_bodies,
            sponge_collider,
            sponge_to_tip: Isometry3::identity(),
            surface_bodies: Vec::new(),
            moving_surface: None,
            external_force: Vector3::zeros(),
            home,
            tool_inertia: config.robot.nominal_tool_inertia(),
            sensor_rng: StdRng::seed_from_u64(config.seed),
            sensor_filtered: Vector6::zeros(),
            sensor_primed: false,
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
        let surface = world.config.surface.clone();
        world.insert_surface(&surface);
        world.measure();
        Ok(world)
    }

    /// Sets the sponge spring and damper and the control-mode joint drives.
    fn configure_multibody(&mut self) -> Result<(), SimError> {
        let sponge = self.config.sponge;
        let control = self.config.control;
        let mb = self
            .physics
            .multibody_joints
            .get_multibody_mut(self.multibody)
            .ok_or_else(|| SimError::MalformedChain {
                reason: "multibody vanished".into(),
            })?;
        // Resolve the fixed root first: it removes the root's free DoFs and
        // shifts every assembly id.
        mb.forward_kinematics(&self.physics.bodies, false);
        mb.damping_mut().fill(0.0);
        let sponge_dof = {
            let link = mb
                .link_mut(self.sponge_link)
                .ok_or_else(|| SimError::MalformedChain {
                    reason: "sponge link missing".into(),
                })?;
            // Implicit spring on the prismatic coordinate (axis 0 = LinX is the
            // URDF axis in rapier-urdf's joint frame): F = −k_env · s.
            link.joint
                .set_spring(0, sponge.stiffness_n_per_m as f32, 0.0);
            link.assembly_id()
        };
        mb.damping_mut()[sponge_dof] = sponge.damping_ns_per_m as f32;
        for i in 0..DOF {
            let link =
                mb.link_mut(self.joint_links[i])
                    .ok_or_else(|| SimError::MalformedChain {
                        reason: "arm link missing".into(),
                    })?;
            self.joint_dofs[i] = link.assembly_id();
            if let ControlMode::JointPosition {
                stiffness_nm_per_rad,
                damping_nms_per_rad,
            } = control
            {
                link.joint
                    .data
                    .set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
                link.joint.data.set_motor_position(
                    JointAxis::AngX,
                    0.0,
                    stiffness_nm_per_rad as f32,
                    damping_nms_per_rad as f32,
                );
            }
        }
        if let ControlMode::TorqueImpedance { joint_damping, .. } = control {
            for &d in &self.joint_dofs {
                mb.damping_mut()[d] = joint_damping as f32;
            }
        }
        Ok(())
    }

    /// Teleports the arm to joint angles `q` (rad) at rest, sponge relaxed;
    /// position-mode targets are set to `q` as well.
    ///
    /// # Errors
    /// [`SimError::NonFinite`] or [`SimError::JointLimit`]; the world is
    /// unchanged then.
    pub fn set_configuration(&mut self, q: &[f64; DOF]) -> Result<(), SimError> {
        finite("configuration", q)?;
        check_limits(&self.kin, q, "configuration")?;
        let mb = self
            .physics
            .multibody_joints
            .get_multibody_mut(self.multibody)
            .ok_or_else(|| SimError::MalformedChain {
                reason: "multibody vanished".into(),
            })?;
        let mut disp = vec![0.0f32; mb.ndofs()];
        for i in 0..DOF {
            let link = mb
                .link(self.joint_links[i])
                .expect("link ids checked at build");
            disp[self.joint_dofs[i]] = (q[i] - f64::from(link.joint().coords()[3])) as f32;
        }
        let sponge = mb.link(self.sponge_link).expect("link id checked at build");
        disp[sponge.assembly_id()] = -sponge.joint().coords()[0];
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        for (&qi, &link_id) in q.iter().zip(&self.joint_links) {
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
    pub fn home_configuration(&self) -> [f64; DOF] {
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
    /// [`SimError::NonFinite`] / [`SimError::OutOfRange`]; the old surface stays then.
    pub fn set_surface(&mut self, surface: Surface) -> Result<(), SimError> {
        surface.validate()?;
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
        self.insert_surface(&surface);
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

    /// Pose of the `tool_tip` as rapier's (f32) bodies place it: the
    /// `link_7` body pose times the fixed tool transform. Differs from
    /// [`RobotState::tool_position`] (f64 kinematics) by f32 rounding only.
    #[must_use]
    pub fn simulated_tool_tip_pose(&self) -> Isometry3<f64> {
        let link7 = from_rapier_pose(self.physics.bodies[self.link_bodies[DOF]].position());
        link7 * self.kin.link7_to_ft_sensor() * self.kin.ft_sensor_to_tool_tip()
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
            self.physics.step();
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

    fn validate_command(&self, command: &Command) -> Result<(), SimError> {
        match (command, self.config.control) {
            (Command::JointPosition { q }, ControlMode::JointPosition { .. }) => {
                finite("joint position command", q)?;
                check_limits(&self.kin, q, "joint position command")
            }
            (Command::CartesianImpedance(c), ControlMode::TorqueImpedance { .. }) => {
                finite("impedance position", &c.position)?;
                finite("impedance orientation", &c.orientation)?;
                finite("impedance stiffness", &c.stiffness)?;
                finite("impedance feed-forward wrench", &c.feedforward_wrench)?;
                crate::config::range("impedance damping_ratio", c.damping_ratio, 0.0, 10.0)?;
                for k in &c.stiffness[..3] {
                    crate::config::range("impedance stiffness (N/m)", *k, 0.0, 2.0e4)?;
                }
                for k in &c.stiffness[3..] {
                    crate::config::range("impedance stiffness (N m/rad)", *k, 0.0, 500.0)?;
                }
                for f in &c.feedforward_wrench {
                    crate::config::range("impedance feed-forward wrench", *f, -500.0, 500.0)?;
                }
                let n2: f64 = c.orientation.iter().map(|v| v * v).sum();
                crate::config::range("impedance orientation norm²", n2, 0.98, 1.02)
            }
            (Command::JointPosition { .. }, _) => Err(SimError::CommandMismatch {
                reason: "joint position command in torque/impedance mode",
            }),
            (Command::CartesianImpedance(_), _) => Err(SimError::CommandMismatch {
                reason: "impedance command in joint position mode",
            }),
        }
    }

    fn set_position_targets(&mut self, q: &[f64; DOF]) {
        if let Some(mb) = self
            .physics
            .multibody_joints
            .get_multibody_mut(self.multibody)
        {
            for (i, &qi) in q.iter().enumerate() {
                if let Some(link) = mb.link_mut(self.joint_links[i]) {
                    let m = link.joint.data.motors[3];
                    link.joint.data.set_motor_position(
                        JointAxis::AngX,
                        qi as f32,
                        m.stiffness,
                        m.damping,
                    );
                }
            }
        }
    }

    /// Reads q and q̇ from the multibody.
    fn read_joints(&self) -> ([f64; DOF], [f64; DOF], f64, f64) {
        let mut q = [0.0; DOF];
        let mut qd = [0.0; DOF];
        let mut s = 0.0;
        let mut sd = 0.0;
        if let Some(mb) = self.physics.multibody_joints.get_multibody(self.multibody) {
            let v = mb.generalized_velocity();
            for i in 0..DOF {
                if let Some(link) = mb.link(self.joint_links[i]) {
                    q[i] = f64::from(link.joint().coords()[3]);
                    qd[i] = f64::from(v[self.joint_dofs[i]]);
                }
            }
            if let Some(link) = mb.link(self.sponge_link) {
                s = f64::from(link.joint().coords()[0]);
                sd = f64::from(v[link.assembly_id()]);
            }
        }
        (q, qd, s, sd)
    }

    /// Sets the generalized forces for one physics step: the impedance law
    /// (torque mode) and the coach's push.
    ///
    /// Every joint torque enters rapier as an implicit joint spring on that
    /// joint, `τ = −k (q − rest)`, with `rest = q + τ_i / k` re-set each step,
    /// so the spring exerts exactly τ_i now while its stiffness k (the
    /// diagonal of Jᵀ K J, or 1 N m/rad) is integrated implicitly. No rigid
    /// body is touched, which keeps rapier's change tracking (and its heap
    /// allocations) out of the loop.
    fn apply_forces(&mut self, command: &Command) {
        const SPRING_MIN: f64 = 1.0;
        let (q, qd, s, _) = self.read_joints();
        let frames = self.kin.frames(&q);
        self.kin.jacobian(&q, &mut self.jacobian);
        let j = self.jacobian;
        let mut tau = SVector::<f64, DOF>::zeros();
        let mut k_spring = [SPRING_MIN; DOF];
        let mut damping_diag = [0.0; DOF];
        let mut torque_mode = false;
        if let (
            Command::CartesianImpedance(c),
            ControlMode::TorqueImpedance {
                nullspace_stiffness,
                joint_damping,
            },
        ) = (command, self.config.control)
        {
            torque_mode = true;
            let x = frames.tool_tip.translation.vector;
            let [w, i, jq, k] = c.orientation;
            let rd = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, i, jq, k));
            let e_rot = (rd * frames.tool_tip.rotation.inverse()).scaled_axis();
            let e_pos = Vector3::from(c.position) - x;
            let (m_lin, m_rot) = self.tool_inertia;
            let mut wrench = Vector6::from(c.feedforward_wrench);
            let mut damping = Vector6::zeros();
            for a in 0..3 {
                let kl = c.stiffness[a];
                let kr = c.stiffness[a + 3];
                wrench[a] += kl * e_pos[a];
                wrench[a + 3] += kr * e_rot[a];
                damping[a] = 2.0 * c.damping_ratio * (kl * m_lin).sqrt();
                damping[a + 3] = 2.0 * c.damping_ratio * (kr * m_rot).sqrt();
            }
            // τ = Jᵀ (K e + W_ff − D J q̇): the same joint torques as the
            // wrench applied at the tool_tip of the link_7 body. The diagonal
            // of the damping Jᵀ D J goes into rapier's implicit joint damping
            // and the diagonal of Jᵀ K J is the implicit spring stiffness: a
            // purely explicit law is unstable at 500 Hz in low-inertia
            // directions (rotation about the tool axis).
            let qd_v = SVector::<f64, DOF>::from(qd);
            tau += j.transpose() * wrench;
            let jd = SMatrix::<f64, 6, DOF>::from_fn(|r, col| damping[r] * j[(r, col)]);
            let b = j.transpose() * jd;
            tau -= b * qd_v;
            for col in 0..DOF {
                let mut kd = 0.0;
                for r in 0..6 {
                    kd += c.stiffness[r] * j[(r, col)] * j[(r, col)];
                }
                k_spring[col] = kd.max(SPRING_MIN);
                tau[col] += b[(col, col)] * qd[col];
                damping_diag[col] = joint_damping + b[(col, col)];
            }
            // Null-space posture torque (I − Jᵀ J⁺ᵀ) K_n (q_home − q), with
            // J⁺ᵀ = (J Jᵀ + λ² I)⁻¹ J: it exerts no wrench at the tool.
            if nullspace_stiffness > 0.0 {
                let tau0 = SVector::<f64, DOF>::from_fn(|r, _| {
                    nullspace_stiffness * (self.home[r] - q[r])
                });
                let jjt: Matrix6<f64> = j * j.transpose() + Matrix6::identity() * 1e-6;
                if let Some(chol) = jjt.cholesky() {
                    tau += tau0 - j.transpose() * chol.solve(&(j * tau0));
                }
            }
        }
        // The coach's push acts on the sponge at its (compressed) contact
        // face: joint torques J_pᵀ F, and F along the tool axis on the
        // sponge's own prismatic coordinate (a shift of its spring's rest).
        let tool_axis = frames.ft_sensor.rotation * Vector3::z();
        let mut sponge_rest = 0.0;
        if self.external_force != Vector3::zeros() {
            let f = self.external_force;
            let p_minus_tip = tool_axis * s;
            for col in 0..DOF {
                let lin = Vector3::new(j[(0, col)], j[(1, col)], j[(2, col)]);
                let ang = Vector3::new(j[(3, col)], j[(4, col)], j[(5, col)]);
                tau[col] += (lin + ang.cross(&p_minus_tip)).dot(&f);
            }
            sponge_rest = f.dot(&tool_axis) / self.config.sponge.stiffness_n_per_m;
        }
        let apply_springs = torque_mode || self.external_force != Vector3::zeros();
        if let Some(mb) = self
            .physics
            .multibody_joints
            .get_multibody_mut(self.multibody)
        {
            for i in 0..DOF {
                if torque_mode {
                    mb.damping_mut()[self.joint_dofs[i]] = damping_diag[i] as f32;
                }
                if let Some(link) = mb.link_mut(self.joint_links[i]) {
                    if apply_springs {
                        let rest = q[i] + tau[i] / k_spring[i];
                        link.joint.set_spring(3, k_spring[i] as f32, rest as f32);
                    } else {
                        link.joint.set_spring(3, 0.0, 0.0);
                    }
                }
            }
            if let Some(link) = mb.link_mut(self.sponge_link) {
                link.joint.set_spring(
                    0,
                    self.config.sponge.stiffness_n_per_m as f32,
                    sponge_rest as f32,
                );
            }
        }
    }

    /// Updates [`Self::state`] from the simulation: joints, tool pose, the
    /// contact wrench from rapier's contact impulses, and the sensor model.
    fn measure(&mut self) {
        let (q, qd, s, _) = self.read_joints();
        let frames = self.kin.frames(&q);
        self.kin.jacobian(&q, &mut self.jacobian);
        let twist = self.jacobian * SVector::<f64, DOF>::from(qd);
        let origin = frames.ft_sensor.translation.vector;

        // Contact wrench on the sponge: sum of the solver's per-step impulses
        // (normal + friction) divided by the physics dt, about the sensor origin.
        let dt = self.physics_dt;
        let mut force = Vector3::zeros();
        let mut torque = Vector3::zeros();
        let mut in_contact = false;
        for pair in self
            .physics
            .narrow_phase
            .contact_pairs_with(self.sponge_collider)
        {
            let sign = if pair.collider1 == self.sponge_collider {
                1.0
            } else {
                -1.0
            };
            let Some(co1) = self.physics.colliders.get(pair.collider1) else {
                continue;
            };
            let co1_pose = *co1.position();
            for m in pair.solver_manifolds() {
                // The solver pushes body 1 along −normal.
                let dir1 = -from_rapier(m.data.normal);
                // Only the points the solver used this step: a manifold point
                // it left out (beyond the prediction distance, or dropped by
                // the 4-point reduction) keeps the impulse of the last step
                // it was solved in, so summing every point would count stale
                // forces (a phantom contact after lift-off).
                for sc in &m.data.solver_contacts {
                    let Some(p) = m.points.get(sc.contact_indices()[0] as usize) else {
                        continue;
                    };
                    let imp = f64::from(p.data.impulse);
                    let ws = p.data.warmstart_tangent_impulse.norm();
                    let tangent = if ws > 0.0 {
                        from_rapier(p.data.warmstart_tangent_world)
                            * f64::from(p.data.tangent_impulse.norm() / ws)
                    } else {
                        Vector3::zeros()
                    };
                    let f = (dir1 * imp + tangent) * (sign / dt);
                    if imp > 0.0 {
                        in_contact = true;
                    }
                    let point = from_rapier(co1_pose * p.local_p1);
                    force += f;
                    torque += (point - origin).cross(&f);
                }
            }
        }
        if self.external_force != Vector3::zeros() {
            let tip = frames.tool_tip.translation.vector
                + frames.tool_tip.rotation * Vector3::new(0.0, 0.0, s);
            force += self.external_force;
            torque += (tip - origin).cross(&self.external_force);
        }
        let r = frames.ft_sensor.rotation;
        let true_base = Vector6::new(force.x, force.y, force.z, torque.x, torque.y, torque.z);
        let f_s = r.inverse() * force;
        let t_s = r.inverse() * torque;
        let mut sensed = Vector6::new(f_s.x, f_s.y, f_s.z, t_s.x, t_s.y, t_s.z);
        let p = self.config.sensor;
        for a in 0..6 {
            let std = if a < 3 { p.noise_std_n } else { p.noise_std_nm };
            let n: f64 = if std > 0.0 {
                StandardNormal.sample(&mut self.sensor_rng)
            } else {
                0.0
            };
            sensed[a] += p.bias[a] + std * n;
        }
        if p.lowpass_cutoff_hz > 0.0 && self.sensor_primed {
            let alpha =
                1.0 - (-std::f64::consts::TAU * p.lowpass_cutoff_hz * self.config.dt()).exp();
            self.sensor_filtered += (sensed - self.sensor_filtered) * alpha;
        } else {
            self.sensor_filtered = sensed;
        }
        self.sensor_primed = true;
        let fs = self.sensor_filtered;
        let fb = r * Vector3::new(fs[0], fs[1], fs[2]);
        let tb = r * Vector3::new(fs[3], fs[4], fs[5]);

        self.state = RobotState {
            time: self.time,
            q,
            qd,
            tool_position: frames.tool_tip.translation.vector.into(),
            tool_orientation: quat_wxyz(&frames.tool_tip.rotation),
            tool_velocity: twist.into(),
            wrench_base: [fb.x, fb.y, fb.z, tb.x, tb.y, tb.z],
            wrench_sensor: fs.into(),
            wrench_true_base: true_base.into(),
            sponge_compression_m: -s,
            in_contact,
        };
    }

    fn non_finite(&self) -> Option<&'static str> {
        let s = &self.state;
        let ok = |v: &[f64]| v.iter().all(|x| x.is_finite() && x.abs() < 1.0e6);
        if !ok(&s.q) {
            Some("joint angles")
        } else if !ok(&s.qd) {
            Some("joint velocities")
        } else if !ok(&s.wrench_true_base) {
            Some("contact wrench")
        } else if !ok(&[s.sponge_compression_m]) {
            Some("sponge compression")
        } else if !ok(&s.tool_position) {
            Some("tool position")
        } else {
            None
        }
    }

    fn insert_surface(&mut self, surface: &Surface) {
        let friction = self.config.sponge.friction as f32;
        let hx = SLAB_HALF_EXTENT as f32;
        let ht = SLAB_HALF_THICKNESS;
        let slab = |pose: Isometry3<f64>, hx: f32, hy: f32| {
            ColliderBuilder::cuboid(hx, hy, ht as f32)
                .position(rapier_pose(&pose))
                .friction(friction)
                .restitution(0.0)
                .build()
        };
        let mut colliders = Vec::new();
        let mut moving = false;
        let [cx, cy, _] = self.config.robot.nominal_wiping_center();
        match *surface {
            Surface::None => {}
            Surface::Flat { height } => {
                colliders.push(slab(Isometry3::translation(cx, cy, height - ht), hx, hx));
            }
            Surface::Tilted { height, center, .. } => {
                let rot = surface.tilted_rotation();
                let top = Vector3::new(center[0], center[1], height);
                let c = top - rot * Vector3::new(0.0, 0.0, ht);
                colliders.push(slab(Isometry3::from_parts(c.into(), rot), hx, hx));
            }
            Surface::Cylinder {
                radius,
                axis_yaw_rad,
                center,
                top_height,
            } => {
                // rapier cylinders are along their local y: turn y onto the axis direction.
                let rot = UnitQuaternion::from_axis_angle(
                    &Vector3::z_axis(),
                    axis_yaw_rad - std::f64::consts::FRAC_PI_2,
                );
                let c = Vector3::new(center[0], center[1], top_height - radius);
                colliders.push(
                    ColliderBuilder::cylinder(hx, radius as f32)
                        .position(rapier_pose(&Isometry3::from_parts(c.into(), rot)))
                        .friction(friction)
                        .build(),
                );
            }
            Surface::Sphere {
                radius,
                center,
                top_height,
            } => {
                let c = Isometry3::translation(center[0], center[1], top_height - radius);
                colliders.push(
                    ColliderBuilder::ball(radius as f32)
                        .position(rapier_pose(&c))
                        .friction(friction)
                        .build(),
                );
            }
            Surface::Step {
                height,
                step_height,
                edge_x,
            } => {
                let h = SLAB_HALF_EXTENT;
                colliders.push(slab(
                    Isometry3::translation(edge_x - h, cy, height - ht),
                    hx,
                    hx,
                ));
                colliders.push(slab(
                    Isometry3::translation(edge_x + h, cy, height + step_height - ht),
                    hx,
                    hx,
                ));
            }
            Surface::Moving { .. } => {
                moving = true;
                colliders.push(slab(Isometry3::translation(cx, cy, 0.0), hx, hx));
            }
        }
        if colliders.is_empty() {
            return;
        }
        let body = if moving {
            let z = surface.moving_height(self.time) - ht;
            RigidBodyBuilder::kinematic_position_based()
                .translation(Vector::new(0.0, 0.0, z as f32))
                .build()
        } else {
            RigidBodyBuilder::fixed().build()
        };
        let h = self.physics.bodies.insert(body);
        for c in colliders {
            self.physics
                .colliders
                .insert_with_parent(c, h, &mut self.physics.bodies);
        }
        self.surface_bodies.push(h);
        if moving {
            self.moving_surface = Some(h);
        }
    }
}

fn pose_of_joint(robot: &urdf_rs::Robot, name: &str) -> Isometry3<f64> {
    robot
        .joints
        .iter()
        .find(|j| j.name == name)
        .map(|j| crate::robot::pose_of(&j.origin))
        .unwrap_or_else(Isometry3::identity)
}

fn check_limits(kin: &ArmKinematics, q: &[f64; DOF], what: &'static str) -> Result<(), SimError> {
    for (i, (&qi, lim)) in q.iter().zip(kin.limits()).enumerate() {
        if qi < lim[0] - 1e-9 || qi > lim[1] + 1e-9 {
            return Err(SimError::JointLimit {
                what,
                joint: JOINT_NAMES[i],
                value: qi,
                min: lim[0],
                max: lim[1],
            });
        }
    }
    Ok(())
}
