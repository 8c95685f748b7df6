//! `AdaptiveOscillator`, `PeriodicDmp`, `Ilwr`, `Learner`, `learn_offline`,
//! `Skill`, `LearnReport` (perimo-dmp).

use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

use numpy::{PyArray1, PyArray2};
use perimo_dmp::{
    AdaptiveOscillator, Demonstration, DmpConfig, Ilwr, IlwrConfig, LearnReport, Learner,
    LearnerConfig, OscillatorConfig, PeriodicDmp, Skill, learn_offline,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{
    all_finite, any_vector, config_from_kwargs, from_json_value, matrix, out1, out2, to_py,
    to_value, vector,
};
use crate::error::{Error, Result, detached, guard};

/// Most steps one batch call runs (a guard against a typo such as `1e12`).
const MAX_BATCH_STEPS: usize = 100_000_000;

fn check_steps(steps: usize) -> Result<()> {
    if steps > MAX_BATCH_STEPS {
        return Err(Error::Param(format!(
            "at most {MAX_BATCH_STEPS} steps per call, got {steps}"
        )));
    }
    Ok(())
}

use crate::convert::{f as fmt_f, fl};

/// A frequency argument, rad/s: finite and > 0 (named as in Python).
fn check_frequency(frequency_rad_s: f64) -> Result<()> {
    if frequency_rad_s.is_finite() && frequency_rad_s > 0.0 {
        Ok(())
    } else {
        Err(Error::Param(format!(
            "`frequency_rad_s` must be finite and > 0, got {frequency_rad_s}"
        )))
    }
}

// ---------------------------------------------------------------------------
// AdaptiveOscillator
// ---------------------------------------------------------------------------

/// Adaptive frequency oscillator with an adaptive Fourier series, eqs. (6)-(11).
#[pyclass(module = "perimo._core", name = "AdaptiveOscillator")]
pub struct PyOscillator {
    inner: AdaptiveOscillator,
}

#[pymethods]
impl PyOscillator {
    /// Keyword arguments are the fields of `OscillatorConfig` (see `config`).
    #[new]
    #[pyo3(signature = (**config))]
    fn new(config: Option<&Bound<'_, PyDict>>) -> Result<Self> {
        let cfg: OscillatorConfig = oscillator_config(config)?;
        let inner = guard(|| Ok(AdaptiveOscillator::new(cfg)?))?;
        Ok(Self { inner })
    }

    /// Advances by `dt` seconds with input `y_demo`.
    fn step(
        &mut self,
        #[pyo3(from_py_with = crate::convert::arg::float::y_demo)] y_demo: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::dt)] dt: f64,
    ) -> Result<()> {
        guard(|| Ok(self.inner.step(y_demo, dt)?))
    }

    /// Runs over a whole signal sampled every `dt` s, GIL released. Returns
    /// `(phase, frequency, estimate)`, each of shape `(N,)`, after each sample.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        signal: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::convert::arg::float::dt)] dt: f64,
    ) -> Result<Bound<'py, PyTuple>> {
        let signal = any_vector(signal, "signal")?;
        check_steps(signal.len())?;
        all_finite(&signal, "signal")?;
        let osc = &mut self.inner;
        let (phase, freq, est) = detached(py, move || {
            let n = signal.len();
            let (mut phase, mut freq, mut est) = (
                Vec::with_capacity(n),
                Vec::with_capacity(n),
                Vec::with_capacity(n),
            );
            for &y in &signal {
                osc.step(y, dt)?;
                phase.push(osc.phase());
                freq.push(osc.frequency());
                est.push(osc.estimate());
            }
            Ok((phase, freq, est))
        })?;
        Ok(PyTuple::new(
            py,
            [out1(py, &phase), out1(py, &freq), out1(py, &est)],
        )?)
    }

    /// Back to the initial state.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// Phase φ in [0, 2π), rad.
    #[getter]
    fn phase(&self) -> f64 {
        self.inner.phase()
    }
    /// Frequency estimate Ω, rad/s.
    #[getter]
    fn frequency_rad_s(&self) -> f64 {
        self.inner.frequency()
    }
    /// Frequency estimate Ω / 2π, Hz.
    #[getter]
    fn frequency_hz(&self) -> f64 {
        self.inner.frequency_hz()
    }
    /// The Fourier series' estimate ŷ at the last step, eq. (9).
    #[getter]
    fn estimate(&self) -> f64 {
        self.inner.estimate()
    }
    /// The error e_o = y_demo − ŷ at the last step, eq. (8).
    #[getter]
    fn error(&self) -> f64 {
        self.inner.error()
    }
    /// Fourier coefficients α_a, a = 0..=M, shape (M+1,).
    #[getter]
    fn alpha<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, self.inner.alpha())
    }
    /// Fourier coefficients β_a, a = 0..=M, shape (M+1,).
    #[getter]
    fn beta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, self.inner.beta())
    }
    /// Completed periods.
    #[getter]
    fn periods(&self) -> u64 {
        self.inner.periods()
    }
    /// True once the frequency has converged.
    #[getter]
    fn converged(&self) -> bool {
        self.inner.converged()
    }
    /// True while the bootstrap still looks for the first periods.
    #[getter]
    fn bootstrapping(&self) -> bool {
        self.inner.bootstrapping()
    }
    /// The parameters, as keyword arguments of the constructor.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        let mut v = serde_json::to_value(self.inner.config())
            .map_err(|e| Error::Param(format!("cannot convert oscillator config: {e}")))?;
        oscillator_keys_out(&mut v);
        Ok(crate::convert::from_value(py, &v)?)
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "AdaptiveOscillator(coupling_strength={}, learning_rate={}, order={}, \
             initial_frequency_rad_s={}, min_frequency_rad_s={}, max_frequency_rad_s={}, \
             normalise={}, bootstrap={}; frequency_rad_s={}, phase={})",
            fmt_f(c.coupling_strength),
            fmt_f(c.learning_rate),
            c.order,
            fmt_f(c.initial_frequency),
            fmt_f(c.min_frequency),
            fmt_f(c.max_frequency),
            py_bool(c.normalise),
            py_bool(c.bootstrap),
            fmt_f(self.inner.frequency()),
            fmt_f(self.inner.phase()),
        )
    }
}

fn py_bool(b: bool) -> &'static str {
    if b { "True" } else { "False" }
}

/// The oscillator's frequency parameters, rad/s: their Python names carry the
/// unit (`initial_frequency_rad_s`), the crate's serde names do not.
const OSCILLATOR_FREQUENCY_KEYS: [&str; 3] =
    ["initial_frequency", "min_frequency", "max_frequency"];

/// Python keyword names (`*_rad_s`) to the crate's field names, in place;
/// a unit-less name is rejected (it would be ambiguous).
fn oscillator_keys_in(v: &mut serde_json::Value, what: &str) -> Result<()> {
    let Some(o) = v.as_object_mut() else {
        return Ok(());
    };
    for key in OSCILLATOR_FREQUENCY_KEYS {
        if o.contains_key(key) {
            return Err(Error::Param(format!(
                "invalid {what}: `{key}` is named `{key}_rad_s` (rad/s)"
            )));
        }
        if let Some(val) = o.remove(&format!("{key}_rad_s")) {
            o.insert(key.to_owned(), val);
        }
    }
    Ok(())
}

/// The crate's field names to the Python names (`*_rad_s`), in place.
fn oscillator_keys_out(v: &mut serde_json::Value) {
    if let Some(o) = v.as_object_mut() {
        for key in OSCILLATOR_FREQUENCY_KEYS {
            if let Some(val) = o.remove(key) {
                o.insert(format!("{key}_rad_s"), val);
            }
        }
    }
}

/// `OscillatorConfig` from the constructor's keyword arguments.
fn oscillator_config(kwargs: Option<&Bound<'_, PyDict>>) -> Result<OscillatorConfig> {
    let what = "oscillator config";
    let Some(kwargs) = kwargs else {
        return Ok(OscillatorConfig::default());
    };
    let mut v = to_value(kwargs.as_any(), what)?;
    oscillator_keys_in(&mut v, what)?;
    let renamed = crate::convert::from_value(kwargs.py(), &v)?;
    let renamed = renamed.cast_into::<PyDict>().map_err(PyErr::from)?;
    config_from_kwargs(&OscillatorConfig::default(), Some(&renamed), what)
}

// ---------------------------------------------------------------------------
// PeriodicDmp
// ---------------------------------------------------------------------------

/// A multi-DOF periodic DMP sharing one phase, eqs. (1)-(5).
#[pyclass(module = "perimo._core", name = "PeriodicDmp")]
#[derive(Clone)]
pub struct PyDmp {
    pub(crate) inner: PeriodicDmp,
}

impl PyDmp {
    fn dof(&self) -> usize {
        self.inner.dof()
    }
}

#[pymethods]
impl PyDmp {
    /// `dof` DOFs, `n_kernels` kernels, frequency `frequency_rad_s` (Ω,
    /// rad/s); at rest at phase 0. Keyword arguments: `kernel_width`
    /// (None = 2.5 N), `alpha_z`, `beta_z`, `modulation_time_constant`.
    #[new]
    #[pyo3(signature = (dof, n_kernels, frequency_rad_s, **config))]
    fn new(
        #[pyo3(from_py_with = crate::convert::arg::int::dof)] dof: i128,
        #[pyo3(from_py_with = crate::convert::arg::int::n_kernels)] n_kernels: i128,
        #[pyo3(from_py_with = crate::convert::arg::float::frequency_rad_s)] frequency_rad_s: f64,
        config: Option<&Bound<'_, PyDict>>,
    ) -> Result<Self> {
        let dof: usize = crate::convert::count(dof, "dof")?;
        let n_kernels: usize = crate::convert::count(n_kernels, "n_kernels")?;
        let cfg: DmpConfig =
            config_from_kwargs(&DmpConfig::new(dof, n_kernels), config, "DMP config")?;
        if cfg.dof != dof || cfg.n_kernels != n_kernels {
            return Err(Error::Param(
                "give `dof` and `n_kernels` as positional arguments only".into(),
            ));
        }
        check_frequency(frequency_rad_s)?;
        let inner = guard(|| Ok(PeriodicDmp::new(cfg, frequency_rad_s)?))?;
        Ok(Self { inner })
    }

    /// Advances one control cycle of `dt` s; `coupling` is the term C added
    /// inside eq. (1), shape (dof,), or None.
    #[pyo3(signature = (dt, coupling=None))]
    fn step(
        &mut self,
        #[pyo3(from_py_with = crate::convert::arg::float::dt)] dt: f64,
        coupling: Option<&Bound<'_, PyAny>>,
    ) -> Result<()> {
        let c = match coupling {
            Some(c) => vector(c, "coupling", self.dof())?,
            None => Vec::new(),
        };
        guard(|| Ok(self.inner.step(dt, &c)?))
    }

    /// Offline rollout of `steps` steps of `dt` from a copy of the current
    /// state (self unchanged), no coupling. Shape (steps, dof): row k is the
    /// position after k + 1 steps (the current state itself is not a row;
    /// see `integrate` for one that starts with it). GIL released.
    fn rollout<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::arg::float::dt)] dt: f64,
        #[pyo3(from_py_with = crate::convert::arg::int::steps)] steps: i128,
    ) -> Result<Bound<'py, PyArray2<f64>>> {
        let steps: usize = crate::convert::count(steps, "steps")?;
        check_steps(steps)?;
        let d = self.dof();
        let dmp = &self.inner;
        let out = detached(py, move || {
            let mut out = vec![0.0; steps * d];
            dmp.rollout(dt, &mut out)?;
            Ok(out)
        })?;
        Ok(out2(py, out, steps, d))
    }

    /// Rollout of `periods` periods from a copy of the current state, from
    /// whatever phase it is at: `round(periods · 2π / (Ω dt))` steps of `dt`
    /// at the DMP's frequency Ω, so `periods` whole periods of time,
    /// whether or not the phase starts at 0 (Ω: the current frequency). Rows
    /// as `rollout`: shape
    /// (steps, dof). GIL released.
    fn rollout_periods<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::arg::int::periods)] periods: i128,
        #[pyo3(from_py_with = crate::convert::arg::float::dt)] dt: f64,
    ) -> Result<Bound<'py, PyArray2<f64>>> {
        let periods: u64 = crate::convert::count(periods, "periods")?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::Param(format!(
                "`dt` must be finite and > 0, got {dt}"
            )));
        }
        let steps = (periods as f64 * TAU / (self.inner.frequency() * dt)).round();
        if !steps.is_finite() || steps > MAX_BATCH_STEPS as f64 {
            return Err(Error::Param(format!(
                "{periods} periods at dt = {dt} s are about {steps:.0} steps; \
                 at most {MAX_BATCH_STEPS} per call"
            )));
        }
        let steps = steps as usize;
        let d = self.dof();
        let dmp = &self.inner;
        let out = detached(py, move || {
            let mut out = vec![0.0; steps * d];
            dmp.rollout(dt, &mut out)?;
            Ok(out)
        })?;
        Ok(out2(py, out, steps, d))
    }

    /// Solves eqs. (1), (2), (5) from the current state (self unchanged, no
    /// coupling) at the sample times `times` (shape (N,), strictly
    /// increasing, s): row 0 is the current state at `times[0]`. Classic
    /// Runge-Kutta in sub-steps of at most `max_step_s` s, with the forcing
    /// term (3) evaluated at each stage's phase, and the current Ω, g and r
    /// held (no modulation towards new targets). Unlike `step`/`rollout`
    /// (the controller's discretisation, f held over a control cycle), the
    /// result does not depend on the sampling. Returns `(y, yd, ydd)`, each
    /// (N, dof): position, velocity Ω z and acceleration Ω ż. GIL released.
    #[pyo3(signature = (times, max_step_s=0.001))]
    fn integrate<'py>(
        &self,
        py: Python<'py>,
        times: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::convert::arg::float::max_step_s)] max_step_s: f64,
    ) -> Result<Bound<'py, PyTuple>> {
        let times = any_vector(times, "times")?;
        check_steps(times.len())?;
        all_finite(&times, "times")?;
        if !(max_step_s.is_finite() && max_step_s > 0.0) {
            return Err(Error::Param(format!(
                "`max_step_s` must be finite and > 0, got {max_step_s}"
            )));
        }
        if let Some(k) = times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(Error::Param(format!(
                "`times` must be strictly increasing (times[{}] = {} <= times[{k}] = {})",
                k + 1,
                times[k + 1],
                times[k]
            )));
        }
        let span = times.last().copied().unwrap_or(0.0) - times.first().copied().unwrap_or(0.0);
        if span / max_step_s > MAX_BATCH_STEPS as f64 {
            return Err(Error::Param(format!(
                "{span} s in steps of at most {max_step_s} s: more than {MAX_BATCH_STEPS} steps"
            )));
        }
        let d = self.dof();
        let dmp = &self.inner;
        let (y, yd, ydd) = detached(py, move || {
            let ode = Ode::new(dmp);
            let n = times.len();
            let (mut y, mut yd, mut ydd) = (
                Vec::with_capacity(n * d),
                Vec::with_capacity(n * d),
                Vec::with_capacity(n * d),
            );
            let mut state = OdeState {
                phase: dmp.phase(),
                y: dmp.y().to_vec(),
                z: dmp.z().to_vec(),
            };
            let mut work = ode.workspace();
            for k in 0..n {
                if k > 0 {
                    let dt = times[k] - times[k - 1];
                    let sub = (dt / max_step_s).ceil().max(1.0) as usize;
                    let h = dt / sub as f64;
                    for _ in 0..sub {
                        ode.rk4(&mut state, h, &mut work);
                    }
                }
                let acc = ode.zdot(&state, &mut work.psi);
                y.extend_from_slice(&state.y);
                yd.extend(state.z.iter().map(|z| ode.omega * z));
                ydd.extend(acc.iter().map(|a| ode.omega * a));
            }
            Ok((y, yd, ydd))
        })?;
        let n = y.len() / d.max(1);
        Ok(PyTuple::new(
            py,
            [out2(py, y, n, d), out2(py, yd, n, d), out2(py, ydd, n, d)],
        )?)
    }

    /// One period of the limit cycle after `settle_periods` periods: shape
    /// (samples, dof), sample k at phase 2π k / samples.
    #[pyo3(signature = (samples=100, settle_periods=3))]
    fn limit_cycle<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::arg::int::samples)] samples: i128,
        #[pyo3(from_py_with = crate::convert::arg::int::settle_periods)] settle_periods: i128,
    ) -> Result<Bound<'py, PyArray2<f64>>> {
        let samples: usize = crate::convert::count(samples, "samples")?;
        let settle_periods: usize = crate::convert::count(settle_periods, "settle_periods")?;
        check_steps(samples)?;
        let d = self.dof();
        let dmp = &self.inner;
        let out = detached(py, move || {
            let mut out = vec![0.0; samples * d];
            dmp.limit_cycle(settle_periods, &mut out)?;
            Ok(out)
        })?;
        Ok(out2(py, out, samples, d))
    }

    /// The forcing term f of DOF `dof` at `phase`, eq. (3).
    fn forcing_at(
        &self,
        #[pyo3(from_py_with = crate::convert::arg::int::dof)] dof: i128,
        #[pyo3(from_py_with = crate::convert::arg::float::phase)] phase: f64,
    ) -> Result<f64> {
        let dof: usize = crate::convert::count(dof, "dof")?;
        if dof >= self.dof() {
            return Err(Error::Param(format!(
                "DOF {dof} does not exist (dof = {})",
                self.dof()
            )));
        }
        if !phase.is_finite() {
            return Err(Error::Param("`phase` must be finite".into()));
        }
        let mut scratch = vec![0.0; self.inner.n_kernels()];
        guard(|| Ok(self.inner.forcing_at(dof, phase, &mut scratch)))
    }

    /// Sets the state y, z (shape (dof,) each).
    fn set_state(&mut self, y: &Bound<'_, PyAny>, z: &Bound<'_, PyAny>) -> Result<()> {
        let y = vector(y, "y", self.dof())?;
        let z = vector(z, "z", self.dof())?;
        guard(|| Ok(self.inner.set_state(&y, &z)?))
    }

    /// Sets the frequency target Ω (rad/s), reached smoothly unless `immediate`.
    #[pyo3(signature = (frequency_rad_s, immediate=false))]
    fn set_frequency(
        &mut self,
        #[pyo3(from_py_with = crate::convert::arg::float::frequency_rad_s)] frequency_rad_s: f64,
        #[pyo3(from_py_with = crate::convert::arg::flag::immediate)] immediate: bool,
    ) -> Result<()> {
        check_frequency(frequency_rad_s)?;
        guard(|| {
            if immediate {
                self.inner.set_frequency_immediate(frequency_rad_s)?;
            } else {
                self.inner.set_frequency(frequency_rad_s)?;
            }
            Ok(())
        })
    }

    /// Sets the goal g (shape (dof,)), reached smoothly unless `immediate`.
    #[pyo3(signature = (goal, immediate=false))]
    fn set_goal(
        &mut self,
        goal: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::convert::arg::flag::immediate)] immediate: bool,
    ) -> Result<()> {
        let g = vector(goal, "goal", self.dof())?;
        guard(|| {
            if immediate {
                self.inner.set_goal_immediate(&g)?;
            } else {
                self.inner.set_goal(&g)?;
            }
            Ok(())
        })
    }

    /// Sets the amplitude r (shape (dof,), > 0), reached smoothly unless `immediate`.
    #[pyo3(signature = (amplitude, immediate=false))]
    fn set_amplitude(
        &mut self,
        amplitude: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::convert::arg::flag::immediate)] immediate: bool,
    ) -> Result<()> {
        let r = vector(amplitude, "amplitude", self.dof())?;
        guard(|| {
            if immediate {
                self.inner.set_amplitude_immediate(&r)?;
            } else {
                self.inner.set_amplitude(&r)?;
            }
            Ok(())
        })
    }

    /// The skill of this DMP (its current state becomes the start state).
    fn to_skill(&self) -> PySkill {
        PySkill {
            inner: Skill::from_dmp(&self.inner),
        }
    }

    /// An independent copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    #[pyo3(signature = (_memo=None))]
    fn __deepcopy__(&self, _memo: Option<&Bound<'_, PyAny>>) -> Self {
        self.clone()
    }

    /// Number of DOFs.
    #[getter(dof)]
    fn get_dof(&self) -> usize {
        self.dof()
    }
    /// Number of kernels N.
    #[getter]
    fn n_kernels(&self) -> usize {
        self.inner.n_kernels()
    }
    /// Positions y, shape (dof,).
    #[getter]
    fn y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, self.inner.y())
    }
    /// Scaled velocities z, shape (dof,) (the velocity is Ω z).
    #[getter]
    fn z<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, self.inner.z())
    }
    /// Velocities ẏ = Ω z, shape (dof,).
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = (0..self.dof()).map(|d| self.inner.velocity(d)).collect();
        out1(py, &v)
    }
    /// Accelerations ÿ = Ω ż at the last step, shape (dof,).
    #[getter]
    fn acceleration<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = (0..self.dof())
            .map(|d| self.inner.acceleration(d))
            .collect();
        out1(py, &v)
    }
    /// The forcing term f of each DOF at the last step, shape (dof,).
    #[getter]
    fn forcing<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, self.inner.forcing())
    }
    /// Phase φ in [0, 2π); setting it wraps.
    #[getter]
    fn phase(&self) -> f64 {
        self.inner.phase()
    }
    #[setter]
    fn set_phase(&mut self, phase: &Bound<'_, PyAny>) -> Result<()> {
        let phase = crate::convert::float_arg(phase, "phase")?;
        guard(|| Ok(self.inner.set_phase(phase)?))
    }
    /// Completed periods.
    #[getter]
    fn periods(&self) -> u64 {
        self.inner.periods()
    }
    /// Current frequency Ω, rad/s.
    #[getter]
    fn frequency_rad_s(&self) -> f64 {
        self.inner.frequency()
    }
    /// Current frequency Ω / 2π, Hz.
    #[getter]
    fn frequency_hz(&self) -> f64 {
        self.inner.frequency() / TAU
    }
    /// Current goal g, shape (dof,).
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, self.inner.goal())
    }
    /// Current amplitude r, shape (dof,).
    #[getter]
    fn amplitude<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, self.inner.amplitude())
    }
    /// Kernel activations Γ_i at the current phase, shape (N,).
    #[getter]
    fn activations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, self.inner.activations())
    }
    /// Weights w_i per DOF, shape (dof, N) (a copy; assign to change them).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        out2(
            py,
            self.inner.weights().to_vec(),
            self.dof(),
            self.inner.n_kernels(),
        )
    }
    #[setter(weights)]
    fn set_weights(&mut self, w: &Bound<'_, PyAny>) -> Result<()> {
        let (d, n) = (self.dof(), self.inner.n_kernels());
        let a = crate::convert::array(w, "weights")?;
        if a.shape != [d, n] {
            return Err(Error::Shape {
                what: "weights".into(),
                expected: format!("({d}, {n})"),
                got: a.shape,
            });
        }
        if a.data.iter().any(|v| !v.is_finite()) {
            return Err(Error::Param("`weights` must be finite".into()));
        }
        self.inner.weights_mut().copy_from_slice(&a.data);
        Ok(())
    }
    /// The parameters (dof, n_kernels, kernel_width, alpha_z, beta_z,
    /// modulation_time_constant).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, self.inner.config())
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "PeriodicDmp(dof={}, n_kernels={}, kernel_width={}, alpha_z={}, beta_z={}, \
             modulation_time_constant={}; frequency_rad_s={}, phase={})",
            c.dof,
            c.n_kernels,
            fmt_f(c.width()),
            fmt_f(c.alpha_z),
            fmt_f(c.beta_z),
            fmt_f(c.modulation_time_constant),
            fmt_f(self.inner.frequency()),
            fmt_f(self.inner.phase()),
        )
    }
}

/// Eqs. (1), (2), (5) of a DMP as an ODE in (φ, y, z), with Ω, g, r and the
/// weights of the DMP it was made from (for `PeriodicDmp.integrate`).
struct Ode<'a> {
    dmp: &'a PeriodicDmp,
    omega: f64,
    alpha_z: f64,
    beta_z: f64,
}

struct OdeState {
    phase: f64,
    y: Vec<f64>,
    z: Vec<f64>,
}

/// Scratch space of one RK4 step.
struct OdeWork {
    psi: Vec<f64>,
    k: [(Vec<f64>, Vec<f64>); 4],
    tmp: OdeState,
}

impl<'a> Ode<'a> {
    fn new(dmp: &'a PeriodicDmp) -> Self {
        Self {
            dmp,
            omega: dmp.frequency(),
            alpha_z: dmp.config().alpha_z,
            beta_z: dmp.config().beta_z,
        }
    }

    fn workspace(&self) -> OdeWork {
        let d = self.dmp.dof();
        let v = || (vec![0.0; d], vec![0.0; d]);
        OdeWork {
            psi: vec![0.0; self.dmp.n_kernels()],
            k: [v(), v(), v(), v()],
            tmp: OdeState {
                phase: 0.0,
                y: vec![0.0; d],
                z: vec![0.0; d],
            },
        }
    }

    /// ż of eq. (1) at a state, per DOF.
    fn zdot(&self, s: &OdeState, psi: &mut [f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.dmp.dof()];
        self.derivatives(s, psi, &mut vec![0.0; self.dmp.dof()], &mut out);
        out
    }

    /// (ẏ, ż) at a state.
    fn derivatives(&self, s: &OdeState, psi: &mut [f64], dy: &mut [f64], dz: &mut [f64]) {
        let n = self.dmp.n_kernels();
        let sum = self.dmp.kernels().activations(s.phase, psi);
        let inv = 1.0 / sum.max(f64::MIN_POSITIVE);
        let (g, r) = (self.dmp.goal(), self.dmp.amplitude());
        for j in 0..self.dmp.dof() {
            let w = &self.dmp.weights()[j * n..(j + 1) * n];
            let f = r[j] * w.iter().zip(psi.iter()).map(|(w, p)| w * p).sum::<f64>() * inv;
            dz[j] = self.omega * (self.alpha_z * (self.beta_z * (g[j] - s.y[j]) - s.z[j]) + f);
            dy[j] = self.omega * s.z[j];
        }
    }

    /// One classic Runge-Kutta step of `h` s.
    fn rk4(&self, s: &mut OdeState, h: f64, w: &mut OdeWork) {
        let d = self.dmp.dof();
        let OdeWork { psi, k, tmp } = w;
        let stages = [0.0, 0.5, 0.5, 1.0];
        for i in 0..4 {
            let c = stages[i] * h;
            tmp.phase = s.phase + c * self.omega;
            for j in 0..d {
                let (py, pz) = if i == 0 {
                    (0.0, 0.0)
                } else {
                    (k[i - 1].0[j], k[i - 1].1[j])
                };
                tmp.y[j] = s.y[j] + c * py;
                tmp.z[j] = s.z[j] + c * pz;
            }
            let (dy, dz) = &mut k[i];
            self.derivatives(tmp, psi, dy, dz);
        }
        for j in 0..d {
            s.y[j] += h / 6.0 * (k[0].0[j] + 2.0 * k[1].0[j] + 2.0 * k[2].0[j] + k[3].0[j]);
            s.z[j] += h / 6.0 * (k[0].1[j] + 2.0 * k[1].1[j] + 2.0 * k[2].1[j] + k[3].1[j]);
        }
        s.phase = (s.phase + h * self.omega).rem_euclid(TAU);
    }
}

// ---------------------------------------------------------------------------
// Ilwr
// ---------------------------------------------------------------------------

/// Incremental locally weighted regression of a DMP's weights, eqs. (12)-(15).
#[pyclass(module = "perimo._core", name = "Ilwr")]
pub struct PyIlwr {
    pub(crate) inner: Ilwr,
    dof: usize,
}

impl PyIlwr {
    fn check_dof(&self, dof: usize) -> Result<()> {
        if dof >= self.dof {
            return Err(Error::Param(format!(
                "DOF {dof} does not exist (dof = {})",
                self.dof
            )));
        }
        Ok(())
    }
}

#[pymethods]
impl PyIlwr {
    /// Regression state for `dof` DOFs and `n_kernels` kernels; keyword
    /// arguments: `forgetting_factor`, `initial_p`, `p_floor`, `p_ceiling`.
    #[new]
    #[pyo3(signature = (dof, n_kernels, **config))]
    fn new(
        #[pyo3(from_py_with = crate::convert::arg::int::dof)] dof: i128,
        #[pyo3(from_py_with = crate::convert::arg::int::n_kernels)] n_kernels: i128,
        config: Option<&Bound<'_, PyDict>>,
    ) -> Result<Self> {
        let dof: usize = crate::convert::count(dof, "dof")?;
        let n_kernels: usize = crate::convert::count(n_kernels, "n_kernels")?;
        let cfg: IlwrConfig = config_from_kwargs(&IlwrConfig::default(), config, "ILWR config")?;
        let inner = guard(|| Ok(Ilwr::new(dof, n_kernels, cfg)?))?;
        Ok(Self { inner, dof })
    }

    /// Regression state sized for `dmp`.
    #[staticmethod]
    #[pyo3(signature = (dmp, **config))]
    fn for_dmp(dmp: PyRef<'_, PyDmp>, config: Option<&Bound<'_, PyDict>>) -> Result<Self> {
        Self::new(
            dmp.inner.dof() as i128,
            dmp.inner.n_kernels() as i128,
            config,
        )
    }

    /// Imitation, eqs. (12)-(15), for every DOF at the DMP's current phase;
    /// `y`, `yd`, `ydd` shape (dof,).
    fn update_imitation(
        &mut self,
        mut dmp: PyRefMut<'_, PyDmp>,
        y: &Bound<'_, PyAny>,
        yd: &Bound<'_, PyAny>,
        ydd: &Bound<'_, PyAny>,
    ) -> Result<()> {
        let d = self.dof;
        let (y, yd, ydd) = (
            vector(y, "y", d)?,
            vector(yd, "yd", d)?,
            vector(ydd, "ydd", d)?,
        );
        guard(|| Ok(self.inner.update_imitation(&mut dmp.inner, &y, &yd, &ydd)?))
    }

    /// Imitation for one DOF only.
    fn update_imitation_dof(
        &mut self,
        mut dmp: PyRefMut<'_, PyDmp>,
        #[pyo3(from_py_with = crate::convert::arg::int::dof)] dof: i128,
        #[pyo3(from_py_with = crate::convert::arg::float::y)] y: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::yd)] yd: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::ydd)] ydd: f64,
    ) -> Result<()> {
        let dof: usize = crate::convert::count(dof, "dof")?;
        self.check_dof(dof)?;
        guard(|| {
            Ok(self
                .inner
                .update_imitation_dof(&mut dmp.inner, dof, y, yd, ydd)?)
        })
    }

    /// Eqs. (13)-(14) with an error signal `e` in place of (15), for one DOF.
    fn update_with_error(
        &mut self,
        mut dmp: PyRefMut<'_, PyDmp>,
        #[pyo3(from_py_with = crate::convert::arg::int::dof)] dof: i128,
        #[pyo3(from_py_with = crate::convert::arg::float::e)] e: f64,
    ) -> Result<()> {
        let dof: usize = crate::convert::count(dof, "dof")?;
        self.check_dof(dof)?;
        guard(|| Ok(self.inner.update_with_error(&mut dmp.inner, dof, e)?))
    }

    /// Batch imitation from whole arrays, GIL released: for each sample k the
    /// DMP's phase is set to `phase[k]` and eqs. (12)-(15) run with `y[k]`,
    /// `yd[k]`, `ydd[k]`. `phase` shape (N,), the others (N, dof). The
    /// whole input is checked first: an error changes nothing.
    fn fit(
        &mut self,
        py: Python<'_>,
        mut dmp: PyRefMut<'_, PyDmp>,
        phase: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        yd: &Bound<'_, PyAny>,
        ydd: &Bound<'_, PyAny>,
    ) -> Result<()> {
        let d = self.dof;
        let phase = any_vector(phase, "phase")?;
        let n = phase.len();
        let mut arrays = Vec::with_capacity(3);
        for (obj, what) in [(y, "y"), (yd, "yd"), (ydd, "ydd")] {
            let (data, rows) = matrix(obj, what, d)?;
            if rows != n {
                return Err(Error::Shape {
                    what: what.into(),
                    expected: format!("({n}, {d})"),
                    got: vec![rows, d],
                });
            }
            all_finite(&data, what)?;
            arrays.push(data);
        }
        all_finite(&phase, "phase")?;
        let ilwr = &mut self.inner;
        let dmp = &mut dmp.inner;
        detached(py, move || {
            for (k, &phi) in phase.iter().enumerate() {
                let r = k * d..(k + 1) * d;
                dmp.set_phase(phi)?;
                ilwr.update_imitation(
                    dmp,
                    &arrays[0][r.clone()],
                    &arrays[1][r.clone()],
                    &arrays[2][r],
                )?;
            }
            Ok(())
        })
    }

    /// The forcing target of eq. (12) for DOF `dof` of `dmp`.
    #[staticmethod]
    fn forcing_target(
        dmp: PyRef<'_, PyDmp>,
        #[pyo3(from_py_with = crate::convert::arg::int::dof)] dof: i128,
        #[pyo3(from_py_with = crate::convert::arg::float::y)] y: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::yd)] yd: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::ydd)] ydd: f64,
    ) -> Result<f64> {
        let dof: usize = crate::convert::count(dof, "dof")?;
        if dof >= dmp.inner.dof() {
            return Err(Error::Param(format!(
                "DOF {dof} does not exist (dof = {})",
                dmp.inner.dof()
            )));
        }
        guard(|| Ok(Ilwr::forcing_target(&dmp.inner, dof, y, yd, ydd)))
    }

    /// Restarts the regression (P_i back to the initial value).
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// Inverse covariances P_i, shape (dof, N).
    #[getter]
    fn p<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = self.inner.p().to_vec();
        let n = p.len() / self.dof;
        out2(py, p, self.dof, n)
    }
    /// The parameters.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, self.inner.config())
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!(
            "Ilwr(dof={}, n_kernels={}, forgetting_factor={}, initial_p={}, p_floor={}, p_ceiling={})",
            self.dof,
            self.inner.p().len() / self.dof,
            fmt_f(c.forgetting_factor),
            fmt_f(c.initial_p),
            fmt_f(c.p_floor),
            fmt_f(c.p_ceiling),
        )
    }
}

// ---------------------------------------------------------------------------
// Learner and learn_offline
// ---------------------------------------------------------------------------

/// `LearnerConfig::new(dof, n_kernels)` with keyword overrides (nested dicts
/// merge: `oscillator={"order": 6}` changes the order only). `drive` may be an
/// int (the DOF) or `"largest_amplitude"`.
fn learner_config(
    dof: usize,
    n_kernels: usize,
    config: Option<&Bound<'_, PyDict>>,
) -> Result<LearnerConfig> {
    let base = LearnerConfig::new(dof, n_kernels);
    let mut v = serde_json::to_value(&base)
        .map_err(|e| Error::Param(format!("cannot convert learner config: {e}")))?;
    if let Some(kwargs) = config {
        let mut o = to_value(kwargs.as_any(), "learner config")?;
        if let Some(osc) = o.get_mut("oscillator") {
            oscillator_keys_in(osc, "learner config `oscillator`")?;
        }
        if let Some(drive) = o.get_mut("drive")
            && let Some(i) = drive.as_u64()
        {
            *drive = serde_json::json!({ "dof": i });
        }
        crate::convert::merge(&mut v, o);
    }
    let cfg: LearnerConfig = from_json_value(v, "learner config")?;
    if cfg.dmp.dof != dof || cfg.dmp.n_kernels != n_kernels {
        return Err(Error::Param(
            "`dmp` may not change `dof` or `n_kernels`: give them as arguments".into(),
        ));
    }
    Ok(cfg)
}

/// Streaming learner (§2): one demonstration sample per `update`.
#[pyclass(module = "perimo._core", name = "Learner")]
pub struct PyLearner {
    inner: Learner,
}

#[pymethods]
impl PyLearner {
    /// Keyword arguments are the fields of `LearnerConfig`: `dmp`,
    /// `oscillator`, `ilwr` (dicts, merged with the defaults), `drive` (int or
    /// "largest_amplitude"), `derivatives` ("fourier_series" or
    /// {"state_variable": {"cutoff_hz": f}}), `drive_selection_s`,
    /// `min_learned_periods`.
    #[new]
    #[pyo3(signature = (dof, n_kernels, **config))]
    fn new(
        #[pyo3(from_py_with = crate::convert::arg::int::dof)] dof: i128,
        #[pyo3(from_py_with = crate::convert::arg::int::n_kernels)] n_kernels: i128,
        config: Option<&Bound<'_, PyDict>>,
    ) -> Result<Self> {
        let dof: usize = crate::convert::count(dof, "dof")?;
        let n_kernels: usize = crate::convert::count(n_kernels, "n_kernels")?;
        let cfg = learner_config(dof, n_kernels, config)?;
        let inner = guard(|| Ok(Learner::new(cfg)?))?;
        Ok(Self { inner })
    }

    /// Feeds one sample `y` (shape (dof,)) taken `dt` s after the previous one.
    fn update(
        &mut self,
        y: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::convert::arg::float::dt)] dt: f64,
    ) -> Result<()> {
        let y = vector(y, "y", self.inner.config().dmp.dof)?;
        guard(|| Ok(self.inner.update(&y, dt)?))
    }

    /// Feeds a whole recording `positions` (N, dof) sampled every `dt` s,
    /// GIL released.
    fn learn(
        &mut self,
        py: Python<'_>,
        positions: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::convert::arg::float::dt)] dt: f64,
    ) -> Result<()> {
        let d = self.inner.config().dmp.dof;
        let (data, rows) = matrix(positions, "positions", d)?;
        check_steps(rows)?;
        all_finite(&data, "positions")?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::Param(format!(
                "`dt` must be finite and > 0, got {dt}"
            )));
        }
        let learner = &mut self.inner;
        detached(py, move || {
            for row in data.chunks_exact(d) {
                learner.update(row, dt)?;
            }
            Ok(())
        })
    }

    /// The skill learned so far.
    fn skill(&self) -> PySkill {
        PySkill {
            inner: self.inner.skill(),
        }
    }

    /// A copy of the DMP being learned.
    fn dmp(&self) -> PyDmp {
        PyDmp {
            inner: self.inner.dmp().clone(),
        }
    }

    /// The filtered demonstration at the last sample: (y, yd, ydd), each (dof,).
    fn estimate<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyTuple>> {
        let (y, yd, ydd) = self.inner.estimate();
        Ok(PyTuple::new(
            py,
            [out1(py, y), out1(py, yd), out1(py, ydd)],
        )?)
    }

    /// The oscillator's phase φ, rad.
    #[getter]
    fn phase(&self) -> f64 {
        self.inner.oscillator().phase()
    }
    /// Frequency estimate Ω, rad/s.
    #[getter]
    fn frequency_rad_s(&self) -> f64 {
        self.inner.frequency()
    }
    /// Frequency estimate Ω / 2π, Hz.
    #[getter]
    fn frequency_hz(&self) -> f64 {
        self.inner.frequency() / TAU
    }
    /// True once the frequency has converged.
    #[getter]
    fn converged(&self) -> bool {
        self.inner.converged()
    }
    /// Seconds of demonstration until the frequency converged, or None.
    #[getter]
    fn converged_at(&self) -> Option<f64> {
        self.inner.converged_at()
    }
    /// Periods encoded since the frequency converged.
    #[getter]
    fn learned_periods(&self) -> u64 {
        self.inner.learned_periods()
    }
    /// True when converged and `min_learned_periods` periods were encoded.
    #[getter]
    fn ready(&self) -> bool {
        self.inner.ready()
    }
    /// Seconds of demonstration seen.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }
    /// The DOF that drives the oscillator, once chosen.
    #[getter]
    fn drive_dof(&self) -> Option<usize> {
        self.inner.drive_dof()
    }
    /// The parameters.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        let mut v = serde_json::to_value(self.inner.config())
            .map_err(|e| Error::Param(format!("cannot convert learner config: {e}")))?;
        if let Some(osc) = v.get_mut("oscillator") {
            oscillator_keys_out(osc);
        }
        Ok(crate::convert::from_value(py, &v)?)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let c = self.inner.config();
        format!(
            "Learner(dof={}, n_kernels={}, drive={}, derivatives={}; time={}, converged={}, ready={})",
            c.dmp.dof,
            c.dmp.n_kernels,
            crate::convert::py_repr(py, &c.drive),
            crate::convert::py_repr(py, &c.derivatives),
            fmt_f(self.inner.time()),
            py_bool(self.inner.converged()),
            py_bool(self.inner.ready()),
        )
    }
}

/// What offline learning found.
#[pyclass(module = "perimo._core", name = "LearnReport", frozen)]
pub struct PyLearnReport {
    inner: LearnReport,
}

#[pymethods]
impl PyLearnReport {
    /// The learned skill.
    #[getter]
    fn skill(&self) -> PySkill {
        PySkill {
            inner: self.inner.skill.clone(),
        }
    }
    /// Frequency found, Hz.
    #[getter]
    fn frequency_hz(&self) -> f64 {
        self.inner.frequency_hz
    }
    /// Seconds of demonstration until the frequency converged.
    #[getter]
    fn converged_at_s(&self) -> f64 {
        self.inner.converged_at_s
    }
    /// The DOF that drove the oscillator.
    #[getter]
    fn drive_dof(&self) -> usize {
        self.inner.drive_dof
    }
    /// RMS error per DOF between the last demonstrated period and the
    /// learned limit cycle, shape (dof,).
    #[getter]
    fn reconstruction_rms<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.reconstruction_rms)
    }

    fn __repr__(&self) -> String {
        format!(
            "LearnReport(frequency_hz={}, converged_at_s={}, drive_dof={}, reconstruction_rms={})",
            fmt_f(self.inner.frequency_hz),
            fmt_f(self.inner.converged_at_s),
            self.inner.drive_dof,
            fl(&self.inner.reconstruction_rms),
        )
    }
}

/// Learns a skill offline from a whole recording, GIL released: `times`
/// shape (N,) strictly increasing, `positions` (N, dof). Keyword arguments
/// as `Learner`.
#[pyfunction(name = "learn_offline")]
#[pyo3(signature = (times, positions, n_kernels=25, **config))]
pub fn py_learn_offline(
    py: Python<'_>,
    times: &Bound<'_, PyAny>,
    positions: &Bound<'_, PyAny>,
    #[pyo3(from_py_with = crate::convert::arg::int::n_kernels)] n_kernels: i128,
    config: Option<&Bound<'_, PyDict>>,
) -> Result<PyLearnReport> {
    let n_kernels: usize = crate::convert::count(n_kernels, "n_kernels")?;
    let times = any_vector(times, "times")?;
    let p = crate::convert::array(positions, "positions")?;
    let dof = match p.shape[..] {
        [rows, d] if rows == times.len() => d,
        _ => {
            return Err(Error::Shape {
                what: "positions".into(),
                expected: format!("({}, dof)", times.len()),
                got: p.shape,
            });
        }
    };
    let cfg = learner_config(dof, n_kernels, config)?;
    let report = detached(py, move || {
        // `Demonstration::new` validates: what it rejects is a bad argument.
        // `learn_offline` then fails with `DmpError::Demonstration` only when
        // the frequency did not converge (a recording that is not periodic,
        // or too short): a `ConvergenceError`.
        let demo = Demonstration::new(times, p.data, dof)?;
        match learn_offline(&demo, &cfg) {
            Ok(r) => Ok(r),
            Err(e @ perimo_dmp::DmpError::Demonstration { .. }) => {
                Err(Error::Convergence(e.to_string()))
            }
            Err(e) => Err(e.into()),
        }
    })?;
    Ok(PyLearnReport { inner: report })
}

/// Reads a CSV demonstration (time column, then one column per DOF):
/// returns `(times (N,), positions (N, dof), labels)`.
#[pyfunction]
pub fn read_demonstration_csv<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = crate::convert::arg::path::path)] path: PathBuf,
) -> Result<Bound<'py, PyTuple>> {
    let demo = detached(py, move || Ok(Demonstration::from_csv(&path)?))?;
    let n = demo.len();
    let times = out1(py, &demo.times);
    let positions = out2(py, demo.positions, n, demo.dof);
    Ok(PyTuple::new(
        py,
        [
            times.into_any(),
            positions.into_any(),
            demo.labels.into_pyobject(py)?.into_any(),
        ],
    )?)
}

// ---------------------------------------------------------------------------
// Skill
// ---------------------------------------------------------------------------

/// A learned skill: DMP parameters and weights, frequency, goal, amplitude
/// and start state. Saved as versioned JSON; picklable.
#[pyclass(module = "perimo._core", name = "Skill", eq)]
#[derive(Clone, PartialEq)]
pub struct PySkill {
    pub(crate) inner: Skill,
}

fn text_path() -> &'static Path {
    Path::new("<string>")
}

#[pymethods]
impl PySkill {
    /// Loads and validates a skill file.
    #[staticmethod]
    fn load(
        py: Python<'_>,
        #[pyo3(from_py_with = crate::convert::arg::path::path)] path: PathBuf,
    ) -> Result<Self> {
        let inner = detached(py, move || Ok(Skill::load(&path)?))?;
        Ok(Self { inner })
    }

    /// Saves atomically (a crash leaves the old file or the new one).
    fn save(
        &self,
        py: Python<'_>,
        #[pyo3(from_py_with = crate::convert::arg::path::path)] path: PathBuf,
    ) -> Result<()> {
        let skill = &self.inner;
        detached(py, move || Ok(skill.save(&path)?))
    }

    /// The skill as JSON text (the file format).
    fn to_json(&self) -> String {
        self.inner.to_json()
    }

    /// Parses and validates JSON text.
    #[staticmethod]
    fn from_json(
        #[pyo3(from_py_with = crate::convert::arg::text::text)] text: String,
    ) -> Result<Self> {
        let inner = guard(|| Ok(Skill::from_json(&text, text_path())?))?;
        Ok(Self { inner })
    }

    /// The skill as a dict of plain Python values (the JSON fields).
    fn to_dict<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }

    /// A skill from a dict as `to_dict` makes (validated like a file).
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> Result<Self> {
        let v = to_value(d, "skill")?;
        let text = v.to_string();
        let inner = guard(|| Ok(Skill::from_json(&text, Path::new("<dict>"))?))?;
        Ok(Self { inner })
    }

    /// The skill of a DMP (its current state becomes the start state).
    #[staticmethod]
    fn from_dmp(dmp: PyRef<'_, PyDmp>) -> Self {
        dmp.to_skill()
    }

    /// A DMP that replays this skill from its start state.
    fn to_dmp(&self) -> Result<PyDmp> {
        let inner = guard(|| Ok(self.inner.to_dmp()?))?;
        Ok(PyDmp { inner })
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        let from_json = py.get_type::<PySkill>().getattr("from_json")?;
        let args = PyTuple::new(py, [self.inner.to_json()])?;
        PyTuple::new(py, [from_json, args.into_any()])
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    #[pyo3(signature = (_memo=None))]
    fn __deepcopy__(&self, _memo: Option<&Bound<'_, PyAny>>) -> Self {
        self.clone()
    }

    /// Number of DOFs.
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dmp.dof
    }
    /// Number of kernels N.
    #[getter]
    fn n_kernels(&self) -> usize {
        self.inner.dmp.n_kernels
    }
    /// Frequency Ω, rad/s (the file's `frequency` field).
    #[getter]
    fn frequency_rad_s(&self) -> f64 {
        self.inner.frequency
    }
    /// Frequency Ω / 2π, Hz.
    #[getter]
    fn frequency_hz(&self) -> f64 {
        self.inner.frequency / TAU
    }
    /// Goal g, shape (dof,).
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.goal)
    }
    /// Amplitude r, shape (dof,).
    #[getter]
    fn amplitude<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.amplitude)
    }
    /// Weights, shape (dof, N).
    #[getter]
    fn weights<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let (d, n) = (self.inner.dmp.dof, self.inner.dmp.n_kernels);
        out2(py, self.inner.weights.concat(), d, n)
    }
    /// Phase to start from, rad.
    #[getter]
    fn start_phase(&self) -> f64 {
        self.inner.start_phase
    }
    /// Position to start from, shape (dof,).
    #[getter]
    fn start_y<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.start_y)
    }
    /// Scaled velocity to start from, shape (dof,).
    #[getter]
    fn start_z<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.start_z)
    }
    /// DOF names (empty, or one per DOF).
    #[getter]
    fn labels(&self) -> Vec<String> {
        self.inner.labels.clone()
    }
    #[setter]
    fn set_labels(&mut self, labels: &Bound<'_, PyAny>) -> Result<()> {
        // A str is a sequence of str too: not a list of labels.
        let extracted = if labels.cast::<pyo3::types::PyString>().is_ok() {
            None
        } else {
            labels.extract::<Vec<String>>().ok()
        };
        let Some(labels) = extracted else {
            return Err(Error::Param("`labels` must be a list of str".into()));
        };
        if !labels.is_empty() && labels.len() != self.inner.dmp.dof {
            return Err(Error::Shape {
                what: "labels".into(),
                expected: format!("(0,) or ({},)", self.inner.dmp.dof),
                got: vec![labels.len()],
            });
        }
        self.inner.labels = labels;
        Ok(())
    }
    /// The DMP parameters, as a dict.
    #[getter]
    fn dmp_config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.inner.dmp)
    }

    fn __repr__(&self) -> String {
        let c = &self.inner.dmp;
        format!(
            "Skill(dof={}, n_kernels={}, frequency_rad_s={}, frequency_hz={}, goal={}, amplitude={}, labels={:?})",
            c.dof,
            c.n_kernels,
            fmt_f(self.inner.frequency),
            fmt_f(self.inner.frequency / TAU),
            fl(&self.inner.goal),
            fl(&self.inner.amplitude),
            self.inner.labels,
        )
    }
}
