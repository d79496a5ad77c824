"""The drag feedforward of ``tofly.sim.track`` (``drag_feedforward=True``, ``adapter.RotorDrag``).

- The feedforward is checked against rotorpy itself, not against RotorDrag's formulas: rotorpy's stock
  ``SE3Control`` is handed the compensated reference at a state on it (no error), its commanded attitude and
  rotor speeds are applied, and rotorpy's ``Multirotor.compute_body_wrench`` (aerodynamics on) then gives a
  total force whose acceleration is the plan's, to rounding (1e-9 m/s²); without the feedforward it misses
  by the drag, about 0.25 m/s² per m/s of airspeed on the Crazyflie.
- The reference differs from the plan in ``x_ddot`` only, and only where the airspeed is not zero.
- On the survey at the recommended limits the largest error falls from 0.487 m to 0.338 m (measured): the
  test asks for at most 0.36 m, and less than 0.75 of the error without.
- Without rotorpy's aerodynamics there is no drag and the option changes nothing.
"""

from __future__ import annotations

import numpy as np
import pytest
import tofly
from tofly import InvalidInputError
from tofly.sim import RotorpyTrajectory, Vehicle, track
from tofly.sim._rotorpy import load_params
from tofly.sim.adapter import RotorDrag
from tofly.survey import zigzag

pytest.importorskip("rotorpy", reason="rotorpy is the optional extra tofly[sim]")

CF = Vehicle.preset("crazyflie")
#: The limits recommended until 2026-12-24 (before the tracking model): the drag's tests need a limited
#: plan, not the recommendation of the day.
LIMITS = tofly.Limits(accel_max=CF.accel_max(0.85), max_tilt=47.5, max_thrust_rate=11.0, max_speed=16.0,
                      hover_ends=True)
G = np.array([0.0, 0.0, -9.81])


def _rotorpy_acceleration(params: dict, x: np.ndarray, v: np.ndarray, flat: dict) -> np.ndarray:
    """The acceleration rotorpy gives a vehicle at ``x``, ``v`` (not rotating) that SE3 commands with
    ``flat``: SE3's attitude is applied, then its rotor speeds (at zero attitude error, equal) are fed to
    rotorpy's own force model."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.multirotor import Multirotor
    from scipy.spatial.transform import Rotation

    ctrl = SE3Control(params)
    state = {"x": x, "v": v, "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3), "wind": np.zeros(3)}
    q = ctrl.update(0.0, state, flat)["cmd_q"]
    state["q"] = q
    speeds = ctrl.update(0.0, state, flat)["cmd_motor_speeds"]
    assert np.ptp(speeds) < 1e-6 * speeds.mean()  # at SE3's own attitude: no moment, equal rotor speeds
    model = Multirotor(params, aero=True)
    R = Rotation.from_quat(q).as_matrix()
    force_body, _ = model.compute_body_wrench(np.zeros(3), speeds, R.T @ v)
    return (R @ force_body + model.weight) / params["mass"]


@pytest.mark.parametrize("seed", range(4))
def test_feedforward_is_rotorpys_own_drag_at_the_reference(seed):
    params = load_params(CF)
    drag = RotorDrag.from_params(params)
    rng = np.random.default_rng(seed)
    v = rng.normal(size=3) * 6.0
    a = rng.normal(size=3) * 3.0
    yaw = float(rng.uniform(-np.pi, np.pi))
    ff = drag.feedforward(v, a, yaw, G)[0]
    x = np.array([1.0, 2.0, 3.0])
    flat = {"x": x, "x_dot": v, "x_ddot": ff, "yaw": yaw, "yaw_dot": 0.0}
    got = _rotorpy_acceleration(params, x, v, flat)
    np.testing.assert_allclose(got, a, rtol=0, atol=1e-9)
    # Without the feedforward SE3 gets the plan's acceleration and rotorpy's drag takes its share of it.
    miss = np.linalg.norm(_rotorpy_acceleration(params, x, v, dict(flat, x_ddot=a)) - a)
    speed = np.linalg.norm(v)
    assert 0.1 * speed < miss < 0.4 * speed


def test_the_reference_changes_in_x_ddot_only():
    traj = tofly.steer((0, 0, 0), (0, 0, 0), (8, 3, 1), (0, 0, 0), limits=LIMITS, gravity=tuple(G))
    drag = RotorDrag.from_params(load_params(CF))
    plain = RotorpyTrajectory(traj)
    comp = RotorpyTrajectory(traj, drag=drag)
    t = np.concatenate([[-1.0], np.linspace(0.0, traj.duration, 57), [traj.duration + 1.0]])
    a, b = plain.flat(t), comp.flat(t)
    for k in ("x", "x_dot", "x_dddot", "x_ddddot", "yaw", "yaw_dot"):
        np.testing.assert_array_equal(a[k], b[k])
    np.testing.assert_array_equal(comp.planned_acceleration(t), a["x_ddot"])
    np.testing.assert_allclose(
        b["x_ddot"], drag.feedforward(a["x_dot"], a["x_ddot"], a["yaw"], G), atol=1e-15
    )
    moving = np.linalg.norm(a["x_dot"], axis=1) > 0.5
    assert np.all(np.linalg.norm(b["x_ddot"] - a["x_ddot"], axis=1)[moving] > 0.1)
    at_rest = np.linalg.norm(a["x_dot"], axis=1) == 0.0  # the start, before it, the hover after the end
    assert at_rest.sum() >= 2
    np.testing.assert_array_equal(b["x_ddot"][at_rest], a["x_ddot"][at_rest])
    for k in (0, 5, len(comp.grid) - 1):  # rotorpy's calls on the grid are served from the cache
        np.testing.assert_allclose(
            comp.update(comp.grid[k])["x_ddot"], comp.flat(comp.grid[k])["x_ddot"][0], atol=1e-12
        )
    with pytest.raises(InvalidInputError, match="RotorDrag"):
        RotorpyTrajectory(traj, drag="rotor")


@pytest.mark.slow
def test_the_survey_tracks_better_with_the_feedforward():
    """With LIMITS. Measured: 0.487 m without, 0.338 m with (19.22 s, no saturation either way)."""
    traj = tofly.plan(zigzag(), limits=LIMITS, gravity=tuple(G))
    off = track(traj, CF)
    on = track(traj, CF, drag_feedforward=True)
    assert not off.drag_feedforward and on.drag_feedforward
    assert on.max_error < 0.36 and on.max_error < 0.75 * off.max_error
    assert on.rms_error < 0.75 * off.rms_error
    assert on.saturation <= 0.005 and on.completed
    # The plan's thrust is the same; what SE3 is asked for includes the drag (0.85 -> 0.93 of full thrust).
    assert on.thrust_fraction == pytest.approx(off.thrust_fraction, rel=1e-12)
    assert off.feedforward_thrust_fraction == off.thrust_fraction
    assert 0.9 < on.feedforward_thrust_fraction < 0.95


def test_without_aerodynamics_the_option_changes_nothing():
    traj = tofly.steer((0, 0, 0), (0, 0, 0), (3, 0, 0), (0, 0, 0), **CF.plan_kwargs(0.6))
    a = track(traj, CF, aero=False, settle=0.2)
    b = track(traj, CF, aero=False, drag_feedforward=True, settle=0.2)
    assert not b.drag_feedforward
    np.testing.assert_array_equal(a.position, b.position)
    with pytest.raises(InvalidInputError, match="drag_feedforward"):
        track(traj, CF, drag_feedforward=1)
