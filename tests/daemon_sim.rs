//! `perimo run` on the built-in simulator, as a real process over real
//! shared memory: a run bounded by `--duration` (shorter than learning), a
//! run stopped by SIGINT, and a run that loads the skill the previous one
//! saved and so skips the demonstration. Each leaves a finished MCAP log, a
//! skill file that loads and a `summary.json`.
//!
//! Every test uses its own service prefix and output directory.

use perimo_controller::Phase;
use perimo_ipc::msg::{StateMsg, codes, monotonic_now_ns};
use perimo_ipc::transport::{Subscriber, Transport, TransportConfig};
use serde_json::Value;
use std::time::{Duration, Instant};

use crate::support::*;

/// Names this test crate in scratch directories and service prefixes.
const TAG: &str = "sim";

/// Waits for the first valid `StateMsg`.
fn first_state(sub: &mut Subscriber<StateMsg>, timeout: Duration) -> StateMsg {
    let end = Instant::now() + timeout;
    loop {
        if let Some(m) = sub.latest(monotonic_now_ns()) {
            return m;
        }
        assert!(Instant::now() < end, "no StateMsg within {timeout:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_run_shorter_than_learning_stops_cleanly_with_a_log_and_a_skill() {
    let _group = group(TAG);
    let dir = scratch(TAG, "duration");
    let p = prefix(TAG, "duration");
    let cfg = write_config(&dir, &p, &[]);
    let (_t, mut sub) = state_subscriber(TAG, "duration", &p);
    let mut run = spawn_run(&dir, &cfg, Some(3.0));
    // The daemon publishes its state every cycle while it learns.
    let s = first_state(&mut sub, Duration::from_secs(20));
    assert_eq!(codes::phase_of(s.phase), Some(Phase::Demonstrate));
    std::thread::sleep(Duration::from_millis(200));
    let s2 = first_state(&mut sub, Duration::from_secs(5));
    assert!(
        s2.time_s > s.time_s,
        "controller time advances: {} then {}",
        s.time_s,
        s2.time_s
    );
    let status = run.wait_for(Duration::from_secs(30));
    assert!(status.success(), "{status:?}\n{}", outputs(&dir));

    let sm = summary(&dir);
    assert_eq!(sm["stopped_by"], "duration");
    assert_eq!(
        sm["final_phase"], "demonstrate",
        "3 s is shorter than learning"
    );
    assert_eq!(sm["demo_source"], "simulator");
    assert_eq!(sm["skill_learned"], false);
    // 500 Hz for 3 s: 1500 cycles, fewer when the machine is loaded (missed
    // deadlines are skipped), never more.
    let cycles = sm["cycles"].as_u64().unwrap();
    assert!((500..=1502).contains(&cycles), "{cycles} cycles");
    assert_eq!(sm["controller_steps"], sm["cycles"]);
    assert!((sm["controller_time_s"].as_f64().unwrap() - cycles as f64 / 500.0).abs() < 0.01);
    // The demonstrator samples at 120 Hz from 0.5 s of controller time.
    let demo = sm["demo_samples"].as_u64().unwrap() as f64;
    let expected = (cycles as f64 / 500.0 - 0.5) * 120.0;
    assert!(
        (demo - expected).abs() <= 3.0,
        "{demo} samples, expected {expected}"
    );
    assert_eq!(sm["states_published"], sm["cycles"]);

    // The log: finished, and the dense topics every 4th cycle.
    let (topics, _) = read_mcap(&dir.join("out/run.mcap"));
    let force = topics.get("/force").copied().unwrap_or(0);
    assert_eq!(force, cycles / 4, "{topics:?}");
    for t in [
        "/tool/pose",
        "/tool/desired_pose",
        "/phase",
        "/joint_states",
        "/tf",
        "/adaptation",
    ] {
        assert_eq!(topics.get(t).copied(), Some(force), "{t}: {topics:?}");
    }
    assert_eq!(
        sm["log_messages"].as_u64().unwrap(),
        topics.values().sum::<u64>()
    );

    // The skill: still learning, so saved beside the target as
    // `skill.json.partial` (it must not overwrite a good skill), and loadable.
    assert_eq!(sm["skill_learned"], false);
    assert!(!dir.join("skill.json").exists());
    let skill = perimo_dmp::Skill::load(dir.join("skill.json.partial")).unwrap();
    assert_eq!(skill.dmp.dof, 3);
    // Passed: remove the scratch files (kept when a test fails).
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sigint_finishes_the_log_and_saves_a_skill_that_a_second_run_loads() {
    let _group = group(TAG);
    let dir = scratch(TAG, "sigint");
    let p = prefix(TAG, "sigint");
    let cfg = write_config(&dir, &p, &[]);
    let (_t, mut sub) = state_subscriber(TAG, "sigint", &p);
    let mut run = spawn_run(&dir, &cfg, None);
    first_state(&mut sub, Duration::from_secs(20));
    std::thread::sleep(Duration::from_millis(1500));
    run.signal(libc::SIGINT);
    let t0 = Instant::now();
    let status = run.wait_for(Duration::from_secs(15));
    assert!(status.success(), "{status:?}\n{}", outputs(&dir));
    assert!(
        t0.elapsed() < Duration::from_secs(5),
        "stopping took {:?}",
        t0.elapsed()
    );
    let sm = summary(&dir);
    assert_eq!(sm["stopped_by"], "signal");
    assert!(sm["demo_samples"].as_u64().unwrap() > 50, "{sm}");
    let (topics, _) = read_mcap(&dir.join("out/run.mcap"));
    assert!(
        topics.get("/force").copied().unwrap_or(0) > 100,
        "{topics:?}"
    );
    let stdout = std::fs::read_to_string(dir.join("stdout.txt")).unwrap();
    assert!(stdout.contains("stopped by signal"), "{stdout}");
    // Learned or not, the skill was saved (a partial one beside the target).
    let saved_path = if sm["skill_learned"] == true {
        dir.join("skill.json")
    } else {
        dir.join("skill.json.partial")
    };
    let saved = perimo_dmp::Skill::load(&saved_path).unwrap();

    // A second run loads that skill: no demonstration, the controller starts
    // by reproducing it.
    let dir2 = scratch(TAG, "sigint-load");
    let p2 = prefix(TAG, "sigint-load");
    let mut load = format!("load = {:?}", saved_path.display().to_string());
    let learned = saved
        .origin
        .as_ref()
        .expect("the daemon records the origin")
        .learned;
    assert_eq!(learned, sm["skill_learned"] == true, "{sm}");
    if !learned {
        // A partial skill is refused before the first step, unless allowed.
        let cfg2 = write_config(&dir2, &p2, &[("save", load.clone())]);
        let status = spawn_run(&dir2, &cfg2, Some(1.5)).wait_for(Duration::from_secs(30));
        assert_eq!(status.code(), Some(2), "{}", outputs(&dir2));
        assert!(
            outputs(&dir2).contains("did not finish"),
            "{}",
            outputs(&dir2)
        );
        load += "\nallow_foreign = true";
    }
    let cfg2 = write_config(&dir2, &p2, &[("save", load)]);
    let (_t2, mut sub2) = state_subscriber(TAG, "sigint-load", &p2);
    let mut run2 = spawn_run(&dir2, &cfg2, Some(1.5));
    let s = first_state(&mut sub2, Duration::from_secs(20));
    assert_eq!(codes::phase_of(s.phase), Some(Phase::Reproduce));
    // The frequency is the skill's.
    assert!(
        (s.omega - saved.frequency).abs() < 1e-9 * saved.frequency.abs().max(1.0),
        "{} vs {}",
        s.omega,
        saved.frequency
    );
    let status = run2.wait_for(Duration::from_secs(30));
    // A partial skill, allowed, may well end in a hold (exit 4): the
    // reason it is refused by default.
    let ok = status.success() || (!learned && status.code() == Some(4));
    assert!(ok, "{status:?}\n{}", outputs(&dir2));
    let sm2 = summary(&dir2);
    assert_eq!(sm2["demo_source"], "skill");
    assert_eq!(sm2["demo_samples"], 0);
    assert_eq!(sm2["skill_learned"], true); // loaded
    assert_eq!(
        sm2["skill_saved"],
        Value::Null,
        "this run has no skill.save"
    );
    for tr in sm2["transitions"].as_array().unwrap() {
        assert_ne!(tr[1], "demonstrate", "{tr}");
    }
    // Passed: remove the scratch files (kept when a test fails).
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&dir2);
}

#[test]
fn demonstration_and_coach_inputs_arrive_over_shared_memory() {
    let _group = group(TAG);
    use perimo_adapt::GestureKind;
    use perimo_ipc::msg::{DemoPoseMsg, GestureMsg, MarkersMsg, codes};
    let dir = scratch(TAG, "inputs");
    let p = prefix(TAG, "inputs");
    let cfg = write_config(&dir, &p, &[("source", "source = \"external\"".into())]);
    let t = Transport::new(
        &format!("test-daemon-sim-inputs-tx-{}", std::process::id()),
        TransportConfig::with_prefix(p.clone()),
    )
    .unwrap();
    let mut demo = t.publisher::<DemoPoseMsg>().unwrap();
    let mut gesture = t.publisher::<GestureMsg>().unwrap();
    let mut markers = t.publisher::<MarkersMsg>().unwrap();
    let (_t, mut sub) = state_subscriber(TAG, "inputs", &p);
    let mut run = spawn_run(&dir, &cfg, None);
    first_state(&mut sub, Duration::from_secs(20));
    // 2 s of a 0.8 Hz wipe at 120 Hz, with a gesture and markers at 30 Hz.
    let mut sent = 0u64;
    let start = Instant::now();
    let mut k = 0u64;
    while start.elapsed() < Duration::from_secs(2) {
        let now = monotonic_now_ns();
        let ts = k as f64 / 120.0;
        let y = 0.08 * (std::f64::consts::TAU * 0.8 * ts).sin();
        let m = DemoPoseMsg {
            timestamp_ns: now,
            sequence: k,
            position: [0.55, y, 0.18],
            ..DemoPoseMsg::default()
        };
        demo.publish(&m).unwrap();
        sent += 1;
        if k.is_multiple_of(4) {
            let g = GestureMsg {
                gesture: codes::gesture(GestureKind::OpenHand),
                timestamp_ns: now,
                left_wrist: [0.8, 0.0, 0.2],
                ..GestureMsg::default()
            };
            gesture.publish(&g).unwrap();
            let mut mk = MarkersMsg {
                count: 2,
                timestamp_ns: now,
                ..MarkersMsg::default()
            };
            mk.positions[0] = [0.55, 0.06, 0.18];
            mk.positions[1] = [0.55, 0.06, 0.15];
            markers.publish(&mk).unwrap();
        }
        k += 1;
        std::thread::sleep(Duration::from_micros(8333));
    }
    std::thread::sleep(Duration::from_millis(100));
    run.signal(libc::SIGTERM);
    let status = run.wait_for(Duration::from_secs(15));
    assert!(status.success(), "{status:?}\n{}", outputs(&dir));
    let sm = summary(&dir);
    assert_eq!(sm["demo_source"], "external");
    // Every sample is taken (the daemon polls at 500 Hz, the buffer holds 4):
    // allow a few lost to scheduling on a loaded machine.
    let got = sm["demo_samples"].as_u64().unwrap();
    assert!(
        got <= sent && got as f64 >= 0.9 * sent as f64,
        "{got} of {sent} samples"
    );
    let gestures = sm["gestures_received"].as_u64().unwrap();
    let mk = sm["markers_received"].as_u64().unwrap();
    let sent_g = sent.div_ceil(4);
    assert!(
        gestures <= sent_g && gestures as f64 >= 0.9 * sent_g as f64,
        "{gestures} of {sent_g} gestures"
    );
    assert!(
        mk <= sent_g && mk as f64 >= 0.9 * sent_g as f64,
        "{mk} of {sent_g} marker sets"
    );
    // Passed: remove the scratch files (kept when a test fails).
    let _ = std::fs::remove_dir_all(&dir);
}

/// `skill.save` cannot be written (a directory stands where the file
/// should be): the daemon still writes its summary, saves the skill to a
/// fallback file that the summary and stderr name, and exits with 5.
#[test]
fn an_unwritable_skill_path_leaves_a_recovered_skill_and_a_summary() {
    let _group = group(TAG);
    let dir = scratch(TAG, "unwritable");
    let p = prefix(TAG, "unwritable");
    let blocked = dir.join("blocked");
    std::fs::create_dir_all(blocked.join("skill.json.partial")).unwrap();
    std::fs::create_dir_all(blocked.join("skill.json")).unwrap();
    let save = format!(
        "save = {:?}",
        blocked.join("skill.json").display().to_string()
    );
    let cfg = write_config(&dir, &p, &[("save", save)]);
    let status = spawn_run(&dir, &cfg, Some(1.5)).wait_for(Duration::from_secs(30));
    assert_eq!(status.code(), Some(5), "{}", outputs(&dir));
    let sm = summary(&dir);
    let failures = sm["write_failures"].as_array().unwrap();
    assert_eq!(failures.len(), 1, "{sm}");
    let saved = sm["skill_saved"].as_str().expect("saved somewhere");
    assert!(!saved.starts_with(blocked.to_str().unwrap()), "{saved}");
    let skill = perimo_dmp::Skill::load(saved).unwrap();
    assert_eq!(skill.origin.unwrap().robot, "kuka-lwr4");
    assert!(outputs(&dir).contains(saved), "{}", outputs(&dir));
    let _ = std::fs::remove_file(saved);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A daemon on `extra`'s configuration in `dir` that gets `requests` (each
/// stamped when sent, 100 ms apart) on `{prefix}/coach/restore` once it
/// publishes a state in `phase`, and is stopped 300 ms later: its summary,
/// its stdout and the `source` of each `/coach` record of its log.
fn run_with_restores(
    test: &str,
    dir: &std::path::Path,
    extra: &[(&str, String)],
    phase: Phase,
    requests: &[perimo_ipc::msg::RestoreMsg],
) -> (Value, String, Vec<String>) {
    use perimo_ipc::msg::RestoreMsg;
    use perimo_log::reader::{Column, read_columns};
    let p = prefix(TAG, test);
    let cfg = write_config(dir, &p, extra);
    let t = Transport::new(
        &format!("test-daemon-sim-{test}-tx-{}", std::process::id()),
        TransportConfig::with_prefix(p.clone()),
    )
    .unwrap();
    let mut restore = t.publisher::<RestoreMsg>().unwrap();
    let (_t, mut sub) = state_subscriber(TAG, test, &p);
    let mut run = spawn_run(dir, &cfg, None);
    let s = first_state(&mut sub, Duration::from_secs(20));
    assert_eq!(codes::phase_of(s.phase), Some(phase));
    for m in requests {
        let stamped = RestoreMsg {
            timestamp_ns: monotonic_now_ns(),
            ..*m
        };
        restore.publish(&stamped).unwrap();
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(200));
    run.signal(libc::SIGTERM);
    assert!(
        run.wait_for(Duration::from_secs(15)).success(),
        "{}",
        outputs(dir)
    );
    let log = read_columns(&dir.join("out/run.mcap")).unwrap();
    let coach = log.get("/coach").expect("a /coach topic");
    let sources = match &coach.iter().find(|(k, _)| k == "source").unwrap().1 {
        Column::Texts(s) => s.clone(),
        _ => panic!("source is not text"),
    };
    let stdout = std::fs::read_to_string(dir.join("stdout.txt")).unwrap();
    (summary(dir), stdout, sources)
}

/// Fig. 10's return to the original pattern through the daemon: a message
/// on `{prefix}/coach/restore` is acted on once the skill runs (here a
/// loaded one, so from the first cycle), refused while the daemon is still
/// learning, and a malformed one is rejected; each is in `summary.json`
/// and on the log's `/coach` topic.
#[test]
fn a_restore_request_is_acted_on_logged_and_counted() {
    let _group = group(TAG);
    use perimo_dmp::{DmpConfig, Origin, PeriodicDmp, Skill};
    use perimo_ipc::msg::RestoreMsg;
    let request = RestoreMsg {
        sequence: 1,
        ..RestoreMsg::default()
    };
    // 1. Learning: nothing to restore yet.
    let dir = scratch(TAG, "restore-learning");
    let (sm, _, sources) = run_with_restores(
        "restore-learning",
        &dir,
        &[],
        Phase::Demonstrate,
        &[request],
    );
    assert_eq!(sm["restore_requests"], 1, "{sm}");
    assert_eq!(sm["restores_refused"], 1, "{sm}");
    assert_eq!(sm["restores"], serde_json::json!([]), "{sm}");
    assert_eq!(sources, ["restore-refused"]);

    // 2. A loaded skill runs from the first cycle: the request is acted on;
    // a message with non-zero padding is rejected and changes nothing.
    let dir2 = scratch(TAG, "restore-skill");
    let dmp = PeriodicDmp::new(DmpConfig::new(3, 40), 0.8 * std::f64::consts::TAU).unwrap();
    let mut skill = Skill::from_dmp(&dmp);
    skill.goal = vec![0.5, 0.0, 0.33];
    skill.start_y = skill.goal.clone();
    skill.origin = Some(Origin {
        robot: "kuka-lwr4".into(),
        space: "task".into(),
        learned: true,
    });
    let skill_path = dir2.join("resting.json");
    skill.save(&skill_path).unwrap();
    let load = format!("load = {:?}", skill_path.display().to_string());
    let malformed = RestoreMsg {
        reserved0: 7,
        ..RestoreMsg::default()
    };
    let (sm, stdout, sources) = run_with_restores(
        "restore-skill",
        &dir2,
        &[("save", load)],
        Phase::Reproduce,
        &[malformed, request],
    );
    assert_eq!(sm["restore_requests"], 1, "{sm}");
    assert_eq!(sm["restore_messages_rejected"], 1, "{sm}");
    assert_eq!(sm["restores_refused"], 0, "{sm}");
    let at = sm["restores"].as_array().unwrap();
    assert_eq!(at.len(), 1, "{sm}");
    let t_restore = at[0].as_f64().unwrap();
    assert!(
        t_restore > 0.0 && t_restore < sm["controller_time_s"].as_f64().unwrap(),
        "{sm}"
    );
    assert_eq!(sources, ["restore"]);
    assert!(
        stdout.contains("original pattern   1 restores (at "),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&dir2);
}
