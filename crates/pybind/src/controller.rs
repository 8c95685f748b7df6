//! The controller's whole job on the built-in simulator (`run_wipe`, the
//! `perimo wipe` scenario of the root package), the paper's Fig. 2
//! experiment (`run_fig2`), and the reader of the MCAP logs a run writes
//! (`read_log`).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::Duration;

use numpy::PyArray1;
use perimo_adapt::Method;
use perimo_adapt::fig2::{Fig2Config, run_fig2 as fig2_run};
use perimo_controller::Phase;
use perimo_ipc::msg::codes;
use perimo_log::reader::{Column, read_columns};
use perimo_runtime::wipe::{RunResult, Scenario, run_scenario};
use perimo_runtime::{CoachSpec, SurfaceSpec};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;

use crate::convert::{count, f, from_value, out1, out2};
use crate::dmp::PySkill;
use crate::error::{Error, Result, detached, guard};

/// Names of the phase codes of `WipeResult.phase` (index = code; the
/// numbering of the shared-memory state message): `idle`, then each
/// [`Phase`]'s name.
pub fn phase_names() -> Vec<&'static str> {
    let mut names = vec!["idle"; codes::PHASE_MAX as usize + 1];
    for p in Phase::ALL {
        names[codes::phase(p) as usize] = p.name();
    }
    names
}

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
        let codes: Vec<u8> = self
            .run
            .phase
            .iter()
            .map(|p| codes::phase(*p) as u8)
            .collect();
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
/// ("none", "force", "position-error", "gesture", "markers"), and the run is measured.
/// The defaults are those of `perimo wipe`, except `out_dir`: None writes
/// nothing; a directory gets run.mcap, metrics.json and skill.json, as the
/// CLI's `--out`. `skill` (a Skill or a skill file) starts from a learned
/// skill instead of a demonstration, as `--skill`; it must have been
/// learned on this arm to the end, unless `allow_foreign_skill` (as
/// `--allow-foreign-skill`). An `out_dir` that holds an earlier run is
/// refused unless `overwrite` (as `--overwrite`). `force_modulation` M makes
/// the reference force `force (1 + M sin φ)` (Fig. 7, as
/// `--force-modulation`). `wall_clock` stamps run.mcap with UNIX time
/// instead of the simulated time (as `--wall-clock`). `restore_after_coaching`
/// switches the motion back to the original pattern after the coaching
/// (Fig. 10, as `--restore-after-coaching`): `metrics["coaching"]` then has
/// `coached_distance_m`, `restored_at_s` and `restored_distance_m`. A file that cannot be written gives a
/// RuntimeWarning naming where its content went instead. Ctrl-C stops the run
/// (the log is finished) and raises KeyboardInterrupt.
#[pyfunction]
#[pyo3(
    signature = (
        robot=String::from("kuka-lwr4"),
        surface=String::from("tilted:10"),
        method=String::from("change-reference"),
        force=6.0,
        periods=15,
        coach=String::from("force"),
        rate=500.0,
        seed=1,
        out_dir=None,
        skill=None,
        allow_foreign_skill=false,
        overwrite=false,
        force_modulation=0.0,
        wall_clock=false,
        restore_after_coaching=false,
        base_link=None,
        flange_link=None,
        tool_mount=None,
        package_dirs=Vec::new(),
        control=None,
    ),
    text_signature = "(robot='kuka-lwr4', surface='tilted:10', method='change-reference', \
        force=6.0, periods=15, coach='force', rate=500.0, seed=1, out_dir=None, skill=None, \
        allow_foreign_skill=False, overwrite=False, force_modulation=0.0, wall_clock=False, \
        restore_after_coaching=False, base_link=None, flange_link=None, tool_mount=None, \
        package_dirs=[], control=None)"
)]
#[allow(clippy::too_many_arguments)]
pub fn run_wipe(
    py: Python<'_>,
    #[pyo3(from_py_with = crate::convert::arg::text::robot)] robot: String,
    #[pyo3(from_py_with = crate::convert::arg::text::surface)] surface: String,
    #[pyo3(from_py_with = crate::convert::arg::text::method)] method: String,
    #[pyo3(from_py_with = crate::convert::arg::float::force)] force: f64,
    #[pyo3(from_py_with = crate::convert::arg::int::periods)] periods: i128,
    #[pyo3(from_py_with = crate::convert::arg::text::coach)] coach: String,
    #[pyo3(from_py_with = crate::convert::arg::float::rate)] rate: f64,
    #[pyo3(from_py_with = crate::convert::arg::int::seed)] seed: i128,
    #[pyo3(from_py_with = crate::convert::arg::opt_path::out_dir)] out_dir: Option<PathBuf>,
    skill: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = crate::convert::arg::flag::allow_foreign_skill)]
    allow_foreign_skill: bool,
    #[pyo3(from_py_with = crate::convert::arg::flag::overwrite)] overwrite: bool,
    #[pyo3(from_py_with = crate::convert::arg::float::force_modulation)] force_modulation: f64,
    #[pyo3(from_py_with = crate::convert::arg::flag::wall_clock)] wall_clock: bool,
    #[pyo3(from_py_with = crate::convert::arg::flag::restore_after_coaching)]
    restore_after_coaching: bool,
    base_link: Option<String>,
    flange_link: Option<String>,
    tool_mount: Option<[f64; 6]>,
    package_dirs: Vec<PathBuf>,
    control: Option<String>,
) -> Result<PyWipeResult> {
    let mount = tool_mount.map(|m| m.map(|v| v.to_string()).join(" "));
    let robot = perimo_runtime::robot_of(&perimo_runtime::RobotArgs {
        robot: &robot,
        base_link: base_link.as_deref(),
        flange_link: flange_link.as_deref(),
        tool_mount: mount.as_deref(),
        package_dirs: &package_dirs,
        control: control.as_deref(),
    })
    .map_err(|e| Error::Param(format!("invalid `robot`: {}", e.replace('-', "_"))))?;
    let surface = parsed(surface.parse::<SurfaceSpec>(), "surface")?;
    let method = method
        .replace('_', "-")
        .parse::<Method>()
        .map_err(|e| Error::Param(format!("invalid `method`: {e}")))?;
    let coach = parsed(coach.parse::<CoachSpec>(), "coach")?;
    let periods = count::<u64>(periods, "periods")?;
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
    sc.controller.force_target_n = force;
    sc.controller.force_modulation = force_modulation;
    sc.controller.rate_hz = rate;
    sc.periods = periods as usize;
    sc.coach = coach;
    sc.seed = seed;
    sc.out_dir = out_dir.clone();
    sc.skill = start_skill;
    sc.allow_foreign_skill = allow_foreign_skill;
    sc.overwrite = overwrite;
    sc.log_wall_clock = wall_clock;
    sc.restore_after_coaching = restore_after_coaching;
    // The checks of `perimo wipe`: the scenario's own, with the argument's name.
    sc.validate().map_err(|e| {
        let arg = match e.key.as_str() {
            "force_target_n" => "force",
            "rate_hz" => "rate",
            other => other,
        };
        Error::Param(format!("`{arg}` {}", e.reason))
    })?;
    let run = run_interruptible(py, sc)?;
    // A file that could not be written is not worth the result: warn, and
    // say where its content went.
    for (e, saved) in &run.write_failures {
        let msg = match saved {
            Some(p) => format!("{e} (written to {} instead)", p.display()),
            None => format!("{e} (it could not be written anywhere)"),
        };
        let cat = py.get_type::<pyo3::exceptions::PyRuntimeWarning>();
        let msg = std::ffi::CString::new(msg).unwrap_or_default();
        PyErr::warn(py, &cat, &msg, 1)?;
    }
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
    perimo_sim::RobotModel::ALL
        .into_iter()
        .map(perimo_sim::RobotModel::name)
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
    #[pyo3(from_py_with = crate::convert::arg::opt_text::method)] method: Option<String>,
    #[pyo3(from_py_with = crate::convert::arg::int::periods)] periods: i128,
    #[pyo3(from_py_with = crate::convert::arg::float::frequency_hz)] frequency_hz: f64,
    #[pyo3(from_py_with = crate::convert::arg::float::rate_hz)] rate_hz: f64,
    #[pyo3(from_py_with = crate::convert::arg::float::saw_amplitude)] saw_amplitude: f64,
    #[pyo3(from_py_with = crate::convert::arg::float::k_env)] k_env: f64,
    #[pyo3(from_py_with = crate::convert::arg::float::force)] force: f64,
    #[pyo3(from_py_with = crate::convert::arg::int::n_kernels)] n_kernels: i128,
    #[pyo3(from_py_with = crate::convert::arg::float::force_noise_std)] force_noise_std: f64,
    #[pyo3(from_py_with = crate::convert::arg::int::seed)] seed: i128,
) -> Result<Bound<'py, PyDict>> {
    let method = match method.as_deref() {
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

/// Reads a run's MCAP log (`run.mcap`, or the directory holding it), GIL
/// released while reading. Returns `{topic: {field: array}}`: `log_time`
/// (s) and every JSON field of the messages, nested names joined with
/// dots (`pose.position`). Integers (counts, indices) become int64 arrays
/// (N,), other numbers float64 arrays (N,); number
/// lists, Foxglove vectors `{x, y, z}` and quaternions `{x, y, z, w}`
/// (N, k); `{sec, nsec}` times seconds; strings str arrays; a list of flat
/// records (`/joint_states`' `joints`) one column per key
/// (`joints.position`, (N, joints)); anything else (lists of entities,
/// ragged lists) object arrays of Python values.
#[pyfunction]
pub fn read_log<'py>(py: Python<'py>, path: PathBuf) -> Result<Bound<'py, PyDict>> {
    let path = if path.is_dir() {
        path.join("run.mcap")
    } else {
        path
    };
    let topics = detached(py, move || {
        Ok(read_columns(&path).map_err(perimo_runtime::Error::Log)?)
    })?;
    let np = py.import("numpy")?;
    let out = PyDict::new(py);
    for (topic, cols) in topics {
        let d = PyDict::new(py);
        for (name, col) in cols {
            let arr: Bound<'py, PyAny> = match col {
                Column::Scalars(v) => PyArray1::from_vec(py, v).into_any(),
                Column::Ints(v) => PyArray1::from_vec(py, v).into_any(),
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
