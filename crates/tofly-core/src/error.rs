//! Errors of the core. Bad input and infeasibility are errors; every returned
//! trajectory has been verified.

use std::fmt;

/// Why a solve returned no trajectory.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// An argument is NaN, infinite, or out of its domain. The message names it.
    InvalidInput(String),
    /// The inputs are valid but no trajectory reaches the goal.
    Infeasible(String),
    /// The numerical method failed, or its result failed verification.
    Solver(String),
    /// The result failed verification by a margin that float64 rounding of the problem
    /// itself can cause: the problem is too ill-conditioned to solve in double precision
    /// (near hover, `accel_max → ‖g‖`). The message says why and where the threshold lies.
    Precision(String),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidInput(m) => write!(f, "invalid input: {m}"),
            Error::Infeasible(m) => write!(f, "infeasible: {m}"),
            Error::Solver(m) => write!(f, "solver failure: {m}"),
            Error::Precision(m) => write!(f, "precision: {m}"),
        }
    }
}

impl std::error::Error for Error {}
