"""``tofly demo`` and ``tofly plan`` end to end, through ``tofly.cli.main(argv)``.

What the commands write is read back with the standard library (``csv``, ``json``) and numpy, and
checked against what the command was asked and against the independent reference of
``tests/reference.py`` (an SOCP on piecewise-constant thrust, sharing no code with tofly), never
against tofly's own result. Bad input exits 2 with one line ``tofly: error: ...`` and writes nothing.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import tofly
from cases import PAPER
from reference import min_time_reference
from tofly.cli import main
from tofly.io import read_trajectory_json

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
#: The plan's waypoints: a climbing turn, at rest at both ends.
WAYPOINTS = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 12.0], [10.0, 8.0, 12.0], [0.0, 8.0, 10.0]])
#: Every plan passes its waypoints to 1e-6 m (tofly.defaults.WAYPOINT_TOL, its verification), and the
#: CSV's %.17g reads back exactly: the first and last rows are the end waypoints to 1e-6 m.
WAYPOINT_TOL = 1e-6
#: At the ends the velocity is the given one, zero; verification holds the segment ends to 1e-9 of the
#: speed scale (|v| + accel_max T, ~50 m/s here), so 1e-6 m/s is generous and still far below any
#: real motion.
REST_TOL = 1e-6
#: The thrust bound holds to 1e-9 relative (tofly.defaults.THRUST_TOL); acceleration - gravity
#: recovers the thrust from the CSV to ~1e-15 relative.
THRUST_RTOL = 1e-9
#: min_time_reference is an upper bound on the true minimum time within its bisection tolerance
#: (1e-9 relative), a few 1e-5 relative above it at N = 300 (tests/reference.py); test_steer.py
#: accepts 1e-4 below it.
REF_ABOVE, REF_BELOW = 1e-9, 1e-4


def _error_line(err: str) -> str:
    """The one line of stderr, which must be a tofly error (no traceback)."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("tofly: error: "), err
    return lines[0]


# ------------------------------------------------------------------------------------------- demo
def test_demo_writes_its_plot_and_reports_the_minimum_time(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["demo", "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert [p.name for p in out.iterdir()] == ["demo.png"]
    png = (out / "demo.png").read_bytes()
    assert png[:8] == PNG_MAGIC and len(png) > 10_000  # an empty 120-dpi canvas is ~5 kB
    assert summary["plot"] == str(out / "demo.png")
    case = summary["case"]
    assert case["accel_max"] == PAPER["accel_max"] and tuple(case["gravity"]) == PAPER["gravity"]
    t_ref = min_time_reference(case["start_position"], case["start_velocity"], case["end_position"],
                               case["end_velocity"], case["accel_max"], case["gravity"], N=300)
    assert t_ref * (1 - REF_BELOW) <= summary["duration_s"] <= t_ref * (1 + REF_ABOVE)
    # The errors it reports of its own samples: the end state as verified, the thrust on its bound.
    assert summary["end_position_error_m"] <= WAYPOINT_TOL
    assert summary["end_velocity_error_m_s"] <= REST_TOL
    assert summary["max_thrust_error"] <= THRUST_RTOL * case["accel_max"]


def test_demo_text_names_the_drone_and_the_plot(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["demo", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "(10.5 m/s², g = 9.8 m/s²)" in text and f"plot                {out / 'demo.png'}" in text


def test_demo_into_a_file_exits_2_with_one_line(tmp_path, capsys):
    out = tmp_path / "out"
    out.write_text("mine")
    assert main(["demo", "--out", str(out)]) == 2
    assert "not a directory" in _error_line(capsys.readouterr().err)
    assert out.read_text() == "mine" and [p.name for p in tmp_path.iterdir()] == ["out"]


# ------------------------------------------------------------------------------------------- plan
def _waypoint_file(tmp_path: Path, rows: np.ndarray) -> Path:
    path = tmp_path / "wp.csv"
    path.write_text("x,y,z\n" + "".join(",".join(f"{v:g}" for v in row) + "\n" for row in rows))
    return path


@pytest.mark.parametrize("dt", [0.05, 0.013])
def test_plan_csv_is_the_dt_grid_from_the_first_waypoint_to_the_last(tmp_path, capsys, dt):
    wp = _waypoint_file(tmp_path, WAYPOINTS)
    out = tmp_path / "traj.csv"
    assert main(["plan", str(wp), "--csv", str(out), "--dt", str(dt), "--json", "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out)
    duration = summary["duration_s"]
    assert summary["waypoints"] == len(WAYPOINTS) and summary["csv"] == str(out)
    assert math.fsum(summary["segment_durations_s"]) == pytest.approx(duration, rel=1e-12)

    with out.open(newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t", "px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az"]
    assert {len(r) for r in rows[1:]} == {10}
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert len(table) == len(rows) - 1
    t, pos, vel, acc = table[:, 0], table[:, 1:4], table[:, 4:7], table[:, 7:10]
    # The --dt grid: the multiples of dt below the duration, then the duration itself.
    assert len(t) == math.ceil(duration / dt) + 1
    assert np.array_equal(t[:-1], np.arange(0.0, duration, dt)) and t[-1] == duration
    # From the first waypoint at rest to the last at rest.
    np.testing.assert_allclose(pos[0], WAYPOINTS[0], rtol=0, atol=WAYPOINT_TOL)
    np.testing.assert_allclose(pos[-1], WAYPOINTS[-1], rtol=0, atol=WAYPOINT_TOL)
    assert np.linalg.norm(vel[0]) <= REST_TOL and np.linalg.norm(vel[-1]) <= REST_TOL
    # The thrust bound at every row, from the CSV alone: thrust = acceleration - gravity.
    thrust = np.linalg.norm(acc - np.array(PAPER["gravity"]), axis=1)
    assert np.max(thrust) <= PAPER["accel_max"] * (1 + THRUST_RTOL)


def test_plan_trajectory_json_reads_back_as_the_plan(tmp_path, capsys):
    """``--trajectory`` writes trajectory.json on the --dt grid of the CSV, with the waypoints and the
    segment times: read back, it is the plan's own samples, exactly (repr floats), and a Flight."""
    wp = _waypoint_file(tmp_path, WAYPOINTS)
    out, table = tmp_path / "trajectory.json", tmp_path / "traj.csv"
    argv = ["plan", str(wp), "--trajectory", str(out), "--csv", str(table), "--dt", "0.02", "--json",
            "--quiet"]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["trajectory"] == str(out) and summary["csv"] == str(table)
    traj = tofly.plan(WAYPOINTS, **PAPER)  # the same plan, made here
    st = read_trajectory_json(out)
    assert isinstance(st, tofly.Flight) and st.duration == traj.duration == summary["duration_s"]
    assert np.array_equal(st.waypoints, WAYPOINTS)
    assert np.array_equal(st.segment_durations, traj.segment_durations)
    t = np.loadtxt(table, delimiter=",", skiprows=1)[:, 0]
    assert np.array_equal(st.times, t)  # the CSV's grid
    want = traj.sample(t)
    for name in ("position", "velocity", "acceleration", "thrust"):
        assert np.array_equal(getattr(st.samples, name), getattr(want, name)), name


def test_plan_writes_both_files_or_neither(tmp_path, capsys):
    wp = _waypoint_file(tmp_path, WAYPOINTS)
    (tmp_path / "traj.csv").write_text("old")
    # The JSON cannot be written (its directory is a file): the CSV is left as it was.
    argv = ["plan", str(wp), "--csv", str(tmp_path / "traj.csv"),
            "--trajectory", str(tmp_path / "wp.csv" / "t.json"), "--quiet"]
    assert main(argv) == 2
    _error_line(capsys.readouterr().err)
    assert (tmp_path / "traj.csv").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["traj.csv", "wp.csv"]
    # One file given for both: refused, nothing written.
    same = str(tmp_path / "out")
    assert main(["plan", str(wp), "--csv", same, "--trajectory", same, "--quiet"]) == 2
    assert "two outputs" in _error_line(capsys.readouterr().err)


def test_plan_time_lies_between_independent_bounds(tmp_path, capsys):
    wp = _waypoint_file(tmp_path, WAYPOINTS)
    assert main(["plan", str(wp), "--json", "--quiet"]) == 0
    duration = json.loads(capsys.readouterr().out)["duration_s"]
    rest = (0.0, 0.0, 0.0)
    # Above: stopping at every waypoint is one way to fly the path, so the optimum is no slower than
    # the sum of the reference's rest-to-rest times. Below: no path through the waypoints is faster
    # than flying straight from the first to the last.
    stops = [min_time_reference(a, rest, b, rest, PAPER["accel_max"], PAPER["gravity"], N=300)
             for a, b in zip(WAYPOINTS[:-1], WAYPOINTS[1:], strict=True)]
    direct = min_time_reference(WAYPOINTS[0], rest, WAYPOINTS[-1], rest, PAPER["accel_max"],
                                PAPER["gravity"], N=300)
    assert direct * (1 - REF_BELOW) <= duration <= math.fsum(stops) * (1 + REF_ABOVE)
    assert duration < math.fsum(stops)  # strictly: the optimum does not stop at the corners


def test_plan_of_a_single_waypoint_exits_2_with_one_line(tmp_path, capsys):
    wp = _waypoint_file(tmp_path, WAYPOINTS[:1])
    out = tmp_path / "traj.csv"
    assert main(["plan", str(wp), "--csv", str(out), "--quiet"]) == 2
    assert "at least 2 waypoints" in _error_line(capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["wp.csv"]
