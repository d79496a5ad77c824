"""Local ENU coordinates ↔ latitude and longitude, exactly, for the mission files.

Frames and datums
-----------------
Waypoints are given in metres in a local frame about an explicit geodetic ``origin = (lat, lon,
alt_amsl)``, which is written as the QGC ``plannedHomePosition`` (or the WPL home item):

- ``x`` east and ``y`` north are the horizontal ENU coordinates (``pymap3d.geodetic2enu`` about the
  origin) of the waypoint's geodetic position;
- ``z`` is the altitude *relative to home* (QGC's default frame 3, ``MAV_FRAME_GLOBAL_RELATIVE_ALT``),
  that is the height above the origin's altitude.

Near the origin ``z`` equals the ENU up coordinate; they differ by the Earth's curvature drop
``d² / 2R`` (about 8 cm at ``d = 1`` km). With this convention a flat survey at ``z = 50`` is written
at a constant ``Altitude`` of 50, and the survey polygon, which lies at the origin's altitude, reads back
with :meth:`tofly.survey.Region.from_qgc_plan` to the same ``x, y``.

Reading applies ``pymap3d.geodetic2enu`` (closed form); writing solves it exactly for the latitude and
longitude, with Newton's method on ``pymap3d.enu2geodetic``, and checks the result by reading it back:
writing then reading gives the same coordinates to well below a micrometre at any distance. The east
and north coordinates pin a point down only within :data:`tofly.defaults.MAX_ARC_DEG` (60°) of
arc of the origin; a waypoint farther away (or with east/north beyond the Earth's radius, which no
point at its altitude has) is refused with InvalidInputError, by the writers and the readers alike.

The latitude/longitude checks themselves are :func:`tofly._validate.check_latlon` and
:func:`~tofly._validate.check_near_origin`, shared with :class:`tofly.survey.Region`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pymap3d

from .._validate import arc_cosine, check_latlon, check_near_origin, finite_array, show
from ..defaults import MAX_ARC_DEG
from ..errors import InvalidInputError, SolverError

__all__ = ["Origin", "check_origin", "enu_to_latlon", "latlon_at_height", "latlon_to_enu"]

#: A geodetic origin ``(lat_deg, lon_deg, alt_amsl_m)``.
Origin = tuple[float, float, float]

#: Height residual at which the east/north -> latitude/longitude solve stops, m. pymap3d's
#: ecef2geodetic, which gives the height, is accurate to about 3e-9 m (measured on 1e5 random points,
#: heights -500 m to 20 km), so 1e-8 m is reached and is not lost in its noise.
_HEIGHT_TOL = 1e-8
#: Newton steps of that solve: it converges quadratically, in 3 to 6 steps on the whole 60° domain.
_NEWTON_STEPS = 50
#: Largest horizontal error of a written position, read back with geodetic2enu, m: the module's
#: "well below a micrometre" (the solve gives about 1e-8 m; 64-bit rounding at 6e6 m is 1e-9 m).
_ROUND_TRIP_TOL = 1e-7


def check_origin(origin: Any) -> Origin:
    """``origin`` as a checked ``(lat, lon, alt_amsl)``, or InvalidInputError."""
    o = finite_array(origin, "origin", (3,))
    check_latlon(o[:1], o[1:2], "origin")
    return float(o[0]), float(o[1]), float(o[2])


def latlon_at_height(
    x: np.ndarray, y: np.ndarray, h: np.ndarray, origin: Origin, what: str = "waypoint"
) -> tuple[np.ndarray, np.ndarray]:
    """Latitude and longitude of the points at ellipsoid height ``h`` whose ENU east/north are ``x, y``.

    The inverse of ``geodetic2enu(lat, lon, h, *origin)[:2]``. The point lies on the line
    ``(x, y, u)`` (ENU) along the origin's vertical, at the ``u`` where its height is ``h``: Newton's
    method on ``u`` with pymap3d's exact ``enu2geodetic``, whose slope ``dh/du`` is the cosine between
    the verticals at the point and at the origin. The height is convex along the line and the start
    ``u = h - h0`` (the tangent plane lifted to ``h``, outside the convex surface of height ``h``)
    lies above the root, so the iterates fall monotonically to it and their arc from the origin only
    grows towards the root's: one beyond :data:`MAX_ARC_DEG` means the root is too (or does not exist).

    Raises
    ------
    InvalidInputError
        A point lies beyond MAX_ARC_DEG of arc or has no position at its height.
    SolverError
        The solve or its check by ``geodetic2enu`` failed (not seen; it would be a bug).
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    h = np.asarray(h, dtype=float)
    cos_max = math.cos(math.radians(MAX_ARC_DEG))
    u = h - origin[2]
    with np.errstate(all="ignore"):  # far points may overflow; they are refused below
        for _ in range(_NEWTON_STEPS):
            lat, lon, alt = (np.atleast_1d(v) for v in pymap3d.enu2geodetic(x, y, u, *origin))
            cos = np.atleast_1d(arc_cosine(lat, lon, origin))
            far = np.flatnonzero(~(cos >= cos_max))
            if far.size:
                k = int(far[0])
                raise InvalidInputError(
                    f"{what} {k} (east {show(x[k])} m, north {show(y[k])} m, height {show(h[k])} m) is "
                    f"too far from the origin: a point at that height with these east/north coordinates lies "
                    f"more than {MAX_ARC_DEG:g}° of arc away, or does not exist (east/north beyond the "
                    "Earth's radius); choose an origin nearer to the points"
                )
            res = alt - h
            if np.max(np.abs(res), initial=0.0) <= _HEIGHT_TOL:
                break
            u = u - res / cos
        else:
            raise SolverError(f"{what}s: the east/north -> latitude/longitude solve did not converge")
    e, n, _u = pymap3d.geodetic2enu(lat, lon, h, *origin)
    miss = float(np.max(np.hypot(np.atleast_1d(e) - x, np.atleast_1d(n) - y), initial=0.0))
    if not miss <= _ROUND_TRIP_TOL:
        raise SolverError(
            f"{what}s: latitude/longitude read back {miss:.3g} m off (tolerance {_ROUND_TRIP_TOL:g} m)"
        )
    check_latlon(lat, lon, f"converted {what}s")
    return lat, lon


def enu_to_latlon(points: np.ndarray, origin: Origin) -> tuple[np.ndarray, np.ndarray]:
    """``(N, 3)`` local points (z relative to home) -> latitude and longitude, degrees."""
    return latlon_at_height(points[:, 0], points[:, 1], origin[2] + points[:, 2], origin)


def latlon_to_enu(lat: np.ndarray, lon: np.ndarray, z_rel: np.ndarray, origin: Origin) -> np.ndarray:
    """Latitude, longitude and altitude relative to home -> ``(N, 3)`` local points."""
    check_latlon(lat, lon, "waypoints")
    check_near_origin(lat, lon, origin, "waypoint")
    e, n, _u = pymap3d.geodetic2enu(lat, lon, origin[2] + z_rel, *origin)
    return np.column_stack([np.atleast_1d(e), np.atleast_1d(n), z_rel])
