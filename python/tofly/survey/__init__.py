"""Survey planning: camera geometry (QGC ``CameraCalc`` semantics), regions and capture patterns.

- :class:`Camera`: GSD, distance to surface, footprint, lane spacing, trigger distance;
  :func:`blur_speed_cap` and :func:`trigger_speed_cap` for the speed caps at capture points;
- :class:`Region`: a validated polygon in local ENU metres, from ENU, GeoJSON, KML or a QGC ``.plan``;
- :func:`lawnmower`: zig-zag capture points over a region; :func:`spiral`: inward offset laps;
  :func:`layers`: stacked lawnmower layers; :func:`orbit`: a circle around a point of interest;
  :func:`facade`: a vertical wall scan;
- :func:`plan_survey`: all of it and :func:`tofly.plan`, a :class:`SurveyPlan` (``tofly survey``'s
  library half); :func:`mission_actions`: the camera-trigger and speed items a mission carries
  (:class:`MissionActions`); :func:`zigzag`: the paper's survey grid of waypoints.

The survey's quality figures are :func:`tofly.analysis.survey_quality`.
"""

from __future__ import annotations

from .camera import CAMERAS, Camera, blur_speed_cap, trigger_speed_cap
from .mission import (
    PATTERNS,
    MissionActions,
    SurveyPlan,
    camera_actions,
    mission_actions,
    plan_survey,
    transects,
    zigzag,
)
from .patterns import MAX_CAPTURE_POINTS, facade, lawnmower, layers, orbit, spiral
from .regions import Region

__all__ = [
    "CAMERAS",
    "PATTERNS",
    "Camera",
    "SurveyPlan",
    "MissionActions",
    "mission_actions",
    "camera_actions",
    "transects",
    "plan_survey",
    "zigzag",
    "blur_speed_cap",
    "trigger_speed_cap",
    "Region",
    "lawnmower",
    "spiral",
    "orbit",
    "layers",
    "facade",
    "MAX_CAPTURE_POINTS",
]
