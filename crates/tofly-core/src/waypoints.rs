//! Costate-continuous waypoint velocities: minimise the total of exact two-point times.
//!
//! Through waypoints `w_0 … w_{N−1}` with free interior velocities `v_1 … v_{N−2}`, the total
//! flight time `Σ T_i(v_i, v_{i+1})` of exact minimum-time segments is a function of those
//! velocities whose gradient is free: `∂T_i/∂v_i = q_i(0)` and `∂T_i/∂v_{i+1} = −q_i(T_i)`
//! (math.md, "Costate, Hamiltonian, sensitivities"). Its gradient at `v_i` is the jump of the
//! velocity costate there, so a stationary point is exactly a plan whose velocity costate — and
//! with it the thrust direction — is continuous through every waypoint (math.md, "Through many
//! waypoints"): the optimum the paper leaves open.
//!
//! The solver is Newton's method with the exact block-tridiagonal Hessian, a projection onto
//! the speed caps `‖v_i‖ ≤ c_i` and backtracking on the projected path. Every evaluation solves each segment from scratch with the certified
//! solver ([`fn@crate::steer`]), so a segment can never sit on a slower extremal.
//!
//! Bounded work. A problem has at most [`MAX_WAYPOINTS`] waypoints and a run at most
//! [`MAX_ITERATIONS`] Newton iterations; each iteration evaluates the total time (every
//! segment solved) at most [`MAX_TRIALS`] times and the Hessian once. A run therefore solves
//! at most `(1 + MAX_TRIALS · max_iterations) · (N − 1)` segments, and
//! [`optimize_velocities_from_cheap_starts`] runs two. The `_cancellable` variants stop
//! within one segment solve of a request and return no partial plan.

use crate::batch::MIN_PER_TASK;
use crate::{steer, steer_with_hint, Error, Problem, Segment, Vec3, VelocityHessian};
use nalgebra::Matrix3;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

/// Largest number of waypoints of a [`WaypointProblem`].
///
/// One Newton iteration on 10,000 waypoints takes about 0.1 s on two cores (an evaluation
/// solves every segment, ~2 µs each, and a line search may need several), and a plan tens of
/// seconds; a single flight rarely has more than a few thousand waypoints (a 30-minute
/// survey at 10 m/s with shots 30 m apart has 600). Split longer missions.
pub const MAX_WAYPOINTS: usize = 10_000;

/// Largest [`OptimizerSettings::max_iterations`]: 50 times the default. The plans of the
/// benchmarks converge in 8 to 160 iterations.
pub const MAX_ITERATIONS: usize = 10_000;

/// Consecutive waypoints must be at least this fraction of the path's extent (the largest
/// coordinate difference from the first waypoint) apart. A drone crosses a gap of 1e-9 of a
/// 20 m path in ~5e-11 s, where its thrust moves it by ~1e-20 m, far below the rounding of
/// the positions; gaps down to 1e-5 of the extent plan and verify.
pub const MIN_SEPARATION: f64 = 1e-5;

/// Trial steps of one line search at most (each halves the previous one): the number of
/// evaluations of the total time per Newton iteration.
pub const MAX_TRIALS: usize = 40;

/// Whether a caller asked the run to stop; polled before every segment solve.
fn cancelled(cancel: &AtomicBool) -> bool {
    cancel.load(Ordering::Relaxed)
}

/// The waypoint problem.
#[derive(Debug, Clone)]
pub struct WaypointProblem {
    /// Waypoints (m), at least two and at most [`MAX_WAYPOINTS`], no two consecutive equal.
    pub waypoints: Vec<Vec3>,
    /// Velocity at the first waypoint (m/s).
    pub start_velocity: Vec3,
    /// Velocity at the last waypoint (m/s).
    pub end_velocity: Vec3,
    /// Bound on the specific thrust (m/s²).
    pub accel_max: f64,
    /// Gravity (m/s²).
    pub gravity: Vec3,
    /// Largest speed at each waypoint (m/s); `f64::INFINITY` for none. Same length as `waypoints`.
    pub speed_caps: Vec<f64>,
}

/// Settings of [`optimize_velocities`], each with its default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimizerSettings {
    /// Largest number of Newton iterations (default 200, at most [`MAX_ITERATIONS`]).
    pub max_iterations: usize,
    /// Stop when `accel_max · ‖projected gradient‖∞` is below this (default 1e-8): the
    /// normalised costate jump of math.md at every free waypoint.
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
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The projected gradient (the largest normalised costate jump, net of active caps)
    /// reached the tolerance.
    Converged,
    /// No step along the Newton or gradient path decreases the total time any more. This
    /// happens at a nonsmooth optimum: a segment whose end velocity is the fastest it can
    /// reach has a one-sided, unbounded gradient there (its own extremal is abnormal), so the
    /// jump cannot go to zero although the plan is stationary.
    NoDescent,
    /// The iteration limit was reached first.
    MaxIterations,
}

/// Result of [`optimize_velocities`].
#[derive(Debug, Clone)]
pub struct OptimizedPlan {
    /// Velocity at every waypoint (m/s).
    pub velocities: Vec<Vec3>,
    /// The exact segments between consecutive waypoints.
    pub segments: Vec<Segment>,
    /// Newton iterations.
    pub iterations: usize,
    /// Evaluations of the total time (each solves every segment).
    pub evaluations: usize,
    /// `accel_max · max_i ‖P(v − ∇T) − v‖_i`: zero at a stationary point.
    pub projected_gradient: f64,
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
        // The extent is the largest coordinate difference from the first waypoint (the ∞-norm),
        // as in Python's `tofly._validate.waypoint_problem`, so both refuse the same paths.
        let first = self.waypoints[0];
        let extent = self
            .waypoints
            .iter()
            .map(|w| (w - first).amax())
            .fold(0.0, f64::max);
        for (i, w) in self.waypoints.windows(2).enumerate() {
            let gap = (w[1] - w[0]).norm();
            if gap == 0.0 || extent == 0.0 {
                return Err(Error::InvalidInput(format!(
                    "waypoints {i} and {} coincide; remove consecutive duplicates",
                    i + 1
                )));
            }
            if gap < MIN_SEPARATION * extent {
                return Err(Error::InvalidInput(format!(
                    "waypoints {i} and {} are {gap:e} m apart, closer than {MIN_SEPARATION:e} of \
                     the path's extent ({extent:e} m); merge them",
                    i + 1
                )));
            }
        }
        for (v, name, c) in [
            (self.start_velocity, "start_velocity", self.speed_caps[0]),
            (self.end_velocity, "end_velocity", self.speed_caps[n - 1]),
        ] {
            if v.norm() > c * (1.0 + 1e-12) {
                return Err(Error::InvalidInput(format!(
                    "{name} exceeds its speed cap {c}"
                )));
            }
        }
        Ok(())
    }

    /// Segments and total time for the full velocity list, each segment warm-started from
    /// the matching segment of `near` if given ([`steer_with_hint`]: still certified).
    /// Once `cancel` is set the remaining segments fail unsolved (the caller checks `cancel`).
    fn evaluate(
        &self,
        v: &[Vec3],
        near: Option<&[Segment]>,
        cancel: &AtomicBool,
    ) -> Result<(f64, Vec<Segment>), Error> {
        let solve = |i: usize| {
            if cancelled(cancel) {
                return Err(Error::Solver("cancelled".into()));
            }
            let problem = Problem {
                start_position: self.waypoints[i],
                start_velocity: v[i],
                end_position: self.waypoints[i + 1],
                end_velocity: v[i + 1],
                accel_max: self.accel_max,
                gravity: self.gravity,
            };
            match near {
                Some(segs) => steer_with_hint(&problem, &segs[i]),
                None => steer(&problem),
            }
        };
        let segments = (0..self.waypoints.len() - 1)
            .into_par_iter()
            .with_min_len(MIN_PER_TASK)
            .map(solve)
            .collect::<Result<Vec<_>, _>>()?;
        Ok((segments.iter().map(|s| s.duration()).sum(), segments))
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

/// A cautious start: each interior velocity along the bisector of the neighbouring legs, with
/// the speed of a rest-to-rest move over the shorter leg, shrunk by the turn (zero for a
/// reversal), and clipped to the cap.
fn cautious_start(p: &WaypointProblem) -> Vec<Vec3> {
    let n = p.waypoints.len();
    let mut v = vec![Vec3::zeros(); n];
    v[0] = p.start_velocity;
    v[n - 1] = p.end_velocity;
    for (i, vi) in v.iter_mut().enumerate().take(n.saturating_sub(1)).skip(1) {
        let a = p.waypoints[i] - p.waypoints[i - 1];
        let b = p.waypoints[i + 1] - p.waypoints[i];
        let (la, lb) = (a.norm(), b.norm());
        let dir = a / la + b / lb;
        let cos_turn = (a.dot(&b) / (la * lb)).clamp(-1.0, 1.0);
        let speed = 0.5 * (p.accel_max * la.min(lb)).sqrt() * 0.5 * (1.0 + cos_turn);
        let d = dir.norm();
        *vi = if d > 1e-12 {
            dir * (speed.min(p.speed_caps[i]) / d)
        } else {
            Vec3::zeros()
        };
    }
    v
}

/// A racing-line guess: each interior velocity along the bisector of the legs, with the
/// speed at which the thrust left over from gravity, `a_e = √(accel_max² − ‖g‖²)`, holds a
/// circle that turns by the waypoint's angle within its shorter leg, limited by what `a_e` can gain or lose over the legs from the neighbouring speeds
/// (a forward and a backward pass, as in lap-time planners), and by the caps.
fn racing_line_start(p: &WaypointProblem) -> Vec<Vec3> {
    let n = p.waypoints.len();
    let mut v = vec![Vec3::zeros(); n];
    v[0] = p.start_velocity;
    v[n - 1] = p.end_velocity;
    if n <= 2 {
        return v;
    }
    let am = p.accel_max;
    let a_e = (am * am - p.gravity.norm_squared())
        .max(0.01 * am * am)
        .sqrt();
    let mut speed = vec![0.0; n];
    let mut dir = vec![Vec3::zeros(); n];
    speed[0] = p.start_velocity.norm();
    speed[n - 1] = p.end_velocity.norm();
    for i in 1..n - 1 {
        let a = p.waypoints[i] - p.waypoints[i - 1];
        let b = p.waypoints[i + 1] - p.waypoints[i];
        let (la, lb) = (a.norm(), b.norm());
        let d = a / la + b / lb;
        // The radius of the turn: the circle tangent to both legs within the shorter one,
        // min(|a|, |b|) / (2 sin(θ/2)) for a turn by θ (a U-turn over two corners then gets
        // half the spacing, not the circumradius of a long leg).
        let cos_turn = (a.dot(&b) / (la * lb)).clamp(-1.0, 1.0);
        let sin_half = (0.5 * (1.0 - cos_turn)).sqrt();
        let radius = if cos_turn <= -1.0 + 1e-12 {
            0.0 // a reversal: stop there
        } else if sin_half > 0.0 {
            la.min(lb) / (2.0 * sin_half)
        } else {
            f64::INFINITY
        };
        speed[i] = (a_e * radius).sqrt().min(p.speed_caps[i]);
        dir[i] = if d.norm() > 1e-12 {
            d.normalize()
        } else {
            Vec3::zeros()
        };
    }
    let leg = |i: usize| (p.waypoints[i + 1] - p.waypoints[i]).norm();
    for i in 1..n {
        let reach = (speed[i - 1] * speed[i - 1] + 2.0 * a_e * leg(i - 1)).sqrt();
        speed[i] = speed[i].min(reach);
    }
    for i in (0..n - 1).rev() {
        let reach = (speed[i + 1] * speed[i + 1] + 2.0 * a_e * leg(i)).sqrt();
        speed[i] = speed[i].min(reach);
    }
    for i in 1..n - 1 {
        v[i] = dir[i] * speed[i];
    }
    v
}

/// The Newton model of the total time: gradient and block-tridiagonal Hessian over all
/// waypoint velocities (blocks for the fixed end velocities are computed and ignored).
struct Model {
    grad: Vec<Vec3>,
    /// `∂²/∂v_i²`.
    diag: Vec<Matrix3<f64>>,
    /// `∂²/∂v_i∂v_{i+1}`.
    upper: Vec<Matrix3<f64>>,
}

/// Largest entry of a segment's velocity Hessian, in units of `1 / (accel_max² T)`, taken
/// as genuine. On the surveys, tracks and random paths of the benchmarks genuine ones stay
/// below 1e10 (most below 1e3), while near-singular implicit solves give 1e17 and more; a
/// racing-line start on a zig-zag survey stalled on those (steps of 1e-19 m/s).
const HESSIAN_BOUND: f64 = 1e12;

/// The model at `segs`; once `cancel` is set the remaining Hessians are skipped (zero), and
/// the caller, which checks `cancel`, discards the model.
fn model(segs: &[Segment], cancel: &AtomicBool) -> Model {
    let n = segs.len() + 1;
    let hessians: Vec<VelocityHessian> = segs
        .par_iter()
        .with_min_len(MIN_PER_TASK)
        // A segment whose Hessian is undefined (singular implicit system) contributes none;
        // the Levenberg–Marquardt shift then supplies the curvature.
        // So does one from a numerically singular system, which comes out finite but absurd.
        .map(|s| {
            if cancelled(cancel) {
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
        m.upper[i] = (h.fixed_view::<3, 3>(0, 3) + h.fixed_view::<3, 3>(3, 0).transpose()) * 0.5;
    }
    m
}

/// Solves `(H + shift I) x = rhs` for a block-tridiagonal symmetric `H` by block Cholesky;
/// `None` if the shifted matrix is not positive definite.
fn solve_tridiagonal(
    diag: &[Matrix3<f64>],
    upper: &[Matrix3<f64>],
    shift: f64,
    rhs: &[Vec3],
) -> Option<Vec<Vec3>> {
    let m = diag.len();
    let mut chol = Vec::with_capacity(m);
    let mut y = Vec::with_capacity(m);
    for i in 0..m {
        let mut s = diag[i] + Matrix3::identity() * shift;
        let mut r = rhs[i];
        if i > 0 {
            let c: &nalgebra::Cholesky<f64, nalgebra::Const<3>> = &chol[i - 1];
            let b = &upper[i - 1];
            s -= b.transpose() * c.solve(b);
            r -= b.transpose() * c.solve(&y[i - 1]);
        }
        chol.push(s.cholesky()?);
        y.push(r);
    }
    let mut x = vec![Vec3::zeros(); m];
    for i in (0..m).rev() {
        let r = if i + 1 < m {
            y[i] - upper[i] * x[i + 1]
        } else {
            y[i]
        };
        x[i] = chol[i].solve(&r);
    }
    Some(x)
}

/// Waypoints from which the two Newton runs of [`optimize_velocities_from_cheap_starts`]
/// advance on two threads.
const PARALLEL_ROUNDS_FROM: usize = 48;

/// One Newton run on the total time: its iterate and its state between steps.
struct Newton {
    v: Vec<Vec3>,
    f: f64,
    segs: Vec<Segment>,
    m: Model,
    pg: f64,
    shift: f64,
    /// The first trial step of the next line search: twice the last accepted one, capped at
    /// the full step. A run whose Newton steps are all too long (caps, cliffs) then does not
    /// pay for the same halvings again at every iteration.
    first_step: f64,
    iterations: usize,
    evaluations: usize,
    stop: Option<StopReason>,
}

impl Newton {
    fn start(p: &WaypointProblem, init: &[Vec3], cancel: &AtomicBool) -> Result<Self, Error> {
        let n = p.waypoints.len();
        let mut v = init.to_vec();
        v[0] = p.start_velocity;
        v[n - 1] = p.end_velocity;
        p.project(&mut v);
        let (f, segs) = p.evaluate(&v, None, cancel)?;
        let m = model(&segs, cancel);
        let pg = p.projected_gradient(&v, &m.grad);
        Ok(Self {
            v,
            f,
            segs,
            m,
            pg,
            shift: 0.0,
            first_step: 1.0,
            iterations: 0,
            evaluations: 1,
            stop: None,
        })
    }

    /// One Newton iteration; sets `stop` when the run is over. Returns early, with the
    /// iterate unchanged, once `cancel` is set.
    fn step(&mut self, p: &WaypointProblem, settings: &OptimizerSettings, cancel: &AtomicBool) {
        let n = p.waypoints.len();
        if self.pg <= settings.tolerance || n <= 2 {
            self.stop = Some(StopReason::Converged);
            return;
        }
        if self.iterations >= settings.max_iterations {
            self.stop = Some(StopReason::MaxIterations);
            return;
        }
        self.iterations += 1;
        let (v, m) = (&self.v, &self.m);
        // The reduced model on the interior velocities, with active caps held.
        let mut diag = m.diag[1..n - 1].to_vec();
        let mut upper = m.upper[1..n - 2].to_vec();
        let mut g = m.grad[1..n - 1].to_vec();
        let scale = diag.iter().map(|d| d.trace().abs() / 3.0).sum::<f64>() / diag.len() as f64;
        let scale = if scale.is_finite() && scale > 0.0 {
            scale
        } else {
            1.0
        };
        // Bertsekas' ε-active set: a waypoint within ε of its cap, with the gradient pushing
        // outwards, is held at its radius, so that the Newton step of the free ones is not
        // clipped by the projection. ε shrinks with the projected gradient (m/s).
        let eps = (self.pg / p.accel_max).min(0.01);
        for k in 0..diag.len() {
            let (cap, vi) = (p.speed_caps[k + 1], v[k + 1]);
            let near = vi.norm() >= cap * (1.0 - 1e-12) - eps * cap;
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
        let rhs: Vec<Vec3> = g.iter().map(|x| -x).collect();
        let mut dir = None;
        for _ in 0..60 {
            if let Some(d) = solve_tridiagonal(&diag, &upper, self.shift * scale, &rhs) {
                dir = Some(d);
                break;
            }
            self.shift = (self.shift * 10.0).max(1e-8);
        }
        let Some(dir) = dir else {
            // The shifted model never became positive definite.
            self.stop = Some(StopReason::NoDescent);
            return;
        };
        let mut step = self.first_step;
        let mut accepted = None;
        let mut halvings = 0;
        for _ in 0..MAX_TRIALS {
            if cancelled(cancel) {
                return;
            }
            let mut trial = v.clone();
            for (k, d) in dir.iter().enumerate() {
                trial[k + 1] += d * step;
            }
            p.project(&mut trial);
            let decrease: f64 = (1..n - 1).map(|i| m.grad[i].dot(&(trial[i] - v[i]))).sum();
            if decrease < 0.0 {
                self.evaluations += 1;
                if let Ok((ft, st)) = p.evaluate(&trial, Some(&self.segs), cancel) {
                    // Near the optimum the decrease is below the noise of the total: each
                    // segment's time is certified to a gauge of 1 ± 1e-13, and cold and warm
                    // solves differ by that much. There a step that does not raise the total
                    // beyond the noise is taken, and the gradient decides convergence. A step
                    // over a cliff (a segment falling onto a slower extremal) raises it far more.
                    let noise = 1e-12 * self.f;
                    if ft <= self.f + 1e-4 * decrease
                        || (-decrease <= noise && ft <= self.f + noise)
                    {
                        accepted = Some((trial, ft, st));
                        break;
                    }
                }
            }
            step *= 0.5;
            halvings += 1;
        }
        let Some((trial, ft, st)) = accepted else {
            self.stop = Some(StopReason::NoDescent);
            return;
        };
        self.shift = if halvings == 0 {
            let s = self.shift * 0.1;
            if s < 1e-12 {
                0.0
            } else {
                s
            }
        } else {
            (self.shift * 10.0).max(1e-8)
        };
        self.first_step = (2.0 * step).min(1.0);
        (self.v, self.f, self.segs) = (trial, ft, st);
        self.m = model(&self.segs, cancel);
        self.pg = p.projected_gradient(&self.v, &self.m.grad);
    }

    fn finish(self) -> OptimizedPlan {
        OptimizedPlan {
            velocities: self.v,
            segments: self.segs,
            iterations: self.iterations,
            evaluations: self.evaluations,
            projected_gradient: self.pg,
            stop: self.stop.unwrap_or(StopReason::MaxIterations),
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

/// [`optimize_velocities`] that stops when `cancel` is set (from another thread).
///
/// `cancel` is polled before every segment solve, so the call returns within about one
/// solve (microseconds) of the request. Returns `None` if it was set before the run ended:
/// no partial plan, even if one was nearly done.
pub fn optimize_velocities_cancellable(
    p: &WaypointProblem,
    init: &[Vec3],
    settings: &OptimizerSettings,
    cancel: &AtomicBool,
) -> Option<Result<OptimizedPlan, Error>> {
    if let Err(e) = p
        .validate()
        .and_then(|()| check_settings(settings))
        .and_then(|()| check_init(p, init))
    {
        return Some(Err(e));
    }
    let result = Newton::start(p, init, cancel).map(|mut run| {
        while run.stop.is_none() && !cancelled(cancel) {
            run.step(p, settings, cancel);
        }
        run.finish()
    });
    // The flag only ever goes from false to true: set now means it was set during the run,
    // and whatever the run returned may be cut short.
    (!cancelled(cancel)).then_some(result)
}

/// [`optimize_velocities`] from the two cheap starts at once, with no initial guess needed.
///
/// Newton runs from a cautious guess (bisector directions, rest-to-rest speeds over the
/// shorter leg, shrunk by the turn; suits weak drones and dense surveys) and from a
/// racing-line guess (turn-radius speeds with forward and backward passes; suits agile
/// drones on open tracks)
/// advance in lockstep, one iteration each per round (in parallel), until one of them
/// converges: the cautious run if both do in the same round. If neither converges, the
/// one with the smaller total is returned. The choice depends only on iteration counts,
/// so the result is deterministic.
///
/// Work: twice that of [`optimize_velocities`], with the same limits.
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
    cancel: &AtomicBool,
) -> Option<Result<OptimizedPlan, Error>> {
    if let Err(e) = p.validate().and_then(|()| check_settings(settings)) {
        return Some(Err(e));
    }
    let result = from_cheap_starts(p, settings, cancel);
    (!cancelled(cancel)).then_some(result)
}

/// The lockstep runs of [`optimize_velocities_from_cheap_starts`] on a validated problem;
/// returns early, with a result to be discarded, once `cancel` is set.
fn from_cheap_starts(
    p: &WaypointProblem,
    settings: &OptimizerSettings,
    cancel: &AtomicBool,
) -> Result<OptimizedPlan, Error> {
    let (a, b) = rayon::join(
        || Newton::start(p, &cautious_start(p), cancel),
        || Newton::start(p, &racing_line_start(p), cancel),
    );
    // Waking a second thread costs more than a round of a small plan: below this many
    // segments the two runs take turns on one thread.
    let parallel = p.waypoints.len() > PARALLEL_ROUNDS_FROM;
    let (mut a, mut b) = match (a, b) {
        (Ok(a), Ok(b)) => (a, b),
        (Ok(run), Err(_)) | (Err(_), Ok(run)) => {
            let mut run = run;
            while run.stop.is_none() && !cancelled(cancel) {
                run.step(p, settings, cancel);
            }
            return Ok(run.finish());
        }
        (Err(e), Err(_)) => return Err(e),
    };
    loop {
        match (a.stop, b.stop) {
            (Some(StopReason::Converged), _) => return Ok(a.finish()),
            (_, Some(StopReason::Converged)) => return Ok(b.finish()),
            (Some(_), Some(_)) => return Ok(if b.f < a.f { b.finish() } else { a.finish() }),
            _ if cancelled(cancel) => return Ok(a.finish()),
            _ => {}
        }
        let advance = |run: &mut Newton| {
            if run.stop.is_none() {
                run.step(p, settings, cancel)
            }
        };
        if parallel {
            rayon::join(|| advance(&mut a), || advance(&mut b));
        } else {
            advance(&mut a);
            advance(&mut b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn never() -> AtomicBool {
        AtomicBool::new(false)
    }

    fn zigzag() -> WaypointProblem {
        let mut w = Vec::new();
        for j in 0..3 {
            for k in 0..4 {
                let x = if j % 2 == 0 { k } else { 3 - k } as f64 * 10.0;
                w.push(Vec3::new(x, j as f64 * 8.0, 10.0));
            }
        }
        let n = w.len();
        WaypointProblem {
            waypoints: w,
            start_velocity: Vec3::zeros(),
            end_velocity: Vec3::zeros(),
            accel_max: 10.5,
            gravity: Vec3::new(0.0, 0.0, -9.8),
            speed_caps: vec![f64::INFINITY; n],
        }
    }

    #[test]
    fn gradient_matches_finite_differences_of_the_total_time() {
        let p = zigzag();
        let v = cautious_start(&p);
        let (_, segs) = p.evaluate(&v, None, &never()).unwrap();
        let h = 1e-6;
        for i in [1, 4, 7] {
            let g =
                segs[i - 1].sensitivities().end_velocity + segs[i].sensitivities().start_velocity;
            for k in 0..3 {
                let (mut vp, mut vm) = (v.clone(), v.clone());
                vp[i][k] += h;
                vm[i][k] -= h;
                let fd = (p.evaluate(&vp, None, &never()).unwrap().0
                    - p.evaluate(&vm, None, &never()).unwrap().0)
                    / (2.0 * h);
                // T to ~1e-13 s over h = 1e-6: ~1e-7 of rounding; h² truncation is smaller.
                assert!(
                    (fd - g[k]).abs() <= 1e-6,
                    "waypoint {i}, axis {k}: {fd} vs {}",
                    g[k]
                );
            }
        }
    }

    #[test]
    fn the_optimiser_only_descends_and_respects_caps() {
        let mut p = zigzag();
        let v0 = cautious_start(&p);
        let (t0, _) = p.evaluate(&v0, None, &never()).unwrap();
        let plan = optimize_velocities(&p, &v0, &OptimizerSettings::default()).unwrap();
        let t1: f64 = plan.segments.iter().map(|s| s.duration()).sum();
        assert!(t1 <= t0, "{t1} > {t0}");
        p.speed_caps = vec![3.0; p.waypoints.len()];
        let capped = optimize_velocities(&p, &v0, &OptimizerSettings::default()).unwrap();
        // The projection clips to the cap exactly; 1e-12 for rounding of the rescale.
        assert!(capped
            .velocities
            .iter()
            .all(|v| v.norm() <= 3.0 * (1.0 + 1e-12)));
        let t2: f64 = capped.segments.iter().map(|s| s.duration()).sum();
        assert!(t2 >= t1);
    }

    #[test]
    fn both_cheap_starts_converge_and_bad_settings_are_errors() {
        let p = zigzag();
        let plan =
            optimize_velocities_from_cheap_starts(&p, &OptimizerSettings::default()).unwrap();
        assert_eq!(plan.stop, StopReason::Converged);
        // The end velocities are the user's, never rescaled.
        assert_eq!(plan.velocities[0], p.start_velocity);
        for tolerance in [f64::NAN, 0.0, -1.0] {
            let settings = OptimizerSettings {
                tolerance,
                ..OptimizerSettings::default()
            };
            assert!(matches!(
                optimize_velocities_from_cheap_starts(&p, &settings),
                Err(Error::InvalidInput(_))
            ));
        }
        let mut bad = zigzag();
        bad.accel_max = f64::NAN;
        assert!(matches!(
            optimize_velocities_from_cheap_starts(&bad, &OptimizerSettings::default()),
            Err(Error::InvalidInput(m)) if m.contains("accel_max")
        ));
        bad = zigzag();
        bad.speed_caps.pop();
        assert!(matches!(
            optimize_velocities_from_cheap_starts(&bad, &OptimizerSettings::default()),
            Err(Error::InvalidInput(m)) if m.contains("speed_caps")
        ));
    }

    /// A long zig-zag survey: `lanes` lines of 20 waypoints, 10 m apart along and 8 m across.
    fn long_zigzag(lanes: usize) -> WaypointProblem {
        let mut p = zigzag();
        p.waypoints = (0..lanes)
            .flat_map(|j| {
                (0..20).map(move |k| {
                    let x = if j % 2 == 0 { k } else { 19 - k } as f64 * 10.0;
                    Vec3::new(x, j as f64 * 8.0, 10.0)
                })
            })
            .collect();
        p.speed_caps = vec![f64::INFINITY; p.waypoints.len()];
        p
    }

    #[test]
    fn a_cancelled_run_returns_no_plan() {
        let p = zigzag();
        let settings = OptimizerSettings::default();
        let set = AtomicBool::new(true);
        assert!(optimize_velocities_from_cheap_starts_cancellable(&p, &settings, &set).is_none());
        assert!(
            optimize_velocities_cancellable(&p, &cautious_start(&p), &settings, &set).is_none()
        );
        // Invalid input is still reported as such, before any work.
        let mut bad = zigzag();
        bad.accel_max = -1.0;
        assert!(matches!(
            optimize_velocities_from_cheap_starts_cancellable(&bad, &settings, &set),
            Some(Err(Error::InvalidInput(_)))
        ));
        // Never set: the same plan as the plain call.
        let plain = optimize_velocities_from_cheap_starts(&p, &settings).unwrap();
        let run = optimize_velocities_from_cheap_starts_cancellable(&p, &settings, &never());
        assert_eq!(run.unwrap().unwrap().velocities, plain.velocities);
    }

    #[test]
    fn a_run_stops_soon_after_cancel_is_set_from_another_thread() {
        use std::time::{Duration, Instant};
        // 2,000 waypoints of a weak drone: the plan takes ~2 s (200 iterations, 363
        // evaluations of 1,999 segments), 40 times the 50 ms before the request.
        let p = long_zigzag(100);
        let cancel = AtomicBool::new(false);
        let (result, stopped_after) = std::thread::scope(|s| {
            let setter = s.spawn(|| {
                std::thread::sleep(Duration::from_millis(50));
                cancel.store(true, Ordering::Relaxed);
                Instant::now()
            });
            let r = optimize_velocities_from_cheap_starts_cancellable(
                &p,
                &OptimizerSettings::default(),
                &cancel,
            );
            let done = Instant::now();
            let set_at = setter.join().expect("the setter thread does not panic");
            (r, done.saturating_duration_since(set_at))
        });
        assert!(result.is_none(), "a cancelled run returned a result");
        // Polled before every segment solve and Hessian (~2 µs each): 0.5 s is a quarter of
        // the whole plan, and leaves room for a loaded test machine.
        assert!(
            stopped_after < Duration::from_millis(500),
            "stopped {stopped_after:?} after the request"
        );
    }

    #[test]
    fn work_beyond_the_bounds_is_refused() {
        let mut p = zigzag();
        p.waypoints = (0..=MAX_WAYPOINTS)
            .map(|i| Vec3::new(i as f64, 0.0, 0.0))
            .collect();
        p.speed_caps = vec![f64::INFINITY; p.waypoints.len()];
        assert!(matches!(
            optimize_velocities_from_cheap_starts(&p, &OptimizerSettings::default()),
            Err(Error::InvalidInput(m)) if m.contains("10000")
        ));
        let settings = OptimizerSettings {
            max_iterations: MAX_ITERATIONS + 1,
            ..OptimizerSettings::default()
        };
        assert!(matches!(
            optimize_velocities_from_cheap_starts(&zigzag(), &settings),
            Err(Error::InvalidInput(m)) if m.contains("max_iterations")
        ));
    }
}
