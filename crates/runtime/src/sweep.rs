//! Sweeps: a grid of `perimo wipe` scenarios (robots × surfaces × methods ×
//! forces × seeds) run on every core, and one table of their metrics.
//!
//! [`Grid`] is the one description `perimo sweep` and `perimo.sweep` share
//! (its keys are `run_wipe`'s arguments, each axis a list or one value; a
//! dict in Python, flags or a TOML grid file, [`Grid::load`], on the CLI);
//! [`Grid::points`] checks every value with the parsers `perimo wipe` uses
//! and expands the grid in one order, the robot outermost and the seed
//! innermost. A [`Point`] is one scenario as plain data (serde: a dict in
//! Python, so an executor on another machine can run it); [`run_point`]
//! runs it and gives its row: the point's coordinates, `status` (`ok` or
//! `error`), the `error`, the wall time and the metrics of [`COLUMNS`]. A
//! scenario that fails (an arm whose URDF cannot be loaded or whose
//! workspace misses the table, a safety hold, the time limit, a panic) is a
//! row with its error, never a lost sweep. [`run_points`] runs points on
//! worker threads and returns the rows in grid order, whatever order they
//! finished in; [`to_csv`] writes the table.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use perimo_adapt::Method;
use perimo_controller::ControllerConfig;
use serde::de::{DeserializeOwned, Error as _};
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::Value;

use crate::wipe::{Ending, PERIODS_RANGE, Scenario, run_scenario};
use crate::{CoachSpec, RobotArgs, SurfaceSpec, robot_of};

/// The table's file in a sweep's output directory.
pub const CSV_FILE: &str = "sweep.csv";
/// The Parquet copy of the table (`perimo.sweep` with pyarrow installed).
pub const PARQUET_FILE: &str = "sweep.parquet";

/// A grid of scenarios: every combination of `robot`, `surface`, `method`,
/// `force` and `seed` (each a list, or one value), with the same `periods`,
/// `coach`, `rate` and URDF options. The keys and their defaults are
/// `perimo wipe`'s, except `coach` (`none`: a sweep measures the adaptation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Grid {
    /// The arms: presets (`kuka-lwr4`, `armar3`, `cbi`) or URDF paths.
    #[serde(deserialize_with = "one_or_many")]
    pub robot: Vec<String>,
    /// The surfaces, as `perimo wipe --surface` names them.
    #[serde(deserialize_with = "one_or_many")]
    pub surface: Vec<String>,
    /// The adaptation laws: change-reference, direct, derived. None given
    /// (the default): the [`Grid::config`] file's, or change-reference.
    #[serde(deserialize_with = "one_or_many")]
    pub method: Vec<String>,
    /// Desired contact forces, N.
    #[serde(deserialize_with = "one_or_many")]
    pub force: Vec<f64>,
    /// Seeds of the simulated noise.
    #[serde(deserialize_with = "one_or_many")]
    pub seed: Vec<u64>,
    /// Periods of adaptation after contact.
    pub periods: usize,
    /// The coach: none, force, gesture, markers.
    pub coach: String,
    /// Control rate, Hz.
    pub rate: f64,
    /// URDF arms: the link the arm stands on.
    pub base_link: Option<String>,
    /// URDF arms: the link the sensor and the sponge are mounted on.
    pub flange_link: Option<String>,
    /// URDF arms: `"x y z roll pitch yaw"` of the sensor's face in the flange frame.
    pub tool_mount: Option<String>,
    /// URDF arms: where `package://` meshes are looked up.
    #[serde(deserialize_with = "one_or_many")]
    pub package_dirs: Vec<PathBuf>,
    /// URDF arms: how they are driven, `torque-impedance` or `joint-position`.
    pub control: Option<String>,
    /// Every scenario's controller settings from this file (`perimo wipe
    /// --config`), its method, force and rate overridden by the scenario's.
    pub config: Option<PathBuf>,
}

impl Default for Grid {
    fn default() -> Self {
        Self {
            robot: vec!["kuka-lwr4".into()],
            surface: vec!["tilted:10".into()],
            method: Vec::new(),
            force: vec![6.0],
            seed: vec![1],
            periods: 15,
            coach: CoachSpec::None.name().into(),
            rate: 500.0,
            base_link: None,
            flange_link: None,
            tool_mount: None,
            package_dirs: Vec::new(),
            control: None,
            config: None,
        }
    }
}

/// A list, or one value standing for a list of one.
fn one_or_many<'de, D: Deserializer<'de>, T: DeserializeOwned>(d: D) -> Result<Vec<T>, D::Error> {
    let items = match Value::deserialize(d)? {
        Value::Array(a) => a,
        one => vec![one],
    };
    items
        .into_iter()
        .map(|v| T::deserialize(v).map_err(D::Error::custom))
        .collect()
}

/// A value of a [`Grid`] refused before anything runs.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("`{key}` {reason}")]
pub struct GridError {
    /// The grid's key (`surface`, `force`, ...).
    pub key: &'static str,
    /// The value and what is wrong with it.
    pub reason: String,
}

/// One scenario of a grid, as plain data: its place in the grid and its
/// coordinates (canonical names), and the grid's common settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Point {
    /// Its row in the table (grid order, from 0).
    pub index: usize,
    /// The arm.
    pub robot: String,
    /// The surface.
    pub surface: String,
    /// The adaptation law.
    pub method: String,
    /// Desired force, N.
    pub force: f64,
    /// Seed.
    pub seed: u64,
    /// Periods of adaptation.
    pub periods: usize,
    /// The coach.
    pub coach: String,
    /// Control rate, Hz.
    pub rate: f64,
    /// The grid's URDF options (for a URDF arm only).
    pub urdf: UrdfOptions,
    /// The grid's controller file ([`Grid::config`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub config: Option<PathBuf>,
}

/// The options of an arm from its URDF file, as [`Grid`] names them.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UrdfOptions {
    /// The link the arm stands on.
    pub base_link: Option<String>,
    /// The link the sensor and the sponge are mounted on.
    pub flange_link: Option<String>,
    /// The sensor's mounting face in the flange frame.
    pub tool_mount: Option<String>,
    /// Mesh directories.
    pub package_dirs: Vec<PathBuf>,
    /// How the arm is driven.
    #[serde(default)]
    pub control: Option<String>,
}

impl UrdfOptions {
    /// `f` of the [`RobotArgs`] of `robot` with these options, which a
    /// preset does not take (a grid may mix presets and URDF arms).
    fn robot_args<T>(&self, robot: &str, f: impl FnOnce(&RobotArgs) -> T) -> T {
        let urdf = robot.parse::<perimo_sim::RobotModel>().is_err();
        f(&RobotArgs {
            robot,
            base_link: self.base_link.as_deref().filter(|_| urdf),
            flange_link: self.flange_link.as_deref().filter(|_| urdf),
            tool_mount: self.tool_mount.as_deref().filter(|_| urdf),
            package_dirs: if urdf { &self.package_dirs } else { &[] },
            control: self.control.as_deref().filter(|_| urdf),
        })
    }
}

impl Grid {
    /// A grid from the text of a grid file: TOML with [`Grid`]'s keys
    /// (`robot = ["kuka-lwr4", "armar3"]`, `seed = [1, 2]`, `periods = 5`,
    /// ...; each axis a list or one value).
    ///
    /// # Errors
    /// What is wrong: not TOML, an unknown key, a value of the wrong type.
    pub fn from_toml(text: &str) -> Result<Grid, String> {
        toml::from_str(text).map_err(|e| e.to_string())
    }

    /// The grid of the file `path` ([`Grid::from_toml`]).
    ///
    /// # Errors
    /// The path and what is wrong: unreadable, or refused by [`Grid::from_toml`].
    pub fn load(path: &std::path::Path) -> Result<Grid, String> {
        std::fs::read_to_string(path)
            .map_err(|e| e.to_string())
            .and_then(|t| Grid::from_toml(&t))
            .map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Every scenario of the grid, in grid order: the robot outermost, then
    /// the surface, the method, the force, and the seed innermost.
    ///
    /// # Errors
    /// The key and the value of anything `perimo wipe` would refuse before
    /// running: an empty axis, a name that is no surface, method, coach or
    /// arm (a URDF path is not opened here: a missing file is that
    /// scenario's error), a force, rate or `periods` out of range.
    pub fn points(&self) -> Result<Vec<Point>, GridError> {
        let err = |key: &'static str, reason: String| GridError { key, reason };
        for (key, empty) in [
            ("robot", self.robot.is_empty()),
            ("surface", self.surface.is_empty()),
            ("force", self.force.is_empty()),
            ("seed", self.seed.is_empty()),
        ] {
            if empty {
                return Err(err(key, "give at least one value".into()));
            }
        }
        if !PERIODS_RANGE.contains(&self.periods) {
            return Err(err(
                "periods",
                format!(
                    "{}: must be in {}..={}",
                    self.periods,
                    PERIODS_RANGE.start(),
                    PERIODS_RANGE.end()
                ),
            ));
        }
        let coach = self
            .coach
            .parse::<CoachSpec>()
            .map_err(|e| err("coach", format!("{}: {e}", self.coach)))?;
        let surfaces = self
            .surface
            .iter()
            .map(|s| {
                s.parse::<SurfaceSpec>()
                    .map(|s| s.to_string())
                    .map_err(|e| err("surface", format!("{s}: {e}")))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let file = controller_file(self.config.as_deref()).map_err(|e| err("config", e))?;
        // No method given: the file's, or change-reference.
        let methods = if self.method.is_empty() {
            vec![
                file.as_ref()
                    .map_or(Method::ChangeReference, |c| c.adaptation.method),
            ]
        } else {
            self.method
                .iter()
                .map(|m| parse_method(m).map_err(|e| err("method", format!("{m}: {e}"))))
                .collect::<Result<Vec<_>, _>>()?
        };
        let urdf = UrdfOptions {
            base_link: self.base_link.clone(),
            flange_link: self.flange_link.clone(),
            tool_mount: self.tool_mount.clone(),
            package_dirs: self.package_dirs.clone(),
            control: self.control.clone(),
        };
        for r in &self.robot {
            urdf.robot_args(r, |a| robot_of(a).map(drop))
                .map_err(|e| err("robot", format!("{r}: {e}")))?;
        }
        // The controller's ranges (force, rate), for each law's gains.
        for &m in &methods {
            for &force in &self.force {
                // As `Point::scenario` sets them (the arm and surface do not matter).
                let mut sc = Scenario::new(perimo_sim::RobotModel::KukaLwr4, SurfaceSpec::Flat, m);
                with_controller(&mut sc, file.as_ref(), m);
                sc.controller.force_target_n = force;
                sc.controller.rate_hz = self.rate;
                sc.effective_controller().validate().map_err(|e| {
                    let (key, value) = match e.key.as_str() {
                        "force_target_n" => ("force", force),
                        "rate_hz" => ("rate", self.rate),
                        other => return err("method", format!("{m}: {other} {}", e.reason)),
                    };
                    err(key, format!("{value}: {}", e.reason))
                })?;
            }
        }
        let mut points = Vec::new();
        for robot in &self.robot {
            for surface in &surfaces {
                for method in &methods {
                    for &force in &self.force {
                        for &seed in &self.seed {
                            points.push(Point {
                                index: points.len(),
                                robot: robot.clone(),
                                surface: surface.clone(),
                                method: method.name().into(),
                                force,
                                seed,
                                periods: self.periods,
                                coach: coach.name().into(),
                                rate: self.rate,
                                urdf: urdf.clone(),
                                config: self.config.clone(),
                            });
                        }
                    }
                }
            }
        }
        Ok(points)
    }
}

/// The controller settings of the grid's `config` file, if it names one.
fn controller_file(path: Option<&std::path::Path>) -> Result<Option<ControllerConfig>, String> {
    path.map(crate::config::wipe_controller).transpose()
}

/// The controller of `sc`: the file's, with `method`, when there is one
/// (as `perimo wipe --config --method` sets it), else the law's own gains.
fn with_controller(sc: &mut Scenario, file: Option<&ControllerConfig>, method: Method) {
    if let Some(c) = file {
        sc.controller = c.clone();
        sc.controller.adaptation.method = method;
    }
}

/// A law by its name (`_` for `-` too, as Python spells it).
fn parse_method(m: &str) -> Result<Method, String> {
    m.replace('_', "-")
        .parse::<Method>()
        .map_err(|e| e.to_string())
}

impl Point {
    /// The scenario: `perimo wipe`'s with these values, nothing written.
    ///
    /// # Errors
    /// What the parsers of [`Grid::points`] refuse (a point edited by hand).
    pub fn scenario(&self) -> Result<Scenario, String> {
        let robot = self.urdf.robot_args(&self.robot, robot_of)?;
        let surface = self.surface.parse::<SurfaceSpec>()?;
        let method = parse_method(&self.method)?;
        let mut sc = Scenario::new(robot, surface, method);
        let file = controller_file(self.config.as_deref())?;
        with_controller(&mut sc, file.as_ref(), method);
        sc.controller.force_target_n = self.force;
        sc.controller.rate_hz = self.rate;
        sc.periods = self.periods;
        sc.coach = self.coach.parse()?;
        sc.seed = self.seed;
        Ok(sc)
    }
}

/// What a column holds (every column may also be empty: `null`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// An integer.
    Int,
    /// A real number (`null` for NaN: never measured).
    Float,
    /// Text.
    Text,
}

/// A column of the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column {
    /// Its name: a grid key, `status`, `error`, `wall_s`, or the key of
    /// `metrics.json` (nested keys joined by dots, list items by index).
    pub name: &'static str,
    /// What it holds.
    pub kind: Kind,
    /// A measurement of the machine (wall or step time, deadline misses),
    /// not of the scenario: it differs between runs of the same grid.
    pub timing: bool,
}

const fn col(name: &'static str, kind: Kind) -> Column {
    Column {
        name,
        kind,
        timing: false,
    }
}

const fn timing(name: &'static str, kind: Kind) -> Column {
    Column {
        name,
        kind,
        timing: true,
    }
}

/// The point's coordinates and the grid's settings: [`Point`]'s keys but `urdf`.
const POINT_COLUMNS: usize = 9;
/// The columns that follow the point's: status, error, wall time.
const STATUS_COLUMNS: usize = 3;

/// The table's columns, in order: the point ([`Point`]'s keys but `urdf`), `status`, `error`, `wall_s` (the scenario's wall time,
/// s), then the scalars of `metrics.json` (README "metrics.json") that do
/// not repeat the point.
pub const COLUMNS: &[Column] = &[
    col("index", Kind::Int),
    col("robot", Kind::Text),
    col("surface", Kind::Text),
    col("method", Kind::Text),
    col("force", Kind::Float),
    col("seed", Kind::Int),
    col("periods", Kind::Int),
    col("coach", Kind::Text),
    col("rate", Kind::Float),
    col("status", Kind::Text),
    col("error", Kind::Text),
    timing("wall_s", Kind::Float),
    col("demo_frequency_hz", Kind::Float),
    col("learned_frequency_hz", Kind::Float),
    col("demo_converged_s", Kind::Float),
    col("demo_periods_to_lock", Kind::Float),
    col("periods_to_force_tolerance", Kind::Int),
    col("time_to_task_s", Kind::Float),
    col("recovery_periods_after_coaching", Kind::Int),
    col("first_contact_peak_n", Kind::Float),
    col("max_peak_after_period_3_n", Kind::Float),
    col("final.force_mean_error_n", Kind::Float),
    col("final.force_rms_error_n", Kind::Float),
    col("final.contact_fraction", Kind::Float),
    col("final.feedforward_only_force_rms_error_n", Kind::Float),
    col("final.first_contact_peak_force_n", Kind::Float),
    col("coaching.description", Kind::Text),
    col("coaching.change_inside_m", Kind::Float),
    col("coaching.change_outside_m", Kind::Float),
    col("coaching.coached_fraction", Kind::Float),
    col("coaching.goal_shift_m.0", Kind::Float),
    col("coaching.goal_shift_m.1", Kind::Float),
    col("coaching.goal_shift_m.2", Kind::Float),
    col("coaching.slow_down_ratio", Kind::Float),
    col("coaching.pull_shift_m", Kind::Float),
    col("simulated_s", Kind::Float),
    col("log_records_dropped", Kind::Int),
    col("aborted", Kind::Text),
    timing("deadline_misses", Kind::Int),
    timing("control_step_us.median", Kind::Float),
    timing("control_step_us.p99", Kind::Float),
    timing("control_step_us.max", Kind::Float),
];

/// The keys of `metrics.json` the table leaves out: the point's
/// coordinates again (`robot`, ...), the lists, and its own wall time
/// (`wall_s` is the scenario's, set-up included).
pub const LEFT_OUT: &[&str] = &[
    "robot",
    "surface",
    "method",
    "rate_hz",
    "force_target_n",
    "coaching.kind",
    "periods",
    "transitions",
    "wall_s",
];

/// A row: one value per column of [`COLUMNS`].
pub type Row = Vec<Value>;

/// The row of `point` with its status, error and wall time; no metrics.
fn row_start(point: &Point, error: Option<&str>, wall_s: f64) -> Row {
    let mut row = Vec::with_capacity(COLUMNS.len());
    row.extend([
        point.index.into(),
        point.robot.as_str().into(),
        point.surface.as_str().into(),
        point.method.as_str().into(),
        point.force.into(),
        point.seed.into(),
        point.periods.into(),
        point.coach.as_str().into(),
        point.rate.into(),
    ]);
    row.push(if error.is_some() { "error" } else { "ok" }.into());
    row.push(error.map_or(Value::Null, Into::into));
    row.push(wall_s.into());
    debug_assert_eq!(row.len(), POINT_COLUMNS + STATUS_COLUMNS);
    row
}

/// The row of a scenario that never ran or whose runner failed, `error` saying why.
#[must_use]
pub fn failed_row(point: &Point, error: &str) -> Row {
    let mut row = row_start(point, Some(error), f64::NAN);
    row.resize(COLUMNS.len(), Value::Null);
    row
}

/// The value at a dotted path of `metrics.json` (`final.force_rms_error_n`,
/// `coaching.goal_shift_m.0`).
fn at<'a>(v: &'a Value, path: &str) -> Option<&'a Value> {
    path.split('.').try_fold(v, |v, key| match v {
        Value::Array(a) => key.parse::<usize>().ok().and_then(|i| a.get(i)),
        _ => v.get(key),
    })
}

/// Runs `point` (`stop` stops it, as a signal stops `perimo wipe`) and
/// gives its row: `ok` when it did all it was asked, else `error` with
/// the reason (the metrics of a run that ended early, held or failed
/// while running are in the row all the same). Never panics: a panic in
/// the scenario is the row's error.
#[must_use]
pub fn run_point(point: &Point, stop: Option<Arc<AtomicBool>>) -> Row {
    let t0 = Instant::now();
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let sc = point.scenario()?;
        run_scenario(&sc, stop).map_err(|e| e.to_string())
    }));
    let wall_s = t0.elapsed().as_secs_f64();
    let (error, metrics) = match run {
        Ok(Ok(r)) => {
            let error = match &r.ending {
                Ending::Completed => None,
                other => other.aborted(),
            };
            (error, serde_json::to_value(&r.metrics).ok())
        }
        Ok(Err(e)) => (Some(e), None),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into());
            (Some(format!("internal error (a bug): {msg}")), None)
        }
    };
    let mut row = row_start(point, error.as_deref(), wall_s);
    for c in &COLUMNS[row.len()..] {
        let v = metrics.as_ref().and_then(|m| at(m, c.name));
        row.push(v.cloned().unwrap_or(Value::Null));
    }
    row
}

/// Whether a row's scenario did all it was asked.
#[must_use]
pub fn is_ok(row: &[Value]) -> bool {
    row.get(POINT_COLUMNS).and_then(Value::as_str) == Some("ok")
}

/// Runs `points` on `jobs` worker threads (each takes the next point not
/// yet started), calling `on_done(finished so far, row)` as each ends,
/// and returns the rows in the points' order. Once `stop` is set the
/// running scenarios stop and the rest do not start (their rows say so).
pub fn run_points(
    points: &[Point],
    jobs: usize,
    stop: Option<Arc<AtomicBool>>,
    on_done: &(dyn Fn(usize, &[Value]) + Sync),
) -> Vec<Row> {
    let next = AtomicUsize::new(0);
    let done = Mutex::new((0usize, vec![None::<Row>; points.len()]));
    let stopped = || stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed));
    let work = || {
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            let Some(p) = points.get(i) else { break };
            let row = if stopped() {
                failed_row(p, "not run: the sweep was stopped")
            } else {
                run_point(p, stop.clone())
            };
            let mut d = done
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            d.0 += 1;
            on_done(d.0, &row);
            d.1[i] = Some(row);
        }
    };
    std::thread::scope(|s| {
        for _ in 1..jobs.clamp(1, points.len().max(1)) {
            s.spawn(work);
        }
        work();
    });
    let rows = done
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .1;
    rows.into_iter()
        .zip(points)
        .map(|(r, p)| r.unwrap_or_else(|| failed_row(p, "not run")))
        .collect()
}

/// One line of progress for a finished row: `[ 3/36] #5 kuka-lwr4 flat
/// direct 6 N seed 1: ok in 4.2 s` (or `error in 1.0 s: ...`).
#[must_use]
pub fn progress_line(done: usize, total: usize, row: &[Value]) -> String {
    let text = |i: usize| match row.get(i) {
        Some(Value::String(s)) => s.clone(),
        Some(Value::Null) | None => String::new(),
        Some(v) => v.to_string(),
    };
    let width = total.to_string().len();
    let wall = row
        .get(POINT_COLUMNS + 2)
        .and_then(Value::as_f64)
        .map(|s| format!(" in {s:.1} s"))
        .unwrap_or_default();
    let outcome = if is_ok(row) {
        format!("ok{wall}")
    } else {
        format!("error{wall}: {}", text(POINT_COLUMNS + 1))
    };
    format!(
        "[{done:>width$}/{total}] #{} {} {} {} {} N seed {}: {outcome}",
        text(0),
        text(1),
        text(2),
        text(3),
        text(4),
        text(5)
    )
}

/// The table as CSV (RFC 4180): a header of [`COLUMNS`]' names, then one
/// line per row; `null` is an empty field, numbers are written as the
/// shortest text that reads back to the same value.
#[must_use]
pub fn to_csv(rows: &[Row]) -> String {
    let field = |v: &Value| -> String {
        let s = match v {
            Value::Null => return String::new(),
            Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        if s.contains([',', '"', '\n', '\r']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s
        }
    };
    let mut out = COLUMNS.iter().map(|c| c.name).collect::<Vec<_>>().join(",");
    out.push('\n');
    for row in rows {
        out.push_str(&row.iter().map(field).collect::<Vec<_>>().join(","));
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every scalar of `metrics.json` is a column or left out on purpose:
    /// a metric added to `Metrics` cannot be missing from the table.
    #[test]
    fn every_scalar_of_the_metrics_is_a_column_or_left_out() {
        fn leaves(prefix: &str, v: &Value, out: &mut Vec<String>) {
            match v {
                Value::Object(m) => {
                    for (k, v) in m {
                        let key = if prefix.is_empty() {
                            k.clone()
                        } else {
                            format!("{prefix}.{k}")
                        };
                        if !LEFT_OUT.contains(&key.as_str()) {
                            leaves(&key, v, out);
                        }
                    }
                }
                Value::Array(a) => {
                    for (i, v) in a.iter().enumerate() {
                        leaves(&format!("{prefix}.{i}"), v, out);
                    }
                }
                _ => out.push(prefix.to_owned()),
            }
        }
        // Read at run time: the sdist (which builds this crate) leaves tests/ out.
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/data/wipe_default.metrics.json"
        );
        let m: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let mut keys = Vec::new();
        leaves("", &m, &mut keys);
        let names: Vec<&str> = COLUMNS.iter().map(|c| c.name).collect();
        for k in &keys {
            assert!(
                names.contains(&k.as_str()),
                "{k} is neither a column nor left out"
            );
        }
        for c in &COLUMNS[POINT_COLUMNS + STATUS_COLUMNS..] {
            assert!(
                keys.iter().any(|k| k == c.name),
                "{} is not in metrics.json",
                c.name
            );
        }
    }

    #[test]
    fn a_grid_expands_with_the_robot_outermost_and_the_seed_innermost() {
        let g = Grid {
            robot: vec!["kuka-lwr4".into(), "armar3".into()],
            surface: vec!["flat".into(), "tilted:10.0".into()],
            method: vec!["direct".into(), "change_reference".into()],
            force: vec![5.0, 7.0],
            seed: vec![1, 2],
            ..Grid::default()
        };
        let p = g.points().unwrap();
        assert_eq!(p.len(), 32);
        assert!(p.iter().enumerate().all(|(i, p)| p.index == i));
        let key = |p: &Point| {
            (
                p.robot.clone(),
                p.surface.clone(),
                p.method.clone(),
                p.force,
                p.seed,
            )
        };
        assert_eq!(
            key(&p[0]),
            ("kuka-lwr4".into(), "flat".into(), "direct".into(), 5.0, 1)
        );
        assert_eq!(key(&p[1]).4, 2);
        assert_eq!(key(&p[2]).3, 7.0);
        // Canonical names: `tilted:10`, `change-reference`.
        assert_eq!(key(&p[4]).2, "change-reference");
        assert_eq!(key(&p[8]).1, "tilted:10");
        assert_eq!(key(&p[16]).0, "armar3");
        assert_eq!(p[0].coach, "none");
    }

    #[test]
    fn bad_values_are_refused_naming_the_key_and_the_value() {
        for (g, says) in [
            (
                Grid {
                    surface: vec!["flat".into(), "wavy".into()],
                    ..Grid::default()
                },
                "`surface` wavy",
            ),
            (
                Grid {
                    method: vec!["fast".into()],
                    ..Grid::default()
                },
                "`method` fast",
            ),
            (
                Grid {
                    robot: vec!["r2d2".into()],
                    ..Grid::default()
                },
                "`robot` r2d2",
            ),
            (
                Grid {
                    force: vec![6.0, 90.0],
                    ..Grid::default()
                },
                "`force` 90",
            ),
            (
                Grid {
                    rate: 5.0,
                    ..Grid::default()
                },
                "`rate` 5",
            ),
            (
                Grid {
                    periods: 0,
                    ..Grid::default()
                },
                "`periods`",
            ),
            (
                Grid {
                    coach: "dog".into(),
                    ..Grid::default()
                },
                "`coach`",
            ),
            (
                Grid {
                    seed: vec![],
                    ..Grid::default()
                },
                "`seed`",
            ),
        ] {
            let e = g.points().unwrap_err().to_string();
            assert!(e.starts_with(says), "{e}");
        }
    }

    #[test]
    fn one_value_stands_for_a_list_of_one_and_unknown_keys_are_refused() {
        let g: Grid =
            serde_json::from_str(r#"{"robot": "cbi", "seed": [3, 4], "force": 7}"#).unwrap();
        assert_eq!(g.robot, ["cbi"]);
        assert_eq!(g.seed, [3, 4]);
        assert_eq!(g.force, [7.0]);
        assert_eq!(g.surface, Grid::default().surface);
        let e = serde_json::from_str::<Grid>(r#"{"surfaces": ["flat"]}"#).unwrap_err();
        assert!(e.to_string().contains("surfaces"), "{e}");
    }

    #[test]
    fn a_grid_file_has_the_same_keys() {
        let g = Grid::from_toml("robot = [\"cbi\", \"armar3\"]\nseed = 2\nperiods = 5\n").unwrap();
        assert_eq!((g.robot.len(), g.seed.clone(), g.periods), (2, vec![2], 5));
        assert_eq!(g.points().unwrap().len(), 2);
        let e = Grid::from_toml("surfaces = [\"flat\"]\n").unwrap_err();
        assert!(e.contains("surfaces"), "{e}");
        let e = Grid::load(std::path::Path::new("/nonexistent/grid.toml")).unwrap_err();
        assert!(e.starts_with("/nonexistent/grid.toml: "), "{e}");
    }

    #[test]
    fn csv_quotes_what_needs_it_and_leaves_nulls_empty() {
        let p = Grid::default().points().unwrap().remove(0);
        let row = failed_row(&p, "it said \"no\", twice");
        let csv = to_csv(std::slice::from_ref(&row));
        let mut lines = csv.lines();
        assert!(
            lines
                .next()
                .unwrap()
                .starts_with("index,robot,surface,method,force,seed,")
        );
        let line = lines.next().unwrap();
        assert!(
            line.starts_with("0,kuka-lwr4,tilted:10,change-reference,6.0,1,15,none,500.0,error,\"it said \"\"no\"\", twice\",,"),
            "{line}"
        );
        assert!(!is_ok(&row));
        assert_eq!(row.len(), COLUMNS.len());
        assert!(progress_line(1, 12, &row).starts_with(
            "[ 1/12] #0 kuka-lwr4 tilted:10 change-reference 6.0 N seed 1: error: it said"
        ));
    }
}
