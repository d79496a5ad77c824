//! PyO3 bindings of `tofly-core`, built by maturin into `tofly._core`.
//!
//! A mirror of the core and nothing else: argument conversion (`convert`), numpy arrays,
//! errors mapped to the exceptions of `tofly.errors`, and the GIL released around core
//! calls. The Python package `python/tofly` re-exports some of these names as they are
//! (`tofly.steer` *is* `_core.steer`, and `Segment`, `Sample` and `Sensitivities` are these
//! classes), so their documentation is here, in the doc comments, which become the Python
//! docstrings; the rest of the API and its documentation live in `python/tofly`. The stub
//! is `python/tofly/_core.pyi`.
//!
//! | file | holds |
//! |---|---|
//! | `convert.rs` | argument conversion, the default gravity, error mapping |
//! | `segment.rs` | `steer`, `Segment`, `Sample`, `Sensitivities`, `sample_segments`, `check_segments`, `CheckTolerances` |
//! | `batch.rs` | `steer_many` and `BatchResult` |
//! | `waypoints.rs` | `optimize_velocities` and `OptimizedPlan`; the signal checks of a plan worked on the calling thread |
//! | `workers.rs` | the threads plans of more than 128 waypoints run on, kept between calls |
//! | `status.rs` | `BATCH_STATUS` and `STOP_REASONS`, the core's enums variant for variant |

mod batch;
mod convert;
mod segment;
mod status;
mod waypoints;
mod workers;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(segment::steer, m)?)?;
    m.add_function(wrap_pyfunction!(batch::steer_many, m)?)?;
    m.add_function(wrap_pyfunction!(waypoints::optimize_velocities, m)?)?;
    m.add_function(wrap_pyfunction!(waypoints::path_extent, m)?)?;
    m.add_function(wrap_pyfunction!(segment::sample_segments, m)?)?;
    m.add_function(wrap_pyfunction!(segment::check_segments, m)?)?;
    m.add_class::<segment::Segment>()?;
    m.add_class::<segment::Sample>()?;
    m.add_class::<segment::Sensitivities>()?;
    m.add_class::<segment::CheckTolerances>()?;
    m.add_class::<batch::BatchResult>()?;
    m.add_class::<waypoints::OptimizedPlan>()?;
    status::add(m)?;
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
    m.add("PLAN_VELOCITY_RTOL", tofly_core::PLAN_VELOCITY_RTOL)?;
    m.add("PLAN_VELOCITY_FLOOR", tofly_core::PLAN_VELOCITY_FLOOR)?;
    m.add("MAX_ROWS", batch::MAX_ROWS)?;
    Ok(())
}
