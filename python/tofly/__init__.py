"""tofly: provably minimum-time trajectories for thrust-bounded drones in gravity.

The drone is a point mass with specific thrust ``‖u‖ ≤ accel_max`` in constant gravity.
:func:`steer` gives the exact minimum-time trajectory between two states; with :class:`Limits`
(speed, climb and descent rates, tilt, thrust rate, hover ends) the least time within them, verified
and with a certificate of how close to the minimum it is.
"""

from __future__ import annotations

from ._core import BatchResult, Sample, Segment, Sensitivities
from .batch import BatchStatus, SteerStatus, steer_many
from .errors import (
    InfeasibleError,
    InvalidInputError,
    OutputError,
    PlotUnavailableError,
    PrecisionError,
    SolverError,
    ToflyError,
)
from .limits import Limits
from .nlp import NlpResult, NlpSettings
from .planner import plan
from .steering import steer
from .tracking import TrackingModel
from .trajectory import (
    ExactTrajectory,
    Flight,
    OptimizerReport,
    PiecewiseThrustTrajectory,
    RampThrustTrajectory,
    StopReason,
    Trajectory,
)

__all__ = [
    "BatchResult",
    "BatchStatus",
    "ExactTrajectory",
    "Flight",
    "InfeasibleError",
    "InvalidInputError",
    "Limits",
    "NlpResult",
    "NlpSettings",
    "OptimizerReport",
    "OutputError",
    "PiecewiseThrustTrajectory",
    "PlotUnavailableError",
    "PrecisionError",
    "RampThrustTrajectory",
    "Sample",
    "Segment",
    "Sensitivities",
    "SolverError",
    "SteerStatus",
    "StopReason",
    "ToflyError",
    "TrackingModel",
    "Trajectory",
    "plan",
    "steer",
    "steer_many",
    "stream",
]

__version__ = "0.1.0"


def __getattr__(name: str) -> object:
    """``tofly.stream`` (:func:`tofly.io.mavlink.stream`), imported on first use: the file and network
    edges are not loaded by ``import tofly``."""
    if name == "stream":
        from .io.mavlink import stream

        return stream
    raise AttributeError(f"module 'tofly' has no attribute {name!r}")
