"""End to end: ``tofly survey`` on a GeoJSON field writes every export, and bad input writes nothing."""

from __future__ import annotations

import json

import numpy as np
import pytest
from tofly.cli import main
from tofly.io import read_qgc_plan
from tofly.survey import Region

FIELD = {
    "type": "Polygon",
    "coordinates": [[[-97.74, 30.28], [-97.7385, 30.28], [-97.7385, 30.281], [-97.7392, 30.2813],
                     [-97.74, 30.281], [-97.74, 30.28]]],
}


def test_survey_writes_exports_that_read_back(tmp_path, capsys):
    region = tmp_path / "field.geojson"
    region.write_text(json.dumps(FIELD))
    out = tmp_path / "out"
    rc = main(["survey", str(region), "--altitude", "40", "--overlap", "70", "60", "--exposure", "0.002",
               "--out", str(out), "--json", "--quiet"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    names = {p.name for p in out.iterdir()}
    assert names == {"survey.plan", "survey.waypoints", "trajectory.csv", "trajectory.json", "survey.png",
                     "summary.json"}
    # The minimum-time flight beats QGC's constant-speed estimate at 5 m/s on this field.
    assert summary["flight_time_s"] < summary["constant_speed_estimate_s"]
    assert summary["caps_respected"]
    # An autopilot flying the written mission at its DO_CHANGE_SPEED values, at most at the camera's
    # cap between the shots, and stopping at the turns, is slower than tofly's plan here.
    assert summary["autopilot_time_s"] > summary["flight_time_s"]
    assert "PX4" in summary["autopilot_model"]
    assert summary["camera_shots"] == summary["capture_points"]
    assert 0 < summary["speed_items"] < summary["capture_points"] and summary["camera_items"] > 0
    wp, origin = read_qgc_plan(out / "survey.plan")
    assert len(wp) == summary["capture_points"]
    table = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    # The CSV starts at the first capture point and ends at the last one; the trajectory passes
    # them to 1e-6 m (plan's verification), the .plan stores them to 1e-6 m (its round trip).
    np.testing.assert_allclose(table[0, 1:4], wp[0], atol=1e-5)
    np.testing.assert_allclose(table[-1, 1:4], wp[-1], atol=1e-5)


def test_bad_input_exits_nonzero_and_writes_nothing(tmp_path):
    region = tmp_path / "field.geojson"
    region.write_text(json.dumps(FIELD))
    for bad in (["--altitude", "-5"], ["--altitude", "40", "--overlap", "100", "70"]):
        out = tmp_path / "out"
        assert main(["survey", str(region), *bad, "--out", str(out), "--quiet"]) == 2
        assert not out.exists()
    bowtie = dict(FIELD, coordinates=[[[-97.74, 30.28], [-97.7385, 30.281], [-97.7385, 30.28],
                                       [-97.74, 30.281], [-97.74, 30.28]]])
    region.write_text(json.dumps(bowtie))
    assert main(["survey", str(region), "--altitude", "40", "--out", str(tmp_path / "o2"), "--quiet"]) == 2
    assert not (tmp_path / "o2").exists()


def test_every_pattern_plans(tmp_path):
    region = tmp_path / "field.geojson"
    region.write_text(json.dumps(FIELD))
    extra = {
        "spiral": [],
        "orbit": ["--center", "60", "60", "--radius", "30"],
        "layers": ["--layer-altitudes", "40", "50"],
        "facade": ["--wall", "0", "0", "60", "0", "--heights", "5", "25"],
    }
    for name, args in extra.items():
        out = tmp_path / name
        rc = main(["survey", str(region), "--altitude", "40", "--pattern", name, *args, "--out", str(out),
                   "--quiet", "--json"])
        assert rc == 0, name
        assert (out / "survey.plan").exists()
    # A pattern without its parameters is a clear error, and nothing is written.
    assert main(["survey", str(region), "--altitude", "40", "--pattern", "orbit", "--out",
                 str(tmp_path / "x"), "--quiet"]) == 2
    assert not (tmp_path / "x").exists()


def test_custom_camera_and_bad_camera(tmp_path):
    region = tmp_path / "field.geojson"
    region.write_text(json.dumps(FIELD))
    out = tmp_path / "c"
    # The golden-vector camera given by its numbers: same lanes as the preset.
    assert main(["survey", str(region), "--altitude", "40", "--camera", "23.2,15.4,5456,3632,16", "--out",
                 str(out), "--quiet"]) == 0
    assert main(["survey", str(region), "--altitude", "40", "--out", str(tmp_path / "p"), "--quiet"]) == 0
    custom = json.loads((out / "summary.json").read_text())
    preset = json.loads((tmp_path / "p" / "summary.json").read_text())
    # QGC's name for a camera given by its numbers (CameraCalc::canonicalCustomCameraName).
    calc = json.loads((out / "survey.plan").read_text())["mission"]["items"][0]["TransectStyleComplexItem"]
    assert calc["CameraCalc"]["CameraName"] == "Custom Camera"
    assert custom["lane_spacing_m"] == preset["lane_spacing_m"]
    assert custom["speed_cap_m_s"] is None  # no exposure, no trigger interval: no cap, written as null
    assert main(["survey", str(region), "--altitude", "40", "--camera", "nikon", "--out",
                 str(tmp_path / "d"), "--quiet"]) == 2
    assert not (tmp_path / "d").exists()


def test_enu_csv_region_with_a_bad_row_is_a_clear_error(tmp_path, capsys):
    region = tmp_path / "field.csv"
    region.write_text("x,y\n0,0\n60,0\nsixty,40\n0,40\n")
    assert main(["survey", str(region), "--altitude", "40", "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "line 4" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_survey_with_report_writes_the_comparison(tmp_path, capsys):
    # A small field (a 40 m square at 40 m altitude: a few capture points) keeps this fast.
    square = {"type": "Polygon", "coordinates": [[[-97.74, 30.28], [-97.7396, 30.28], [-97.7396, 30.28036],
                                                   [-97.74, 30.28036], [-97.74, 30.28]]]}
    region = tmp_path / "square.geojson"
    region.write_text(json.dumps(square))
    out = tmp_path / "out"
    rc = main(["survey", str(region), "--altitude", "40", "--out", str(out), "--json", "--quiet", "--report"])
    assert rc == 0
    survey = json.loads(capsys.readouterr().out)
    report = json.loads((out / "report" / "summary.json").read_text())
    assert (out / "report" / "report.md").exists()
    assert report["setup"]["waypoints"] == survey["capture_points"]
    tot = report["total_time_s"]
    # The survey's own plan is the optimal method on the same points and caps: the same deterministic
    # computation, so the totals agree to rounding (1e-9 s).
    assert abs(tot["optimal"] - survey["flight_time_s"]) <= 1e-9
    assert tot["optimal"] <= tot["pmp"] <= tot["nlp"]


def test_enu_csv_region_first_row_is_a_header_only_if_it_looks_like_one(tmp_path, capsys):
    region = tmp_path / "field.csv"
    out = tmp_path / "o"
    square = "0,0\n60,0\n60,40\n0,40\n"
    # A BOM is dropped: the first row is data, and the region keeps its 4 corners (2400 m²).
    for text in ("\ufeff" + square, "x,y\n" + square, "\ufeffeast (m), north (m)\n" + square):
        region.write_text(text, encoding="utf-8")
        assert main(["survey", str(region), "--altitude", "40", "--out", str(out), "--quiet", "--json",
                     "--origin", "30.28", "-97.74", "0"]) == 0
        capsys.readouterr()
        # The survey polygon of the .plan: the four corners, not three (the old reader took a first row
        # with a BOM for a header). Its vertices round-trip to 1e-7 m, so the area to 1e-8 relative.
        plan = json.loads((out / "survey.plan").read_text())
        area = Region.from_qgc_plan(plan, origin=(30.28, -97.74, 0.0)).area
        assert area == pytest.approx(2400.0, rel=1e-8)
    for text, line in (("6O,0\n60,0\n60,40\n0,40\n", 1), ("x,y,z\n" + square, 1), ("0,0\n60,0,5\n", 2)):
        region.write_text(text)
        bad = tmp_path / "bad"
        assert main(["survey", str(region), "--altitude", "40", "--out", str(bad), "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("tofly: error:") and f"line {line}:" in err and "\n" not in err
        assert not bad.exists()
