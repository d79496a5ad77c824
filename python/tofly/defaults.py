"""Every default, preset, tolerance and work bound of tofly, in one place.

The bottom layer: this module imports nothing of tofly's but the native core, and every other module
takes its defaults from here. A value that the Rust core enforces is read from ``tofly._core``, so
the two languages cannot disagree.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from . import _core

__all__ = [
    "GRAVITY",
    "MAX_ARC_DEG",
    "MAX_IPOPT_ITERATIONS",
    "MAX_MAGNITUDE",
    "MAX_NEWTON_ITERATIONS",
    "MAX_PIECES",
    "MAX_ROWS",
    "MAX_SAMPLES",
    "MAX_SWITCHING_POINTS",
    "MAX_WAYPOINTS",
    "MIN_SEPARATION",
    "NLP_MARGIN",
    "OPTIMIZER_MAX_ITERATIONS",
    "OPTIMIZER_TOLERANCE",
    "PAPER_DRONE",
    "PRECISION_MARGIN",
    "THRUST_TOL",
    "WAYPOINT_TOL",
    "Drone",
]

# --- The vehicle -------------------------------------------------------------------------------

#: Gravity when none is given, m/s²: standard gravity along −z (z up, the ENU convention of
#: :mod:`tofly.io.geodesy`). :func:`tofly.steer` uses the same vector (``tofly._core.DEFAULT_GRAVITY``).
GRAVITY: tuple[float, float, float] = tuple(_core.DEFAULT_GRAVITY)  # type: ignore[assignment]


@dataclass(frozen=True)
class Drone:
    """A named vehicle: the thrust bound and the gravity it flies in.

    Attributes
    ----------
    name : str
    accel_max : float
        Bound on the specific thrust ‖u‖, m/s² (thrust over mass).
    gravity : tuple of 3 floats
        m/s².
    """

    name: str
    accel_max: float
    gravity: tuple[float, float, float]

    @property
    def kwargs(self) -> dict[str, Any]:
        """``accel_max`` and ``gravity`` as keyword arguments: ``tofly.plan(wp, **drone.kwargs)``."""
        return {"accel_max": self.accel_max, "gravity": self.gravity}


#: The paper's drone (section IV): 1 kg, 10.5 N of thrust, g = 9.8 m/s². The command line flies it
#: unless told otherwise (``--accel-max``, ``--gravity``), so that ``tofly demo`` and ``tofly report``
#: reproduce the paper; the library has no default drone (``accel_max`` is always required).
PAPER_DRONE = Drone("the paper's drone (1 kg, 10.5 N, g = 9.8 m/s²)", 10.5, (0.0, 0.0, -9.8))

# --- The optimal waypoint method (Rust, ``crates/tofly-core/src/waypoints``) --------------------

#: Default stopping tolerance of ``plan(method="optimal")``: the largest normalised costate jump
#: ``accel_max ‖Δq‖`` at a waypoint whose cap is not active (dimensionless).
OPTIMIZER_TOLERANCE: float = _core.OPTIMIZER_TOLERANCE
#: Default Newton iterations of ``plan(method="optimal")`` at most.
OPTIMIZER_MAX_ITERATIONS: int = _core.OPTIMIZER_MAX_ITERATIONS

# --- Verification of every plan (:mod:`tofly.verify`) ------------------------------------------

#: Waypoint tolerance of the verification, m (or 1e-12 of the segment's length, if larger).
WAYPOINT_TOL = 1e-6
#: Relative tolerance on the thrust bound.
THRUST_TOL = 1e-9
#: The NLP runs with ``accel_max (1 − NLP_MARGIN)``. Its optimum drives segments to the edge of
#: reachability (the goal velocity is often reachable only tangentially, at one instant), and IPOPT
#: relaxes bounds by ~1e-8, so at the full bound a PMP segment could find that instant out of reach
#: and fall back to a much slower extremal (docs/benchmarks.md, "Through waypoints"). With the margin the
#: NLP's pieces are strictly feasible at the full bound, so every PMP segment is at least as fast as
#: its NLP segment. It costs ~5e-8 of the total time.
NLP_MARGIN = 1e-7
#: Below this margin ``accel_max/|g| − 1`` a solver failure is a :class:`~tofly.PrecisionError`
#: (near hover float64 cannot resolve every problem).
PRECISION_MARGIN: float = _core.PRECISION_MARGIN

# --- What input is accepted --------------------------------------------------------------------

#: Consecutive waypoints must be at least this fraction of the path's extent apart. A drone crosses a
#: gap of 1e-9 of a 20 m path in ~5e-11 s, where its thrust moves it by ~1e-20 m, far below the
#: rounding of the positions; gaps down to 1e-5 of the extent plan and verify (tests/test_work_bounds.py).
#: The Rust optimiser applies the same rule.
MIN_SEPARATION: float = _core.MIN_SEPARATION
#: Largest accepted magnitude of a coordinate or speed (SI units), as in the Rust core: squares
#: and products of the data stay far from overflow.
MAX_MAGNITUDE: float = _core.MAX_MAGNITUDE

#: Largest arc between a geodetic point and the local frame's origin (the angle between their
#: verticals), degrees. The east/north coordinates of a point at a given height pin it down with a
#: sensitivity of 1/cos of this angle, and not at all at 90°, where the near and the far point share
#: them; 60° (about 6,700 km of arc, east/north up to about 5,500 km) keeps that factor at 2 or less and
#: covers any drone flight with a wide margin.
MAX_ARC_DEG = 60.0

# --- Bounds on the work of one call, each refused with InvalidInputError beyond it --------------

#: Largest number of waypoints of :func:`tofly.plan` (the Rust optimiser refuses more too). A single
#: flight rarely has more than a few thousand (a 30-minute survey at 10 m/s with shots 30 m apart has
#: 600). At the bound the optimal method takes tens of seconds on two cores for a random 3D path and
#: ~25 MB; the NLP takes at most ~1,000 waypoints (:data:`MAX_PIECES`).
MAX_WAYPOINTS: int = _core.MAX_WAYPOINTS
#: Largest ``max_iterations`` of the optimal method: 50 times the default.
MAX_NEWTON_ITERATIONS: int = _core.MAX_ITERATIONS
#: Largest batch of :func:`tofly.steer_many` (enforced by the Rust binding): the results take ~225
#: bytes a problem, 2.3 GB at the bound on top of the 1.0 GB of inputs, and ~15 s on two cores.
MAX_ROWS: int = _core.MAX_ROWS
#: Largest number of times a trajectory's ``sample`` takes at once: its result holds 13 float64 a
#: time, 1.04 GB at the bound (10^7 samples are 28 hours at 100 Hz). Sample longer flights in slices.
MAX_SAMPLES = 10_000_000
#: Largest number of switching points ``K`` per segment of the NLP: ten times the paper's one (the
#: plans of the tests and the report use at most 5; the gain from K = 4 to 5 is below 1e-3 of the
#: flight time).
MAX_SWITCHING_POINTS = 10
#: Largest number of constant-thrust pieces ``(N - 1)(K + 1)`` of one NLP: about 1,000 waypoints at
#: K = 1 or 200 at K = 9. CasADi's build of the NLP, which no signal interrupts, takes ~1 s there on one
#: core (and grows with the pieces and faster with K), and each IPOPT iteration ~0.07 s; memory stays
#: below 0.2 GB. Longer paths are for ``tofly.plan``'s default ``method="optimal"``.
MAX_PIECES = 2_000
#: Largest ``max_iter`` of one IPOPT run: the default is 3,000, and converged runs of the tests take at
#: most a few hundred.
MAX_IPOPT_ITERATIONS = 10_000
