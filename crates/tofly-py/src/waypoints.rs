//! `optimize_velocities`: the costate-continuous waypoint-velocity optimiser.
//!
//! The optimiser runs on a thread of its own while the calling thread, without the GIL,
//! wakes every [`SIGNAL_POLL`] to let Python handle signals: Ctrl-C (or any handler that
//! raises) sets the core's cancellation flag, the run stops within a segment solve, and
//! the exception propagates with no result.

use crate::convert::{rows, to_py_err, vec3, InvalidInputError, SolverError};
use crate::segment::Segment;
use numpy::{AllowTypeChange, PyArray2, PyArrayLike1, PyArrayLike2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;
use tofly_core::waypoints::{
    optimize_velocities_cancellable, optimize_velocities_from_cheap_starts_cancellable,
};
use tofly_core::{OptimizerSettings, StopReason, Vec3, WaypointProblem};

/// How often the calling thread checks for signals while the optimiser works: the latency
/// of Ctrl-C, with the core's own (one segment solve, microseconds).
const SIGNAL_POLL: Duration = Duration::from_millis(10);

/// Runs `work` on a scoped thread and polls Python's signal handlers every [`SIGNAL_POLL`]
/// until it ends. If a handler raises (KeyboardInterrupt for Ctrl-C), the flag passed to
/// `work` is set, `work` is waited for, and its result is dropped: the exception is
/// returned instead.
fn interruptible<R: Send>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> R + Send,
) -> PyResult<R> {
    let cancel = AtomicBool::new(false);
    std::thread::scope(|scope| {
        // The worker drops its sender when it ends, normally or by a panic: that
        // disconnection is the "done" signal.
        let (done, finished) = mpsc::channel::<()>();
        let cancel = &cancel;
        let worker = std::thread::Builder::new()
            .name("tofly-optimiser".into())
            .spawn_scoped(scope, move || {
                let _done = done;
                work(cancel)
            })
            .map_err(|e| {
                SolverError::new_err(format!("could not start the optimiser's thread: {e}"))
            })?;
        let mut finished = finished;
        loop {
            let (rx, ended) = py.detach(move || {
                let ended = matches!(
                    finished.recv_timeout(SIGNAL_POLL),
                    Err(mpsc::RecvTimeoutError::Disconnected)
                );
                (finished, ended)
            });
            finished = rx;
            if ended {
                break;
            }
            if let Err(e) = py.check_signals() {
                cancel.store(true, Ordering::Relaxed);
                // Ignore the (discarded) outcome, a panic included: the signal wins.
                let _ = py.detach(move || worker.join());
                return Err(e);
            }
        }
        match py.detach(move || worker.join()) {
            Ok(r) => Ok(r),
            Err(panic) => std::panic::resume_unwind(panic),
        }
    })
}

fn rows_of(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<Vec3>> {
    let a: PyArrayLike2<'_, f64, AllowTypeChange> = obj.extract().map_err(|_| {
        InvalidInputError::new_err(format!("{name} must be an (N, 3) array of numbers"))
    })?;
    if a.shape()[1] != 3 {
        return Err(InvalidInputError::new_err(format!(
            "{name} must have shape (N, 3), got {:?}",
            a.shape()
        )));
    }
    let v = a.as_array();
    let out: Vec<Vec3> = v
        .rows()
        .into_iter()
        .map(|r| Vec3::new(r[0], r[1], r[2]))
        .collect();
    if out.iter().any(|x| !x.iter().all(|c| c.is_finite())) {
        return Err(InvalidInputError::new_err(format!("{name} must be finite")));
    }
    Ok(out)
}

/// Minimise the total flight time over the interior waypoint velocities; see `tofly.plan`.
///
/// Ctrl-C stops it within [`SIGNAL_POLL`] and raises KeyboardInterrupt; at most
/// `tofly_core::waypoints::MAX_WAYPOINTS` waypoints and `MAX_ITERATIONS` iterations.
///
/// Returns (velocities (N, 3), segments, iterations, evaluations, projected_gradient, stop) with
/// `stop` one of "converged", "no_descent", "max_iterations".
#[pyfunction]
#[pyo3(signature = (waypoints, start_velocity, end_velocity, *, accel_max, gravity, speed_caps,
                    init = None, max_iterations = None, tolerance = None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn optimize_velocities<'py>(
    py: Python<'py>,
    waypoints: &Bound<'py, PyAny>,
    start_velocity: &Bound<'py, PyAny>,
    end_velocity: &Bound<'py, PyAny>,
    accel_max: f64,
    gravity: &Bound<'py, PyAny>,
    speed_caps: &Bound<'py, PyAny>,
    init: Option<&Bound<'py, PyAny>>,
    max_iterations: Option<usize>,
    tolerance: Option<f64>,
) -> PyResult<(
    Bound<'py, PyArray2<f64>>,
    Vec<Segment>,
    usize,
    usize,
    f64,
    &'static str,
)> {
    let caps: PyArrayLike1<'_, f64, AllowTypeChange> = speed_caps
        .extract()
        .map_err(|_| InvalidInputError::new_err("speed_caps must be an (N,) array of numbers"))?;
    let problem = WaypointProblem {
        waypoints: rows_of(waypoints, "waypoints")?,
        start_velocity: vec3(start_velocity, "start_velocity")?,
        end_velocity: vec3(end_velocity, "end_velocity")?,
        accel_max,
        gravity: vec3(gravity, "gravity")?,
        speed_caps: caps.as_array().to_vec(),
    };
    let start = init.map(|v| rows_of(v, "init")).transpose()?;
    let defaults = OptimizerSettings::default();
    let settings = OptimizerSettings {
        max_iterations: max_iterations.unwrap_or(defaults.max_iterations),
        tolerance: tolerance.unwrap_or(defaults.tolerance),
    };
    let run = interruptible(py, |cancel| match &start {
        Some(v) => optimize_velocities_cancellable(&problem, v, &settings, cancel),
        None => optimize_velocities_from_cheap_starts_cancellable(&problem, &settings, cancel),
    })?;
    // The flag is only set together with an exception, returned above.
    let Some(result) = run else {
        return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
            "the waypoint optimiser was cancelled",
        ));
    };
    let plan = result.map_err(to_py_err)?;
    Ok((
        rows(py, plan.velocities.iter().copied()),
        plan.segments
            .into_iter()
            .map(|inner| Segment { inner })
            .collect(),
        plan.iterations,
        plan.evaluations,
        plan.projected_gradient,
        match plan.stop {
            StopReason::Converged => "converged",
            StopReason::NoDescent => "no_descent",
            StopReason::MaxIterations => "max_iterations",
        },
    ))
}
