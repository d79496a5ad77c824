//! The two-point minimum-time solve, by a certified monotone iteration on `T`.
//!
//! For any costate direction `λ = (a, b)`, the function
//! `φ_λ(T) = a·Δr(T) + b·Δv(T) − ∫₀ᵀ ‖a τ + b‖ dτ` is positive only at times `T`
//! when the goal is unreachable (weak duality: `λ·Δ ≤ h(λ)` for every reachable
//! `Δ`). So if `φ_λ > 0` on `[T_k, T')`, no time below `T'` works. The solve:
//!
//! 1. starts from a time proven too short (`T₀`, below);
//! 2. at `T_k`, computes the gauge `m(T_k)` and its optimal normal `λ_k`
//!    ([`crate::reachable::gauge`]); if `m(T_k) = 1` the goal is on the boundary
//!    of the reachable set and `T_k` is the minimum time;
//! 3. otherwise `φ_{λ_k}(T_k) = m(m − 1) > 0`, and `T_{k+1}` is the first root
//!    after `T_k` of `φ_μ` for a normal `μ` with `φ_μ(T_k) > 0`, found by safe steps
//!    on a quadratic lower bound of `φ_μ` (its second derivative is bounded below in
//!    closed form). `μ` is first the normal predicted for the next time by a
//!    linearised joint Newton step in `(λ, T)` (see `follow`), else `λ_k` itself,
//!    continued with an extrapolated normal; the next gauge solve starts from it.
//!
//! Every iterate is a proven lower bound, the sequence increases, and it
//! cannot stop short of the first time at which the goal becomes reachable: it
//! converges to the smallest root of the paper's equations, never a larger
//! one. Near the end it converges at least quadratically, like Newton on `m(T) = 1`.
//! The final normal is the costate of the optimal trajectory. A cold solve's
//! first normal is the bang-bang costate of the tightest 1D relaxation.

use crate::line_integrals::line_norm_integral_and_end;
use crate::problem::show;
use crate::reachable::{energy_optimal_normal, gauge, ldl_solve, Support};
use crate::segment::Segment;
use crate::{Error, Problem, Vec3};
use nalgebra::Vector4;

/// Stop when the gauge is within this of one: the endpoint then misses by
/// about this fraction of the thrust's contribution.
const GAUGE_TOL: f64 = 1e-13;
/// Outer iterations before giving up.
const MAX_OUTER: usize = 400;
/// Safe steps per root of `φ_λ`.
const MAX_SAFE_STEPS: usize = 200;
/// Largest normalised time searched.
const T_HORIZON: f64 = 1e7;
/// When `accel_max ≤ ‖g‖`, a normalised minimum time beyond this is taken as a
/// goal approached only asymptotically, and reported as infeasible.
const WEAK_HORIZON: f64 = 1e3;
/// A first lower bound on the normalised `T*` above this means the data's time scale
/// underestimates `T*` (a fast drone whose goal is a hair behind it, a climb with little
/// thrust to spare): the problem is scaled again by that bound. A bound far below one is
/// left alone: there the drone nearly coasts to the goal, and scaling by the short time
/// would make the scaled speeds huge.
const RESCALE_ABOVE: f64 = 1e2;
/// Smallest and largest time, length and speed scales solved: the closed forms square
/// and multiply them, which must stay far from overflow and from subnormal numbers.
const SCALE_RANGE: (f64, f64) = (1e-152, 1e152);
/// Thrust margin over gravity, `accel_max/‖g‖ − 1`, above which every problem of the
/// near-hover sweeps (`tests/closed_form.rs`, `tests/random_harness.rs`) verifies in float64.
/// Below it a verification failure is reported as [`Error::Precision`].
pub const PRECISION_MARGIN: f64 = 1e-3;

/// The problem in units where `accel_max = 1` and time is divided by `ts`.
struct Scaled {
    r0: Vec3,
    v0: Vec3,
    rf: Vec3,
    vf: Vec3,
    g: Vec3,
}

impl Scaled {
    /// `p` in units where `accel_max = 1` and time is divided by `ts`.
    fn new(p: &Problem, ts: f64) -> Self {
        let am = p.accel_max;
        let (ls, vs) = (am * ts * ts, am * ts);
        Scaled {
            r0: p.start_position / ls,
            v0: p.start_velocity / vs,
            rf: p.end_position / ls,
            vf: p.end_velocity / vs,
            g: p.gravity / am,
        }
    }

    /// `T₀`: the largest of several proven lower bounds on `T*`, and the tightest 1D
    /// relaxation (its direction and bang-bang optimum), whose costate starts a cold solve.
    fn lower_bound(&self) -> Result<(f64, Option<(Vec3, BangBang)>), Error> {
        let (dr, dv) = self.delta(0.0);
        let velocity = velocity_lower_bound(&dv, &self.g);
        let mut t = velocity.as_ref().map_or(0.0, |&t| t);
        // The exact minimum times of 1D relaxations along gravity, the displacement and the
        // velocity change. Shrunk by 1e-12 so that rounding cannot lift them above `T*`.
        let mut tightest: Option<(Vec3, BangBang)> = None;
        for e in [self.g, dr, dv] {
            let n = e.norm();
            if n > 0.0 {
                let e = e / n;
                if let Some(bb) = bang_bang_1d(&e, &dr, &self.v0, &self.vf, &self.g) {
                    t = t.max(bb.time * (1.0 - 1e-12));
                    if tightest.is_none_or(|(_, best)| bb.time > best.time) {
                        tightest = Some((e, bb));
                    }
                }
            }
        }
        // When the thrust cannot beat gravity, the first root of φ with the normal (Δr₀, Δv₀),
        // searched from the bound so far: no time before `t` works, nor any in `[t, root)`,
        // where φ stays positive; and if φ never returns to zero the goal is unreachable.
        // With thrust to spare it lifts the bound but saves no iteration (3.97 outer
        // iterations either way on the paper's drone), so it is skipped there.
        if self.g.norm() >= 1.0 {
            t = self.first_root(&dr, &dv, t, None)?;
        }
        velocity?;
        Ok((t, tightest))
    }

    fn delta(&self, t: f64) -> (Vec3, Vec3) {
        (
            self.rf - self.r0 - self.v0 * t - self.g * (0.5 * t * t),
            self.vf - self.v0 - self.g * t,
        )
    }

    /// `φ_λ(T)` and `φ_λ'(T)` for `λ = (a, b)` in 3D.
    fn phi(&self, a: &Vec3, b: &Vec3, t: f64) -> (f64, f64) {
        let (dr, dv) = self.delta(t);
        let (n, end) = line_norm_integral_and_end(b, a, t);
        let value = a.dot(&dr) + b.dot(&dv) - n;
        (value, self.phi_slope_with(a, b, t, end))
    }

    /// `φ_λ'(T)` alone.
    fn phi_slope(&self, a: &Vec3, b: &Vec3, t: f64) -> f64 {
        self.phi_slope_with(a, b, t, (b + a * t).norm())
    }

    /// `φ_λ'(T) = −(a·(v₀ + g T) + b·g + ‖b + a T‖)`, given that norm.
    fn phi_slope_with(&self, a: &Vec3, b: &Vec3, t: f64, end: f64) -> f64 {
        -(a.dot(&(self.v0 + self.g * t)) + b.dot(&self.g) + end)
    }

    /// First root of `φ_λ` after `t` (where `φ_λ(t) > 0`), approached from below.
    ///
    /// `φ'' = −a·g − a·u(T) ≥ −(a·g + ‖a‖) =: −M`, so `φ(t) + φ'(t) s − ½ M s²` is
    /// a lower bound whose first positive root is a safe step. If `M ≤ 0` and
    /// `φ' ≥ 0`, `φ` never returns to zero: the goal is unreachable at any time.
    /// `value` is `φ_λ(t)` when the caller already has it.
    fn first_root(&self, a: &Vec3, b: &Vec3, mut t: f64, value: Option<f64>) -> Result<f64, Error> {
        let (ag, na) = (a.dot(&self.g), a.norm());
        let curv = ag + na;
        let (mut f, mut df) = match value {
            Some(f) => (f, self.phi_slope(a, b, t)),
            None => self.phi(a, b, t),
        };
        let size = na * (t + 1.0) + b.norm();
        for _ in 0..MAX_SAFE_STEPS {
            if f <= 1e-15 * size * (t + 1.0) {
                return Ok(t);
            }
            let step = if curv > 0.0 {
                quadratic_root(f, df, curv)
            } else if df < 0.0 {
                f / -df
            } else {
                return Err(Error::Infeasible(
                    "the goal cannot be reached at any time: accel_max is too small against gravity"
                        .into(),
                ));
            };
            if step.is_nan() || step <= 1e-16 * t || t > T_HORIZON {
                return Ok(t);
            }
            t += step;
            (f, df) = self.phi(a, b, t);
        }
        Ok(t)
    }
}

/// The positive root of `f + df s − ½ m s²` for `f > 0`, `m > 0`, without cancellation.
fn quadratic_root(f: f64, df: f64, m: f64) -> f64 {
    let root = (df * df + 2.0 * m * f).sqrt();
    if df <= 0.0 {
        2.0 * f / (root - df)
    } else {
        (df + root) / m
    }
}

/// The normal at `next` predicted from the gauge's model at `T = t`.
///
/// At the minimum time the costate satisfies `∇h(λ; T) = Δ(T)` (the goal is the boundary
/// point with normal λ). Linearised about the model `(x, ∇h, ∇²h)` in `(λ, T)`:
///
/// ```text
/// ∇²h dλ + c dT = Δ(t) − ∇h(x),   c = (T u_T + v₀ + g T, u_T + g),
/// ```
///
/// from `∂_T ∇h = (T u_T, u_T)` (`u_T` the thrust at the start) and `Δ' = −(v₀ + g T, g)`.
/// With `dT = next − t` fixed, `∇²h` is block diagonal in the plane `(e1, e2)` of `Δ(t)` and
/// across it (`e3`): in the plane it is singular along `x` (`∇²h x = 0`, `h` being
/// 1-homogeneous), a direction that only rescales λ, so that part of the right-hand side is
/// dropped and `∇²h + α x xᵀ` solved instead; across it is `[[tr Q₂, tr Q₁], [tr Q₁, tr Q₀]]`,
/// which tilts λ to follow the plane of `Δ(T)`. This is the costate part of a joint Newton
/// step on `(λ, T)`; approximately so when the model is one gauge step behind the normal
/// whose φ gave `next` (the gauge stopped at its step limit), which only costs accuracy of
/// the prediction. The caller only uses it as a normal to certify with.
fn follow(
    s: &Scaled,
    (e1, e2): (Vec3, Vec3),
    (x, sup): &(Vector4<f64>, Support),
    delta: &Vector4<f64>,
    t: f64,
    next: f64,
) -> Option<(Vec3, Vec3)> {
    let hm = &sup.hess;
    let (a, b) = (e1 * x[0] + e2 * x[1], e1 * x[2] + e2 * x[3]);
    let w_t = b + a * t;
    let u_t = w_t / w_t.norm();
    let c_r = u_t * t + s.v0 + s.g * t;
    let c_v = u_t + s.g;
    let dt = next - t;
    let xx = x.norm_squared();
    let alpha = hm.trace() / xx;
    let c_in = Vector4::new(c_r.dot(&e1), c_r.dot(&e2), c_v.dot(&e1), c_v.dot(&e2));
    let rhs = delta - sup.grad - c_in * dt;
    let rhs = rhs - x * (x.dot(&rhs) / xx);
    let d = ldl_solve(&(hm + x * x.transpose() * alpha), &rhs)?;
    let e3 = e1.cross(&e2);
    let (q2, q1, q0) = (
        hm[(0, 0)] + hm[(1, 1)],
        hm[(0, 2)] + hm[(1, 3)],
        hm[(2, 2)] + hm[(3, 3)],
    );
    let (r0, r1) = (-c_r.dot(&e3) * dt, -c_v.dot(&e3) * dt);
    let det = q2 * q0 - q1 * q1;
    let (da3, db3) = ((q0 * r0 - q1 * r1) / det, (q2 * r1 - q1 * r0) / det);
    let pa = a + e1 * d[0] + e2 * d[1] + e3 * da3;
    let pb = b + e1 * d[2] + e2 * d[3] + e3 * db3;
    pa.iter()
        .chain(pb.iter())
        .all(|v| v.is_finite())
        .then_some((pa, pb))
}

/// An orthonormal basis `(e1, e2)` of a plane holding `x` and `y`.
pub(crate) fn plane_basis(x: &Vec3, y: &Vec3) -> (Vec3, Vec3) {
    let (nx2, ny2) = (x.norm_squared(), y.norm_squared());
    let (p, q, np2, nq2) = if nx2 >= ny2 {
        (x, y, nx2, ny2)
    } else {
        (y, x, ny2, nx2)
    };
    let n = p.cross(q);
    let n2 = n.norm_squared();
    let np = np2.sqrt();
    // `n = p × q` is normal to the plane; `‖n‖ > 1e-12 ‖p‖ ‖q‖` unless collinear.
    if n2 > 1e-24 * np2 * nq2 {
        // `n × p` lies in the plane, orthogonal to p to rounding however nearly collinear
        // the data are; it needs no square root of p's, so both run side by side.
        let m = n.cross(p);
        (p / np, m / m.norm())
    } else {
        // Collinear to rounding: any plane through the line will do. Dropping an
        // out-of-line part below 1e-12 moves the goal by less than verification allows.
        let e1 = p / np;
        let helper = if e1.x.abs() < 0.9 {
            Vec3::x()
        } else {
            Vec3::y()
        };
        (e1, (helper - e1 * helper.dot(&e1)).normalize())
    }
}

/// Smallest `T ≥ 0` with `‖Δv₀ − g T‖ ≤ T` (velocity alone, `accel_max = 1`):
/// a proven lower bound on the minimum time.
fn velocity_lower_bound(dv0: &Vec3, g: &Vec3) -> Result<f64, Error> {
    let c = dv0.norm_squared();
    if c == 0.0 {
        return Ok(0.0);
    }
    // (‖g‖² − 1) T² − 2 (Δv₀·g) T + ‖Δv₀‖² ≤ 0.
    let qa = g.norm_squared() - 1.0;
    let qb = -2.0 * dv0.dot(g);
    let disc = qb * qb - 4.0 * qa * c;
    let no_root = || {
        Err(Error::Infeasible(
            "the end velocity cannot be reached at any time: accel_max is too small against gravity"
                .into(),
        ))
    };
    if qa < 0.0 {
        // Opens downward: exactly one positive root.
        Ok(2.0 * c / (-qb + disc.sqrt()))
    } else if disc < 0.0 || qb >= 0.0 {
        no_root()
    } else {
        Ok(2.0 * c / (-qb + disc.sqrt()))
    }
}

/// The optimum of a 1D relaxation: its minimum time and its switching structure.
#[derive(Debug, Clone, Copy)]
struct BangBang {
    /// Minimum time of the relaxation, a proven lower bound on `T*`.
    time: f64,
    /// `+1` if the thrust along `e` is `+1` first (then `−1`), `−1` for the other order.
    first: f64,
    /// Duration of the first phase (`≤ time`).
    switch: f64,
}

impl BangBang {
    /// A costate `(a, b)` whose navigation formula reproduces this profile over a time
    /// `t`: the line `w(τ) = b + a τ` (τ = t − elapsed) along `e`, crossing zero at the
    /// same fraction of the flight, and moved off the origin by `offset` (unit vector ⊥ e,
    /// times 1e-3 of `‖b‖`) so that the gauge's Newton model there is not the degenerate
    /// one of an exact bang-bang arc.
    fn costate(&self, e: &Vec3, offset: &Vec3, t: f64) -> (Vec3, Vec3) {
        // The thrust is `first · e` for τ above the zero τ_s and `−first · e` below it.
        let tau_s = (t * (1.0 - self.switch / self.time)).max(1e-3 * t);
        let b = -e * self.first;
        (e * (self.first / tau_s), b + offset * 1e-3)
    }
}

/// Minimum time of the 1D relaxation along the unit vector `e` (`accel_max = 1`):
/// `ẍ = u + g·e` with `|u| ≤ 1`, from `(0, v₀·e)` to `(Δr₀·e, v_f·e)`.
///
/// Every 3D trajectory projects onto a feasible 1D one (`|u·e| ≤ ‖u‖`), so this is a
/// proven lower bound on `T*`. The 1D optimum is bang-bang with at most one switch, so
/// it is the least time over the (closed-form) candidates of both switching orders.
/// `None` if `|g·e| ≥ 1` (one side cannot be driven) or no candidate is valid.
fn bang_bang_1d(e: &Vec3, dr: &Vec3, v0: &Vec3, vf: &Vec3, g: &Vec3) -> Option<BangBang> {
    let ge = g.dot(e);
    let (x, u0, uf) = (dr.dot(e), v0.dot(e), vf.dot(e));
    // Largest acceleration along +e and largest deceleration (along −e).
    let (up, dn) = (1.0 + ge, 1.0 - ge);
    if !(up > 0.0 && dn > 0.0) {
        return None;
    }
    // Rounding slack on the switching-speed test, on top of the error of vm² (`err`, below):
    // vm's own square root and the comparison, a few units of the speeds. Much more would
    // admit the wrong root when the goal is a hair behind a fast drone (vm ≈ ±u0), and give
    // the useless bound 0. The phase times are clamped at zero.
    let tol = 8.0 * f64::EPSILON * (u0.abs() + uf.abs());
    let mut best = BangBang {
        time: f64::INFINITY,
        first: 0.0,
        switch: 0.0,
    };
    let mut consider = |first: f64, t1: f64, t2: f64| {
        if t1 + t2 < best.time {
            best = BangBang {
                time: t1 + t2,
                first,
                switch: t1,
            };
        }
    };
    // Accelerate to vm, then brake: vm ≥ max(u0, uf), x = (vm² − u0²)/2up + (vm² − uf²)/2dn.
    // vm² = s is computed with absolute error below `err`; the time of each order grows
    // with vm (resp. falls), so the end of the error interval that shortens it is used.
    let err =
        4.0 * f64::EPSILON * (2.0 * (x * up * dn).abs() + dn * u0 * u0 + up * uf * uf) / (up + dn);
    let s1 = (2.0 * x * up * dn + dn * u0 * u0 + up * uf * uf) / (up + dn);
    if s1 + err >= 0.0 {
        let (lo, hi) = ((s1 - err).max(0.0).sqrt(), (s1 + err).sqrt());
        for vm in [lo, -hi] {
            if vm >= u0.max(uf) - tol {
                consider(1.0, ((vm - u0) / up).max(0.0), ((vm - uf) / dn).max(0.0));
            }
        }
    }
    // Brake to vm, then accelerate: vm ≤ min(u0, uf), x = (u0² − vm²)/2dn + (uf² − vm²)/2up.
    let s2 = (up * u0 * u0 + dn * uf * uf - 2.0 * x * up * dn) / (up + dn);
    if s2 + err >= 0.0 {
        let (lo, hi) = ((s2 - err).max(0.0).sqrt(), (s2 + err).sqrt());
        for vm in [hi, -lo] {
            if vm <= u0.min(uf) + tol {
                consider(-1.0, ((u0 - vm) / dn).max(0.0), ((uf - vm) / up).max(0.0));
            }
        }
    }
    best.time.is_finite().then_some(best)
}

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
/// tolerance is ~1e-12 of `T` for a drone with thrust to spare, but near hover
/// (`accel_max → ‖g‖`) the gauge is flat in `T` and it widens: ~1e-9 relative at
/// `accel_max = 1.0001 ‖g‖`, ~4e-7 at `accel_max = ‖g‖`.
pub fn steer_with_hint(problem: &Problem, hint: &Segment) -> Result<Segment, Error> {
    let usable = hint.duration > 0.0
        && hint.a.iter().chain(hint.b.iter()).all(|x| x.is_finite())
        && (hint.a.norm() > 0.0 || hint.b.norm() > 0.0);
    solve(problem, usable.then_some((hint.a, hint.b)))
}

fn solve(problem: &Problem, hint: Option<(Vec3, Vec3)>) -> Result<Segment, Error> {
    problem.validate()?;
    let p = problem;
    let am = p.accel_max;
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
    // Time scale: makes T* of order one so that tolerances are relative. The data's own
    // scale is a first guess. When the speeds set a much longer one (a fast drone whose goal
    // is a hair away: it either coasts there, on the first scale, or must turn around, on
    // the second), a failed solve is tried again on the speeds' scale.
    let ts = (safe_norm(&dr0) / am).sqrt() + safe_norm(&dv0) / am;
    check_scale(p, ts)?;
    let result = match solve_scaled(p, hint, ts) {
        Err(Error::Solver(m)) => {
            let speeds = (p.start_velocity.norm() + p.end_velocity.norm()) / am;
            if speeds > RESCALE_ABOVE * ts {
                check_scale(p, speeds)?;
                solve_scaled(p, hint, speeds)
            } else {
                Err(Error::Solver(m))
            }
        }
        result => result,
    };
    // Near hover the gauge m(T) is flat in T (its slope falls with the margin), so its
    // stopping tolerance moves T and the end state by far more than with thrust to spare,
    // and the iteration's steps can stall or overshoot: a failure there is one of precision.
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

/// [`solve`] with the time unit `ts`.
fn solve_scaled(p: &Problem, hint: Option<(Vec3, Vec3)>, mut ts: f64) -> Result<Segment, Error> {
    // Where the proven lower bound on T* is far above the unit (see `RESCALE_ABOVE`), the
    // problem is scaled again by that bound.
    let mut s = Scaled::new(p, ts);
    let (mut t, mut tightest) = s.lower_bound()?;
    if t > RESCALE_ABOVE {
        ts *= t;
        s = Scaled::new(p, ts);
        (t, tightest) = s.lower_bound()?;
    }
    check_scale(p, ts)?;
    // A hint in scaled units: `a` is per unit of time, so it scales with `ts`.
    let hint = hint.map(|(a, b)| (a * ts, b));
    if let Some((a, b)) = &hint {
        // Any normal certifies: its first root is a lower bound too (see `steer_with_hint`).
        if let Ok(th) = s.first_root(a, b, t, None) {
            if th.is_finite() && th <= T_HORIZON {
                t = th;
            }
        }
    }

    // Without a hint, the tightest 1D relaxation's costate: the paper's drone often flies
    // nearly bang-bang along one line, where the minimum-energy normal (the gauge's
    // default start) is a poor guess. Any normal certifies, so this only saves iterations.
    let mut normal: Option<(Vec3, Vec3)> = hint.or_else(|| {
        tightest.map(|(e, bb)| {
            let (_, across) = plane_basis(&e, &e);
            bb.costate(&e, &across, t)
        })
    });
    // The previous outer iterate's unit normal and time, for the extrapolated certificate.
    let mut prev: Option<(Vec3, Vec3, f64)> = None;
    let mut iterations = 0;
    let mut converged = false;
    while iterations < MAX_OUTER {
        iterations += 1;
        let (dr, dv) = s.delta(t);
        let (e1, e2) = plane_basis(&dr, &dv);
        let delta = Vector4::new(dr.dot(&e1), dr.dot(&e2), dv.dot(&e1), dv.dot(&e2));
        let start = match normal {
            Some((a, b)) => Vector4::new(a.dot(&e1), a.dot(&e2), b.dot(&e1), b.dot(&e2)),
            None => energy_optimal_normal(&delta, t),
        };
        // A couple of Newton steps suffice while far from T*: any normal certifies. The
        // first solve of a cold start begins from the roughest normal and gets one more
        // (4.25 → 3.97 outer iterations on the paper drone, 3.63 → 3.27 agile).
        let steps = if iterations == 1 && hint.is_none() {
            3
        } else {
            2
        };
        let Some(gg) = gauge(&delta, t, &start, steps).and_then(|g| {
            if g.m > 1.0 + GAUGE_TOL || g.converged {
                Some(g)
            } else {
                gauge(&delta, t, &g.normal, 80)
            }
        }) else {
            return Err(Error::Solver(format!(
                "the gauge solve failed at T = {} s",
                show(t * ts)
            )));
        };
        let n = gg.normal;
        let (a, b) = (e1 * n[0] + e2 * n[1], e1 * n[2] + e2 * n[3]);
        normal = Some((a, b));
        if gg.m <= 1.0 + GAUGE_TOL {
            converged = gg.converged;
            break;
        }
        // φ_λ(T_k) = λ·Δ − h(λ): h is the gauge solve's (the embedding of the plane
        // preserves ‖a τ + b‖), λ·Δ is taken in 3D, where Δ need not lie in the plane.
        let value = a.dot(&dr) + b.dot(&dv) - gg.h;
        // Any normal certifies the interval after T_k on which its φ stays positive, so the
        // first root of any normal with φ > 0 at T_k is a proven lower bound. The one tried
        // first is predicted for the time a Newton step on φ_λ reaches ([`follow`]): it
        // usually certifies nearer T* than λ_k itself, and the next gauge solve starts from it.
        let slope = s.phi_slope(&a, &b, t);
        let followed = gg
            .model
            .as_ref()
            .filter(|_| slope < 0.0)
            .and_then(|model| follow(&s, (e1, e2), model, &delta, t, t + value / -slope))
            .and_then(|(fa, fb)| match s.first_root(&fa, &fb, t, None) {
                Ok(n) if n > t && n <= T_HORIZON => Some((n, fa, fb)),
                _ => None,
            });
        let nrm = (a.norm_squared() + b.norm_squared()).sqrt();
        let (ua, ub) = (a / nrm, b / nrm);
        let mut next;
        // The extrapolation below assumes successive steps of the gauge normals alone.
        let mut drift = true;
        if let Some((n, fa, fb)) = followed {
            next = n;
            normal = Some((fa, fb));
            drift = false;
        } else {
            next = s.first_root(&a, &b, t, Some(value))?;
            // While the iteration converges linearly the normals drift along a line: continue
            // the certificate from `next` with the normal extrapolated to the limit of that
            // drift (ratio ρ of successive T steps). If its φ is not positive at `next` this
            // costs one evaluation and changes nothing.
            if let Some((pa, pb, pt)) = prev {
                let rho = (next - t) / (t - pt);
                let beta = (rho / (1.0 - rho)).clamp(0.0, 1.0);
                let (xa, xb) = (ua + (ua - pa) * beta, ub + (ub - pb) * beta);
                if let Ok(n2) = s.first_root(&xa, &xb, next, None) {
                    if n2 > next && n2 <= T_HORIZON {
                        next = n2;
                        normal = Some((xa, xb));
                    }
                }
            }
        }
        prev = drift.then_some((ua, ub, t));
        if next > T_HORIZON {
            return Err(if s.g.norm() >= 1.0 {
                Error::Infeasible(format!(
                    "no trajectory reaches the goal within {} s: accel_max is too small against gravity",
                    show(T_HORIZON * ts)
                ))
            } else {
                Error::Solver("the certified iteration diverged".into())
            });
        }
        if next <= t {
            // The certificate cannot move further: m(T) is one to within rounding.
            converged = gg.m <= 1.0 + 1e-9;
            break;
        }
        t = next;
    }
    let weak = s.g.norm() >= 1.0;
    if weak && (!converged || t > WEAK_HORIZON) {
        return Err(Error::Infeasible(format!(
            "no trajectory was found within {} s: accel_max ≤ |g|, so the drone cannot hover with \
             margin, and the goal is reached at best asymptotically",
            show(t * ts)
        )));
    }
    let Some((a, b)) = normal.filter(|_| converged) else {
        return Err(Error::Solver(format!(
            "the certified iteration did not converge in {iterations} steps (last T = {} s)",
            show(t * ts)
        )));
    };
    let segment = Segment {
        problem: *p,
        duration: t * ts,
        a: a / ts,
        b,
        iterations,
    };
    verify(&segment)?;
    Ok(segment)
}

/// `‖v‖` without underflow or overflow of the squares.
fn safe_norm(v: &Vec3) -> f64 {
    let m = v.amax();
    if m > 0.0 {
        m * (v / m).norm()
    } else {
        0.0
    }
}

/// Refuses a problem whose time, length or speed scale lies outside [`SCALE_RANGE`].
fn check_scale(p: &Problem, ts: f64) -> Result<(), Error> {
    let am = p.accel_max;
    let (lo, hi) = SCALE_RANGE;
    let scales = [ts, am * ts, am * ts * ts];
    if scales.iter().all(|x| (lo..=hi).contains(x)) {
        Ok(())
    } else {
        Err(Error::InvalidInput(format!(
            "the problem's time, speed and length scales ({:.3e} s, {:.3e} m/s, {:.3e} m) must \
             lie within {lo:.0e} to {hi:.0e} (SI units) to be solved in float64",
            scales[0], scales[1], scales[2]
        )))
    }
}

/// Relative tolerance of the end state on the problem's own scales, where float64 resolves
/// the problem well (see [`verify`]).
pub(crate) const END_STATE_TOL: f64 = 1e-9;
/// The loosest relative tolerance ever accepted (see [`verify`]).
pub(crate) const END_STATE_TOL_MAX: f64 = 1e-7;
/// Accuracy of the closed-form end state relative to its largest terms: the largest miss in
/// the seeded harness is 5e-12 of `(accel_max + ‖g‖) T²` (weak-margin vertical flips), and
/// this leaves a factor of six.
const TERMS_TOL: f64 = 3e-11;

/// Checks the end state against the goal before the segment is returned.
///
/// The tolerance is relative to the problem's own data, not to the flight. Its scales are
/// the length `L = ‖Δr‖ + (‖v₀‖² + ‖v_f‖²)/accel_max` and the speed
/// `V = ‖v₀‖ + ‖v_f‖ + √(accel_max ‖Δr‖)`. The end state is a sum of terms as large as
/// `K = (accel_max + ‖g‖) T² + ‖v₀‖ T` that cancel down to `L`, and the closed forms are
/// accurate to about `TERMS_TOL · K`; so the position must be within
/// `clamp(TERMS_TOL · K/L, 1e-9, 1e-7) · L` of the goal, and the velocity likewise, plus
/// four rounding units of the boundary values themselves (below which the goal is not even
/// represented; the largest components stand for the norms there). Where `K/L ≤ 30`, as for
/// most problems with thrust to spare, the tolerance is `1e-9`; the paper's drone flipping
/// its vertical speed reaches `K/L ~ 10³`. Near hover (`accel_max → ‖g‖`) `K/L` grows like
/// `1/margin`; when a miss exceeds the loosest tolerance there, the problem is too
/// ill-conditioned for float64 and the error is
/// [`Error::Precision`].
fn verify(seg: &Segment) -> Result<(), Error> {
    let p = &seg.problem;
    let t = seg.duration;
    let am = p.accel_max;
    let end = seg.sample(t);
    let eps = f64::EPSILON;
    // The largest components bound the rounding of the positions (no square roots needed).
    let (r0, rf) = (p.start_position.amax(), p.end_position.amax());
    let (v0, vf) = (p.start_velocity.norm(), p.end_velocity.norm());
    let dr = (p.end_position - p.start_position).norm();
    let length = dr + (v0 * v0 + vf * vf) / am;
    let speed = v0 + vf + (am * dr).sqrt();
    let accel = am + p.gravity.norm();
    let (terms_r, terms_v) = (accel * t * t + v0 * t, accel * t + v0);
    let rel = |terms: f64, scale: f64| {
        (TERMS_TOL * terms / scale).clamp(END_STATE_TOL, END_STATE_TOL_MAX)
    };
    let (rel_r, rel_v) = (rel(terms_r, length), rel(terms_v, speed));
    let tol_r = rel_r * length + 4.0 * eps * (r0 + rf);
    let tol_v = rel_v * speed + 4.0 * eps * (v0 + vf);
    // Divided before the norm, so that no square overflows.
    let er2 = ((end.position - p.end_position) / tol_r).norm_squared();
    let ev2 = ((end.velocity - p.end_velocity) / tol_v).norm_squared();
    if er2 <= 1.0 && ev2 <= 1.0 {
        return Ok(());
    }
    let (er, ev) = (er2.sqrt(), ev2.sqrt());
    let miss = format!(
        "the end position misses by {:.3e} m (tolerance {tol_r:.3e} m), the end velocity by \
         {:.3e} m/s (tolerance {tol_v:.3e} m/s), T = {t:.6e} s",
        er * tol_r,
        ev * tol_v
    );
    let capped = rel_r.max(rel_v) >= END_STATE_TOL_MAX;
    if !(er.is_finite() && ev.is_finite() && capped) {
        return Err(Error::Solver(format!("verification failed: {miss}")));
    }
    let margin = am / p.gravity.norm() - 1.0;
    Err(Error::Precision(format!(
        "the answer cannot be resolved in float64: {miss}. The end state is a difference of \
         terms up to {terms_r:.3e} m for a move of scale {length:.3e} m, because the thrust \
         margin over gravity, accel_max/|g| − 1 = {margin:.3e}, is so small (every problem \
         is solved above a margin of {PRECISION_MARGIN:.0e}; below it, some are refused)"
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: the least T on a fine grid at which some one-switch bang-bang profile
    /// (either order, any switching instant) reaches `(x, uf)` from `(0, u0)` to 1e-3,
    /// with the sign of its first phase and that phase's duration.
    fn brute_force(x: f64, u0: f64, uf: f64, ge: f64) -> (f64, f64, f64) {
        let (up, dn) = (1.0 + ge, -(1.0 - ge));
        let mut best = (f64::INFINITY, 0.0, 0.0);
        for (first, a1, a2) in [(1.0, up, dn), (-1.0, dn, up)] {
            // Phase times t1, t2 from the velocity condition for each t1.
            for k in 0..=40_000 {
                let t1 = k as f64 * 2.5e-4;
                let v1 = u0 + a1 * t1;
                let t2 = (uf - v1) / a2;
                if t2 < 0.0 {
                    continue;
                }
                let xe = u0 * t1 + 0.5 * a1 * t1 * t1 + v1 * t2 + 0.5 * a2 * t2 * t2;
                if (xe - x).abs() < 1e-3 && t1 + t2 < best.0 {
                    best = (t1 + t2, first, t1);
                }
            }
        }
        best
    }

    #[test]
    fn plane_basis_is_orthonormal_and_spans_the_data() {
        // Random pairs, pairs at angles down to 1e-11 rad (above the collinear cut of
        // 1e-12), exactly collinear pairs and a zero vector. Tolerances: orthonormality
        // is set by rounding of a few products (≤ 1e-15 of one, allowed 1e-14); the data
        // lie in the plane to the rounding of the cross product relative to the angle
        // between them, ~1e-16/θ of their length (allowed 1e-5 at θ = 1e-11); for the
        // collinear pair only the longer vector is spanned.
        let mut rng = Vec3::new(0.3, -0.7, 0.2);
        let mut pairs = Vec::new();
        for k in 0..200 {
            rng = Vec3::new(
                (rng.x * 7.1 + 0.13).sin(),
                (rng.y * 5.3 + 0.71).sin(),
                (rng.z * 3.7 + 0.37).sin(),
            );
            let x = rng * (1.0 + k as f64);
            let turn = x.cross(&Vec3::new(0.2, 0.9, -0.4)).normalize() * x.norm();
            let angle = 10f64.powi(-(k % 12));
            pairs.push((x, x * 0.3 + turn * angle));
        }
        pairs.push((Vec3::new(1.0, 2.0, 3.0), Vec3::new(2.0, 4.0, 6.0)));
        pairs.push((Vec3::zeros(), Vec3::new(0.0, 0.0, 2.0)));
        for (x, y) in pairs {
            let (e1, e2) = plane_basis(&x, &y);
            assert!((e1.norm() - 1.0).abs() <= 1e-14 && (e2.norm() - 1.0).abs() <= 1e-14);
            assert!(e1.dot(&e2).abs() <= 1e-14, "{x:?} {y:?}");
            let n = e1.cross(&e2);
            let (nx, ny) = (x.norm(), y.norm());
            let collinear = x.cross(&y).norm() <= 1e-12 * nx * ny;
            for (v, nv) in [(x, nx), (y, ny)] {
                if collinear && nv < nx.max(ny) {
                    continue;
                }
                assert!(
                    n.dot(&v).abs() <= 1e-5 * nv,
                    "{v:?} leaves the plane of {x:?}, {y:?}"
                );
            }
            if !collinear {
                // At θ ≥ 1e-10 the plane is that of the data to ~1e-6 of their length.
                let theta = (x.cross(&y).norm() / (nx * ny)).asin();
                if theta >= 1e-10 {
                    assert!(n.dot(&y).abs() <= 1e-6 * ny);
                }
            }
        }
    }

    #[test]
    fn bang_bang_costate_reproduces_the_profile() {
        // The navigation formula of `BangBang::costate` must thrust `first · e` before the
        // switch and `−first · e` after it. Checked away from the switch (2 % of the time,
        // where the 1e-3 offset across e tilts the thrust by at most ~1e-3/0.02 rad) on the
        // brute-force cases above and a single-phase one (no switch).
        let e = Vec3::x();
        let across = Vec3::y();
        for &(x, u0, uf, ge) in &[
            (4.0, 0.0, 0.0, 0.0),
            (3.0, 1.0, -0.5, 0.3),
            (-2.0, 0.5, 0.5, -0.6),
            (0.5, 2.0, 0.0, 0.0),
            (1.0, -1.0, 1.5, 0.2),
            (0.5, 0.0, 1.0, 0.0),
        ] {
            let bb = bang_bang_1d(
                &e,
                &Vec3::new(x, 0.0, 0.0),
                &Vec3::new(u0, 0.0, 0.0),
                &Vec3::new(uf, 0.0, 0.0),
                &Vec3::new(ge, 0.0, 0.0),
            )
            .unwrap();
            let t = bb.time;
            let (a, b) = bb.costate(&e, &across, t);
            for k in 0..=100 {
                let elapsed = t * k as f64 / 100.0;
                if (elapsed - bb.switch).abs() < 0.02 * t {
                    continue;
                }
                // w(τ) = b + a τ with τ = t − elapsed.
                let w = b + a * (t - elapsed);
                let along = w.dot(&e) / w.norm();
                let expected = if elapsed < bb.switch {
                    bb.first
                } else {
                    -bb.first
                };
                assert!(
                    along * expected > 0.99,
                    "{x} {u0} {uf} {ge}: {bb:?} at {elapsed}: {along}"
                );
            }
        }
    }

    #[test]
    fn one_dimensional_bound_is_the_bang_bang_minimum() {
        let e = Vec3::x();
        let z = Vec3::zeros();
        // Rest to rest without gravity: T = 2√x exactly.
        let bb = bang_bang_1d(&e, &Vec3::new(4.0, 0.0, 0.0), &z, &z, &z).unwrap();
        assert!((bb.time - 4.0).abs() <= 1e-14, "{bb:?}");
        // Accelerate for half the time, then brake.
        assert!(bb.first > 0.0 && (bb.switch - 2.0).abs() <= 1e-14, "{bb:?}");
        // Against brute force with drift and boundary speeds; the grid (2.5e-4 s, 1e-3 m)
        // limits agreement to ~1e-3 s.
        for &(x, u0, uf, ge) in &[
            (3.0, 1.0, -0.5, 0.3),
            (-2.0, 0.5, 0.5, -0.6),
            (0.5, 2.0, 0.0, 0.0),
            (1.0, -1.0, 1.5, 0.2),
        ] {
            let bb = bang_bang_1d(
                &e,
                &Vec3::new(x, 0.0, 0.0),
                &Vec3::new(u0, 0.0, 0.0),
                &Vec3::new(uf, 0.0, 0.0),
                &Vec3::new(ge, 0.0, 0.0),
            )
            .unwrap();
            let (b, first, switch) = brute_force(x, u0, uf, ge);
            assert!(
                (bb.time - b).abs() <= 2e-3,
                "{x} {u0} {uf} {ge}: {bb:?} vs {b}"
            );
            // The switching structure, which seeds the first normal of a cold solve.
            assert!(
                bb.first * first > 0.0 && (bb.switch - switch).abs() <= 2e-3,
                "{x} {u0} {uf} {ge}: {bb:?} vs ({first}, {switch})"
            );
        }
        // No bound when gravity along e beats the thrust.
        assert!(bang_bang_1d(
            &e,
            &Vec3::new(1.0, 0.0, 0.0),
            &z,
            &z,
            &Vec3::new(1.5, 0.0, 0.0)
        )
        .is_none());
    }
}
