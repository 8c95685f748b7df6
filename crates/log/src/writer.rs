//! [`McapLogger`]: formats the records as JSON and writes them into MCAP
//! chunks, flushed so that a killed run leaves a readable file.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use perimo_adapt::Hand;
use perimo_controller::MAX_JOINTS;
use perimo_controller::rtqueue::Consumer;
use serde::Serialize;

use crate::messages::{
    Adaptation, CoachInput, Cube, DmpWeights, Entity, Force, FrameTransforms, JointStates, Joints,
    LineStrip, LinkTransforms, Log, PhaseMessage, Pose, PoseInFrame, Rgba, SceneUpdate, Spheres,
    Stamp, Text, Transform,
};
use crate::robot::LinkTree;
use crate::schema::{TOPIC_COUNT, TOPICS, Topic, schema_bytes};
use crate::{
    CoachSource, LogAttachment, LogLevel, LogRecord, MAX_LOG_WEIGHTS, MAX_PATH_POINTS,
    MAX_SCENE_LINKS, McapLogError, McapLoggerOptions, PathPointRecord, SceneRecord,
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

/// zstd's level for the chunks. On a `perimo wipe` log, level 1 without
/// worker threads wrote the chunks with 0.063 s of CPU instead of 0.099 s
/// (level 3 with two workers: the `mcap` crate's defaults) and 0.087 s
/// (level 3 alone), and made the smallest file (3.36 MB instead of
/// 3.62 MB): benches/RESULTS.md, *The MCAP logger's cost*.
const ZSTD_LEVEL: u32 = 1;

/// zstd's worker threads: none, the logger thread compresses. A chunk is
/// closed every 0.5 s of log time at about 280 kB, too small for zstd's
/// multi-threaded mode to pay for its job hand-offs: the `mcap` crate's
/// default (a worker per physical core) cost more CPU in all, on the cores
/// the simulation runs on.
const ZSTD_THREADS: u32 = 0;

/// Writes [`LogRecord`]s to an MCAP file; runs on a non-real-time thread.
pub struct McapLogger {
    out: Output,
    options: McapLoggerOptions,
    path_points: Vec<[f64; 3]>,
    joint_names: Vec<String>,
    /// The robot's link tree: every joint state becomes `/tf`.
    tree: Option<LinkTree>,
    /// The URDF, until `/robot_description` is written (with the first record).
    description_pending: Option<String>,
    /// Log time of the last record written, ns.
    last_log_time: u64,
}

/// The MCAP side of a logger: the file, its channels, the buffer every
/// message is serialised into, and the counts. Apart from the formatting
/// state, so that a message may borrow that state while it is written.
struct Output {
    writer: Option<mcap::Writer<BufWriter<File>>>,
    path: PathBuf,
    channel_ids: [u16; TOPIC_COUNT],
    sequences: [u32; TOPIC_COUNT],
    chunk_start_ns: Option<u64>,
    buf: Vec<u8>,
    stats: McapLogStats,
}

impl core::fmt::Debug for McapLogger {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("McapLogger")
            .field("path", &self.out.path)
            .field("stats", &self.out.stats)
            .finish()
    }
}

/// The joint names of every `/joint_states` slot: those given, then
/// `joint_i` for the rest up to [`MAX_JOINTS`].
pub(crate) fn padded_joint_names(given: &[String]) -> Vec<String> {
    (0..MAX_JOINTS)
        .map(|i| {
            given
                .get(i)
                .cloned()
                .unwrap_or_else(|| format!("joint_{i}"))
        })
        .collect()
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

/// The color of the arm's line strip, of its link spheres, of the surface
/// and of the learned path.
const ARM: Rgba = Rgba::new(1.0, 0.55, 0.0, 1.0);
const LINKS: Rgba = Rgba::new(0.3, 0.3, 0.35, 1.0);
const SURFACE: Rgba = Rgba::new(0.4, 0.6, 0.9, 0.6);
const PATH: Rgba = Rgba::new(0.1, 0.8, 0.2, 1.0);

impl Output {
    fn mcap_err(&self, source: mcap::McapError) -> McapLogError {
        McapLogError::Mcap {
            path: self.path.clone(),
            source,
        }
    }

    /// Serialises `value` into the buffer and writes it on `topic`.
    fn emit<T: Serialize>(
        &mut self,
        topic: Topic,
        log_time: u64,
        value: &T,
    ) -> Result<(), McapLogError> {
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

    /// A `foxglove.Log` message from `perimo`.
    fn emit_log(&mut self, t: u64, level: LogLevel, message: &str) -> Result<(), McapLogError> {
        self.emit(
            Topic::Log,
            t,
            &Log::new(Stamp::new(t), level as u8, message),
        )
    }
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
            .compression_level(ZSTD_LEVEL)
            .compression_threads(ZSTD_THREADS)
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
        let joint_names = padded_joint_names(&options.joint_names);
        let description_pending = options.robot.as_ref().map(|r| r.urdf.clone());
        let last_log_time = options.time_offset_ns;
        Ok(McapLogger {
            out: Output {
                writer: Some(writer),
                path,
                channel_ids,
                sequences: [0; TOPIC_COUNT],
                chunk_start_ns: None,
                buf: Vec::with_capacity(4096),
                stats: McapLogStats::default(),
            },
            options,
            path_points: Vec::with_capacity(256),
            joint_names,
            tree,
            description_pending,
            last_log_time,
        })
    }

    /// The file being written.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.out.path
    }

    /// What has been written so far.
    #[must_use]
    pub fn stats(&self) -> McapLogStats {
        self.out.stats
    }

    /// Attaches a file to the log now (e.g. the skill, at the end of a
    /// run), stamped with the last record's log time.
    pub fn attach(&mut self, a: &LogAttachment) -> Result<(), McapLogError> {
        let t = self.last_log_time;
        let out = &mut self.out;
        let Some(writer) = out.writer.as_mut() else {
            return Ok(());
        };
        let result = attach(writer, a, t);
        result.map_err(|e| out.mcap_err(e))?;
        // Attaching closed the open chunk.
        if out.chunk_start_ns.take().is_some() {
            out.stats.chunks += 1;
        }
        Ok(())
    }

    /// Formats and writes one record, closing the chunk when the flush
    /// interval has passed.
    pub fn write(&mut self, record: &LogRecord) -> Result<(), McapLogError> {
        let t = record
            .timestamp_ns()
            .saturating_add(self.options.time_offset_ns);
        self.out.stats.records += 1;
        self.last_log_time = t;
        let ts = Stamp::new(t);
        let frame = self.options.frame_id.as_str();
        let out = &mut self.out;
        if let Some(urdf) = self.description_pending.take() {
            out.emit(Topic::RobotDescription, t, &Text { data: &urdf })?;
        }
        match record {
            LogRecord::ToolPose(r) => {
                let v = PoseInFrame {
                    frame_id: frame,
                    pose: Pose::new(&r.position, &r.orientation),
                    timestamp: ts,
                };
                out.emit(Topic::ToolPose, t, &v)?;
                if self.tree.is_some() {
                    // `/tf` is the robot's link tree, from the joint states.
                    return self.maybe_close_chunk(t);
                }
                let tf = Transform {
                    child_frame_id: "tool",
                    parent_frame_id: frame,
                    rotation: (&r.orientation).into(),
                    timestamp: ts,
                    translation: (&r.position).into(),
                };
                out.emit(Topic::Tf, t, &FrameTransforms { transforms: [tf] })?;
            }
            LogRecord::DesiredPose(r) => {
                let v = PoseInFrame {
                    frame_id: frame,
                    pose: Pose::new(&r.position, &r.orientation),
                    timestamp: ts,
                };
                out.emit(Topic::DesiredPose, t, &v)?;
            }
            LogRecord::JointState(r) => {
                let n = usize::from(r.dof).min(MAX_JOINTS);
                let v = JointStates {
                    joints: Joints {
                        names: &self.joint_names,
                        position: &r.position[..n],
                        velocity: &r.velocity[..n],
                    },
                    timestamp: ts,
                };
                out.emit(Topic::JointStates, t, &v)?;
                if let Some(tree) = &self.tree {
                    let transforms = LinkTransforms {
                        tree,
                        frame_id: frame,
                        q: &r.position[..n],
                        timestamp: ts,
                    };
                    out.emit(Topic::Tf, t, &FrameTransforms { transforms })?;
                }
            }
            LogRecord::Force(r) => {
                let v = Force {
                    desired: &r.desired,
                    measured: &r.measured,
                    timestamp: ts,
                };
                out.emit(Topic::Force, t, &v)?;
            }
            LogRecord::Phase(r) => {
                let v = PhaseMessage {
                    controller_phase: r.controller_phase.name(),
                    omega: r.omega,
                    period_index: r.period_index,
                    phi: r.phi,
                    timestamp: ts,
                };
                out.emit(Topic::Phase, t, &v)?;
            }
            LogRecord::Transition(r) => {
                let message = format!("phase {} -> {}: {}", r.from.name(), r.to.name(), r.reason);
                out.emit_log(t, r.level, &message)?;
            }
            LogRecord::DmpWeights(r) => {
                let n = usize::from(r.count).min(MAX_LOG_WEIGHTS);
                let v = DmpWeights {
                    dof: r.dof,
                    period_index: r.period_index,
                    timestamp: ts,
                    weights: &r.weights[..n],
                };
                out.emit(Topic::DmpWeights, t, &v)?;
            }
            LogRecord::Adaptation(r) => {
                let v = Adaptation {
                    feedback_share: r.feedback_share,
                    force_error: r.force_error,
                    offset: &r.offset,
                    timestamp: ts,
                };
                out.emit(Topic::Adaptation, t, &v)?;
            }
            LogRecord::Coach(r) => {
                let v = CoachInput {
                    force: &r.force,
                    gesture: r.gesture.name(),
                    hand: r.hand.map(Hand::name),
                    source: r.source.name(),
                    target: &r.target,
                    timestamp: ts,
                };
                out.emit(Topic::Coach, t, &v)?;
                // A request for the original pattern is an event a reader
                // looks for in the log panel too.
                match r.source {
                    CoachSource::Restore => out.emit_log(
                        t,
                        LogLevel::Info,
                        "coach: the motion was switched back to the original pattern",
                    )?,
                    CoachSource::RestoreRefused => out.emit_log(
                        t,
                        LogLevel::Warning,
                        "coach: asked for the original pattern, but the skill is not running yet",
                    )?,
                    _ => {}
                }
            }
            LogRecord::Scene(r) => scene_update(out, frame, t, r)?,
            LogRecord::PathPoint(r) => {
                if collect_path_point(&mut self.path_points, r) {
                    let lines = [LineStrip::new(&self.path_points, 0.004, PATH)];
                    let path = Entity::new(ts, frame, "learned_path", &lines, Spheres::none(), &[]);
                    out.emit(Topic::LearnedPath, t, &SceneUpdate::new(&path, None))?;
                }
            }
        }
        self.maybe_close_chunk(t)
    }

    fn maybe_close_chunk(&mut self, t: u64) -> Result<(), McapLogError> {
        if let Some(start) = self.out.chunk_start_ns
            && t.saturating_sub(start) >= self.options.flush_interval_ns
        {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the current chunk and flushes the file buffer to the OS: every
    /// message written so far survives a crash of this process.
    pub fn flush(&mut self) -> Result<(), McapLogError> {
        let out = &mut self.out;
        if let Some(writer) = out.writer.as_mut() {
            let result = writer.flush();
            result.map_err(|e| out.mcap_err(e))?;
            if out.chunk_start_ns.take().is_some() {
                out.stats.chunks += 1;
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
        if dropped > self.out.stats.dropped_records {
            let new = dropped - self.out.stats.dropped_records;
            self.out.stats.dropped_records = dropped;
            let t = last_t
                .unwrap_or(0)
                .saturating_add(self.options.time_offset_ns);
            let message = format!("{new} log records dropped (queue full), {dropped} in total");
            self.out.emit_log(t, LogLevel::Warning, &message)?;
        }
        Ok(n)
    }

    /// Writes the summary section (schemas, channels, statistics, chunk and
    /// message indexes) and the footer, and closes the file.
    pub fn finish(mut self) -> Result<McapLogStats, McapLogError> {
        let out = &mut self.out;
        if let Some(mut writer) = out.writer.take() {
            let result = writer.finish();
            result.map_err(|e| out.mcap_err(e))?;
            let file = writer.into_inner();
            file.into_inner()
                .map_err(|e| McapLogError::Io {
                    path: out.path.clone(),
                    source: e.into_error(),
                })?
                .sync_all()
                .map_err(|source| McapLogError::Io {
                    path: out.path.clone(),
                    source,
                })?;
            if out.chunk_start_ns.take().is_some() {
                out.stats.chunks += 1;
            }
        }
        Ok(out.stats)
    }
}

/// `/scene`: the arm (a line strip through the link origins, a sphere at
/// each) and, if known, the surface (a box).
fn scene_update(
    out: &mut Output,
    frame: &str,
    t: u64,
    r: &SceneRecord,
) -> Result<(), McapLogError> {
    let ts = Stamp::new(t);
    let n = usize::from(r.link_count).min(MAX_SCENE_LINKS);
    let links = &r.links[..n];
    let lines = [LineStrip::new(links, 0.03, ARM)];
    let arm = Entity::new(
        ts,
        frame,
        "arm",
        &lines,
        Spheres::new(links, [0.06; 3], LINKS),
        &[],
    );
    let cube = r.surface.map(|s| {
        [Cube::new(
            Pose::new(&s.center, &s.orientation),
            &s.size,
            SURFACE,
        )]
    });
    let surface = cube
        .as_ref()
        .map(|c| Entity::new(ts, frame, "surface", &[], Spheres::none(), c));
    out.emit(Topic::Scene, t, &SceneUpdate::new(&arm, surface.as_ref()))
}

/// Adds a learned path's point to `points` (index 0 starts a new path;
/// a point out of order is dropped); true when the path is complete.
pub(crate) fn collect_path_point(points: &mut Vec<[f64; 3]>, r: &PathPointRecord) -> bool {
    let count = usize::from(r.count).min(MAX_PATH_POINTS);
    if r.index == 0 {
        points.clear();
    }
    if usize::from(r.index) != points.len() || points.len() >= count {
        return false;
    }
    points.push(r.point);
    points.len() == count
}
