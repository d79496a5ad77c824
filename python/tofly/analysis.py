"""How good is a planned survey flight: time against QGC's estimate, excursions, speed caps.

An analysis of a stage's output (a :class:`~tofly.trajectory.Flight`) against its input (a region):
:func:`survey_quality` takes any flight, tofly's plans and the minimum-snap baseline alike, and any
region with a shapely ``geometry`` (a :class:`tofly.survey.Region`).

:func:`autopilot_mission_time` is what an autopilot takes to fly the same waypoints as a mission, at
given speeds per leg (the DO_CHANGE_SPEED values of ``tofly survey``'s missions), in a model of PX4's
multicopter mission flight; see its docstring for the model and its limits.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import shapely
from numpy.typing import ArrayLike
from shapely.geometry import MultiPolygon, Polygon

from ._validate import finite_float, is_integer, positive_float
from .errors import InvalidInputError
from .trajectory import Flight

__all__ = ["Area", "SurveyQuality", "autopilot_mission_time", "survey_quality"]

#: PX4's multicopter defaults used by :func:`autopilot_mission_time` (PX4-Autopilot's
#: ``mc_pos_control_params.c`` and ``navigator_params.c``): horizontal acceleration in auto modes
#: ``MPC_ACC_HOR`` (m/s²), the centripetal share of it in turns ``MPC_XY_TRAJ_P``, and the waypoint
#: acceptance radius ``NAV_ACC_RAD`` (m).
PX4_ACC_HOR = 3.0
PX4_XY_TRAJ_P = 0.5
PX4_ACC_RAD = 10.0


class Area(Protocol):
    """A surveyed area, such as :class:`tofly.survey.Region`: a polygon in local ENU metres."""

    @property
    def geometry(self) -> Polygon | MultiPolygon:
        """The area, x east and y north in m."""
        ...


@dataclass(frozen=True)
class SurveyQuality:
    """Quality figures of a survey flight.

    Attributes
    ----------
    flight_time : float
        The trajectory's duration, s.
    constant_speed_time : float
        What a constant-speed plan claims: path length through the capture points ÷ cruise speed,
        as QGroundControl estimates a mission, s.
    max_outside_region : float
        Largest distance of the flown path outside the region (0 if it never leaves it), m.
    max_off_transect : float
        Largest lateral distance of the path from the straight line between consecutive capture
        points of one transect, m.
    capture_speeds : numpy.ndarray, shape (M,)
        Speed at each capture point, m/s.
    speed_caps : numpy.ndarray, shape (M,)
        The cap at each capture point, m/s (``inf`` if none).
    """

    flight_time: float
    constant_speed_time: float
    max_outside_region: float
    max_off_transect: float
    capture_speeds: np.ndarray
    speed_caps: np.ndarray

    @property
    def speedup(self) -> float:
        """``constant_speed_time / flight_time``."""
        return self.constant_speed_time / self.flight_time

    @property
    def caps_respected(self) -> bool:
        """Whether every capture speed is within its cap (1e-6 relative, the planner's own check)."""
        return bool(np.all(self.capture_speeds <= self.speed_caps * (1 + 1e-6)))


def survey_quality(
    trajectory: Flight,
    region: Area,
    *,
    cruise_speed: float,
    trigger_distance: float,
    speed_caps: float | ArrayLike | None = None,
    samples_per_segment: int = 50,
    transect_angle_deg: float | None = None,
) -> SurveyQuality:
    """Measure a trajectory planned through survey capture points (its waypoints).

    Parameters
    ----------
    trajectory : tofly.Flight
        A plan through the capture points, in order.
    region : tofly.survey.Region
        The surveyed region (ENU metres).
    cruise_speed : float
        The constant speed a QGC-style estimate assumes, m/s.
    trigger_distance : float
        Spacing of capture points along a transect, m: consecutive points at most this far apart
        (with 1e-6 relative slack) count as one transect.
    speed_caps : float or array_like (M,), optional
        Speed cap at each capture point, m/s.
    samples_per_segment : int
        Path samples between consecutive capture points for the excursion measures.
    transect_angle_deg : float, optional
        The grid angle (degrees clockwise from north) of the transects. A hop between capture points
        counts as along a transect when it is no longer than ``trigger_distance`` and parallel to
        that direction; without it, when it is parallel to a neighbouring hop.
    """
    cruise_speed = positive_float("cruise_speed", cruise_speed)
    trigger_distance = positive_float("trigger_distance", trigger_distance)
    if not isinstance(getattr(region, "geometry", None), (Polygon, MultiPolygon)):
        raise InvalidInputError(f"region must be a tofly.survey.Region, got {type(region).__name__}")
    if not is_integer(samples_per_segment) or samples_per_segment < 2:
        raise InvalidInputError(f"samples_per_segment must be an integer >= 2, got {samples_per_segment!r}")
    wp = np.asarray(trajectory.waypoints, dtype=float)
    m = len(wp)
    if speed_caps is None:
        caps = np.full(m, np.inf)
    else:
        caps = np.asarray(speed_caps, dtype=float)
        if caps.ndim == 0:
            caps = np.full(m, float(caps))
        if caps.shape != (m,):
            raise InvalidInputError(f"speed_caps must be a number or have shape ({m},), got {caps.shape}")
    edges = trajectory.waypoint_times
    chords = np.diff(wp, axis=0)
    length = float(np.sum(np.linalg.norm(chords, axis=1)))

    local = np.linspace(0.0, 1.0, samples_per_segment)
    t = (edges[:-1, None] + local[None, :] * np.diff(edges)[:, None]).ravel()
    path = trajectory.sample(t).position.reshape(m - 1, samples_per_segment, 3)

    # Outside the region: horizontal distance of each sample from the polygon.
    flat = path.reshape(-1, 3)
    points = shapely.points(flat[:, 0], flat[:, 1])
    outside = float(np.max(shapely.distance(region.geometry, points)))

    # Off the transect: lateral distance from the chord, over segments that lie along a transect.
    horizontal = np.linalg.norm(chords[:, :2], axis=1)
    unit = chords[:, :2] / np.maximum(horizontal, 1e-300)[:, None]
    if transect_angle_deg is not None:
        a = np.radians(finite_float("transect_angle_deg", transect_angle_deg))
        parallel = np.abs(unit @ np.array([np.sin(a), np.cos(a)])) > 1 - 1e-9
    else:
        cos_next = np.abs(np.sum(unit[:-1] * unit[1:], axis=1)) > 1 - 1e-9
        parallel = np.zeros(len(unit), dtype=bool)
        parallel[:-1] |= cos_next
        parallel[1:] |= cos_next
    along = (horizontal > 0) & (horizontal <= trigger_distance * (1 + 1e-6)) & parallel
    off = 0.0
    for i in np.flatnonzero(along):
        c = chords[i, :2]
        n = np.array([-c[1], c[0]]) / np.linalg.norm(c)
        off = max(off, float(np.max(np.abs((path[i, :, :2] - wp[i, :2]) @ n))))

    speeds = np.linalg.norm(trajectory.sample(edges).velocity, axis=1)
    return SurveyQuality(
        flight_time=float(trajectory.duration),
        constant_speed_time=length / cruise_speed,
        max_outside_region=outside,
        max_off_transect=off,
        capture_speeds=speeds,
        speed_caps=np.array(caps),
    )


def autopilot_mission_time(
    waypoints: ArrayLike,
    leg_speeds: ArrayLike,
    *,
    accel: float = PX4_ACC_HOR,
    turn_gain: float = PX4_XY_TRAJ_P,
    acceptance_radius: float = PX4_ACC_RAD,
) -> float:
    """Time an autopilot takes to fly ``waypoints`` as a mission at ``leg_speeds``, s.

    The model is PX4's multicopter mission flight (``FlightTaskAutoLineSmoothVel``) without its jerk
    limit:

    - the vehicle flies the straight legs between consecutive waypoints, each at most at its speed
      (the mission speed in force on it: a DO_CHANGE_SPEED value), starting and ending at rest;
    - it accelerates and brakes along the path at ``accel`` (PX4's ``MPC_ACC_HOR``);
    - it passes an interior waypoint at no more than the speeds of its two legs and PX4's turn speed
      ``sqrt(turn_gain · accel · acceptance_radius · tan(α/2))`` (PX4's
      ``math::trajectory::computeMaxSpeedInWaypoint``), where ``α`` is the angle at the waypoint
      between the legs (π on a straight line, where the turn speed is unbounded; 0 for a reversal).

    PX4 computes ``α`` in the horizontal plane; here it is taken in 3-D, which is the same for the
    level legs of a survey. Leaving out the jerk limit and the corner cutting inside the acceptance
    radius makes this a lower bound of what the model's autopilot flies, not a simulation of it.

    Parameters
    ----------
    waypoints : (N, 3) array_like
        The mission's waypoints, m (ENU), ``N >= 1``; consecutive waypoints distinct.
    leg_speeds : (N - 1,) array_like
        Speed on each leg, m/s (> 0).
    accel, turn_gain, acceptance_radius : float
        ``MPC_ACC_HOR`` (m/s², > 0), ``MPC_XY_TRAJ_P`` (> 0) and ``NAV_ACC_RAD`` (m, > 0); PX4's defaults.

    Raises
    ------
    InvalidInputError
        On wrong shapes, non-finite values, repeated waypoints or non-positive speeds or parameters.
    """
    p = np.asarray(waypoints, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 1 or not np.all(np.isfinite(p)):
        raise InvalidInputError(f"waypoints must be a finite (N, 3) array, got shape {p.shape}")
    v = np.asarray(leg_speeds, dtype=float).reshape(-1)
    if v.shape != (len(p) - 1,) or not np.all(np.isfinite(v)) or not np.all(v > 0):
        raise InvalidInputError(f"leg_speeds must be {len(p) - 1} finite speeds > 0, got {v.shape} values")
    a = positive_float("accel", accel)
    k = positive_float("turn_gain", turn_gain)
    r = positive_float("acceptance_radius", acceptance_radius)
    if len(p) == 1:
        return 0.0
    chords = np.diff(p, axis=0)
    length = np.linalg.norm(chords, axis=1)
    if not np.all(length > 0):
        raise InvalidInputError("waypoints must be distinct from their neighbours")
    # Speed bound at each waypoint: rest at both ends; the legs' speeds and PX4's turn speed inside.
    node = np.zeros(len(p))
    if len(p) > 2:
        into, out = chords[:-1], chords[1:]
        cos_alpha = np.sum(-into * out, axis=1) / (length[:-1] * length[1:])
        alpha = np.arccos(np.clip(cos_alpha, -1.0, 1.0))
        with np.errstate(divide="ignore", over="ignore"):
            turn = np.sqrt(k * a * r * np.tan(alpha / 2.0))
        turn = np.where(alpha >= np.pi - 1e-12, np.inf, turn)
        node[1:-1] = np.minimum(np.minimum(v[:-1], v[1:]), turn)
    # What acceleration allows: forward from the start, backward from the end.
    for i in range(len(length)):
        node[i + 1] = min(node[i + 1], np.sqrt(node[i] ** 2 + 2.0 * a * length[i]))
    for i in range(len(length) - 1, -1, -1):
        node[i] = min(node[i], np.sqrt(node[i + 1] ** 2 + 2.0 * a * length[i]))
    total = 0.0
    for i, (s, cap) in enumerate(zip(length, v, strict=True)):
        u, w = node[i], node[i + 1]
        peak = min(cap, np.sqrt((2.0 * a * s + u * u + w * w) / 2.0))
        ramps = (peak * peak - u * u) / (2.0 * a) + (peak * peak - w * w) / (2.0 * a)
        total += (peak - u) / a + (peak - w) / a + max(s - ramps, 0.0) / peak
    return float(total)
