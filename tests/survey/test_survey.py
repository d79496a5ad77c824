"""Survey planning: camera geometry (QGC CameraCalc), regions and the lawnmower pattern."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
import shapely
from shapely import affinity
from shapely.geometry import Polygon, box
from tofly import ToflyError
from tofly.errors import InvalidInputError
from tofly.survey import Camera, Region, blur_speed_cap, lawnmower, trigger_speed_cap

QX1 = Camera(23.2, 15.4, 5456, 3632, 16.0, name="Sony ILCE-QX1")


# ------------------------------------------------------------------------------------------ camera
def test_golden_vector_qgc():
    d = QX1.distance_for_gsd(25.0)
    assert d == pytest.approx(940.6896551724138, rel=1e-9)
    assert QX1.lane_spacing(d, 70.0) == pytest.approx(409.2, rel=1e-9)
    assert QX1.trigger_distance(d, 70.0) == pytest.approx(272.4, rel=1e-9)
    assert QX1.gsd_cm_per_px(d) == pytest.approx(25.0, rel=1e-12)
    side, frontal = QX1.footprint(d)
    assert side == pytest.approx(5456 * 0.25, rel=1e-12)
    assert frontal == pytest.approx(3632 * 0.25, rel=1e-12)


def test_portrait_swaps_footprint():
    portrait = Camera(23.2, 15.4, 5456, 3632, 16.0, landscape=False)
    d = 100.0
    g = portrait.gsd_cm_per_px(d)
    # QGC: GSD from the sensor and image widths in either orientation; only the footprint swaps.
    assert g == pytest.approx(d * 23.2 * 100 / (5456 * 16.0), rel=1e-12)
    assert portrait.footprint(d) == pytest.approx((3632 * g / 100, 5456 * g / 100), rel=1e-12)
    assert portrait.distance_for_gsd(g) == pytest.approx(d, rel=1e-12)


@pytest.mark.parametrize("overlap", [100.0, 120.0, -1.0, -1e-9, math.nan, math.inf])
def test_overlap_out_of_range(overlap):
    with pytest.raises(InvalidInputError, match=r"\[0, 100\)"):
        QX1.lane_spacing(100.0, overlap)
    with pytest.raises(InvalidInputError, match=r"\[0, 100\)"):
        QX1.trigger_distance(100.0, overlap)


def test_overlap_edges_accepted():
    side, frontal = QX1.footprint(100.0)
    assert QX1.lane_spacing(100.0, 0.0) == pytest.approx(side)
    assert QX1.trigger_distance(100.0, 85.0) == pytest.approx(0.15 * frontal)
    assert QX1.lane_spacing(100.0, 99.9) == pytest.approx(side * 0.001)


@pytest.mark.parametrize("bad", [0.0, -5.0, math.nan, math.inf])
def test_non_positive_distance_or_gsd(bad):
    with pytest.raises(InvalidInputError):
        QX1.gsd_cm_per_px(bad)
    with pytest.raises(InvalidInputError):
        QX1.distance_for_gsd(bad)
    with pytest.raises(InvalidInputError):
        QX1.footprint(bad)
    with pytest.raises(InvalidInputError):
        QX1.lane_spacing(bad, 70.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"sensor_width_mm": 0.0},
        {"sensor_height_mm": -1.0},
        {"focal_length_mm": math.nan},
        {"image_width_px": 0},
        {"image_height_px": 10.5},
        {"min_trigger_interval_s": -0.1},
    ],
)
def test_bad_camera(kwargs):
    args = {
        "sensor_width_mm": 23.2,
        "sensor_height_mm": 15.4,
        "image_width_px": 5456,
        "image_height_px": 3632,
        "focal_length_mm": 16.0,
    }
    args.update(kwargs)
    with pytest.raises(InvalidInputError):
        Camera(**args)


def test_camera_is_frozen_with_defaults():
    assert QX1.landscape is True and QX1.min_trigger_interval_s == 0.0
    with pytest.raises(AttributeError):
        QX1.focal_length_mm = 20.0  # type: ignore[misc]


def test_speed_caps():
    assert blur_speed_cap(2.0, 1e-3, 1.0) == pytest.approx(20.0, rel=1e-12)
    assert blur_speed_cap(2.0, 1e-3, 0.5) == pytest.approx(10.0, rel=1e-12)
    assert trigger_speed_cap(272.4, 2.0) == pytest.approx(136.2, rel=1e-12)
    assert trigger_speed_cap(272.4, 0.0) == math.inf
    cam = Camera(23.2, 15.4, 5456, 3632, 16.0, min_trigger_interval_s=1.5)
    assert cam.trigger_speed_cap(30.0) == pytest.approx(20.0)
    assert QX1.trigger_speed_cap(30.0) == math.inf
    with pytest.raises(InvalidInputError):
        blur_speed_cap(2.0, 0.0)
    with pytest.raises(InvalidInputError):
        trigger_speed_cap(0.0, 1.0)
    with pytest.raises(InvalidInputError):
        trigger_speed_cap(10.0, -1.0)


# ----------------------------------------------------------------------------------------- regions
LATLON = [(47.3977, 8.5456), (47.3977, 8.5500), (47.4010, 8.5500), (47.4010, 8.5456)]


def _geojson(latlon=LATLON, holes=()):
    rings = [[[lon, lat] for lat, lon in ring] for ring in (latlon, *holes)]
    for ring in rings:
        ring.append(ring[0])  # GeoJSON rings are closed
    return {"type": "Polygon", "coordinates": rings}


def _plan(latlon=LATLON):
    return {
        "fileType": "Plan",
        "version": 1,
        "mission": {
            "version": 2,
            "items": [
                {"type": "SimpleItem", "command": 16, "params": [0, 0, 0, None, 47.0, 8.0, 50]},
                {
                    "type": "ComplexItem",
                    "complexItemType": "survey",
                    "version": 5,
                    "polygon": [[lat, lon] for lat, lon in latlon],
                },
            ],
        },
    }


def _kml(latlon=LATLON, holes=()):
    def coords(ring):
        return " ".join(f"{lon},{lat},0" for lat, lon in [*ring, ring[0]])

    inner = "".join(
        f"<innerBoundaryIs><LinearRing><coordinates>{coords(h)}</coordinates></LinearRing></innerBoundaryIs>"
        for h in holes
    )
    return (
        '<?xml version="1.0" encoding="UTF-8"?><kml xmlns="http://www.opengis.net/kml/2.2"><Document>'
        "<Placemark><Polygon><outerBoundaryIs><LinearRing><coordinates>"
        f"{coords(latlon)}</coordinates></LinearRing></outerBoundaryIs>{inner}</Polygon></Placemark>"
        "</Document></kml>"
    )


def _coords(region):
    return np.asarray(region.geometry.exterior.coords)


def test_from_enu_with_hole():
    r = Region.from_enu([(0, 0), (10, 0), (10, 10), (0, 10)], holes=[[(4, 4), (6, 4), (6, 6), (4, 6)]])
    assert r.area == pytest.approx(96.0)
    assert r.bounds == (0.0, 0.0, 10.0, 10.0)
    assert r.origin is None


def test_geojson_and_plan_give_same_enu_polygon():
    from_geojson = Region.from_geojson(_geojson())
    from_plan = Region.from_qgc_plan(_plan())
    from_kml = Region.from_kml(_kml())
    a = _coords(from_geojson)[:4]
    np.testing.assert_allclose(_coords(from_plan)[:4], a, rtol=0, atol=1e-6)
    np.testing.assert_allclose(_coords(from_kml)[:4], a, rtol=0, atol=1e-6)
    assert from_geojson.origin == from_plan.origin == (47.3977, 8.5456, 0.0)
    # Default origin = first vertex; the second vertex is due east, the fourth due north.
    np.testing.assert_allclose(a[0], [0.0, 0.0], atol=1e-9)
    assert a[1][0] == pytest.approx(0.0044 * 111_320 * math.cos(math.radians(47.3977)), rel=5e-3)
    assert abs(a[1][1]) < 0.01
    assert a[3][1] == pytest.approx(0.0033 * 111_200, rel=5e-3)
    assert abs(a[3][0]) < 1e-6
    # Strings are accepted too.
    same = Region.from_geojson(json.dumps({"type": "Feature", "geometry": _geojson()}))
    np.testing.assert_allclose(_coords(same)[:4], a, atol=1e-9)
    same = Region.from_qgc_plan(json.dumps(_plan()))
    np.testing.assert_allclose(_coords(same)[:4], a, atol=1e-9)


def test_explicit_origin():
    r = Region.from_qgc_plan(_plan(), origin=(47.3970, 8.5456, 400.0))
    assert r.origin == (47.3970, 8.5456, 400.0)
    first = _coords(r)[0]
    assert first[0] == pytest.approx(0.0, abs=1e-6)
    assert first[1] == pytest.approx(0.0007 * 111_200, rel=5e-3)


def test_holes_and_multipolygon():
    hole = [(47.3990, 8.5470), (47.3990, 8.5480), (47.4000, 8.5480), (47.4000, 8.5470)]
    full = Region.from_geojson(_geojson())
    holed = Region.from_geojson(_geojson(holes=[hole]))
    holed_kml = Region.from_kml(_kml(holes=[hole]))
    assert len(holed.geometry.interiors) == 1
    assert holed.area < full.area
    assert holed_kml.area == pytest.approx(holed.area, rel=1e-9)
    east = [(lat, lon + 0.01) for lat, lon in LATLON]
    multi = {
        "type": "MultiPolygon",
        "coordinates": [_geojson()["coordinates"], _geojson(east)["coordinates"]],
    }
    collection = {"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": multi}]}
    r = Region.from_geojson(collection)
    assert r.geometry.geom_type == "MultiPolygon"
    assert r.area == pytest.approx(2 * full.area, rel=1e-3)


def test_invalid_polygons():
    with pytest.raises(InvalidInputError, match="Self-intersection"):
        Region.from_enu([(0, 0), (1, 1), (1, 0), (0, 1)])  # bow tie
    with pytest.raises(InvalidInputError):
        Region.from_enu([(0, 0), (1, 0), (2, 0)])  # zero area
    with pytest.raises(InvalidInputError):
        Region.from_enu([(0, 0), (1, 0)])
    with pytest.raises(InvalidInputError):
        Region.from_enu([(0, 0), (1, 0), (math.nan, 1)])
    with pytest.raises(InvalidInputError):
        Region(Polygon())
    with pytest.raises(InvalidInputError):
        Region(box(0, 0, 1, 1).boundary)  # type: ignore[arg-type]
    with pytest.raises(ValueError):  # InvalidInputError is a ValueError and a ToflyError
        Region.from_enu([(0, 0), (1, 1), (1, 0), (0, 1)])
    with pytest.raises(ToflyError):
        Region.from_enu([(0, 0), (1, 1), (1, 0), (0, 1)])


def test_latlon_range_checked_in_both_orders():
    bad = [(95.0, 8.0), (95.0, 8.1), (95.1, 8.1)]
    with pytest.raises(InvalidInputError, match="latitude"):
        Region.from_geojson(_geojson(bad))
    with pytest.raises(InvalidInputError, match="latitude"):
        Region.from_qgc_plan(_plan(bad))
    with pytest.raises(InvalidInputError, match="latitude"):
        Region.from_kml(_kml(bad))
    bad = [(10.0, 181.0), (10.0, 181.1), (10.1, 181.1)]
    with pytest.raises(InvalidInputError, match="longitude"):
        Region.from_geojson(_geojson(bad))
    with pytest.raises(InvalidInputError, match="longitude"):
        Region.from_qgc_plan(_plan(bad))
    with pytest.raises(InvalidInputError, match="latitude"):
        Region.from_qgc_plan(_plan(), origin=(91.0, 0.0, 0.0))


def test_malformed_files():
    with pytest.raises(InvalidInputError):
        Region.from_geojson("{not json")
    with pytest.raises(InvalidInputError):
        Region.from_geojson({"type": "LineString", "coordinates": [[0, 0], [1, 1]]})
    with pytest.raises(InvalidInputError):
        Region.from_geojson({"type": "FeatureCollection", "features": []})
    plan = _plan()
    plan["mission"]["items"] = plan["mission"]["items"][:1]
    with pytest.raises(InvalidInputError, match="survey"):
        Region.from_qgc_plan(plan)
    with pytest.raises(InvalidInputError):
        Region.from_kml("<kml><Document/></kml>")
    with pytest.raises(InvalidInputError):
        Region.from_kml("<kml><Polygon>")
    with pytest.raises(InvalidInputError):
        Region.from_kml(_kml().replace("8.5456,47.3977,0", "8.5456;47.3977"))


def _inner_kml(body: str) -> str:
    return f"<kml><Placemark><Polygon>{body}</Polygon></Placemark></kml>"


RING = "8.5456,47.3977 8.5500,47.3977 8.5500,47.4010 8.5456,47.3977"


@pytest.mark.parametrize(
    ("body", "missing"),
    [
        # The coordinates straight under the boundary, with no LinearRing: QGC refuses this.
        (f"<outerBoundaryIs><coordinates>{RING}</coordinates></outerBoundaryIs>", "LinearRing"),
        # Nested somewhere else inside the boundary (the old reader searched every descendant).
        (f"<outerBoundaryIs><LinearRing><x><coordinates>{RING}</coordinates></x></LinearRing>"
         "</outerBoundaryIs>", "coordinates"),
        ("<outerBoundaryIs><LinearRing/></outerBoundaryIs>", "coordinates"),
        (f"<outerBoundaryIs><LinearRing><coordinates>{RING}</coordinates></LinearRing><LinearRing>"
         f"<coordinates>{RING}</coordinates></LinearRing></outerBoundaryIs>", "LinearRing"),
        (f"<outerBoundaryIs><LinearRing><coordinates>{RING}</coordinates></LinearRing></outerBoundaryIs>"
         f"<innerBoundaryIs><coordinates>{RING}</coordinates></innerBoundaryIs>", "LinearRing"),
        (f"<LinearRing><coordinates>{RING}</coordinates></LinearRing>", "outerBoundaryIs"),
    ],
)
def test_kml_needs_the_path_qgc_reads(body, missing):
    with pytest.raises(InvalidInputError, match=missing):
        Region.from_kml(_inner_kml(body))


def test_kml_accepts_text_and_bytes_only():
    ok = _inner_kml(f"<outerBoundaryIs><LinearRing><coordinates>{RING}</coordinates></LinearRing>"
                    "</outerBoundaryIs>")
    assert Region.from_kml(ok).area == pytest.approx(Region.from_kml(ok.encode()).area, rel=0)
    for bad in (None, 12, ["<kml/>"]):
        with pytest.raises(InvalidInputError, match="KML"):
            Region.from_kml(bad)  # type: ignore[arg-type]


def _square(lat: float, lon: float, d: float = 0.002) -> list[list[float]]:
    return [[lon, lat], [lon + d, lat], [lon + d, lat + d], [lon, lat + d], [lon, lat]]


def _features(*rings: list[list[float]]) -> dict:
    return {"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [r]}} for r in rings]}


def test_overlapping_features_are_called_overlapping():
    with pytest.raises(InvalidInputError, match="polygons 1 and 2 .* overlap") as info:
        Region.from_geojson(_features(_square(47.0, 8.0), _square(47.001, 8.001)))
    assert "Self-intersection" not in str(info.value)
    with pytest.raises(InvalidInputError, match="polygons 2 and 3 .* share an edge"):
        Region.from_geojson(_features(_square(47.0, 8.0), _square(47.01, 8.0), _square(47.01, 8.002)))
    with pytest.raises(InvalidInputError, match="overlap"):  # one inside the other
        Region.from_geojson(_features(_square(47.0, 8.0), _square(47.0005, 8.0005, 0.0005)))
    # Touching at a corner is a valid MultiPolygon.
    r = Region.from_geojson(_features(_square(47.0, 8.0), _square(47.002, 8.002)))
    assert r.geometry.geom_type == "MultiPolygon"
    kml = "<kml>" + "".join(_inner_kml(
        "<outerBoundaryIs><LinearRing><coordinates>" + " ".join(f"{a},{b}" for a, b in sq)
        + "</coordinates></LinearRing></outerBoundaryIs>")[5:-6] for sq in (_square(47.0, 8.0),
                                                                          _square(47.001, 8.001))) + "</kml>"
    with pytest.raises(InvalidInputError, match="KML: polygons 1 and 2 .* overlap"):
        Region.from_kml(kml)


def test_invalid_polygon_message_has_short_numbers():
    with pytest.raises(InvalidInputError, match="Self-intersection") as info:
        Region.from_enu([(0.123456789, 0), (1.7777777777, 1.33333333), (1, 0), (0, 1)])
    # shapely says e.g. "Self-intersection[0.60881542290848 0.39118457709152]"; six digits are shown.
    numbers = re.findall(r"\d+\.\d+", str(info.value))
    assert numbers and all(len(n.replace(".", "").lstrip("0")) <= 6 for n in numbers)


@pytest.mark.parametrize(
    "text",
    [
        "[" * 100_000 + "]" * 100_000,  # RecursionError in json.loads
        json.dumps(_geojson()).replace("8.5456", "1" + "0" * 400, 1),  # 10**400: OverflowError in float()
        json.dumps(_geojson()).replace("8.5456", "7" * 5000, 1),  # beyond int()'s 4300 digits: ValueError
    ],
)
def test_hostile_json_is_invalid_input(text):
    with pytest.raises(InvalidInputError) as info:
        Region.from_geojson(text)
    assert len(str(info.value)) < 300
    with pytest.raises(InvalidInputError):
        Region.from_qgc_plan(text)


def test_huge_integers_from_python_are_invalid_input():
    geo = _geojson()
    geo["coordinates"][0][1][0] = 10**400
    with pytest.raises(InvalidInputError, match="float range"):
        Region.from_geojson(geo)
    plan = _plan()
    plan["mission"]["items"][1]["polygon"][0][0] = -(10**400)
    with pytest.raises(InvalidInputError, match="float range"):
        Region.from_qgc_plan(plan)
    with pytest.raises(InvalidInputError, match="origin") as info:
        Region.from_geojson(_geojson(), origin=(10**400, 8.0, 0.0))
    assert not re.search(r"\d{18}", str(info.value))  # not printed digit by digit


# ---------------------------------------------------------------------------------------- patterns
RECT = Region.from_enu([(0, 0), (100, 0), (100, 60), (0, 60)])


def test_rectangle_grid():
    pts = lawnmower(RECT, lane_spacing=20.0, trigger_distance=15.0, altitude=50.0)
    assert pts.shape == (25, 3)  # 5 lanes of 5 shots (0, 15, 30, 45, 60)
    np.testing.assert_allclose(pts[:, 2], 50.0)
    lanes = pts[:, 0].reshape(5, 5)
    np.testing.assert_allclose(lanes, np.array([10, 30, 50, 70, 90])[:, None] * np.ones(5), atol=1e-9)
    ys = pts[:, 1].reshape(5, 5)
    up = np.array([0, 15, 30, 45, 60.0])
    np.testing.assert_allclose(ys, np.array([up, up[::-1], up, up[::-1], up]), atol=1e-9)  # zig-zag
    # Not an exact multiple: spacing <= trigger distance, both ends included.
    pts = lawnmower(RECT, lane_spacing=30.0, trigger_distance=25.0, altitude=10.0)
    assert pts.shape == (4 * 4, 3)  # ceil(100/30) = 4 lanes, ceil(60/25) + 1 = 4 shots
    assert np.max(np.linalg.norm(np.diff(pts[:4, :2], axis=0), axis=1)) <= 25.0
    assert pts[0, 1] == pytest.approx(0.0) and pts[3, 1] == pytest.approx(60.0)


@pytest.mark.parametrize("entry, start", [(0, (10, 0)), (1, (10, 60)), (2, (90, 0)), (3, (90, 60))])
def test_entry_corners(entry, start):
    pts = lawnmower(RECT, 20.0, 15.0, 50.0, entry=entry)
    assert pts.shape == (25, 3)
    np.testing.assert_allclose(pts[0, :2], start, atol=1e-9)
    # The second lane is flown the other way.
    assert np.sign(pts[9, 1] - pts[5, 1]) == -np.sign(pts[4, 1] - pts[0, 1])


def _footprints(points, side, frontal, angle_deg):
    """Image footprints: side across the transects, frontal along them, centred at each point."""
    th = math.radians(angle_deg)
    c, s = math.cos(th), math.sin(th)
    d = np.array([s, c])  # along the transects
    e = np.array([c, -s])  # across
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * 0.5
    rects = []
    for p in points[:, :2]:
        ring = [p + a * side * e + b * frontal * d for a, b in corners]
        rects.append(Polygon(ring))
    return shapely.union_all(rects)


L_SHAPE = Region.from_enu([(0, 0), (300, 0), (300, 100), (100, 100), (100, 250), (0, 250)])
HOLED = Region.from_enu(
    [(0, 0), (300, 0), (300, 300), (0, 300)], holes=[[(100, 120), (200, 120), (200, 180), (100, 180)]]
)


@pytest.mark.parametrize("region", [L_SHAPE, HOLED], ids=["L", "hole"])
@pytest.mark.parametrize("angle", [0.0, 30.0, -75.0, 90.0])
def test_coverage(region, angle):
    distance = QX1.distance_for_gsd(1.0)  # 37.6 m, footprint 54.6 m x 36.3 m
    side, frontal = QX1.footprint(distance)
    spacing, trigger = QX1.lane_spacing(distance, 70.0), QX1.trigger_distance(distance, 70.0)
    pts = lawnmower(region, spacing, trigger, distance, angle_deg=angle, entry=1)
    covered = _footprints(pts, side, frontal, angle)
    # Footprint edges lie exactly on region edges in places (the outer lane strips end on the
    # region's extent, each transect piece ends half a footprint inside an edge it meets square-on),
    # so the rotation's ~1e-13 m round-off can put a boundary point a hair outside: 1e-6 m absorbs it.
    assert covered.buffer(1e-6).contains(region.geometry)
    # The check is not vacuous: footprints narrower than the lane spacing leave gaps between lanes,
    # and footprints shorter than half the trigger distance leave gaps along the transects (shots on a
    # piece longer than the trigger distance are more than half of it apart).
    assert not _footprints(pts, 0.9 * spacing, frontal, angle).buffer(1e-6).contains(region.geometry)
    assert not _footprints(pts, side, 0.45 * trigger, angle).buffer(1e-6).contains(region.geometry)


def test_coverage_random_concave_zero_overlap():
    # Star-shaped (mostly concave) polygons, random grid angles and entries, footprints exactly
    # lane_spacing x trigger_distance (0 % overlap): the tightest case the construction guarantees.
    rng = np.random.default_rng(7)
    checked = 0
    while checked < 20:
        n = int(rng.integers(5, 12))
        ang = np.sort(rng.uniform(0, 2 * np.pi, n))
        rad = rng.uniform(50, 200, n)
        try:
            region = Region.from_enu(np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]))
        except InvalidInputError:
            continue  # the rare self-intersecting draw
        checked += 1
        angle, spacing, trigger = rng.uniform(-180, 180), rng.uniform(10, 40), rng.uniform(5, 30)
        pts = lawnmower(region, spacing, trigger, 10.0, angle_deg=angle, entry=int(rng.integers(4)))
        assert _footprints(pts, spacing, trigger, angle).buffer(1e-6).contains(region.geometry)


def test_hole_splits_transects():
    pts = lawnmower(HOLED, lane_spacing=20.0, trigger_distance=10.0, altitude=30.0)
    hole = Polygon([(100, 120), (200, 120), (200, 180), (100, 180)])
    inside = [hole.buffer(-11.0).contains(shapely.Point(p[:2])) for p in pts]
    assert not any(inside)  # lanes crossing the hole are flown in two pieces
    # The L's notch is skipped as well: no point beyond the L's arms.
    pts = lawnmower(L_SHAPE, lane_spacing=20.0, trigger_distance=10.0, altitude=30.0)
    assert not np.any((pts[:, 0] > 110) & (pts[:, 1] > 110))


def test_grid_angle_rotates_clockwise():
    square = Region.from_enu([(0, 0), (200, 0), (200, 200), (0, 200)])
    for angle in (30.0, -30.0, 90.0, 135.0):
        pts = lawnmower(square, 25.0, 10.0, 40.0, angle_deg=angle)
        step = pts[1, :2] - pts[0, :2]
        th = math.radians(angle)
        np.testing.assert_allclose(step / np.linalg.norm(step), [math.sin(th), math.cos(th)], atol=1e-9)
    # Rotating the region clockwise by the grid angle rotates the pattern with it.
    base = lawnmower(RECT, 20.0, 15.0, 50.0, angle_deg=0.0)
    for angle in (30.0, 200.0):
        turned = Region(affinity.rotate(RECT.geometry, -angle, origin=(0, 0)))
        pts = lawnmower(turned, 20.0, 15.0, 50.0, angle_deg=angle)
        th = math.radians(angle)
        expected = base[:, :2] @ np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        np.testing.assert_allclose(pts[:, :2], expected, atol=1e-9)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"lane_spacing": 0.0},
        {"lane_spacing": -1.0},
        {"lane_spacing": math.nan},
        {"trigger_distance": 0.0},
        {"trigger_distance": math.inf},
        {"altitude": 0.0},
        {"altitude": -10.0},
        {"angle_deg": math.nan},
        {"entry": 4},
        {"entry": -1},
        {"entry": 1.5},
        {"entry": True},
        {"lane_spacing": 0.01, "trigger_distance": 0.01},  # 6e7 points
    ],
)
def test_lawnmower_bad_input(kwargs):
    args = {"lane_spacing": 20.0, "trigger_distance": 15.0, "altitude": 50.0}
    args.update(kwargs)
    with pytest.raises(InvalidInputError):
        lawnmower(RECT, **args)


def test_lawnmower_needs_region():
    with pytest.raises(InvalidInputError):
        lawnmower(box(0, 0, 10, 10), 1.0, 1.0, 10.0)  # type: ignore[arg-type]
