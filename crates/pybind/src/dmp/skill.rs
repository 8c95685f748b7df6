//! `Skill`: a learned DMP as a versioned file.

use super::*;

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

pub(super) fn text_path() -> &'static Path {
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
