//! A log whose writer process is killed (SIGKILL, no `finish`, no
//! destructor) stays readable up to its last closed chunk.
//!
//! The child is this test binary itself, started with an environment
//! variable: it writes 2 s of 500 Hz records with the default 0.5 s flush
//! interval, reports, and waits to be killed.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

use perimo_log::*;

const CHILD_PATH: &str = "PERIMO_TEST_MCAP_CHILD_PATH";
const RECORDS: u64 = 1000;
const DT_NS: u64 = 2_000_000;

/// Not a test of its own: the body of the child writer process.
#[test]
fn child_writer() {
    let Ok(path) = std::env::var(CHILD_PATH) else {
        return;
    };
    let mut logger = McapLogger::create(&path).unwrap();
    for i in 0..RECORDS {
        logger
            .write(&LogRecord::Force(ForceRecord {
                timestamp_ns: i * DT_NS,
                measured: [i as f64, 0.0, 0.0],
                desired: [0.0, 0.0, 6.0],
            }))
            .unwrap();
    }
    println!("WRITTEN {}", logger.stats().chunks);
    // Wait for SIGKILL; never finish.
    std::thread::sleep(std::time::Duration::from_secs(60));
    std::process::abort();
}

/// Messages in the chunks the flush policy closed: a chunk closes with the
/// first record at least 0.5 s after the chunk's first record.
fn expected_survivors() -> u64 {
    let interval = McapLoggerOptions::default().flush_interval_ns;
    let mut survivors = 0;
    let mut chunk_start = None;
    let mut in_chunk = 0;
    for i in 0..RECORDS {
        let t = i * DT_NS;
        in_chunk += 1;
        match chunk_start {
            None => chunk_start = Some(t),
            Some(s) if t - s >= interval => {
                survivors += in_chunk;
                in_chunk = 0;
                chunk_start = None;
            }
            Some(_) => {}
        }
    }
    survivors
}

#[test]
fn killed_writer_leaves_a_log_readable_up_to_the_last_chunk() {
    let dir = std::env::temp_dir().join(format!("perimo-mcap-crash-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("killed.mcap");
    let mut child = Command::new(std::env::current_exe().unwrap())
        // The test's name in the merged binary (tests/e2e.rs).
        .args([
            "--exact",
            "mcap_crash::child_writer",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_PATH, &path)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut line = String::new();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    loop {
        line.clear();
        assert!(out.read_line(&mut line).unwrap() > 0, "child exited early");
        if line.contains("WRITTEN") {
            break;
        }
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();

    let buf = std::fs::read(&path).unwrap();
    assert!(
        mcap::read::Summary::read(&buf).is_err()
            || mcap::read::Summary::read(&buf).unwrap().is_none(),
        "an unfinished file has no summary"
    );
    let mut survived = 0u64;
    let mut last_x = -1.0;
    let stream =
        mcap::MessageStream::new_with_options(&buf, mcap::read::Options::IgnoreEndMagic.into())
            .unwrap();
    for msg in stream {
        let Ok(msg) = msg else { break };
        assert_eq!(msg.channel.topic, "/force");
        let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
        let x = v["measured"][0].as_f64().unwrap();
        assert_eq!(x, last_x + 1.0, "messages survive in order, without gaps");
        last_x = x;
        survived += 1;
    }
    let expected = expected_survivors();
    // 0.5 s chunks of 2 ms records: three closed chunks of 251 records.
    assert_eq!(expected, 753);
    assert_eq!(survived, expected, "lost more than the open chunk");
    assert!(RECORDS - survived <= 500_000_000 / DT_NS);
    std::fs::remove_dir_all(&dir).unwrap();
}
