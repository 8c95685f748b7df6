//! Where an arm from its URDF wipes: the centre of the wiping area in front
//! of it and a posture with the tool pointing down above it, found from the
//! arm's reach by inverse kinematics.

use nalgebra::{Isometry3, SMatrix, Translation3, UnitQuaternion, Vector3};
use perimo_adapt::{Chain, ChainWorkspace, IkOptions};
use rapier3d::parry::query::intersection_test;
use rapier3d::prelude::SharedShape;
use rapier3d_urdf::urdf_rs;

use super::{Arm, MAX_DOF};
use crate::error::SimError;

/// Half side of the square the tool must reach around the wiping centre, m:
/// the demonstration's ±0.1 m stroke and a margin.
pub const PATTERN_HALF_EXTENT_M: f64 = 0.12;
/// Heights above and below the centre the tool must reach over that
/// square, m (a 15° tilt over 0.12 m is 0.032 m).
const PATTERN_HALF_HEIGHT_M: f64 = 0.04;
/// Height of the tool tip above the surface in the posture, m (as the presets).
const HOVER_M: f64 = 0.05;
/// Smallest distance to a joint limit in the posture, rad.
const HOME_LIMIT_MARGIN: f64 = 0.15;
/// Smallest distance to a joint limit anywhere over the pattern, rad.
const PATTERN_LIMIT_MARGIN: f64 = 0.03;
/// Smallest singular value of the posture's Jacobian (position rows, m per
/// rad): away from singular postures.
const MIN_SINGULAR_VALUE: f64 = 0.05;
/// Initial guesses tried per candidate centre.
const SEEDS: usize = 24;

/// Where and how an arm wipes.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Placement {
    /// Centre of the wiping area on the surface (m, base frame).
    pub wiping_center: [f64; 3],
    /// Joint angles with the tool pointing down, its tip 0.05 m above
    /// the centre (rad; entries beyond the arm's joints are 0).
    pub home_q: [f64; MAX_DOF],
}

/// The tool pointing straight down (its +z along the base's −z), its x
/// along the base's x turned by `yaw`.
fn tool_down(yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
}

/// A deterministic spread of numbers in [0, 1) (the golden-ratio sequence).
fn spread(i: usize, dim: usize) -> f64 {
    let g = [
        0.618_033_988_749_895,
        0.754_877_666_246_693,
        0.569_840_290_998_053,
    ];
    ((i as f64 + 1.0) * g[dim % 3] + dim as f64 * 0.137).fract()
}

struct Solver<'a> {
    chain: &'a Chain,
    ws: ChainWorkspace,
    limits: Vec<(f64, f64)>,
    options: IkOptions,
    jacobian: SMatrix<f64, 6, MAX_DOF>,
}

impl Solver<'_> {
    fn solve(&mut self, target: &Isometry3<f64>, start: &[f64], out: &mut [f64]) -> bool {
        match self
            .chain
            .inverse_kinematics(target, start, &self.options, &mut self.ws, out)
        {
            Ok(r) => r.position_error < 1e-4 && r.orientation_error < 1e-3,
            Err(_) => false,
        }
    }

    fn margin(&self, q: &[f64]) -> f64 {
        q.iter()
            .zip(&self.limits)
            .map(|(&v, &(lo, hi))| (v - lo).min(hi - v))
            .fold(f64::INFINITY, f64::min)
    }
}

impl Placement {
    /// Finds the placement of `arm` over a horizontal surface: candidate
    /// centres straight in front of the base (+x) at fractions of its reach,
    /// for each a posture by IK from spread-out initial guesses, kept when
    /// it is 0.15 rad inside the limits, away from singular
    /// postures, and the tool reaches the whole ±[`PATTERN_HALF_EXTENT_M`]
    /// square at ±0.04 m of height from it, pointing down.
    ///
    /// # Errors
    /// [`SimError::Unreachable`] with the reach when no candidate works.
    pub fn find(arm: &Arm) -> Result<Self, SimError> {
        let kin = arm.kinematics();
        let tool = (kin.last_to_ft * kin.ft_sensor_to_tool_tip())
            .translation
            .vector
            .norm();
        let link = |i: usize| kin.joints[i].origin.translation.vector.norm();
        let reach: f64 = (1..kin.dof).map(link).sum::<f64>() + tool;
        let mut candidates = Vec::new();
        for d in [0.45, 0.40, 0.50, 0.35, 0.55, 0.30, 0.60] {
            for z in [0.10, 0.0, 0.20, -0.10, 0.30] {
                candidates.push([d * reach, 0.0, z * reach]);
            }
        }
        // Then in front of the shoulder (the second joint at q = 0) and
        // lower: an arm mounted beside or above its base's origin, a
        // humanoid's from its torso, wipes below and in front of it.
        let shoulder = if kin.dof > 1 {
            (kin.joints[0].origin * kin.joints[1].origin)
                .translation
                .vector
        } else {
            Vector3::zeros()
        };
        let arm_reach: f64 = (2..kin.dof).map(link).sum::<f64>() + tool;
        for d in [0.45, 0.35, 0.55, 0.25, 0.65] {
            for z in [-0.30, -0.15, -0.45, 0.0, -0.60] {
                candidates.push([
                    shoulder.x + d * arm_reach,
                    shoulder.y,
                    shoulder.z + z * arm_reach,
                ]);
            }
        }
        let mut first_reason = None;
        for c in &candidates {
            match Self::at(arm, *c) {
                Ok(p) => return Ok(p),
                Err(SimError::Unreachable { reason, .. }) => {
                    first_reason.get_or_insert(reason);
                }
                Err(e) => return Err(e),
            }
        }
        Err(SimError::Unreachable {
            robot: arm.name().to_string(),
            reason: format!(
                "no centre in front of it (0.3–0.6 of its {reach:.2} m reach, or in front of and \
                 below its shoulder) lets the tool point down over a ±{PATTERN_HALF_EXTENT_M} m \
                 square (the first tried: {}){}",
                first_reason.unwrap_or_default(),
                tool_axis_hint(arm)
            ),
        })
    }

    /// The placement of `arm` with its wiping area centred at `center`.
    ///
    /// # Errors
    /// [`SimError::Unreachable`] naming the reason (no posture, a limit, a
    /// singular posture, a corner of the pattern out of reach).
    pub fn at(arm: &Arm, center: [f64; 3]) -> Result<Self, SimError> {
        crate::config::finite("wiping centre", &center)?;
        let unreachable = |reason: String| SimError::Unreachable {
            robot: arm.name().to_string(),
            reason: format!(
                "centre ({:.3}, {:.3}, {:.3}) m: {reason}",
                center[0], center[1], center[2]
            ),
        };
        let chain = arm.tool_chain().map_err(|e| unreachable(e.to_string()))?;
        let n = chain.dof();
        let kin = arm.kinematics();
        let limits: Vec<(f64, f64)> = kin.limits[..n].iter().map(|l| (l[0], l[1])).collect();
        let mut s = Solver {
            ws: chain.workspace(),
            chain: &chain,
            limits,
            options: IkOptions {
                max_iterations: 300,
                position_tolerance: 1e-6,
                orientation_tolerance: 1e-6,
                ..IkOptions::default()
            },
            jacobian: SMatrix::zeros(),
        };
        let c = Vector3::from(center);
        let mut q = vec![0.0; n];
        let mut seed = vec![0.0; n];
        let mut last =
            String::from("inverse kinematics found no posture with the tool pointing down");
        for yaw in [
            0.0,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::PI,
            -std::f64::consts::FRAC_PI_2,
        ] {
            let rot = tool_down(yaw);
            let hover = Isometry3::from_parts(Translation3::from(c + Vector3::z() * HOVER_M), rot);
            for k in 0..SEEDS {
                for (i, v) in seed.iter_mut().enumerate() {
                    let (lo, hi) = s.limits[i];
                    let (lo, hi) = (lo.max(-std::f64::consts::PI), hi.min(std::f64::consts::PI));
                    *v = if k == 0 {
                        0.0f64.clamp(lo, hi)
                    } else {
                        lo + (hi - lo) * spread(k, i)
                    };
                }
                if !s.solve(&hover, &seed, &mut q) {
                    continue;
                }
                // Continuous joints: the angle nearest zero.
                for (v, &(lo, hi)) in q.iter_mut().zip(&s.limits) {
                    if lo.is_infinite() && hi.is_infinite() {
                        *v = (*v + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                            - std::f64::consts::PI;
                    }
                }
                if s.margin(&q) < HOME_LIMIT_MARGIN {
                    last = format!(
                        "every posture found is within {HOME_LIMIT_MARGIN} rad of a joint limit"
                    );
                    continue;
                }
                let mut qa = [0.0; MAX_DOF];
                qa[..n].copy_from_slice(&q);
                kin.jacobian(&qa, &mut s.jacobian);
                let jp = s.jacobian.fixed_rows::<3>(0).into_owned();
                let sv = jp.svd(false, false).singular_values;
                let smallest = sv.iter().copied().fold(f64::INFINITY, f64::min);
                if smallest < MIN_SINGULAR_VALUE {
                    last =
                        format!("the postures found are near singular (σ_min {smallest:.3} m/rad)");
                    continue;
                }
                match pattern_fits(&mut s, &q, c, rot).and_then(|()| clear_of_table(arm, &q, c)) {
                    Ok(()) => {
                        return Ok(Self {
                            wiping_center: center,
                            home_q: qa,
                        });
                    }
                    Err(reason) => last = reason,
                }
            }
        }
        Err(unreachable(last))
    }
}

/// The tool reaches every corner of the pattern's box from `home`, pointing
/// down, inside the limits.
fn pattern_fits(
    s: &mut Solver,
    home: &[f64],
    c: Vector3<f64>,
    rot: UnitQuaternion<f64>,
) -> Result<(), String> {
    let e = PATTERN_HALF_EXTENT_M;
    let h = PATTERN_HALF_HEIGHT_M;
    let mut q = vec![0.0; home.len()];
    for (dx, dy, dz) in [
        (e, e, -h),
        (e, -e, -h),
        (-e, e, -h),
        (-e, -e, -h),
        (e, e, h),
        (e, -e, h),
        (-e, e, h),
        (-e, -e, h),
    ] {
        let target = Isometry3::from_parts(Translation3::from(c + Vector3::new(dx, dy, dz)), rot);
        if !s.solve(&target, home, &mut q) {
            return Err(format!(
                "the tool cannot reach the pattern's corner ({dx:+.2}, {dy:+.2}, {dz:+.2}) m pointing down"
            ));
        }
        if s.margin(&q) < PATTERN_LIMIT_MARGIN {
            return Err(format!(
                "the pattern's corner ({dx:+.2}, {dy:+.2}, {dz:+.2}) m is at a joint limit"
            ));
        }
    }
    Ok(())
}

/// Where the tool is mounted across the last joint's axis, which on most
/// arms is the flange's roll (REP 103's `tool0` has its z along it, and the
/// tool is mounted along the mount frame's z): the `--tool-mount` that
/// mounts it along that axis, for the error of [`Placement::find`]; empty
/// when the axes agree.
fn tool_axis_hint(arm: &Arm) -> String {
    let kin = arm.kinematics();
    let n = kin.dof;
    // The last joint's axis and origin in the sensor's mounting frame
    // (the mount frame is `last_to_ft` up to the sensor's own offset
    // along its z, which does not turn it).
    let to_mount = kin.last_to_ft.inverse();
    let axis = to_mount.rotation * kin.joints[n - 1].axis.into_inner();
    if axis.z.abs() > 0.9 {
        return String::new();
    }
    // Outwards: away from the joint before the last.
    let from_prev = to_mount * kin.joints[n - 1].origin.inverse() * nalgebra::Point3::origin();
    let outward = if from_prev.coords.dot(&axis) > 0.0 {
        -1.0
    } else {
        1.0
    };
    let a = axis * outward;
    let (k, name) = if a.x.abs() >= a.y.abs() {
        (0, "x")
    } else {
        (1, "y")
    };
    let s = a[k].signum();
    let turn = std::f64::consts::FRAC_PI_2 * s;
    // A pitch turns z onto ±x, a roll onto ∓y.
    let mount = if k == 0 {
        format!("0 0 0 0 {turn:.4} 0")
    } else {
        format!("0 0 0 {:.4} 0 0", -turn)
    };
    let sign = if s > 0.0 { "+" } else { "-" };
    format!(
        "; the tool is mounted along the flange's z, across its last joint's axis ({sign}{name} of \
         the flange frame): --tool-mount \"{mount}\" (tool_mount = [{}]) mounts it along that \
         axis",
        mount.replace(' ', ", ")
    )
}

/// No moving link of the arm (the sponge aside) is inside the table that
/// [`crate::World`] puts around `center` (its 0.7 m square, the top at the
/// centre's height), with the arm at `q`: an arm placed close to its base
/// (Unitree's Z1, at 0.36 m) had its first link inside the table's near
/// edge, and the simulation diverged in its first steps.
fn clear_of_table(arm: &Arm, q: &[f64], center: Vector3<f64>) -> Result<(), String> {
    let half = crate::surface::SLAB_HALF_EXTENT as f32;
    let slab_half = crate::surface::SLAB_HALF_THICKNESS;
    let table = SharedShape::cuboid(half, half, slab_half as f32);
    let table_pose = crate::world::rapier_pose(&Isometry3::translation(
        center.x,
        center.y,
        center.z - slab_half,
    ));
    match link_inside(arm, q, &[(table, table_pose)], None) {
        Some(name) => Err(format!(
            "link `{name}` is inside the table around the centre (its {:.1} m square)",
            2.0 * crate::surface::SLAB_HALF_EXTENT
        )),
        None => Ok(()),
    }
}

/// A shape at its pose in the base frame.
pub(crate) type Placed = (SharedShape, rapier3d::math::Pose);

/// The first moving link of the arm (the sponge aside) that intersects one
/// of the `obstacles` with the arm at `q` (and, with `within`, a collision
/// primitive of that link intersects it too), by the links' URDF collision
/// primitives (meshes are not given to the physics). The links fixed to the
/// base do not count: the physics does not collide them with a fixed
/// surface.
pub(crate) fn link_inside(
    arm: &Arm,
    q: &[f64],
    obstacles: &[Placed],
    within: Option<&Placed>,
) -> Option<String> {
    use super::urdf::{SPONGE, pose_of};
    let robot = &arm.prepared().robot;
    let joints = arm.joint_names();
    let base = arm.link_names()[0].as_str();
    // Each link's pose at q, and whether a chain joint moves it; each link
    // once (a URDF's joints could name a link as the child of two joints, or
    // close a loop off the chain).
    let mut poses: Vec<(&str, Isometry3<f64>, bool)> = vec![(base, Isometry3::identity(), false)];
    let mut k = 0;
    while k < poses.len() {
        let (parent, at, moved) = poses[k];
        for j in robot.joints.iter().filter(|j| j.parent.link == parent) {
            if poses.iter().any(|(name, ..)| *name == j.child.link) {
                continue;
            }
            let mut pose = at * pose_of(&j.origin);
            let mut moves = moved;
            if let Some(i) = joints.iter().position(|n| *n == j.name) {
                let [x, y, z] = j.axis.xyz.0;
                if let Some(axis) = nalgebra::Unit::try_new(Vector3::new(x, y, z), 1e-12) {
                    pose *= UnitQuaternion::from_axis_angle(&axis, q[i]);
                }
                moves = true;
            }
            poses.push((j.child.link.as_str(), pose, moves));
        }
        k += 1;
    }
    let cylinder_to_z =
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    for &(name, pose, moves) in &poses {
        if !moves || name == SPONGE {
            continue;
        }
        let Some(link) = robot.links.iter().find(|l| l.name == name) else {
            continue;
        };
        for c in &link.collision {
            let mut at = pose * pose_of(&c.origin);
            let shape = match &c.geometry {
                urdf_rs::Geometry::Box { size } => {
                    let [x, y, z] = size.0.map(|v| (v / 2.0) as f32);
                    SharedShape::cuboid(x, y, z)
                }
                urdf_rs::Geometry::Sphere { radius } => SharedShape::ball(*radius as f32),
                urdf_rs::Geometry::Cylinder { radius, length } => {
                    at *= cylinder_to_z;
                    SharedShape::cylinder((length / 2.0) as f32, *radius as f32)
                }
                urdf_rs::Geometry::Capsule { radius, length } => {
                    SharedShape::capsule_z((length / 2.0) as f32, *radius as f32)
                }
                // Not given to the physics.
                urdf_rs::Geometry::Mesh { .. } => continue,
            };
            let at = crate::world::rapier_pose(&at);
            let meets = |(other, pose): &Placed| {
                intersection_test(&at, shape.as_ref(), pose, other.as_ref())
                    .is_ok_and(|r| r.intersecting)
            };
            let hit = obstacles.iter().any(meets) && within.is_none_or(meets);
            if hit {
                return Some(name.to_owned());
            }
        }
    }
    None
}
