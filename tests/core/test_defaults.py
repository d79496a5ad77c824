"""One home for the defaults (:mod:`tofly.defaults`): every entry point applies the same values, and the
Rust core and Python refuse the same waypoint paths.

These compare two entry points that do not share code for the default (the Rust binding's
``gravity=None`` against Python's keyword default, Rust's validation against Python's), so a test fails
if either side is changed alone.
"""

from __future__ import annotations

import numpy as np
import pytest
import tofly
from tofly import _core
from tofly.defaults import GRAVITY, MIN_SEPARATION, PAPER_DRONE

START, GOAL = (0.0, 0.0, 0.0), (30.0, 20.0, 5.0)


def test_steer_without_gravity_flies_in_the_documented_default():
    bare = tofly.steer(START, (0, 0, 0), GOAL, (4, 0, 0), accel_max=PAPER_DRONE.accel_max)
    amax = PAPER_DRONE.accel_max
    explicit = tofly.steer(START, (0, 0, 0), GOAL, (4, 0, 0), accel_max=amax, gravity=GRAVITY)
    paper = tofly.steer(
        START, (0, 0, 0), GOAL, (4, 0, 0), accel_max=PAPER_DRONE.accel_max, gravity=PAPER_DRONE.gravity
    )
    # The same problem, so the same bits; and the default is not the paper's 9.8 (which would mean the
    # binding and Python disagree but happen to match in this test).
    assert bare.duration == explicit.duration
    assert bare.duration != paper.duration


def test_batch_and_plan_default_gravity_is_steer_s():
    r0, rf = np.array([START]), np.array([GOAL])
    v = np.zeros((1, 3))
    batch = tofly.steer_many(r0, v, rf, v, accel_max=10.5)
    one = tofly.steer(START, (0, 0, 0), GOAL, (0, 0, 0), accel_max=10.5)
    assert batch.duration[0] == one.duration
    wp = [START, GOAL]
    assert tofly.plan(wp, accel_max=10.5).duration == pytest.approx(one.duration, rel=1e-12)


def _rust_validate(waypoints: np.ndarray) -> None:
    """Rust's WaypointProblem validation, without Python's (max_iterations 0: no Newton step)."""
    n = len(waypoints)
    _core.optimize_velocities(
        waypoints, np.zeros(3), np.zeros(3), accel_max=10.5, gravity=GRAVITY, speed_caps=np.full(n, np.inf),
        max_iterations=0,
    )


@pytest.mark.parametrize("factor, refused", [(0.5, True), (2.0, False)])
def test_rust_and_python_refuse_the_same_close_waypoints(factor, refused):
    # A 100 m path whose middle pair is `factor` times the minimum separation apart: a gap of 1e-3 m
    # at factor 2, far above the rounding of the coordinates (1e-14 m), so the two sides of the
    # threshold are unambiguous in both languages.
    extent = 100.0
    gap = factor * MIN_SEPARATION * extent
    wp = np.array([(0.0, 0.0, 10.0), (50.0, 0.0, 10.0), (50.0 + gap, 0.0, 10.0), (extent, 0.0, 10.0)])
    if refused:
        with pytest.raises(tofly.InvalidInputError, match="apart"):
            _rust_validate(wp)
        with pytest.raises(tofly.InvalidInputError, match="apart"):
            tofly.plan(wp, accel_max=10.5)
    else:
        _rust_validate(wp)
        tofly.plan(wp, accel_max=10.5)
