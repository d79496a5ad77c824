//! Costate-continuous waypoint velocities: minimise the total of exact two-point times.
//!
//! Through waypoints `w_0 … w_{N−1}` with free interior velocities `v_1 … v_{N−2}`, the
//! total flight time `Σ T_i(v_i, v_{i+1})` of exact minimum-time segments is a function of
//! those velocities whose gradient is free: `∂T_i/∂v_i = q_i(0)` and
//! `∂T_i/∂v_{i+1} = −q_i(T_i)` (math.md, "Costate, Hamiltonian, sensitivities"). Its
//! gradient at `v_i` is the jump of the velocity costate there, so a stationary point is
//! exactly a plan whose velocity costate — and with it the thrust direction — is continuous
//! through every waypoint (math.md, "Through many waypoints"): the optimum the paper leaves
//! open.
//!
//! The solver is Newton's method with the exact block-tridiagonal Hessian, a projection onto
//! the speed caps `‖v_i‖ ≤ c_i` and backtracking on the projected path (`newton.rs`), from
//! an initial guess or from two cheap ones at once (`starts.rs`). Every evaluation solves
//! each segment with the certified solver, warm-started from the same segment at the current
//! iterate ([`fn@crate::steer_with_hint`], which returns the same certified minimum as a
//! cold solve), so a segment can never sit on a slower extremal.
//!
//! Where Newton stops without descent (a hair off segments flown at one constant full
//! thrust, where `Σ T` has kinks and cliffs: the rows of a survey), a polish solves the
//! minimum principle through every waypoint by multiple shooting in the costates, where the
//! same conditions are smooth (`shooting.rs`); every segment is then solved again by the
//! certified solver and the polish is kept only if it verifies and does not raise the total.
//! In the race of the cheap starts (plans of at most 128 waypoints), the cautious run's first
//! step is this polish from its start alone, where it often converges at once (`starts.rs`).
//!
//! Bounded work. A problem has at most [`MAX_WAYPOINTS`] waypoints and a run at most
//! [`MAX_ITERATIONS`] Newton iterations; each iteration evaluates the total time (every
//! segment solved) at most [`MAX_TRIALS`] times and the Hessian once. A run therefore solves
//! at most `(1 + MAX_TRIALS · max_iterations) · (N − 1)` segments, plus at most three
//! polishes (two, and a first step in a race's run) of at most 300 Levenberg–Marquardt
//! iterations (each a closed-form Jacobian and at most 12 trials), and
//! [`optimize_velocities_from_cheap_starts`] runs two. The `_cancellable` variants stop
//! within one segment solve of a request (one Levenberg–Marquardt iteration in a polish) and
//! return no partial plan.

mod newton;
mod shooting;
mod starts;
mod stationarity;
#[cfg(test)]
mod tests;

use self::newton::Newton;
use crate::parallel::MIN_PER_TASK;
use crate::{Error, Segment, Vec3};
use std::sync::atomic::{AtomicBool, Ordering};

/// Largest number of waypoints of a [`WaypointProblem`]: a single flight rarely has more
/// than a few thousand (a 30-minute survey at 10 m/s with shots 30 m apart has 600), and a
/// plan on this many takes tens of seconds (docs/benchmarks.md, "Layout of the core").
/// Split longer missions.
pub const MAX_WAYPOINTS: usize = 10_000;

/// Largest [`OptimizerSettings::max_iterations`]: 50 times the default, far above what the
/// benchmarks' plans need (docs/benchmarks.md, "Layout of the core").
pub const MAX_ITERATIONS: usize = 10_000;

/// Consecutive waypoints must be at least this fraction of the path's extent (the largest
/// coordinate difference from the first waypoint) apart. A drone crosses a gap of 1e-9 of a
/// 20 m path in ~5e-11 s, where its thrust moves it by ~1e-20 m, far below the rounding of
/// the positions; gaps down to 1e-5 of the extent plan and verify.
pub const MIN_SEPARATION: f64 = 1e-5;

/// Trial steps of one line search at most (each halves the previous one): the number of
/// evaluations of the total time per Newton iteration.
pub const MAX_TRIALS: usize = 40;

/// Relative rounding allowed on a speed against its cap (a velocity rescaled onto its cap
/// may land a few units of rounding above it): end velocities may exceed their caps by this
/// fraction, as in Python's `tofly._validate.waypoint_problem`, and an interior speed within
/// it of the cap is on the cap.
const CAP_ROUNDING: f64 = 1e-12;

/// Plans of at most this many waypoints are worked on the calling thread (and in the race of
/// the cheap starts, the racing line on one of rayon's workers): each evaluation solves its
/// segments in one task, so the calling thread polls its [`Cancel`] throughout the run (and,
/// once its own run is over, while it waits for the racing line: every 200 µs). Longer plans
/// split their evaluations across rayon's threads, and run both starts on the pool.
pub const ON_CALLING_THREAD: usize = MIN_PER_TASK;

/// A caller's request to stop a run, polled before every segment solve and every
/// Levenberg–Marquardt iteration, on every thread of the run. Once it has returned `true`
/// it must go on returning `true`.
///
/// An [`AtomicBool`] set from another thread is one. A caller can also do its own polling in
/// [`Cancel::requested`] (Python's bindings check for signals there, every few milliseconds,
/// while the calling thread works the plan), provided it stays cheap: it is called about once
/// a microsecond.
pub trait Cancel: Sync {
    /// Whether the run is to stop.
    fn requested(&self) -> bool;
}

impl Cancel for AtomicBool {
    fn requested(&self) -> bool {
        self.load(Ordering::Relaxed)
    }
}

/// The requests to stop a Newton run, polled before every segment solve: the caller's
/// `cancel`, and in the race of the two cheap starts ([`starts`]), the other run's finding
/// that this one can no longer win.
#[derive(Clone, Copy)]
struct Halt<'a> {
    caller: &'a dyn Cancel,
    lost: Option<&'a AtomicBool>,
}

impl<'a> Halt<'a> {
    /// The caller's request alone.
    fn caller(cancel: &'a dyn Cancel) -> Self {
        Self {
            caller: cancel,
            lost: None,
        }
    }

    /// Whether the run is to stop: the caller cancelled it, or it lost the race.
    fn requested(&self) -> bool {
        self.caller.requested() || self.lost.is_some_and(|l| l.load(Ordering::Relaxed))
    }
}

/// The waypoint problem.
#[derive(Debug, Clone)]
pub struct WaypointProblem {
    /// Waypoints (m), at least two and at most [`MAX_WAYPOINTS`], consecutive ones at least
    /// [`MIN_SEPARATION`] of the path's extent apart.
    pub waypoints: Vec<Vec3>,
    /// Velocity at the first waypoint (m/s).
    pub start_velocity: Vec3,
    /// Velocity at the last waypoint (m/s).
    pub end_velocity: Vec3,
    /// Bound on the specific thrust (m/s²).
    pub accel_max: f64,
    /// Gravity (m/s²).
    pub gravity: Vec3,
    /// Largest speed at each waypoint (m/s); `f64::INFINITY` for none. Same length as
    /// `waypoints`.
    pub speed_caps: Vec<f64>,
}

/// Settings of [`optimize_velocities`], each with its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimizerSettings {
    /// Largest number of Newton iterations (default 200, at most [`MAX_ITERATIONS`]).
    pub max_iterations: usize,
    /// Stop when the optimality measure [`OptimizedPlan::stationarity`] is below this
    /// (default 1e-8): the normalised costate jump of math.md at every free waypoint.
    pub tolerance: f64,
}

impl Default for OptimizerSettings {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            tolerance: 1e-8,
        }
    }
}

/// Why [`optimize_velocities`] stopped.
///
/// The bindings export [`StopReason::ALL`] with each variant's [`code`](StopReason::code),
/// so that Python mirrors this enum member for member.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The optimality measure ([`OptimizedPlan::stationarity`]: the largest normalised
    /// costate jump, net of active caps and of the freedom of segments at full thrust)
    /// reached the tolerance.
    Converged,
    /// No step along the Newton or gradient path decreases the total time any more. This
    /// happens near a nonsmooth optimum: a segment whose end velocity is the fastest it can
    /// reach has a one-sided, unbounded gradient there (its own extremal is abnormal), so the
    /// jump cannot go to zero although the plan is stationary.
    NoDescent,
    /// The iteration limit was reached first.
    MaxIterations,
}

impl StopReason {
    /// Every variant, in declaration order.
    pub const ALL: [StopReason; 3] = [
        StopReason::Converged,
        StopReason::NoDescent,
        StopReason::MaxIterations,
    ];

    /// The reason as a lower-case code: `"converged"`, `"no_descent"`, `"max_iterations"`
    /// (the values of Python's `tofly.StopReason`).
    pub fn code(self) -> &'static str {
        match self {
            StopReason::Converged => "converged",
            StopReason::NoDescent => "no_descent",
            StopReason::MaxIterations => "max_iterations",
        }
    }
}

/// Result of [`optimize_velocities`].
#[derive(Debug, Clone)]
pub struct OptimizedPlan {
    /// Velocity at every waypoint (m/s).
    pub velocities: Vec<Vec3>,
    /// The exact segments between consecutive waypoints.
    pub segments: Vec<Segment>,
    /// Newton iterations (a race's first polish counts as one).
    pub iterations: usize,
    /// Evaluations of the total time (each solves every segment).
    pub evaluations: usize,
    /// `accel_max · max_i ‖P(v − ∇T) − v‖_i`: zero at a stationary point where `Σ T` is
    /// differentiable.
    pub projected_gradient: f64,
    /// The optimality measure that decides [`StopReason::Converged`]: the projected gradient,
    /// or where a segment flies at full thrust in a fixed direction (a kink of `Σ T`),
    /// `accel_max` times the largest residual of the generalised gradient plus the normal
    /// cones of the caps (`stationarity.rs`).
    pub stationarity: f64,
    /// Why the iteration stopped.
    pub stop: StopReason,
}

impl WaypointProblem {
    fn validate(&self) -> Result<(), Error> {
        let n = self.waypoints.len();
        if n < 2 {
            return Err(Error::InvalidInput(format!(
                "need at least 2 waypoints, got {n}"
            )));
        }
        if n > MAX_WAYPOINTS {
            return Err(Error::InvalidInput(format!(
                "{n} waypoints, more than the limit of {MAX_WAYPOINTS}: split the path into \
                 plans of at most {MAX_WAYPOINTS} waypoints"
            )));
        }
        if self.speed_caps.len() != n {
            return Err(Error::InvalidInput(format!(
                "speed_caps must have one entry per waypoint ({n}), got {}",
                self.speed_caps.len()
            )));
        }
        if !(self.accel_max.is_finite() && self.accel_max > 0.0) {
            return Err(Error::InvalidInput(format!(
                "accel_max must be a finite positive number, got {}",
                self.accel_max
            )));
        }
        if let Some(i) = self
            .waypoints
            .iter()
            .position(|w| !w.iter().all(|x| x.is_finite()))
        {
            return Err(Error::InvalidInput(format!("waypoint {i} must be finite")));
        }
        for (v, name) in [
            (self.start_velocity, "start_velocity"),
            (self.end_velocity, "end_velocity"),
            (self.gravity, "gravity"),
        ] {
            if !v.iter().all(|x| x.is_finite()) {
                return Err(Error::InvalidInput(format!("{name} must be finite")));
            }
        }
        if let Some(i) = self.speed_caps.iter().position(|c| c.is_nan() || *c < 0.0) {
            return Err(Error::InvalidInput(format!(
                "speed cap {i} must be >= 0, got {}",
                self.speed_caps[i]
            )));
        }
        self.check_separation()?;
        for (v, name, c) in [
            (self.start_velocity, "start_velocity", self.speed_caps[0]),
            (self.end_velocity, "end_velocity", self.speed_caps[n - 1]),
        ] {
            if v.norm() > c * (1.0 + CAP_ROUNDING) {
                return Err(Error::InvalidInput(format!(
                    "{name} exceeds its speed cap {c}"
                )));
            }
        }
        Ok(())
    }

    /// Refuses consecutive waypoints closer than [`MIN_SEPARATION`] of the path's extent.
    fn check_separation(&self) -> Result<(), Error> {
        let path = PathExtent::of(&self.waypoints);
        match path.close {
            Some((i, gap)) if gap == 0.0 || path.extent == 0.0 => {
                Err(Error::InvalidInput(format!(
                    "waypoints {i} and {} coincide; remove consecutive duplicates",
                    i + 1
                )))
            }
            Some((i, gap)) => Err(Error::InvalidInput(format!(
                "waypoints {i} and {} are {gap:e} m apart, closer than {MIN_SEPARATION:e} of \
                 the path's extent ({extent:e} m); merge them",
                i + 1,
                extent = path.extent
            ))),
            None => Ok(()),
        }
    }
}

/// The sizes of a path that its checks need: the separation check of every entry point, and
/// Python's `tofly._validate.waypoint_problem`, which words its own errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathExtent {
    /// The largest coordinate in absolute value, m: NaN if any coordinate is NaN.
    pub largest: f64,
    /// The largest coordinate difference from the first waypoint (the ∞-norm), m.
    pub extent: f64,
    /// The first consecutive pair `(i, i + 1)` closer than [`MIN_SEPARATION`] of the extent
    /// (or coinciding, or any pair if the extent is zero), with its distance, m.
    pub close: Option<(usize, f64)>,
}

impl PathExtent {
    /// The extent of `waypoints` (none: all zero).
    pub fn of(waypoints: &[Vec3]) -> Self {
        let first = waypoints.first().copied().unwrap_or_else(Vec3::zeros);
        let (mut largest, mut extent) = (0.0f64, 0.0f64);
        for w in waypoints {
            for c in w.iter() {
                // NaN is the largest of all (`f64::max` would drop it).
                if c.is_nan() || c.abs() > largest {
                    largest = c.abs();
                }
            }
            extent = extent.max((w - first).amax());
        }
        let close = waypoints.windows(2).enumerate().find_map(|(i, w)| {
            let gap = (w[1] - w[0]).norm();
            (gap == 0.0 || extent == 0.0 || gap < MIN_SEPARATION * extent).then_some((i, gap))
        });
        Self {
            largest,
            extent,
            close,
        }
    }
}

fn check_settings(settings: &OptimizerSettings) -> Result<(), Error> {
    if !(settings.tolerance.is_finite() && settings.tolerance > 0.0) {
        return Err(Error::InvalidInput(format!(
            "tolerance must be a finite positive number, got {}",
            settings.tolerance
        )));
    }
    if settings.max_iterations > MAX_ITERATIONS {
        return Err(Error::InvalidInput(format!(
            "max_iterations must be at most {MAX_ITERATIONS}, got {}",
            settings.max_iterations
        )));
    }
    Ok(())
}

fn check_near(p: &WaypointProblem, near: Option<&[Segment]>) -> Result<(), Error> {
    let m = p.waypoints.len() - 1;
    match near {
        Some(segs) if segs.len() != m => Err(Error::InvalidInput(format!(
            "a warm start needs {m} segments, one per segment of the plan, got {}",
            segs.len()
        ))),
        _ => Ok(()),
    }
}

fn check_init(p: &WaypointProblem, init: &[Vec3]) -> Result<(), Error> {
    let n = p.waypoints.len();
    if init.len() != n {
        return Err(Error::InvalidInput(format!(
            "init must have {n} velocities, got {}",
            init.len()
        )));
    }
    if let Some(i) = init.iter().position(|x| !x.iter().all(|c| c.is_finite())) {
        return Err(Error::InvalidInput(format!(
            "init velocity {i} must be finite"
        )));
    }
    Ok(())
}

/// Minimises the total flight time over the interior waypoint velocities, from `init`.
///
/// Newton's method on `Σ T_i` with the exact gradient (the costate jumps) and the exact
/// block-tridiagonal Hessian ([`Segment::velocity_hessian`]), globalised by a
/// Levenberg–Marquardt shift and backtracking on the projected path. A waypoint whose
/// speed sits on its cap with the gradient pushing outwards is held on the sphere: its
/// radial direction is removed from the step, and the step is projected back onto the
/// cap. A zero cap fixes the velocity at zero.
///
/// Every evaluation solves each segment with the certified solver, which returns the
/// smallest reachable time for its boundary data and never a slower extremal; a trial
/// point whose segments cannot be solved is rejected like one that does not descend.
///
/// Work: at most `(1 + MAX_TRIALS · max_iterations) · (N − 1)` segment solves (module
/// documentation); more than [`MAX_WAYPOINTS`] waypoints or [`MAX_ITERATIONS`] iterations
/// are refused with [`Error::InvalidInput`].
pub fn optimize_velocities(
    p: &WaypointProblem,
    init: &[Vec3],
    settings: &OptimizerSettings,
) -> Result<OptimizedPlan, Error> {
    optimize_velocities_cancellable(p, init, settings, &AtomicBool::new(false))
        .unwrap_or_else(|| Err(Error::Solver("cancelled".into())))
}

/// [`optimize_velocities`] that stops when `cancel` is requested (an [`AtomicBool`] set from
/// another thread, or any [`Cancel`]).
///
/// `cancel` is polled before every segment solve, so the call returns within about one
/// solve (microseconds) of the request. Returns `None` if it was requested before the run
/// ended: no partial plan, even if one was nearly done.
pub fn optimize_velocities_cancellable(
    p: &WaypointProblem,
    init: &[Vec3],
    settings: &OptimizerSettings,
    cancel: &dyn Cancel,
) -> Option<Result<OptimizedPlan, Error>> {
    optimize_velocities_near_cancellable(p, init, None, settings, cancel)
}

/// [`optimize_velocities_cancellable`] warm-started from `near`, one segment per segment of
/// `p` (a previous plan's, for a replan in a real-time loop): the first evaluation reuses
/// each segment of `near` whose problem is exactly this plan's segment (it is a certified
/// solve of that very problem) and solves the others warm-started from it
/// ([`fn@crate::steer_with_hint`], still certified). The result is the same certified plan
/// as without `near`, to the solver's tolerance; only the work differs.
pub fn optimize_velocities_near_cancellable(
    p: &WaypointProblem,
    init: &[Vec3],
    near: Option<&[Segment]>,
    settings: &OptimizerSettings,
    cancel: &dyn Cancel,
) -> Option<Result<OptimizedPlan, Error>> {
    if let Err(e) = p
        .validate()
        .and_then(|()| check_settings(settings))
        .and_then(|()| check_init(p, init))
        .and_then(|()| check_near(p, near))
    {
        return Some(Err(e));
    }
    let halt = Halt::caller(cancel);
    let result = Newton::start_near(p, init, near, halt).map(|run| run.run(p, settings, halt));
    // The flag only ever goes from false to true: set now means it was set during the run,
    // and whatever the run returned may be cut short.
    (!cancel.requested()).then_some(result)
}

/// [`optimize_velocities`] from the two cheap starts at once, with no initial guess needed.
///
/// Newton runs from a cautious guess (bisector directions, rest-to-rest speeds over the
/// shorter leg, shrunk by the turn; suits weak drones and dense surveys) and from a
/// racing-line guess (turn-radius speeds with forward and backward passes; suits agile
/// drones on open tracks) race on two threads. The one that converges in fewer Newton
/// iterations is returned (the cautious run on a tie); if neither converges, the one with
/// the smaller total. That is the plan of lockstep rounds, one iteration of each per round:
/// the choice depends only on iteration counts, never on timing, so the result is
/// deterministic. Each run stops as soon as it can no longer win, so with a second core the
/// wall time is about that of the faster run.
///
/// Work: at most twice that of [`optimize_velocities`], with the same limits, and one polish
/// more (the cautious run's first step, at most 40 iterations of the shooting system).
pub fn optimize_velocities_from_cheap_starts(
    p: &WaypointProblem,
    settings: &OptimizerSettings,
) -> Result<OptimizedPlan, Error> {
    optimize_velocities_from_cheap_starts_cancellable(p, settings, &AtomicBool::new(false))
        .unwrap_or_else(|| Err(Error::Solver("cancelled".into())))
}

/// [`optimize_velocities_from_cheap_starts`] that stops when `cancel` is set, as
/// [`optimize_velocities_cancellable`] does: `None` if it was set before the run ended.
pub fn optimize_velocities_from_cheap_starts_cancellable(
    p: &WaypointProblem,
    settings: &OptimizerSettings,
    cancel: &dyn Cancel,
) -> Option<Result<OptimizedPlan, Error>> {
    if let Err(e) = p.validate().and_then(|()| check_settings(settings)) {
        return Some(Err(e));
    }
    let result = starts::from_cheap_starts(p, settings, cancel);
    (!cancel.requested()).then_some(result)
}
