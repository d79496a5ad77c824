"""tofly.sim.tracking_model: the measured Crazyflie model, its rotor constants rotorpy's own."""

from __future__ import annotations

import numpy as np
import pytest
from tofly import InvalidInputError
from tofly.sim import Vehicle, tracking_model
from tofly.sim._rotorpy import load_params
from tofly.sim.adapter import RotorDrag

pytest.importorskip("rotorpy", reason="rotorpy is the optional extra tofly[sim]")


def test_crazyflie_model_drag_is_the_simulators() -> None:
    model = tracking_model("crazyflie")
    assert model.kp == (6.5, 6.5, 15.0) and model.tau_across == 0.1712
    rotor = RotorDrag.from_params(load_params(Vehicle.preset("crazyflie")))
    u = np.array([2.0, -1.0, 9.0])
    want = rotor.force(np.eye(3), np.tile(rotor.mass * u, (3, 1)), np.zeros(3)).T / rotor.mass
    # The same products in another order: rounding only (entries ~0.25 1/s).
    np.testing.assert_allclose(model.drag_matrix(u), want, rtol=0, atol=1e-12)
    assert tracking_model(Vehicle.preset("crazyflie")) == model
    params = load_params(Vehicle.preset("crazyflie"))
    for name in ("mass", "num_rotors", "k_eta", "k_d", "k_z"):
        assert getattr(model, name) == params[name]
    assert model.rotor_speed_range == (params["rotor_speed_min"], params["rotor_speed_max"])


def test_unmeasured_vehicle() -> None:
    with pytest.raises(InvalidInputError, match="no measured tracking model"):
        tracking_model("hummingbird")
