//! The daemon's configuration file (`perimo run --config FILE`), TOML.
//!
//! ```toml
//! [robot]      # which arm, and whether it is the built-in simulator or an external driver
//! [demo]       # where the demonstration comes from
//! [transport]  # iceoryx2 service prefix, input ages, robot timeout
//! [log]        # MCAP log directory and decimation
//! [skill]      # load a skill learned earlier / save the skill on exit
//! [controller] # perimo_controller::ControllerConfig, every key
//! ```
//!
//! `perimo config --default` prints [`default_toml`] (the file `default.toml`
//! beside this module): every key, each with a
//! comment saying what it is and its unit. Parsing ([`DaemonConfig::from_toml_str`])
//! is strict: every key must be present (except the optional `skill.load`,
//! `skill.save`, `skill.allow_foreign` and `controller.learner.dmp.kernel_width`), unknown keys,
//! wrong types, values out of range and non-finite numbers (`nan`, `inf`) are
//! errors, and every error names the dotted key and, where it can be found,
//! the line.

mod locate;

use crate::SurfaceSpec;
use locate::{de_error, find_length_mismatch, find_non_finite, line_of_key};
use perimo_adapt::Method;
use perimo_controller::{ConfigError, ControllerConfig};
use perimo_sim::RobotModel;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::path::{Path, PathBuf};

/// The annotated default configuration, every key with a comment saying
/// what it is and its unit (`perimo config --default`). The test
/// `the_default_file_is_the_default` keeps it in step with the fields.
const DEFAULT_TOML: &str = include_str!("default.toml");

/// The annotated default configuration file.
#[must_use]
pub fn default_toml() -> &'static str {
    DEFAULT_TOML
}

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
    /// An arm from its URDF instead of `model` (`[robot.arm]`: `urdf_path`,
    /// `base_link`, `flange_link`, optionally `tool_mount`, `package_dirs`
    /// and `control`; see the README's "Your own arm").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arm: Option<perimo_sim::ArmSpec>,
}

impl RobotSection {
    /// The arm: `[robot.arm]` if given, else the preset `model`.
    #[must_use]
    pub fn robot(&self) -> perimo_sim::Robot {
        self.arm.clone().map_or(
            perimo_sim::Robot::Preset(self.model),
            perimo_sim::Robot::Urdf,
        )
    }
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
    /// Replace an earlier run's files in `out_dir` (`run.mcap`,
    /// `summary.json`, `metrics.json`); without it such a directory is
    /// refused. Optional, default false.
    #[serde(default)]
    pub overwrite: bool,
    /// Stamp the log with UNIX wall-clock time, read when each record is
    /// made (MCAP `log_time`, `publish_time` and the messages'
    /// `timestamp`), instead of the controller's clock from the start's
    /// wall-clock time. Optional, default false.
    #[serde(default)]
    pub wall_clock: bool,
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
    /// Start from `load` even if it was learned on another arm or in
    /// another space, does not say, or its learning did not finish.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub allow_foreign: bool,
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
    s.serialize_str(r.name())
}

fn de_robot<'de, D: Deserializer<'de>>(d: D) -> Result<RobotModel, D::Error> {
    let s = String::deserialize(d)?;
    s.parse().map_err(serde::de::Error::custom)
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
                arm: None,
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
                overwrite: false,
                wall_clock: false,
            },
            skill: SkillSection {
                load: None,
                save: Some(PathBuf::from("runs/daemon/skill.json")),
                allow_foreign: false,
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
        // Arrays of the wrong length (serde reads a prefix of a longer one).
        let reread: toml::Table =
            toml::from_str(&cfg.to_toml()).expect("a configuration serialises to valid TOML");
        path.clear();
        if let Some((key, given, expected)) = find_length_mismatch(&table, &reread, &mut path) {
            let line = line_of_key(src, &key);
            return Err(ConfigFileError::Invalid {
                key,
                line,
                reason: format!("must have {expected} entries, got {given}"),
            });
        }
        // 3. Ranges, and what the run would refuse (the simulator's set-up).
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
        if self.robot.driver == Driver::Simulator {
            // What `perimo run` would refuse when it builds the simulator.
            let r = &self.robot;
            crate::bridge::sim_config_for(&r.robot(), r.surface, self.controller.rate_hz, r.seed)
                .and_then(|c| c.validate())
                .map_err(|e| ConfigError::new("robot", format!("the simulator refuses it: {e}")))?;
        }
        Ok(())
    }

    /// The file's text (no comments; see [`default_toml`] for the commented default).
    #[must_use]
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("the configuration is plain data with string keys")
    }
}

/// The controller settings of a `perimo wipe --config` or `perimo sweep
/// --config` file (its `[controller]` table), refused unless in task space:
/// the wiping pipeline runs in task space. `Err` names the file.
pub fn wipe_controller(path: &Path) -> Result<ControllerConfig, String> {
    let c = DaemonConfig::load(path).map_err(|e| e.to_string())?;
    if c.controller.space != perimo_controller::MotionSpace::Task {
        return Err(format!(
            "{}: controller.space = \"joint\": `perimo wipe` runs the task-space \
             wiping pipeline; a joint-space controller runs with `perimo run`",
            path.display()
        ));
    }
    Ok(c.controller)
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

#[cfg(test)]
mod tests {
    use super::locate::{header, join, key_at, line_key};
    use super::*;

    /// The keys (dotted) and table headers of a TOML text, each with whether
    /// a comment line stands right above it. Commented-out keys (`# k = v`
    /// that parse as TOML) count as keys, so that optional keys are
    /// documented too.
    fn keys(text: &str) -> Vec<(String, bool)> {
        let mut table = String::new();
        let mut out = Vec::new();
        let lines: Vec<&str> = text.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            let commented = i > 0 && lines[i - 1].starts_with('#');
            if let Some(h) = header(l).or_else(|| l.strip_prefix("# ").and_then(header)) {
                // A table, or a commented-out optional one (`# [robot.arm]`).
                table = h.clone();
                out.push((h, commented));
            } else if let Some(k) = line_key(l) {
                out.push((join(&table, &k), commented));
            } else if let Some(kv) = l.strip_prefix("# ")
                && kv.parse::<toml::Table>().is_ok()
                && let Some(k) = line_key(kv)
            {
                // A commented-out optional key: `# key = value`.
                out.push((join(&table, &k), commented));
            }
        }
        out
    }

    /// The annotated file is the default, every key and table of the
    /// configuration is in it with a comment above it, and it has nothing else.
    #[test]
    fn the_default_file_is_the_default() {
        let cfg = DaemonConfig::from_toml_str(default_toml()).unwrap();
        assert_eq!(cfg, DaemonConfig::default());
        let documented = keys(default_toml());
        for (key, commented) in &documented {
            assert!(*commented, "no comment above `{key}` in default.toml");
        }
        let plain = DaemonConfig::default().to_toml();
        for (key, _) in keys(&plain) {
            assert!(
                documented.iter().any(|(k, _)| *k == key),
                "`{key}` is not in default.toml"
            );
        }
        let optional = [
            "skill.load",
            "skill.save",
            "skill.allow_foreign",
            "controller.learner.dmp.kernel_width",
            "robot.arm",
            "robot.arm.urdf_path",
            "robot.arm.base_link",
            "robot.arm.flange_link",
            "robot.arm.tool_mount",
            "robot.arm.package_dirs",
            "robot.arm.control",
        ];
        for (key, _) in &documented {
            assert!(
                keys(&plain).iter().any(|(k, _)| k == key) || optional.contains(&key.as_str()),
                "default.toml documents `{key}`, which the configuration does not have"
            );
        }
    }

    #[test]
    fn key_at_finds_the_key_and_line() {
        use super::locate::line_of_key;
        let src = "[a]\nx = 1\n\n[a.b]\ny = [\n  1,\n  2,\n]\n";
        assert_eq!(key_at(src, src.find("x").unwrap()), ("a.x".into(), 2));
        assert_eq!(key_at(src, src.find("2,").unwrap()), ("a.b.y".into(), 7));
        assert_eq!(key_at(src, src.find("[a.b]").unwrap()), ("a.b".into(), 4));
        assert_eq!(line_of_key(src, "a.b.y[1]"), Some(5));
        assert_eq!(line_of_key(src, "a.b"), Some(4));
    }
}
