//! Proof that the per-cycle kinematics calls allocate nothing after
//! `Chain::workspace()`: a counting global allocator (installed in `main.rs`), a warm-up, then 10 000
//! rounds of FK + Jacobian + task maps + pseudo-inverse + IK on the 7-DOF arm,
//! including the singular (eigen-decomposition) fallback and failing IK.

use nalgebra::{Isometry3, MatrixXx3, MatrixXx6, Translation3, UnitQuaternion};
use perimo_adapt::{
    Chain, IkOptions, damped_least_squares, damped_pseudo_inverse, damped_pseudo_inverse_position,
};

/// Allocations made by `f` on this thread.
fn allocations_in(f: impl FnOnce()) -> u64 {
    perimo_test_support::alloc::count(f).1
}

#[test]
fn kinematics_control_path_allocates_nothing() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/lwr_like.urdf");
    let chain = Chain::from_urdf_file(path, "base_link", "tool_tip").unwrap();
    let mut ws = chain.workspace();
    let mut out = [0.0; 7];
    let mut q_ik = [0.0; 7];
    let mut pinv6 = MatrixXx6::zeros(7);
    let mut pinv3 = MatrixXx3::zeros(7);
    let options = IkOptions {
        position_tolerance: 1e-6,
        orientation_tolerance: 1e-5,
        ..IkOptions::default()
    };
    let position_only = IkOptions {
        position_only: true,
        ..options
    };
    let unreachable =
        Isometry3::from_parts(Translation3::new(3.0, 0.0, 0.3), UnitQuaternion::identity());
    let few = IkOptions {
        max_iterations: 5,
        ..options
    };

    // The sanity check that the counter counts at all.
    assert!(allocations_in(|| drop(std::hint::black_box(vec![1u8; 16]))) >= 1);

    let mut round = |k: usize, checksum: &mut f64| {
        let t = k as f64 * 1e-3;
        let q = [
            0.3 + t.sin(),
            0.6,
            -0.2 + 0.5 * t.cos(),
            -1.1,
            0.4,
            0.8 * t.sin(),
            -0.5,
        ];
        let pose = chain.forward_kinematics(&q, &mut ws).unwrap();
        let j = chain.jacobian(&q, &mut ws).unwrap();
        *checksum += j[(0, 0)];
        damped_pseudo_inverse(j, 0.01, &mut pinv6).unwrap();
        damped_pseudo_inverse_position(j, 0.0, &mut pinv3).unwrap();
        damped_least_squares(j, &[0.1, 0.0, -0.1, 0.2, 0.0, 0.1], 0.02, &mut out).unwrap();
        chain
            .map_task_to_joint(&q, &[0.1, -0.05, 0.02], 0.0, &mut ws, &mut out)
            .unwrap();
        chain
            .map_task_to_joint(
                &q,
                &[0.1, -0.05, 0.02, 0.0, 0.1, -0.1],
                0.05,
                &mut ws,
                &mut out,
            )
            .unwrap();
        // Singular configuration, undamped: the eigen-decomposition fallback.
        chain
            .map_task_to_joint(
                &[0.0; 7],
                &[0.1, -0.05, 0.02, 0.0, 0.1, -0.1],
                0.0,
                &mut ws,
                &mut out,
            )
            .unwrap();
        *checksum += chain
            .damped_pseudo_inverse(&[0.0; 7], 0.0, &mut ws)
            .unwrap()[(0, 0)];
        // IK back to the pose from a perturbed start (converges), position-only, and a failing one.
        let start = [
            q[0] + 0.05,
            q[1] - 0.05,
            q[2],
            q[3] + 0.05,
            q[4],
            q[5] - 0.05,
            q[6],
        ];
        let report = chain
            .inverse_kinematics(&pose, &start, &options, &mut ws, &mut q_ik)
            .unwrap();
        *checksum += report.position_error;
        chain
            .inverse_kinematics(&pose, &start, &position_only, &mut ws, &mut q_ik)
            .unwrap();
        // The failure path too: IkNotConverged holds numbers only.
        let failed = chain.inverse_kinematics(&unreachable, &start, &few, &mut ws, &mut q_ik);
        assert!(failed.is_err());
        // Rejected inputs on the hot path are allocation-free too.
        assert!(chain.forward_kinematics(&[f64::NAN; 7], &mut ws).is_err());
        assert!(chain.jacobian(&[0.0; 6], &mut ws).is_err());
    };

    let mut checksum = 0.0;
    for k in 0..100 {
        round(k, &mut checksum);
    }
    let allocations = allocations_in(|| {
        for k in 0..10_000 {
            round(k, &mut checksum);
        }
    });
    assert!(checksum.is_finite());
    assert_eq!(
        allocations, 0,
        "{allocations} heap allocations in 10 000 control rounds"
    );
}
