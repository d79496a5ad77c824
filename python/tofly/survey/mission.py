"""Survey missions: from a region and a camera to a verified minimum-time survey flight.

:func:`plan_survey` chains the stages of a survey: the camera geometry at the chosen altitude
(ground sampling distance, lane spacing, trigger distance), the capture points of a pattern, the
speed caps at them, :func:`tofly.plan` through them and :func:`tofly.analysis.survey_quality` of the
result. It returns a :class:`SurveyPlan`; writing it to files is :mod:`tofly.io`'s job.

:func:`zigzag` is the paper's survey: a grid of waypoints flown row by row in alternate directions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from .._validate import finite_float, is_integer, show
from ..analysis import SurveyQuality, survey_quality
from ..defaults import GRAVITY
from ..errors import InvalidInputError
from ..nlp import ProgressCallback
from ..planner import plan
from ..trajectory import Trajectory
from .camera import Camera, blur_speed_cap
from .patterns import facade, lawnmower, layers, orbit, spiral
from .regions import Region

__all__ = ["PATTERNS", "SurveyPlan", "plan_survey", "zigzag"]

#: The capture patterns of :func:`plan_survey`, by name.
PATTERNS = ("lawnmower", "spiral", "orbit", "layers", "facade")
#: The patterns flown in parallel transects at the grid angle (the others have no grid).
_GRIDDED = ("lawnmower", "layers")


def zigzag(nx: int = 5, ny: int = 4, dx: float = 10.0, dy: float = 8.0, z: float = 10.0) -> np.ndarray:
    """The paper's survey: ``nx`` columns × ``ny`` rows of waypoints, ``dx`` and ``dy`` apart (m), at
    height ``z``, rows alternating direction (a zig-zag, or boustrophedon).

    The defaults are the 5 × 4 survey of ``tofly report`` and of the tests.

    Returns
    -------
    numpy.ndarray
        (nx · ny, 3) waypoints, m, row by row from ``(0, 0, z)``.
    """
    for name, n in (("nx", nx), ("ny", ny)):
        if not is_integer(n) or n < 1:
            raise InvalidInputError(f"{name} must be a positive integer, got {show(n)}")
    dx, dy, z = (finite_float(name, v) for name, v in (("dx", dx), ("dy", dy), ("z", z)))
    pts: list[tuple[float, float, float]] = []
    for j in range(ny):
        xs = np.arange(nx) * dx
        pts += [(float(x), j * dy, z) for x in (xs if j % 2 == 0 else xs[::-1])]
    return np.array(pts)


@dataclass(frozen=True)
class SurveyPlan:
    """A planned survey flight: the camera geometry, the capture points, the caps and the flight.

    Attributes
    ----------
    region : Region
        The surveyed area (ENU metres).
    pattern : str
        One of :data:`PATTERNS`.
    distance_to_surface : float
        The altitude (or, for a facade, the standoff), m.
    gsd_cm_per_px : float
        Ground sampling distance at that distance, cm/px.
    lane_spacing, trigger_distance : float
        Distance between transects and between shots along one, m.
    speed_cap : float
        The cap at every capture point, m/s: the camera's trigger rate and, with an exposure, its
        motion blur; ``inf`` if neither limits the speed.
    capture_points : numpy.ndarray
        (M, 3) capture points in ENU, m, in flight order.
    trajectory : Trajectory
        The verified minimum-time flight through them, from rest to rest.
    quality : SurveyQuality
        Its time against QGC's constant-speed estimate, its excursions and its capture speeds.
    """

    region: Region
    pattern: str
    distance_to_surface: float
    gsd_cm_per_px: float
    lane_spacing: float
    trigger_distance: float
    speed_cap: float
    capture_points: np.ndarray
    trajectory: Trajectory
    quality: SurveyQuality

    @property
    def planned_speed_cap(self) -> float | None:
        """The cap given to :func:`tofly.plan`: :attr:`speed_cap`, or None where it is infinite."""
        return float(self.speed_cap) if np.isfinite(self.speed_cap) else None


def plan_survey(
    region: Region,
    camera: Camera,
    *,
    accel_max: float,
    gravity: ArrayLike = GRAVITY,
    altitude: float | None = None,
    gsd: float | None = None,
    overlap: tuple[float, float] = (70.0, 70.0),
    pattern: str = "lawnmower",
    angle_deg: float = 0.0,
    entry: int = 0,
    center: ArrayLike | None = None,
    radius: float | None = None,
    layer_altitudes: ArrayLike | None = None,
    wall: ArrayLike | None = None,
    heights: tuple[float, float] | None = None,
    cruise_speed: float = 5.0,
    exposure: float | None = None,
    blur_px: float = 1.0,
    method: Literal["optimal", "pmp", "nlp"] = "optimal",
    progress: ProgressCallback | None = None,
) -> SurveyPlan:
    """Plan a minimum-time survey of ``region`` with ``camera``.

    Parameters
    ----------
    region : Region
        The area to survey.
    camera : Camera
        The survey camera.
    accel_max : float
        Thrust bound, m/s².
    gravity : array_like, shape (3,)
        Gravity, m/s² (default :data:`tofly.defaults.GRAVITY`).
    altitude, gsd : float
        The distance to the surface, m, or the ground sampling distance it gives, cm/px: exactly one.
    overlap : (float, float)
        Frontal and side overlap, percent in [0, 100) (QGC's default 70, 70).
    pattern : str
        One of :data:`PATTERNS`. ``orbit`` needs ``center`` (E, N) and ``radius``; ``layers`` needs
        ``layer_altitudes``; ``facade`` needs ``wall`` (E1, N1, E2, N2) and ``heights`` (min, max), and
        flies at ``altitude`` from the wall.
    angle_deg : float
        Grid angle of ``lawnmower`` and ``layers``, degrees clockwise from north.
    entry : int
        Entry corner of ``lawnmower``, 0..3.
    cruise_speed : float
        The constant speed of QGC's time estimate, m/s (for :attr:`SurveyPlan.quality`).
    exposure : float, optional
        Exposure time, s: caps the capture speed so that motion blur stays within ``blur_px`` pixels.
    blur_px : float
        Tolerated blur, px.
    method : str
        The waypoint-velocity method of :func:`tofly.plan`.
    progress : callable, optional
        IPOPT progress callback of :func:`tofly.plan` (methods ``"pmp"`` and ``"nlp"``).

    Raises
    ------
    InvalidInputError
        Malformed input: no or both of ``altitude`` and ``gsd``, a pattern without its parameters, a
        non-positive altitude, spacings that underflow, too many capture points.
    SolverError
        The planner failed.
    """
    if (altitude is None) == (gsd is None):
        raise InvalidInputError("give exactly one of altitude (m) and gsd (cm/px)")
    if pattern not in PATTERNS:
        raise InvalidInputError(f"unknown pattern {show(pattern)}: use one of {', '.join(PATTERNS)}")
    distance = altitude if altitude is not None else camera.distance_for_gsd(gsd)
    if not (np.isfinite(distance) and distance > 0):
        raise InvalidInputError(f"the altitude must be positive, got {show(distance)}")
    gsd_cm = camera.gsd_cm_per_px(distance)
    front, side = overlap
    lane = camera.lane_spacing(distance, side)
    trigger = camera.trigger_distance(distance, front)
    if not lane * trigger > 0.0:  # underflow, e.g. an altitude of 1e-300
        raise InvalidInputError(
            f"lane spacing {show(lane)} m and trigger distance {show(trigger)} m are too small (altitude "
            f"{show(distance)} m)"
        )
    params = {"center": center, "radius": radius, "layer_altitudes": layer_altitudes, "wall": wall,
              "heights": heights}
    points = _capture_points(pattern, region, lane, trigger, distance, angle_deg, entry, params)
    cap = camera.trigger_speed_cap(trigger)
    if exposure is not None:
        cap = min(cap, blur_speed_cap(gsd_cm, exposure, blur_px))
    traj = plan(points, accel_max=accel_max, gravity=gravity, speed_cap=None if not np.isfinite(cap) else cap,
                method=method, progress=progress)
    quality = survey_quality(traj, region, cruise_speed=cruise_speed, trigger_distance=trigger,
                             speed_caps=cap, transect_angle_deg=angle_deg if pattern in _GRIDDED else None)
    return SurveyPlan(region=region, pattern=pattern, distance_to_surface=distance, gsd_cm_per_px=gsd_cm,
                      lane_spacing=lane, trigger_distance=trigger, speed_cap=cap, capture_points=points,
                      trajectory=traj, quality=quality)


def _capture_points(
    pattern: str,
    region: Region,
    lane: float,
    trigger: float,
    distance: float,
    angle_deg: float,
    entry: int,
    params: dict[str, Any],
) -> np.ndarray:
    """The capture points of ``pattern``; ``distance`` is the altitude (or the facade standoff)."""

    def need(name: str) -> Any:
        if params[name] is None:
            raise InvalidInputError(f"the {pattern} pattern needs {name}")
        return params[name]

    if pattern == "spiral":
        return spiral(region, lane, trigger, distance)
    if pattern == "orbit":
        center, radius = need("center"), need("radius")
        return orbit(center, radius, distance, trigger_distance=trigger)
    if pattern == "layers":
        return layers(region, lane, trigger, need("layer_altitudes"), angle_deg=angle_deg)
    if pattern == "facade":
        w = need("wall")
        hmin, hmax = need("heights")
        return facade(w[:2], w[2:], hmin, hmax, lane, trigger, standoff=distance)
    return lawnmower(region, lane, trigger, distance, angle_deg=angle_deg, entry=entry)
