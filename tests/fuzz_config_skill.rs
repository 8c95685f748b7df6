//! Fuzzing the daemon's inputs that are files, up to the control law
//! (the hand-written cases are `tests/config_file.rs` and
//! `crates/dmp/tests/skill_files.rs`; the file formats alone are fuzzed in
//! `crates/dmp/tests/fuzz_files.rs`):
//!
//! - the configuration file: random bytes, and the commented default with
//!   random mutations (numbers replaced by nan/inf/overflowing/huge/negative
//!   values or other types, lines deleted, duplicated, swapped, bytes
//!   flipped). Nothing panics; a rejection names the key (or, for a syntax
//!   error, the line); an accepted file validates, builds a controller, and
//!   that controller's commands are finite and inside its workspace box.
//!   A non-finite number is always rejected with its own key;
//! - skill files with random finite numbers (huge weights, tiny amplitudes,
//!   extreme frequencies): accepted or not by the file reader, a skill the
//!   controller takes never yields a non-finite command or one outside the
//!   workspace box.

use perimo_adapt::Method;
use perimo_controller::{Controller, ControllerConfig, Feedback, Inputs, Output, Phase};
use perimo_dmp::{DmpConfig, PeriodicDmp, Skill};
use perimo_runtime::config::{ConfigFileError, DaemonConfig, default_toml};
use perimo_test_support::fixtures::{ElasticTable, step_demo, wipe_demo};
use perimo_test_support::fuzz::{self, Edit, TextEdits, config};
use proptest::prelude::*;
use std::path::Path;

/// Byte ranges of the numbers in `text` (a TOML number follows no letter,
/// digit or `_`).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    fuzz::numbers(text, |b| !(b.is_ascii_alphanumeric() || b == b'_'))
}

/// The numbers that are TOML values (not in comments, not in strings).
fn value_numbers(text: &str) -> Vec<(usize, usize)> {
    numbers(text)
        .into_iter()
        .filter(|(a, _)| {
            let line_start = text[..*a].rfind('\n').map_or(0, |i| i + 1);
            let line = &text[line_start..*a];
            !line.trim_start().starts_with('#')
                && line.contains('=')
                && line.matches('"').count().is_multiple_of(2)
        })
        .collect()
}

const SPECIAL: &[&str] = &[
    "nan",
    "+nan",
    "-nan",
    "inf",
    "+inf",
    "-inf",
    "1e999",
    "-1e999",
    "1e308",
    "-1e308",
    "5e-324",
    "0",
    "0.0",
    "-0.0",
    "-1",
    "-1.0",
    "1e-300",
    "1e300",
    "18446744073709551616",
    "4294967296",
    "9223372036854775807",
    "\"7\"",
    "[]",
    "{}",
    "true",
    "",
    "1.0.0",
    "0x10",
    "1_0",
    "[1.0]",
    "[nan, nan, nan]",
];

/// The edits of a configuration file: mostly its values.
const EDITS: TextEdits = TextEdits {
    special: SPECIAL,
    numbers: value_numbers,
    weights: [5, 3, 1, 1, 1, 1, 1, 0],
    values: || prop_oneof![-1e6..1e6f64, -2.0..2.0f64, 0.0..1e4f64].boxed(),
};

fn apply(text: &str, e: &Edit) -> String {
    EDITS.apply(text, e)
}

/// A point robot on an elastic table (1000 N/m) under the wiping centre.
fn feedback(t: f64, pos: [f64; 3], vel: [f64; 3]) -> Feedback {
    let table = ElasticTable {
        ripple_n: 1e-3,
        ..ElasticTable::at(0.15)
    };
    table.feedback(t, pos, vel, 0.0)
}

/// Runs `c` for `cycles` on the point robot (with a demonstration while it
/// demonstrates) and checks every command: finite, inside the workspace
/// box, a valid impedance.
fn drive(c: &mut Controller, cycles: usize) -> Result<(), TestCaseError> {
    let cfg = c.config().clone();
    let dt = 1.0 / cfg.rate_hz;
    let mut out = Output::default();
    let mut pos = [0.55, 0.0, 0.2];
    let mut last = pos;
    for k in 0..cycles {
        let t = (k + 1) as f64 * dt;
        let fb = feedback(t, pos, [0.0, 0.1, 0.0]);
        step_demo(c, &fb, wipe_demo(k, dt, 0.18), &mut out);
        let p = out.command.position;
        prop_assert!(
            p.iter().all(|v| v.is_finite()),
            "cycle {k} ({:?}): command {p:?}",
            c.phase()
        );
        let inside = (0..3).all(|d| p[d] >= cfg.workspace_min[d] && p[d] <= cfg.workspace_max[d]);
        // Outside the box only where the robot already is, not moving: while
        // it waits for a demonstration, or holds.
        prop_assert!(
            inside || (matches!(c.phase(), Phase::Demonstrate | Phase::Hold) && p == last),
            "cycle {k} ({:?}): {p:?} outside the box",
            c.phase()
        );
        last = p;
        prop_assert!(out.command.orientation.iter().all(|v| v.is_finite()));
        prop_assert!(
            out.command
                .stiffness
                .iter()
                .all(|s| s.is_finite() && *s >= 0.0)
        );
        prop_assert!(out.command.damping_ratio.is_finite());
        // The point robot follows the command (or stays if held).
        pos = p;
    }
    Ok(())
}

/// An error names its key, or (syntax) its line.
fn check_error(e: &ConfigFileError) -> Result<(), TestCaseError> {
    match e {
        ConfigFileError::Invalid { key, line, reason } => {
            prop_assert!(!reason.is_empty());
            prop_assert!(!key.is_empty() || line.is_some(), "{e}");
        }
        other => prop_assert!(false, "no file involved: {other}"),
    }
    Ok(())
}

fn check_config(text: &str) -> Result<Option<DaemonConfig>, TestCaseError> {
    match DaemonConfig::from_toml_str(text) {
        Err(e) => {
            check_error(&e)?;
            Ok(None)
        }
        Ok(cfg) => {
            prop_assert!(cfg.validate().is_ok());
            let c = Controller::new(cfg.controller.clone());
            prop_assert!(c.is_ok(), "validated, yet no controller: {:?}", c.err());
            Ok(Some(cfg))
        }
    }
}

proptest! {
    #![proptest_config(config(256, 0xc0f1_0001))]

    #[test]
    fn random_bytes_are_no_configuration(bytes in prop::collection::vec(any::<u8>(), 0..300)) {
        let text = String::from_utf8_lossy(&bytes);
        prop_assert!(check_config(&text)?.is_none());
    }

    #[test]
    fn mutated_configurations_are_rejected_by_key_or_safe(e in EDITS.edits()) {
        let mut text = default_toml().to_string();
        for x in &e {
            text = apply(&text, x);
        }
        if let Some(cfg) = check_config(&text)? {
            let mut c = Controller::new(cfg.controller).unwrap();
            drive(&mut c, 200)?;
        }
    }

    /// nan or inf in place of any number of the file is rejected, with the
    /// key of that line.
    #[test]
    fn a_non_finite_number_is_rejected_with_its_key(k in any::<usize>(), s in prop::sample::select(vec!["nan", "+nan", "-nan", "inf", "+inf", "-inf"])) {
        let text = default_toml();
        let nums = value_numbers(text);
        let (a, b) = nums[k % nums.len()];
        let line_start = text[..a].rfind('\n').map_or(0, |i| i + 1);
        let key = text[line_start..a].split('=').next().unwrap().trim().to_string();
        let line = text[..a].matches('\n').count() + 1;
        let mutated = format!("{}{s}{}", &text[..a], &text[b..]);
        match DaemonConfig::from_toml_str(&mutated) {
            Err(ConfigFileError::Invalid { key: k, line: l, reason }) => {
                prop_assert!(k.split('.').next_back().unwrap().starts_with(&key), "{k} for {key}");
                prop_assert_eq!(l, Some(line));
                prop_assert!(reason.contains("finite"), "{}", reason);
            }
            other => prop_assert!(false, "{s} for {key}: {other:?}"),
        }
    }
}

// --- Skills into the controller ----------------------------------------------

/// A finite number of any size.
fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -1.0..1.0f64,
        1 => -1e3..1e3f64,
        1 => prop_oneof![Just(1e300), Just(-1e300), Just(1e-300), Just(f64::MAX), Just(f64::MIN_POSITIVE), Just(5e-324)],
        1 => any::<f64>().prop_filter("finite", |v| v.is_finite()),
    ]
}

/// A 3-DOF skill with random finite numbers, as a file would hold them.
fn wild_skill() -> impl Strategy<Value = Skill> {
    (
        prop::collection::vec(wild(), 3 * 8),
        prop::collection::vec(wild(), 3),
        prop::collection::vec(prop_oneof![2 => 0.5..2.0f64, 1 => wild()], 3),
        prop_oneof![3 => 1.0..10.0f64, 1 => wild()],
        wild(),
        prop::collection::vec(wild(), 6),
        any::<bool>(),
    )
        .prop_map(|(w, goal, amplitude, frequency, phase, start, centred)| {
            let mut dmp = PeriodicDmp::new(DmpConfig::new(3, 8), 5.0).unwrap();
            let mut s = Skill::from_dmp(&dmp);
            s.weights = w.chunks(8).map(<[f64]>::to_vec).collect();
            s.goal = if centred { vec![0.55, 0.0, 0.16] } else { goal };
            s.amplitude = amplitude;
            s.frequency = frequency;
            s.start_phase = phase;
            s.start_y = start[..3].to_vec();
            s.start_z = start[3..].to_vec();
            let _ = dmp.set_phase(0.0);
            s
        })
}

proptest! {
    #![proptest_config(config(256, 0xc0f1_0002))]

    #[test]
    fn any_skill_the_controller_takes_gives_safe_commands(s in wild_skill()) {
        // Through the file format, as the daemon reads it.
        let read = Skill::from_json(&s.to_json(), Path::new("wild.json"));
        let cfg = ControllerConfig::new(Method::ChangeReference, 500.0);
        match read {
            Ok(skill) => {
                if let Ok(mut c) = Controller::from_skill(cfg, &skill) {
                    prop_assert_eq!(c.phase(), Phase::Reproduce);
                    drive(&mut c, 600)?;
                }
            }
            Err(e) => prop_assert!(e.to_string().contains("wild.json")),
        }
    }
}

#[test]
fn the_default_is_accepted_and_the_mutations_bite() {
    let text = default_toml();
    let cfg = check_config(text).unwrap().unwrap();
    let mut c = Controller::new(cfg.controller).unwrap();
    drive(&mut c, 200).unwrap();
    assert!(value_numbers(text).len() > 40);
    let mut rejected = 0;
    for k in 0..value_numbers(text).len() {
        if DaemonConfig::from_toml_str(&apply(text, &Edit::Number(k, 13))).is_err() {
            rejected += 1; // -1 for every number
        }
    }
    assert!(rejected > 30, "{rejected}");
}

/// The case the fuzzing found: a skill whose numbers are all finite (so the
/// file is valid) but whose DMP overflows (a weight of f64::MAX) made the
/// controller command NaN, or, clamped to the workspace box while
/// reproducing, jump a metre to the box's wall. It now holds where it was.
#[test]
fn an_overflowing_skill_holds_instead_of_jumping_or_commanding_nan() {
    for start_phase in [0.0, -400.708_068_397_797_26] {
        let mut dmp = PeriodicDmp::new(DmpConfig::new(3, 8), 1.0).unwrap();
        dmp.weights_mut()[2] = f64::MAX;
        dmp.set_amplitude_immediate(&[0.5; 3]).unwrap();
        dmp.set_phase(start_phase).unwrap();
        let skill =
            Skill::from_json(&Skill::from_dmp(&dmp).to_json(), Path::new("s.json")).unwrap();
        let cfg = ControllerConfig::new(Method::ChangeReference, 500.0);
        let mut c = Controller::from_skill(cfg, &skill).unwrap();
        let mut out = Output::default();
        let start = [0.55, 0.0, 0.2];
        for k in 0..600 {
            let fb = feedback((k + 1) as f64 * 0.002, start, [0.0; 3]);
            c.step(&fb, &Inputs::default(), &mut out);
            let p = out.command.position;
            let jump = (0..3).map(|d| (p[d] - start[d]).abs()).fold(0.0, f64::max);
            assert!(
                jump < 0.05,
                "cycle {k}: command {p:?}, the tool is at {start:?}"
            );
        }
        assert_eq!(c.phase(), Phase::Hold);
        // Out of the box first (the NaN comes later; "command not finite"
        // catches it where the box does not, e.g. while adapting).
        assert_eq!(c.hold_reason(), Some("command left the workspace box"));
    }
}
