"""How good is a planned survey flight: time against QGC's estimate, excursions, speed caps.

An analysis of a stage's output (a :class:`~tofly.trajectory.Flight`) against its input (a region):
:func:`survey_quality` takes any flight, tofly's plans and the minimum-snap baseline alike, and any
region with a shapely ``geometry`` (a :class:`tofly.survey.Region`).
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

__all__ = ["Area", "SurveyQuality", "survey_quality"]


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
