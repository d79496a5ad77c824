//! Many independent two-point solves, in parallel with rayon, and the outcome of each.

use crate::parallel::MIN_PER_TASK;
use crate::{steer, Error, Problem, Segment};
use rayon::prelude::*;

/// Outcome of one problem in a batch.
///
/// The bindings export [`BatchStatus::ALL`] with each variant's [`name`](BatchStatus::name)
/// and [`code`](BatchStatus::code), so that Python mirrors this enum member for member.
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
    /// Every variant, in declaration order (codes `0, 1, …`).
    pub const ALL: [BatchStatus; 4] = [
        BatchStatus::Solved,
        BatchStatus::Infeasible,
        BatchStatus::InvalidInput,
        BatchStatus::SolverFailure,
    ];

    /// The status of one solve's result.
    pub fn of(result: &Result<Segment, Error>) -> Self {
        match result {
            Ok(_) => BatchStatus::Solved,
            Err(Error::Infeasible(_)) => BatchStatus::Infeasible,
            Err(Error::InvalidInput(_)) => BatchStatus::InvalidInput,
            Err(Error::Solver(_) | Error::Precision(_)) => BatchStatus::SolverFailure,
        }
    }

    /// The status code of a batch's status array.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// The name in UPPER_SNAKE case, as Python's `tofly.BatchStatus` members are named.
    pub fn name(self) -> &'static str {
        match self {
            BatchStatus::Solved => "SOLVED",
            BatchStatus::Infeasible => "INFEASIBLE",
            BatchStatus::InvalidInput => "INVALID_INPUT",
            BatchStatus::SolverFailure => "SOLVER_FAILURE",
        }
    }
}

/// Solves every problem; one bad problem never spoils the others.
pub fn steer_many(problems: &[Problem]) -> Vec<Result<Segment, Error>> {
    problems
        .par_iter()
        .with_min_len(MIN_PER_TASK)
        .map(steer)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::BatchStatus;

    #[test]
    fn all_lists_every_status_once_in_code_order() {
        for (i, s) in BatchStatus::ALL.iter().enumerate() {
            assert_eq!(usize::from(s.code()), i, "{s:?}");
        }
        // `name` matches exhaustively, so a new variant cannot be forgotten there; the names
        // being distinct and as many as the codes shows that `ALL` has no duplicate.
        let mut names: Vec<_> = BatchStatus::ALL.iter().map(|s| s.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), BatchStatus::ALL.len());
    }
}
