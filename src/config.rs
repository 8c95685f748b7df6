//! The daemon's configuration file (`perimo run --config FILE`), TOML.
//!
//! ```toml
//! [robot]      # which arm, and whether it is the built-in simulator or an external driver
//! [demo]       # where the demonstration comes from
//! [transport]  # iceoryx2 service prefix, input ages, robot timeout
//! [log]        # MCAP log directory and decimation
//! [skill]      # load a skill learned earlier / save the skill on exit
//! [controller] # perimo::controller::ControllerConfig, every key
//! ```
//!
//! `perimo config --default` prints [`default_toml`]: every key, each with a
//! comment saying what it is and its unit. Parsing ([`DaemonConfig::from_toml_str`])
//! is strict: every key must be present (except the optional `skill.load`,
//! `skill.save` and `controller.learner.dmp.kernel_width`), unknown keys,
//! wrong types, values out of range and non-finite numbers (`nan`, `inf`) are
//! errors, and every error names the dotted key and, where it can be found,
//! the line.

use crate::controller::{ConfigError, ControllerConfig};
use crate::scenario::{SurfaceSpec, parse_robot, robot_name};
use perimo_adapt::Method;
use perimo_sim::RobotModel;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::path::{Path, PathBuf};

/// Where the robot is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Driver {
    /// The built-in rapier simulator, stepped inside the control loop.
    Simulator,
    /// An external driver process over iceoryx2: the daemon publishes
    /// `{prefix}/robot/command` and subscribes `{prefix}/robot/state`.
    External,
}

/// Where the demonstration comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DemoSource {
    /// `{prefix}/demo/pose` if a sample arrives within `demo.wait_s`,
    /// otherwise the built-in simulated demonstrator.
    Auto,
    /// Only `{prefix}/demo/pose` (motion capture); the controller waits.
    External,
    /// Only the built-in simulated demonstrator.
    Simulator,
}

/// `[robot]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// The arm.
    #[serde(serialize_with = "ser_robot", deserialize_with = "de_robot")]
    pub model: RobotModel,
    /// Built-in simulator or external driver.
    pub driver: Driver,
    /// The simulator's surface (driver = simulator only).
    #[serde(serialize_with = "ser_surface", deserialize_with = "de_surface")]
    pub surface: SurfaceSpec,
    /// Seed of the simulator's sensor noise (driver = simulator only).
    pub seed: u64,
}

/// `[demo]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemoSection {
    /// Where the demonstration comes from.
    pub source: DemoSource,
    /// With `source = "auto"`: seconds to wait for a `demo/pose` publisher
    /// before the built-in demonstrator takes over, s.
    pub wait_s: f64,
    /// Frequency of the built-in demonstrator's wiping motion, Hz.
    pub frequency_hz: f64,
    /// Left–right amplitude of the built-in demonstrator, m.
    pub amplitude_m: f64,
    /// Sample rate of the built-in demonstrator (a motion-capture system), Hz.
    pub sample_rate_hz: f64,
}

/// `[transport]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransportSection {
    /// Prefix of every iceoryx2 service name (`{prefix}/state`, …).
    pub prefix: String,
    /// Gestures older than this are ignored, ms.
    pub gesture_max_age_ms: f64,
    /// Markers older than this are ignored, ms.
    pub markers_max_age_ms: f64,
    /// Demonstration samples older than this are ignored, ms.
    pub demo_max_age_ms: f64,
    /// Without a valid robot state for this long the controller holds, ms.
    pub robot_timeout_ms: f64,
}

/// `[log]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogSection {
    /// Directory of `run.mcap` and `summary.json`; created if missing.
    pub out_dir: PathBuf,
    /// Write the MCAP log at all.
    pub mcap: bool,
    /// The dense topics (poses, force, phase, joints) are logged every this many cycles.
    pub every_n_cycles: u32,
    /// Capacity of the queue from the control loop to the logger thread, records.
    pub queue_capacity: usize,
}

/// `[skill]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SkillSection {
    /// Start from this skill file instead of a demonstration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load: Option<PathBuf>,
    /// Save the skill here (atomically) when the daemon stops.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub save: Option<PathBuf>,
}

/// The whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaemonConfig {
    /// `[robot]`.
    pub robot: RobotSection,
    /// `[demo]`.
    pub demo: DemoSection,
    /// `[transport]`.
    pub transport: TransportSection,
    /// `[log]`.
    pub log: LogSection,
    /// `[skill]`.
    #[serde(default)]
    pub skill: SkillSection,
    /// `[controller]`.
    pub controller: ControllerConfig,
}

fn ser_robot<S: Serializer>(r: &RobotModel, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(robot_name(*r))
}

fn de_robot<'de, D: Deserializer<'de>>(d: D) -> Result<RobotModel, D::Error> {
    let s = String::deserialize(d)?;
    parse_robot(&s).map_err(serde::de::Error::custom)
}

fn ser_surface<S: Serializer>(v: &SurfaceSpec, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&v.to_string())
}

fn de_surface<'de, D: Deserializer<'de>>(d: D) -> Result<SurfaceSpec, D::Error> {
    let s = String::deserialize(d)?;
    s.parse().map_err(serde::de::Error::custom)
}

/// A configuration file could not be read or is invalid.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigFileError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// A key is missing, unknown, of the wrong type or out of range.
    #[error("{}configuration key `{key}`: {reason}", line.map(|l| format!("line {l}: ")).unwrap_or_default())]
    Invalid {
        /// The dotted key (`controller.rate_hz`, `robot.surface`), or `""`
        /// for a syntax error outside any key.
        key: String,
        /// 1-based line in the file, when known.
        line: Option<usize>,
        /// What is wrong.
        reason: String,
    },
}

impl ConfigFileError {
    /// The dotted key, if the error is about one.
    #[must_use]
    pub fn key(&self) -> Option<&str> {
        match self {
            ConfigFileError::Invalid { key, .. } => Some(key),
            ConfigFileError::Io { .. } => None,
        }
    }

    /// The 1-based line, if known.
    #[must_use]
    pub fn line(&self) -> Option<usize> {
        match self {
            ConfigFileError::Invalid { line, .. } => *line,
            ConfigFileError::Io { .. } => None,
        }
    }
}

impl Default for DaemonConfig {
    /// The LWR-4 on the built-in simulator over a table tilted by 10°, the
    /// change-reference law at 500 Hz, logs in `runs/daemon`.
    fn default() -> Self {
        Self {
            robot: RobotSection {
                model: RobotModel::KukaLwr4,
                driver: Driver::Simulator,
                surface: SurfaceSpec::Tilted { degrees: 10.0 },
                seed: 1,
            },
            demo: DemoSection {
                source: DemoSource::Auto,
                wait_s: 2.0,
                frequency_hz: 0.8,
                amplitude_m: 0.08,
                sample_rate_hz: 120.0,
            },
            transport: TransportSection {
                prefix: "perimo".into(),
                gesture_max_age_ms: 200.0,
                markers_max_age_ms: 200.0,
                demo_max_age_ms: 100.0,
                robot_timeout_ms: 50.0,
            },
            log: LogSection {
                out_dir: PathBuf::from("runs/daemon"),
                mcap: true,
                every_n_cycles: 4,
                queue_capacity: 1 << 14,
            },
            skill: SkillSection {
                load: None,
                save: Some(PathBuf::from("runs/daemon/skill.json")),
            },
            controller: ControllerConfig::new(Method::ChangeReference, 500.0),
        }
    }
}

impl DaemonConfig {
    /// Reads and validates a file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ConfigFileError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigFileError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text)
    }

    /// Parses and validates TOML text.
    pub fn from_toml_str(src: &str) -> Result<Self, ConfigFileError> {
        // 1. Syntax, and non-finite numbers anywhere (TOML allows nan and inf).
        let table: toml::Table = toml::from_str(src).map_err(|e| de_error(src, &e))?;
        let mut path = String::new();
        if let Some((key, v)) = find_non_finite(&table, &mut path) {
            let line = line_of_key(src, &key);
            return Err(ConfigFileError::Invalid {
                key,
                line,
                reason: format!("must be a finite number, got {v}"),
            });
        }
        // 2. Structure: unknown and missing keys, types.
        let cfg: DaemonConfig = toml::from_str(src).map_err(|e| de_error(src, &e))?;
        // 3. Ranges.
        cfg.validate().map_err(|e| {
            let line = line_of_key(src, &e.key);
            ConfigFileError::Invalid {
                key: e.key,
                line,
                reason: e.reason,
            }
        })?;
        Ok(cfg)
    }

    /// Checks every value (the controller's through
    /// [`ControllerConfig::validate`]); the error names the dotted key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |k: &str, r: String| Err(ConfigError::new(k, r));
        let range = |k: &str, v: f64, lo: f64, hi: f64, unit: &str| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                bad(k, format!("must be in [{lo}, {hi}] {unit}, got {v}"))
            }
        };
        let d = &self.demo;
        range("demo.wait_s", d.wait_s, 0.0, 3600.0, "s")?;
        range("demo.frequency_hz", d.frequency_hz, 0.05, 5.0, "Hz")?;
        range("demo.amplitude_m", d.amplitude_m, 0.0, 0.5, "m")?;
        range("demo.sample_rate_hz", d.sample_rate_hz, 10.0, 1000.0, "Hz")?;
        let t = &self.transport;
        if let Err(r) = validate_prefix(&t.prefix) {
            return bad("transport.prefix", r);
        }
        range(
            "transport.gesture_max_age_ms",
            t.gesture_max_age_ms,
            1.0,
            10_000.0,
            "ms",
        )?;
        range(
            "transport.markers_max_age_ms",
            t.markers_max_age_ms,
            1.0,
            10_000.0,
            "ms",
        )?;
        range(
            "transport.demo_max_age_ms",
            t.demo_max_age_ms,
            1.0,
            10_000.0,
            "ms",
        )?;
        range(
            "transport.robot_timeout_ms",
            t.robot_timeout_ms,
            1.0,
            10_000.0,
            "ms",
        )?;
        let l = &self.log;
        if l.out_dir.as_os_str().is_empty() {
            return bad("log.out_dir", "must not be empty".into());
        }
        if !(1..=10_000).contains(&l.every_n_cycles) {
            return bad(
                "log.every_n_cycles",
                format!("must be in 1..=10000, got {}", l.every_n_cycles),
            );
        }
        if !(64..=1 << 22).contains(&l.queue_capacity) {
            return bad(
                "log.queue_capacity",
                format!("must be in 64..=4194304 records, got {}", l.queue_capacity),
            );
        }
        for (k, v) in [
            ("skill.load", &self.skill.load),
            ("skill.save", &self.skill.save),
        ] {
            if v.as_ref()
                .is_some_and(|p| p.as_os_str().is_empty() || p.file_name().is_none())
            {
                return bad(k, "must name a file".into());
            }
        }
        self.controller
            .validate()
            .map_err(|e| ConfigError::new(&format!("controller.{}", e.key), e.reason))?;
        if self.robot.driver == Driver::Simulator
            && !(50.0..=2000.0).contains(&self.controller.rate_hz)
        {
            return bad(
                "controller.rate_hz",
                format!(
                    "the built-in simulator runs at 50-2000 Hz, got {}",
                    self.controller.rate_hz
                ),
            );
        }
        Ok(())
    }

    /// The file's text (no comments; see [`default_toml`] for the commented default).
    #[must_use]
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("the configuration is plain data with string keys")
    }
}

/// Checks an iceoryx2 service prefix: 1–200 characters of `A-Z a-z 0-9 - _ .`
/// and inner `/`, without a leading or trailing `/`.
pub fn validate_prefix(p: &str) -> Result<(), String> {
    if p.is_empty()
        || p.len() > 200
        || p.starts_with('/')
        || p.ends_with('/')
        || p.contains("//")
        || !p
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '/' | '-' | '_' | '.'))
    {
        return Err(format!(
            "`{p}` must be 1-200 characters of A-Z a-z 0-9 - _ . and inner `/`, without a leading or trailing `/`"
        ));
    }
    Ok(())
}

/// Turns a toml error into a key-naming error.
fn de_error(src: &str, e: &toml::de::Error) -> ConfigFileError {
    let msg = e.message().trim().to_string();
    let (key, line) = match e.span() {
        Some(span) => {
            let (mut key, line) = key_at(src, span.start);
            // "missing field `x`" points at the table; "unknown field `x`" at the key.
            if let Some(f) = backticked(&msg, "missing field `") {
                key = join(&key, &f);
            } else if let Some(f) = backticked(&msg, "unknown field `")
                && !key.ends_with(&f)
            {
                key = join(&key, &f);
            }
            (key, Some(line))
        }
        None => (
            backticked(&msg, "missing field `").unwrap_or_default(),
            None,
        ),
    };
    ConfigFileError::Invalid {
        key,
        line,
        reason: msg,
    }
}

fn join(a: &str, b: &str) -> String {
    if a.is_empty() {
        b.to_string()
    } else {
        format!("{a}.{b}")
    }
}

fn backticked(msg: &str, after: &str) -> Option<String> {
    let i = msg.find(after)? + after.len();
    let rest = &msg[i..];
    Some(rest[..rest.find('`')?].to_string())
}

/// The header of a `[table]` or `[[array]]` line.
fn header(line: &str) -> Option<String> {
    let t = line.trim();
    let t = t.split('#').next().unwrap_or("").trim();
    let inner = t
        .strip_prefix("[[")
        .and_then(|s| s.strip_suffix("]]"))
        .or_else(|| t.strip_prefix('[').and_then(|s| s.strip_suffix(']')))?;
    Some(
        inner
            .split('.')
            .map(|p| p.trim().trim_matches('"'))
            .collect::<Vec<_>>()
            .join("."),
    )
}

/// The key of a `key = value` line (dotted keys kept).
fn line_key(line: &str) -> Option<String> {
    let t = line.trim_start();
    if t.starts_with('#') || t.starts_with('[') {
        return None;
    }
    let (k, _) = t.split_once('=')?;
    let k = k.trim();
    if k.is_empty() || k.contains(' ') && !k.contains('"') {
        return None;
    }
    Some(
        k.split('.')
            .map(|p| p.trim().trim_matches('"'))
            .collect::<Vec<_>>()
            .join("."),
    )
}

/// The dotted key at byte `offset` of `src`, and its 1-based line.
fn key_at(src: &str, offset: usize) -> (String, usize) {
    let mut table = String::new();
    let mut last_key: Option<String> = None;
    let mut pos = 0;
    for (i, line) in src.split_inclusive('\n').enumerate() {
        let end = pos + line.len();
        if let Some(h) = header(line) {
            table = h;
            last_key = None;
        } else if let Some(k) = line_key(line) {
            last_key = Some(k);
        }
        if offset < end || end == src.len() {
            let key = match (header(line), line_key(line)) {
                (Some(h), _) => h,
                (None, Some(k)) => join(&table, &k),
                // Inside a multi-line value: the key it belongs to.
                (None, None) => last_key
                    .as_deref()
                    .map(|k| join(&table, k))
                    .unwrap_or(table),
            };
            return (key, i + 1);
        }
        pos = end;
    }
    (table, src.lines().count().max(1))
}

/// The 1-based line where the dotted `key` (array indices and the part
/// below a scalar dropped) is defined, if it can be found.
fn line_of_key(src: &str, key: &str) -> Option<usize> {
    let key = key.split('[').next().unwrap_or(key);
    let mut table = String::new();
    let mut table_line = None;
    let mut best = None;
    for (i, line) in src.lines().enumerate() {
        if let Some(h) = header(line) {
            table = h;
            if table == key {
                table_line = Some(i + 1);
            }
        } else if let Some(k) = line_key(line) {
            let full = join(&table, &k);
            if full == key {
                return Some(i + 1);
            }
            // `controller.adaptation` names a table whose error is about one of its keys.
            if key.starts_with(&format!("{full}.")) {
                best = Some(i + 1);
            }
        }
    }
    best.or(table_line)
}

fn find_non_finite(t: &toml::Table, path: &mut String) -> Option<(String, f64)> {
    for (k, v) in t {
        let len = path.len();
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(k);
        if let Some(hit) = non_finite_value(v, path) {
            return Some(hit);
        }
        path.truncate(len);
    }
    None
}

fn non_finite_value(v: &toml::Value, path: &mut String) -> Option<(String, f64)> {
    match v {
        toml::Value::Float(f) if !f.is_finite() => Some((path.clone(), *f)),
        toml::Value::Table(t) => find_non_finite(t, path),
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                let len = path.len();
                path.push_str(&format!("[{i}]"));
                if let Some(hit) = non_finite_value(x, path) {
                    return Some(hit);
                }
                path.truncate(len);
            }
            None
        }
        _ => None,
    }
}

/// The comment above each table of [`default_toml`].
const TABLE_COMMENTS: &[(&str, &str)] = &[
    ("robot", "The robot: which arm, and where it is."),
    (
        "demo",
        "The demonstration the controller learns from (paper §2).",
    ),
    (
        "transport",
        "iceoryx2 shared-memory services: {prefix}/state (published each cycle),\n{prefix}/coach/gesture, {prefix}/coach/markers, {prefix}/demo/pose (subscribed),\n{prefix}/robot/command (published) and {prefix}/robot/state (subscribed) with driver = \"external\".",
    ),
    (
        "log",
        "The MCAP log (open it in Foxglove) and the run summary.",
    ),
    (
        "skill",
        "The learned skill (DMP weights, frequency, goal, amplitude), JSON.",
    ),
    (
        "controller",
        "The controller (perimo::controller::ControllerConfig).",
    ),
    (
        "controller.learner",
        "Learning from the demonstration: adaptive oscillator (6)-(11) and ILWR (12)-(15).",
    ),
    (
        "controller.learner.dmp",
        "The periodic DMP (1)-(5) on the tool position (x, y, z in the robot base frame).",
    ),
    (
        "controller.learner.oscillator",
        "The adaptive frequency oscillator with its Fourier series, eqs. (6)-(11).",
    ),
    (
        "controller.learner.ilwr",
        "Incremental locally weighted regression, eqs. (13)-(15), while learning.",
    ),
    (
        "controller.adaptation",
        "The force adaptation law (Table 1): change-reference (16)-(21), direct (22)-(23), derived (24).\nPer-DOF lists are [x, y, z].",
    ),
    (
        "controller.force_coaching",
        "Force coaching, eq. (26): a push on the robot changes the motion where it happened.",
    ),
    (
        "controller.position_coaching",
        "Position-error coaching, eq. (32), with the compliant axis x.",
    ),
    (
        "controller.gesture",
        "Gesture coaching, eqs. (28)-(31) and (33)-(36).",
    ),
    ("controller.markers", "The marker field, eq. (27)."),
];

/// The comment above each key of [`default_toml`].
const KEY_COMMENTS: &[(&str, &str)] = &[
    (
        "robot.model",
        "The arm: \"kuka-lwr4\" (torque controlled), \"armar3\" (position controlled), \"cbi\" (torque controlled).",
    ),
    (
        "robot.driver",
        "\"simulator\": the built-in rapier simulator, stepped inside the control loop;\n\"external\": a driver process behind {prefix}/robot/state and {prefix}/robot/command\n(e.g. `perimo sim-server`).",
    ),
    (
        "robot.surface",
        "The simulator's surface under the wiping centre (driver = \"simulator\" only):\n\"flat\", \"tilted:DEG\" (|DEG| <= 30), \"curved:RADIUS_M\" (0.2-10 m), \"step:HEIGHT_M\" (|h| <= 0.05 m).",
    ),
    (
        "robot.seed",
        "Seed of the simulator's sensor noise and of the built-in demonstrator (integer).",
    ),
    (
        "demo.source",
        "\"auto\": {prefix}/demo/pose if a sample arrives within wait_s, else the built-in demonstrator;\n\"external\": only {prefix}/demo/pose (motion capture); \"simulator\": only the built-in demonstrator.",
    ),
    (
        "demo.wait_s",
        "With source = \"auto\": how long to wait for a demo/pose publisher, s.",
    ),
    (
        "demo.frequency_hz",
        "Frequency of the built-in demonstrator's left-right wipe, Hz (0.05-5).",
    ),
    (
        "demo.amplitude_m",
        "Amplitude of the built-in demonstrator's wipe along y, m (0-0.5).",
    ),
    (
        "demo.sample_rate_hz",
        "Sample rate of the built-in demonstrator (a motion-capture system), Hz (10-1000).",
    ),
    (
        "transport.prefix",
        "Prefix of every service name, e.g. \"perimo\" gives perimo/state. Letters, digits, - _ . and inner /.",
    ),
    (
        "transport.gesture_max_age_ms",
        "A gesture is used while it is at most this old, ms (1-10000).",
    ),
    (
        "transport.markers_max_age_ms",
        "Markers are used while they are at most this old, ms (1-10000).",
    ),
    (
        "transport.demo_max_age_ms",
        "Demonstration samples older than this are dropped, ms (1-10000).",
    ),
    (
        "transport.robot_timeout_ms",
        "driver = \"external\": without a valid robot state for this long the controller holds, ms (1-10000).",
    ),
    (
        "log.out_dir",
        "Directory of run.mcap and summary.json; created if missing.",
    ),
    ("log.mcap", "Write the MCAP log (true/false)."),
    (
        "log.every_n_cycles",
        "Poses, force, phase and joints are logged every this many control cycles (1-10000).",
    ),
    (
        "log.queue_capacity",
        "Records the queue from the control loop to the logger thread holds; when full, records are dropped\nand counted, the loop never waits (64-4194304).",
    ),
    (
        "skill.load",
        "Start from this skill file (skip the demonstration). Absent: learn from a demonstration.",
    ),
    (
        "skill.save",
        "Save the skill here, atomically, when the daemon stops (SIGINT, SIGTERM, --duration). Absent: not saved.",
    ),
    (
        "controller.rate_hz",
        "Control rate, Hz (50-10000; the built-in simulator 50-2000). The simulator steps at this rate.",
    ),
    (
        "controller.space",
        "What the DMP encodes: \"task\" (the tool position x, y, z, with force adaptation) or \"joint\"\n(the 7 joint angles, learned through IK and coached through the Jacobian's pseudo-inverse,\neq. (37); the motion then runs in free space, without seeking contact).",
    ),
    (
        "controller.n_kernels",
        "Kernels of the DMP, N of eq. (3) (1-200); overrides learner.dmp.n_kernels.",
    ),
    (
        "controller.adaptation_forgetting_factor",
        "Forgetting factor lambda of the regression while adapting and coaching, (0, 1].",
    ),
    (
        "controller.force_target_n",
        "Desired contact force F_0 along -z, N (> 0).",
    ),
    (
        "controller.force_modulation",
        "Variation of F_0 along the period: F_0 (1 + a sin phi) (Fig. 7), a in [0, 1); 0 for none.",
    ),
    (
        "controller.force_limit_n",
        "Above this measured force the controller holds, N (> force_target_n (1 + force_modulation)).",
    ),
    (
        "controller.contact_loss_s",
        "Contact lost for this long sends the controller back to seeking contact, s.",
    ),
    (
        "controller.sensor_timeout_s",
        "Invalid or frozen force readings for this long make the controller hold, s.",
    ),
    (
        "controller.reproduce_periods",
        "Periods replayed in free space before seeking contact.",
    ),
    (
        "controller.workspace_min",
        "Lower corner [x, y, z] of the box the commanded tool position is kept in, m (base frame);\nleaving it while in contact makes the controller hold.",
    ),
    (
        "controller.workspace_max",
        "Upper corner [x, y, z] of that box, m.",
    ),
    (
        "controller.stiffness",
        "Cartesian stiffness of the commanded impedance: x, y, z in N/m, then rx, ry, rz in N m/rad.",
    ),
    (
        "controller.compliant_stiffness",
        "Stiffness of the coached axis x while position-error coaching, N/m (§5.3).",
    ),
    (
        "controller.damping_ratio",
        "Damping ratio of the commanded impedance (dimensionless).",
    ),
    (
        "controller.push_coaching",
        "How a physical push coaches: \"force\" (the measured force, eq. 26) or \"position-error\"\n(the displacement of the compliant robot, eq. 32).",
    ),
    (
        "controller.marker_dof",
        "The DOF the marker field coaches: 0 = x, 1 = y, 2 = z.",
    ),
    (
        "controller.coach_release_s",
        "Coaching ends this long after the last coaching input, s.",
    ),
    (
        "controller.learner.drive",
        "Which signal drives the oscillator: \"largest_amplitude\" (the DOF with the largest variance)\nor { dof = K } for DOF K.",
    ),
    (
        "controller.learner.derivatives",
        "How velocity and acceleration of the demonstration are estimated for eq. (12):\n\"fourier_series\" (the phase-locked Fourier series, no lag) or\n{ state_variable = { cutoff_hz = F } } (a second-order filter with cutoff F Hz).",
    ),
    (
        "controller.learner.drive_selection_s",
        "Seconds of variance measurement before the drive DOF is chosen, s.",
    ),
    (
        "controller.learner.min_learned_periods",
        "Periods learned after the frequency has converged before the skill counts as learned.",
    ),
    (
        "controller.learner.min_amplitude",
        "Smallest standard deviation of the drive DOF that counts as motion, m.",
    ),
    (
        "controller.learner.dmp.dof",
        "Degrees of freedom of the DMP; replaced by controller.space (3 in task space, 7 in joint space).",
    ),
    (
        "controller.learner.dmp.n_kernels",
        "Kernels N of eq. (3); replaced by controller.n_kernels.",
    ),
    ("controller.learner.dmp.alpha_z", "alpha_z of eq. (1), 1/s."),
    (
        "controller.learner.dmp.beta_z",
        "beta_z of eq. (1); alpha_z = 4 beta_z is critically damped.",
    ),
    (
        "controller.learner.dmp.modulation_time_constant",
        "Time constant with which a new goal, frequency or amplitude takes effect, s; 0 for immediate.",
    ),
    (
        "controller.learner.dmp.kernel_width",
        "Optional: kernel width h_i of eq. (4) (dimensionless); absent gives 2.5 N.",
    ),
    (
        "controller.learner.oscillator.coupling_strength",
        "Coupling strength K of eqs. (6)-(7), per period with normalise = true (1/s otherwise).",
    ),
    (
        "controller.learner.oscillator.learning_rate",
        "Learning constant eta of eqs. (10)-(11), per period with normalise = true (1/s otherwise).",
    ),
    (
        "controller.learner.oscillator.order",
        "Order M of the Fourier series (9).",
    ),
    (
        "controller.learner.oscillator.initial_frequency",
        "Initial frequency estimate Omega(0), rad/s.",
    ),
    (
        "controller.learner.oscillator.min_frequency",
        "Lowest frequency the estimate may take, rad/s.",
    ),
    (
        "controller.learner.oscillator.max_frequency",
        "Highest frequency the estimate may take, rad/s.",
    ),
    (
        "controller.learner.oscillator.max_substep",
        "Longest Euler sub-step of the oscillator, s.",
    ),
    (
        "controller.learner.oscillator.convergence_tolerance",
        "Converged when the relative change of Omega over one period stays below this ...",
    ),
    (
        "controller.learner.oscillator.convergence_periods",
        "... for this many consecutive periods.",
    ),
    (
        "controller.learner.oscillator.normalise",
        "Divide the error of eq. (8) by the input's running amplitude and take K, eta per period (true/false).",
    ),
    (
        "controller.learner.oscillator.bootstrap",
        "Seed Omega from the first periods of the signal before adapting it (true/false).",
    ),
    (
        "controller.learner.ilwr.forgetting_factor",
        "Forgetting factor lambda of eq. (14) while learning, (0, 1].",
    ),
    (
        "controller.learner.ilwr.initial_p",
        "Initial inverse covariance P_i (the paper starts at 1).",
    ),
    (
        "controller.learner.ilwr.p_floor",
        "Floor of P_i, so adaptation never freezes (§3.2).",
    ),
    (
        "controller.learner.ilwr.p_ceiling",
        "Ceiling of P_i for kernels that are never visited.",
    ),
    (
        "controller.adaptation.method",
        "The law: \"change-reference\", \"direct\" or \"derived\".",
    ),
    (
        "controller.adaptation.selection",
        "Force selection S_F: the DOFs [x, y, z] adapted to the force (a table: only z).",
    ),
    (
        "controller.adaptation.max_force_error",
        "Largest force error fed back, N (§3.1).",
    ),
    (
        "controller.adaptation.k_i",
        "Change-reference: integral gain k_i per DOF, m/(N s), eq. (19).",
    ),
    (
        "controller.adaptation.k_p",
        "Change-reference: proportional gain k_p per DOF, m/N, eq. (19).",
    ),
    (
        "controller.adaptation.approach_speed",
        "Speed of the approach towards the surface before contact, m/s (§5.2).",
    ),
    (
        "controller.adaptation.contact_threshold_n",
        "Contact is made along a selected DOF when |F| there exceeds this, N.",
    ),
    (
        "controller.adaptation.k_l",
        "Direct and derived: learning gain k_l of eqs. (22) (1/N) and (24) (m/N).",
    ),
    (
        "controller.adaptation.k_fb",
        "Direct: gain k_fb of the feedback d(F) of eq. (23); 0 for none.",
    ),
    (
        "controller.adaptation.derivative_cutoff_hz",
        "Cutoff of the filter that differentiates the noisy signal, Hz.",
    ),
    (
        "controller.force_coaching.selection",
        "The DOFs [x, y, z] a push coaches.",
    ),
    (
        "controller.force_coaching.k_l",
        "Gain k_l of eq. (26), 1/N.",
    ),
    (
        "controller.force_coaching.deadband_n",
        "Forces below this (plus the friction allowance) are not coaching, N.",
    ),
    (
        "controller.force_coaching.friction_coefficient",
        "Upper bound of the sponge's friction coefficient on the surface.",
    ),
    (
        "controller.position_coaching.selection",
        "The compliant DOFs [x, y, z] coached by displacement.",
    ),
    (
        "controller.position_coaching.gain",
        "Gain k of eq. (32), 1/m in forcing-term units.",
    ),
    (
        "controller.position_coaching.deadband_m",
        "Displacements below this are tracking error, not coaching, m.",
    ),
    ("controller.gesture.gamma", "gamma of eq. (29)."),
    ("controller.gesture.eta", "eta of eq. (31), 1/m."),
    ("controller.gesture.r_m", "r_m of eq. (31), m."),
    (
        "controller.gesture.beta",
        "beta of eq. (29), 1/rad (the paper's -10/pi).",
    ),
    (
        "controller.gesture.xi_left",
        "xi_L of eq. (36): the left hand's field centre lies this far in front of it, m.",
    ),
    ("controller.gesture.xi_right", "xi_R of eq. (35), m."),
    (
        "controller.gesture.max_coupling",
        "Largest norm of the coupling term C_y.",
    ),
    (
        "controller.gesture.slow_down_factor",
        "Frequency factor while the open hand is shown (§5.4), (0, 1].",
    ),
    (
        "controller.gesture.goal_selection",
        "DOFs [x, y, z] of the goal that one-finger pointing moves.",
    ),
    ("controller.markers.range", "Range of the marker field, m."),
    (
        "controller.markers.strength",
        "Strength of the 1/p^2 term, m^2.",
    ),
    (
        "controller.markers.offset",
        "Offset of the field (dimensionless).",
    ),
    (
        "controller.markers.divisor",
        "Divisor of the field (dimensionless).",
    ),
    (
        "controller.markers.min_distance",
        "Smallest marker distance used, m.",
    ),
    (
        "controller.markers.gain",
        "Gain of the marker field's error into the forcing term.",
    ),
];

/// Optional keys: (table, key, example value).
const OPTIONAL_KEYS: &[(&str, &str, &str)] = &[
    ("skill", "load", "\"runs/daemon/skill.json\""),
    ("skill", "save", "\"runs/daemon/skill.json\""),
    ("controller.learner.dmp", "kernel_width", "100.0"),
];

fn has_key(plain: &str, table: &str, key: &str) -> bool {
    let mut t = String::new();
    for line in plain.lines() {
        if let Some(h) = header(line) {
            t = h;
        } else if t == table && line_key(line).as_deref() == Some(key) {
            return true;
        }
    }
    false
}

fn comment_for(table: &[(&str, &'static str)], key: &str) -> Option<&'static str> {
    table.iter().find(|(k, _)| *k == key).map(|(_, c)| *c)
}

fn push_comment(out: &mut String, text: &str) {
    for l in text.lines() {
        out.push_str("# ");
        out.push_str(l);
        out.push('\n');
    }
}

/// The default configuration as commented TOML (`perimo config --default`):
/// every key with a comment above it saying what it is and its unit.
/// [`DaemonConfig::from_toml_str`] of it gives [`DaemonConfig::default`].
#[must_use]
pub fn default_toml() -> String {
    annotate(&DaemonConfig::default().to_toml())
}

fn annotate(plain: &str) -> String {
    let mut out = String::from(
        "# perimo daemon configuration (perimo run --config FILE).\n\
         # Every key is required except skill.load, skill.save and controller.learner.dmp.kernel_width;\n\
         # unknown keys, values out of range and nan/inf are errors.\n",
    );
    let mut table = String::new();
    for line in plain.lines() {
        if let Some(h) = header(line) {
            table = h;
            out.push('\n');
            if let Some(c) = comment_for(TABLE_COMMENTS, &table) {
                push_comment(&mut out, c);
            }
            out.push_str(line);
            out.push('\n');
            // Optional keys the defaults leave out: shown commented out.
            for (t, k, example) in OPTIONAL_KEYS {
                if *t == table && !has_key(plain, t, k) {
                    push_comment(
                        &mut out,
                        comment_for(KEY_COMMENTS, &join(t, k)).unwrap_or(""),
                    );
                    out.push_str(&format!("# {k} = {example}\n"));
                }
            }
        } else if let Some(k) = line_key(line) {
            let full = join(&table, &k);
            if let Some(c) = comment_for(KEY_COMMENTS, &full) {
                push_comment(&mut out, c);
            }
            out.push_str(line);
            out.push('\n');
        } else if !line.trim().is_empty() {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every table and key of the default file has a comment, and no comment is stale.
    #[test]
    fn every_key_of_the_default_has_a_comment() {
        let plain = DaemonConfig::default().to_toml();
        let mut table = String::new();
        let mut seen = Vec::new();
        for line in plain.lines() {
            if let Some(h) = header(line) {
                assert!(
                    comment_for(TABLE_COMMENTS, &h).is_some(),
                    "table [{h}] has no comment"
                );
                seen.push(h.clone());
                table = h;
            } else if let Some(k) = line_key(line) {
                let full = join(&table, &k);
                assert!(
                    comment_for(KEY_COMMENTS, &full).is_some(),
                    "key {full} has no comment"
                );
                seen.push(full);
            }
        }
        for (t, k, _) in OPTIONAL_KEYS {
            seen.push(join(t, k));
        }
        for (k, _) in TABLE_COMMENTS.iter().chain(KEY_COMMENTS) {
            assert!(seen.iter().any(|s| s == k), "stale comment for {k}");
        }
    }

    #[test]
    fn the_default_round_trips() {
        let text = default_toml();
        let cfg = DaemonConfig::from_toml_str(&text).unwrap();
        assert_eq!(cfg, DaemonConfig::default());
        // Every key line is preceded by a comment line.
        let lines: Vec<&str> = text.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            if line_key(l).is_some() {
                assert!(
                    lines[i - 1].starts_with('#'),
                    "no comment above line {}: {l}",
                    i + 1
                );
            }
        }
    }

    #[test]
    fn key_at_finds_the_key_and_line() {
        let src = "[a]\nx = 1\n\n[a.b]\ny = [\n  1,\n  2,\n]\n";
        assert_eq!(key_at(src, src.find("x").unwrap()), ("a.x".into(), 2));
        assert_eq!(key_at(src, src.find("2,").unwrap()), ("a.b.y".into(), 7));
        assert_eq!(key_at(src, src.find("[a.b]").unwrap()), ("a.b".into(), 4));
        assert_eq!(line_of_key(src, "a.b.y[1]"), Some(5));
        assert_eq!(line_of_key(src, "a.b"), Some(4));
    }
}
