//! Every bad input yields its specific error, naming what is wrong; none panics.

use crate::kinematics_support::{MIXED_URDF, lwr};
use perimo_adapt::{AdaptError, Chain};

/// A two-link robot whose second joint is given by `joint` (parent `a`, child `b`).
fn with_joint(joint: &str) -> String {
    format!(
        r#"<robot name="t"><link name="base"/><link name="a"/><link name="b"/>
        <joint name="j0" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
          <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
        {joint}</robot>"#
    )
}

/// Loads base -> b and expects an `AdaptError::Urdf` whose reason contains every needle.
fn expect_urdf_error(xml: &str, needles: &[&str]) {
    match Chain::from_urdf_str(xml, "base", "b") {
        Err(AdaptError::Urdf {
            source_name,
            reason,
        }) => {
            assert_eq!(source_name, "<string>");
            for needle in needles {
                assert!(
                    reason.contains(needle),
                    "`{reason}` does not mention `{needle}`"
                );
            }
        }
        other => panic!("expected AdaptError::Urdf mentioning {needles:?}, got {other:?}"),
    }
}

#[test]
fn malformed_xml_is_a_urdf_error() {
    for xml in [
        "",
        "not xml at all",
        "<robot name=\"x\"><link name=\"a\">",
        "<robot><joint name=\"j\" type=\"bogus\"/></robot>",
    ] {
        match Chain::from_urdf_str(xml, "a", "b") {
            Err(AdaptError::Urdf { reason, .. }) => assert!(!reason.is_empty()),
            other => panic!("{xml:?}: expected Urdf error, got {other:?}"),
        }
    }
}

#[test]
fn unknown_base_or_tip_is_unknown_frame() {
    for (base, tip, missing) in [("nowhere", "b", "nowhere"), ("base", "hand", "hand")] {
        match Chain::from_urdf_str(MIXED_URDF, base, tip) {
            Err(AdaptError::UnknownFrame { name }) => assert_eq!(name, missing),
            other => panic!("expected UnknownFrame({missing}), got {other:?}"),
        }
    }
}

#[test]
fn no_path_from_base_to_tip_names_both_links() {
    // Reversed (tip above base) and sibling branches.
    match Chain::from_urdf_str(MIXED_URDF, "tip", "base") {
        Err(AdaptError::Urdf { reason, .. }) => {
            assert!(
                reason.contains("no kinematic path")
                    && reason.contains("`tip`")
                    && reason.contains("`base`"),
                "{reason}"
            );
        }
        other => panic!("expected Urdf error, got {other:?}"),
    }
    let xml = with_joint(
        r#"<joint name="j1" type="fixed"><parent link="base"/><child link="b"/></joint>"#,
    );
    match Chain::from_urdf_str(&xml, "a", "b") {
        Err(AdaptError::Urdf { reason, .. }) => {
            assert!(reason.contains("`a`") && reason.contains("`b`"), "{reason}")
        }
        other => panic!("expected Urdf error, got {other:?}"),
    }
}

#[test]
fn unsupported_joint_types_name_the_joint() {
    for kind in ["floating", "planar", "spherical"] {
        let xml = with_joint(&format!(
            r#"<joint name="free_{kind}" type="{kind}"><parent link="a"/><child link="b"/></joint>"#
        ));
        expect_urdf_error(&xml, &[&format!("free_{kind}"), "only revolute"]);
    }
}

#[test]
fn bad_axes_origins_and_limits_name_the_joint() {
    let cases: [(&str, &[&str]); 7] = [
        (
            r#"<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/>
               <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
            &["j1", "zero <axis>"],
        ),
        (
            r#"<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 NaN 1"/>
               <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
            &["j1", "non-finite <axis>"],
        ),
        (
            r#"<joint name="j1" type="fixed"><origin xyz="0 inf 0"/><parent link="a"/><child link="b"/></joint>"#,
            &["j1", "non-finite <origin>"],
        ),
        (
            r#"<joint name="j1" type="revolute"><origin rpy="nan 0 0"/><parent link="a"/><child link="b"/>
               <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
            &["j1", "non-finite <origin>"],
        ),
        (
            r#"<joint name="j1" type="prismatic"><parent link="a"/><child link="b"/>
               <limit lower="0.5" upper="-0.5" effort="1" velocity="1"/></joint>"#,
            &["j1", "lower limit 0.5 > upper limit -0.5"],
        ),
        (
            r#"<joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
               <limit lower="-inf" upper="1" effort="1" velocity="1"/></joint>"#,
            &["j1", "non-finite <limit>"],
        ),
        (
            // No <limit>: urdf-rs reads 0..0.
            r#"<joint name="j1" type="revolute"><parent link="a"/><child link="b"/></joint>"#,
            &["j1", "lower limit == upper limit"],
        ),
    ];
    for (joint, needles) in cases {
        expect_urdf_error(&with_joint(joint), needles);
    }
}

#[test]
fn non_tree_duplicate_and_mimic_models_are_rejected() {
    // A link with two parents.
    let xml = with_joint(
        r#"<joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
           <joint name="j2" type="fixed"><parent link="base"/><child link="b"/></joint>"#,
    );
    expect_urdf_error(&xml, &["`b`", "child of two joints"]);
    // Duplicate joint and link names.
    let xml =
        with_joint(r#"<joint name="j0" type="fixed"><parent link="a"/><child link="b"/></joint>"#);
    expect_urdf_error(&xml, &["joint `j0`", "more than once"]);
    let xml = with_joint(
        r#"<link name="a"/><joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>"#,
    );
    expect_urdf_error(&xml, &["link `a`", "more than once"]);
    // Mimic joint on the path.
    let xml = with_joint(
        r#"<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><mimic joint="j0"/>
           <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
    );
    expect_urdf_error(&xml, &["j1", "mimics joint `j0`"]);
}

#[test]
fn missing_file_is_io_error() {
    let path = crate::kinematics_support::data_path("does_not_exist.urdf");
    match Chain::from_urdf_file(&path, "base_link", "tool_tip") {
        Err(AdaptError::Io { path: p, source }) => {
            assert_eq!(p, path);
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("expected Io, got {other:?}"),
    }
}

#[test]
fn file_errors_carry_the_path() {
    let dir = std::env::temp_dir().join(format!("perimo_adapt_kinematics_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.urdf");
    std::fs::write(&path, "<robot name=\"x\"><link name=\"a\"/>").unwrap();
    let result = Chain::from_urdf_file(&path, "a", "a");
    std::fs::remove_dir_all(&dir).unwrap();
    match result {
        Err(AdaptError::Urdf { source_name, .. }) => {
            assert_eq!(source_name, path.display().to_string())
        }
        other => panic!("expected Urdf, got {other:?}"),
    }
}

#[test]
fn per_call_inputs_are_checked() {
    let chain = lwr();
    let mut ws = chain.workspace();
    let mut out = [0.0; 7];
    let q = [0.1; 7];

    let err = chain.forward_kinematics(&[0.0; 6], &mut ws).unwrap_err();
    assert!(
        matches!(
            err,
            AdaptError::SizeMismatch {
                what: "q",
                expected: 7,
                got: 6
            }
        ),
        "{err:?}"
    );
    let err = chain.jacobian(&[0.0; 8], &mut ws).unwrap_err();
    assert!(
        matches!(
            err,
            AdaptError::SizeMismatch {
                what: "q",
                expected: 7,
                got: 8
            }
        ),
        "{err:?}"
    );
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut q_bad = q;
        q_bad[4] = bad;
        assert!(matches!(
            chain.forward_kinematics(&q_bad, &mut ws),
            Err(AdaptError::NonFinite { what: "q" })
        ));
        assert!(matches!(
            chain.jacobian(&q_bad, &mut ws),
            Err(AdaptError::NonFinite { what: "q" })
        ));
        assert!(matches!(
            chain.map_task_to_joint(&q_bad, &[0.0; 3], 0.1, &mut ws, &mut out),
            Err(AdaptError::NonFinite { what: "q" })
        ));
        assert!(matches!(
            chain.map_task_to_joint(&q, &[0.0, bad, 0.0], 0.1, &mut ws, &mut out),
            Err(AdaptError::NonFinite { what: "task" })
        ));
    }
    for len in [0, 2, 4, 5, 7] {
        let task = vec![0.0; len];
        assert!(matches!(
            chain.map_task_to_joint(&q, &task, 0.1, &mut ws, &mut out),
            Err(AdaptError::SizeMismatch { got, .. }) if got == len
        ));
    }
    assert!(matches!(
        chain.map_task_to_joint(&q, &[0.0; 6], 0.1, &mut ws, &mut [0.0; 3]),
        Err(AdaptError::SizeMismatch {
            what: "out",
            expected: 7,
            got: 3
        })
    ));
    for damping in [-1e-3, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            chain.map_task_to_joint(&q, &[0.0; 6], damping, &mut ws, &mut out),
            Err(AdaptError::InvalidParameter {
                name: "damping",
                ..
            })
        ));
        assert!(matches!(
            chain.damped_pseudo_inverse(&q, damping, &mut ws),
            Err(AdaptError::InvalidParameter {
                name: "damping",
                ..
            })
        ));
    }
    // A workspace of another chain.
    let other = Chain::from_urdf_str(MIXED_URDF, "base", "tip").unwrap();
    let mut foreign = other.workspace();
    assert!(matches!(
        chain.forward_kinematics(&q, &mut foreign),
        Err(AdaptError::SizeMismatch {
            expected: 7,
            got: 4,
            ..
        })
    ));
    // Free pseudo-inverse functions check their buffers too.
    let j = chain.jacobian(&q, &mut ws).unwrap().clone();
    let mut wrong = nalgebra::MatrixXx6::zeros(6);
    assert!(matches!(
        perimo_adapt::damped_pseudo_inverse(&j, 0.1, &mut wrong),
        Err(AdaptError::SizeMismatch {
            expected: 7,
            got: 6,
            ..
        })
    ));
    let mut j_nan = j.clone();
    j_nan[(2, 2)] = f64::NAN;
    let mut right = nalgebra::MatrixXx3::zeros(7);
    assert!(matches!(
        perimo_adapt::damped_pseudo_inverse_position(&j_nan, 0.1, &mut right),
        Err(AdaptError::NonFinite { what: "jacobian" })
    ));
}

#[test]
fn overflowing_prismatic_input_is_an_error_not_infinity() {
    // Two slides along x, each at f64::MAX: finite q, infinite position.
    let xml = r#"<robot name="p"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="s1" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="1 0 0"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
        <joint name="s2" type="prismatic"><parent link="b"/><child link="c"/><axis xyz="1 0 0"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#;
    let chain = Chain::from_urdf_str(xml, "a", "c").unwrap();
    let mut ws = chain.workspace();
    let q = [f64::MAX, f64::MAX];
    assert!(matches!(
        chain.forward_kinematics(&q, &mut ws),
        Err(AdaptError::NumericalFailure { .. })
    ));
    assert!(matches!(
        chain.jacobian(&q, &mut ws),
        Err(AdaptError::NumericalFailure { .. })
    ));
    let mut out = [0.0; 2];
    assert!(matches!(
        chain.map_task_to_joint(&q, &[1.0, 0.0, 0.0], 0.0, &mut ws, &mut out),
        Err(AdaptError::NumericalFailure { .. })
    ));
    // Still usable afterwards.
    chain
        .map_task_to_joint(&[0.5, -0.5], &[1.0, 0.0, 0.0], 0.0, &mut ws, &mut out)
        .unwrap();
    assert!(
        (out[0] - 0.5).abs() < 1e-12 && (out[1] - 0.5).abs() < 1e-12,
        "{out:?}"
    );
}

#[test]
fn error_messages_read_well() {
    let err = Chain::from_urdf_str(MIXED_URDF, "base", "hand").unwrap_err();
    assert_eq!(err.to_string(), "unknown frame `hand`");
    let err = lwr()
        .forward_kinematics(&[0.0; 3], &mut lwr().workspace())
        .unwrap_err();
    assert_eq!(err.to_string(), "size mismatch for `q`: expected 7, got 3");
}
