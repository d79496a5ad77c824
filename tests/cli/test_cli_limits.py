"""The limit flags of ``tofly plan`` and ``tofly survey`` end to end, through ``tofly.cli.main``.

What the commands write is read back with ``csv``/``json`` and checked against the flags themselves
(every sampled speed and tilt within them), never against tofly's own numbers.
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
from tofly.cli import main

WAYPOINTS = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 12.0], [10.0, 8.0, 12.0], [0.0, 8.0, 10.0]])
#: The flown samples are from the verified trajectory: its limits hold to 1e-7 relative
#: (tofly.verify.LIMIT_RTOL), and the CSV's %.17g loses nothing.
RTOL = 1e-7


def _error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("tofly: error: "), err
    return lines[0]


def test_plan_with_limits_flies_within_them(tmp_path, capsys):
    wp = tmp_path / "wp.csv"
    np.savetxt(wp, WAYPOINTS, delimiter=",")
    out = tmp_path / "traj.csv"
    argv = ["plan", str(wp), "--max-speed", "3", "--max-tilt", "40", "--max-thrust-rate", "25",
            "--hover-ends", "--csv", str(out), "--dt", "0.01", "--json"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["method"] == "direct"
    assert summary["limits"]["max_speed"] == 3.0 and summary["limits"]["hover_ends"] is True
    assert summary["lower_bound_s"] <= summary["duration_s"]
    with out.open() as f:
        rows = list(csv.DictReader(f))
    vel = np.array([[float(r[k]) for k in ("vx", "vy", "vz")] for r in rows])
    acc = np.array([[float(r[k]) for k in ("ax", "ay", "az")] for r in rows])
    thrust = acc - np.array([0.0, 0.0, -9.8])  # the CLI flies the paper's drone: g = 9.8 along -z
    assert np.max(np.linalg.norm(vel, axis=1)) <= 3.0 * (1 + RTOL)
    cos_tilt = thrust[:, 2] / np.linalg.norm(thrust, axis=1)
    assert math.degrees(math.acos(min(1.0, float(np.min(cos_tilt))))) <= 40.0 + 1e-4
    # Hover at both ends: the first and last thrust is -g.
    np.testing.assert_allclose(thrust[[0, -1]], [[0, 0, 9.8]] * 2, atol=1e-6)


def test_plan_without_limit_flags_is_the_paper_model(tmp_path, capsys):
    wp = tmp_path / "wp.csv"
    np.savetxt(wp, WAYPOINTS, delimiter=",")
    assert main(["plan", str(wp), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["method"] == "optimal" and "limits" not in summary


def test_bad_limit_flags_exit_2_with_one_line(tmp_path, capsys):
    wp = tmp_path / "wp.csv"
    np.savetxt(wp, WAYPOINTS, delimiter=",")
    assert main(["plan", str(wp), "--hover-ends"]) == 2
    assert "needs max_thrust_rate" in _error_line(capsys.readouterr().err)
    assert main(["plan", str(wp), "--max-tilt", "100"]) == 2
    assert "at most 90" in _error_line(capsys.readouterr().err)
    assert main(["plan", str(wp), "--max-speed", "-1"]) == 2
    assert "max_speed" in _error_line(capsys.readouterr().err)


def test_survey_with_a_speed_limit(tmp_path, capsys):
    region = tmp_path / "region.csv"
    region.write_text("0,0\n30,0\n30,20\n0,20\n")
    out = tmp_path / "out"
    assert main(["survey", str(region), "--altitude", "15", "--out", str(out), "--max-speed", "3", "--json",
                 "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["limits"]["max_speed"] == 3.0
    assert summary["max_capture_speed_m_s"] <= 3.0 * (1 + RTOL)
    with (out / "trajectory.csv").open() as f:
        rows = list(csv.DictReader(f))
    speed = np.linalg.norm([[float(r[k]) for k in ("vx", "vy", "vz")] for r in rows], axis=1)
    assert np.max(speed) <= 3.0 * (1 + RTOL)


def test_plan_with_a_tracking_bound(tmp_path, capsys):
    """``--max-tracking-error`` plans against the Crazyflie's measured model: the summary carries the bound
    and the model, and the flight is within the other flags (checked on the CSV as above)."""
    wp = tmp_path / "wp.csv"
    np.savetxt(wp, WAYPOINTS[:3], delimiter=",")
    out = tmp_path / "traj.csv"
    argv = ["plan", str(wp), "--max-thrust-rate", "15", "--max-tilt", "50", "--hover-ends",
            "--max-tracking-error", "0.3", "--csv", str(out), "--dt", "0.01", "--json"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["method"] == "direct" and summary["limits"]["max_tracking_error"] == 0.3
    assert summary["limits"]["tracking"]["kp"] == [6.5, 6.5, 15.0]  # the Crazyflie's SE3 gains
    with out.open() as f:
        rows = list(csv.DictReader(f))
    acc = np.array([[float(r[k]) for k in ("ax", "ay", "az")] for r in rows])
    thrust = acc - np.array([0.0, 0.0, -9.8])
    cos_tilt = thrust[:, 2] / np.linalg.norm(thrust, axis=1)
    assert math.degrees(math.acos(min(1.0, float(np.min(cos_tilt))))) <= 50.0 + 1e-4
    assert main(["plan", str(wp), "--max-tracking-error", "0.3"]) == 2
    assert "needs max_thrust_rate" in _error_line(capsys.readouterr().err)
    assert main(["plan", str(wp), "--max-thrust-rate", "15", "--max-tracking-error", "0.3",
                 "--tracking-vehicle", "hummingbird"]) == 2
    assert "no measured tracking model" in _error_line(capsys.readouterr().err)
    assert main(["plan", str(wp), "--max-thrust-rate", "15", "--tracking-vehicle", "crazyflie"]) == 2
    assert "needs --max-tracking-error" in _error_line(capsys.readouterr().err)
