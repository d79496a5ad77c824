//! A last correction of a certified answer's costates at its time, when its end state misses
//! the goal by a hair more than [`super::verify`] allows.
//!
//! Beside the tip of the reachable set (one constant full thrust) the thrust's direction is an
//! ill-conditioned function of the costates, and the gauge's normal at `T*` is good to only
//! about 1e-6: the end state can then miss by a little more than the tolerance (3 of the 10,000
//! seeded turning goals of `benches/bench_tip_hints.py`, and 2 of another seed's, by 1.4 and
//! 2.3 times it: `tests/core/test_steer.py`). The time
//! is the certified minimum all the same (every iterate of a cold run is a proven lower bound,
//! to the iteration's stopping tolerance, and a trajectory of that duration reaching the goal
//! proves it reachable then); what is off is only the costate. So the end state is corrected
//! at that time by Gauss–Newton on `(a, b)`. Only cold runs are corrected: a hint's lower
//! bound can round past the minimum (see [`super::steer_with_hint`]), and a hinted run that
//! fails verification gets the cold start's answer instead.
//!
//! The end state is `v₀ + g T + A m₀` and `r₀ + v₀ T + g T²/2 + A m₁`, with the moments
//! `m_k = ∫₀ᵀ σ^k û dσ` of the thrust direction `û = w/‖w‖` along the costate line
//! `w(σ) = b + a σ` (`σ` the time to go). Since `∂û/∂w = (I − ûûᵀ)/‖w‖`,
//! `∂m₀/∂b = S₀`, `∂m₀/∂a = ∂m₁/∂b = S₁` and `∂m₁/∂a = S₂`, with
//! `S_k = ∫₀ᵀ σ^k (I − ûûᵀ)/‖w‖ dσ = B Q_k Bᵀ + nnᵀ tr Q_k` from the plane's Hessian moments
//! `Q_k` ([`plane_support_moments`]). The costates' scale is free (the thrust depends on their
//! direction only), so the Jacobian has a null direction; the step is the least-squares one
//! of smallest norm (a truncated SVD).

use super::verify::reaches_goal;
use crate::linalg::plane_basis;
use crate::line_integrals::plane_support_moments;
use crate::{Problem, Segment, Vec3};
use nalgebra::{Matrix3, Matrix3x2, Matrix6, Vector2, Vector6};

/// Gauss–Newton steps at most.
const STEPS: usize = 4;
/// Halvings of a step that does not lower the miss, before the correction gives up.
const HALVINGS: usize = 4;
/// Singular values below this fraction of the largest are dropped from the step: the scale
/// direction (zero to rounding, ~1e-16 of the largest) and, beside the tip, a second one
/// about `‖a‖²` of it (the family of near-constant thrusts).
const RANK_TOL: f64 = 1e-12;

/// `seg` with its costates corrected at its duration so that it verifies, or `None` if no step
/// of the correction lowers the miss far enough (or it is not defined: a degenerate costate
/// line, non-finite data). Each step is kept only if it lowers the miss, halved if need be.
pub(super) fn refine(seg: &Segment) -> Option<Segment> {
    let p = seg.problem;
    let t = seg.duration;
    // Rows scaled by the goal's length and speed, the scales of the verification's tolerances.
    let (v0, vf) = (p.start_velocity.norm(), p.end_velocity.norm());
    let dr = (p.end_position - p.start_position).norm();
    let length = dr + (v0 * v0 + vf * vf) / p.accel_max;
    let speed = v0 + vf + (p.accel_max * dr).sqrt();
    if !(t > 0.0 && length > 0.0 && speed > 0.0) {
        return None;
    }
    let miss = |s: &Segment| {
        let end = s.sample(t);
        let mut res = Vector6::zeros();
        res.fixed_rows_mut::<3>(0)
            .copy_from(&((end.position - p.end_position) / length));
        res.fixed_rows_mut::<3>(3)
            .copy_from(&((end.velocity - p.end_velocity) / speed));
        res
    };
    let mut s = *seg;
    let mut res = miss(&s);
    for _ in 0..STEPS {
        let j = jacobian(&p, &s, length, speed);
        if !(j.iter().all(|x| x.is_finite()) && res.iter().all(|x| x.is_finite())) {
            return None;
        }
        let svd = j.svd(true, true);
        let top = svd.singular_values.max();
        let step = svd.solve(&(-res), RANK_TOL * top).ok()?;
        let (db, da) = (step.fixed_rows::<3>(0), step.fixed_rows::<3>(3));
        let (next, next_res) = (0..HALVINGS).find_map(|k| {
            let f = 0.5_f64.powi(k as i32);
            let mut c = s;
            c.b += db * f;
            c.a += da * f;
            let r = miss(&c);
            (r.norm() < res.norm()).then_some((c, r))
        })?;
        (s, res) = (next, next_res);
        if reaches_goal(&s) {
            return Some(s);
        }
    }
    None
}

/// The end state's Jacobian in `(b, a)` (columns), position rows over `length` and velocity
/// rows over `speed` (see the module).
fn jacobian(p: &Problem, s: &Segment, length: f64, speed: f64) -> Matrix6<f64> {
    let (am, t) = (p.accel_max, s.duration);
    let (e1, e2) = plane_basis(&s.b, &s.a);
    let normal = e1.cross(&e2);
    let to_plane = |w: &Vec3| Vector2::new(w.dot(&e1), w.dot(&e2));
    let (_, q) = plane_support_moments(&to_plane(&s.b), &to_plane(&s.a), t);
    let basis = Matrix3x2::from_columns(&[e1, e2]);
    let sk: [Matrix3<f64>; 3] = std::array::from_fn(|k| {
        basis * q[k] * basis.transpose() + normal * normal.transpose() * q[k].trace()
    });
    let mut j = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(sk[1] * (am / length)));
    j.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(sk[2] * (am / length)));
    j.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(sk[0] * (am / speed)));
    j.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(sk[1] * (am / speed)));
    j
}
