"""Type stub of the native module ``tofly._core`` (Rust, PyO3)."""

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

Vec3Like = Any  # a sequence of three numbers
F64 = npt.NDArray[np.float64]

class Sample:
    """State and thrust at an array of times; every array has time on its first axis."""

    time: F64  # (N,) s
    position: F64  # (N, 3) m
    velocity: F64  # (N, 3) m/s
    acceleration: F64  # (N, 3) m/s², thrust + gravity
    thrust: F64  # (N, 3) m/s², specific thrust u, ‖u‖ = accel_max
    def __init__(self, time: F64, position: F64, velocity: F64, acceleration: F64, thrust: F64) -> None: ...

class Sensitivities:
    """Exact gradients of the minimum time (envelope theorem); NaN for a zero-duration segment."""

    start_position: F64  # ∂T/∂r0 = p, s/m
    start_velocity: F64  # ∂T/∂v0 = q(0), s²/m
    end_position: F64  # ∂T/∂rf = -p, s/m
    end_velocity: F64  # ∂T/∂vf = -q(T), s²/m
    gravity: F64  # ∂T/∂g, s³/m
    accel_max: float  # ∂T/∂accel_max, s³/m

class Segment:
    """A minimum-time two-point trajectory, sampled in closed form; read-only (each array getter
    returns a new array)."""

    @property
    def duration(self) -> float:
        """Minimum time (s); every shorter time was proven unreachable."""
    @property
    def iterations(self) -> int:
        """Outer iterations of the certified solve (a diagnostic; 0 for a zero-length move)."""
    @property
    def start_position(self) -> F64:
        """(3,) start position (m)."""
    @property
    def start_velocity(self) -> F64:
        """(3,) start velocity (m/s)."""
    @property
    def end_position(self) -> F64:
        """(3,) end position (m), reached at ``duration``."""
    @property
    def end_velocity(self) -> F64:
        """(3,) end velocity (m/s), reached at ``duration``."""
    @property
    def accel_max(self) -> float:
        """Bound on the norm of the specific thrust (m/s²)."""
    @property
    def gravity(self) -> F64:
        """(3,) gravity (m/s²)."""
    @property
    def navigation_vectors(self) -> tuple[F64, F64] | None:
        """The paper's (η, ξ) with ‖η‖ = 1: thrust ∝ η − ξ t; None for a zero-duration segment."""
    @property
    def sensitivities(self) -> Sensitivities:
        """Exact gradients of the duration with respect to the problem data."""
    def sample(self, times: float | npt.ArrayLike) -> Sample:
        """State and thrust at times in [0, duration]."""
    def extremes(self, samples: int) -> tuple[float, float, float, float, float, float]:
        """Over ``samples`` (2 to 10^6) equally spaced instants: the largest sampled speed, climb and
        descent rate (m/s), the velocity's largest change between samples (add it for a bound), the
        smallest cosine of the tilt from up (exact) and the largest thrust rate (m/s³, exact)."""
    def costates(self, times: float | npt.ArrayLike) -> tuple[F64, F64]:
        """(p, q): position costate (3,) and velocity costate (N, 3), scaled so that H = 0."""
    def hamiltonian(self, times: float | npt.ArrayLike) -> F64:
        """H = 1 + p·v + q·(u + g) at the times; zero along the optimal arc."""

class BatchResult:
    """The results of ``steer_many``, one per problem in the order of the inputs; ``len()`` is the
    number of problems B."""

    duration: F64  # (B,) s, NaN where unsolved; read-only
    status: npt.NDArray[np.uint8]  # (B,) codes of BATCH_STATUS (tofly.BatchStatus); read-only
    def __len__(self) -> int: ...
    def segment(self, i: int) -> Segment | None:
        """The segment of problem ``i``, or None if it was not solved. InvalidInputError unless
        ``i`` is an integer in 0..B-1."""
    def message(self, i: int) -> str | None:
        """Why problem ``i`` was not solved, or None if it was. InvalidInputError unless ``i`` is
        an integer in 0..B-1."""

class OptimizedPlan:
    """The result of ``optimize_velocities`` (Rust ``tofly_core::OptimizedPlan``); read-only."""

    @property
    def velocities(self) -> F64:
        """(N, 3) velocity at every waypoint (m/s); a new array at each access."""
    @property
    def segments(self) -> list[Segment]:
        """The N - 1 exact segments between consecutive waypoints."""
    @property
    def durations(self) -> F64:
        """(N - 1,) segment durations (s)."""
    def check(
        self, waypoints: npt.ArrayLike, *, accel_max: float, tolerances: CheckTolerances
    ) -> tuple[str, Any]:
        """``check_segments`` on the plan's own segments and velocities against ``waypoints``
        (the plan's, (N, 3)): the same check and result."""
    @property
    def checked(self) -> tuple[str, Any] | None:
        """What the check made with the plan found (``optimize_velocities(..., check=)``), as ``check``
        returns it; None without one."""
    @property
    def iterations(self) -> int:
        """Newton iterations."""
    @property
    def evaluations(self) -> int:
        """Evaluations of the total time (each solves every segment)."""
    @property
    def projected_gradient(self) -> float:
        """accel_max times the largest costate jump net of active caps; zero at a stationary
        point where the total is differentiable."""
    @property
    def stationarity(self) -> float:
        """The measure that decides "converged": projected_gradient, or where a segment flies at
        full thrust (a kink of the total), accel_max times the largest residual of the generalised
        gradient plus the caps' normal cones."""
    @property
    def stop(self) -> str:
        """Why the optimiser stopped: one of STOP_REASONS."""

#: Rust ``tofly_core::BatchStatus`` as (name, code) pairs in declaration order: the codes of
#: ``BatchResult.status`` (("SOLVED", 0), ("INFEASIBLE", 1), ("INVALID_INPUT", 2), ("SOLVER_FAILURE", 3)).
BATCH_STATUS: tuple[tuple[str, int], ...]
#: Rust ``tofly_core::StopReason`` codes in declaration order ("converged", "no_descent",
#: "max_iterations"): the values of ``OptimizedPlan.stop``.
STOP_REASONS: tuple[str, ...]
#: Gravity when a caller gives none (m/s²), [0, 0, -9.81].
DEFAULT_GRAVITY: list[float]
OPTIMIZER_MAX_ITERATIONS: int
OPTIMIZER_TOLERANCE: float
MAX_WAYPOINTS: int
MAX_ITERATIONS: int
MIN_SEPARATION: float
MAX_MAGNITUDE: float
PRECISION_MARGIN: float
#: A plan's velocity tolerance at its waypoints, relative to ``‖v‖ + accel_max T``, and its floor (m/s).
PLAN_VELOCITY_RTOL: float
PLAN_VELOCITY_FLOOR: float
MAX_ROWS: int

def steer(
    start_position: Vec3Like,
    start_velocity: Vec3Like,
    end_position: Vec3Like,
    end_velocity: Vec3Like,
    *,
    accel_max: float,
    gravity: Vec3Like | None = ...,
    hint: Segment | None = ...,
) -> Segment: ...
def steer_many(
    start_positions: npt.ArrayLike,
    start_velocities: npt.ArrayLike,
    end_positions: npt.ArrayLike,
    end_velocities: npt.ArrayLike,
    *,
    accel_max: float | npt.ArrayLike,
    gravity: Vec3Like | None = ...,
    progress: Callable[[int, int], None] | None = ...,
) -> BatchResult:
    """At most 10^7 rows (InvalidInputError beyond); Ctrl-C raises KeyboardInterrupt between chunks
    of 16,384 solves. Used by ``tofly.steer_many``."""
def sample_segments(segments: list[Segment], index: npt.NDArray[np.int64], local: F64) -> Sample:
    """Segment ``index[j]`` sampled at its own time ``local[j]`` (clipped to the segment); ``time``
    of the result is ``local``. Used by ``Trajectory.sample``."""
class CheckTolerances:
    """The tolerances of ``check_segments`` and ``OptimizedPlan.check`` (Rust ``tofly_core::Tolerances``):
    ``samples`` of each segment's thrust (ends included, at least 2), its norm at most
    ``accel_max (1 + thrust_tol)``; end positions within ``max(position_tol, position_rtol ‖leg‖)`` m,
    end velocities within ``max(velocity_rtol (‖v‖ + accel_max T), velocity_floor)`` m/s."""

    def __init__(
        self,
        *,
        samples: int,
        thrust_tol: float,
        position_tol: float,
        position_rtol: float,
        velocity_rtol: float,
        velocity_floor: float,
    ) -> None: ...

def check_segments(
    segments: list[Segment],
    waypoints: npt.ArrayLike,
    velocities: npt.ArrayLike,
    *,
    accel_max: float,
    tolerances: CheckTolerances,
) -> tuple[str, Any]:
    """Check exact segments as flown within ``tolerances``: the thrust norm at its ``samples`` instants of
    each, ends included, then both end states of each against its waypoints: ``("ok", speeds)`` with the
    (N,) waypoint speeds as flown, ``("thrust", excess)`` or ``("missed", (segment, waypoint,
    position_miss, velocity_miss))``, the first miss in flight order."""
def path_extent(waypoints: npt.ArrayLike) -> tuple[float, float, tuple[int, float] | None]:
    """``(largest, extent, close)`` of an (N, 3) array: the largest coordinate in absolute value (NaN if
    any is NaN), the largest coordinate difference from the first waypoint (m), and the first consecutive
    pair ``(i, i + 1)`` closer than ``MIN_SEPARATION`` of the extent (or coinciding, or any pair if the
    extent is zero) as ``(i, distance)``, else None. The core's own check refuses the same pairs."""
def optimize_velocities(
    waypoints: npt.ArrayLike,
    start_velocity: Vec3Like,
    end_velocity: Vec3Like,
    *,
    accel_max: float,
    gravity: Vec3Like,
    speed_caps: npt.ArrayLike,
    init: npt.ArrayLike | None = ...,
    max_iterations: int = ...,
    tolerance: float = ...,
    hint_segments: list[Segment] | None = ...,
    check: CheckTolerances | None = ...,
) -> OptimizedPlan:
    """Newton's method on the interior waypoint velocities, minimising the sum of exact two-point
    times (gradient = costate jumps, exact block-tridiagonal Hessian). `init=None` starts from the
    cheap Rust guesses. `hint_segments` (with `init`): a previous plan's segments, one per segment, for
    a warm replan; those whose problem is exactly this plan's are reused. `check`: the plan is checked
    as `OptimizedPlan.check` checks it, against its own waypoints and `accel_max`, before it is
    returned; the result is `OptimizedPlan.checked`. At most 10,000 waypoints and
    10,000 iterations (InvalidInputError beyond).
    Runs on a thread of its own while the caller checks for signals every 10 ms: Ctrl-C raises
    KeyboardInterrupt within milliseconds and returns nothing. Used by `tofly.plan`."""
