//! Fuzzing the two file formats of this crate (the hand-written bad cases
//! are `skill_files.rs`): skill files (JSON) and CSV demonstrations, as
//! random bytes and as random mutations of valid files — numbers replaced
//! by NaN, infinities, overflowing literals, wrong types; lines deleted,
//! duplicated, truncated; bytes flipped; the format and version changed.
//!
//! Nothing panics; every rejection is an error that names the file; every
//! accepted file is valid (`validate` passes, every number is finite) and
//! a skill's DMP is built from it.

use perimo_dmp::*;
use perimo_test_support::fuzz::{self, Edit, TextEdits, config};
use proptest::prelude::*;
use std::path::Path;

const PATH: &str = "fuzzed/skill.json";

fn a_skill_json() -> String {
    let mut dmp = PeriodicDmp::new(DmpConfig::new(3, 6), 5.0).unwrap();
    for (i, w) in dmp.weights_mut().iter_mut().enumerate() {
        *w = (i as f64 * 0.37).sin() * 0.05;
    }
    dmp.set_goal_immediate(&[0.55, 0.0, 0.17]).unwrap();
    dmp.set_amplitude_immediate(&[1.0, 1.0, 1.0]).unwrap();
    dmp.set_phase(1.5).unwrap();
    let mut s = Skill::from_dmp(&dmp);
    s.labels = vec!["x".into(), "y".into(), "z".into()];
    s.to_json()
}

fn a_csv() -> String {
    let mut t = String::from("# a wipe\ntime,x,y,z\n");
    for k in 0..40 {
        let s = k as f64 / 120.0;
        t.push_str(&format!(
            "{s},{},{},{}\n",
            0.55,
            0.08 * (std::f64::consts::TAU * 0.8 * s).sin(),
            0.18
        ));
    }
    t
}

/// Byte ranges of the numbers in `text` (a JSON or CSV number follows no
/// letter or digit).
fn numbers(text: &str) -> Vec<(usize, usize)> {
    fuzz::numbers(text, |b| !b.is_ascii_alphanumeric())
}

/// What a number may be replaced with: non-finite and overflowing
/// spellings (JSON has none, TOML and CSV have some), extremes, wrong types.
const SPECIAL: &[&str] = &[
    "NaN",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "Infinity",
    "-Infinity",
    "1e999",
    "-1e999",
    "1e308",
    "-1e308",
    "4.9e-324",
    "0",
    "-0",
    "-1",
    "1e-300",
    "18446744073709551616",
    "4294967296",
    "\"7\"",
    "[]",
    "{}",
    "null",
    "true",
    "",
    "1.0.0",
    "0x10",
    "1_0",
];

/// The edits of a skill or CSV file: mostly numbers, and junk inserted.
const EDITS: TextEdits = TextEdits {
    special: SPECIAL,
    numbers,
    weights: [4, 2, 1, 1, 1, 1, 1, 1],
    values: || prop_oneof![-1e6..1e6f64, -2.0..2.0f64, Just(0.0)].boxed(),
};

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    EDITS.edits()
}

fn apply(text: &str, e: &Edit) -> String {
    EDITS.apply(text, e)
}

/// A skill text: an error naming the file, or a valid skill whose DMP runs.
fn check_skill(text: &str) -> Result<(), TestCaseError> {
    match Skill::from_json(text, Path::new(PATH)) {
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(
                msg.contains(PATH),
                "the error does not name the file: {msg}"
            );
        }
        Ok(s) => {
            prop_assert!(s.validate().is_ok());
            prop_assert_eq!(s.format.as_str(), SKILL_FORMAT);
            prop_assert_eq!(s.version, SKILL_VERSION);
            let all = s
                .goal
                .iter()
                .chain(&s.amplitude)
                .chain(&s.start_y)
                .chain(&s.start_z)
                .chain(s.weights.iter().flatten())
                .chain([&s.frequency, &s.start_phase]);
            for v in all {
                prop_assert!(v.is_finite());
            }
            prop_assert!(s.amplitude.iter().all(|a| *a > 0.0) && s.frequency > 0.0);
            let dmp = s.to_dmp();
            prop_assert!(dmp.is_ok(), "a valid skill builds no DMP: {:?}", dmp.err());
            // Round trip: what was accepted saves to the same skill.
            let back = Skill::from_json(&s.to_json(), Path::new(PATH));
            prop_assert_eq!(back.ok(), Some(s));
        }
    }
    Ok(())
}

/// A CSV text: an error naming the file, or a valid demonstration.
fn check_csv(text: &str) -> Result<(), TestCaseError> {
    match Demonstration::parse_csv(text, Path::new("fuzzed/demo.csv")) {
        Err(e) => {
            let msg = e.to_string();
            prop_assert!(msg.contains("fuzzed/demo.csv"), "{msg}");
        }
        Ok(d) => {
            prop_assert!(d.validate().is_ok());
            prop_assert!(d.dof >= 1 && d.len() >= 2);
            prop_assert_eq!(d.positions.len(), d.len() * d.dof);
            prop_assert!(d.times.iter().chain(&d.positions).all(|v| v.is_finite()));
            prop_assert!(d.times.windows(2).all(|w| w[1] > w[0]));
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(256, 0xf1e5_0001))]

    #[test]
    fn random_bytes_are_no_skill(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        check_skill(&text)?;
        prop_assert!(Skill::from_json(&text, Path::new(PATH)).is_err());
    }

    #[test]
    fn mutated_skill_files_are_rejected_or_valid(e in edits()) {
        let mut text = a_skill_json();
        for x in &e {
            text = apply(&text, x);
        }
        check_skill(&text)?;
    }

    /// A number in a skill file that is not finite (however it is spelled)
    /// is an error, never a skill.
    #[test]
    fn non_finite_numbers_are_errors(k in any::<usize>(), s in prop::sample::select(vec!["NaN", "Infinity", "-Infinity", "1e999", "-1e400", "inf", "nan"])) {
        let text = a_skill_json();
        let nums = numbers(&text);
        let (a, b) = nums[k % nums.len()];
        let text = format!("{}{s}{}", &text[..a], &text[b..]);
        check_skill(&text)?;
        prop_assert!(Skill::from_json(&text, Path::new(PATH)).is_err());
    }

    /// Another format or version is refused by name, whatever else is
    /// wrong in the file (as long as it is JSON at all).
    #[test]
    fn wrong_version_or_format_is_named(v in prop_oneof![Just(0u64), 2u64..1000, Just(u64::MAX)], fmt in "[a-z-]{0,14}", e in edits(), which in any::<bool>()) {
        prop_assume!(which || fmt != SKILL_FORMAT);
        let mut text = a_skill_json();
        for x in &e {
            text = apply(&text, x);
        }
        if let Ok(serde_json::Value::Object(mut map)) = serde_json::from_str::<serde_json::Value>(&text) {
            if which {
                map.insert("version".into(), v.into());
            } else {
                map.insert("format".into(), fmt.clone().into());
            }
            let text = serde_json::to_string_pretty(&map).unwrap();
            let err = Skill::from_json(&text, Path::new(PATH)).unwrap_err().to_string();
            let named = if which { err.contains("version") } else { err.contains("format") };
            prop_assert!(named, "{err}");
            check_skill(&text)?;
        }
    }

    #[test]
    fn random_bytes_are_no_demonstration(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        check_csv(&String::from_utf8_lossy(&bytes))?;
    }

    #[test]
    fn mutated_csv_files_are_rejected_or_valid(e in edits()) {
        let mut text = a_csv();
        for x in &e {
            text = apply(&text, x);
        }
        check_csv(&text)?;
    }

    /// CSV allows `nan` and `inf` spellings (Rust's float parser reads them):
    /// they are errors, with the line.
    #[test]
    fn non_finite_csv_values_are_errors(k in 4usize..160, s in prop::sample::select(vec!["NaN", "nan", "inf", "-inf", "infinity", "1e999", "-1e999"])) {
        let text = a_csv();
        let nums = numbers(&text);
        let (a, b) = nums[k % nums.len()];
        let line = text[..a].matches('\n').count() + 1;
        let text = format!("{}{s}{}", &text[..a], &text[b..]);
        match Demonstration::parse_csv(&text, Path::new("fuzzed/demo.csv")) {
            Err(DmpError::Csv { line: l, reason, .. }) => {
                prop_assert_eq!(l, line, "{}", reason);
            }
            other => prop_assert!(false, "{s} on line {line}: {other:?}"),
        }
    }
}

#[test]
fn the_valid_files_are_valid_and_the_mutator_changes_them() {
    let text = a_skill_json();
    Skill::from_json(&text, Path::new(PATH)).unwrap();
    Demonstration::parse_csv(&a_csv(), Path::new("d.csv")).unwrap();
    assert!(numbers(&text).len() > 20);
    assert_ne!(apply(&text, &Edit::Number(3, 0)), text);
    assert_ne!(apply(&text, &Edit::DeleteLine(5)), text);
    // Saved and loaded from disk the same way.
    let dir = std::env::temp_dir().join(format!("perimo-fuzz-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("s.json");
    std::fs::write(&p, apply(&text, &Edit::Number(7, 7))).unwrap();
    let e = Skill::load(&p).unwrap_err().to_string();
    assert!(e.contains("s.json"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
