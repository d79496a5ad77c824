"""``trajectory.json`` read back (``tofly.io.samples.read_trajectory_json``) as a :class:`tofly.Flight`.

Files written today (only ``t`` and the four sample arrays) still read; the optional keys (frame,
waypoints, segment durations, origin) read back exactly. The interpolation between samples is measured
against the plan the file was written from: exact where the acceleration is constant (the NLP's pieces),
and within the figures below on the optimal method's smooth thrust.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import tofly
from cases import PAPER
from tofly.errors import InvalidInputError
from tofly.io.samples import SampledTrajectory, grid_times, read_trajectory_json, write_trajectory_json

#: A climbing turn through four waypoints, at rest at both ends (as in tests/cli/test_cli_demo_plan.py).
WAYPOINTS = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 12.0], [10.0, 8.0, 12.0], [0.0, 8.0, 10.0]])
ORIGIN = (47.3977, 8.5456, 488.0)


@pytest.fixture(scope="module")
def optimal() -> tofly.Trajectory:
    return tofly.plan(WAYPOINTS, **PAPER)


@pytest.fixture(scope="module")
def nlp() -> tofly.Trajectory:
    return tofly.plan(WAYPOINTS, **PAPER, method="nlp")


def _written(tmp_path, traj, rate, **extra) -> SampledTrajectory:
    path = tmp_path / "trajectory.json"
    write_trajectory_json(path, traj.sample(grid_times(traj.duration, rate)), **extra)
    return read_trajectory_json(path)


def test_a_file_written_as_before_reads_as_a_flight_through_its_ends(tmp_path, optimal):
    t = grid_times(optimal.duration, 50)
    s = optimal.sample(t)
    path = tmp_path / "trajectory.json"
    write_trajectory_json(path, s)  # no flight, no origin: the keys of every file written so far
    assert set(json.loads(path.read_text())) == {"t", "position", "velocity", "acceleration", "thrust"}
    st = read_trajectory_json(path)
    assert isinstance(st, tofly.Flight)
    assert st.duration == optimal.duration and st.origin is None
    assert np.array_equal(st.waypoints, [s.position[0], s.position[-1]])
    assert np.array_equal(st.segment_durations, [optimal.duration])
    assert np.array_equal(st.waypoint_times, [0.0, optimal.duration])
    # At its own sample times the file is given back exactly.
    back = st.sample(t)
    for name in ("time", "position", "velocity", "acceleration", "thrust"):
        assert np.array_equal(getattr(back, name), getattr(s, name)), name


def test_waypoints_segment_times_and_origin_read_back_exactly(tmp_path, optimal):
    st = _written(tmp_path, optimal, 50, flight=optimal, origin=ORIGIN)
    obj = json.loads((tmp_path / "trajectory.json").read_text())
    assert obj["frame"] == "ENU"
    assert obj["origin"] == {"lat": ORIGIN[0], "lon": ORIGIN[1], "alt_amsl": ORIGIN[2]}
    assert np.array_equal(st.waypoints, optimal.waypoints)
    assert np.array_equal(st.segment_durations, optimal.segment_durations)
    assert np.array_equal(st.waypoint_times, optimal.waypoint_times)
    assert st.origin == ORIGIN


def test_grid_times_end_in_the_final_state_without_drift():
    # 2.5 s at 4 Hz: the end is on the grid, floor(2.5 * 4) + 1 = 11 times.
    assert np.array_equal(grid_times(2.5, 4.0), np.arange(11) / 4.0)
    # 2.6 s: 11 grid times and the end.
    t = grid_times(2.6, 4.0)
    assert len(t) == 12 and np.array_equal(t[:-1], np.arange(11) / 4.0) and t[-1] == 2.6
    # A grid point within a nanosecond of the end is the end.
    assert len(grid_times(2.5 + 1e-12, 4.0)) == 11
    # Times are k / rate, not a running sum: at 3 Hz over an hour the 10,800th is exactly 3600.
    t = grid_times(3600.0, 3.0)
    assert len(t) == 10_801 and t[-1] == 3600.0 and t[3] == 1.0
    for bad in (0.0, -50.0, math.nan, math.inf):
        with pytest.raises(InvalidInputError, match="rate"):
            grid_times(1.0, bad)


@pytest.mark.parametrize(
    ("rate", "pos_tol", "vel_tol", "acc_tol"),
    [
        # Measured at the PR: 5.4e-7 m, 1.0e-4 m/s, 0.078 m/s² at 50 Hz; 9.2e-8 m, 2.9e-5 m/s,
        # 0.045 m/s² at 100 Hz, each at a waypoint, where the thrust direction turns at a kink (its
        # derivative jumps: the interpolants lose their order there). Bounds: about twice that.
        (50.0, 1e-6, 2e-4, 0.15),
        (100.0, 2e-7, 6e-5, 0.09),
    ],
)
def test_interpolation_against_the_plan_it_was_written_from(tmp_path, optimal, rate, pos_tol, vel_tol,
                                                             acc_tol):
    st = _written(tmp_path, optimal, rate, flight=optimal)
    tm = np.linspace(0.0, optimal.duration, 100_001)
    got, want = st.sample(tm), optimal.sample(tm)
    err = {k: np.linalg.norm(getattr(got, k) - getattr(want, k), axis=1)
           for k in ("position", "velocity", "acceleration", "thrust")}
    assert err["position"].max() <= pos_tol
    assert err["velocity"].max() <= vel_tol
    assert err["acceleration"].max() <= acc_tol
    # thrust = acceleration - gravity, both interpolated linearly: the same error, but for rounding.
    assert np.allclose(err["thrust"], err["acceleration"], rtol=0, atol=1e-12)
    # Away from the waypoints the thrust turns smoothly and the errors are those of the interpolants,
    # h⁴/384·‖a″‖, √3/216·h³·‖a″‖ and h²/8·‖a″‖: at 50 Hz (measured 1.0e-8 m, 1.5e-6 m/s, 1.2e-3 m/s²)
    # four, two and one orders of magnitude smaller.
    h = 1.0 / rate
    far = np.min(np.abs(tm[:, None] - optimal.waypoint_times[None, :]), axis=1) > h
    scale = (h / 0.02) ** 2  # the acceleration's h² (the others fall faster, so this bounds them too)
    assert err["position"][far].max() <= 3e-8 * scale
    assert err["velocity"][far].max() <= 3e-6 * scale
    assert err["acceleration"][far].max() <= 3e-3 * scale


def test_interpolation_is_exact_where_the_thrust_is_constant(tmp_path, nlp):
    """The NLP flies constant thrust between switches: there the position is a quadratic, which the cubic
    Hermite interpolant reproduces, so only rounding separates the file from the plan."""
    rate = 50.0
    st = _written(tmp_path, nlp, rate, flight=nlp)
    t = st.times
    switches = np.concatenate([
        nlp.waypoint_times[i] + np.cumsum(nlp.piece_durations[i]) for i in range(len(nlp.segment_durations))
    ])
    switches = np.concatenate([switches, nlp.waypoint_times])
    # Intervals between consecutive samples with no switch (or waypoint) inside or at their ends.
    clean = [k for k in range(len(t) - 1)
             if not np.any((switches >= t[k] - 1e-12) & (switches <= t[k + 1] + 1e-12))]
    assert len(clean) > 0.8 * (len(t) - 1)
    tau = np.concatenate([t[k] + (t[k + 1] - t[k]) * np.array([0.17, 0.5, 0.83]) for k in clean])
    got, want = st.sample(tau), nlp.sample(tau)
    # Rounding of a Hermite combination of ~10 m positions and ~10 m/s velocities: ~1e-14 relative.
    assert np.abs(got.position - want.position).max() <= 1e-11
    assert np.abs(got.velocity - want.velocity).max() <= 1e-10
    assert np.abs(got.acceleration - want.acceleration).max() <= 1e-12


def _bad(tmp_path, obj_or_text) -> str:
    path = tmp_path / "bad.json"
    text = obj_or_text if isinstance(obj_or_text, str) else json.dumps(obj_or_text)
    path.write_text(text)
    with pytest.raises(InvalidInputError) as info:
        read_trajectory_json(path)
    return str(info.value)


def _good() -> dict:
    rows = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]
    return {"t": [0.0, 1.0, 2.0], "position": rows, "velocity": [[1.0, 0.0, 0.0]] * 3,
            "acceleration": [[0.0, 0.0, 0.0]] * 3, "thrust": [[0.0, 0.0, 9.8]] * 3}


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"t": None}, "has no 't'"),
        ({"thrust": None}, "has no 'thrust'"),
        ({"t": [0.0, 2.0, 1.0]}, "increase strictly"),
        ({"t": [0.5, 1.0, 2.0]}, "start at 0"),
        ({"velocity": [[1.0, 0.0]] * 3}, "shape"),
        ({"position": [[0.0, 0.0, 0.0]] * 2}, "has 2 rows"),
        ({"frame": "NED"}, "frame"),
        ({"waypoints": [[0, 0, 0], [2, 0, 0]]}, "both"),
        ({"waypoints": [[0, 0, 0], [2, 0, 0]], "segment_durations": [1.5]}, "sum to"),
        ({"origin": {"lat": 95.0, "lon": 0.0, "alt_amsl": 0.0}}, "latitude"),
        ({"origin": [1, 2, 3]}, "origin"),
    ],
)
def test_malformed_files_are_refused_with_the_reason(tmp_path, change, message):
    obj = _good()
    for k, v in change.items():
        if v is None:
            del obj[k]
        else:
            obj[k] = v
    assert message in _bad(tmp_path, obj)


def test_unreadable_files_are_refused(tmp_path):
    assert "cannot parse" in _bad(tmp_path, "{")
    assert "must be a JSON object" in _bad(tmp_path, "[1, 2]")
    assert "NaN" in _bad(tmp_path, json.dumps(_good()).replace("9.8", "NaN", 1))
    with pytest.raises(InvalidInputError, match="cannot read trajectory file"):
        read_trajectory_json(tmp_path / "missing.json")
