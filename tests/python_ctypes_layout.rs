//! The Python ctypes mirrors in `python/perimo/_msgs.py` have exactly the
//! Rust layouts, and a Python process using the PyPI `iceoryx2` package
//! publishes a ctypes struct that a Rust subscriber receives.
//!
//! Python is found as `$PERIMO_PYTHON` or `python3`. The interop test needs
//! the `iceoryx2` Python package in that interpreter
//! (`pip install iceoryx2==0.10.*`); without it, it says so and passes
//! vacuously — the layout test always runs when Python exists.

use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

use perimo_adapt::{GestureKind, Hand};
use perimo_controller::Phase;
use perimo_ipc::msg::*;
use perimo_ipc::transport::{Transport, TransportConfig};

fn python() -> String {
    std::env::var("PERIMO_PYTHON").unwrap_or_else(|_| "python3".to_owned())
}

fn msgs_py() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("python/perimo/_msgs.py")
}

/// Loads `_msgs.py` by path (not through the `perimo` package, whose
/// `__init__` needs the compiled extension).
fn prelude() -> String {
    format!(
        "import importlib.util, json, sys, time\n\
         spec = importlib.util.spec_from_file_location('perimo_msgs', {:?})\n\
         m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n",
        msgs_py().display().to_string()
    )
}

fn run_python(script: &str) -> Option<std::process::Output> {
    match Command::new(python()).arg("-c").arg(script).output() {
        Ok(out) => Some(out),
        Err(e) => {
            eprintln!("SKIPPED: cannot run {}: {e}", python());
            None
        }
    }
}

#[test]
fn python_ctypes_layouts_equal_the_rust_layouts() {
    let script = format!("{}print(json.dumps(m.layouts()))\n", prelude());
    let Some(out) = run_python(&script) else {
        return;
    };
    assert!(
        out.status.success(),
        "python failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let py: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rust = serde_json::to_value(layouts()).unwrap();
    assert_eq!(py, rust, "ctypes mirror differs from the Rust layout");
    // And the sizes the docs state.
    let sizes: Vec<_> = layouts().iter().map(|l| (l.name, l.size)).collect();
    assert_eq!(
        sizes,
        [
            ("GestureMsg", 144),
            ("MarkersMsg", 208),
            ("RestoreMsg", 24),
            ("DemoPoseMsg", 80),
            ("StateMsg", 144),
            ("RobotStateMsg", 240),
            ("RobotCommandMsg", 192),
        ]
    );
}

#[test]
fn python_iceoryx2_publisher_reaches_a_rust_subscriber() {
    let Some(probe) = run_python("import iceoryx2") else {
        return;
    };
    if !probe.status.success() {
        eprintln!(
            "SKIPPED: the Python iceoryx2 package is not installed in {}",
            python()
        );
        return;
    }
    let prefix = format!("perimo/test-py-{}", std::process::id());
    let t = Transport::new(
        &format!("py-rx-{}", std::process::id()),
        TransportConfig::with_prefix(prefix.clone()),
    )
    .unwrap();
    let mut sub = t.subscriber::<GestureMsg>(1_000_000_000).unwrap();
    let script = format!(
        "{}import iceoryx2 as iox2\n\
         node = iox2.NodeBuilder.new().signal_handling_mode(iox2.SignalHandlingMode.Disabled).create(iox2.ServiceType.Ipc)\n\
         service = node.service_builder(iox2.ServiceName.new(m.service_name(m.GestureMsg, {prefix:?}))).publish_subscribe(m.GestureMsg).open_or_create()\n\
         pub = service.publisher_builder().create()\n\
         for i in range(20):\n\
         \x20   msg = m.GestureMsg.new(gesture=m.GestureKind.TWO_FINGER_PULL, hand=m.Hand.RIGHT,\n\
         \x20       left_wrist=(0.1, 0.2, 0.3), right_wrist=(0.4, 0.5, 0.6), target=(0.7, 0.8, float(i)))\n\
         \x20   pub.send_copy(msg)\n\
         \x20   time.sleep(0.02)\n",
        prelude()
    );
    let child = Command::new(python())
        .arg("-c")
        .arg(&script)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let end = Instant::now() + Duration::from_secs(10);
    let mut got = None;
    while Instant::now() < end && got.is_none() {
        got = sub.latest(monotonic_now_ns());
        std::thread::sleep(Duration::from_millis(2));
    }
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "python publisher failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let g = got.expect("no message from the Python publisher");
    assert_eq!(g.gesture_kind(), Some(GestureKind::TwoFingerPull));
    assert_eq!(g.gesturing_hand(), Some(Hand::Right));
    assert_eq!(g.left_wrist, [0.1, 0.2, 0.3]);
    assert_eq!(g.right_wrist, [0.4, 0.5, 0.6]);
    assert_eq!(&g.target[..2], &[0.7, 0.8]);
    assert_eq!(sub.counters().rejected, 0);
    assert_eq!(sub.counters().stale, 0);
}

#[test]
fn rust_publisher_reaches_a_python_iceoryx2_subscriber() {
    let Some(probe) = run_python("import iceoryx2") else {
        return;
    };
    if !probe.status.success() {
        eprintln!(
            "SKIPPED: the Python iceoryx2 package is not installed in {}",
            python()
        );
        return;
    }
    let prefix = format!("perimo/test-pysub-{}", std::process::id());
    let t = Transport::new(
        &format!("py-tx-{}", std::process::id()),
        TransportConfig::with_prefix(prefix.clone()),
    )
    .unwrap();
    let mut publisher = t.publisher::<StateMsg>().unwrap();
    let script = format!(
        "{}import iceoryx2 as iox2\n\
         node = iox2.NodeBuilder.new().signal_handling_mode(iox2.SignalHandlingMode.Disabled).create(iox2.ServiceType.Ipc)\n\
         service = node.service_builder(iox2.ServiceName.new(m.service_name(m.StateMsg, {prefix:?}))).publish_subscribe(m.StateMsg).open_or_create()\n\
         sub = service.subscriber_builder().create()\n\
         print('READY', flush=True)\n\
         end = time.monotonic() + 10\n\
         while time.monotonic() < end:\n\
         \x20   sample = sub.receive()\n\
         \x20   if sample is not None:\n\
         \x20       s = sample.payload().contents\n\
         \x20       print(json.dumps({{'version': s.version, 'phase': s.phase, 'phi': s.phi, 'force': list(s.force), 'period_index': s.period_index, 'age_ns': time.monotonic_ns() - s.timestamp_ns}}), flush=True)\n\
         \x20       break\n\
         \x20   time.sleep(0.002)\n",
        prelude()
    );
    let mut child = Command::new(python())
        .arg("-c")
        .arg(&script)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    use std::io::BufRead;
    out.read_line(&mut line).unwrap();
    assert!(line.starts_with("READY"), "python: {line:?}");
    // Publish until the subscriber has connected and answered.
    let reader = std::thread::spawn(move || {
        let mut line = String::new();
        out.read_line(&mut line).unwrap();
        line
    });
    let end = Instant::now() + Duration::from_secs(10);
    while !reader.is_finished() && Instant::now() < end {
        publisher
            .publish(&StateMsg {
                phase: codes::phase(Phase::Coach),
                timestamp_ns: monotonic_now_ns(),
                phi: 1.5,
                force: [0.5, -0.25, -6.0],
                period_index: 33,
                ..Default::default()
            })
            .unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    let line = reader.join().unwrap();
    let status = child.wait().unwrap();
    assert!(status.success());
    let v: serde_json::Value = serde_json::from_str(&line).expect("python printed no sample");
    assert_eq!(v["version"], MSG_VERSION);
    assert_eq!(v["phase"], codes::phase(Phase::Coach));
    assert_eq!(v["phi"], 1.5);
    assert_eq!(v["force"], serde_json::json!([0.5, -0.25, -6.0]));
    assert_eq!(v["period_index"], 33);
    // Same CLOCK_MONOTONIC on both sides: the age is small and positive.
    let age = v["age_ns"].as_i64().unwrap();
    assert!((0..2_000_000_000).contains(&age), "age {age} ns");
}
