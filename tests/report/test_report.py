"""Tests of ``tofly report`` (issue #7): the files it writes, the ordering of the methods, and atomicity.

The fast tests use a 4-waypoint input; the built-in 20-waypoint survey runs under ``-m slow``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from cases import PAPER
from tofly.cli import main
from tofly.report import FIGURES, build_report, plan_methods, write_report
from tofly.survey import zigzag

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SMALL = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 10.0], [10.0, 8.0, 10.0], [0.0, 8.0, 12.0]])
# The sample time of the NLP is rounded by IPOPT's 1e-9 tolerance on its objective, and the PMP
# extension's segments can be shorter than the NLP's only by what the NLP's margin of 1e-7 on the
# thrust bound gives back (tofly.defaults.NLP_MARGIN): the orderings below hold with no slack at all.


def _check_outputs(out: Path) -> dict:
    names = {p.name for p in out.iterdir()}
    assert names == {"report.md", "summary.json", *FIGURES}
    for name in FIGURES:
        data = (out / name).read_bytes()
        assert data[:8] == PNG_MAGIC, name
        assert len(data) > 10_000, name  # an empty 120-dpi canvas is ~5 kB; a real figure is larger
    md = (out / "report.md").read_text(encoding="utf-8")
    for name in FIGURES:
        assert f"]({name})" in md  # every figure embedded
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    return summary


def _check_order(summary: dict) -> None:
    tot = summary["total_time_s"]
    assert tot["optimal"] <= tot["pmp"] <= tot["nlp"]
    assert summary["checks"]["optimal_le_pmp"] and summary["checks"]["pmp_le_nlp"]
    # Every plan is no faster than the optimum: minimum snap and the NLP sweep included.
    assert tot["minsnap"] > tot["optimal"]
    for k, row in summary["switching_sweep_s"].items():
        assert tot["optimal"] <= row["pmp"] <= row["nlp"], k


def _check_minsnap_thrust(traj) -> None:
    t = np.linspace(0.0, traj.duration, 20_001)
    thrust = np.linalg.norm(traj.sample(t).thrust, axis=1)
    # fit_to_thrust returns the feasible end of a bisection on the exact peak (polynomial roots), so
    # the samples never exceed the bound beyond rounding (~1e-15 relative); 1e-9 is plan's own
    # THRUST_TOL. The bound must also be touched: the bisection stops at 1e-9 relative on the time
    # scale, which moves the peak thrust by ~2e-9 relative; 20 001 samples on ~10-35 s resolve the
    # peak to ~1e-6 relative (a smooth maximum, error quadratic in the spacing), hence 1e-5.
    assert np.max(thrust) <= PAPER["accel_max"] * (1 + 1e-9)
    assert np.max(thrust) >= PAPER["accel_max"] * (1 - 1e-5)


def test_cli_report_on_a_user_waypoint_file(tmp_path, capsys):
    wp = tmp_path / "wp.csv"
    wp.write_text("x,y,z\n" + "\n".join(",".join(f"{c:g}" for c in row) for row in SMALL) + "\n")
    out = tmp_path / "rep"
    assert main(["report", "--waypoints", str(wp), "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    summary = _check_outputs(out)
    assert printed == summary
    assert summary["setup"]["waypoints"] == 4
    np.testing.assert_array_equal(summary["setup"]["waypoints_m"], SMALL)
    _check_order(summary)
    # The penalty is computed from the totals as the brief defines it (float rounding only).
    tot = summary["total_time_s"]
    assert summary["minsnap_penalty_percent"] == pytest.approx((tot["minsnap"] / tot["optimal"] - 1) * 100,
                                                               rel=1e-12)
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "user's waypoints" in md and summary["minsnap_note"] in md
    assert not list(tmp_path.glob(".rep.*"))  # the temporary directory is gone


def test_minsnap_of_the_report_respects_the_thrust_bound():
    plans = plan_methods(SMALL, **PAPER, switching_points=(1, 4))
    _check_minsnap_thrust(plans.minsnap)
    assert sorted(plans.nlp) == sorted(plans.pmp) == [1, 4]


def test_bad_waypoint_file_returns_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "rep"
    bad = tmp_path / "bad.csv"
    for text in ("x,y,z\n0,0,10\n1,2\n", "x,y,z\n0,0,10\n0,0,10\n5,0,10\n", "x,y,z\n0,0,nan\n5,0,10\n"):
        bad.write_text(text)  # a short row; consecutive duplicates; a NaN
        assert main(["report", "--waypoints", str(bad), "--out", str(out)]) == 2
        assert "tofly: error:" in capsys.readouterr().err
        assert not out.exists()
        assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv"]
    assert main(["report", "--waypoints", str(tmp_path / "missing.csv"), "--out", str(out)]) == 2
    assert not out.exists()


def test_a_failure_while_writing_leaves_no_partial_report(tmp_path, monkeypatch):
    import tofly.report.figures as figures

    plans = plan_methods(SMALL, **PAPER, switching_points=(1, 4))

    def broken(*args: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(figures, "_fig_costate_jumps", broken)  # the last figure: the others are written
    out = tmp_path / "rep"
    with pytest.raises(OSError, match="disk full"):
        write_report(plans, out)
    assert list(tmp_path.iterdir()) == []


def test_report_overwrites_its_own_files_in_an_existing_directory(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    (out / "report.md").write_text("stale")
    summary = build_report(SMALL, **PAPER, out=out)
    assert (out / "notes.txt").read_text() == "keep me"  # not ours: left alone
    assert (out / "report.md").read_text(encoding="utf-8") != "stale"
    assert json.loads((out / "summary.json").read_text()) == summary


@pytest.mark.slow
def test_default_report(tmp_path):
    """The built-in 5 x 4 survey; ~8 s on an idle 2-core machine, several times that when it is shared."""
    plans = plan_methods(**PAPER)
    np.testing.assert_array_equal(plans.waypoints, zigzag())
    summary = write_report(plans, tmp_path / "rep", default=True)
    assert _check_outputs(tmp_path / "rep") == summary
    _check_order(summary)
    _check_minsnap_thrust(plans.minsnap)
    tot = summary["total_time_s"]
    # math.md's figures for this survey (see test_plan.py): NLP 29.219 s, PMP 29.024 s, to 1-2 ms.
    assert tot["nlp"] == pytest.approx(29.219, abs=1e-3)
    assert tot["pmp"] == pytest.approx(29.024, abs=2e-3)
    # The paper's headline is "≈20 % slower" (its allocation unstated); measured here 17.6 % with the
    # fastest iterate of the Mellinger-Kumar descent. 15-25 % is the headline read to its rounding to
    # a whole ten; the exact figure is what the report states.
    assert 15.0 <= summary["minsnap_penalty_percent"] < 25.0
    assert summary["optimal"]["converged"]


def test_write_report_checks_its_target_and_leaves_no_temporary(tmp_path):
    from tofly.errors import InvalidInputError

    plans = plan_methods(SMALL, **PAPER, switching_points=(1, 4))
    blocked = tmp_path / "blocked"
    blocked.write_text("mine")
    with pytest.raises(InvalidInputError, match="not a directory"):
        write_report(plans, blocked)
    assert blocked.read_text() == "mine"
    (tmp_path / "clash").mkdir()
    (tmp_path / "clash" / "paths.png").mkdir()  # a directory where a figure goes
    with pytest.raises(InvalidInputError, match="paths.png"):
        write_report(plans, tmp_path / "clash")
    assert [p.name for p in (tmp_path / "clash").iterdir()] == ["paths.png"]
    # A new nested directory: made whole, with nothing else left next to it.
    summary = write_report(plans, tmp_path / "a" / "b" / "rep")
    assert _check_outputs(tmp_path / "a" / "b" / "rep") == summary
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "blocked", "clash"]
    assert [p.name for p in (tmp_path / "a" / "b").iterdir()] == ["rep"]


def test_a_report_beyond_the_nlp_bound_is_refused_up_front():
    # 500 waypoints with the default largest K = 6 make (N - 1)(K + 1) = 3,493 NLP pieces, above MAX_PIECES:
    # the report refuses with the NLP's size error instead of failing after the other planners have run.
    from tofly import InvalidInputError
    from tofly.nlp import MAX_PIECES

    wp = np.column_stack([np.arange(500.0) * 10.0, np.zeros(500), np.full(500, 10.0)])
    assert (500 - 1) * (4 + 1) > MAX_PIECES
    with pytest.raises(InvalidInputError, match="500 waypoints with K = 6 switching points make an NLP"):
        plan_methods(wp, accel_max=10.5, gravity=(0, 0, -9.8))
