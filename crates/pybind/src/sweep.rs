//! Sweeps (`perimo_runtime::sweep`): the grid expanded and checked in Rust,
//! one scenario per call with the GIL released (what `perimo.sweep`'s
//! executor runs), and the table's columns, CSV and output directory, the
//! same as `perimo sweep`'s.

use std::path::PathBuf;

use perimo_runtime::out_dir::OutDir;
use perimo_runtime::sweep::{self, COLUMNS, Grid, Kind, Point, Row};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{count, from_json_value, from_value, path_arg, to_py, to_value};
use crate::error::{Error, Result, detached};

/// A point of `sweep_points` (a dict) as the runtime's.
fn point_of(point: &Bound<'_, PyAny>) -> Result<Point> {
    from_json_value(to_value(point, "point")?, "point")
}

/// A row as a dict, in the columns' order.
fn row_dict<'py>(py: Python<'py>, row: &Row) -> Result<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (c, v) in COLUMNS.iter().zip(row) {
        d.set_item(c.name, from_value(py, v)?)?;
    }
    Ok(d)
}

/// A row dict (as `run_sweep_point` gives it) as the runtime's row.
fn row_of(row: &Bound<'_, PyAny>) -> Result<Row> {
    let d = row
        .cast::<PyDict>()
        .map_err(|_| Error::Param("a row must be a dict of `run_sweep_point`".into()))?;
    COLUMNS
        .iter()
        .map(|c| match d.get_item(c.name)? {
            Some(v) => to_value(&v, c.name),
            None => Err(Error::Param(format!("a row has no `{}` column", c.name))),
        })
        .collect()
}

/// Rows (a list of row dicts) as the runtime's.
fn rows_of(rows: &Bound<'_, PyAny>) -> Result<Vec<Row>> {
    let list = rows
        .cast::<PyList>()
        .map_err(|_| Error::Param("`rows` must be a list of row dicts".into()))?;
    list.iter().map(|r| row_of(&r)).collect()
}

/// The scenarios of `grid`, in grid order (the robot outermost, the seed
/// innermost), each a plain dict an executor can send anywhere. `grid` is a
/// grid file's path (TOML, as `perimo sweep --grid`) or a dict with its
/// keys, `run_wipe`'s arguments `robot`, `surface`, `method`, `force`,
/// `seed` (each one value or a list), `periods`, `coach`, `rate`,
/// `base_link`, `flange_link`, `tool_mount`, `package_dirs`, `control`; each missing
/// key takes `perimo sweep`'s default. Every value is checked here: a bad
/// one raises InvalidParameterError naming the key and the value.
#[pyfunction]
pub fn sweep_points<'py>(py: Python<'py>, grid: &Bound<'py, PyAny>) -> Result<Bound<'py, PyAny>> {
    let g: Grid = if grid.cast::<PyDict>().is_ok() {
        from_json_value(to_value(grid, "grid")?, "grid")?
    } else {
        let path = path_arg(grid, "grid")
            .map_err(|_| Error::Param("`grid` must be a dict or a grid file's path".into()))?;
        let text = std::fs::read_to_string(&path).map_err(|e| Error::File {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        Grid::from_toml(&text).map_err(|reason| Error::File { path, reason })?
    };
    let points = g
        .points()
        .map_err(|e| Error::Param(format!("invalid grid: {e}")))?;
    to_py(py, &points)
}

/// Runs one scenario of `sweep_points` with the GIL released and returns
/// its row: a dict of every column of `sweep_columns()`. A scenario that
/// fails is a row with `status` "error" and its `error`; only a point that
/// is not one raises. (`perimo.run_sweep_point` calls it.)
#[pyfunction]
pub fn _run_sweep_point<'py>(
    py: Python<'py>,
    point: &Bound<'py, PyAny>,
) -> Result<Bound<'py, PyDict>> {
    let p = point_of(point)?;
    let row = detached(py, move || Ok(sweep::run_point(&p, None)))?;
    row_dict(py, &row)
}

/// The table's columns: (name, kind, timing), kind "int", "float" or
/// "str"; `timing` marks those that measure the machine (wall and step
/// times, deadline misses) and differ between runs of the same grid.
#[pyfunction]
pub fn sweep_columns() -> Vec<(&'static str, &'static str, bool)> {
    COLUMNS
        .iter()
        .map(|c| {
            let kind = match c.kind {
                Kind::Int => "int",
                Kind::Float => "float",
                Kind::Text => "str",
            };
            (c.name, kind, c.timing)
        })
        .collect()
}

/// The row of a scenario that could not be run (its executor failed).
#[pyfunction]
pub fn _sweep_failed_row<'py>(
    py: Python<'py>,
    point: &Bound<'py, PyAny>,
    error: &str,
) -> Result<Bound<'py, PyDict>> {
    row_dict(py, &sweep::failed_row(&point_of(point)?, error))
}

/// The progress line of a finished row (as `perimo sweep` prints it).
#[pyfunction]
pub fn _sweep_progress(done: i128, total: i128, row: &Bound<'_, PyAny>) -> Result<String> {
    Ok(sweep::progress_line(
        count(done, "done")?,
        count(total, "total")?,
        &row_of(row)?,
    ))
}

/// A sweep's output directory, held (locked) from before the first
/// scenario until `close()`: refused, as `perimo sweep --out`, if another
/// process holds it or it holds an earlier run, unless `overwrite`.
#[pyclass(module = "perimo._core", name = "_SweepOut")]
pub struct PySweepOut {
    held: Option<OutDir>,
}

#[pymethods]
impl PySweepOut {
    #[new]
    fn new(
        py: Python<'_>,
        #[pyo3(from_py_with = crate::convert::arg::path::path)] path: PathBuf,
        #[pyo3(from_py_with = crate::convert::arg::flag::overwrite)] overwrite: bool,
    ) -> Result<Self> {
        let held = detached(py, move || {
            Ok(OutDir::claim(
                &path,
                overwrite,
                "pass overwrite=True",
                "perimo.sweep",
            )?)
        })?;
        Ok(Self { held: Some(held) })
    }

    /// Writes `rows` as the CSV table; returns its path.
    fn write_csv(&self, rows: &Bound<'_, PyAny>) -> Result<String> {
        let dir = self
            .held
            .as_ref()
            .ok_or_else(|| Error::Param("the sweep's directory was closed".into()))?;
        let path = dir.path().join(sweep::CSV_FILE);
        let text = sweep::to_csv(&rows_of(rows)?);
        std::fs::write(&path, text).map_err(|e| Error::File {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        Ok(path.display().to_string())
    }

    /// Releases the directory.
    fn close(&mut self) {
        self.held = None;
    }
}
