"""A photogrammetry survey over a small L-shaped field, flown in minimum time.

The region is given in local ENU metres (x east, y north). A camera and the overlaps fix the lane
spacing and the distance between shots (QGC's CameraCalc rules); motion blur and the camera's
shortest trigger interval cap the speed at every capture point; `tofly.plan` then flies the
capture points in minimum time without stopping. The trajectory is written as CSV into a temporary
directory (removed at the end), and read back.

Checks: every capture point lies in the region; consecutive shots on a transect are at most the
trigger distance apart; every capture speed respects its cap; the thrust respects the bound; the
CSV round-trips.
"""

import tempfile
from pathlib import Path

import numpy as np
import shapely
import tofly
from tofly.defaults import PAPER_DRONE
from tofly.survey import Camera, Region, blur_speed_cap, lawnmower

A = PAPER_DRONE.accel_max  # 10.5 m/s²
G = np.array(PAPER_DRONE.gravity)  # (0, 0, -9.8) m/s²

field = Region.from_enu([(0, 0), (120, 0), (120, 50), (60, 50), (60, 90), (0, 90)])  # an L, m
camera = Camera(sensor_width_mm=23.2, sensor_height_mm=15.4, image_width_px=5456, image_height_px=3632,
                focal_length_mm=16.0, min_trigger_interval_s=1.0, name="Sony ILCE-QX1")
altitude = 60.0  # m above the field
gsd = camera.gsd_cm_per_px(altitude)
lanes = camera.lane_spacing(altitude, side_overlap_pct=60.0)
step = camera.trigger_distance(altitude, frontal_overlap_pct=70.0)
points = lawnmower(field, lanes, step, altitude)
print(f"{field.area:.0f} m² at {altitude} m: GSD {gsd:.2f} cm/px, lanes {lanes:.1f} m apart, "
      f"a shot every {step:.1f} m, {len(points)} capture points")

# Capture points are footprint centres inside the field (a 1e-9 m buffer absorbs the rounding of the
# rotation into the grid frame), all at the survey altitude.
inside = field.geometry.buffer(1e-9)
assert all(inside.covers(shapely.Point(x, y)) for x, y, _ in points)
assert np.all(points[:, 2] == altitude)
# Transects run north-south (grid angle 0): consecutive shots with the same x share a transect and are
# at most the trigger distance apart (1e-9 relative: the rounding of the grid's linspace).
gaps = np.linalg.norm(np.diff(points, axis=0), axis=1)
same_lane = np.abs(np.diff(points[:, 0])) < 1e-9
assert np.count_nonzero(same_lane) > 0 and np.all(gaps[same_lane] <= step * (1 + 1e-9))

# Speed caps at the capture points: 1 px of blur at a 1/500 s exposure, and one shot per trigger
# interval over the trigger distance.
cap = min(blur_speed_cap(gsd, exposure_s=1 / 500), camera.trigger_speed_cap(step))
print(f"capture speed cap {cap:.2f} m/s (blur {blur_speed_cap(gsd, 1 / 500):.2f}, trigger "
      f"{camera.trigger_speed_cap(step):.2f})")

traj = tofly.plan(points, accel_max=A, gravity=G, speed_cap=cap)
speeds = np.linalg.norm(traj.waypoint_velocities, axis=1)
s = traj.sample(np.linspace(0.0, traj.duration, 5000))
print(f"minimum-time survey {traj.duration:.1f} s ({traj.optimizer.stop.value}, {traj.optimizer.iterations} "
      f"Newton iterations)")
print(f"capture speeds {speeds.min():.2f} .. {speeds.max():.2f} m/s; between the shots the drone reaches "
      f"{np.linalg.norm(s.velocity, axis=1).max():.2f} m/s (the caps bind only at the capture points)")
# 1e-9 relative: the cap and thrust tolerances that tofly.plan verifies (float64 rounding is ~1e-16).
assert np.all(speeds <= cap * (1 + 1e-9))
assert np.all(np.linalg.norm(s.thrust, axis=1) <= A * (1 + 1e-9))
assert np.allclose(traj.sample(traj.waypoint_times).position, points, rtol=0.0, atol=1e-6)  # 1e-6 m: plan's

with tempfile.TemporaryDirectory(prefix="tofly-example-") as tmp:
    path = Path(tmp) / "trajectory.csv"
    t = np.arange(0.0, traj.duration, 0.02)
    s = traj.sample(t)
    table = np.column_stack([t, s.position, s.velocity, s.thrust])
    np.savetxt(path, table, delimiter=",", header="t,px,py,pz,vx,vy,vz,ux,uy,uz", comments="", fmt="%.17g")
    back = np.loadtxt(path, delimiter=",", skiprows=1)
    assert np.array_equal(back, table)  # %.17g round-trips float64 exactly
    print(f"wrote {len(t)} samples at 50 Hz ({path.stat().st_size / 1e3:.0f} kB) to a temporary directory")
