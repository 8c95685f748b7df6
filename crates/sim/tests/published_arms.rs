//! Arms from their published, unmodified URDF files: they load, the tool is
//! mounted at the flange, a placement is found, and the arm presses on the
//! table with the force it is told.

use perimo_sim::{ArmSpec, Command, ImpedanceCommand, SimConfig, World};
use perimo_test_support::arms::PUBLISHED_ARMS;

fn spec(a: &perimo_test_support::arms::PublishedArm) -> ArmSpec {
    ArmSpec::new(a.urdf_path(), a.base_link, a.flange_link)
}

#[test]
fn published_arms_load_place_and_press() {
    for a in PUBLISHED_ARMS {
        let config = SimConfig::for_arm(spec(&a)).unwrap_or_else(|e| panic!("{}: {e}", a.name));
        let mut world = World::new(config).unwrap_or_else(|e| panic!("{}: {e}", a.name));
        assert_eq!(world.dof(), a.dof, "{}", a.name);
        let c = world.wiping_center();
        let s = *world.state();
        // The tool points down, 0.05 m above the centre.
        let tip = nalgebra::Vector3::from(s.tool_position);
        assert!(
            (tip - nalgebra::Vector3::new(c[0], c[1], c[2] + 0.05)).norm() < 1e-4,
            "{}: tip {tip:?} centre {c:?}",
            a.name
        );
        let down = world.kinematics().frames(&s.q).tool_tip.rotation * nalgebra::Vector3::z();
        assert!(down.z < -0.999, "{}: tool axis {down:?}", a.name);
        // Hold the pose, compliant along z, pressing 6 N.
        let mut cmd = ImpedanceCommand::hold(s.tool_position, s.tool_orientation);
        cmd.stiffness[2] = 0.0;
        cmd.feedforward_wrench[2] = -6.0;
        let cmd = Command::CartesianImpedance(cmd);
        for _ in 0..2000 {
            world
                .step(&cmd)
                .unwrap_or_else(|e| panic!("{}: {e}", a.name));
        }
        let s = world.state();
        eprintln!(
            "{}: centre {c:?}, q {:?}, F {:?}",
            a.name, s.q, s.wrench_base
        );
        assert!(s.in_contact, "{}", a.name);
        assert!(
            (s.wrench_base[2] - 6.0).abs() < 0.2,
            "{}: {:?}",
            a.name,
            s.wrench_base
        );
        assert!((s.tool_position[0] - c[0]).abs() < 0.01, "{}", a.name);
    }
}

/// A URDF the simulator cannot use is refused with the file, the element
/// and the reason: no chain between the names, a closed loop, a missing
/// mesh, too few joints.
#[test]
fn unusable_urdfs_name_file_element_and_reason() {
    let panda = PUBLISHED_ARMS[0];
    let text = std::fs::read_to_string(panda.urdf_path()).expect("panda.urdf");
    let dir = panda.urdf_path().parent().unwrap().to_path_buf();
    let write = |name: &str, t: &str| {
        // Next to the original, so that its package:// meshes resolve.
        let p = dir.join(format!("perimo-test-{}-{name}.urdf", std::process::id()));
        std::fs::write(&p, t).unwrap();
        p
    };
    let expect =
        |path: std::path::PathBuf, base: &str, flange: &str, element: &str, words: &str| {
            let e = perimo_sim::Arm::load(&ArmSpec::new(&path, base, flange).into())
                .err()
                .unwrap_or_else(|| panic!("{element}: loaded"));
            let msg = e.to_string();
            std::fs::remove_file(&path).ok();
            assert!(msg.contains(&path.display().to_string()), "{msg}");
            assert!(msg.contains(element) && msg.contains(words), "{msg}");
        };
    // No chain: the hand does not lead to link 3.
    expect(
        write("nochain", &text),
        "panda_hand",
        "panda_link3",
        "link `panda_link3`",
        "no chain",
    );
    // A closed loop: link 5 gets a second parent.
    let looped = text.replace(
        "</robot>",
        r#"<joint name="loop" type="fixed"><parent link="panda_link2"/><child link="panda_link5"/></joint></robot>"#,
    );
    expect(
        write("loop", &looped),
        "panda_link0",
        "panda_hand_tcp",
        "link `panda_link5`",
        "closed loop",
    );
    // A mesh that is not there.
    let missing = text.replacen("link1.dae", "no_such_link.dae", 1);
    expect(
        write("mesh", &missing),
        "panda_link0",
        "panda_hand_tcp",
        "link `panda_link1`",
        "no_such_link.dae",
    );
    // Non-finite numbers.
    let nan = text.replacen("0.333", "nan", 1);
    expect(
        write("nan", &nan),
        "panda_link0",
        "panda_hand_tcp",
        "joint `panda_joint1`",
        "not finite",
    );
    // Five joints between the names.
    expect(
        write("short", &text),
        "panda_link0",
        "panda_link5",
        "robot",
        "wiping needs 6 or 7",
    );
}

/// `package://NAME/…` resolves through the URDF's ancestors, the package
/// directories given and ROS_PACKAGE_PATH; a relative path against the
/// URDF's directory.
#[test]
fn meshes_resolve_and_are_kept_for_display() {
    let panda = PUBLISHED_ARMS[0];
    let arm = perimo_sim::Arm::load(&spec(&panda).into()).expect("panda");
    let urdf = arm.urdf();
    assert!(!urdf.contains("package://"), "every mesh resolved");
    assert!(urdf.contains("link1.dae"), "visual meshes kept for the log");
    // A copy elsewhere finds the package through `package_dirs`.
    let copy = std::env::temp_dir().join(format!("perimo-panda-{}.urdf", std::process::id()));
    std::fs::copy(panda.urdf_path(), &copy).unwrap();
    let mut s = ArmSpec::new(&copy, panda.base_link, panda.flange_link);
    assert!(
        perimo_sim::Arm::load(&s.clone().into()).is_err(),
        "not found without help"
    );
    let robots = perimo_test_support::arms::robots_dir();
    s.package_dirs = vec![robots.parent().unwrap().to_path_buf()];
    let arm2 = perimo_sim::Arm::load(&s.into()).expect("found through package_dirs");
    std::fs::remove_file(&copy).ok();
    assert_eq!(arm2.dof(), 7);
    assert_eq!(arm.joint_names()[6], "panda_joint7");
}

/// A sponge mounted inside a hand whose fingers reach past it (the Panda at
/// its `panda_link8` flange) is refused before the run, with how much
/// further out to mount it; mounted that much further out, the arm rests
/// where it is put (it moved 0.1 rad in 0.2 s with the fingers on the table).
#[test]
fn a_tool_behind_the_fingers_is_refused_and_the_remedy_works() {
    let panda = PUBLISHED_ARMS.iter().find(|a| a.name == "panda").unwrap();
    for flange in ["panda_link8", "panda_hand"] {
        let e = SimConfig::for_arm(ArmSpec::new(panda.urdf_path(), panda.base_link, flange))
            .unwrap_err()
            .to_string();
        assert!(e.contains("finger"), "{flange}: {e}");
        assert!(e.contains("further out"), "{flange}: {e}");
        let need: f64 = e
            .split("at least ")
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no distance in: {e}"));
        assert!((0.01..0.1).contains(&need), "{flange}: {need}");
        let mut spec = ArmSpec::new(panda.urdf_path(), panda.base_link, flange);
        spec.tool_mount[2] = need + 0.001;
        let config = SimConfig::for_arm(spec).unwrap_or_else(|e| panic!("{flange}: {e}"));
        let mut world = World::new(config).unwrap();
        let s = *world.state();
        let hold = Command::CartesianImpedance(ImpedanceCommand::hold(
            s.tool_position,
            s.tool_orientation,
        ));
        for _ in 0..200 {
            world.step(&hold).unwrap();
        }
        let moved = (0..7)
            .map(|k| (world.state().q[k] - s.q[k]).abs())
            .fold(0.0, f64::max);
        assert!(moved < 1e-3, "{flange}: moved {moved} rad at rest");
    }
}

/// `<texture />` without a file name, which the URDF schema allows and
/// urdfdom writes (iCub, Romeo), loads; the texture is dropped from the
/// description logged for display, the material kept.
#[test]
fn a_texture_without_a_file_loads() {
    let panda = PUBLISHED_ARMS[0];
    let text = std::fs::read_to_string(panda.urdf_path()).expect("panda.urdf");
    let textured = text.replacen(
        "</robot>",
        r#"<material name="perimo_test_grey"><texture /><color rgba="0.5 0.5 0.5 1"/></material></robot>"#,
        1,
    );
    assert_ne!(text, textured);
    let path = panda
        .urdf_path()
        .with_file_name(format!("perimo-test-{}-texture.urdf", std::process::id()));
    std::fs::write(&path, &textured).unwrap();
    let arm =
        perimo_sim::Arm::load(&ArmSpec::new(&path, panda.base_link, panda.flange_link).into());
    std::fs::remove_file(&path).ok();
    let arm = arm.unwrap_or_else(|e| panic!("refused: {e}"));
    assert!(!arm.urdf().contains("<texture"), "{}", arm.urdf());
    // And the published file that has them.
    let icub = perimo_test_support::arms::robots_dir().join("icub_description/robots/icub.urdf");
    let arm = perimo_sim::Arm::load(&ArmSpec::new(&icub, "chest", "l_hand").into())
        .unwrap_or_else(|e| panic!("icub: {e}"));
    assert_eq!(arm.dof(), 7);
}

/// An arm whose flange frame is not REP 103's `tool0` (Unitree's Z1: its
/// `link06` has x along the last joint's axis, out of the wrist) cannot
/// point a tool mounted along that frame's z down; the refusal names the
/// axis and the `--tool-mount` that mounts the tool along it. Mounted so,
/// the link's own shape reaches past the sponge: that refusal names the
/// mount further out, which places the arm with the tool pointing down.
#[test]
fn a_flange_across_its_axis_is_refused_with_the_mount_that_works() {
    let z1 = perimo_test_support::arms::robots_dir().join("z1_description/urdf/z1.urdf");
    let quoted_mount = |e: &str| -> [f64; 6] {
        let quoted = e
            .split("--tool-mount \"")
            .nth(1)
            .and_then(|t| t.split('"').next())
            .unwrap_or_else(|| panic!("no --tool-mount in: {e}"));
        let v: Vec<f64> = quoted.split(' ').map(|v| v.parse().unwrap()).collect();
        v.try_into()
            .unwrap_or_else(|v| panic!("not 6 numbers: {v:?}"))
    };
    let mut spec = ArmSpec::new(&z1, "link00", "link06");
    let e = SimConfig::for_arm(spec.clone())
        .expect_err("placed with the tool across the wrist")
        .to_string();
    assert!(e.contains("+x of the flange frame"), "{e}");
    spec.tool_mount = quoted_mount(&e);
    assert_eq!(spec.tool_mount[..3], [0.0; 3], "{e}");
    assert!(
        (spec.tool_mount[4] - std::f64::consts::FRAC_PI_2).abs() < 1e-4,
        "{e}"
    );
    let e = SimConfig::for_arm(spec.clone())
        .expect_err("the link's own shape is past the sponge")
        .to_string();
    assert!(
        e.contains("link `link06`") && e.contains("further out"),
        "{e}"
    );
    spec.tool_mount = quoted_mount(&e);
    assert!(spec.tool_mount[0] > 0.0 && spec.tool_mount[0] < 0.05, "{e}");
    let config = SimConfig::for_arm(spec.clone()).unwrap_or_else(|e| panic!("{spec:?}: {e}"));
    let mut world = World::new(config).unwrap();
    let s = *world.state();
    let down = world.kinematics().frames(&s.q).tool_tip.rotation * nalgebra::Vector3::z();
    assert!(down.z < -0.999, "tool axis {down:?}");
    // Placed clear of the table: at the first centre tried (0.36 m out)
    // the table's near edge cut its first link and the simulation
    // diverged within 12 ms.
    let hold =
        Command::CartesianImpedance(ImpedanceCommand::hold(s.tool_position, s.tool_orientation));
    for _ in 0..500 {
        world.step(&hold).unwrap_or_else(|e| panic!("{e}"));
    }
    let moved = (0..6)
        .map(|k| (world.state().q[k] - s.q[k]).abs())
        .fold(0.0, f64::max);
    assert!(moved < 1e-3, "moved {moved} rad at rest");
}
