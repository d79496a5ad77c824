"""Argument checks shared by the Python modules: each names the argument in its error."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .errors import InvalidInputError


def finite_float(name: str, value: Any) -> float:
    """``value`` as a finite float, or InvalidInputError naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a number, got {value!r}") from exc
    if not math.isfinite(v):
        raise InvalidInputError(f"{name} must be finite, got {value!r}")
    return v


def positive_float(name: str, value: Any) -> float:
    """``value`` as a finite float > 0, or InvalidInputError naming ``name``."""
    v = finite_float(name, value)
    if v <= 0.0:
        raise InvalidInputError(f"{name} must be finite and > 0, got {value!r}")
    return v


def is_real(x: object) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))


def as_scalar(x: object) -> float | None:
    """``x`` as a float if it is a real number or a 0-d array of one, else None."""
    if is_real(x):
        return float(x)  # type: ignore[arg-type]
    if isinstance(x, np.ndarray) and x.ndim == 0 and x.dtype.kind in "iuf":
        return float(x)
    return None


def as_float_array(x: ArrayLike, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    try:
        a = np.array(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be an array of numbers: {exc}") from None
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape, strict=True)):
        dims = ["N" if s is None else str(s) for s in shape]
        want = f"({dims[0]},)" if len(dims) == 1 else "(" + ", ".join(dims) + ")"
        raise InvalidInputError(f"{name} must have shape {want}, got {a.shape}")
    return a


def waypoint_problem(
    waypoints: ArrayLike,
    accel_max: Any,
    gravity: ArrayLike,
    start_velocity: ArrayLike,
    end_velocity: ArrayLike,
    speed_cap: float | ArrayLike | None,
) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Checked ``(waypoints (N, 3), accel_max, gravity, start_velocity, end_velocity, caps (N,))``.

    Raises InvalidInputError naming the argument: wrong shapes, NaN or inf, ``accel_max ≤ 0``,
    negative or NaN caps, end velocities above their caps, consecutive duplicate waypoints.
    """
    w = as_float_array(waypoints, "waypoints", (None, 3))
    n = w.shape[0]
    if n < 2:
        raise InvalidInputError(f"need at least 2 waypoints, got {n}")
    if not np.all(np.isfinite(w)):
        raise InvalidInputError("waypoints contain NaN or inf")
    amax = as_scalar(accel_max)
    if amax is None or not np.isfinite(amax) or amax <= 0:
        raise InvalidInputError(f"accel_max must be a positive finite number, got {accel_max!r}")
    g = as_float_array(gravity, "gravity", (3,))
    v0 = as_float_array(start_velocity, "start_velocity", (3,))
    vf = as_float_array(end_velocity, "end_velocity", (3,))
    for name, a in (("gravity", g), ("start_velocity", v0), ("end_velocity", vf)):
        if not np.all(np.isfinite(a)):
            raise InvalidInputError(f"{name} contains NaN or inf")
    if speed_cap is None:
        cap = np.full(n, np.inf)
    else:
        scalar = as_scalar(speed_cap)
        cap = np.full(n, scalar) if scalar is not None else as_float_array(speed_cap, "speed_cap", (n,))
        if np.any(np.isnan(cap)):
            raise InvalidInputError("speed_cap contains NaN")
        if np.any(cap < 0):
            raise InvalidInputError(f"speed_cap must be >= 0 (np.inf for no cap), got min {cap.min()!r}")
    if np.linalg.norm(v0) > cap[0] * (1 + 1e-12):
        raise InvalidInputError(
            f"start_velocity has speed {np.linalg.norm(v0)!r} above the speed cap {cap[0]!r} at waypoint 0"
        )
    if np.linalg.norm(vf) > cap[-1] * (1 + 1e-12):
        raise InvalidInputError(
            f"end_velocity has speed {np.linalg.norm(vf)!r} above the speed cap {cap[-1]!r} "
            f"at waypoint {n - 1}"
        )
    seg = np.linalg.norm(np.diff(w, axis=0), axis=1)
    extent = float(np.max(np.abs(w - w[0])))
    dup = np.flatnonzero(seg <= 1e-12 * extent) if extent > 0 else np.arange(n - 1)
    if dup.size:
        i = int(dup[0])
        raise InvalidInputError(
            f"waypoints {i} and {i + 1} coincide ({w[i].tolist()}); remove consecutive duplicates "
            "(a segment of zero length has no time-optimal steering)"
        )
    return w, amax, g, v0, vf, cap
