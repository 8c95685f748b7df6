//! Helpers shared by the daemon's process tests: spawning `perimo run`,
//! scratch directories, unique service prefixes (each test module names
//! itself with its `TAG`), reading summaries and MCAP logs, and [`group`],
//! which keeps the real-time tests of one module from running beside
//! another module's.
#![allow(dead_code)]

use perimo_ipc::msg::StateMsg;
use perimo_ipc::transport::{Subscriber, Transport, TransportConfig};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

pub const BIN: &str = env!("CARGO_BIN_EXE_perimo");

/// A child process that is killed if the test fails before it exits.
pub struct Proc(pub Child);

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl Proc {
    pub fn wait_for(&mut self, timeout: Duration) -> ExitStatus {
        let end = Instant::now() + timeout;
        loop {
            if let Some(s) = self.0.try_wait().unwrap() {
                return s;
            }
            assert!(
                Instant::now() < end,
                "the process did not exit within {timeout:?}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn signal(&self, sig: i32) {
        // SAFETY: kill(2) on the pid of our own child, which has not been reaped.
        assert_eq!(unsafe { libc::kill(self.0.id() as i32, sig) }, 0);
    }
}

pub fn scratch(tag: &str, test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "perimo-daemon-{}-{}-{test}",
        tag,
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn prefix(tag: &str, test: &str) -> String {
    format!("perimo/test-daemon-{}-{}-{test}", tag, std::process::id())
}

/// The default configuration with the test's directory and prefix, the
/// built-in demonstrator after 0.5 s, and `extra` lines replaced (`key = …`
/// lines matched by their key, first occurrence).
pub fn write_config(dir: &Path, prefix: &str, extra: &[(&str, String)]) -> PathBuf {
    let mut edits: Vec<(&str, String)> = vec![
        (
            "out_dir",
            format!("out_dir = {:?}", dir.join("out").display().to_string()),
        ),
        (
            "save",
            format!("save = {:?}", dir.join("skill.json").display().to_string()),
        ),
        ("prefix", format!("prefix = {prefix:?}")),
        ("wait_s", "wait_s = 0.5".into()),
    ];
    for (k, v) in extra {
        edits.retain(|(e, _)| e != k);
        edits.push((k, v.clone()));
    }
    let mut text = String::new();
    let mut done = vec![false; edits.len()];
    for line in perimo_runtime::config::default_toml().lines() {
        let key = line.split('=').next().unwrap_or("").trim();
        match edits.iter().position(|(k, _)| *k == key) {
            Some(i) if !done[i] && !line.starts_with('#') => {
                text.push_str(&edits[i].1);
                done[i] = true;
            }
            _ => text.push_str(line),
        }
        text.push('\n');
    }
    assert!(done.iter().all(|d| *d), "every edit applied: {edits:?}");
    let path = dir.join("perimo.toml");
    std::fs::write(&path, text).unwrap();
    path
}

pub fn spawn_run(dir: &Path, config: &Path, duration: Option<f64>) -> Proc {
    let mut c = Command::new(BIN);
    c.arg("run").arg("--config").arg(config);
    if let Some(d) = duration {
        c.arg("--duration").arg(d.to_string());
    }
    c.stdout(std::fs::File::create(dir.join("stdout.txt")).unwrap());
    c.stderr(std::fs::File::create(dir.join("stderr.txt")).unwrap());
    c.stdin(Stdio::null());
    Proc(c.spawn().unwrap())
}

pub fn summary(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("out/summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

pub fn outputs(dir: &Path) -> String {
    let o = std::fs::read_to_string(dir.join("stdout.txt")).unwrap_or_default();
    let e = std::fs::read_to_string(dir.join("stderr.txt")).unwrap_or_default();
    format!("stdout:\n{o}\nstderr:\n{e}")
}

/// Messages per topic of a finished MCAP file (its summary must be there),
/// and the `/log` messages.
pub fn read_mcap(path: &Path) -> (BTreeMap<String, u64>, Vec<String>) {
    let buf = std::fs::read(path).unwrap();
    let summary = mcap::read::Summary::read(&buf)
        .unwrap()
        .expect("a finished file has a summary");
    let stats = summary.stats.expect("statistics");
    let mut topics = BTreeMap::new();
    let mut logs = Vec::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        let v: Value = serde_json::from_slice(&m.data).unwrap();
        if m.channel.topic == "/log" {
            logs.push(v["message"].as_str().unwrap_or_default().to_string());
        }
        *topics.entry(m.channel.topic.clone()).or_insert(0u64) += 1;
    }
    assert_eq!(topics.values().sum::<u64>(), stats.message_count);
    (topics, logs)
}

pub fn state_subscriber(tag: &str, test: &str, prefix: &str) -> (Transport, Subscriber<StateMsg>) {
    let t = Transport::new(
        &format!("test-daemon-{}-{test}-{}", tag, std::process::id()),
        TransportConfig::with_prefix(prefix),
    )
    .unwrap();
    let s = t.subscriber::<StateMsg>(1_000_000_000).unwrap();
    (t, s)
}

/// Which group of tests runs now, and how many of its tests.
static RUNNING: Mutex<(&str, usize)> = Mutex::new(("", 0));
static CHANGED: Condvar = Condvar::new();

/// Held while a test of a group runs.
pub struct Group;

/// Waits until no test of another group runs, then runs as one of `name`'s.
///
/// The real-time tests of a module (a daemon and a server at 500 Hz or
/// 1 kHz) were a test binary of their own, and so never competed with
/// another module's for the cores: with the modules in one binary, each test
/// takes its module's group (its `TAG`) first. Tests of the same group still
/// run side by side, as they did.
pub fn group(name: &'static str) -> Group {
    let mut running = RUNNING.lock().unwrap_or_else(|e| e.into_inner());
    while running.1 > 0 && running.0 != name {
        running = CHANGED.wait(running).unwrap_or_else(|e| e.into_inner());
    }
    *running = (name, running.1 + 1);
    Group
}

impl Drop for Group {
    fn drop(&mut self) {
        let mut running = RUNNING.lock().unwrap_or_else(|e| e.into_inner());
        running.1 -= 1;
        CHANGED.notify_all();
    }
}
