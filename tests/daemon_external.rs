//! `perimo sim-server` and `perimo run` with `driver = "external"`: two real
//! processes talking over real iceoryx2 shared memory. The daemon receives
//! the server's robot states and the server the daemon's commands; killing
//! the server (SIGKILL) makes the daemon hold within `robot_timeout_ms`.
//!
//! Every test uses its own service prefix and output directory.

use perimo_controller::Phase;
use perimo_ipc::msg::{StateMsg, codes, monotonic_now_ns};
use perimo_ipc::transport::Subscriber;
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::support::*;

/// Names this test crate in scratch directories and service prefixes.
const TAG: &str = "ext";

/// The tests of this file run one at a time: each runs real-time processes
/// (a daemon and a server at 500 Hz), which must not compete for the cores.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn exclusive() -> (Group, std::sync::MutexGuard<'static, ()>) {
    let group = group(TAG);
    (
        group,
        ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner()),
    )
}

fn spawn_server(dir: &Path, prefix: &str) -> Proc {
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
    c.stdout(std::fs::File::create(dir.join("server-stdout.txt")).unwrap());
    c.stderr(std::fs::File::create(dir.join("server-stderr.txt")).unwrap());
    c.stdin(Stdio::null());
    Proc(c.spawn().unwrap())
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

#[test]
fn the_daemon_drives_a_sim_server_over_shared_memory() {
    let _one = exclusive();
    let dir = scratch(TAG, "drive");
    let p = prefix(TAG, "drive");
    // A generous timeout: this test is about the data flow, not the timeout.
    let cfg = write_config(
        &dir,
        &p,
        &[
            ("driver", "driver = \"external\"".into()),
            ("robot_timeout_ms", "robot_timeout_ms = 1000.0".into()),
        ],
    );
    let mut server = spawn_server(&dir, &p);
    let (_t, mut sub) = state_subscriber(TAG, "drive", &p);
    let mut run = spawn_run(&dir, &cfg, Some(4.0));
    // The daemon steps its controller only once it has a robot state.
    let s = wait_state(&mut sub, Duration::from_secs(20), |m| m.time_s > 0.5);
    assert_eq!(codes::phase_of(s.phase), Some(Phase::Demonstrate));
    // The tool position the daemon publishes is the server's: the LWR-4's
    // home pose above its wiping centre (0.55, 0, 0.15).
    let x = s.tool_position;
    assert!(
        (x[0] - 0.55).abs() < 0.2 && x[1].abs() < 0.2 && x[2] > 0.15,
        "{x:?}"
    );
    let status = run.wait_for(Duration::from_secs(30));
    assert!(status.success(), "{status:?}\n{}", outputs(&dir));
    server.signal(libc::SIGTERM);
    let status = server.wait_for(Duration::from_secs(10));
    assert!(status.success(), "{status:?}");

    let sm = summary(&dir);
    assert_eq!(sm["driver"], "external");
    assert_eq!(sm["hold_reason"], Value::Null, "{sm}");
    let states = sm["robot_states_received"].as_u64().unwrap();
    let commands = sm["robot_commands_published"].as_u64().unwrap();
    let steps = sm["controller_steps"].as_u64().unwrap();
    // 500 Hz on both sides for about 4 s: some 2000 each, fewer under load.
    assert!(states > 500, "{sm}");
    assert!(steps > 500 && commands >= steps, "{sm}");
    assert_eq!(sm["robot_states_rejected"], 0, "{sm}");

    let server_out = std::fs::read_to_string(dir.join("server-stdout.txt")).unwrap();
    let ss: Value =
        serde_json::from_str(server_out.trim()).unwrap_or_else(|e| panic!("{e}: {server_out}"));
    let received = ss["commands_received"].as_u64().unwrap();
    assert!(
        received > 500 && received <= commands,
        "server received {received}, daemon sent {commands}"
    );
    assert_eq!(ss["commands_wrong_mode"], 0);
    assert_eq!(ss["commands_rejected"], 0);
    assert!(ss["states_published"].as_u64().unwrap() >= states);

    // The log holds the server's joint states.
    let (topics, _) = read_mcap(&dir.join("out/run.mcap"));
    assert!(
        topics.get("/joint_states").copied().unwrap_or(0) > 100,
        "{topics:?}"
    );
    // Passed: remove the scratch files (kept when a test fails).
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn killing_the_sim_server_makes_the_daemon_hold_within_the_timeout() {
    let _one = exclusive();
    let dir = scratch(TAG, "kill");
    let p = prefix(TAG, "kill");
    let timeout_ms = 100.0;
    let cfg = write_config(
        &dir,
        &p,
        &[
            ("driver", "driver = \"external\"".into()),
            (
                "robot_timeout_ms",
                format!("robot_timeout_ms = {timeout_ms:.1}"),
            ),
        ],
    );
    let mut server = spawn_server(&dir, &p);
    let (_t, mut sub) = state_subscriber(TAG, "kill", &p);
    let mut run = spawn_run(&dir, &cfg, None);
    wait_state(&mut sub, Duration::from_secs(20), |m| {
        m.time_s > 1.0 && m.phase == codes::phase(Phase::Demonstrate)
    });
    // SIGKILL: the server cannot say goodbye.
    server.0.kill().unwrap();
    let killed = monotonic_now_ns();
    server.0.wait().unwrap();
    let hold = wait_state(&mut sub, Duration::from_secs(5), |m| {
        m.phase == codes::phase(Phase::Hold)
    });
    let after_ms = hold.timestamp_ns.saturating_sub(killed) as f64 / 1e6;
    // The last state arrived at most a few cycles before the kill; the hold
    // comes once it is robot_timeout_ms old (plus scheduling delays on a
    // loaded machine).
    assert!(
        after_ms > 0.5 * timeout_ms,
        "held {after_ms} ms after the kill, before the timeout"
    );
    assert!(
        after_ms < timeout_ms + 250.0,
        "held {after_ms} ms after the kill"
    );

    // The daemon keeps running (holding) until SIGTERM, then finishes cleanly.
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        run.0.try_wait().unwrap().is_none(),
        "the daemon exited on its own"
    );
    run.signal(libc::SIGTERM);
    let status = run.wait_for(Duration::from_secs(15));
    // Exit code 4: it ended holding for safety.
    assert_eq!(status.code(), Some(4), "{status:?}\n{}", outputs(&dir));
    let sm = summary(&dir);
    assert_eq!(sm["final_phase"], "hold");
    assert_eq!(sm["hold_reason"], "robot driver timed out");
    assert_eq!(sm["stopped_by"], "signal");
    let (_, logs) = read_mcap(&dir.join("out/run.mcap"));
    assert!(
        logs.iter()
            .any(|l| l == "phase demonstrate -> hold: robot driver timed out"),
        "{logs:?}"
    );
    // Held during the demonstration: the partial skill goes beside the target.
    assert!(!dir.join("skill.json").exists());
    perimo_dmp::Skill::load(dir.join("skill.json.partial")).unwrap();
    // Passed: remove the scratch files (kept when a test fails).
    let _ = std::fs::remove_dir_all(&dir);
}

/// The same wiping (LWR-4, 10° tilted table, 6 N, the same skill and seed)
/// driven by the daemon's built-in simulator and by `perimo sim-server`
/// over shared memory gives the same force figures within tolerance: the
/// external driver adds one cycle of transport delay and nothing else.
#[test]
fn the_sim_server_gives_the_metrics_of_the_built_in_simulator() {
    let _one = exclusive();
    let root = scratch(TAG, "same");
    let skill = learned_skill(&root);

    let run_with = |name: &str, external: bool| {
        let dir = root.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        let p = prefix(TAG, &format!("same-{name}"));
        let mut edits = vec![load_and_save(&skill, &dir)];
        if external {
            edits.push(("driver", "driver = \"external\"".into()));
            edits.push(("robot_timeout_ms", "robot_timeout_ms = 500.0".into()));
        }
        let cfg = write_config(&dir, &p, &edits);
        let server = external.then(|| spawn_server(&dir, &p));
        (dir, cfg, server)
    };
    let (dir_sim, cfg_sim, _) = run_with("builtin", false);
    let (dir_ext, cfg_ext, server) = run_with("external", true);
    // Both at once (each is a light real-time loop), 16 s: reproduce two
    // periods, find the table, then some ten periods of adaptation.
    let mut a = spawn_run(&dir_sim, &cfg_sim, Some(16.0));
    let mut b = spawn_run(&dir_ext, &cfg_ext, Some(16.0));
    assert!(
        a.wait_for(Duration::from_secs(60)).success(),
        "{}",
        outputs(&dir_sim)
    );
    assert!(
        b.wait_for(Duration::from_secs(60)).success(),
        "{}",
        outputs(&dir_ext)
    );
    let mut server = server.unwrap();
    server.signal(libc::SIGTERM);
    let _ = server.wait_for(Duration::from_secs(10));

    let sa = summary(&dir_sim);
    let sb = summary(&dir_ext);
    for s in [&sa, &sb] {
        assert_eq!(s["hold_reason"], Value::Null, "{s}");
        assert!(
            s["force"]["periods_completed"].as_u64().unwrap() >= 6,
            "{s}"
        );
    }
    // Over the last three periods (a real-time loop on a shared machine
    // sees some scheduling jitter; one period alone is noisier).
    let last3 = |s: &Value, k: &str| {
        let p = s["force"]["periods"].as_array().unwrap();
        p[p.len() - 3..]
            .iter()
            .map(|m| m[k].as_f64().unwrap())
            .sum::<f64>()
            / 3.0
    };
    for s in [&sa, &sb] {
        eprintln!(
            "{}: last 3 periods mean |F-F0| {:.3} N, RMS {:.3} N, contact {:.3}; {} deadline misses",
            s["driver"],
            last3(s, "force_mean_error_n"),
            last3(s, "force_rms_error_n"),
            last3(s, "contact_fraction"),
            s["deadline_misses"]
        );
        // The tolerances for the LWR-4 on the tilted table (the
        // scenario meets them faster than real time, tests/wipe_scenarios.rs),
        // with 0.1 N more for the real-time loop's jitter.
        assert!(last3(s, "force_mean_error_n") <= 0.6, "{}", s["force"]);
        assert!(last3(s, "force_rms_error_n") <= 1.0, "{}", s["force"]);
        assert!(last3(s, "contact_fraction") >= 0.99, "{}", s["force"]);
    }
    let d_mean = (last3(&sa, "force_mean_error_n") - last3(&sb, "force_mean_error_n")).abs();
    let d_rms = (last3(&sa, "force_rms_error_n") - last3(&sb, "force_rms_error_n")).abs();
    assert!(d_mean <= 0.3, "mean errors differ by {d_mean} N");
    assert!(d_rms <= 0.4, "RMS errors differ by {d_rms} N");
    let _ = std::fs::remove_dir_all(&root);
}

/// The config edit that loads `skill` and saves into `dir/skill.json`.
fn load_and_save(skill: &Path, dir: &Path) -> (&'static str, String) {
    (
        "save",
        format!(
            "load = {:?}\nsave = {:?}",
            skill.display().to_string(),
            dir.join("skill.json").display().to_string()
        ),
    )
}

/// A skill learned and adapted in-process (faster than real time) for the
/// LWR-4 on the 10° table, saved in `dir`.
fn learned_skill(dir: &Path) -> std::path::PathBuf {
    use perimo_runtime::SurfaceSpec;
    use perimo_runtime::wipe::{Scenario, run_scenario};
    let mut sc = Scenario::new(
        perimo_sim::RobotModel::KukaLwr4,
        SurfaceSpec::Tilted { degrees: 10.0 },
        perimo_adapt::Method::ChangeReference,
    );
    sc.periods = 3;
    let learned = run_scenario(&sc, None).unwrap();
    let skill = dir.join("learned.json");
    learned.skill.save(&skill).unwrap();
    skill
}

/// The daemon dies (SIGKILL) while the arm presses on the table: the
/// sim-server's watchdog stops the arm within `--watchdog-ms` (200 ms),
/// 1 cm above where the tool was, so the tool lifts off.
#[test]
fn the_sim_server_lifts_the_arm_off_when_the_daemon_dies() {
    let _one = exclusive();
    use perimo_ipc::msg::RobotStateMsg;
    use perimo_ipc::transport::{Transport, TransportConfig};
    let dir = scratch(TAG, "watchdog");
    let p = prefix(TAG, "watchdog");
    let skill = learned_skill(&dir);
    let cfg = write_config(
        &dir,
        &p,
        &[
            ("driver", "driver = \"external\"".into()),
            ("robot_timeout_ms", "robot_timeout_ms = 500.0".into()),
            load_and_save(&skill, &dir),
        ],
    );
    let mut server = spawn_server(&dir, &p);
    let (_t, mut sub) = state_subscriber(TAG, "watchdog", &p);
    let robot = Transport::new(
        &format!("perimo-test-watchdog-{}", std::process::id()),
        TransportConfig::with_prefix(p.clone()),
    )
    .unwrap();
    let mut robot_state = robot.subscriber::<RobotStateMsg>(u64::MAX / 2).unwrap();
    let mut run = spawn_run(&dir, &cfg, None);
    // Pressing: two seconds into adaptation.
    let s = wait_state(&mut sub, Duration::from_secs(40), |m| {
        m.phase == codes::phase(Phase::Adapt) && m.force[2] > 4.0
    });
    let t_adapt = s.time_s;
    wait_state(&mut sub, Duration::from_secs(20), |m| {
        m.time_s > t_adapt + 2.0
    });
    let before = robot_state.latest(monotonic_now_ns()).unwrap();
    assert!(
        before.wrench[2] > 3.0,
        "pressing with {:?} N",
        before.wrench
    );
    run.0.kill().unwrap();
    let killed = monotonic_now_ns();
    run.0.wait().unwrap();
    // After 200 ms without commands the server stops the arm 1 cm above
    // where the tool was: the tool lifts off.
    let mut lifted_after = None;
    let end = Instant::now() + Duration::from_secs(3);
    while Instant::now() < end {
        if let Some(m) = robot_state.latest(monotonic_now_ns())
            && m.tool_position[2] > before.tool_position[2] + 0.007
        {
            lifted_after = Some((m.timestamp_ns.saturating_sub(killed)) as f64 / 1e6);
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let ms = lifted_after.expect("the arm did not lift off after the daemon died");
    // Off the table the sensor reads its noise only (σ = 0.05 N): contact
    // points the solver had stopped using once kept their last impulses,
    // and the arm reported 1-3 N, 1 cm in the air.
    std::thread::sleep(Duration::from_millis(300));
    for _ in 0..10 {
        std::thread::sleep(Duration::from_millis(50));
        let m = robot_state.latest(monotonic_now_ns()).unwrap();
        assert!(
            m.tool_position[2] > before.tool_position[2] + 0.007,
            "the arm came down again: {:?}",
            m.tool_position
        );
        let f = m.wrench[..3].iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(f < 0.4, "{f} N on the lifted tool: {:?}", m.wrench);
    }
    assert!(ms > 150.0 && ms < 1500.0, "lifted {ms} ms after the kill");
    server.signal(libc::SIGTERM);
    assert!(server.wait_for(Duration::from_secs(10)).success());
    let out = std::fs::read_to_string(dir.join("server-stdout.txt")).unwrap();
    let ss: Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(ss["watchdog_holds"], 1, "{ss}");
    eprintln!("lifted off {ms:.0} ms after the daemon was killed");
    let _ = std::fs::remove_dir_all(&dir);
}
