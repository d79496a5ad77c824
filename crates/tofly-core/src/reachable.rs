//! The reachable set and its support function (math.md, "A certificate of minimality").
//!
//! Work in normalised units (`accel_max = 1`). With the drift removed, the goal
//! must be met by what the thrust alone contributes over `[0, T]`:
//!
//! ```text
//! Δr(T) = r_f − r_0 − v_0 T − ½ g T² = ∫₀ᵀ (T − t) u dt,   Δv(T) = v_f − v_0 − g T = ∫₀ᵀ u dt.
//! ```
//!
//! The set `K(T)` of such pairs for `‖u‖ ≤ 1` is convex. Its support function in
//! the direction `λ = (a, b)` is `h(λ) = ∫₀ᵀ ‖a τ + b‖ dτ` (with `τ = T − t`), and
//! the boundary point with normal `λ` is `∇h(λ)`, reached by the thrust
//! `u = (a τ + b)/‖a τ + b‖`: the navigation formula. The goal is reachable at `T`
//! exactly when its gauge `m(T) = max_λ λ·Δ / h(λ)` is at most one.
//!
//! By the reflection symmetry of `K(T)`, the maximising `λ` lies in the plane of
//! `Δr` and `Δv`; the solve works there, in two dimensions.
//!
//! Here: the support function with its gradient and Hessian ([`support`]), the
//! minimum-energy normal that starts the gauge solve, and the gauge itself, by damped Newton
//! with a Levenberg–Marquardt shift ([`gauge`]).

use crate::linalg::{ldl_solve, ShiftSchedule, ARMIJO_FRACTION};
#[cfg(test)]
use crate::line_integrals::line_moments;
use crate::line_integrals::{line_norm_integral, plane_support_moments};
use nalgebra::{Matrix4, Vector2, Vector4};

/// The support function of `K(T)` in the plane, with its gradient and Hessian.
///
/// `λ = (a₁, a₂, b₁, b₂)`; `grad = (∫τu, ∫u)` is the boundary point with normal `λ`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Support {
    /// `h(λ) = ∫₀ᵀ ‖a τ + b‖ dτ`.
    pub h: f64,
    /// `∇h(λ)`.
    pub grad: Vector4<f64>,
    /// `∇²h(λ)`.
    pub hess: Matrix4<f64>,
}

fn split(l: &Vector4<f64>) -> (Vector2<f64>, Vector2<f64>) {
    (Vector2::new(l[0], l[1]), Vector2::new(l[2], l[3]))
}

/// `h(λ)` and `∇h(λ)` only (for the tests: the solver always needs the Hessian too).
#[cfg(test)]
fn support_value(l: &Vector4<f64>, t: f64) -> (f64, Vector4<f64>) {
    let (a, b) = split(l);
    let m = line_moments(&b, &a, t);
    (m.norm, Vector4::new(m.m1[0], m.m1[1], m.m0[0], m.m0[1]))
}

/// `h(λ)`, `∇h(λ)` and `∇²h(λ)`.
#[inline(always)]
pub(crate) fn support(l: &Vector4<f64>, t: f64) -> Support {
    let (a, b) = split(l);
    let (m, [q0, q1, q2]) = plane_support_moments(&b, &a, t);
    let grad = Vector4::new(m.m1[0], m.m1[1], m.m0[0], m.m0[1]);
    let mut hess = Matrix4::zeros();
    hess.fixed_view_mut::<2, 2>(0, 0).copy_from(&q2);
    hess.fixed_view_mut::<2, 2>(0, 2).copy_from(&q1);
    hess.fixed_view_mut::<2, 2>(2, 0).copy_from(&q1);
    hess.fixed_view_mut::<2, 2>(2, 2).copy_from(&q0);
    Support {
        h: m.norm,
        grad,
        hess,
    }
}

/// The minimum-energy (L2) costate for the same boundary data: a good start for [`gauge`].
pub(crate) fn energy_optimal_normal(delta: &Vector4<f64>, t: f64) -> Vector4<f64> {
    let (dr, dv) = split(delta);
    let a = dr * (12.0 / (t * t * t)) - dv * (6.0 / (t * t));
    let b = dr * (-6.0 / (t * t)) + dv * (4.0 / t);
    Vector4::new(a[0], a[1], b[0], b[1])
}

/// Why [`gauge`] stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum GaugeStop {
    /// `λ` is the minimiser to rounding: the gradient of `F` vanished, or the Newton
    /// decrement did.
    Minimised,
    /// No shifted Newton step decreases `F` at rounding level: `λ` is the minimiser as far
    /// as f64 can tell.
    NoDescent,
    /// The step limit came first (any `λ` gives a valid lower bound all the same).
    StepLimit,
}

impl GaugeStop {
    /// Whether `λ` is the minimiser to rounding.
    pub(crate) fn converged(self) -> bool {
        !matches!(self, GaugeStop::StepLimit)
    }
}

/// Result of [`gauge`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Gauge {
    /// The best normal found, scaled so that `h(λ) ≈ m`.
    pub normal: Vector4<f64>,
    /// `m = λ·Δ / h(λ)`: a lower bound on the gauge for any `λ`, exact at the optimum.
    pub m: f64,
    /// `h(λ)` at the returned normal.
    pub h: f64,
    /// Why the Newton iteration stopped.
    pub stop: GaugeStop,
    /// The last normal at which the full support (with its Hessian) was evaluated, and
    /// that support: a local model of `K(T)` for the caller.
    pub model: Option<(Vector4<f64>, Support)>,
}

/// The gradient of `F` at or below this fraction of `‖Δ‖` is rounding: `λ` is the minimiser.
const GRADIENT_TOL: f64 = 1e-15;
/// A Newton decrement below this fraction of `|F|` is below the rounding of `F`, where Armijo
/// cannot see the decrease: the step is taken whole.
const WHOLE_STEP_DECREMENT: f64 = 1e-13;
/// A whole step with a decrement below this fraction of `|F|` reaches the minimiser.
const MINIMISED_DECREMENT: f64 = 1e-20;
/// Levenberg–Marquardt shifts tried per Newton step before giving up on descent.
const MAX_SHIFTS: usize = 40;
/// Halvings of one backtracking line search.
const MAX_HALVINGS: usize = 30;
/// The shift schedule, in units of the largest diagonal entry of the Newton matrix.
const SHIFT: ShiftSchedule = ShiftSchedule {
    floor: 1e-14,
    cut: 1e-16,
};

/// Gauge of `Δ = (Δr, Δv)` (plane coordinates) with respect to `K(T)`.
///
/// Minimises the convex function `F(λ) = ½ h(λ)² − λ·Δ`, whose minimiser `λ*`
/// satisfies `h(λ*) ∇h(λ*) = Δ`, so `m = h(λ*)` and `∇h(λ*) = Δ/m`: the
/// extremal with normal `λ*` reaches `Δ/m`. Damped Newton with a
/// Levenberg–Marquardt shift, which also covers the kinks of `K(T)` (constant
/// thrust) where the Hessian is singular. At most `max_iter` Newton steps; the
/// caller may stop early because any `λ` gives a valid lower bound `m`.
/// Returns `None` if `Δ = 0` or `T ≤ 0`.
pub(crate) fn gauge(
    delta: &Vector4<f64>,
    t: f64,
    start: &Vector4<f64>,
    max_iter: usize,
) -> Option<Gauge> {
    let mut run = GaugeNewton::start(delta, t, start)?;
    while run.iterations < max_iter && run.stop.is_none() {
        run.step(max_iter);
    }
    run.finish()
}

/// The damped Newton iteration of [`gauge`] between steps.
///
/// Its methods (and [`support`]) are inlined into [`gauge`], the one hot loop they were
/// written as: otherwise its state, supports of 168 bytes included, goes through memory at
/// every step (docs/benchmarks.md, "Layout of the core").
struct GaugeNewton<'a> {
    delta: &'a Vector4<f64>,
    /// `‖Δ‖`.
    size: f64,
    t: f64,
    /// The iterate `λ`.
    x: Vector4<f64>,
    /// The support at `x` when already known.
    known: Option<Support>,
    /// `h(x)` when known (alone).
    hx: Option<f64>,
    /// The Levenberg–Marquardt shift.
    nu: f64,
    iterations: usize,
    stop: Option<GaugeStop>,
    model: Option<(Vector4<f64>, Support)>,
}

impl<'a> GaugeNewton<'a> {
    /// The best multiple of `start` (else of the minimum-energy normal), or `None` if
    /// `Δ = 0`, `T ≤ 0` or neither start has `λ·Δ > 0`.
    #[inline(always)]
    fn start(delta: &'a Vector4<f64>, t: f64, start: &Vector4<f64>) -> Option<Self> {
        let size = delta.norm();
        if size == 0.0 || t.is_nan() || t <= 0.0 {
            return None;
        }
        // The best multiple of the start (F is quadratic along a ray), taken from one
        // evaluation: h is 1-homogeneous, so ∇h is unchanged and ∇²h scales by 1/c.
        let rescaled = |l: Vector4<f64>| {
            let mut s = support(&l, t);
            let dot = l.dot(delta);
            (s.h > 0.0 && dot > 0.0).then(|| {
                let c = dot / (s.h * s.h);
                s.h *= c;
                s.hess /= c;
                (l * c, s)
            })
        };
        let (x, s0) = rescaled(*start).or_else(|| rescaled(energy_optimal_normal(delta, t)))?;
        Some(Self {
            delta,
            size,
            t,
            x,
            known: Some(s0),
            hx: Some(s0.h),
            nu: 0.0,
            iterations: 0,
            stop: None,
            model: None,
        })
    }

    /// `h(λ)` alone.
    #[inline(always)]
    fn h_of(&self, l: &Vector4<f64>) -> f64 {
        let (a, b) = split(l);
        line_norm_integral(&b, &a, self.t)
    }

    /// One Newton iteration; sets `stop` once `x` is the minimiser to rounding.
    #[inline(always)]
    fn step(&mut self, max_iter: usize) {
        self.iterations += 1;
        let s = self
            .known
            .take()
            .unwrap_or_else(|| support(&self.x, self.t));
        self.model = Some((self.x, s));
        self.hx = Some(s.h);
        let g = s.grad * s.h - self.delta;
        if g.norm() <= GRADIENT_TOL * self.size {
            self.stop = Some(GaugeStop::Minimised);
            return;
        }
        let hm = s.grad * s.grad.transpose() + s.hess * s.h;
        let f0 = 0.5 * s.h * s.h - self.x.dot(self.delta);
        // Another Newton step follows this one: the full support at the trial point
        // of the whole step, which is usually accepted, serves it too.
        let more = self.iterations < max_iter;
        if !self.shifted_step(&hm, &g, f0, more) {
            self.stop = Some(GaugeStop::NoDescent);
        }
    }

    /// The Newton step on `F` (value `f0`, gradient `g`, Hessian `hm`), shifted until a
    /// backtracking line search accepts it; whether one was.
    #[inline(always)]
    fn shifted_step(&mut self, hm: &Matrix4<f64>, g: &Vector4<f64>, f0: f64, more: bool) -> bool {
        let scale = hm.diagonal().max().max(f64::MIN_POSITIVE);
        for _ in 0..MAX_SHIFTS {
            let shifted = hm + Matrix4::identity() * (self.nu * scale);
            let Some(p) = ldl_solve(&shifted, g) else {
                self.nu = SHIFT.raise(self.nu);
                continue;
            };
            let p = -p;
            // The Newton decrement, about twice the distance to the minimum of F.
            let decrement = -g.dot(&p);
            if decrement <= WHOLE_STEP_DECREMENT * f0.abs() {
                self.x += p;
                self.hx = None;
                if decrement <= MINIMISED_DECREMENT * f0.abs() {
                    self.stop = Some(GaugeStop::Minimised);
                }
                return true;
            }
            if let Some(halvings) = self.backtrack(&p, f0, decrement, more) {
                self.nu = if halvings == 0 {
                    SHIFT.lower(self.nu)
                } else {
                    SHIFT.raise(self.nu)
                };
                return true;
            }
            self.nu = SHIFT.raise(self.nu);
        }
        false
    }

    /// Armijo backtracking along `p` from `x`; the number of halvings of the accepted step.
    #[inline(always)]
    fn backtrack(
        &mut self,
        p: &Vector4<f64>,
        f0: f64,
        decrement: f64,
        more: bool,
    ) -> Option<usize> {
        let mut step = 1.0;
        for halvings in 0..MAX_HALVINGS {
            let xn = self.x + p * step;
            let (hn, sn) = if more && halvings == 0 {
                let sn = support(&xn, self.t);
                (sn.h, Some(sn))
            } else {
                (self.h_of(&xn), None)
            };
            if 0.5 * hn * hn - xn.dot(self.delta) <= f0 - ARMIJO_FRACTION * step * decrement {
                self.x = xn;
                self.hx = Some(hn);
                self.known = sn;
                return Some(halvings);
            }
            step *= 0.5;
        }
        None
    }

    #[inline(always)]
    fn finish(self) -> Option<Gauge> {
        let h = self.hx.unwrap_or_else(|| self.h_of(&self.x));
        if !(h.is_finite() && h > 0.0) {
            return None;
        }
        Some(Gauge {
            normal: self.x,
            m: self.x.dot(self.delta) / h,
            h,
            stop: self.stop.unwrap_or(GaugeStop::StepLimit),
            model: self.model,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_and_hessian_match_finite_differences() {
        let l = Vector4::new(0.7, -0.2, -0.4, 0.3);
        let t = 1.3;
        let s = support(&l, t);
        let h = 1e-6;
        for j in 0..4 {
            let mut d = Vector4::zeros();
            d[j] = h;
            let (hp, gp) = support_value(&(l + d), t);
            let (hm, gm) = support_value(&(l - d), t);
            // Central differences, h = 1e-6: about 1e-9 of truncation and rounding.
            assert!(((hp - hm) / (2.0 * h) - s.grad[j]).abs() <= 1e-9);
            let col = (gp - gm) / (2.0 * h);
            for i in 0..4 {
                assert!(
                    (col[i] - s.hess[(i, j)]).abs() <= 1e-8,
                    "{i},{j}: {} vs {}",
                    col[i],
                    s.hess[(i, j)]
                );
            }
        }
    }

    #[test]
    fn gauge_of_a_boundary_point_is_one() {
        // The boundary point of K(T) with a chosen normal has gauge exactly one.
        let l = Vector4::new(0.9, 0.1, -0.5, 0.4);
        let t = 2.0;
        let (_, p) = support_value(&l, t);
        for scale in [0.5, 1.0, 3.0] {
            let g = gauge(&(p * scale), t, &Vector4::new(1.0, 0.0, 0.0, 1.0), 80).unwrap();
            assert!(g.stop.converged());
            // The gauge is 1-homogeneous; Newton converges to rounding.
            assert!((g.m - scale).abs() <= 1e-13 * scale, "{} vs {scale}", g.m);
            let dir = g.normal.normalize();
            assert!((dir - l.normalize()).norm() <= 1e-7, "{dir:?}");
        }
    }
}
