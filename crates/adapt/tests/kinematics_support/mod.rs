//! Shared fixtures and reference computations of the kinematics tests.
#![allow(dead_code)] // each test binary uses a different subset

use nalgebra::{Isometry3, Matrix6xX, Vector3};
use perimo_adapt::{Chain, ChainWorkspace};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Path of a file under `tests/data/`.
pub fn data_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// The 7-DOF LWR-like test arm, base_link -> tool_tip.
pub fn lwr() -> Chain {
    Chain::from_urdf_file(data_path("lwr_like.urdf"), "base_link", "tool_tip")
        .expect("the test fixture loads")
}

/// A chain mixing every supported joint type, unnormalised and negative axes,
/// rpy origins and fixed joints between movable ones: revolute (axis 1 2 3),
/// prismatic (axis 0 2 2), fixed, continuous (axis 0 0 -1), revolute (x),
/// fixed tool offset.
pub const MIXED_URDF: &str = r#"<robot name="mixed">
  <link name="base"/><link name="a"/><link name="b"/><link name="b2"/>
  <link name="c"/><link name="d"/><link name="tip"/>
  <joint name="r1" type="revolute">
    <origin xyz="0.1 -0.05 0.2" rpy="0.3 -0.2 0.5"/>
    <parent link="base"/><child link="a"/><axis xyz="1 2 3"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="p2" type="prismatic">
    <origin xyz="0 0.15 0.05" rpy="-0.4 0.1 0.9"/>
    <parent link="a"/><child link="b"/><axis xyz="0 2 2"/>
    <limit lower="-0.3" upper="0.4" effort="1" velocity="1"/>
  </joint>
  <joint name="f" type="fixed">
    <origin xyz="0.07 0 -0.02" rpy="0.2 0.6 -0.3"/>
    <parent link="b"/><child link="b2"/>
  </joint>
  <joint name="c3" type="continuous">
    <origin xyz="0.2 0.01 0" rpy="0 0 0"/>
    <parent link="b2"/><child link="c"/><axis xyz="0 0 -1"/>
  </joint>
  <joint name="r4" type="revolute">
    <origin xyz="0 0 0.12" rpy="1.2 0.4 -0.7"/>
    <parent link="c"/><child link="d"/><axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/>
  </joint>
  <joint name="tool" type="fixed">
    <origin xyz="0.05 0.02 0.1" rpy="0.1 0.2 0.3"/>
    <parent link="d"/><child link="tip"/>
  </joint>
</robot>"#;

/// The mixed chain, base -> tip.
pub fn mixed() -> Chain {
    Chain::from_urdf_str(MIXED_URDF, "base", "tip").expect("the mixed fixture loads")
}

/// A seeded generator, so every run tests the same configurations.
pub fn rng(seed: u64) -> StdRng {
    StdRng::seed_from_u64(seed)
}

/// A random configuration within `fraction` of each joint's limit range
/// (continuous joints: within ±π·fraction).
pub fn random_q(chain: &Chain, rng: &mut StdRng, fraction: f64) -> Vec<f64> {
    chain
        .joint_limits()
        .iter()
        .map(|&(lo, hi)| {
            let (lo, hi) = if lo.is_finite() {
                (lo, hi)
            } else {
                (-std::f64::consts::PI, std::f64::consts::PI)
            };
            let mid = 0.5 * (lo + hi);
            let half = 0.5 * (hi - lo) * fraction;
            rng.random_range(mid - half..=mid + half)
        })
        .collect()
}

/// Rotation vector log(R_a R_bᵀ), rad: the rotation taking b to a, in the base frame.
pub fn rotation_log(a: &Isometry3<f64>, b: &Isometry3<f64>) -> Vector3<f64> {
    (a.rotation * b.rotation.inverse()).scaled_axis()
}

/// Central finite-difference geometric Jacobian of the tip pose:
/// linear column (p(q + h e_i) - p(q - h e_i)) / 2h, angular column
/// log(R(q + h e_i) R(q - h e_i)ᵀ) / 2h.
pub fn finite_difference_jacobian(
    chain: &Chain,
    q: &[f64],
    h: f64,
    ws: &mut ChainWorkspace,
) -> Matrix6xX<f64> {
    let mut j = Matrix6xX::zeros(chain.dof());
    for i in 0..chain.dof() {
        let mut qp = q.to_vec();
        let mut qm = q.to_vec();
        qp[i] += h;
        qm[i] -= h;
        let tp = chain.forward_kinematics(&qp, ws).unwrap();
        let tm = chain.forward_kinematics(&qm, ws).unwrap();
        let lin = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
        let ang = rotation_log(&tp, &tm) / (2.0 * h);
        j.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
        j.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
    }
    j
}
