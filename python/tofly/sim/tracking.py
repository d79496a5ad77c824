"""The measured :class:`tofly.tracking.TrackingModel` of stock SE3 on a rotorpy vehicle (issue 16).

The Crazyflie's numbers are the fit of the split model (``benches/probe_error_cone.py``, ``--model split``)
to the survey flights of ``benches/bench_sim_error_model.py``: RMS mismatch 0.007-0.034 m, peaks within
-0.026..+0.006 m (docs/benchmarks.md, "A linear model of the tracking error"). The rotor constants are
rotorpy 3.0.0's own (its ``crazyflie_params``, copied here so that the model, and
:func:`tofly.sim.recommended_limits` with it, work without rotorpy; ``tests/sim`` checks them against
rotorpy's), so the drag matrix is the simulator's.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from .._validate import show
from ..errors import InvalidInputError
from ..tracking import TrackingModel
from .vehicle import Vehicle

__all__ = ["MEASURED_TRACKING", "tracking_model"]

#: Per rotorpy preset: SE3's gains (rotorpy 3.0.0's defaults for the preset), the fitted lags and drags, and
#: the preset's rotor constants.
MEASURED_TRACKING: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {
        "crazyflie": MappingProxyType(
            {
                "kp": (6.5, 6.5, 15.0),
                "kd": (4.0, 4.0, 9.0),
                "tau_across": 0.1712,
                "tau_along": 0.1165,
                "drag_error": 0.0316,
                "drag_gain": 1.0038,
                "mass": 0.03,
                "num_rotors": 4,
                "k_eta": 2.3e-08,
                "k_d": 1.02506e-06,
                "k_z": 7.553e-07,
                "rotor_speed_range": (0.0, 2500.0),
            }
        ),
    }
)


def tracking_model(vehicle: str | Vehicle) -> TrackingModel:
    """The measured tracking model of stock SE3 on ``vehicle`` (a preset name or a preset's
    :class:`~tofly.sim.Vehicle`; measured: ``"crazyflie"``), its rotor constants from rotorpy's parameters
    (rotorpy's, copied: rotorpy is not needed)."""
    v = Vehicle.preset(vehicle) if isinstance(vehicle, str) else vehicle
    if not isinstance(v, Vehicle) or v.rotorpy_preset not in MEASURED_TRACKING:
        raise InvalidInputError(
            f"no measured tracking model for {show(getattr(v, 'name', v))}: measured for "
            f"{', '.join(MEASURED_TRACKING)}"
        )
    return TrackingModel(**MEASURED_TRACKING[v.rotorpy_preset])
