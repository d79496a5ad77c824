"""Bounded work and exception types: every entry point refuses what exceeds its documented bound.

Each refusal is an InvalidInputError that says what was asked, the limit and what to change, raised
before the work: the tests time the refusals against bounds far below what the work would take.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import tofly
from tofly import _core
from tofly.batch import MAX_ROWS
from tofly.cli import main
from tofly.defaults import MAX_NEWTON_ITERATIONS, MAX_SAMPLES, MAX_WAYPOINTS
from tofly.errors import InvalidInputError
from tofly.nlp import MAX_PIECES, MAX_SWITCHING_POINTS, NlpSettings, check_nlp_size, nlp_pieces
from tofly.survey import MAX_CAPTURE_POINTS, Region, facade, lawnmower, layers, orbit, spiral

#: A refusal happens before the work: 2 s is ample for the checks (and their numpy copies of the
#: inputs) on a loaded machine, and far below the work refused (minutes, or gigabytes).
REFUSAL_S = 2.0


def random_walk(n: int, seed: int) -> np.ndarray:
    return np.cumsum(np.random.default_rng(seed).uniform(-20.0, 20.0, (n, 3)), axis=0)


@pytest.fixture(scope="module")
def traj() -> tofly.Trajectory:
    return tofly.plan([(0.0, 0.0, 0.0), (10.0, 0.0, 2.0), (12.0, 8.0, 0.0)], accel_max=20.0)


# ------------------------------------------------------------------------------------------ plan
def test_plan_refuses_more_waypoints_than_its_bound():
    wp = random_walk(MAX_WAYPOINTS + 1, 0)
    t0 = time.perf_counter()
    with pytest.raises(InvalidInputError, match=r"10,001 waypoints, more than the limit of 10,000"):
        tofly.plan(wp, accel_max=20.0)
    assert time.perf_counter() - t0 < REFUSAL_S
    # The Rust optimiser holds the same bound (so the two constants agree).
    caps = np.full(len(wp), np.inf)
    with pytest.raises(InvalidInputError, match="more than the limit of 10000"):
        _core.optimize_velocities(wp, (0, 0, 0), (0, 0, 0), accel_max=20.0, gravity=(0, 0, -9.81),
                                  speed_caps=caps)
    assert MAX_WAYPOINTS == 10_000


def test_plan_refuses_more_newton_iterations_than_its_bound():
    wp = random_walk(5, 0)
    with pytest.raises(InvalidInputError, match="max_iterations"):
        tofly.plan(wp, accel_max=20.0, max_iterations=MAX_NEWTON_ITERATIONS + 1)
    with pytest.raises(InvalidInputError, match="max_iterations must be at most 10000"):
        _core.optimize_velocities(wp, (0, 0, 0), (0, 0, 0), accel_max=20.0, gravity=(0, 0, -9.81),
                                  speed_caps=np.full(5, np.inf), max_iterations=MAX_NEWTON_ITERATIONS + 1)


def test_huge_switching_points_are_refused_before_any_allocation():
    # K = 10^9 once tried to allocate 37 GiB.
    t0 = time.perf_counter()
    with pytest.raises(InvalidInputError, match=r"switching_points \(K\) must be an integer from 1 to 10"):
        tofly.plan(random_walk(4, 0), accel_max=20.0, method="nlp", switching_points=10**9)
    with pytest.raises(InvalidInputError, match="switching_points"):
        tofly.plan(random_walk(4, 0), accel_max=20.0, switching_points=MAX_SWITCHING_POINTS + 1)
    assert time.perf_counter() - t0 < REFUSAL_S
    with pytest.raises(InvalidInputError, match="max_iter"):
        NlpSettings(max_iter=10**9)


@pytest.mark.parametrize("method, init", [("nlp", "heuristic"), ("pmp", "heuristic"), ("optimal", "nlp")])
def test_an_nlp_beyond_its_size_is_refused_wherever_it_would_run(method, init):
    n = MAX_PIECES // 2 + 2  # K = 1: (n - 1) * 2 = MAX_PIECES + 2 pieces
    assert nlp_pieces(n, 1) > MAX_PIECES >= nlp_pieces(n - 1, 1)
    t0 = time.perf_counter()
    with pytest.raises(InvalidInputError, match=r"1002 waypoints with K = 1 switching points make an NLP "
                                                r"of 2002 constant-thrust pieces"):
        tofly.plan(random_walk(n, 1), accel_max=20.0, method=method, init=init)
    assert time.perf_counter() - t0 < REFUSAL_S
    check_nlp_size(n - 1, 1)  # at the bound: accepted
    with pytest.raises(InvalidInputError, match="pieces"):
        check_nlp_size(2, MAX_PIECES)


def test_optimal_beyond_the_nlp_bound_skips_the_nlp_fallback():
    # One Newton iteration cannot converge; below the NLP's bound plan would retry from the NLP's
    # velocities (~10 s for 1,100 waypoints), above it the verified plan from the cheap start stands.
    wp = random_walk(1_100, 2)
    t0 = time.perf_counter()
    traj = tofly.plan(wp, accel_max=20.0, max_iterations=1)
    # The plan alone takes ~0.1 s; the NLP's CasADi build by itself would take ~1 s more.
    assert time.perf_counter() - t0 < 1.0
    assert traj.optimizer is not None and traj.optimizer.stop == "max_iterations"
    assert traj.optimizer.init == "heuristic" and traj.nlp is None


# ------------------------------------------------------------------------------ Trajectory.sample
@pytest.mark.parametrize("times", ["a", [0.1, "a"], object(), 1j, {}, b"x"])
def test_sample_times_that_are_not_numbers_are_invalid_input(traj, times):
    with pytest.raises(InvalidInputError, match="times"):
        traj.sample(times)


def test_sample_refuses_more_times_than_its_bound(traj):
    t = np.linspace(0.0, traj.duration, MAX_SAMPLES + 1)
    t0 = time.perf_counter()
    with pytest.raises(InvalidInputError, match=r"10000001 sample times, more than the limit of 10,000,000"):
        traj.sample(t)
    # Sampling them would take ~1 GB and several seconds.
    assert time.perf_counter() - t0 < REFUSAL_S
    assert traj.sample(t[:1000]).position.shape == (1000, 3)


def test_a_long_sample_is_made_in_slices_with_the_same_values(traj):
    # More times than one slice (2^18) of Trajectory.sample: the slices must join exactly, as the
    # same function of each time (bitwise equality: no tolerance).
    t = np.linspace(0.0, traj.duration, 2 * (1 << 18) + 7)
    whole = traj.sample(t)
    parts = [traj.sample(t[i : i + 10_000]) for i in range(0, len(t), 10_000)]
    assert np.array_equal(whole.time, t)
    for name in ("position", "velocity", "acceleration", "thrust"):
        assert np.array_equal(getattr(whole, name), np.concatenate([getattr(p, name) for p in parts])), name


# ------------------------------------------------------------------------------------ steer_many
def test_steer_many_refuses_more_rows_than_its_bound():
    # Broadcast float arrays: 10^7 + 1 rows of inputs at no memory cost.
    ends = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 2.0, 3.0), (0.0, 0.0, 0.0))
    rows = [np.broadcast_to(np.array(x), (MAX_ROWS + 1, 3)) for x in ends]
    t0 = time.perf_counter()
    limit = f"{MAX_ROWS + 1} problems, more than the limit of {MAX_ROWS} per call"
    with pytest.raises(InvalidInputError, match=limit):
        tofly.steer_many(*rows, accel_max=20.0)
    assert time.perf_counter() - t0 < REFUSAL_S


@pytest.fixture(scope="module")
def batch() -> tofly.BatchResult:
    b = 3
    return tofly.steer_many(np.zeros((b, 3)), np.zeros((b, 3)), np.tile([4.0, 1.0, 2.0], (b, 1)),
                            np.zeros((b, 3)), accel_max=[20.0, -1.0, 20.0])


@pytest.mark.parametrize("i", [2**70, -(2**70), -1, 3])
@pytest.mark.parametrize("method", ["segment", "message"])
def test_batch_indices_out_of_range_are_invalid_input(batch, method, i):
    with pytest.raises(InvalidInputError, match=rf"{method}\(i\): i = {i} is out of range for a batch of 3"):
        getattr(batch, method)(i)


@pytest.mark.parametrize("i", ["a", 1.0, None, [1]])
def test_batch_indices_that_are_not_integers_are_invalid_input(batch, i):
    with pytest.raises(InvalidInputError, match=r"segment\(i\): i must be an integer"):
        batch.segment(i)


def test_batch_arrays_are_read_only_and_stay_in_step_with_the_segments(batch):
    assert batch.segment(np.int64(0)).duration == batch.duration[0]
    assert batch.segment(1) is None and batch.status[1] == tofly.BatchStatus.INVALID_INPUT
    for arr, value in ((batch.duration, 1.0), (batch.status, 0)):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = value
        with pytest.raises(ValueError):
            arr.flags.writeable = True
    assert batch.segment(0).duration == batch.duration[0]


# ------------------------------------------------------------------------------- survey patterns
SQUARE_3KM = Region.from_enu([(0.0, 0.0), (3000.0, 0.0), (3000.0, 3000.0), (0.0, 3000.0)])


def test_a_survey_too_large_to_plan_is_refused_where_the_pattern_is_made(tmp_path, capsys):
    # 3 km × 3 km at 40 m with the CLI's default camera and overlaps (lanes 17.4 m apart, shots every
    # 11.58 m): about 45,000 capture points, which ran for minutes and took 4.3 GB.
    t0 = time.perf_counter()
    with pytest.raises(InvalidInputError, match=r"about 44,655 capture points asked, more than the limit "
                                                r"of 10,000 .*increase lane_spacing or trigger_distance"):
        lawnmower(SQUARE_3KM, 17.4, 11.583, 40.0)
    with pytest.raises(InvalidInputError, match="capture points asked"):
        spiral(SQUARE_3KM, 17.4, 11.583, 40.0)
    assert time.perf_counter() - t0 < REFUSAL_S
    field = tmp_path / "field.csv"
    field.write_text("x,y\n0,0\n3000,0\n3000,3000\n0,3000\n")
    out = tmp_path / "out"
    t0 = time.perf_counter()
    assert main(["survey", str(field), "--altitude", "40", "--out", str(out), "--quiet"]) == 2
    assert time.perf_counter() - t0 < REFUSAL_S
    assert "capture points asked, more than the limit of 10,000" in capsys.readouterr().err
    assert not out.exists()
    assert MAX_CAPTURE_POINTS == MAX_WAYPOINTS


def test_the_exact_count_is_given_when_the_area_estimate_passes():
    # A 1 km × 1 m strip swept across: 1,000 lanes of 11 shots, 11,000 points, although its area is
    # only 10,000 lane_spacing × trigger_distance cells (the estimate, a lower bound, lets it pass).
    strip = Region.from_enu([(0.0, 0.0), (1000.0, 0.0), (1000.0, 1.0), (0.0, 1.0)])
    with pytest.raises(InvalidInputError, match="11,000 capture points asked"):
        lawnmower(strip, 1.0, 0.1, 10.0)
    assert len(lawnmower(strip, 1.0, 0.125, 10.0)) == 9_000  # below the bound: accepted


def test_orbit_layers_and_facade_are_bounded():
    with pytest.raises(InvalidInputError, match="10,001 capture points asked"):
        orbit((0.0, 0.0), 10.0, 5.0, n_points=MAX_CAPTURE_POINTS + 1)
    with pytest.raises(InvalidInputError, match="capture points asked.*increase trigger_distance"):
        orbit((0.0, 0.0), 1e6, 5.0, trigger_distance=1.0)
    square = Region.from_enu([(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)])
    n = len(lawnmower(square, 10.0, 10.0, 10.0))
    layers_needed = MAX_CAPTURE_POINTS // n + 1
    with pytest.raises(InvalidInputError, match=f"{n} points per layer times {layers_needed} layers"):
        layers(square, 10.0, 10.0, [10.0 + i for i in range(layers_needed)])
    with pytest.raises(InvalidInputError, match="capture points asked"):
        facade((0.0, 0.0), (1000.0, 0.0), 1.0, 100.0, 1.0, 1.0, 5.0)


# ---------------------------------------------------------------------- near-coincident waypoints
def test_waypoints_closer_than_the_minimum_separation_are_refused_up_front():
    # Interior waypoints 1e-9 m apart on a 20 m path: the optimum crosses that gap in 5e-11 s, where the
    # thrust moves the drone by 3e-20 m, far below the rounding of the positions (2e-15 m), so no
    # segment there can be solved and verified in float64.
    wp = np.array([(0.0, 0.0, 0.0), (10.0, 0.0, 0.0), (10.0 + 1e-9, 0.0, 0.0), (20.0, 0.0, 0.0)])
    with pytest.raises(InvalidInputError, match="apart"):
        tofly.plan(wp, accel_max=20.0)
    assert math.isfinite(tofly.plan(wp[[0, 1, 3]], accel_max=20.0).duration)


def test_segment_sampling_is_bounded_like_trajectory_sampling():
    # Segment.sample, costates and hamiltonian take at most tofly.plan.MAX_SAMPLES times, as
    # Trajectory.sample does: each (N, 3) result of 10^7 times is ~240 MB.
    from tofly.defaults import MAX_SAMPLES

    seg = tofly.steer((0, 0, 0), (0, 0, 0), (1, 0, 0), (0, 0, 0), accel_max=10.5)
    too_many = np.zeros(MAX_SAMPLES + 1)
    for method in (seg.sample, seg.costates, seg.hamiltonian):
        with pytest.raises(InvalidInputError, match=f"more than the limit of {MAX_SAMPLES} per call"):
            method(too_many)
