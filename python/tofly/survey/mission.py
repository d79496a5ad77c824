"""Survey missions: from a region and a camera to a verified minimum-time survey flight.

:func:`plan_survey` chains the stages of a survey: the camera geometry at the chosen altitude
(ground sampling distance, lane spacing, trigger distance), the capture points of a pattern, the
speed caps at them, :func:`tofly.plan` through them and :func:`tofly.analysis.survey_quality` of the
result. It returns a :class:`SurveyPlan`; writing it to files is :mod:`tofly.io`'s job.

:func:`zigzag` is the paper's survey: a grid of waypoints flown row by row in alternate directions.

Missions that fly as planned (:func:`mission_actions`, :class:`MissionActions`). A survey's mission
(``survey.plan``, ``survey.waypoints``) flies through the capture points and carries two kinds of
command items besides the waypoints:

- Camera: distance triggering along each transect, as QGC's own survey does
  (``TransectStyleComplexItem::_buildAndAppendMissionItems`` with ``CameraTriggerInTurnAround``
  false): at a transect's first waypoint a MAV_CMD_DO_SET_CAM_TRIGG_DIST (206) with the distance
  between its shots and "trigger one image immediately" (param 3 = 1); at its last waypoint the same
  command with distance 0 (off) and one last image. A transect here is a run of capture points
  evenly spaced along a straight line (:func:`transects`), and its trigger distance is that spacing,
  so the shots fall on the capture points. Distance triggering was chosen over one
  MAV_CMD_IMAGE_START_CAPTURE per shot because the autopilot's trigger then fires where the
  distance flown says, while a per-shot item fires when the mission sequencer counts its waypoint
  as reached, anywhere inside the acceptance radius (PX4's ``NAV_ACC_RAD``, 10 m by default); QGC
  uses per-shot items only for hover-and-capture, where the vehicle stops. It also keeps the mission
  small: two camera items per transect instead of one per shot.
- Speed: MAV_CMD_DO_CHANGE_SPEED (178) items, so that a mission autopilot flies each leg in about
  the time tofly's plan takes for it. The speed of a leg is its chord over its planned duration (the
  speed at which a constant-speed vehicle takes the planned time), capped on the legs inside a
  transect by what the camera allows (its trigger interval at the transect's spacing and, with an
  exposure, the blur bound). Consecutive legs whose speeds lie within :data:`SPEED_SPREAD` of each
  other share one item, at their total length over their total time (so a merged run keeps its
  planned time): a survey at steady speed gets a few items, not one per waypoint. Each item follows
  the waypoint from which it applies, as QGC places the speed item of a waypoint after it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from .._validate import finite_float, finite_rows, is_integer, show
from ..analysis import SurveyQuality, autopilot_mission_time, survey_quality
from ..defaults import GRAVITY
from ..errors import InvalidInputError
from ..limits import Limits
from ..nlp import ProgressCallback
from ..planner import plan
from ..trajectory import Trajectory
from .camera import Camera, blur_speed_cap
from .patterns import facade, lawnmower, layers, orbit, spiral
from .regions import Region

__all__ = ["PATTERNS", "SPEED_SPREAD", "MissionActions", "SurveyPlan", "camera_actions", "mission_actions",
           "plan_survey", "transects", "zigzag"]

#: The capture patterns of :func:`plan_survey`, by name.
PATTERNS = ("lawnmower", "spiral", "orbit", "layers", "facade")
#: The patterns flown in parallel transects at the grid angle (the others have no grid).
_GRIDDED = ("lawnmower", "layers")
#: Largest relative spread of the leg speeds that share one DO_CHANGE_SPEED item: a merged run's
#: slowest leg is at least ``1 − SPEED_SPREAD`` of its fastest. At 10 % each merged leg is flown
#: within about 10 % of its planned time while the run keeps its total, and a survey at steady speed
#: (the usual case, with the camera's cap binding along the transects) gets a handful of items.
SPEED_SPREAD = 0.10
#: Tolerances of :func:`transects`: consecutive hops belong to one transect when their directions
#: agree to 1e-9 in cosine (1.4e-3 degrees; the lanes of :func:`tofly.survey.lawnmower` are exact to
#: rounding, ~1e-15) and their lengths to 1e-6 relative (the spacings of one lane are equal to
#: rounding; 1e-6 of a 30 m spacing is 30 µm, far below where a trigger fires).
_SAME_DIRECTION = 1e-9
_SAME_SPACING = 1e-6


def transects(points: ArrayLike) -> tuple[tuple[int, int], ...]:
    """Split capture points, in flight order, into transects: ``(first, last)`` index pairs.

    A transect is a maximal run of consecutive points evenly spaced along one straight line (same
    direction and same hop length as its first hop, to the tolerances above); runs are taken greedily
    from the start, so every point lies in exactly one transect. A point between two turns, or the
    last point after one, is a transect of its own (``first == last``).

    Raises
    ------
    InvalidInputError
        If ``points`` is not a finite (M, 3) array.
    """
    p = finite_rows(points, "capture points", (None, 3))
    hops = np.diff(p, axis=0)
    length = np.linalg.norm(hops, axis=1)
    out: list[tuple[int, int]] = []
    i = 0
    while i < len(p):
        j = i
        if i + 1 < len(p) and length[i] > 0:
            d0, l0 = hops[i] / length[i], length[i]
            j = i + 1
            while j + 1 < len(p):
                lj = length[j]
                if not (abs(lj - l0) <= _SAME_SPACING * l0 and lj > 0
                        and float(hops[j] @ d0) / lj > 1.0 - _SAME_DIRECTION):
                    break
                j += 1
        out.append((i, j))
        i = j + 1
    return tuple(out)


@dataclass(frozen=True)
class MissionActions:
    """The command items of a survey mission besides its waypoints (see the module docstring).

    Attributes
    ----------
    transects : tuple of (int, int)
        ``(first, last)`` capture-point index of each transect, in flight order (:func:`transects`).
    trigger_distances : tuple of float
        Distance between the shots of each transect, m (0 for a single-point transect: one shot).
    speeds : tuple of (int, float)
        ``(waypoint index, speed m/s)`` of each DO_CHANGE_SPEED item: it follows that waypoint and
        holds until the next item.
    leg_speeds : numpy.ndarray, shape (M - 1,)
        The commanded speed on each leg, m/s (what the items give).
    """

    transects: tuple[tuple[int, int], ...]
    trigger_distances: tuple[float, ...]
    speeds: tuple[tuple[int, float], ...]
    leg_speeds: np.ndarray

    @property
    def camera_items(self) -> tuple[tuple[int, float], ...]:
        """``(waypoint index, trigger distance m)`` of each DO_SET_CAM_TRIGG_DIST item, in order: the
        transect's distance at its first waypoint, 0 (off) at its last; one item at a single point."""
        items: list[tuple[int, float]] = []
        for (a, b), d in zip(self.transects, self.trigger_distances, strict=True):
            items.append((a, d if b > a else 0.0))
            if b > a:
                items.append((b, 0.0))
        return tuple(items)

    @property
    def shots(self) -> int:
        """Images the items take: one per capture point."""
        return sum(b - a + 1 for a, b in self.transects)

    def transect_ends(self) -> list[int]:
        """Indices of the transects' first and last points in flight order (QGC's
        ``VisualTransectPoints``); a single-point transect once."""
        return [i for a, b in self.transects for i in ((a, b) if b > a else (a,))]


def camera_actions(points: ArrayLike) -> MissionActions:
    """The camera items alone (no speed item) of a mission through ``points``: for writers given a
    survey without a planned flight. Its ``leg_speeds`` are NaN (no speed is commanded)."""
    p = finite_rows(points, "capture points", (None, 3))
    runs = transects(p)
    length = np.linalg.norm(np.diff(p, axis=0), axis=1)
    spacing = tuple(float(length[a]) if b > a else 0.0 for a, b in runs)
    return MissionActions(transects=runs, trigger_distances=spacing, speeds=(),
                          leg_speeds=np.full(len(length), np.nan))


def mission_actions(
    points: ArrayLike,
    waypoint_times: ArrayLike,
    camera: Camera,
    *,
    blur_cap: float = np.inf,
) -> MissionActions:
    """The camera and speed items of a mission through ``points`` flown at ``waypoint_times``.

    Parameters
    ----------
    points : (M, 3) array_like
        Capture points in flight order, m.
    waypoint_times : (M,) array_like
        Time at which the planned flight passes each point, s (increasing).
    camera : Camera
        The survey camera: its ``min_trigger_interval_s`` caps the speed along a transect at
        ``spacing / interval``.
    blur_cap : float, default inf
        The motion-blur speed cap, m/s (:func:`tofly.survey.blur_speed_cap`), along the transects.

    Raises
    ------
    InvalidInputError
        On wrong shapes, non-increasing times or consecutive repeated points.
    """
    p = finite_rows(points, "capture points", (None, 3))
    t = np.asarray(waypoint_times, dtype=float).reshape(-1)
    if t.shape != (len(p),) or not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
        raise InvalidInputError(f"waypoint_times must be {len(p)} increasing finite times")
    runs = transects(p)
    length = np.linalg.norm(np.diff(p, axis=0), axis=1)
    if not np.all(length > 0):
        raise InvalidInputError("consecutive capture points must differ")
    spacing = tuple(float(length[a]) if b > a else 0.0 for a, b in runs)
    # The cap on each leg: the camera's along a transect, none on the hops between transects.
    cap = np.full(len(length), np.inf)
    for (a, b), d in zip(runs, spacing, strict=True):
        if b > a:
            cap[a:b] = min(float(blur_cap), camera.trigger_speed_cap(d))
    duration = np.diff(t)
    groups: list[tuple[int, int]] = []  # legs [start, end)
    start = 0
    for k in range(1, len(length) + 1):
        if k < len(length):
            mean = length[start : k + 1] / duration[start : k + 1]
            if np.max(mean) <= np.min(mean) / (1.0 - SPEED_SPREAD):
                continue
        groups.append((start, k))
        start = k
    leg_speeds = np.empty(len(length))
    speeds: list[tuple[int, float]] = []
    for a, b in groups:
        v = min(float(np.sum(length[a:b]) / np.sum(duration[a:b])), float(np.min(cap[a:b])))
        leg_speeds[a:b] = v
        # Two runs capped to the same speed need one item (a repeat would change nothing).
        if not speeds or v != speeds[-1][1]:
            speeds.append((a, v))
    return MissionActions(transects=runs, trigger_distances=spacing, speeds=tuple(speeds),
                          leg_speeds=leg_speeds)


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
    mission : MissionActions
        The camera and speed items of its mission (:func:`mission_actions`).
    autopilot_time : float
        What a mission autopilot takes at those speeds, s (:func:`tofly.analysis.autopilot_mission_time`,
        PX4's defaults).
    gsd_given : bool
        Whether the survey was asked for by GSD (QGC ``ValueSetIsDistance`` false) rather than altitude.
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
    mission: MissionActions
    autopilot_time: float
    gsd_given: bool = False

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
    limits: Limits | None = None,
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
    limits : Limits, optional
        :class:`~tofly.Limits` of the whole flight (its ``accel_max`` must equal ``accel_max``). With a
        ``max_speed``, the transects are flown at the lesser of it and the camera's capture speed
        (the waypoint caps above), and so is everything between them.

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
                method=method, progress=progress, limits=limits)
    quality = survey_quality(traj, region, cruise_speed=cruise_speed, trigger_distance=trigger,
                             speed_caps=cap, transect_angle_deg=angle_deg if pattern in _GRIDDED else None)
    blur = blur_speed_cap(gsd_cm, exposure, blur_px) if exposure is not None else np.inf
    actions = mission_actions(points, traj.waypoint_times, camera, blur_cap=blur)
    return SurveyPlan(region=region, pattern=pattern, distance_to_surface=distance, gsd_cm_per_px=gsd_cm,
                      lane_spacing=lane, trigger_distance=trigger, speed_cap=cap, capture_points=points,
                      trajectory=traj, quality=quality, mission=actions,
                      autopilot_time=autopilot_mission_time(points, actions.leg_speeds),
                      gsd_given=gsd is not None)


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
