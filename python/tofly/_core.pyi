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
    """A minimum-time two-point trajectory, sampled in closed form."""

    @property
    def duration(self) -> float:
        """Minimum time (s); every shorter time was proven unreachable."""
    @property
    def iterations(self) -> int: ...
    @property
    def start_position(self) -> F64: ...
    @property
    def start_velocity(self) -> F64: ...
    @property
    def end_position(self) -> F64: ...
    @property
    def end_velocity(self) -> F64: ...
    @property
    def accel_max(self) -> float: ...
    @property
    def gravity(self) -> F64: ...
    @property
    def navigation_vectors(self) -> tuple[F64, F64] | None:
        """The paper's (η, ξ) with ‖η‖ = 1: thrust ∝ η − ξ t."""
    @property
    def sensitivities(self) -> Sensitivities: ...
    def sample(self, times: float | npt.ArrayLike) -> Sample:
        """State and thrust at times in [0, duration]."""
    def costates(self, times: float | npt.ArrayLike) -> tuple[F64, F64]:
        """(p, q): position costate (3,) and velocity costate (N, 3), scaled so that H = 0."""
    def hamiltonian(self, times: float | npt.ArrayLike) -> F64:
        """H = 1 + p·v + q·(u + g) at the times; zero along the optimal arc."""

class BatchResult:
    duration: F64  # (B,), NaN where unsolved; read-only
    status: npt.NDArray[np.uint8]  # (B,), SteerStatus codes; read-only
    def __len__(self) -> int: ...
    def segment(self, i: int) -> Segment | None:
        """InvalidInputError unless ``i`` is an integer in 0..B-1."""
    def message(self, i: int) -> str | None:
        """InvalidInputError unless ``i`` is an integer in 0..B-1."""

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
) -> tuple[F64, list[Segment], int, int, float, str]:
    """Newton's method on the interior waypoint velocities, minimising the sum of exact two-point
    times (gradient = costate jumps, exact block-tridiagonal Hessian). `init=None` starts from the
    cheap Rust guess. Returns (velocities, segments, iterations, evaluations, projected_gradient,
    stop) with stop "converged", "no_descent" or "max_iterations". At most 10,000 waypoints and
    10,000 iterations (InvalidInputError beyond). Runs on a thread of its own while the caller
    checks for signals every 10 ms: Ctrl-C raises KeyboardInterrupt within milliseconds and returns
    nothing. Used by `tofly.plan`."""
