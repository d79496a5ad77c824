"""The CLI's edges (issue 13): waypoint CSV headers, hostile JSON, a missing matplotlib, and outputs.

Every CLI failure must exit 2 with one line "tofly: error: ..." on stderr, and write nothing. Files
must get the modes the umask gives (``os.stat``), and no output may overwrite an input.
"""

from __future__ import annotations

import csv
import errno
import io
import json
import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from tofly import InvalidInputError, OutputError, ToflyError
from tofly.cli import main
from tofly.io import read_waypoints, write_qgc_plan, write_trajectory_csv, write_wpl
from tofly.survey import Camera

# A 40 m square field near Austin (a few capture points at 40 m altitude: fast).
SQUARE = {"type": "Polygon", "coordinates": [[[-97.74, 30.28], [-97.7396, 30.28], [-97.7396, 30.28036],
                                              [-97.74, 30.28036], [-97.74, 30.28]]]}
SURVEY = ["--altitude", "40", "--quiet"]
ROWS = [[0.0, 0.0, 10.0], [10.0, 0.0, 10.0], [20.0, 5.0, 12.0]]


def _error_line(err: str) -> str:
    """The one line of stderr, which must be a tofly error (no traceback)."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("tofly: error: "), err
    return lines[0]


def _csv_rows(text: str) -> list[list[str]]:
    """The non-empty rows of ``text`` as the stdlib csv module reads them (BOM included, as it keeps it)."""
    return [r for r in csv.reader(io.StringIO(text)) if r]


# ----------------------------------------------------------------------------------- waypoint CSV
@pytest.mark.parametrize(
    ("text", "header"),
    [
        ("x,y,z\n", True),
        ("X, Y, Z\n", True),
        ('"x","y","z"\n', True),
        ("east_m north_m up_m\n", True),
        ("x (m),y (m),z (m)\n", True),
        ("x[m],y[m],z[m]\n", True),
        ("", False),
        ("# exported by hand\n", False),
    ],
)
def test_a_real_header_or_none_reads_every_row(tmp_path, text, header):
    path = tmp_path / "wp.csv"
    body = "\n".join(",".join(f"{v:g}" for v in row) for row in ROWS) + "\n"
    path.write_text(text + body)
    got = read_waypoints(str(path))
    # Independent count: the csv module's rows, less the header and comment lines.
    rows = [r for r in _csv_rows(text + body) if not r[0].startswith("#")]
    assert len(got) == len(rows) - header == 3
    np.testing.assert_array_equal(got, ROWS)


def test_a_bom_is_dropped_not_taken_for_a_header(tmp_path):
    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf0,0,10\n10,0,10\n20,5,12\n")
    # The stdlib reads the BOM into the first field: this file is three data rows, the first not a
    # number to a naive float() -- which is how the old reader took it for a header.
    first = _csv_rows(path.read_text(encoding="utf-8"))[0][0]
    with pytest.raises(ValueError):
        float(first)
    np.testing.assert_array_equal(read_waypoints(str(path)), ROWS)
    path.write_bytes(b"\xef\xbb\xbfx,y,z\n0,0,10\n10,0,10\n20,5,12\n")  # a BOM then a real header
    np.testing.assert_array_equal(read_waypoints(str(path)), ROWS)


@pytest.mark.parametrize(
    ("text", "line"),
    [
        ("1O,0,10\n10,0,10\n20,5,12\n", 1),  # a typo in the first row: not a header
        ("x,0,10\n10,0,10\n20,5,12\n", 1),  # a name and numbers: not a header either
        ("x,y\n0,0,10\n10,0,10\n", 1),  # a header of the wrong width
        ("x,y,z\n0,0,10\n1O,0,10\n", 3),
        ("x,y,z\n0,0,10\n\n10,0\n", 4),  # blank lines count
        ("0,0,10\n10,,0,10\n", 2),  # an empty field is not skipped
        ("0,0,10\n10,0,10,\n", 2),
        ("0,0,10\n10;0;10\n", 2),
        ("0,0,10\n10 0,10\n", 2),
        ("x,y,z\nx,y,z\n0,0,1\n", 2),  # a second header is a bad row
    ],
)
def test_a_malformed_row_names_its_line(tmp_path, capsys, text, line):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InvalidInputError, match=rf"line {line}:"):
        read_waypoints(str(path))
    assert main(["plan", str(path), "--quiet"]) == 2
    assert f"line {line}:" in _error_line(capsys.readouterr().err)


def test_the_typo_file_of_the_issue_is_not_flown_as_two_waypoints(tmp_path, capsys):
    path = tmp_path / "typo.csv"
    path.write_text("1O,0,10\n10,0,10\n20,5,10\n")
    assert main(["plan", str(path), "--quiet", "--json"]) == 2
    assert capsys.readouterr().out == ""
    path.write_text("10,0,10\n20,5,10\n30,5,10\n")
    assert main(["plan", str(path), "--quiet", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["waypoints"] == 3


# ------------------------------------------------------------------------------- hostile JSON input
def _deep(depth: int = 100_000) -> str:
    return "[" * depth + "]" * depth


HOSTILE = {
    "deep": '{"fileType": "Plan", "mission": ' + _deep() + "}",
    # 10**400: json.loads makes an int that float() cannot take (OverflowError).
    "big": json.dumps({"fileType": "Plan", "mission": {"plannedHomePosition": [10**400, 8.0, 0.0],
                                                       "items": []}}),
    # 5000 digits: beyond int()'s default limit of 4300 digits (ValueError inside json.loads).
    "huge": '{"fileType": "Plan", "mission": {"plannedHomePosition": [' + "7" * 5000 + ", 8.0, 0.0]}}",
}


@pytest.mark.parametrize("kind", sorted(HOSTILE))
def test_hostile_plan_json_exits_2_with_one_line(tmp_path, capsys, kind):
    path = tmp_path / "m.plan"
    path.write_text(HOSTILE[kind])
    assert main(["plan", str(path), "--quiet"]) == 2
    line = _error_line(capsys.readouterr().err)
    assert len(line) < 300 and not re.search(r"\d{18}", line)  # no number printed digit by digit
    out = tmp_path / "out"
    assert main(["survey", str(path), *SURVEY, "--out", str(out)]) == 2
    _error_line(capsys.readouterr().err)
    assert not out.exists()


@pytest.mark.parametrize("text", [_deep(), json.dumps({"type": "Polygon", "coordinates": [[[10**400, 30.28],
                                  [-97.7396, 30.28], [-97.7396, 30.281], [-97.74, 30.28]]]})])
def test_hostile_geojson_exits_2_with_one_line(tmp_path, capsys, text):
    path = tmp_path / "field.geojson"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["survey", str(path), *SURVEY, "--out", str(out)]) == 2
    _error_line(capsys.readouterr().err)
    assert not out.exists()


def test_huge_numbers_from_python_are_invalid_input():
    from tofly.io import read_qgc_plan

    plan = json.loads(HOSTILE["big"])  # the stdlib reads 10**400 as an int
    assert plan["mission"]["plannedHomePosition"][0] == 10**400
    with pytest.raises(InvalidInputError):
        read_qgc_plan(plan)
    ok = write_qgc_plan(None, [[0.0, 0.0, 10.0]], (47.0, 8.0, 0.0), cruise_speed=5.0)
    ok["mission"]["items"][0]["params"][4] = 10**400
    with pytest.raises(InvalidInputError, match="waypoint latitude"):
        read_qgc_plan(ok)
    with pytest.raises(InvalidInputError, match="float range"):
        Camera(10**400, 15.4, 5456, 3632, 16.0)
    with pytest.raises(InvalidInputError, match="float range") as info:
        Camera(23.2, 15.4, 5456, 3632, 16.0, min_trigger_interval_s=-(10**400))
    assert not re.search(r"\d{18}", str(info.value))
    with pytest.raises(InvalidInputError):
        write_wpl(None, [[10**400, 0.0, 0.0]], (47.0, 8.0, 0.0))


@pytest.mark.parametrize("spec", ["23.2,15.4,inf,3632,16", "23.2,15.4,nan,3632,16",
                                  "23.2,15.4,5456.5,3632,16", "23.2,15.4,1e999,3632,16"])
def test_a_custom_camera_with_bad_image_sizes_exits_2(tmp_path, capsys, spec):
    region = tmp_path / "sq.geojson"
    region.write_text(json.dumps(SQUARE))
    assert main(["survey", str(region), *SURVEY, "--camera", spec, "--out", str(tmp_path / "o")]) == 2
    assert "image_width_px" in _error_line(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


def test_messages_print_numbers_short(tmp_path, capsys):
    with pytest.raises(InvalidInputError) as info:
        write_wpl(None, [[0.0, 0.0, 0.0]], (95.123456789123456, 8.0, 0.0))
    assert "95.1235" in str(info.value) and "95.123456789" not in str(info.value)
    wp = tmp_path / "wp.csv"
    wp.write_text("0,0,0\n10,0,0\n")
    assert main(["plan", str(wp), "--quiet", "--dt", "-0.1234567890123"]) == 2
    assert "-0.123457" in _error_line(capsys.readouterr().err)


# ------------------------------------------------------------------------------ without matplotlib
#: Runs the CLI with every import of matplotlib failing, as where it is not installed.
BLOCKED = """
import sys


class BlockMatplotlib:
    def find_spec(self, name, path=None, target=None):
        if name == "matplotlib" or name.startswith("matplotlib."):
            raise ImportError(f"No module named {name!r} (blocked by the test)")
        return None


sys.meta_path.insert(0, BlockMatplotlib())
from tofly.cli import main

sys.exit(main(sys.argv[1:]))
"""


def _run_blocked(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCKED, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300)


def test_the_block_works():
    probe = BLOCKED.replace("from tofly.cli import main", "import matplotlib")
    probe = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert probe.returncode != 0 and "blocked by the test" in probe.stderr


@pytest.mark.parametrize("command", ["demo", "survey", "report"])
def test_without_matplotlib_exit_2_one_line_and_nothing_written(tmp_path, command):
    (tmp_path / "sq.geojson").write_text(json.dumps(SQUARE))
    args = {"demo": ["demo", "--out", "out"], "report": ["report", "--out", "out"],
            "survey": ["survey", "sq.geojson", *SURVEY, "--out", "out"]}[command]
    res = _run_blocked(args, tmp_path)
    assert res.returncode == 2, res.stderr
    assert "matplotlib" in _error_line(res.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sq.geojson"]  # no out/, no stray temporary


def test_plan_needs_no_matplotlib(tmp_path):
    (tmp_path / "wp.csv").write_text("0,0,0\n10,0,0\n")
    res = _run_blocked(["plan", "wp.csv", "--quiet", "--csv", "t.csv"], tmp_path)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "t.csv").exists()


# ----------------------------------------------------------------------------------------- outputs
def _survey(tmp_path: Path, out: Path, *extra: str) -> int:
    region = tmp_path / "sq.geojson"
    region.write_text(json.dumps(SQUARE))
    return main(["survey", str(region), *SURVEY, "--out", str(out), *extra])


def test_survey_report_into_an_existing_report_does_not_nest(tmp_path):
    # What a first `survey --report` leaves behind (a report/ directory), plus a file of the user's.
    out = tmp_path / "out"
    (out / "report").mkdir(parents=True)
    (out / "report" / "report.md").write_text("stale")
    (out / "report" / "notes.txt").write_text("keep me")
    assert _survey(tmp_path, out, "--report") == 0
    assert not (out / "report" / "report").exists()
    assert (out / "report" / "report.md").read_text(encoding="utf-8") != "stale"
    assert (out / "report" / "notes.txt").read_text() == "keep me"
    names = {p.name for p in (out / "report").iterdir()}
    assert {"report.md", "summary.json", "paths.png", "notes.txt"} <= names


@pytest.mark.parametrize("clash", ["trajectory.json", "summary.json", "survey.png"])
def test_a_name_clash_writes_nothing(tmp_path, capsys, clash):
    out = tmp_path / "out"
    (out / clash).mkdir(parents=True)  # a directory where a file goes
    assert _survey(tmp_path, out) == 2
    assert clash in _error_line(capsys.readouterr().err)
    assert [p.relative_to(out) for p in out.rglob("*")] == [Path(clash)]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "sq.geojson"]  # no stray temporary


def test_report_where_a_file_is_exits_2(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report").write_text("not a directory")
    assert _survey(tmp_path, out, "--report") == 2
    _error_line(capsys.readouterr().err)
    assert [p.name for p in out.iterdir()] == ["report"]
    assert (out / "report").read_text() == "not a directory"


def test_out_that_is_a_file_exits_2(tmp_path, capsys):
    out = tmp_path / "out"
    out.write_text("mine")
    assert _survey(tmp_path, out) == 2
    assert main(["demo", "--out", str(out)]) == 2
    capsys.readouterr()
    assert out.read_text() == "mine"


@pytest.mark.parametrize("spelling", ["same", "dot", "symlink", "hardlink"])
def test_plan_refuses_to_overwrite_its_input(tmp_path, capsys, spelling):
    wp = tmp_path / "wp.csv"
    text = "x,y,z\n0,0,0\n10,0,0\n"
    wp.write_text(text)
    target = {"same": wp, "dot": tmp_path / "." / "wp.csv", "symlink": tmp_path / "link.csv",
              "hardlink": tmp_path / "hard.csv"}[spelling]
    if spelling == "symlink":
        target.symlink_to(wp)
    if spelling == "hardlink":
        os.link(wp, target)
    assert main(["plan", str(wp), "--quiet", "--csv", str(target)]) == 2
    assert "input" in _error_line(capsys.readouterr().err)
    assert wp.read_text() == text


def test_survey_and_report_refuse_to_overwrite_their_input(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    region = out / "survey.plan"
    plan = {"fileType": "Plan", "mission": {"items": [{
        "type": "ComplexItem", "complexItemType": "survey",
        "polygon": [[30.28, -97.74], [30.28, -97.7396], [30.28036, -97.7396]]}]}}
    region.write_text(json.dumps(plan))
    before = region.read_bytes()
    assert main(["survey", str(region), *SURVEY, "--out", str(out)]) == 2
    assert "input" in _error_line(capsys.readouterr().err)
    assert region.read_bytes() == before
    assert [p.name for p in out.iterdir()] == ["survey.plan"]
    wp = out / "summary.json"  # a waypoint file with the name of one of the report's outputs
    wp.write_text("0 0 0\n10 0 0\n")
    assert main(["report", "--waypoints", str(wp), "--out", str(out)]) == 2
    assert "input" in _error_line(capsys.readouterr().err)
    assert wp.read_text() == "0 0 0\n10 0 0\n"


def _mode(path: Path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


# 0o022 is the usual umask and tells 0o644 from tempfile's 0o600; 0o077 the strict one. The report
# (slow: it plans four ways) runs once, under 0o022.
@pytest.mark.parametrize(("mask", "report"), [(0o022, True), (0o077, False)])
def test_files_and_directories_follow_the_umask(tmp_path, mask, report):
    old = os.umask(mask)
    try:
        write_wpl(tmp_path / "m.waypoints", [[0.0, 0.0, 10.0]], (47.0, 8.0, 0.0))
        write_qgc_plan(tmp_path / "m.plan", [[0.0, 0.0, 10.0]], (47.0, 8.0, 0.0), cruise_speed=5.0)
        sample = type("S", (), {"time": np.arange(2.0), "position": np.zeros((2, 3)),
                                "velocity": np.zeros((2, 3)), "acceleration": np.zeros((2, 3))})()
        write_trajectory_csv(tmp_path / "t.csv", sample)
        assert _survey(tmp_path, tmp_path / "a" / "b" / "out", *(["--report"] if report else [])) == 0
        assert main(["demo", "--out", str(tmp_path / "demo")]) == 0
    finally:
        os.umask(old)
    files = [p for p in tmp_path.rglob("*") if p.is_file() and p.name != "sq.geojson"]
    dirs = [p for p in tmp_path.rglob("*") if p.is_dir()]
    # 3 single files, 6 survey files (+ 10 of the report), demo.png; a, b, out (+ out/report), demo.
    assert len(files) == 3 + 6 + 10 * report + 1 and len(dirs) == 4 + report
    for f in files:
        assert _mode(f) == 0o666 & ~mask, f
    for d in dirs:
        assert _mode(d) == 0o777 & ~mask, d


def test_errors_name_the_users_path_not_a_temporary(tmp_path):
    missing = tmp_path / "no" / "such" / "m.waypoints"
    for write in (lambda p: write_wpl(p, [[0.0, 0.0, 1.0]], (47.0, 8.0, 0.0)),
                  lambda p: write_qgc_plan(p, [[0.0, 0.0, 1.0]], (47.0, 8.0, 0.0), cruise_speed=5.0)):
        # A tofly.OutputError (a ToflyError and an OSError) with the operating system's errno.
        with pytest.raises(OutputError) as info:
            write(missing)
        assert info.value.errno == errno.ENOENT and isinstance(info.value, (OSError, ToflyError))
        assert str(missing) in str(info.value) and ".tmp" not in str(info.value)
        (tmp_path / "adir").mkdir(exist_ok=True)
        with pytest.raises(OutputError) as info:
            write(tmp_path / "adir")
        assert info.value.errno == errno.EISDIR
        assert str(tmp_path / "adir") in str(info.value) and ".tmp" not in str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir"]


def test_every_cli_error_is_a_tofly_error_or_os_error(tmp_path, capsys):
    # The CLI's contract as main() implements it: those two kinds become exit 2 and one line.
    assert issubclass(InvalidInputError, ToflyError)
    assert main(["plan", str(tmp_path / "missing.csv"), "--quiet"]) == 2
    assert "missing.csv" in _error_line(capsys.readouterr().err)


def test_a_failure_while_staging_names_the_output_and_writes_nothing(tmp_path, capsys, monkeypatch):
    import errno

    import tofly.cli.survey as survey_command

    def full_disk(region: object, points: object, sample: object, png: Path) -> None:
        png.write_bytes(b"\x89PNG half")  # a partial file in the staging directory
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(png))

    monkeypatch.setattr(survey_command, "plot_survey", full_disk)
    out = tmp_path / "out"
    assert _survey(tmp_path, out) == 2
    line = _error_line(capsys.readouterr().err)
    assert str(out / "survey.png") in line and ".tmp" not in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sq.geojson"]


# ------------------------------------------------------------------- plan --csv: bounded, streamed
def test_plan_csv_refuses_more_rows_than_the_limit_and_names_the_smallest_dt(tmp_path, capsys):
    # Issue 13: --dt 1e-6 took 6.6 GB and wrote 1.3 GB. The row count is checked before any sampling.
    wp = tmp_path / "w.csv"
    wp.write_text("0,0,10\n10,0,10\n20,0,10\n")
    out = tmp_path / "t.csv"
    assert main(["plan", str(wp), "--accel-max", "10.5", "--csv", str(out), "--dt", "1e-7"]) == 2
    line = _error_line(capsys.readouterr().err)
    assert "more than the limit of 10000000" in line and "use --dt" in line
    assert not out.exists() and list(tmp_path.iterdir()) == [wp]


def test_plan_csv_written_in_slices_reads_back_every_row(tmp_path):
    # ~230,000 rows (a 4.6 s flight at 2e-5 s) cross two slice boundaries of 100,000; the csv module
    # (not tofly) reads them back.
    wp = tmp_path / "w.csv"
    wp.write_text("0,0,10\n10,0,10\n20,0,10\n")
    out = tmp_path / "t.csv"
    assert main(["plan", str(wp), "--accel-max", "10.5", "--csv", str(out), "--dt", "2e-5", "--json"]) == 0
    with out.open(newline="") as fh:
        rows = list(csv.reader(fh))
    t = np.array([float(r[0]) for r in rows[1:]])
    duration = float(rows[-1][0])
    assert len(t) == int(np.ceil(duration / 2e-5)) + 1 > 200_000
    assert np.all(np.diff(t) > 0)  # no slice repeated or dropped
    # The multiples of dt, then the end, exactly as %.17g wrote them (exact round trip of floats).
    assert np.array_equal(t[:-1], np.arange(0.0, duration, 2e-5))


def test_plan_interrupted_by_ctrl_c_exits_130_and_leaves_no_file(tmp_path):
    import signal
    import time

    wp = tmp_path / "w.csv"
    wp.write_text("0,0,10\n10,0,10\n20,0,10\n")
    out = tmp_path / "t.csv"
    # ~2.3e6 rows take ~15 s to write here; the signal comes after 3 s, well inside that.
    cmd = [sys.executable, "-m", "tofly.cli", "plan", str(wp), "--accel-max", "10.5"]
    cmd += ["--csv", str(out), "--dt", "2e-6"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.csv"]  # neither the CSV nor a temporary file
