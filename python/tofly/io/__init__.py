"""Files in and out: QGC missions, sampled trajectories, the command line's inputs, atomic writes.

- :mod:`tofly.io.qgc`: QGC ``.plan`` and ``QGC WPL 110`` missions, read and written (:class:`SurveySpec`
  for a ``.plan``'s survey item);
- :mod:`tofly.io.samples`: sampled trajectories as CSV (the ``pmm_uav_planner`` columns) and JSON;
- :mod:`tofly.io.geodesy`: local ENU coordinates ↔ latitude and longitude, exactly;
- :mod:`tofly.io.readers`: waypoint files and survey regions by their suffix;
- :mod:`tofly.io.files`: atomic writes of a file (:func:`write_atomic`) or a directory (:func:`atomic_dir`).

Nothing is ever left half written: every writer builds its output first and renames it into place.
"""

from __future__ import annotations

from .files import atomic_dir, write_atomic
from .qgc import SurveySpec, read_qgc_plan, read_wpl, write_qgc_plan, write_wpl
from .readers import read_region, read_waypoints
from .samples import write_trajectory_csv, write_trajectory_json

__all__ = [
    "SurveySpec",
    "atomic_dir",
    "read_qgc_plan",
    "read_region",
    "read_waypoints",
    "read_wpl",
    "write_atomic",
    "write_qgc_plan",
    "write_trajectory_csv",
    "write_trajectory_json",
    "write_wpl",
]
