"""Frames of the exports: tofly's local ENU against PX4's NED, and the heading that goes with a flight.

tofly plans in a local east-north-up frame (x east, y north, z up; REP 103, which ROS uses as is).
PX4 and MAVLink's ``MAV_FRAME_LOCAL_NED`` use north-east-down. The two differ by a swap of the
horizontal axes and a flip of the vertical one, so the conversion is its own inverse:

- a vector: ``(x, y, z)_ENU → (y, x, −z)_NED`` (:func:`enu_to_ned`);
- a yaw: ENU measures it from east, counter-clockwise seen from above (ROS); NED from north, clockwise
  (PX4, a compass). So ``ψ_NED = π/2 − ψ_ENU``, wrapped to ``[−π, π)`` (:func:`yaw_enu_to_ned`): east is
  0 in ENU and π/2 in NED, north π/2 in ENU and 0 in NED.

tofly plans no attitude beyond the thrust direction, so the exports fly a *heading*: the drone's nose
along the horizontal velocity (:func:`tangent_yaw`), held when it hovers.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .._validate import finite_array, non_negative_float
from ..errors import InvalidInputError

__all__ = [
    "HOVER_SPEED",
    "enu_to_ned",
    "ned_to_enu",
    "tangent_yaw",
    "wrap_angle",
    "yaw_enu_to_ned",
    "yaw_ned_to_enu",
    "yaw_quaternion",
]

#: Horizontal speed, m/s, below which the drone counts as hovering and keeps its last heading. The
#: direction of a slower motion says nothing about where the nose should point (at a stop on a
#: waypoint it turns by up to 180° within a fraction of a second); 0.1 m/s is a tenth of a slow walk.
HOVER_SPEED = 0.1


def enu_to_ned(v: ArrayLike) -> np.ndarray:
    """Vectors from ENU to NED: ``(x, y, z) → (y, x, −z)``, along the last axis of shape ``(..., 3)``.

    Exact (a permutation and a sign), and its own inverse (:func:`ned_to_enu` is the same map).
    """
    a = finite_array(v, "vector", (None,) * max(np.ndim(v), 1))
    if a.shape[-1] != 3:
        raise InvalidInputError(f"vectors must have 3 components on the last axis, got shape {a.shape}")
    return np.stack([a[..., 1], a[..., 0], -a[..., 2]], axis=-1)


def ned_to_enu(v: ArrayLike) -> np.ndarray:
    """Vectors from NED to ENU: ``(n, e, d) → (e, n, −d)``; the same map as :func:`enu_to_ned`."""
    return enu_to_ned(v)


def wrap_angle(a: ArrayLike) -> np.ndarray:
    """Angles (radians) wrapped to ``[−π, π)``."""
    x = np.asarray(a, dtype=float)
    return np.remainder(x + math.pi, 2.0 * math.pi) - math.pi


def yaw_enu_to_ned(yaw: ArrayLike) -> np.ndarray:
    """A yaw from ENU (from east, counter-clockwise) to NED (from north, clockwise): ``π/2 − ψ``,
    wrapped to ``[−π, π)``. Its own inverse up to the wrap (:func:`yaw_ned_to_enu`)."""
    return wrap_angle(0.5 * math.pi - np.asarray(yaw, dtype=float))


def yaw_ned_to_enu(yaw: ArrayLike) -> np.ndarray:
    """A yaw from NED to ENU: ``π/2 − ψ``, wrapped to ``[−π, π)`` (the same map as :func:`yaw_enu_to_ned`)."""
    return yaw_enu_to_ned(yaw)


def tangent_yaw(
    velocity: ArrayLike, hover_speed: float = HOVER_SPEED, initial: float | None = None
) -> np.ndarray:
    """The ENU heading along the horizontal velocity at each row of ``velocity`` (N, 3), radians.

    ``atan2(v_north, v_east)`` where the horizontal speed is at least ``hover_speed``; below it the
    drone hovers and keeps the heading it had (forward fill). Before the first row that moves, the
    heading is ``initial`` if given, else that first moving row's (so the drone turns once, at rest,
    to face where it will go); a flight that never moves horizontally keeps ``initial`` or 0 (east).
    """
    v = finite_array(velocity, "velocity", (None, 3))
    hover = non_negative_float("hover_speed", hover_speed)
    moving = np.hypot(v[:, 0], v[:, 1]) >= hover
    if hover == 0.0:
        moving &= np.hypot(v[:, 0], v[:, 1]) > 0.0  # atan2(0, 0) is no heading
    yaw = np.arctan2(v[:, 1], v[:, 0])
    if not np.any(moving):
        return np.full(len(v), 0.0 if initial is None else float(initial))
    idx = np.where(moving, np.arange(len(v)), -1)
    last = np.maximum.accumulate(idx)  # the latest moving row at or before each row
    first = int(np.argmax(moving))
    out = yaw[np.maximum(last, first)]
    if initial is not None:
        out[:first] = float(initial)
    return out


def yaw_quaternion(yaw: ArrayLike) -> np.ndarray:
    """Quaternions ``(x, y, z, w)`` (ROS's order) of rotations by ``yaw`` radians about the up axis:
    ``(0, 0, sin(ψ/2), cos(ψ/2))``, shape ``(N, 4)``."""
    h = 0.5 * np.atleast_1d(np.asarray(yaw, dtype=float))
    zero = np.zeros_like(h)
    return np.stack([zero, zero, np.sin(h), np.cos(h)], axis=-1)
