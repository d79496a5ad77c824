//! `optimize_velocities`: the costate-continuous waypoint-velocity optimiser.

use crate::convert::{rows, to_py_err, vec3, InvalidInputError};
use crate::segment::Segment;
use numpy::{AllowTypeChange, PyArray2, PyArrayLike1, PyArrayLike2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use tofly_core::{OptimizerSettings, StopReason, Vec3, WaypointProblem};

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
/// Returns (velocities (N, 3), segments, iterations, evaluations, projected_gradient, stop) with
/// `stop` one of "converged", "no_descent", "max_iterations".
#[pyfunction]
#[pyo3(signature = (waypoints, start_velocity, end_velocity, *, accel_max, gravity, speed_caps,
                    init = None, max_iterations = 200, tolerance = 1e-8))]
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
    max_iterations: usize,
    tolerance: f64,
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
    let settings = OptimizerSettings {
        max_iterations,
        tolerance,
    };
    let plan = py
        .detach(|| match &start {
            Some(v) => tofly_core::optimize_velocities(&problem, v, &settings),
            None => tofly_core::optimize_velocities_from_cheap_starts(&problem, &settings),
        })
        .map_err(to_py_err)?;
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
