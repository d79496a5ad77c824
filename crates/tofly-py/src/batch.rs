//! `steer_many`: a batch of independent problems, solved in parallel.
//!
//! Bounded work and Ctrl-C: at most [`MAX_ROWS`] problems, solved in chunks of
//! [`SIGNAL_CHUNK`] with the GIL released, and Python's signal handlers run between chunks
//! (tens of milliseconds apart), so Ctrl-C raises KeyboardInterrupt promptly and no
//! partial result is returned.

use crate::convert::{check_rows3, real, real_array, real_rows, row, InvalidInputError};
use crate::segment::Segment;
use numpy::{AllowTypeChange, PyArray1, PyArrayLike1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tofly_core::{BatchStatus, Problem};

/// Problems per chunk between progress callbacks.
const CHUNK: usize = 1 << 16;

/// Problems per solve between two checks for signals: 16,384 solves of ~3 µs on one core
/// take ~50 ms (less on more cores), the latency of Ctrl-C. A multiple divides [`CHUNK`].
const SIGNAL_CHUNK: usize = 1 << 14;

/// Largest batch: 10^7 problems. The results take ~225 bytes a problem (a segment, its
/// status, duration and message slot), 2.3 GB at the bound, on top of the 1.0 GB of the
/// inputs, and ~15 s on two cores. Larger sweeps go in several calls.
pub const MAX_ROWS: usize = 10_000_000;

/// The results of `steer_many`, one per problem, in the order of the inputs.
///
/// `len(result)` is the number of problems B; `duration` and `status` are read-only (B,)
/// arrays; `segment(i)` and `message(i)` give problem `i`'s segment or the reason it was
/// not solved.
#[pyclass(frozen, module = "tofly._core")]
pub struct BatchResult {
    segments: Vec<Option<tofly_core::Segment>>,
    messages: Vec<Option<String>>,
    /// (B,) durations (s), NaN where not solved; read-only.
    #[pyo3(get)]
    duration: Py<PyArray1<f64>>,
    /// (B,) status codes, those of `BATCH_STATUS` (`tofly_core::BatchStatus`): 0 solved,
    /// 1 infeasible, 2 invalid input, 3 solver failure; read-only.
    #[pyo3(get)]
    status: Py<PyArray1<u8>>,
}

impl BatchResult {
    /// `i` as an index into the batch; the error names the method and `i`.
    fn index(&self, method: &str, i: &Bound<'_, PyAny>) -> PyResult<usize> {
        let n = self.segments.len();
        let repr = || {
            i.repr()
                .map(|r| r.to_string())
                .unwrap_or_else(|_| "?".into())
        };
        // Any integer, numpy's included (what `__index__` accepts); a float or a bool is no index.
        // (numpy's bool has no `__index__`; Python's is an int subclass and has one.)
        if i.is_instance_of::<pyo3::types::PyBool>() {
            return Err(InvalidInputError::new_err(format!(
                "{method}(i): i must be an integer, got {}",
                repr()
            )));
        }
        let int = i.call_method0("__index__").map_err(|_| {
            InvalidInputError::new_err(format!("{method}(i): i must be an integer, got {}", repr()))
        })?;
        int.extract::<usize>()
            .ok()
            .filter(|&k| k < n)
            .ok_or_else(|| {
                InvalidInputError::new_err(format!(
                    "{method}(i): i = {} is out of range for a batch of {n} problems (0 to {})",
                    repr(),
                    n as i128 - 1
                ))
            })
    }
}

#[pymethods]
impl BatchResult {
    /// The number of problems B.
    fn __len__(&self) -> usize {
        self.segments.len()
    }

    /// The segment of problem `i`, or None if it was not solved.
    fn segment(&self, i: &Bound<'_, PyAny>) -> PyResult<Option<Segment>> {
        let k = self.index("segment", i)?;
        Ok(self.segments[k].map(|inner| Segment { inner }))
    }

    /// Why problem `i` was not solved, or None if it was.
    fn message(&self, i: &Bound<'_, PyAny>) -> PyResult<Option<String>> {
        let k = self.index("message", i)?;
        Ok(self.messages[k].clone())
    }
}

/// A numpy array that refuses writes (ValueError), so that it cannot drift from the segments.
fn read_only<'py, T: numpy::Element>(py: Python<'py>, values: Vec<T>) -> PyResult<Py<PyArray1<T>>> {
    let a = PyArray1::from_vec(py, values);
    let kwargs = PyDict::new(py);
    kwargs.set_item("write", false)?;
    a.call_method("setflags", (), Some(&kwargs))?;
    Ok(a.unbind())
}

/// Solves B problems given as (B, 3) arrays; see `tofly.steer_many`.
///
/// At most [`MAX_ROWS`] problems; Ctrl-C raises KeyboardInterrupt within one chunk of
/// [`SIGNAL_CHUNK`] solves.
#[pyfunction]
#[pyo3(signature = (start_positions, start_velocities, end_positions, end_velocities, *, accel_max,
                    gravity = None, progress = None))]
#[allow(clippy::too_many_arguments)]
pub fn steer_many(
    py: Python<'_>,
    start_positions: &Bound<'_, PyAny>,
    start_velocities: &Bound<'_, PyAny>,
    end_positions: &Bound<'_, PyAny>,
    end_velocities: &Bound<'_, PyAny>,
    accel_max: &Bound<'_, PyAny>,
    gravity: Option<&Bound<'_, PyAny>>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<BatchResult> {
    let r0 = real_rows(start_positions, "start_positions", "B")?;
    let b = r0.shape()[0];
    if b > MAX_ROWS {
        return Err(InvalidInputError::new_err(format!(
            "{b} problems, more than the limit of {MAX_ROWS} per call: split the batch into \
             calls of at most {MAX_ROWS} rows"
        )));
    }
    check_rows3(&r0, "start_positions", "B", Some(b))?;
    let rows_of = |obj, name| {
        let a = real_rows(obj, name, "B")?;
        check_rows3(&a, name, "B", Some(b)).map(|()| a)
    };
    let v0 = rows_of(start_velocities, "start_velocities")?;
    let rf = rows_of(end_positions, "end_positions")?;
    let vf = rows_of(end_velocities, "end_velocities")?;
    let am: Vec<f64> = if let Ok(x) = real(accel_max, "accel_max") {
        vec![x; b]
    } else {
        let wrong = || {
            InvalidInputError::new_err("accel_max must be a real number or a (B,) array of them")
        };
        let a: PyArrayLike1<'_, f64, AllowTypeChange> = real_array(accel_max)
            .ok_or_else(wrong)?
            .extract()
            .map_err(|_| wrong())?;
        if a.len() != b {
            return Err(InvalidInputError::new_err(format!(
                "accel_max must be a number or have shape ({b},), got ({},)",
                a.len()
            )));
        }
        a.as_array().to_vec()
    };
    let g = crate::convert::gravity_or_default(gravity)?;
    let (r0, v0, rf, vf) = (r0.as_array(), v0.as_array(), rf.as_array(), vf.as_array());
    let mut segments = Vec::with_capacity(b);
    let mut messages = Vec::with_capacity(b);
    let mut status = Vec::with_capacity(b);
    let mut duration = Vec::with_capacity(b);
    let mut start = 0;
    while start < b {
        let end = (start + SIGNAL_CHUNK).min(b);
        let problems: Vec<Problem> = (start..end)
            .map(|i| Problem {
                start_position: row(&r0, i),
                start_velocity: row(&v0, i),
                end_position: row(&rf, i),
                end_velocity: row(&vf, i),
                accel_max: am[i],
                gravity: g,
            })
            .collect();
        let results = py.detach(|| tofly_core::steer_many(&problems));
        for r in results {
            status.push(BatchStatus::of(&r).code());
            duration.push(r.as_ref().map_or(f64::NAN, |s| s.duration()));
            messages.push(r.as_ref().err().map(|e| e.to_string()));
            segments.push(r.ok());
        }
        start = end;
        // KeyboardInterrupt (or any exception a signal handler raises) drops everything.
        py.check_signals()?;
        if let Some(cb) = progress {
            if start % CHUNK == 0 || start == b {
                cb.call1((start, b))?;
            }
        }
    }
    Ok(BatchResult {
        segments,
        messages,
        duration: read_only(py, duration)?,
        status: read_only(py, status)?,
    })
}
