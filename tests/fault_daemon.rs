//! Process faults around `perimo run` on the built-in simulator, over real
//! iceoryx2 shared memory:
//!
//! - the coach's gesture publisher is killed (SIGKILL) while it coaches: the
//!   daemon drops the stale gesture (older than `gesture_max_age_ms`), stops
//!   coaching after `coach_release_s`, keeps wiping, and takes a new
//!   publisher's gestures later;
//! - the daemon itself is killed (SIGKILL) during a run: the skill file saved
//!   by the previous run is intact, and the MCAP log is readable up to its
//!   last written chunk;
//! - a process saving skills is killed at random moments: the skill file is
//!   always one whole skill (saves are atomic).
//!
//! (A robot driver that stops answering is `tests/daemon_external.rs`.)
//!
//! The child processes are this test binary re-executed with
//! `--exact <child> --ignored` and an environment variable.

use perimo_adapt::GestureKind;
use perimo_controller::Phase;
use perimo_dmp::Skill;
use perimo_ipc::msg::{GestureMsg, StateMsg, codes, monotonic_now_ns};
use perimo_ipc::transport::{Subscriber, Transport, TransportConfig};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::support::*;

/// Names this test crate in scratch directories and service prefixes.
const TAG: &str = "fault";

const GESTURE_PREFIX: &str = "PERIMO_FAULT_GESTURE_PREFIX";
const SAVER_PATH: &str = "PERIMO_FAULT_SKILL_PATH";

/// Child: publishes an open-hand gesture at 100 Hz until killed.
#[test]
#[ignore = "a child process of gesture_publisher_killed_mid_session"]
fn child_gesture_publisher() {
    let Ok(prefix) = std::env::var(GESTURE_PREFIX) else {
        return;
    };
    let t = Transport::new(
        &format!("fault-gesture-child-{}", std::process::id()),
        TransportConfig::with_prefix(prefix),
    )
    .unwrap();
    let mut publisher = t.publisher::<GestureMsg>().unwrap();
    let mut announced = false;
    loop {
        let g = GestureMsg {
            gesture: codes::gesture(GestureKind::OpenHand),
            timestamp_ns: monotonic_now_ns(),
            left_wrist: [0.8, 0.0, 0.2],
            ..GestureMsg::default()
        };
        publisher.publish(&g).unwrap();
        if !announced {
            println!("PUBLISHING");
            announced = true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Child: saves two different skills to one path, alternately, until killed.
#[test]
#[ignore = "a child process of a_killed_skill_save_leaves_a_whole_file"]
fn child_skill_saver() {
    let Ok(path) = std::env::var(SAVER_PATH) else {
        return;
    };
    let (a, b) = two_skills();
    a.save(&path).unwrap();
    println!("SAVING");
    loop {
        a.save(&path).unwrap();
        b.save(&path).unwrap();
    }
}

/// Two valid skills that differ everywhere (a big one: a save takes a while).
fn two_skills() -> (Skill, Skill) {
    let cfg = perimo_dmp::DmpConfig::new(3, 200);
    let mut dmp = perimo_dmp::PeriodicDmp::new(cfg, 5.0).unwrap();
    for (i, w) in dmp.weights_mut().iter_mut().enumerate() {
        *w = (i as f64 * 0.37).sin();
    }
    let a = Skill::from_dmp(&dmp);
    for w in dmp.weights_mut().iter_mut() {
        *w = -*w - 1.0;
    }
    let _ = dmp.set_frequency_immediate(4.0);
    let b = Skill::from_dmp(&dmp);
    assert_ne!(a, b);
    (a, b)
}

fn spawn_child(name: &str, env: (&str, &str)) -> (Proc, BufReader<std::process::ChildStdout>) {
    let mut c: Child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            // The test's name in the merged binary (tests/processes.rs).
            &format!("fault_daemon::{name}"),
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(env.0, env.1)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .stdin(Stdio::null())
        .spawn()
        .unwrap();
    let out = BufReader::new(c.stdout.take().unwrap());
    (Proc(c), out)
}

/// Reads the child's output until `word`.
fn wait_word(out: &mut BufReader<std::process::ChildStdout>, word: &str) {
    let mut line = String::new();
    loop {
        line.clear();
        assert!(
            out.read_line(&mut line).unwrap() > 0,
            "the child exited before {word}"
        );
        if line.contains(word) {
            return;
        }
    }
}

fn phase_of(m: &StateMsg) -> Option<Phase> {
    codes::phase_of(m.phase)
}

/// Polls `sub` until `pred` holds; returns the message and when it was seen.
fn wait_state(
    sub: &mut Subscriber<StateMsg>,
    timeout: Duration,
    what: &str,
    pred: impl Fn(&StateMsg) -> bool,
) -> (StateMsg, Instant) {
    let end = Instant::now() + timeout;
    loop {
        if let Some(m) = sub.latest(monotonic_now_ns())
            && pred(&m)
        {
            return (m, Instant::now());
        }
        assert!(Instant::now() < end, "{what}: not within {timeout:?}");
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Learns a skill with a free-running daemon (30 s of controller time, a
/// few seconds of wall time) and returns its path.
fn learn_skill(dir: &Path, test: &str) -> PathBuf {
    let p = prefix(TAG, &format!("{test}-learn"));
    let learn_dir = dir.join("learn");
    std::fs::create_dir_all(&learn_dir).unwrap();
    let cfg = write_config(&learn_dir, &p, &[]);
    let mut c = Command::new(BIN);
    c.args([
        "run",
        "--quiet",
        "--free-run",
        "--duration",
        "30",
        "--config",
    ])
    .arg(&cfg)
    .stdout(Stdio::null())
    .stderr(Stdio::null())
    .stdin(Stdio::null());
    let status = Proc(c.spawn().unwrap()).wait_for(Duration::from_secs(120));
    assert!(status.success(), "{status:?}");
    let sm = summary(&learn_dir);
    assert_eq!(sm["skill_learned"], true, "{sm}");
    assert_eq!(sm["stopped_by"], "duration", "{sm}");
    learn_dir.join("skill.json")
}

#[test]
fn gesture_publisher_killed_mid_session() {
    let _group = group(TAG);
    let dir = scratch(TAG, "gesture-kill");
    let skill = learn_skill(&dir, "gesture-kill");
    let p = prefix(TAG, "gesture-kill");
    let load = format!("load = {:?}", skill.display().to_string());
    let cfg = write_config(&dir, &p, &[("save", load)]);
    let daemon_cfg = perimo_runtime::config::DaemonConfig::load(&cfg).unwrap();
    let max_age = Duration::from_secs_f64(daemon_cfg.transport.gesture_max_age_ms / 1e3);
    let release = Duration::from_secs_f64(daemon_cfg.controller.coach_release_s);
    let (_t, mut sub) = state_subscriber(TAG, "gesture-kill", &p);
    let mut run = spawn_run(&dir, &cfg, None);
    wait_state(&mut sub, Duration::from_secs(30), "adapt", |m| {
        phase_of(m) == Some(Phase::Adapt)
    });

    // 1. A coach gestures: the daemon coaches.
    let (mut coach, mut out) = spawn_child("child_gesture_publisher", (GESTURE_PREFIX, &p));
    wait_word(&mut out, "PUBLISHING");
    wait_state(&mut sub, Duration::from_secs(5), "coach", |m| {
        phase_of(m) == Some(Phase::Coach)
    });
    std::thread::sleep(Duration::from_millis(500));
    let (m, _) = wait_state(&mut sub, Duration::from_secs(1), "state", |_| true);
    assert_eq!(phase_of(&m), Some(Phase::Coach));

    // 2. The coach's process dies mid-gesture.
    coach.0.kill().unwrap();
    coach.0.wait().unwrap();
    let killed = Instant::now();
    let (m, back) = wait_state(&mut sub, Duration::from_secs(5), "adapt again", |m| {
        phase_of(m) != Some(Phase::Coach)
    });
    assert_eq!(
        phase_of(&m),
        Some(Phase::Adapt),
        "after the coach died the daemon wipes on"
    );
    // The last gesture goes stale after gesture_max_age_ms, coaching ends
    // coach_release_s later (plus scheduling on a loaded machine).
    let after = back - killed;
    assert!(
        after >= release && after < max_age + release + Duration::from_millis(500),
        "coaching ended {after:?} after the kill (max age {max_age:?}, release {release:?})"
    );
    // It keeps wiping, uncoached, in contact: periods go on.
    let p0 = m.period_index;
    let t0 = m.time_s;
    let period = std::f64::consts::TAU / m.omega;
    std::thread::sleep(Duration::from_secs_f64(2.5 * period));
    let (m, _) = wait_state(&mut sub, Duration::from_secs(1), "state", |_| true);
    assert_eq!(phase_of(&m), Some(Phase::Adapt));
    assert!(m.time_s > t0 + 2.0 * period);
    assert!(m.period_index >= p0 + 2, "{} -> {}", p0, m.period_index);

    // 3. A new coach process: its gestures are taken.
    let (mut coach2, mut out2) = spawn_child("child_gesture_publisher", (GESTURE_PREFIX, &p));
    wait_word(&mut out2, "PUBLISHING");
    wait_state(&mut sub, Duration::from_secs(5), "coach again", |m| {
        phase_of(m) == Some(Phase::Coach)
    });
    coach2.0.kill().unwrap();
    coach2.0.wait().unwrap();
    wait_state(&mut sub, Duration::from_secs(5), "adapt at last", |m| {
        phase_of(m) == Some(Phase::Adapt)
    });

    run.signal(libc::SIGTERM);
    let status = run.wait_for(Duration::from_secs(15));
    assert!(status.success(), "{status:?}\n{}", outputs(&dir));
    let sm = summary(&dir);
    assert_eq!(sm["hold_reason"], serde_json::Value::Null, "{sm}");
    assert_eq!(sm["final_phase"], "adapt", "{sm}");
    // Two coaching sessions at 100 Hz (fewer when this machine is loaded).
    assert!(sm["gestures_received"].as_u64().unwrap() >= 10, "{sm}");
    let phases: Vec<&str> = sm["transitions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t[2].as_str().unwrap())
        .collect();
    assert_eq!(
        phases.iter().filter(|p| **p == "coach").count(),
        2,
        "{phases:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_killed_daemon_leaves_the_saved_skill_intact_and_a_readable_log() {
    let _group = group(TAG);
    let dir = scratch(TAG, "daemon-kill");
    let learned = learn_skill(&dir, "daemon-kill");
    // The skill this run loads is also where it would save: a crash must
    // not damage it.
    let skill = dir.join("skill.json");
    std::fs::copy(&learned, &skill).unwrap();
    let before = std::fs::read(&skill).unwrap();
    let p = prefix(TAG, "daemon-kill");
    let s = skill.display().to_string();
    let cfg = write_config(&dir, &p, &[("save", format!("load = {s:?}\nsave = {s:?}"))]);
    let (_t, mut sub) = state_subscriber(TAG, "daemon-kill", &p);
    let mut run = spawn_run(&dir, &cfg, None);
    wait_state(&mut sub, Duration::from_secs(30), "adapt", |m| {
        phase_of(m) == Some(Phase::Adapt) && m.time_s > 4.0
    });
    let (last, _) = wait_state(&mut sub, Duration::from_secs(1), "state", |_| true);
    run.0.kill().unwrap(); // SIGKILL: no shutdown, no finish, no save
    run.0.wait().unwrap();

    // The skill file: byte for byte what was there, and it loads.
    assert_eq!(std::fs::read(&skill).unwrap(), before);
    Skill::load(&skill).unwrap();
    assert!(
        !dir.join("out/summary.json").exists(),
        "a killed daemon writes no summary"
    );

    // The log: no summary section, but every closed chunk reads, in order.
    let buf = std::fs::read(dir.join("out/run.mcap")).unwrap();
    assert!(
        !matches!(mcap::read::Summary::read(&buf), Ok(Some(_))),
        "an unfinished file has no summary"
    );
    let stream =
        mcap::MessageStream::new_with_options(&buf, mcap::read::Options::IgnoreEndMagic.into())
            .unwrap();
    let mut first = None;
    let mut prev = 0u64;
    let mut forces = 0u64;
    for m in stream {
        let Ok(m) = m else { break };
        assert!(
            m.log_time >= prev || m.channel.topic == "/log",
            "out of order"
        );
        if m.channel.topic != "/log" {
            prev = m.log_time;
        }
        first.get_or_insert(m.log_time);
        if m.channel.topic == "/force" {
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            assert!(v["measured"][2].as_f64().unwrap().is_finite());
            forces += 1;
        }
    }
    let span_s = (prev - first.expect("no message survived")) as f64 * 1e-9;
    // Chunks close every 0.5 s of log time; the logger thread drains every
    // 20 ms: at most about 0.6 s of the run is lost.
    assert!(
        span_s > last.time_s - 1.0,
        "the log covers {span_s} s of a run killed at {} s",
        last.time_s
    );
    // /force every 4th cycle at 500 Hz.
    assert!(
        forces as f64 >= (span_s - 0.1) * 125.0,
        "{forces} /force messages over {span_s} s"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_killed_skill_save_leaves_a_whole_file() {
    let _group = group(TAG);
    let dir = scratch(TAG, "save-kill");
    let path = dir.join("skill.json");
    let (a, b) = two_skills();
    let mut seen = [0u32; 2];
    for round in 0..12u64 {
        let (mut child, mut out) =
            spawn_child("child_skill_saver", (SAVER_PATH, path.to_str().unwrap()));
        wait_word(&mut out, "SAVING");
        // Kill at a different moment of the save loop each round.
        std::thread::sleep(Duration::from_micros(1_000 + round * 1_777));
        child.0.kill().unwrap();
        child.0.wait().unwrap();
        let s = Skill::load(&path).unwrap_or_else(|e| panic!("round {round}: {e}"));
        if s == a {
            seen[0] += 1;
        } else if s == b {
            seen[1] += 1;
        } else {
            panic!("round {round}: a skill that was never saved");
        }
    }
    assert_eq!(seen[0] + seen[1], 12);
    let _ = std::fs::remove_dir_all(&dir);
}
