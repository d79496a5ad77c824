//! The problem in normalised units: `accel_max = 1` and time divided by a scale `ts` that
//! makes `T*` of order one, so that every tolerance of the solve is relative.
//!
//! In these units the goal's offset from the drift is `Δ(T) = (Δr(T), Δv(T))` with
//! `Δr(T) = r_f − r_0 − v_0 T − ½ g T²` and `Δv(T) = v_f − v_0 − g T` (math.md, "A
//! certificate of minimality"): what the thrust alone must contribute over `[0, T]`.

use crate::{Error, Problem, Vec3};

/// A first lower bound on the normalised `T*` above this means the data's time scale
/// underestimates `T*` (a fast drone whose goal is a hair behind it, a climb with little
/// thrust to spare): the problem is scaled again by that bound. A bound far below one is
/// left alone: there the drone nearly coasts to the goal, and scaling by the short time
/// would make the scaled speeds huge.
pub(super) const RESCALE_ABOVE: f64 = 1e2;
/// Smallest and largest time, length and speed scales solved: the closed forms square
/// and multiply them, which must stay far from overflow and from subnormal numbers.
const SCALE_RANGE: (f64, f64) = (1e-152, 1e152);

/// The problem in units where `accel_max = 1` and time is divided by `ts`.
pub(super) struct Scaled {
    pub(super) r0: Vec3,
    pub(super) v0: Vec3,
    pub(super) rf: Vec3,
    pub(super) vf: Vec3,
    pub(super) g: Vec3,
    /// The time unit (s).
    pub(super) ts: f64,
}

impl Scaled {
    /// `p` in units where `accel_max = 1` and time is divided by `ts`.
    pub(super) fn new(p: &Problem, ts: f64) -> Self {
        let am = p.accel_max;
        let (ls, vs) = (am * ts * ts, am * ts);
        Scaled {
            r0: p.start_position / ls,
            v0: p.start_velocity / vs,
            rf: p.end_position / ls,
            vf: p.end_velocity / vs,
            g: p.gravity / am,
            ts,
        }
    }

    /// `Δ(T) = (Δr(T), Δv(T))`: the goal less the drift, what the thrust must contribute.
    pub(super) fn delta(&self, t: f64) -> (Vec3, Vec3) {
        (
            self.rf - self.r0 - self.v0 * t - self.g * (0.5 * t * t),
            self.vf - self.v0 - self.g * t,
        )
    }

    /// Whether the thrust cannot beat gravity (`accel_max ≤ ‖g‖`): the only case in which a
    /// goal can be unreachable.
    pub(super) fn thrust_below_gravity(&self) -> bool {
        self.g.norm() >= 1.0
    }
}

/// The data's own time scale, a first guess at the order of `T*`:
/// `√(‖Δr₀‖/accel_max) + ‖Δv₀‖/accel_max`.
pub(super) fn time_scale(p: &Problem, dr0: &Vec3, dv0: &Vec3) -> f64 {
    let am = p.accel_max;
    (safe_norm(dr0) / am).sqrt() + safe_norm(dv0) / am
}

/// The speeds' time scale `(‖v₀‖ + ‖v_f‖)/accel_max` when it is much longer than `ts`
/// (see [`RESCALE_ABOVE`]): a fast drone whose goal is a hair away either coasts there, on
/// the first scale, or must turn around, on this one.
pub(super) fn speed_scale(p: &Problem, ts: f64) -> Option<f64> {
    let speeds = (p.start_velocity.norm() + p.end_velocity.norm()) / p.accel_max;
    (speeds > RESCALE_ABOVE * ts).then_some(speeds)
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
pub(super) fn check_scale(p: &Problem, ts: f64) -> Result<(), Error> {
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
