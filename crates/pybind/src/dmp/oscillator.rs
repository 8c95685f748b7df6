//! `AdaptiveOscillator`, eqs. (6)-(11).

use super::*;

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

pub(super) fn py_bool(b: bool) -> &'static str {
    if b { "True" } else { "False" }
}

/// The oscillator's frequency parameters, rad/s: their Python names carry the
/// unit (`initial_frequency_rad_s`), the crate's serde names do not.
pub(super) const OSCILLATOR_FREQUENCY_KEYS: [&str; 3] =
    ["initial_frequency", "min_frequency", "max_frequency"];

/// Python keyword names (`*_rad_s`) to the crate's field names, in place;
/// a unit-less name is rejected (it would be ambiguous).
pub(super) fn oscillator_keys_in(v: &mut serde_json::Value, what: &str) -> Result<()> {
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
pub(super) fn oscillator_keys_out(v: &mut serde_json::Value) {
    if let Some(o) = v.as_object_mut() {
        for key in OSCILLATOR_FREQUENCY_KEYS {
            if let Some(val) = o.remove(key) {
                o.insert(format!("{key}_rad_s"), val);
            }
        }
    }
}

/// `OscillatorConfig` from the constructor's keyword arguments.
pub(super) fn oscillator_config(kwargs: Option<&Bound<'_, PyDict>>) -> Result<OscillatorConfig> {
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
