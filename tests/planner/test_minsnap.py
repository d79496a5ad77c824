"""Tests of the minimum-snap baseline (``tofly.minsnap``), cross-checked against ``minsnap-trajectories``.

Tolerances, and why:
- Cross-check (``CROSS_REL``): both codes solve the same strictly convex QP (degree 7, position and
  derivatives 1–3 continuous, velocity, acceleration and jerk zero at both ends), whose minimiser is unique,
  so they differ only by floating-point rounding in two differently conditioned linear solves. The
  observed difference is about 1e-12 of the waypoint extent; the tests allow 1e-8 of it, as the KKT
  matrix's condition number grows like (max/min segment time)⁷ and the cases here reach ratios of 6.
- Waypoints are passed to 1e-9 (absolute, for extents of tens of metres); end states are zero to 1e-9 of
  the derivative's peak.
- Continuity is checked by sampling ``EPS = 1e-7`` of a segment before and after each interior knot, so a
  continuous derivative differs by about EPS times the next derivative; the tests allow 1e-5 of the
  derivative's peak, and check that the (discontinuous) 7th derivative does jump, so the check can fail.
- Thrust: ``fit_to_thrust`` bisects on the time scale to 1e-9 relative against the exact per-segment
  maximum, so an independent dense sampling must stay below ``accel_max (1 + 1e-6)`` and reach
  ``accel_max (1 − 1e-3)``.
"""

from __future__ import annotations

import warnings

import minsnap_trajectories as ms
import numpy as np
import pytest
from tofly import Sample
from tofly.errors import InvalidInputError
from tofly.minsnap import (
    MinSnapTrajectory,
    allocate_times,
    fit_to_thrust,
    min_snap_plan,
    minimum_snap,
    snap_cost,
)

G = np.array([0.0, 0.0, -9.81])
CROSS_REL = 1e-8
EPS = 1e-7


def random_case(seed: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    waypoints = rng.uniform(-20.0, 20.0, (n, 3))
    times = rng.uniform(0.5, 3.0, n - 1)
    return waypoints, times


def survey(n_lines: int, per_line: int) -> np.ndarray:
    xs = np.linspace(0.0, 80.0, per_line)
    rows = []
    for k in range(n_lines):
        for x in xs if k % 2 == 0 else xs[::-1]:
            rows.append((x, 25.0 * k, 15.0))
    return np.array(rows)


def reference_positions(waypoints: np.ndarray, times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Positions from ``minsnap-trajectories`` (Bry–Roy closed form) for the same problem."""
    knots = np.concatenate(([0.0], np.cumsum(times)))
    last = len(waypoints) - 1
    refs = [
        ms.Waypoint(
            time=float(knots[i]), position=waypoints[i], **({"jerk": np.zeros(3)} if i in (0, last) else {})
        )
        for i in range(len(waypoints))
    ]
    polys = ms.generate_trajectory(
        refs, degree=7, idx_minimized_orders=4, num_continuous_orders=4, algorithm="closed-form"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # float rounding of the last sample time past the end
        return ms.compute_trajectory_derivatives(polys, t, 1)[0]


# --------------------------------------------------------------------------------------------------
# (a) Cross-check against minsnap-trajectories


@pytest.mark.parametrize(("seed", "n"), [(0, 2), (1, 3), (2, 6), (3, 12), (20, 20)])
def test_matches_minsnap_trajectories(seed, n):
    waypoints, times = random_case(seed, n)
    traj = minimum_snap(waypoints, times)
    t = np.linspace(0.0, traj.duration, 3001)
    ours = traj.sample(t).position
    theirs = reference_positions(waypoints, times, t)
    extent = np.max(np.abs(waypoints - waypoints[0]))
    assert np.max(np.abs(ours - theirs)) <= CROSS_REL * extent


def test_snap_cost_matches_quadrature():
    waypoints, times = random_case(4, 5)
    traj = minimum_snap(waypoints, times)
    knots = traj.waypoint_times
    x, wq = np.polynomial.legendre.leggauss(8)  # exact for the degree-6 integrand
    total = 0.0
    for i, dt in enumerate(times):
        t = knots[i] + 0.5 * dt * (x + 1.0)
        snap = traj.evaluate(t, 4)
        total += 0.5 * dt * float(np.sum(wq * np.sum(snap**2, axis=1)))
    assert traj.snap_cost == pytest.approx(total, rel=1e-9)
    assert snap_cost(waypoints, times) == pytest.approx(total, rel=1e-9)


# --------------------------------------------------------------------------------------------------
# (b) Waypoints, continuity, rest at the ends


def test_passes_waypoints_continuous_and_at_rest():
    waypoints, times = random_case(5, 8)
    traj = minimum_snap(waypoints, times, gravity=G)
    knots = traj.waypoint_times
    assert np.max(np.abs(traj.sample(knots).position - waypoints)) <= 1e-9
    dense = np.linspace(0.0, traj.duration, 4001)
    interior = knots[1:-1]
    for order in range(1, 8):
        peak = np.max(np.abs(traj.evaluate(dense, order)))
        left = traj.evaluate(interior - EPS * times[:-1], order)
        right = traj.evaluate(interior + EPS * times[1:], order)
        jump = np.max(np.abs(left - right))
        if order <= 6:
            assert jump <= 1e-5 * peak, order
        else:
            assert jump >= 1e-2 * peak  # degree 7 is C⁶, not C⁷: the check can see a jump
        if order <= 3:
            ends = traj.evaluate([0.0, traj.duration], order)
            assert np.max(np.abs(ends)) <= 1e-9 * peak, order


def test_sample_fields():
    waypoints, times = random_case(6, 4)
    traj = minimum_snap(waypoints, times, gravity=G)
    t = np.linspace(0.0, traj.duration, 50)
    s = traj.sample(t)
    assert isinstance(s, Sample)
    for arr in (s.position, s.velocity, s.acceleration, s.thrust):
        assert arr.shape == (50, 3) and arr.dtype == np.float64
    np.testing.assert_allclose(s.thrust, s.acceleration - G, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(traj.segment_durations, times)
    assert traj.duration == pytest.approx(float(np.sum(times)), rel=1e-15)


# --------------------------------------------------------------------------------------------------
# (c) Time scaling to the thrust bound


def peak_thrust_independent(traj: MinSnapTrajectory, gravity: np.ndarray, seed: int) -> float:
    rng = np.random.default_rng(seed)
    t = np.concatenate(
        (
            np.linspace(0.0, traj.duration, 100_001),
            rng.uniform(0.0, traj.duration, 50_000),
            traj.waypoint_times,
        )
    )
    a = traj.sample(t).acceleration
    return float(np.max(np.linalg.norm(a - gravity[None, :], axis=1)))


@pytest.mark.parametrize(("seed", "time_factor"), [(7, 1.0), (8, 0.05), (9, 20.0)])
def test_fit_to_thrust_touches_bound(seed, time_factor):
    waypoints, times = random_case(seed, 6)
    amax = 14.0
    traj = fit_to_thrust(minimum_snap(waypoints, times * time_factor), amax, G)
    peak = peak_thrust_independent(traj, G, seed)
    assert peak <= amax * (1 + 1e-6)
    assert peak >= amax * (1 - 1e-3)
    np.testing.assert_array_equal(traj.gravity, G)
    np.testing.assert_allclose(traj.sample(traj.waypoint_times).position, waypoints, rtol=0, atol=1e-9)


def test_fit_to_thrust_scales_down_and_up():
    waypoints, times = random_case(10, 4)
    slow = fit_to_thrust(minimum_snap(waypoints, times * 100.0), 15.0, G)
    fast = fit_to_thrust(minimum_snap(waypoints, times * 0.01), 15.0, G)
    assert slow.duration == pytest.approx(fast.duration, rel=1e-8)


# --------------------------------------------------------------------------------------------------
# (d) Time allocation


def test_allocation_lowers_snap_cost():
    waypoints = survey(2, 4)
    lengths = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    proportional = lengths / np.mean(lengths)
    alloc = allocate_times(waypoints, iterations=30)
    assert alloc.segment_times.shape == proportional.shape
    assert np.all(alloc.segment_times > 0)
    assert np.sum(alloc.segment_times) == pytest.approx(np.sum(proportional), rel=1e-12)
    j0 = snap_cost(waypoints, proportional)
    j1 = snap_cost(waypoints, alloc.segment_times)
    assert alloc.initial_cost == pytest.approx(j0, rel=1e-12)
    assert alloc.cost == pytest.approx(j1, rel=1e-12)
    assert j1 < 0.9 * j0
    assert 1 <= alloc.iterations <= 30
    assert "Mellinger" in alloc.note and "length-proportional" in alloc.note


def test_allocation_from_initial_keeps_total():
    waypoints, times = random_case(11, 5)
    alloc = allocate_times(waypoints, initial=times, iterations=10)
    assert np.sum(alloc.segment_times) == pytest.approx(np.sum(times), rel=1e-12)
    assert alloc.cost <= snap_cost(waypoints, times)
    assert "given initial" in alloc.note
    zero = allocate_times(waypoints, initial=times, iterations=0)
    np.testing.assert_array_equal(zero.segment_times, times)


def test_min_snap_plan():
    waypoints = survey(2, 3)
    traj, note = min_snap_plan(waypoints, accel_max=15.0, gravity=G)
    assert "Mellinger" in note and "time scaling" in note
    # The baseline's best shot: no slower than the fully descended allocation, scaled the same way.
    last = fit_to_thrust(minimum_snap(waypoints, allocate_times(waypoints, iterations=1000).segment_times,
                                      gravity=G), 15.0, G)
    assert traj.duration <= last.duration * (1 + 1e-12)
    peak = peak_thrust_independent(traj, G, 12)
    assert 15.0 * (1 - 1e-3) <= peak <= 15.0 * (1 + 1e-6)
    np.testing.assert_allclose(traj.sample(traj.waypoint_times).position, waypoints, rtol=0, atol=1e-9)


# --------------------------------------------------------------------------------------------------
# (e) Bad input


def test_bad_input():
    waypoints, times = random_case(13, 4)
    traj = minimum_snap(waypoints, times)
    bad_calls = [
        lambda: minimum_snap(waypoints[:1], times[:0]),
        lambda: minimum_snap(waypoints[:, :2], times),
        lambda: minimum_snap(np.where(np.eye(4, 3) > 0, np.nan, waypoints), times),
        lambda: minimum_snap(waypoints, times[:-1]),
        lambda: minimum_snap(waypoints, -times),
        lambda: minimum_snap(waypoints, np.r_[times[:-1], np.inf]),
        lambda: minimum_snap("abc", times),
        lambda: minimum_snap(waypoints, times, gravity=(0.0, 0.0)),
        lambda: traj.sample([-1.0]),
        lambda: traj.sample([traj.duration * 1.01]),
        lambda: traj.sample([np.nan]),
        lambda: traj.evaluate([0.0], 8),
        lambda: traj.time_scaled(0.0),
        lambda: allocate_times(np.vstack([waypoints, waypoints[-1:]])),
        lambda: allocate_times(waypoints, iterations=-1),
        lambda: allocate_times(waypoints, initial=np.zeros(3)),
        lambda: fit_to_thrust(traj, 9.0, G),
        lambda: fit_to_thrust(traj, np.nan, G),
        lambda: fit_to_thrust(traj, 15.0, (0.0, np.inf, 0.0)),
        lambda: fit_to_thrust("traj", 15.0, G),
        lambda: min_snap_plan(waypoints, accel_max=-1.0, gravity=G),
    ]
    for call in bad_calls:
        with pytest.raises(InvalidInputError):
            call()


def test_snap_cost_gradient_matches_finite_differences():
    """The allocation's exact gradient (envelope theorem) against Richardson central differences."""
    from tofly.minsnap import _snap_cost_and_gradient

    rng = np.random.default_rng(4)
    w = np.cumsum(rng.uniform(-10, 10, (9, 3)), axis=0)
    t = rng.uniform(0.5, 2.0, len(w) - 1)
    cost, grad = _snap_cost_and_gradient(w, t)
    assert cost == pytest.approx(snap_cost(w, t), rel=1e-12)
    for _ in range(5):
        d = rng.normal(size=len(t))
        d -= d.mean()  # total-preserving, as the allocation uses it

        def fd(h: float, d: np.ndarray = d) -> float:
            return (snap_cost(w, t + h * d) - snap_cost(w, t - h * d)) / (2 * h)

        richardson = (4 * fd(1e-4) - fd(2e-4)) / 3
        # Measured agreement ~2e-9 relative; h⁴ truncation and the KKT solves' rounding (~1e-12 of J
        # over h = 1e-4) stay below 1e-7.
        assert grad @ d == pytest.approx(richardson, rel=1e-7, abs=1e-7 * cost)


def test_min_snap_plan_meets_speed_caps_at_the_waypoints():
    waypoints = survey(2, 3)
    free, _ = min_snap_plan(waypoints, accel_max=15.0, gravity=G)
    free_speed = float(np.max(np.linalg.norm(free.evaluate(free.waypoint_times, 1), axis=1)))
    cap = 0.5 * free_speed
    capped, note = min_snap_plan(waypoints, accel_max=15.0, gravity=G, speed_cap=cap)
    speeds = np.linalg.norm(capped.evaluate(capped.waypoint_times, 1), axis=1)
    # Uniform slowing divides every speed by the same factor: the largest meets the cap to rounding.
    assert np.max(speeds) <= cap * (1 + 1e-12)
    assert "caps" in note and capped.duration > free.duration
    # Slowing down keeps the thrust bound (sampled independently of the fit).
    assert peak_thrust_independent(capped, G, 12) <= 15.0 * (1 + 1e-6)
