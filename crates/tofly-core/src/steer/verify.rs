//! Verification of the end state against the goal, before any segment is returned.
//!
//! The closed-form state at `T` ([`crate::Segment::sample`]) must reach the goal to a
//! tolerance relative to the problem's own scales; a miss that only float64 rounding of the
//! problem itself can explain is [`Error::Precision`], any other one [`Error::Solver`].

use super::PRECISION_MARGIN;
use crate::{Error, Segment};

/// Relative tolerance of the end state on the problem's own scales, where float64 resolves
/// the problem well (see [`verify`]).
const END_STATE_TOL: f64 = 1e-9;
/// The loosest relative tolerance ever accepted (see [`verify`]).
const END_STATE_TOL_MAX: f64 = 1e-7;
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
pub(crate) fn verify(seg: &Segment) -> Result<(), Error> {
    let Some(m) = miss(seg) else {
        return Ok(());
    };
    let (tol_r, tol_v, t, terms_r, length) = (m.tol_r, m.tol_v, seg.duration, m.terms_r, m.length);
    let miss = format!(
        "the end position misses by {:.3e} m (tolerance {tol_r:.3e} m), the end velocity by \
         {:.3e} m/s (tolerance {tol_v:.3e} m/s), T = {t:.6e} s",
        m.er * tol_r,
        m.ev * tol_v
    );
    if !(m.er.is_finite() && m.ev.is_finite() && m.capped) {
        return Err(Error::Solver(format!("verification failed: {miss}")));
    }
    let p = &seg.problem;
    let margin = p.accel_max / p.gravity.norm() - 1.0;
    Err(Error::Precision(format!(
        "the answer cannot be resolved in float64: {miss}. The end state is a difference of \
         terms up to {terms_r:.3e} m for a move of scale {length:.3e} m, because the thrust \
         margin over gravity, accel_max/|g| − 1 = {margin:.3e}, is so small (every problem \
         is solved above a margin of {PRECISION_MARGIN:.0e}; below it, some are refused)"
    )))
}

/// Whether `seg` reaches its goal within [`verify`]'s tolerance: its test without the message,
/// for the callers that only try a candidate (formatting it was a tenth of the racing line's
/// time on the pmm slalom, where line searches try segments that miss).
pub(crate) fn reaches_goal(seg: &Segment) -> bool {
    miss(seg).is_none()
}

/// A miss of the goal beyond [`verify`]'s tolerance: the misses in units of their tolerances.
struct Miss {
    er: f64,
    ev: f64,
    tol_r: f64,
    tol_v: f64,
    /// Whether the tolerance is the loosest ever accepted.
    capped: bool,
    terms_r: f64,
    length: f64,
}

/// [`verify`]'s test: `None` if `seg` reaches its goal.
fn miss(seg: &Segment) -> Option<Miss> {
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
        return None;
    }
    Some(Miss {
        er: er2.sqrt(),
        ev: ev2.sqrt(),
        tol_r,
        tol_v,
        capped: rel_r.max(rel_v) >= END_STATE_TOL_MAX,
        terms_r,
        length,
    })
}
