"""The camera and speed items of a survey mission, and the autopilot time model.

Checked against independent computations: a replay of distance triggering, the closed-form times of
an acceleration-limited point mass, and quadrature of the model's speed profile.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from tofly.analysis import PX4_ACC_HOR, PX4_ACC_RAD, PX4_XY_TRAJ_P, autopilot_mission_time
from tofly.errors import InvalidInputError
from tofly.survey import Camera, Region, lawnmower, plan_survey
from tofly.survey.mission import SPEED_SPREAD, camera_actions, mission_actions, transects

FIELD = {
    "type": "Polygon",
    "coordinates": [[[-97.74, 30.28], [-97.7385, 30.28], [-97.7385, 30.281], [-97.7392, 30.2813],
                     [-97.74, 30.281], [-97.74, 30.28]]],
}
#: The QX1 without a trigger interval: no camera cap, so the speeds are the plan's own.
FREE = Camera(23.2, 15.4, 5456, 3632, 16.0)
QX1 = Camera(23.2, 15.4, 5456, 3632, 16.0, min_trigger_interval_s=2.0)


@pytest.fixture(scope="module")
def region() -> Region:
    return Region.from_geojson(FIELD)


@pytest.fixture(scope="module")
def free_plan(region):
    return plan_survey(region, FREE, accel_max=15.0, altitude=40.0, overlap=(70.0, 60.0), angle_deg=20.0)


def _replay_distance_trigger(points: np.ndarray, camera_items) -> np.ndarray:
    """Where a distance trigger shoots along the polyline ``points``, given ``(waypoint, distance)``
    DO_SET_CAM_TRIGG_DIST items: param 3 = 1 shoots at the item's waypoint, then every ``distance``
    of path flown while the distance is > 0 (PX4's camera_trigger in distance mode). A shot that
    falls within 1e-9 m of the next waypoint is taken there (rounding of the spacings)."""
    at = dict(camera_items)
    shots: list[np.ndarray] = []
    distance, since = 0.0, 0.0
    for k, p in enumerate(points):
        if k > 0 and distance > 0:
            hop = p - points[k - 1]
            length = float(np.linalg.norm(hop))
            s = distance - since
            while s < length - 1e-9:
                shots.append(points[k - 1] + hop * (s / length))
                s += distance
            since = length - (s - distance)
            if abs(s - length) <= 1e-9 and k not in at:
                shots.append(p.copy())
                since = 0.0
        if k in at:
            shots.append(p.copy())  # param 3 = 1: one image now
            distance, since = at[k], 0.0
    return np.array(shots)


def test_transects_are_the_lawnmower_lanes(region):
    # tofly.survey.lawnmower: each lane piece is flown from end to end, points evenly spaced.
    pts = lawnmower(region, 23.2, 11.6, 40.0, angle_deg=20.0)
    runs = transects(pts)
    assert runs[0][0] == 0 and runs[-1][1] == len(pts) - 1
    assert all(b + 1 == c for (_, b), (c, _) in zip(runs[:-1], runs[1:], strict=True))
    for a, b in runs:
        hops = np.diff(pts[a : b + 1], axis=0)
        if len(hops):
            np.testing.assert_allclose(hops, np.broadcast_to(hops[0], hops.shape), rtol=0, atol=1e-9)
            # Along the grid angle (20 degrees clockwise from north), one way or the other.
            unit = hops[0] / np.linalg.norm(hops[0])
            assert abs(abs(unit[:2] @ [math.sin(math.radians(20)), math.cos(math.radians(20))]) - 1) < 1e-12
    # Every transect turns into the next: no two share a direction and a spacing.
    assert len(runs) == len({(round(pts[a][0], 6), round(pts[a][1], 6)) for a, _ in runs})


def test_distance_triggering_shoots_at_every_capture_point(free_plan):
    pts = free_plan.capture_points
    items = free_plan.mission.camera_items
    shots = _replay_distance_trigger(pts, items)
    assert len(shots) == len(pts) == free_plan.mission.shots
    # The shots are the capture points, in order (to rounding of the ENU arithmetic, 1e-9 m).
    np.testing.assert_allclose(shots, pts, rtol=0, atol=1e-9)
    # Each trigger distance is the transect's spacing: at most the camera's trigger distance.
    assert max(free_plan.mission.trigger_distances) <= free_plan.trigger_distance * (1 + 1e-12)


def test_single_points_get_one_shot_and_camera_only_actions_match():
    # A zig-zag that turns at every point: each point is a one-point transect (one item, one shot).
    pts = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 10.0], [10.0, 10.0, 10.0], [25.0, 5.0, 12.0]])
    acts = camera_actions(pts)
    assert acts.transects == ((0, 1), (2, 3))
    assert acts.camera_items == ((0, 10.0), (1, 0.0), (2, float(np.linalg.norm(pts[3] - pts[2]))), (3, 0.0))
    assert acts.speeds == () and np.all(np.isnan(acts.leg_speeds))
    lone = camera_actions(pts[:3])
    assert lone.transects == ((0, 1), (2, 2)) and lone.camera_items[-1] == (2, 0.0)
    np.testing.assert_allclose(_replay_distance_trigger(pts, acts.camera_items), pts, atol=1e-9)


def test_uncapped_speeds_keep_the_planned_time(free_plan):
    traj, acts = free_plan.trajectory, free_plan.mission
    pts = free_plan.capture_points
    length = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    planned = np.diff(traj.waypoint_times)
    flown = length / acts.leg_speeds
    # Without a camera cap each merged run keeps its planned time, so the whole mission does
    # (to rounding, 1e-12 relative) ...
    assert np.sum(flown) == pytest.approx(traj.duration, rel=1e-12)
    # ... and each leg is flown within SPEED_SPREAD of its own planned time.
    ratio = flown / planned
    assert np.all(ratio >= 1 - SPEED_SPREAD - 1e-12) and np.all(ratio <= 1 / (1 - SPEED_SPREAD) + 1e-12)
    # Items only where the speed changes. Uncapped, tofly speeds up and slows down along each
    # transect, so following it takes many items.
    starts = [k for k, _ in acts.speeds]
    assert starts[0] == 0 and all(acts.leg_speeds[k] != acts.leg_speeds[k - 1] for k in starts[1:])


def test_capped_speeds_respect_the_camera(region):
    sp = plan_survey(region, QX1, accel_max=15.0, altitude=40.0, overlap=(70.0, 60.0), exposure=0.002)
    acts = sp.mission
    for (a, b), d in zip(acts.transects, acts.trigger_distances, strict=True):
        if b > a:
            cap = min(QX1.trigger_speed_cap(d), 1.0 * sp.gsd_cm_per_px / 100.0 / 0.002)
            assert np.all(acts.leg_speeds[a:b] <= cap * (1 + 1e-12))
    # The shots of the constant-speed mission are at least MinTriggerInterval apart.
    for (a, b), d in zip(acts.transects, acts.trigger_distances, strict=True):
        if b > a:
            assert np.all(d / acts.leg_speeds[a:b] >= QX1.min_trigger_interval_s * (1 - 1e-12))
    assert sp.autopilot_time == pytest.approx(autopilot_mission_time(sp.capture_points, acts.leg_speeds))
    # With the cap binding along the transects the speed is steady: a few items per transect.
    assert len(acts.speeds) <= 3 * len(acts.transects) < len(sp.capture_points) / 2


def test_mission_actions_reject_bad_input():
    pts = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [2.0, 0.0, 1.0]])
    for times in ([0.0, 1.0], [0.0, 1.0, 1.0], [0.0, math.nan, 2.0]):
        with pytest.raises(InvalidInputError, match="waypoint_times"):
            mission_actions(pts, times, FREE)
    with pytest.raises(InvalidInputError, match="differ"):
        mission_actions(pts[[0, 0, 1]], [0.0, 1.0, 2.0], FREE)


# ---------------------------------------------------------------------------------- autopilot model
def test_straight_leg_matches_the_closed_forms():
    a = PX4_ACC_HOR
    # Long enough to cruise: t = L/v + v/a (accelerate and brake, v²/a of distance, at mean v/2).
    cruise = autopilot_mission_time([[0, 0, 0], [100, 0, 0]], [5.0])
    assert cruise == pytest.approx(100 / 5 + 5 / a, rel=1e-12)
    # Too short to reach v: a triangle, t = 2 sqrt(L/a).
    triangle = autopilot_mission_time([[0, 0, 0], [2, 0, 0]], [10.0])
    assert triangle == pytest.approx(2 * math.sqrt(2 / a), rel=1e-12)
    # Collinear waypoints do not slow the vehicle (alpha = pi).
    line = [[0, 0, 0], [40, 0, 0], [100, 0, 0]]
    assert autopilot_mission_time(line, [5.0, 5.0]) == pytest.approx(100 / 5 + 5 / a, rel=1e-12)
    # A reversal (alpha = 0) stops it: two rest-to-rest legs.
    back = [[0, 0, 0], [50, 0, 0], [0, 0, 0]]
    assert autopilot_mission_time(back, [5.0, 5.0]) == pytest.approx(2 * (50 / 5 + 5 / a), rel=1e-12)
    assert autopilot_mission_time([[1, 2, 3]], []) == 0.0


def _quadrature_time(length, cap, u, w, a):
    """∫ ds / v(s) over one leg for the speed profile the model defines,
    ``v(s) = min(cap, sqrt(u² + 2as), sqrt(w² + 2a(L − s)))``, by adaptive quadrature (scipy's QUADPACK
    handles the 1/sqrt ends of a leg from or to rest): independent of the model's trapezoid algebra."""
    from scipy.integrate import quad

    def inv(s: float) -> float:
        return 1.0 / min(cap, math.sqrt(u * u + 2 * a * s), math.sqrt(w * w + 2 * a * (length - s)))

    # Break at the corners of the profile, where the min switches.
    ends = ((cap * cap - u * u) / (2 * a), length - (cap * cap - w * w) / (2 * a))
    knots = sorted(x for x in ends if 0 < x < length)
    value, error = quad(inv, 0.0, length, points=knots or None, epsabs=1e-12, epsrel=1e-12, limit=200)
    assert error < 1e-9
    return value


def test_corner_matches_quadrature_of_the_speed_profile():
    pts = [[0, 0, 0], [60, 0, 0], [60, 60, 0]]
    speeds = [8.0, 6.0]
    # PX4's turn speed at a right angle: sqrt(MPC_XY_TRAJ_P * MPC_ACC_HOR * NAV_ACC_RAD * tan(45°)).
    turn = math.sqrt(PX4_XY_TRAJ_P * PX4_ACC_HOR * PX4_ACC_RAD * 1.0)
    assert turn == pytest.approx(3.872983346207417, rel=1e-15)
    corner = min(turn, *speeds)
    expected = (_quadrature_time(60.0, 8.0, 0.0, corner, PX4_ACC_HOR)
                + _quadrature_time(60.0, 6.0, corner, 0.0, PX4_ACC_HOR))
    # Both are exact up to QUADPACK's tolerance (1e-9 s here).
    assert autopilot_mission_time(pts, speeds) == pytest.approx(expected, abs=1e-8)
    # A leg too short to reach its speed, ending in a tight turn: the forward pass limits the corner.
    short = [[0, 0, 0], [3, 0, 0], [3, 3, 0]]
    reach = math.sqrt(2 * PX4_ACC_HOR * 3.0)  # what 3 m of acceleration from rest gives
    c2 = min(turn, reach)
    expected = (_quadrature_time(3.0, 8.0, 0.0, c2, PX4_ACC_HOR)
                + _quadrature_time(3.0, 8.0, c2, 0.0, PX4_ACC_HOR))
    assert autopilot_mission_time(short, [8.0, 8.0]) == pytest.approx(expected, abs=1e-8)


def test_autopilot_model_rejects_bad_input():
    for pts, v in (([[0, 0, 0], [1, 0, 0]], [0.0]), ([[0, 0, 0], [1, 0, 0]], [1.0, 2.0]),
                   ([[0, 0, 0], [0, 0, 0]], [1.0]), ([[0, 0]], []), ([[0, 0, math.inf]], [])):
        with pytest.raises(InvalidInputError):
            autopilot_mission_time(pts, v)
    with pytest.raises(InvalidInputError, match="accel"):
        autopilot_mission_time([[0, 0, 0], [1, 0, 0]], [1.0], accel=0.0)
