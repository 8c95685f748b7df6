//! Python bindings of perimo: the `perimo._core` extension module, packaged
//! by maturin with the pure-Python package in `python/perimo` (see the root
//! `pyproject.toml`; the stubs are `python/perimo/_core.pyi`).
//!
//! - numpy in and out: inputs are converted to float64 and their shapes
//!   checked, naming the argument (`convert.rs`); outputs are new float64 arrays.
//!   An input is read in logical (row-major) order whatever its memory layout
//!   (Fortran order, strides, transposed and fancy-indexed views).
//! - Scalar arguments (numbers, ints, bools, paths) go through the
//!   `from_py_with` converters of `convert::arg`: a wrong type (`n_kernels=25.0`,
//!   a string for `dt`) is an `InvalidParameterError` naming the argument,
//!   not pyo3's bare `TypeError`.
//! - Frequencies carry their unit in their Python name (`frequency_rad_s`,
//!   `frequency_hz`, the oscillator's `initial_frequency_rad_s`, ...).
//! - Per-step calls (`step`, `update`, ...) for interactive use; batch calls
//!   (`rollout`, `fit`, `learn`, `run_*`, `learn_offline`, `run_wipe`,
//!   `run_fig2`, `read_log`) run in Rust with the GIL released.
//! - Sizes, counts and seeds are taken as Python ints and checked here
//!   (`convert::count`): a negative one is an `InvalidParameterError`
//!   naming the argument, not pyo3's `OverflowError`.
//! - Modules: `dmp.rs` (perimo-dmp), `adapt.rs` (force adaptation),
//!   `coaching.rs` (the coaching laws), `kinematics.rs`, `sim.rs`
//!   (perimo-sim), `controller.rs` (the root package: `run_wipe`, the
//!   Fig. 2 experiment, the MCAP log reader), `sweep.rs` (a grid of
//!   scenarios, one per call with the GIL released).
//! - One exception tree under `perimo.PerimoError` and one mapping from the
//!   crates' errors (`error.rs`); every call into the crates runs inside
//!   `catch_unwind`, so no panic reaches Python as `PanicException`.
//! - Threads: a batch call holds its object (pyo3's borrow flag) while the
//!   GIL is released; another thread that touches the same object meanwhile
//!   gets pyo3's `RuntimeError` ("already mutably borrowed") at once, never
//!   a data race or a deadlock. Different objects run in parallel.
//! - Configuration keyword arguments are the fields of the crates' config
//!   structs (serde names, the paper's words); `.config` returns them.

mod adapt;
mod coaching;
mod controller;
mod convert;
mod dmp;
mod error;
mod kinematics;
mod people;
mod sim;
mod sweep;

use pyo3::prelude::*;

/// Panics inside the boundary guard: the test suite checks that this arrives
/// as `InternalError`, not as pyo3's `PanicException`. Not public API.
#[pyfunction]
fn _panic_for_tests() -> error::Result<()> {
    error::guard(|| -> error::Result<()> { panic!("deliberate panic for the test suite") })
}

/// The perimo extension module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    error::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SKILL_FORMAT", perimo_dmp::SKILL_FORMAT)?;
    m.add("SKILL_VERSION", perimo_dmp::SKILL_VERSION)?;

    // perimo-dmp (§2)
    m.add_class::<dmp::PyOscillator>()?;
    m.add_class::<dmp::PyDmp>()?;
    m.add_class::<dmp::PyIlwr>()?;
    m.add_class::<dmp::PyLearner>()?;
    m.add_class::<dmp::PyLearnReport>()?;
    m.add_class::<dmp::PySkill>()?;
    m.add_function(wrap_pyfunction!(dmp::py_learn_offline, m)?)?;
    m.add_function(wrap_pyfunction!(dmp::read_demonstration_csv, m)?)?;
    // setattr, not add_function: kept out of `__all__` and the stubs.
    m.setattr("_panic_for_tests", wrap_pyfunction!(_panic_for_tests, m)?)?;

    // perimo-adapt: kinematics (eq. (37)).
    m.add_class::<kinematics::PyKinematics>()?;
    // perimo-adapt: the three force adaptation laws (Table 1), the coaching
    // laws (§4: eqs. (25)-(37)) and the Fig. 2 experiment.
    m.add_class::<adapt::PyForceAdaptation>()?;
    m.add_class::<coaching::PyForceCoaching>()?;
    m.add_class::<coaching::PyPositionErrorCoaching>()?;
    m.add_class::<coaching::PyMarkerField>()?;
    m.add_class::<coaching::PyGestureKind>()?;
    m.add_class::<coaching::PyHand>()?;
    m.add_class::<coaching::PyGestureFrame>()?;
    m.add_class::<coaching::PyGestureConfig>()?;
    m.add_class::<coaching::PyGestureCoupling>()?;
    m.add_class::<coaching::PyJointSpaceMap>()?;
    m.add_function(wrap_pyfunction!(coaching::gesture_coupling, m)?)?;
    m.add_function(wrap_pyfunction!(coaching::apply_coaching, m)?)?;
    m.add_function(wrap_pyfunction!(controller::run_fig2, m)?)?;

    // perimo-sim
    m.add_class::<sim::PySurface>()?;
    m.add_class::<sim::PyRobotState>()?;
    m.add_class::<sim::PyWorld>()?;
    m.add_class::<people::PyDemonstrator>()?;
    m.add_class::<people::PyPushCoach>()?;
    m.add_class::<people::PyGestureCoach>()?;
    m.add_function(wrap_pyfunction!(sim::robot_urdf_path, m)?)?;
    m.setattr("_embedded_urdf", wrap_pyfunction!(sim::_embedded_urdf, m)?)?;

    // The root package: the `perimo wipe` scenario and its MCAP logs.
    m.add_class::<controller::PyWipeResult>()?;
    m.add_function(wrap_pyfunction!(controller::run_wipe, m)?)?;
    m.add_function(wrap_pyfunction!(controller::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(controller::robot_names, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_points, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_columns, m)?)?;
    // The pieces of `perimo.sweep` (python/perimo/_sweep.py), kept out of
    // `__all__`: `perimo.run_sweep_point` is that module's (picklable) function.
    m.setattr(
        "_run_sweep_point",
        wrap_pyfunction!(sweep::_run_sweep_point, m)?,
    )?;
    m.setattr(
        "_sweep_failed_row",
        wrap_pyfunction!(sweep::_sweep_failed_row, m)?,
    )?;
    m.setattr(
        "_sweep_progress",
        wrap_pyfunction!(sweep::_sweep_progress, m)?,
    )?;
    m.setattr("_SweepOut", m.py().get_type::<sweep::PySweepOut>())?;
    m.add(
        "PHASE_NAMES",
        pyo3::types::PyTuple::new(m.py(), controller::phase_names())?,
    )?;
    Ok(())
}
