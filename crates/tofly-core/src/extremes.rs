//! The largest speed, climb and descent rate, tilt and thrust rate along a solved segment: what a
//! check of `tofly.Limits` needs (math.md, "Limits beyond the ball"), in one pass over samples.

use crate::{Segment, Vec3};

/// Extremes of one segment over `samples` equally spaced instants, both ends included.
///
/// The velocity's are sampled maxima and, with `margin`, upper bounds: between two samples `Δt` apart
/// the velocity moves by at most `‖u + g‖ Δt/2 ≤ (accel_max + ‖g‖) Δt/2` from the nearer one. The tilt
/// is exact from the samples: the thrust points along `d(t) = b + a (T − t)`, a line, and the segment
/// between two points of the convex tilt cone stays in it. The thrust rate is exact in closed form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremes {
    /// Largest sampled speed `‖v‖` (m/s).
    pub speed: f64,
    /// Largest sampled climb rate `v·e` (m/s).
    pub climb: f64,
    /// Largest sampled descent rate `−v·e` (m/s).
    pub descent: f64,
    /// The velocity's largest change between a sample and the instants nearest it (m/s).
    pub margin: f64,
    /// Smallest cosine of the angle between the thrust and `e` over the segment.
    pub min_cos_tilt: f64,
    /// Largest thrust rate `‖u̇‖ = accel_max ‖b × a‖ / ‖d(t)‖²` (m/s³); infinite where `d` passes
    /// through zero (the thrust flips at once).
    pub thrust_rate: f64,
}

impl Segment {
    /// [`Extremes`] over `samples ≥ 2` instants, "up" being `e = −g/‖g‖` (zero without gravity).
    pub fn extremes(&self, samples: usize) -> Extremes {
        let n = samples.max(2);
        let t_end = self.duration;
        let p = &self.problem;
        let gn = p.gravity.norm();
        let up = if gn > 0.0 {
            -p.gravity / gn
        } else {
            Vec3::zeros()
        };
        let (mut speed, mut climb, mut descent) =
            (f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut min_cos = f64::INFINITY;
        for i in 0..n {
            let t = t_end * (i as f64) / ((n - 1) as f64);
            let s = self.sample(t);
            let vz = s.velocity.dot(&up);
            speed = speed.max(s.velocity.norm());
            climb = climb.max(vz);
            descent = descent.max(-vz);
            let f = s.thrust.norm();
            if f > 0.0 {
                min_cos = min_cos.min(s.thrust.dot(&up) / f);
            }
        }
        let margin = (p.accel_max + p.gravity.norm()) * t_end / ((n - 1) as f64) / 2.0;
        Extremes {
            speed,
            climb,
            descent,
            margin,
            min_cos_tilt: if min_cos.is_finite() { min_cos } else { 1.0 },
            thrust_rate: self.max_thrust_rate(),
        }
    }

    fn max_thrust_rate(&self) -> f64 {
        if self.duration <= 0.0 {
            return 0.0;
        }
        // d(s) = b + a s for s = T − t in [0, T]: nearest the origin at s* = −a·b/‖a‖², clamped.
        let aa = self.a.norm_squared();
        let s = if aa > 0.0 {
            (-self.a.dot(&self.b) / aa).clamp(0.0, self.duration)
        } else {
            0.0
        };
        let dd = (self.b + self.a * s).norm_squared();
        let cross = self.b.cross(&self.a).norm();
        if dd > 0.0 {
            self.problem.accel_max * cross / dd
        } else {
            f64::INFINITY
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{steer, Problem};

    fn paper(end: Vec3, v0: Vec3) -> Segment {
        let p = Problem {
            start_position: Vec3::zeros(),
            start_velocity: v0,
            end_position: end,
            end_velocity: Vec3::zeros(),
            accel_max: 10.5,
            gravity: Vec3::new(0.0, 0.0, -9.8),
        };
        steer(&p).expect("a reachable goal")
    }

    #[test]
    fn velocity_bounds_cover_a_dense_sampling() {
        // The bound from 33 samples must cover the maximum over 100,001 (the margin is a proof; the
        // dense maximum is what it bounds, to within the dense grid's own ~1e-9 m/s).
        for end in [
            Vec3::new(30.0, 20.0, 5.0),
            Vec3::new(-5.0, 8.0, -12.0),
            Vec3::new(0.0, 0.0, 20.0),
        ] {
            let seg = paper(end, Vec3::new(2.0, -1.0, 0.5));
            let coarse = seg.extremes(33);
            let fine = seg.extremes(100_001);
            assert!(fine.speed <= coarse.speed + coarse.margin);
            assert!(fine.climb <= coarse.climb + coarse.margin);
            assert!(fine.descent <= coarse.descent + coarse.margin);
            assert!(fine.speed >= coarse.speed && fine.margin < 1e-3 * coarse.margin);
        }
    }

    #[test]
    fn tilt_and_thrust_rate_match_dense_differences() {
        let seg = paper(Vec3::new(30.0, 20.0, 5.0), Vec3::zeros());
        let e = seg.extremes(9);
        // The tilt from 9 samples is exact (convexity): 100,001 samples find no smaller cosine.
        let dense = seg.extremes(100_001);
        assert!((dense.min_cos_tilt - e.min_cos_tilt).abs() <= 1e-12);
        // The rate against central differences of the sampled thrust (step 1e-6 T: truncation
        // ~1e-12 relative, rounding 1e-16 A / 1e-6 T): the largest difference quotient over a fine
        // grid sits at most a grid step's worth below the closed form.
        let t = seg.duration();
        let h = 1e-6 * t;
        let mut best: f64 = 0.0;
        for i in 1..20_000 {
            let ti = t * (i as f64) / 20_000.0;
            let du = (seg.sample(ti + h).thrust - seg.sample(ti - h).thrust) / (2.0 * h);
            best = best.max(du.norm());
        }
        assert!(
            best <= e.thrust_rate * (1.0 + 1e-6),
            "{best} > {}",
            e.thrust_rate
        );
        assert!(best >= e.thrust_rate * 0.99, "{best} < {}", e.thrust_rate);
    }
}
