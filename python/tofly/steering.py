"""Two-point steering: :func:`steer`, the exact solve of the paper's model, and with
:class:`~tofly.Limits` the least time within them.

Without ``limits`` (or with ``accel_max`` alone) it is the native certified solve, in microseconds,
and returns a :class:`~tofly.Segment`. With limits it returns a verified :class:`~tofly.Trajectory`
of two waypoints:

1. The exact solve gives the minimum time with the thrust ball alone. No trajectory within the limits
   can be faster, so it is a proven lower bound (:attr:`tofly.direct.Certificate.lower_bound`), and so
   is the distance over ``max_speed`` (and the rise or drop over the climb or descent rate): the
   larger of the two is kept, and the direct method's scan starts there.
2. If the exact trajectory meets every limit (:func:`tofly.verify.limit_violation`, a proof), it is
   the answer: an :class:`~tofly.ExactTrajectory` with ``method == "exact"``.
3. Otherwise the direct method (:mod:`tofly.direct`) gives the least time on a grid of thrust ramps,
   a :class:`~tofly.trajectory.RampThrustTrajectory` with ``method == "direct"``, and a relaxation
   proves a slightly shorter time unreachable (:attr:`tofly.direct.Certificate.infeasible_at`).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike

from . import _core
from ._validate import finite_array, positive_float
from .defaults import GRAVITY
from .direct import PEAK_MARGIN, PIECES, Certificate, kinematic_bound, steer_direct
from .direct_plan import plan_direct
from .errors import InfeasibleError, InvalidInputError
from .limits import Limits
from .trajectory import ExactTrajectory, RampThrustTrajectory
from .verify import LIMIT_RTOL, limit_violation

__all__ = ["check_up", "check_velocity", "limits_from", "steer"]


def steer(
    start_position: ArrayLike,
    start_velocity: ArrayLike,
    end_position: ArrayLike,
    end_velocity: ArrayLike,
    *,
    accel_max: float | None = None,
    gravity: ArrayLike | None = None,
    hint: _core.Segment | None = None,
    limits: Limits | None = None,
    pieces: int = PIECES,
    certify: bool = True,
) -> _core.Segment | ExactTrajectory | RampThrustTrajectory:
    """Minimum-time steering between two states.

    Parameters
    ----------
    start_position, start_velocity, end_position, end_velocity : array_like, shape (3,)
    accel_max : float
        Bound on the specific thrust, m/s². Give it or ``limits``, not both.
    gravity : array_like, shape (3,), optional
        Default ``(0, 0, −9.81)``.
    hint : Segment, optional
        A nearby solved segment, to warm-start the exact solve (no limits only).
    limits : Limits, optional
        Bounds beyond the thrust ball. Then the result is a two-waypoint :class:`~tofly.Trajectory`. With
        ``limits.tracking`` it is planned as :func:`tofly.plan` plans waypoints (IPOPT with the error's
        model, on ``pieces`` ramps; ``certify`` does not apply).
    pieces : int
        Thrust ramps of the direct method's final grid (a multiple of 12; see :mod:`tofly.direct`).
    certify : bool
        With limits, run the relaxation that proves a shorter time unreachable (a cone programme or
        three).

    Returns
    -------
    Segment
        Without limits: the exact, certified minimum-time segment.
    ExactTrajectory or RampThrustTrajectory
        With limits: verified against every limit, with :attr:`~tofly.Trajectory.certificate`.

    Raises
    ------
    InvalidInputError
        Malformed input, or both/neither of ``accel_max`` and ``limits``.
    InfeasibleError, SolverError
        As the exact solve raises them; SolverError also if the direct method fails or its result
        fails verification.
    """
    if limits is None:
        if accel_max is None:
            raise InvalidInputError("steer needs accel_max= (or limits=tofly.Limits(...))")
        return _core.steer(
            start_position,
            start_velocity,
            end_position,
            end_velocity,
            accel_max=accel_max,
            gravity=gravity,
            hint=hint,
        )
    lim = limits_from(accel_max, limits)
    if hint is not None:
        raise InvalidInputError(
            "steer: hint= warm-starts the exact solve only; it cannot be used with limits="
        )
    if not isinstance(pieces, int) or isinstance(pieces, bool) or pieces < 12 or pieces % 12 or pieces > 1200:
        raise InvalidInputError(f"steer: pieces must be a multiple of 12 from 12 to 1200, got {pieces!r}")
    g = np.asarray(GRAVITY if gravity is None else finite_array(gravity, "gravity", (3,)), float)
    check_up(lim, g)
    seg = _core.steer(
        start_position, start_velocity, end_position, end_velocity, accel_max=lim.accel_max, gravity=g
    )
    r0, v0, rf, vf = seg.start_position, seg.start_velocity, seg.end_position, seg.end_velocity
    check_velocity(lim, v0, g, "start_velocity")
    check_velocity(lim, vf, g, "end_velocity")
    exact = ExactTrajectory(
        method="exact",
        waypoints=np.stack([r0, rf]),
        segment_durations=np.array([seg.duration]),
        waypoint_velocities=np.stack([v0, vf]),
        accel_max=lim.accel_max,
        gravity=g,
        segments=(seg,),
        limits=lim,
        certificate=Certificate(lower_bound=seg.duration, infeasible_at=None, pieces=0),
    )
    if seg.duration == 0 or (lim.tracking is None and limit_violation(exact, lim) is None):
        return exact  # no flight (start = goal) meets every limit; the boundary velocities were checked
    lower = max(seg.duration, kinematic_bound(rf - r0, lim, g))
    if lim.tracking is not None:
        # IPOPT with the error's model, as through waypoints (tofly.direct_plan), on ``pieces`` ramps.
        caps = np.full(2, math.inf)
        return plan_direct(np.stack([r0, rf]), lim, g, v0, vf, caps, np.array([seg.duration]), lower, pieces)
    return steer_direct(r0, v0, rf, vf, lim, g, lower, pieces, certify)


def limits_from(accel_max: float | None, limits: Limits | None) -> Limits:
    """The one :class:`Limits` that ``accel_max=`` and ``limits=`` describe; InvalidInputError if they
    conflict or neither is given."""
    if limits is None:
        if accel_max is None:
            raise InvalidInputError("accel_max= or limits= is needed")
        return _ball(positive_float("accel_max", accel_max))
    if not isinstance(limits, Limits):
        raise InvalidInputError(f"limits must be a tofly.Limits, got {type(limits).__name__}")
    if accel_max is not None and accel_max != limits.accel_max:
        raise InvalidInputError(
            f"accel_max={accel_max!r} disagrees with limits.accel_max={limits.accel_max!r}: give one of them"
        )
    return limits


@functools.lru_cache(maxsize=64)
def _ball(accel_max: float) -> Limits:
    """``Limits(accel_max)`` (frozen, so shared: a real-time loop asks for the same one each call)."""
    return Limits(accel_max=accel_max)


def check_velocity(limits: Limits, velocity: np.ndarray, gravity: np.ndarray, name: str) -> None:
    """InfeasibleError if a boundary velocity already breaks a velocity limit (relative slack
    :data:`~tofly.verify.LIMIT_RTOL`, the verifier's)."""
    if limits.max_speed is None and limits.max_climb is None and limits.max_descent is None:
        return
    v = [float(x) for x in velocity]
    g = [float(x) for x in gravity]
    gnorm = math.hypot(*g)
    vz = -sum(a * b for a, b in zip(v, g, strict=True)) / gnorm if gnorm > 0 else 0.0
    tol = 1.0 + LIMIT_RTOL
    for what, value, bound in (
        ("speed", math.hypot(*v), limits.max_speed),
        ("climb rate", vz, limits.max_climb),
        ("descent rate", -vz, limits.max_descent),
    ):
        if bound is not None and value > bound * tol:
            raise InfeasibleError(
                f"{name} has a {what} of {value:.6g} m/s, above the limit of {bound:.6g} m/s: no trajectory "
                "within the limits starts or ends there"
            )


def check_up(limits: Limits, gravity: np.ndarray) -> None:
    """Climb, descent, tilt and hover are measured against up, ``−g/‖g‖``: refuse zero gravity for
    them, and hover ends where the thrust cannot hover."""
    needs_up = [n for n in ("max_climb", "max_descent", "max_tilt") if getattr(limits, n) is not None]
    if limits.hover_ends:
        needs_up.append("hover_ends")
    if not needs_up:
        return
    gnorm = math.hypot(*(float(x) for x in gravity))
    if gnorm == 0:
        raise InvalidInputError(f"{', '.join(needs_up)} need a direction up, but gravity is zero")
    # Hover at the ends must fit inside the direct method's thrust margin (PEAK_MARGIN) with room to
    # manoeuvre: ten times it.
    if limits.hover_ends and gnorm >= limits.accel_max * (1 - 10 * PEAK_MARGIN):
        raise InvalidInputError(
            f"hover_ends: the thrust bound {limits.accel_max:.6g} m/s² leaves no room to hover against "
            f"gravity {gnorm:.6g} m/s² (it must exceed |g| by {10 * PEAK_MARGIN:g} of itself)"
        )
