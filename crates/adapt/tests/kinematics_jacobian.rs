//! Geometric Jacobian against finite differences of forward kinematics, and
//! the damped pseudo-inverse / task-to-joint map against their definitions.

use crate::kinematics_support::{finite_difference_jacobian, lwr, mixed, random_q, rng};
use nalgebra::{DMatrix, DVector, Matrix6xX, MatrixXx3, MatrixXx6};
use perimo_adapt::{Chain, damped_pseudo_inverse, damped_pseudo_inverse_position};

/// Central differences with h = 1e-6 have truncation error ~h²·|∂³T| ≈ 1e-12
/// and rounding error ~eps/h ≈ 1e-10 per entry: 1e-7 leaves a wide margin
/// while any wrong axis, sign or lever arm is off by O(0.01..1).
const FD_TOLERANCE: f64 = 1e-7;

fn check_against_finite_differences(chain: &Chain, seed: u64, cases: usize) {
    let mut rng = rng(seed);
    let mut ws = chain.workspace();
    let mut ws_fd = chain.workspace();
    for _ in 0..cases {
        let q = random_q(chain, &mut rng, 0.95);
        let fd = finite_difference_jacobian(chain, &q, 1e-6, &mut ws_fd);
        let j = chain.jacobian(&q, &mut ws).unwrap();
        let lin = (j.rows(0, 3) - fd.rows(0, 3)).amax();
        let ang = (j.rows(3, 3) - fd.rows(3, 3)).amax();
        assert!(
            lin < FD_TOLERANCE,
            "linear part off by {lin:e} at q = {q:?}\nJ = {j}\nFD = {fd}"
        );
        assert!(
            ang < FD_TOLERANCE,
            "angular part off by {ang:e} at q = {q:?}\nJ = {j}\nFD = {fd}"
        );
    }
}

#[test]
fn lwr_jacobian_matches_finite_differences() {
    check_against_finite_differences(&lwr(), 7, 50);
}

#[test]
fn mixed_chain_jacobian_matches_finite_differences() {
    // Prismatic, continuous, unnormalised axes, rpy origins, fixed joints in between.
    check_against_finite_differences(&mixed(), 11, 50);
}

#[test]
fn jacobian_columns_of_the_stretched_arm() {
    // At q = 0 the arm stands straight up: each z joint's linear column is
    // zero, each y joint's is (±h, 0, 0) with h the height of the tool tip
    // above that joint (joint 4 turns about -y, hence the sign).
    let chain = lwr();
    let mut ws = chain.workspace();
    let j = chain.jacobian(&[0.0; 7], &mut ws).unwrap();
    let reach = 1.293;
    for (i, lever) in [(1, reach - 0.31), (3, -(reach - 0.71)), (5, reach - 1.10)] {
        assert!(
            (j[(0, i)] - lever).abs() < 1e-12,
            "column {i}: {}",
            j.column(i)
        );
    }
    for i in [0, 2, 4, 6] {
        assert!(j.fixed_view::<3, 1>(0, i).norm() < 1e-12);
        assert!((j[(5, i)] - 1.0).abs() < 1e-12);
    }
}

/// A non-singular LWR configuration: σ_min(J) is checked, not assumed.
fn regular_lwr_config() -> (Chain, Vec<f64>) {
    let chain = lwr();
    let q = vec![0.4, 0.7, -0.3, -1.2, 0.5, 0.9, -0.6];
    let mut ws = chain.workspace();
    let j = chain.jacobian(&q, &mut ws).unwrap().clone();
    let sigma_min = DMatrix::from_column_slice(6, 7, j.as_slice())
        .singular_values()
        .min();
    assert!(
        sigma_min > 0.05,
        "fixture configuration is near-singular: {sigma_min}"
    );
    (chain, q)
}

#[test]
fn map_task_to_joint_without_damping_inverts_the_jacobian() {
    let (chain, q) = regular_lwr_config();
    let mut ws = chain.workspace();
    let j = chain.jacobian(&q, &mut ws).unwrap().clone();
    let mut out = [0.0; 7];

    let twist = [0.1, -0.2, 0.05, 0.3, -0.1, 0.2];
    chain
        .map_task_to_joint(&q, &twist, 0.0, &mut ws, &mut out)
        .unwrap();
    let achieved = &j * DVector::from_column_slice(&out);
    for r in 0..6 {
        assert!(
            (achieved[r] - twist[r]).abs() < 1e-12,
            "row {r}: {} vs {}",
            achieved[r],
            twist[r]
        );
    }
    // Minimum norm: J⁺ v from an SVD.
    let j_dyn = DMatrix::from_column_slice(6, 7, j.as_slice());
    let reference =
        j_dyn.clone().pseudo_inverse(1e-12).unwrap() * DVector::from_column_slice(&twist);
    for i in 0..7 {
        assert!((out[i] - reference[i]).abs() < 1e-10);
    }

    let velocity = [0.1, -0.2, 0.05];
    chain
        .map_task_to_joint(&q, &velocity, 0.0, &mut ws, &mut out)
        .unwrap();
    let achieved = &j * DVector::from_column_slice(&out);
    for r in 0..3 {
        assert!((achieved[r] - velocity[r]).abs() < 1e-12);
    }
    let jp = j_dyn.rows(0, 3).into_owned();
    let reference = jp.pseudo_inverse(1e-12).unwrap() * DVector::from_column_slice(&velocity);
    for i in 0..7 {
        assert!((out[i] - reference[i]).abs() < 1e-10);
    }
}

#[test]
fn damped_map_equals_the_formula() {
    // out = Jᵀ (J Jᵀ + λ² I)⁻¹ v, computed densely with a general inverse.
    let chain = lwr();
    let mut rng = rng(3);
    let mut ws = chain.workspace();
    let mut out = [0.0; 7];
    for _ in 0..20 {
        let q = random_q(&chain, &mut rng, 0.9);
        let j = DMatrix::from_column_slice(6, 7, chain.jacobian(&q, &mut ws).unwrap().as_slice());
        for (rows, damping) in [(6, 0.05), (3, 0.02), (6, 1.0)] {
            let v: Vec<f64> = (0..rows).map(|r| 0.1 * (r as f64) - 0.2).collect();
            chain
                .map_task_to_joint(&q, &v, damping, &mut ws, &mut out)
                .unwrap();
            let jr = j.rows(0, rows).into_owned();
            let gram = &jr * jr.transpose() + DMatrix::identity(rows, rows) * damping * damping;
            let reference =
                jr.transpose() * gram.try_inverse().unwrap() * DVector::from_column_slice(&v);
            for i in 0..7 {
                assert!(
                    (out[i] - reference[i]).abs() < 1e-11,
                    "rows {rows}, λ {damping}: {} vs {}",
                    out[i],
                    reference[i]
                );
            }
        }
    }
}

#[test]
fn pseudo_inverse_matrices_match_the_map() {
    let (chain, q) = regular_lwr_config();
    let mut ws = chain.workspace();
    let j: Matrix6xX<f64> = chain.jacobian(&q, &mut ws).unwrap().clone();
    let mut pinv6 = MatrixXx6::zeros(7);
    let mut pinv3 = MatrixXx3::zeros(7);
    let mut out = [0.0; 7];
    for damping in [0.0, 0.1] {
        damped_pseudo_inverse(&j, damping, &mut pinv6).unwrap();
        damped_pseudo_inverse_position(&j, damping, &mut pinv3).unwrap();
        let from_chain = chain
            .damped_pseudo_inverse(&q, damping, &mut ws)
            .unwrap()
            .clone();
        assert_eq!(from_chain, pinv6);
        for c in 0..6 {
            let mut e = [0.0; 6];
            e[c] = 1.0;
            chain
                .map_task_to_joint(&q, &e, damping, &mut ws, &mut out)
                .unwrap();
            for i in 0..7 {
                assert!((pinv6[(i, c)] - out[i]).abs() < 1e-10);
            }
            if c < 3 {
                chain
                    .map_task_to_joint(&q, &e[..3], damping, &mut ws, &mut out)
                    .unwrap();
                for i in 0..7 {
                    assert!((pinv3[(i, c)] - out[i]).abs() < 1e-10);
                }
            }
        }
    }
    // Undamped: J J† = I₆.
    damped_pseudo_inverse(&j, 0.0, &mut pinv6).unwrap();
    assert!((&j * &pinv6 - nalgebra::Matrix6::identity()).amax() < 1e-12);
}

#[test]
fn undamped_at_a_singularity_gives_the_moore_penrose_inverse() {
    // Stretched LWR (q = 0): joints 1, 3, 5, 7 share the z axis, rank(J) = 5.
    // Planar arm with a 6-row task: rank 3. λ = 0 must give J⁺ v (finite,
    // minimum-norm least squares), as an SVD computes it.
    let planar = Chain::from_urdf_str(
        r#"<robot name="p"><link name="b"/><link name="l1"/><link name="l2"/><link name="t"/>
        <joint name="j1" type="continuous"><parent link="b"/><child link="l1"/><axis xyz="0 0 1"/></joint>
        <joint name="j2" type="continuous"><origin xyz="0.3 0 0"/><parent link="l1"/><child link="l2"/><axis xyz="0 0 1"/></joint>
        <joint name="tool" type="fixed"><origin xyz="0.2 0 0"/><parent link="l2"/><child link="t"/></joint></robot>"#,
        "b",
        "t",
    )
    .unwrap();
    let cases: [(Chain, Vec<f64>); 3] = [
        (lwr(), vec![0.0; 7]),
        (planar.clone(), vec![0.4, 1.1]),
        (planar, vec![0.4, 0.0]), // also stretched: rank 1 in the plane
    ];
    for (chain, q) in cases {
        let n = chain.dof();
        let mut ws = chain.workspace();
        let j = DMatrix::from_column_slice(6, n, chain.jacobian(&q, &mut ws).unwrap().as_slice());
        let v = [0.1, -0.2, 0.3, 0.05, -0.4, 0.25];
        let mut out = vec![0.0; n];
        chain
            .map_task_to_joint(&q, &v, 0.0, &mut ws, &mut out)
            .unwrap();
        let reference = j.clone().pseudo_inverse(1e-9).unwrap() * DVector::from_column_slice(&v);
        for i in 0..n {
            assert!(
                (out[i] - reference[i]).abs() < 1e-8,
                "dof {n}, q {q:?}: {out:?} vs {reference}"
            );
        }
        let pinv = chain.damped_pseudo_inverse(&q, 0.0, &mut ws).unwrap();
        let reference = j.pseudo_inverse(1e-9).unwrap();
        for (a, b) in pinv.iter().zip(reference.iter()) {
            assert!((a - b).abs() < 1e-8);
        }
    }
}

#[test]
fn damping_bounds_the_joint_step_near_a_singularity() {
    // Near the stretched pose the undamped step for a lateral push blows up;
    // with λ it is bounded by |v| / (2λ) (max over σ of σ / (σ² + λ²)).
    let chain = lwr();
    let mut ws = chain.workspace();
    let q = [0.0, 1e-4, 0.0, 1e-4, 0.0, 1e-4, 0.0];
    let v = [0.0, 0.0, 0.1, 0.0, 0.0, 0.0]; // along the stretched arm: singular direction
    let mut out = [0.0; 7];
    let damping = 0.05;
    chain
        .map_task_to_joint(&q, &v, damping, &mut ws, &mut out)
        .unwrap();
    let norm = out.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(norm <= 0.1 / (2.0 * damping) + 1e-12, "|q̇| = {norm}");
    chain
        .map_task_to_joint(&q, &v, 0.0, &mut ws, &mut out)
        .unwrap();
    let undamped = out.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(
        undamped > 10.0 * norm,
        "undamped {undamped} vs damped {norm}"
    );
}

#[test]
fn damped_least_squares_with_a_held_jacobian_matches_the_chain_map() {
    let (chain, q) = regular_lwr_config();
    let mut ws = chain.workspace();
    let j = chain.jacobian(&q, &mut ws).unwrap().clone();
    let (mut a, mut b) = ([0.0; 7], [0.0; 7]);
    for (task, damping) in [
        (&[0.1, 0.0, -0.2][..], 0.0),
        (&[0.1, 0.0, -0.2, 0.3, 0.1, 0.0][..], 0.07),
    ] {
        perimo_adapt::damped_least_squares(&j, task, damping, &mut a).unwrap();
        chain
            .map_task_to_joint(&q, task, damping, &mut ws, &mut b)
            .unwrap();
        assert_eq!(a, b);
    }
}
