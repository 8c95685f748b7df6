//! `perimo sweep` as a script sees it: one table in grid order whatever
//! order the scenarios finished in, a failed scenario as a row with its
//! error (exit code 1, the table still written), and a bad grid refused up
//! front (exit code 2, nothing written).

use crate::cli_exits::text;
use perimo_runtime::sweep::{COLUMNS, CSV_FILE};
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_perimo");

fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("perimo-sweep-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn sweep(args: &[&str]) -> Output {
    Command::new(BIN)
        .arg("sweep")
        .args(["--surface", "flat", "--periods", "1"])
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

/// Splits a CSV line without quoted commas (the rows checked here have none).
fn fields(line: &str) -> Vec<&str> {
    line.split(',').collect()
}

/// Two arms on two threads: the preset runs, the URDF arm whose file is
/// missing fails first; the table has both, in grid order, with every
/// column, and the exit code says a scenario failed.
#[test]
fn a_failed_scenario_is_a_row_with_its_error_and_exit_code_1() {
    let dir = scratch("failed");
    let out = dir.join("out");
    let missing = dir.join("no-such-arm.urdf");
    let robots = format!("kuka-lwr4,{}", missing.display());
    let o = sweep(&[
        "--robot",
        &robots,
        "--base-link",
        "base",
        "--flange-link",
        "tool0",
        "--jobs",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(!t.contains("panicked"), "{t}");
    assert!(t.contains("2 scenarios: 1 ok, 1 failed"), "{t}");
    // A line of progress per scenario, on stderr.
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        err.lines().filter(|l| l.starts_with('[')).count(),
        2,
        "{err}"
    );

    let csv = std::fs::read_to_string(out.join(CSV_FILE)).unwrap();
    let mut lines = csv.lines();
    let header = fields(lines.next().unwrap());
    let names: Vec<&str> = COLUMNS.iter().map(|c| c.name).collect();
    assert_eq!(header, names);
    let rows: Vec<Vec<&str>> = lines.map(fields).collect();
    assert_eq!(rows.len(), 2, "{csv}");
    let col =
        |r: &Vec<&str>, name: &str| r[names.iter().position(|n| *n == name).unwrap()].to_owned();
    assert_eq!(col(&rows[0], "index"), "0");
    assert_eq!(col(&rows[0], "robot"), "kuka-lwr4");
    assert_eq!(col(&rows[0], "status"), "ok", "{csv}");
    assert_eq!(col(&rows[0], "error"), "");
    let rms: f64 = col(&rows[0], "final.force_rms_error_n").parse().unwrap();
    assert!(rms.is_finite() && rms < 6.0, "{rms}");
    assert_eq!(col(&rows[1], "index"), "1");
    assert_eq!(col(&rows[1], "status"), "error");
    assert!(col(&rows[1], "error").contains("no-such-arm.urdf"), "{csv}");
    assert_eq!(col(&rows[1], "final.force_rms_error_n"), "");

    // The directory now holds a sweep: refused without --overwrite.
    let o = sweep(&["--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--overwrite"), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A value no scenario could take is refused before anything runs, naming
/// the flag and the value; nothing is written.
#[test]
fn a_bad_grid_is_refused_up_front_with_exit_code_2() {
    let dir = scratch("refused");
    let out = dir.join("out");
    for (args, says) in [
        (&["--surface", "flat,wavy"][..], "--surface wavy"),
        (&["--method", "direct,fast"][..], "--method fast"),
        (&["--force", "6,90"][..], "--force 90"),
        (&["--robot", "kuka-lwr4,r2d2"][..], "--robot r2d2"),
        (&["--coach", "dog"][..], "--coach dog"),
        (&["--jobs", "0"][..], "--jobs"),
    ] {
        let mut a = args.to_vec();
        a.extend(["--out", out.to_str().unwrap()]);
        let o = sweep(&a);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {t}");
        assert!(t.contains(says), "{args:?}: {t}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    // A grid file with the same keys: its bad value is named with the file.
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("grid.toml");
    std::fs::write(
        &file,
        "robot = [\"kuka-lwr4\"]\nsurface = [\"flat\", \"wavy\"]\n",
    )
    .unwrap();
    let o = sweep_file(&file, &out);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("grid.toml: `surface` wavy"), "{t}");
    std::fs::write(&file, "robots = [\"kuka-lwr4\"]\n").unwrap();
    let o = sweep_file(&file, &out);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("robots"), "{}", text(&o));
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `perimo sweep --grid FILE --out OUT`.
fn sweep_file(file: &std::path::Path, out: &std::path::Path) -> Output {
    Command::new(BIN)
        .args(["sweep", "--grid"])
        .arg(file)
        .arg("--out")
        .arg(out)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

/// `perimo sweep --config FILE` (or `config` in a grid file): every
/// scenario starts from the file's controller, as `perimo wipe --config`;
/// without --method the file's law runs, with it the given ones; a file
/// `perimo wipe` would refuse is refused before anything runs.
#[test]
fn a_controller_file_sets_every_scenario() {
    let dir = scratch("config");
    std::fs::create_dir_all(&dir).unwrap();
    let derived = dir.join("derived.toml");
    std::fs::write(
        &derived,
        perimo_runtime::config::default_toml()
            .replace("method = \"change-reference\"", "method = \"derived\""),
    )
    .unwrap();
    let column = |out: &std::path::Path, name: &str| -> Vec<String> {
        let csv = std::fs::read_to_string(out.join(CSV_FILE)).unwrap();
        let mut lines = csv.lines();
        let at = fields(lines.next().unwrap())
            .iter()
            .position(|c| *c == name)
            .unwrap();
        lines.map(|l| fields(l)[at].to_string()).collect()
    };
    // The file's law, two seeds.
    let out = dir.join("file-law");
    let o = sweep(&[
        "--config",
        derived.to_str().unwrap(),
        "--seed",
        "1,2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(column(&out, "method"), ["derived", "derived"]);
    assert_eq!(column(&out, "status"), ["ok", "ok"]);
    // The given laws over the file's gains; the same run as without the file
    // for change-reference (the file holds the default gains).
    let out = dir.join("given-laws");
    let o = sweep(&[
        "--config",
        derived.to_str().unwrap(),
        "--method",
        "change-reference,direct",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(column(&out, "method"), ["change-reference", "direct"]);
    let plain = dir.join("plain");
    let o = sweep(&["--out", plain.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let rms = "final.force_rms_error_n";
    assert_eq!(column(&out, rms)[0], column(&plain, rms)[0]);
    // The same from a grid file.
    let grid = dir.join("grid.toml");
    std::fs::write(
        &grid,
        format!(
            "surface = \"flat\"\nperiods = 1\nconfig = {:?}\n",
            derived.to_str().unwrap()
        ),
    )
    .unwrap();
    let out = dir.join("grid-file");
    let o = sweep_file(&grid, &out);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(column(&out, "method"), ["derived"]);
    // Refused up front: a joint-space controller, a missing file.
    let joint = dir.join("joint.toml");
    std::fs::write(
        &joint,
        perimo_runtime::config::default_toml().replace("space = \"task\"", "space = \"joint\""),
    )
    .unwrap();
    for (file, says) in [
        (&joint, "controller.space"),
        (&dir.join("none.toml"), "none.toml"),
    ] {
        let out = dir.join("refused");
        let o = sweep(&[
            "--config",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{t}");
        assert!(t.contains("--config") && t.contains(says), "{t}");
        assert!(!out.exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
