//! PyO3 bindings of `tofly-core`, built by maturin into `tofly._core`.
//!
//! A mirror of the core and nothing else: argument conversion, numpy arrays,
//! errors mapped to the exceptions of `tofly.errors`, and the GIL released
//! around core calls. The Python API and its documentation live in
//! `python/tofly`; the stub is `python/tofly/_core.pyi`.

mod batch;
mod convert;
mod segment;
mod waypoints;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(segment::steer, m)?)?;
    m.add_function(wrap_pyfunction!(batch::steer_many, m)?)?;
    m.add_function(wrap_pyfunction!(waypoints::optimize_velocities, m)?)?;
    m.add_function(wrap_pyfunction!(segment::sample_segments, m)?)?;
    m.add_class::<segment::Segment>()?;
    m.add_class::<segment::Sample>()?;
    m.add_class::<segment::Sensitivities>()?;
    m.add_class::<batch::BatchResult>()?;
    // Defaults and bounds the core enforces, read by `tofly.defaults` (their one Python home).
    let optimizer = tofly_core::OptimizerSettings::default();
    m.add("DEFAULT_GRAVITY", convert::DEFAULT_GRAVITY)?;
    m.add("OPTIMIZER_MAX_ITERATIONS", optimizer.max_iterations)?;
    m.add("OPTIMIZER_TOLERANCE", optimizer.tolerance)?;
    m.add("MAX_WAYPOINTS", tofly_core::waypoints::MAX_WAYPOINTS)?;
    m.add("MAX_ITERATIONS", tofly_core::waypoints::MAX_ITERATIONS)?;
    m.add("MIN_SEPARATION", tofly_core::waypoints::MIN_SEPARATION)?;
    m.add("MAX_MAGNITUDE", tofly_core::MAX_MAGNITUDE)?;
    m.add("PRECISION_MARGIN", tofly_core::PRECISION_MARGIN)?;
    m.add("MAX_ROWS", batch::MAX_ROWS)?;
    Ok(())
}
