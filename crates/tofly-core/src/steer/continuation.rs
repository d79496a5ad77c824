//! Continuation of the costate from `T_k` to the next time: the normals tried first for the
//! next certificate, which also start the next gauge solve.
//!
//! Any normal certifies (see [`super::certificate`]), so these choices only save outer
//! iterations: [`predict_costate`], a linearised joint Newton step in `(λ, T)`, and, when it
//! fails, [`extrapolate_drift`], the limit of the drift of successive gauge normals.

use super::certificate::T_HORIZON;
use super::scaling::Scaled;
use super::Plane;
use crate::linalg::ldl_solve;
use crate::reachable::Support;
use crate::Vec3;
use nalgebra::Vector4;

/// The costate at `next` predicted from the gauge's model at `T = t`.
///
/// At the minimum time the costate satisfies `∇h(λ; T) = Δ(T)` (the goal is the boundary
/// point with normal λ). Linearised about the model `(x, ∇h, ∇²h)` in `(λ, T)`:
///
/// ```text
/// ∇²h dλ + c dT = Δ(t) − ∇h(x),   c = (T u_T + v₀ + g T, u_T + g),
/// ```
///
/// from `∂_T ∇h = (T u_T, u_T)` (`u_T` the thrust at the start) and `Δ' = −(v₀ + g T, g)`.
/// With `dT = next − t` fixed, `∇²h` is block diagonal in the plane `(e1, e2)` of `Δ(t)`
/// and across it (`e3`): in the plane it is singular along `x` (`∇²h x = 0`, `h` being
/// 1-homogeneous), a direction that only rescales λ, so that part of the right-hand side
/// is dropped and `∇²h + α x xᵀ` solved instead; across it is
/// `[[tr Q₂, tr Q₁], [tr Q₁, tr Q₀]]`, which tilts λ to follow the plane of `Δ(T)`. This
/// is the costate part of a joint Newton step on `(λ, T)`; approximately so when the model
/// is one gauge step behind the normal whose φ gave `next` (the gauge stopped at its step
/// limit), which only costs accuracy of the prediction. The caller only uses it as a
/// normal to certify with.
pub(super) fn predict_costate(
    s: &Scaled,
    plane: &Plane,
    (x, sup): &(Vector4<f64>, Support),
    t: f64,
    next: f64,
) -> Option<(Vec3, Vec3)> {
    let hm = &sup.hess;
    let (e1, e2) = (plane.e1, plane.e2);
    let (a, b) = plane.embed(x);
    let w_t = b + a * t;
    let u_t = w_t / w_t.norm();
    let c_r = u_t * t + s.v0 + s.g * t;
    let c_v = u_t + s.g;
    let dt = next - t;
    let xx = x.norm_squared();
    let alpha = hm.trace() / xx;
    let c_in = plane.coordinates(&c_r, &c_v);
    let rhs = plane.delta - sup.grad - c_in * dt;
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

/// The certificate continued from `next` with the normal extrapolated to the limit of the
/// drift of the unit gauge normals, `unit` at `t` and `previous` at the time before.
///
/// While the iteration converges linearly the normals drift along a line, with ratio
/// `ρ = (next − t)/(t − t_prev)` of successive time steps; the limit lies `ρ/(1 − ρ)` steps
/// further on (clamped to one). Returns the first root of that normal's φ after `next`, and
/// the normal, if it lies beyond `next` (within [`T_HORIZON`]); if its φ is not positive at
/// `next` this costs one evaluation and changes nothing.
pub(super) fn extrapolate_drift(
    s: &Scaled,
    (ua, ub): (Vec3, Vec3),
    (pa, pb, pt): (Vec3, Vec3, f64),
    t: f64,
    next: f64,
) -> Option<(f64, Vec3, Vec3)> {
    let rho = (next - t) / (t - pt);
    let beta = (rho / (1.0 - rho)).clamp(0.0, 1.0);
    let (xa, xb) = (ua + (ua - pa) * beta, ub + (ub - pb) * beta);
    match s.first_root(&xa, &xb, next, None) {
        Ok(n2) if n2 > next && n2 <= T_HORIZON => Some((n2, xa, xb)),
        _ => None,
    }
}
