//! A finished MCAP log read back: channels, schemas, encodings, per-topic
//! message counts and JSON payloads that match what was written.

use std::collections::BTreeMap;

use mcap::read::Summary;
use perimo_adapt::{GestureKind, Hand};
use perimo_controller::Phase;
use perimo_controller::rtqueue;
use perimo_log::*;
use serde_json::Value;

fn temp_path(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("perimo-mcap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

const CYCLES: u64 = 1000;
const DT_NS: u64 = 2_000_000; // 500 Hz
const PATH_POINTS: u16 = 50;

/// The records of a 2 s run, as the control loop would push them.
fn records() -> Vec<LogRecord> {
    let mut out = Vec::new();
    out.push(LogRecord::Transition(TransitionRecord {
        timestamp_ns: 0,
        from: Phase::Demonstrate,
        to: Phase::Reproduce,
        reason: "start requested",
        level: LogLevel::Info,
    }));
    for i in 0..CYCLES {
        let t = i * DT_NS;
        let x = (i as f64 * 0.01).sin();
        out.push(LogRecord::ToolPose(PoseRecord {
            timestamp_ns: t,
            position: [0.5, x, 0.2],
            orientation: [0.0, 0.0, 0.0, 1.0],
        }));
        out.push(LogRecord::DesiredPose(PoseRecord {
            timestamp_ns: t,
            position: [0.5, x, 0.19],
            orientation: [0.0, 0.0, 0.0, 1.0],
        }));
        out.push(LogRecord::Force(ForceRecord {
            timestamp_ns: t,
            measured: [0.0, 0.0, -5.5 - x],
            desired: [0.0, 0.0, -6.0],
        }));
        out.push(LogRecord::JointState(JointStateRecord {
            timestamp_ns: t,
            dof: 7,
            position: [x; 7],
            velocity: [0.1; 7],
        }));
        out.push(LogRecord::Phase(PhaseRecord {
            timestamp_ns: t,
            controller_phase: Phase::Adapt,
            phi: (i as f64 * 0.0126) % std::f64::consts::TAU,
            omega: 6.3,
            period_index: i / 500,
        }));
        if i % 10 == 0 {
            out.push(LogRecord::Adaptation(AdaptationRecord {
                timestamp_ns: t,
                force_error: -0.5 - x,
                offset: [0.0, 0.0, -0.001 * i as f64],
                feedback_share: 0.5,
            }));
            out.push(LogRecord::Coach(CoachRecord {
                timestamp_ns: t,
                source: CoachSource::Gesture,
                gesture: GestureKind::FistPush,
                hand: Some(Hand::Right),
                target: [0.6, 0.1, 0.3],
                force: [1.0, 0.0, 0.0],
            }));
        }
        if i % 100 == 0 {
            let mut links = [[0.0; 3]; MAX_SCENE_LINKS];
            for (k, l) in links.iter_mut().take(8).enumerate() {
                *l = [0.05 * k as f64, 0.0, 0.1 * k as f64];
            }
            out.push(LogRecord::Scene(SceneRecord {
                timestamp_ns: t,
                link_count: 8,
                links,
                surface: Some(SurfaceRecord {
                    center: [0.6, 0.0, 0.0],
                    orientation: [0.0, 0.0, 0.0, 1.0],
                    size: [0.8, 0.8, 0.02],
                }),
            }));
        }
        if i == 500 {
            for dof in 0..3u8 {
                let mut weights = [0.0; MAX_LOG_WEIGHTS];
                for (k, w) in weights.iter_mut().take(25).enumerate() {
                    *w = f64::from(dof) + 0.01 * k as f64;
                }
                out.push(LogRecord::DmpWeights(WeightsRecord {
                    timestamp_ns: t,
                    period_index: 1,
                    dof,
                    count: 25,
                    weights,
                }));
            }
            for k in 0..PATH_POINTS {
                out.push(LogRecord::PathPoint(PathPointRecord {
                    timestamp_ns: t,
                    index: k,
                    count: PATH_POINTS,
                    point: [0.5, f64::from(k) * 0.01, 0.2],
                }));
            }
            out.push(LogRecord::Transition(TransitionRecord {
                timestamp_ns: t,
                from: Phase::Adapt,
                to: Phase::Coach,
                reason: "coach touched the robot",
                level: LogLevel::Info,
            }));
        }
    }
    out
}

/// serde_json's default float parser may be 1 ulp off the shortest
/// round-trip text the writer produced: compare to 1e-14 relative.
fn close(a: &Value, b: f64) -> bool {
    let a = a.as_f64().unwrap();
    (a - b).abs() <= 1e-14 * b.abs().max(1.0)
}

fn expected_counts() -> BTreeMap<&'static str, u64> {
    BTreeMap::from([
        ("/tool/pose", CYCLES),
        ("/tf", CYCLES),
        ("/tool/desired_pose", CYCLES),
        ("/force", CYCLES),
        ("/joint_states", CYCLES),
        ("/phase", CYCLES),
        ("/adaptation", CYCLES / 10),
        ("/coach", CYCLES / 10),
        ("/scene", CYCLES / 100),
        ("/dmp/weights", 3),
        ("/scene/learned_path", 1),
        ("/log", 2),
    ])
}

#[test]
fn finished_log_has_channels_schemas_counts_and_matching_payloads() {
    let path = temp_path("finished.mcap");
    let options = McapLoggerOptions {
        time_offset_ns: 1_700_000_000_000_000_000,
        joint_names: (1..=7).map(|i| format!("lwr_joint_{i}")).collect(),
        ..McapLoggerOptions::default()
    };
    let mut logger = McapLogger::create_with_options(&path, options).unwrap();
    // Through the real-time queue, as the daemon does.
    let (mut tx, mut rx) = rtqueue::channel::<LogRecord>(256);
    let recs = records();
    for chunk in recs.chunks(200) {
        for r in chunk {
            assert!(tx.push(*r));
        }
        logger.drain(&mut rx).unwrap();
    }
    let stats = logger.finish().unwrap();
    assert_eq!(stats.records, recs.len() as u64);
    // 2 s of data: chunks close at 0.5, 1.002 and 1.504 s, the last at finish.
    assert_eq!(stats.chunks, 4, "{stats:?}");

    let buf = std::fs::read(&path).unwrap();
    let summary = Summary::read(&buf)
        .unwrap()
        .expect("finished file has a summary");
    let topics: BTreeMap<String, (String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().unwrap();
            (
                c.topic.clone(),
                (
                    c.message_encoding.clone(),
                    s.name.clone(),
                    s.encoding.clone(),
                ),
            )
        })
        .collect();
    assert_eq!(topics.len(), TOPICS.len());
    for (topic, schema) in TOPICS {
        let (enc, name, schema_enc) = &topics[topic];
        assert_eq!(enc, "json");
        assert_eq!(name, schema);
        assert_eq!(schema_enc, "jsonschema");
    }
    for s in summary.schemas.values() {
        let v: Value = serde_json::from_slice(&s.data).unwrap();
        assert_eq!(v["title"], s.name.as_str(), "schema title");
        assert_eq!(v["type"], "object");
    }
    let stats = summary.stats.as_ref().unwrap();
    let expected = expected_counts();
    assert_eq!(stats.message_count, expected.values().sum::<u64>());
    let by_topic: BTreeMap<String, u64> = stats
        .channel_message_counts
        .iter()
        .map(|(id, n)| (summary.channels[id].topic.clone(), *n))
        .collect();
    for (topic, n) in &expected {
        assert_eq!(by_topic.get(*topic), Some(n), "{topic}");
    }
    assert!(!summary.chunk_indexes.is_empty());

    // Payloads: parse every message; check some against what was written.
    let mut seen = BTreeMap::<String, u64>::new();
    for msg in mcap::MessageStream::new(&buf).unwrap() {
        let msg = msg.unwrap();
        let v: Value = serde_json::from_slice(&msg.data).unwrap();
        let topic = msg.channel.topic.clone();
        let k = seen.entry(topic.clone()).or_default();
        assert_eq!(msg.sequence as u64, *k, "{topic} sequence");
        *k += 1;
        assert!(msg.log_time >= 1_700_000_000_000_000_000);
        assert_eq!(msg.log_time, msg.publish_time);
        let ns = msg.log_time;
        if let Some(ts) = v.get("timestamp") {
            assert_eq!(ts["sec"], ns / 1_000_000_000, "{topic}");
            assert_eq!(ts["nsec"], ns % 1_000_000_000, "{topic}");
        }
        match topic.as_str() {
            "/force" => {
                let i = (ns - 1_700_000_000_000_000_000) / DT_NS;
                let x = (i as f64 * 0.01).sin();
                assert_eq!(v["desired"], serde_json::json!([0.0, 0.0, -6.0]));
                assert!(close(&v["measured"][2], -5.5 - x), "{}", v["measured"][2]);
            }
            "/tool/pose" => {
                assert_eq!(v["frame_id"], "world");
                assert_eq!(v["pose"]["position"]["x"], 0.5);
                assert_eq!(v["pose"]["orientation"]["w"], 1.0);
            }
            "/tf" => {
                assert_eq!(v["transforms"][0]["child_frame_id"], "tool");
                assert_eq!(v["transforms"][0]["parent_frame_id"], "world");
            }
            "/joint_states" => {
                // foxglove.JointStates: one {name, position, velocity} per joint.
                let joints = v["joints"].as_array().unwrap();
                assert_eq!(joints.len(), 7);
                assert_eq!(joints[0]["name"], "lwr_joint_1");
                assert_eq!(joints[6]["velocity"], 0.1);
            }
            "/dmp/weights" => {
                let w = v["weights"].as_array().unwrap();
                assert_eq!(w.len(), 25);
                let dof = v["dof"].as_u64().unwrap() as f64;
                assert!(close(&w[3], dof + 0.03));
            }
            "/scene" => {
                let e = v["entities"].as_array().unwrap();
                assert_eq!(e[0]["id"], "arm");
                assert_eq!(e[0]["lines"][0]["points"].as_array().unwrap().len(), 8);
                assert_eq!(e[0]["spheres"].as_array().unwrap().len(), 8);
                assert_eq!(e[1]["id"], "surface");
                assert_eq!(e[1]["cubes"][0]["size"]["x"], 0.8);
            }
            "/scene/learned_path" => {
                let pts = v["entities"][0]["lines"][0]["points"].as_array().unwrap();
                assert_eq!(pts.len(), PATH_POINTS as usize);
                assert!(close(&pts[10]["y"], 0.1));
            }
            "/log" => {
                assert_eq!(v["level"], 2);
                let m = v["message"].as_str().unwrap();
                assert!(
                    m == "phase demonstrate -> reproduce: start requested"
                        || m == "phase adapt -> coach: coach touched the robot",
                    "{m}"
                );
            }
            "/coach" => {
                assert_eq!(v["source"], "gesture");
                assert_eq!(v["gesture"], "fist-push");
                assert_eq!(v["hand"], "right");
            }
            "/phase" => assert_eq!(v["controller_phase"], "adapt"),
            _ => {}
        }
    }
    let seen: BTreeMap<&str, u64> = seen.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    assert_eq!(seen, expected);
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn dropped_records_are_reported_in_the_log() {
    let path = temp_path("dropped.mcap");
    let mut logger = McapLogger::create(&path).unwrap();
    let (mut tx, mut rx) = rtqueue::channel::<LogRecord>(4);
    let rec = |t| {
        LogRecord::Force(ForceRecord {
            timestamp_ns: t,
            measured: [0.0; 3],
            desired: [0.0; 3],
        })
    };
    for t in 0..10 {
        let _ = tx.push(rec(t));
    }
    assert_eq!(logger.drain(&mut rx).unwrap(), 4);
    let stats = logger.finish().unwrap();
    assert_eq!(stats.dropped_records, 6);
    let buf = std::fs::read(&path).unwrap();
    let logs: Vec<Value> = mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/log")
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    assert_eq!(logs.len(), 1);
    assert_eq!(logs[0]["level"], 3);
    assert_eq!(
        logs[0]["message"],
        "6 log records dropped (queue full), 6 in total"
    );
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn logger_thread_writes_everything_pushed_before_finish() {
    let path = temp_path("thread.mcap");
    let logger = McapLogger::create(&path).unwrap();
    let (mut tx, rx) = rtqueue::channel::<LogRecord>(1024);
    let thread = LoggerThread::spawn(logger, rx, std::time::Duration::from_millis(1)).unwrap();
    let mut pushed = 0u64;
    for i in 0..5000u64 {
        let r = LogRecord::Force(ForceRecord {
            timestamp_ns: i * DT_NS,
            measured: [i as f64, 0.0, 0.0],
            desired: [0.0; 3],
        });
        if tx.push(r) {
            pushed += 1;
        } else {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
    }
    let dropped = tx.dropped();
    let stats = thread.finish().unwrap();
    assert_eq!(stats.records, pushed);
    assert_eq!(stats.dropped_records, dropped);
    let buf = std::fs::read(&path).unwrap();
    let summary = Summary::read(&buf).unwrap().unwrap();
    let warnings = u64::from(dropped > 0);
    assert!(summary.stats.unwrap().message_count >= pushed + warnings);
    std::fs::remove_file(&path).unwrap();
}

/// The arm of `robots/kuka_lwr4.urdf` in a log: the URDF attached and on
/// `/robot_description` once, the `perimo` metadata record and the
/// configuration attached, and `/tf` with one transform per URDF joint at
/// every joint state, whose chain to each link is the arm's forward
/// kinematics (`perimo_adapt::Chain`, which also draws `/scene`).
#[test]
fn a_robot_log_has_per_link_transforms_the_urdf_and_the_metadata() {
    use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
    let urdf_path = concat!(env!("CARGO_MANIFEST_DIR"), "/robots/kuka_lwr4.urdf");
    let urdf = std::fs::read_to_string(urdf_path).unwrap();
    let names: Vec<String> = (1..=7).map(|i| format!("joint_{i}")).collect();
    let path = temp_path("robot.mcap");
    let options = McapLoggerOptions {
        joint_names: names,
        robot: Some(RobotDescription {
            urdf: urdf.clone(),
            file_name: "kuka_lwr4.urdf".into(),
        }),
        metadata: BTreeMap::from([("robot".to_owned(), "kuka-lwr4".to_owned())]),
        attachments: vec![LogAttachment {
            name: "config.toml".into(),
            media_type: "application/toml".into(),
            data: b"[log]\nmcap = true\n".to_vec(),
        }],
        ..McapLoggerOptions::default()
    };
    let mut logger = McapLogger::create_with_options(&path, options).unwrap();
    let qs: Vec<[f64; 7]> = (0..5)
        .map(|k| {
            let a = 0.1 + 0.2 * f64::from(k);
            [a, 0.5 * a, -a, 1.0 + a, 0.3, -0.7 * a, a]
        })
        .collect();
    for (k, q) in qs.iter().enumerate() {
        let t = k as u64 * 8_000_000;
        logger
            .write(&LogRecord::JointState(JointStateRecord {
                timestamp_ns: t,
                dof: 7,
                position: *q,
                velocity: [0.0; 7],
            }))
            .unwrap();
        logger
            .write(&LogRecord::ToolPose(PoseRecord {
                timestamp_ns: t,
                position: [0.5, 0.0, 0.3],
                orientation: [0.0, 0.0, 0.0, 1.0],
            }))
            .unwrap();
    }
    logger
        .attach(&LogAttachment {
            name: "skill.json".into(),
            media_type: "application/json".into(),
            data: b"{}".to_vec(),
        })
        .unwrap();
    logger.finish().unwrap();

    let buf = std::fs::read(&path).unwrap();
    let summary = Summary::read(&buf).unwrap().unwrap();
    // The metadata record.
    assert_eq!(summary.metadata_indexes.len(), 1);
    let meta = mcap::read::metadata(&buf, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(meta.name, "perimo");
    assert_eq!(meta.metadata["robot"], "kuka-lwr4");
    assert_eq!(meta.metadata["urdf_robot"], "kuka_lwr4");
    // The attachments: the URDF, the configuration, the skill.
    let attachments: BTreeMap<String, (String, Vec<u8>)> = summary
        .attachment_indexes
        .iter()
        .map(|i| {
            let a = mcap::read::attachment(&buf, i).unwrap();
            (a.name.clone(), (a.media_type.clone(), a.data.to_vec()))
        })
        .collect();
    let names: Vec<&str> = attachments.keys().map(String::as_str).collect();
    assert_eq!(names, ["config.toml", "kuka_lwr4.urdf", "skill.json"]);
    assert_eq!(attachments["kuka_lwr4.urdf"].0, "application/xml");
    assert_eq!(attachments["kuka_lwr4.urdf"].1, urdf.as_bytes());

    let chain_to = |link: &str| perimo_adapt::Chain::from_urdf_file(urdf_path, "base_link", link);
    // The links after the base, as the URDF lists them.
    let links = &perimo_sim::LINK_NAMES[1..];
    let mut tf_messages = 0;
    let mut descriptions = 0;
    for msg in mcap::MessageStream::new(&buf).unwrap() {
        let msg = msg.unwrap();
        let v: Value = serde_json::from_slice(&msg.data).unwrap();
        match msg.channel.topic.as_str() {
            "/robot_description" => {
                descriptions += 1;
                assert_eq!(v["data"], urdf.as_str());
            }
            "/tf" => {
                let q = &qs[tf_messages];
                tf_messages += 1;
                let tfs = v["transforms"].as_array().unwrap();
                // world -> base_link, then one per URDF joint.
                assert_eq!(tfs.len(), 1 + links.len(), "{v}");
                assert_eq!(tfs[0]["parent_frame_id"], "world");
                assert_eq!(tfs[0]["child_frame_id"], "base_link");
                let mut poses = BTreeMap::from([("base_link".to_owned(), Isometry3::identity())]);
                // The URDF lists the joints from the base to the tip.
                for tf in &tfs[1..] {
                    let f = |o: &Value, k: &str| o[k].as_f64().unwrap();
                    let (tr, ro) = (&tf["translation"], &tf["rotation"]);
                    let local = Isometry3::from_parts(
                        Translation3::new(f(tr, "x"), f(tr, "y"), f(tr, "z")),
                        UnitQuaternion::from_quaternion(Quaternion::new(
                            f(ro, "w"),
                            f(ro, "x"),
                            f(ro, "y"),
                            f(ro, "z"),
                        )),
                    );
                    let parent = poses[tf["parent_frame_id"].as_str().unwrap()];
                    poses.insert(
                        tf["child_frame_id"].as_str().unwrap().to_owned(),
                        parent * local,
                    );
                }
                for (i, link) in links.iter().enumerate() {
                    let chain = chain_to(link).unwrap();
                    let n = (i + 1).min(7);
                    let fk = chain
                        .forward_kinematics(&q[..n], &mut chain.workspace())
                        .unwrap();
                    let got = poses
                        .get(*link)
                        .unwrap_or_else(|| panic!("no transform to {link}"));
                    assert!(
                        (got.translation.vector - fk.translation.vector).norm() < 1e-12
                            && got.rotation.angle_to(&fk.rotation) < 1e-12,
                        "{link}: {got:?} vs {fk:?}"
                    );
                }
            }
            _ => {}
        }
    }
    assert_eq!(descriptions, 1);
    // One /tf per joint state; the tool pose adds none (the tree has tool_tip).
    assert_eq!(tf_messages, qs.len());
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn a_bad_urdf_is_an_error_not_a_panic() {
    let path = temp_path("bad-urdf.mcap");
    let options = McapLoggerOptions {
        robot: Some(RobotDescription {
            urdf: "<robot name='x'><joint".into(),
            file_name: "x.urdf".into(),
        }),
        ..McapLoggerOptions::default()
    };
    let e = McapLogger::create_with_options(&path, options).unwrap_err();
    assert!(e.to_string().contains("robot description"), "{e}");
    let _ = std::fs::remove_file(&path);
}
