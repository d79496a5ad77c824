"""QGroundControl missions: the ``.plan`` (JSON) and ``QGC WPL 110`` text formats, read and written.

The formats are re-implemented from their public descriptions. Waypoints are local ENU metres about an
explicit geodetic origin, ``z`` relative to home (see :mod:`tofly.io.geodesy` for the frames and the
exact conversion). QGC ``.plan`` stores ``[lat, lon]`` pairs (not GeoJSON's ``lon, lat``). The survey
polygon of a ``.plan`` is read by :meth:`tofly.survey.Region.from_qgc_plan`.

Every writer validates its input and builds the whole text first, then writes it atomically
(:func:`tofly.io.files.write_atomic`): a failed write leaves no file behind.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import (
    finite_float,
    finite_rows,
    is_integer,
    non_negative_float,
    parse_json,
    positive_float,
    show,
)
from ..errors import InvalidInputError
from ..survey.camera import Camera
from .files import PathLike, read_text, write_atomic
from .geodesy import check_origin, enu_to_latlon, latlon_at_height, latlon_to_enu

__all__ = ["SurveySpec", "read_qgc_plan", "read_wpl", "write_qgc_plan", "write_wpl"]

#: MAV_CMD_NAV_WAYPOINT.
_CMD_WAYPOINT = 16
#: MAV_FRAME_GLOBAL (AMSL altitude) and MAV_FRAME_GLOBAL_RELATIVE_ALT.
_FRAME_GLOBAL = 0
_FRAME_RELATIVE = 3
#: QGC firmwareType 12 = PX4, vehicleType 2 = quadrotor.
_FIRMWARE_PX4 = 12
_VEHICLE_QUADROTOR = 2
_WPL_HEADER = "QGC WPL 110"


# --------------------------------------------------------------------------------------------------
# QGC .plan
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SurveySpec:
    """The survey settings written into a QGC ``.plan`` ``ComplexItem`` (``complexItemType "survey"``).

    Parameters
    ----------
    polygon_enu : (K, 2) array_like
        Survey area in local ENU metres about the plan's origin, ``K >= 3`` vertices (open ring).
        Stored as a tuple of ``(x, y)`` tuples.
    camera : Camera
        The survey camera (QGC ``CameraCalc``).
    distance_to_surface : float
        Distance to the surface, m (QGC ``DistanceToSurface``, > 0).
    front_overlap, side_overlap : float
        Frontal and side overlaps, percent in [0, 100).
    angle_deg : float
        Grid angle, degrees; 0 = north-south transects, positive clockwise (QGC ``angle``).
    entry_location : int
        Start corner (QGC ``entryLocation``, >= 0).
    turnaround_distance : float, default 10.0
        Turnaround distance, m (QGC ``TurnAroundDistance``, >= 0).

    Raises
    ------
    InvalidInputError
        If a field is malformed (shape, NaN, out-of-range overlap, negative distance).
    """

    polygon_enu: Any
    camera: Camera
    distance_to_surface: float
    front_overlap: float
    side_overlap: float
    angle_deg: float
    entry_location: int
    turnaround_distance: float = 10.0

    def __post_init__(self) -> None:
        poly = finite_rows(self.polygon_enu, "polygon_enu", (None, 2), min_rows=3)
        object.__setattr__(self, "polygon_enu", tuple((float(x), float(y)) for x, y in poly))
        if not isinstance(self.camera, Camera):
            raise InvalidInputError(f"camera must be a tofly.survey.Camera, got {type(self.camera).__name__}")
        d = positive_float("distance_to_surface", self.distance_to_surface)
        object.__setattr__(self, "distance_to_surface", d)
        # Camera validates the overlaps (percent in [0, 100)).
        self.camera.lane_spacing(d, self.side_overlap)
        self.camera.trigger_distance(d, self.front_overlap)
        object.__setattr__(self, "front_overlap", float(self.front_overlap))
        object.__setattr__(self, "side_overlap", float(self.side_overlap))
        object.__setattr__(self, "angle_deg", finite_float("angle_deg", self.angle_deg))
        entry = self.entry_location
        if not is_integer(entry) or entry < 0:
            raise InvalidInputError(f"entry_location must be a non-negative integer, got {show(entry)}")
        object.__setattr__(self, "entry_location", int(entry))
        turn = non_negative_float("turnaround_distance", self.turnaround_distance)
        object.__setattr__(self, "turnaround_distance", turn)


def _simple_items(
    points: np.ndarray, lat: np.ndarray, lon: np.ndarray, first_jump_id: int
) -> list[dict[str, Any]]:
    items = []
    for k, (p, la, lo) in enumerate(zip(points, lat, lon, strict=True)):
        z = float(p[2])
        items.append(
            {
                "AMSLAltAboveTerrain": None,
                "Altitude": z,
                "AltitudeMode": 1,
                "autoContinue": True,
                "command": _CMD_WAYPOINT,
                "doJumpId": first_jump_id + k,
                "frame": _FRAME_RELATIVE,
                "params": [0, 0, 0, None, float(la), float(lo), z],
                "type": "SimpleItem",
            }
        )
    return items


def _survey_item(
    spec: SurveySpec, items: list[dict[str, Any]], lat: np.ndarray, lon: np.ndarray, origin: tuple
) -> dict[str, Any]:
    poly = np.asarray(spec.polygon_enu, dtype=float)
    # The polygon lies at the origin's altitude, as Region.from_qgc_plan reads it.
    plat, plon = latlon_at_height(poly[:, 0], poly[:, 1], np.full(len(poly), origin[2]), origin,
                                   "survey polygon vertex")
    cam = spec.camera
    d = spec.distance_to_surface
    side, frontal = cam.footprint(d)
    return {
        "type": "ComplexItem",
        "complexItemType": "survey",
        "version": 5,
        "angle": spec.angle_deg,
        "entryLocation": spec.entry_location,
        "flyAlternateTransects": False,
        "splitConcavePolygons": False,
        "polygon": [[float(a), float(b)] for a, b in zip(plat, plon, strict=True)],
        "TransectStyleComplexItem": {
            "version": 2,
            "TurnAroundDistance": spec.turnaround_distance,
            "CameraTriggerInTurnAround": True,
            "HoverAndCapture": False,
            "Refly90Degrees": False,
            "CameraShots": len(items),
            "VisualTransectPoints": [[float(a), float(b)] for a, b in zip(lat, lon, strict=True)],
            "Items": items,
            "CameraCalc": {
                "version": 2,
                "CameraName": cam.name or "Custom Camera",
                "DistanceMode": 1,
                "DistanceToSurface": d,
                # QGC stores the footprint reduced by the overlap: the trigger distance and the
                # lane spacing (its golden vector: 272.4 and 409.2).
                "AdjustedFootprintFrontal": cam.trigger_distance(d, spec.front_overlap),
                "AdjustedFootprintSide": cam.lane_spacing(d, spec.side_overlap),
                "ValueSetIsDistance": True,
                "ImageDensity": cam.gsd_cm_per_px(d),
                "FrontalOverlap": spec.front_overlap,
                "SideOverlap": spec.side_overlap,
                "SensorWidth": cam.sensor_width_mm,
                "SensorHeight": cam.sensor_height_mm,
                "ImageWidth": cam.image_width_px,
                "ImageHeight": cam.image_height_px,
                "FocalLength": cam.focal_length_mm,
                "Landscape": cam.landscape,
                "FixedOrientation": False,
                "MinTriggerInterval": cam.min_trigger_interval_s,
            },
        },
    }


def write_qgc_plan(
    path: PathLike | None,
    waypoints_enu: Any,
    origin: Sequence[float],
    *,
    cruise_speed: float,
    hover_speed: float | None = None,
    survey: SurveySpec | None = None,
) -> dict[str, Any]:
    """Build a QGroundControl ``.plan`` (JSON) for PX4 multirotors, and write it if ``path`` is given.

    Parameters
    ----------
    path : str, os.PathLike or None
        Output file; None only builds the plan. Written atomically.
    waypoints_enu : (N, 3) array_like
        Waypoints: ``x`` east, ``y`` north (ENU, m) and ``z`` altitude relative to home (m); see the
        module docstring. ``N >= 1``.
    origin : (lat, lon, alt_amsl)
        Geodetic origin and home, degrees and metres AMSL (``plannedHomePosition``).
    cruise_speed : float
        ``mission.cruiseSpeed``, m/s (> 0).
    hover_speed : float, optional
        ``mission.hoverSpeed``, m/s (> 0); default ``cruise_speed``.
    survey : SurveySpec, optional
        If given, the waypoints are written as the expanded ``Items`` of one survey ``ComplexItem``
        instead of bare ``SimpleItem`` s.

    Returns
    -------
    dict
        The plan object (what is written as JSON).

    Raises
    ------
    InvalidInputError
        On wrong shapes, NaN or inf, latitude/longitude out of range, non-positive speeds or a
        ``survey`` that is not a :class:`SurveySpec`. No file is written then.
    """
    points = finite_rows(waypoints_enu, "waypoints_enu", (None, 3))
    o = check_origin(origin)
    cruise = positive_float("cruise_speed", cruise_speed)
    hover = cruise if hover_speed is None else positive_float("hover_speed", hover_speed)
    if survey is not None and not isinstance(survey, SurveySpec):
        raise InvalidInputError(f"survey must be a SurveySpec, got {type(survey).__name__}")
    lat, lon = enu_to_latlon(points, o)
    simple = _simple_items(points, lat, lon, first_jump_id=1)
    items = simple if survey is None else [_survey_item(survey, simple, lat, lon, o)]
    plan = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "tofly",
        "mission": {
            "version": 2,
            "firmwareType": _FIRMWARE_PX4,
            "vehicleType": _VEHICLE_QUADROTOR,
            "cruiseSpeed": cruise,
            "hoverSpeed": hover,
            "plannedHomePosition": [o[0], o[1], o[2]],
            "items": items,
        },
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
    }
    if path is not None:
        try:
            text = json.dumps(plan, indent=4, allow_nan=False) + "\n"
        except ValueError as exc:  # pragma: no cover - inputs are validated finite
            raise InvalidInputError(f"plan is not valid JSON: {exc}") from exc
        write_atomic(path, text)
    return plan


def _load_plan(source: Any) -> dict[str, Any]:
    """The plan object of a dict, JSON text (starting with ``{``) or a path; InvalidInputError if it
    is not a QGC plan."""
    obj: Any = source
    if isinstance(source, str) and source.lstrip("\ufeff \t\r\n").startswith("{"):
        obj = parse_json(source, "QGC plan")
    elif isinstance(source, (str, os.PathLike)):
        obj = parse_json(read_text(source, "QGC plan"), "QGC plan")
    elif not isinstance(source, dict):
        raise InvalidInputError(f"expected a QGC plan dict, JSON text or path, got {type(source).__name__}")
    if not isinstance(obj, dict) or obj.get("fileType") != "Plan":
        raise InvalidInputError('not a QGC plan: top level needs "fileType": "Plan"')
    return obj


def _item_point(item: dict[str, Any], home_alt: float) -> tuple[float, float, float] | None:
    """``(lat, lon, z_rel)`` of a waypoint ``SimpleItem``, or None for another command."""
    if item.get("command") != _CMD_WAYPOINT:
        return None
    params = item.get("params")
    if not isinstance(params, list) or len(params) != 7:
        raise InvalidInputError(f"SimpleItem params must be a list of 7 values, got {show(params)}")
    lat = finite_float("waypoint latitude", params[4])
    lon = finite_float("waypoint longitude", params[5])
    alt = finite_float("waypoint altitude", params[6])
    frame = item.get("frame")
    if frame == _FRAME_RELATIVE:
        return lat, lon, alt
    if frame == _FRAME_GLOBAL:
        return lat, lon, alt - home_alt
    raise InvalidInputError(
        f"unsupported waypoint frame {show(frame)} (supported: 0 AMSL, 3 relative to home)"
    )


def read_qgc_plan(source: Any) -> tuple[np.ndarray, tuple[float, float, float]]:
    """Read the waypoints of a QGroundControl ``.plan``.

    Waypoint ``SimpleItem`` s (command 16) are read in order, including the expanded ``Items`` of
    complex items such as surveys; other commands (takeoff, RTL, camera) are skipped.

    Parameters
    ----------
    source : dict, str or os.PathLike
        The plan object, its JSON text (a string starting with ``{``) or a path to it.

    Returns
    -------
    waypoints_enu : (N, 3) ndarray
        ``x`` east, ``y`` north (ENU, m) and ``z`` altitude relative to home, about the
        ``plannedHomePosition``.
    origin : (lat, lon, alt_amsl)
        The ``plannedHomePosition``.

    Raises
    ------
    InvalidInputError
        If the input is not a QGC plan, is malformed, has an unsupported waypoint frame, a complex
        item without expanded ``Items``, or no waypoint.
    """
    obj = _load_plan(source)
    mission = obj.get("mission")
    if not isinstance(mission, dict):
        raise InvalidInputError("QGC plan has no mission object")
    o = check_origin(mission.get("plannedHomePosition"))
    items = mission.get("items")
    if not isinstance(items, list):
        raise InvalidInputError("QGC plan has no mission.items list")

    rows: list[tuple[float, float, float]] = []

    def visit(item: Any) -> None:
        if not isinstance(item, dict):
            raise InvalidInputError(f"mission item must be an object, got {show(item)}")
        kind = item.get("type")
        if kind == "SimpleItem":
            row = _item_point(item, o[2])
            if row is not None:
                rows.append(row)
        elif kind == "ComplexItem":
            transect = item.get("TransectStyleComplexItem")
            sub = transect.get("Items") if isinstance(transect, dict) else None
            if not isinstance(sub, list):
                name = item.get("complexItemType")
                raise InvalidInputError(f"complex item {show(name)} has no TransectStyleComplexItem.Items")
            for s in sub:
                visit(s)
        else:
            raise InvalidInputError(f"unknown mission item type {show(kind)}")

    for item in items:
        visit(item)
    if not rows:
        raise InvalidInputError("QGC plan has no waypoint (command 16)")
    arr = np.array(rows, dtype=float)
    return latlon_to_enu(arr[:, 0], arr[:, 1], arr[:, 2], o), o


# --------------------------------------------------------------------------------------------------
# QGC WPL 110
# --------------------------------------------------------------------------------------------------


def _wpl_line(seq: int, current: int, frame: int, lat: float, lon: float, alt: float) -> str:
    fields = [str(seq), str(current), str(frame), str(_CMD_WAYPOINT), "0", "0", "0", "0"]
    fields += [f"{lat:.17g}", f"{lon:.17g}", f"{alt:.17g}", "1"]
    return "\t".join(fields)


def write_wpl(path: PathLike | None, waypoints_enu: Any, origin: Sequence[float]) -> str:
    """Build a ``QGC WPL 110`` mission (Mission Planner, mavros), and write it if ``path`` is given.

    The first line is the header; then one tab-separated item per line,
    ``seq current frame command p1 p2 p3 p4 lat lon alt autocontinue``. Item 0 is the home
    (``current 1``, frame 0 = AMSL altitude); the waypoints follow with frame 3 (altitude relative to
    home) and command 16. Numbers are written with 17 significant digits so they read back exactly.

    Parameters
    ----------
    path : str, os.PathLike or None
        Output file; None only builds the text. Written atomically.
    waypoints_enu : (N, 3) array_like
        ``x`` east, ``y`` north (ENU, m), ``z`` altitude relative to home (m); ``N >= 1``.
    origin : (lat, lon, alt_amsl)
        Geodetic origin and home.

    Returns
    -------
    str
        The file text.

    Raises
    ------
    InvalidInputError
        On wrong shapes, NaN or inf, or latitude/longitude out of range. No file is written then.
    """
    points = finite_rows(waypoints_enu, "waypoints_enu", (None, 3))
    o = check_origin(origin)
    lat, lon = enu_to_latlon(points, o)
    lines = [_WPL_HEADER, _wpl_line(0, 1, _FRAME_GLOBAL, o[0], o[1], o[2])]
    for k, (p, la, lo) in enumerate(zip(points, lat, lon, strict=True), start=1):
        lines.append(_wpl_line(k, 0, _FRAME_RELATIVE, float(la), float(lo), float(p[2])))
    text = "\n".join(lines) + "\n"
    if path is not None:
        write_atomic(path, text)
    return text


def read_wpl(source: PathLike) -> tuple[np.ndarray, tuple[float, float, float]]:
    """Read a ``QGC WPL 110`` mission.

    Item 0 is the home and gives the origin. Waypoints (command 16) in frame 3 (relative to home) or
    frame 0 (AMSL) are read; other commands are skipped.

    Parameters
    ----------
    source : str or os.PathLike
        The file text (a string starting with ``QGC WPL``) or a path to it.

    Returns
    -------
    waypoints_enu : (N, 3) ndarray
        ``x`` east, ``y`` north (ENU, m), ``z`` altitude relative to home.
    origin : (lat, lon, alt_amsl)
        The home item.

    Raises
    ------
    InvalidInputError
        If the header is not ``QGC WPL 110``, a line is malformed, a waypoint frame is unsupported or
        there is no waypoint.
    """
    if isinstance(source, str) and source.startswith("QGC WPL"):
        text = source
    elif isinstance(source, (str, os.PathLike)):
        text = read_text(source, "WPL")
    else:
        raise InvalidInputError(f"expected WPL text or a path, got {type(source).__name__}")
    lines = [(k, ln) for k, ln in enumerate(text.splitlines(), start=1) if ln.strip()]
    if not lines or lines[0][1].strip() != _WPL_HEADER:
        raise InvalidInputError(f"not a WPL file: the first line must be {_WPL_HEADER!r}")
    parsed = []
    for k, ln in lines[1:]:
        fields = ln.split()
        if len(fields) != 12:
            raise InvalidInputError(f"WPL line {k} needs 12 fields, got {len(fields)}: {show(ln)}")
        try:
            ints = [int(fields[i]) for i in (0, 1, 2, 3)]
            lat, lon, alt = (float(fields[i]) for i in (8, 9, 10))
        except ValueError:
            raise InvalidInputError(
                f"WPL line {k}: fields 1-4 must be integers and 9-11 numbers: {show(ln)}"
            ) from None
        parsed.append((ints, lat, lon, alt))
    if not parsed or parsed[0][0][0] != 0:
        raise InvalidInputError("WPL file has no home item (seq 0)")
    _, hlat, hlon, halt = parsed[0]
    o = check_origin((hlat, hlon, halt))
    rows = []
    for (_seq, _cur, frame, command), lat, lon, alt in parsed[1:]:
        if command != _CMD_WAYPOINT:
            continue
        finite_float("waypoint altitude", alt)
        if frame == _FRAME_RELATIVE:
            rows.append((lat, lon, alt))
        elif frame == _FRAME_GLOBAL:
            rows.append((lat, lon, alt - o[2]))
        else:
            raise InvalidInputError(f"unsupported WPL waypoint frame {frame} (supported: 0, 3)")
    if not rows:
        raise InvalidInputError("WPL file has no waypoint (command 16)")
    arr = np.array(rows, dtype=float)
    return latlon_to_enu(arr[:, 0], arr[:, 1], arr[:, 2], o), o
