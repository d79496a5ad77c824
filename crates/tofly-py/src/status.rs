//! The core's outcome enums, exported variant for variant so that Python mirrors them 1:1.
//!
//! `BATCH_STATUS` is a tuple of `(name, code)` pairs of `tofly_core::BatchStatus`, in
//! declaration order (`("SOLVED", 0), ("INFEASIBLE", 1), …`): the codes of
//! `BatchResult.status`. `STOP_REASONS` is the tuple of `tofly_core::StopReason` codes in
//! declaration order (`"converged", "no_descent", "max_iterations"`): the values of
//! `OptimizedPlan.stop`. Both are read from the enums' `ALL` lists, so a variant added in
//! Rust appears here; `tofly.BatchStatus` and `tofly.StopReason` are checked against them.

use pyo3::prelude::*;
use pyo3::types::PyTuple;
use tofly_core::{BatchStatus, StopReason};

/// Adds `BATCH_STATUS` and `STOP_REASONS` to the module.
pub fn add(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let statuses = BatchStatus::ALL.map(|s| (s.name(), s.code()));
    m.add("BATCH_STATUS", PyTuple::new(py, statuses)?)?;
    let reasons = StopReason::ALL.map(StopReason::code);
    m.add("STOP_REASONS", PyTuple::new(py, reasons)?)?;
    Ok(())
}
