"""``tofly export``: a trajectory file as a ROS 2 bag (MCAP or SQLite), without ROS.

The library half is :func:`tofly.io.rosbag.write_rosbag` (topics, frames, storage); this module reads
the file, checks the options and prints what was written.
"""

from __future__ import annotations

import argparse
import dataclasses
import json

from ..io.rosbag import STORAGES, TOPIC_PATH, TOPIC_POSE, TOPIC_TRAJECTORY, write_rosbag
from ..io.samples import read_trajectory_json
from ._common import Subparsers


def add_parser(sub: Subparsers) -> None:
    """Register ``tofly export``."""
    p = sub.add_parser(
        "export", help="write a trajectory.json as a ROS 2 bag (MCAP or SQLite)",
        description=f"Write {TOPIC_TRAJECTORY} (trajectory_msgs/msg/MultiDOFJointTrajectory), {TOPIC_PATH} "
                    f"(nav_msgs/msg/Path) and {TOPIC_POSE} (geometry_msgs/msg/PoseStamped), in ENU "
                    "(REP 103).",
    )
    p.add_argument("trajectory", help="a trajectory.json (tofly survey, tofly plan --trajectory)")
    p.add_argument("--rosbag", required=True, metavar="DIR", help="the bag directory to write")
    p.add_argument("--storage", choices=STORAGES, default="mcap",
                   help="mcap (default; opens in Foxglove) or sqlite3")
    p.add_argument("--rate", type=float, default=None,
                   help="resample at this rate, Hz (default: the file's own samples)")
    p.add_argument("--frame-id", default="map", help="header.frame_id (default map)")
    p.add_argument("--child-frame-id", default="base_link",
                   help="the trajectory's joint name (default base_link)")
    p.add_argument("--start-time", type=float, default=0.0,
                   help="Unix time of the start, s: the bag's first timestamp (default 0)")
    p.add_argument("--force", action="store_true", help="replace an existing bag")
    p.add_argument("--json", action="store_true", help="print a machine-readable summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Read the trajectory, write the bag and print what it holds."""
    traj = read_trajectory_json(args.trajectory)
    bag = write_rosbag(traj, args.rosbag, storage=args.storage, rate_hz=args.rate, frame_id=args.frame_id,
                       child_frame_id=args.child_frame_id, start_time=args.start_time, force=args.force,
                       inputs=[args.trajectory])
    summary = {**dataclasses.asdict(bag), "path": str(bag.path), "duration_s": traj.duration}
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"tofly export: {bag.points} points over {traj.duration:.3f} s into {bag.path} ({bag.storage})")
    for topic, n in bag.messages.items():
        print(f"  {topic:<20} {n} message{'s' if n != 1 else ''}")
    return 0
