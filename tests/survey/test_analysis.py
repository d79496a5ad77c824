"""Survey quality figures, checked by brute force on the sampled path."""

from __future__ import annotations

import numpy as np
import pytest
import tofly
from cases import PAPER
from tofly.analysis import survey_quality
from tofly.survey import Region, lawnmower


@pytest.fixture(scope="module")
def flight():
    region = Region.from_enu([(0, 0), (60, 0), (60, 40), (0, 40)])
    pts = lawnmower(region, lane_spacing=20.0, trigger_distance=15.0, altitude=10.0)
    traj = tofly.plan(pts, **PAPER)
    return region, pts, traj


def test_constant_speed_time_and_flight_time(flight):
    region, pts, traj = flight
    q = survey_quality(traj, region, cruise_speed=5.0, trigger_distance=15.0)
    length = sum(np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:], strict=True))
    # The QGC-style estimate: path length over cruise speed; the same sum, so rounding only.
    assert q.constant_speed_time == pytest.approx(length / 5.0, rel=1e-12)
    assert q.flight_time == traj.duration
    assert q.speedup > 1.0


def test_excursions_match_brute_force(flight):
    region, pts, traj = flight
    q = survey_quality(traj, region, cruise_speed=5.0, trigger_distance=15.0, samples_per_segment=50)
    t = np.linspace(0, traj.duration, 20001)
    p = traj.sample(t).position
    # Distance outside the axis-aligned rectangle [0, 60] x [0, 40], by clamping.
    dx = np.maximum(0, np.maximum(-p[:, 0], p[:, 0] - 60))
    dy = np.maximum(0, np.maximum(-p[:, 1], p[:, 1] - 40))
    brute = float(np.max(np.hypot(dx, dy)))
    # The quality module samples 50 points per segment, the brute force ~1000: agree to 1 cm
    # (the path curves on a scale of metres); a minimum-time path swings out at the turns.
    assert brute > 0.1
    assert q.max_outside_region == pytest.approx(brute, abs=1e-2)
    # Transects run along y at x = const: the lateral excursion between capture points of one
    # transect is |x - x_transect| on the samples between them.
    edges = traj.waypoint_times
    worst = 0.0
    for i in range(len(pts) - 1):
        if abs(pts[i + 1, 0] - pts[i, 0]) < 1e-9:  # same transect (x constant)
            s = traj.sample(np.linspace(edges[i], edges[i + 1], 400)).position
            worst = max(worst, float(np.max(np.abs(s[:, 0] - pts[i, 0]))))
    assert q.max_off_transect == pytest.approx(worst, abs=1e-2)


def test_speed_caps_reported(flight):
    region, pts, _ = flight
    traj = tofly.plan(pts, speed_cap=3.0, **PAPER)
    q = survey_quality(traj, region, cruise_speed=5.0, trigger_distance=15.0, speed_caps=3.0)
    assert q.capture_speeds.shape == (len(pts),)
    assert q.caps_respected


def test_bad_arguments(flight):
    region, _, traj = flight
    with pytest.raises(tofly.InvalidInputError, match="cruise_speed"):
        survey_quality(traj, region, cruise_speed=0.0, trigger_distance=15.0)
    with pytest.raises(tofly.InvalidInputError, match="trigger_distance"):
        survey_quality(traj, region, cruise_speed=5.0, trigger_distance=-1.0)


def test_lane_changes_are_not_counted_as_transects_when_lanes_are_close():
    # Lanes 12 m apart with shots every 15 m: a lane change is shorter than the trigger distance,
    # and must still not count as "along a transect" (it is perpendicular to the grid direction).
    region = Region.from_enu([(0, 0), (60, 0), (60, 40), (0, 40)])
    pts = lawnmower(region, lane_spacing=12.0, trigger_distance=15.0, altitude=10.0)
    traj = tofly.plan(pts, **PAPER)
    edges = traj.waypoint_times
    worst = 0.0
    for i in range(len(pts) - 1):
        if abs(pts[i + 1, 0] - pts[i, 0]) < 1e-9:  # same transect (x constant)
            s = traj.sample(np.linspace(edges[i], edges[i + 1], 400)).position
            worst = max(worst, float(np.max(np.abs(s[:, 0] - pts[i, 0]))))
    for angle in (0.0, None):
        q = survey_quality(traj, region, cruise_speed=5.0, trigger_distance=15.0, transect_angle_deg=angle)
        # Same sampling argument as above: 1 cm.
        assert q.max_off_transect == pytest.approx(worst, abs=1e-2), angle
