"""The one trajectory interface (:class:`tofly.Flight`): every planner's result satisfies it, and what it
says is consistent with the waypoints the caller gave (data from outside the code under test)."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import tofly
from cases import PAPER
from tofly.minsnap import min_snap_plan

WAYPOINTS = np.array([(0, 0, 10), (10, 0, 10), (20, 0, 10), (20, 8, 10), (10, 8, 10), (0, 8, 10)], float)

# Waypoint tolerance of the checks, m: every plan is verified to 1e-6 m (tofly.defaults.WAYPOINT_TOL);
# min-snap interpolates its waypoints exactly up to the KKT solve's rounding (~1e-12 m here).
TOL = 1e-6


@pytest.fixture(scope="module")
def flights() -> dict[str, tofly.Flight]:
    out: dict[str, tofly.Flight] = {
        m: tofly.plan(WAYPOINTS, method=m, **PAPER) for m in ("optimal", "pmp", "nlp")
    }
    out["minsnap"], _ = min_snap_plan(WAYPOINTS, **PAPER)
    return out


@pytest.mark.parametrize("name", ["optimal", "pmp", "nlp", "minsnap"])
def test_every_planner_returns_a_flight(flights, name):
    f = flights[name]
    assert isinstance(f, tofly.Flight)
    np.testing.assert_array_equal(f.waypoints, WAYPOINTS)
    times = f.waypoint_times
    assert times.shape == (len(WAYPOINTS),) and times[0] == 0.0
    assert np.all(f.segment_durations > 0)
    assert times[-1] == pytest.approx(f.duration, rel=1e-12)
    at = f.sample(times)
    np.testing.assert_allclose(at.position, WAYPOINTS, rtol=0, atol=TOL)
    np.testing.assert_allclose(at.velocity[[0, -1]], 0.0, rtol=0, atol=TOL)  # at rest at both ends
    # acceleration = thrust + gravity, the model's equation, in every representation.
    s = f.sample(np.linspace(0.0, f.duration, 101))
    np.testing.assert_allclose(s.acceleration, s.thrust + np.asarray(PAPER["gravity"]), rtol=0, atol=1e-9)


def test_each_method_has_its_representation(flights):
    assert isinstance(flights["optimal"], tofly.ExactTrajectory) and flights["optimal"].segments
    assert isinstance(flights["pmp"], tofly.ExactTrajectory) and flights["pmp"].segments
    nlp = flights["nlp"]
    assert isinstance(nlp, tofly.PiecewiseThrustTrajectory) and not nlp.segments
    assert nlp.piece_durations.shape == (len(WAYPOINTS) - 1, 2)  # K = 1: two pieces per segment
    np.testing.assert_allclose(nlp.piece_durations.sum(axis=1), nlp.segment_durations, rtol=1e-12)
    assert all(isinstance(f, tofly.Trajectory) for k, f in flights.items() if k != "minsnap")


def test_stop_reason_is_the_enum_and_still_compares_as_text(flights):
    report = flights["optimal"].optimizer
    assert report.stop is tofly.StopReason.CONVERGED and report.stop == "converged" and report.converged


def test_old_minsnap_names_warn_and_agree(flights):
    f = flights["minsnap"]
    with pytest.warns(DeprecationWarning, match="waypoint_times"):
        np.testing.assert_array_equal(f.knot_times, f.waypoint_times)
    with pytest.warns(DeprecationWarning, match="segment_durations"):
        np.testing.assert_array_equal(f.segment_times, f.segment_durations)


def test_plan_is_the_function_and_planner_the_module():
    import tofly.planner

    assert callable(tofly.plan) and tofly.plan is tofly.planner.plan
    assert sys.modules["tofly.planner"] is tofly.planner
    assert "tofly.plan" not in sys.modules  # no module shadows (or is shadowed by) the function


@pytest.mark.parametrize("name", ["optimal", "nlp", "minsnap"])
@pytest.mark.parametrize("bad", [[-1.0], [np.nan], "0.5", [[0.1]]])
def test_sample_refuses_bad_times_in_every_representation(flights, name, bad):
    with pytest.raises(tofly.InvalidInputError, match="times"):
        flights[name].sample(bad)


def test_python_enums_mirror_the_rust_enums_member_for_member():
    # The Rust side lists its variants from the enums themselves (`ALL`), so a variant added in Rust
    # and not here, or renumbered, fails this.
    assert [(m.name, m.value) for m in tofly.BatchStatus] == list(tofly._core.BATCH_STATUS)
    assert [m.value for m in tofly.StopReason] == list(tofly._core.STOP_REASONS)
    assert tofly.SteerStatus is tofly.BatchStatus  # the former name, for one release
