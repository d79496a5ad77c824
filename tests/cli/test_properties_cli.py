"""Property tests of the command line: ``tofly plan``, ``survey``, ``demo`` and ``report``.

The contract: exit code 0 with every output complete, or exit code 2 with a one-line message on stderr
and no output file left behind (nor a staging file or directory); on Ctrl-C, exit code 130 with a
one-line message and no output. The commands run in-process through ``tofly.cli.main(argv)``
(``SystemExit`` caught, any other exception is a breach), and once through the installed ``tofly``
entry point. Outputs are checked independently: the CSV trajectory against the waypoints it was asked
to fly, the mission files by reading them back, the JSON summaries by parsing them.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import subprocess
import sys
import traceback
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
import tofly
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from properties import log_uniform, must, norm, scaled_vectors, unit_vectors
from tofly.cli import main
from tofly.io import qgc


def file_settings(**kwargs: object) -> settings:
    """The profile's settings, with the tmp_path fixture shared by a test's examples (each cleans it)."""
    return settings(
        suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow], **kwargs
    )


#: Positions in a trajectory CSV are written with 17 significant digits, and the planner passes every
#: waypoint to 1e-6 m (plan.py's WAYPOINT_TOL).
WAYPOINT_TOL = 1e-6


def _clear(d: Path) -> None:
    """Empty ``d`` (without shutil.rmtree, which tofly itself uses: a test may replace it)."""
    for root, dirs, files in os.walk(d, topdown=False):
        for name in files:
            os.unlink(os.path.join(root, name))
        for name in dirs:
            os.rmdir(os.path.join(root, name))


def _listing(d: Path) -> list[str]:
    return sorted(str(p.relative_to(d)) for p in d.rglob("*"))


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``tofly.cli.main(argv)`` in-process: (exit code, stdout, stderr); other exceptions fail."""
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main(argv)
            except SystemExit as e:  # argparse
                rc = e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    except Exception as e:  # noqa: BLE001 - every other type breaks the contract
        tb = "".join(traceback.format_exception(e))
        raise AssertionError(
            f"contract broken: tofly {' '.join(argv)} raised {type(e).__name__}: {e}\n{tb}"
        ) from e
    return rc, out.getvalue(), err.getvalue()


def assert_failed_cleanly(rc: int, err: str, argv: list[str], code: int = 2) -> None:
    """Exit code ``code`` and exactly one non-empty line on stderr (no traceback, no usage block)."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == code, f"tofly {' '.join(argv)} exited {rc}, not {code}; stderr: {err!r}"
    assert len(lines) == 1, f"tofly {' '.join(argv)}: stderr is not one line: {err!r}"
    assert lines[0].startswith("tofly"), lines[0]


# --------------------------------------------------------------------------------------------------
# Waypoint files


@st.composite
def waypoint_sets(draw: st.DrawFn) -> np.ndarray:
    """2 to 5 waypoints 0.5 m to 100 m apart (the CLI plans them with the paper's drone)."""
    n = draw(st.integers(2, 5))
    start = draw(scaled_vectors(-1, 2))
    steps = [draw(st.builds(lambda u, s: u * s, unit_vectors(), log_uniform(-0.3, 2))) for _ in range(n - 1)]
    return np.vstack([start, start + np.cumsum(steps, axis=0)])


@st.composite
def waypoint_files(draw: st.DrawFn, wp: np.ndarray) -> tuple[bytes, str, int]:
    """A file holding ``wp``: ``(bytes, suffix, number of data rows)`` in CSV or whitespace text
    (optional header, BOM, CRLF, blank lines, odd number formats), or as a QGC .plan or WPL mission."""
    kind = draw(st.sampled_from(["csv", "csv", "ws", "plan", "wpl"]))
    if kind == "plan":
        text = json.dumps(qgc.write_qgc_plan(None, wp, (47.0, 8.0, 400.0), cruise_speed=5.0))
        return text.encode(), ".plan", len(wp)
    if kind == "wpl":
        return qgc.write_wpl(None, wp, (47.0, 8.0, 400.0)).encode(), ".waypoints", len(wp)
    sep = "," if kind == "csv" else draw(st.sampled_from([" ", "\t", "  "]))
    fmt = draw(st.sampled_from(["{!r}", "{:.17g}", "{:.17e}", "+{!r}"]))

    def number(x: float) -> str:
        s = fmt.format(float(x))
        return s.replace("+-", "-")

    lines = [sep.join(number(x) for x in row) for row in wp]
    if draw(st.booleans()):
        lines.insert(0, draw(st.sampled_from(["x,y,z", "x y z", "# east north up", "px,py,pz"])))
    if draw(st.booleans()):
        lines.append("")
    text = draw(st.sampled_from(["\n", "\r\n"])).join(lines) + draw(st.sampled_from(["", "\n", "\n\n"]))
    if draw(st.booleans()):
        text = "\ufeff" + text
    return text.encode("utf-8"), draw(st.sampled_from([".csv", ".txt", ".xyz"])), len(wp)


def check_trajectory_csv(path: Path, wp: np.ndarray, duration: float, dt: float) -> None:
    """The CSV flies the waypoints: it starts at the first, ends at the last, passes near every one."""
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[0].split(",")[:10] == ["t", "px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az"]
    table = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    t, pos, vel = table[:, 0], table[:, 1:4], table[:, 4:7]
    assert t[0] == 0.0 and t[-1] == pytest.approx(duration, rel=1e-15)
    assert np.all(np.diff(t) > 0)
    # Rows every dt (the last one at the duration): the count is ceil(duration / dt) + 1, give or take
    # the rounding of a multiple of dt that lands on the duration.
    assert abs(len(t) - (math.ceil(duration / dt) + 1)) <= 1
    assert norm(pos[0] - wp[0]) <= WAYPOINT_TOL and norm(pos[-1] - wp[-1]) <= WAYPOINT_TOL
    vmax = float(np.max(norm(vel, axis=1)))
    for w in wp[1:-1]:
        # Some row lies within half a step of flight of each waypoint (plus the waypoint tolerance).
        assert float(np.min(norm(pos - w, axis=1))) <= 0.5 * vmax * dt * 1.01 + WAYPOINT_TOL, w


def _data_rows(raw: bytes) -> int | None:
    """How many rows of three numbers a text file holds, counting a first line as data when any of its
    fields is a number (after dropping a BOM); None when that is ambiguous (not text)."""
    try:
        text = raw.decode("utf-8").lstrip("\ufeff")
    except UnicodeDecodeError:
        return None
    rows = 0
    for line in text.splitlines():
        parts = line.replace(",", " ").split()
        if not parts:
            continue
        try:
            [float(p) for p in parts]
            rows += 1
        except ValueError:
            pass
    return rows


@file_settings(max_examples=15)
@given(waypoint_sets(), st.data(), st.sampled_from([0.05, 0.01, 0.2]), st.booleans())
def test_cli_plan_writes_a_complete_trajectory(tmp_path, wp, data, dt, speed_cap):
    _clear(tmp_path)
    raw, suffix, n = data.draw(waypoint_files(wp))
    src = tmp_path / f"wp{suffix}"
    src.write_bytes(raw)
    out = tmp_path / "traj.csv"
    argv = ["plan", str(src), "--csv", str(out), "--dt", repr(dt), "--json"]
    if speed_cap:
        argv += ["--speed-cap", "30"]
    rc, stdout, err = run_cli(argv)
    assert rc == 0, f"tofly {' '.join(argv)} exited {rc}: {err}"
    summary = json.loads(stdout)
    assert summary["waypoints"] == n, f"planned {summary['waypoints']} waypoints, the file holds {n}"
    # The same plan through the library, on the same numbers (text reads back exactly; a mission holds
    # the points to 1e-6 m, so it is compared with what reads back from it): the same deterministic
    # computation, equal to rounding.
    wp_in = _read_back(src) if suffix in (".plan", ".waypoints") else wp
    assert float(np.max(np.abs(wp_in - wp))) <= WAYPOINT_TOL
    want = must(
        tofly.plan, wp_in, accel_max=10.5, gravity=(0.0, 0.0, -9.8), speed_cap=30.0 if speed_cap else None
    )
    assert summary["duration_s"] == pytest.approx(want.duration, rel=1e-12)
    check_trajectory_csv(out, wp_in, summary["duration_s"], dt)
    assert _listing(tmp_path) == sorted([src.name, out.name])


def _read_back(src: Path) -> np.ndarray:
    return (qgc.read_qgc_plan if src.suffix == ".plan" else qgc.read_wpl)(src)[0]


_BAD_WAYPOINT_TEXT = [
    b"",
    b"\n\n",
    b"x,y,z\n",
    b"0,0,0\n",
    b"0,0,0\n1,1\n",
    b"0,0,0\n1,1,1,1\n",
    b"0,0,0\nnan,0,0\n",
    b"0,0,0\ninf,1,1\n",
    b"0,0,0\n1e400,0,0\n",
    b"0,0,0\n0,0,0\n",
    b"0,0,0\n1,1,x\n",
    b"\xff\xfe\x00\x01",
    b"0,0,0\n1,2,3\n\xe9\n",
    b"1,2,x\n0,0,0\n5,5,5\n",
    b"\xef\xbb\xbf1,2,x\n0,0,0\n5,5,5\n",
    b"0,0,0\n" + b"9" * 5000 + b",0,0\n",
    b"0 0 0\n1j 0 0\n",
    b"0,0,0\n0x10,0,0\n",
]


@pytest.mark.parametrize("suffix", [".csv", ".plan", ".waypoints", ".txt"])
@pytest.mark.parametrize("raw", [*_BAD_WAYPOINT_TEXT, b"\xef\xbb\xbf0,0,0\n5,5,5\n9,0,0\n"])
def test_cli_plan_on_bad_waypoint_files_fails_cleanly_or_plans_every_row(tmp_path, raw, suffix):
    """A file the planner cannot read is exit 2 with one line and no CSV; a file it reads is planned
    with every row of three numbers in it: a first line with a number in it is data, not a header."""
    _clear(tmp_path)
    src = tmp_path / f"wp{suffix}"
    src.write_bytes(raw)
    out = tmp_path / "traj.csv"
    argv = ["plan", str(src), "--csv", str(out), "--json"]
    rc, stdout, err = run_cli(argv)
    if rc == 0:
        summary = json.loads(stdout)
        rows = _data_rows(raw) if suffix in (".csv", ".txt") else None
        if rows is not None:
            assert summary["waypoints"] == rows, (
                f"{raw[:60]!r}: planned {summary['waypoints']} waypoints, the file has {rows} rows of numbers"
            )
        assert out.exists()
    else:
        assert_failed_cleanly(rc, err, argv)
        assert _listing(tmp_path) == [src.name], "an output was left behind"


_BAD_PLAN_OPTIONS: list[list[str]] = [
    ["--dt", "0"],
    ["--dt", "-1"],
    ["--dt", "nan"],
    ["--dt", "inf"],
    ["--dt", "1e-300"],
    ["--dt", "1e-12"],
    ["--accel-max", "0"],
    ["--accel-max", "-3"],
    ["--accel-max", "nan"],
    ["--accel-max", "inf"],
    ["--accel-max", "1e300"],
    ["--accel-max", "9.8"],
    ["--accel-max", "5"],
    ["--speed-cap", "-1"],
    ["--speed-cap", "nan"],
    ["--gravity", "nan", "0", "0"],
    ["--gravity", "0", "0", "1e400"],
    ["--switching-points", "0"],
    ["--switching-points", "100000"],
    ["--method", "nlp", "--switching-points", "0"],
    [],  # controls: valid, so the run must complete
    ["--dt", "0.5", "--speed-cap", "3"],
]


@pytest.mark.parametrize("target", ["fresh", "exists", "missing_dir", "is_dir", "is_input"])
@pytest.mark.parametrize("opts", _BAD_PLAN_OPTIONS)
def test_cli_plan_on_bad_options_fails_cleanly(tmp_path, opts, target):
    """Bad options, or a --csv target that cannot be written (in a missing directory, a directory, the
    input itself, which tofly never overwrites): exit 2, one line, and the directory as it was. An
    existing CSV is replaced only by a complete one."""
    _clear(tmp_path)
    src = tmp_path / "wp.csv"
    src.write_text("0,0,0\n10,0,5\n10,10,5\n")
    out = {
        "fresh": tmp_path / "traj.csv",
        "exists": tmp_path / "traj.csv",
        "missing_dir": tmp_path / "no" / "t.csv",
        "is_dir": tmp_path / "d",
        "is_input": src,
    }[target]
    if target == "exists":
        out.write_text("old")
    if target == "is_dir":
        out.mkdir()
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    argv = ["plan", str(src), "--csv", str(out), "--quiet", *opts]
    rc, _, err = run_cli(argv)
    if rc == 0:
        # Creating a missing directory for the CSV is fine; writing over a directory or the input is not.
        assert target in ("fresh", "exists", "missing_dir"), f"wrote over {target}"
        # Valid options (accel_max 1e300 may plan): the output is complete, the input untouched.
        lines = out.read_text().splitlines()
        assert lines[0].startswith("t,px,py,pz") and len(lines) >= 3
        assert float(lines[-1].split(",")[3]) == pytest.approx(5.0, abs=WAYPOINT_TOL)
        assert src.read_bytes() == before[src]
    else:
        assert opts not in ([], ["--dt", "0.5", "--speed-cap", "3"]) or target not in ("fresh", "exists"), err
        assert_failed_cleanly(rc, err, argv)
        after = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
        assert after == before, "a failed run changed or left files"


@pytest.mark.parametrize(
    "argv",
    [
        ["plan"],
        ["plan", "--accel-max", "abc", "WP"],
        ["plan", "WP", "--gravity", "1", "2"],
        ["survey", "WP"],
        ["nosuchcommand"],
        [],
        ["plan", "WP", "--method", "fast"],
        ["demo", "--out"],
    ],
)
def test_cli_usage_errors_are_one_line(tmp_path, argv):
    """argparse's own errors: exit 2 and, as for every other error, one line on stderr."""
    _clear(tmp_path)
    (tmp_path / "wp.csv").write_text("0,0,0\n1,1,1\n")
    argv = [str(tmp_path / "wp.csv") if a == "WP" else a for a in argv]
    rc, _, err = run_cli(argv)
    assert_failed_cleanly(rc, err, argv)
    assert _listing(tmp_path) == ["wp.csv"]


# --------------------------------------------------------------------------------------------------
# Survey


@st.composite
def region_files(draw: st.DrawFn) -> tuple[str, str, list[str]]:
    """A small field (40 m to 150 m across) as GeoJSON, KML or an ENU CSV: ``(text, suffix, extra argv)``."""
    k = draw(st.integers(3, 8))
    size = draw(st.floats(40.0, 150.0))
    t = 2 * np.pi * (np.arange(k) + np.array(draw(st.lists(st.floats(0.0, 0.4), min_size=k, max_size=k)))) / k
    r = size * np.array(draw(st.lists(st.floats(0.6, 1.0), min_size=k, max_size=k)))
    xy = np.column_stack([r * np.cos(t), r * np.sin(t)])
    import pymap3d

    origin = (30.28, -97.74, 150.0)
    lat, lon, _ = pymap3d.enu2geodetic(xy[:, 0], xy[:, 1], 0.0, *origin)
    kind = draw(st.sampled_from(["geojson", "kml", "csv"]))
    if kind == "geojson":
        ring = [[float(a), float(b)] for a, b in zip(lon, lat, strict=True)]
        return json.dumps({"type": "Polygon", "coordinates": [ring + ring[:1]]}), ".geojson", []
    if kind == "kml":
        coords = " ".join(f"{float(a)!r},{float(b)!r},0" for a, b in zip(lon, lat, strict=True))
        text = (
            '<?xml version="1.0" encoding="UTF-8"?><kml xmlns="http://www.opengis.net/kml/2.2"><Placemark>'
            f"<Polygon><outerBoundaryIs><LinearRing><coordinates>{coords}</coordinates></LinearRing>"
            "</outerBoundaryIs></Polygon></Placemark></kml>"
        )
        return text, ".kml", []
    text = "x,y\n" + "\n".join(f"{a!r},{b!r}" for a, b in xy.tolist())
    return text, ".csv", ["--origin", *map(str, origin)]


SURVEY_OUTPUTS = {
    "survey.plan",
    "survey.waypoints",
    "trajectory.csv",
    "trajectory.json",
    "survey.png",
    "summary.json",
}


@file_settings(max_examples=3)
@given(region_files(), st.floats(30.0, 80.0), st.sampled_from(["lawnmower", "spiral"]))
def test_cli_survey_writes_every_output(tmp_path, region, altitude, pattern):
    _clear(tmp_path)
    text, suffix, extra = region
    src = tmp_path / f"field{suffix}"
    src.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    argv = [
        "survey",
        str(src),
        "--altitude",
        repr(altitude),
        "--pattern",
        pattern,
        "--out",
        str(out),
        "--json",
        "--quiet",
        *extra,
    ]
    rc, stdout, err = run_cli(argv)
    assert rc == 0, f"tofly {' '.join(argv)} exited {rc}: {err}"
    assert {p.name for p in out.iterdir()} == SURVEY_OUTPUTS
    summary = json.loads(stdout)
    assert json.loads((out / "summary.json").read_text()) == summary
    wp, _ = must(qgc.read_qgc_plan, out / "survey.plan")
    wp2, _ = must(qgc.read_wpl, out / "survey.waypoints")
    assert len(wp) == len(wp2) == summary["capture_points"]
    # The two missions store the same points (each to its documented 1e-6 m).
    assert float(np.max(np.abs(wp - wp2))) <= 2e-6
    traj = json.loads((out / "trajectory.json").read_text())
    duration = traj["t"][-1]
    assert duration == pytest.approx(summary["flight_time_s"], rel=1e-12)
    check_trajectory_csv(out / "trajectory.csv", wp, duration, 0.02)
    assert (out / "survey.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _listing(tmp_path) == sorted([src.name, "out", *(f"out/{n}" for n in SURVEY_OUTPUTS)])


_BAD_REGIONS = [
    (b"", ".geojson"),
    (b"{", ".geojson"),
    (b"[" * 100_000 + b"]" * 100_000, ".geojson"),
    (b"\xff\xfe", ".kml"),
    (
        b'{"type": "Polygon", "coordinates": [[[-97.74, 30.28], [-97.7385, 30.281], [-97.7385, 30.28], '
        b"[-97.74, 30.281], [-97.74, 30.28]]]}",
        ".geojson",
    ),
    (
        b'{"type": "Polygon", "coordinates": [[[-97.74, 30.28], [1'
        + b"0" * 400
        + b", 30.281], [-97.7385, 30.28]]]}",
        ".geojson",
    ),
    (b"<kml><Polygon/></kml>", ".kml"),
    (b"x,y\n0,0\n1,1\n", ".csv"),
    (b"0,0\n100,0\n100,nan\n", ".csv"),
    (b"0,0\n100,0\n0,100\n", ".shp"),
    (b'{"fileType": "Plan", "mission": {"items": []}}', ".plan"),
]


_BAD_SURVEY_OPTIONS: list[list[str]] = [
    ["--altitude", "0"],
    ["--altitude", "-5"],
    ["--altitude", "nan"],
    ["--altitude", "1e-300"],
    ["--altitude", "1e-3"],
    ["--altitude", "1e300"],
    ["--altitude", "40", "--overlap", "100", "70"],
    ["--altitude", "40", "--overlap", "-1", "70"],
    ["--altitude", "40", "--camera", "1,2,3"],
    ["--altitude", "40", "--camera", "0,0,0,0,0"],
    ["--altitude", "40", "--camera", "nan,1,1,1,1"],
    ["--gsd", "0"],
    ["--gsd", "1e-9"],
    ["--altitude", "40", "--accel-max", "1"],
    ["--altitude", "40", "--pattern", "orbit"],
    ["--altitude", "40", "--exposure", "-1"],
    ["--altitude", "40", "--origin", "91", "0", "0"],
]


_SURVEY_CASES = [(r, ["--altitude", "40"]) for r in _BAD_REGIONS] + [
    ((b"x,y\n0,0\n100,0\n100,80\n0,80\n", ".csv"), o) for o in _BAD_SURVEY_OPTIONS
]


@pytest.mark.parametrize("case", _SURVEY_CASES)
def test_cli_survey_on_bad_input_fails_cleanly(tmp_path, case):
    _clear(tmp_path)
    (raw, suffix), opts = case
    src = tmp_path / f"field{suffix}"
    src.write_bytes(raw)
    out = tmp_path / "out"
    argv = ["survey", str(src), *opts, "--out", str(out), "--quiet"]
    rc, _, err = run_cli(argv)
    if rc == 0:
        assert {p.name for p in out.iterdir()} == SURVEY_OUTPUTS
    else:
        # An ENU region without --origin warns on stderr first: that line is not an error message.
        err = "\n".join(ln for ln in err.splitlines() if not ln.startswith("tofly: warning:"))
        assert_failed_cleanly(rc, err, argv)
        assert _listing(tmp_path) == [src.name], "an output or a staging directory was left behind"


# --------------------------------------------------------------------------------------------------
# demo and report


@pytest.mark.parametrize("as_json", [False, True])
@pytest.mark.parametrize("where", ["new", "existing_dir", "existing_file", "nested"])
def test_cli_demo(tmp_path, where, as_json):
    _clear(tmp_path)
    out = {
        "new": tmp_path / "d",
        "existing_dir": tmp_path / "d",
        "existing_file": tmp_path / "f",
        "nested": tmp_path / "a" / "b",
    }[where]
    if where == "existing_dir":
        out.mkdir()
    if where == "existing_file":
        out.write_text("keep")
    argv = ["demo", "--out", str(out)] + (["--json"] if as_json else [])
    before = _listing(tmp_path)
    rc, stdout, err = run_cli(argv)
    if where == "existing_file":
        assert_failed_cleanly(rc, err, argv)
        assert _listing(tmp_path) == before and out.read_text() == "keep"
        return
    assert rc == 0, err
    assert (out / "demo.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    if as_json:
        assert json.loads(stdout)["duration_s"] > 0


@pytest.mark.parametrize(
    "raw",
    [
        b"0,0,0\n5,0,1\n5,4,2\n",
        b"",
        b"0,0,0\n",
        b"0,0,0\nnan,1,1\n",
        b"\xff",
        b"0,0,0\n0,0,0\n",
        b"0,0,0\n1,1\n",
    ],
)
def test_cli_report(tmp_path, raw):
    """A report from a small waypoint file (one example: it plans ~26 times and draws 8 figures), and bad
    waypoint files, which must fail before anything is written."""
    _clear(tmp_path)
    src = tmp_path / "wp.csv"
    src.write_bytes(raw)
    out = tmp_path / "rep"
    argv = ["report", "--waypoints", str(src), "--out", str(out), "--json"]
    rc, stdout, err = run_cli(argv)
    if rc == 0:
        summary = json.loads(stdout)
        names = {p.name for p in out.iterdir()}
        assert {"report.md", "summary.json"} <= names and len([n for n in names if n.endswith(".png")]) == 8
        assert json.loads((out / "summary.json").read_text()) == summary
    else:
        assert_failed_cleanly(rc, err, argv)
        assert _listing(tmp_path) == ["wp.csv"]


# --------------------------------------------------------------------------------------------------
# Ctrl-C, and the installed entry point


@pytest.mark.parametrize("when", ["plan", "write", "move"])
@pytest.mark.parametrize("command", ["plan", "survey"])
def test_cli_interrupted_leaves_nothing(tmp_path, command, when):
    """KeyboardInterrupt raised while planning, while writing a file, or while moving the outputs into
    place (a Ctrl-C at that moment): exit 130, one line, and no output or staging file."""
    _clear(tmp_path)
    if command == "plan":
        src = tmp_path / "wp.csv"
        src.write_text("0,0,0\n10,0,5\n10,10,5\n")
        argv = ["plan", str(src), "--csv", str(tmp_path / "traj.csv"), "--quiet"]
    else:
        src = tmp_path / "f.csv"
        src.write_text("x,y\n0,0\n60,0\n60,50\n0,50\n")
        argv = [
            "survey",
            str(src),
            "--altitude",
            "40",
            "--out",
            str(tmp_path / "out"),
            "--quiet",
            "--origin",
            "30",
            "-97",
            "100",
        ]
    # tofly.plan is the function; its module is reached through sys.modules.
    owner, name = {
        "plan": (sys.modules["tofly.planner"], "verify_as_made"),
        "write": (os, "fsync"),
        "move": (os, "replace"),
    }[when]

    with mock.patch.object(owner, name, side_effect=KeyboardInterrupt):
        rc, _, err = run_cli(argv)
    err = "\n".join(ln for ln in err.splitlines() if not ln.startswith("tofly: warning:"))
    assert_failed_cleanly(rc, err, argv, code=130)
    assert _listing(tmp_path) == [src.name], "an interrupted run left files behind"


@pytest.mark.parametrize("good", [True, False])
def test_tofly_entry_point(tmp_path, good):
    """The installed console script: exit 0 with the CSV, or exit 2 with one line and nothing written."""
    exe = Path(sys.executable).with_name("tofly")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "tofly.cli"]
    src = tmp_path / "wp.csv"
    src.write_text("0,0,0\n10,0,5\n10,10,5\n" if good else "0,0,0\nnan,0,0\n")
    out = tmp_path / "traj.csv"
    proc = subprocess.run(
        [*cmd, "plan", str(src), "--csv", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONWARNINGS": "ignore"},
    )
    if good:
        assert proc.returncode == 0, proc.stderr
        assert out.read_text().startswith("t,px,py,pz")
    else:
        assert_failed_cleanly(proc.returncode, proc.stderr, ["plan", str(src)])
        assert not out.exists()
