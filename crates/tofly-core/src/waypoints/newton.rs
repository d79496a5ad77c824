//! Newton's method on the total flight time `Σ T_i` over the interior waypoint velocities
//! (math.md, "Through many waypoints").
//!
//! The model is exact: the gradient is the jump of the velocity costate at each waypoint
//! ([`crate::Segment::sensitivities`]) and the Hessian is block tridiagonal, one 6×6 block
//! per segment ([`crate::Segment::velocity_hessian`]). One iteration ([`Newton::step`])
//! reduces the model to the free directions ([`Newton::reduced_model`]: Bertsekas'
//! ε-active set on the speed caps), solves it with a Levenberg–Marquardt shift
//! ([`Newton::newton_direction`]), backtracks on the projected path
//! ([`Newton::line_search`]) and adapts the shift ([`Newton::accept`]).

use super::shooting::{can_polish, polish, MAX_STEPS};
use super::stationarity::{snap, stationarity, SATURATION};
use super::{Halt, OptimizedPlan, OptimizerSettings, StopReason, WaypointProblem};
use super::{CAP_ROUNDING, MAX_TRIALS};
use crate::linalg::{solve_block_tridiagonal, ShiftSchedule, ARMIJO_FRACTION};
use crate::parallel::MIN_PER_TASK;
use crate::steer::reaches_goal;
use crate::trajectory::{velocity_allowance, PLAN_VELOCITY_FLOOR, PLAN_VELOCITY_RTOL};
use crate::{steer, steer_with_hint, Error, Problem, Segment, Vec3, VelocityHessian};
use nalgebra::Matrix3;
use rayon::prelude::*;

/// Largest entry of a segment's velocity Hessian, in units of `1 / (accel_max² T)`, taken
/// as genuine: far above the entries of genuine Hessians, far below those of near-singular
/// implicit solves, on which Newton stalls (docs/benchmarks.md, "Layout of the core").
const HESSIAN_BOUND: f64 = 1e12;
/// Widest band below a cap (m/s) in which a waypoint pushed outwards counts as on the cap.
const MAX_ACTIVE_BAND: f64 = 0.01;
/// Levenberg–Marquardt shifts tried per iteration before the model counts as never
/// positive definite.
const MAX_SHIFTS: usize = 60;
/// The shift schedule, in units of the mean diagonal curvature of the model.
const SHIFT: ShiftSchedule = ShiftSchedule {
    floor: 1e-8,
    cut: 1e-12,
};
/// The noise of the total time relative to itself: each segment's time is certified to a
/// gauge of 1 ± 1e-13, and cold and warm solves differ by that much.
const TOTAL_TIME_NOISE: f64 = 1e-12;
/// Snaps onto full thrust per run at most ([`Newton::snap`]).
const MAX_SNAPS: usize = 8;
/// Multiple-shooting polishes tried per run ([`Newton::polish`]): each is a few dozen
/// Jacobians of the whole plan, and one from a plan it did not improve rarely succeeds later.
const MAX_POLISHES: usize = 2;
/// A polished segment is the certified one when their times agree to this fraction: the
/// shooting system is solved to 1e-12, and the certified time to a gauge of 1e-13, which at a
/// segment flown at one constant full thrust (flat in `T` there) moved it by up to 7e-12 on the
/// collinear rows of 2 to 50 waypoints (with 1e-12, 14 of their 147 plans stopped uncertified).
const SAME_TIME: f64 = 1e-10;
/// Levenberg–Marquardt iterations of a run's first polish ([`Newton::polishing_first`]) at
/// most. On the 600 plans of `benches/bench_random_plans.py`, 559 of the 598 first polishes
/// converged, all but 3 of them within 36 iterations; of the other 39, 25 ran past 40 (7 to the
/// limit of 300), and the 39 took as much time as the 559. Past this budget the run goes on
/// with Newton's steps, from the polish's iterate if that lowered the total. With 25 the 600
/// plans took as long in all, and the slowest took 8.8× its time in the previous build (4.1×
/// with 40).
const FIRST_POLISH_STEPS: usize = 40;
/// Halvings of a line search before a polish is tried, while one remains (a step of 1/4 of
/// Newton's). With the shooting's Jacobian in closed form the polish costs about one Newton
/// iteration's evaluations on a track, and it converges where Newton would take many short steps:
/// with 2 instead of 4, 600 of 600 seeded random plans converge (598), every climbing row of
/// `benches/bench_rows.py` from the cheap start (70 of 72), the hypotrochoid track in 6
/// evaluations (20) and the race in 5 (14), with the same totals to 2e-11. With 1, one random
/// plan and one climbing row stalled. (With 10, long ago, a grid's first iteration spent ten
/// evaluations before its polish.)
const TRIALS_BEFORE_POLISH: usize = 2;

/// Whether [`WaypointProblem::solve_all`] may take a segment of `near` as the solve of an
/// identical problem: only where `near` holds certified solves (a previous plan's), never the
/// polish's extremals, which the certified solver must check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reuse {
    Identical,
    Never,
}

impl WaypointProblem {
    /// Segments and total time for the full velocity list, each segment warm-started from
    /// the matching segment of `near` if given ([`steer_with_hint`]: still certified).
    /// Once `halt` is set the remaining segments fail unsolved (the caller checks
    /// `halt`).
    ///
    /// A trial point (`near` given) also fails unless every segment ends at its velocity
    /// within a plan's verification ([`reach_their_velocities`]), so that no step, snap or
    /// polish moves the run onto a plan that its final check would refuse.
    pub(super) fn evaluate(
        &self,
        v: &[Vec3],
        near: Option<&[Segment]>,
        halt: Halt<'_>,
    ) -> Result<(f64, Vec<Segment>), Error> {
        let (total, segments) = self.solve_all(v, near, Reuse::Never, halt)?;
        if near.is_some() && !reach_their_velocities(&segments, v) {
            return Err(Error::Solver(
                "a segment ends beyond the plan's velocity tolerance".into(),
            ));
        }
        Ok((total, segments))
    }

    /// [`WaypointProblem::evaluate`] without the check of the end velocities; with
    /// [`Reuse::Identical`], a segment of `near` whose problem is exactly the one to solve is
    /// taken as it is (`near` must then hold certified solves).
    fn solve_all(
        &self,
        v: &[Vec3],
        near: Option<&[Segment]>,
        reuse: Reuse,
        halt: Halt<'_>,
    ) -> Result<(f64, Vec<Segment>), Error> {
        let solve = |i: usize| {
            if halt.requested() {
                return Err(Error::Solver("cancelled".into()));
            }
            let problem = self.segment_problem(v, i);
            match near {
                // The same problem, bit for bit: its certified solve is already at hand.
                Some(segs) if reuse == Reuse::Identical && segs[i].problem == problem => {
                    Ok(segs[i])
                }
                Some(segs) => steer_with_hint(&problem, &segs[i]),
                None => steer(&problem),
            }
        };
        let segments = (0..self.waypoints.len() - 1)
            .into_par_iter()
            .with_min_len(MIN_PER_TASK)
            .map(solve)
            .collect::<Result<Vec<_>, _>>()?;
        Ok((total_time(&segments), segments))
    }

    /// Segment `i`'s two-point problem at the velocities `v`.
    pub(super) fn segment_problem(&self, v: &[Vec3], i: usize) -> Problem {
        Problem {
            start_position: self.waypoints[i],
            start_velocity: v[i],
            end_position: self.waypoints[i + 1],
            end_velocity: v[i + 1],
            accel_max: self.accel_max,
            gravity: self.gravity,
        }
    }

    /// `accel_max · max_i ‖P(v − g) − v‖_i` over the interior waypoints.
    fn projected_gradient(&self, v: &[Vec3], g: &[Vec3]) -> f64 {
        let n = v.len();
        let mut trial: Vec<Vec3> = v.iter().zip(g).map(|(x, d)| x - d).collect();
        self.project(&mut trial);
        (1..n.saturating_sub(1))
            .map(|i| (trial[i] - v[i]).norm())
            .fold(0.0, f64::max)
            * self.accel_max
    }

    /// The optimality measure at `v`: the projected gradient `pg`, or where some segment flies
    /// at full thrust, the measure at nonsmooth points alone (the costate a solve returns for
    /// such a segment need not be a member of its family, so `pg` is no bound there).
    fn measure(&self, v: &[Vec3], segs: &[Segment], pg: f64) -> f64 {
        stationarity(self, v, segs).unwrap_or(pg)
    }

    /// Clips the interior velocities to their caps (the end velocities are the user's).
    fn project(&self, v: &mut [Vec3]) {
        let n = v.len();
        for (x, &c) in v
            .iter_mut()
            .zip(&self.speed_caps)
            .take(n.saturating_sub(1))
            .skip(1)
        {
            let s = x.norm();
            if s > c {
                *x *= c / s;
            }
        }
    }
}

/// The Newton model of the total time: gradient and block-tridiagonal Hessian over all
/// waypoint velocities (blocks for the fixed end velocities are computed and ignored).
///
/// The curvature is computed only when a step needs it ([`Model::with_curvature`]): at an
/// iterate that has converged (the last of every run, and the first of a warm replan that
/// starts at the optimum) the Hessians, the costliest part of an evaluation, are never
/// formed.
struct Model {
    grad: Vec<Vec3>,
    /// `∂²/∂v_i²`; empty until the curvature is computed.
    diag: Vec<Matrix3<f64>>,
    /// `∂²/∂v_i∂v_{i+1}`; empty until the curvature is computed.
    upper: Vec<Matrix3<f64>>,
}

impl Model {
    /// The gradient at `segs`, the jump of the velocity costate at each waypoint, without
    /// the curvature.
    fn gradient(segs: &[Segment]) -> Model {
        let mut grad = vec![Vec3::zeros(); segs.len() + 1];
        for (i, s) in segs.iter().enumerate() {
            let sens = s.sensitivities();
            grad[i] += sens.start_velocity;
            grad[i + 1] += sens.end_velocity;
        }
        Model {
            grad,
            diag: Vec::new(),
            upper: Vec::new(),
        }
    }

    /// Whether the curvature has been computed.
    fn has_curvature(&self) -> bool {
        !self.diag.is_empty()
    }

    /// The model at `segs` with its curvature; once `halt` is set the remaining Hessians
    /// are skipped (zero), and the caller, which checks `halt`, discards the model.
    fn with_curvature(segs: &[Segment], halt: Halt<'_>) -> Model {
        let n = segs.len() + 1;
        let hessians: Vec<VelocityHessian> = segs
            .par_iter()
            .with_min_len(MIN_PER_TASK)
            // A segment whose Hessian is undefined (singular implicit system) contributes
            // none; the Levenberg–Marquardt shift then supplies the curvature. So does one
            // from a numerically singular system, which comes out finite but absurd.
            .map(|s| {
                if halt.requested() {
                    return VelocityHessian::zeros();
                }
                s.velocity_hessian()
                    .filter(|h| {
                        let a = s.problem().accel_max;
                        h.abs().max() * a * a * s.duration() <= HESSIAN_BOUND
                    })
                    .unwrap_or_else(VelocityHessian::zeros)
            })
            .collect();
        let mut m = Model {
            grad: vec![Vec3::zeros(); n],
            diag: vec![Matrix3::zeros(); n],
            upper: vec![Matrix3::zeros(); n - 1],
        };
        for (i, (s, h)) in segs.iter().zip(&hessians).enumerate() {
            let sens = s.sensitivities();
            m.grad[i] += sens.start_velocity;
            m.grad[i + 1] += sens.end_velocity;
            m.diag[i] += h.fixed_view::<3, 3>(0, 0);
            m.diag[i + 1] += h.fixed_view::<3, 3>(3, 3);
            // Symmetrise: the implicit solve is symmetric only to rounding.
            m.upper[i] =
                (h.fixed_view::<3, 3>(0, 3) + h.fixed_view::<3, 3>(3, 0).transpose()) * 0.5;
        }
        m
    }
}

/// The model on the interior velocities only, with the active caps held.
struct Reduced {
    diag: Vec<Matrix3<f64>>,
    upper: Vec<Matrix3<f64>>,
    grad: Vec<Vec3>,
    /// The mean curvature `tr(∂²/∂v_i²)/3`, the unit of the shift (one if undefined).
    scale: f64,
}

/// An accepted trial point of a line search.
struct Trial {
    velocities: Vec<Vec3>,
    total_time: f64,
    segments: Vec<Segment>,
    /// The accepted step length.
    step: f64,
    /// Whether the first trial step was accepted.
    first: bool,
}

/// How a line search ended.
enum Search {
    Accepted(Trial),
    /// No trial step decreased the total time.
    NoDescent,
    /// `cancel` was set.
    Cancelled,
}

/// One Newton run on the total time: its iterate and its state between steps.
pub(super) struct Newton {
    velocities: Vec<Vec3>,
    pub(super) total_time: f64,
    segments: Vec<Segment>,
    model: Model,
    projected_gradient: f64,
    /// The optimality measure: the smaller of the projected gradient and the measure at
    /// nonsmooth points (`stationarity.rs`).
    stationarity: f64,
    /// The Levenberg–Marquardt shift, in units of [`Reduced::scale`].
    shift: f64,
    /// The first trial step of the next line search: twice the last accepted one, capped at
    /// the full step. A run whose Newton steps are all too long (caps, cliffs) then does not
    /// pay for the same halvings again at every iteration.
    first_step: f64,
    iterations: usize,
    evaluations: usize,
    /// Snaps taken ([`Newton::snap`]), at most [`MAX_SNAPS`].
    snaps: usize,
    /// Polishes tried ([`Newton::polish`]), at most [`MAX_POLISHES`].
    polishes: usize,
    /// Whether the first iteration is a polish alone ([`Newton::polishing_first`]).
    polish_first: bool,
    pub(super) stop: Option<StopReason>,
}

impl Newton {
    /// The run at `init`, with the end velocities set to the user's and the interior ones
    /// clipped to their caps.
    pub(super) fn start(p: &WaypointProblem, init: &[Vec3], halt: Halt<'_>) -> Result<Self, Error> {
        Self::start_near(p, init, None, halt)
    }

    /// [`Newton::start`] with the first evaluation warm-started from `near`
    /// ([`super::optimize_velocities_near_cancellable`]).
    pub(super) fn start_near(
        p: &WaypointProblem,
        init: &[Vec3],
        near: Option<&[Segment]>,
        halt: Halt<'_>,
    ) -> Result<Self, Error> {
        let v = Self::start_velocities(p, init);
        let (f, segs) = match near {
            Some(near) => p.solve_all(&v, Some(near), Reuse::Identical, halt)?,
            None => p.evaluate(&v, None, halt)?,
        };
        Ok(Self::at(p, v, f, segs))
    }

    /// The velocities a run from `init` starts at: the end velocities set to the user's and
    /// the interior ones clipped to their caps.
    pub(super) fn start_velocities(p: &WaypointProblem, init: &[Vec3]) -> Vec<Vec3> {
        let n = p.waypoints.len();
        let mut v = init.to_vec();
        v[0] = p.start_velocity;
        v[n - 1] = p.end_velocity;
        p.project(&mut v);
        v
    }

    /// The run at velocities `v` ([`Newton::start_velocities`]) with their segments `segs`
    /// solved and their total `f`.
    pub(super) fn at(p: &WaypointProblem, v: Vec<Vec3>, f: f64, segs: Vec<Segment>) -> Self {
        let m = Model::gradient(&segs);
        let pg = p.projected_gradient(&v, &m.grad);
        let measure = p.measure(&v, &segs, pg);
        Self {
            velocities: v,
            total_time: f,
            segments: segs,
            model: m,
            projected_gradient: pg,
            stationarity: measure,
            shift: 0.0,
            first_step: 1.0,
            iterations: 0,
            evaluations: 1,
            snaps: 0,
            polishes: 0,
            polish_first: false,
            stop: None,
        }
    }

    /// The run with its first iteration a polish alone, from the start itself: there the
    /// multiple-shooting system often converges in a few Levenberg–Marquardt iterations where
    /// Newton on the total time takes several steps (on the pmm tracks 8–10 iterations of the
    /// system's, where the race had taken 2–7 Newton steps, two of them with a polish, in about
    /// half the time: docs/benchmarks.md, "Session 12"). The polish's usual checks decide
    /// whether it is taken; it runs at most [`FIRST_POLISH_STEPS`] iterations and does not
    /// count against [`MAX_POLISHES`]. A run whose polish is not taken or does not converge
    /// goes on with Newton's steps. Where no polish can be posed (an interior waypoint capped at
    /// zero speed) the run is a plain one.
    pub(super) fn polishing_first(mut self, p: &WaypointProblem) -> Self {
        self.polish_first = can_polish(p);
        self
    }

    /// Whether the iterate is stationary (the measure below the tolerance, or no interior
    /// waypoint); the run is then converged. Checked at every step, and by the race at the
    /// start, where it converges after no iteration.
    pub(super) fn stop_if_stationary(
        &mut self,
        p: &WaypointProblem,
        settings: &OptimizerSettings,
    ) -> bool {
        let done = self.stationarity <= settings.tolerance || p.waypoints.len() <= 2;
        if done {
            self.stop = Some(StopReason::Converged);
        }
        done
    }

    /// Steps until the run stops or `halt` is requested.
    pub(super) fn run(
        mut self,
        p: &WaypointProblem,
        settings: &OptimizerSettings,
        halt: Halt<'_>,
    ) -> OptimizedPlan {
        while self.stop.is_none() && !halt.requested() {
            self.step(p, settings, halt);
        }
        self.finish()
    }

    /// One iteration (a Newton step, or the first polish of a run [`Newton::polishing_first`]);
    /// sets `stop` when the run is over. Returns early, with the iterate unchanged, once `halt`
    /// is requested.
    pub(super) fn step(
        &mut self,
        p: &WaypointProblem,
        settings: &OptimizerSettings,
        halt: Halt<'_>,
    ) {
        if self.stop_if_stationary(p, settings) {
            return;
        }
        if self.iterations >= settings.max_iterations {
            self.stop = Some(StopReason::MaxIterations);
            return;
        }
        if self.polish_first && self.iterations == 0 {
            self.iterations = 1;
            // Not one of the MAX_POLISHES of the stalls.
            let stalls = self.polishes;
            let taken = self.polish(p, FIRST_POLISH_STEPS, halt);
            self.polishes = stalls;
            if taken && !halt.requested() && self.stationarity <= settings.tolerance {
                self.stop = Some(StopReason::Converged);
            }
            return;
        }
        if !self.model.has_curvature() {
            self.model = Model::with_curvature(&self.segments, halt);
            if halt.requested() {
                return;
            }
        }
        self.iterations += 1;
        let reduced = self.reduced_model(p);
        let Some(direction) = self.newton_direction(&reduced) else {
            // The shifted model never became positive definite.
            self.stop = Some(StopReason::NoDescent);
            return;
        };
        // While a polish remains, the search stops after [`TRIALS_BEFORE_POLISH`] halvings: a
        // Newton step cut back that far is at a kink, where the polish is the way on. If
        // neither a snap nor the polish helps, the remaining halvings follow.
        let short = self.polishes < MAX_POLISHES;
        let first = if short {
            TRIALS_BEFORE_POLISH
        } else {
            MAX_TRIALS
        };
        let mut search = self.line_search(p, &direction, 0..first, halt);
        if matches!(search, Search::NoDescent) {
            let taken = self.snap(p, halt) || self.polish(p, MAX_STEPS, halt);
            // A snap or polish cut short by `halt` proves nothing: the run is discarded.
            if halt.requested() {
                return;
            }
            if taken {
                self.converge_if_stationary(settings, halt);
                return;
            }
            if short {
                search = self.line_search(p, &direction, first..MAX_TRIALS, halt);
            }
        }
        match search {
            Search::Accepted(trial) => {
                self.accept(p, trial);
                self.converge_if_stationary(settings, halt);
            }
            Search::NoDescent => self.stop = Some(StopReason::NoDescent),
            Search::Cancelled => {}
        }
    }

    /// Converged at the iteration that made the iterate stationary, not at the next one's check:
    /// in the race of the cheap starts the step a run converges at decides (`starts.rs`), and a
    /// run one step behind waited for the other's whole next step (with a stall's polish, up to
    /// 23 ms of a 24 ms plan, where the winner had converged at 11 ms: docs/benchmarks.md,
    /// "Session 16"). The plan is the same, with the same iterations.
    fn converge_if_stationary(&mut self, settings: &OptimizerSettings, halt: Halt<'_>) {
        if !halt.requested() && self.stationarity <= settings.tolerance {
            self.stop = Some(StopReason::Converged);
        }
    }

    /// The model on the interior velocities, with the active caps held.
    ///
    /// Bertsekas' ε-active set: a waypoint within ε of its cap, with the gradient pushing
    /// outwards, is held at its radius, so that the Newton step of the free ones is not
    /// clipped by the projection. ε shrinks with the projected gradient (m/s).
    fn reduced_model(&self, p: &WaypointProblem) -> Reduced {
        let n = p.waypoints.len();
        let (v, m) = (&self.velocities, &self.model);
        let mut diag = m.diag[1..n - 1].to_vec();
        let mut upper = m.upper[1..n - 2].to_vec();
        let mut g = m.grad[1..n - 1].to_vec();
        let scale = diag.iter().map(|d| d.trace().abs() / 3.0).sum::<f64>() / diag.len() as f64;
        let scale = if scale.is_finite() && scale > 0.0 {
            scale
        } else {
            1.0
        };
        let eps = (self.projected_gradient / p.accel_max).min(MAX_ACTIVE_BAND);
        for k in 0..diag.len() {
            let (cap, vi) = (p.speed_caps[k + 1], v[k + 1]);
            let near = vi.norm() >= cap * (1.0 - CAP_ROUNDING) - eps * cap;
            let held = if cap == 0.0 {
                Some(Matrix3::zeros())
            } else if near && vi.norm() > 0.0 && g[k].dot(&vi) < 0.0 {
                let u = vi.normalize();
                Some(Matrix3::identity() - u * u.transpose())
            } else {
                None
            };
            if let Some(proj) = held {
                // On the sphere ‖v‖ = c the second-order model gains the curvature of the
                // constraint, (−∇T·u/c) P, positive when the gradient pushes outwards.
                let curv = if cap > 0.0 && vi.norm() > 0.0 {
                    (-g[k].dot(&vi) / vi.norm()).max(0.0) / cap
                } else {
                    0.0
                };
                diag[k] =
                    proj * diag[k] * proj + proj * curv + (Matrix3::identity() - proj) * scale;
                g[k] = proj * g[k];
                if k > 0 {
                    upper[k - 1] *= proj;
                }
                if k + 1 < diag.len() {
                    upper[k] = proj * upper[k];
                }
            }
        }
        Reduced {
            diag,
            upper,
            grad: g,
            scale,
        }
    }

    /// The Newton step of the reduced model, shifted until the model is positive definite;
    /// `None` if it never is.
    fn newton_direction(&mut self, r: &Reduced) -> Option<Vec<Vec3>> {
        let rhs: Vec<Vec3> = r.grad.iter().map(|x| -x).collect();
        for _ in 0..MAX_SHIFTS {
            if let Some(d) = solve_block_tridiagonal(&r.diag, &r.upper, self.shift * r.scale, &rhs)
            {
                return Some(d);
            }
            self.shift = SHIFT.raise(self.shift);
        }
        None
    }

    /// Backtracking along `direction`, projected onto the caps: the trials `trials` of the
    /// halvings from the current first step.
    fn line_search(
        &mut self,
        p: &WaypointProblem,
        direction: &[Vec3],
        trials: std::ops::Range<usize>,
        halt: Halt<'_>,
    ) -> Search {
        let n = p.waypoints.len();
        let (v, grad) = (&self.velocities, &self.model.grad);
        let mut step = self.first_step * 0.5f64.powi(trials.start as i32);
        for trial_index in trials {
            if halt.requested() {
                return Search::Cancelled;
            }
            let mut trial = v.clone();
            for (k, d) in direction.iter().enumerate() {
                trial[k + 1] += d * step;
            }
            p.project(&mut trial);
            let decrease: f64 = (1..n - 1).map(|i| grad[i].dot(&(trial[i] - v[i]))).sum();
            if decrease < 0.0 {
                self.evaluations += 1;
                if let Ok((ft, st)) = p.evaluate(&trial, Some(&self.segments), halt) {
                    // Near the optimum the decrease is below the noise of the total. There a
                    // step that does not raise the total beyond the noise is taken, and the
                    // gradient decides convergence. A step over a cliff (a segment falling
                    // onto a slower extremal) raises it far more.
                    let noise = TOTAL_TIME_NOISE * self.total_time;
                    if ft <= self.total_time + ARMIJO_FRACTION * decrease
                        || (-decrease <= noise && ft <= self.total_time + noise)
                    {
                        return Search::Accepted(Trial {
                            velocities: trial,
                            total_time: ft,
                            segments: st,
                            step,
                            first: trial_index == 0,
                        });
                    }
                }
            }
            step *= 0.5;
        }
        Search::NoDescent
    }

    /// Where no step descends, puts the nearly saturated segments exactly at full thrust
    /// ([`snap`]): the kink of `Σ T` Newton stalls a hair away from. Taken if it lowers the
    /// total beyond its noise, or keeps it within the noise and halves the optimality measure;
    /// returns whether it was taken (then the run goes on).
    fn snap(&mut self, p: &WaypointProblem, halt: Halt<'_>) -> bool {
        if self.snaps >= MAX_SNAPS {
            return false;
        }
        let Some(v) = snap(p, &self.velocities, &self.segments) else {
            return false;
        };
        self.evaluations += 1;
        let Ok((ft, st)) = p.evaluate(&v, Some(&self.segments), halt) else {
            return false;
        };
        let grad = Model::gradient(&st);
        let pg = p.projected_gradient(&v, &grad.grad);
        let measure = p.measure(&v, &st, pg);
        let noise = TOTAL_TIME_NOISE * self.total_time;
        let better = ft < self.total_time - noise
            || (ft <= self.total_time + noise && measure <= 0.5 * self.stationarity);
        if !better {
            return false;
        }
        self.snaps += 1;
        self.velocities = v;
        self.total_time = ft;
        self.segments = st;
        self.model = grad;
        self.projected_gradient = pg;
        self.stationarity = measure;
        true
    }

    /// Where no step descends and no snap helps, the multiple-shooting polish
    /// ([`polish`]): the extremal through every waypoint found from the stalled plan, its
    /// segments solved again by the certified solver warm-started from its costates. Taken,
    /// at most [`MAX_POLISHES`] times a run, if every speed stays within its cap and the
    /// total does not rise beyond its noise (or, where the system was not solved, falls
    /// beyond it: the run then goes on from a better start); returns whether it was taken.
    fn polish(&mut self, p: &WaypointProblem, max_steps: usize, halt: Halt<'_>) -> bool {
        if self.polishes >= MAX_POLISHES {
            return false;
        }
        self.polishes += 1;
        let Some(found) = polish(p, &self.velocities, &self.segments, max_steps, halt) else {
            return false;
        };
        let mut v = found.velocities;
        let n = v.len();
        if (1..n - 1).any(|i| v[i].norm() > p.speed_caps[i] * (1.0 + CAP_ROUNDING)) {
            return false;
        }
        if !found.solved {
            // Only a start: its velocities onto the caps as any trial's.
            p.project(&mut v);
        }
        self.evaluations += 1;
        // Without the end-velocity check: the shooting's extremals may replace segments that
        // miss it; the plan is checked once they have.
        let Ok((ft, st)) = p.solve_all(&v, Some(&found.hints), Reuse::Never, halt) else {
            return false;
        };
        let noise = TOTAL_TIME_NOISE * self.total_time;
        let enough = if found.solved {
            ft <= self.total_time + noise
        } else {
            ft < self.total_time - noise
        };
        if !enough {
            return false;
        }
        // The shooting's own extremals, where it solved the system, they fly the certified time
        // and they verify: their costates are the minimum principle's for the optimal segment
        // (they reach the goal at the certified minimum time), consistent through the waypoints
        // to the system's tolerance, where a certified solve of a segment a hair off one
        // constant full thrust returns a costate good to only ~1e-6 (an ill-conditioned
        // maximiser).
        let mut adopted = 0;
        let st: Vec<Segment> = st
            .into_iter()
            .zip(found.hints)
            .map(|(s, h)| {
                let same = (h.duration - s.duration).abs() <= SAME_TIME * s.duration;
                if found.solved && same && in_family(&h) && reaches_goal(&h) {
                    adopted += 1;
                    Segment {
                        iterations: s.iterations,
                        ..h
                    }
                } else {
                    s
                }
            })
            .collect();
        if !reach_their_velocities(&st, &v) {
            return false;
        }
        // The total of the segments kept (the shooting's times agree with the certified ones to
        // SAME_TIME, either way: so this total can exceed the certified segments' by that fraction,
        // beyond the noise the check above allowed).
        let ft = total_time(&st);
        let grad = Model::gradient(&st);
        self.projected_gradient = p.projected_gradient(&v, &grad.grad);
        // With every segment the shooting's, each costate is a valid one (no family to search):
        // the measure is the projected gradient of those costates.
        self.stationarity = if adopted == st.len() {
            self.projected_gradient
        } else {
            p.measure(&v, &st, self.projected_gradient)
        };
        self.velocities = v;
        self.total_time = ft;
        self.segments = st;
        self.model = grad;
        true
    }

    /// Moves to an accepted trial point: a shift that shrinks after a whole first step and
    /// grows after halvings, and the model at the new iterate.
    fn accept(&mut self, p: &WaypointProblem, trial: Trial) {
        self.shift = if trial.first {
            SHIFT.lower(self.shift)
        } else {
            SHIFT.raise(self.shift)
        };
        self.first_step = (2.0 * trial.step).min(1.0);
        self.velocities = trial.velocities;
        self.total_time = trial.total_time;
        self.segments = trial.segments;
        self.model = Model::gradient(&self.segments);
        self.projected_gradient = p.projected_gradient(&self.velocities, &self.model.grad);
        self.stationarity = p.measure(&self.velocities, &self.segments, self.projected_gradient);
    }

    /// The plan at the current iterate.
    pub(super) fn finish(self) -> OptimizedPlan {
        OptimizedPlan {
            velocities: self.velocities,
            segments: self.segments,
            iterations: self.iterations,
            evaluations: self.evaluations,
            projected_gradient: self.projected_gradient,
            stationarity: self.stationarity,
            stop: self.stop.unwrap_or(StopReason::MaxIterations),
        }
    }
}

/// The total time of `segs`, summed in order.
pub(super) fn total_time(segs: &[Segment]) -> f64 {
    segs.iter().map(|s| s.duration()).sum()
}

/// Whether every segment ends at its waypoint's velocity within a plan's verification
/// ([`PLAN_VELOCITY_RTOL`]). Each certified solve verifies its own end state to the two-point
/// tolerance, whose scale is the sum of both speeds; a segment a hair off one constant full
/// thrust (the legs of a survey row) can land between the two (1.3e-9 of the plan's scale on a
/// 1,002-waypoint grid).
fn reach_their_velocities(segs: &[Segment], v: &[Vec3]) -> bool {
    segs.iter().zip(&v[1..]).all(|(s, vk)| {
        let miss = (s.sample(s.duration()).velocity - vk).norm();
        miss <= velocity_allowance(s, vk, PLAN_VELOCITY_RTOL, PLAN_VELOCITY_FLOOR)
    })
}

/// Whether a segment's costate is a member of its family where it flies one constant full
/// thrust `d` (stationarity.rs): the velocity costate `q ∥ d` must not change sign along it,
/// so the thrust points along `d` at both ends. Any other segment's costate is its own.
fn in_family(seg: &Segment) -> bool {
    let p = seg.problem();
    let t = seg.duration();
    let mean = (p.end_velocity - p.start_velocity) / t - p.gravity;
    if p.accel_max - mean.norm() > SATURATION * p.accel_max {
        return true;
    }
    [0.0, t]
        .iter()
        .all(|&s| seg.sample(s).thrust.dot(&mean) > 0.0)
}
