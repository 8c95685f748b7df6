//! The messages the logger writes, compared with those of the `json!`
//! builders it used before it serialised straight into its buffer
//! (`messages.rs`): [`Reference`] is a copy of the old formatting code, kept
//! as the reference. Every record kind, on both kinds of `/tf` (a robot's
//! link tree, or `world` → `tool`), with non-finite numbers, clamped counts,
//! dropped records and strings that need escaping; the messages must be the
//! same bytes (hence the same JSON) in the same order on the same topics.

use std::collections::BTreeMap;

use perimo_adapt::{GestureKind, Hand};
use perimo_controller::rtqueue;
use perimo_controller::{MAX_JOINTS, Phase};
use serde_json::{Value, json};

use crate::robot::LinkTree;
use crate::schema::{TOPICS, Topic};
use crate::*;

// ----------------------------------------------------------------------------
// The old builders (crates/log/src/writer.rs before issue 19), verbatim but
// for the state they live in.
// ----------------------------------------------------------------------------

fn stamp(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn vec3(p: &[f64; 3]) -> Value {
    json!({"x": p[0], "y": p[1], "z": p[2]})
}

fn quat(q: &[f64; 4]) -> Value {
    json!({"x": q[0], "y": q[1], "z": q[2], "w": q[3]})
}

fn pose(p: &[f64; 3], q: &[f64; 4]) -> Value {
    json!({"position": vec3(p), "orientation": quat(q)})
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

fn entity(ts: Value, frame_id: &str, id: &str) -> serde_json::Map<String, Value> {
    let mut e = serde_json::Map::new();
    e.insert("timestamp".into(), ts);
    e.insert("frame_id".into(), frame_id.into());
    e.insert("id".into(), id.into());
    e.insert("lifetime".into(), json!({"sec": 0, "nsec": 0}));
    e.insert("frame_locked".into(), false.into());
    for k in [
        "metadata",
        "arrows",
        "cubes",
        "spheres",
        "cylinders",
        "lines",
        "triangles",
        "texts",
        "models",
    ] {
        e.insert(k.into(), json!([]));
    }
    e
}

fn line_strip(points: &[[f64; 3]], thickness: f64, color: Value) -> Value {
    json!({
        "type": 0,
        "pose": pose(&[0.0; 3], &IDENTITY),
        "thickness": thickness,
        "scale_invariant": false,
        "points": points.iter().map(vec3).collect::<Vec<_>>(),
        "color": color,
        "colors": [],
        "indices": []
    })
}

/// The old logger's formatting state and code; `write` returns the messages
/// a record became instead of writing them.
struct Reference {
    options: McapLoggerOptions,
    path_points: Vec<[f64; 3]>,
    joint_names: Vec<String>,
    tree: Option<LinkTree>,
    description_pending: Option<String>,
    out: Vec<(Topic, u64, Value)>,
}

impl Reference {
    fn new(options: &McapLoggerOptions) -> Reference {
        let tree = options
            .robot
            .as_ref()
            .map(|r| LinkTree::from_urdf(&r.urdf, &options.joint_names).unwrap());
        let joint_names = crate::writer::padded_joint_names(&options.joint_names);
        Reference {
            options: options.clone(),
            path_points: Vec::new(),
            joint_names,
            tree,
            description_pending: options.robot.as_ref().map(|r| r.urdf.clone()),
            out: Vec::new(),
        }
    }

    fn emit(&mut self, topic: Topic, t: u64, v: &Value) {
        self.out.push((topic, t, v.clone()));
    }

    fn write(&mut self, record: &LogRecord) {
        let t = record
            .timestamp_ns()
            .saturating_add(self.options.time_offset_ns);
        let ts = stamp(t);
        let frame = self.options.frame_id.clone();
        if let Some(urdf) = self.description_pending.take() {
            self.emit(Topic::RobotDescription, t, &json!({ "data": urdf }));
        }
        match record {
            LogRecord::ToolPose(r) => {
                let v = json!({"timestamp": ts, "frame_id": frame, "pose": pose(&r.position, &r.orientation)});
                self.emit(Topic::ToolPose, t, &v);
                if self.tree.is_some() {
                    return;
                }
                let tf = json!({"transforms": [{
                    "timestamp": stamp(t), "parent_frame_id": frame, "child_frame_id": "tool",
                    "translation": vec3(&r.position), "rotation": quat(&r.orientation)
                }]});
                self.emit(Topic::Tf, t, &tf);
            }
            LogRecord::DesiredPose(r) => {
                let v = json!({"timestamp": ts, "frame_id": frame, "pose": pose(&r.position, &r.orientation)});
                self.emit(Topic::DesiredPose, t, &v);
            }
            LogRecord::JointState(r) => {
                let n = usize::from(r.dof).min(MAX_JOINTS);
                let joints: Vec<Value> = (0..n)
                    .map(|i| {
                        json!({"name": self.joint_names[i], "position": r.position[i],
                               "velocity": r.velocity[i]})
                    })
                    .collect();
                let v = json!({"timestamp": ts, "joints": joints});
                self.emit(Topic::JointStates, t, &v);
                if let Some(tf) = self.link_transforms(t, r) {
                    self.emit(Topic::Tf, t, &tf);
                }
            }
            LogRecord::Force(r) => {
                let v = json!({"timestamp": ts, "measured": r.measured, "desired": r.desired});
                self.emit(Topic::Force, t, &v);
            }
            LogRecord::Phase(r) => {
                let v = json!({
                    "timestamp": ts, "controller_phase": r.controller_phase.name(),
                    "phi": r.phi, "omega": r.omega, "period_index": r.period_index
                });
                self.emit(Topic::Phase, t, &v);
            }
            LogRecord::Transition(r) => {
                let message = format!("phase {} -> {}: {}", r.from.name(), r.to.name(), r.reason);
                self.emit_log(t, r.level, &message);
            }
            LogRecord::DmpWeights(r) => {
                let n = usize::from(r.count).min(MAX_LOG_WEIGHTS);
                let v = json!({
                    "timestamp": ts, "period_index": r.period_index, "dof": r.dof,
                    "weights": &r.weights[..n]
                });
                self.emit(Topic::DmpWeights, t, &v);
            }
            LogRecord::Adaptation(r) => {
                let v = json!({
                    "timestamp": ts, "force_error": r.force_error, "offset": r.offset,
                    "feedback_share": r.feedback_share
                });
                self.emit(Topic::Adaptation, t, &v);
            }
            LogRecord::Coach(r) => {
                let v = json!({
                    "timestamp": ts, "source": r.source.name(), "gesture": r.gesture.name(),
                    "hand": r.hand.map(Hand::name), "target": r.target, "force": r.force
                });
                self.emit(Topic::Coach, t, &v);
                match r.source {
                    CoachSource::Restore => self.emit_log(
                        t,
                        LogLevel::Info,
                        "coach: the motion was switched back to the original pattern",
                    ),
                    CoachSource::RestoreRefused => self.emit_log(
                        t,
                        LogLevel::Warning,
                        "coach: asked for the original pattern, but the skill is not running yet",
                    ),
                    _ => {}
                }
            }
            LogRecord::Scene(r) => {
                let v = self.scene_update(t, r);
                self.emit(Topic::Scene, t, &v);
            }
            LogRecord::PathPoint(r) => {
                if crate::writer::collect_path_point(&mut self.path_points, r) {
                    let mut e = entity(stamp(t), &frame, "learned_path");
                    e.insert(
                        "lines".into(),
                        json!([line_strip(
                            &self.path_points,
                            0.004,
                            rgba(0.1, 0.8, 0.2, 1.0)
                        )]),
                    );
                    let v = json!({"deletions": [], "entities": [Value::Object(e)]});
                    self.emit(Topic::LearnedPath, t, &v);
                }
            }
        }
    }

    fn emit_log(&mut self, t: u64, level: LogLevel, message: &str) {
        let v = json!({
            "timestamp": stamp(t), "level": level as u8, "message": message,
            "name": "perimo", "file": "", "line": 0
        });
        self.emit(Topic::Log, t, &v);
    }

    fn link_transforms(&self, t: u64, r: &JointStateRecord) -> Option<Value> {
        let tree = self.tree.as_ref()?;
        let n = usize::from(r.dof).min(MAX_JOINTS);
        let q = &r.position[..n];
        let tf = |parent: &str, child: &str, p: &[f64; 3], q: &[f64; 4]| {
            json!({"timestamp": stamp(t), "parent_frame_id": parent, "child_frame_id": child,
                   "translation": vec3(p), "rotation": quat(q)})
        };
        let mut transforms = Vec::with_capacity(tree.joints.len() + 1);
        transforms.push(tf(&self.options.frame_id, &tree.root, &[0.0; 3], &IDENTITY));
        for j in &tree.joints {
            if let Some((p, rot)) = tree.local(j, q) {
                transforms.push(tf(&j.parent, &j.child, &p, &rot));
            }
        }
        Some(json!({ "transforms": transforms }))
    }

    fn scene_update(&self, t: u64, r: &SceneRecord) -> Value {
        let frame = &self.options.frame_id;
        let n = usize::from(r.link_count).min(MAX_SCENE_LINKS);
        let links = &r.links[..n];
        let mut arm = entity(stamp(t), frame, "arm");
        arm.insert(
            "lines".into(),
            json!([line_strip(links, 0.03, rgba(1.0, 0.55, 0.0, 1.0))]),
        );
        let spheres: Vec<Value> = links
            .iter()
            .map(|p| {
                json!({"pose": pose(p, &IDENTITY), "size": vec3(&[0.06; 3]),
                       "color": rgba(0.3, 0.3, 0.35, 1.0)})
            })
            .collect();
        arm.insert("spheres".into(), Value::Array(spheres));
        let mut entities = vec![Value::Object(arm)];
        if let Some(s) = &r.surface {
            let mut surface = entity(stamp(t), frame, "surface");
            surface.insert(
                "cubes".into(),
                json!([{"pose": pose(&s.center, &s.orientation), "size": vec3(&s.size),
                        "color": rgba(0.4, 0.6, 0.9, 0.6)}]),
            );
            entities.push(Value::Object(surface));
        }
        json!({"deletions": [], "entities": entities})
    }

    /// The warning `McapLogger::drain` writes after records were dropped.
    fn dropped(&mut self, last_t: Option<u64>, new: u64, total: u64) {
        let t = last_t
            .unwrap_or(0)
            .saturating_add(self.options.time_offset_ns);
        let message = format!("{new} log records dropped (queue full), {total} in total");
        self.emit_log(t, LogLevel::Warning, &message);
    }
}

// ----------------------------------------------------------------------------
// Records
// ----------------------------------------------------------------------------

/// Numbers a formatter must get right: non-finite ones (JSON has none: they
/// are `null`), signed zeros, extremes, the shortest round trip of inexact
/// ones.
const ODD: [f64; 12] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    -0.0,
    0.0,
    1e300,
    -f64::MAX,
    5e-324,
    0.1 + 0.2,
    1.0 / 3.0,
    -123_456_789.125,
    1e21,
];

fn odd(i: usize) -> f64 {
    ODD[i % ODD.len()]
}

fn odd3(i: usize) -> [f64; 3] {
    [odd(i), odd(i + 1), odd(i + 2)]
}

fn odd4(i: usize) -> [f64; 4] {
    [odd(i), odd(i + 1), odd(i + 2), odd(i + 3)]
}

/// Every record kind and variant, several times over (`i` varies the
/// numbers), with counts beyond the limits and path points out of order.
fn records() -> Vec<LogRecord> {
    let mut out = Vec::new();
    let mut t = 0u64;
    for i in 0..40usize {
        t += 7_777_777 * (i as u64 % 5) + 1;
        let x = (i as f64 * 0.37).sin();
        out.push(LogRecord::Transition(TransitionRecord {
            timestamp_ns: t,
            from: Phase::ALL[i % Phase::ALL.len()],
            to: Phase::ALL[(i + 1) % Phase::ALL.len()],
            reason: [
                "start requested",
                "a \"quoted\"\\ reason\n\t\u{e9}\u{1F600}\u{1}",
            ][i % 2],
            level: [
                LogLevel::Debug,
                LogLevel::Info,
                LogLevel::Warning,
                LogLevel::Error,
                LogLevel::Fatal,
            ][i % 5],
        }));
        out.push(LogRecord::ToolPose(PoseRecord {
            timestamp_ns: t,
            position: if i % 3 == 0 { odd3(i) } else { [0.5, x, 0.2] },
            orientation: if i % 4 == 0 {
                odd4(i)
            } else {
                [0.0, x, 0.0, 1.0]
            },
        }));
        out.push(LogRecord::DesiredPose(PoseRecord {
            timestamp_ns: t,
            position: [0.5, x, odd(i)],
            orientation: odd4(i + 5),
        }));
        let mut position = [0.0; MAX_JOINTS];
        let mut velocity = [0.0; MAX_JOINTS];
        for k in 0..MAX_JOINTS {
            position[k] = if (i + k) % 9 == 0 {
                odd(i + k)
            } else {
                x * k as f64
            };
            velocity[k] = odd(i * 3 + k);
        }
        out.push(LogRecord::JointState(JointStateRecord {
            timestamp_ns: t,
            dof: [7, 0, 3, 255, MAX_JOINTS as u8][i % 5],
            position,
            velocity,
        }));
        out.push(LogRecord::Force(ForceRecord {
            timestamp_ns: t,
            measured: odd3(i),
            desired: [0.0, 0.0, -6.0 + x],
        }));
        out.push(LogRecord::Phase(PhaseRecord {
            timestamp_ns: t,
            controller_phase: Phase::ALL[i % Phase::ALL.len()],
            phi: odd(i),
            omega: 6.3 + x,
            period_index: [0, 1, u64::MAX][i % 3],
        }));
        let mut weights = [0.0; MAX_LOG_WEIGHTS];
        for (k, w) in weights.iter_mut().enumerate() {
            *w = if k % 7 == 0 {
                odd(k + i)
            } else {
                x + 0.01 * k as f64
            };
        }
        out.push(LogRecord::DmpWeights(WeightsRecord {
            timestamp_ns: t,
            period_index: i as u64,
            dof: [0, 2, 255][i % 3],
            count: [25, 0, 255, 64][i % 4],
            weights,
        }));
        out.push(LogRecord::Adaptation(AdaptationRecord {
            timestamp_ns: t,
            force_error: odd(i + 2),
            offset: odd3(i + 4),
            feedback_share: x,
        }));
        out.push(LogRecord::Coach(CoachRecord {
            timestamp_ns: t,
            source: CoachSource::ALL[i % CoachSource::ALL.len()],
            gesture: GestureKind::ALL[i % GestureKind::ALL.len()],
            hand: [None, Some(Hand::Left), Some(Hand::Right)][i % 3],
            target: odd3(i + 1),
            force: [x, 0.0, odd(i)],
        }));
        let mut links = [[0.0; 3]; MAX_SCENE_LINKS];
        for (k, l) in links.iter_mut().enumerate() {
            *l = if (k + i) % 6 == 0 {
                odd3(k + i)
            } else {
                [0.05 * k as f64, x, 0.1 * k as f64]
            };
        }
        out.push(LogRecord::Scene(SceneRecord {
            timestamp_ns: t,
            link_count: [8, 0, 1, 255][i % 4],
            links,
            surface: (i % 3 != 1).then(|| SurfaceRecord {
                center: [0.6, x, odd(i)],
                orientation: odd4(i + 2),
                size: [0.8, 0.8, 0.02],
            }),
        }));
        // Paths: a complete one of 1 + i % 4 points, one with a point
        // missing (never written), then a point that starts nothing.
        let count = 1 + (i % 4) as u16;
        for k in 0..count {
            out.push(LogRecord::PathPoint(PathPointRecord {
                timestamp_ns: t,
                index: k,
                count,
                point: if k == 1 {
                    odd3(i)
                } else {
                    [0.5, f64::from(k) * 0.01, x]
                },
            }));
        }
        for k in [0, 2, 1, 3] {
            out.push(LogRecord::PathPoint(PathPointRecord {
                timestamp_ns: t,
                index: k,
                count: 4,
                point: [x, 0.0, 0.0],
            }));
        }
        out.push(LogRecord::PathPoint(PathPointRecord {
            timestamp_ns: t,
            index: 0,
            count: 0,
            point: [x, 0.0, 0.0],
        }));
    }
    // A timestamp the offset overflows: log times saturate.
    out.push(LogRecord::Force(ForceRecord {
        timestamp_ns: u64::MAX - 5,
        measured: [1.0; 3],
        desired: [2.0; 3],
    }));
    out
}

const URDF: &str = r#"<robot name="three &quot;arms&quot;">
  <link name="base"/><link name="upper"/><link name="slide"/><link name="spin"/>
  <link name="tip"/>
  <joint name="a" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="p" type="prismatic"><parent link="upper"/><child link="slide"/>
    <origin xyz="0.3 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="c" type="continuous"><parent link="slide"/><child link="spin"/>
    <origin xyz="0 0.1 0"/><axis xyz="0 1 0"/></joint>
  <joint name="t" type="fixed"><parent link="spin"/><child link="tip"/>
    <origin xyz="0.2 0 0"/></joint>
</robot>"#;

/// Without a robot (`/tf` from the tool pose), with odd frame and joint
/// names; with one (`/tf` from the link tree), a joint name missing.
fn option_sets() -> [McapLoggerOptions; 2] {
    [
        McapLoggerOptions {
            frame_id: "w\u{f6}rld \"0\"\\".into(),
            joint_names: vec!["j\"1\"".into(), String::new(), "\u{3b1}".into()],
            time_offset_ns: 1_700_000_000_123_456_789,
            flush_interval_ns: 30_000_000,
            ..McapLoggerOptions::default()
        },
        McapLoggerOptions {
            joint_names: vec!["a".into(), "missing".into(), "c".into(), "p".into()],
            robot: Some(RobotDescription {
                urdf: URDF.into(),
                file_name: "three.urdf".into(),
            }),
            ..McapLoggerOptions::default()
        },
    ]
}

fn temp_path(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("perimo-log-format-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Every message of a finished file: topic, sequence, log time, payload.
fn messages(path: &std::path::Path) -> Vec<(String, u32, u64, Vec<u8>)> {
    let buf = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            assert_eq!(m.log_time, m.publish_time);
            (
                m.channel.topic.clone(),
                m.sequence,
                m.log_time,
                m.data.into_owned(),
            )
        })
        .collect()
}

/// Writes `records` through a queue of `capacity` (drained every `batch`
/// pushes, so some are dropped) into `path`, and returns what the old
/// builders made of the same records and drops.
fn write_both(
    path: &std::path::Path,
    options: &McapLoggerOptions,
    records: &[LogRecord],
    capacity: usize,
    batch: usize,
) -> (McapLogStats, Vec<(Topic, u64, Value)>) {
    let mut logger = McapLogger::create_with_options(path, options.clone()).unwrap();
    let mut reference = Reference::new(options);
    let (mut tx, mut rx) = rtqueue::channel::<LogRecord>(capacity);
    let mut dropped = 0;
    for chunk in records.chunks(batch) {
        let mut last_t = None;
        let mut new = 0;
        for r in chunk {
            if tx.push(*r) {
                reference.write(r);
                last_t = Some(r.timestamp_ns());
            } else {
                new += 1;
            }
        }
        logger.drain(&mut rx).unwrap();
        if new > 0 {
            dropped += new;
            reference.dropped(last_t, new, dropped);
        }
    }
    let stats = logger.finish().unwrap();
    assert_eq!(stats.dropped_records, dropped);
    (stats, reference.out)
}

#[test]
fn messages_are_those_of_the_old_json_builders() {
    let recs = records();
    for (k, options) in option_sets().iter().enumerate() {
        let path = temp_path(&format!("reference-{k}.mcap"));
        // A queue of 64 drained every 80 records drops 16 of every 80.
        let (stats, expected) = write_both(&path, options, &recs, 64, 80);
        assert!(stats.dropped_records > 0);
        let got = messages(&path);
        assert_eq!(got.len(), expected.len(), "message count");
        assert_eq!(stats.messages, expected.len() as u64);
        let mut sequences = BTreeMap::<&str, u32>::new();
        let mut topics = BTreeMap::<&str, usize>::new();
        for (i, ((topic, seq, t, data), (want_topic, want_t, want))) in
            got.iter().zip(&expected).enumerate()
        {
            let want_topic = TOPICS[*want_topic as usize].0;
            assert_eq!(topic, want_topic, "message {i}");
            assert_eq!(t, want_t, "message {i} on {topic}");
            let s = sequences.entry(want_topic).or_default();
            assert_eq!(seq, s, "message {i} on {topic}");
            *s += 1;
            *topics.entry(want_topic).or_default() += 1;
            // The same bytes: the same keys in the same order, the same
            // number formatting.
            let want_bytes = serde_json::to_vec(want).unwrap();
            assert_eq!(
                String::from_utf8_lossy(data),
                String::from_utf8_lossy(&want_bytes),
                "message {i} on {topic}"
            );
            let v: Value = serde_json::from_slice(data).unwrap();
            assert_eq!(&v, want, "message {i} on {topic}");
        }
        // Every topic of this kind of log was written (and so compared).
        let mut missing: Vec<&str> = TOPICS
            .iter()
            .map(|(t, _)| *t)
            .filter(|t| !topics.contains_key(t))
            .collect();
        missing.sort_unstable();
        let none: [&str; 0] = [];
        if options.robot.is_some() {
            assert_eq!(missing, none, "{topics:?}");
            assert_eq!(topics["/robot_description"], 1);
        } else {
            assert_eq!(missing, ["/robot_description"], "{topics:?}");
        }
        std::fs::remove_file(&path).unwrap();
    }
}

#[test]
fn non_finite_numbers_are_null_in_valid_json() {
    let path = temp_path("non-finite.mcap");
    let mut logger = McapLogger::create(&path).unwrap();
    let mut links = [[0.0; 3]; MAX_SCENE_LINKS];
    links[0] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
    let records = [
        LogRecord::Force(ForceRecord {
            timestamp_ns: 1,
            measured: [f64::NAN, f64::INFINITY, f64::NEG_INFINITY],
            desired: [1.5, -0.0, 0.25],
        }),
        LogRecord::ToolPose(PoseRecord {
            timestamp_ns: 2,
            position: [f64::NAN, 1.0, f64::INFINITY],
            orientation: [0.0, 0.0, 0.0, f64::NAN],
        }),
        LogRecord::Scene(SceneRecord {
            timestamp_ns: 3,
            link_count: 1,
            links,
            surface: None,
        }),
    ];
    for r in &records {
        logger.write(r).unwrap();
    }
    assert_eq!(logger.finish().unwrap().messages, 4);
    let got = messages(&path);
    let v: Vec<Value> = got
        .iter()
        .map(|(_, _, _, data)| serde_json::from_slice(data).unwrap())
        .collect();
    assert_eq!(v[0]["measured"], json!([null, null, null]));
    assert_eq!(v[0]["desired"], json!([1.5, -0.0, 0.25]));
    assert_eq!(
        v[1]["pose"]["position"],
        json!({"x": null, "y": 1.0, "z": null})
    );
    assert_eq!(v[1]["pose"]["orientation"]["w"], Value::Null);
    assert_eq!(
        v[2]["transforms"][0]["translation"],
        json!({"x": null, "y": 1.0, "z": null})
    );
    let point = json!({"x": null, "y": null, "z": null});
    assert_eq!(v[3]["entities"][0]["lines"][0]["points"][0], point);
    assert_eq!(v[3]["entities"][0]["spheres"][0]["pose"]["position"], point);
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn chunks_are_zstd_compressed_and_read_back() {
    let path = temp_path("zstd.mcap");
    let recs = records();
    let mut logger = McapLogger::create(&path).unwrap();
    for r in &recs {
        logger.write(r).unwrap();
    }
    let stats = logger.finish().unwrap();
    let buf = std::fs::read(&path).unwrap();
    let summary = mcap::read::Summary::read(&buf).unwrap().unwrap();
    assert!(!summary.chunk_indexes.is_empty());
    let (mut packed, mut raw) = (0, 0);
    for c in &summary.chunk_indexes {
        assert_eq!(c.compression, "zstd");
        packed += c.compressed_size;
        raw += c.uncompressed_size;
    }
    // These messages repeat their keys: zstd shrinks them severalfold.
    assert!(packed * 4 < raw, "{packed} of {raw} bytes");
    assert_eq!(messages(&path).len() as u64, stats.messages);
    // The crate's reader reads every topic back.
    let columns = crate::reader::read_columns(&path).unwrap();
    assert!(columns.contains_key("/force"), "{:?}", columns.keys());
    std::fs::remove_file(&path).unwrap();
}
