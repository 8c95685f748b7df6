//! Patches of the vendored rapier3d multibody
//! (`third_party/rapier3d/PERIMO_PATCHES.md`) against references that do not
//! share their code: `ReusableLU` (patch 1) against nalgebra's own LU, and the
//! joint-space mass matrix (patch 7) against one built from finite
//! differences of the links' poses. (The vendored crate's own unit tests need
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
/// singular matrices of every size up to 12, reused across sizes, with one,
/// several and strided right-hand sides.
#[test]
fn reusable_lu_matches_nalgebra_to_the_bit() {
    let mut rng = Lcg(7);
    let mut lu = ReusableLU::new();
    for trial in 0..240 {
        let n = 1 + trial % 12;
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

        // A row of a wider matrix, seen as a column (a stride of 2).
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
