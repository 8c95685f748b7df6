//! [`McapLogger`]: formats the records as JSON and writes them into MCAP
//! chunks, flushed so that a killed run leaves a readable file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use perimo_adapt::Hand;
use perimo_controller::MAX_JOINTS;
use perimo_controller::rtqueue::Consumer;
use serde_json::{Value, json};

use crate::robot::LinkTree;
use crate::schema::{TOPIC_COUNT, TOPICS, Topic, schema_bytes};
use crate::{
    CoachSource, JointStateRecord, LogAttachment, LogLevel, LogRecord, MAX_LOG_WEIGHTS,
    MAX_PATH_POINTS, MAX_SCENE_LINKS, McapLogError, McapLoggerOptions, SceneRecord,
};

/// What a finished log holds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct McapLogStats {
    /// MCAP messages written (a record may produce two, or none).
    pub messages: u64,
    /// Records consumed.
    pub records: u64,
    /// Chunks closed by the flush policy, [`McapLogger::flush`] or
    /// [`McapLogger::finish`] (chunks the size limit closed are not counted).
    pub chunks: u64,
    /// Records the real-time side dropped because the queue was full, as far
    /// as the logger has seen.
    pub dropped_records: u64,
}

/// Writes [`LogRecord`]s to an MCAP file; runs on a non-real-time thread.
pub struct McapLogger {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    path: PathBuf,
    options: McapLoggerOptions,
    channel_ids: [u16; TOPIC_COUNT],
    sequences: [u32; TOPIC_COUNT],
    chunk_start_ns: Option<u64>,
    path_points: Vec<[f64; 3]>,
    joint_names: Vec<String>,
    /// The robot's link tree: every joint state becomes `/tf`.
    tree: Option<LinkTree>,
    /// The URDF, until `/robot_description` is written (with the first record).
    description_pending: Option<String>,
    /// Log time of the last record written, ns.
    last_log_time: u64,
    buf: Vec<u8>,
    stats: McapLogStats,
}

impl core::fmt::Debug for McapLogger {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("McapLogger")
            .field("path", &self.path)
            .field("stats", &self.stats)
            .finish()
    }
}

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

/// Writes attachment `a` stamped `t` (closes the open chunk).
fn attach(
    writer: &mut mcap::Writer<BufWriter<File>>,
    a: &LogAttachment,
    t: u64,
) -> Result<(), mcap::McapError> {
    writer.attach(&mcap::Attachment {
        log_time: t,
        create_time: t,
        name: a.name.clone(),
        media_type: a.media_type.clone(),
        data: std::borrow::Cow::Borrowed(&a.data),
    })
}

impl McapLogger {
    /// Creates `path` with the default [`McapLoggerOptions`] and registers
    /// every schema and channel.
    pub fn create(path: impl AsRef<Path>) -> Result<McapLogger, McapLogError> {
        Self::create_with_options(path, McapLoggerOptions::default())
    }

    /// Creates `path` with `options` and registers every schema and channel.
    pub fn create_with_options(
        path: impl AsRef<Path>,
        options: McapLoggerOptions,
    ) -> Result<McapLogger, McapLogError> {
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|source| McapLogError::Io {
            path: path.clone(),
            source,
        })?;
        let mcap_err = |source| McapLogError::Mcap {
            path: path.clone(),
            source,
        };
        let mut writer = mcap::WriteOptions::new()
            .profile("")
            .library(concat!("perimo ", env!("CARGO_PKG_VERSION")))
            .compression(options.compress.then_some(mcap::Compression::Zstd))
            .chunk_size(Some(options.chunk_size.max(1024)))
            .create(BufWriter::new(file))
            .map_err(mcap_err)?;
        let mut schema_ids: BTreeMap<&str, u16> = BTreeMap::new();
        let mut channel_ids = [0u16; TOPIC_COUNT];
        for (i, (topic, schema_name)) in TOPICS.iter().enumerate() {
            let schema_id = match schema_ids.get(schema_name) {
                Some(id) => *id,
                None => {
                    let data = schema_bytes(schema_name)?;
                    let id = writer
                        .add_schema(schema_name, "jsonschema", &data)
                        .map_err(mcap_err)?;
                    schema_ids.insert(schema_name, id);
                    id
                }
            };
            channel_ids[i] = writer
                .add_channel(schema_id, topic, "json", &BTreeMap::new())
                .map_err(mcap_err)?;
        }
        let tree = match &options.robot {
            Some(r) => Some(LinkTree::from_urdf(&r.urdf, &options.joint_names)?),
            None => None,
        };
        let mut metadata = options.metadata.clone();
        if let Some(t) = &tree {
            metadata
                .entry("urdf_robot".to_owned())
                .or_insert_with(|| t.robot_name.clone());
        }
        if !metadata.is_empty() {
            writer
                .write_metadata(&mcap::records::Metadata {
                    name: "perimo".to_owned(),
                    metadata,
                })
                .map_err(mcap_err)?;
        }
        let robot_attachment = options.robot.as_ref().map(|r| LogAttachment {
            name: r.file_name.clone(),
            media_type: "application/xml".to_owned(),
            data: r.urdf.as_bytes().to_vec(),
        });
        for a in robot_attachment.iter().chain(&options.attachments) {
            attach(&mut writer, a, options.time_offset_ns).map_err(mcap_err)?;
        }
        let joint_names = (0..MAX_JOINTS)
            .map(|i| {
                options
                    .joint_names
                    .get(i)
                    .cloned()
                    .unwrap_or_else(|| format!("joint_{i}"))
            })
            .collect();
        let description_pending = options.robot.as_ref().map(|r| r.urdf.clone());
        let last_log_time = options.time_offset_ns;
        Ok(McapLogger {
            writer: Some(writer),
            path,
            options,
            channel_ids,
            sequences: [0; TOPIC_COUNT],
            chunk_start_ns: None,
            path_points: Vec::with_capacity(256),
            joint_names,
            tree,
            description_pending,
            last_log_time,
            buf: Vec::with_capacity(4096),
            stats: McapLogStats::default(),
        })
    }

    /// The file being written.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What has been written so far.
    #[must_use]
    pub fn stats(&self) -> McapLogStats {
        self.stats
    }

    fn mcap_err(&self, source: mcap::McapError) -> McapLogError {
        McapLogError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    /// Attaches a file to the log now (e.g. the skill, at the end of a
    /// run), stamped with the last record's log time.
    pub fn attach(&mut self, a: &LogAttachment) -> Result<(), McapLogError> {
        let t = self.last_log_time;
        let Some(writer) = self.writer.as_mut() else {
            return Ok(());
        };
        let result = attach(writer, a, t);
        result.map_err(|e| self.mcap_err(e))?;
        // Attaching closed the open chunk.
        if self.chunk_start_ns.take().is_some() {
            self.stats.chunks += 1;
        }
        Ok(())
    }

    fn emit(&mut self, topic: Topic, log_time: u64, value: &Value) -> Result<(), McapLogError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, value)?;
        let i = topic as usize;
        let header = mcap::records::MessageHeader {
            channel_id: self.channel_ids[i],
            sequence: self.sequences[i],
            log_time,
            publish_time: log_time,
        };
        self.sequences[i] = self.sequences[i].wrapping_add(1);
        let Some(writer) = self.writer.as_mut() else {
            return Ok(());
        };
        let result = writer.write_to_known_channel(&header, &self.buf);
        result.map_err(|e| self.mcap_err(e))?;
        self.stats.messages += 1;
        self.chunk_start_ns.get_or_insert(log_time);
        Ok(())
    }

    /// Formats and writes one record, closing the chunk when the flush
    /// interval has passed.
    pub fn write(&mut self, record: &LogRecord) -> Result<(), McapLogError> {
        let t = record
            .timestamp_ns()
            .saturating_add(self.options.time_offset_ns);
        self.stats.records += 1;
        self.last_log_time = t;
        let ts = stamp(t);
        let frame = self.options.frame_id.clone();
        if let Some(urdf) = self.description_pending.take() {
            self.emit(Topic::RobotDescription, t, &json!({ "data": urdf }))?;
        }
        match record {
            LogRecord::ToolPose(r) => {
                let v = json!({"timestamp": ts, "frame_id": frame, "pose": pose(&r.position, &r.orientation)});
                self.emit(Topic::ToolPose, t, &v)?;
                if self.tree.is_some() {
                    // `/tf` is the robot's link tree, from the joint states.
                    return self.maybe_close_chunk(t);
                }
                let tf = json!({"transforms": [{
                    "timestamp": stamp(t), "parent_frame_id": frame, "child_frame_id": "tool",
                    "translation": vec3(&r.position), "rotation": quat(&r.orientation)
                }]});
                self.emit(Topic::Tf, t, &tf)?;
            }
            LogRecord::DesiredPose(r) => {
                let v = json!({"timestamp": ts, "frame_id": frame, "pose": pose(&r.position, &r.orientation)});
                self.emit(Topic::DesiredPose, t, &v)?;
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
                self.emit(Topic::JointStates, t, &v)?;
                if let Some(tf) = self.link_transforms(t, r) {
                    self.emit(Topic::Tf, t, &tf)?;
                }
            }
            LogRecord::Force(r) => {
                let v = json!({"timestamp": ts, "measured": r.measured, "desired": r.desired});
                self.emit(Topic::Force, t, &v)?;
            }
            LogRecord::Phase(r) => {
                let v = json!({
                    "timestamp": ts, "controller_phase": r.controller_phase.name(),
                    "phi": r.phi, "omega": r.omega, "period_index": r.period_index
                });
                self.emit(Topic::Phase, t, &v)?;
            }
            LogRecord::Transition(r) => {
                let message = format!("phase {} -> {}: {}", r.from.name(), r.to.name(), r.reason);
                self.emit_log(t, r.level, &message)?;
            }
            LogRecord::DmpWeights(r) => {
                let n = usize::from(r.count).min(MAX_LOG_WEIGHTS);
                let v = json!({
                    "timestamp": ts, "period_index": r.period_index, "dof": r.dof,
                    "weights": &r.weights[..n]
                });
                self.emit(Topic::DmpWeights, t, &v)?;
            }
            LogRecord::Adaptation(r) => {
                let v = json!({
                    "timestamp": ts, "force_error": r.force_error, "offset": r.offset,
                    "feedback_share": r.feedback_share
                });
                self.emit(Topic::Adaptation, t, &v)?;
            }
            LogRecord::Coach(r) => {
                let v = json!({
                    "timestamp": ts, "source": r.source.name(), "gesture": r.gesture.name(),
                    "hand": r.hand.map(Hand::name), "target": r.target, "force": r.force
                });
                self.emit(Topic::Coach, t, &v)?;
                // A request for the original pattern is an event a reader
                // looks for in the log panel too.
                match r.source {
                    CoachSource::Restore => self.emit_log(
                        t,
                        LogLevel::Info,
                        "coach: the motion was switched back to the original pattern",
                    )?,
                    CoachSource::RestoreRefused => self.emit_log(
                        t,
                        LogLevel::Warning,
                        "coach: asked for the original pattern, but the skill is not running yet",
                    )?,
                    _ => {}
                }
            }
            LogRecord::Scene(r) => {
                let v = self.scene_update(t, r);
                self.emit(Topic::Scene, t, &v)?;
            }
            LogRecord::PathPoint(r) => {
                let count = usize::from(r.count).min(MAX_PATH_POINTS);
                if r.index == 0 {
                    self.path_points.clear();
                }
                if usize::from(r.index) == self.path_points.len() && self.path_points.len() < count
                {
                    self.path_points.push(r.point);
                    if self.path_points.len() == count {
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
                        self.emit(Topic::LearnedPath, t, &v)?;
                    }
                }
            }
        }
        self.maybe_close_chunk(t)
    }

    fn emit_log(&mut self, t: u64, level: LogLevel, message: &str) -> Result<(), McapLogError> {
        let v = json!({
            "timestamp": stamp(t), "level": level as u8, "message": message,
            "name": "perimo", "file": "", "line": 0
        });
        self.emit(Topic::Log, t, &v)
    }

    /// `/tf` of the robot at joint state `r`: `frame_id` → the root link,
    /// then one transform per URDF joint (parent link → child link).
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

    fn maybe_close_chunk(&mut self, t: u64) -> Result<(), McapLogError> {
        if let Some(start) = self.chunk_start_ns
            && t.saturating_sub(start) >= self.options.flush_interval_ns
        {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the current chunk and flushes the file buffer to the OS: every
    /// message written so far survives a crash of this process.
    pub fn flush(&mut self) -> Result<(), McapLogError> {
        if let Some(writer) = self.writer.as_mut() {
            let result = writer.flush();
            result.map_err(|e| self.mcap_err(e))?;
            if self.chunk_start_ns.take().is_some() {
                self.stats.chunks += 1;
            }
        }
        Ok(())
    }

    /// Writes every record available in `queue` and, if the real-time side
    /// dropped records since the last call, a `foxglove.Log` warning with the
    /// count. Returns the number of records written.
    pub fn drain(&mut self, queue: &mut Consumer<LogRecord>) -> Result<usize, McapLogError> {
        let mut n = 0;
        let mut last_t = None;
        while let Some(record) = queue.pop() {
            last_t = Some(record.timestamp_ns());
            self.write(&record)?;
            n += 1;
        }
        let dropped = queue.dropped();
        if dropped > self.stats.dropped_records {
            let new = dropped - self.stats.dropped_records;
            self.stats.dropped_records = dropped;
            let t = last_t
                .unwrap_or(0)
                .saturating_add(self.options.time_offset_ns);
            let message = format!("{new} log records dropped (queue full), {dropped} in total");
            self.emit_log(t, LogLevel::Warning, &message)?;
        }
        Ok(n)
    }

    /// Writes the summary section (schemas, channels, statistics, chunk and
    /// message indexes) and the footer, and closes the file.
    pub fn finish(mut self) -> Result<McapLogStats, McapLogError> {
        if let Some(mut writer) = self.writer.take() {
            let result = writer.finish();
            result.map_err(|e| self.mcap_err(e))?;
            let file = writer.into_inner();
            file.into_inner()
                .map_err(|e| McapLogError::Io {
                    path: self.path.clone(),
                    source: e.into_error(),
                })?
                .sync_all()
                .map_err(|source| McapLogError::Io {
                    path: self.path.clone(),
                    source,
                })?;
            if self.chunk_start_ns.take().is_some() {
                self.stats.chunks += 1;
            }
        }
        Ok(self.stats)
    }
}
