//! A trajectory through many solved segments, flown one after the other.
//!
//! Each segment keeps its own clock (`0 ≤ t ≤ duration`), so a sample names the segment and
//! the time within it; mapping a global time onto that pair is the caller's (the Python
//! package's `ExactTrajectory.sample`).

use crate::{Error, Sample, Segment, Vec3};
use std::fmt::Display;

/// The relative velocity tolerance of a plan's verification at its waypoints: this fraction of
/// the segment's speed scale `‖v_waypoint‖ + accel_max T`, the relative accuracy the two-point
/// solve guarantees (the Python package's `tofly.verify` passes it to
/// [`Trajectory::check_through`]).
pub const PLAN_VELOCITY_RTOL: f64 = 1e-9;
/// The absolute floor of that tolerance (m/s).
pub const PLAN_VELOCITY_FLOOR: f64 = 1e-12;

/// The largest miss of a velocity `v` at an end of `seg` that a plan's verification allows,
/// with [`Tolerances::velocity_relative`] `rtol` and floor `floor`.
pub(crate) fn velocity_allowance(seg: &Segment, v: &Vec3, rtol: f64, floor: f64) -> f64 {
    let accel_max = seg.problem().accel_max;
    (rtol * (v.norm() + accel_max * seg.duration())).max(floor)
}

/// The tolerances of [`Trajectory::check_through`], each as the Python package's verifier
/// (`tofly.verify`) sets it.
#[derive(Debug, Clone, PartialEq)]
pub struct Tolerances {
    /// Samples of each segment, its two ends included (at least two).
    pub samples: usize,
    /// Largest relative excess of a sampled thrust norm over `accel_max`.
    pub thrust: f64,
    /// Largest miss of a segment's end positions from its waypoints (m), ...
    pub position: f64,
    /// ... or this fraction of the segment's leg `‖w_{i+1} − w_i‖`, if larger (the end state
    /// of a long segment is a sum of terms of its length's size, each rounded).
    pub position_relative: f64,
    /// Largest miss of an end velocity, relative to the segment's speed scale
    /// `‖v_waypoint‖ + accel_max T`, ...
    pub velocity_relative: f64,
    /// ... or this (m/s), if larger.
    pub velocity_floor: f64,
}

/// What [`Trajectory::check_through`] found.
#[derive(Debug, Clone, PartialEq)]
pub enum Flown {
    /// Every check passed: the speed at each waypoint as flown, the larger of the two segment
    /// ends that meet there.
    Speeds(Vec<f64>),
    /// A sampled thrust exceeds `accel_max` by this fraction.
    ThrustAbove(f64),
    /// Segment `segment` misses waypoint `waypoint` by `position` (m) and its velocity by
    /// `velocity` (m/s): the first miss, in flight order.
    Missed {
        /// The segment.
        segment: usize,
        /// The waypoint (the segment's own index, or the next).
        waypoint: usize,
        /// The position miss (m).
        position: f64,
        /// The velocity miss (m/s).
        velocity: f64,
    },
}

/// Consecutive segments of one flight, the end state of each the start of the next.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The segments in flight order.
    pub segments: Vec<Segment>,
}

impl Trajectory {
    /// The trajectory through `segments`, in flight order.
    pub fn new(segments: Vec<Segment>) -> Self {
        Self { segments }
    }

    /// The total flight time (s).
    pub fn duration(&self) -> f64 {
        self.segments.iter().map(Segment::duration).sum()
    }

    /// Samples segment `index[j]` at its own time `local[j]`, clipped to
    /// `[0, duration]`, for every `j`.
    ///
    /// Errors ([`Error::InvalidInput`]): `index` and `local` of different lengths, an index
    /// that names no segment (a negative one included), a local time that is not finite.
    pub fn sample_segments<I>(&self, index: &[I], local: &[f64]) -> Result<Vec<Sample>, Error>
    where
        I: Copy + TryInto<usize> + Display,
    {
        if index.len() != local.len() {
            return Err(Error::InvalidInput(format!(
                "index and local must have the same length, got {} and {}",
                index.len(),
                local.len()
            )));
        }
        let n = self.segments.len();
        index
            .iter()
            .zip(local)
            .map(|(&i, &t)| {
                let seg = i
                    .try_into()
                    .ok()
                    .and_then(|k: usize| self.segments.get(k))
                    .ok_or_else(|| {
                        Error::InvalidInput(format!(
                            "segment index {i} out of range for {n} segments"
                        ))
                    })?;
                if !t.is_finite() {
                    return Err(Error::InvalidInput("local times must be finite".into()));
                }
                Ok(seg.sample(t.clamp(0.0, seg.duration())))
            })
            .collect()
    }

    /// Checks the flight against `waypoints` and `velocities` (one per segment end) as it is
    /// flown, each segment sampled from itself: the thrust norm at `tol.samples` equally spaced
    /// instants of every segment (ends included) against `accel_max`, then both end states of
    /// every segment against its two waypoints.
    ///
    /// Errors ([`Error::InvalidInput`]): fewer than two samples, or `waypoints` or
    /// `velocities` not of one more entry than there are segments.
    pub fn check_through(
        &self,
        waypoints: &[Vec3],
        velocities: &[Vec3],
        accel_max: f64,
        tol: &Tolerances,
    ) -> Result<Flown, Error> {
        let n = self.segments.len();
        if waypoints.len() != n + 1 || velocities.len() != n + 1 {
            return Err(Error::InvalidInput(format!(
                "{n} segments need {} waypoints and velocities, got {} and {}",
                n + 1,
                waypoints.len(),
                velocities.len(),
            )));
        }
        if tol.samples < 2 {
            return Err(Error::InvalidInput(format!(
                "at least 2 samples per segment, got {}",
                tol.samples
            )));
        }
        let mut worst = f64::NEG_INFINITY;
        for seg in &self.segments {
            for thrust in seg.thrust_samples(tol.samples) {
                let excess = thrust.norm() / accel_max - 1.0;
                // A NaN thrust is the worst of all (`f64::max` would drop it).
                worst = if excess.is_nan() {
                    excess
                } else {
                    worst.max(excess)
                };
                if worst.is_nan() {
                    return Ok(Flown::ThrustAbove(worst));
                }
            }
        }
        if worst > tol.thrust {
            return Ok(Flown::ThrustAbove(worst));
        }
        let mut speeds = vec![0.0f64; n + 1];
        for (i, seg) in self.segments.iter().enumerate() {
            let leg = (waypoints[i + 1] - waypoints[i]).norm();
            let allowed_position = tol.position.max(tol.position_relative * leg);
            for (side, t) in [(0, 0.0), (1, seg.duration())] {
                let k = i + side;
                let s = seg.sample(t);
                let position = (s.position - waypoints[k]).norm();
                let velocity = (s.velocity - velocities[k]).norm();
                let allowed = velocity_allowance(
                    seg,
                    &velocities[k],
                    tol.velocity_relative,
                    tol.velocity_floor,
                );
                // NaN fails both comparisons, so a non-finite state is a miss too.
                if !(position <= allowed_position && velocity <= allowed) {
                    return Ok(Flown::Missed {
                        segment: i,
                        waypoint: k,
                        position,
                        velocity,
                    });
                }
                speeds[k] = speeds[k].max(s.velocity.norm());
            }
        }
        Ok(Flown::Speeds(speeds))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{steer, Problem, Vec3};

    fn two_legs() -> Trajectory {
        let leg = |r0: Vec3, rf: Vec3| {
            steer(&Problem {
                start_position: r0,
                start_velocity: Vec3::zeros(),
                end_position: rf,
                end_velocity: Vec3::zeros(),
                accel_max: 10.5,
                gravity: Vec3::new(0.0, 0.0, -9.8),
            })
            .unwrap()
        };
        let (a, b, c) = (
            Vec3::zeros(),
            Vec3::new(10.0, 0.0, 2.0),
            Vec3::new(10.0, 8.0, 2.0),
        );
        Trajectory::new(vec![leg(a, b), leg(b, c)])
    }

    #[test]
    fn samples_are_those_of_each_segment_clipped_to_it() {
        let traj = two_legs();
        let [first, second] = [traj.segments[0], traj.segments[1]];
        let t1 = first.duration();
        let out = traj
            .sample_segments(&[0i64, 1, 1, 0], &[0.5 * t1, 0.25, 1e9, -1.0])
            .unwrap();
        assert_eq!(out[0], first.sample(0.5 * t1));
        assert_eq!(out[1], second.sample(0.25));
        // Clipped to the segment: its end state, and its start.
        assert_eq!(out[2], second.sample(second.duration()));
        assert_eq!(out[3], first.sample(0.0));
        let total = traj.duration();
        assert!((total - (t1 + second.duration())).abs() <= 1e-15 * total);
    }

    fn tolerances() -> Tolerances {
        Tolerances {
            samples: 21,
            thrust: 1e-9,
            position: 1e-9,
            position_relative: 1e-12,
            velocity_relative: 1e-9,
            velocity_floor: 1e-12,
        }
    }

    #[test]
    fn the_check_passes_a_flight_through_its_own_ends_and_names_a_miss() {
        let traj = two_legs();
        let ends = |f: fn(&Sample) -> Vec3| {
            let s = &traj.segments;
            vec![
                f(&s[0].sample(0.0)),
                f(&s[1].sample(0.0)),
                f(&s[1].sample(s[1].duration())),
            ]
        };
        let (wp, wv) = (ends(|s| s.position), ends(|s| s.velocity));
        let tol = tolerances();
        let Ok(Flown::Speeds(speeds)) = traj.check_through(&wp, &wv, 10.5, &tol) else {
            panic!("a flight through its own ends must pass");
        };
        // Rest to rest through a stop: every waypoint speed as flown is zero to rounding.
        assert!(speeds.iter().all(|&v| v <= 1e-9), "{speeds:?}");
        let mut moved = wp.clone();
        moved[1].x += 1e-6;
        assert!(matches!(
            traj.check_through(&moved, &wv, 10.5, &tol),
            Ok(Flown::Missed {
                segment: 0,
                waypoint: 1,
                ..
            })
        ));
        // The relative tolerance: 1e-6 of the first leg (~10.2 m) allows that miss of 1e-6 m.
        let loose = Tolerances {
            position_relative: 1e-6,
            ..tolerances()
        };
        assert!(matches!(
            traj.check_through(&moved, &wv, 10.5, &loose),
            Ok(Flown::Speeds(_))
        ));
        // A bound below the thrust flown: its excess is reported.
        let Ok(Flown::ThrustAbove(excess)) = traj.check_through(&wp, &wv, 10.0, &tol) else {
            panic!("the thrust is 10.5 against a bound of 10");
        };
        assert!((excess - 0.05).abs() <= 1e-12, "{excess}");
        assert!(matches!(
            traj.check_through(&wp[..2], &wv, 10.5, &tol),
            Err(Error::InvalidInput(_))
        ));
    }

    #[test]
    fn thrust_samples_are_the_thrust_at_evenly_spaced_instants() {
        let traj = two_legs();
        for seg in &traj.segments {
            let t = seg.duration();
            for k in [2usize, 5, 21] {
                let got: Vec<Vec3> = seg.thrust_samples(k).collect();
                let want: Vec<Vec3> = (0..k)
                    .map(|j| seg.thrust(t * (j as f64 / (k - 1) as f64)))
                    .collect();
                assert_eq!(got, want, "k = {k}");
            }
            assert_eq!(seg.thrust_samples(1).collect::<Vec<_>>(), [seg.thrust(0.0)]);
        }
    }

    #[test]
    fn bad_indices_and_times_are_invalid_input() {
        let traj = two_legs();
        let invalid = |r: Result<Vec<Sample>, Error>, text: &str| {
            assert!(
                matches!(&r, Err(Error::InvalidInput(m)) if m.contains(text)),
                "{r:?}"
            );
        };
        invalid(traj.sample_segments(&[0i64], &[0.0, 1.0]), "same length");
        invalid(
            traj.sample_segments(&[2i64], &[0.0]),
            "segment index 2 out of range",
        );
        invalid(
            traj.sample_segments(&[-1i64], &[0.0]),
            "segment index -1 out of range",
        );
        invalid(
            traj.sample_segments(&[0usize], &[f64::NAN]),
            "local times must be finite",
        );
    }
}
