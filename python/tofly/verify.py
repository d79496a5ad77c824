"""Verification of every plan before it is returned: waypoints, velocity continuity, the thrust bound
and the speed caps.

Independent of how the plan was made: exact segments are sampled from the segments themselves
(ends included), and the NLP's pieces are integrated exactly from each segment's own waypoint. A
failure is a :class:`~tofly.SolverError` that names the segment and the miss.
"""

from __future__ import annotations

import numpy as np

from . import _core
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


def _norms(x: np.ndarray) -> np.ndarray:
    """Row norms of an (M, 3) array (one einsum: cheaper than ``np.linalg.norm`` on short arrays)."""
    return np.sqrt(np.einsum("ij,ij->i", x, x))


def _check_thrust(thrust: np.ndarray, accel_max: float) -> None:
    worst = float(np.max(_norms(thrust.reshape(-1, 3))) / accel_max - 1.0)
    if worst > THRUST_TOL:
        raise SolverError(f"verification failed: thrust exceeds accel_max by {worst:.3e} (relative)")


def _verify_segments(traj: ExactTrajectory, tol: np.ndarray) -> np.ndarray:
    """Exact segments: samples of each, from the segment itself, ends included; the waypoint speeds."""
    n = len(traj.segments)
    k = _SAMPLES_PER_SEGMENT
    seg_idx = np.repeat(np.arange(n, dtype=np.int64), k)
    local = (np.linspace(0.0, 1.0, k)[None, :] * traj.segment_durations[:, None]).ravel()
    s = _core.sample_segments(list(traj.segments), seg_idx, local)
    _check_thrust(s.thrust, traj.accel_max)
    # Both ends of every segment against its waypoints, position and velocity.
    first, last = np.arange(n) * k, np.arange(n) * k + k - 1
    ends = np.column_stack([first, last]).ravel()
    seg = np.repeat(np.arange(n), 2)
    side = seg + np.tile([0, 1], n)
    miss = _norms(s.position[ends] - traj.waypoints[side])
    dv = _norms(s.velocity[ends] - traj.waypoint_velocities[side])
    vs = _norms(traj.waypoint_velocities[side]) + traj.accel_max * traj.segment_durations[seg]
    bad = (miss > tol[seg]) | (dv > np.maximum(_VELOCITY_RTOL * vs, _VELOCITY_FLOOR))
    if np.any(bad):
        j = int(np.argmax(bad))
        raise SolverError(
            f"verification failed: segment {seg[j]} misses waypoint {side[j]} by {miss[j]:.3e} m "
            f"and its velocity by {dv[j]:.3e} m/s"
        )
    # Speed at each waypoint as flown: the larger of the two segment ends that meet there.
    speeds = np.zeros(n + 1)
    speeds[:-1] = _norms(s.velocity[first])
    speeds[1:] = np.maximum(speeds[1:], _norms(s.velocity[last]))
    return speeds


def _verify_pieces(traj: PiecewiseThrustTrajectory, tol: np.ndarray) -> np.ndarray:
    """The NLP's pieces: every piece's thrust, each segment integrated from its waypoint; the speeds."""
    _check_thrust(traj.piece_thrust, traj.accel_max)  # every piece, however short
    at = traj.sample(traj.waypoint_times)
    miss = float(np.linalg.norm(at.position[0] - traj.waypoints[0]))
    if miss > WAYPOINT_TOL:
        raise SolverError(f"verification failed: the start is missed by {miss:.3e} m")
    r, v = traj.integrate_segments()
    miss_all = _norms(r - traj.waypoints[1:])
    jump = _norms(v - traj.waypoint_velocities[1:])
    if np.any(miss_all > tol) or np.any(jump > WAYPOINT_TOL):
        i = int(np.argmax(miss_all + jump))
        raise SolverError(
            f"verification failed: NLP segment {i} ends {miss_all[i]:.3e} m from its waypoint "
            f"with a velocity jump of {jump[i]:.3e} m/s"
        )
    return _norms(at.velocity)
