"""Files in and out: QGC missions, sampled trajectories, the command line's inputs, atomic writes.

- :mod:`tofly.io.qgc`: QGC ``.plan`` and ``QGC WPL 110`` missions, read and written (:class:`SurveySpec`
  for a ``.plan``'s survey item);
- :mod:`tofly.io.samples`: sampled trajectories as CSV (the ``pmm_uav_planner`` columns) and JSON, and
  ``trajectory.json`` read back as a :class:`tofly.Flight` (:func:`read_trajectory_json`);
- :mod:`tofly.io.mavlink`: MAVLink offboard streaming to PX4 (:func:`stream`, pymavlink);
- :mod:`tofly.io.rosbag`: ROS 2 bags, MCAP or SQLite (:func:`write_rosbag`, rosbags);
- :mod:`tofly.io.frames`: ENU ↔ NED for vectors and yaws, and the heading along the flight;
- :mod:`tofly.io.geodesy`: local ENU coordinates ↔ latitude and longitude, exactly;
- :mod:`tofly.io.readers`: waypoint files and survey regions by their suffix;
- :mod:`tofly.io.files`: atomic writes of a file (:func:`write_atomic`) or a directory (:func:`atomic_dir`).

Nothing is ever left half written: every writer builds its output first and renames it into place.
pymavlink and rosbags (the extras ``tofly[mavlink]`` and ``tofly[ros]``) are imported only when a
stream starts or a bag is written.
"""

from __future__ import annotations

from .files import atomic_dir, write_atomic
from .frames import enu_to_ned, ned_to_enu, yaw_enu_to_ned, yaw_ned_to_enu
from .mavlink import StreamReport, stream
from .qgc import SurveySpec, read_qgc_plan, read_wpl, write_qgc_plan, write_wpl
from .readers import read_region, read_waypoints
from .rosbag import BagSummary, write_rosbag
from .samples import SampledTrajectory, read_trajectory_json, write_trajectory_csv, write_trajectory_json

__all__ = [
    "BagSummary",
    "SampledTrajectory",
    "StreamReport",
    "SurveySpec",
    "atomic_dir",
    "enu_to_ned",
    "ned_to_enu",
    "read_qgc_plan",
    "read_region",
    "read_trajectory_json",
    "read_waypoints",
    "read_wpl",
    "stream",
    "write_atomic",
    "write_qgc_plan",
    "write_rosbag",
    "write_trajectory_csv",
    "write_trajectory_json",
    "write_wpl",
    "yaw_enu_to_ned",
    "yaw_ned_to_enu",
]
