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

Crazyflie (thrust to weight 1.95: a margin must exceed 0.512 to climb at all), the survey. Every limited plan
has ``hover_ends``; "tilt", "rate" and "speed" are ``max_tilt``, ``max_thrust_rate`` and ``max_speed``:

==========================================  ========  =============  ===========  ==========  =========
plan                                        margin    flight time    max error    saturation  trackable
==========================================  ========  =============  ===========  ==========  =========
optimal, thrust ball only                   0.55      28.66 s        0.417 m      0.0 %       yes
optimal, thrust ball only                   0.58      24.62 s        0.483 m      0.0 %       yes
optimal, thrust ball only                   0.59      23.74 s        0.502 m      0.2 %       no
optimal, thrust ball only                   0.70      18.62 s        0.693 m      6.8 %       no
pmp / nlp, thrust ball only                 0.60      23.0-23.2 s    0.53 m       ≤ 0.2 %     no
minimum snap                                0.75      20.43 s        0.493 m      0.0 %       yes
minimum snap                                0.76      20.18 s        0.504 m      0.0 %       no
minimum snap                                0.80      19.29 s        0.545 m      0.0 %       no
rate 20 m/s³                                0.60      23.26 s        0.502 m      0.0 %       no
rate 10 m/s³                                0.60      23.62 s        0.462 m      0.0 %       yes
rate 10 m/s³                                0.65      21.33 s        0.502 m      0.0 %       no
rate 10 m/s³                                0.80      18.99 s        0.546 m      0.0 %       no
rate 8 m/s³                                 0.74      20.42 s        0.499 m      0.0 %       yes
rate 8 m/s³                                 0.75      20.35 s        0.502 m      0.0 %       no
rate 6 m/s³                                 0.8-1.0   22.10 s        0.498 m      0.0 %       yes
tilt 35°, rate 10 m/s³                      0.80      22.20 s        0.475 m      0.0 %       yes
tilt 35°, rate 7.5 m/s³ (until 2026-12)     0.7-0.9   22.74-22.77 s  0.441-0.449  0.0 %       yes
tilt 35°, rate 5 m/s³                       0.80      24.25 s        0.397 m      0.0 %       yes
tilt 45°, rate 8 m/s³                       0.8-1.0   20.54 s        0.473 m      0.0 %       yes
tilt 45°, rate 9 m/s³                       0.8, 0.9  20.04-20.05 s  0.489 m      0.0 %       yes
tilt 45°, rate 10 m/s³                      0.8-1.0   19.66-19.67 s  0.507-0.510  0.0 %       no
tilt 47.5°, rate 8.5 m/s³                   0.8, 0.9  19.98 s        0.496 m      0.0 %       yes
tilt 50°, rate 8 m/s³                       0.8-1.0   20.14-20.16 s  0.511-0.517  0.0 %       no
rate 10 m/s³, speed 10 m/s                  0.8-1.0   23.45 s        0.463 m      0.0 %       yes
rate 10 m/s³, speed 12 m/s                  0.8-1.0   21.51 s        0.517 m      0.0 %       no
rate 9.5 m/s³, speed 16 m/s                 0.90      19.57 s        0.498 m      0.0 %       yes
rate 10 m/s³, speed 16 m/s                  0.90      19.33 s        0.509 m      0.0 %       no
tilt 45°, rate 10 m/s³, speed 16 m/s        0.8-1.0   19.77-19.79 s  0.479-0.482  0.0 %       yes
tilt 47.5°, rate 11 m/s³, speed 16 m/s (+)  0.85      19.22 s        0.487 m      0.0 %       yes
tilt 47.5°, rate 11 m/s³, speed 16 m/s      0.80      19.24 s        0.492 m      0.0 %       yes
tilt 47.5°, rate 11 m/s³, speed 16 m/s      0.9, 1.0  19.21 s        0.487 m      0.5 %       yes
tilt 47.5°, rate 12 m/s³, speed 16 m/s      0.80      19.04 s        0.503 m      0.0 %       no
tilt 47.5°, rate 12 m/s³, speed 16 m/s      0.85-1.0  18.99-19.00 s  0.495-0.498  0-1.2 %     yes
tilt 50°, rate 11 m/s³, speed 16 m/s        0.8-1.0   19.00-19.06 s  0.498 m      0-0.2 %     yes
tilt 50°, rate 12 m/s³, speed 16 m/s        0.90      18.72 s        0.502 m      1.0 %       no
tilt 47.5°, rate 11 m/s³, speed 16.5 m/s    0.90      19.07 s        0.501 m      0.6 %       no
tilt 50°, rate 13 m/s³, speed 16.5 m/s      0.90      18.36 s        0.518 m      1.7 %       no
tilt 50°, rate 15 m/s³, speed 16 m/s        0.90      18.21 s        0.519 m      2.7 %       no
tilt 50°, rate 15 m/s³, model E 0.44 m      0.85      18.15 s        0.468 m      0.8 %       yes
tilt 50°, rate 15 m/s³, model E 0.45 m (*)  0.85      18.07 s        0.481 m      0.0 %       yes
tilt 50°, rate 15 m/s³, model E 0.45 m      0.80      18.24 s        0.493 m      0.0 %       yes
tilt 50°, rate 15 m/s³, model E 0.45 m      0.87      18.03 s        0.481 m      3.0 %       yes
tilt 50°, rate 15 m/s³, model E 0.45 m      0.90      17.98 s        0.481 m      6.3 %       no
tilt 50°, rate 15 m/s³, model E 0.46 m      0.85      18.01 s        0.493 m      0.0 %       yes
tilt 50°, rate 15 m/s³, model E 0.46 m      0.80      18.18 s        0.503 m      0.0 %       no
tilt 50°, rate 15 m/s³, model E 0.47 m      0.85      17.96 s        0.502 m      0.0 %       no
tilt 50°, rate 18 m/s³, model E 0.44 m      0.85      17.92 s        0.500 m      3.5 %       yes
tilt 50°, rate 18 m/s³, model E 0.45 m      0.85      17.84 s        0.522 m      3.9 %       no
tilt 55°, rate 15 m/s³, model E 0.44 m      0.85      17.85 s        0.492 m      1.2 %       yes
tilt 55°, rate 15 m/s³, model E 0.45 m      0.85      17.74 s        0.501 m      1.8 %       no
==========================================  ========  =============  ===========  ==========  =========

(*) the recommendation; (+) the recommendation until 2026-12-24. "model E" is ``max_tracking_error`` with
:func:`tofly.sim.tracking_model` (every one with hover ends).

What it shows. The bang-bang plans of the paper's model (the thrust at ``accel_max`` throughout, its
direction jumping at waypoints and flipping at switches) are trackable only with about 42 % of the thrust
left to the controller; ``optimal``, ``pmp`` and ``nlp`` track alike (within 0.04 m). Once the thrust rate
is bounded, saturation vanishes and the error comes from two sources that act along the flight: the lag of
SE3's attitude loop and the motor (about 0.26 s) behind the commanded acceleration, which grows with the
thrust rate, and rotor drag, which SE3 does not compensate and which grows with the speed (cruising at
17 m/s the vehicle is 0.40 m behind; with ``aero=False`` the recommendation errs by 0.323 m, not 0.487 m). The
largest error falls where both add up, accelerating out of a turn at speed. Each limit helps; the fastest
trackable plans were 20.42 s with a thrust rate alone (8 m/s³ at 0.74), 19.98 s with a tilt limit as well
(47.5°, 8.5 m/s³), 19.57 s with a speed cap instead (16 m/s, 9.5 m/s³) and 19.0-19.2 s with all three; with
the tilt limited the margin hardly matters (0.8 to 1.0 fly within 0.06 s of each other). A yaw along the
velocity instead of a fixed yaw changed nothing (0.474 m against 0.473 m, tilt 45°, rate 8 m/s³; the
Crazyflie's drag is the same along x and y), and SE3 reads neither jerk nor snap.

The recommendation since 2026-12-24 plans against the measured model of SE3's tracking error
(:func:`tofly.sim.tracking_model`, :class:`tofly.TrackingModel`: its attitude and rotor lag and the rotor
drag, fitted to survey flights), with ``max_tracking_error`` 0.45 m, ``max_tilt`` 50°, ``max_thrust_rate``
15 m/s³ and hover at both ends, at a margin of 0.85: the survey in 18.07 s with a largest error of 0.481 m
and no saturation, **11.6 % faster than minimum snap's 20.43 s, issue 16's target** (≤ 18.39 s). It is
the fastest setting found that is trackable at the neighbouring margins and bounds: 0.80 to 0.87 (0.90
saturates 6.3 % of the time) and bounds 0.44 to 0.46 m at 0.85. The model errs low by 0.02-0.04 m at the
bound, so the bound sits 0.05 m under the criterion; at a thrust rate of 18 m/s³ it errs low by more. The
climb takes 2.20 s (0.266 m; minimum snap 2.12 s) and the flying start 2.25 s (0.295 m), both trackable at
0.80 to 0.87. Planning the survey this way takes about 7.5 s (docs/benchmarks.md, "The model in
``tofly.plan``").

Before the model, the recommendation was the fastest setting found that is trackable at every margin from
0.8 to 1.0 with more than 5 mm to spare: ``max_tilt`` 47.5°, ``max_thrust_rate`` 11 m/s³, ``max_speed``
16 m/s, hover at both ends, at a margin of 0.85, the survey in 19.22 s with 0.013 m to spare. That is 15 %
faster than the 2026-12 recommendation (22.74 s), 22 % faster than the fastest trackable thrust-ball plan
(24.62 s) and 5.9 % faster than minimum snap's 20.43 s (at 0.75, its fastest trackable margin: 0.76 errs by
0.504 m). With limits alone, issue 16's target was not met: the settings that fly the survey in 19.0 s are
trackable with 2-5 mm to spare, and those found at 18.4 s or less err by 0.518 m or more. Those limits
fly the climb in 2.44 s (0.209 m; unlimited: 3.03 s at 0.55; minimum snap 2.12 s at 0.85, and at 0.90, 1.99 s,
it is 5.6 % saturated) and the flying start in 2.54 s (0.210 m; unlimited: 1.73 s at 0.60), both trackable at
margins 0.8 to 1.0. With rotorpy's aerodynamics off minimum snap tracks up to 0.85 (19.29 s at 0.80, issue
16's figure) and the thrust-ball plans only up to 0.55.

With a drag feedforward (``tofly.sim.track(..., drag_feedforward=True)``: the reference acceleration handed
to SE3 minus rotorpy's modelled rotor drag over the mass, for every planner alike; off by default) every plan
tracks better, minimum snap most: its fastest trackable margin rises to 0.87 (18.03 s, 0.497 m), the
recommendation errs by 0.338 m instead of 0.487 m, and the fastest trackable tofly plan found, tilt 55°,
rate 15 m/s³, hover ends at 0.84, flies 17.28 s (0.453 m, 3.9 % saturated; trackable at 0.80 to 0.84):
4.2 % faster than minimum snap, less than the 5.9 % without it. Beyond, the rotors saturate: the drag's share
of the thrust (about 4 m/s² at 17 m/s) comes on top of plans that hold ``accel_max``. These limits are
measured without the feedforward (docs/benchmarks.md, "Flown in simulation", has the table).

rotorpy stops a flight faster than 20 m/s on an axis (``OVER_SPEED``): the thrust-ball survey reaches that
at margins of 0.75 and more.

Other vehicles, the survey. PX4 SIH quad-X (1 kg, thrust to weight 2.04): its errors are small and what binds
is saturation (its ``rotor_speed_min`` is 0, and SE3 commands a rotor to a stop in quick rotations). No
thrust-ball plan is trackable (0.55: 1.21 m, 18 % saturated); minimum snap is up to 0.75 (19.66 s, 0.355 m,
1.4 %; at 0.80 it is 71 % saturated). Its recommendation, ``max_tilt`` 45°, ``max_thrust_rate`` 8 m/s³, hover
ends, at 0.8: the survey in 20.54 s (0.283 m, 2.6 %), 4.5 % slower than minimum snap, the climb in 2.71 s
(0.189 m) and the flying start in 2.89 s (0.227 m, 3.6 %). A rate of 10 m/s³ flies the survey in 19.66 s
(0.319 m, 1.3 %, trackable at 0.75 to 0.9: level with minimum snap), but the flying start saturates (10.7 %);
the Crazyflie's limits saturate the survey (19.21 s, 0.320 m, 6.5 %) and the flying start (15 %); the
2026-12 recommendation (tilt 35°, rate 7.5 m/s³) flies the survey in 22.74 s (0.255 m). Its recommendation
has no tracking model: the split model fits PX4 SIH poorly (it lacks the frame drag; predicted peaks a third
of the flown ones), and bounding its error does not prevent the saturation that binds there.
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
from .tracking import tracking_model
from .vehicle import Vehicle, as_vehicle

__all__ = ["MEASURED", "Measurement", "recommended_limits"]


@dataclass(frozen=True)
class Measurement:
    """What the sweep found for one vehicle: the margin of ``accel_max`` and the other limits, if any, and
    minimum snap's largest trackable margin."""

    margin: float
    max_tilt: float | None = None
    max_thrust_rate: float | None = None
    max_speed: float | None = None
    hover_ends: bool = False
    #: The bound on the error predicted by the vehicle's :func:`tofly.sim.tracking_model`, m (None: no
    #: model in the plan).
    max_tracking_error: float | None = None
    #: The largest margin at which minimum snap (:func:`tofly.minsnap.min_snap_plan`) flew the survey
    #: trackably: the baseline that ``tofly report``'s "Flown in simulation" flies.
    minsnap_margin: float | None = None
    note: str = ""


#: The measured recommendations, by rotorpy preset name (see the module for how they were found).
MEASURED: Mapping[str, Measurement] = MappingProxyType(
    {
        "crazyflie": Measurement(
            margin=0.85,
            max_tilt=50.0,
            max_thrust_rate=15.0,
            hover_ends=True,
            max_tracking_error=0.45,
            minsnap_margin=0.75,
            note="benches/bench_sim_tracking.py: the survey in 18.07 s, max error 0.481 m, no saturation, "
            "planned against the measured model of SE3's tracking error (minimum snap at 0.75: 20.43 s, "
            "0.493 m); SE3Control, aero on, 100 Hz",
        ),
        "px4_sihsim_quadx": Measurement(
            margin=0.8,
            max_tilt=45.0,
            max_thrust_rate=8.0,
            hover_ends=True,
            minsnap_margin=0.75,
            note="benches/bench_sim_tracking.py: the survey in 20.54 s, max error 0.283 m, 2.6 % saturated "
            "(minimum snap at 0.75: 19.66 s, 0.355 m); SE3Control, aero on, 100 Hz",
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
        tracking=None if m.max_tracking_error is None else tracking_model(v),
        max_tracking_error=m.max_tracking_error,
    )
