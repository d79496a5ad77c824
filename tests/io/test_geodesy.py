"""ENU <-> geodetic in the mission writers and readers, far from the origin (issue 13).

The frame (``tofly.io.geodesy``): ``x, y`` are the ENU east/north (``pymap3d.geodetic2enu``) of the
waypoint's geodetic position at height ``origin_alt + z``. The writers used to invert this by a
fixed-point iteration that missed by 70 m at 3,000 km and by 3,700 km at 10,000 km. These tests check
the written latitudes and longitudes against pymap3d directly and against a closed form, and that
what cannot be represented (beyond 60° of arc, or east/north beyond the Earth's radius) is refused.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pymap3d
import pytest
from pymap3d.lox import meridian_arc
from pymap3d.vincenty import vdist, vreckon
from tofly.errors import InvalidInputError
from tofly.io import SurveySpec, read_qgc_plan, read_wpl, write_qgc_plan, write_wpl
from tofly.survey import Camera, Region
from tofly.survey.regions import MAX_ARC_DEG

ORIGIN = (47.397742, 8.545594, 488.0)
#: The writers check every written position by reading it back to this bound (io.geodesy._ROUND_TRIP_TOL);
#: they reach about 2e-9 m, the float64 rounding of ECEF coordinates of 6.4e6 m being about 1e-9 m.
#: The old writer's error at 3,000 km was 70 m, ten orders of magnitude above.
TOL_M = 1e-7
#: WGS-84, written out: the closed form below does not use pymap3d.
A, F = 6378137.0, 1.0 / 298.257223563
E2 = F * (2.0 - F)


def _wpl_latlon(text: str) -> np.ndarray:
    """(lat, lon) of the waypoints of a WPL text, parsed here (not by tofly)."""
    rows = [line.split("\t") for line in text.splitlines()[2:]]
    return np.array([[float(r[8]), float(r[9])] for r in rows])


def _plan_latlon(plan: dict) -> np.ndarray:
    return np.array([item["params"][4:6] for item in plan["mission"]["items"]])


def _ring(d: float, z: float) -> np.ndarray:
    """Eight waypoints ``d`` metres from the origin in eight directions, at height ``z``."""
    b = np.radians(np.arange(0.0, 360.0, 45.0) + 10.0)
    return np.column_stack([d * np.sin(b), d * np.cos(b), np.full(b.size, z)])


@pytest.mark.parametrize("d", [1e3, 1e5, 1e6, 3e6, 5e6])
@pytest.mark.parametrize("z", [-400.0, 50.0, 30_000.0])
def test_written_positions_are_pymap3d_exact_far_away(d, z):
    wp = _ring(d, z)
    text = write_wpl(None, wp, ORIGIN)
    plan = write_qgc_plan(None, wp, ORIGIN, cruise_speed=5.0)
    for latlon in (_wpl_latlon(text), _plan_latlon(plan)):
        e, n, _ = pymap3d.geodetic2enu(latlon[:, 0], latlon[:, 1], ORIGIN[2] + wp[:, 2], *ORIGIN)
        np.testing.assert_allclose(np.column_stack([e, n]), wp[:, :2], rtol=0, atol=TOL_M)
    # And they read back to the same waypoints (z is stored as given: exact).
    for enu, origin in (read_wpl(text), read_qgc_plan(plan), read_qgc_plan(json.dumps(plan))):
        assert origin == ORIGIN
        np.testing.assert_allclose(enu, wp, rtol=0, atol=TOL_M)


def _meridian_north(lat0: float, h0: float, lat: float, h: float) -> float:
    """ENU north of the point (lat, lon0, h) about (lat0, lon0, h0): closed form in the meridian plane."""

    def pz(phi: float, height: float) -> tuple[float, float]:
        s, c = math.sin(math.radians(phi)), math.cos(math.radians(phi))
        n = A / math.sqrt(1.0 - E2 * s * s)
        return (n + height) * c, (n * (1.0 - E2) + height) * s

    (p0, z0), (p1, z1) = pz(lat0, h0), pz(lat, h)
    s0, c0 = math.sin(math.radians(lat0)), math.cos(math.radians(lat0))
    return -s0 * (p1 - p0) + c0 * (z1 - z0)


@pytest.mark.parametrize(("lat0", "lat"), [(10.0, 37.0), (-20.0, 30.0), (50.0, 23.0)])
def test_due_north_on_the_meridian_against_a_closed_form(lat0, lat):
    origin, z = (lat0, 8.0, 100.0), 50.0
    north = _meridian_north(lat0, origin[2], lat, origin[2] + z)
    assert abs(north) > 2.5e6  # 27° to 50° of arc: 3,000 to 5,500 km
    got = _wpl_latlon(write_wpl(None, [[0.0, north, z]], origin))[0]
    # The written point is the closed-form one: compare their ECEF positions, in metres.
    ecef = np.array(pymap3d.geodetic2ecef(got[0], got[1], origin[2] + z))
    want = np.array(pymap3d.geodetic2ecef(lat, 8.0, origin[2] + z))
    assert np.linalg.norm(ecef - want) <= TOL_M
    # Due north: on the origin's meridian, to 1e-12° (0.1 µm); the latitude to TOL_M (~1e-12°).
    assert abs(got[1] - 8.0) <= 1e-12
    assert abs(got[0] - lat) <= TOL_M / 110_000.0
    # The surface distance along the meridian, two ways: Vincenty's inverse (pymap3d's vdist, accurate
    # to about 0.1 mm) from the written point, and the meridian arc (a series) from the closed form.
    dist, _az = vdist(lat0, 8.0, got[0], got[1])
    assert float(dist) == pytest.approx(meridian_arc(lat0, lat), abs=1e-3)


def test_ten_thousand_km_is_refused_not_written_wrong(tmp_path):
    # No point at the origin's height has east or north 10,000 km: that is beyond the Earth's radius.
    for wp in ([[1e7, 0.0, 50.0]], [[0.0, 1e7, 50.0]], [[-7.1e6, 7.1e6, 50.0]]):
        for write in (lambda p, w=wp: write_wpl(p, w, ORIGIN),
                      lambda p, w=wp: write_qgc_plan(p, w, ORIGIN, cruise_speed=5.0)):
            with pytest.raises(InvalidInputError, match="too far from the origin"):
                write(tmp_path / "m")
    assert list(tmp_path.iterdir()) == []
    # A point 10,000 km away on the surface (about 90° of arc) is refused when read, too: its
    # east/north are shared with a point on the near side, so they cannot be written back.
    lat, lon = vreckon(ORIGIN[0], ORIGIN[1], 1e7, 90.0)
    text = (f"QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t{ORIGIN[0]}\t{ORIGIN[1]}\t{ORIGIN[2]}\t1\n"
            f"1\t0\t3\t16\t0\t0\t0\t0\t{float(lat)!r}\t{float(lon)!r}\t50\t1\n")
    with pytest.raises(InvalidInputError, match="of arc from the origin"):
        read_wpl(text)


def _wpl(origin: tuple[float, float, float], lat: float, lon: float) -> str:
    return (f"QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t{origin[0]}\t{origin[1]}\t{origin[2]}\t1\n"
            f"1\t0\t3\t16\t0\t0\t0\t0\t{lat!r}\t{lon!r}\t50\t1\n")


@pytest.mark.parametrize(("origin", "point"), [
    ((0.0, 0.0, 0.0), lambda arc: (0.0, arc)),  # along the equator: the arc is the longitude difference
    ((-25.0, 8.0, 0.0), lambda arc: (-25.0 + arc, 8.0)),  # along a meridian: the latitude difference
])
def test_the_limit_is_the_angle_between_the_verticals(origin, point):
    assert MAX_ARC_DEG == 60.0
    inside, outside = point(MAX_ARC_DEG - 0.1), point(MAX_ARC_DEG + 0.1)
    enu, _ = read_wpl(_wpl(origin, *inside))
    back = _wpl_latlon(write_wpl(None, enu, origin))[0]
    # Round trip of the latitude/longitude at 59.9° of arc, 6,600 km: TOL_M in ENU is TOL_M / cos(59.9°)
    # on the ground, 2e-7 m or 2e-12°; 1e-11° (1.1 µm) leaves a margin of 5.
    np.testing.assert_allclose(back, inside, rtol=0, atol=1e-11)
    with pytest.raises(InvalidInputError, match="of arc from the origin"):
        read_wpl(_wpl(origin, *outside))
    e, n, _ = pymap3d.geodetic2enu(*outside, origin[2] + 50.0, *origin)
    with pytest.raises(InvalidInputError, match="too far from the origin"):
        write_wpl(None, [[float(e), float(n), 50.0]], origin)


def test_regions_and_survey_polygons_share_the_limit():
    far = {"type": "Polygon", "coordinates": [[[0.0, 0.0], [61.0, 0.0], [61.0, 1.0], [0.0, 1.0], [0.0, 0.0]]]}
    with pytest.raises(InvalidInputError, match="of arc from the origin"):
        Region.from_geojson(far)
    near = dict(far, coordinates=[[[0.0, 0.0], [59.0, 0.0], [59.0, 1.0], [0.0, 1.0], [0.0, 0.0]]])
    region = Region.from_geojson(near)
    # The polygon written into a .plan reads back as the same region, 6,500 km wide.
    poly = np.asarray(region.geometry.exterior.coords)[:-1]
    cam = Camera(23.2, 15.4, 5456, 3632, 16.0)
    spec = SurveySpec(poly, cam, 100.0, 70.0, 70.0, 0.0, 0)
    plan = write_qgc_plan(None, [[0.0, 0.0, 100.0]], region.origin, cruise_speed=5.0, survey=spec)
    back = np.asarray(Region.from_qgc_plan(plan, origin=region.origin).geometry.exterior.coords)[:-1]
    np.testing.assert_allclose(back, poly, rtol=0, atol=TOL_M)
    with pytest.raises(InvalidInputError, match="survey polygon vertex"):
        wide = SurveySpec(poly * [1.2, 1.0], cam, 100.0, 70.0, 70.0, 0.0, 0)
        write_qgc_plan(None, [[0.0, 0.0, 100.0]], region.origin, cruise_speed=5.0, survey=wide)
