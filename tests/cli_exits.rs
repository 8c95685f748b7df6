//! `perimo wipe` and `perimo config` as a script sees them: exit codes that
//! tell what happened (README "Exit codes"), skills refused up front when
//! they are not for this arm, writes that fail without losing the work, and
//! closed or full outputs that end the program without a panic.

use perimo_dmp::{DmpConfig, Origin, PeriodicDmp, Skill};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_perimo");

fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("perimo-cli-exits-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn wipe(args: &[&str]) -> Output {
    Command::new(BIN)
        .arg("wipe")
        .args(["--quiet", "--coach", "none", "--surface", "flat"])
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

pub(crate) fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn no_panic(o: &Output) {
    let t = text(o);
    assert!(
        !t.contains("panicked") && o.status.code() != Some(101),
        "{t}"
    );
}

/// A task-space skill resting at `goal`, learned on `robot`.
fn skill_file(dir: &Path, name: &str, robot: &str, learned: bool, weight: f64) -> PathBuf {
    let dmp = PeriodicDmp::new(DmpConfig::new(3, 40), 0.8 * std::f64::consts::TAU).unwrap();
    let mut s = Skill::from_dmp(&dmp);
    s.goal = vec![0.5, 0.0, 0.33];
    s.start_y = s.goal.clone();
    for w in s.weights.iter_mut().flatten() {
        *w = weight;
    }
    s.origin = Some(Origin {
        robot: robot.into(),
        space: "task".into(),
        learned,
    });
    let p = dir.join(name);
    s.save(&p).unwrap();
    p
}

#[test]
fn a_skill_for_another_arm_a_partial_one_or_an_unsafe_one_is_refused_with_exit_2() {
    let dir = scratch("skills");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    for (file, why) in [
        (
            skill_file(&dir, "armar.json", "armar3", true, 0.0),
            "learned on armar3",
        ),
        (
            skill_file(&dir, "partial.json", "kuka-lwr4", false, 0.0),
            "did not finish",
        ),
        (
            skill_file(&dir, "huge.json", "kuka-lwr4", true, 1e308),
            "replayed",
        ),
    ] {
        let o = wipe(&[
            "--periods",
            "2",
            "--out",
            out,
            "--skill",
            file.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}: {}", file.display(), text(&o));
        assert!(text(&o).contains(why), "{}", text(&o));
        assert!(!Path::new(out).exists(), "a refused run wrote {out}");
    }
    // The explicit override lets a foreign skill through, never an unsafe one.
    let huge = dir.join("huge.json");
    let o = wipe(&[
        "--periods",
        "2",
        "--out",
        out,
        "--skill",
        huge.to_str().unwrap(),
        "--allow-foreign-skill",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The skill's path is a directory: the run goes to its end, the skill is
/// saved to a fallback file that the error names, metrics.json is written,
/// and the exit code is 5.
#[test]
fn a_skill_that_cannot_be_saved_goes_to_a_fallback_and_the_metrics_are_written() {
    let dir = scratch("fallback");
    std::fs::create_dir_all(dir.join("skill.json")).unwrap();
    let o = wipe(&["--periods", "2", "--out", dir.to_str().unwrap()]);
    no_panic(&o);
    assert_eq!(o.status.code(), Some(5), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let fallback = err
        .split("written to ")
        .nth(1)
        .and_then(|s| s.split(" instead").next())
        .unwrap_or_else(|| panic!("no fallback named in: {err}"));
    let skill = Skill::load(fallback).unwrap();
    assert_eq!(skill.origin.as_ref().unwrap().robot, "kuka-lwr4");
    assert!(skill.origin.unwrap().learned);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap();
    assert!(m["final"]["force_mean_error_n"].is_number(), "{m}");
    assert!(m["aborted"].is_null(), "{m}");
    std::fs::remove_file(fallback).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

/// `perimo wipe | head -0`: the reader is gone before the summary is
/// written; the program ends without a panic and the log is finished.
#[test]
fn a_closed_stdout_ends_quietly_with_the_log_finished() {
    let dir = scratch("pipe");
    let mut child = Command::new(BIN)
        .args(["wipe", "--quiet", "--coach", "none", "--surface", "flat"])
        .args(["--periods", "2", "--out", dir.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader leaves at once
    let o = child.wait_with_output().unwrap();
    no_panic(&o);
    let buf = std::fs::read(dir.join("run.mcap")).unwrap();
    assert!(
        matches!(mcap::read::Summary::read(&buf), Ok(Some(_))),
        "run.mcap is not finished"
    );
    assert!(dir.join("skill.json").exists() && dir.join("metrics.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A full stdout (`> /dev/full`) is an I/O failure, not a panic.
#[test]
fn a_full_stdout_is_exit_5_without_a_panic() {
    if !Path::new("/dev/full").exists() {
        return;
    }
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let o = Command::new(BIN)
        .args(["config", "--default"])
        .stdout(full)
        .output()
        .unwrap();
    no_panic(&o);
    assert_eq!(o.status.code(), Some(5), "{}", text(&o));
}

/// A refused flag is 2, a completed run 0 (the time limit, 3, and a hold,
/// 4, are in the grid of `benches/option_grid.sh` and the daemon's tests).
#[test]
fn exit_codes_tell_how_the_run_ended() {
    let dir = scratch("codes");
    let o = wipe(&["--rate", "99"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    // A sample of benches/option_grid.py: the edges that used to fail.
    for (k, args) in [
        &["--periods", "2"][..],
        // One period: the feed-forward check lost contact and the run
        // re-sought it until the time limit (377 transitions).
        &["--periods", "1"][..],
        // Below 200 Hz the sensor's 100 Hz low-pass was above Nyquist.
        &["--periods", "2", "--rate", "150"][..],
    ]
    .into_iter()
    .enumerate()
    {
        let out = dir.join(format!("ok{k}"));
        let mut all = args.to_vec();
        all.extend(["--out", out.to_str().unwrap()]);
        let o = wipe(&all);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", text(&o));
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap())
                .unwrap();
        assert!(m["aborted"].is_null(), "{args:?}: {m}");
        assert!(
            m["final"]["force_mean_error_n"].is_number(),
            "{args:?}: {m}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A log that cannot grow (the file-size limit of `ulimit -f`, as a full
/// disk: writes fail with EFBIG) is reported while the run goes on; the
/// skill and the metrics are still written, and the exit code is 5.
#[test]
fn a_log_write_that_fails_mid_run_is_said_at_once_and_the_rest_is_kept() {
    let dir = scratch("fsize");
    // SIGXFSZ ignored (so the write fails instead of killing the process),
    // files capped at 300 KiB: run.mcap reaches it within seconds.
    let script = format!(
        "trap '' XFSZ; ulimit -f 300; exec {BIN} wipe --coach none --surface flat \
         --periods 2 --out {}",
        dir.display()
    );
    let o = Command::new("bash").args(["-c", &script]).output().unwrap();
    no_panic(&o);
    assert_eq!(o.status.code(), Some(5), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let lines: Vec<&str> = err.lines().collect();
    let said = lines
        .iter()
        .position(|l| l.starts_with("error: log:") && l.contains("the run goes on"))
        .unwrap_or_else(|| panic!("the failure was not said while running:\n{err}"));
    // Said before the run's last period line, not at the end.
    let last_period = lines.iter().rposition(|l| l.contains(" period ")).unwrap();
    assert!(said < last_period, "{err}");
    assert!(dir.join("skill.json").exists() && dir.join("metrics.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
