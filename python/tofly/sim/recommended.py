"""The limits measured to keep a tofly plan trackable on a rotorpy vehicle: :func:`recommended_limits`.

How they were found
-------------------
By flying plans, not by a formula: ``benches/bench_sim_tracking.py`` (its docstring lists the runs) plans
each case with ``accel_max = margin × max_thrust / mass`` over a sweep of margins, with and without
further :class:`~tofly.Limits` (``tofly.plan(..., limits=)``, issue 15's direct method), flies every plan with
:func:`tofly.sim.track` (rotorpy 3.0.0's ``Multirotor`` with its default aerodynamics, its stock
``SE3Control``, 100 Hz, fixed yaw 0, one second of hover after the end) and calls a plan trackable when the
largest position error is at most 0.5 m and a rotor is commanded beyond its range at most 5 % of the time
(:data:`~tofly.sim.TRACKABLE_ERROR`, :data:`~tofly.sim.TRACKABLE_SATURATION`). The cases are the paper's
5 × 4 survey (:func:`tofly.survey.zigzag`, 10 m × 8 m cells, rest to rest), a climb (rest to rest, 4 m east
and 3 m up) and a flying start (3 m/s east to rest 4 m north).

Crazyflie (thrust to weight 1.95: a margin must exceed 0.512 to climb at all), the survey:

====================================  ======  ===========  =========  ==========  =========
plan                                  margin  flight time  max error  saturation  trackable
====================================  ======  ===========  =========  ==========  =========
optimal, thrust ball only             0.55    28.66 s      0.417 m    0.0 %       yes
optimal, thrust ball only             0.58    24.62 s      0.483 m    0.0 %       yes
optimal, thrust ball only             0.59    23.74 s      0.502 m    0.2 %       no
optimal, thrust ball only             0.70    18.62 s      0.693 m    6.8 %       no
pmp / nlp, thrust ball only           0.60    23.0-23.2 s  0.53 m     ≤ 0.2 %     no
minimum snap                          0.75    20.43 s      0.493 m    0.0 %       yes
minimum snap                          0.80    19.29 s      0.545 m    0.0 %       no
optimal, rate 20 m/s³, hover ends     0.60    23.26 s      0.502 m    0.0 %       no
optimal, rate 10 m/s³, hover ends     0.60    23.62 s      0.462 m    0.0 %       yes
optimal, rate 10 m/s³, hover ends     0.80    18.99 s      0.546 m    0.0 %       no
optimal, tilt 35°, rate 10 m/s³       0.65    22.38 s      0.500 m    0.0 %       no
optimal, tilt 35°, rate 10 m/s³       0.80    22.20 s      0.475 m    0.0 %       yes
optimal, tilt 35°, rate 7.5 m/s³      0.70    22.77 s      0.449 m    0.0 %       yes
optimal, tilt 35°, rate 7.5 m/s³ (*)  0.80    22.74 s      0.441 m    0.0 %       yes
optimal, tilt 35°, rate 7.5 m/s³      0.90    22.74 s      0.441 m    0.0 %       yes
optimal, tilt 35°, rate 5 m/s³        0.80    24.25 s      0.397 m    0.0 %       yes
====================================  ======  ===========  =========  ==========  =========

(*) the recommendation. Every limited plan has ``hover_ends``.

What it shows. The bang-bang plans of the paper's model (the thrust at ``accel_max`` throughout, its
direction jumping at waypoints and flipping at switches) are trackable only with about 42 % of the thrust
left to the controller; ``optimal``, ``pmp`` and ``nlp`` track alike (within 0.04 m). Once the thrust rate
is bounded, saturation vanishes and the error is set by the thrust rate (SE3 lags the commanded
acceleration by the motor lag and its attitude loop, about 0.26 s) and by rotor drag at speed, which SE3
does not compensate (with ``aero=False`` the recommended plan errs by 0.22 m, not 0.44 m); the margin then
hardly matters. Capping the speed (10 or 12 m/s, with a rate of 10 or 20 m/s³) gave nothing faster. The
recommendation is the fastest setting that was trackable at every margin tried, with 0.06 m to spare:
``max_tilt`` 35°, ``max_thrust_rate`` 7.5 m/s³ with hover at both ends, at a margin of 0.8, 22.74 s on the
survey (7.6 % faster than the fastest trackable thrust-ball plan, 24.62 s, but 11 % slower than minimum snap's
20.43 s: issue 16's target, 10 % faster than minimum snap, is not met by today's planners). The same limits
fly the climb in 2.77 s (0.15 m; unlimited: 3.03 s at 0.55, minimum snap 2.12 s at 0.85) and the flying start
in 2.97 s (0.15 m; unlimited: 1.73 s at 0.60). With rotorpy's aerodynamics off minimum snap tracks up to
0.85 (19.29 s at 0.80, issue 16's figure) and the thrust-ball plans only up to 0.55.

rotorpy stops a flight faster than 20 m/s on an axis (``OVER_SPEED``): the thrust-ball survey reaches that
at margins of 0.75 and more.

Other vehicles, the survey. PX4 SIH quad-X (1 kg, thrust to weight 2.04): no thrust-ball plan is trackable
(0.55: 1.21 m, 18 % saturated); minimum snap is up to 0.75 (19.66 s, 0.355 m); the Crazyflie's limits at 0.8
fly it in 22.74 s (0.255 m, no saturation), and without the tilt limit in 20.52 s (0.343 m, 3.9 %), with a
thrust rate of 15 m/s³ not at all. Only that one margin was measured with limits; it is the recommendation.
Crazyflie Brushless (at 300 Hz, see :data:`tofly.sim.track.MAX_KD_ATT_STEP`): nothing is trackable, not even
minimum snap at 0.30 (32.8 s, 2.3 m): its rotor drag and translational lift (``k_d`` 5.1e-6, ``k_h`` 1.1e-3)
are more than SE3, without integral action, rejects at survey speeds; it has no recommendation.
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
            margin=0.8,
            max_tilt=35.0,
            max_thrust_rate=7.5,
            hover_ends=True,
            note="benches/bench_sim_tracking.py: the survey in 22.74 s, max error 0.441 m, no saturation "
            "(trackable at margins 0.7, 0.8 and 0.9); SE3Control, aero on, 100 Hz",
        ),
        "px4_sihsim_quadx": Measurement(
            margin=0.8,
            max_tilt=35.0,
            max_thrust_rate=7.5,
            hover_ends=True,
            note="benches/bench_sim_tracking.py: the survey in 22.74 s, max error 0.255 m, no saturation "
            "(margin 0.8 only); SE3Control, aero on, 100 Hz",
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
