//! Soak test: `perimo run` on the built-in simulator at 1 kHz, free-running
//! (`--free-run`: the loop does not sleep, the controller clock advances
//! 1 ms per cycle), with a coach's gestures published at 1 kHz (wall
//! clock) over shared memory the whole time. It learns from the built-in
//! demonstrator, then wipes.
//!
//! Asserted bounds (measured figures are in SAFETY.md):
//! - memory: the daemon's resident set (`/proc/<pid>/statm`) once warmed up
//!   (a quarter into the run) grows by at most [`RSS_GROWTH_BYTES`] to the
//!   end;
//! - deadline misses (free-running: cycles whose work alone took longer
//!   than the 1 ms period) at most [`MISS_FRACTION`] of the cycles;
//! - queue drops: no log record dropped beyond [`LOG_DROP_FRACTION`] of
//!   those pushed, no state message dropped, no gesture dropped by the
//!   publisher, at least [`GESTURE_TAKEN_FRACTION`] of those published
//!   taken by the daemon, and the gestures it uses fresh (99th percentile of
//!   the age at use under [`GESTURE_AGE_P99_US`], the largest under
//!   `gesture_max_age_ms`);
//! - and the run itself: every cycle run, no hold, still wiping at the end.
//!
//! CI runs 2 minutes of controller time; the full hour is opt-in:
//! `cargo test --release --test soak -- --ignored`.

use perimo_adapt::GestureKind;
use perimo_ipc::msg::{GestureMsg, codes, monotonic_now_ns};
use perimo_ipc::transport::{Transport, TransportConfig};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::support::*;

/// Names this test crate in scratch directories and service prefixes.
const TAG: &str = "soak";

/// Largest growth of the resident set from a quarter into the run to its
/// end, bytes.
const RSS_GROWTH_BYTES: u64 = 8 << 20;
/// Largest fraction of cycles whose work took longer than the period.
const MISS_FRACTION: f64 = 0.02;
/// Largest fraction of log records dropped by the full queue.
const LOG_DROP_FRACTION: f64 = 0.01;
/// Smallest fraction of the published gestures the daemon takes (it takes
/// the newest per cycle: when the loop is descheduled for a few
/// milliseconds on a loaded machine, the older ones are superseded).
const GESTURE_TAKEN_FRACTION: f64 = 0.25;
/// Largest 99th percentile of a gesture's age when the controller uses it, µs.
const GESTURE_AGE_P99_US: f64 = 20_000.0;

fn rss_bytes(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/statm")).ok()?;
    let pages: u64 = s.split_whitespace().nth(1)?.parse().ok()?;
    // SAFETY: sysconf has no preconditions.
    let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) } as u64;
    Some(pages * page)
}

/// Runs the soak for `controller_s` seconds of controller time and checks
/// the bounds; prints the figures.
fn soak(test: &str, controller_s: f64) {
    let dir = scratch(TAG, test);
    let p = prefix(TAG, test);
    let cfg = write_config(&dir, &p, &[("rate_hz", "rate_hz = 1000.0".into())]);
    let (_t, mut states) = state_subscriber(TAG, test, &p);
    let mut c = std::process::Command::new(BIN);
    c.args(["run", "--quiet", "--free-run", "--duration"])
        .arg(controller_s.to_string())
        .arg("--config")
        .arg(&cfg)
        .stdout(std::fs::File::create(dir.join("stdout.txt")).unwrap())
        .stderr(std::fs::File::create(dir.join("stderr.txt")).unwrap())
        .stdin(std::process::Stdio::null());
    let wall = Instant::now();
    let mut run = Proc(c.spawn().unwrap());
    let pid = run.0.id();
    // The coach starts once the daemon runs (its subscriber exists).
    let end = Instant::now() + Duration::from_secs(60);
    while states.latest(monotonic_now_ns()).is_none() {
        assert!(Instant::now() < end, "no daemon state");
        std::thread::sleep(Duration::from_millis(5));
    }
    let stop = Arc::new(AtomicBool::new(false));
    let coach = {
        let stop = stop.clone();
        let p = p.clone();
        std::thread::spawn(move || {
            let t = Transport::new(
                &format!("test-soak-coach-{}", std::process::id()),
                TransportConfig::with_prefix(p),
            )
            .unwrap();
            let mut publisher = t.publisher::<GestureMsg>().unwrap();
            let mut next = Instant::now();
            while !stop.load(Ordering::Relaxed) {
                // Hands seen and no gesture recognised: valid messages
                // that the controller takes every cycle and that do not
                // coach (`none` gives no coupling, whatever the hands; the
                // forearms are left unresolved, wrist = elbow, as well).
                let g = GestureMsg {
                    gesture: codes::gesture(GestureKind::None),
                    timestamp_ns: monotonic_now_ns(),
                    left_wrist: [0.8, 0.2, 0.3],
                    left_elbow: [0.8, 0.2, 0.3],
                    right_wrist: [0.8, -0.2, 0.3],
                    right_elbow: [0.8, -0.2, 0.3],
                    ..GestureMsg::default()
                };
                let _ = publisher.publish(&g);
                next += Duration::from_millis(1);
                if let Some(d) = next.checked_duration_since(Instant::now()) {
                    std::thread::sleep(d);
                }
            }
            publisher.counters()
        })
    };
    // Memory samples while it runs.
    let mut rss: Vec<(f64, u64)> = Vec::new();
    let status = loop {
        if let Some(s) = run.0.try_wait().unwrap() {
            break s;
        }
        if let Some(b) = rss_bytes(pid) {
            rss.push((wall.elapsed().as_secs_f64(), b));
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    stop.store(true, Ordering::Relaxed);
    let published = coach.join().unwrap();
    let wall_s = wall.elapsed().as_secs_f64();
    assert!(status.success(), "{status:?}\n{}", outputs(&dir));
    let sm = summary(&dir);

    let cycles = sm["cycles"].as_u64().unwrap();
    let misses = sm["deadline_misses"].as_u64().unwrap();
    let log_dropped = sm["log_records_dropped"].as_u64().unwrap();
    let log_messages = sm["log_messages"].as_u64().unwrap();
    let gestures = sm["gestures_received"].as_u64().unwrap();
    let age = &sm["gesture_age_at_use"];
    assert!(rss.len() >= 4, "{} memory samples", rss.len());
    let warm = rss[rss.len() / 4].1;
    let last = rss.last().unwrap().1;
    let peak = rss.iter().map(|r| r.1).max().unwrap();
    let mib = |b: u64| b as f64 / (1 << 20) as f64;
    eprintln!(
        "soak {controller_s} s of controller time in {wall_s:.1} s wall: {cycles} cycles, \
         {misses} cycles over 1 ms (longest {:.0} us), RSS first {:.1} MiB, at 1/4 {:.1} MiB, \
         end {:.1} MiB, peak {:.1} MiB ({} samples); log {log_messages} messages, \
         {log_dropped} dropped; states dropped {}; gestures {} published, {} dropped, \
         {gestures} taken, age at use {age}; final phase {}, transitions {}",
        sm["max_cycle_us"].as_f64().unwrap(),
        mib(rss[0].1),
        mib(warm),
        mib(last),
        mib(peak),
        rss.len(),
        sm["states_dropped"],
        published.published,
        published.dropped,
        sm["final_phase"],
        sm["transitions"],
    );
    std::fs::write(dir.join("figures.json"), sm.to_string()).unwrap();

    assert_eq!(sm["stopped_by"], "duration", "{sm}");
    assert_eq!(cycles, (controller_s * 1000.0).round() as u64, "{sm}");
    assert_eq!(sm["controller_steps"], sm["cycles"]);
    assert_eq!(sm["hold_reason"], serde_json::Value::Null, "{sm}");
    assert_eq!(sm["skill_learned"], true, "{sm}");
    assert_eq!(sm["final_phase"], "adapt", "{sm}");
    assert!(
        last <= warm + RSS_GROWTH_BYTES,
        "RSS grew from {:.1} MiB to {:.1} MiB",
        mib(warm),
        mib(last)
    );
    assert!(
        (misses as f64) <= MISS_FRACTION * cycles as f64,
        "{misses} of {cycles} cycles over the period"
    );
    assert!(
        log_dropped as f64 <= LOG_DROP_FRACTION * (log_messages + log_dropped) as f64,
        "{log_dropped} log records dropped, {log_messages} written"
    );
    assert_eq!(published.dropped, 0);
    assert_eq!(sm["states_dropped"], 0, "{sm}");
    let max_age_us = perimo_runtime::config::DaemonConfig::load(&cfg)
        .unwrap()
        .transport
        .gesture_max_age_ms
        * 1e3;
    assert!(
        age["p99_us"].as_f64().unwrap() <= GESTURE_AGE_P99_US,
        "{age}"
    );
    assert!(age["max_us"].as_f64().unwrap() <= max_age_us, "{age}");
    assert!(
        gestures <= published.published
            && gestures as f64 >= GESTURE_TAKEN_FRACTION * published.published as f64,
        "{gestures} of {} gestures taken",
        published.published
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// CI: two minutes of controller time (learning takes the first ~20 s).
#[test]
fn soak_two_minutes() {
    let _group = group(TAG);
    soak("short", 120.0);
}

/// The full hour: `cargo test --release --test soak -- --ignored`.
#[test]
#[ignore = "an hour of controller time (minutes of wall time); run on demand"]
fn soak_one_hour() {
    let _group = group(TAG);
    let s = std::env::var("PERIMO_SOAK_S")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3600.0);
    soak("hour", s);
}
