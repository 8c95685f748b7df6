//! numpy arrays in and out, and Python values to and from the crates' serde types.
//!
//! Inputs: anything `numpy.asarray` makes a real array of (ndarray of any real
//! dtype, list, tuple, scalar) is converted to a C-contiguous float64 array
//! and copied, in logical (row-major) order whatever the memory layout
//! (C- or F-contiguous, strided, a transposed or fancy-indexed view), so a batch call can release the GIL without another thread
//! changing the data under it. Complex, object and string arrays are
//! rejected. Shapes are checked here, with the argument's name in the error.
//! Outputs: new, writeable float64 arrays.

use numpy::ndarray::{Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde::Serialize;
use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::error::{Error, Result};

/// An input array, copied into row-major float64 storage.
pub struct Array {
    pub data: Vec<f64>,
    pub shape: Vec<usize>,
}

/// Converts `obj` to a float64 array.
pub fn array(obj: &Bound<'_, PyAny>, what: &str) -> Result<Array> {
    let py = obj.py();
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        let ro = a
            .try_readonly()
            .map_err(|e| Error::Param(format!("`{what}`: {e}")))?;
        let shape = ro.shape().to_vec();
        // `as_slice` is memory order: right only for a C-contiguous array
        // (an F-contiguous one is contiguous too, and its memory order is
        // column-major). Anything else is read element by element in
        // logical (C) order.
        let data = if ro.is_c_contiguous() {
            ro.as_slice()
                .map_err(|e| Error::Param(format!("`{what}`: {e}")))?
                .to_vec()
        } else {
            ro.as_array().iter().copied().collect()
        };
        return Ok(Array { data, shape });
    }
    let np = py.import("numpy")?;
    if obj.is_instance(&np.getattr("ndarray")?)? {
        let kind: String = obj.getattr("dtype")?.getattr("kind")?.extract()?;
        if !matches!(kind.as_str(), "b" | "i" | "u" | "f") {
            let dtype = obj.getattr("dtype")?.str()?.to_string();
            return Err(Error::Param(format!(
                "`{what}` must be a real (float64) array, got dtype {dtype}"
            )));
        }
    }
    let converted = np
        .getattr("ascontiguousarray")?
        .call1((obj, np.getattr("float64")?))
        .map_err(|e| {
            Error::Param(format!(
                "`{what}` must be a float64 array-like, got {}: {e}",
                obj.get_type()
                    .name()
                    .map_or_else(|_| "?".to_owned(), |n| n.to_string())
            ))
        })?;
    let a = converted
        .cast::<PyArrayDyn<f64>>()
        .map_err(|e| Error::Param(format!("`{what}`: {e}")))?;
    let ro = a
        .try_readonly()
        .map_err(|e| Error::Param(format!("`{what}`: {e}")))?;
    let shape = ro.shape().to_vec();
    let data = ro.as_array().iter().copied().collect();
    Ok(Array { data, shape })
}

/// A non-negative integer argument (a size, a count, an index, a seed).
/// The bindings take such arguments from Python as `i128` and convert them
/// here, so that a negative (or too large) value raises
/// `InvalidParameterError` naming the argument; a `usize` parameter would
/// make pyo3 raise `OverflowError`, which is no `PerimoError`.
pub fn count<T: TryFrom<i128>>(v: i128, what: &str) -> Result<T> {
    T::try_from(v).map_err(|_| {
        if v < 0 {
            Error::Param(format!("`{what}` must be a non-negative integer, got {v}"))
        } else {
            Error::Param(format!("`{what}` is too large: {v}"))
        }
    })
}

/// Checks that every value is finite, naming `what`: batch calls check
/// their whole input first, so a bad sample changes nothing.
pub fn all_finite(values: &[f64], what: &str) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(Error::Param(format!(
            "non-finite value in `{what}` (flat index {i}: {})",
            values[i]
        ))),
        None => Ok(()),
    }
}

/// A vector of exactly `len` entries, shape `(len,)`.
pub fn vector(obj: &Bound<'_, PyAny>, what: &str, len: usize) -> Result<Vec<f64>> {
    let a = array(obj, what)?;
    if a.shape != [len] {
        return Err(Error::Shape {
            what: what.to_owned(),
            expected: format!("({len},)"),
            got: a.shape,
        });
    }
    Ok(a.data)
}

/// A fixed-size vector, shape `(N,)`.
pub fn fixed<const N: usize>(obj: &Bound<'_, PyAny>, what: &str) -> Result<[f64; N]> {
    let v = vector(obj, what, N)?;
    let mut out = [0.0; N];
    out.copy_from_slice(&v);
    Ok(out)
}

/// A 1-D vector of any length.
pub fn any_vector(obj: &Bound<'_, PyAny>, what: &str) -> Result<Vec<f64>> {
    let a = array(obj, what)?;
    if a.shape.len() != 1 {
        return Err(Error::Shape {
            what: what.to_owned(),
            expected: "(N,)".to_owned(),
            got: a.shape,
        });
    }
    Ok(a.data)
}

/// A 2-D array with `cols` columns (any number of rows): `(data, rows)`.
pub fn matrix(obj: &Bound<'_, PyAny>, what: &str, cols: usize) -> Result<(Vec<f64>, usize)> {
    let a = array(obj, what)?;
    match a.shape[..] {
        [rows, c] if c == cols => Ok((a.data, rows)),
        _ => Err(Error::Shape {
            what: what.to_owned(),
            expected: format!("(N, {cols})"),
            got: a.shape,
        }),
    }
}

/// A `(rows, cols)` array, or a `(cols,)` vector repeated `rows` times.
pub fn rows_or_broadcast(
    obj: &Bound<'_, PyAny>,
    what: &str,
    rows: usize,
    cols: usize,
) -> Result<Vec<f64>> {
    let a = array(obj, what)?;
    if a.shape == [cols] {
        return Ok(a.data.repeat(rows));
    }
    if a.shape == [rows, cols] {
        return Ok(a.data);
    }
    Err(Error::Shape {
        what: what.to_owned(),
        expected: format!("({cols},) or ({rows}, {cols})"),
        got: a.shape,
    })
}

/// `(dof,)` or `(N, dof)`: the rows, and whether the input was 1-D.
pub fn vector_or_rows(a: &Array, what: &str, dof: usize) -> Result<(usize, bool)> {
    match a.shape[..] {
        [d] if d == dof => Ok((1, true)),
        [n, d] if d == dof => Ok((n, false)),
        _ => Err(Error::Shape {
            what: what.to_owned(),
            expected: format!("({dof},) or (N, {dof})"),
            got: a.shape.clone(),
        }),
    }
}

/// A result of the input's shape: `(dof,)` or `(N, dof)`.
pub fn out_like<'py>(
    py: Python<'py>,
    v: Vec<f64>,
    n: usize,
    dof: usize,
    one: bool,
) -> Bound<'py, PyAny> {
    if one {
        out1(py, &v).into_any()
    } else {
        out2(py, v, n, dof).into_any()
    }
}

/// A new 1-D array.
pub fn out1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A new `(rows, cols)` array from row-major data.
pub fn out2<'py>(
    py: Python<'py>,
    v: Vec<f64>,
    rows: usize,
    cols: usize,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec((rows, cols), v)
        .expect("callers pass rows * cols values")
        .into_pyarray(py)
}

/// A new `(a, b, c)` array from row-major data.
pub fn out3<'py>(
    py: Python<'py>,
    v: Vec<f64>,
    shape: (usize, usize, usize),
) -> Bound<'py, PyArray3<f64>> {
    Array3::from_shape_vec(shape, v)
        .expect("callers pass a * b * c values")
        .into_pyarray(py)
}

/// A float as Python prints it (`5.0`, not Rust's `5`).
pub fn f(v: f64) -> String {
    if v.is_finite() && v.fract() == 0.0 && v.abs() < 1e16 {
        format!("{v:.1}")
    } else if v.is_nan() {
        "nan".to_owned()
    } else if v.is_infinite() {
        if v > 0.0 {
            "inf".to_owned()
        } else {
            "-inf".to_owned()
        }
    } else {
        format!("{v}")
    }
}

/// A list of floats as Python prints it.
pub fn fl(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter().map(|x| f(*x)).collect::<Vec<_>>().join(", ")
    )
}

/// The Python `repr` of a serde value (dicts, lists), for `__repr__`.
pub fn py_repr<T: Serialize>(py: Python<'_>, value: &T) -> String {
    to_py(py, value)
        .ok()
        .and_then(|v| v.repr().ok().map(|r| r.to_string()))
        .unwrap_or_else(|| "?".to_owned())
}

/// A Python value (dict, list, number, string, bool, None, numpy array or
/// scalar) as JSON.
pub fn to_value(obj: &Bound<'_, PyAny>, what: &str) -> Result<Value> {
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if let Ok(i) = obj.cast::<PyInt>() {
        if let Ok(v) = i.extract::<i64>() {
            return Ok(Value::from(v));
        }
        let v: u64 = i
            .extract()
            .map_err(|_| Error::Param(format!("`{what}`: integer out of range")))?;
        return Ok(Value::from(v));
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        return float_value(f.value(), what);
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.extract::<String>()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut map = serde_json::Map::new();
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| Error::Param(format!("`{what}`: dictionary keys must be strings")))?;
            let value = to_value(&v, &key)?;
            map.insert(key, value);
        }
        return Ok(Value::Object(map));
    }
    if obj.cast::<PyList>().is_ok() || obj.cast::<PyTuple>().is_ok() {
        let mut items = Vec::new();
        for item in obj.try_iter()? {
            items.push(to_value(&item?, what)?);
        }
        return Ok(Value::Array(items));
    }
    // numpy arrays and scalars: through `tolist()` / `item()`.
    if obj.hasattr("tolist")? {
        return to_value(&obj.call_method0("tolist")?, what);
    }
    if let Ok(v) = obj.extract::<f64>() {
        return float_value(v, what);
    }
    Err(Error::Param(format!(
        "`{what}`: cannot use a value of type {}",
        obj.get_type()
            .name()
            .map_or_else(|_| "?".to_owned(), |n| n.to_string())
    )))
}

fn float_value(v: f64, what: &str) -> Result<Value> {
    serde_json::Number::from_f64(v)
        .map(Value::Number)
        .ok_or_else(|| Error::Param(format!("`{what}` must be finite, got {v}")))
}

/// JSON as a Python value (objects become dicts, arrays lists).
pub fn from_value<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(from_value(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, item) in map {
                dict.set_item(k, from_value(py, item)?)?;
            }
            dict.into_any()
        }
    })
}

/// A serde value as a Python dict (or list, number, string).
pub fn to_py<'py, T: Serialize>(py: Python<'py>, value: &T) -> Result<Bound<'py, PyAny>> {
    let v = serde_json::to_value(value)
        .map_err(|e| Error::Param(format!("cannot convert to Python: {e}")))?;
    Ok(from_value(py, &v)?)
}

/// Deserialises a serde type from JSON, naming `what` in the error.
pub fn from_json_value<T: DeserializeOwned>(v: Value, what: &str) -> Result<T> {
    serde_json::from_value(v).map_err(|e| Error::Param(format!("invalid {what}: {e}")))
}

/// Overlays `overrides` onto `base` (objects merge key by key, recursively).
pub fn merge(base: &mut Value, overrides: Value) {
    match (base, overrides) {
        (Value::Object(b), Value::Object(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(slot @ Value::Object(_)) if v.is_object() => merge(slot, v),
                    _ => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, o) => *b = o,
    }
}

/// `base` (a serde default) with the keyword arguments `kwargs` overlaid,
/// deserialised: unknown names and wrong types are named in the error.
pub fn config_from_kwargs<T: Serialize + DeserializeOwned>(
    base: &T,
    kwargs: Option<&Bound<'_, PyDict>>,
    what: &str,
) -> Result<T> {
    let mut v = serde_json::to_value(base)
        .map_err(|e| Error::Param(format!("cannot convert {what}: {e}")))?;
    let Some(kwargs) = kwargs else {
        return from_json_value(v, what);
    };
    let overrides = to_value(kwargs.as_any(), what)?;
    if let (Some(b), Some(o)) = (v.as_object(), overrides.as_object())
        && let Some(k) = o.keys().find(|k| !b.contains_key(*k))
    {
        let known: Vec<&str> = b.keys().map(String::as_str).collect();
        return Err(Error::Param(format!(
            "invalid {what}: unknown field `{k}`, expected one of {}",
            known.join(", ")
        )));
    }
    let base = v.clone();
    merge(&mut v, overrides.clone());
    serde_json::from_value(v).map_err(|e| {
        // serde does not say which field had the wrong type: find the
        // argument that breaks it on its own and name it.
        let culprit = overrides.as_object().and_then(|o| {
            o.iter().find_map(|(k, val)| {
                let mut one = base.clone();
                merge(&mut one, serde_json::json!({ k.clone(): val.clone() }));
                serde_json::from_value::<T>(one).err().map(|_| k.clone())
            })
        });
        match culprit {
            Some(k) => Error::Param(format!("invalid {what}: `{k}`: {e}")),
            None => Error::Param(format!("invalid {what}: {e}")),
        }
    })
}

// ---------------------------------------------------------------------------
// Scalar arguments: `#[pyo3(from_py_with = ...)]` converters
// ---------------------------------------------------------------------------

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "?".to_owned(), |n| n.to_string())
}

/// A Python int (or anything with `__index__`: numpy integers), as `i128`;
/// a float (even `25.0`), a string or None is an `InvalidParameterError`
/// naming `what`. The range is checked by [`count`].
pub fn int_arg(obj: &Bound<'_, PyAny>, what: &str) -> Result<i128> {
    if obj.cast::<PyFloat>().is_ok() {
        return Err(Error::Param(format!(
            "`{what}` must be an integer, got float {}",
            obj.repr()
                .map_or_else(|_| "?".to_owned(), |r| r.to_string())
        )));
    }
    obj.extract::<i128>().map_err(|_| {
        Error::Param(format!(
            "`{what}` must be an integer, got {}",
            type_name(obj)
        ))
    })
}

/// A real number (a Python int or float, a numpy scalar); anything else is
/// an `InvalidParameterError` naming `what`. Finiteness is checked by the
/// callee.
pub fn float_arg(obj: &Bound<'_, PyAny>, what: &str) -> Result<f64> {
    if obj.cast::<PyString>().is_ok() || obj.is_none() {
        return Err(Error::Param(format!(
            "`{what}` must be a real number, got {}",
            type_name(obj)
        )));
    }
    obj.extract::<f64>().map_err(|_| {
        Error::Param(format!(
            "`{what}` must be a real number, got {}",
            type_name(obj)
        ))
    })
}

/// A bool (Python or numpy); anything else is an `InvalidParameterError`.
pub fn bool_arg(obj: &Bound<'_, PyAny>, what: &str) -> Result<bool> {
    obj.extract::<bool>()
        .map_err(|_| Error::Param(format!("`{what}` must be a bool, got {}", type_name(obj))))
}

/// A string; anything else is an `InvalidParameterError`.
pub fn str_arg(obj: &Bound<'_, PyAny>, what: &str) -> Result<String> {
    obj.extract::<String>()
        .map_err(|_| Error::Param(format!("`{what}` must be a str, got {}", type_name(obj))))
}

/// A file path (str or `os.PathLike`); anything else is an
/// `InvalidParameterError`.
pub fn path_arg(obj: &Bound<'_, PyAny>, what: &str) -> Result<std::path::PathBuf> {
    obj.extract::<std::path::PathBuf>().map_err(|_| {
        Error::Param(format!(
            "`{what}` must be a path (str or os.PathLike), got {}",
            type_name(obj)
        ))
    })
}

/// An optional path: None stays None.
pub fn opt_path_arg(obj: &Bound<'_, PyAny>, what: &str) -> Result<Option<std::path::PathBuf>> {
    if obj.is_none() {
        return Ok(None);
    }
    path_arg(obj, what).map(Some)
}

/// Two real numbers (a tuple, a list or an array of shape (2,)).
pub fn pair_arg(obj: &Bound<'_, PyAny>, what: &str) -> Result<[f64; 2]> {
    fixed::<2>(obj, what)
}

/// Three real numbers (a tuple, a list or an array of shape (3,)).
pub fn triple_arg(obj: &Bound<'_, PyAny>, what: &str) -> Result<[f64; 3]> {
    fixed::<3>(obj, what)
}

/// An instance of the perimo class `T` (its Python name `class`); anything
/// else is an `InvalidParameterError` naming `what` and the class.
pub fn instance<'py, T: pyo3::PyClass>(
    obj: &Bound<'py, PyAny>,
    what: &str,
    class: &str,
) -> Result<PyRef<'py, T>> {
    let bound = obj.cast::<T>().map_err(|_| {
        Error::Param(format!(
            "`{what}` must be a perimo.{class}, got {}",
            type_name(obj)
        ))
    })?;
    bound
        .try_borrow()
        .map_err(|e| Error::Param(format!("`{what}`: {e}")))
}

/// An optional string: None stays None.
pub fn opt_str_arg(obj: &Bound<'_, PyAny>, what: &str) -> Result<Option<String>> {
    if obj.is_none() {
        return Ok(None);
    }
    str_arg(obj, what).map(Some)
}

/// One converter per argument name, so the error names the argument:
/// `#[pyo3(from_py_with = crate::convert::arg::float::dt)] dt: f64`.
macro_rules! converters {
    ($conv:ident -> $t:ty: $($name:ident),* $(,)?) => {
        $(
            #[allow(dead_code)]
            pub fn $name(obj: &pyo3::Bound<'_, pyo3::PyAny>) -> pyo3::PyResult<$t> {
                Ok(super::super::$conv(obj, stringify!($name))?)
            }
        )*
    };
}

/// The converters, by kind and argument name.
pub mod arg {
    /// Real numbers.
    pub mod float {
        converters!(float_arg -> f64:
            dt, y_demo, y, yd, ydd, e, phase, damping, frequency_hz, frequency_rad_s,
            dt_s, run_t, max_step_s,
            // The simulator, the surfaces and the people (sim.rs, people.rs).
            height, angle_x_rad, angle_y_rad, radius, top_height, axis_yaw_rad,
            step_height, edge_x, amplitude, period_s, x, t, rate_hz, damping_ratio,
            frequency_drift, drift_period_s, noise_std_m, sample_rate_hz, duration_s, move_s,
            // The scenarios (controller.rs).
            force, rate, saw_amplitude, k_env, force_noise_std, force_modulation);
    }
    /// Integers (sizes, counts, indices: checked by `count`).
    pub mod int {
        converters!(int_arg -> i128:
            dof, n_kernels, n_dims, steps, periods, samples, settle_periods,
            substeps, solver_iterations, seed, first_period, last_period);
    }
    /// Pairs of real numbers.
    pub mod pair {
        converters!(pair_arg -> [f64; 2]: center, amplitude);
    }
    /// Triples of real numbers.
    pub mod triple {
        converters!(triple_arg -> [f64; 3]: center);
    }
    /// Bools.
    pub mod flag {
        converters!(bool_arg -> bool: immediate, feedback, learning, allow_foreign_skill, overwrite,
            wall_clock, restore_after_coaching);
    }
    /// Strings.
    pub mod text {
        converters!(str_arg -> String: method, base_link, tip_link, xml, text,
            robot, surface, coach, pattern);
    }
    /// Paths.
    pub mod path {
        converters!(path_arg -> std::path::PathBuf: path, urdf_path);
    }
    /// Optional strings (None stays None).
    pub mod opt_text {
        converters!(opt_str_arg -> Option<String>: method);
    }
    /// Instances of perimo's classes, by argument name.
    pub mod class {
        use crate::coaching::{PyGestureConfig, PyGestureFrame};
        use crate::dmp::PyDmp;
        use crate::kinematics::PyKinematics;
        use crate::sim::PySurface;
        use pyo3::prelude::*;

        macro_rules! classes {
            ($($name:ident: $t:ty = $class:literal),* $(,)?) => {
                $(
                    pub fn $name<'py>(obj: &Bound<'py, PyAny>) -> PyResult<PyRef<'py, $t>> {
                        Ok(super::super::instance::<$t>(obj, stringify!($name), $class)?)
                    }
                )*
            };
        }
        classes!(
            surface: PySurface = "Surface",
            config: PyGestureConfig = "GestureConfig",
            frame: PyGestureFrame = "GestureFrame",
            kinematics: PyKinematics = "Kinematics",
            dmp: PyDmp = "PeriodicDmp",
        );

        /// An optional `Surface` (None stays None).
        pub fn opt_surface<'py>(
            obj: &Bound<'py, PyAny>,
        ) -> PyResult<Option<PyRef<'py, PySurface>>> {
            if obj.is_none() {
                return Ok(None);
            }
            surface(obj).map(Some)
        }
    }
    /// Optional paths (None stays None).
    pub mod opt_path {
        converters!(opt_path_arg -> Option<std::path::PathBuf>: urdf_path, out_dir);
    }
}
