//! `Ilwr` (12)-(15), `Learner`, `LearnReport`, `learn_offline`, CSV demonstrations.

use super::*;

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
        #[pyo3(from_py_with = crate::convert::arg::class::dmp)] dmp: PyRef<'_, PyDmp>,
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
pub(super) fn learner_config(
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
