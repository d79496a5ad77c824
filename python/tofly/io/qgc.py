"""QGroundControl missions: the ``.plan`` (JSON) and ``QGC WPL 110`` text formats, read and written.

The formats are re-implemented from their public descriptions and from what QGroundControl's
loaders check (the QGC source file and function of each rule is named where it is followed).
Waypoints are local ENU metres about an explicit geodetic origin, ``z`` relative to home (see
:mod:`tofly.io.geodesy` for the frames and the exact conversion). QGC ``.plan`` stores ``[lat, lon]``
pairs (not GeoJSON's ``lon, lat``). The survey polygon of a ``.plan`` is read by
:meth:`tofly.survey.Region.from_qgc_plan`.

Writing. Given :class:`tofly.survey.mission.MissionActions`, the writers put the survey's camera items
(MAV_CMD_DO_SET_CAM_TRIGG_DIST, 206) and speed items (MAV_CMD_DO_CHANGE_SPEED, 178) after the
waypoints they apply from, in both formats; :mod:`tofly.survey.mission` says why those items. Their
parameters are QGC's: ``[distance, 0, 1, 0, 0, 0, 0]`` (``TransectStyleComplexItem::
_appendCameraTriggerDistance``: no shutter integration, one image at once) and ``[1, speed, -1, 0, 0,
0, 0]`` (``SpeedSection::appendSectionItems``: ground speed for a multirotor, throttle unchanged), in
MAV_FRAME_MISSION. Every item is numbered (``doJumpId``) from 1 in mission order, as
``MissionItem::save`` writes its sequence number.

Reading. QGC uploads a waypoint's ``frame`` and ``params`` (``MissionItem::save``); its
``AltitudeMode`` is QGC's editing state (``SimpleMissionItem::save``, ``_altitudeFrameChanged``). So
the altitude comes from the frame and param 7: relative to home (3, 6), AMSL (0, 5), or above the
terrain (10, 11). A QGC plan saved before its terrain data arrived has terrain-calculated items
(AltitudeMode 3) with param 7 null; there the reader takes ``AMSLAltAboveTerrain`` if QGC stored
it, else the item's ``Altitude`` above the terrain. An altitude above the terrain is read as a height
above home, i.e. over terrain at home's altitude: tofly has no terrain data, and the flight it plans
then keeps that height over flat ground. The reader warns (``UserWarning``) naming those items; an
item whose altitude cannot be found at all is an InvalidInputError naming it.

Every writer validates its input and builds the whole text first, then writes it atomically
(:func:`tofly.io.files.write_atomic`): a failed write leaves no file behind.
"""

from __future__ import annotations

import json
import os
import warnings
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
from ..survey.mission import MissionActions, camera_actions
from .files import PathLike, read_text, write_atomic
from .geodesy import check_origin, enu_to_latlon, latlon_at_height, latlon_to_enu

__all__ = ["SurveySpec", "read_qgc_plan", "read_wpl", "write_qgc_plan", "write_wpl"]

#: MAV_CMD_NAV_WAYPOINT, MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_DO_SET_CAM_TRIGG_DIST.
_CMD_WAYPOINT = 16
_CMD_CHANGE_SPEED = 178
_CMD_CAM_TRIGG_DIST = 206
#: MAV_FRAME_GLOBAL (AMSL altitude), MAV_FRAME_MISSION (a command without a position),
#: MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_GLOBAL_TERRAIN_ALT, and their deprecated _INT twins
#: (5, 6, 11), which store the same altitudes.
_FRAME_GLOBAL = 0
_FRAME_MISSION = 2
_FRAME_RELATIVE = 3
_FRAME_TERRAIN = 10
_AMSL_FRAMES = (0, 5)
_RELATIVE_FRAMES = (3, 6)
_TERRAIN_FRAMES = (10, 11)
#: QGC's altitude modes (``QGroundControlQmlGlobal::AltMode``, saved as a SimpleItem's
#: ``AltitudeMode``): 1 relative to home, 2 AMSL, 3 calculated above terrain (frame 0, param 7 the AMSL
#: altitude QGC computed from terrain data, null until it had them), 4 terrain frame (frame 10).
_MODE_RELATIVE = 1
_MODE_CALC_ABOVE_TERRAIN = 3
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
        Survey area in local ENU metres about the plan's origin, ``K >= 3`` vertices (open ring),
        written in the order given (so that it reads back with
        :meth:`tofly.survey.Region.from_qgc_plan` to the same vertices). QGC keeps survey polygons
        clockwise (``QGCMapPolygon::verifyClockwiseWinding``); ``tofly survey`` gives them so.
        Stored as a tuple of ``(x, y)`` tuples.
    camera : Camera
        The survey camera (QGC ``CameraCalc``); one without a name is QGC's ``"Custom Camera"``
        (``CameraCalc::canonicalCustomCameraName``).
    distance_to_surface : float
        Distance to the surface, m (QGC ``DistanceToSurface``, > 0).
    front_overlap, side_overlap : float
        Frontal and side overlaps, percent in [0, 100).
    angle_deg : float
        Grid angle, degrees; 0 = north-south transects, positive clockwise (QGC ``angle``).
    entry_location : int
        Start corner (QGC ``entryLocation``, >= 0).
    turnaround_distance : float, default 0.0
        QGC ``TurnAroundDistance``, m. Only 0 is allowed: the written ``Items`` fly no turnaround
        (tofly's flight turns at the transect ends), and what is written must be what is flown.
    value_set_is_distance : bool, default True
        QGC ``ValueSetIsDistance``: True when the survey was set by its distance to the surface, False
        when by its GSD (``ImageDensity``), from which QGC then derives the distance
        (``CameraCalc::_recalcTriggerDistance``).

    Raises
    ------
    InvalidInputError
        If a field is malformed (shape, NaN, out-of-range overlap, negative distance, a turnaround).
    """

    polygon_enu: Any
    camera: Camera
    distance_to_surface: float
    front_overlap: float
    side_overlap: float
    angle_deg: float
    entry_location: int
    turnaround_distance: float = 0.0
    value_set_is_distance: bool = True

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
        if turn != 0.0:
            raise InvalidInputError(
                f"turnaround_distance must be 0, got {show(turn)}: the survey's Items fly no turnaround, "
                "and QGC would show one that is not flown"
            )
        object.__setattr__(self, "turnaround_distance", turn)
        if not isinstance(self.value_set_is_distance, (bool, np.bool_)):
            raise InvalidInputError(
                f"value_set_is_distance must be True or False, got {show(self.value_set_is_distance)}"
            )
        object.__setattr__(self, "value_set_is_distance", bool(self.value_set_is_distance))


def _command_params(command: int, value: float) -> list[float]:
    """QGC's parameters of a camera-trigger or speed item (see the module docstring)."""
    if command == _CMD_CAM_TRIGG_DIST:
        return [value, 0, 1, 0, 0, 0, 0]
    return [1, value, -1, 0, 0, 0, 0]


def _commands_after(actions: MissionActions | None, n: int) -> dict[int, list[tuple[int, float]]]:
    """``waypoint index -> [(command, value), ...]``: the items that follow each waypoint, camera
    first, then speed."""
    after: dict[int, list[tuple[int, float]]] = {}
    if actions is None:
        return after
    if not isinstance(actions, MissionActions):
        raise InvalidInputError(
            f"actions must be a tofly.survey.mission.MissionActions, got {type(actions).__name__}"
        )
    items = [(k, _CMD_CAM_TRIGG_DIST, d) for k, d in actions.camera_items]
    items += [(k, _CMD_CHANGE_SPEED, v) for k, v in actions.speeds]
    for k, command, value in items:
        if not (is_integer(k) and 0 <= k < n):
            raise InvalidInputError(f"mission actions refer to waypoint {show(k)} of {n}")
        ok = value >= 0 if command == _CMD_CAM_TRIGG_DIST else value > 0
        if not (np.isfinite(value) and ok):
            raise InvalidInputError(f"mission actions: bad value {show(value)} for command {command}")
        after.setdefault(int(k), []).append((command, float(value)))
    return after


def _mission_items(
    points: np.ndarray, lat: np.ndarray, lon: np.ndarray, actions: MissionActions | None, *, simple: bool
) -> list[dict[str, Any]]:
    """The mission items in order, ``doJumpId`` from 1. ``simple``: top-level ``SimpleItem`` s, whose
    waypoints carry QGC's altitude keys (``SimpleMissionItem::save``); else the ``Items`` of a complex
    item, which are bare ``MissionItem::save`` objects."""
    after = _commands_after(actions, len(points))
    items: list[dict[str, Any]] = []

    def add(command: int, frame: int, params: list[Any], extra: dict[str, Any]) -> None:
        item = {"autoContinue": True, "command": command, "doJumpId": len(items) + 1, "frame": frame,
                "params": params, "type": "SimpleItem"}
        items.append({**extra, **item})

    for k, (p, la, lo) in enumerate(zip(points, lat, lon, strict=True)):
        z = float(p[2])
        # AltitudeMode 1 is QGC's "relative" (QGroundControlQmlGlobal::AltMode), stored in frame 3.
        extra = {"AMSLAltAboveTerrain": None, "Altitude": z, "AltitudeMode": _MODE_RELATIVE} if simple else {}
        add(_CMD_WAYPOINT, _FRAME_RELATIVE, [0, 0, 0, None, float(la), float(lo), z], extra)
        for command, value in after.get(k, []):
            add(command, _FRAME_MISSION, _command_params(command, value), {})
    return items


def _survey_item(
    spec: SurveySpec,
    items: list[dict[str, Any]],
    actions: MissionActions,
    lat: np.ndarray,
    lon: np.ndarray,
    origin: tuple,
) -> dict[str, Any]:
    poly = np.asarray(spec.polygon_enu, dtype=float)
    # The polygon lies at the origin's altitude, as Region.from_qgc_plan reads it.
    plat, plon = latlon_at_height(poly[:, 0], poly[:, 1], np.full(len(poly), origin[2]), origin,
                                   "survey polygon vertex")
    cam = spec.camera
    d = spec.distance_to_surface
    ends = actions.transect_ends()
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
            # Off: the camera is switched on and off around each transect, as QGC's survey does
            # without images in the turnarounds (TransectStyleComplexItem::_buildAndAppendMissionItems).
            "CameraTriggerInTurnAround": False,
            "HoverAndCapture": False,
            "Refly90Degrees": False,
            "CameraShots": actions.shots,
            # QGC lists the transects' ends here (TransectStyleComplexItem::_rebuildTransects), not
            # every shot; it measures the survey's length along them (_recalcComplexDistance).
            "VisualTransectPoints": [[float(lat[i]), float(lon[i])] for i in ends],
            "Items": items,
            "CameraCalc": {
                "version": 2,
                "CameraName": cam.name or "Custom Camera",
                "DistanceMode": _MODE_RELATIVE,
                "DistanceToSurface": d,
                # QGC stores the footprint reduced by the overlap: the trigger distance and the
                # lane spacing (its golden vector: 272.4 and 409.2).
                "AdjustedFootprintFrontal": cam.trigger_distance(d, spec.front_overlap),
                "AdjustedFootprintSide": cam.lane_spacing(d, spec.side_overlap),
                "ValueSetIsDistance": spec.value_set_is_distance,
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
    actions: MissionActions | None = None,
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
        ``mission.hoverSpeed``, m/s (> 0); default ``cruise_speed``. QGC's time estimate of a
        multirotor mission is its length at this speed (``MissionController::_recalcMissionFlightStatus``).
    survey : SurveySpec, optional
        If given, the waypoints are written as the expanded ``Items`` of one survey ``ComplexItem``
        instead of bare ``SimpleItem`` s, and they trigger the camera (with ``actions``, or else
        along the transects of :func:`tofly.survey.mission.camera_actions`).
    actions : MissionActions, optional
        The camera and speed items (:func:`tofly.survey.mission.mission_actions`).

    Returns
    -------
    dict
        The plan object (what is written as JSON).

    Raises
    ------
    InvalidInputError
        On wrong shapes, NaN or inf, latitude/longitude out of range, non-positive speeds, a
        ``survey`` that is not a :class:`SurveySpec` or ``actions`` that do not fit the waypoints. No
        file is written then.
    """
    points = finite_rows(waypoints_enu, "waypoints_enu", (None, 3))
    o = check_origin(origin)
    cruise = positive_float("cruise_speed", cruise_speed)
    hover = cruise if hover_speed is None else positive_float("hover_speed", hover_speed)
    if survey is not None and not isinstance(survey, SurveySpec):
        raise InvalidInputError(f"survey must be a SurveySpec, got {type(survey).__name__}")
    if survey is not None and actions is None:
        actions = camera_actions(points)
    lat, lon = enu_to_latlon(points, o)
    if survey is None:
        items = _mission_items(points, lat, lon, actions, simple=True)
    else:
        assert actions is not None
        inner = _mission_items(points, lat, lon, actions, simple=False)
        items = [_survey_item(survey, inner, actions, lat, lon, o)]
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


def _altitude(value: Any) -> float | None:
    """A JSON altitude as a float, NaN if not a finite number, or None for null (QGC's NaN:
    ``JsonHelper::possibleNaNJsonValue``)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        return float("nan")
    return float(value)


def _item_point(
    item: dict[str, Any], home_alt: float, where: str, above_terrain: list[str]
) -> tuple[float, float, float] | None:
    """``(lat, lon, z_rel)`` of a waypoint item (command 16), or None for another command.

    The rules are the module docstring's "Reading"; ``where`` names the item in errors, and items read
    above the terrain are added to ``above_terrain``.
    """
    if item.get("command") != _CMD_WAYPOINT:
        return None
    params = item.get("params")
    # MissionItem::load: "params" must hold 7 values.
    if not isinstance(params, list) or len(params) != 7:
        raise InvalidInputError(f"{where}: SimpleItem params must be a list of 7 values, got {show(params)}")
    lat = finite_float(f"{where}: waypoint latitude", params[4])
    lon = finite_float(f"{where}: waypoint longitude", params[5])
    frame = item.get("frame")
    alt = _altitude(params[6])
    if alt is not None and not np.isfinite(alt):
        raise InvalidInputError(
            f"{where}: waypoint altitude (param 7) must be a number, got {show(params[6])}"
        )
    mode = item.get("AltitudeMode")
    if alt is None and mode == _MODE_CALC_ABOVE_TERRAIN and frame in _AMSL_FRAMES:
        # Terrain-calculated altitude before QGC had terrain data: param 7 is null
        # (SimpleMissionItem::_altitudeFrameChanged clears it; _terrainAltChanged fills it in).
        amsl = _altitude(item.get("AMSLAltAboveTerrain"))
        if amsl is not None and np.isfinite(amsl):
            return lat, lon, amsl - home_alt
        above = _altitude(item.get("Altitude"))
        if above is None or not np.isfinite(above):
            raise InvalidInputError(
                f"{where}: a terrain-calculated altitude (AltitudeMode 3) with neither param 7, "
                "AMSLAltAboveTerrain nor Altitude: its altitude cannot be determined"
            )
        above_terrain.append(where)
        return lat, lon, above
    if alt is None:
        raise InvalidInputError(
            f"{where}: waypoint altitude (param 7) is null and AltitudeMode {show(mode)} gives no other "
            "(only a terrain-calculated item, AltitudeMode 3, may lack it)"
        )
    if frame in _RELATIVE_FRAMES:
        return lat, lon, alt
    if frame in _AMSL_FRAMES:
        return lat, lon, alt - home_alt
    if frame in _TERRAIN_FRAMES:
        above_terrain.append(where)
        return lat, lon, alt
    raise InvalidInputError(
        f"{where}: unsupported waypoint frame {show(frame)} (supported: 0/5 AMSL, 3/6 relative to home, "
        "10/11 above terrain)"
    )


def _warn_above_terrain(above_terrain: list[str], what: str) -> None:
    if above_terrain:
        first = ", ".join(above_terrain[:3]) + (", ..." if len(above_terrain) > 3 else "")
        warnings.warn(
            f"{what}: {len(above_terrain)} waypoint(s) give their altitude above the terrain ({first}); "
            "without terrain data they are read as heights above home (terrain at home's altitude)",
            UserWarning,
            stacklevel=3,
        )


def read_qgc_plan(source: Any) -> tuple[np.ndarray, tuple[float, float, float]]:
    """Read the waypoints of a QGroundControl ``.plan``.

    Waypoint items (command 16) are read in order, including the expanded ``Items`` of complex items
    such as surveys; other commands (takeoff, RTL, camera, speed) are skipped. Every altitude mode
    QGC writes is read (module docstring, "Reading").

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
        If the input is not a QGC plan, is malformed, has an unsupported waypoint frame or an altitude
        that cannot be determined (the message names the item), a complex item without expanded
        ``Items``, or no waypoint.

    Warns
    -----
    UserWarning
        If some waypoints give their altitude above the terrain (read as above home).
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
    above_terrain: list[str] = []

    def visit(item: Any, where: str) -> None:
        if not isinstance(item, dict):
            raise InvalidInputError(f"{where} must be an object, got {show(item)}")
        kind = item.get("type")
        if isinstance(item.get("doJumpId"), int) and not isinstance(item.get("doJumpId"), bool):
            where = f"{where} (doJumpId {item['doJumpId']})"
        if kind == "SimpleItem":
            row = _item_point(item, o[2], where, above_terrain)
            if row is not None:
                rows.append(row)
        elif kind == "ComplexItem":
            transect = item.get("TransectStyleComplexItem")
            sub = transect.get("Items") if isinstance(transect, dict) else None
            if not isinstance(sub, list):
                name = item.get("complexItemType")
                raise InvalidInputError(f"complex item {show(name)} has no TransectStyleComplexItem.Items")
            for k, s in enumerate(sub):
                visit(s, f"{where}, Items[{k}]")
        else:
            raise InvalidInputError(f"{where}: unknown mission item type {show(kind)}")

    for k, item in enumerate(items):
        visit(item, f"mission item {k}")
    if not rows:
        raise InvalidInputError("QGC plan has no waypoint (command 16)")
    _warn_above_terrain(above_terrain, "QGC plan")
    arr = np.array(rows, dtype=float)
    return latlon_to_enu(arr[:, 0], arr[:, 1], arr[:, 2], o), o


# --------------------------------------------------------------------------------------------------
# QGC WPL 110
# --------------------------------------------------------------------------------------------------


def _wpl_fields(seq: int, current: int, frame: int, command: int, params: Sequence[float]) -> str:
    fields = [str(seq), str(current), str(frame), str(command)]
    fields += [f"{float(v):.17g}" for v in params] + ["1"]
    return "\t".join(fields)


def write_wpl(
    path: PathLike | None,
    waypoints_enu: Any,
    origin: Sequence[float],
    *,
    actions: MissionActions | None = None,
) -> str:
    """Build a ``QGC WPL 110`` mission (Mission Planner, mavros), and write it if ``path`` is given.

    The first line is the header; then one tab-separated item per line,
    ``seq current frame command p1 p2 p3 p4 lat lon alt autocontinue``. Item 0 is the home
    (``current 1``, frame 0 = AMSL altitude); the waypoints follow with frame 3 (altitude relative to
    home) and command 16, each followed by its camera and speed items from ``actions`` (frame 2, the
    same parameters as in the ``.plan``; see the module docstring). Numbers are written with 17
    significant digits so they read back exactly.

    Parameters
    ----------
    path : str, os.PathLike or None
        Output file; None only builds the text. Written atomically.
    waypoints_enu : (N, 3) array_like
        ``x`` east, ``y`` north (ENU, m), ``z`` altitude relative to home (m); ``N >= 1``.
    origin : (lat, lon, alt_amsl)
        Geodetic origin and home.
    actions : MissionActions, optional
        The camera and speed items (:func:`tofly.survey.mission.mission_actions`).

    Returns
    -------
    str
        The file text.

    Raises
    ------
    InvalidInputError
        On wrong shapes, NaN or inf, latitude/longitude out of range, or ``actions`` that do not fit
        the waypoints. No file is written then.
    """
    points = finite_rows(waypoints_enu, "waypoints_enu", (None, 3))
    o = check_origin(origin)
    lat, lon = enu_to_latlon(points, o)
    after = _commands_after(actions, len(points))
    lines = [_WPL_HEADER, _wpl_fields(0, 1, _FRAME_GLOBAL, _CMD_WAYPOINT, [0, 0, 0, 0, o[0], o[1], o[2]])]
    for k, (p, la, lo) in enumerate(zip(points, lat, lon, strict=True)):
        params = [0, 0, 0, 0, float(la), float(lo), float(p[2])]
        lines.append(_wpl_fields(len(lines) - 1, 0, _FRAME_RELATIVE, _CMD_WAYPOINT, params))
        for command, value in after.get(k, []):
            params = _command_params(command, value)
            lines.append(_wpl_fields(len(lines) - 1, 0, _FRAME_MISSION, command, params))
    text = "\n".join(lines) + "\n"
    if path is not None:
        write_atomic(path, text)
    return text


def read_wpl(source: PathLike) -> tuple[np.ndarray, tuple[float, float, float]]:
    """Read a ``QGC WPL 110`` mission.

    Item 0 is the home and gives the origin. Waypoints (command 16) relative to home (frame 3 or 6),
    AMSL (0 or 5) or above the terrain (10 or 11, read as above home with a warning, as in
    :func:`read_qgc_plan`) are read; other commands (camera, speed, ...) are skipped.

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
    above_terrain: list[str] = []
    for (seq, _cur, frame, command), lat, lon, alt in parsed[1:]:
        if command != _CMD_WAYPOINT:
            continue
        finite_float(f"WPL item {seq}: waypoint altitude", alt)
        if frame in _RELATIVE_FRAMES:
            rows.append((lat, lon, alt))
        elif frame in _AMSL_FRAMES:
            rows.append((lat, lon, alt - o[2]))
        elif frame in _TERRAIN_FRAMES:
            above_terrain.append(f"WPL item {seq}")
            rows.append((lat, lon, alt))
        else:
            raise InvalidInputError(
                f"WPL item {seq}: unsupported waypoint frame {frame} (supported: 0/5 AMSL, 3/6 relative to "
                "home, 10/11 above terrain)"
            )
    if not rows:
        raise InvalidInputError("WPL file has no waypoint (command 16)")
    _warn_above_terrain(above_terrain, "WPL file")
    arr = np.array(rows, dtype=float)
    return latlon_to_enu(arr[:, 0], arr[:, 1], arr[:, 2], o), o
