"""tofly's limited solves against the independent reference (tests/reference_limits.py).

The reference is a discretised least-peak cone programme on N = 300 equal pieces, written separately
and sharing no code with tofly (piecewise-constant thrust without a rate limit, piecewise-linear with
one; its own scan and certified steps). Both are restrictions of the continuous problem, so both sit
above the true minimum; the reference is within about 2e-4 of it at N = 300 (its own tests measure
1e-6 to 1.9e-4 against closed forms). So:

- tofly's time must be at most ``T_ref (1 + 1e-4)``, the issue's bound: tofly's refined grid is as
  fine as the reference's where the thrust bends;
- and at least ``T_ref (1 − 1e-3)``: well below the reference would be below the true minimum, which
  no trajectory within the limits can be (it would mean a limit broken somewhere).
"""

from __future__ import annotations

import numpy as np
import pytest
import tofly
from reference_limits import min_time_limited

G = np.array([0.0, 0.0, -9.81])
A = 15.0
ZERO = np.zeros(3)

MOVES = {
    "rest": (ZERO, ZERO, np.array([40.0, 10.0, 6.0]), ZERO),
    "flying": (ZERO, np.array([6.0, 0.0, 0.0]), np.array([20.0, 25.0, -5.0]), np.array([0.0, 3.0, 0.0])),
    "dive": (ZERO, np.array([0.0, 0.0, -1.0]), np.array([10.0, 0.0, -30.0]), ZERO),
    "cruise": (ZERO, np.array([8.0, 0.0, 0.0]), np.array([30.0, 10.0, 0.0]), ZERO),  # starts at its top speed
}
LIMITS = {
    "speed": {"max_speed": 8.0},
    "climb": {"max_climb": 2.0},
    "descent": {"max_descent": 1.5},
    "tilt": {"max_tilt": 30.0},
    "rate+hover": {"max_thrust_rate": 40.0, "hover_ends": True},
    "all": {
        "max_speed": 8.0,
        "max_climb": 2.0,
        "max_descent": 1.5,
        "max_tilt": 40.0,
        "max_thrust_rate": 50.0,
        "hover_ends": True,
    },
}
CASES = [
    ("rest", "speed"),
    ("rest", "climb"),
    ("rest", "tilt"),
    ("rest", "rate+hover"),
    ("flying", "descent"),
    ("flying", "all"),
    ("dive", "speed"),
    ("dive", "tilt"),
    ("cruise", "speed"),
    ("cruise", "rate+hover"),
]


@pytest.mark.parametrize(("move", "limit"), CASES, ids=[f"{m}-{lim}" for m, lim in CASES])
def test_limited_time_matches_the_reference(move: str, limit: str) -> None:
    r0, v0, r1, v1 = MOVES[move]
    kw = LIMITS[limit]
    traj = tofly.steer(r0, v0, r1, v1, limits=tofly.Limits(accel_max=A, **kw), gravity=G)
    ref = min_time_limited(r0, v0, r1, v1, accel_max=A, gravity=G, N=300, **kw)
    assert ref.T * (1 - 1e-3) <= traj.duration <= ref.T * (1 + 1e-4)


@pytest.mark.slow
@pytest.mark.parametrize("move", list(MOVES))
@pytest.mark.parametrize("limit", list(LIMITS))
def test_every_move_and_limit_matches_the_reference(move: str, limit: str) -> None:
    """The whole table (about a minute): every move with every limit."""
    test_limited_time_matches_the_reference(move, limit)
