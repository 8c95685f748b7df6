//! A learned skill and its file format.

use crate::dmp::{DmpConfig, PeriodicDmp};
use crate::error::{DmpError, Result};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The `format` field of every skill file.
pub const SKILL_FORMAT: &str = "perimo-skill";
/// The skill file version this build writes and reads.
pub const SKILL_VERSION: u32 = 1;

/// Everything needed to replay a learned periodic motion: the DMP's
/// parameters and weights, frequency, goal and amplitude, and the state to
/// start from.
///
/// Saved as self-describing JSON (`format`, `version` first). Loading checks
/// the version, every size and that every number is finite, and names what
/// is wrong; unknown fields are errors. Saving is atomic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Skill {
    /// Always [`SKILL_FORMAT`].
    pub format: String,
    /// Always [`SKILL_VERSION`] for files this build writes.
    pub version: u32,
    /// DMP parameters (DOFs, kernels, gains).
    pub dmp: DmpConfig,
    /// Frequency `Ω`, rad/s.
    pub frequency: f64,
    /// Goal `g` per DOF.
    pub goal: Vec<f64>,
    /// Amplitude `r` per DOF.
    pub amplitude: Vec<f64>,
    /// Weights per DOF: `weights[d][i]`.
    pub weights: Vec<Vec<f64>>,
    /// Phase to start from, rad.
    pub start_phase: f64,
    /// Position `y` to start from, per DOF.
    pub start_y: Vec<f64>,
    /// Scaled velocity `z` to start from, per DOF.
    pub start_z: Vec<f64>,
    /// Optional DOF names (empty, or one per DOF).
    #[serde(default)]
    pub labels: Vec<String>,
    /// What the skill was learned for, as the program that learned it
    /// recorded it (absent in files that do not say).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<Origin>,
}

/// What a skill was learned for: the arm, what its DOFs are, and whether
/// learning finished. A controller refuses a skill of another arm or space,
/// or one whose learning did not finish, unless told otherwise: replayed on
/// the wrong arm, its positions mean something else (an ARMAR-III skill on
/// the LWR-4 pressed with 33 N within 0.14 s).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Origin {
    /// The arm, by the name its program gives it (e.g. `kuka-lwr4`).
    pub robot: String,
    /// What the DOFs are, by name (e.g. `task`: the tool position x, y, z
    /// in the arm's base frame; `joint`: its joint angles).
    pub space: String,
    /// Whether learning finished (the demonstration converged). False for
    /// a skill saved because a run ended before that.
    pub learned: bool,
}

impl Skill {
    /// Assembles a skill; `weights` row-major (`dof × N`).
    #[allow(clippy::too_many_arguments)]
    #[must_use]
    pub fn from_parts(
        dmp: DmpConfig,
        frequency: f64,
        goal: Vec<f64>,
        amplitude: Vec<f64>,
        weights: Vec<f64>,
        start_phase: f64,
        start_y: Vec<f64>,
        start_z: Vec<f64>,
    ) -> Self {
        let n = dmp.n_kernels.max(1);
        Self {
            format: SKILL_FORMAT.into(),
            version: SKILL_VERSION,
            weights: weights.chunks(n).map(<[f64]>::to_vec).collect(),
            dmp,
            frequency,
            goal,
            amplitude,
            start_phase,
            start_y,
            start_z,
            labels: Vec::new(),
            origin: None,
        }
    }

    /// The skill of a running DMP (its current state becomes the start state).
    #[must_use]
    pub fn from_dmp(dmp: &PeriodicDmp) -> Self {
        Self::from_parts(
            dmp.config().clone(),
            dmp.frequency(),
            dmp.goal().to_vec(),
            dmp.amplitude().to_vec(),
            dmp.weights().to_vec(),
            dmp.phase(),
            dmp.y().to_vec(),
            dmp.z().to_vec(),
        )
    }

    /// Checks format, version, sizes and finiteness; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |reason: String| DmpError::SkillFile {
            path: PathBuf::from("<skill>"),
            reason,
        };
        if self.format != SKILL_FORMAT {
            return Err(bad(format!(
                "format is `{}`, expected `{SKILL_FORMAT}`",
                self.format
            )));
        }
        if self.version != SKILL_VERSION {
            return Err(bad(format!(
                "version {} is not supported (this build reads version {SKILL_VERSION})",
                self.version
            )));
        }
        self.dmp.validate().map_err(|e| bad(format!("dmp: {e}")))?;
        let (d, n) = (self.dmp.dof, self.dmp.n_kernels);
        let sizes: [(&str, usize); 5] = [
            ("goal", self.goal.len()),
            ("amplitude", self.amplitude.len()),
            ("weights", self.weights.len()),
            ("start_y", self.start_y.len()),
            ("start_z", self.start_z.len()),
        ];
        for (name, len) in sizes {
            if len != d {
                return Err(bad(format!("`{name}` has {len} entries, dof is {d}")));
            }
        }
        if !self.labels.is_empty() && self.labels.len() != d {
            return Err(bad(format!(
                "`labels` has {} entries, dof is {d}",
                self.labels.len()
            )));
        }
        for (k, row) in self.weights.iter().enumerate() {
            if row.len() != n {
                return Err(bad(format!(
                    "`weights[{k}]` has {} entries, n_kernels is {n}",
                    row.len()
                )));
            }
        }
        let finite = |name: &str, v: &[f64]| -> Result<()> {
            match v.iter().position(|x| !x.is_finite()) {
                Some(i) => Err(bad(format!("`{name}[{i}]` is not finite"))),
                None => Ok(()),
            }
        };
        finite("goal", &self.goal)?;
        finite("start_y", &self.start_y)?;
        finite("start_z", &self.start_z)?;
        for row in &self.weights {
            finite("weights", row)?;
        }
        if let Some(i) = self
            .amplitude
            .iter()
            .position(|r| !(r.is_finite() && *r > 0.0))
        {
            return Err(bad(format!("`amplitude[{i}]` must be finite and > 0")));
        }
        if !(self.frequency.is_finite() && self.frequency > 0.0) {
            return Err(bad(format!(
                "`frequency` must be finite and > 0, got {}",
                self.frequency
            )));
        }
        if !self.start_phase.is_finite() {
            return Err(bad("`start_phase` is not finite".into()));
        }
        Ok(())
    }

    /// A DMP that replays this skill from its start state.
    pub fn to_dmp(&self) -> Result<PeriodicDmp> {
        self.validate()?;
        let mut dmp = PeriodicDmp::new(self.dmp.clone(), self.frequency)?;
        for (d, row) in self.weights.iter().enumerate() {
            let n = row.len();
            dmp.weights_mut()[d * n..(d + 1) * n].copy_from_slice(row);
        }
        dmp.set_goal_immediate(&self.goal)?;
        dmp.set_amplitude_immediate(&self.amplitude)?;
        dmp.set_phase(self.start_phase)?;
        dmp.set_state(&self.start_y, &self.start_z)?;
        Ok(dmp)
    }

    /// The skill as pretty JSON.
    #[must_use]
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self)
            .expect("a skill of plain numbers and strings always serialises")
    }

    /// Parses and validates JSON text; `path` names it in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Self> {
        let bad = |reason: String| DmpError::SkillFile {
            path: path.to_path_buf(),
            reason,
        };
        // Check the version before the shape, so an old or new file gets a
        // version error rather than a field error.
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| bad(format!("not valid JSON: {e}")))?;
        match value.get("format").and_then(|v| v.as_str()) {
            Some(SKILL_FORMAT) => {}
            Some(other) => {
                return Err(bad(format!(
                    "format is `{other}`, expected `{SKILL_FORMAT}`"
                )));
            }
            None => return Err(bad("missing `format` field: not a perimo skill file".into())),
        }
        match value.get("version").and_then(serde_json::Value::as_u64) {
            Some(v) if v == u64::from(SKILL_VERSION) => {}
            Some(v) => {
                return Err(bad(format!(
                    "version {v} is not supported (this build reads version {SKILL_VERSION})"
                )));
            }
            None => return Err(bad("missing or non-integer `version` field".into())),
        }
        let skill: Skill = serde_json::from_value(value).map_err(|e| bad(e.to_string()))?;
        skill.validate().map_err(|e| match e {
            DmpError::SkillFile { reason, .. } => bad(reason),
            other => other,
        })?;
        Ok(skill)
    }

    /// Loads and validates a skill file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| DmpError::Io {
            action: "reading",
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json(&text, path)
    }

    /// Saves atomically: writes a temporary file beside `path`, syncs it, then
    /// renames it over `path`, so a crash leaves the old file or the new one,
    /// never half of one.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        self.validate()?;
        let path = path.as_ref();
        let io = |action: &'static str, p: &Path| {
            let p = p.to_path_buf();
            move |source| DmpError::Io {
                action,
                path: p,
                source,
            }
        };
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let name = path.file_name().ok_or_else(|| DmpError::SkillFile {
            path: path.to_path_buf(),
            reason: "the path has no file name".into(),
        })?;
        let tmp = dir.join(format!(
            ".{}.tmp-{}",
            name.to_string_lossy(),
            std::process::id()
        ));
        let result = (|| {
            let mut f = std::fs::File::create(&tmp).map_err(io("creating", &tmp))?;
            f.write_all(self.to_json().as_bytes())
                .map_err(io("writing", &tmp))?;
            f.write_all(b"\n").map_err(io("writing", &tmp))?;
            f.sync_all().map_err(io("syncing", &tmp))?;
            std::fs::rename(&tmp, path).map_err(io("renaming", path))?;
            if let Ok(d) = std::fs::File::open(dir) {
                // Make the rename itself durable; not every filesystem allows it.
                let _ = d.sync_all();
            }
            Ok(())
        })();
        if result.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        result
    }
}
