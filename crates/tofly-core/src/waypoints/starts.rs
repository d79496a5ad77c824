//! The cheap starts of the optimiser and the multistart that runs from both at once.
//!
//! Neither guess needs a solve: a cautious one (rest-to-rest speeds, shrunk by the turn)
//! that suits weak drones and dense surveys, and a racing line (turn-radius speeds with
//! forward and backward passes, as in lap-time planners) that suits agile drones on open
//! tracks. [`from_cheap_starts`] advances a Newton run from each in lockstep.

use super::newton::Newton;
use super::{cancelled, OptimizedPlan, OptimizerSettings, StopReason, WaypointProblem};
use crate::{Error, Vec3};
use std::sync::atomic::AtomicBool;

/// A turn within this of a reversal (in `1 + cos θ`, or in the length of the bisector of
/// the unit legs, which is at most two) is a reversal: the drone stops there.
const REVERSAL: f64 = 1e-12;
/// The racing line's thrust left over from gravity is at least this fraction of
/// `accel_max²` under the square root (a tenth of `accel_max`), so that a drone which can
/// barely hover still gets a moving guess.
const MIN_SPARE_THRUST: f64 = 0.01;
/// Waypoints from which the two Newton runs of [`from_cheap_starts`] advance on two
/// threads: waking a second thread costs more than a round of a small plan.
const PARALLEL_ROUNDS_FROM: usize = 48;

/// A cautious start: each interior velocity along the bisector of the neighbouring legs,
/// with the speed of a rest-to-rest move over the shorter leg, shrunk by the turn (zero for
/// a reversal), and clipped to the cap.
pub(super) fn cautious_start(p: &WaypointProblem) -> Vec<Vec3> {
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
        *vi = if d > REVERSAL {
            dir * (speed.min(p.speed_caps[i]) / d)
        } else {
            Vec3::zeros()
        };
    }
    v
}

/// A racing-line guess: each interior velocity along the bisector of the legs, with the
/// speed at which the thrust left over from gravity, `a_e = √(accel_max² − ‖g‖²)`, holds a
/// circle that turns by the waypoint's angle within its shorter leg, limited by what `a_e`
/// can gain or lose over the legs from the neighbouring speeds (a forward and a backward
/// pass, as in lap-time planners), and by the caps.
pub(super) fn racing_line_start(p: &WaypointProblem) -> Vec<Vec3> {
    let n = p.waypoints.len();
    let mut v = vec![Vec3::zeros(); n];
    v[0] = p.start_velocity;
    v[n - 1] = p.end_velocity;
    if n <= 2 {
        return v;
    }
    let am = p.accel_max;
    let a_e = (am * am - p.gravity.norm_squared())
        .max(MIN_SPARE_THRUST * am * am)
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
        let radius = if cos_turn <= -1.0 + REVERSAL {
            0.0 // a reversal: stop there
        } else if sin_half > 0.0 {
            la.min(lb) / (2.0 * sin_half)
        } else {
            f64::INFINITY
        };
        speed[i] = (a_e * radius).sqrt().min(p.speed_caps[i]);
        dir[i] = if d.norm() > REVERSAL {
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

/// The lockstep runs of [`super::optimize_velocities_from_cheap_starts`] on a validated
/// problem; returns early, with a result to be discarded, once `cancel` is set.
pub(super) fn from_cheap_starts(
    p: &WaypointProblem,
    settings: &OptimizerSettings,
    cancel: &AtomicBool,
) -> Result<OptimizedPlan, Error> {
    let (a, b) = rayon::join(
        || Newton::start(p, &cautious_start(p), cancel),
        || Newton::start(p, &racing_line_start(p), cancel),
    );
    let parallel = p.waypoints.len() > PARALLEL_ROUNDS_FROM;
    let (mut a, mut b) = match (a, b) {
        (Ok(a), Ok(b)) => (a, b),
        (Ok(run), Err(_)) | (Err(_), Ok(run)) => return Ok(run.run(p, settings, cancel)),
        (Err(e), Err(_)) => return Err(e),
    };
    loop {
        match (a.stop, b.stop) {
            (Some(StopReason::Converged), _) => return Ok(a.finish()),
            (_, Some(StopReason::Converged)) => return Ok(b.finish()),
            (Some(_), Some(_)) => {
                return Ok(if b.total_time < a.total_time {
                    b.finish()
                } else {
                    a.finish()
                })
            }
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
