"""Survey patterns beyond the lawnmower: spiral, orbit, layers and facade."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Point
from tofly.errors import InvalidInputError
from tofly.survey import Region, facade, lawnmower, layers, orbit, spiral

RECT = Region.from_enu([(0, 0), (100, 0), (100, 60), (0, 60)])
L_SHAPE = Region.from_enu([(0, 0), (300, 0), (300, 100), (100, 100), (100, 250), (0, 250)])
HOLED = Region.from_enu(
    [(0, 0), (300, 0), (300, 300), (0, 300)], holes=[[(100, 120), (200, 120), (200, 180), (100, 180)]]
)


def _discs(points: np.ndarray, radius: float) -> shapely.Geometry:
    return shapely.union_all([Point(p[:2]).buffer(radius, quad_segs=32) for p in points])


# ------------------------------------------------------------------------------------------- spiral
@pytest.mark.parametrize("region", [RECT, L_SHAPE, HOLED], ids=["rect", "L", "hole"])
@pytest.mark.parametrize("spacing, trigger", [(20.0, 15.0), (16.4, 10.9), (20.0, 30.0), (25.0, 25.0)])
def test_spiral_coverage(region, spacing, trigger):
    # Footprints are yaw-free discs: along a spiral the heading turns, so the guarantee should not
    # depend on the camera's orientation. A disc of radius hypot(s, max(s, t)) / 2 is what the laps
    # need: half a lane across a lap, half a trigger distance along it, and s/sqrt(2) from a lap's
    # corner shot to a right-angled region corner (all corners here are 90°). A camera whose footprint
    # contains such a disc covers the region at any yaw. 1e-6 m absorbs round-off on tangent edges.
    pts = spiral(region, spacing, trigger, 40.0)
    assert pts.ndim == 2 and pts.shape[1] == 3
    np.testing.assert_allclose(pts[:, 2], 40.0)
    rho = math.hypot(spacing, max(spacing, trigger)) / 2
    assert _discs(pts, rho).buffer(1e-6).contains(region.geometry)
    # Not vacuous: a clearly smaller disc leaves gaps.
    assert not _discs(pts, 0.9 * rho).buffer(1e-6).contains(region.geometry)
    # Every capture point is inside the region, at least a bit off its boundary.
    assert all(region.geometry.contains(Point(p[:2])) for p in pts)


def test_spiral_rectangle_laps():
    # 100 x 60, lanes of 20: laps at 10 m (80 x 40) and 30 m (a degenerate core, flown half-way to it).
    pts = spiral(RECT, 20.0, 15.0, 50.0)
    first = pts[:18]  # the first lap: 80 x 40 m, corners kept, 6 shots per 80 m side and 3 per 40 m side
    dist = np.minimum.reduce(
        [
            np.abs(first[:, 0] - 10),
            np.abs(first[:, 0] - 90),
            np.abs(first[:, 1] - 10),
            np.abs(first[:, 1] - 50),
        ]
    )
    np.testing.assert_allclose(dist, 0.0, atol=1e-9)
    for corner in [(10, 10), (90, 10), (90, 50), (10, 50)]:
        assert np.min(np.hypot(first[:, 0] - corner[0], first[:, 1] - corner[1])) < 1e-9
    # Then the core, strictly inside the first lap.
    core = pts[18:]
    assert len(core) > 0
    assert np.all((core[:, 0] > 10) & (core[:, 0] < 90) & (core[:, 1] > 10) & (core[:, 1] < 50))


def _laps(pts: np.ndarray, step: float) -> list[np.ndarray]:
    """Split the flight at jumps longer than ``step`` (lap changes)."""
    d = np.hypot(*np.diff(pts[:, :2], axis=0).T)
    cuts = np.flatnonzero(d > step + 1e-9) + 1
    return np.split(pts, cuts)


def test_spiral_order_and_spacing():
    spacing, trigger = 20.0, 15.0
    pts = spiral(HOLED, spacing, trigger, 30.0)
    boundary = HOLED.geometry.boundary
    depth = np.array([boundary.distance(Point(p[:2])) for p in pts])
    # Outside-in: the first lap is half a lane inside, later ones deeper.
    np.testing.assert_allclose(depth[:10], spacing / 2, atol=1e-9)
    laps = _laps(pts, trigger)
    assert len(laps) > 3
    starts = [np.min([boundary.distance(Point(p[:2])) for p in lap]) for lap in laps]
    assert starts[0] == pytest.approx(spacing / 2)
    assert max(starts) > 3 * spacing
    # The full laps (half a lane, then 1.5, 2.5 lanes deep, to the polygonal arcs' chord error) come in
    # that order; the thin laps of the areas a full lap does not reach follow their own full lap.
    k = np.array(starts) / spacing - 0.5
    first = [int(np.flatnonzero(np.abs(k - j) < 0.01)[0]) for j in range(3)]
    assert first == sorted(first)
    # Within a ring the shots are at most trigger_distance apart (by construction of _laps), and each
    # ring starts at its point nearest where the previous one ended (the jump from a lap's exterior to
    # the ring around a hole is a transit).
    for a, b in zip(laps[:-1], laps[1:], strict=True):
        gaps = np.hypot(*(b[:, :2] - a[-1, :2]).T)
        assert gaps[0] == pytest.approx(gaps.min(), abs=1e-9)


def test_spiral_closed_laps_not_repeated():
    pts = spiral(RECT, 20.0, 15.0, 50.0)
    assert len(np.unique(np.round(pts[:, :2], 9), axis=0)) == len(pts)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"lane_spacing": 0.0},
        {"lane_spacing": -5.0},
        {"lane_spacing": math.nan},
        {"trigger_distance": 0.0},
        {"trigger_distance": math.inf},
        {"altitude": 0.0},
        {"altitude": math.nan},
        {"lane_spacing": 0.01, "trigger_distance": 0.01},
    ],
)
def test_spiral_bad_input(kwargs):
    args = {"lane_spacing": 20.0, "trigger_distance": 15.0, "altitude": 50.0}
    args.update(kwargs)
    with pytest.raises(InvalidInputError):
        spiral(RECT, **args)
    with pytest.raises(InvalidInputError):
        spiral(RECT.geometry, 20.0, 15.0, 50.0)  # type: ignore[arg-type]


# -------------------------------------------------------------------------------------------- orbit
def test_orbit_geometry():
    center = (12.0, -7.5)
    pts = orbit(center, 50.0, 30.0, trigger_distance=10.0)
    n = math.ceil(2 * math.pi * 50.0 / 10.0)
    assert pts.shape == (n, 3)
    np.testing.assert_allclose(
        np.hypot(pts[:, 0] - center[0], pts[:, 1] - center[1]), 50.0, rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(pts[:, 2], 30.0)
    closed = np.vstack([pts, pts[:1]])  # closing back to the start
    arc = 50.0 * 2 * math.pi / n
    assert arc <= 10.0
    chords = np.hypot(*np.diff(closed[:, :2], axis=0).T)
    np.testing.assert_allclose(chords, 2 * 50.0 * math.sin(math.pi / n), rtol=1e-12)
    assert np.all(chords <= 10.0)
    # The start is not repeated; the first point is due north (bearing 0), then clockwise (east).
    np.testing.assert_allclose(pts[0, :2], (12.0, 42.5), atol=1e-12)
    assert pts[1, 0] > pts[0, 0]
    assert np.min(np.hypot(*(pts[1:, :2] - pts[0, :2]).T)) > 1.0


def test_orbit_n_points_direction_and_start():
    pts = orbit((0.0, 0.0), 10.0, 5.0, n_points=4, start_angle_deg=90.0)
    np.testing.assert_allclose(pts[:, :2], [(10, 0), (0, -10), (-10, 0), (0, 10)], atol=1e-12)
    ccw = orbit((0.0, 0.0), 10.0, 5.0, n_points=4, start_angle_deg=90.0, clockwise=False)
    np.testing.assert_allclose(ccw[:, :2], [(10, 0), (0, 10), (-10, 0), (0, -10)], atol=1e-12)
    # A tiny orbit still has 3 points.
    assert orbit((0.0, 0.0), 1.0, 5.0, trigger_distance=100.0).shape == (3, 3)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"radius": 0.0},
        {"radius": -1.0},
        {"radius": math.nan},
        {"altitude": 0.0},
        {"center_xy": (0.0, math.nan)},
        {"center_xy": (0.0, 1.0, 2.0)},
        {"n_points": None},  # neither given
        {"n_points": 8, "trigger_distance": 5.0},  # both given
        {"n_points": 2},
        {"n_points": 4.5},
        {"n_points": True},
        {"n_points": None, "trigger_distance": 0.0},
        {"n_points": None, "trigger_distance": math.nan},
        {"start_angle_deg": math.inf},
    ],
)
def test_orbit_bad_input(kwargs):
    args = {"center_xy": (0.0, 0.0), "radius": 10.0, "altitude": 5.0, "n_points": 8}
    args.update(kwargs)
    with pytest.raises(InvalidInputError):
        orbit(**args)


# ------------------------------------------------------------------------------------------- layers
def test_layers_count_z_and_alternation():
    base = lawnmower(L_SHAPE, 20.0, 15.0, 10.0, angle_deg=30.0)
    alts = [10.0, 25.0, 40.0]
    pts = layers(L_SHAPE, 20.0, 15.0, alts, angle_deg=30.0)
    n = len(base)
    assert pts.shape == (3 * n, 3)
    for i, z in enumerate(alts):
        np.testing.assert_allclose(pts[i * n : (i + 1) * n, 2], z)
    np.testing.assert_allclose(pts[:n], base)
    np.testing.assert_allclose(pts[n : 2 * n, :2], base[::-1, :2])  # the next layer flies it backwards
    np.testing.assert_allclose(pts[2 * n :, :2], base[:, :2])
    # The end of one layer is right above the start of the next.
    for i in (1, 2):
        np.testing.assert_allclose(pts[i * n, :2], pts[i * n - 1, :2])
    assert layers(RECT, 20.0, 15.0, [50.0]).shape == (25, 3)


@pytest.mark.parametrize("alts", [[], [10.0, 0.0], [10.0, math.nan], [-5.0], "high", [[10.0, math.inf]]])
def test_layers_bad_input(alts):
    with pytest.raises(InvalidInputError):
        layers(RECT, 20.0, 15.0, alts)


def test_layers_bad_spacing():
    with pytest.raises(InvalidInputError):
        layers(RECT, 0.0, 15.0, [10.0])
    with pytest.raises(InvalidInputError):
        layers(RECT, 20.0, math.nan, [10.0])


# ------------------------------------------------------------------------------------------- facade
def test_facade_geometry():
    a, b = np.array([10.0, 5.0]), np.array([70.0, 85.0])  # 100 m wall
    pts = facade(a, b, 5.0, 32.0, lane_spacing=6.0, trigger_distance=12.0, standoff=8.0)
    u = (b - a) / np.linalg.norm(b - a)
    rel = pts[:, :2] - a
    cross = u[0] * rel[:, 1] - u[1] * rel[:, 0]  # signed distance, > 0 on the left
    np.testing.assert_allclose(cross, 8.0, atol=1e-9)
    along = rel @ u
    assert along.min() == pytest.approx(0.0, abs=1e-9) and along.max() == pytest.approx(100.0)
    heights = np.unique(pts[:, 2])
    assert heights[0] == 5.0 and heights[-1] == 32.0
    assert len(heights) == math.ceil(27.0 / 6.0) + 1
    assert np.all(np.diff(heights) <= 6.0 + 1e-12)
    per_pass = math.ceil(100.0 / 12.0) + 1
    assert pts.shape == (len(heights) * per_pass, 3)
    passes = along.reshape(len(heights), per_pass)
    assert np.all(np.diff(passes[0]) > 0) and np.all(np.diff(passes[1]) < 0)  # zig-zag
    assert np.all(np.abs(np.diff(passes, axis=1)) <= 12.0 + 1e-9)
    np.testing.assert_allclose(pts[:per_pass, 2], 5.0)  # bottom pass first
    # One pass when the heights coincide.
    assert np.unique(facade(a, b, 10.0, 10.0, 6.0, 12.0, 8.0)[:, 2]).tolist() == [10.0]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"standoff": 0.0},
        {"standoff": -2.0},
        {"lane_spacing": 0.0},
        {"trigger_distance": math.nan},
        {"height_min": 0.0},
        {"height_max": 1.0},  # below height_min
        {"height_max": math.inf},
        {"end_xy": (0.0, 0.0)},  # zero-length wall
        {"start_xy": (math.nan, 0.0)},
    ],
)
def test_facade_bad_input(kwargs):
    args = {
        "start_xy": (0.0, 0.0),
        "end_xy": (50.0, 0.0),
        "height_min": 5.0,
        "height_max": 20.0,
        "lane_spacing": 5.0,
        "trigger_distance": 5.0,
        "standoff": 10.0,
    }
    args.update(kwargs)
    with pytest.raises(InvalidInputError):
        facade(**args)
