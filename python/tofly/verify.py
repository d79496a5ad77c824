"""Verification of every plan before it is returned: waypoints, velocity continuity, the thrust bound
and the speed caps.

Independent of how the plan was made: exact segments are sampled from the segments themselves
(ends included), and the NLP's pieces are integrated exactly from each segment's own waypoint. A
failure is a :class:`~tofly.SolverError` that names the segment and the miss.
"""

from __future__ import annotations

import numpy as np

from .defaults import THRUST_TOL, WAYPOINT_TOL
from .errors import SolverError
from .trajectory import ExactTrajectory, PiecewiseThrustTrajectory, Trajectory

__all__ = ["verify"]

#: Samples of each exact segment checked against the thrust bound, its two ends included.
_SAMPLES_PER_SEGMENT = 21
#: Relative slack on a speed cap (the optimiser projects onto the caps to rounding).
_CAP_RTOL = 1e-6
#: Waypoint tolerance relative to the segment's length, where that exceeds WAYPOINT_TOL: the end state
#: of a long segment is a sum of terms of its length's size, each rounded to ~1e-16 of it.
_WAYPOINT_RTOL = 1e-12
#: Velocity tolerance at the waypoints, relative to the segment's speed scale ``‖v‖ + accel_max T``
#: (the same relative accuracy the two-point solve guarantees), with an absolute floor in m/s.
_VELOCITY_RTOL, _VELOCITY_FLOOR = 1e-9, 1e-12


def verify(traj: Trajectory, caps: np.ndarray) -> None:
    """Raise SolverError unless ``traj`` meets its waypoints, the thrust bound, continuity and ``caps``.

    Waypoints within :data:`~tofly.defaults.WAYPOINT_TOL` (or 1e-12 of the segment's length, if
    larger); thrust norm at most ``accel_max (1 +`` :data:`~tofly.defaults.THRUST_TOL` ``)``.
    """
    lengths = np.linalg.norm(np.diff(traj.waypoints, axis=0), axis=1)
    tol = np.maximum(WAYPOINT_TOL, _WAYPOINT_RTOL * lengths)
    if isinstance(traj, ExactTrajectory):
        speeds = _verify_segments(traj, tol)
    elif isinstance(traj, PiecewiseThrustTrajectory):
        speeds = _verify_pieces(traj, tol)
    else:
        raise TypeError(f"cannot verify a {type(traj).__name__}")
    over = speeds - caps
    if np.any(over > _CAP_RTOL * np.maximum(caps, 1.0)):
        i = int(np.argmax(over))
        raise SolverError(f"verification failed: speed {speeds[i]:.6g} m/s at waypoint {i} exceeds its cap")


def _check_thrust(thrust: np.ndarray, accel_max: float) -> None:
    worst = float(np.max(np.linalg.norm(thrust, axis=-1).ravel() / accel_max - 1.0))
    if worst > THRUST_TOL:
        raise SolverError(f"verification failed: thrust exceeds accel_max by {worst:.3e} (relative)")


def _verify_segments(traj: ExactTrajectory, tol: np.ndarray) -> np.ndarray:
    """Exact segments: samples of each, from the segment itself, ends included; the waypoint speeds."""
    n = len(traj.segments)
    k = _SAMPLES_PER_SEGMENT
    seg_idx = np.repeat(np.arange(n), k)
    local = (np.linspace(0.0, 1.0, k)[None, :] * traj.segment_durations[:, None]).ravel()
    s = traj.sample_segments(local, seg_idx, local)
    _check_thrust(s.thrust, traj.accel_max)
    # Both ends of every segment against its waypoints, position and velocity.
    ends = np.column_stack([np.arange(n) * k, np.arange(n) * k + k - 1]).ravel()
    seg = np.repeat(np.arange(n), 2)
    side = seg + np.tile([0, 1], n)
    miss = np.linalg.norm(s.position[ends] - traj.waypoints[side], axis=1)
    dv = np.linalg.norm(s.velocity[ends] - traj.waypoint_velocities[side], axis=1)
    vs = np.linalg.norm(traj.waypoint_velocities[side], axis=1) + traj.accel_max * traj.segment_durations[seg]
    bad = (miss > tol[seg]) | (dv > np.maximum(_VELOCITY_RTOL * vs, _VELOCITY_FLOOR))
    if np.any(bad):
        j = int(np.argmax(bad))
        raise SolverError(
            f"verification failed: segment {seg[j]} misses waypoint {side[j]} by {miss[j]:.3e} m "
            f"and its velocity by {dv[j]:.3e} m/s"
        )
    # Speed at each waypoint as flown: the larger of the two segment ends that meet there.
    speeds = np.zeros(n + 1)
    np.maximum.at(speeds, side, np.linalg.norm(s.velocity[ends], axis=1))
    return speeds


def _verify_pieces(traj: PiecewiseThrustTrajectory, tol: np.ndarray) -> np.ndarray:
    """The NLP's pieces: every piece's thrust, each segment integrated from its waypoint; the speeds."""
    _check_thrust(traj.piece_thrust, traj.accel_max)  # every piece, however short
    at = traj.sample(traj.waypoint_times)
    miss = np.linalg.norm(at.position[0] - traj.waypoints[0])
    if miss > WAYPOINT_TOL:
        raise SolverError(f"verification failed: the start is missed by {miss:.3e} m")
    r, v = traj.integrate_segments()
    miss_all = np.linalg.norm(r - traj.waypoints[1:], axis=1)
    jump = np.linalg.norm(v - traj.waypoint_velocities[1:], axis=1)
    if np.any(miss_all > tol) or np.any(jump > WAYPOINT_TOL):
        i = int(np.argmax(miss_all + jump))
        raise SolverError(
            f"verification failed: NLP segment {i} ends {miss_all[i]:.3e} m from its waypoint "
            f"with a velocity jump of {jump[i]:.3e} m/s"
        )
    return np.linalg.norm(at.velocity, axis=1)
