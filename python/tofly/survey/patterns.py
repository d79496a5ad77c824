"""Survey patterns: capture points over a :class:`~tofly.survey.Region`.

:func:`lawnmower` lays parallel transects ("lanes") over the region and flies them in alternate
directions (zig-zag), as QGC's Survey does. :func:`spiral` flies inward offset laps (Mission
Planner's "rotary" pattern), :func:`layers` stacks lawnmower layers at several altitudes, :func:`orbit`
circles a point of interest and :func:`facade` scans a vertical wall in horizontal passes.

Geometry. The grid angle ``θ`` is a compass bearing: 0 gives north–south transects and positive
angles rotate them clockwise. The transect direction is ``d = (sin θ, cos θ)`` in ENU and the sweep
(lane-to-lane) direction is ``s = (cos θ, −sin θ)``, i.e. ``d`` turned 90° clockwise. The region's
extent ``W`` along ``s`` is covered by ``n = ceil(W / lane_spacing)`` lanes of width ``lane_spacing``
centred on the extent. Each lane strip is clipped to the region; each connected piece of the clipped
strip is flown along the lane's centre line from the piece's lowest to its highest coordinate along
``d`` (or the reverse), with capture points at both ends and at most ``trigger_distance`` apart.

Coverage. If the image footprint is at least ``lane_spacing`` across and ``trigger_distance`` along
the transects (true for the spacings of :class:`~tofly.survey.Camera` with overlaps in [0, 100)), the
union of the footprints centred at the capture points contains the region: each lane strip is
covered across its full width, and along each piece from half a footprint before its first point to
half a footprint after its last.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Polygon, box

from .._validate import finite_array, finite_float, positive_float
from ..defaults import MAX_WAYPOINTS
from ..errors import InvalidInputError
from .regions import Region

__all__ = ["lawnmower", "spiral", "orbit", "layers", "facade", "MAX_CAPTURE_POINTS"]

#: Largest number of capture points of a pattern: what :func:`tofly.plan` takes
#: (:data:`tofly.plan.MAX_WAYPOINTS`). That is ~300 km of flight at 30 m between shots, far beyond one
#: flight; the capture points of a larger pattern could not be planned (45,000 points over 3 km × 3 km
#: ran for minutes and took gigabytes before this bound), so it is refused before it is built.
MAX_CAPTURE_POINTS = MAX_WAYPOINTS

#: What to change when a pattern has too many capture points.
_FEWER = (
    "increase lane_spacing or trigger_distance (fly higher, or lower the overlaps), or split the region "
    "into several flights"
)


def _too_many(count: str, what: str = _FEWER) -> InvalidInputError:
    return InvalidInputError(
        f"{count} capture points asked, more than the limit of {MAX_CAPTURE_POINTS:,} "
        f"(tofly.survey.MAX_CAPTURE_POINTS, what tofly.plan takes): {what}"
    )


def _estimate(region: Region, spacing: float, step: float) -> None:
    """Refuse a region whose area alone needs more than the limit: one shot per ``spacing × step``.

    Every lane piece has at least its length over ``step`` shots and covers at most ``spacing`` times
    that length of the region, so this is a lower bound on the count: it never refuses a pattern
    within the limit, and it stops a huge one before any geometry is computed.
    """
    about = region.area / (spacing * step)
    if about > MAX_CAPTURE_POINTS:
        raise _too_many(f"about {about:,.0f}")


def lawnmower(
    region: Region,
    lane_spacing: float,
    trigger_distance: float,
    altitude: float,
    angle_deg: float = 0.0,
    entry: int = 0,
) -> np.ndarray:
    """Capture points of a zig-zag (lawnmower) survey of ``region``.

    Parameters
    ----------
    region : Region
        The area, in local ENU metres.
    lane_spacing : float
        Distance between adjacent transects, m (> 0), e.g. :meth:`Camera.lane_spacing`.
    trigger_distance : float
        Largest distance between consecutive shots along a transect, m (> 0), e.g.
        :meth:`Camera.trigger_distance`.
    altitude : float
        z of every capture point, m (> 0), in the altitude datum of the region's origin.
    angle_deg : float, default 0.0
        Grid angle, degrees: 0 = north–south transects, positive clockwise (compass bearing).
    entry : int, default 0
        Start corner, 0..3. Bit 0 flips the direction of the first transect (0: along
        ``d = (sin θ, cos θ)``, i.e. northwards at θ = 0; 1: against it); bit 1 flips the sweep
        (0: start at the lane of lowest ``s = (cos θ, −sin θ)``, i.e. the west lane at θ = 0; 1: the
        opposite lane). At θ = 0: 0 = south-west, 1 = north-west, 2 = south-east, 3 = north-east.

    Returns
    -------
    numpy.ndarray, shape (M, 3)
        Capture points (footprint centres) in ENU, in flight order. Transects alternate direction;
        the pieces of a transect split by a concavity or a hole are flown in order along it.

    Raises
    ------
    InvalidInputError
        If ``region`` is not a :class:`Region`, a spacing or the altitude is not positive and
        finite, the angle is not finite, ``entry`` is not in 0..3, or more than
        :data:`MAX_CAPTURE_POINTS` points would be produced (the message gives the count). The
        count is known before any point is made.
    """
    if not isinstance(region, Region):
        raise InvalidInputError(f"region must be a Region, got {type(region).__name__}")
    spacing = positive_float("lane_spacing", lane_spacing)
    step = positive_float("trigger_distance", trigger_distance)
    z = positive_float("altitude", altitude)
    try:
        angle = float(angle_deg)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"angle_deg must be a number, got {angle_deg!r}") from exc
    if not math.isfinite(angle):
        raise InvalidInputError(f"angle_deg must be finite, got {angle_deg!r}")
    if isinstance(entry, bool) or not isinstance(entry, (int, np.integer)) or not 0 <= entry <= 3:
        raise InvalidInputError(f"entry must be an integer in 0..3, got {entry!r}")

    _estimate(region, spacing, step)
    th = math.radians(angle)
    c, s = math.cos(th), math.sin(th)
    # Rotated frame: u along the sweep s = (c, -s), v along the transects d = (s, c).
    rotated = affinity.affine_transform(region.geometry, [c, -s, s, c, 0.0, 0.0])
    umin, vmin, umax, vmax = rotated.bounds
    width = umax - umin
    n_lanes = max(1, math.ceil(width / spacing - 1e-9))
    if n_lanes > MAX_CAPTURE_POINTS:
        # Every lane that meets the region has at least one shot.
        raise _too_many(f"{n_lanes:,} lanes of at least one point each, so at least {n_lanes:,}",
                        f"increase lane_spacing ({spacing} m), or split the region")
    u_first = 0.5 * (umin + umax) - 0.5 * (n_lanes - 1) * spacing
    lanes = u_first + spacing * np.arange(n_lanes)
    if entry & 2:
        lanes = lanes[::-1]
    forward = not entry & 1

    pad = 1.0 + 1e-9 * max(abs(vmin), abs(vmax), width)
    # First the pieces of every lane and their shot counts, so that the total is known (and refused
    # if too large) before any point is made.
    runs: list[tuple[float, float, float, int]] = []  # (u, start, end, segments)
    for u in lanes:
        strip = box(u - 0.5 * spacing, vmin - pad, u + 0.5 * spacing, vmax + pad)
        clipped = rotated.intersection(strip)
        pieces = [g for g in shapely.get_parts(clipped) if isinstance(g, Polygon) and g.area > 0.0]
        if not pieces:
            continue
        ranges = sorted((p.bounds[1], p.bounds[3]) for p in pieces)
        if not forward:
            ranges = [(hi, lo) for lo, hi in reversed(ranges)]
        for a, b in ranges:
            n_seg = max(1, math.ceil(abs(b - a) / step - 1e-9)) if b != a else 0
            runs.append((float(u), a, b, n_seg))
        forward = not forward
    total = sum(n_seg + 1 for *_, n_seg in runs)
    if total > MAX_CAPTURE_POINTS:
        raise _too_many(f"{total:,}")
    out: list[np.ndarray] = []
    for u, a, b, n_seg in runs:
        v = np.linspace(a, b, n_seg + 1)
        out.append(np.column_stack([np.full_like(v, u), v]))
    uv = np.concatenate(out)
    # Back to ENU: x = u c + v s, y = -u s + v c.
    x = uv[:, 0] * c + uv[:, 1] * s
    y = -uv[:, 0] * s + uv[:, 1] * c
    return np.column_stack([x, y, np.full(len(x), z)])


# ------------------------------------------------------------------------------------------ helpers
def _count(n: int, what: str) -> int:
    """``n``, or the error that says it exceeds :data:`MAX_CAPTURE_POINTS` and what to change."""
    if n > MAX_CAPTURE_POINTS:
        raise _too_many(f"{n:,}", what)
    return n


def _with_z(xy: np.ndarray, z: float) -> np.ndarray:
    return np.column_stack([xy[:, 0], xy[:, 1], np.full(len(xy), z)])


#: Turn (rad) above which a ring vertex is kept as a capture point; the vertices of shapely's buffer
#: arcs (16 per quarter circle, 5.6° each) are smaller turns and are sampled over by arc length.
_CORNER_TURN = math.radians(20.0)


def _sample_ring(ring: np.ndarray, step: float, curved_step: float) -> np.ndarray:
    """Points along a closed ring (first vertex repeated), at most ``step`` apart along it.

    Corner vertices (turn > 20°) are kept and cut the ring into pieces; a piece that is not straight
    (an arc of a buffer) is sampled at most ``curved_step`` apart. The closing point is not repeated.
    """
    pts = ring[:-1]
    n = len(pts)
    if n == 0:
        return pts
    edge = np.roll(pts, -1, axis=0) - pts
    length = np.hypot(edge[:, 0], edge[:, 1])
    keep = length > 0.0
    pts, edge, length = pts[keep], edge[keep], length[keep]
    if len(pts) < 2:
        return pts[:1].copy()
    incoming = np.roll(edge, 1, axis=0)
    turn = np.abs(
        np.arctan2(
            incoming[:, 0] * edge[:, 1] - incoming[:, 1] * edge[:, 0],
            incoming[:, 0] * edge[:, 0] + incoming[:, 1] * edge[:, 1],
        )
    )
    corners = np.flatnonzero(turn > _CORNER_TURN)
    if len(corners) == 0:
        corners = np.array([0])
    # Rotate so the ring starts at a corner; cut it into corner-to-corner pieces.
    order = np.roll(np.arange(len(pts)), -int(corners[0]))
    pts, length, turn = pts[order], length[order], turn[order]
    corners = np.sort((corners - corners[0]) % len(pts))
    closed = np.vstack([pts, pts[:1]])
    cum = np.concatenate([[0.0], np.cumsum(length)])
    bounds = np.append(corners, len(pts))
    out: list[np.ndarray] = []
    for i0, i1 in zip(bounds[:-1], bounds[1:], strict=True):
        a, b = cum[i0], cum[i1]
        curved = i1 - i0 > 1 and float(np.max(turn[i0 + 1 : i1])) > 1e-9
        n_seg = max(1, math.ceil((b - a) / (curved_step if curved else step) - 1e-9))
        s = np.linspace(a, b, n_seg + 1)[:-1]  # the piece's end is the next piece's start
        idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(pts) - 1)
        frac = ((s - cum[idx]) / length[idx])[:, None]
        out.append(closed[idx] + frac * (closed[idx + 1] - closed[idx]))
    return np.concatenate(out)


def _start_near(points: np.ndarray, here: np.ndarray | None) -> np.ndarray:
    """Roll a closed lap so that it starts at its point nearest ``here``."""
    if here is None or len(points) == 0:
        return points
    k = int(np.argmin(np.hypot(points[:, 0] - here[0], points[:, 1] - here[1])))
    return np.roll(points, -k, axis=0)


def _polygons(geom: object) -> list[Polygon]:
    return [g for g in shapely.get_parts(geom) if isinstance(g, Polygon) and not g.is_empty and g.area > 0.0]


def _exterior(poly: Polygon) -> np.ndarray:
    return np.asarray(poly.exterior.coords)[:, :2]


def _farthest(part: Polygon, target: object, step: float) -> float:
    """Largest distance from ``target`` to the boundary of ``part`` (sampled every ``step``)."""
    ring = shapely.segmentize(part.exterior, step)
    return float(np.max(shapely.distance(target, shapely.points(np.asarray(ring.coords)[:, :2]))))


def _nearest_first(items: list, key: Callable[[Any], np.ndarray], here: np.ndarray | None) -> list:
    """Greedy order of ``items`` by the distance from ``here`` to ``key(item)`` (a point set)."""
    rest = list(items)
    ordered = []
    while rest:
        if here is None:
            j = 0
        else:
            j = int(np.argmin([np.min(np.hypot(*(key(it) - here).T)) for it in rest]))
        it = rest.pop(j)
        ordered.append(it)
        pts = key(it)
        here = pts[-1] if len(pts) else here
    return ordered


# ------------------------------------------------------------------------------------------- spiral
def spiral(region: Region, lane_spacing: float, trigger_distance: float, altitude: float) -> np.ndarray:
    """Capture points of an inward spiral survey (Mission Planner's "rotary" pattern) of ``region``.

    The region is flown in inward offset laps: the first lap is the boundary of
    ``region.geometry.buffer(-lane_spacing / 2)``; each further lap is the boundary of the area still
    remaining (the previous lap's polygon buffered by ``-lane_spacing / 2``) buffered by
    ``-lane_spacing / 2`` again, i.e. ``lane_spacing`` further in. Each lap flies its exterior ring and
    then the rings around the holes it still has. A lap that splits into several pieces flies each
    piece's spiral to its end before moving to the nearest next piece. Parts of the remaining area that
    the next lap does not reach because they are thinner than a lane (the core, an arm, the strip
    between a hole and the boundary) get a lap of their own, half-way to their deepest offset.

    Every ring is sampled at most ``trigger_distance`` apart along it (half that on the arcs that
    buffering makes around concave corners, whose outer side is longer), keeping its corners (turns
    above 20°); the ring's closing point is not repeated. Laps are ordered outside-in, each starting at
    its point nearest the previous point flown.

    Coverage. The laps are ``lane_spacing`` apart, so every point of the region is within
    ``lane_spacing / 2`` of a lap across it, and within half a trigger distance of a shot along it; a
    right-angled convex corner of the region is ``lane_spacing / √2`` from the lap's corner shot. Hence
    footprint discs of radius ``hypot(lane_spacing, max(lane_spacing, trigger_distance)) / 2`` centred at
    the capture points cover regions whose convex corners are at least 90°, whatever the camera's yaw.
    Convex corners sharper than 90° are left partly uncovered (their tip is farther from the lap).

    Parameters
    ----------
    region : Region
        The area, in local ENU metres.
    lane_spacing : float
        Distance between adjacent laps, m (> 0).
    trigger_distance : float
        Largest distance between consecutive shots along a lap, m (> 0).
    altitude : float
        z of every capture point, m (> 0).

    Returns
    -------
    numpy.ndarray, shape (M, 3)
        Capture points in ENU, in flight order. Exterior rings are flown counter-clockwise and rings
        around holes clockwise.

    Raises
    ------
    InvalidInputError
        If ``region`` is not a :class:`Region`, a spacing or the altitude is not positive and finite,
        or more than :data:`MAX_CAPTURE_POINTS` points would be produced (the message gives the count).
    """
    if not isinstance(region, Region):
        raise InvalidInputError(f"region must be a Region, got {type(region).__name__}")
    spacing = positive_float("lane_spacing", lane_spacing)
    step = positive_float("trigger_distance", trigger_distance)
    z = positive_float("altitude", altitude)
    # The laps are lane_spacing apart with shots at most trigger_distance apart, so the area bounds
    # their number and length: past this check the laps are computed in full and counted at the end.
    _estimate(region, spacing, step)
    return _with_z(_Spiral(0.5 * spacing, step).laps(region.geometry), z)


class _Spiral:
    """The laps of :func:`spiral`, flown depth first: the points so far and where the drone is."""

    def __init__(self, half: float, step: float) -> None:
        self.half = half  # half the lane spacing, m
        self.step = step  # trigger distance, m
        self.out: list[np.ndarray] = []
        self.total = 0
        self.here: np.ndarray | None = None

    def laps(self, geometry: object) -> np.ndarray:
        """Every lap over ``geometry``, in flight order, as (M, 2) points."""
        # Depth first without recursion (a large region has many laps): a task is an area to survey or
        # a lap to fly.
        tasks: list[tuple[str, Polygon, bool]] = [
            ("survey", p, False) for p in reversed(_nearest_first(_polygons(geometry), _exterior, None))
        ]
        while tasks:
            kind, poly, is_piece = tasks.pop()
            if kind == "survey":
                tasks.extend(("lap", p, full) for p, full in reversed(self.survey(poly)))
                continue
            self.fly(poly)
            if is_piece:
                inside = _nearest_first(self.inner(poly), _exterior, self.here)
                tasks.extend(("survey", p, False) for p in reversed(inside))
        _count(self.total, _FEWER)
        return np.concatenate(self.out)

    def fly(self, poly: Polygon) -> None:
        """Fly the rings of one lap polygon, exterior then holes nearest first."""
        poly = shapely.geometry.polygon.orient(poly, 1.0)
        ring = np.asarray(poly.exterior.coords)[:, :2]
        exterior = _start_near(_sample_ring(ring, self.step, 0.5 * self.step), self.here)
        laps = [exterior]
        if len(exterior):
            self.here = exterior[-1]
        rings = [np.asarray(r.coords)[:, :2] for r in poly.interiors]
        holes = [_sample_ring(r, self.step, 0.5 * self.step) for r in rings]
        for h in _nearest_first(holes, lambda p: p, self.here):
            h = _start_near(h, self.here)
            if len(h):
                self.here = h[-1]
            laps.append(h)
        for lap in laps:
            self.total += len(lap)
            self.out.append(lap)

    def inner(self, poly: Polygon) -> list[Polygon]:
        """The next lap inside ``poly``: half a lane further in."""
        return _polygons(poly.buffer(-self.half))

    def thin_lap(self, part: Polygon) -> list[Polygon]:
        """The lap of an area thinner than a lane: half-way to its deepest offset (by bisection)."""
        lo, hi = 0.0, self.half
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _polygons(part.buffer(-mid)) else (lo, mid)
        return _polygons(part.buffer(-0.5 * lo)) or [part]

    def survey(self, remaining: Polygon) -> list[tuple[Polygon, bool]]:
        """The next laps over ``remaining`` (the area no lap flown so far covers), nearest first.

        Each lap comes with whether it is a full lap (with more area inside) or a thin one.
        """
        half = self.half
        pieces = self.inner(remaining)
        # Parts of the remaining area the laps do not reach (narrower than a lane: thin arms, the core),
        # apart from the corner wedges the laps cover from their vertices, get a lap of their own.
        if pieces:
            laps = shapely.union_all(pieces)
            residue = _polygons(remaining.difference(laps.buffer(half)))
            reach = half * math.sqrt(2.0) * (1.0 + 1e-6) + 1e-9
            residue = [r for r in residue if _farthest(r, laps, 0.25 * half) > reach]
        else:
            residue = [remaining]
        items = [(p, True) for p in pieces] + [(q, False) for r in residue for q in self.thin_lap(r)]
        return _nearest_first(items, lambda it: _exterior(it[0]), self.here)


#: Bisection steps for a thin area's deepest offset: 2^-40 of half a lane, far below a millimetre.
_BISECTIONS = 40


# -------------------------------------------------------------------------------------------- orbit
def orbit(
    center_xy: object,
    radius: float,
    altitude: float,
    n_points: int | None = None,
    trigger_distance: float | None = None,
    start_angle_deg: float = 0.0,
    clockwise: bool = True,
) -> np.ndarray:
    """Capture points on a circle around a point of interest.

    Parameters
    ----------
    center_xy : (float, float)
        The point of interest, ENU m.
    radius : float
        Orbit radius, m (> 0).
    altitude : float
        z of every capture point, m (> 0).
    n_points : int, optional
        Number of capture points (>= 3), equally spaced. Give exactly one of ``n_points`` and
        ``trigger_distance``.
    trigger_distance : float, optional
        Largest arc length between consecutive shots, m (> 0); the number of points is
        ``max(3, ceil(2π radius / trigger_distance))``.
    start_angle_deg : float, default 0.0
        Compass bearing (0 = north, positive clockwise) of the first point seen from the centre.
    clockwise : bool, default True
        Fly clockwise seen from above (bearing increasing), else counter-clockwise.

    Returns
    -------
    numpy.ndarray, shape (M, 3)
        Capture points in flight order; the orbit closes back to the first point, which is not
        repeated.

    Raises
    ------
    InvalidInputError
        If the centre is not a finite pair, the radius or altitude is not positive and finite, not
        exactly one of ``n_points`` and ``trigger_distance`` is given, ``n_points`` is not an integer
        >= 3, ``trigger_distance`` is not positive and finite, the angle is not finite, or there would
        be more than :data:`MAX_CAPTURE_POINTS` points.
    """
    c = finite_array(center_xy, "center_xy", (2,))
    r = positive_float("radius", radius)
    z = positive_float("altitude", altitude)
    start = finite_float("start_angle_deg", start_angle_deg)
    if (n_points is None) == (trigger_distance is None):
        raise InvalidInputError("give exactly one of n_points and trigger_distance")
    if n_points is not None:
        if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or n_points < 3:
            raise InvalidInputError(f"n_points must be an integer >= 3, got {n_points!r}")
        n = int(n_points)
    else:
        step = positive_float("trigger_distance", trigger_distance)  # type: ignore[arg-type]
        n = max(3, math.ceil(2.0 * math.pi * r / step - 1e-9))
    _count(n, "fewer n_points or a longer trigger_distance" if n_points is not None else
           f"increase trigger_distance (the orbit is {2.0 * math.pi * r:.6g} m long)")
    sign = 1.0 if clockwise else -1.0
    bearing = math.radians(start) + sign * 2.0 * math.pi * np.arange(n) / n
    xy = np.column_stack([c[0] + r * np.sin(bearing), c[1] + r * np.cos(bearing)])
    return _with_z(xy, z)


# ------------------------------------------------------------------------------------------- layers
def layers(
    region: Region,
    lane_spacing: float,
    trigger_distance: float,
    altitudes: object,
    angle_deg: float = 0.0,
) -> np.ndarray:
    """Stacked lawnmower layers of ``region`` at several altitudes.

    The first layer is :func:`lawnmower` ``(region, lane_spacing, trigger_distance, altitudes[0],
    angle_deg)``; every following layer flies the same capture points in reverse order, so each layer
    starts right above (or below) where the previous one ended and the direction alternates.

    Parameters
    ----------
    region : Region
        The area, in local ENU metres.
    lane_spacing, trigger_distance : float
        As for :func:`lawnmower`, m (> 0).
    altitudes : sequence of float
        z of each layer in flight order, m (each > 0); at least one.
    angle_deg : float, default 0.0
        Grid angle, degrees (compass bearing), as for :func:`lawnmower`.

    Returns
    -------
    numpy.ndarray, shape (len(altitudes) * N, 3)
        Capture points in flight order, ``N`` per layer.

    Raises
    ------
    InvalidInputError
        If ``altitudes`` is empty or holds a non-positive or non-finite value, the layers have more than
        :data:`MAX_CAPTURE_POINTS` points together, or for any reason :func:`lawnmower` raises.
    """
    try:
        zs = np.asarray(altitudes, dtype=float).ravel()
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"altitudes must be a sequence of numbers, got {altitudes!r}") from exc
    if zs.size == 0:
        raise InvalidInputError("altitudes must not be empty")
    for i, a in enumerate(zs):
        positive_float(f"altitudes[{i}]", a)
    base = lawnmower(region, lane_spacing, trigger_distance, float(zs[0]), angle_deg=angle_deg)
    xy = base[:, :2]
    _count(len(xy) * zs.size, f"{len(xy)} points per layer times {zs.size} layers: fewer layers, or {_FEWER}")
    out = [_with_z(xy if i % 2 == 0 else xy[::-1], float(a)) for i, a in enumerate(zs)]
    return np.concatenate(out)


# ------------------------------------------------------------------------------------------- facade
def facade(
    start_xy: object,
    end_xy: object,
    height_min: float,
    height_max: float,
    lane_spacing: float,
    trigger_distance: float,
    standoff: float,
) -> np.ndarray:
    """Capture points of a vertical wall (facade) scan.

    The wall is the vertical plane through the segment ``start_xy`` -> ``end_xy``. Horizontal passes
    run along it at ``standoff`` on its left side (seen walking from start to end, i.e. the normal
    ``(-u_y, u_x)`` of the unit direction ``u``), at heights from ``height_min`` to ``height_max``
    (both included) at most ``lane_spacing`` apart, bottom to top. Passes alternate direction
    (zig-zag), the first from the start end; each has points at both ends of the wall and at most
    ``trigger_distance`` apart.

    Parameters
    ----------
    start_xy, end_xy : (float, float)
        Ends of the wall's base line, ENU m (distinct).
    height_min, height_max : float
        Lowest and highest pass, m (0 < height_min <= height_max).
    lane_spacing : float
        Largest vertical distance between passes, m (> 0).
    trigger_distance : float
        Largest distance between consecutive shots along a pass, m (> 0).
    standoff : float
        Horizontal distance from the wall, m (> 0).

    Returns
    -------
    numpy.ndarray, shape (M, 3)
        Capture points in flight order.

    Raises
    ------
    InvalidInputError
        If an end is not a finite pair, the ends coincide, the heights are not finite with
        ``0 < height_min <= height_max``, a spacing or the standoff is not positive and finite, or
        more than :data:`MAX_CAPTURE_POINTS` points would be produced.
    """
    a = finite_array(start_xy, "start_xy", (2,))
    b = finite_array(end_xy, "end_xy", (2,))
    h0 = positive_float("height_min", height_min)
    h1 = positive_float("height_max", height_max)
    if h1 < h0:
        raise InvalidInputError(f"height_max {height_max!r} must be >= height_min {height_min!r}")
    spacing = positive_float("lane_spacing", lane_spacing)
    step = positive_float("trigger_distance", trigger_distance)
    off = positive_float("standoff", standoff)
    length = float(np.hypot(*(b - a)))
    if not length > 0.0:
        raise InvalidInputError("start_xy and end_xy must differ")
    u = (b - a) / length
    normal = np.array([-u[1], u[0]])
    n_pass = max(1, math.ceil((h1 - h0) / spacing - 1e-9)) + 1 if h1 > h0 else 1
    n_seg = max(1, math.ceil(length / step - 1e-9))
    _count(n_pass * (n_seg + 1), "increase lane_spacing or trigger_distance, or split the wall")
    heights = np.linspace(h0, h1, n_pass)
    along = np.linspace(0.0, length, n_seg + 1)
    line = a + off * normal + along[:, None] * u
    out = [_with_z(line if i % 2 == 0 else line[::-1], float(h)) for i, h in enumerate(heights)]
    return np.concatenate(out)
