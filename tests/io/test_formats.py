"""Mission and trajectory formats: QGC .plan, QGC WPL 110, CSV and JSON samples."""

from __future__ import annotations

import json
import math

import numpy as np
import pymap3d
import pytest
import tofly
from tofly.errors import InvalidInputError
from tofly.io import (
    SurveySpec,
    read_qgc_plan,
    read_wpl,
    write_qgc_plan,
    write_trajectory_csv,
    write_trajectory_json,
    write_wpl,
)
from tofly.survey import Camera, Region

ORIGIN = (47.397742, 8.545594, 488.0)
QX1 = Camera(23.2, 15.4, 5456, 3632, 16.0, min_trigger_interval_s=1.5, name="Sony ILCE-QX1")
# Waypoints up to ~1.5 km away, where the Earth's curvature matters at the micrometre level.
WAYPOINTS = np.array(
    [
        [0.0, 0.0, 10.0],
        [120.5, -40.25, 50.0],
        [1000.0, 800.0, 50.0],
        [-300.0, 1200.0, 80.0],
        [-1.0, -2.0, 3.0],
    ]
)
POLYGON = np.array([[-100.0, -100.0], [900.0, -100.0], [900.0, 700.0], [-100.0, 700.0]])


def _survey() -> SurveySpec:
    return SurveySpec(POLYGON, QX1, 120.0, 75.0, 65.0, 30.0, 1)


def _sample(n: int = 7) -> tofly.Sample:
    rng = np.random.default_rng(1)
    t = np.sort(rng.random(n)) * 3.0
    p, v, a, u = (rng.standard_normal((n, 3)) * s for s in (100.0, 10.0, 5.0, 9.0))
    return tofly.Sample(t, p, v, a, u)


# ------------------------------------------------------------------------------------------- .plan
def test_plain_plan_structure_and_round_trip(tmp_path):
    path = tmp_path / "m.plan"
    plan = write_qgc_plan(path, WAYPOINTS, ORIGIN, cruise_speed=12.0, hover_speed=4.0)
    assert json.loads(path.read_text()) == plan
    assert plan["fileType"] == "Plan" and plan["version"] == 1 and plan["groundStation"] == "tofly"
    assert plan["geoFence"] == {"circles": [], "polygons": [], "version": 2}
    assert plan["rallyPoints"] == {"points": [], "version": 2}
    m = plan["mission"]
    assert (m["version"], m["firmwareType"], m["vehicleType"]) == (2, 12, 2)
    assert (m["cruiseSpeed"], m["hoverSpeed"]) == (12.0, 4.0)
    assert m["plannedHomePosition"] == list(ORIGIN)
    assert len(m["items"]) == len(WAYPOINTS)
    for k, (item, wp) in enumerate(zip(m["items"], WAYPOINTS, strict=True)):
        assert item["type"] == "SimpleItem"
        assert (item["command"], item["frame"], item["autoContinue"]) == (16, 3, True)
        assert item["doJumpId"] == k + 1 and item["AltitudeMode"] == 1
        assert item["Altitude"] == wp[2] and item["AMSLAltAboveTerrain"] is None
        assert item["params"][:4] == [0, 0, 0, None] and item["params"][6] == wp[2]
    # QGC order is lat, lon: the second waypoint is south-east of home.
    lat, lon = m["items"][1]["params"][4:6]
    assert lat < ORIGIN[0] and lon > ORIGIN[1]

    for source in (path, str(path), plan, json.dumps(plan)):
        enu, origin = read_qgc_plan(source)
        assert origin == ORIGIN
        np.testing.assert_allclose(enu, WAYPOINTS, rtol=0, atol=1e-6)


def test_plan_horizontal_matches_pymap3d():
    plan = write_qgc_plan(None, WAYPOINTS, ORIGIN, cruise_speed=5.0)
    assert plan["mission"]["hoverSpeed"] == 5.0
    for item, wp in zip(plan["mission"]["items"], WAYPOINTS, strict=True):
        lat, lon, alt = item["params"][4:7]
        e, n, _ = pymap3d.geodetic2enu(lat, lon, ORIGIN[2] + alt, *ORIGIN)
        assert (e, n) == pytest.approx((wp[0], wp[1]), abs=1e-6)


def test_survey_plan_round_trip(tmp_path):
    path = tmp_path / "survey.plan"
    plan = write_qgc_plan(path, WAYPOINTS, ORIGIN, cruise_speed=10.0, survey=_survey())
    items = plan["mission"]["items"]
    assert len(items) == 1
    s = items[0]
    assert s["type"] == "ComplexItem" and s["complexItemType"] == "survey" and s["version"] == 5
    assert (s["angle"], s["entryLocation"]) == (30.0, 1)
    assert s["flyAlternateTransects"] is False and s["splitConcavePolygons"] is False
    assert len(s["polygon"]) == len(POLYGON)
    t = s["TransectStyleComplexItem"]
    # No turnaround is flown, so none is written; the camera is switched per transect (QGC's
    # TransectStyleComplexItem::_buildAndAppendMissionItems with CameraTriggerInTurnAround false).
    assert t["version"] == 2 and t["TurnAroundDistance"] == 0.0
    assert t["CameraTriggerInTurnAround"] is False
    assert t["HoverAndCapture"] is False and t["Refly90Degrees"] is False
    assert t["CameraShots"] == len(WAYPOINTS)
    # These waypoints turn at every one: each hop is its own transect, and every point is an end.
    waypoints = [it for it in t["Items"] if it["command"] == 16]
    assert t["VisualTransectPoints"] == [it["params"][4:6] for it in waypoints]
    assert [it["doJumpId"] for it in t["Items"]] == list(range(1, len(t["Items"]) + 1))
    # Items are MissionItem::save objects: no SimpleMissionItem altitude keys inside a complex item.
    assert all("AltitudeMode" not in it for it in t["Items"])
    c = t["CameraCalc"]
    assert c["version"] == 2 and c["CameraName"] == "Sony ILCE-QX1" and c["DistanceMode"] == 1
    assert c["DistanceToSurface"] == 120.0 and c["ValueSetIsDistance"] is True
    assert c["ImageDensity"] == pytest.approx(QX1.gsd_cm_per_px(120.0))
    # QGC's AdjustedFootprint* are the footprint reduced by the overlap (spacing and trigger distance).
    side, frontal = QX1.lane_spacing(120.0, 65.0), QX1.trigger_distance(120.0, 75.0)
    assert (c["AdjustedFootprintSide"], c["AdjustedFootprintFrontal"]) == pytest.approx((side, frontal))
    assert side == pytest.approx(QX1.footprint(120.0)[0] * 0.35, rel=1e-12)
    assert (c["FrontalOverlap"], c["SideOverlap"]) == (75.0, 65.0)
    sensor = (c["SensorWidth"], c["SensorHeight"], c["ImageWidth"], c["ImageHeight"])
    assert sensor == (23.2, 15.4, 5456, 3632)
    assert c["FocalLength"] == 16.0 and c["Landscape"] is True and c["FixedOrientation"] is False
    assert c["MinTriggerInterval"] == 1.5

    enu, origin = read_qgc_plan(path)
    assert origin == ORIGIN
    np.testing.assert_allclose(enu, WAYPOINTS, rtol=0, atol=1e-6)

    region = Region.from_qgc_plan(path.read_text(), origin=ORIGIN)
    got = np.asarray(region.geometry.exterior.coords)[:-1]
    np.testing.assert_allclose(got, POLYGON, rtol=0, atol=1e-6)


def test_read_plan_skips_other_commands_and_reads_amsl_frame():
    plan = write_qgc_plan(None, WAYPOINTS[:2], ORIGIN, cruise_speed=5.0)
    items = plan["mission"]["items"]
    takeoff = dict(items[0], command=22, params=[0, 0, 0, None, ORIGIN[0], ORIGIN[1], 10.0])
    amsl = json.loads(json.dumps(items[1]))
    amsl["frame"] = 0
    amsl["params"][6] += ORIGIN[2]
    plan["mission"]["items"] = [takeoff, items[0], amsl, {"type": "SimpleItem", "command": 20, "params": []}]
    enu, _ = read_qgc_plan(plan)
    np.testing.assert_allclose(enu, WAYPOINTS[:2], rtol=0, atol=1e-6)


@pytest.mark.parametrize(
    "bad",
    [
        {"fileType": "KML"},
        "not json {",
        '{"fileType": "Plan"}',
        {"fileType": "Plan", "mission": {"plannedHomePosition": [91.0, 0.0, 0.0], "items": []}},
        {"fileType": "Plan", "mission": {"plannedHomePosition": [0.0, 0.0, 0.0], "items": []}},
        {
            "fileType": "Plan",
            "mission": {
                "plannedHomePosition": [0.0, 0.0, 0.0],
                "items": [{"type": "ComplexItem", "complexItemType": "survey"}],
            },
        },
        {
            "fileType": "Plan",
            "mission": {
                "plannedHomePosition": [0.0, 0.0, 0.0],
                "items": [{"type": "SimpleItem", "command": 16, "frame": 1, "params": [0] * 7}],
            },
        },
        12,
    ],
)
def test_read_plan_rejects_bad_input(bad):
    with pytest.raises(InvalidInputError):
        read_qgc_plan(bad)


def test_read_plan_missing_file(tmp_path):
    with pytest.raises(InvalidInputError):
        read_qgc_plan(tmp_path / "nope.plan")


@pytest.mark.parametrize(
    ("waypoints", "origin", "kwargs"),
    [
        (np.zeros((3, 2)), ORIGIN, {}),
        (np.zeros((0, 3)), ORIGIN, {}),
        (np.array([[0.0, math.nan, 1.0]]), ORIGIN, {}),
        (np.array([[0.0, 0.0, math.inf]]), ORIGIN, {}),
        (WAYPOINTS, (95.0, 8.0, 0.0), {}),
        (WAYPOINTS, (47.0, 181.0, 0.0), {}),
        (WAYPOINTS, (47.0, 8.0), {}),
        (WAYPOINTS, (47.0, 8.0, math.nan), {}),
        (WAYPOINTS, ORIGIN, {"cruise_speed": 0.0}),
        (WAYPOINTS, ORIGIN, {"cruise_speed": math.nan}),
        (WAYPOINTS, ORIGIN, {"hover_speed": -1.0}),
        (WAYPOINTS, ORIGIN, {"survey": "survey"}),
    ],
)
def test_write_plan_rejects_bad_input_and_leaves_no_file(tmp_path, waypoints, origin, kwargs):
    path = tmp_path / "bad.plan"
    kwargs = {"cruise_speed": 5.0, **kwargs}
    with pytest.raises(InvalidInputError):
        write_qgc_plan(path, waypoints, origin, **kwargs)
    assert not path.exists()
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_previous_file(tmp_path):
    path = tmp_path / "m.plan"
    write_qgc_plan(path, WAYPOINTS, ORIGIN, cruise_speed=5.0)
    before = path.read_text()
    with pytest.raises(InvalidInputError):
        write_qgc_plan(path, WAYPOINTS * math.nan, ORIGIN, cruise_speed=5.0)
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["m.plan"]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"polygon_enu": POLYGON[:2]},
        {"polygon_enu": np.ones((4, 3))},
        {"polygon_enu": np.where(POLYGON == 900.0, math.nan, POLYGON)},
        {"camera": "QX1"},
        {"distance_to_surface": 0.0},
        {"front_overlap": 100.0},
        {"side_overlap": -1.0},
        {"angle_deg": math.inf},
        {"entry_location": -1},
        {"entry_location": 1.5},
        {"turnaround_distance": -2.0},
        {"turnaround_distance": 10.0},  # written but not flown: refused
        {"value_set_is_distance": 1},
    ],
)
def test_survey_spec_rejects_bad_input(kwargs):
    args = {
        "polygon_enu": POLYGON,
        "camera": QX1,
        "distance_to_surface": 100.0,
        "front_overlap": 70.0,
        "side_overlap": 70.0,
        "angle_deg": 0.0,
        "entry_location": 0,
        **kwargs,
    }
    with pytest.raises(InvalidInputError):
        SurveySpec(**args)


def test_survey_spec_is_frozen_and_hashable():
    spec = _survey()
    assert spec.polygon_enu == tuple(map(tuple, POLYGON.tolist()))
    hash(spec)
    with pytest.raises(AttributeError):
        spec.angle_deg = 3.0  # type: ignore[misc]


# --------------------------------------------------------------------------------------------- WPL
def test_wpl_structure_and_round_trip(tmp_path):
    path = tmp_path / "m.waypoints"
    text = write_wpl(path, WAYPOINTS, ORIGIN)
    assert path.read_text() == text
    lines = text.splitlines()
    assert lines[0] == "QGC WPL 110"
    assert len(lines) == 2 + len(WAYPOINTS)
    home = lines[1].split("\t")
    assert len(home) == 12 and home[:4] == ["0", "1", "0", "16"]
    assert [float(x) for x in home[8:11]] == list(ORIGIN) and home[11] == "1"
    for k, (line, wp) in enumerate(zip(lines[2:], WAYPOINTS, strict=True), start=1):
        f = line.split("\t")
        assert len(f) == 12
        assert f[:4] == [str(k), "0", "3", "16"] and f[4:8] == ["0"] * 4 and f[11] == "1"
        assert float(f[10]) == wp[2]

    for source in (path, str(path), text):
        enu, origin = read_wpl(source)
        assert origin == ORIGIN
        np.testing.assert_allclose(enu, WAYPOINTS, rtol=0, atol=1e-6)
    # Agrees with the .plan writer.
    plan = write_qgc_plan(None, WAYPOINTS, ORIGIN, cruise_speed=5.0)
    for line, item in zip(lines[2:], plan["mission"]["items"], strict=True):
        assert [float(x) for x in line.split("\t")[8:10]] == item["params"][4:6]


def test_read_wpl_spaces_and_amsl_frame():
    text = "QGC WPL 110\n0 1 0 16 0 0 0 0 47.0 8.0 400.0 1\n1 0 0 16 0 0 0 0 47.0 8.0 450.0 1\n"
    text += "2 0 3 22 0 0 0 0 47.0 8.0 10.0 1\n"
    enu, origin = read_wpl(text)
    assert origin == (47.0, 8.0, 400.0)
    np.testing.assert_allclose(enu, [[0.0, 0.0, 50.0]], atol=1e-9)


@pytest.mark.parametrize(
    "bad",
    [
        "QGC WPL 100\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t0\t1\n",
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t0\n",
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t95\t8\t0\t1\n1\t0\t3\t16\t0\t0\t0\t0\t47\t8\t5\t1\n",
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t0\t1\n",
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t0\t1\n1\t0\t1\t16\t0\t0\t0\t0\t47\t8\t5\t1\n",
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t0\t1\n1\t0\t3\t16\t0\t0\t0\t0\tx\t8\t5\t1\n",
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t0\t1\n1\t0\t3\t16\t0\t0\t0\t0\tnan\t8\t5\t1\n",
        "QGC WPL 110",
    ],
)
def test_read_wpl_rejects_bad_input(bad):
    with pytest.raises(InvalidInputError):
        read_wpl(bad)


def test_write_wpl_rejects_bad_input_and_leaves_no_file(tmp_path):
    path = tmp_path / "bad.waypoints"
    for waypoints, origin in [
        (np.zeros((2, 4)), ORIGIN),
        (np.array([[math.nan, 0.0, 0.0]]), ORIGIN),
        (WAYPOINTS, (0.0, -200.0, 0.0)),
    ]:
        with pytest.raises(InvalidInputError):
            write_wpl(path, waypoints, origin)
        assert not path.exists()
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------------- CSV / JSON
@pytest.mark.parametrize("thrust", [False, True])
def test_trajectory_csv_round_trip(tmp_path, thrust):
    sample = _sample()
    path = tmp_path / "traj.csv"
    write_trajectory_csv(path, sample, thrust=thrust)
    header = path.read_text().splitlines()[0]
    cols = "t,px,py,pz,vx,vy,vz,ax,ay,az" + (",ux,uy,uz" if thrust else "")
    assert header == cols
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape == (len(sample.time), 13 if thrust else 10)
    np.testing.assert_array_equal(data[:, 0], sample.time)
    np.testing.assert_array_equal(data[:, 1:4], sample.position)
    np.testing.assert_array_equal(data[:, 4:7], sample.velocity)
    np.testing.assert_array_equal(data[:, 7:10], sample.acceleration)
    if thrust:
        np.testing.assert_array_equal(data[:, 10:13], sample.thrust)


def test_trajectory_json_round_trip(tmp_path):
    sample = _sample()
    path = tmp_path / "traj.json"
    write_trajectory_json(path, sample)
    obj = json.loads(path.read_text())
    assert set(obj) == {"t", "position", "velocity", "acceleration", "thrust"}
    np.testing.assert_array_equal(np.array(obj["t"]), sample.time)
    for key in ("position", "velocity", "acceleration", "thrust"):
        np.testing.assert_array_equal(np.array(obj[key]), getattr(sample, key))


def test_trajectory_from_steer(tmp_path):
    seg = tofly.steer([0, 0, 0], [0, 0, 0], [10, 5, 2], [0, 0, 0], accel_max=20.0)
    sample = seg.sample(np.linspace(0.0, seg.duration, 11))
    write_trajectory_csv(tmp_path / "s.csv", sample, thrust=True)
    data = np.loadtxt(tmp_path / "s.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, 1:4], sample.position)


class _Fake:
    def __init__(self, **arrays):
        base = {
            "time": np.arange(3.0),
            "position": np.zeros((3, 3)),
            "velocity": np.zeros((3, 3)),
            "acceleration": np.zeros((3, 3)),
            "thrust": np.zeros((3, 3)),
        }
        base.update(arrays)
        for k, v in base.items():
            if v is not None:
                setattr(self, k, v)


@pytest.mark.parametrize(
    "fake",
    [
        _Fake(position=np.zeros((3, 2))),
        _Fake(velocity=np.zeros((2, 3))),
        _Fake(time=np.zeros((3, 1))),
        _Fake(acceleration=np.full((3, 3), math.nan)),
        _Fake(thrust=None),
        _Fake(thrust=np.full((3, 3), math.inf)),
        "not a sample",
    ],
)
@pytest.mark.parametrize("writer", ["csv", "json"])
def test_trajectory_writers_reject_bad_samples(tmp_path, fake, writer):
    path = tmp_path / f"bad.{writer}"
    with pytest.raises(InvalidInputError):
        if writer == "csv":
            write_trajectory_csv(path, fake, thrust=True)
        else:
            write_trajectory_json(path, fake)
    assert not path.exists()
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------- issue 13 regressions
def test_read_wpl_names_the_line():
    text = write_wpl(None, WAYPOINTS[:2], ORIGIN).replace("\t3\t16\t", "\tx\t16\t", 1)
    with pytest.raises(InvalidInputError, match="WPL line 3"):
        read_wpl(text)
    with pytest.raises(InvalidInputError, match="WPL line 2 needs 12 fields"):
        read_wpl("QGC WPL 110\n0\t1\t0\n")


def test_files_with_a_bom_read(tmp_path):
    plan, wpl = tmp_path / "m.plan", tmp_path / "m.waypoints"
    text = json.dumps(write_qgc_plan(None, WAYPOINTS, ORIGIN, cruise_speed=5.0))
    plan.write_bytes(b"\xef\xbb\xbf" + text.encode())
    wpl.write_bytes(b"\xef\xbb\xbf" + write_wpl(None, WAYPOINTS, ORIGIN).encode())
    for read, path in ((read_qgc_plan, plan), (read_wpl, wpl)):
        enu, _ = read(path)
        np.testing.assert_allclose(enu, WAYPOINTS, rtol=0, atol=1e-6)
    plan.write_bytes(b"\xff\xfe{}")  # not UTF-8
    with pytest.raises(InvalidInputError, match="not UTF-8"):
        read_qgc_plan(plan)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"waypoints_enu": [[10**400, 0.0, 0.0]]},
        {"origin": (47.0, 10**400, 0.0)},
        {"cruise_speed": 10**400},
        {"hover_speed": -(10**400)},
    ],
)
def test_writers_take_huge_integers_as_invalid_input(tmp_path, kwargs):
    args = {"waypoints_enu": WAYPOINTS, "origin": ORIGIN, "cruise_speed": 5.0, **kwargs}
    with pytest.raises(InvalidInputError) as info:
        write_qgc_plan(tmp_path / "m.plan", **args)
    assert len(str(info.value)) < 300
    assert list(tmp_path.iterdir()) == []


def test_survey_spec_takes_huge_integers_as_invalid_input():
    for key in ("distance_to_surface", "angle_deg", "turnaround_distance", "front_overlap"):
        args = {"polygon_enu": POLYGON, "camera": QX1, "distance_to_surface": 100.0, "front_overlap": 70.0,
                "side_overlap": 70.0, "angle_deg": 0.0, "entry_location": 0, key: 10**400}
        with pytest.raises(InvalidInputError, match=key.split("_")[0]):
            SurveySpec(**args)
