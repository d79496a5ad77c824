"""The limits measured to keep a tofly plan trackable on a rotorpy vehicle: :func:`recommended_limits`.

How they were found
-------------------
By flying plans, not by a formula: ``benches/bench_sim_tracking.py`` plans each case with
``accel_max = margin × max_thrust / mass`` over a sweep of margins, flies every plan with
:func:`tofly.sim.track` (rotorpy 3.0.0's ``Multirotor`` with its default aerodynamics, its stock
``SE3Control``, 100 Hz, fixed yaw 0, one second of hover after the end) and calls a plan trackable when the
largest position error is at most 0.5 m and a rotor is commanded beyond its range at most 5 % of the time
(:data:`~tofly.sim.TRACKABLE_ERROR`, :data:`~tofly.sim.TRACKABLE_SATURATION`). The recommended margin is the
largest at which every plan of the sweep, and every smaller margin, was trackable. The cases are the
paper's 5 × 4 survey (:func:`tofly.survey.zigzag`, 10 m × 8 m cells, rest to rest), a climb (rest to rest,
4 m east and 3 m up) and a flying start (3 m/s east to rest 4 m north); the planners ``optimal``, ``pmp``
and ``nlp`` (which track alike, within 0.02 m).

Crazyflie (:data:`MEASURED`; thrust to weight 1.95, so a margin must exceed 0.512 to climb at all):

====================  =======================  ==============  =============================
case                  largest trackable margin  flight time      first untrackable margin
====================  =======================  ==============  =============================
survey, optimal       0.58                      24.62 s         0.59: 0.502 m
survey, pmp / nlp     0.55 (0.60 fails)         28.69 / 28.88 s  0.60: 0.536 / 0.530 m
climb, optimal        0.55                      3.03 s          0.60: 1.04 m, 13.7 % saturated
flying start, optimal 0.60                      1.73 s          0.65: 0.52 m
survey, minimum snap  0.75                      20.43 s         0.80: 0.545 m
====================  =======================  ==============  =============================

So the bang-bang plans of the paper's model (the thrust at ``accel_max`` throughout, its direction jumping
at waypoints and flipping at switches) are trackable only with about 45 % of the thrust left to the
controller: the limit is the time the thrust direction takes to turn (motor lag 72 ms, attitude loop
``kd/kp`` = 0.18 s), not the thrust itself, which saturates only above 0.6. Minimum snap, whose thrust turns
smoothly, tracks at 0.75. With rotorpy's aerodynamics off (``aero=False``) minimum snap tracks up to 0.85
(19.29 s at 0.80, issue 16's figure) and tofly's optimal plan only up to 0.55.

The recommendation for a vehicle is the survey's margin, the most demanding case that is trackable at its
margin on every planner. Plans flown at rotorpy's 20 m/s safety speed on an axis are stopped by rotorpy
(``OVER_SPEED``): the survey reaches it at margins of 0.75 and more.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from ..errors import InvalidInputError
from ..limits import Limits
from .vehicle import Vehicle, as_vehicle

__all__ = ["MEASURED", "Measurement", "recommended_limits"]


@dataclass(frozen=True)
class Measurement:
    """What the sweep found for one vehicle: the margin of ``accel_max`` and the other limits, if any."""

    margin: float
    max_tilt: float | None = None
    max_thrust_rate: float | None = None
    max_speed: float | None = None
    hover_ends: bool = False
    note: str = ""


#: The measured recommendations, by rotorpy preset name (see the module for how they were found).
MEASURED: Mapping[str, Measurement] = MappingProxyType(
    {
        "crazyflie": Measurement(
            margin=0.58,
            note="benches/bench_sim_tracking.py: survey optimal trackable up to 0.58 (24.62 s, 0.483 m), "
            "0.59 fails (0.502 m); SE3Control, aero on, 100 Hz",
        ),
    }
)


def recommended_limits(vehicle: Vehicle | str = "crazyflie") -> Limits:
    """The :class:`tofly.Limits` measured to keep a plan trackable on ``vehicle`` in rotorpy (see the module).

    ``accel_max`` is the measured margin times the vehicle's ``max_thrust / mass``; plan with the vehicle's
    gravity: ``tofly.plan(wp, limits=recommended_limits("crazyflie"), gravity=(0, 0, -9.81))``.

    Raises
    ------
    InvalidInputError
        A vehicle that has not been measured (:data:`MEASURED`): measure it with
        ``benches/bench_sim_tracking.py --vehicle NAME``.
    """
    v = as_vehicle(vehicle)
    key = v.rotorpy_preset
    if key not in MEASURED:
        raise InvalidInputError(
            f"no measured limits for {v.name!r} (measured: {', '.join(MEASURED)}): fly a margin sweep with "
            "benches/bench_sim_tracking.py, or tofly.sim.track on your own plans"
        )
    m = MEASURED[key]
    return Limits(
        accel_max=v.accel_max(m.margin),
        max_tilt=m.max_tilt,
        max_thrust_rate=m.max_thrust_rate,
        max_speed=m.max_speed,
        hover_ends=m.hover_ends,
    )
