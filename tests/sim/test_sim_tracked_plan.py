"""A plan under Limits.tracking, flown in rotorpy (issue 16): the error the planner bounds is the flown one,
to the model's measured mismatch.

The 3-waypoint hop of tests/planner/test_plan_tracking.py on the Crazyflie (tilt 50°, thrust rate 15 m/s³,
hover ends, 0.85 of the thrust), seed 0. Measured: without the bound the plan (4.18 s) flies at 0.364 m
(predicted 0.333 m); at 0.3 m, 4.20 s and 0.328 m flown (predicted 0.302 m); at 0.2 m, 4.49 s and 0.224 m
(0.201 m). The model is optimistic by 0.023-0.031 m here and by 0.028-0.043 m on the 5 × 4 survey at
0.45 m (0.481-0.494 m flown): the test allows 0.05 m over the bound, and asks the bound to cut the flown
error by at least 0.02 m (measured 0.036 m).
"""

from __future__ import annotations

import numpy as np
import pytest
import tofly
from tofly.sim import Vehicle, track, tracking_model

pytest.importorskip("rotorpy", reason="rotorpy is the optional extra tofly[sim]")

G = np.array([0.0, 0.0, -9.81])
WP = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 10.0], [10.0, 8.0, 10.0]])
#: The model's worst measured optimism (the survey, above) rounded up, m.
MISMATCH = 0.05


def test_the_flown_error_is_within_the_bound_and_the_mismatch() -> None:
    cf = Vehicle.preset("crazyflie")
    kw = {"accel_max": cf.accel_max(0.85), "max_tilt": 50.0, "max_thrust_rate": 15.0, "hover_ends": True}
    plain = track(tofly.plan(WP, limits=tofly.Limits(**kw), gravity=G), cf, seed=0)
    bound = 0.3
    lim = tofly.Limits(**kw, tracking=tracking_model(cf), max_tracking_error=bound)
    flown = track(tofly.plan(WP, limits=lim, gravity=G), cf, seed=0)
    assert flown.completed and flown.saturation == 0.0
    assert flown.max_error <= bound + MISMATCH
    assert flown.max_error < plain.max_error - 0.02  # measured 0.328 m against 0.364 m
