"""``tofly survey``'s missions as the tools that fly them read them.

- QGroundControl's loader rules, written out as data below, each with the QGC file and function it
  comes from (mavlink/qgroundcontrol, ``src/MissionManager`` unless named otherwise);
- pymavlink's ``MAVWPLoader`` (pinned, 2.4.50) on ``survey.waypoints``;
- MAVSDK's ``mission_raw.import_qgroundcontrol_mission`` on ``survey.plan`` where the ``mavsdk``
  package is installed (it is not a tofly dependency; skipped otherwise);
- the altitude modes QGC writes (``SimpleMissionItem::save`` and ``_altitudeFrameChanged``), read.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pymap3d
import pytest
from tofly.cli import main
from tofly.errors import InvalidInputError
from tofly.io import read_qgc_plan, read_wpl

FIELD = {
    "type": "Polygon",
    "coordinates": [[[-97.74, 30.28], [-97.7385, 30.28], [-97.7385, 30.281], [-97.7392, 30.2813],
                     [-97.74, 30.281], [-97.74, 30.28]]],
}
ORIGIN = (30.28, -97.74, 150.0)
DO_SET_CAM_TRIGG_DIST, DO_CHANGE_SPEED, NAV_WAYPOINT = 206, 178, 16


def _survey(tmp: Path, name: str, *extra: str, region: str | None = None) -> tuple[Path, dict[str, Any]]:
    src = tmp / "field.geojson"
    if region is None:
        src.write_text(json.dumps(FIELD))
    else:
        src = tmp / region
    out = tmp / name
    argv = ["survey", str(src), "--altitude", "40", "--overlap", "70", "60", "--exposure", "0.002",
            "--out", str(out), "--quiet", *extra]
    assert main(argv) == 0
    return out, json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def lawnmower(tmp_path_factory) -> tuple[Path, dict[str, Any]]:
    tmp = tmp_path_factory.mktemp("lawnmower")
    return _survey(tmp, "out", "--origin", *map(str, ORIGIN))


@pytest.fixture(scope="module")
def spiral(tmp_path_factory) -> tuple[Path, dict[str, Any]]:
    tmp = tmp_path_factory.mktemp("spiral")
    return _survey(tmp, "out", "--pattern", "spiral", "--origin", *map(str, ORIGIN))


# --------------------------------------------------------------------------------------------------
# QGC's loader rules, as data: (key, JSON type, required), checked as JsonHelper::validateKeys does.
# JsonHelper::validateKeyTypes: a null passes where a double is expected (a NaN); a key of type
# "null" must be null.

Rule = tuple[str, str, bool]
PLAN_ROOT: list[Rule] = [  # PlanMasterController::loadFromFile, JsonHelper::validateExternalQGCJsonFile
    ("groundStation", "string", True), ("fileType", "string", True), ("version", "double", True),
    ("mission", "object", True), ("geoFence", "object", True), ("rallyPoints", "object", True),
]
MISSION: list[Rule] = [  # MissionController::_loadJsonMissionFileV2
    ("plannedHomePosition", "array", True), ("items", "array", True), ("firmwareType", "double", True),
    ("vehicleType", "double", False), ("cruiseSpeed", "double", False), ("hoverSpeed", "double", False),
    ("globalPlanAltitudeMode", "double", False),
]
MISSION_ITEM: list[Rule] = [  # MissionItem::load
    ("type", "string", True), ("frame", "double", True), ("command", "double", True),
    ("params", "array", True), ("autoContinue", "bool", True), ("doJumpId", "double", False),
]
SIMPLE_ALTITUDE: list[Rule] = [  # SimpleMissionItem::load, when any of the three is present
    ("AltitudeMode", "double", True), ("Altitude", "double", True), ("AMSLAltAboveTerrain", "null", True),
]
SURVEY: list[Rule] = [  # SurveyComplexItem::_loadV4V5 (version 5) and QGCMapPolygon::loadFromJson
    ("type", "string", True), ("complexItemType", "string", True), ("entryLocation", "double", True),
    ("angle", "double", True), ("flyAlternateTransects", "bool", False),
    ("splitConcavePolygons", "bool", True), ("polygon", "array", True), ("version", "double", True),
    ("TransectStyleComplexItem", "object", True),
]
TRANSECT: list[Rule] = [  # TransectStyleComplexItem::_load
    ("version", "double", True), ("TurnAroundDistance", "double", True),
    ("CameraTriggerInTurnAround", "bool", True), ("HoverAndCapture", "bool", True),
    ("Refly90Degrees", "bool", True), ("CameraCalc", "object", True),
    ("VisualTransectPoints", "array", True), ("Items", "array", True), ("CameraShots", "double", True),
]
CAMERA_CALC: list[Rule] = [  # CameraCalc::load (version 2), then CameraSpec::load
    ("CameraName", "string", True), ("AdjustedFootprintSide", "double", True),
    ("AdjustedFootprintFrontal", "double", True), ("DistanceToSurface", "double", True),
    ("DistanceMode", "double", True), ("ValueSetIsDistance", "bool", True),
    ("ImageDensity", "double", True), ("FrontalOverlap", "double", True), ("SideOverlap", "double", True),
    ("SensorWidth", "double", True), ("SensorHeight", "double", True), ("ImageWidth", "double", True),
    ("ImageHeight", "double", True), ("FocalLength", "double", True), ("Landscape", "bool", True),
    ("FixedOrientation", "bool", True), ("MinTriggerInterval", "double", True),
]


def _is(value: Any, kind: str) -> bool:
    if kind == "double":
        return value is None or (isinstance(value, (int, float)) and not isinstance(value, bool))
    return {"string": isinstance(value, str), "object": isinstance(value, dict),
            "array": isinstance(value, list), "bool": isinstance(value, bool), "null": value is None}[kind]


def _check(obj: dict, rules: list[Rule], where: str, errors: list[str]) -> None:
    for key, kind, required in rules:
        if key not in obj:
            if required:
                errors.append(f"{where}: missing {key}")
        elif not _is(obj[key], kind):
            errors.append(f"{where}: {key} is not {kind}")


def _check_mission_item(item: dict, where: str, errors: list[str], *, simple: bool) -> None:
    _check(item, MISSION_ITEM, where, errors)
    if item.get("type") != "SimpleItem":  # MissionItem::load: "Type found ... must be SimpleItem"
        errors.append(f"{where}: type {item.get('type')!r}")
    params = item.get("params", [])
    if len(params) != 7:  # MissionItem::load: "params key must contains 7 values"
        errors.append(f"{where}: {len(params)} params")
    if not all(_is(p, "double") for p in params[:4]):  # MissionItem::load: "must be double or null"
        errors.append(f"{where}: params 1-4 must be double or null")
    if simple and any(k in item for k, _, _ in SIMPLE_ALTITUDE):
        _check(item, SIMPLE_ALTITUDE, where, errors)


def qgc_load_errors(plan: dict) -> list[str]:
    """What QGC's loaders would refuse in ``plan`` (empty: QGC loads it)."""
    errors: list[str] = []
    _check(plan, PLAN_ROOT, "plan", errors)
    # JsonHelper::validateInternalQGCJsonFile with PlanMasterController's kPlanFileType "Plan",
    # version 1 (min = max = kPlanFileVersion).
    if plan.get("fileType") != "Plan" or plan.get("version") != 1:
        errors.append("plan: fileType/version")
    mission = plan.get("mission", {})
    _check(mission, MISSION, "mission", errors)
    home = mission.get("plannedHomePosition", [])
    # JsonHelper::loadGeoCoordinate with altitudeRequired: [lat, lon, alt].
    if len(home) != 3 or not all(isinstance(v, (int, float)) for v in home):
        errors.append("mission: plannedHomePosition needs lat, lon, alt")
    for k, item in enumerate(mission.get("items", [])):
        where = f"items[{k}]"
        if item.get("type") == "SimpleItem":
            _check_mission_item(item, where, errors, simple=True)
        elif item.get("type") == "ComplexItem" and item.get("complexItemType") == "survey":
            _check(item, SURVEY, where, errors)
            if not 2 <= item.get("version", 0) <= 5:  # SurveyComplexItem::load: versions 2-5
                errors.append(f"{where}: survey version")
            if len(item.get("polygon", [])) < 3:
                errors.append(f"{where}: polygon")
            ts = item.get("TransectStyleComplexItem", {})
            _check(ts, TRANSECT, f"{where}.TransectStyleComplexItem", errors)
            if ts.get("version") != 2:  # TransectStyleComplexItem::_load: version 2 (1 converted)
                errors.append(f"{where}: TransectStyleComplexItem version")
            calc = ts.get("CameraCalc", {})
            _check(calc, CAMERA_CALC, f"{where}.CameraCalc", errors)
            if calc.get("version") != 2:  # CameraCalc::load: version 2 (0, 1 converted)
                errors.append(f"{where}: CameraCalc version")
            for j, sub in enumerate(ts.get("Items", [])):
                _check_mission_item(sub, f"{where}.Items[{j}]", errors, simple=False)
        else:  # MissionController::_loadJsonMissionFileV2: "Unknown item type"
            errors.append(f"{where}: unknown item")
    return errors


def _flat_items(plan: dict) -> list[dict]:
    """The mission items as QGC uploads them, in order (TransectStyleComplexItem::appendMissionItems
    uploads a loaded survey's Items as they are written)."""
    out: list[dict] = []
    for item in plan["mission"]["items"]:
        out += item["TransectStyleComplexItem"]["Items"] if item["type"] == "ComplexItem" else [item]
    return out


def test_qgc_loader_rules_accept_the_survey_plans(lawnmower, spiral):
    for out, _ in (lawnmower, spiral):
        plan = json.loads((out / "survey.plan").read_text())
        assert qgc_load_errors(plan) == []
        # MissionItem::save numbers every item with its sequence number, home being 0.
        assert [it["doJumpId"] for it in _flat_items(plan)] == list(range(1, len(_flat_items(plan)) + 1))


def test_qgc_loader_rules_catch_what_qgc_refuses(lawnmower):
    plan = json.loads((lawnmower[0] / "survey.plan").read_text())
    assert qgc_load_errors(plan) == []
    cases = {
        "plan: missing groundStation": lambda p, s: p.pop("groundStation"),
        "items[0].Items[0]: 6 params": lambda p, s: s["Items"][0]["params"].pop(),
        "items[0].CameraCalc: missing DistanceMode": lambda p, s: s["CameraCalc"].pop("DistanceMode"),
        "items[0]: missing splitConcavePolygons": lambda p, s: p["mission"]["items"][0].pop(
            "splitConcavePolygons"),
    }
    for expected, mutate in cases.items():
        broken = json.loads(json.dumps(plan))
        mutate(broken, broken["mission"]["items"][0]["TransectStyleComplexItem"])
        assert any(e.startswith(expected) for e in qgc_load_errors(broken)), expected


def _enu(items: list[dict], origin) -> np.ndarray:
    wps = [it for it in items if it["command"] == NAV_WAYPOINT]
    lat, lon, alt = (np.array([it["params"][i] for it in wps], dtype=float) for i in (4, 5, 6))
    e, n, _ = pymap3d.geodetic2enu(lat, lon, origin[2] + alt, *origin)
    return np.column_stack([e, n, alt])


def _commands_by_waypoint(items: list[dict]) -> list[list[tuple[int, list]]]:
    """The command items following each waypoint."""
    out: list[list[tuple[int, list]]] = []
    for it in items:
        if it["command"] == NAV_WAYPOINT:
            out.append([])
        else:
            out[-1].append((it["command"], it["params"]))
    return out


def test_camera_and_speed_items_stand_at_the_capture_points(lawnmower, spiral):
    for out, summary in (lawnmower, spiral):
        plan = json.loads((out / "survey.plan").read_text())
        items = _flat_items(plan)
        points = _enu(items, plan["mission"]["plannedHomePosition"])
        assert len(points) == summary["capture_points"]
        after = _commands_by_waypoint(items)
        # Replay the trigger as PX4's camera_trigger does: param 3 = 1 shoots now; a distance > 0
        # then shoots every distance flown; 0 stops (TransectStyleComplexItem::_appendCameraTriggerDistance).
        shots, distance, since = [], 0.0, 0.0
        for k, p in enumerate(points):
            if k and distance > 0:
                hop = float(np.linalg.norm(p - points[k - 1]))
                since += hop
                # The transect's spacing through lat/lon (1e-6 m round trip): within 1e-6 m.
                while since >= distance - 1e-6:
                    shots.append(k)
                    since -= distance
            for command, params in after[k]:
                if command == DO_SET_CAM_TRIGG_DIST:
                    assert params[1:] == [0, 1, 0, 0, 0, 0]  # no integration time; one image now
                    if not (shots and shots[-1] == k):
                        shots.append(k)
                    distance, since = params[0], 0.0
        # One shot at every capture point, in order, and none elsewhere.
        assert shots == list(range(len(points))), out
        assert summary["camera_shots"] == len(points)
        speeds = [(k, params) for k, cmds in enumerate(after) for command, params in cmds
                  if command == DO_CHANGE_SPEED]
        assert speeds[0][0] == 0 and len(speeds) == summary["speed_items"]
        for _, params in speeds:
            # SpeedSection::appendSectionItems: ground speed (1) for a multirotor, throttle -1, absolute.
            assert params[0] == 1 and params[1] > 0 and params[2:] == [-1, 0, 0, 0, 0]
        # The autopilot time of summary.json is the model run on exactly these items.
        from tofly.analysis import autopilot_mission_time

        leg, current = [], None
        for k in range(len(points) - 1):
            for command, params in after[k]:
                if command == DO_CHANGE_SPEED:
                    current = params[1]
            leg.append(current)
        assert autopilot_mission_time(points, leg) == pytest.approx(summary["autopilot_time_s"], rel=1e-9)


def test_survey_item_matches_qgc(lawnmower, tmp_path):
    plan = json.loads((lawnmower[0] / "survey.plan").read_text())
    survey = plan["mission"]["items"][0]
    ts = survey["TransectStyleComplexItem"]
    items = ts["Items"]
    # What is written is what is flown: the Items turn at the transect ends, so no turnaround.
    assert ts["TurnAroundDistance"] == 0 and ts["CameraTriggerInTurnAround"] is False
    # VisualTransectPoints are the transects' ends (TransectStyleComplexItem::_rebuildTransects):
    # the waypoints that carry a DO_SET_CAM_TRIGG_DIST. QGC measures the survey along them
    # (_recalcComplexDistance), which is the path through every waypoint, the shots being collinear.
    wps = [it for it in items if it["command"] == NAV_WAYPOINT]
    after = _commands_by_waypoint(items)
    ends = [wps[k]["params"][4:6] for k in range(len(wps))
            if any(c == DO_SET_CAM_TRIGG_DIST for c, _ in after[k])]
    assert ts["VisualTransectPoints"] == ends and len(ends) < len(wps)
    home = plan["mission"]["plannedHomePosition"]

    def length(latlon):
        ll = np.asarray(latlon, dtype=float)
        e, n, _ = pymap3d.geodetic2enu(ll[:, 0], ll[:, 1], home[2], *home)
        return float(np.sum(np.hypot(np.diff(e), np.diff(n))))

    # Collinear to 1e-6 m per point (the lat/lon round trip), so equal to 1e-6 relative.
    assert length(ends) == pytest.approx(length([w["params"][4:6] for w in wps]), rel=1e-6)
    # The polygon is clockwise as QGCMapPolygon::verifyClockwiseWinding leaves it: its sum of
    # (lon2 - lon1) * (lat2 + lat1) over the edges is not negative.
    poly = survey["polygon"]
    winding = sum((b[1] - a[1]) * (b[0] + a[0]) for a, b in zip(poly, poly[1:] + poly[:1], strict=True))
    assert winding > 0
    # The capture points are the same as the WPL's (to each format's documented 1e-6 m).
    np.testing.assert_allclose(read_qgc_plan(lawnmower[0] / "survey.plan")[0],
                               read_wpl(lawnmower[0] / "survey.waypoints")[0], rtol=0, atol=2e-6)


def test_gsd_and_custom_camera_as_qgc_writes_them(tmp_path):
    src = tmp_path / "field.geojson"
    src.write_text(json.dumps(FIELD))
    out = tmp_path / "gsd"
    assert main(["survey", str(src), "--gsd", "1.2", "--camera", "23.2,15.4,5456,3632,16", "--out", str(out),
                 "--quiet", "--origin", *map(str, ORIGIN)]) == 0
    calc = json.loads((out / "survey.plan").read_text())["mission"]["items"][0]["TransectStyleComplexItem"][
        "CameraCalc"]
    # Set by GSD: ValueSetIsDistance false, and QGC derives the distance from ImageDensity
    # (CameraCalc::_recalcTriggerDistance): D = ImageWidth * ImageDensity * FocalLength
    # / (SensorWidth * 100).
    assert calc["ValueSetIsDistance"] is False and calc["ImageDensity"] == pytest.approx(1.2, rel=1e-12)
    qgc_distance = calc["ImageWidth"] * calc["ImageDensity"] * calc["FocalLength"] / calc["SensorWidth"] / 100
    assert calc["DistanceToSurface"] == pytest.approx(qgc_distance, rel=1e-12)
    # A camera given by its numbers is QGC's custom camera (CameraCalc::canonicalCustomCameraName).
    assert calc["CameraName"] == "Custom Camera"


def test_kml_home_altitude(tmp_path, capsys):
    ring = [(-97.74, 30.28), (-97.7385, 30.28), (-97.7385, 30.281), (-97.74, 30.281), (-97.74, 30.28)]

    def kml(mode: str, alt: float | None) -> str:
        coords = " ".join(f"{lon},{lat}" + (f",{alt}" if alt is not None else "") for lon, lat in ring)
        return ('<kml xmlns="http://www.opengis.net/kml/2.2"><Placemark><Polygon>' + mode
                + f"<outerBoundaryIs><LinearRing><coordinates>{coords}</coordinates></LinearRing>"
                "</outerBoundaryIs></Polygon></Placemark></kml>")

    # KML's altitude is above sea level under altitudeMode absolute: it gives the home altitude.
    (tmp_path / "abs.kml").write_text(kml("<altitudeMode>absolute</altitudeMode>", 172.5))
    out, _ = _survey(tmp_path, "abs", region="abs.kml")
    assert json.loads((out / "survey.plan").read_text())["mission"]["plannedHomePosition"][2] == 172.5
    assert "no altitude above sea level" not in capsys.readouterr().err
    # clampToGround (KML's default) ignores the altitude: none is known, and the user is told.
    (tmp_path / "clamp.kml").write_text(kml("", 172.5))
    out, _ = _survey(tmp_path, "clamp", region="clamp.kml")
    assert json.loads((out / "survey.plan").read_text())["mission"]["plannedHomePosition"][2] == 0.0
    assert "no altitude above sea level" in capsys.readouterr().err


# --------------------------------------------------------------------------------------------------
# pymavlink and MAVSDK


def test_pymavlink_reads_the_waypoints_file(lawnmower):
    from pymavlink import mavwp

    out, summary = lawnmower
    loader = mavwp.MAVWPLoader()
    count = loader.load(str(out / "survey.waypoints"))
    plan = json.loads((out / "survey.plan").read_text())
    items = _flat_items(plan)
    assert count == loader.count() == len(items) + 1  # with the home, item 0
    home = loader.wp(0)
    assert (home.x, home.y, home.z) == pytest.approx(tuple(plan["mission"]["plannedHomePosition"]), abs=1e-12)
    for k, item in enumerate(items, start=1):
        wp = loader.wp(k)
        assert (wp.seq, wp.command, wp.frame) == (k, item["command"], item["frame"])
        params = [0.0 if v is None else v for v in item["params"]]
        got = [wp.param1, wp.param2, wp.param3, wp.param4, wp.x, wp.y, wp.z]
        # The WPL keeps 17 digits: the same numbers as the .plan's.
        assert got == pytest.approx(params, rel=1e-15, abs=1e-15)
    cmds = [loader.wp(k).command for k in range(1, count)]
    assert cmds.count(NAV_WAYPOINT) == summary["capture_points"]
    assert cmds.count(DO_SET_CAM_TRIGG_DIST) == summary["camera_items"]
    assert cmds.count(DO_CHANGE_SPEED) == summary["speed_items"]


def test_mavsdk_imports_the_plan(lawnmower):
    pytest.importorskip("mavsdk", reason="MAVSDK (mavsdk on PyPI) is not a tofly dependency")
    import time

    from mavsdk.component_type import ComponentType
    from mavsdk.mavsdk import Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionRaw
    from pymavlink.dialects.v20 import common as mavlink

    # MAVSDK's plugins need a system: a raw connection fed one PX4 heartbeat, no network.
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection("raw://")
        link = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        beat = link.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0,
                                     mavlink.MAV_STATE_STANDBY).pack(link)
        for _ in range(100):  # at most 5 s
            sdk.pass_received_raw_bytes(beat)
            if sdk.system_count():
                break
            time.sleep(0.05)
        assert sdk.system_count() == 1
        imported = MissionRaw(sdk.get_systems()[0]).import_qgroundcontrol_mission(
            str(lawnmower[0] / "survey.plan")).mission_items
        items = _flat_items(json.loads((lawnmower[0] / "survey.plan").read_text()))
        assert len(imported) == len(items)
        for got, item in zip(imported, items, strict=True):
            assert (got.command, got.frame) == (item["command"], item["frame"])
            p = [math.nan if v is None else v for v in item["params"]]
            # MISSION_ITEM_INT: params in float32 (7 digits), lat/lon in 1e-7 degrees.
            assert [got.param1, got.param2, got.param3] == pytest.approx(p[:3], rel=1e-6)
            if item["command"] == NAV_WAYPOINT:
                assert (got.x, got.y) == (pytest.approx(p[4] * 1e7, abs=1), pytest.approx(p[5] * 1e7, abs=1))
    finally:
        sdk.destroy()


# --------------------------------------------------------------------------------------------------
# Altitude modes (QGroundControlQmlGlobal::AltMode: 1 relative, 2 AMSL, 3 calculated above terrain,
# 4 terrain frame). How each is stored: SimpleMissionItem::_altitudeFrameChanged and ::save.

HOME = (47.3977, 8.5456, 488.0)


def _plan(*items: dict) -> dict:
    return {"fileType": "Plan", "version": 1, "groundStation": "QGroundControl",
            "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "plannedHomePosition": list(HOME),
                        "items": list(items)}, "geoFence": {}, "rallyPoints": {}}


def _wp(frame: int, p7: float | None, mode: int | None = None, altitude: float | None = None,
        amsl: float | None = None, command: int = NAV_WAYPOINT) -> dict:
    item = {"type": "SimpleItem", "command": command, "frame": frame, "autoContinue": True, "doJumpId": 1,
            "params": [0, 0, 0, None, HOME[0] + 1e-4, HOME[1], p7]}
    if mode is not None:
        item.update(AltitudeMode=mode, Altitude=altitude, AMSLAltAboveTerrain=amsl)
    return item


@pytest.mark.parametrize(
    ("item", "z", "above_terrain"),
    [
        (_wp(3, 50.0, 1, 50.0), 50.0, False),  # relative: frame 3, param 7 = Altitude
        (_wp(6, 50.0), 50.0, False),  # MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
        (_wp(0, 538.0, 2, 538.0), 50.0, False),  # AMSL: frame 0, param 7 = Altitude AMSL
        (_wp(5, 538.0), 50.0, False),  # MAV_FRAME_GLOBAL_INT
        # Calculated above terrain, terrain known: frame 0, param 7 = the AMSL altitude QGC computed.
        (_wp(0, 538.0, 3, 30.0, 538.0), 50.0, False),
        # ... saved before terrain arrived, AMSLAltAboveTerrain kept: that is the AMSL altitude.
        (_wp(0, None, 3, 30.0, 538.0), 50.0, False),
        # ... neither: only the Altitude above terrain, read as above home (with a warning).
        (_wp(0, None, 3, 30.0, None), 30.0, True),
        # Terrain frame: frame 10, param 7 = Altitude above terrain.
        (_wp(10, 30.0, 4, 30.0), 30.0, True),
        (_wp(11, 30.0), 30.0, True),
    ],
)
def test_every_altitude_mode_is_read(item, z, above_terrain):
    takeoff = _wp(3, 10.0, 1, 10.0, command=22)  # skipped: not a waypoint
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        wp, home = read_qgc_plan(_plan(takeoff, item))
    assert home == HOME and len(wp) == 1
    assert wp[0, 2] == pytest.approx(z, abs=1e-9)
    assert any("above the terrain" in str(w.message) for w in caught) == above_terrain


def test_a_qgc_written_px4_plan_reads():
    # As QGC saves a PX4 mission with terrain-calculated altitudes before terrain data arrived
    # (the case that was refused with "waypoint altitude must be a number").
    items = [_wp(0, None, 3, 50.0, None) for _ in range(3)]
    for k, it in enumerate(items):
        it["params"][4] += k * 1e-4
        it["doJumpId"] = k + 1
    with pytest.warns(UserWarning, match=r"3 waypoint\(s\) give their altitude above the terrain"):
        wp, _ = read_qgc_plan(_plan(*items))
    np.testing.assert_allclose(wp[:, 2], 50.0)


@pytest.mark.parametrize(
    ("item", "message"),
    [
        (_wp(3, None, 1, 50.0), r"mission item 0 \(doJumpId 1\): waypoint altitude \(param 7\) is null"),
        (_wp(0, None, 3, None, None), r"mission item 0 \(doJumpId 1\): a terrain-calculated altitude"),
        (_wp(3, "high"), r"mission item 0 \(doJumpId 1\): waypoint altitude \(param 7\) must be a number"),
        (_wp(1, 50.0), r"mission item 0 \(doJumpId 1\): unsupported waypoint frame 1"),
    ],
)
def test_an_altitude_that_cannot_be_found_names_the_item(item, message):
    with pytest.raises(InvalidInputError, match=message):
        read_qgc_plan(_plan(item))


def test_survey_items_name_their_place():
    bad = {"type": "ComplexItem", "complexItemType": "survey",
           "TransectStyleComplexItem": {"Items": [_wp(3, 40.0), _wp(3, None)]}}
    with pytest.raises(InvalidInputError, match=r"mission item 0, Items\[1\] \(doJumpId 1\)"):
        read_qgc_plan(_plan(bad))


def test_wpl_terrain_frame_warns():
    text = ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t400\t1\n"
            "1\t0\t10\t16\t0\t0\t0\t0\t47.0001\t8\t30\t1\n")
    with pytest.warns(UserWarning, match="WPL item 1"):
        wp, _ = read_wpl(text)
    assert wp[0, 2] == pytest.approx(30.0)
