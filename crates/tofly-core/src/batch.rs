//! Many independent two-point solves, in parallel with rayon.

use crate::{steer, Error, Problem, Segment};
use rayon::prelude::*;

/// Outcome of one problem in a batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum BatchStatus {
    /// Solved and verified.
    Solved = 0,
    /// Valid input, but no trajectory exists.
    Infeasible = 1,
    /// NaN, inf or a non-positive `accel_max`.
    InvalidInput = 2,
    /// The solver failed (never expected; reported rather than hidden).
    SolverFailure = 3,
}

impl BatchStatus {
    /// The status of one solve's result.
    pub fn of(result: &Result<Segment, Error>) -> Self {
        match result {
            Ok(_) => BatchStatus::Solved,
            Err(Error::Infeasible(_)) => BatchStatus::Infeasible,
            Err(Error::InvalidInput(_)) => BatchStatus::InvalidInput,
            Err(Error::Solver(_) | Error::Precision(_)) => BatchStatus::SolverFailure,
        }
    }
}

/// Problems per rayon task: small batches (a plan's segments) stay on one thread,
/// where waking the pool would cost more than the solves.
pub(crate) const MIN_PER_TASK: usize = 128;

/// Solves every problem; one bad problem never spoils the others.
pub fn steer_many(problems: &[Problem]) -> Vec<Result<Segment, Error>> {
    problems
        .par_iter()
        .with_min_len(MIN_PER_TASK)
        .map(steer)
        .collect()
}
