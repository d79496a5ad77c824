"""``tofly fly`` end to end: the trajectory.json that ``tofly plan --trajectory`` writes, flown in rotorpy.

What it writes is read back (``json``, the PNG signature) and checked against :func:`tofly.sim.track` on the
same file, so the command reports what the library measures. Bad input exits 2 with one line
``tofly: error: ...`` and writes nothing.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tofly.cli import main
from tofly.io import read_trajectory_json
from tofly.sim import Vehicle, track

pytest.importorskip("rotorpy", reason="rotorpy is the optional extra tofly[sim]")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
CF = Vehicle.preset("crazyflie")
#: A 1.6 m hop, at rest at both ends, at 55 % of the Crazyflie's thrust (about 1.5 s).
HOP = "0,0,1\n1.5,0.5,1.3\n"


def _error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("tofly: error: "), err
    return lines[0]


def _plan(tmp_path: Path, gravity: str = "-9.81", accel: float | None = None) -> Path:
    (tmp_path / "wp.csv").write_text(HOP)
    out = tmp_path / "trajectory.json"
    a = CF.accel_max(0.55) if accel is None else accel
    assert main(["plan", str(tmp_path / "wp.csv"), "--accel-max", repr(a), "--gravity", "0", "0", gravity,
                 "--trajectory", str(out), "--quiet", "--json"]) == 0
    return out


def test_fly_writes_the_plot_and_the_summary_of_tracks_measurement(tmp_path, capsys):
    traj = _plan(tmp_path)
    capsys.readouterr()
    out = tmp_path / "flown"
    assert main(["fly", str(traj), "--vehicle", "crazyflie", "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert sorted(p.name for p in out.iterdir()) == ["fly.png", "summary.json"]
    assert (out / "fly.png").read_bytes()[:8] == PNG_MAGIC
    summary = json.loads((out / "summary.json").read_text())
    assert summary == printed
    r = track(read_trajectory_json(traj), CF)  # deterministic: the same numbers exactly
    assert summary["max_error_m"] == r.max_error and summary["saturation"] == r.saturation
    assert summary["rms_error_m"] == r.rms_error and summary["max_body_rate_rad_s"] == r.max_body_rate
    assert summary["trackable"] is r.trackable() and summary["completed"] is True
    assert summary["vehicle"] == "crazyflie" and summary["controller"] == "se3"
    assert summary["duration_s"] == json.loads(traj.read_text())["t"][-1]
    assert summary["steps"] == r.time.size == round((r.duration + 1.0) * 100) + 1
    # The plan's bang-bang thrust is 55 % of the vehicle's throughout: recovered from the file's samples
    # (a linear interpolation of them, exact at the samples) to rounding.
    assert summary["thrust_fraction"] == pytest.approx(0.55, rel=1e-9)


def test_fly_prints_a_verdict(tmp_path, capsys):
    traj = _plan(tmp_path)
    capsys.readouterr()
    assert main(["fly", str(traj), "--out", str(tmp_path / "o"), "--settle", "0.5", "--rate", "200"]) == 0
    text = capsys.readouterr().out
    assert "tofly fly:" in text and "max error" in text and "rotor saturation" in text
    assert ("NOT trackable" in text) != (" trackable (" in text)
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["rate_hz"] == 200.0 and summary["settle_s"] == 0.5


def test_an_infeasible_plan_is_reported_untrackable(tmp_path, capsys):
    traj = _plan(tmp_path, accel=1.3 * CF.full_thrust_accel)
    capsys.readouterr()
    assert main(["fly", str(traj), "--out", str(tmp_path / "o"), "--json", "--settle", "0.5"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["trackable"] is False and s["saturation"] > 0.2 and s["thrust_fraction"] > 1.29


@pytest.mark.parametrize("case", ["missing", "not json", "gravity", "out is a file", "rate", "vehicle",
                                  "summary is a dir", "input is the output"])
def test_bad_input_exit_2_one_line_nothing_written(tmp_path, capsys, case):
    traj = _plan(tmp_path, gravity="-3.71" if case == "gravity" else "-9.81", accel=6.0 if case == "gravity"
                 else None)
    out = tmp_path / "o"
    args = ["fly", str(traj), "--out", str(out)]
    if case == "missing":
        args[1] = str(tmp_path / "nope.json")
    elif case == "not json":
        traj.write_text("{not json")
    elif case == "out is a file":
        out.write_text("x")
    elif case == "rate":
        args += ["--rate", "0"]
    elif case == "vehicle":
        args += ["--vehicle", "crazyfly"]
    elif case == "summary is a dir":
        (out / "summary.json").mkdir(parents=True)
    elif case == "input is the output":
        out.mkdir()
        traj = traj.rename(out / "summary.json")
        args[1] = str(traj)
    before = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    capsys.readouterr()
    if case == "vehicle":  # a usage error: argparse's one line, ``tofly fly: error: ...``, exit 2
        with pytest.raises(SystemExit) as exc:
            main(args)
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and err.startswith("tofly fly: error: ") and "crazyfly" in err
    else:
        assert main(args) == 2
        line = _error_line(capsys.readouterr().err)
        if case == "gravity":
            assert "gravity" in line
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")) == before


def test_without_rotorpy_exit_2_one_line_and_nothing_written(tmp_path):
    traj = _plan(tmp_path)
    code = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name == "rotorpy" or name.startswith("rotorpy."):
            raise ImportError(f"No module named {name!r} (blocked by the test)")
sys.meta_path.insert(0, Block())
from tofly.cli import main
sys.exit(main(sys.argv[1:]))
"""
    done = subprocess.run([sys.executable, "-c", code, "fly", str(traj), "--out", "o"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert "tofly[sim]" in _error_line(done.stderr)
    assert not (tmp_path / "o").exists()


def test_flown_path_follows_the_file(tmp_path):
    """The reference the CLI flies is the file's: its first and last positions are the hop's ends."""
    traj = read_trajectory_json(_plan(tmp_path))
    r = track(traj, CF, settle=0.2)
    assert np.allclose(r.reference_position[0], [0, 0, 1], atol=1e-6)
    assert np.allclose(r.reference_position[-1], [1.5, 0.5, 1.3], atol=1e-6)
