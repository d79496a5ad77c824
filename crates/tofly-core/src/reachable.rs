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

use crate::line_integrals::{line_moments, line_norm_integral, plane_support_moments};
use nalgebra::{Matrix4, Vector2, Vector4};

/// The support function of `K(T)` in the plane, with its gradient and Hessian.
///
/// `λ = (a₁, a₂, b₁, b₂)`; `grad = (∫τu, ∫u)` is the boundary point with normal `λ`.
#[derive(Debug, Clone, Copy)]
pub struct Support {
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

/// `h(λ)` and `∇h(λ)` only.
pub fn support_value(l: &Vector4<f64>, t: f64) -> (f64, Vector4<f64>) {
    let (a, b) = split(l);
    let m = line_moments(&b, &a, t);
    (m.norm, Vector4::new(m.m1[0], m.m1[1], m.m0[0], m.m0[1]))
}

/// `h(λ)`, `∇h(λ)` and `∇²h(λ)`.
pub fn support(l: &Vector4<f64>, t: f64) -> Support {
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
pub fn energy_optimal_normal(delta: &Vector4<f64>, t: f64) -> Vector4<f64> {
    let (dr, dv) = split(delta);
    let a = dr * (12.0 / (t * t * t)) - dv * (6.0 / (t * t));
    let b = dr * (-6.0 / (t * t)) + dv * (4.0 / t);
    Vector4::new(a[0], a[1], b[0], b[1])
}

/// Result of [`gauge`].
#[derive(Debug, Clone, Copy)]
pub struct Gauge {
    /// The best normal found, scaled so that `h(λ) ≈ m`.
    pub normal: Vector4<f64>,
    /// `m = λ·Δ / h(λ)`: a lower bound on the gauge for any `λ`, exact at the optimum.
    pub m: f64,
    /// `h(λ)` at the returned normal.
    pub h: f64,
    /// Newton iterations used.
    pub iterations: usize,
    /// Whether `λ` is the minimiser to rounding.
    pub converged: bool,
    /// The last normal at which the full support (with its Hessian) was evaluated, and
    /// that support: a local model of `K(T)` for the caller.
    pub model: Option<(Vector4<f64>, Support)>,
}

/// Gauge of `Δ = (Δr, Δv)` (plane coordinates) with respect to `K(T)`.
///
/// Minimises the convex function `F(λ) = ½ h(λ)² − λ·Δ`, whose minimiser `λ*`
/// satisfies `h(λ*) ∇h(λ*) = Δ`, so `m = h(λ*)` and `∇h(λ*) = Δ/m`: the
/// extremal with normal `λ*` reaches `Δ/m`. Damped Newton with a
/// Levenberg–Marquardt shift, which also covers the kinks of `K(T)` (constant
/// thrust) where the Hessian is singular. At most `max_iter` Newton steps; the
/// caller may stop early because any `λ` gives a valid lower bound `m`.
/// Returns `None` if `Δ = 0` or `T ≤ 0`.
pub fn gauge(delta: &Vector4<f64>, t: f64, start: &Vector4<f64>, max_iter: usize) -> Option<Gauge> {
    let dn = delta.norm();
    if dn == 0.0 || t.is_nan() || t <= 0.0 {
        return None;
    }
    let h_of = |l: &Vector4<f64>| {
        let (a, b) = split(l);
        line_norm_integral(&b, &a, t)
    };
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
    let (mut x, s0) = rescaled(*start).or_else(|| rescaled(energy_optimal_normal(delta, t)))?;
    // The support at `x` when already known, and `h(x)` alone when only that is.
    let mut known = Some(s0);
    let mut hx = Some(s0.h);
    let mut nu = 0.0;
    let mut iterations = 0;
    let mut converged = false;
    let mut model = None;
    while iterations < max_iter && !converged {
        iterations += 1;
        let s = known.take().unwrap_or_else(|| support(&x, t));
        model = Some((x, s));
        hx = Some(s.h);
        let g = s.grad * s.h - delta;
        if g.norm() <= 1e-15 * dn {
            converged = true;
            break;
        }
        let hm = s.grad * s.grad.transpose() + s.hess * s.h;
        let scale = hm.diagonal().max().max(f64::MIN_POSITIVE);
        let f0 = 0.5 * s.h * s.h - x.dot(delta);
        // Another Newton step follows this one: the full support at the trial point
        // of the whole step, which is usually accepted, serves it too.
        let more = iterations < max_iter;
        let mut accepted = false;
        for _ in 0..40 {
            let shifted = hm + Matrix4::identity() * (nu * scale);
            let Some(p) = ldl_solve(&shifted, &g) else {
                nu = (nu * 10.0).max(1e-14);
                continue;
            };
            let p = -p;
            // The Newton decrement, about twice the distance to the minimum of F.
            let decrement = -g.dot(&p);
            // Close to the minimum the decrease of F is below its rounding, and
            // Armijo cannot see it: there a Newton step is taken whole.
            if decrement <= 1e-13 * f0.abs() {
                x += p;
                hx = None;
                accepted = true;
                converged = decrement <= 1e-20 * f0.abs();
                break;
            }
            let mut step = 1.0;
            let mut halvings = 0;
            for _ in 0..30 {
                let xn = x + p * step;
                let (hn, sn) = if more && halvings == 0 {
                    let sn = support(&xn, t);
                    (sn.h, Some(sn))
                } else {
                    (h_of(&xn), None)
                };
                if 0.5 * hn * hn - xn.dot(delta) <= f0 - 1e-4 * step * decrement {
                    x = xn;
                    hx = Some(hn);
                    known = sn;
                    accepted = true;
                    break;
                }
                step *= 0.5;
                halvings += 1;
            }
            if accepted {
                nu = if halvings == 0 {
                    nu * 0.1
                } else {
                    (nu * 10.0).max(1e-14)
                };
                if nu < 1e-16 {
                    nu = 0.0;
                }
                break;
            }
            nu = (nu * 10.0).max(1e-14);
        }
        if !accepted {
            // No descent at rounding level: x is the minimiser as far as f64 can tell.
            converged = true;
        }
    }
    let h = hx.unwrap_or_else(|| h_of(&x));
    if !(h.is_finite() && h > 0.0) {
        return None;
    }
    Some(Gauge {
        normal: x,
        m: x.dot(delta) / h,
        h,
        iterations,
        converged,
        model,
    })
}

/// Solves `m x = g` by the square-root-free Cholesky factorisation `m = L D Lᵀ`
/// (unit lower `L`), reading the lower triangle of the symmetric `m`; `None` unless
/// `m` is positive definite (every pivot of `D` positive). Unrolled for 4×4: the
/// Newton steps of [`gauge`] take one or more per iteration.
pub(crate) fn ldl_solve(m: &Matrix4<f64>, g: &Vector4<f64>) -> Option<Vector4<f64>> {
    // Written out: `v_ij = l_ij d_j` before the division, `i_j = 1/d_j`.
    let pivot = |d: f64| (d > 0.0).then(|| 1.0 / d); // also refuses NaN
    let i0 = pivot(m[(0, 0)])?;
    let (v10, v20, v30) = (m[(1, 0)], m[(2, 0)], m[(3, 0)]);
    let (l10, l20, l30) = (v10 * i0, v20 * i0, v30 * i0);
    let i1 = pivot(m[(1, 1)] - v10 * l10)?;
    let (v21, v31) = (m[(2, 1)] - v20 * l10, m[(3, 1)] - v30 * l10);
    let (l21, l31) = (v21 * i1, v31 * i1);
    let i2 = pivot(m[(2, 2)] - v20 * l20 - v21 * l21)?;
    let v32 = m[(3, 2)] - v30 * l20 - v31 * l21;
    let l32 = v32 * i2;
    let i3 = pivot(m[(3, 3)] - v30 * l30 - v31 * l31 - v32 * l32)?;
    // L y = g, then Lᵀ x = D⁻¹ y.
    let y0 = g[0];
    let y1 = g[1] - l10 * y0;
    let y2 = g[2] - l20 * y0 - l21 * y1;
    let y3 = g[3] - l30 * y0 - l31 * y1 - l32 * y2;
    let x3 = y3 * i3;
    let x2 = y2 * i2 - l32 * x3;
    let x1 = y1 * i1 - l21 * x2 - l31 * x3;
    let x0 = y0 * i0 - l10 * x1 - l20 * x2 - l30 * x3;
    Some(Vector4::new(x0, x1, x2, x3))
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
    fn ldl_solve_matches_nalgebra_and_refuses_indefinite() {
        // Against nalgebra's Cholesky on SPD matrices BᵀB + εI of condition up to ~1e8:
        // both are backward stable, so the solutions agree to ~cond · 1e-16 ≤ 1e-7 relative.
        let mut seed = 0x5EEDu64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for k in 0..200 {
            let b = Matrix4::from_fn(|_, _| next());
            let m = b.transpose() * b + Matrix4::identity() * 10f64.powi(-(k % 8));
            let g = Vector4::from_fn(|_, _| next());
            let x = ldl_solve(&m, &g).unwrap();
            let reference = m.cholesky().unwrap().solve(&g);
            assert!(
                (x - reference).norm() <= 1e-7 * reference.norm(),
                "{x:?} vs {reference:?}"
            );
        }
        let indefinite = Matrix4::from_diagonal(&Vector4::new(1.0, 2.0, -1e-3, 4.0));
        assert!(ldl_solve(&indefinite, &Vector4::repeat(1.0)).is_none());
        let nan = Matrix4::from_element(f64::NAN);
        assert!(ldl_solve(&nan, &Vector4::repeat(1.0)).is_none());
    }

    #[test]
    fn gauge_of_a_boundary_point_is_one() {
        // The boundary point of K(T) with a chosen normal has gauge exactly one.
        let l = Vector4::new(0.9, 0.1, -0.5, 0.4);
        let t = 2.0;
        let (_, p) = support_value(&l, t);
        for scale in [0.5, 1.0, 3.0] {
            let g = gauge(&(p * scale), t, &Vector4::new(1.0, 0.0, 0.0, 1.0), 80).unwrap();
            assert!(g.converged);
            // The gauge is 1-homogeneous; Newton converges to rounding.
            assert!((g.m - scale).abs() <= 1e-13 * scale, "{} vs {scale}", g.m);
            let dir = g.normal.normalize();
            assert!((dir - l.normalize()).norm() <= 1e-7, "{dir:?}");
        }
    }
}
