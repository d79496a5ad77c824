//! The certificate of minimality: `φ_λ(T)` and its first root (math.md, "A certificate of
//! minimality").
//!
//! For any costate direction `λ = (a, b)`, the function
//! `φ_λ(T) = a·Δr(T) + b·Δv(T) − ∫₀ᵀ ‖a τ + b‖ dτ` is positive only at times `T`
//! when the goal is unreachable (weak duality: `λ·Δ ≤ h(λ)` for every reachable
//! `Δ`, with `h` the support function of [`crate::reachable`]). So if `φ_λ > 0` on
//! `[T_k, T')`, no time below `T'` works: the first root of `φ_λ` after `T_k` is a proven
//! lower bound on `T*`, for any `λ` with `φ_λ(T_k) > 0`.

use super::scaling::Scaled;
use crate::line_integrals::line_norm_integral_and_end;
use crate::{Error, Vec3};

/// Largest normalised time searched.
pub(super) const T_HORIZON: f64 = 1e7;
/// Safe steps per root of `φ_λ`.
const MAX_SAFE_STEPS: usize = 200;
/// `φ_λ` at or below this fraction of its size `(‖a‖ (T + 1) + ‖b‖) (T + 1)` is at its root.
const ROOT_TOL: f64 = 1e-15;
/// `φ_λ` within this fraction of its size while not falling has touched zero
/// ([`Scaled::certified_from`]); as loose as the outer iteration's tangent test
/// (`TANGENT_GAUGE_TOL`), and far above the rounding of `φ_λ`.
const TOUCH_TOL: f64 = 1e-9;
/// A safe step below this fraction of `T` is lost to rounding: the root is reached.
const STEP_TOL: f64 = 1e-16;

impl Scaled {
    /// `φ_λ(T)` and `φ_λ'(T)` for `λ = (a, b)` in 3D.
    pub(super) fn phi(&self, a: &Vec3, b: &Vec3, t: f64) -> (f64, f64) {
        let (dr, dv) = self.delta(t);
        let (n, end) = line_norm_integral_and_end(b, a, t);
        let value = a.dot(&dr) + b.dot(&dv) - n;
        (value, self.phi_slope_with(a, b, t, end))
    }

    /// `φ_λ'(T)` alone.
    pub(super) fn phi_slope(&self, a: &Vec3, b: &Vec3, t: f64) -> f64 {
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
    pub(super) fn first_root(
        &self,
        a: &Vec3,
        b: &Vec3,
        t: f64,
        value: Option<f64>,
    ) -> Result<f64, Error> {
        self.first_root_or_touch(a, b, t, value, 0.0)
    }

    /// [`Scaled::first_root`], stopping also where `φ_λ` is within `touch` of zero (relative
    /// to its size) and not falling: there it has touched zero, tangentially, at or just before
    /// this time, and the next root may be far beyond `T*` (the result is then the time before
    /// the touch, still a proven bound).
    fn first_root_or_touch(
        &self,
        a: &Vec3,
        b: &Vec3,
        mut t: f64,
        value: Option<f64>,
        touch: f64,
    ) -> Result<f64, Error> {
        let (ag, na) = (a.dot(&self.g), a.norm());
        let curv = ag + na;
        let (mut f, mut df) = match value {
            Some(f) => (f, self.phi_slope(a, b, t)),
            None => self.phi(a, b, t),
        };
        let size = na * (t + 1.0) + b.norm();
        let mut before = None;
        for _ in 0..MAX_SAFE_STEPS {
            if f <= ROOT_TOL * size * (t + 1.0) {
                return Ok(t);
            }
            if f <= touch * size * (t + 1.0) && df >= 0.0 {
                return Ok(before.unwrap_or(t));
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
            if step.is_nan() || step <= STEP_TOL * t || t > T_HORIZON {
                return Ok(t);
            }
            before = Some(t);
            t += step;
            (f, df) = self.phi(a, b, t);
        }
        Ok(t)
    }

    /// `t` lifted to the first root of `φ_λ` for `λ = (a, b)` when that root is a finite
    /// time within [`T_HORIZON`]: any normal certifies, a hint's included (up to the rounding
    /// at the tip that [`crate::steer_with_hint`] describes).
    ///
    /// A hint's `φ_λ` can touch zero tangentially, on a goal at the tip of the reachable set
    /// (one constant full thrust), and its rounding there keep it a hair above zero: the safe
    /// steps then went on to the next root, 18 times `T*` for a seeded tip goal. So the lift
    /// stops at such a touch ([`TOUCH_TOL`]), and the outer iteration goes on from there.
    pub(super) fn certified_from(&self, a: &Vec3, b: &Vec3, t: f64) -> f64 {
        match self.first_root_or_touch(a, b, t, None, TOUCH_TOL) {
            Ok(th) if th.is_finite() && th <= T_HORIZON => th,
            _ => t,
        }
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
