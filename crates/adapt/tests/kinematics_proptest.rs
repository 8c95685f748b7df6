//! Property tests (seeded): finite outputs for any finite q, and no panic on
//! any URDF text.

use crate::kinematics_support::{MIXED_URDF, data_path, lwr, mixed};
use perimo_test_support::fuzz::config;
use proptest::prelude::*;

proptest! {
    #![proptest_config(config(64, 0x5eed_0001))]

    /// Any finite q (inside or outside the limits) gives a finite unit pose,
    /// a finite Jacobian whose angular columns are unit or zero, and finite
    /// damped maps; IK from it never panics and leaves q_out within limits.
    #[test]
    fn finite_q_gives_finite_outputs(q in prop::collection::vec(-10.0f64..10.0, 7), damping in 0.0f64..1.0) {
        let chain = lwr();
        let mut ws = chain.workspace();
        let pose = chain.forward_kinematics(&q, &mut ws).unwrap();
        prop_assert!(pose.translation.vector.iter().all(|v| v.is_finite()));
        prop_assert!((pose.rotation.coords.norm() - 1.0).abs() < 1e-12);
        // The tool tip is never farther from the shoulder than the arm is long.
        let shoulder = nalgebra::Vector3::new(0.0, 0.0, 0.31);
        prop_assert!((pose.translation.vector - shoulder).norm() <= 0.983 + 1e-12);

        let j = chain.jacobian(&q, &mut ws).unwrap();
        prop_assert!(j.iter().all(|v| v.is_finite()));
        for col in j.column_iter() {
            prop_assert!((col.fixed_rows::<3>(3).norm() - 1.0).abs() < 1e-12);
        }
        let mut out = [0.0; 7];
        chain.map_task_to_joint(&q, &[0.1, 0.2, -0.3], damping, &mut ws, &mut out).unwrap();
        prop_assert!(out.iter().all(|v| v.is_finite()));
        chain.map_task_to_joint(&q, &[0.1, 0.2, -0.3, 1.0, -1.0, 0.5], damping, &mut ws, &mut out).unwrap();
        prop_assert!(out.iter().all(|v| v.is_finite()));
        let pinv = chain.damped_pseudo_inverse(&q, damping, &mut ws).unwrap();
        prop_assert!(pinv.iter().all(|v| v.is_finite()));

        let target = nalgebra::Isometry3::translation(0.4, -0.2, 0.6);
        let options = perimo_adapt::IkOptions { max_iterations: 20, ..Default::default() };
        let mut q_out = [0.0; 7];
        let _ = chain.inverse_kinematics(&target, &q, &options, &mut ws, &mut q_out);
        prop_assert!(chain.within_limits(&q_out));
    }

    /// The same on the mixed chain (prismatic and continuous joints).
    #[test]
    fn mixed_chain_finite_outputs(q in prop::collection::vec(-5.0f64..5.0, 4)) {
        let chain = mixed();
        let mut ws = chain.workspace();
        let pose = chain.forward_kinematics(&q, &mut ws).unwrap();
        prop_assert!(pose.translation.vector.iter().all(|v| v.is_finite()));
        let mut out = [0.0; 4];
        chain.map_task_to_joint(&q, &[0.1, 0.2, -0.3, 0.0, 0.0, 1.0], 0.0, &mut ws, &mut out).unwrap();
        prop_assert!(out.iter().all(|v| v.is_finite()));
    }
}

proptest! {
    #![proptest_config(config(256, 0x5eed_0002))]

    /// Arbitrary text, including XML-looking junk, never panics.
    #[test]
    fn junk_strings_never_panic(s in ".{0,200}", tag in "<[a-z/ =\"0-9.]{0,40}>") {
        let _ = perimo_adapt::Chain::from_urdf_str(&s, "base", "tip");
        let _ = perimo_adapt::Chain::from_urdf_str(&format!("<robot name=\"r\">{tag}{s}</robot>"), "base", "tip");
    }

    /// Truncated or byte-corrupted versions of valid URDF never panic, and
    /// whenever they still load, the chain works.
    #[test]
    fn corrupted_urdf_never_panics(cut in 0usize..4000, at in 0usize..4000, byte in 0x20u8..0x7f, use_lwr in any::<bool>()) {
        let text = if use_lwr { std::fs::read_to_string(data_path("lwr_like.urdf")).unwrap() } else { MIXED_URDF.to_owned() };
        let (base, tip) = if use_lwr { ("base_link", "tool_tip") } else { ("base", "tip") };
        let mut bytes = text.into_bytes();
        let at = at % bytes.len();
        bytes[at] = byte;
        let corrupted = String::from_utf8(bytes).unwrap();
        let truncated = &corrupted[..cut.min(corrupted.len())];
        for xml in [corrupted.as_str(), truncated] {
            if let Ok(chain) = perimo_adapt::Chain::from_urdf_str(xml, base, tip) {
                let mut ws = chain.workspace();
                let q = vec![0.1; chain.dof()];
                let _ = chain.forward_kinematics(&q, &mut ws);
                let _ = chain.jacobian(&q, &mut ws);
            }
        }
    }
}
