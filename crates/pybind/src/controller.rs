//! The controller's whole job on the built-in simulator (`run_wipe`, the
//! `perimo wipe` scenario of the root package), the paper's Fig. 2
//! experiment (`run_fig2`), and the reader of the MCAP logs a run writes
//! (`read_log`).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::Duration;

use mcap::read::Options as McapOptions;
use numpy::PyArray1;
use perimo::scenario::{
    CoachSpec, RunResult, Scenario, SurfaceSpec, parse_robot, robot_name, run_scenario,
};
use perimo_adapt::Method;
use perimo_adapt::fig2::{Fig2Config, run_fig2 as fig2_run};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;

use crate::convert::{count, f, from_value, out1, out2};
use crate::dmp::PySkill;
use crate::error::{Error, Result, detached, guard};

/// Names of the phase codes of `WipeResult.phase` (index = code; the
/// numbering of the shared-memory state message and the `/phase` log topic).
pub const PHASE_NAMES: [&str; 7] = [
    "idle",
    "demonstrate",
    "reproduce",
    "seek_contact",
    "adapt",
    "coach",
    "hold",
];

/// A run of the `perimo wipe` scenario: its metrics, the learned skill and
/// the per-control-step traces.
#[pyclass(module = "perimo._core", name = "WipeResult", frozen)]
pub struct PyWipeResult {
    run: RunResult,
    metrics: Value,
    out_dir: Option<PathBuf>,
    periods: u64,
    seed: u64,
}

#[pymethods]
impl PyWipeResult {
    /// The metrics: a dict equal to the run's `metrics.json`.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_value(py, &self.metrics)
    }
    /// The skill at the end of the run (a copy).
    #[getter]
    fn skill(&self) -> PySkill {
        PySkill {
            inner: self.run.skill.clone(),
        }
    }
    /// Time of each control step, s, shape (N,).
    #[getter]
    fn time<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.run.time)
    }
    /// Measured (true) contact force along z at each step, N, shape (N,).
    #[getter]
    fn force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.run.force)
    }
    /// Desired force at each step, N, shape (N,).
    #[getter]
    fn desired_force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.run.desired_force)
    }
    /// Tool position at each step, m, base frame, shape (N, 3).
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        let n = self.run.position.len();
        out2(py, self.run.position.concat(), n, 3)
    }
    /// Controller phase code at each step, uint8, shape (N,); the names are
    /// `PHASE_NAMES[code]`.
    #[getter]
    fn phase<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        let codes: Vec<u8> = self.run.phase.iter().map(|p| p.to_msg() as u8).collect();
        PyArray1::from_vec(py, codes)
    }
    /// Phase φ of the oscillator/DMP at each step, rad, shape (N,).
    #[getter]
    fn phi<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.run.phi)
    }
    /// DMP frequency at each step, Hz, shape (N,).
    #[getter]
    fn frequency_hz<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.run.frequency_hz)
    }
    /// The output directory (run.mcap, metrics.json, skill.json), or None.
    #[getter]
    fn out_dir(&self) -> Option<String> {
        self.out_dir.as_ref().map(|p| p.display().to_string())
    }

    fn __len__(&self) -> usize {
        self.run.time.len()
    }

    fn __repr__(&self) -> String {
        let m = &self.run.metrics;
        let out_dir = self.out_dir.as_ref().map_or_else(
            || "None".to_owned(),
            |p| format!("{:?}", p.display().to_string()),
        );
        format!(
            "WipeResult(robot={:?}, surface={:?}, method={:?}, force={}, periods={}, \
             coach={:?}, rate={}, seed={}, out_dir={out_dir}; steps={}, \
             learned_frequency_hz={:.4}, final_force_rms_error_n={:.4})",
            m.robot,
            m.surface,
            m.method,
            f(m.force_target_n),
            self.periods,
            m.coaching.kind,
            f(m.rate_hz),
            self.seed,
            self.run.time.len(),
            m.learned_frequency_hz,
            m.final_.force_rms_error_n,
        )
    }
}

fn parsed<T>(r: std::result::Result<T, String>, what: &str) -> Result<T> {
    r.map_err(|e| Error::Param(format!("invalid `{what}`: {e}")))
}

/// Runs the whole wiping scenario of `perimo wipe` on the built-in
/// simulator, GIL released: a simulated person demonstrates, the arm learns
/// the motion (§2), finds the surface, adapts to it with `method` (Table 1)
/// at the desired `force` for `periods` periods, is coached by `coach`
/// ("none", "force", "gesture", "markers"), and the run is measured.
/// The defaults are those of `perimo wipe`, except `out_dir`: None writes
/// nothing; a directory gets run.mcap, metrics.json and skill.json, as the
/// CLI's `--out`. `skill` (a Skill or a skill file) starts from a learned
/// skill instead of a demonstration, as `--skill`. Ctrl-C stops the run
/// (the log is finished) and raises KeyboardInterrupt.
#[pyfunction]
#[pyo3(signature = (
    robot="kuka-lwr4",
    surface="tilted:10",
    method="change-reference",
    force=6.0,
    periods=15,
    coach="force",
    rate=500.0,
    seed=1,
    out_dir=None,
    skill=None,
))]
#[allow(clippy::too_many_arguments)]
pub fn run_wipe(
    py: Python<'_>,
    robot: &str,
    surface: &str,
    method: &str,
    force: f64,
    periods: i128,
    coach: &str,
    rate: f64,
    seed: i128,
    out_dir: Option<PathBuf>,
    skill: Option<&Bound<'_, PyAny>>,
) -> Result<PyWipeResult> {
    let robot = parsed(parse_robot(robot), "robot")?;
    let surface = parsed(surface.parse::<SurfaceSpec>(), "surface")?;
    let method = method
        .replace('_', "-")
        .parse::<Method>()
        .map_err(|e| Error::Param(format!("invalid `method`: {e}")))?;
    let coach = parsed(coach.parse::<CoachSpec>(), "coach")?;
    // The checks of `perimo wipe` (src/main.rs), with the same ranges.
    if !(force.is_finite() && force > 0.0 && force <= 50.0) {
        return Err(Error::Param(format!(
            "`force` must be in (0, 50] N, got {force}"
        )));
    }
    if !(rate.is_finite() && (100.0..=2000.0).contains(&rate)) {
        return Err(Error::Param(format!(
            "`rate` must be in [100, 2000] Hz, got {rate}"
        )));
    }
    let periods = count::<u64>(periods, "periods")?;
    if periods == 0 || periods > 1000 {
        return Err(Error::Param(format!(
            "`periods` must be in 1..=1000, got {periods}"
        )));
    }
    let seed = count::<u64>(seed, "seed")?;
    let start_skill = match skill {
        None => None,
        Some(s) => match s.cast::<PySkill>() {
            Ok(s) => Some(s.borrow().inner.clone()),
            Err(_) => {
                let path: PathBuf = s.extract().map_err(|_| {
                    Error::Param("`skill` must be a Skill or the path of a skill file".into())
                })?;
                Some(detached(py, move || Ok(perimo_dmp::Skill::load(&path)?))?)
            }
        },
    };
    let mut sc = Scenario::new(robot, surface, method);
    // The URDF of the source tree perimo-sim was compiled in, or (a wheel
    // built from an sdist, or copied) the copy compiled into the extension.
    if !robot.urdf_path().is_file() {
        sc.urdf_path = Some(crate::sim::robot_urdf(robot)?);
    }
    sc.force_n = force;
    sc.periods = periods as usize;
    sc.coach = coach;
    sc.rate_hz = rate;
    sc.seed = seed;
    sc.out_dir = out_dir.clone();
    sc.skill = start_skill;
    let run = run_interruptible(py, sc)?;
    let metrics = serde_json::to_value(&run.metrics)
        .map_err(|e| Error::Param(format!("cannot convert the metrics: {e}")))?;
    Ok(PyWipeResult {
        run,
        metrics,
        out_dir,
        periods,
        seed,
    })
}

/// Runs `sc` on a worker thread with the GIL released, waking every 50 ms
/// to let Python handle signals: Ctrl-C (`KeyboardInterrupt`) stops the
/// scenario (through its stop flag, which finishes the log) and is raised.
fn run_interruptible(py: Python<'_>, sc: Scenario) -> Result<RunResult> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let (done_tx, done_rx) = mpsc::channel::<()>();
    // In a Mutex only to be Sync (py.detach's closure must be Send).
    let done_rx = Mutex::new(done_rx);
    let worker = std::thread::Builder::new()
        .name("perimo-run-wipe".into())
        .spawn(move || {
            let r = guard(|| Ok(run_scenario(&sc, Some(flag))?));
            let _ = done_tx.send(());
            r
        })
        .map_err(|e| Error::Param(format!("cannot start the scenario thread: {e}")))?;
    let join = |py: Python<'_>, worker: std::thread::JoinHandle<Result<RunResult>>| {
        py.detach(|| worker.join())
            .unwrap_or_else(|_| Err(Error::Panic("the scenario thread panicked".into())))
    };
    loop {
        let finished = py.detach(|| {
            let rx = done_rx
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            !matches!(
                rx.recv_timeout(Duration::from_millis(50)),
                Err(mpsc::RecvTimeoutError::Timeout)
            )
        });
        if finished {
            return join(py, worker);
        }
        if let Err(interrupt) = py.check_signals() {
            stop.store(true, Ordering::Relaxed);
            let _ = join(py, worker);
            return Err(interrupt.into());
        }
    }
}

/// The robot names `run_wipe` accepts (canonical spelling).
#[pyfunction]
pub fn robot_names() -> Vec<&'static str> {
    [
        perimo_sim::RobotModel::KukaLwr4,
        perimo_sim::RobotModel::Armar3,
        perimo_sim::RobotModel::Cbi,
    ]
    .into_iter()
    .map(robot_name)
    .collect()
}

/// The paper's §5.1 experiment (Fig. 2), GIL released: a 1-DOF robot on an
/// elastic, tilted surface adapts with `method` ("change-reference",
/// "direct", "derived", or None for no adaptation) for `periods` periods.
/// Returns a dict: `method`, `position_rms` (periods,) m, `force_rms`
/// (periods,) N, and `last_period` (S, 3): phase, ideal position y*, y.
#[pyfunction]
#[pyo3(signature = (
    method=None,
    periods=30,
    frequency_hz=0.5,
    rate_hz=500.0,
    saw_amplitude=0.02,
    k_env=2000.0,
    force=6.0,
    n_kernels=50,
    force_noise_std=0.0,
    seed=1,
))]
#[allow(clippy::too_many_arguments)]
pub fn run_fig2<'py>(
    py: Python<'py>,
    method: Option<&str>,
    periods: i128,
    frequency_hz: f64,
    rate_hz: f64,
    saw_amplitude: f64,
    k_env: f64,
    force: f64,
    n_kernels: i128,
    force_noise_std: f64,
    seed: i128,
) -> Result<Bound<'py, PyDict>> {
    let method = match method {
        None | Some("none") => None,
        Some(m) => Some(
            m.replace('_', "-")
                .parse::<Method>()
                .map_err(|e| Error::Param(format!("invalid `method`: {e}")))?,
        ),
    };
    let cfg = Fig2Config {
        frequency_hz,
        rate_hz,
        periods: count::<u64>(periods, "periods")? as usize,
        saw_amplitude,
        k_env,
        force,
        n_kernels: count::<u64>(n_kernels, "n_kernels")? as usize,
        force_noise_std,
        seed: count::<u64>(seed, "seed")?,
    };
    let positive = |v: f64, what: &str| -> Result<()> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(Error::Param(format!("`{what}` must be positive, got {v}")))
        }
    };
    positive(cfg.frequency_hz, "frequency_hz")?;
    positive(cfg.rate_hz, "rate_hz")?;
    positive(cfg.k_env, "k_env")?;
    positive(cfg.force, "force")?;
    for (v, what) in [
        (cfg.saw_amplitude, "saw_amplitude"),
        (cfg.force_noise_std, "force_noise_std"),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::Param(format!(
                "`{what}` must be finite and >= 0, got {v}"
            )));
        }
    }
    if cfg.periods == 0 || cfg.periods > 10_000 {
        return Err(Error::Param(format!(
            "`periods` must be in 1..=10000, got {}",
            cfg.periods
        )));
    }
    if cfg.n_kernels == 0 || cfg.n_kernels > 10_000 {
        return Err(Error::Param(format!(
            "`n_kernels` must be in 1..=10000, got {}",
            cfg.n_kernels
        )));
    }
    let steps = cfg.rate_hz / cfg.frequency_hz;
    if !(2.0..=1e6).contains(&steps) {
        return Err(Error::Param(format!(
            "`rate_hz / frequency_hz` (steps per period) must be in [2, 1e6], got {steps}"
        )));
    }
    let run = detached(py, move || Ok(fig2_run(method, &cfg)?))?;
    let out = PyDict::new(py);
    out.set_item("method", run.method.map(Method::name))?;
    out.set_item("position_rms", out1(py, &run.position_rms))?;
    out.set_item("force_rms", out1(py, &run.force_rms))?;
    let s = run.last_period.len();
    let lp: Vec<f64> = run
        .last_period
        .iter()
        .flat_map(|&(a, b, c)| [a, b, c])
        .collect();
    out.set_item("last_period", out2(py, lp, s, 3))?;
    Ok(out)
}

// ---------------------------------------------------------------------------
// MCAP logs
// ---------------------------------------------------------------------------

/// One field of one message, flattened.
#[derive(Debug, Clone)]
enum Leaf {
    Scalar(f64),
    Vector(Vec<f64>),
    Text(String),
    Other(Value),
}

/// `{"sec", "nsec"}` (a Foxglove time) as seconds.
fn as_time(m: &serde_json::Map<String, Value>) -> Option<f64> {
    if m.len() != 2 {
        return None;
    }
    let sec = m.get("sec")?.as_f64()?;
    let nsec = m.get("nsec")?.as_f64()?;
    Some(sec + 1e-9 * nsec)
}

/// `{"x", "y", "z"}` or `{"x", "y", "z", "w"}` (a Foxglove vector or
/// quaternion) as `[x, y, z(, w)]`.
fn as_xyzw(m: &serde_json::Map<String, Value>) -> Option<Vec<f64>> {
    let keys: &[&str] = match m.len() {
        3 => &["x", "y", "z"],
        4 => &["x", "y", "z", "w"],
        _ => return None,
    };
    keys.iter().map(|k| m.get(*k)?.as_f64()).collect()
}

fn flatten(prefix: &str, v: &Value, out: &mut Fields) {
    let leaf = match v {
        Value::Number(n) => Leaf::Scalar(n.as_f64().unwrap_or(f64::NAN)),
        Value::Bool(b) => Leaf::Scalar(f64::from(u8::from(*b))),
        Value::String(s) => Leaf::Text(s.clone()),
        Value::Array(items) if items.iter().all(Value::is_number) => Leaf::Vector(
            items
                .iter()
                .map(|x| x.as_f64().unwrap_or(f64::NAN))
                .collect(),
        ),
        Value::Object(m) => {
            if let Some(t) = as_time(m) {
                Leaf::Scalar(t)
            } else if let Some(v) = as_xyzw(m) {
                Leaf::Vector(v)
            } else {
                for (k, item) in m {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    flatten(&key, item, out);
                }
                return;
            }
        }
        other => Leaf::Other(other.clone()),
    };
    out.push((prefix.to_owned(), leaf));
}

/// One message, flattened: `(key, value)` in the message's order.
type Fields = Vec<(String, Leaf)>;

/// A column of one topic: every message's value of one key.
enum Column {
    Scalars(Vec<f64>),
    Vectors(Vec<f64>, usize),
    Texts(Vec<String>),
    Objects(Vec<Value>),
}

fn leaf_value(l: Option<&Leaf>) -> Value {
    match l {
        None => Value::Null,
        Some(Leaf::Scalar(x)) => {
            serde_json::Number::from_f64(*x).map_or(Value::Null, Value::Number)
        }
        Some(Leaf::Vector(v)) => Value::Array(
            v.iter()
                .map(|x| serde_json::Number::from_f64(*x).map_or(Value::Null, Value::Number))
                .collect(),
        ),
        Some(Leaf::Text(s)) => Value::String(s.clone()),
        Some(Leaf::Other(v)) => v.clone(),
    }
}

fn column(cells: &[Option<Leaf>]) -> Column {
    if cells.iter().all(|c| matches!(c, Some(Leaf::Scalar(_)))) {
        return Column::Scalars(
            cells
                .iter()
                .map(|c| match c {
                    Some(Leaf::Scalar(x)) => *x,
                    _ => unreachable!("checked above"),
                })
                .collect(),
        );
    }
    if let Some(Some(Leaf::Vector(first))) = cells.first() {
        let w = first.len();
        if w > 0
            && cells
                .iter()
                .all(|c| matches!(c, Some(Leaf::Vector(v)) if v.len() == w))
        {
            let mut data = Vec::with_capacity(cells.len() * w);
            for c in cells {
                if let Some(Leaf::Vector(v)) = c {
                    data.extend_from_slice(v);
                }
            }
            return Column::Vectors(data, w);
        }
    }
    if cells.iter().all(|c| matches!(c, Some(Leaf::Text(_)))) {
        return Column::Texts(
            cells
                .iter()
                .map(|c| match c {
                    Some(Leaf::Text(s)) => s.clone(),
                    _ => unreachable!("checked above"),
                })
                .collect(),
        );
    }
    Column::Objects(cells.iter().map(|c| leaf_value(c.as_ref())).collect())
}

/// Every topic of an MCAP log as columns.
fn read_columns(path: &std::path::Path) -> Result<BTreeMap<String, Vec<(String, Column)>>> {
    let file_err = |reason: String| Error::File {
        path: path.to_owned(),
        reason,
    };
    let buf = std::fs::read(path).map_err(|e| file_err(e.to_string()))?;
    // IgnoreEndMagic: a log whose writer was killed is readable up to its
    // last closed chunk (see src/mcaplog.rs).
    let stream = mcap::MessageStream::new_with_options(&buf, McapOptions::IgnoreEndMagic.into())
        .map_err(|e| file_err(format!("not an MCAP file: {e}")))?;
    // Per topic: the message log times and the flattened messages.
    let mut topics: BTreeMap<String, (Vec<f64>, Vec<Fields>)> = BTreeMap::new();
    for msg in stream {
        let msg = match msg {
            Ok(m) => m,
            // A truncated tail (a killed writer): keep what was read.
            Err(mcap::McapError::UnexpectedEof | mcap::McapError::UnexpectedEoc) => break,
            Err(e) => return Err(file_err(format!("malformed MCAP: {e}"))),
        };
        if msg.channel.message_encoding != "json" {
            continue;
        }
        let v: Value = serde_json::from_slice(&msg.data).map_err(|e| {
            file_err(format!(
                "a message on {} is not JSON: {e}",
                msg.channel.topic
            ))
        })?;
        let mut fields = Vec::new();
        flatten("", &v, &mut fields);
        let entry = topics.entry(msg.channel.topic.clone()).or_default();
        entry.0.push(msg.log_time as f64 * 1e-9);
        entry.1.push(fields);
    }
    let mut out = BTreeMap::new();
    for (topic, (times, messages)) in topics {
        let mut keys: Vec<String> = Vec::new();
        for m in &messages {
            for (k, _) in m {
                if !keys.contains(k) {
                    keys.push(k.clone());
                }
            }
        }
        let mut cols = vec![("log_time".to_owned(), Column::Scalars(times))];
        for k in keys {
            let cells: Vec<Option<Leaf>> = messages
                .iter()
                .map(|m| m.iter().find(|(key, _)| *key == k).map(|(_, l)| l.clone()))
                .collect();
            let name = if k.is_empty() { "value".to_owned() } else { k };
            cols.push((name, column(&cells)));
        }
        out.insert(topic, cols);
    }
    Ok(out)
}

/// Reads a run's MCAP log (`run.mcap`, or the directory holding it), GIL
/// released while reading. Returns `{topic: {field: array}}`: `log_time`
/// (s) and every JSON field of the messages, nested names joined with
/// dots (`pose.position`). Numbers become float64 arrays (N,); number
/// lists, Foxglove vectors `{x, y, z}` and quaternions `{x, y, z, w}`
/// (N, k); `{sec, nsec}` times seconds; strings str arrays; anything else
/// (lists of entities, ragged lists) object arrays of Python values.
#[pyfunction]
pub fn read_log<'py>(py: Python<'py>, path: PathBuf) -> Result<Bound<'py, PyDict>> {
    let path = if path.is_dir() {
        path.join("run.mcap")
    } else {
        path
    };
    let topics = detached(py, move || read_columns(&path))?;
    let np = py.import("numpy")?;
    let out = PyDict::new(py);
    for (topic, cols) in topics {
        let d = PyDict::new(py);
        for (name, col) in cols {
            let arr: Bound<'py, PyAny> = match col {
                Column::Scalars(v) => PyArray1::from_vec(py, v).into_any(),
                Column::Vectors(v, w) => {
                    let n = v.len() / w;
                    out2(py, v, n, w).into_any()
                }
                Column::Texts(v) => np.getattr("array")?.call1((PyList::new(py, v)?,))?,
                Column::Objects(v) => {
                    let a = np
                        .getattr("empty")?
                        .call1((v.len(), np.getattr("object_")?))?;
                    for (i, item) in v.iter().enumerate() {
                        a.set_item(i, from_value(py, item)?)?;
                    }
                    a
                }
            };
            d.set_item(name, arr)?;
        }
        out.set_item(topic, d)?;
    }
    Ok(out)
}
