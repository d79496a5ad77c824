"""The tracking cone in the direct method's programme (issue 16, ``tofly.direct._with_tracking``).

On one small grid (two segments of 12 ramps, the Crazyflie's model at tilt 50°, thrust rate 15 m/s³,
hover ends; about a second a solve):

- a bound far above any error changes nothing: the least peak is the programme's without the model;
- a tight bound binds (the peak rises above 1; with hover ends and without), and the model's error
  recomputed here from the returned thrust, by :meth:`TrackingModel.step` chained with the same frozen
  directions, meets ``‖e‖ ≤ m E`` at every node, ramp middle and settling time: the programme's
  equalities are the model.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import tofly
from test_tracking import CF
from tofly import direct
from tofly.tracking import SETTLE_TIMES

G = np.array([0.0, 0.0, -9.81])
#: The Crazyflie at 0.85 of its thrust (tofly.sim.Vehicle.preset("crazyflie").accel_max(0.85)).
AMAX = 16.291666666666668
BASE = tofly.Limits(accel_max=AMAX, max_tilt=50.0, max_thrust_rate=15.0, hover_ends=True)
WP = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 10.0], [10.0, 8.0, 10.0]])
#: The plan's durations within BASE (tofly.plan(WP, limits=BASE)), s.
DURATIONS = np.array([2.18484143, 1.9946268])


def _grid() -> direct.Grid:
    ns = 12
    nodes = ns * np.arange(1, 3)
    return direct.Grid(np.repeat(DURATIONS / ns, ns), nodes, WP, np.zeros(3), np.zeros(3), np.full(3, np.inf))


def _errors(traj: tofly.RampThrustTrajectory, frozen: np.ndarray) -> np.ndarray:
    """‖e‖ at the nodes, the ramp middles and the settling times, the model frozen as the programme's."""
    _, v = traj.node_states()
    u = traj.node_thrust
    hover = -G
    x = np.concatenate([np.zeros(6), -(u[0] + G)])  # the vehicle at hover at the start
    out = [0.0]
    for p, h in enumerate(traj.piece_durations):
        full = np.concatenate([x, v[p], u[p] + G, (u[p + 1] - u[p]) / h])
        mid = (frozen[p] + frozen[p + 1]) / 2
        out.append(float(np.linalg.norm((CF.step(mid, h / 2) @ full)[:3])))
        x = (CF.step(mid, h) @ full)[:9]
        out.append(float(np.linalg.norm(x[:3])))
    # The reference at rest at the end: ė and φ jump by its last velocity and acceleration.
    rest = np.concatenate([x + np.concatenate([np.zeros(3), v[-1], u[-1] + G]), np.zeros(9)])
    out += [float(np.linalg.norm((CF.step(hover, s) @ rest)[:3])) for s in SETTLE_TIMES]
    return np.array(out)


def test_a_loose_bound_changes_nothing() -> None:
    unit = float(np.mean(DURATIONS))
    without = direct.least_peak(_grid(), BASE, G, unit)
    loose = dataclasses.replace(BASE, tracking=CF, max_tracking_error=10.0)
    with_model = direct.least_peak(_grid(), loose, G, unit)
    # Both at clarabel's 1e-9 tolerances; the extra columns are free: the same minimum to ~1e-9.
    assert with_model.peak == pytest.approx(without.peak, abs=1e-7)


@pytest.mark.parametrize(
    ("refrozen", "hover", "bound"),
    # Within BASE the plan's predicted error is 0.33 m; without hover ends its durations leave room
    # (peak 0.7 at 0.3 m), so a tighter bound binds.
    [(False, True, 0.3), (True, True, 0.3), (True, False, 0.1)],
)
def test_a_tight_bound_binds_and_the_errors_are_the_models(refrozen: bool, hover: bool, bound: float) -> None:
    unit = float(np.mean(DURATIONS))
    # Without hover ends the reference stops at a thrust other than hover: the jump after the end.
    lim = dataclasses.replace(BASE, hover_ends=hover, tracking=CF, max_tracking_error=bound)
    frozen = np.tile(-G, (len(_grid().piece_durations) + 1, 1))
    res = direct.least_peak(_grid(), lim, G, unit)
    if refrozen:
        assert res.thrust is not None
        frozen = res.thrust
        res = direct.least_peak(_grid(), lim, G, unit, frozen=frozen)
    assert res.thrust is not None and res.peak > 1.0 + 1e-3
    traj = direct.ramp_trajectory(_grid(), res.thrust, lim, G, None)
    err = _errors(traj, frozen)
    # The cone holds to clarabel's feasibility tolerance (1e-9, scaled) and the polish of ramp_trajectory
    # moves the thrust by ~1e-9 relative: 1e-6 m is three orders above both.
    assert np.max(err) <= res.peak * bound + 1e-6
    # And it binds: the largest error is the scaled bound (to the same tolerance).
    assert np.max(err) == pytest.approx(res.peak * bound, abs=1e-6)
