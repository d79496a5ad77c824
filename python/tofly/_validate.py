"""Argument checks shared by the Python modules: each names the argument in its error."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import _core
from .defaults import MAX_ARC_DEG, MAX_MAGNITUDE, MIN_SEPARATION
from .errors import InvalidInputError


def show(value: object) -> str:
    """``value`` for an error message: floats to 6 significant digits, huge integers by their size.

    ``repr`` of an integer such as ``10**400`` has hundreds of digits (and ``float()`` of it overflows);
    other objects are cut at 60 characters.
    """
    if isinstance(value, (bool, np.bool_)):
        return repr(bool(value))
    if isinstance(value, (int, np.integer)) and not isinstance(value, np.timedelta64):
        v = int(value)
        if abs(v) < 10**15:
            return str(v)
        digits = int(abs(v).bit_length() * math.log10(2)) + 1
        return f"a{' negative' if v < 0 else 'n'} integer of about {digits} digits"
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}"
    if isinstance(value, np.ndarray) and value.dtype.kind in "biuf":
        return show(value.tolist()) if value.size <= 6 else f"an array of shape {value.shape}"
    if isinstance(value, (list, tuple)):
        items = [show(v) for v in value[:6]] + (["..."] if len(value) > 6 else [])
        inner = ", ".join(items) + ("," if isinstance(value, tuple) and len(value) == 1 else "")
        return f"({inner})" if isinstance(value, tuple) else f"[{inner}]"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def number(name: str, value: Any) -> float:
    """``value`` as a float, or InvalidInputError naming ``name``.

    Booleans (``True`` is not 1.0), complex numbers (their imaginary part would be dropped), text and
    times are refused, and so is an integer beyond the float range.
    """
    not_real = (bool, np.bool_, complex, np.complexfloating, str, bytes, np.timedelta64, np.datetime64)
    if isinstance(value, not_real) or (isinstance(value, np.ndarray) and value.dtype.kind not in "iuf"):
        raise InvalidInputError(f"{name} must be a real number, got {show(value)}")
    try:
        return float(value)
    except OverflowError:
        raise InvalidInputError(f"{name} is beyond the float range (±1.8e308), got {show(value)}") from None
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be a number, got {show(value)}") from exc


def finite_float(name: str, value: Any) -> float:
    """``value`` as a finite float, or InvalidInputError naming ``name``."""
    v = number(name, value)
    if not math.isfinite(v):
        raise InvalidInputError(f"{name} must be finite, got {show(value)}")
    return v


def positive_float(name: str, value: Any) -> float:
    """``value`` as a finite float > 0, or InvalidInputError naming ``name``."""
    v = finite_float(name, value)
    if v <= 0.0:
        raise InvalidInputError(f"{name} must be finite and > 0, got {show(value)}")
    return v


def non_negative_float(name: str, value: Any) -> float:
    """``value`` as a finite float >= 0, or InvalidInputError naming ``name``."""
    v = finite_float(name, value)
    if v < 0.0:
        raise InvalidInputError(f"{name} must be finite and >= 0, got {show(value)}")
    return v


def is_real(x: object) -> bool:
    """Whether ``x`` is a real number: an int or float (numpy's included), not a bool or a time."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(
        x, (bool, np.bool_, np.timedelta64, np.datetime64)
    )


def is_integer(x: object) -> bool:
    """Whether ``x`` is an integer (numpy's included), not a bool."""
    return isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_))


def as_scalar(x: object) -> float | None:
    """``x`` as a float if it is a real number or a 0-d array of one, else None."""
    if is_real(x):
        return number("value", x)
    if isinstance(x, np.ndarray) and x.ndim == 0 and x.dtype.kind in "iuf":
        return float(x)
    return None


def as_float_array(x: ArrayLike, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """``x`` as a float array of ``shape`` (None for any length), or InvalidInputError naming ``name``.

    Complex and boolean arrays are refused: numpy would drop the imaginary part with only a warning,
    and take ``True`` for 1.0.
    """
    if isinstance(x, (tuple, list)) and all(type(v) is float or type(v) is int for v in x):
        # A flat sequence of plain numbers (bools excluded by the exact types): the common vector.
        try:
            raw = np.array(x, dtype=float)
        except OverflowError:
            raise InvalidInputError(f"{name} holds a number beyond the float range (±1.8e308)") from None
        return _of_shape(raw, name, shape)
    try:
        raw = np.asarray(x)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidInputError(f"{name} must be an array of real numbers: {exc}") from None
    kind = raw.dtype.kind
    if kind == "O":
        # Python objects: each must be a real number (numpy would take True for 1 and "1" for 1.0).
        if not all(is_real(v) for v in raw.flat):
            raise InvalidInputError(f"{name} must hold real numbers only, got {show(x)}")
        try:
            a = raw.astype(float)
        except OverflowError:
            raise InvalidInputError(f"{name} holds a number beyond the float range (±1.8e308)") from None
    elif kind in "iuf":
        # numpy turns a True among numbers into 1 silently: look at the elements of nested sequences.
        if not isinstance(x, np.ndarray) and not all(is_real(v) for v in np.asarray(x, dtype=object).flat):
            raise InvalidInputError(f"{name} must hold real numbers only, got {show(x)}")
        a = raw.astype(float)
    else:
        what = {"c": "complex", "b": "boolean", "U": "text", "S": "bytes", "M": "datetime", "m": "timedelta"}
        raise InvalidInputError(
            f"{name} must hold real numbers, got {what.get(kind, str(raw.dtype))} values ({show(x)})"
        )
    return _of_shape(a, name, shape)


def _of_shape(a: np.ndarray, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """``a`` if it has ``shape`` (None for any length), else InvalidInputError naming ``name``."""
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape, strict=True)):
        dims = ["N" if s is None else str(s) for s in shape]
        want = f"({dims[0]},)" if len(dims) == 1 else "(" + ", ".join(dims) + ")"
        raise InvalidInputError(f"{name} must have shape {want}, got {a.shape}")
    return a


def finite_array(x: ArrayLike, name: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """:func:`as_float_array`, and every entry finite; or InvalidInputError naming ``name``."""
    a = as_float_array(x, name, shape)
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} contains NaN or inf")
    return a


def finite_rows(x: ArrayLike, name: str, shape: tuple[int | None, ...], min_rows: int = 1) -> np.ndarray:
    """:func:`finite_array` with at least ``min_rows`` rows; or InvalidInputError naming ``name``."""
    a = finite_array(x, name, shape)
    if a.shape[0] < min_rows:
        raise InvalidInputError(f"{name} needs at least {min_rows} row(s), got {a.shape[0]}")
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
    negative or NaN caps, end velocities above their caps, consecutive waypoints closer than
    :data:`MIN_SEPARATION` of the path's extent.
    """
    fast = _plain_problem(waypoints, accel_max, gravity, start_velocity, end_velocity, speed_cap)
    if fast is not None:
        return fast
    w = as_float_array(waypoints, "waypoints", (None, 3))
    n = w.shape[0]
    if n < 2:
        raise InvalidInputError(f"need at least 2 waypoints, got {n}")
    largest, extent, close = _core.path_extent(w)  # largest: NaN if any is NaN, inf if any is infinite
    if not math.isfinite(largest):
        raise InvalidInputError("waypoints contain NaN or inf")
    if largest > MAX_MAGNITUDE:
        raise InvalidInputError(
            f"waypoint coordinates must be within ±{MAX_MAGNITUDE:.0e} m, got {show(largest)}"
        )
    amax = as_scalar(accel_max)
    if amax is None or not np.isfinite(amax) or not 0 < amax <= MAX_MAGNITUDE:
        raise InvalidInputError(
            f"accel_max must be a positive number up to {MAX_MAGNITUDE:.0e}, got {show(accel_max)}"
        )
    g = as_float_array(gravity, "gravity", (3,))
    v0 = as_float_array(start_velocity, "start_velocity", (3,))
    vf = as_float_array(end_velocity, "end_velocity", (3,))
    for name, a in (("gravity", g), ("start_velocity", v0), ("end_velocity", vf)):
        # Three components: plain floats are cheaper than numpy's reductions here.
        xs = a.tolist()
        if not all(math.isfinite(x) for x in xs):
            raise InvalidInputError(f"{name} contains NaN or inf")
        if any(abs(x) > MAX_MAGNITUDE for x in xs):
            raise InvalidInputError(f"{name} must have components within ±{MAX_MAGNITUDE:.0e}, got {show(a)}")
    if speed_cap is None:
        cap = np.full(n, np.inf)
    else:
        scalar = as_scalar(speed_cap)
        cap = np.full(n, scalar) if scalar is not None else as_float_array(speed_cap, "speed_cap", (n,))
        if np.any(np.isnan(cap)):
            raise InvalidInputError("speed_cap contains NaN")
        if np.any(cap < 0):
            raise InvalidInputError(f"speed_cap must be >= 0 (np.inf for no cap), got min {show(cap.min())}")
    s0, sf = math.hypot(*v0.tolist()), math.hypot(*vf.tolist())
    if s0 > cap[0] * (1 + 1e-12):
        raise InvalidInputError(
            f"start_velocity has speed {show(s0)} above the speed cap {show(cap[0])} at waypoint 0"
        )
    if sf > cap[-1] * (1 + 1e-12):
        raise InvalidInputError(
            f"end_velocity has speed {show(sf)} above the speed cap {show(cap[-1])} at waypoint {n - 1}"
        )
    if close is not None:
        i, gap = close
        if gap == 0.0 or extent == 0.0:
            raise InvalidInputError(
                f"waypoints {i} and {i + 1} coincide ({show(w[i])}); remove consecutive duplicates "
                "(a segment of zero length has no time-optimal steering)"
            )
        raise InvalidInputError(
            f"waypoints {i} and {i + 1} are {show(gap)} m apart, closer than {MIN_SEPARATION:.0e} of the "
            f"path's extent ({show(extent)} m); merge them. The drone crosses such a gap in so short a "
            "time that its thrust moves it by less than the rounding of the positions."
        )
    return w, amax, g, v0, vf, cap


def _plain3(x: object) -> list[float] | None:
    """``x`` as three floats if it is a float64 array of shape (3,) or a tuple or list of three plain
    floats or ints (of the float range), each within ±MAX_MAGNITUDE (so finite), else None."""
    if type(x) is tuple or type(x) is list:  # noqa: E721  (exact types: no bools)
        if len(x) != 3:
            return None
        a, b, c = x
        if type(a) is float and type(b) is float and type(c) is float:  # noqa: E721  (the common case)
            v = [a, b, c]
        elif all(type(u) is float or (type(u) is int and abs(u) <= MAX_MAGNITUDE) for u in x):  # noqa: E721
            v = [float(u) for u in x]
        else:
            return None
    elif type(x) is np.ndarray and x.dtype is _FLOAT64 and x.shape == (3,):
        v = x.tolist()
    else:
        return None
    # One chain of comparisons: NaN fails every one, and so does an infinity.
    m = MAX_MAGNITUDE
    return v if -m <= v[0] <= m and -m <= v[1] <= m and -m <= v[2] <= m else None


#: numpy's float64 dtype, one object for every native float64 array (an identity test is a third of
#: ``dtype != np.float64``'s 0.1 µs; any other dtype object takes the full checks).
_FLOAT64 = np.dtype(np.float64)


def _plain_problem(
    waypoints: object,
    accel_max: object,
    gravity: object,
    start_velocity: object,
    end_velocity: object,
    speed_cap: object,
) -> tuple[np.ndarray, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """:func:`waypoint_problem`'s result where the input is of the common plain types and passes every
    check (float64 arrays or tuples of floats, a float ``accel_max``, no caps), in a few cheap tests: a
    real-time loop plans a small problem in tens of microseconds. None otherwise: the full checks then
    run and name what is wrong."""
    if speed_cap is not None or type(waypoints) is not np.ndarray or type(accel_max) is not float:
        return None
    w = waypoints
    if w.dtype is not _FLOAT64 or w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 2:
        return None
    g, v0, vf = _plain3(gravity), _plain3(start_velocity), _plain3(end_velocity)
    if g is None or v0 is None or vf is None or not 0 < accel_max <= MAX_MAGNITUDE:
        return None
    largest, _, close = _core.path_extent(w)
    if not largest <= MAX_MAGNITUDE or close is not None:  # NaN fails the first
        return None
    return w.copy(), accel_max, np.array(g), np.array(v0), np.array(vf), np.full(w.shape[0], np.inf)


# --- Geodetic input: the checks of every latitude and longitude (regions and mission files) -------



def check_latlon(lat: ArrayLike, lon: ArrayLike, what: str) -> None:
    """InvalidInputError naming ``what`` unless every latitude is finite and in [-90, 90] and every
    longitude finite and in [-180, 180], degrees."""
    lat, lon = np.atleast_1d(np.asarray(lat, dtype=float)), np.atleast_1d(np.asarray(lon, dtype=float))
    if not (np.all(np.isfinite(lat)) and np.all(np.isfinite(lon))):
        raise InvalidInputError(f"{what}: latitude and longitude must be finite")
    if np.any(np.abs(lat) > 90.0):
        raise InvalidInputError(f"{what}: latitude outside [-90, 90]: {show(lat[np.abs(lat) > 90.0][0])}")
    if np.any(np.abs(lon) > 180.0):
        bad = show(lon[np.abs(lon) > 180.0][0])
        raise InvalidInputError(f"{what}: longitude outside [-180, 180]: {bad}")


def _vertical(lat: ArrayLike, lon: ArrayLike) -> np.ndarray:
    """Unit ellipsoid normals (ECEF) at geodetic ``lat, lon`` (degrees), shape ``(..., 3)``."""
    la, lo = np.radians(lat), np.radians(lon)
    return np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1)


def arc_cosine(lat: ArrayLike, lon: ArrayLike, origin: Sequence[float]) -> np.ndarray:
    """Cosine of the angle between the verticals at the points and at ``origin`` (lat, lon, ...)."""
    return _vertical(lat, lon) @ _vertical(origin[0], origin[1])


def check_near_origin(lat: ArrayLike, lon: ArrayLike, origin: Sequence[float], what: str) -> None:
    """InvalidInputError unless every point is within :data:`MAX_ARC_DEG` of arc of the origin."""
    lat, lon = np.atleast_1d(lat), np.atleast_1d(lon)
    cos = np.atleast_1d(arc_cosine(lat, lon, origin))
    bad = np.flatnonzero(~(cos >= math.cos(math.radians(MAX_ARC_DEG))))
    if bad.size:
        k = int(bad[0])
        arc = math.degrees(math.acos(min(1.0, max(-1.0, float(cos[k])))))
        raise InvalidInputError(
            f"{what} {k} (lat {show(lat[k])}, lon {show(lon[k])}) is {arc:.4g}° of arc from the "
            f"origin (lat {show(origin[0])}, lon {show(origin[1])}); the local east-north frame covers "
            f"at most {MAX_ARC_DEG:g}° (farther away, east and north no longer pin a point down): choose "
            "an origin nearer to the points"
        )


# --- JSON input --------------------------------------------------------------------------------


def parse_json(text: str, what: str) -> Any:
    """``json.loads(text)``, with every way it fails as InvalidInputError naming ``what``.

    Integers beyond the float range (``10**400``; ``int`` refuses more than 4300 digits) and nesting
    deeper than the recursion limit would otherwise escape as ValueError, OverflowError or
    RecursionError.
    """

    label = what if "JSON" in what else f"{what} JSON"  # not "GeoJSON JSON"

    def integer(s: str) -> int:
        digits = len(s.lstrip("-"))
        if digits <= 308:  # below 1e308: float() of it is finite
            return int(s)
        raise InvalidInputError(
            f"{label} has an integer of {digits} digits ({s[:8]}...), beyond the float range (±1.8e308)"
        )

    try:
        return json.loads(text, parse_int=integer)
    except json.JSONDecodeError as exc:
        raise InvalidInputError(f"cannot parse {label}: {exc}") from exc
    except RecursionError:
        raise InvalidInputError(f"cannot parse {label}: nested too deeply") from None


def json_object(data: dict | str, what: str) -> dict:
    """``data`` (a dict, or JSON text of an object) as a dict, or InvalidInputError naming ``what``."""
    if isinstance(data, str):
        data = parse_json(data, what)
    if not isinstance(data, dict):
        raise InvalidInputError(f"{what} must be a JSON object")
    return data
