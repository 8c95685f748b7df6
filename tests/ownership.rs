//! One controller per robot, one driver per robot, one process per output
//! directory (issue 13), as real processes: a second `perimo run` on a
//! prefix (external driver or built-in simulator) and a second `perimo
//! sim-server` are refused with exit code 2, naming the prefix and the
//! first process, and the first runs on undisturbed; a second process on an
//! output directory, and a directory holding a finished run, are refused;
//! SIGHUP and SIGQUIT end a run like SIGTERM.

use perimo_controller::Phase;
use perimo_ipc::msg::{RobotStateMsg, StateMsg, codes, monotonic_now_ns};
use perimo_ipc::transport::{Subscriber, Transport, TransportConfig};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::support::*;

/// Names this test module in scratch directories and service prefixes.
const TAG: &str = "own";

/// One at a time: each runs real-time processes.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn exclusive() -> (Group, std::sync::MutexGuard<'static, ()>) {
    let group = group(TAG);
    (
        group,
        ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner()),
    )
}

/// `perimo sim-server` on `prefix`, its output in `dir/{name}-std{out,err}.txt`.
fn spawn_server(dir: &Path, name: &str, prefix: &str, duration: Option<f64>) -> Proc {
    let mut c = Command::new(BIN);
    c.args([
        "sim-server",
        "--robot",
        "kuka-lwr4",
        "--surface",
        "flat",
        "--rate",
        "500",
        "--prefix",
        prefix,
    ]);
    if let Some(d) = duration {
        c.arg("--duration").arg(d.to_string());
    }
    c.stdout(std::fs::File::create(dir.join(format!("{name}-stdout.txt"))).unwrap());
    c.stderr(std::fs::File::create(dir.join(format!("{name}-stderr.txt"))).unwrap());
    c.stdin(Stdio::null());
    Proc(c.spawn().unwrap())
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap_or_default()
}

/// Runs `perimo` with `args` to its end: (exit code, stderr).
fn perimo(args: &[&str], extra: &[&Path]) -> (i32, String) {
    let out = Command::new(BIN)
        .args(args)
        .args(extra)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `perimo run --config cfg --duration s --quiet` to its end: (exit code, stderr).
fn run_to_end(cfg: &Path, duration: f64) -> (i32, String) {
    perimo(
        &[
            "run",
            "--quiet",
            "--duration",
            &duration.to_string(),
            "--config",
        ],
        &[cfg],
    )
}

/// Polls `sub` until `pred` holds for a message; returns it.
fn wait_state(
    sub: &mut Subscriber<StateMsg>,
    timeout: Duration,
    pred: impl Fn(&StateMsg) -> bool,
) -> StateMsg {
    let end = Instant::now() + timeout;
    loop {
        if let Some(m) = sub.latest(monotonic_now_ns())
            && pred(&m)
        {
            return m;
        }
        assert!(
            Instant::now() < end,
            "no matching StateMsg within {timeout:?}"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// A skill learned in-process (faster than real time) for the LWR-4 on the
/// flat table, saved in `dir`.
fn learned_skill(dir: &Path) -> PathBuf {
    use perimo_runtime::SurfaceSpec;
    use perimo_runtime::wipe::{Scenario, run_scenario};
    let mut sc = Scenario::new(
        perimo_sim::RobotModel::KukaLwr4,
        SurfaceSpec::Flat,
        perimo_adapt::Method::ChangeReference,
    );
    sc.periods = 1;
    let learned = run_scenario(&sc, None).unwrap();
    let skill = dir.join("learned.json");
    learned.skill.save(&skill).unwrap();
    skill
}

/// A daemon drives a sim-server and presses on the table; a second daemon
/// on the prefix, with an external driver or the built-in simulator, is
/// refused (exit 2) naming the prefix and the first daemon's pid, and sends
/// the arm nothing: the first keeps its force and finishes normally.
#[test]
fn a_second_daemon_on_a_prefix_is_refused_and_the_first_keeps_its_force() {
    let _one = exclusive();
    let dir = scratch(TAG, "daemon");
    let p = prefix(TAG, "daemon");
    let skill = learned_skill(&dir);
    let ext = [
        ("driver", "driver = \"external\"".into()),
        ("robot_timeout_ms", "robot_timeout_ms = 500.0".into()),
        ("save", format!("load = {:?}", skill.display().to_string())),
        ("reproduce_periods", "reproduce_periods = 0.5".into()),
        ("approach_speed", "approach_speed = 0.03".into()),
    ];
    let cfg = write_config(&dir, &p, &ext);
    let mut server = spawn_server(&dir, "server", &p, None);
    let (_t, mut sub) = state_subscriber(TAG, "daemon", &p);
    let mut first = spawn_run(&dir, &cfg, None);
    // Pressing on the table, one period into adaptation.
    let s = wait_state(&mut sub, Duration::from_secs(40), |m| {
        m.phase == codes::phase(Phase::Adapt) && m.force[2] > 3.0
    });
    wait_state(&mut sub, Duration::from_secs(20), |m| {
        m.time_s > s.time_s + 1.4
    });

    // The second daemons, each with its own output directory, started
    // together; meanwhile the first's force is watched.
    let mut seconds = Vec::new();
    for (name, driver) in [("second-ext", "external"), ("second-sim", "simulator")] {
        let d2 = dir.join(name);
        std::fs::create_dir_all(&d2).unwrap();
        let mut edits = ext.to_vec();
        edits[0] = ("driver", format!("driver = {driver:?}"));
        let cfg2 = write_config(&d2, &p, &edits);
        seconds.push((name, d2.clone(), spawn_run(&d2, &cfg2, Some(5.0))));
    }
    let (mut lo, mut hi, mut n) = (f64::INFINITY, 0.0f64, 0);
    // The newest state, its phase and force taken into the band.
    let mut watch = |sub: &mut Subscriber<StateMsg>| {
        let m = sub.latest(monotonic_now_ns())?;
        assert_eq!(codes::phase_of(m.phase), Some(Phase::Adapt), "{m:?}");
        lo = lo.min(m.force[2]);
        hi = hi.max(m.force[2]);
        n += 1;
        Some(m.time_s)
    };
    let until = Instant::now() + Duration::from_secs(20);
    while seconds
        .iter_mut()
        .any(|(_, _, pr)| pr.0.try_wait().unwrap().is_none())
    {
        assert!(Instant::now() < until, "a second daemon still runs");
        watch(&mut sub);
        std::thread::sleep(Duration::from_millis(1));
    }
    for (name, d2, mut pr) in seconds {
        let code = pr.wait_for(Duration::from_secs(1)).code();
        let err = read(&d2, "stderr.txt");
        assert_eq!(code, Some(2), "{name}: {err}");
        assert!(
            err.contains(&format!("prefix {p:?}"))
                && err.contains("another controller commands this robot")
                && err.contains(&format!("(pid {})", first.0.id())),
            "{name}: {err}"
        );
        // Refused before it wrote anything.
        assert!(!d2.join("out").exists(), "{name}");
    }
    // The first presses on, in Adapt, for two more periods.
    let t_refused = wait_state(&mut sub, Duration::from_secs(5), |_| true).time_s;
    let end = Instant::now() + Duration::from_secs(20);
    loop {
        if watch(&mut sub).is_some_and(|t| t > t_refused + 2.6) {
            break;
        }
        assert!(Instant::now() < end, "the first daemon stopped");
        std::thread::sleep(Duration::from_millis(1));
    }
    eprintln!("the first daemon's force, {n} states around the refusals: {lo:.2}-{hi:.2} N");
    // In contact all along (a second controller replaying the skill in free
    // space would have lifted the tool), and not pushed hard.
    assert!(n > 100 && lo > 1.5 && hi < 15.0, "{n} states, {lo}-{hi} N");
    first.signal(libc::SIGTERM);
    let status = first.wait_for(Duration::from_secs(15));
    assert!(status.success(), "{status:?}\n{}", outputs(&dir));
    server.signal(libc::SIGTERM);
    assert!(server.wait_for(Duration::from_secs(10)).success());

    let sm = summary(&dir);
    assert_eq!(sm["hold_reason"], Value::Null, "{sm}");
    assert_eq!(sm["stopped_by"], "signal", "{sm}");
    // The defect: commanded by two daemons, the first's force RMS
    // went from 0.37 N to 1.35 N. Here the periods after the refusals are
    // no worse than the one before them (adaptation goes on).
    let rms: Vec<f64> = sm["force"]["periods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["force_rms_error_n"].as_f64().unwrap())
        .collect();
    eprintln!("the first daemon's force RMS per period: {rms:.3?}");
    assert!(rms.len() >= 3, "{}", sm["force"]);
    let before = rms[0];
    assert!(
        rms[rms.len() - 1] <= before + 0.2 && rms[rms.len() - 1] < 2.0,
        "{rms:?}"
    );
    // The server heard the first daemon alone.
    let ss: Value = serde_json::from_str(read(&dir, "server-stdout.txt").trim()).unwrap();
    let received = ss["commands_received"].as_u64().unwrap();
    let sent = sm["robot_commands_published"].as_u64().unwrap();
    assert!(
        received <= sent,
        "server received {received}, daemon sent {sent}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Waits for a robot state (the newest).
fn wait_robot_state(states: &mut Subscriber<RobotStateMsg>, what: &str) -> RobotStateMsg {
    let end = Instant::now() + Duration::from_secs(20);
    loop {
        if let Some(m) = states.latest(monotonic_now_ns()) {
            return m;
        }
        assert!(Instant::now() < end, "no state from {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A second sim-server on a prefix is refused (exit 2) naming the prefix and
/// the first server's pid, and the robot's states keep coming from the
/// first alone. A server that crashed (SIGKILL) does not keep the prefix: a
/// new one starts, and SIGQUIT ends it like SIGTERM, with its summary.
#[test]
fn a_second_sim_server_on_a_prefix_is_refused() {
    let _one = exclusive();
    let dir = scratch(TAG, "server");
    let p = prefix(TAG, "server");
    let mut first = spawn_server(&dir, "first", &p, None);
    let t = Transport::new(
        &format!("test-daemon-{TAG}-server-{}", std::process::id()),
        TransportConfig::with_prefix(p.clone()),
    )
    .unwrap();
    let mut states = t.subscriber::<RobotStateMsg>(u64::MAX / 2).unwrap();
    wait_robot_state(&mut states, "the first server");

    let mut second = spawn_server(&dir, "second", &p, Some(5.0));
    let code = second.wait_for(Duration::from_secs(20)).code();
    let err = read(&dir, "second-stderr.txt");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains(&format!("prefix {p:?}"))
            && err.contains("another driver serves this robot")
            && err.contains(&format!("(pid {})", first.0.id())),
        "{err}"
    );
    assert!(read(&dir, "second-stdout.txt").trim().is_empty());

    // One driver's states, in sequence, still coming.
    let mut last = wait_robot_state(&mut states, "the first server").sequence;
    for _ in 0..5 {
        std::thread::sleep(Duration::from_millis(50));
        let m = wait_robot_state(&mut states, "the first server");
        assert!(m.sequence > last, "{} after {last}", m.sequence);
        last = m.sequence;
    }

    // Crashed: its slot is no lock-out.
    first.0.kill().unwrap();
    first.0.wait().unwrap();
    let mut third = spawn_server(&dir, "third", &p, None);
    // Its states: a sequence from 0 again (the dead one's last samples may
    // come first).
    let end = Instant::now() + Duration::from_secs(20);
    while wait_robot_state(&mut states, "the server after the crash").sequence >= last {
        assert!(Instant::now() < end, "no state from the new server");
    }
    third.signal(libc::SIGQUIT);
    let status = third.wait_for(Duration::from_secs(10));
    assert!(
        status.success(),
        "{status:?}: {}",
        read(&dir, "third-stderr.txt")
    );
    let ss: Value = serde_json::from_str(read(&dir, "third-stdout.txt").trim()).unwrap();
    assert!(ss["states_published"].as_u64().unwrap() > 0, "{ss}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A daemon on the built-in simulator claims its prefix and its output
/// directory: a second daemon on either, and `perimo wipe` into that
/// directory, are refused (exit 2) without disturbing it. SIGHUP then ends
/// it like SIGTERM: exit 0, a summary, a finished MCAP log.
#[test]
fn a_second_process_on_an_out_dir_or_a_sim_daemons_prefix_is_refused_and_sighup_ends_the_run() {
    let _one = exclusive();
    let dir = scratch(TAG, "outdir");
    let p = prefix(TAG, "outdir");
    let cfg = write_config(&dir, &p, &[]);
    let (_t, mut sub) = state_subscriber(TAG, "outdir", &p);
    let mut first = spawn_run(&dir, &cfg, None);
    wait_state(&mut sub, Duration::from_secs(20), |m| m.time_s > 0.5);
    let pid = first.0.id();

    // The same out_dir, another prefix.
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    let out = dir.join("out");
    let cfg2 = write_config(
        &other,
        &prefix(TAG, "outdir-2"),
        &[(
            "out_dir",
            format!("out_dir = {:?}", out.display().to_string()),
        )],
    );
    let (code, err) = run_to_end(&cfg2, 2.0);
    assert_eq!(code, 2, "{err}");
    let in_use =
        format!("output directory in use by another running process, pid {pid} (perimo run)");
    assert!(
        err.contains(&in_use) && err.contains(&out.display().to_string()),
        "{err}"
    );
    // perimo wipe into it.
    let (code, err) = perimo(
        &[
            "wipe",
            "--quiet",
            "--periods",
            "1",
            "--coach",
            "none",
            "--out",
        ],
        &[&out],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(&in_use), "{err}");
    // The same prefix (built-in simulator both), another out_dir.
    let third = dir.join("third");
    std::fs::create_dir_all(&third).unwrap();
    let (code, err) = run_to_end(&write_config(&third, &p, &[]), 2.0);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("another controller commands this robot")
            && err.contains(&format!("pid {pid}")),
        "{err}"
    );

    // The first runs on; SIGHUP ends it like SIGTERM.
    let before = wait_state(&mut sub, Duration::from_secs(5), |_| true);
    wait_state(&mut sub, Duration::from_secs(5), |m| {
        m.time_s > before.time_s + 0.3
    });
    first.signal(libc::SIGHUP);
    let status = first.wait_for(Duration::from_secs(15));
    assert!(status.success(), "{status:?}\n{}", outputs(&dir));
    let sm = summary(&dir);
    assert_eq!(sm["stopped_by"], "signal", "{sm}");
    assert_eq!(sm["hold_reason"], Value::Null, "{sm}");
    let cols = perimo_log::reader::read_columns(&out.join("run.mcap")).unwrap();
    assert!(cols.contains_key("/force"), "{:?}", cols.keys());
    let (topics, _) = read_mcap(&out.join("run.mcap"));
    assert!(
        topics.get("/force").copied().unwrap_or(0) > 10,
        "{topics:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// An output directory that holds a finished run is refused, by `perimo
/// run` and `perimo wipe`, saying how to overwrite; `log.overwrite = true`
/// replaces the run.
#[test]
fn an_out_dir_with_a_finished_run_is_refused_unless_overwrite() {
    let _one = exclusive();
    let dir = scratch(TAG, "finished");
    let p = prefix(TAG, "finished");
    let cfg = write_config(&dir, &p, &[]);
    let (code, err) = run_to_end(&cfg, 1.0);
    assert_eq!(code, 0, "{err}");
    let out = dir.join("out");
    let first = std::fs::read(out.join("summary.json")).unwrap();

    let (code, err) = run_to_end(&cfg, 1.0);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("holds an earlier run (run.mcap, summary.json)")
            && err.contains("set log.overwrite = true"),
        "{err}"
    );
    let (code, err) = perimo(
        &[
            "wipe",
            "--quiet",
            "--periods",
            "1",
            "--coach",
            "none",
            "--out",
        ],
        &[&out],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("pass --overwrite"), "{err}");
    // Untouched.
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), first);
    read_mcap(&out.join("run.mcap"));

    let cfg = write_config(&dir, &p, &[("overwrite", "overwrite = true".into())]);
    let (code, err) = run_to_end(&cfg, 1.0);
    assert_eq!(code, 0, "{err}");
    assert_ne!(std::fs::read(out.join("summary.json")).unwrap(), first);
    read_mcap(&out.join("run.mcap"));
    let _ = std::fs::remove_dir_all(&dir);
}
