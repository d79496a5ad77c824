"""tofly.plan under Limits.tracking (issue 16): IPOPT with the model inside, the cone programme's answer.

Small cases (3 waypoints, the Crazyflie's model; seconds): the plan meets every other limit (verified
as every plan), takes longer than the plan without the bound, and its error predicted with its own thrust
at every instant (:meth:`TrackingModel.predicted_error`, not the programme's frozen directions) is within
the bound. The frozen model's mismatch, measured on these cases: the own-thrust peak is 0.996–1.0 of the
bound at 0.3 m and 0.2 m; the check below allows TRACKING_CHECK_RTOL (2 %) as tofly.plan itself does, and
asserts the measured closeness to 1 %.

Its durations are checked against the cone programme with the exact propagator (not IPOPT's RK4): the plan
is shorter than the plan within the other limits stretched by one factor until the bound holds (the
start), and no segment alone can be shortened by 1 % with the bound still met (frozen at the plan's own
thrust): a local optimum of the durations, seen coordinate by coordinate.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import tofly
from test_direct_tracking import AMAX, BASE, WP, G
from test_tracking import CF
from tofly import direct
from tofly.direct_plan import PLAN_PIECES as NS
from tofly.direct_plan import TRACKING_CHECK_ATOL, TRACKING_CHECK_RTOL, tracking_peak


@pytest.fixture(scope="module")
def without() -> tofly.Trajectory:
    return tofly.plan(WP, limits=BASE, gravity=G)


@pytest.mark.parametrize("bound", [0.3, 0.2])
def test_the_predicted_error_is_within_the_bound(bound: float, without: tofly.Trajectory) -> None:
    assert tracking_peak(without, CF) > 0.3  # the bound binds: without it, 0.33 m
    lim = dataclasses.replace(BASE, tracking=CF, max_tracking_error=bound)
    traj = tofly.plan(WP, limits=lim, gravity=G)
    assert traj.limits == lim and traj.method == "direct"
    assert traj.duration > without.duration
    peak = tracking_peak(traj, CF)
    assert peak <= bound * (1 + TRACKING_CHECK_RTOL) + TRACKING_CHECK_ATOL
    # Measured 0.996 of the bound; 1 % above it would mean the frozen model drifted from the flown one.
    assert peak <= 1.01 * bound
    np.testing.assert_allclose(traj.sample(traj.waypoint_times).position, WP, atol=1e-6)
    x = traj.segment_durations
    unit = float(np.mean(x))

    def least(durations: np.ndarray) -> float:
        pieces = np.repeat(durations / NS, NS)
        grid = direct.Grid(pieces, NS * np.arange(1, 3), WP, np.zeros(3), np.zeros(3), np.full(3, np.inf))
        return direct.least_peak(grid, lim, G, unit, frozen=traj.node_thrust).peak

    # The start: the plan within BASE stretched by the least factor (to 1e-4) that meets the bound.
    lo, hi = 1.0, 1.5
    assert least(without.segment_durations * hi) <= 1.0
    while hi - lo > 1e-4:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if least(without.segment_durations * mid) <= 1.0 else (mid, hi)
    assert traj.duration < lo * without.duration
    for i in range(len(x)):
        shorter = x.copy()
        shorter[i] *= 0.99
        assert least(shorter) > 1.0


def test_with_a_thrust_rate_only() -> None:
    lim = tofly.Limits(accel_max=AMAX, max_thrust_rate=15.0, tracking=CF, max_tracking_error=0.3)
    traj = tofly.plan(WP[:2], limits=lim, gravity=G)
    assert tracking_peak(traj, CF) <= 0.3 * (1 + TRACKING_CHECK_RTOL) + TRACKING_CHECK_ATOL
