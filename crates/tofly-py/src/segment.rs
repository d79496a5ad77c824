//! `steer`, `Segment`, `Sample`, `Sensitivities`, `sample_segments`, `check_segments` and
//! `CheckTolerances`.

use crate::convert::{
    array3, real, repr, rows, times, to_py_err, vec3, vec3_rows, InvalidInputError,
};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use tofly_core::{Flown, Problem, Tolerances, Trajectory};

/// A (3,) array and an (N, 3) or (3,) array.
type Pair<'py, B> = (Bound<'py, PyArray1<f64>>, Bound<'py, B>);

/// Minimum-time trajectory between two states.
///
/// steer(start_position, start_velocity, end_position, end_velocity, *, accel_max,
///       gravity=None, hint=None) -> Segment
///
/// ``gravity`` (m/s²) defaults to ``tofly.defaults.GRAVITY``, standard gravity along −z.
///
/// The drone is a point mass with specific thrust bounded in norm by
/// ``accel_max`` (m/s²) in constant ``gravity``. The returned duration is the
/// smallest possible: every shorter time is proven unreachable, and the
/// trajectory is verified against the goal before it is returned.
///
/// Raises InvalidInputError for NaN, inf, wrong shapes or accel_max <= 0;
/// InfeasibleError when no trajectory exists (possible only if
/// accel_max <= |gravity|); SolverError if verification fails.
///
/// ``hint``: a Segment of a nearby problem (the previous cycle of a planning
/// loop) to warm-start from. The result is the same certified minimum for any
/// hint; a good one only saves iterations.
#[pyfunction]
#[pyo3(signature = (start_position, start_velocity, end_position, end_velocity, *, accel_max,
                    gravity = None, hint = None))]
#[allow(clippy::too_many_arguments)]
pub fn steer(
    py: Python<'_>,
    start_position: &Bound<'_, PyAny>,
    start_velocity: &Bound<'_, PyAny>,
    end_position: &Bound<'_, PyAny>,
    end_velocity: &Bound<'_, PyAny>,
    accel_max: &Bound<'_, PyAny>,
    gravity: Option<&Bound<'_, PyAny>>,
    hint: Option<&Bound<'_, PyAny>>,
) -> PyResult<Segment> {
    let accel_max = real(accel_max, "accel_max")?;
    let hint = match hint {
        None => None,
        Some(h) => Some(h.cast::<Segment>().map_err(|_| {
            InvalidInputError::new_err(format!(
                "hint must be a Segment from a previous solve, got {}",
                repr(h)
            ))
        })?),
    };
    let problem = Problem {
        start_position: vec3(start_position, "start_position")?,
        start_velocity: vec3(start_velocity, "start_velocity")?,
        end_position: vec3(end_position, "end_position")?,
        end_velocity: vec3(end_velocity, "end_velocity")?,
        accel_max,
        gravity: crate::convert::gravity_or_default(gravity)?,
    };
    let hint = hint.map(|h| h.get().inner);
    let inner = py
        .detach(|| match &hint {
            Some(h) => tofly_core::steer_with_hint(&problem, h),
            None => tofly_core::steer(&problem),
        })
        .map_err(to_py_err)?;
    Ok(Segment { inner })
}

/// A minimum-time two-point trajectory, sampled in closed form.
///
/// Read-only: its problem (`start_position`, `start_velocity`, `end_position`,
/// `end_velocity`, `accel_max`, `gravity`), its `duration`, the paper's
/// `navigation_vectors` and the `sensitivities` of the duration; each array getter returns
/// a new array.
#[pyclass(frozen, module = "tofly._core")]
#[derive(Clone)]
pub struct Segment {
    pub inner: tofly_core::Segment,
}

/// Position, velocity, acceleration and thrust at an array of times.
#[pyclass(frozen, get_all, module = "tofly._core")]
pub struct Sample {
    /// (N,) times (s).
    pub time: Py<PyArray1<f64>>,
    /// (N, 3) positions (m).
    pub position: Py<PyArray2<f64>>,
    /// (N, 3) velocities (m/s).
    pub velocity: Py<PyArray2<f64>>,
    /// (N, 3) accelerations, thrust + gravity (m/s²).
    pub acceleration: Py<PyArray2<f64>>,
    /// (N, 3) specific thrust (m/s²).
    pub thrust: Py<PyArray2<f64>>,
}

impl Sample {
    /// The arrays of `samples` taken at `time`.
    fn of(py: Python<'_>, time: &[f64], samples: &[tofly_core::Sample]) -> Self {
        Sample {
            time: PyArray1::from_slice(py, time).unbind(),
            position: rows(py, samples.iter().map(|x| x.position)).unbind(),
            velocity: rows(py, samples.iter().map(|x| x.velocity)).unbind(),
            acceleration: rows(py, samples.iter().map(|x| x.acceleration)).unbind(),
            thrust: rows(py, samples.iter().map(|x| x.thrust)).unbind(),
        }
    }
}

#[pymethods]
impl Sample {
    /// Wraps arrays computed elsewhere (the waypoint planner samples through this class too).
    #[new]
    fn new(
        time: Py<PyArray1<f64>>,
        position: Py<PyArray2<f64>>,
        velocity: Py<PyArray2<f64>>,
        acceleration: Py<PyArray2<f64>>,
        thrust: Py<PyArray2<f64>>,
    ) -> Self {
        Sample {
            time,
            position,
            velocity,
            acceleration,
            thrust,
        }
    }
}

/// Exact gradients of the minimum time.
#[pyclass(frozen, get_all, module = "tofly._core")]
pub struct Sensitivities {
    /// ∂T/∂start_position (s/m).
    pub start_position: Py<PyArray1<f64>>,
    /// ∂T/∂start_velocity (s²/m).
    pub start_velocity: Py<PyArray1<f64>>,
    /// ∂T/∂end_position (s/m).
    pub end_position: Py<PyArray1<f64>>,
    /// ∂T/∂end_velocity (s²/m).
    pub end_velocity: Py<PyArray1<f64>>,
    /// ∂T/∂gravity (s³/m).
    pub gravity: Py<PyArray1<f64>>,
    /// ∂T/∂accel_max (s³/m).
    pub accel_max: f64,
}

impl Segment {
    /// Times checked to lie in [0, duration], with a rounding allowance.
    fn checked_times(&self, t: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        let ts = times(t)?;
        let d = self.inner.duration();
        let slack = 1e-12 * d.max(1e-300);
        if let Some(bad) = ts.iter().find(|&&x| x < -slack || x > d + slack) {
            return Err(InvalidInputError::new_err(format!(
                "sample times must lie in [0, duration = {d:.6e}], got {bad:.6e}"
            )));
        }
        Ok(ts.into_iter().map(|x| x.clamp(0.0, d)).collect())
    }
}

#[pymethods]
impl Segment {
    /// Minimum time (s); every shorter time was proven unreachable.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }

    /// Outer iterations of the certified solve (a diagnostic; 0 for a zero-length move).
    #[getter]
    fn iterations(&self) -> usize {
        self.inner.iterations()
    }

    /// (3,) start position (m).
    #[getter]
    fn start_position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array3(py, &self.inner.problem().start_position)
    }

    /// (3,) start velocity (m/s).
    #[getter]
    fn start_velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array3(py, &self.inner.problem().start_velocity)
    }

    /// (3,) end position (m), reached at `duration`.
    #[getter]
    fn end_position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array3(py, &self.inner.problem().end_position)
    }

    /// (3,) end velocity (m/s), reached at `duration`.
    #[getter]
    fn end_velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array3(py, &self.inner.problem().end_velocity)
    }

    /// Bound on the norm of the specific thrust (m/s²).
    #[getter]
    fn accel_max(&self) -> f64 {
        self.inner.problem().accel_max
    }

    /// (3,) gravity (m/s²).
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array3(py, &self.inner.problem().gravity)
    }

    /// The paper's (η, ξ) with ‖η‖ = 1, or None for a zero-duration segment.
    #[getter]
    fn navigation_vectors<'py>(&self, py: Python<'py>) -> Option<Pair<'py, PyArray1<f64>>> {
        self.inner
            .navigation_vectors()
            .map(|(e, x)| (array3(py, &e), array3(py, &x)))
    }

    /// Extremes over `samples` (2 to 10^6) equally spaced instants, for a limits check: the largest
    /// sampled speed, climb and descent rate, the velocity's largest change between samples (add it
    /// for a bound), the smallest cosine of the tilt (exact), and the largest thrust rate (exact).
    fn extremes(&self, samples: &Bound<'_, PyAny>) -> PyResult<(f64, f64, f64, f64, f64, f64)> {
        let n: usize = samples
            .extract()
            .ok()
            .filter(|n| (2..=1_000_000).contains(n))
            .ok_or_else(|| {
                InvalidInputError::new_err(format!(
                    "samples must be an integer from 2 to 10^6, got {}",
                    repr(samples)
                ))
            })?;
        let e = self.inner.extremes(n);
        Ok((
            e.speed,
            e.climb,
            e.descent,
            e.margin,
            e.min_cos_tilt,
            e.thrust_rate,
        ))
    }

    /// State and thrust at the given times, in closed form (the GIL released).
    fn sample(&self, py: Python<'_>, times: &Bound<'_, PyAny>) -> PyResult<Sample> {
        let ts = self.checked_times(times)?;
        let seg = self.inner;
        let s: Vec<_> = py.detach(|| ts.iter().map(|&t| seg.sample(t)).collect());
        Ok(Sample::of(py, &ts, &s))
    }

    /// (p, q): the constant position costate (3,) and the velocity costate (N, 3).
    fn costates<'py>(
        &self,
        py: Python<'py>,
        times: &Bound<'_, PyAny>,
    ) -> PyResult<Pair<'py, PyArray2<f64>>> {
        let ts = self.checked_times(times)?;
        let (p, _) = self.inner.costates(0.0);
        let q = rows(py, ts.iter().map(|&t| self.inner.costates(t).1));
        Ok((array3(py, &p), q))
    }

    /// The Hamiltonian (N,), zero along the optimal arc.
    fn hamiltonian<'py>(
        &self,
        py: Python<'py>,
        times: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let ts = self.checked_times(times)?;
        let h: Vec<f64> = ts.iter().map(|&t| self.inner.hamiltonian(t)).collect();
        Ok(PyArray1::from_vec(py, h))
    }

    /// Exact gradients of the duration with respect to the problem data.
    #[getter]
    fn sensitivities(&self, py: Python<'_>) -> Sensitivities {
        let s = self.inner.sensitivities();
        Sensitivities {
            start_position: array3(py, &s.start_position).unbind(),
            start_velocity: array3(py, &s.start_velocity).unbind(),
            end_position: array3(py, &s.end_position).unbind(),
            end_velocity: array3(py, &s.end_velocity).unbind(),
            gravity: array3(py, &s.gravity).unbind(),
            accel_max: s.accel_max,
        }
    }

    fn __repr__(&self) -> String {
        let p = self.inner.problem();
        format!(
            "Segment(duration={:.6} s, start={:?}, end={:?}, accel_max={})",
            self.inner.duration(),
            p.start_position.as_slice(),
            p.end_position.as_slice(),
            p.accel_max
        )
    }
}

/// Samples many segments at once: segment `index[j]` at its own time `local[j]`
/// (clipped to `[0, duration]`), with the GIL released ([`Trajectory::sample_segments`]).
/// Returns a Sample whose `time` is `local`.
#[pyfunction]
pub fn sample_segments(
    py: Python<'_>,
    segments: Vec<PyRef<'_, Segment>>,
    index: numpy::PyReadonlyArray1<'_, i64>,
    local: numpy::PyReadonlyArray1<'_, f64>,
) -> PyResult<Sample> {
    // Copied while the GIL is held, so that Python threads cannot write to them meanwhile.
    let index: Vec<i64> = index.as_array().iter().copied().collect();
    let local: Vec<f64> = local.as_array().iter().copied().collect();
    let trajectory = Trajectory::new(segments.iter().map(|s| s.inner).collect());
    let samples = py
        .detach(|| trajectory.sample_segments(&index, &local))
        .map_err(to_py_err)?;
    Ok(Sample::of(py, &local, &samples))
}

/// What `check_segments` found: `("ok", speeds)` with the speed at each waypoint as flown,
/// `("thrust", excess)`, or `("missed", (segment, waypoint, position_miss, velocity_miss))`.
pub type Checked<'py> = (&'static str, Bound<'py, PyAny>);

/// The tolerances of `check_segments` and `OptimizedPlan.check` (Rust `tofly_core::Tolerances`),
/// made once by the verifier: `samples` of each segment's thrust (its two ends included, at
/// least two), its norm at most `accel_max (1 + thrust_tol)`; each end position within
/// `max(position_tol, position_rtol ‖leg‖)` m of its waypoint, each end velocity within
/// `max(velocity_rtol (‖v‖ + accel_max T), velocity_floor)` m/s of its waypoint's.
#[pyclass(frozen, module = "tofly._core")]
pub struct CheckTolerances {
    pub(crate) inner: Tolerances,
}

#[pymethods]
impl CheckTolerances {
    #[new]
    #[pyo3(signature = (*, samples, thrust_tol, position_tol, position_rtol, velocity_rtol,
                        velocity_floor))]
    fn new(
        samples: usize,
        thrust_tol: f64,
        position_tol: f64,
        position_rtol: f64,
        velocity_rtol: f64,
        velocity_floor: f64,
    ) -> Self {
        CheckTolerances {
            inner: Tolerances {
                samples,
                thrust: thrust_tol,
                position: position_tol,
                position_relative: position_rtol,
                velocity_relative: velocity_rtol,
                velocity_floor,
            },
        }
    }

    fn __repr__(&self) -> String {
        let t = &self.inner;
        format!(
            "CheckTolerances(samples={}, thrust_tol={:e}, position_tol={:e}, position_rtol={:e}, \
             velocity_rtol={:e}, velocity_floor={:e})",
            t.samples,
            t.thrust,
            t.position,
            t.position_relative,
            t.velocity_relative,
            t.velocity_floor
        )
    }
}

/// Checks the `segments` as flown ([`Trajectory::check_through`], with the GIL released) and
/// returns what it found as [`Checked`].
pub fn check_flown<'py>(
    py: Python<'py>,
    segments: Vec<tofly_core::Segment>,
    waypoints: &Bound<'py, PyAny>,
    velocities: Vec<tofly_core::Vec3>,
    accel_max: f64,
    tol: &CheckTolerances,
) -> PyResult<Checked<'py>> {
    let waypoints = vec3_rows(waypoints, "waypoints")?;
    let trajectory = Trajectory::new(segments);
    let flown = py
        .detach(|| trajectory.check_through(&waypoints, &velocities, accel_max, &tol.inner))
        .map_err(to_py_err)?;
    checked(py, flown)
}

/// What a check found ([`Flown`]) as Python's `Checked` tuple.
pub fn checked(py: Python<'_>, flown: Flown) -> PyResult<Checked<'_>> {
    Ok(match flown {
        Flown::Speeds(v) => ("ok", numpy::PyArray1::from_vec(py, v).into_any()),
        Flown::ThrustAbove(x) => ("thrust", x.into_pyobject(py)?.into_any()),
        Flown::Missed {
            segment,
            waypoint,
            position,
            velocity,
        } => (
            "missed",
            (segment, waypoint, position, velocity)
                .into_pyobject(py)?
                .into_any(),
        ),
    })
}

/// Checks exact segments as flown against their waypoints and velocities, with the GIL
/// released ([`Trajectory::check_through`]), within `tolerances` (a `CheckTolerances`).
#[pyfunction]
#[pyo3(signature = (segments, waypoints, velocities, *, accel_max, tolerances))]
pub fn check_segments<'py>(
    py: Python<'py>,
    segments: Vec<PyRef<'_, Segment>>,
    waypoints: &Bound<'py, PyAny>,
    velocities: &Bound<'py, PyAny>,
    accel_max: f64,
    tolerances: PyRef<'_, CheckTolerances>,
) -> PyResult<Checked<'py>> {
    let velocities = vec3_rows(velocities, "velocities")?;
    let segments = segments.iter().map(|s| s.inner).collect();
    check_flown(py, segments, waypoints, velocities, accel_max, &tolerances)
}
