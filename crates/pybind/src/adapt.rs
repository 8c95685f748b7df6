//! `ForceAdaptation`: the three force adaptation laws of Table 1 (perimo-adapt).
//! The coaching laws are in `coaching.rs`.

use numpy::PyArray1;
use perimo_adapt::{AdaptStatus, AdaptationConfig, ForceAdaptation, ForceSample, Method};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{
    all_finite, config_from_kwargs, out1, out2, rows_or_broadcast, to_py, vector,
};
use crate::dmp::{PyDmp, PyIlwr};
use crate::error::{Error, Result, detached, guard};

fn check_dmp(dmp: &PyDmp, dof: usize) -> Result<()> {
    if dmp.inner.dof() != dof {
        return Err(Error::Param(format!(
            "the law is for {dof} DOFs, the DMP has {}",
            dmp.inner.dof()
        )));
    }
    Ok(())
}

fn method_from(name: &str) -> Result<Method> {
    Ok(name.replace('_', "-").parse::<Method>()?)
}

fn status_dict<'py>(py: Python<'py>, s: &AdaptStatus) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("in_contact", s.in_contact)?;
    d.set_item("force_error", s.force_error)?;
    d.set_item("learning_error", s.learning_error)?;
    d.set_item("clamped", s.clamped)?;
    Ok(d)
}

/// A force adaptation law (Table 1) bound to one DMP size: "change_reference"
/// (16)-(21), "direct" (22)-(23) or "derived" (24). Forces are those the
/// environment exerts on the tool, base frame, z up (6 N on a table: +z).
#[pyclass(module = "perimo._core", name = "ForceAdaptation")]
pub struct PyForceAdaptation {
    inner: ForceAdaptation,
    dof: usize,
}

#[pymethods]
impl PyForceAdaptation {
    /// A law for a `dof`-DOF DMP. Keyword arguments are the fields of
    /// `AdaptationConfig` (see `config`), over its defaults for `method`.
    #[new]
    #[pyo3(
        signature = (dof, method=String::from("direct"), **config),
        text_signature = "(dof, method='direct', **config)"
    )]
    fn new(
        #[pyo3(from_py_with = crate::convert::arg::int::dof)] dof: i128,
        #[pyo3(from_py_with = crate::convert::arg::text::method)] method: String,
        config: Option<&Bound<'_, PyDict>>,
    ) -> Result<Self> {
        let dof: usize = crate::convert::count(dof, "dof")?;
        let m = method_from(&method)?;
        let cfg: AdaptationConfig =
            config_from_kwargs(&AdaptationConfig::new(dof, m), config, "adaptation config")?;
        let inner = guard(|| Ok(ForceAdaptation::new(cfg, dof)?))?;
        Ok(Self { inner, dof })
    }

    /// One control cycle: steps `dmp` (with `coupling` (dof,) added inside
    /// eq. (1)), applies the law to the `measured` and `desired` forces
    /// (dof,), updates the weights through `ilwr`. Returns the status dict
    /// (in_contact, force_error, learning_error, clamped); the position to
    /// command is `command`.
    #[pyo3(signature = (dmp, ilwr, measured, desired, dt, coupling=None))]
    #[allow(clippy::too_many_arguments)]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        mut dmp: PyRefMut<'py, PyDmp>,
        mut ilwr: PyRefMut<'py, PyIlwr>,
        measured: &Bound<'py, PyAny>,
        desired: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::convert::arg::float::dt)] dt: f64,
        coupling: Option<&Bound<'py, PyAny>>,
    ) -> Result<Bound<'py, PyDict>> {
        let d = self.dof;
        let m = vector(measured, "measured", d)?;
        let f0 = vector(desired, "desired", d)?;
        let c = match coupling {
            Some(c) => vector(c, "coupling", d)?,
            None => Vec::new(),
        };
        let force = ForceSample {
            measured: &m,
            desired: &f0,
        };
        let status = guard(|| {
            Ok(self
                .inner
                .update(&mut dmp.inner, &mut ilwr.inner, &force, &c, dt)?)
        })?;
        Ok(status_dict(py, &status)?)
    }

    /// `N` cycles with the forces given as arrays (`measured` (N, dof);
    /// `desired` (dof,) held or (N, dof)), GIL released: an open-loop replay
    /// of recorded forces. Returns `(command (N, dof), feedback (N, dof))`.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        mut dmp: PyRefMut<'py, PyDmp>,
        mut ilwr: PyRefMut<'py, PyIlwr>,
        measured: &Bound<'py, PyAny>,
        desired: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::convert::arg::float::dt)] dt: f64,
    ) -> Result<Bound<'py, PyTuple>> {
        let d = self.dof;
        check_dmp(&dmp, d)?;
        let (m, n) = crate::convert::matrix(measured, "measured", d)?;
        let f0 = rows_or_broadcast(desired, "desired", n, d)?;
        all_finite(&m, "measured")?;
        all_finite(&f0, "desired")?;
        let law = &mut self.inner;
        let dmp = &mut dmp.inner;
        let ilwr = &mut ilwr.inner;
        let (cmd, fb) = detached(py, move || {
            let mut cmd = Vec::with_capacity(n * d);
            let mut fb = Vec::with_capacity(n * d);
            for k in 0..n {
                let r = k * d..(k + 1) * d;
                let force = ForceSample {
                    measured: &m[r.clone()],
                    desired: &f0[r],
                };
                law.update(dmp, ilwr, &force, &[], dt)?;
                cmd.extend_from_slice(law.command());
                fb.extend_from_slice(law.feedback());
            }
            Ok((cmd, fb))
        })?;
        Ok(PyTuple::new(py, [out2(py, cmd, n, d), out2(py, fb, n, d)])?)
    }

    /// Switches the force feedback and the learning on or off.
    fn set_enabled(
        &mut self,
        #[pyo3(from_py_with = crate::convert::arg::flag::feedback)] feedback: bool,
        #[pyo3(from_py_with = crate::convert::arg::flag::learning)] learning: bool,
    ) {
        self.inner.set_enabled(feedback, learning);
    }

    /// Forgets the feedback state (the DMP's weights stay).
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The position to command per DOF, shape (dof,).
    #[getter]
    fn command<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, self.inner.command())
    }
    /// The feedback share of the command per DOF, m, shape (dof,).
    #[getter]
    fn feedback<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        out1(py, self.inner.feedback())
    }
    /// The law: "change-reference", "direct" or "derived".
    #[getter]
    fn method(&self) -> &'static str {
        self.inner.method().name()
    }
    /// Number of DOFs.
    #[getter]
    fn dof(&self) -> usize {
        self.dof
    }
    /// The parameters.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        to_py(py, self.inner.config())
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let c = self.inner.config();
        format!(
            "ForceAdaptation(dof={}, method={:?}, selection={}, max_force_error={}, k_l={}, k_fb={})",
            self.dof,
            self.inner.method().name(),
            crate::convert::py_repr(py, &c.selection),
            crate::convert::f(c.max_force_error),
            crate::convert::f(c.k_l),
            crate::convert::f(c.k_fb),
        )
    }
}
