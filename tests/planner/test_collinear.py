"""Collinear runs of waypoints: the optimum sits on a kink of the total time (issue 17).

Rest to rest along a row across gravity, the fastest flight accelerates at full thrust to the
middle and brakes at full thrust from there. Every segment then flies one constant thrust, and a
whole family of costates gives it (``crates/tofly-core/src/waypoints/stationarity.rs``), so the
costate jumps of the solves' own costates stay at ~0.32 at the optimum. The optimiser's measure
takes the family into account; these tests check it against things it does not compute: the
closed form of the 1D flight, one-sided finite differences of the total over random directions,
the NLP with five switching points and the PMP extension.
"""

from __future__ import annotations

import numpy as np
import pytest
import tofly
from cases import PMM, assert_no_slower_than_nlp_and_pmp, steepest_one_sided_decrease
from tofly import _core

ZERO_G = {"accel_max": 5.0, "gravity": (0.0, 0.0, 0.0)}


def row(points: int, spacing: float = 10.0) -> np.ndarray:
    """``points`` waypoints ``spacing`` m apart along x, at 20 m altitude."""
    return np.array([[spacing * i, 0.0, 20.0] for i in range(points)])


# Odd numbers of waypoints: the switch from accelerating to braking falls on the middle one. At 31
# and 51 waypoints without gravity, segments at the exact bang-bang speeds used to be solved on a far
# slower extremal (the goal is on the tip of the reachable set; tests/core/test_steer.py).
@pytest.mark.parametrize("points", [3, 5, 11, 21, 31, 51])
@pytest.mark.parametrize("drone", ["pmm", "zero g"])
def test_a_row_rest_to_rest_converges_to_the_closed_form(points, drone):
    kw = PMM if drone == "pmm" else ZERO_G
    wp = row(points)
    traj = tofly.plan(wp, **kw)
    o = traj.optimizer
    assert o is not None and o.converged and o.init == "heuristic", o
    assert o.stationarity <= 1e-8
    # Full thrust a = √(A² − |g|²) along the row: T = 2 √(L / a) over the length L.
    a = np.sqrt(kw["accel_max"] ** 2 - np.dot(kw["gravity"], kw["gravity"]))
    length = 10.0 * (points - 1)
    # Each segment is certified to a gauge of 1e-13; 1e-12 relative covers the sum of 20.
    assert traj.duration == pytest.approx(2.0 * np.sqrt(length / a), rel=1e-12)


@pytest.mark.parametrize("points", [5, 11])
def test_no_direction_descends_at_the_certified_row(points):
    wp = row(points)
    traj = tofly.plan(wp, **PMM)
    assert traj.optimizer is not None and traj.optimizer.converged
    worst = steepest_one_sided_decrease(wp, traj.waypoint_velocities, PMM, seed=points)
    # One-sided difference quotients: the total grows like √δ or δ / ln(1/δ) off the kink, so they
    # are non-negative up to rounding (segment times certified to ~1e-13 relative: 3.5 s × 1e-13 / h
    # ≈ 4e-7). In the measure's units (accel_max × rate) that is 1.2e-5.
    assert worst * PMM["accel_max"] <= 2e-5, worst


def test_the_row_is_no_slower_than_the_fine_nlp_and_the_pmp_extension():
    assert_no_slower_than_nlp_and_pmp(row(11), PMM)


def test_a_corner_that_is_not_the_optimum_is_not_certified():
    # With the paper's weak drone (10.5 m/s² against 9.8) on four collinear waypoints, the corner where
    # the first and last segments fly one constant full thrust along the row (a = √(A² − g²) across
    # gravity, so the speed at waypoints 1 and 2 is √(2 a 10)) takes 5.6292 s; the optimum dips between
    # the waypoints and takes 5.6219 s. Newton from the cheap start used to stall at that corner. The
    # measure there (no iteration: the start's own) must not call it converged.
    wp = np.array([[0.0, 0, 5], [10.0, 0, 5], [20.0, 0, 5], [30.0, 0, 5]])
    kw = {"accel_max": 10.5, "gravity": (0.0, 0.0, -9.8)}
    speed = np.sqrt(2 * np.sqrt(10.5**2 - 9.8**2) * 10.0)
    at_corner = np.array([[0, 0, 0], [speed, 0, 0], [speed, 0, 0], [0, 0, 0]], dtype=float)
    corner = _core.optimize_velocities(
        wp, (0, 0, 0), (0, 0, 0), speed_caps=np.full(4, np.inf), init=at_corner, max_iterations=0, **kw
    )
    best = tofly.plan(wp, **kw)
    assert best.optimizer is not None and best.optimizer.converged
    assert sum(s.duration for s in corner.segments) > best.duration + 1e-3
    assert corner.stop != "converged" and corner.stationarity > 1e-2


@pytest.mark.parametrize("points", [3, 5, 9])
def test_a_vertical_row_converges_to_the_1d_minimum(points):
    # Rest to rest straight up through waypoints 10 m apart: full thrust up, then full thrust down,
    # with the switch inside a segment. The vertical projection of any flight is a 1D flight with
    # accelerations in [-(A + g), A - g], whose minimum time is a proven lower bound; this one meets
    # it, so it is the global minimum. Newton alone stalled a hair off the full-thrust segments
    # (deficits of 1e-8); the snap onto full thrust lets the measure certify it.
    a, g = PMM["accel_max"], 9.8066
    wp = np.array([[0.0, 0.0, 5.0 + 10.0 * i] for i in range(points)])
    traj = tofly.plan(wp, **PMM)
    o = traj.optimizer
    assert o is not None and o.converged and o.stationarity <= 1e-8, o
    height = 10.0 * (points - 1)
    lower = np.sqrt(2.0 * height * (1.0 / (a - g) + 1.0 / (a + g)))
    # Each segment certified to a gauge of 1e-13; 1e-11 relative covers the sum.
    assert traj.duration == pytest.approx(lower, rel=1e-11)
