//! Argument conversion and error mapping.

use numpy::ndarray::{Array2, ArrayView2};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyByteArray, PyBytes, PyComplex, PyFloat, PyInt, PySequence, PyString};
use tofly_core::{Error, Vec3};

pyo3::import_exception!(tofly.errors, InvalidInputError);
pyo3::import_exception!(tofly.errors, InfeasibleError);
pyo3::import_exception!(tofly.errors, SolverError);
pyo3::import_exception!(tofly.errors, PrecisionError);

/// Gravity when a caller gives none (m/s²): standard gravity along −z, the ENU convention.
/// The one home of this default: Python's `tofly.defaults.GRAVITY` reads it as
/// `tofly._core.DEFAULT_GRAVITY`.
pub const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// `gravity`, or [`DEFAULT_GRAVITY`] if the caller gave none.
pub fn gravity_or_default(gravity: Option<&Bound<'_, PyAny>>) -> PyResult<Vec3> {
    match gravity {
        Some(g) => vec3(g, "gravity"),
        None => Ok(Vec3::from(DEFAULT_GRAVITY)),
    }
}

/// Maps a core error to its Python exception.
pub fn to_py_err(e: Error) -> PyErr {
    match e {
        Error::InvalidInput(m) => InvalidInputError::new_err(m),
        Error::Infeasible(m) => InfeasibleError::new_err(m),
        Error::Solver(m) => SolverError::new_err(m),
        Error::Precision(m) => PrecisionError::new_err(m),
    }
}

/// `repr(obj)`, for error messages.
pub fn repr(obj: &Bound<'_, PyAny>) -> String {
    obj.repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// The numpy dtype kind (`'f'`, `'i'`, `'c'`, `'b'`, …) of an array or numpy scalar.
fn dtype_kind(obj: &Bound<'_, PyAny>) -> Option<char> {
    let dtype = obj.getattr(intern!(obj.py(), "dtype")).ok()?;
    dtype
        .getattr(intern!(obj.py(), "kind"))
        .ok()?
        .extract()
        .ok()
}

/// Whether a numpy dtype kind holds real numbers: floats and (unsigned) integers, not
/// booleans, complex numbers, strings or objects.
fn real_kind(kind: char) -> bool {
    matches!(kind, 'f' | 'i' | 'u')
}

/// A real number. Booleans (`True` is not 1.0 m/s²) and complex numbers (their imaginary
/// part would be dropped) are refused, as is anything that is not a number.
pub fn real(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    as_real(obj).ok_or_else(|| {
        InvalidInputError::new_err(format!("{name} must be a real number, got {}", repr(obj)))
    })
}

/// `obj` as an `f64` if it is a real number, else `None`, without building an error: for
/// callers that try another form next (formatting `repr` of a large array for an error that
/// is then dropped cost ~140 µs a call).
fn as_real(obj: &Bound<'_, PyAny>) -> Option<f64> {
    // Python floats and ints, the common case, without a dtype lookup.
    let plain = obj.is_exact_instance_of::<PyFloat>() || obj.is_exact_instance_of::<PyInt>();
    if !plain
        && (obj.is_instance_of::<PyBool>()
            || obj.is_instance_of::<PyComplex>()
            || dtype_kind(obj).is_some_and(|k| !real_kind(k))
            || obj.cast::<PyUntypedArray>().is_ok_and(|a| a.ndim() > 0))
    {
        return None;
    }
    obj.extract::<f64>().ok()
}

/// A 3-vector from any sequence of three real numbers; the error names the argument.
pub fn vec3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec3> {
    // A float64 array of 3 is read directly: the sequence protocol would make a Python
    // float of each element (~0.1 µs apiece on a microsecond solve).
    if let Ok(a) = obj.extract::<numpy::PyReadonlyArray1<'_, f64>>() {
        let v = a.as_array();
        if v.len() == 3 {
            return Ok(Vec3::new(v[0], v[1], v[2]));
        }
    }
    let wrong = || {
        InvalidInputError::new_err(format!(
            "{name} must be a sequence of 3 real numbers, got {}",
            repr(obj)
        ))
    };
    // A sequence proper: not text or bytes (sequences of characters and small ints), nor a
    // mapping that happens to have the keys 0, 1, 2.
    if obj.is_instance_of::<PyString>()
        || obj.is_instance_of::<PyBytes>()
        || obj.is_instance_of::<PyByteArray>()
        || match dtype_kind(obj) {
            Some(kind) => !real_kind(kind),
            None => obj.cast::<PySequence>().is_err(),
        }
    {
        return Err(wrong());
    }
    if obj.len().ok() != Some(3) {
        return Err(wrong());
    }
    let mut v = Vec3::zeros();
    for (i, x) in v.iter_mut().enumerate() {
        let item = obj.get_item(i).map_err(|_| wrong())?;
        *x = real(&item, name).map_err(|_| wrong())?;
    }
    Ok(v)
}

/// `numpy.asarray(obj)` if it holds real numbers (floats or integers), else `None`: numpy
/// itself would turn complex numbers into floats with only a warning, and `True` into 1.
pub fn real_array<'py>(obj: &Bound<'py, PyAny>) -> Option<Bound<'py, PyAny>> {
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
        return None;
    }
    let py = obj.py();
    let arr = py
        .import(intern!(py, "numpy"))
        .ok()?
        .call_method1(intern!(py, "asarray"), (obj,))
        .ok()?;
    dtype_kind(&arr).is_some_and(real_kind).then_some(arr)
}

/// Most times per sampling call (as `tofly.plan.MAX_SAMPLES`): the (N, 3) results of 10^7
/// times take about a gigabyte.
pub const MAX_TIMES: usize = 10_000_000;

/// Times from a real number or a 1-D array-like of them, all finite.
pub fn times(obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let wrong = || {
        InvalidInputError::new_err(format!(
            "times must be a real number or a 1-D array of real numbers, got {}",
            repr(obj)
        ))
    };
    let values: Vec<f64> = if let Some(t) = as_real(obj) {
        vec![t]
    } else {
        if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
            return Err(wrong());
        }
        let arr = real_array(obj).ok_or_else(wrong)?;
        let arr: PyArrayLike1<'_, f64, AllowTypeChange> = arr.extract().map_err(|_| wrong())?;
        arr.as_array().to_vec()
    };
    if values.len() > MAX_TIMES {
        return Err(InvalidInputError::new_err(format!(
            "{} times, more than the limit of {MAX_TIMES} per call: sample a longer series in slices",
            values.len()
        )));
    }
    if let Some(bad) = values.iter().find(|t| !t.is_finite()) {
        return Err(InvalidInputError::new_err(format!(
            "times must be finite, got {bad}"
        )));
    }
    Ok(values)
}

/// A 2-D array-like of real numbers, for an argument of shape `(dim, 3)` (`dim` names the
/// number of rows in the message: "B" for a batch, "N" for waypoints). Its shape is checked
/// by [`check_rows3`].
pub fn real_rows<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    dim: &str,
) -> PyResult<PyArrayLike2<'py, f64, AllowTypeChange>> {
    let wrong =
        || InvalidInputError::new_err(format!("{name} must be a ({dim}, 3) array of real numbers"));
    real_array(obj)
        .ok_or_else(wrong)?
        .extract()
        .map_err(|_| wrong())
}

/// Checks that `a` has shape `(rows, 3)`, or `(dim, 3)` for any number of rows.
pub fn check_rows3(
    a: &PyArrayLike2<'_, f64, AllowTypeChange>,
    name: &str,
    dim: &str,
    rows: Option<usize>,
) -> PyResult<()> {
    let shape = a.shape();
    let fits = match rows {
        Some(b) => shape == [b, 3],
        None => shape[1] == 3,
    };
    if fits {
        return Ok(());
    }
    let want = rows.map_or_else(|| dim.to_string(), |b| b.to_string());
    Err(InvalidInputError::new_err(format!(
        "{name} must have shape ({want}, 3), got {shape:?}"
    )))
}

/// Row `i` of an (N, 3) array.
pub fn row(a: &ArrayView2<'_, f64>, i: usize) -> Vec3 {
    Vec3::new(a[[i, 0]], a[[i, 1]], a[[i, 2]])
}

/// An (N, 3) array-like of finite real numbers as N vectors.
pub fn vec3_rows(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<Vec3>> {
    let a = real_rows(obj, name, "N")?;
    check_rows3(&a, name, "N", None)?;
    let v = a.as_array();
    let out: Vec<Vec3> = (0..v.nrows()).map(|i| row(&v, i)).collect();
    if out.iter().any(|x| !x.iter().all(|c| c.is_finite())) {
        return Err(InvalidInputError::new_err(format!("{name} must be finite")));
    }
    Ok(out)
}

/// An (N, 3) array from N vectors.
pub fn rows<'py>(
    py: Python<'py>,
    v: impl ExactSizeIterator<Item = Vec3>,
) -> Bound<'py, PyArray2<f64>> {
    let n = v.len();
    let flat: Vec<f64> = v.flat_map(|x| [x[0], x[1], x[2]]).collect();
    Array2::from_shape_vec((n, 3), flat)
        .expect("3 values per row")
        .into_pyarray(py)
}

/// A (3,) array.
pub fn array3<'py>(py: Python<'py>, v: &Vec3) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v.as_slice())
}
