//! `Kinematics`: a serial chain from a URDF (perimo-adapt).

use std::path::PathBuf;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};
use numpy::{PyArray1, PyArray2, PyArray3};
use perimo_adapt::{Chain, ChainWorkspace, IkOptions};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{array, matrix, out1, out2, out3, to_value, vector};
use crate::error::{Error, Result, detached, guard};

/// Serial-chain kinematics of a URDF robot: forward kinematics, geometric
/// Jacobian, damped pseudo-inverse J† (eq. (37)) and inverse kinematics.
/// Poses are 4x4 homogeneous transforms in the base link's frame.
#[pyclass(module = "perimo._core", name = "Kinematics")]
pub struct PyKinematics {
    pub(crate) chain: Chain,
    ws: ChainWorkspace,
    source: String,
}

fn pose_to_vec(p: &Isometry3<f64>) -> Vec<f64> {
    let m = p.to_homogeneous();
    let mut v = Vec::with_capacity(16);
    for r in 0..4 {
        for c in 0..4 {
            v.push(m[(r, c)]);
        }
    }
    v
}

/// A pose from a 4x4 homogeneous transform: the rotation block must be
/// orthonormal (to 1e-6) with determinant +1, the last row 0 0 0 1.
fn pose_from(obj: &Bound<'_, PyAny>, what: &str) -> Result<Isometry3<f64>> {
    let a = array(obj, what)?;
    if a.shape != [4, 4] {
        return Err(Error::Shape {
            what: what.into(),
            expected: "(4, 4)".into(),
            got: a.shape,
        });
    }
    let m = |r: usize, c: usize| a.data[r * 4 + c];
    if a.data.iter().any(|v| !v.is_finite()) {
        return Err(Error::Param(format!("`{what}` must be finite")));
    }
    let last = [m(3, 0), m(3, 1), m(3, 2), m(3, 3)];
    if last != [0.0, 0.0, 0.0, 1.0] {
        return Err(Error::Param(format!(
            "`{what}` must be a homogeneous transform (last row 0 0 0 1), got {last:?}"
        )));
    }
    let r = Matrix3::from_fn(m);
    let err = (r.transpose() * r - Matrix3::identity()).abs().max();
    if err > 1e-6 || r.determinant() < 0.0 {
        return Err(Error::Param(format!(
            "the rotation block of `{what}` is not a rotation (|RᵀR − I| = {err:e})"
        )));
    }
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(Isometry3::from_parts(
        Translation3::new(m(0, 3), m(1, 3), m(2, 3)),
        rot,
    ))
}

fn ik_options(kwargs: Option<&Bound<'_, PyDict>>) -> Result<IkOptions> {
    let mut o = IkOptions::default();
    let Some(kwargs) = kwargs else {
        return Ok(o);
    };
    let v = to_value(kwargs.as_any(), "IK options")?;
    let map = v.as_object().expect("kwargs are a dict");
    for (k, val) in map {
        let num = || {
            val.as_f64()
                .ok_or_else(|| Error::Param(format!("IK option `{k}` must be a number")))
        };
        match k.as_str() {
            "max_iterations" => {
                o.max_iterations = val.as_u64().ok_or_else(|| {
                    Error::Param("IK option `max_iterations` must be a non-negative int".into())
                })? as usize;
            }
            "position_tolerance" => o.position_tolerance = num()?,
            "orientation_tolerance" => o.orientation_tolerance = num()?,
            "damping" => o.damping = num()?,
            "orientation_weight" => o.orientation_weight = num()?,
            "position_only" => {
                o.position_only = val.as_bool().ok_or_else(|| {
                    Error::Param("IK option `position_only` must be a bool".into())
                })?;
            }
            other => {
                return Err(Error::Param(format!(
                    "unknown IK option `{other}`, expected one of max_iterations, \
                     position_tolerance, orientation_tolerance, damping, position_only, \
                     orientation_weight"
                )));
            }
        }
    }
    Ok(o)
}

#[pymethods]
impl PyKinematics {
    /// Reads the chain `base_link -> tip_link` from a URDF file.
    #[new]
    #[pyo3(
        signature = (
            urdf_path,
            base_link=String::from("base_link"),
            tip_link=String::from("tool_tip"),
        ),
        text_signature = "(urdf_path, base_link='base_link', tip_link='tool_tip')"
    )]
    fn new(
        #[pyo3(from_py_with = crate::convert::arg::path::urdf_path)] urdf_path: PathBuf,
        #[pyo3(from_py_with = crate::convert::arg::text::base_link)] base_link: String,
        #[pyo3(from_py_with = crate::convert::arg::text::tip_link)] tip_link: String,
    ) -> Result<Self> {
        let chain = guard(|| Ok(Chain::from_urdf_file(&urdf_path, &base_link, &tip_link)?))?;
        let ws = chain.workspace();
        Ok(Self {
            chain,
            ws,
            source: urdf_path.display().to_string(),
        })
    }

    /// Reads the chain from URDF text.
    #[staticmethod]
    #[pyo3(signature = (xml, base_link, tip_link))]
    fn from_urdf_string(
        #[pyo3(from_py_with = crate::convert::arg::text::xml)] xml: String,
        #[pyo3(from_py_with = crate::convert::arg::text::base_link)] base_link: String,
        #[pyo3(from_py_with = crate::convert::arg::text::tip_link)] tip_link: String,
    ) -> Result<Self> {
        let chain = guard(|| Ok(Chain::from_urdf_str(&xml, &base_link, &tip_link)?))?;
        let ws = chain.workspace();
        Ok(Self {
            chain,
            ws,
            source: "<string>".into(),
        })
    }

    /// Pose of the tip link at joint angles `q` (dof,): a 4x4 transform.
    fn forward_kinematics<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray2<f64>>> {
        let q = vector(q, "q", self.chain.dof())?;
        let pose = guard(|| Ok(self.chain.forward_kinematics(&q, &mut self.ws)?))?;
        Ok(out2(py, pose_to_vec(&pose), 4, 4))
    }

    /// Forward kinematics of many configurations `qs` (N, dof): (N, 4, 4).
    /// GIL released.
    fn forward_kinematics_batch<'py>(
        &mut self,
        py: Python<'py>,
        qs: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray3<f64>>> {
        let d = self.chain.dof();
        let (data, rows) = matrix(qs, "qs", d)?;
        let chain = &self.chain;
        let ws = &mut self.ws;
        let out = detached(py, move || {
            let mut out = Vec::with_capacity(rows * 16);
            for k in 0..rows {
                let q = &data[k * d..(k + 1) * d];
                out.extend(pose_to_vec(&chain.forward_kinematics(q, ws)?));
            }
            Ok(out)
        })?;
        Ok(out3(py, out, (rows, 4, 4)))
    }

    /// Geometric Jacobian (6, dof): rows 0-2 linear, 3-5 angular velocity.
    fn jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray2<f64>>> {
        let d = self.chain.dof();
        let q = vector(q, "q", d)?;
        let v = guard(|| {
            let j = self.chain.jacobian(&q, &mut self.ws)?;
            Ok((0..6)
                .flat_map(|r| (0..d).map(move |c| (r, c)))
                .map(|(r, c)| j[(r, c)])
                .collect::<Vec<_>>())
        })?;
        Ok(out2(py, v, 6, d))
    }

    /// Damped pseudo-inverse J† = Jᵀ (J Jᵀ + damping² I)⁻¹ (dof, 6).
    #[pyo3(signature = (q, damping=0.0))]
    fn damped_pseudo_inverse<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::convert::arg::float::damping)] damping: f64,
    ) -> Result<Bound<'py, PyArray2<f64>>> {
        let d = self.chain.dof();
        let q = vector(q, "q", d)?;
        let v = guard(|| {
            let p = self
                .chain
                .damped_pseudo_inverse(&q, damping, &mut self.ws)?;
            Ok((0..d)
                .flat_map(|r| (0..6).map(move |c| (r, c)))
                .map(|(r, c)| p[(r, c)])
                .collect::<Vec<_>>())
        })?;
        Ok(out2(py, v, d, 6))
    }

    /// Joint-space image of a task vector, eq. (37) C_q = J† C_y: `task` (3,)
    /// (position rows only) or (6,) (a twist). Shape (dof,).
    #[pyo3(signature = (q, task, damping=0.0))]
    fn map_task_to_joint<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        task: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::convert::arg::float::damping)] damping: f64,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let d = self.chain.dof();
        let q = vector(q, "q", d)?;
        let t = array(task, "task")?;
        if t.shape != [3] && t.shape != [6] {
            return Err(Error::Shape {
                what: "task".into(),
                expected: "(3,) or (6,)".into(),
                got: t.shape,
            });
        }
        let mut out = vec![0.0; d];
        guard(|| {
            Ok(self
                .chain
                .map_task_to_joint(&q, &t.data, damping, &mut self.ws, &mut out)?)
        })?;
        Ok(out1(py, &out))
    }

    /// Damped least-squares IK from `q_init` (dof,) to `target` (4x4).
    /// Returns `(q, report)` with report keys iterations, position_error,
    /// orientation_error. Keyword options: max_iterations,
    /// position_tolerance, orientation_tolerance, damping, position_only,
    /// orientation_weight. Raises ConvergenceError when the budget runs out.
    #[pyo3(signature = (target, q_init, **options))]
    fn inverse_kinematics<'py>(
        &mut self,
        py: Python<'py>,
        target: &Bound<'py, PyAny>,
        q_init: &Bound<'py, PyAny>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> Result<Bound<'py, PyTuple>> {
        let d = self.chain.dof();
        let target = pose_from(target, "target")?;
        let q0 = vector(q_init, "q_init", d)?;
        let opts = ik_options(options)?;
        let mut q = vec![0.0; d];
        let chain = &self.chain;
        let ws = &mut self.ws;
        let (q, report) = detached(py, move || {
            let r = chain.inverse_kinematics(&target, &q0, &opts, ws, &mut q)?;
            Ok((q, r))
        })?;
        let rep = PyDict::new(py);
        rep.set_item("iterations", report.iterations)?;
        rep.set_item("position_error", report.position_error)?;
        rep.set_item("orientation_error", report.orientation_error)?;
        Ok(PyTuple::new(py, [out1(py, &q).into_any(), rep.into_any()])?)
    }

    /// Whether every q_i is within its limits.
    fn within_limits(&self, q: &Bound<'_, PyAny>) -> Result<bool> {
        let q = vector(q, "q", self.chain.dof())?;
        Ok(self.chain.within_limits(&q))
    }

    /// `q` clamped into the joint limits (a new array).
    fn clamp_to_limits<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> Result<Bound<'py, PyArray1<f64>>> {
        let mut q = vector(q, "q", self.chain.dof())?;
        guard(|| Ok(self.chain.clamp_to_limits(&mut q)?))?;
        Ok(out1(py, &q))
    }

    /// Number of movable joints.
    #[getter]
    fn dof(&self) -> usize {
        self.chain.dof()
    }
    /// Names of the movable joints, base to tip.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.chain.joint_names().to_vec()
    }
    /// (lower, upper) limits, shape (dof, 2); continuous joints ±inf.
    #[getter]
    fn joint_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v: Vec<f64> = self
            .chain
            .joint_limits()
            .iter()
            .flat_map(|&(lo, hi)| [lo, hi])
            .collect();
        out2(py, v, self.chain.dof(), 2)
    }
    /// The base link (poses are in its frame).
    #[getter]
    fn base_link(&self) -> String {
        self.chain.base_link().to_owned()
    }
    /// The tip link.
    #[getter]
    fn tip_link(&self) -> String {
        self.chain.tip_link().to_owned()
    }

    fn __repr__(&self) -> String {
        format!(
            "Kinematics(urdf_path={:?}, base_link={:?}, tip_link={:?}; dof={}, joint_names={:?})",
            self.source,
            self.chain.base_link(),
            self.chain.tip_link(),
            self.chain.dof(),
            self.chain.joint_names(),
        )
    }
}
