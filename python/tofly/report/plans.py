"""The report's plans: every method on one set of waypoints (:func:`plan_methods`), and the sample grid
on which the report measures them."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._core import Sample
from .._validate import waypoint_problem
from ..defaults import PAPER_DRONE
from ..limits import Limits
from ..minsnap import MinSnapTrajectory, min_snap_plan
from ..nlp import check_nlp_size
from ..planner import plan
from ..survey.mission import zigzag
from ..trajectory import Flight, Trajectory

__all__ = ["REPORT_LIMITS", "SAMPLES", "SWITCHING_POINTS", "ReportPlans", "plan_methods"]

#: Switching points of the NLP swept in figure 6.
SWITCHING_POINTS = (1, 2, 3, 4, 5, 6)
#: Samples per trajectory, on a uniform grid plus the waypoint times, in the figures and for the
#: summary's largest minimum-snap thrust. On the built-in survey's ~30 s that is one every ~10 ms,
#: finer than a figure resolves; the thrust bound itself is met exactly by minimum snap's own fit.
SAMPLES = 3000
#: The limits of the report's limited plan, beside the thrust bound: a top speed of 5 m/s (QGC's default
#: survey speed), the thrust within 45° of up, a thrust rate of 20 m/s³ (a quarter turn of the thrust
#: in about 0.8 s at hover) and hover at both ends: a plan that a quadrotor's attitude loop can follow.
REPORT_LIMITS = {"max_speed": 5.0, "max_tilt": 45.0, "max_thrust_rate": 20.0, "hover_ends": True}


@dataclass(frozen=True)
class ReportPlans:
    """Every plan the report shows, with the compute time of each main one.

    Attributes
    ----------
    waypoints : numpy.ndarray
        (N, 3) waypoints, m.
    accel_max : float
        Thrust bound, m/s².
    gravity : tuple of float
        Gravity, m/s².
    speed_cap : float or None
        Speed cap at the waypoints, m/s (not applied by minimum snap, which has no such constraint).
    minsnap : MinSnapTrajectory
        The minimum-snap baseline.
    minsnap_note : str
        How its segment times were allocated.
    nlp, pmp : dict of int to Trajectory
        NLP and PMP-extension plans by number of switching points K.
    optimal : Trajectory
        tofly's optimal method.
    limited : Trajectory
        tofly's plan within :data:`REPORT_LIMITS` (``plan(..., limits=...)``).
    compute_seconds : dict of str to float
        Wall-clock time (``time.perf_counter``) of the calls for ``"minsnap"``, ``"nlp"`` (K = 1),
        ``"pmp"`` (K = 1, including its own NLP solve), ``"optimal"`` and ``"limited"``.
    """

    waypoints: np.ndarray
    accel_max: float
    gravity: tuple[float, float, float]
    speed_cap: float | None
    minsnap: MinSnapTrajectory
    minsnap_note: str
    nlp: dict[int, Trajectory]
    pmp: dict[int, Trajectory]
    optimal: Trajectory
    limited: Trajectory
    compute_seconds: dict[str, float]


def _timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def plan_methods(
    waypoints: ArrayLike | None = None,
    *,
    accel_max: float = PAPER_DRONE.accel_max,
    gravity: ArrayLike = PAPER_DRONE.gravity,
    speed_cap: float | None = None,
    switching_points: tuple[int, ...] = SWITCHING_POINTS,
) -> ReportPlans:
    """Plan the waypoints with minimum snap, the NLP, the PMP extension and the optimal method.

    Parameters
    ----------
    waypoints : array_like, shape (N, 3), optional
        Waypoints, m, flown from rest to rest (default: the paper's survey,
        :func:`tofly.survey.zigzag`).
    accel_max : float
        Thrust bound, m/s² (default: :data:`tofly.defaults.PAPER_DRONE`'s).
    gravity : array_like, shape (3,)
        Gravity, m/s² (default: :data:`tofly.defaults.PAPER_DRONE`'s).
    speed_cap : float, optional
        Speed cap at every waypoint, m/s (for the tofly methods; minimum snap has none).
    switching_points : tuple of int
        The K of the NLP and the PMP extension to plan; must contain 1 and 4 (figure 5).

    Raises
    ------
    InvalidInputError
        Malformed input.
    SolverError
        A planner failed.
    """
    wp_in = zigzag() if waypoints is None else waypoints
    # Validate once, up front, with the same rules as tofly.plan.
    wp, amax, g, *_ = waypoint_problem(wp_in, accel_max, gravity, (0, 0, 0), (0, 0, 0), speed_cap)
    ks = tuple(sorted(set(switching_points) | {1, 4}))
    # The comparison needs the NLP at every K: refuse up front, before minutes of the other planners.
    check_nlp_size(len(wp), max(ks))
    common: dict[str, Any] = {"accel_max": amax, "gravity": tuple(g)}
    seconds: dict[str, float] = {}
    (ms, note), seconds["minsnap"] = _timed(lambda: min_snap_plan(wp, speed_cap=speed_cap, **common))
    nlp1, seconds["nlp"] = _timed(lambda: plan(wp, method="nlp", speed_cap=speed_cap, **common))
    pmp1, seconds["pmp"] = _timed(lambda: plan(wp, method="pmp", speed_cap=speed_cap, **common))
    opt, seconds["optimal"] = _timed(lambda: plan(wp, method="optimal", speed_cap=speed_cap, **common))
    limits = Limits(accel_max=amax, **REPORT_LIMITS)
    lim, seconds["limited"] = _timed(lambda: plan(wp, speed_cap=speed_cap, limits=limits, gravity=tuple(g)))
    nlp, pmp = {1: nlp1}, {1: pmp1}
    for k in ks:
        if k != 1:
            nlp[k] = plan(wp, method="nlp", switching_points=k, speed_cap=speed_cap, **common)
            pmp[k] = plan(wp, method="pmp", switching_points=k, speed_cap=speed_cap, **common)
    return ReportPlans(
        waypoints=wp, accel_max=amax, gravity=(float(g[0]), float(g[1]), float(g[2])),
        speed_cap=None if speed_cap is None else float(speed_cap), minsnap=ms, minsnap_note=note,
        nlp=nlp, pmp=pmp, optimal=opt, limited=lim, compute_seconds=seconds,
    )


def sample(flight: Flight) -> Sample:
    """``flight`` sampled at :data:`SAMPLES` uniform times and at its waypoint times."""
    extra = np.asarray(flight.waypoint_times, dtype=float)
    return flight.sample(np.unique(np.concatenate([np.linspace(0.0, flight.duration, SAMPLES), extra])))


def costate_jumps(traj: Trajectory) -> np.ndarray:
    """Normalised costate jumps ``accel_max ‖Δq‖`` at the interior waypoints (dimensionless)."""
    return traj.accel_max * np.linalg.norm(traj.costate_jumps, axis=1)
