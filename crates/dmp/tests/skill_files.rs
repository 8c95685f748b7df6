//! Skill files: exact round trip, atomic save, clear errors for bad files.
#![allow(clippy::needless_range_loop)]

use perimo_dmp::*;
use std::path::PathBuf;

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("perimo-skill-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn a_skill() -> Skill {
    let mut dmp = PeriodicDmp::new(DmpConfig::new(3, 7), 5.3).unwrap();
    for (i, w) in dmp.weights_mut().iter_mut().enumerate() {
        *w = (i as f64 * 0.37).sin() * 1e3 + 1.0 / 3.0;
    }
    dmp.set_goal_immediate(&[0.1, -0.2, 1e-9]).unwrap();
    dmp.set_amplitude_immediate(&[1.0, 0.5, 2.0]).unwrap();
    dmp.set_phase(1.234_567_890_123).unwrap();
    let mut s = Skill::from_dmp(&dmp);
    s.labels = vec!["x".into(), "y".into(), "z".into()];
    s
}

#[test]
fn round_trip_is_exact() {
    let dir = tmpdir("rt");
    let path = dir.join("skill.json");
    let skill = a_skill();
    skill.save(&path).unwrap();
    let back = Skill::load(&path).unwrap();
    assert_eq!(back, skill);
    // And the DMPs built from both behave identically.
    let (mut a, mut b) = (skill.to_dmp().unwrap(), back.to_dmp().unwrap());
    for _ in 0..100 {
        a.step(0.002, &[]).unwrap();
        b.step(0.002, &[]).unwrap();
    }
    assert_eq!(a.y(), b.y());
    // No temporary file is left behind.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn saving_over_an_existing_file_replaces_it_whole() {
    let dir = tmpdir("over");
    let path = dir.join("skill.json");
    std::fs::write(&path, "old contents").unwrap();
    a_skill().save(&path).unwrap();
    assert_eq!(Skill::load(&path).unwrap(), a_skill());
    // Saving into a directory that does not exist fails cleanly and leaves nothing.
    assert!(a_skill().save(dir.join("missing/skill.json")).is_err());
    std::fs::remove_dir_all(dir).ok();
}

fn load_err(text: &str) -> String {
    Skill::from_json(text, std::path::Path::new("s.json"))
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_files_get_clear_errors() {
    let good = a_skill().to_json();
    // Truncated anywhere: never a panic, always a skill-file error.
    for cut in (0..good.len()).step_by(17) {
        let e = load_err(&good[..cut]);
        assert!(e.contains("s.json"), "{e}");
    }
    assert!(load_err(&good[..good.len() / 2]).contains("not valid JSON"));
    // Wrong version and format.
    let v2 = good.replacen("\"version\": 1", "\"version\": 2", 1);
    assert!(
        load_err(&v2).contains("version 2 is not supported"),
        "{}",
        load_err(&v2)
    );
    let other = good.replacen("perimo-skill", "other-thing", 1);
    assert!(load_err(&other).contains("format is `other-thing`"));
    assert!(load_err("{}").contains("missing `format`"));
    // Unknown field.
    let extra = good.replacen("{", "{\n  \"surprise\": 1,", 1);
    assert!(
        load_err(&extra).contains("surprise"),
        "{}",
        load_err(&extra)
    );
    // Sizes and values.
    let mut s = a_skill();
    s.goal.pop();
    assert!(load_err(&s.to_json()).contains("`goal` has 2 entries, dof is 3"));
    let mut s = a_skill();
    s.weights[1].push(0.0);
    assert!(load_err(&s.to_json()).contains("`weights[1]` has 8 entries"));
    let mut s = a_skill();
    s.amplitude[2] = -1.0;
    assert!(load_err(&s.to_json()).contains("amplitude[2]"));
    let mut s = a_skill();
    s.frequency = 0.0;
    assert!(load_err(&s.to_json()).contains("frequency"));
    let huge = good.replacen("\"frequency\": 5.3", "\"frequency\": 1e999", 1);
    assert!(load_err(&huge).contains("s.json"));
    let mut s = a_skill();
    s.dmp.n_kernels = 0;
    assert!(load_err(&s.to_json()).contains("n_kernels"));
    // A missing file.
    let e = Skill::load("/nonexistent/skill.json")
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/skill.json"), "{e}");
}

#[test]
fn a_learned_skill_saves_and_replays() {
    let mut learner = Learner::new(LearnerConfig::new(2, 20)).unwrap();
    for k in 0..6000 {
        let t = k as f64 * 0.005;
        let p = std::f64::consts::TAU * 0.8 * t;
        learner
            .update(&[0.5 + 0.1 * p.sin(), 0.05 * (2.0 * p).sin()], 0.005)
            .unwrap();
    }
    let skill = learner.skill();
    let dir = tmpdir("learned");
    skill.save(dir.join("s.json")).unwrap();
    let back = Skill::load(dir.join("s.json")).unwrap();
    assert_eq!(back, skill);
    assert!((back.frequency / std::f64::consts::TAU - 0.8).abs() < 0.01);
    assert!((back.goal[0] - 0.5).abs() < 0.01);
    std::fs::remove_dir_all(dir).ok();
}
