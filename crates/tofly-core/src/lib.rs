//! # tofly-core
//!
//! Exact minimum-time steering of a point mass whose specific thrust is bounded in
//! norm, `‖u‖ ≤ accel_max`, in a constant gravity field `g` (section II of
//! Tankasala et al., "Smooth Time-Optimal Trajectories for Steering Drones").
//!
//! The dynamics are `ṙ = v`, `v̇ = u + g`. By Pontryagin's principle the optimal
//! thrust points along a line in costate space, `u(t) = accel_max · d(t)/‖d(t)‖`
//! with `d(t) = η − ξ t` (the paper's navigation formula).
//!
//! The solver does not run Newton on the paper's three scalar equations. It uses
//! the support function of the reachable set (see [`reachable`]) and a monotone
//! certified iteration on the final time (see [`mod@steer`]): every iterate is a
//! proven lower bound on the minimum time, so the root it converges to is the
//! smallest one.
#![warn(missing_docs)]
#![deny(clippy::float_cmp)]

pub mod batch;
pub mod error;
pub mod line_integrals;
pub mod problem;
pub mod reachable;
pub mod segment;
pub mod steer;
pub mod waypoints;

pub use batch::{steer_many, BatchStatus};
pub use error::Error;
pub use problem::Problem;
pub use segment::{Sample, Segment, Sensitivities, VelocityHessian};
pub use steer::{steer, steer_with_hint, PRECISION_MARGIN};
pub use waypoints::{
    optimize_velocities, optimize_velocities_from_cheap_starts, OptimizedPlan, OptimizerSettings,
    StopReason, WaypointProblem,
};

/// Three-vectors of `f64`, as used throughout the crate.
pub type Vec3 = nalgebra::Vector3<f64>;
