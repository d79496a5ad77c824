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
//! the support function of the reachable set and a monotone certified iteration on the
//! final time (see [`fn@steer`]): every iterate is a proven lower bound on the minimum
//! time, so the root it converges to is the smallest one.
//!
//! ## The API
//!
//! A [`Problem`] goes to [`fn@steer`] (or [`steer_with_hint`], or many at once to
//! [`steer_many`], with a [`BatchStatus`] each) and comes back as a verified [`Segment`],
//! sampled as [`Sample`]s, with its [`Sensitivities`] and [`VelocityHessian`]; a
//! [`Trajectory`] samples many segments. Through waypoints, a [`WaypointProblem`] goes to
//! [`optimize_velocities`] or [`optimize_velocities_from_cheap_starts`] with
//! [`OptimizerSettings`] and comes back as an [`OptimizedPlan`] with its [`StopReason`]
//! (module [`waypoints`], which also holds the work bounds and the cancellable variants).
//! Bad input and infeasibility are an [`Error`].
//!
//! ## The modules, from the bottom up
//!
//! Each imports only from the ones above it.
//!
//! * `linalg`: the plane basis, the 4×4 `L D Lᵀ` solve, the block-tridiagonal Cholesky
//!   solve and the Levenberg–Marquardt shift schedule; `parallel`: how batches are split
//!   across threads.
//! * `problem`, `error`: the two-point problem, its validation, the errors.
//! * `line_integrals`: closed forms of the navigation formula's integrals (paper, eq.
//!   "optim integrals"; math.md, "Form of the optimal control").
//! * `reachable`: the reachable set's support function and gauge (math.md, "A certificate
//!   of minimality").
//! * `steer`: the certified solve, by step: `scaling`, `bounds` (the first lower bound
//!   `T₀`), `certificate` (φ and its first root), `continuation` (the next costate),
//!   `verify` (math.md, "A certificate of minimality").
//! * `segment`: a solved segment's state, costates, Hamiltonian, sensitivities and velocity
//!   Hessian (paper, eqs. "solution form" and "costate"; math.md, "Costate, Hamiltonian,
//!   sensitivities"); `trajectory`: consecutive segments sampled together; `batch`:
//!   parallel batch solves.
//! * `waypoints`: Newton on `Σ T_i` over the waypoint velocities, with `starts` and `newton`
//!   (math.md, "Through many waypoints").
#![warn(missing_docs)]
#![deny(clippy::float_cmp)]

mod batch;
mod error;
mod extremes;
mod linalg;
mod line_integrals;
mod parallel;
mod problem;
mod reachable;
mod segment;
mod steer;
mod trajectory;
pub mod waypoints;

pub use batch::{steer_many, BatchStatus};
pub use error::Error;
pub use extremes::Extremes;
pub use problem::{Problem, MAX_MAGNITUDE};
pub use segment::{Sample, Segment, Sensitivities, VelocityHessian};
pub use steer::{steer, steer_with_hint, PRECISION_MARGIN};
pub use trajectory::{Flown, Tolerances, Trajectory, PLAN_VELOCITY_FLOOR, PLAN_VELOCITY_RTOL};
pub use waypoints::{
    optimize_velocities, optimize_velocities_from_cheap_starts, OptimizedPlan, OptimizerSettings,
    PathExtent, StopReason, WaypointProblem,
};

/// Three-vectors of `f64`, as used throughout the crate.
pub type Vec3 = nalgebra::Vector3<f64>;
