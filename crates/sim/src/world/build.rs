//! Building the world: the URDF's arm as one rapier multibody with a
//! compliant sponge, the physics parameters, the joint drives, the surface.

use super::footprint::Footprint;
use super::*;
use crate::robot::urdf::{PreparedArm, SPONGE, fold_off_chain};
use nalgebra::Translation3;
use rapier3d::prelude::{
    ActiveHooks, Collider, Group, InteractionGroups, InteractionTestMode, SharedShape,
};

/// The arm's handles in the physics world.
pub(super) struct ArmHandles {
    pub(super) multibody: MultibodyIndex,
    pub(super) joint_links: [usize; MAX_DOF],
    pub(super) sponge_link: usize,
    pub(super) link_bodies: [RigidBodyHandle; MAX_DOF + 1],
    pub(super) sponge_collider: ColliderHandle,
}

/// A surface's colliders before they are inserted (`World::surface_colliders`).
pub(super) struct SurfaceColliders {
    colliders: Vec<Collider>,
    /// The height of the kinematic body they are on now, for the moving
    /// table; `None`: a fixed body at the origin.
    moving_z: Option<f64>,
    /// `(centre, (cos, sin) of the first axis)` of the square footprint that
    /// the arm's contacts with a sphere or a cylinder are clipped to.
    clip: Option<([f64; 2], [f64; 2])>,
}

/// The compliant sponge: the URDF's fixed `sponge_joint` becomes a
/// prismatic joint along the tool axis (+z of `ft_sensor`), `travel` m each way.
pub(super) fn make_sponge_compliant(robot: &mut urdf_rs::Robot, travel: f64) {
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
}

/// The physics world of `config` (no gravity: ideal gravity compensation),
/// and its step, s.
pub(super) fn physics_world(config: &SimConfig) -> (PhysicsWorld, f64) {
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
    (physics, physics_dt)
}

/// Inserts the arm of `robot` into `physics` as one multibody (fixed base,
/// self-contacts off) and finds its bodies, links and the sponge.
pub(super) fn load_arm(
    robot: &urdf_rs::Robot,
    arm: &PreparedArm,
    physics: &mut PhysicsWorld,
) -> Result<ArmHandles, SimError> {
    let options = UrdfLoaderOptions {
        make_roots_fixed: true,
        rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
        ..UrdfLoaderOptions::default()
    };
    // The physics needs a body per moving part only: the base, the link of
    // each movable joint and the sponge. The links fixed to them (a flange,
    // the wrist sensor, the tip frame) become part of them here, as a hand's
    // fingers already are: every multibody link costs the articulated solver
    // a Jacobian, a share of the mass matrix and a velocity and acceleration
    // pass per solver iteration, and the presets' 12 links become 9. The
    // tool's frames stay in the kinematics and in the arm's URDF.
    let mut robot = robot.clone();
    let mut bodies = arm.link_names.clone();
    bodies.push(SPONGE.into());
    fold_off_chain(&mut robot, &bodies);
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
    let n = arm.kin.dof();
    let mut link_bodies = [body_of(&arm.link_names[0])?; MAX_DOF + 1];
    for (b, name) in link_bodies.iter_mut().zip(&arm.link_names).skip(1) {
        *b = body_of(name)?;
    }
    let sponge_body = body_of("sponge")?;
    let sponge_collider = handles.links[link_names.iter().position(|n| n == "sponge").unwrap_or(0)]
        .colliders
        .first()
        .map(|c| c.handle)
        .ok_or_else(|| SimError::MalformedChain {
            reason: "link `sponge` has no collision shape".into(),
        })?;
    // The arm's links, all but the sponge, carry the footprint hook while
    // the surface is a sphere or a cylinder (`World::set_footprint_hooks`).
    //
    // The sponge never touches the arm: rapier's multibody self-contact
    // filter let a Panda's finger boxes, which reach past its link 8,
    // push on the sponge mounted there. The arm's colliders are in group
    // 1, the sponge in group 2, and neither filters the other.
    //
    // Nor does the arm touch itself: its links are one multibody, whose
    // self-contacts rapier filters out in the narrow phase at every step.
    // Leaving group 1 out of the arm's own filter keeps those pairs (15 on
    // the LWR-4, every pair of links whose boxes overlap) out of the broad
    // phase altogether, which never creates a pair the groups would drop.
    let arm_groups = InteractionGroups::new(
        Group::GROUP_1,
        Group::ALL.difference(Group::GROUP_1 | Group::GROUP_2),
        InteractionTestMode::And,
    );
    let sponge_groups = InteractionGroups::new(
        Group::GROUP_2,
        Group::ALL.difference(Group::GROUP_1),
        InteractionTestMode::And,
    );
    for c in handles.links.iter().flat_map(|l| &l.colliders) {
        if let Some(co) = physics.colliders.get_mut(c.handle) {
            if c.handle == sponge_collider {
                co.set_collision_groups(sponge_groups);
            } else {
                co.set_collision_groups(arm_groups);
            }
        }
    }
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
    let mut joint_links = [0; MAX_DOF];
    for i in 0..n {
        let l = link_id(link_bodies[i + 1])?;
        if l.multibody != multibody {
            return Err(SimError::MalformedChain {
                reason: "the arm is not one multibody".into(),
            });
        }
        joint_links[i] = l.id;
    }
    let sponge_link = link_id(sponge_body)?.id;

    Ok(ArmHandles {
        multibody,
        joint_links,
        sponge_link,
        link_bodies,
        sponge_collider,
    })
}

/// Friction on the sponge (the surface gets the same coefficient), no
/// restitution, and rounded edges.
pub(super) fn soften_sponge(
    physics: &mut PhysicsWorld,
    sponge_collider: ColliderHandle,
    friction: f64,
) {
    if let Some(c) = physics.colliders.get_mut(sponge_collider) {
        c.set_friction(friction as f32);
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
}

impl World {
    /// Sets the sponge spring and damper and the control-mode joint drives.
    pub(super) fn configure_multibody(&mut self) -> Result<(), SimError> {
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
        for i in 0..self.dof {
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
            for &d in &self.joint_dofs[..self.dof] {
                mb.damping_mut()[d] = joint_damping as f32;
            }
        }
        Ok(())
    }

    /// Inserts a surface's colliders (from
    /// [`World::checked_surface_colliders`]).
    pub(super) fn insert_surface(&mut self, surface: SurfaceColliders) {
        if !surface.colliders.is_empty() {
            self.insert_surface_body(surface);
        }
        self.set_footprint_hooks();
    }

    /// The colliders of `surface` ([`World::surface_colliders`]), refused
    /// if they cut through the arm ([`World::check_surface_clear`]).
    pub(super) fn checked_surface_colliders(
        &self,
        surface: &Surface,
    ) -> Result<SurfaceColliders, SimError> {
        let colliders = self.surface_colliders(surface);
        self.check_surface_clear(surface, &colliders)?;
        Ok(colliders)
    }

    /// Refuses a `surface` that cuts through a moving link of the arm (the
    /// sponge aside) at its current posture, before it is inserted: a flat
    /// table given 0.5 m above the LWR-4's wiping centre (its heights taken
    /// for a table's from the floor) went through the arm, which the
    /// physics pushed down 5 cm and out of it without a word. A sphere or a
    /// cylinder counts only inside its square, as the arm's contacts with it
    /// (footprint.rs). A surface that only presses the sponge is allowed.
    fn check_surface_clear(
        &self,
        surface: &Surface,
        colliders: &SurfaceColliders,
    ) -> Result<(), SimError> {
        let body = rapier_pose(&Isometry3::translation(
            0.0,
            0.0,
            colliders.moving_z.unwrap_or(0.0),
        ));
        let obstacles: Vec<_> = colliders
            .colliders
            .iter()
            .map(|c| (c.shared_shape().clone(), body * *c.position()))
            .collect();
        // A sphere or a cylinder only where the footprint's square prism
        // meets the link too.
        let within = colliders.clip.map(|(center, [c, s])| {
            let half = SLAB_HALF_EXTENT as f32;
            let pose = Isometry3::from_parts(
                Translation3::new(center[0], center[1], 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), s.atan2(c)),
            );
            (SharedShape::cuboid(half, half, 1.0e3), rapier_pose(&pose))
        });
        let (q, ..) = self.read_joints();
        let Some(link) = crate::robot::link_inside(&self.arm, &q, &obstacles, within.as_ref())
        else {
            return Ok(());
        };
        let [cx, cy, _] = self.center;
        let tool_z = self.kin.frames(&q).tool_tip.translation.z;
        let own_center = match *surface {
            Surface::Tilted { center, .. }
            | Surface::Cylinder { center, .. }
            | Surface::Sphere { center, .. } => Some(center),
            _ => None,
        };
        let reason = match own_center {
            Some([x, y]) if (x - cx).hypot(y - cy) > SLAB_HALF_EXTENT => format!(
                "its {:.1} m square is around its centre (x = {x:.3} m, y = {y:.3} m), and the \
                 arm wipes around (x = {cx:.3} m, y = {cy:.3} m), where the tool is at z = \
                 {tool_z:.3} m: give the surface that centre",
                2.0 * SLAB_HALF_EXTENT
            ),
            _ => match surface.height_at(cx, cy, self.time) {
                Some(z) if z < tool_z => format!(
                    "at the wiping centre (x = {cx:.3} m, y = {cy:.3} m) its top is at z = \
                     {z:.3} m, under the tool (z = {tool_z:.3} m), but it rises to the link \
                     beside the tool: a smaller tilt, step or curvature, or the tool mounted \
                     further out along its axis (`--tool-mount`, `tool_mount`), clears it"
                ),
                top => format!(
                    "at the wiping centre (x = {cx:.3} m, y = {cy:.3} m) {}the tool is at z = \
                     {tool_z:.3} m; heights are in the robot's base frame, and a surface to wipe \
                     is below the tool",
                    top.map_or(String::new(), |z| format!(
                        "its top is at z = {z:.3} m and "
                    ))
                ),
            },
        };
        Err(SimError::SurfaceThroughArm {
            surface: surface.describe(),
            link,
            reason,
        })
    }

    /// The colliders of `surface` (base frame; a moving surface's relative
    /// to its body), the moving body's height, and the square footprint to
    /// clip a sphere or a cylinder to.
    fn surface_colliders(&self, surface: &Surface) -> SurfaceColliders {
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
        let mut moving_z = None;
        // (centre, cos/sin of the first axis) of a square footprint to clip
        // an unbounded collider to.
        let mut clip: Option<([f64; 2], [f64; 2])> = None;
        let [cx, cy, _] = self.center;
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
                let (s, c) = axis_yaw_rad.sin_cos();
                clip = Some(([center[0], center[1]], [c, s]));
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
                clip = Some(([center[0], center[1]], [1.0, 0.0]));
            }
            Surface::Step {
                height,
                step_height,
                edge_x,
            } => {
                // The table is the square around the wiping centre, cut at
                // the edge: each side a slab of its own (none if the edge
                // lies beyond the square). Slabs of a full square each, on
                // either side of the edge, reached 0.7 m back from it:
                // under the LWR-4's base, through its link_1.
                let h = SLAB_HALF_EXTENT;
                let (x0, x1) = (cx - h, cx + h);
                let e = edge_x.clamp(x0, x1);
                for (a, b, top) in [(x0, e, height), (e, x1, height + step_height)] {
                    if b - a > 1e-6 {
                        colliders.push(slab(
                            Isometry3::translation(0.5 * (a + b), cy, top - ht),
                            (0.5 * (b - a)) as f32,
                            hx,
                        ));
                    }
                }
            }
            Surface::Moving { .. } => {
                moving_z = Some(surface.moving_height(self.time) - ht);
                colliders.push(slab(Isometry3::translation(cx, cy, 0.0), hx, hx));
            }
        }
        SurfaceColliders {
            colliders,
            moving_z,
            clip,
        }
    }

    /// The arm's link colliders (group 1: all but the sponge) carry the
    /// footprint hook exactly while a surface collider has a footprint, so
    /// that their contacts with a sphere or a cylinder count only inside the
    /// surface's square (footprint.rs). Without one (the slabs: flat, tilted,
    /// step, moving) the hook would change nothing, and rapier recycles the
    /// contacts only of pairs without hooks: the LWR-4's links near a tilted
    /// table then cost 4 % less of a step. The sponge's pair never has one,
    /// so its contact on a curved surface is as before.
    fn set_footprint_hooks(&mut self) {
        let hooks = if self.footprints.is_empty() {
            ActiveHooks::empty()
        } else {
            Footprint::HOOKS
        };
        for (_, co) in self.physics.colliders.iter_mut() {
            if co.collision_groups().memberships == Group::GROUP_1 && co.active_hooks() != hooks {
                co.set_active_hooks(hooks);
            }
        }
    }

    /// The surface's body (fixed, or kinematic for the moving table) with
    /// its colliders, each clipped to the square footprint if it has one.
    fn insert_surface_body(&mut self, surface: SurfaceColliders) {
        let SurfaceColliders {
            colliders,
            moving_z,
            clip,
        } = surface;
        let hx = SLAB_HALF_EXTENT as f32;
        let body = match moving_z {
            Some(z) => RigidBodyBuilder::kinematic_position_based()
                .translation(Vector::new(0.0, 0.0, z as f32))
                .build(),
            None => RigidBodyBuilder::fixed().build(),
        };
        let h = self.physics.bodies.insert(body);
        for c in colliders {
            let handle = self
                .physics
                .colliders
                .insert_with_parent(c, h, &mut self.physics.bodies);
            if let Some((center, axis)) = clip {
                self.footprints.push(Footprint {
                    collider: handle,
                    center: [center[0] as f32, center[1] as f32],
                    axis: [axis[0] as f32, axis[1] as f32],
                    half: [hx, hx],
                });
            }
        }
        self.surface_bodies.push(h);
        if moving_z.is_some() {
            self.moving_surface = Some(h);
        }
    }
}

pub(super) fn pose_of_joint(robot: &urdf_rs::Robot, name: &str) -> Isometry3<f64> {
    robot
        .joints
        .iter()
        .find(|j| j.name == name)
        .map(|j| crate::robot::urdf::pose_of(&j.origin))
        .unwrap_or_else(Isometry3::identity)
}

pub(super) fn check_limits(
    kin: &ArmKinematics,
    names: &[String],
    q: &[f64; MAX_DOF],
    what: &'static str,
) -> Result<(), SimError> {
    for (i, (&qi, lim)) in q.iter().zip(kin.limits()).enumerate().take(kin.dof()) {
        if qi < lim[0] - 1e-9 || qi > lim[1] + 1e-9 {
            return Err(SimError::JointLimit {
                what,
                joint: names.get(i).cloned().unwrap_or_default(),
                value: qi,
                min: lim[0],
                max: lim[1],
            });
        }
    }
    Ok(())
}

/// Apparent mass (kg) and rotational inertia (kg m²) at the tool of an arm
/// from its URDF, for the damping D = 2ζ√(K m) of the impedance law: a
/// fifth of the moving mass (arm links and tool), within [1, 10] kg, and
/// that mass at 0.07 m. The presets' hand-set values are near this: the
/// LWR-4 (14.4 kg moving) would get 2.9 kg and 0.014 kg m² (its preset:
/// 3.0 and 0.02).
pub(super) fn apparent_tool_inertia(robot: &urdf_rs::Robot) -> (f64, f64) {
    let moving: f64 = robot
        .links
        .iter()
        .filter(|l| robot.joints.iter().any(|j| j.child.link == l.name))
        .map(|l| l.inertial.mass.value)
        .sum();
    let m = (0.2 * moving).clamp(1.0, 10.0);
    (m, m * 0.07 * 0.07)
}
