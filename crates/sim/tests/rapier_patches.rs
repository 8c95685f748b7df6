//! Patches of the vendored rapier3d multibody
//! (`third_party/rapier3d/PERIMO_PATCHES.md`) against references that do not
//! share their code: `ReusableLU` (patch 1) against nalgebra's own LU, the
//! joint-space mass matrix (patch 7) against one built from finite
//! differences of the links' poses, and the skipped forward kinematics
//! (patch 9) against the same multibody made to rerun it every step. (The vendored crate's own unit tests need
//! rapier's dev-dependencies, which are not vendored.)

use rapier3d::dynamics::ReusableLU;
use rapier3d::na::{DMatrix, LU};
use rapier3d::prelude::*;

/// A deterministic generator of values in [-1, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }

    fn vector(&mut self, scale: f32) -> Vector {
        Vector::new(self.next(), self.next(), self.next()) * scale
    }
}

fn assert_same_bits(a: &[f32], b: &[f32], what: &str) {
    for (x, y) in a.iter().zip(b.iter()) {
        assert!(
            x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()),
            "{what}: {x:e} != {y:e}"
        );
    }
}

/// `ReusableLU` runs nalgebra's LU on storage it keeps: its solutions must be
/// nalgebra's to the bit, for
/// general, symmetric positive definite (mass-matrix-like), tied-pivot and
/// singular matrices of every size up to 20 (each size with each kind),
/// reused across sizes, with several right-hand sides, one (alone and as a
/// view into a longer vector: patch 12's own solve) and one with a row
/// stride of 2.
#[test]
fn reusable_lu_matches_nalgebra_to_the_bit() {
    let mut rng = Lcg(7);
    let mut lu = ReusableLU::new();
    for trial in 0..400 {
        let n = 1 + (trial / 4) % 20;
        let mut m = DMatrix::<f32>::from_fn(n + 1, n + 1, |_, _| rng.next());
        match trial % 4 {
            1 => {
                let a = m.clone();
                m = &a * a.transpose() + DMatrix::identity(n + 1, n + 1) * 0.1;
            }
            2 => m.apply(|x| *x = (*x * 2.0).round() / 2.0),
            3 => m.column_mut(trial % n).fill(0.0),
            _ => {}
        }
        let what = format!("trial {trial}, n = {n}, kind {}", trial % 4);
        lu.decompose(&m, n);
        let reference = LU::new(m.view((0, 0), (n, n)).into_owned());

        let b = DMatrix::<f32>::from_fn(n, 3, |_, _| rng.next());
        let (mut x, mut y) = (b.clone(), b.clone());
        assert_eq!(lu.solve_mut(&mut x), reference.solve_mut(&mut y), "{what}");
        assert_same_bits(x.as_slice(), y.as_slice(), &what);

        // One column: on its own, and as a `rows_mut` view of a longer vector
        // (how rapier calls it).
        let mut expected = b.column(0).into_owned();
        let ok = reference.solve_mut(&mut expected);
        let mut alone = b.column(0).into_owned();
        assert_eq!(lu.solve_mut(&mut alone), ok, "{what}");
        assert_same_bits(alone.as_slice(), expected.as_slice(), &what);
        let mut longer = rapier3d::na::DVector::<f32>::from_fn(n + 3, |_, _| rng.next());
        longer.rows_mut(2, n).copy_from(&b.column(0));
        assert_eq!(lu.solve_mut(&mut longer.rows_mut(2, n)), ok, "{what}");
        assert_same_bits(&longer.as_slice()[2..2 + n], expected.as_slice(), &what);

        // A column with a row stride of 2 (nalgebra's own solve).
        let mut data: Vec<f32> = (0..2 * n).map(|_| rng.next()).collect();
        for (r, v) in b.column(1).iter().enumerate() {
            data[2 * r] = *v;
        }
        let mut expected = b.column(1).into_owned();
        let ok = reference.solve_mut(&mut expected);
        let mut view =
            rapier3d::na::DVectorViewMut::<f32, rapier3d::na::Dyn, rapier3d::na::Dyn>::from_slice_with_strides_generic(
                &mut data,
                rapier3d::na::Dyn(n),
                rapier3d::na::U1,
                rapier3d::na::Dyn(2),
                rapier3d::na::Dyn(2 * n),
            );
        assert_eq!(lu.solve_mut(&mut view), ok, "{what}");
        let every_other: Vec<f32> = data.iter().step_by(2).copied().collect();
        assert_same_bits(&every_other, expected.as_slice(), &what);

        // A row of a wider matrix, copied into a column.
        let mut wide = DMatrix::<f32>::from_fn(2, n, |_, _| rng.next());
        let mut expected = wide.row(1).transpose();
        let ok = reference.solve_mut(&mut expected);
        let mut strided = wide.row_mut(1).transpose();
        assert_eq!(lu.solve_mut(&mut strided), ok, "{what}");
        wide.row_mut(1).copy_from(&strided.transpose());
        assert_same_bits(
            wide.row(1).transpose().as_slice(),
            expected.as_slice(),
            &what,
        );
    }
}

/// A link of the test tree: its body, mass and inertia in its own frame.
struct Link {
    body: RigidBodyHandle,
    mass: f32,
    inertia: Matrix,
}

fn add_link(
    bodies: &mut RigidBodySet,
    joints: &mut MultibodyJointSet,
    rng: &mut Lcg,
    parent: RigidBodyHandle,
    joint: impl Into<GenericJoint>,
) -> (Link, MultibodyJointHandle) {
    let mass = 1.0 + rng.next().abs() * 2.0;
    let a = Matrix::from_cols(rng.vector(0.3), rng.vector(0.3), rng.vector(0.3));
    let inertia = a * a.transpose() + Matrix::IDENTITY * 0.01;
    let com = rng.vector(0.1);
    let body = bodies.insert(
        RigidBodyBuilder::dynamic()
            .can_sleep(false)
            .additional_mass_properties(MassProperties::with_inertia_matrix(com, mass, inertia)),
    );
    // The pipeline would do this on its first step.
    bodies[body].recompute_mass_properties_from_colliders(&ColliderSet::new());
    assert!((bodies[body].mass() - mass).abs() < 1e-6);
    let handle = joints
        .insert(parent, body, joint, true)
        .expect("the joint makes a multibody");
    (
        Link {
            body,
            mass,
            inertia,
        },
        handle,
    )
}

/// Each link's world centre of mass and orientation.
fn poses(bodies: &RigidBodySet, links: &[Link]) -> Vec<(Vector, Rotation)> {
    links
        .iter()
        .map(|l| (bodies[l.body].center_of_mass(), *bodies[l.body].rotation()))
        .collect()
}

/// The joint-space mass matrix of the patched multibody (its
/// `inv_augmented_mass`, inverted) equals `Σ mᵢ J_vᵢᵀ J_vᵢ + J_ωᵢᵀ Iᵢ J_ωᵢ`
/// with the Jacobians from central differences of the links' poses. The tree
/// has revolute joints about skewed axes, a fixed and a prismatic joint in
/// its chain, and a two-link branch appended after the chain, whose links
/// therefore have the chain's later dofs (not their ancestors) before their
/// own in the assembly order: the case the patch's "zero past the link's
/// last dof" relies on.
#[test]
fn multibody_mass_matrix_matches_finite_differences() {
    let mut rng = Lcg(3);
    let mut bodies = RigidBodySet::new();
    let mut joints = MultibodyJointSet::new();
    let base = bodies.insert(RigidBodyBuilder::fixed());
    let mut links = Vec::new();
    let revolute = |rng: &mut Lcg| {
        RevoluteJointBuilder::new(rng.vector(1.0).normalize())
            .local_anchor1(rng.vector(0.3))
            .local_anchor2(rng.vector(0.1))
            .build()
    };
    let mut parent = base;
    let mut handle = None;
    let mut second = base;
    for k in 0..5 {
        let joint: GenericJoint = match k {
            2 => FixedJointBuilder::new()
                .local_anchor1(rng.vector(0.2))
                .build()
                .into(),
            3 => PrismaticJointBuilder::new(rng.vector(1.0).normalize())
                .local_anchor1(rng.vector(0.2))
                .build()
                .into(),
            _ => revolute(&mut rng).into(),
        };
        let (link, h) = add_link(&mut bodies, &mut joints, &mut rng, parent, joint);
        parent = link.body;
        if k == 1 {
            second = link.body;
        }
        handle = Some(h);
        links.push(link);
    }
    let mut parent = second;
    for _ in 0..2 {
        let joint = revolute(&mut rng);
        let (link, _) = add_link(&mut bodies, &mut joints, &mut rng, parent, joint);
        parent = link.body;
        links.push(link);
    }
    let (mb, _) = joints
        .get_mut(handle.expect("links added"))
        .expect("multibody");
    // Resolves the fixed root, which removes its six free dofs.
    mb.forward_kinematics(&bodies, false);
    let n = mb.ndofs();
    assert_eq!(
        n, 6,
        "4 revolute and 1 prismatic joint in the chain, 2 in the branch, minus 1 fixed"
    );

    let mut q: Vec<f32> = (0..n).map(|_| rng.next()).collect();
    mb.apply_displacements(&q);
    mb.forward_kinematics(&bodies, false);
    mb.update_rigid_bodies(&mut bodies, true);
    let at_q = poses(&bodies, &links);

    // rapier's M: dof_inverse_inertia() reassembles it (dt = 0, no armature).
    let _ = mb.dof_inverse_inertia(&bodies);
    let mut m_inv = DMatrix::<f32>::identity(n, n);
    assert!(mb.inv_augmented_mass().solve_mut(&mut m_inv));
    let m_rapier = m_inv
        .map(f64::from)
        .try_inverse()
        .expect("the mass matrix is invertible");

    // Jacobians from central differences, in f64 from the f32 poses.
    let h = 4e-3f32;
    let mut jv = vec![vec![[0.0f64; 3]; n]; links.len()];
    let mut jw = vec![vec![[0.0f64; 3]; n]; links.len()];
    for k in 0..n {
        let mut step = |d: f32| {
            q.iter_mut().for_each(|x| *x = 0.0);
            q[k] = d;
            mb.apply_displacements(&q);
            mb.forward_kinematics(&bodies, false);
            mb.update_rigid_bodies(&mut bodies, true);
            poses(&bodies, &links)
        };
        let plus = step(h);
        let minus = step(-2.0 * h);
        let _ = step(h);
        for (l, (p, m)) in plus.iter().zip(&minus).enumerate() {
            let dv = (p.0 - m.0) / (2.0 * h);
            let dw = (p.1 * m.1.inverse()).to_scaled_axis() / (2.0 * h);
            jv[l][k] = [dv.x, dv.y, dv.z].map(f64::from);
            jw[l][k] = [dw.x, dw.y, dw.z].map(f64::from);
        }
    }
    let mut m_fd = DMatrix::<f64>::zeros(n, n);
    for (l, link) in links.iter().enumerate() {
        let r = Matrix::from_quat(at_q[l].1);
        let i_world = r * link.inertia * r.transpose();
        for a in 0..n {
            for b in 0..n {
                let lin: f64 = (0..3).map(|c| jv[l][a][c] * jv[l][b][c]).sum();
                let wb = Vector::new(jw[l][b][0] as f32, jw[l][b][1] as f32, jw[l][b][2] as f32);
                let iwb = i_world * wb;
                let ang = jw[l][a][0] * f64::from(iwb.x)
                    + jw[l][a][1] * f64::from(iwb.y)
                    + jw[l][a][2] * f64::from(iwb.z);
                m_fd[(a, b)] += f64::from(link.mass) * lin + ang;
            }
        }
    }
    let scale = m_fd.amax();
    let err = (&m_rapier - &m_fd).amax();
    assert!(
        err <= 1e-4 * scale,
        "mass matrix differs by {err:e} (largest entry {scale:e}):\nrapier {m_rapier:.5}\nfinite differences {m_fd:.5}"
    );
    // Not a vacuous check: the branch is coupled to the chain's first dofs
    // and not to its last ones.
    // (dofs: chain 0, 1, prismatic 2, 3; branch 4, 5.)
    assert!(
        m_fd[(0, 5)].abs() > 1e-3 * scale,
        "branch coupled to the root joint"
    );
    for later in [2, 3] {
        assert!(
            m_rapier[(later, 5)].abs() < 1e-6 * scale,
            "branch coupled to the chain's dof {later}"
        );
    }
}

/// A four-link chain of skewed revolute joints under gravity, on a
/// position-based kinematic root, in a `PhysicsWorld` at 1 kHz: its root,
/// its links' bodies and the handle of its last joint.
fn kinematic_rooted_chain() -> (
    PhysicsWorld,
    RigidBodyHandle,
    Vec<RigidBodyHandle>,
    MultibodyJointHandle,
) {
    let mut rng = Lcg(11);
    let mut world = PhysicsWorld::new();
    world.integration_parameters.dt = 1e-3;
    let root = world.bodies.insert(
        RigidBodyBuilder::kinematic_position_based().translation(Vector::new(0.1, -0.2, 0.5)),
    );
    let (mut parent, mut handle, mut links) = (root, None, Vec::new());
    for _ in 0..4 {
        let joint = RevoluteJointBuilder::new(rng.vector(1.0).normalize())
            .local_anchor1(rng.vector(0.3))
            .local_anchor2(rng.vector(0.1))
            .build();
        let (link, h) = add_link(
            &mut world.bodies,
            &mut world.multibody_joints,
            &mut rng,
            parent,
            joint,
        );
        parent = link.body;
        links.push(link.body);
        handle = Some(h);
    }
    (world, root, links, handle.expect("links added"))
}

/// Entries per link at the start of [`chain_state`]: translation, rotation,
/// linear and angular velocity.
const MOTION_PER_LINK: usize = 13;

/// Every link's pose and velocity (first, [`MOTION_PER_LINK`] each), world
/// centre of mass and inverse inertia, as bits.
fn chain_state(world: &PhysicsWorld, links: &[RigidBodyHandle]) -> Vec<f32> {
    let mut out = Vec::new();
    for &h in links {
        let rb = &world.bodies[h];
        let (t, r) = (rb.translation(), rb.rotation());
        out.extend([t.x, t.y, t.z, r.x, r.y, r.z, r.w]);
        let (v, w) = (rb.linvel(), rb.angvel());
        out.extend([v.x, v.y, v.z, w.x, w.y, w.z]);
    }
    for &h in links {
        let m = world.bodies[h].mass_properties();
        let c = m.world_com;
        out.extend([c.x, c.y, c.z]);
        let i = &m.effective_world_inv_inertia;
        out.extend([i.m11, i.m12, i.m13, i.m22, i.m23, i.m33]);
    }
    out
}

/// Patch 9: a step skips the forward kinematics at its start where nothing
/// changed the links since the step before. Two copies of a chain: one whose
/// forward kinematics is run before every step (as upstream's step always
/// does), one left to the patch. They stay equal to the bit through steps
/// with no change (patch 13 leaves the links' bodies, already there, as they
/// are) and through each user change that moves the links: the root moved by
/// `set_position`, once and then step by step (a kinematic root of a
/// multibody moves only so: the multibody writes its links' next poses), a
/// link's mass properties changed through its body, and joint coordinates
/// changed through `get_mut`; the jumps of the root and of the joints move
/// them at once.
#[test]
fn skipping_an_unchanged_forward_kinematics_changes_nothing() {
    let (mut rerun, root, links, h_rerun) = kinematic_rooted_chain();
    let (mut skip, _, _, h_skip) = kinematic_rooted_chain();
    let mut before = chain_state(&skip, &links);
    let mut turned_from = Rotation::IDENTITY;
    for step in 0..500 {
        for (world, handle) in [(&mut rerun, h_rerun), (&mut skip, h_skip)] {
            match step {
                100 => world.bodies[root].set_position(
                    Pose::new(Vector::new(0.2, 0.1, 0.4), Vector::new(0.0, 0.3, 0.1)),
                    true,
                ),
                150..250 => {
                    let at = *world.bodies[root].position();
                    let turn = Pose::rotation(Vector::new(0.0, 0.0, 2e-3));
                    world.bodies[root].set_position(at * turn, true);
                }
                300 => world.bodies[links[1]].set_additional_mass_properties(
                    MassProperties::with_inertia_matrix(
                        Vector::new(0.05, 0.0, 0.02),
                        3.0,
                        Matrix::IDENTITY * 0.02,
                    ),
                    true,
                ),
                400 => {
                    let (mb, _) = world.multibody_joints.get_mut(handle).expect("multibody");
                    let dq = vec![0.2; mb.ndofs()];
                    mb.apply_displacements(&dq);
                }
                _ => {}
            }
        }
        // The reference: the links made current before every step, whatever
        // the patch decides.
        let (mb, _) = rerun.multibody_joints.get_mut(h_rerun).expect("multibody");
        mb.forward_kinematics(&rerun.bodies, true);
        rerun.step();
        skip.step();
        let now = chain_state(&skip, &links);
        assert_same_bits(
            &chain_state(&rerun, &links),
            &now,
            &format!("the links after step {step}"),
        );
        // A jump of the root and of the joints moves the links at once,
        // far more than the chain's own motion over a step.
        let jump = (0..links.len())
            .map(|l| {
                let i = MOTION_PER_LINK * l;
                let d = Vector::new(
                    now[i] - before[i],
                    now[i + 1] - before[i + 1],
                    now[i + 2] - before[i + 2],
                );
                d.length()
            })
            .fold(0.0f32, f32::max);
        if step == 150 {
            turned_from = *skip.bodies[root].rotation();
        }
        if (151..250).contains(&step) {
            // The root turns (and the chain with it: compared above).
            let turned = turned_from.angle_between(*skip.bodies[root].rotation());
            let asked = 2e-3 * (step - 150) as f32;
            assert!(
                (turned - asked).abs() < 1e-4,
                "step {step}: the root turned {turned} rad, not {asked}"
            );
        }
        if step == 100 || step == 400 {
            assert!(jump > 0.05, "step {step}: the links moved {jump} m");
        } else if step > 0 {
            // (Step 0 places the links, built at the origin.)
            assert!(jump < 0.02, "step {step}: the links moved {jump} m");
        }
        before = now;
    }
}

/// parry3d's patch: a cylinder's world AABB in closed form is the one of
/// its six support points (the code it replaced), to rounding, for skewed
/// poses, the axis-aligned ones (where a support direction is orthogonal to
/// the axis) and thin and flat cylinders.
#[test]
fn cylinder_aabb_is_that_of_its_support_points() {
    use rapier3d::parry::bounding_volume::details::support_map_aabb;
    use rapier3d::parry::shape::Cylinder;
    let mut r = Lcg(0x6379_6c69);
    let mut poses: Vec<Pose> = (0..2000)
        .map(|_| Pose::new(r.vector(2.0), r.vector(std::f32::consts::PI)))
        .collect();
    for axis in [Vector::X, Vector::Y, Vector::Z] {
        poses.push(Pose::new(r.vector(1.0), axis * std::f32::consts::FRAC_PI_2));
        poses.push(Pose::new(r.vector(1.0), Vector::ZERO));
    }
    for (k, pos) in poses.iter().enumerate() {
        let c = Cylinder::new(0.01 + 0.5 * r.next().abs(), 0.01 + 0.2 * r.next().abs());
        let got = c.aabb(pos);
        let want = support_map_aabb(pos, &c);
        let tol =
            4.0 * f32::EPSILON * (c.half_height + c.radius + pos.translation.abs().max_element());
        for (a, b) in [(got.mins, want.mins), (got.maxs, want.maxs)] {
            assert!(
                (a - b).abs().max_element() <= tol,
                "pose {k}: {a:?} vs {b:?} (cylinder {c:?})"
            );
        }
    }
}
