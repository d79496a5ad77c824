"""Survey regions: validated polygons in a local ENU frame, from ENU, GeoJSON, KML or a QGC ``.plan``.

A :class:`Region` is planned in metres in a local east-north-up tangent plane (x east, y north) about
an explicit geodetic origin. Geographic input is converted with :func:`pymap3d.geodetic2enu`, every
vertex taken at the origin's altitude (a region is 2-D; its altitude datum is the origin's).

Coordinate orders differ between formats: GeoJSON and KML store ``lon, lat``; QGC ``.plan`` stores
``[lat, lon]``.

The east and north coordinates of a point determine it only on the side of the Earth facing the
origin, and ever less precisely towards 90° of arc (where two points share them); every geodetic
point must therefore lie within :data:`MAX_ARC_DEG` of arc from the origin (the angle between the
verticals at the two points), else InvalidInputError.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pymap3d
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.validation import explain_validity

from .._validate import check_latlon, check_near_origin, json_object, show
from ..defaults import MAX_ARC_DEG
from ..errors import InvalidInputError

__all__ = ["MAX_ARC_DEG", "Region"]

#: A ring given as (x, y) or (lat, lon) pairs.
Ring = Sequence[Sequence[float]]


def _as_ring(points: Any, what: str) -> np.ndarray:
    try:
        arr = np.asarray(points, dtype=float)
    except OverflowError:
        raise InvalidInputError(f"{what}: a coordinate is beyond the float range (±1.8e308)") from None
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{what}: coordinates must be numbers") from exc
    if arr.ndim != 2 or arr.shape[1] < 2:
        raise InvalidInputError(f"{what}: expected a list of coordinate pairs, got shape {arr.shape}")
    arr = arr[:, :2]
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{what}: coordinates must be finite")
    if arr.shape[0] < 3:
        raise InvalidInputError(f"{what}: a ring needs at least 3 vertices, got {arr.shape[0]}")
    return arr


def _polygon(shell: np.ndarray, holes: Sequence[np.ndarray]) -> Polygon:
    try:
        return Polygon(shell, [h for h in holes])
    except (ValueError, shapely.errors.ShapelyError) as exc:
        raise InvalidInputError(f"cannot build a polygon: {exc}") from exc


def _resolve_origin(origin: Sequence[float] | None, first_latlon: np.ndarray) -> tuple[float, float, float]:
    if origin is None:
        return float(first_latlon[0]), float(first_latlon[1]), 0.0
    try:
        o = np.asarray(origin, dtype=float).ravel()
    except (TypeError, ValueError, OverflowError):
        raise InvalidInputError(f"origin must be numbers (lat, lon[, alt]), got {show(origin)}") from None
    if o.shape not in ((2,), (3,)):
        raise InvalidInputError(f"origin must be (lat, lon) or (lat, lon, alt), got {show(origin)}")
    if not np.all(np.isfinite(o)):
        raise InvalidInputError(f"origin must be finite, got {show(origin)}")
    check_latlon(o[:1], o[1:2], "origin")
    return float(o[0]), float(o[1]), float(o[2]) if o.size == 3 else 0.0


def _check_disjoint(polygons: Sequence[Polygon], what: str) -> None:
    """InvalidInputError naming the first two of ``polygons`` that overlap or share an edge.

    Shapely calls such a MultiPolygon a "Self-intersection", which misleads when each polygon is fine.
    """
    tree = shapely.STRtree(polygons)
    for i, j in sorted(zip(*tree.query(polygons, predicate="intersects"), strict=True)):
        if i >= j:
            continue
        common = polygons[i].intersection(polygons[j])
        if common.area > 0.0:
            how = "overlap"
        elif common.length > 0.0:
            how = "share an edge"
        else:
            continue  # touching at points is allowed in a MultiPolygon
        raise InvalidInputError(
            f"{what}: polygons {i + 1} and {j + 1} (in file order) {how}; a region's polygons must be "
            "disjoint: merge them into one polygon"
        )


def _geodetic_polygons(
    polygons: Sequence[tuple[np.ndarray, Sequence[np.ndarray]]],
    origin: Sequence[float] | None,
    what: str = "region",
) -> tuple[Polygon | MultiPolygon, tuple[float, float, float]]:
    """Rings given as (lat, lon) arrays -> ENU shapely geometry about the origin."""
    if not polygons:
        raise InvalidInputError(f"{what}: no polygon found")
    for shell, holes in polygons:
        for ring in (shell, *holes):
            check_latlon(ring[:, 0], ring[:, 1], what)
    o = _resolve_origin(origin, polygons[0][0][0])

    def enu(ring: np.ndarray) -> np.ndarray:
        check_near_origin(ring[:, 0], ring[:, 1], o, f"{what} vertex")
        e, n, _ = pymap3d.geodetic2enu(ring[:, 0], ring[:, 1], np.full(len(ring), o[2]), *o)
        return np.column_stack([e, n])

    built = [_polygon(enu(shell), [enu(h) for h in holes]) for shell, holes in polygons]
    if len(built) == 1:
        return built[0], o
    _check_disjoint(built, what)
    return MultiPolygon(built), o


@dataclass(frozen=True)
class Region:
    """An area to survey: a valid shapely ``Polygon`` or ``MultiPolygon`` in local ENU metres.

    Parameters
    ----------
    geometry : shapely.Polygon or shapely.MultiPolygon
        The area, x east and y north in m; holes allowed.
    origin : tuple of float or None, default None
        Geodetic origin ``(lat_deg, lon_deg, alt_m)`` of the ENU frame, or None if the region was
        given directly in ENU.

    Raises
    ------
    InvalidInputError
        If the geometry is not a polygon, is empty, has non-finite coordinates, is invalid
        (self-intersecting, zero area, ...; the message carries shapely's ``explain_validity``) or
        has zero area.
    """

    geometry: Polygon | MultiPolygon
    origin: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        g = self.geometry
        if not isinstance(g, (Polygon, MultiPolygon)):
            raise InvalidInputError(f"a Region needs a Polygon or MultiPolygon, got {type(g).__name__}")
        if g.is_empty:
            raise InvalidInputError("the region is empty")
        if not np.all(np.isfinite(shapely.get_coordinates(g))):
            raise InvalidInputError("the region has non-finite coordinates")
        if not g.is_valid:
            # shapely's reason carries the ENU location with 15-17 digits: 6 are plenty for metres.
            why = re.sub(r"-?\d+\.\d+(?:[eE][-+]?\d+)?", lambda m: f"{float(m.group()):.6g}",
                         explain_validity(g))
            raise InvalidInputError(f"invalid region polygon: {why} (ENU m)")
        if not g.area > 0.0:
            raise InvalidInputError("the region has zero area")

    @property
    def area(self) -> float:
        """Area, m²."""
        return float(self.geometry.area)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(min_x, min_y, max_x, max_y)`` in ENU, m."""
        return tuple(float(b) for b in self.geometry.bounds)  # type: ignore[return-value]

    # ----------------------------------------------------------------------------------- constructors
    @classmethod
    def from_enu(cls, exterior: Ring, holes: Sequence[Ring] = ()) -> Region:
        """A region from ENU vertices ``[(x, y), ...]`` in m, with optional holes.

        The ring may be open or closed (first vertex repeated), in either orientation.
        """
        shell = _as_ring(exterior, "exterior")
        inner = [_as_ring(h, f"hole {i}") for i, h in enumerate(holes)]
        return cls(_polygon(shell, inner))

    @classmethod
    def from_geojson(cls, data: dict | str, origin: Sequence[float] | None = None) -> Region:
        """A region from GeoJSON (``lon, lat`` order).

        Accepts a ``Polygon`` or ``MultiPolygon`` geometry, a ``Feature`` holding one, or a
        ``FeatureCollection`` (all its polygonal features, which must not overlap).

        Parameters
        ----------
        data : dict or str
            The GeoJSON object or its text.
        origin : (lat, lon) or (lat, lon, alt), optional
            ENU origin; default the first vertex of the first exterior ring, altitude 0.
        """
        obj = json_object(data, "GeoJSON")
        polygons: list[tuple[np.ndarray, list[np.ndarray]]] = []

        def lonlat(ring: Any, what: str) -> np.ndarray:
            return _as_ring(ring, what)[:, ::-1].copy()

        def add_geometry(geom: Any) -> None:
            if not isinstance(geom, dict):
                raise InvalidInputError("GeoJSON geometry must be an object")
            kind = geom.get("type")
            coords = geom.get("coordinates")
            if kind == "Polygon":
                parts = [coords]
            elif kind == "MultiPolygon":
                parts = coords
            else:
                raise InvalidInputError(
                    f"unsupported GeoJSON geometry type {kind!r} (need Polygon or MultiPolygon)"
                )
            if not isinstance(parts, list) or not parts:
                raise InvalidInputError(f"GeoJSON {kind} has no coordinates")
            for rings in parts:
                if not isinstance(rings, list) or not rings:
                    raise InvalidInputError(f"GeoJSON {kind} has an empty polygon")
                polygons.append(
                    (lonlat(rings[0], "GeoJSON exterior"), [lonlat(r, "GeoJSON hole") for r in rings[1:]])
                )

        kind = obj.get("type")
        if kind == "FeatureCollection":
            features = obj.get("features", [])
            if not isinstance(features, list):
                raise InvalidInputError("GeoJSON FeatureCollection: 'features' must be a list")
            for feature in features:
                geom = feature.get("geometry") if isinstance(feature, dict) else None
                if isinstance(geom, dict) and geom.get("type") in ("Polygon", "MultiPolygon"):
                    add_geometry(geom)
        elif kind == "Feature":
            add_geometry(obj.get("geometry"))
        else:
            add_geometry(obj)
        geom, o = _geodetic_polygons(polygons, origin, "GeoJSON")
        return cls(geom, o)

    @classmethod
    def from_kml(cls, text: str | bytes, origin: Sequence[float] | None = None) -> Region:
        """A region from KML text: every ``<Polygon>`` (``outerBoundaryIs``/``innerBoundaryIs``).

        Each boundary must hold its ring as ``LinearRing/coordinates``, the path QGC's KML loader
        reads (``Polygon/outerBoundaryIs/LinearRing/coordinates``). Coordinates are ``lon,lat[,alt]``
        tuples separated by whitespace. The region is 2-D, but the origin's altitude comes from the
        file where it says one: KML's ``alt`` is above sea level only under
        ``<altitudeMode>absolute</altitudeMode>`` (its default, ``clampToGround``, ignores it), so the
        first polygon's first vertex gives the origin's altitude (the survey's home,
        ``plannedHomePosition``) when that polygon is ``absolute`` and the vertex has an ``alt``.

        Parameters
        ----------
        text : str or bytes
            The KML document.
        origin : (lat, lon) or (lat, lon, alt), optional
            ENU origin; default the first vertex of the first exterior ring, at its ``absolute``
            altitude as above, else at altitude 0.
        """
        if not isinstance(text, (str, bytes)):
            raise InvalidInputError(f"KML must be given as text (str or bytes), got {type(text).__name__}")
        try:
            root = ET.fromstring(text)
        except (ET.ParseError, UnicodeError) as exc:  # UnicodeError: text that is not valid Unicode
            raise InvalidInputError(f"cannot parse KML: {exc}") from None

        def local(tag: object) -> str:
            return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""  # comments have no str tag

        def only_child(parent: ET.Element, name: str, path: str) -> ET.Element:
            found = [c for c in parent if local(c.tag) == name]
            if len(found) != 1:
                raise InvalidInputError(
                    f"KML {path} needs exactly one <{name}>, found {len(found)} (QGC reads "
                    "Polygon/outerBoundaryIs/LinearRing/coordinates)"
                )
            return found[0]

        def ring_of(boundary: ET.Element) -> np.ndarray:
            path = f"Polygon/{local(boundary.tag)}"
            ring = only_child(boundary, "LinearRing", path)
            coords = only_child(ring, "coordinates", f"{path}/LinearRing")
            tuples = (coords.text or "").split()
            try:
                pts = [[float(v) for v in t.split(",")[:2]] for t in tuples]
            except ValueError as exc:
                raise InvalidInputError(f"bad KML coordinates: {exc}") from exc
            if any(len(p) != 2 for p in pts):
                raise InvalidInputError("KML coordinates need lon,lat[,alt] tuples")
            return _as_ring(pts, "KML ring")[:, ::-1].copy()

        def first_altitude(boundary: ET.Element) -> float | None:
            """The ``alt`` of the boundary's first coordinate tuple (after ring_of checked it)."""
            ring = only_child(boundary, "LinearRing", "Polygon/outerBoundaryIs")
            coords = only_child(ring, "coordinates", "Polygon/outerBoundaryIs/LinearRing")
            first = (coords.text or "").split()[0].split(",")
            if len(first) < 3:
                return None
            try:
                alt = float(first[2])
            except ValueError as exc:
                raise InvalidInputError(f"bad KML altitude: {exc}") from exc
            if not np.isfinite(alt):
                raise InvalidInputError(f"KML altitude must be finite, got {show(first[2])}")
            return alt

        polygons: list[tuple[np.ndarray, list[np.ndarray]]] = []
        home_alt: float | None = None
        for poly in root.iter():
            if local(poly.tag) != "Polygon":
                continue
            outer = [c for c in poly if local(c.tag) == "outerBoundaryIs"]
            if len(outer) != 1:
                raise InvalidInputError("a KML Polygon needs exactly one outerBoundaryIs")
            inner = [ring_of(c) for c in poly if local(c.tag) == "innerBoundaryIs"]
            polygons.append((ring_of(outer[0]), inner))
            modes = [(c.text or "").strip() for c in poly if local(c.tag) == "altitudeMode"]
            if len(polygons) == 1 and modes == ["absolute"]:
                home_alt = first_altitude(outer[0])
        if not polygons:
            raise InvalidInputError("no <Polygon> in the KML")
        if origin is None and home_alt is not None:
            first = polygons[0][0][0]
            origin = (float(first[0]), float(first[1]), home_alt)
        geom, o = _geodetic_polygons(polygons, origin, "KML")
        return cls(geom, o)

    @classmethod
    def from_qgc_plan(cls, data: dict | str, origin: Sequence[float] | None = None) -> Region:
        """A region from a QGC ``.plan``: the ``polygon`` (``[lat, lon]`` pairs) of its first survey.

        The first item of ``mission.items`` with ``complexItemType == "survey"`` is used.

        Parameters
        ----------
        data : dict or str
            The plan object or its JSON text.
        origin : (lat, lon) or (lat, lon, alt), optional
            ENU origin; default the plan's ``plannedHomePosition``, else the first polygon vertex.
        """
        obj = json_object(data, "QGC plan")
        items = obj.get("mission", {}).get("items") if isinstance(obj.get("mission"), dict) else None
        if not isinstance(items, list):
            raise InvalidInputError("QGC plan has no mission.items list")
        for item in items:
            if isinstance(item, dict) and item.get("complexItemType") == "survey":
                ring = _as_ring(item.get("polygon"), "QGC survey polygon")
                home = obj["mission"].get("plannedHomePosition")
                if origin is None and isinstance(home, list) and len(home) == 3:
                    origin = home  # keep the plan's own home as the ENU origin
                geom, o = _geodetic_polygons([(ring, [])], origin, "QGC survey polygon")
                return cls(geom, o)
        raise InvalidInputError('QGC plan has no item with complexItemType "survey"')
