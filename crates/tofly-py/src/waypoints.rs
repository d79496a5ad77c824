//! `optimize_velocities`: the costate-continuous waypoint-velocity optimiser, and its result
//! `OptimizedPlan`.
//!
//! A plan of at most [`ON_CALLING_THREAD`] waypoints is worked on the calling thread, without
//! the GIL ([`on_this_thread`]); it checks for signals itself, every [`SIGNAL_POLL`] once it
//! has run that long (and so does the calling thread while it waits for the race's other run). A longer one runs on a thread of its own while the calling thread, without
//! the GIL, wakes every [`SIGNAL_POLL`] to let Python handle signals ([`interruptible`]). Either
//! way, Ctrl-C (or any handler that raises) sets the core's cancellation flag, the run stops
//! within a segment solve, and the exception propagates with no result.

use crate::convert::{
    check_rows3, real_rows, row, rows, to_py_err, vec3, vec3_rows, InvalidInputError, SolverError,
};
use crate::segment::{check_flown, checked, CheckTolerances, Checked, Segment};
use crate::workers;
use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLike1};
use pyo3::prelude::*;
use std::cell::Cell;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};
use tofly_core::waypoints::{
    optimize_velocities_from_cheap_starts_cancellable, optimize_velocities_near_cancellable,
    Cancel, ON_CALLING_THREAD,
};
use tofly_core::{Flown, OptimizerSettings, PathExtent, Trajectory, WaypointProblem};

/// How often Python's signal handlers run while the optimiser works: the latency of Ctrl-C,
/// with the core's own (one segment solve, microseconds).
const SIGNAL_POLL: Duration = Duration::from_millis(10);

/// How long the calling thread spins for the result before it sleeps: small plans end
/// within it, and so save the wake-up of a sleeping thread.
const SPIN: Duration = Duration::from_micros(100);

/// Polls of a [`SignalWatch`] on the calling thread between two reads of the clock: a poll
/// comes about once a microsecond, a read of the clock costs about 25 ns.
const POLLS_PER_CLOCK: u32 = 64;

thread_local! {
    /// The [`SignalWatch`] of the plan this thread is working on (its address, 0 for none),
    /// and its polls since it last read the clock.
    static WATCHING: Cell<(usize, u32)> = const { Cell::new((0, 0)) };
}

/// The stop request of a plan worked on the calling thread ([`on_this_thread`]): set when a
/// signal handler raised. Polled by the core on every thread of the run; on the calling thread
/// it also runs Python's signal handlers, every [`SIGNAL_POLL`] from the run's start on (so a
/// plan that ends sooner never takes the GIL), and only on Python's main thread, the one that
/// handles signals (elsewhere it stops looking after the first time).
struct SignalWatch {
    stop: AtomicBool,
    began: Instant,
    /// When to run the handlers next, since `began`; `None` once this is found not to be the
    /// main thread.
    next: Mutex<Option<Duration>>,
    /// What a handler raised.
    raised: Mutex<Option<PyErr>>,
}

impl SignalWatch {
    fn new() -> Self {
        Self {
            stop: AtomicBool::new(false),
            began: Instant::now(),
            next: Mutex::new(Some(SIGNAL_POLL)),
            raised: Mutex::new(None),
        }
    }

    /// On the calling thread: runs the handlers if it is time, and returns whether one raised.
    fn poll(&self) -> bool {
        let mut next = self.next.lock().unwrap_or_else(PoisonError::into_inner);
        let Some(due) = *next else {
            return false;
        };
        let now = self.began.elapsed();
        if now < due {
            return false;
        }
        // The handlers first (a no-op off the main thread), then which thread this is: a handler
        // can also run, and raise, while that runs Python's code. Either exception is raised.
        let outcome = Python::attach(|py| {
            py.check_signals()?;
            is_main_thread(py)
        });
        match outcome {
            Ok(main) => {
                *next = main.then(|| now + SIGNAL_POLL);
                false
            }
            Err(e) => {
                *self.raised.lock().unwrap_or_else(PoisonError::into_inner) = Some(e);
                self.stop.store(true, Ordering::Relaxed);
                true
            }
        }
    }
}

impl Cancel for SignalWatch {
    fn requested(&self) -> bool {
        if self.stop.load(Ordering::Relaxed) {
            return true;
        }
        let (watching, polls) = WATCHING.get();
        if watching != std::ptr::from_ref(self) as usize {
            return false;
        }
        if polls + 1 < POLLS_PER_CLOCK {
            WATCHING.set((watching, polls + 1));
            return false;
        }
        WATCHING.set((watching, 0));
        self.poll()
    }
}

/// Whether this is Python's main thread (`threading.main_thread()`), the one signals are
/// handled on.
fn is_main_thread(py: Python<'_>) -> PyResult<bool> {
    let threading = py.import("threading")?;
    let main = threading.call_method0("main_thread")?;
    Ok(main.is(&threading.call_method0("current_thread")?))
}

/// This thread's [`WATCHING`] while it works a plan, and what it was before, restored on drop
/// (a panic included: a handler of an outer plan can run a plan of its own).
struct Watching((usize, u32));

impl Watching {
    fn start(watch: &SignalWatch) -> Self {
        Self(WATCHING.replace((std::ptr::from_ref(watch) as usize, 0)))
    }
}

impl Drop for Watching {
    fn drop(&mut self) {
        WATCHING.set(self.0);
    }
}

/// Runs `work` on the calling thread without the GIL, its [`Cancel`] a [`SignalWatch`]: for
/// plans of at most [`ON_CALLING_THREAD`] waypoints, which the core works on the calling
/// thread, so that a call costs no hand-over to another thread (about 5 µs of a small plan's
/// 30–150 µs, docs/benchmarks.md, "Session 16"). If a handler raised, its exception is
/// returned instead of the result.
fn on_this_thread<R: Send>(
    py: Python<'_>,
    work: impl FnOnce(&dyn Cancel) -> R + Send,
) -> PyResult<R> {
    let watch = SignalWatch::new();
    let result = py.detach(|| {
        let _watching = Watching::start(&watch);
        work(&watch)
    });
    match watch
        .raised
        .into_inner()
        .unwrap_or_else(PoisonError::into_inner)
    {
        Some(e) => Err(e),
        None => Ok(result),
    }
}

/// Runs `work` on a thread of its own ([`workers::run`]: an idle one if any, so a call costs
/// a hand-over rather than a thread's start) and polls Python's signal handlers every
/// [`SIGNAL_POLL`] until it ends. If a handler raises (KeyboardInterrupt for Ctrl-C), the
/// flag passed to `work` is set, `work` is waited for, and its result is dropped: the
/// exception is returned instead. A panic in `work` is resumed on the calling thread.
fn interruptible<R: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce(&AtomicBool) -> R + Send + 'static,
) -> PyResult<R> {
    let cancel = Arc::new(AtomicBool::new(false));
    let (done, finished) = mpsc::sync_channel::<std::thread::Result<R>>(1);
    let flag = Arc::clone(&cancel);
    workers::run(Box::new(move || {
        let outcome = std::panic::catch_unwind(AssertUnwindSafe(|| work(&flag)));
        // The receiver outlives the wait below; a failed send means it has gone already.
        let _ = done.send(outcome);
    }))
    .map_err(|e| SolverError::new_err(format!("could not start the optimiser's thread: {e}")))?;
    let (mut finished, early) = py.detach(move || {
        let began = Instant::now();
        loop {
            match finished.try_recv() {
                Err(mpsc::TryRecvError::Empty) if began.elapsed() < SPIN => {
                    std::thread::yield_now()
                }
                got => return (finished, got.ok()),
            }
        }
    });
    if let Some(outcome) = early {
        return match outcome {
            Ok(r) => Ok(r),
            Err(panic) => std::panic::resume_unwind(panic),
        };
    }
    let outcome = loop {
        let (rx, got) = py.detach(move || {
            let got = finished.recv_timeout(SIGNAL_POLL);
            (finished, got)
        });
        finished = rx;
        match got {
            Ok(outcome) => break outcome,
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(SolverError::new_err(
                    "the optimiser's task ended without a result",
                ))
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
        }
        if let Err(e) = py.check_signals() {
            cancel.store(true, Ordering::Relaxed);
            // Ignore the (discarded) outcome, a panic included: the signal wins.
            let _ = py.detach(move || finished.recv());
            return Err(e);
        }
    };
    match outcome {
        Ok(r) => Ok(r),
        Err(panic) => std::panic::resume_unwind(panic),
    }
}

/// The result of `optimize_velocities`: the plan and how the optimiser got there.
///
/// Read-only: `velocities` ((N, 3) m/s, a new array at each access), `segments` (the N − 1
/// exact segments), `iterations` (Newton iterations), `evaluations` (of the total time,
/// each solving every segment), `projected_gradient` (`accel_max` times the largest costate
/// jump net of active caps; zero at a stationary point where the total is differentiable),
/// `stationarity` (the measure that decides convergence: also net of the freedom of segments
/// flown at full thrust) and `stop`, one of
/// `STOP_REASONS`.
#[pyclass(frozen, module = "tofly._core")]
pub struct OptimizedPlan {
    inner: tofly_core::OptimizedPlan,
    /// The check made as the plan was returned (`check=` of `optimize_velocities`).
    flown: Option<Flown>,
}

#[pymethods]
impl OptimizedPlan {
    /// (N, 3) velocity at every waypoint (m/s).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows(py, self.inner.velocities.iter().copied())
    }

    /// The N − 1 exact segments between consecutive waypoints.
    #[getter]
    fn segments(&self) -> Vec<Segment> {
        self.inner
            .segments
            .iter()
            .map(|&inner| Segment { inner })
            .collect()
    }

    /// (N − 1,) segment durations (s).
    #[getter]
    fn durations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.inner.segments.iter().map(|s| s.duration()))
    }

    /// `check_segments` on the plan's own segments and velocities, against `waypoints`
    /// (the plan's, (N, 3)): the same check and result, without passing the segments back.
    #[pyo3(signature = (waypoints, *, accel_max, tolerances))]
    fn check<'py>(
        &self,
        py: Python<'py>,
        waypoints: &Bound<'py, PyAny>,
        accel_max: f64,
        tolerances: PyRef<'_, CheckTolerances>,
    ) -> PyResult<Checked<'py>> {
        let (segments, velocities) = (self.inner.segments.clone(), self.inner.velocities.clone());
        check_flown(py, segments, waypoints, velocities, accel_max, &tolerances)
    }

    /// What the check made with the plan found (`optimize_velocities(..., check=)`): the same
    /// result as `check` against the plan's own waypoints and `accel_max`; None without one.
    #[getter]
    fn checked<'py>(&self, py: Python<'py>) -> PyResult<Option<Checked<'py>>> {
        self.flown.clone().map(|f| checked(py, f)).transpose()
    }

    /// Newton iterations.
    #[getter]
    fn iterations(&self) -> usize {
        self.inner.iterations
    }

    /// Evaluations of the total time (each solves every segment).
    #[getter]
    fn evaluations(&self) -> usize {
        self.inner.evaluations
    }

    /// `accel_max · max_i ‖P(v − ∇T) − v‖_i`: zero at a stationary point.
    #[getter]
    fn projected_gradient(&self) -> f64 {
        self.inner.projected_gradient
    }

    /// The optimality measure that decides "converged": `projected_gradient`, or where a
    /// segment flies at full thrust (a kink of the total), `accel_max` times the largest
    /// residual of the generalised gradient plus the caps' normal cones.
    #[getter]
    fn stationarity(&self) -> f64 {
        self.inner.stationarity
    }

    /// Why the optimiser stopped: "converged", "no_descent" or "max_iterations".
    #[getter]
    fn stop(&self) -> &'static str {
        self.inner.stop.code()
    }

    fn __repr__(&self) -> String {
        let p = &self.inner;
        format!(
            "OptimizedPlan(waypoints={}, duration={:.6} s, iterations={}, evaluations={}, \
             projected_gradient={:.3e}, stationarity={:.3e}, stop='{}')",
            p.velocities.len(),
            p.segments.iter().map(|s| s.duration()).sum::<f64>(),
            p.iterations,
            p.evaluations,
            p.projected_gradient,
            p.stationarity,
            p.stop.code()
        )
    }
}

/// Minimise the total flight time over the interior waypoint velocities; see `tofly.plan`.
///
/// Ctrl-C stops it within [`SIGNAL_POLL`] and raises KeyboardInterrupt; at most
/// `tofly_core::waypoints::MAX_WAYPOINTS` waypoints and `MAX_ITERATIONS` iterations.
///
/// ``hint_segments``: a previous plan's segments, one per segment (with ``init``), for a warm
/// replan: those whose problem is exactly this plan's are reused, the others warm-started.
///
/// Returns an `OptimizedPlan`.
#[pyfunction]
#[pyo3(signature = (waypoints, start_velocity, end_velocity, *, accel_max, gravity, speed_caps,
                    init = None, max_iterations = None, tolerance = None, hint_segments = None,
                    check = None))]
#[allow(clippy::too_many_arguments)]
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
    hint_segments: Option<Vec<PyRef<'py, Segment>>>,
    check: Option<PyRef<'py, CheckTolerances>>,
) -> PyResult<OptimizedPlan> {
    let caps: PyArrayLike1<'_, f64, AllowTypeChange> = speed_caps
        .extract()
        .map_err(|_| InvalidInputError::new_err("speed_caps must be an (N,) array of numbers"))?;
    let waypoints = vec3_rows(waypoints, "waypoints")?;
    let n = waypoints.len();
    let problem = WaypointProblem {
        waypoints,
        start_velocity: vec3(start_velocity, "start_velocity")?,
        end_velocity: vec3(end_velocity, "end_velocity")?,
        accel_max,
        gravity: vec3(gravity, "gravity")?,
        speed_caps: caps.as_array().to_vec(),
    };
    let start = init.map(|v| vec3_rows(v, "init")).transpose()?;
    let defaults = OptimizerSettings::default();
    let settings = OptimizerSettings {
        max_iterations: max_iterations.unwrap_or(defaults.max_iterations),
        tolerance: tolerance.unwrap_or(defaults.tolerance),
    };
    let near: Option<Vec<tofly_core::Segment>> =
        hint_segments.map(|segs| segs.iter().map(|s| s.inner).collect());
    if near.is_some() && start.is_none() {
        return Err(InvalidInputError::new_err(
            "hint_segments need init: the velocities they were solved for",
        ));
    }
    let tolerances = check.map(|c| c.inner.clone());
    let plan = move |cancel: &dyn Cancel| {
        let found = match &start {
            Some(v) => optimize_velocities_near_cancellable(
                &problem,
                v,
                near.as_deref(),
                &settings,
                cancel,
            ),
            None => optimize_velocities_from_cheap_starts_cancellable(&problem, &settings, cancel),
        };
        // The plan's check while the GIL is still released, as `OptimizedPlan.check` makes it.
        found.map(|result| {
            result.and_then(|inner| {
                let flown = match &tolerances {
                    Some(tol) => Some(Trajectory::new(inner.segments.clone()).check_through(
                        &problem.waypoints,
                        &inner.velocities,
                        problem.accel_max,
                        tol,
                    )?),
                    None => None,
                };
                Ok(OptimizedPlan { inner, flown })
            })
        })
    };
    let run = if n <= ON_CALLING_THREAD {
        on_this_thread(py, plan)?
    } else {
        interruptible(py, move |cancel| plan(cancel))?
    };
    // The flag is only set together with an exception, returned above.
    let Some(result) = run else {
        return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
            "the waypoint optimiser was cancelled",
        ));
    };
    result.map_err(to_py_err)
}

/// `path_extent`'s result: `(largest, extent, close)`.
type Extent = (f64, f64, Option<(usize, f64)>);

/// `path_extent(waypoints)`: `(largest, extent, close)` of an (N, 3) array
/// (`tofly_core::PathExtent`): the largest coordinate in absolute value (NaN if any is NaN), the
/// largest coordinate difference from the first waypoint, and the first consecutive pair closer
/// than `MIN_SEPARATION` of the extent as `(i, distance)`, or None.
#[pyfunction]
pub fn path_extent(waypoints: &Bound<'_, PyAny>) -> PyResult<Extent> {
    let a = real_rows(waypoints, "waypoints", "N")?;
    check_rows3(&a, "waypoints", "N", None)?;
    let v = a.as_array();
    let w: Vec<_> = (0..v.nrows()).map(|i| row(&v, i)).collect();
    let p = PathExtent::of(&w);
    Ok((p.largest, p.extent, p.close))
}
