//! Argument conversion and error mapping.

use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1};
use pyo3::prelude::*;
use tofly_core::{Error, Vec3};

pyo3::import_exception!(tofly.errors, InvalidInputError);
pyo3::import_exception!(tofly.errors, InfeasibleError);
pyo3::import_exception!(tofly.errors, SolverError);
pyo3::import_exception!(tofly.errors, PrecisionError);

/// Maps a core error to its Python exception.
pub fn to_py_err(e: Error) -> PyErr {
    match e {
        Error::InvalidInput(m) => InvalidInputError::new_err(m),
        Error::Infeasible(m) => InfeasibleError::new_err(m),
        Error::Solver(m) => SolverError::new_err(m),
        Error::Precision(m) => PrecisionError::new_err(m),
    }
}

/// A 3-vector from any sequence of three numbers; the error names the argument.
pub fn vec3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec3> {
    // A float64 array of 3 is read directly: the sequence protocol would make a Python
    // float of each element (~0.1 µs apiece on a microsecond solve).
    if let Ok(a) = obj.extract::<numpy::PyReadonlyArray1<'_, f64>>() {
        let v = a.as_array();
        if v.len() == 3 {
            return Ok(Vec3::new(v[0], v[1], v[2]));
        }
    }
    match obj.extract::<[f64; 3]>() {
        Ok(v) => Ok(Vec3::from(v)),
        Err(_) => Err(InvalidInputError::new_err(format!(
            "{name} must be a sequence of 3 numbers, got {}",
            obj.repr()
                .map(|r| r.to_string())
                .unwrap_or_else(|_| "?".into())
        ))),
    }
}

/// Times from a number or a 1-D array-like, all finite.
pub fn times(obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let values: Vec<f64> = if let Ok(t) = obj.extract::<f64>() {
        vec![t]
    } else {
        let arr: PyArrayLike1<'_, f64, AllowTypeChange> = obj.extract().map_err(|_| {
            InvalidInputError::new_err("times must be a number or a 1-D array of numbers")
        })?;
        arr.as_array().to_vec()
    };
    if let Some(bad) = values.iter().find(|t| !t.is_finite()) {
        return Err(InvalidInputError::new_err(format!(
            "times must be finite, got {bad}"
        )));
    }
    Ok(values)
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
