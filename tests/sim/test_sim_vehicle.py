"""``tofly.sim.Vehicle`` (issue 16, part 3): thrust from mass and rotors, the presets against rotorpy's own
parameter modules, and rotorpy's frame (z up, g = 9.81) against tofly's default.

The preset table is a copy of four numbers per rotorpy vehicle, kept so that presets work without rotorpy:
the copy is checked here against the modules it was taken from, exactly (they are the same literals).
"""

from __future__ import annotations

import importlib
import importlib.util
import math

import numpy as np
import pytest
from tofly import InvalidInputError
from tofly.defaults import GRAVITY
from tofly.sim import PRESETS, Vehicle, as_vehicle

#: Relative rounding of a product of a few floats (k_eta ω² n / m): a few ulps.
RTOL = 4 * np.finfo(float).eps


def test_crazyflie_by_hand():
    v = Vehicle.preset("crazyflie")
    # rotorpy's crazyflie_params: 30 g, k_eta 2.3e-8 N/(rad/s)², 2500 rad/s, four rotors.
    assert v.max_thrust == pytest.approx(4 * 2.3e-8 * 2500**2, rel=RTOL)  # 0.575 N
    assert v.full_thrust_accel == pytest.approx(0.575 / 0.03, rel=RTOL)  # 19.17 m/s²
    assert v.accel_max(0.6) == pytest.approx(0.6 * 0.575 / 0.03, rel=RTOL)
    assert v.thrust_to_weight == pytest.approx(0.575 / (0.03 * 9.81), rel=RTOL)
    assert v.hover_margin == pytest.approx(0.03 * 9.81 / 0.575, rel=RTOL)
    assert v.gravity == GRAVITY == (0.0, 0.0, -9.81)
    assert v.plan_kwargs(0.7) == {"accel_max": v.accel_max(0.7), "gravity": GRAVITY}
    assert as_vehicle("crazyflie").max_thrust == v.max_thrust and as_vehicle(v) is v


def test_constructors_agree():
    a = Vehicle.from_rotors(0.5, k_eta=5.57e-06, rotor_speed_max=1500.0, num_rotors=4, name="hb")
    b = Vehicle.from_thrust(0.5, 4 * 5.57e-06 * 1500.0**2, name="hb")
    c = Vehicle.preset("hummingbird")
    assert a.max_thrust == pytest.approx(b.max_thrust, rel=RTOL)
    assert a.max_thrust == pytest.approx(c.max_thrust, rel=RTOL)
    assert a.rotorpy_preset is None and c.rotorpy_preset == "hummingbird" and b.params is None


@pytest.mark.parametrize(
    "call",
    [
        lambda: Vehicle.preset("crazyfly"),
        lambda: Vehicle.from_thrust(0.0, 1.0),
        lambda: Vehicle.from_thrust(1.0, float("nan")),
        lambda: Vehicle.from_rotors(1.0, k_eta=1e-6, rotor_speed_max=1000.0, num_rotors=0),
        lambda: Vehicle.from_rotors(1.0, k_eta=-1e-6, rotor_speed_max=1000.0),
        lambda: Vehicle.from_rotorpy_params({"mass": 1.0}),
        lambda: Vehicle.preset("crazyflie").accel_max(0.5),  # below the hover margin 0.512: cannot climb
        lambda: Vehicle.preset("crazyflie").accel_max(-1),
        lambda: as_vehicle(3),
    ],
)
def test_bad_input(call):
    with pytest.raises(InvalidInputError):
        call()


# --------------------------------------------------------------------------------------------------
# Against rotorpy
needs_rotorpy = pytest.mark.skipif(importlib.util.find_spec("rotorpy") is None,
                                   reason="rotorpy is the optional extra tofly[sim]")


@needs_rotorpy
@pytest.mark.parametrize("name", sorted(PRESETS))
def test_presets_are_rotorpys(name):
    params = importlib.import_module(PRESETS[name].module).quad_params
    p = PRESETS[name]
    assert (p.mass, p.k_eta, p.rotor_speed_max, p.num_rotors) == (
        params["mass"], params["k_eta"], params["rotor_speed_max"], params["num_rotors"])
    assert params["rotor_speed_min"] == 0  # the saturation measure takes both ends; rotorpy's are all 0
    v = Vehicle.from_rotorpy_params(params, name=name)
    assert v.max_thrust == Vehicle.preset(name).max_thrust and v.params["mass"] == params["mass"]


@needs_rotorpy
def test_rotorpys_frame_is_tofly_enu():
    """At the hover rotor speed that tofly.sim.track starts from, rotorpy's model has zero acceleration;
    with the rotors stopped it falls at 9.81 m/s² along −z: z up, gravity (0, 0, −9.81), tofly's default."""
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    m = Multirotor(quad_params)
    assert m.g == SE3Control(quad_params).g == -GRAVITY[2]
    hover = math.sqrt(quad_params["mass"] * 9.81 / (4 * quad_params["k_eta"]))
    state = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3),
             "wind": np.zeros(3), "rotor_speeds": np.full(4, hover)}
    ctrl = {"cmd_motor_speeds": np.full(4, hover)}
    # Rounding of m g − 4 k ω² (each ~0.3 N) over m: ~1e-15 m/s².
    assert np.allclose(m.statedot(state, ctrl, 0.01)["vdot"], 0.0, atol=1e-12)
    state["rotor_speeds"] = np.zeros(4)
    ctrl["cmd_motor_speeds"] = np.zeros(4)
    assert np.allclose(m.statedot(state, ctrl, 0.01)["vdot"], GRAVITY, atol=1e-12)
