"""Flying tofly's trajectories in rotorpy's simulator (issue 16, parts 3 and 4): ``pip install 'tofly[sim]'``.

- :class:`Vehicle`: mass and thrust (or rotor constants, or a rotorpy preset such as ``"crazyflie"``), and
  the ``accel_max = margin × max_thrust / mass`` to plan with;
- :class:`RotorpyTrajectory`: any tofly trajectory in rotorpy's trajectory protocol (``update(t)`` → flat
  outputs, from :func:`tofly.flat.flat_outputs`);
- :func:`track`: fly it in rotorpy (its multirotor model and stock SE3 controller) and measure the tracking
  error, rotor saturation and body rates (:class:`TrackResult`);
- :func:`recommended_limits`: the :class:`tofly.Limits` measured to keep a plan trackable on a vehicle;
- :func:`tracking_model`: the measured :class:`tofly.tracking.TrackingModel` of stock SE3 on a preset.

rotorpy is imported only when a flight starts (or a preset's full model is loaded); without it those raise
:class:`SimUnavailableError`. ``tofly fly`` is the command line of :func:`track`.
"""

from __future__ import annotations

from ._rotorpy import ROTORPY_VERSION, SimUnavailableError
from .adapter import RotorpyTrajectory
from .recommended import MEASURED, recommended_limits
from .track import TRACKABLE_ERROR, TRACKABLE_SATURATION, TrackResult, track
from .tracking import MEASURED_TRACKING, tracking_model
from .vehicle import PRESETS, Preset, Vehicle, as_vehicle

__all__ = [
    "MEASURED",
    "MEASURED_TRACKING",
    "PRESETS",
    "ROTORPY_VERSION",
    "TRACKABLE_ERROR",
    "TRACKABLE_SATURATION",
    "Preset",
    "RotorpyTrajectory",
    "SimUnavailableError",
    "TrackResult",
    "Vehicle",
    "as_vehicle",
    "recommended_limits",
    "track",
    "tracking_model",
]
