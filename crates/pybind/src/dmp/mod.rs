//! perimo-dmp's types: `PeriodicDmp` here, `AdaptiveOscillator` in
//! `oscillator`, `Ilwr`, `Learner`, `LearnReport` and `learn_offline` in
//! `learn`, `Skill` in `skill`.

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

mod learn;
mod oscillator;
mod skill;

pub use learn::{PyIlwr, PyLearnReport, PyLearner, py_learn_offline, read_demonstration_csv};
pub use oscillator::PyOscillator;
use oscillator::*;
pub use skill::PySkill;

/// Most steps one batch call runs (a guard against a typo such as `1e12`).
pub(super) const MAX_BATCH_STEPS: usize = 100_000_000;

pub(super) fn check_steps(steps: usize) -> Result<()> {
    if steps > MAX_BATCH_STEPS {
        return Err(Error::Param(format!(
            "at most {MAX_BATCH_STEPS} steps per call, got {steps}"
        )));
    }
    Ok(())
}

use crate::convert::{f as fmt_f, fl};

/// A frequency argument, rad/s: finite and > 0 (named as in Python).
pub(super) fn check_frequency(frequency_rad_s: f64) -> Result<()> {
    if frequency_rad_s.is_finite() && frequency_rad_s > 0.0 {
        Ok(())
    } else {
        Err(Error::Param(format!(
            "`frequency_rad_s` must be finite and > 0, got {frequency_rad_s}"
        )))
    }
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
