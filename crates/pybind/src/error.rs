//! The exception tree and the one place that maps Rust errors to it.
//!
//! ```text
//! PerimoError(Exception)
//! ├── InvalidParameterError(PerimoError, ValueError)   bad value, range, non-finite input
//! │   └── ShapeError(InvalidParameterError)            wrong array shape or length
//! ├── FileError(PerimoError)                           a file unreadable, unwritable or malformed (.path)
//! ├── TransportError(PerimoError)                      iceoryx2 transport (the controller's)
//! ├── ConvergenceError(PerimoError)                    IK did not converge, a demonstration did not
//! ├── SimulationError(PerimoError)                     the physics diverged, a numerical failure
//! └── InternalError(PerimoError)                       a Rust panic caught at the boundary (a bug)
//! ```
//!
//! The classes are made with `type()` at module import so that
//! `InvalidParameterError` can also be a `ValueError` (pyo3's
//! `create_exception!` takes a single base). Every binding returns
//! [`Error`]; `impl From<Error> for PyErr` is the only mapping. Every call
//! into the perimo crates runs inside [`guard`], which turns a panic into
//! [`InternalError`] instead of pyo3's `PanicException` (a `BaseException`
//! that `except Exception` does not catch).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use perimo_adapt::AdaptError;
use perimo_dmp::DmpError;
use perimo_log::McapLogError;
use perimo_runtime::Error as ScenarioError;
use perimo_sim::SimError;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

/// An error of the bindings, on its way to becoming a Python exception.
#[derive(Debug)]
pub enum Error {
    /// From `perimo-dmp`.
    Dmp(DmpError),
    /// From `perimo-adapt`.
    Adapt(AdaptError),
    /// From `perimo-sim`.
    Sim(SimError),
    /// From a `perimo wipe` scenario (`perimo-runtime`).
    Scenario(ScenarioError),
    /// An argument of the wrong shape.
    Shape {
        /// The argument.
        what: String,
        /// The shape it must have, e.g. `(7,)` or `(N, 3)`.
        expected: String,
        /// The shape it has.
        got: Vec<usize>,
    },
    /// An argument the bindings themselves reject (a name, a non-numeric array).
    Param(String),
    /// An iterative process found by the bindings not to converge (the
    /// frequency of a demonstration that is not periodic).
    Convergence(String),
    /// A file error found by the bindings.
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A Python exception raised while converting an argument (kept as is).
    Python(PyErr),
    /// A panic caught at the boundary.
    Panic(String),
}

/// Result alias of the bindings.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl From<DmpError> for Error {
    fn from(e: DmpError) -> Self {
        Error::Dmp(e)
    }
}

impl From<AdaptError> for Error {
    fn from(e: AdaptError) -> Self {
        Error::Adapt(e)
    }
}

impl From<SimError> for Error {
    fn from(e: SimError) -> Self {
        Error::Sim(e)
    }
}

impl From<ScenarioError> for Error {
    fn from(e: ScenarioError) -> Self {
        Error::Scenario(e)
    }
}

impl From<PyErr> for Error {
    fn from(e: PyErr) -> Self {
        Error::Python(e)
    }
}

/// The exception classes, created once at module import.
pub struct Exceptions {
    pub perimo: Py<PyType>,
    pub invalid_parameter: Py<PyType>,
    pub shape: Py<PyType>,
    pub file: Py<PyType>,
    pub transport: Py<PyType>,
    pub convergence: Py<PyType>,
    pub simulation: Py<PyType>,
    pub internal: Py<PyType>,
}

static EXCEPTIONS: PyOnceLock<Exceptions> = PyOnceLock::new();

fn new_class<'py>(
    py: Python<'py>,
    name: &str,
    bases: &[&Bound<'py, PyType>],
    doc: &str,
) -> PyResult<Py<PyType>> {
    let ns = PyDict::new(py);
    ns.set_item("__module__", "perimo._core")?;
    ns.set_item("__doc__", doc)?;
    let bases = PyTuple::new(py, bases)?;
    let ty = py
        .get_type::<PyType>()
        .call1((name, bases, ns))?
        .cast_into::<PyType>()?;
    Ok(ty.unbind())
}

/// Creates the exception classes (once) and adds them to `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let exc = EXCEPTIONS.get_or_try_init(py, || -> PyResult<Exceptions> {
        let exception = py.get_type::<PyException>();
        let value_error = py.get_type::<PyValueError>();
        let perimo = new_class(
            py,
            "PerimoError",
            &[&exception],
            "Base class of every error perimo raises.",
        )?;
        let p = perimo.bind(py).clone();
        let invalid_parameter = new_class(
            py,
            "InvalidParameterError",
            &[&p, &value_error],
            "A parameter or input is invalid: out of range, non-finite, an unknown name, \
             a command that does not fit the control mode, an unusable demonstration.",
        )?;
        let shape = new_class(
            py,
            "ShapeError",
            &[invalid_parameter.bind(py)],
            "An array has the wrong shape or length.",
        )?;
        let file = new_class(
            py,
            "FileError",
            &[&p],
            "A file could not be read or written, or its content is malformed \
             (skill, URDF, CSV). The file is in the `path` attribute.",
        )?;
        let transport = new_class(
            py,
            "TransportError",
            &[&p],
            "An iceoryx2 transport error (raised by the controller bindings).",
        )?;
        let convergence = new_class(
            py,
            "ConvergenceError",
            &[&p],
            "An iterative process did not converge: inverse kinematics, or the frequency \
             of a demonstration that is not periodic (learn_offline, RhythmicDmp.imitate, \
             run_wipe).",
        )?;
        let simulation = new_class(
            py,
            "SimulationError",
            &[&p],
            "The simulation diverged, or a numerical routine failed on finite input.",
        )?;
        let internal = new_class(
            py,
            "InternalError",
            &[&p],
            "A bug in perimo: a Rust panic was caught at the Python boundary.",
        )?;
        Ok(Exceptions {
            perimo,
            invalid_parameter,
            shape,
            file,
            transport,
            convergence,
            simulation,
            internal,
        })
    })?;
    for ty in [
        &exc.perimo,
        &exc.invalid_parameter,
        &exc.shape,
        &exc.file,
        &exc.transport,
        &exc.convergence,
        &exc.simulation,
        &exc.internal,
    ] {
        let ty = ty.bind(py);
        m.add(ty.name()?, ty)?;
    }
    Ok(())
}

/// Which class an error becomes.
#[derive(Clone, Copy)]
enum Kind {
    Perimo,
    InvalidParameter,
    Shape,
    File,
    Convergence,
    Simulation,
    Internal,
}

fn kind_of_dmp(e: &DmpError) -> Kind {
    match e {
        DmpError::InvalidParameter { .. }
        | DmpError::NonFinite { .. }
        | DmpError::Demonstration { .. } => Kind::InvalidParameter,
        DmpError::SizeMismatch { .. } => Kind::Shape,
        DmpError::Csv { .. } | DmpError::SkillFile { .. } | DmpError::Io { .. } => Kind::File,
        _ => Kind::Perimo,
    }
}

fn kind_of_adapt(e: &AdaptError) -> Kind {
    match e {
        AdaptError::InvalidParameter { .. }
        | AdaptError::NonFinite { .. }
        | AdaptError::UnknownFrame { .. } => Kind::InvalidParameter,
        AdaptError::SizeMismatch { .. } => Kind::Shape,
        AdaptError::Urdf { .. } | AdaptError::Io { .. } => Kind::File,
        AdaptError::Dmp(inner) => kind_of_dmp(inner),
        AdaptError::IkNotConverged { .. } => Kind::Convergence,
        AdaptError::NumericalFailure { .. } => Kind::Simulation,
        _ => Kind::Perimo,
    }
}

fn kind_of_sim(e: &SimError) -> Kind {
    match e {
        SimError::UrdfIo { .. }
        | SimError::UrdfParse { .. }
        | SimError::MissingFrame { .. }
        | SimError::WrongJointType { .. }
        | SimError::MalformedChain { .. }
        | SimError::InvalidMass { .. }
        | SimError::InvalidGeometry { .. } => Kind::File,
        SimError::NonFinite { .. }
        | SimError::OutOfRange { .. }
        | SimError::JointLimit { .. }
        | SimError::CommandMismatch { .. }
        | SimError::SurfaceThroughArm { .. } => Kind::InvalidParameter,
        SimError::Diverged { .. } => Kind::Simulation,
        _ => Kind::Perimo,
    }
}

fn kind_of_scenario(e: &ScenarioError) -> Kind {
    match e {
        ScenarioError::Config(_) => Kind::InvalidParameter,
        ScenarioError::Sim(inner) => kind_of_sim(inner),
        ScenarioError::Kinematics(inner) => kind_of_adapt(inner),
        ScenarioError::Skill(inner) => kind_of_dmp(inner),
        ScenarioError::Log(
            McapLogError::Io { .. } | McapLogError::Mcap { .. } | McapLogError::Read { .. },
        )
        | ScenarioError::Io { .. } => Kind::File,
        ScenarioError::NoConvergence(_) => Kind::Convergence,
        _ => Kind::Perimo,
    }
}

/// The file an error is about, if any (becomes the exception's `path`).
fn path_of(e: &Error) -> Option<&Path> {
    match e {
        Error::Dmp(DmpError::Csv { path, .. })
        | Error::Dmp(DmpError::SkillFile { path, .. })
        | Error::Dmp(DmpError::Io { path, .. })
        | Error::Adapt(AdaptError::Io { path, .. })
        | Error::Sim(SimError::UrdfIo { path, .. })
        | Error::Sim(SimError::UrdfParse { path, .. })
        | Error::Sim(SimError::MissingFrame { path, .. })
        | Error::Scenario(ScenarioError::Io { path, .. })
        | Error::Scenario(ScenarioError::Log(McapLogError::Io { path, .. }))
        | Error::Scenario(ScenarioError::Log(McapLogError::Mcap { path, .. }))
        | Error::Scenario(ScenarioError::Log(McapLogError::Read { path, .. }))
        | Error::Scenario(ScenarioError::Skill(DmpError::Io { path, .. }))
        | Error::Scenario(ScenarioError::Skill(DmpError::SkillFile { path, .. }))
        | Error::File { path, .. } => Some(path),
        _ => None,
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        let (kind, message) = match &e {
            Error::Python(_) => {
                let Error::Python(err) = e else {
                    unreachable!("matched above")
                };
                return err;
            }
            Error::Dmp(inner) => (kind_of_dmp(inner), inner.to_string()),
            Error::Adapt(inner) => (kind_of_adapt(inner), inner.to_string()),
            Error::Sim(inner) => (kind_of_sim(inner), inner.to_string()),
            Error::Scenario(inner) => (kind_of_scenario(inner), inner.to_string()),
            Error::Shape {
                what,
                expected,
                got,
            } => (
                Kind::Shape,
                format!(
                    "`{what}` must have shape {expected}, got {}",
                    shape_str(got)
                ),
            ),
            Error::Param(msg) => (Kind::InvalidParameter, msg.clone()),
            Error::Convergence(msg) => (Kind::Convergence, msg.clone()),
            Error::File { path, reason } => (Kind::File, format!("{}: {reason}", path.display())),
            Error::Panic(msg) => (
                Kind::Internal,
                format!("internal error (a Rust panic, please report it): {msg}"),
            ),
        };
        Python::attach(|py| {
            let Some(exc) = EXCEPTIONS.get(py) else {
                // Cannot happen: the classes are made before any binding runs.
                return PyException::new_err(message);
            };
            let ty = match kind {
                Kind::Perimo => &exc.perimo,
                Kind::InvalidParameter => &exc.invalid_parameter,
                Kind::Shape => &exc.shape,
                Kind::File => &exc.file,
                Kind::Convergence => &exc.convergence,
                Kind::Simulation => &exc.simulation,
                Kind::Internal => &exc.internal,
            };
            let err = PyErr::from_type(ty.bind(py).clone(), message);
            let value = err.value(py);
            let path = path_of(&e).map(|p| p.display().to_string());
            // Attributes are a convenience; failing to set one must not hide the error.
            let _ = value.setattr("path", path);
            if let Error::Adapt(AdaptError::IkNotConverged {
                position_error_m,
                orientation_error_rad,
                iterations,
            }) = &e
            {
                let _ = value.setattr("position_error", *position_error_m);
                let _ = value.setattr("orientation_error", *orientation_error_rad);
                let _ = value.setattr("iterations", *iterations);
            }
            err
        })
    }
}

/// `(3,)`, `(2, 7)`.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Runs `f`, turning a panic into [`Error::Panic`]. Every call into the
/// perimo crates goes through here (directly or via [`detached`]).
pub fn guard<T>(f: impl FnOnce() -> Result<T>) -> Result<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = if let Some(s) = payload.downcast_ref::<&str>() {
                (*s).to_owned()
            } else if let Some(s) = payload.downcast_ref::<String>() {
                s.clone()
            } else {
                "panic with a non-string payload".to_owned()
            };
            Err(Error::Panic(msg))
        }
    }
}

/// Runs `f` with the GIL released (`py.detach`), inside [`guard`]: the
/// batch calls, so other Python threads keep running meanwhile.
pub fn detached<T: Send>(py: Python<'_>, f: impl FnOnce() -> Result<T> + Send) -> Result<T> {
    py.detach(|| guard(f))
}
