//! The simulated people (perimo-sim): the demonstrator and the push and
//! gesture coaches.

use numpy::{PyArray1, PyArray2};
use perimo_sim::{Demonstrator, GestureCoach, GestureSegment, PushCoach, PushPulse, WipingPattern};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::convert::{f, fl, from_json_value, out1, out2, py_repr, to_py, to_value};
use crate::error::{Error, Result, detached, guard};

fn pattern_from(name: &str) -> Result<WipingPattern> {
    match name {
        "left_right" => Ok(WipingPattern::LeftRight),
        "circle" => Ok(WipingPattern::Circle),
        "figure_eight" => Ok(WipingPattern::FigureEight),
        other => Err(Error::Param(format!(
            "unknown pattern `{other}`, expected left_right, circle, figure_eight"
        ))),
    }
}

fn pattern_name(p: WipingPattern) -> &'static str {
    match p {
        WipingPattern::LeftRight => "left_right",
        WipingPattern::Circle => "circle",
        WipingPattern::FigureEight => "figure_eight",
    }
}

/// A person moving the sponge through a periodic pattern, tracked by motion
/// capture (§5.2), with slow frequency drift and measurement noise.
#[pyclass(module = "perimo._core", name = "Demonstrator")]
pub struct PyDemonstrator {
    inner: Demonstrator,
    seed: u64,
}

#[pymethods]
impl PyDemonstrator {
    /// `pattern`: "left_right", "circle" or "figure_eight"; `center` (3,) m;
    /// `amplitude` (A_x, A_y) m; `frequency_hz`.
    #[new]
    #[pyo3(
        signature = (
            pattern=String::from("left_right"), center=[0.55, 0.0, 0.15], amplitude=[0.0, 0.1],
            frequency_hz=1.0, *, frequency_drift=0.03, drift_period_s=20.0, noise_std_m=0.001,
            sample_rate_hz=120.0, seed=0
        ),
        text_signature = "(pattern='left_right', center=(0.55, 0.0, 0.15), amplitude=(0.0, 0.1), \
            frequency_hz=1.0, *, frequency_drift=0.03, drift_period_s=20.0, noise_std_m=0.001, \
            sample_rate_hz=120.0, seed=0)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn new(
        #[pyo3(from_py_with = crate::convert::arg::text::pattern)] pattern: String,
        #[pyo3(from_py_with = crate::convert::arg::triple::center)] center: [f64; 3],
        #[pyo3(from_py_with = crate::convert::arg::pair::amplitude)] amplitude: [f64; 2],
        #[pyo3(from_py_with = crate::convert::arg::float::frequency_hz)] frequency_hz: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::frequency_drift)] frequency_drift: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::drift_period_s)] drift_period_s: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::noise_std_m)] noise_std_m: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::sample_rate_hz)] sample_rate_hz: f64,
        #[pyo3(from_py_with = crate::convert::arg::int::seed)] seed: i128,
    ) -> Result<Self> {
        let seed: u64 = crate::convert::count(seed, "seed")?;
        let p = pattern_from(&pattern)?;
        let inner = guard(|| {
            Ok(
                Demonstrator::new(p, center, amplitude, frequency_hz)?.with_imperfections(
                    frequency_drift,
                    drift_period_s,
                    noise_std_m,
                    sample_rate_hz,
                    seed,
                )?,
            )
        })?;
        Ok(Self { inner, seed })
    }

    /// Records `duration_s` s at the sample rate from t = 0: returns
    /// `(times (N,), positions (N, 3), frequencies_hz (N,))`.
    fn record<'py>(
        &mut self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::arg::float::duration_s)] duration_s: f64,
    ) -> Result<Bound<'py, PyTuple>> {
        if !(0.0..=1.0e5).contains(&duration_s) {
            return Err(Error::Param(format!(
                "`duration_s` must be in [0, 1e5], got {duration_s}"
            )));
        }
        let demo = &mut self.inner;
        let rec = detached(py, move || Ok(demo.record(duration_s)))?;
        let n = rec.times.len();
        let pos: Vec<f64> = rec.positions.concat();
        Ok(PyTuple::new(
            py,
            [
                PyArray1::from_vec(py, rec.times).into_any(),
                out2(py, pos, n, 3).into_any(),
                PyArray1::from_vec(py, rec.frequencies_hz).into_any(),
            ],
        )?)
    }

    /// One noisy measurement at time t, shape (3,).
    fn sample<'py>(
        &mut self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::arg::float::t)] t: f64,
    ) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.sample(t))
    }
    /// Noise-free position at time t, shape (3,).
    fn true_position<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::arg::float::t)] t: f64,
    ) -> Bound<'py, PyArray1<f64>> {
        out1(py, &self.inner.true_position(t))
    }
    /// True phase at time t (rad, unwrapped).
    fn true_phase(&self, #[pyo3(from_py_with = crate::convert::arg::float::t)] t: f64) -> f64 {
        self.inner.true_phase(t)
    }
    /// True frequency at time t, Hz.
    fn true_frequency_hz(
        &self,
        #[pyo3(from_py_with = crate::convert::arg::float::t)] t: f64,
    ) -> f64 {
        self.inner.true_frequency_hz(t)
    }

    fn __repr__(&self) -> String {
        let d = &self.inner;
        format!(
            "Demonstrator(pattern={:?}, center={}, amplitude={}, frequency_hz={}, \
             frequency_drift={}, drift_period_s={}, noise_std_m={}, sample_rate_hz={}, seed={})",
            pattern_name(d.pattern),
            fl(&d.center),
            fl(&d.amplitude),
            f(d.frequency_hz),
            f(d.frequency_drift),
            f(d.drift_period_s),
            f(d.noise_std_m),
            f(d.sample_rate_hz),
            self.seed,
        )
    }
}

/// A person pushing on the tool at chosen parts of the period (§5.3, Fig. 9).
#[pyclass(module = "perimo._core", name = "PushCoach", frozen)]
pub struct PyPushCoach {
    inner: PushCoach,
}

#[pymethods]
impl PyPushCoach {
    /// `pulses`: dicts with keys direction (3,), magnitude_n, phase_start,
    /// phase_end (fractions of the period); active in periods
    /// first_period <= k < last_period.
    #[new]
    #[pyo3(signature = (pulses, first_period=0, last_period=i128::from(u64::MAX)))]
    fn new(
        pulses: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::convert::arg::int::first_period)] first_period: i128,
        #[pyo3(from_py_with = crate::convert::arg::int::last_period)] last_period: i128,
    ) -> Result<Self> {
        let first_period: u64 = crate::convert::count(first_period, "first_period")?;
        let last_period: u64 = crate::convert::count(last_period, "last_period")?;
        let pulses: Vec<PushPulse> = from_json_value(to_value(pulses, "pulses")?, "pulses")?;
        let inner = guard(|| Ok(PushCoach::new(pulses, first_period, last_period)?))?;
        Ok(Self { inner })
    }

    /// The push force (3,) N at time t and unwrapped phase (rad).
    fn force_at<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::arg::float::t)] t: f64,
        #[pyo3(from_py_with = crate::convert::arg::float::phase)] phase: f64,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        crate::convert::all_finite(&[t], "t")?;
        crate::convert::all_finite(&[phase], "phase")?;
        Ok(out1(py, &self.inner.force_at(t, phase)))
    }

    /// Forces for arrays of times and phases (N,): shape (N, 3).
    fn force_at_batch<'py>(
        &self,
        py: Python<'py>,
        t: &Bound<'py, PyAny>,
        phase: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray2<f64>>> {
        let t = crate::convert::any_vector(t, "t")?;
        let phase = crate::convert::vector(phase, "phase", t.len())?;
        crate::convert::all_finite(&t, "t")?;
        crate::convert::all_finite(&phase, "phase")?;
        let v: Vec<f64> = t
            .iter()
            .zip(&phase)
            .flat_map(|(&t, &p)| self.inner.force_at(t, p))
            .collect();
        Ok(out2(py, v, t.len(), 3))
    }

    /// The pulses, as dicts.
    #[getter]
    fn pulses<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.inner.pulses)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "PushCoach(pulses={}, first_period={}, last_period={})",
            py_repr(py, &self.inner.pulses),
            self.inner.first_period,
            self.inner.last_period
        )
    }
}

/// A scripted visual coach (§5.3 Fig. 10, §5.4 Fig. 12).
#[pyclass(module = "perimo._core", name = "GestureCoach", frozen)]
pub struct PyGestureCoach {
    inner: GestureCoach,
}

#[pymethods]
impl PyGestureCoach {
    /// `segments`: dicts with keys start_s, end_s, hand ("left"/"right"),
    /// gesture ("none", "one-finger-point", "two-finger-pull", "fist-push",
    /// "open-hand"), wrist (3,), elbow (3,), target (3,) or None.
    /// `move_s`: how long a hand takes to reach each pose from where it
    /// was and to return to rest afterwards (showing no gesture), s; 0: it
    /// is at the pose throughout its segment.
    #[new]
    #[pyo3(signature = (segments, move_s = 0.0))]
    fn new(
        segments: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::convert::arg::float::move_s)] move_s: f64,
    ) -> Result<Self> {
        let segments: Vec<GestureSegment> =
            from_json_value(to_value(segments, "segments")?, "gesture segments")?;
        let inner = guard(|| Ok(GestureCoach::new(segments)?.with_moves(move_s)?))?;
        Ok(Self { inner })
    }

    /// How long a hand takes to reach a pose and to return to rest, s.
    #[getter]
    fn move_s(&self) -> f64 {
        self.inner.move_s
    }

    /// The tracker frame at time t, as a dict: the coaching law's
    /// GestureFrame (left_wrist, left_elbow, right_wrist, right_elbow,
    /// kind, target, hand).
    fn sample<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::convert::arg::float::t)] t: f64,
    ) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.inner.sample(t))
    }

    /// The script, as dicts.
    #[getter]
    fn segments<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, &self.inner.segments)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "GestureCoach(segments={})",
            py_repr(py, &self.inner.segments)
        )
    }
}
