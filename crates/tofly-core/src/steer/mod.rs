//! The two-point minimum-time solve, by a certified monotone iteration on `T` (math.md, "A
//! certificate of minimality"; the paper's three scalar equations are never solved directly).
//!
//! 1. Scale the problem so that `T*` is of order one ([`scaling`]) and start from a time
//!    proven too short, `T₀` ([`bounds`]).
//! 2. At `T_k`, compute the gauge `m(T_k)` and its optimal normal `λ_k`
//!    ([`crate::reachable`]); if `m(T_k) = 1` the goal is on the boundary of the reachable
//!    set and `T_k` is the minimum time.
//! 3. Otherwise `φ_{λ_k}(T_k) = m(m − 1) > 0`, and `T_{k+1}` is the first root after `T_k`
//!    of `φ_μ` for a normal `μ` with `φ_μ(T_k) > 0` ([`certificate`]), found by safe steps on
//!    a quadratic lower bound of `φ_μ`. `μ` is first the normal predicted for the next time
//!    by a linearised joint Newton step in `(λ, T)`, else `λ_k` itself, continued with an
//!    extrapolated normal ([`continuation`]); the next gauge solve starts from it.
//! 4. Check the end state of the resulting segment against the goal ([`verify`]); where it
//!    misses by a hair, correct the costates at the certified time first ([`refine`]).
//!
//! Every iterate is a proven lower bound, the sequence increases, and it cannot stop short
//! of the first time at which the goal becomes reachable: it converges to the smallest root
//! of the paper's equations, never a larger one. Near the end it converges at least
//! quadratically, like Newton on `m(T) = 1`. The final normal is the costate of the optimal
//! trajectory. A cold solve's first normal is the bang-bang costate of the tightest 1D
//! relaxation.

mod bounds;
mod certificate;
mod continuation;
mod refine;
mod scaling;
mod verify;

use self::certificate::T_HORIZON;
use self::continuation::{extrapolate_drift, predict_costate};
use self::scaling::{check_scale, speed_scale, time_scale, Scaled, RESCALE_ABOVE};
/// The end-state check of every certified solve ([`verify`]) without its message, for
/// candidates and for segments built elsewhere.
pub(crate) use self::verify::reaches_goal;
use self::verify::verify;
use crate::linalg::plane_basis;
use crate::problem::show;
use crate::reachable::{energy_optimal_normal, gauge, Gauge};
use crate::{Error, Problem, Segment, Vec3};
use nalgebra::Vector4;

/// Stop when the gauge is within this of one: the endpoint then misses by
/// about this fraction of the thrust's contribution.
const GAUGE_TOL: f64 = 1e-13;
/// When the certificate cannot move `T` any further, the iteration has converged if the
/// gauge is within this of one (it is then one to within rounding).
const STALL_GAUGE_TOL: f64 = 1e-9;
/// A gauge within this of one at a time the iteration then leaves far behind is a goal on
/// the tip of the reachable set, reached only tangentially (see [`Iteration::tangent`]). As
/// loose as [`STALL_GAUGE_TOL`]: the candidate is kept only if its end state verifies (to 1e-9
/// of the problem's scales), and far from the origin the rounding of the positions alone
/// lifts the gauge at the tip to 1 + 3e-11 (a goal 3.4 km out), where 1e-11 left 87 of 24,000
/// such goals up to 374 times slower.
const TANGENT_GAUGE_TOL: f64 = 1e-9;
/// "Far behind": the iteration ended beyond the tangent candidate by this fraction of it.
const TANGENT_JUMP: f64 = 1e-6;
/// A constant thrust at the velocity bound is verified only if it misses the end position by
/// at most this fraction of the goal's scale (a cheap screen; [`verify`] decides, to 1e-9).
const TIP_SCREEN: f64 = 1e-6;
/// Outer iterations before giving up.
const MAX_OUTER: usize = 400;
/// Newton steps of each gauge solve while far from `T*`: any normal certifies, so a couple
/// suffice.
const GAUGE_STEPS: usize = 2;
/// Newton steps of the first gauge solve of a cold start, which begins from the roughest
/// normal (the saving is measured in docs/benchmarks.md, "Layout of the core").
const COLD_FIRST_GAUGE_STEPS: usize = 3;
/// Newton steps at most to converge the gauge once it reaches one: its normal is then the
/// costate of the answer.
const GAUGE_STEPS_TO_CONVERGE: usize = 80;
/// When `accel_max ≤ ‖g‖`, a normalised minimum time beyond this is taken as a
/// goal approached only asymptotically, and reported as infeasible.
const WEAK_HORIZON: f64 = 1e3;
/// Thrust margin over gravity, `accel_max/‖g‖ − 1`, above which every problem of the
/// near-hover sweeps (`tests/closed_form.rs`, `tests/random_harness.rs`) verifies in float64.
/// Below it a verification failure is reported as [`Error::Precision`].
pub const PRECISION_MARGIN: f64 = 1e-3;

/// Solves the minimum-time problem: the smallest `T` and its extremal.
///
/// Errors: [`Error::InvalidInput`] for non-finite data or `accel_max ≤ 0`;
/// [`Error::Infeasible`] when no trajectory exists (only possible when
/// `accel_max ≤ ‖g‖`); [`Error::Solver`] if the result fails verification.
pub fn steer(problem: &Problem) -> Result<Segment, Error> {
    solve(problem, None)
}

/// [`fn@steer`] warm-started from the solution of a nearby problem, such as the previous
/// cycle of a planning loop or the previous iterate of an optimiser.
///
/// The hint's costate `λ` enters only through the certificate: the first root of `φ_λ` after
/// the usual lower bound is itself a proven lower bound on `T*` (every `T` before it has
/// `φ_λ > 0`), and the monotone iteration goes on from there. So the result is the same
/// certified minimum as [`fn@steer`] gives, for any hint, to the solver's stopping
/// tolerance (a gauge within 1e-13 of one); a good hint only saves iterations. That
/// tolerance is a small fraction of `T` for a drone with thrust to spare, but near hover
/// (`accel_max → ‖g‖`) the gauge is flat in `T` and it widens (measured in
/// docs/benchmarks.md, "Layout of the core").
///
/// That holds in exact arithmetic. In floating point, at a goal on or a hair inside the tip
/// of the reachable set (one constant full thrust, as on the legs of a survey row), the
/// hint's `φ_λ` touches zero tangentially or is reachable only in a sliver of times narrower
/// than the root's rounding, and its first root could round past `T*` to a far slower
/// extremal (490 of 20,000 seeded tip goals, hinted with their own answers). So the lift
/// stops where `φ_λ` touches zero, and a hinted run that ends far behind its tangent
/// candidate is compared with the cold start: the sooner verified answer is returned. On the
/// seeded sweeps of `benches/bench_tip_hints.py` (seeds 7 and 21) no near-tip goal comes out
/// slower than cold; 7 and 8 of 20,000 come out faster, flying the tip's constant thrust to
/// within the verification's tolerance (1e-9 of the goal's scales) where the cold answer loops
/// to reach the goal exactly.
///
/// A hint that itself flies this problem (its costates and duration, from this start, reach
/// this goal to the verification's tolerance) is a trajectory of its duration, so an answer far slower than it is
/// no minimum; the cold answer is then solved too, and the sooner returned. Without that, one
/// of 20,000 goals 1e-9 off the tip (`--seed 21`), hinted with its own cold answer of 0.839 s,
/// was answered 7.98 s: the hint's first root had rounded past the sliver of times in which the
/// goal is reachable, with no tangent candidate on the way to catch it.
pub fn steer_with_hint(problem: &Problem, hint: &Segment) -> Result<Segment, Error> {
    let usable = hint.duration > 0.0
        && hint.a.iter().chain(hint.b.iter()).all(|x| x.is_finite())
        && (hint.a.norm() > 0.0 || hint.b.norm() > 0.0);
    let result = solve(problem, usable.then_some((hint.a, hint.b)));
    let Ok(answer) = &result else {
        return result;
    };
    let flown = Segment {
        problem: *problem,
        iterations: 0,
        ..*hint
    };
    if usable && answer.duration > hint.duration * (1.0 + TANGENT_JUMP) && reaches_goal(&flown) {
        if let Ok(cold) = solve(problem, None) {
            if cold.duration < answer.duration {
                return Ok(cold);
            }
        }
    }
    result
}

fn solve(problem: &Problem, hint: Option<(Vec3, Vec3)>) -> Result<Segment, Error> {
    problem.validate()?;
    let p = problem;
    let dr0 = p.end_position - p.start_position;
    let dv0 = p.end_velocity - p.start_velocity;
    if dr0 == Vec3::zeros() && dv0 == Vec3::zeros() {
        return Ok(Segment {
            problem: *p,
            duration: 0.0,
            a: Vec3::zeros(),
            b: Vec3::zeros(),
            iterations: 0,
        });
    }
    // The data's own time scale first. When the speeds set a much longer one, a failed
    // solve is tried again on the speeds' scale.
    let ts = time_scale(p, &dr0, &dv0);
    check_scale(p, ts)?;
    let result = match solve_scaled(p, hint, ts) {
        Err(Error::Solver(m)) => match speed_scale(p, ts) {
            Some(speeds) => {
                check_scale(p, speeds)?;
                solve_scaled(p, hint, speeds)
            }
            None => Err(Error::Solver(m)),
        },
        result => result,
    };
    at_velocity_bound(p, &dr0, &dv0, near_hover_is_precision(p, result))
}

/// The velocity relaxation's minimum time, `T_v`: the smallest `T` with
/// `‖Δv − g T‖ ≤ accel_max T`, a proven lower bound on `T*`. One constant full thrust,
/// `(Δv/T_v − g)`, reaches the end velocity at `T_v`; if it also reaches the end position
/// (`Δr = (v₀ + v_f) T_v / 2`), the goal is on the tip of the reachable set and that thrust is
/// the minimum-time trajectory: nothing reaches the end velocity sooner.
///
/// At such a goal the gauge touches one only tangentially, and a rounding of the iteration's
/// start just past `T_v` made a drone that cannot hover report the goal unreachable "at any
/// time" (16 of 20,000 seeded tip goals), or land on a far slower extremal that failed
/// verification (12). So where the iteration failed, the constant thrust at `T_v` is tried,
/// and returned if it verifies. A converged answer is kept: it is certified, and beside the tip
/// the constant thrust at `T_v` can verify within tolerance while the exact goal needs longer.
///
/// (Below hover the end velocity is reachable only up to a second root `T_w` as well, and a
/// goal can sit on the tip there; but it may be reachable well before `T_w`, so a constant
/// thrust at `T_w` is no minimum and is not tried: such a goal keeps its typed error.)
fn at_velocity_bound(
    p: &Problem,
    dr0: &Vec3,
    dv0: &Vec3,
    result: Result<Segment, Error>,
) -> Result<Segment, Error> {
    if !matches!(
        result,
        Err(Error::Infeasible(_) | Error::Solver(_) | Error::Precision(_))
    ) {
        return result;
    }
    let am = p.accel_max;
    let Ok(tv) = bounds::velocity_lower_bound(&(dv0 / am), &(p.gravity / am)) else {
        return result;
    };
    if !(tv > 0.0 && tv.is_finite()) {
        return result;
    }
    // The position test first, cheaply: the mean of the boundary velocities over `T_v`,
    // against a loose scale of the goal (the verification decides).
    let miss = (dr0 - (p.start_velocity + p.end_velocity) * (0.5 * tv)).norm();
    let scale = dr0.norm() + (p.start_velocity.norm() + p.end_velocity.norm()) * tv;
    if miss.is_nan() || miss > TIP_SCREEN * scale {
        return result;
    }
    constant_thrust(p, tv, 0).map_or(result, Ok)
}

/// The segment of one constant full thrust, `(Δv / T − g)` normalised, over `duration`, if it
/// reaches the goal ([`verify`]).
fn constant_thrust(p: &Problem, duration: f64, iterations: usize) -> Option<Segment> {
    let thrust = (p.end_velocity - p.start_velocity) / duration - p.gravity;
    let norm = thrust.norm();
    if !(norm.is_finite() && norm > 0.0) {
        return None;
    }
    let segment = Segment {
        problem: *p,
        duration,
        a: Vec3::zeros(),
        b: thrust / norm,
        iterations,
    };
    reaches_goal(&segment).then_some(segment)
}

/// Near hover the gauge m(T) is flat in T (its slope falls with the margin), so its
/// stopping tolerance moves T and the end state by far more than with thrust to spare,
/// and the iteration's steps can stall or overshoot: a failure there is one of precision.
fn near_hover_is_precision(p: &Problem, result: Result<Segment, Error>) -> Result<Segment, Error> {
    let am = p.accel_max;
    match result {
        Err(Error::Solver(m))
            if (0.0..PRECISION_MARGIN).contains(&(am / p.gravity.norm() - 1.0)) =>
        {
            let margin = am / p.gravity.norm() - 1.0;
            Err(Error::Precision(format!(
                "{m}: the thrust margin over gravity, accel_max/|g| − 1 = {margin:.3e}, is below \
                 {PRECISION_MARGIN:.0e}, where the reachable set grows too slowly in T to \
                 resolve the minimum time in float64"
            )))
        }
        result => result,
    }
}

/// [`solve`] with the time unit `ts`: the outer iteration from its proven lower bound.
fn solve_scaled(p: &Problem, hint: Option<(Vec3, Vec3)>, ts: f64) -> Result<Segment, Error> {
    let (s, t, tightest) = scaled_with_bound(p, ts)?;
    // A hint in scaled units: `a` is per unit of time, so it scales with `ts`.
    let hint = hint.map(|(a, b)| (a * s.ts, b));
    // Any normal certifies: a hint's first root is a lower bound too, up to its rounding at
    // the tip (see `steer_with_hint`).
    let t = hint.as_ref().map_or(t, |(a, b)| s.certified_from(a, b, t));
    // Without a hint, the tightest 1D relaxation's costate: the paper's drone often flies
    // nearly bang-bang along one line, where the minimum-energy normal (the gauge's
    // default start) is a poor guess. Any normal certifies, so this only saves iterations.
    let normal = hint.or_else(|| {
        tightest.map(|(e, bb)| {
            let (_, across) = plane_basis(&e, &e);
            bb.costate(&e, &across, t)
        })
    });
    let mut run = Iteration {
        t,
        normal,
        previous: None,
        iterations: 0,
        cold: hint.is_none(),
        tangent: None,
    };
    let converged = loop {
        if run.iterations >= MAX_OUTER {
            break false;
        }
        if let Some(converged) = run.step(&s)? {
            break converged;
        }
    };
    let tangent = run.tangent.take();
    let result = run.finish(p, &s, converged);
    let far_behind = match (&tangent, &result) {
        (Some(c), Ok(seg)) => seg.duration > c.t * s.ts * (1.0 + TANGENT_JUMP),
        (Some(_), Err(Error::Solver(_))) => true,
        _ => false,
    };
    if !far_behind {
        // A hinted run whose answer fails verification (its normal a hair less accurate than the
        // cold run's at the same time: an end velocity 2.6e-8 m/s off against 2.1e-8 allowed, on
        // a goal just inside the tip) gets the cold start's answer instead, if that one verifies.
        if hint.is_some() && matches!(result, Err(Error::Solver(_))) {
            return solve_scaled(p, None, ts).or(result);
        }
        return result;
    }
    let rescued = match tangent.and_then(|c| tangent_segment(p, &s, &c)) {
        Some(seg) => Ok(seg),
        None => result,
    };
    if hint.is_none() {
        return rescued;
    }
    // A hint's lower bound can overshoot, by its root's rounding, the sliver of times at
    // which a goal a hair off the tip is reachable (a 10 m leg flown at 65 m/s: reachable
    // within about 1e-11 of T* = 0.149 s, and then not before 14.66 s, where the hinted
    // iteration went), and then its later iterates are no bounds. The cold start, from the
    // data's own bounds, is solved too, and the sooner of the verified answers kept: a
    // trajectory that reaches the goal sooner proves the other no minimum.
    match (rescued, solve_scaled(p, None, ts)) {
        (Ok(warm), Ok(cold)) => Ok(if cold.duration < warm.duration {
            cold
        } else {
            warm
        }),
        (Ok(seg), Err(_)) | (Err(_), Ok(seg)) => Ok(seg),
        (Err(e), Err(_)) => Err(e),
    }
}

/// A tangent candidate of the outer iteration ([`Iteration::tangent`]).
struct Tangent {
    /// The iterate (scaled time), a proven lower bound on `T*`.
    t: f64,
    /// The gauge normal there.
    normal: (Vec3, Vec3),
    /// Outer iterations up to it.
    iterations: usize,
}

/// The segment at the tangent candidate `c`, if one reaches the goal ([`verify`]): with the
/// gauge normal there, or that normal converged, or else with one constant full thrust,
/// `A (Δv / T − g) / ‖Δv / T − g‖`
/// (the tip's own trajectory, which the whole family of maximising normals describes; the
/// gauge's Newton solve need not settle on one of them closely enough).
///
/// `c.t` is a proven lower bound on `T*` (every outer iterate is, up to the rounding
/// of a hint's lift: [`steer_with_hint`]), so a trajectory that reaches the goal at `c.t`
/// makes it the minimum time.
fn tangent_segment(p: &Problem, s: &Scaled, c: &Tangent) -> Option<Segment> {
    let (ts, duration) = (s.ts, c.t * s.ts);
    let of = |(a, b): (Vec3, Vec3)| Segment {
        problem: *p,
        duration,
        a: a / ts,
        b,
        iterations: c.iterations,
    };
    let segment = of(c.normal);
    if reaches_goal(&segment) {
        return Some(segment);
    }
    // The iteration's gauge normal there took a couple of Newton steps only (the gauge was
    // above one): converged, its extremal can reach the goal where the first did not (a
    // braking leg of a 42-waypoint row at 99 m/s, 4e-9 inside the tip, whose gauge stayed
    // 1e-11 above one through T*).
    let (dr, dv) = s.delta(c.t);
    let plane = Plane::of(&dr, &dv);
    let start = plane.coordinates(&c.normal.0, &c.normal.1);
    let converged = gauge(&plane.delta, c.t, &start, GAUGE_STEPS_TO_CONVERGE)
        .map(|g| of(plane.embed(&g.normal)))
        .filter(reaches_goal);
    converged.or_else(|| constant_thrust(p, duration, c.iterations))
}

/// The scaled problem and its proven lower bound on `T*`, with the tightest 1D relaxation.
/// Where that bound is far above the unit (see [`RESCALE_ABOVE`]), the problem is scaled
/// again by it.
fn scaled_with_bound(
    p: &Problem,
    mut ts: f64,
) -> Result<(Scaled, f64, Option<bounds::Relaxation>), Error> {
    let mut s = Scaled::new(p, ts);
    let (mut t, mut tightest) = s.lower_bound()?;
    if t > RESCALE_ABOVE {
        ts *= t;
        s = Scaled::new(p, ts);
        (t, tightest) = s.lower_bound()?;
    }
    check_scale(p, ts)?;
    Ok((s, t, tightest))
}

/// The plane of `Δ(T) = (Δr, Δv)`, in which the gauge is solved (the optimal normal lies in
/// it, by the reflection symmetry of the reachable set; [`crate::reachable`]).
struct Plane {
    e1: Vec3,
    e2: Vec3,
    /// `Δ` in plane coordinates `(Δr·e1, Δr·e2, Δv·e1, Δv·e2)`.
    delta: Vector4<f64>,
}

impl Plane {
    fn of(dr: &Vec3, dv: &Vec3) -> Self {
        let (e1, e2) = plane_basis(dr, dv);
        let mut plane = Plane {
            e1,
            e2,
            delta: Vector4::zeros(),
        };
        plane.delta = plane.coordinates(dr, dv);
        plane
    }

    /// The plane coordinates of a pair `(a, b)` of 3-vectors.
    fn coordinates(&self, a: &Vec3, b: &Vec3) -> Vector4<f64> {
        let (e1, e2) = (&self.e1, &self.e2);
        Vector4::new(a.dot(e1), a.dot(e2), b.dot(e1), b.dot(e2))
    }

    /// The pair of 3-vectors with plane coordinates `x`.
    fn embed(&self, x: &Vector4<f64>) -> (Vec3, Vec3) {
        let (e1, e2) = (self.e1, self.e2);
        (e1 * x[0] + e2 * x[1], e1 * x[2] + e2 * x[3])
    }
}

/// The certified iteration on `T` between outer steps.
struct Iteration {
    /// `T_k`, a proven lower bound on `T*`.
    t: f64,
    /// The normal the next gauge solve starts from; at the end, the costate.
    normal: Option<(Vec3, Vec3)>,
    /// The previous outer iterate's unit normal and time, for the extrapolated certificate.
    previous: Option<(Vec3, Vec3, f64)>,
    iterations: usize,
    /// Whether the solve started without a hint.
    cold: bool,
    /// The first iterate whose gauge was within [`TANGENT_GAUGE_TOL`] of one (but not within
    /// `GAUGE_TOL`), with its gauge normal. On a goal at the tip of the reachable set (one
    /// constant full thrust reaches it, as at the optimum of collinear waypoints) the gauge
    /// touches one at `T*` without crossing it, and a rounding of the data can leave it a hair
    /// above the tolerance there; the iteration then certifies its way to a far slower
    /// extremal. If it does, the candidate is tried: it is returned if it reaches the goal.
    tangent: Option<Tangent>,
}

impl Iteration {
    /// One outer step at `T_k`: the gauge, then the next certified time. `Some(converged)`
    /// once the iteration is over.
    fn step(&mut self, s: &Scaled) -> Result<Option<bool>, Error> {
        self.iterations += 1;
        let t = self.t;
        let (dr, dv) = s.delta(t);
        let plane = Plane::of(&dr, &dv);
        let gg = self.gauge(s, &plane)?;
        let (a, b) = plane.embed(&gg.normal);
        self.normal = Some((a, b));
        if gg.m > 1.0 + GAUGE_TOL && gg.m <= 1.0 + TANGENT_GAUGE_TOL && self.tangent.is_none() {
            self.tangent = Some(Tangent {
                t,
                normal: (a, b),
                iterations: self.iterations,
            });
        }
        if gg.m <= 1.0 + GAUGE_TOL {
            // T_k is a proven lower bound and the goal is reachable at it. Where the segment
            // flies one constant thrust (or nearly), a whole family of normals maximises the
            // gauge and its Newton solve may stop at its step limit without settling on one
            // member: any of them gives the trajectory, and [`verify`] checks that it reaches
            // the goal, so the time is certified either way.
            return Ok(Some(true));
        }
        // φ_λ(T_k) = λ·Δ − h(λ): h is the gauge solve's (the embedding of the plane
        // preserves ‖a τ + b‖), λ·Δ is taken in 3D, where Δ need not lie in the plane.
        let value = a.dot(&dr) + b.dot(&dv) - gg.h;
        let next = self.certify_next(s, &plane, &gg, (a, b), value)?;
        if next > T_HORIZON {
            return Err(if s.thrust_below_gravity() {
                Error::Infeasible(format!(
                    "no trajectory reaches the goal within {} s: accel_max is too small against \
                     gravity",
                    show(T_HORIZON * s.ts)
                ))
            } else {
                Error::Solver("the certified iteration diverged".into())
            });
        }
        if next <= t {
            // The certificate cannot move further: m(T) is one to within rounding.
            return Ok(Some(gg.m <= 1.0 + STALL_GAUGE_TOL));
        }
        self.t = next;
        Ok(None)
    }

    /// The gauge at `T_k`, from the current normal: a couple of Newton steps, or enough to
    /// converge once the gauge reaches one.
    fn gauge(&self, s: &Scaled, plane: &Plane) -> Result<Gauge, Error> {
        let t = self.t;
        let start = match &self.normal {
            Some((a, b)) => plane.coordinates(a, b),
            None => energy_optimal_normal(&plane.delta, t),
        };
        let steps = if self.iterations == 1 && self.cold {
            COLD_FIRST_GAUGE_STEPS
        } else {
            GAUGE_STEPS
        };
        gauge(&plane.delta, t, &start, steps)
            .and_then(|g| {
                if g.m > 1.0 + GAUGE_TOL || g.stop.converged() {
                    Some(g)
                } else {
                    gauge(&plane.delta, t, &g.normal, GAUGE_STEPS_TO_CONVERGE)
                }
            })
            .ok_or_else(|| {
                Error::Solver(format!(
                    "the gauge solve failed at T = {} s",
                    show(t * s.ts)
                ))
            })
    }

    /// `T_{k+1}`: the first root of φ for the gauge normal `(a, b)`, with `value` its φ at
    /// `T_k`, or for a normal continued from it ([`continuation`]), which the next gauge
    /// solve then starts from.
    ///
    /// Any normal certifies the interval after `T_k` on which its φ stays positive, so the
    /// first root of any normal with φ > 0 at `T_k` is a proven lower bound. The one tried
    /// first is predicted for the time a Newton step on φ_λ reaches: it usually certifies
    /// nearer `T*` than λ_k itself.
    fn certify_next(
        &mut self,
        s: &Scaled,
        plane: &Plane,
        gg: &Gauge,
        (a, b): (Vec3, Vec3),
        value: f64,
    ) -> Result<f64, Error> {
        let t = self.t;
        let slope = s.phi_slope(&a, &b, t);
        let predicted = gg
            .model
            .as_ref()
            .filter(|_| slope < 0.0)
            .and_then(|model| predict_costate(s, plane, model, t, t + value / -slope))
            .and_then(|(pa, pb)| match s.first_root(&pa, &pb, t, None) {
                Ok(n) if n > t && n <= T_HORIZON => Some((n, pa, pb)),
                _ => None,
            });
        if let Some((next, pa, pb)) = predicted {
            self.normal = Some((pa, pb));
            // The extrapolation assumes successive steps of the gauge normals alone.
            self.previous = None;
            return Ok(next);
        }
        let mut next = s.first_root(&a, &b, t, Some(value))?;
        let nrm = (a.norm_squared() + b.norm_squared()).sqrt();
        let unit = (a / nrm, b / nrm);
        if let Some(previous) = self.previous {
            if let Some((n2, xa, xb)) = extrapolate_drift(s, unit, previous, t, next) {
                next = n2;
                self.normal = Some((xa, xb));
            }
        }
        self.previous = Some((unit.0, unit.1, t));
        Ok(next)
    }

    /// The segment, once the iteration is over (`converged` as it ended), verified.
    fn finish(self, p: &Problem, s: &Scaled, converged: bool) -> Result<Segment, Error> {
        let (t, ts) = (self.t, s.ts);
        if s.thrust_below_gravity() && (!converged || t > WEAK_HORIZON) {
            return Err(Error::Infeasible(format!(
                "no trajectory was found within {} s: accel_max ≤ |g|, so the drone cannot hover \
                 with margin, and the goal is reached at best asymptotically",
                show(t * ts)
            )));
        }
        let Some((a, b)) = self.normal.filter(|_| converged) else {
            return Err(Error::Solver(format!(
                "the certified iteration did not converge in {} steps (last T = {} s)",
                self.iterations,
                show(t * ts)
            )));
        };
        let segment = Segment {
            problem: *p,
            duration: t * ts,
            a: a / ts,
            b,
            iterations: self.iterations,
        };
        match verify(&segment) {
            // A cold run's time is certified; a costate a hair off misses the goal by a little
            // more than allowed beside the tip ([`refine`]): corrected at that time, if it then
            // verifies.
            Err(Error::Solver(miss)) if self.cold => {
                refine::refine(&segment).ok_or(Error::Solver(miss))
            }
            checked => checked.map(|()| segment),
        }
    }
}
