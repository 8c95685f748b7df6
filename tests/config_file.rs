//! The daemon's TOML configuration: the commented default round-trips, and
//! every kind of error (syntax, unknown key, missing key, wrong type, nan and
//! inf, out of range) is rejected with the dotted key and its line, through
//! the library and through `perimo config --check` (exit 2).

use perimo_runtime::config::{ConfigFileError, DaemonConfig, Driver, default_toml};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_perimo");

/// The default text with the first line that starts with `from` (after the
/// table header `table`) replaced by `to`.
fn edit(table: &str, from: &str, to: &str) -> String {
    let text = default_toml();
    let mut out = String::new();
    let mut in_table = false;
    let mut done = false;
    for line in text.lines() {
        if line.starts_with('[') {
            in_table = line == format!("[{table}]");
        }
        if in_table && !done && line.starts_with(from) {
            out.push_str(to);
            done = true;
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    assert!(done, "no line `{from}` in [{table}]");
    out
}

/// The 1-based line of the first line starting with `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.starts_with(needle))
        .expect("needle present")
        + 1
}

fn invalid(text: &str) -> (String, Option<usize>, String) {
    match DaemonConfig::from_toml_str(text) {
        Err(ConfigFileError::Invalid { key, line, reason }) => (key, line, reason),
        other => panic!("expected an invalid-key error, got {other:?}"),
    }
}

/// `perimo config --check` of `text`: (exit code, stdout, stderr).
fn check_cli(name: &str, text: &str) -> (i32, String, String) {
    let dir = std::env::temp_dir().join(format!("perimo-config-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    let out = Command::new(BIN)
        .args(["config", "--check"])
        .arg(&path)
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&path);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

#[test]
fn the_commented_default_round_trips_and_the_cli_prints_it() {
    let text = default_toml();
    assert_eq!(
        DaemonConfig::from_toml_str(text).unwrap(),
        DaemonConfig::default()
    );
    // Also through the plain serialisation.
    let plain = DaemonConfig::default().to_toml();
    assert_eq!(
        DaemonConfig::from_toml_str(&plain).unwrap(),
        DaemonConfig::default()
    );
    // Every key line has a comment line right above it.
    let lines: Vec<&str> = text.lines().collect();
    let mut keys = 0;
    for (i, l) in lines.iter().enumerate() {
        if !l.is_empty() && !l.starts_with('#') && !l.starts_with('[') {
            keys += 1;
            assert!(
                lines[i - 1].starts_with('#'),
                "line {} `{l}` has no comment above it",
                i + 1
            );
        }
    }
    assert!(keys > 80, "only {keys} keys");

    let out = Command::new(BIN)
        .args(["config", "--default"])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert_eq!(String::from_utf8(out.stdout).unwrap(), text);
    let (code, stdout, _) = check_cli("default", text);
    assert_eq!((code, stdout.trim()), (0, "ok"));
}

#[test]
fn a_changed_value_is_read() {
    let text = edit("robot", "driver", "driver = \"external\"");
    let text = text.replace("surface = \"tilted:10\"", "surface = \"curved:0.5\"");
    let cfg = DaemonConfig::from_toml_str(&text).unwrap();
    assert_eq!(cfg.robot.driver, Driver::External);
    assert_eq!(
        cfg.robot.surface,
        perimo_runtime::SurfaceSpec::Curved { radius_m: 0.5 }
    );
    let text = edit("controller.adaptation", "method", "method = \"derived\"");
    let cfg = DaemonConfig::from_toml_str(&text).unwrap();
    assert_eq!(
        cfg.controller.adaptation.method,
        perimo_adapt::Method::Derived
    );
    // The optional keys.
    let text = edit("skill", "save", "load = \"a/b.json\"");
    let cfg = DaemonConfig::from_toml_str(&text).unwrap();
    assert_eq!(
        cfg.skill.load.as_deref(),
        Some(std::path::Path::new("a/b.json"))
    );
    assert_eq!(cfg.skill.save, None);
}

#[test]
fn unknown_keys_are_named() {
    // In a table of ours.
    let text = edit("robot", "seed", "seed = 1\ncolour = \"red\"");
    let (key, line, reason) = invalid(&text);
    assert_eq!(key, "robot.colour");
    assert_eq!(line, Some(line_of(&text, "colour")));
    assert!(reason.contains("unknown field"), "{reason}");
    // Deep inside the controller's.
    let text = edit(
        "controller.learner.oscillator",
        "order",
        "order = 10\nordre = 3",
    );
    let (key, line, _) = invalid(&text);
    assert_eq!(key, "controller.learner.oscillator.ordre");
    assert_eq!(line, Some(line_of(&text, "ordre")));
    // A whole unknown table.
    let text = format!("{}\n[extra]\nx = 1\n", default_toml());
    let (key, _, reason) = invalid(&text);
    assert!(key.starts_with("extra"), "{key}: {reason}");
}

#[test]
fn missing_keys_and_wrong_types_are_named() {
    let text = edit("transport", "robot_timeout_ms", "");
    let (key, _, reason) = invalid(&text);
    assert_eq!(key, "transport.robot_timeout_ms");
    assert!(reason.contains("missing field"), "{reason}");

    let text = edit("controller.gesture", "gamma", "gamma = \"ten\"");
    let (key, line, reason) = invalid(&text);
    assert_eq!(key, "controller.gesture.gamma");
    assert_eq!(line, Some(line_of(&text, "gamma = ")));
    assert!(reason.contains("invalid type"), "{reason}");

    let text = edit("robot", "driver", "driver = \"ros\"");
    assert_eq!(invalid(&text).0, "robot.driver");
    let text = edit("robot", "model", "model = \"ur5\"");
    let (key, _, reason) = invalid(&text);
    assert_eq!(key, "robot.model");
    assert!(reason.contains("kuka-lwr4"), "{reason}");
    let text = edit("robot", "surface", "surface = \"tilted:45\"");
    assert_eq!(invalid(&text).0, "robot.surface");
    let text = edit("log", "every_n_cycles", "every_n_cycles = -1");
    assert_eq!(invalid(&text).0, "log.every_n_cycles");
}

#[test]
fn nan_and_inf_are_rejected_with_their_key() {
    for (table, from, to, key) in [
        (
            "controller",
            "rate_hz",
            "rate_hz = nan",
            "controller.rate_hz",
        ),
        (
            "controller",
            "force_target_n",
            "force_target_n = +inf",
            "controller.force_target_n",
        ),
        (
            "transport",
            "robot_timeout_ms",
            "robot_timeout_ms = -inf",
            "transport.robot_timeout_ms",
        ),
        (
            "controller",
            "stiffness",
            "stiffness = [2000.0, 2000.0, nan, 150.0, 150.0, 150.0]",
            "controller.stiffness[2]",
        ),
        (
            "controller.adaptation",
            "k_i",
            "k_i = [0.004, inf, 0.004]",
            "controller.adaptation.k_i[1]",
        ),
    ] {
        let text = edit(table, from, to);
        let (k, line, reason) = invalid(&text);
        assert_eq!(k, key);
        assert_eq!(line, Some(line_of(&text, to)), "{key}");
        assert!(reason.contains("finite"), "{reason}");
    }
}

#[test]
fn values_out_of_range_are_named() {
    for (table, from, to, key) in [
        // The controller's own validation, prefixed with its table.
        (
            "controller",
            "n_kernels",
            "n_kernels = 0",
            "controller.n_kernels",
        ),
        (
            "controller",
            "force_limit_n",
            "force_limit_n = 3.0",
            "controller.force_limit_n",
        ),
        (
            "controller",
            "rate_hz",
            "rate_hz = 20.0",
            "controller.rate_hz",
        ),
        (
            "controller",
            "marker_dof",
            "marker_dof = 5",
            "controller.marker_dof",
        ),
        // The daemon's.
        (
            "controller",
            "rate_hz",
            "rate_hz = 5000.0",
            "controller.rate_hz",
        ), // too fast for the built-in simulator
        (
            "transport",
            "robot_timeout_ms",
            "robot_timeout_ms = 0.0",
            "transport.robot_timeout_ms",
        ),
        (
            "transport",
            "prefix",
            "prefix = \"perimo/\"",
            "transport.prefix",
        ),
        (
            "transport",
            "prefix",
            "prefix = \"a b\"",
            "transport.prefix",
        ),
        (
            "demo",
            "frequency_hz",
            "frequency_hz = 50.0",
            "demo.frequency_hz",
        ),
        (
            "log",
            "every_n_cycles",
            "every_n_cycles = 0",
            "log.every_n_cycles",
        ),
        (
            "log",
            "queue_capacity",
            "queue_capacity = 1",
            "log.queue_capacity",
        ),
    ] {
        let text = edit(table, from, to);
        let (k, line, reason) = invalid(&text);
        assert_eq!(k, key, "{to}: {reason}");
        assert_eq!(line, Some(line_of(&text, to)), "{to}");
    }
}

#[test]
fn syntax_errors_give_the_line() {
    let text = edit("demo", "wait_s", "wait_s = = 2");
    let (_, line, _) = invalid(&text);
    assert_eq!(line, Some(line_of(&text, "wait_s = = 2")));
}

#[test]
fn the_cli_check_exits_2_and_names_the_key() {
    let (code, stdout, stderr) = check_cli("nan", &edit("controller", "rate_hz", "rate_hz = nan"));
    assert_eq!(code, 2, "{stdout}{stderr}");
    assert!(stderr.contains("controller.rate_hz"), "{stderr}");
    assert!(stderr.contains("line "), "{stderr}");
    let (code, _, stderr) = check_cli(
        "unknown",
        &edit("log", "mcap", "mcap = true\nmcap_path = \"x\""),
    );
    assert_eq!(code, 2);
    assert!(stderr.contains("log.mcap_path"), "{stderr}");
    // A file that does not exist.
    let out = Command::new(BIN)
        .args(["config", "--check", "/nonexistent/perimo.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// `perimo wipe --config FILE` takes the controller's settings from FILE:
/// an invalid file stops it with the key named, a joint-space controller is
/// refused with the reason, and a value of the file is used.
#[test]
fn wipe_takes_the_controller_from_a_config_file() {
    let dir = std::env::temp_dir().join(format!("perimo-wipe-config-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let wipe = |name: &str, text: &str, extra: &[&str]| {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        let out = Command::new(BIN)
            .args(["wipe", "--quiet", "--robot", "armar3", "--surface", "flat"])
            .args(["--coach", "none", "--periods", "2", "--config"])
            .arg(&path)
            .arg("--out")
            .arg(dir.join(name))
            .args(extra)
            .output()
            .unwrap();
        (
            out.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let (code, err) = wipe(
        "bad",
        &edit("controller", "force_limit_n", "force_limit_n = -1.0"),
        &[],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("force_limit_n"), "{err}");
    let (code, err) = wipe(
        "joint",
        &edit("controller", "space", "space = \"joint\""),
        &[],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("joint") && err.contains("perimo run"), "{err}");
    // A value of the file reaches the run: 40 % force modulation (Fig. 7).
    let (code, err) = wipe(
        "modulated",
        &edit("controller", "force_modulation", "force_modulation = 0.4"),
        &[],
    );
    assert_eq!(code, 0, "{err}");
    let log = dir.join("modulated/run.mcap");
    assert!(log.exists());
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("modulated/metrics.json")).unwrap())
            .unwrap();
    // With feedback the force follows F_0 (1 + 0.4 sin φ) and peaks near
    // 8.4 N; without modulation the highest peak is the first contact's,
    // 6.7 N. (The last period runs on feed-forward alone, learned from two
    // periods only: its peak says little.)
    let periods = m["periods"].as_array().unwrap();
    let peak = periods
        .iter()
        .map(|p| p["peak_force_n"].as_f64().unwrap())
        .fold(0.0, f64::max);
    assert!(peak > 7.5, "peak {peak} N with 40 % modulation");
    let _ = std::fs::remove_dir_all(&dir);
}

/// What `perimo run` would refuse, `config --check` refuses, naming the key
/// and its line: the semantic bounds (kernel width, oscillator order,
/// stiffness), the length of every array, and the simulator's set-up.
#[test]
fn check_refuses_what_run_would_refuse() {
    for (table, from, to, key, why) in [
        (
            "controller",
            "stiffness",
            "stiffness = [1e300, 2000.0, 2000.0, 150.0, 150.0, 150.0]",
            "controller.stiffness[0]",
            "20000",
        ),
        (
            "controller",
            "stiffness",
            "stiffness = [2000.0, 2000.0, 2000.0, 150.0, 150.0, 1e4]",
            "controller.stiffness[5]",
            "500",
        ),
        (
            "controller",
            "stiffness",
            "stiffness = [2000.0, 2000.0, 2000.0, 150.0, 150.0, 150.0, 1.0]",
            "controller.stiffness",
            "must have 6 entries, got 7",
        ),
        (
            "controller",
            "workspace_min",
            "workspace_min = [-1.5, -1.5, -1.5, 1, 2, 3, 4, 5]",
            "controller.workspace_min",
            "must have 3 entries, got 8",
        ),
        (
            "controller",
            "workspace_max",
            &format!("workspace_max = [{}]", vec!["1.0"; 100].join(", ")),
            "controller.workspace_max",
            "must have 3 entries, got 100",
        ),
        (
            "controller.learner.dmp",
            "# kernel_width",
            "kernel_width = 1e-300",
            "controller.learner.dmp.kernel_width",
            "flat",
        ),
        (
            "controller.learner.dmp",
            "# kernel_width",
            "kernel_width = 1e6",
            "controller.learner.dmp.kernel_width",
            "gaps",
        ),
        (
            "controller.learner.oscillator",
            "order",
            "order = 0",
            "controller.learner",
            "order",
        ),
        (
            "controller",
            "compliant_stiffness",
            "compliant_stiffness = 1e9",
            "controller.compliant_stiffness",
            "20000",
        ),
    ] {
        let text = edit(table, from, to);
        let (k, line, reason) = invalid(&text);
        assert_eq!(k, key, "{to}: {reason}");
        assert!(reason.contains(why), "{to}: {reason}");
        if k != "controller.learner" {
            assert_eq!(line, Some(line_of(&text, to)), "{to}");
        }
        let (code, out, err) = check_cli("semantic", &text);
        assert_eq!(code, 2, "{to}: {out}{err}");
        assert!(err.contains(key), "{to}: {err}");
    }
    // Every documented rate runs: the sensor's low-pass follows the rate
    // (100 Hz would be above the Nyquist frequency of 150 Hz).
    for rate in ["100.0", "150.0", "199.0", "2000.0"] {
        let text = edit("controller", "rate_hz", &format!("rate_hz = {rate}"));
        DaemonConfig::from_toml_str(&text).unwrap_or_else(|e| panic!("{rate}: {e}"));
    }
}

/// `[robot.arm]`: an arm from its URDF in `perimo run`'s file. It is placed
/// when the file is checked, and one the simulator cannot use is refused
/// with the URDF's element, through `perimo config --check` too.
#[test]
fn robot_arm_table_names_an_arm_from_its_urdf() {
    let jaco = perimo_test_support::arms::PUBLISHED_ARMS
        .iter()
        .find(|a| a.name == "jaco2")
        .unwrap();
    let table = |flange: &str| {
        format!(
            "{}\n[robot.arm]\nurdf_path = {:?}\nbase_link = {:?}\nflange_link = {:?}\n",
            default_toml(),
            jaco.urdf_path().display().to_string(),
            jaco.base_link,
            flange
        )
    };
    let cfg = DaemonConfig::from_toml_str(&table(jaco.flange_link)).expect("valid");
    assert!(matches!(cfg.robot.robot(), perimo_sim::Robot::Urdf(_)));
    assert_eq!(cfg.robot.robot().name(), "kinova");
    let servo = format!("{}control = \"joint-position\"\n", table(jaco.flange_link));
    let cfg = DaemonConfig::from_toml_str(&servo).expect("valid");
    assert!(matches!(
        cfg.robot.robot().default_control_mode(),
        perimo_sim::ControlMode::JointPosition { .. }
    ));
    let bad = format!("{}control = \"velocity\"\n", table(jaco.flange_link));
    let e = DaemonConfig::from_toml_str(&bad).unwrap_err();
    assert!(e.to_string().contains("control"), "{e}");
    let e = DaemonConfig::from_toml_str(&table("no_such_flange")).unwrap_err();
    assert!(e.to_string().contains("no_such_flange"), "{e}");
    let path = std::env::temp_dir().join(format!("perimo-arm-{}.toml", std::process::id()));
    std::fs::write(&path, table("no_such_flange")).unwrap();
    let out = Command::new(BIN)
        .args(["config", "--check"])
        .arg(&path)
        .output()
        .unwrap();
    std::fs::remove_file(&path).ok();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no_such_flange"));
}
