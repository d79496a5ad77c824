//! A trajectory through many solved segments, flown one after the other.
//!
//! Each segment keeps its own clock (`0 ≤ t ≤ duration`), so a sample names the segment and
//! the time within it; mapping a global time onto that pair is the caller's (the Python
//! package's `ExactTrajectory.sample`).

use crate::{Error, Sample, Segment};
use std::fmt::Display;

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
