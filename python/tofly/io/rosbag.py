"""ROS 2 bags of a trajectory, written with rosbags (no ROS installation): :func:`write_rosbag`.

Topics
------
All in tofly's ENU frame, which is ROS's (REP 103: x east, y north, z up), with ``header.frame_id``
``frame_id`` (default ``map``):

- :data:`TOPIC_TRAJECTORY` ``/tofly/trajectory``, ``trajectory_msgs/msg/MultiDOFJointTrajectory``: one
  message with every point, one joint (``child_frame_id``, default ``base_link``): ``transforms``
  (position, and the heading as a rotation about z), ``velocities`` and ``accelerations`` (linear; the
  angular parts are zero) and ``time_from_start``; ``header.stamp`` is the start time;
- :data:`TOPIC_PATH` ``/tofly/path``, ``nav_msgs/msg/Path``: one message with a pose per point, each
  stamped with the start time + its time;
- :data:`TOPIC_POSE` ``/tofly/pose``, ``geometry_msgs/msg/PoseStamped``: the same poses, one message at
  a time at their own bag time, so that a player (``ros2 bag play``, Foxglove) moves along the flight.

The heading is the one :mod:`tofly.io.mavlink` streams: along the horizontal velocity, held while the
drone hovers (:func:`tofly.io.frames.tangent_yaw`), here in ENU (from east, counter-clockwise);
quaternions are ``x, y, z, w``. Bag and header times are the start time (``start_time``, Unix seconds,
0 by default so that the same trajectory gives the same bag) plus the trajectory's time, in ns.

Storage and types
-----------------
``storage="mcap"`` (ROS 2's default since Iron) or ``"sqlite3"``, rosbag2 metadata version
:data:`BAG_VERSION` 8, which Iron and Jazzy's rosbag2 write. The message definitions come from rosbags'
``Stores.ROS2_JAZZY`` typestore: Jazzy is the current LTS, and these message types are identical (same
RIHS01 hashes) in Humble, Jazzy and rosbags' latest store. rosbags writes MCAP with the ``ros2``
profile, ``ros2msg`` schemas (the full definitions) and ``cdr`` messages, chunked with a summary and
indexes: what Foxglove reads, so the ``.mcap`` inside the bag opens there directly.

The bag directory is written atomically (:func:`tofly.io.files.atomic_dir`); an existing bag is
replaced only with ``force``, and a directory that holds anything but a bag never.

rosbags (``pip install 'tofly[ros]'``) is imported when a bag is written, not with this module.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import finite_float, positive_float, show
from ..errors import InvalidInputError, OutputError, ToflyError
from ..trajectory import Flight
from .files import PathLike, atomic_dir
from .frames import HOVER_SPEED, tangent_yaw, yaw_quaternion
from .samples import grid_times

__all__ = [
    "BAG_VERSION",
    "DEFAULT_RATE",
    "STORAGES",
    "TOPIC_PATH",
    "TOPIC_POSE",
    "TOPIC_TRAJECTORY",
    "BagSummary",
    "write_rosbag",
]

TOPIC_TRAJECTORY = "/tofly/trajectory"
TOPIC_PATH = "/tofly/path"
TOPIC_POSE = "/tofly/pose"
#: rosbag2 metadata version: 8, as Iron's and Jazzy's rosbag2 write it (rosbags writes 8 or 9).
BAG_VERSION = 8
STORAGES = ("mcap", "sqlite3")
#: Sample rate, Hz, of a trajectory that has no samples of its own (a plan rather than a file): the
#: 50 Hz of ``tofly survey``'s files and of ``tofly stream``.
DEFAULT_RATE = 50.0
#: What a rosbag2 directory holds: its metadata and its storage files (compressed or not, with
#: SQLite's journals); ``force`` replaces only a directory made of these.
_BAG_FILES = (".mcap", ".db3", ".db3-shm", ".db3-wal", ".mcap.zstd", ".db3.zstd")


@dataclass(frozen=True)
class BagSummary:
    """What :func:`write_rosbag` wrote: the bag directory, its storage, the points and the messages per
    topic."""

    path: Path
    storage: str
    points: int
    messages: dict[str, int]


def _rosbags() -> tuple[Any, Any, Any]:
    try:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise ToflyError("ROS 2 bags need rosbags: pip install 'tofly[ros]'") from None
    plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
    return Writer, plugin, get_typestore(Stores.ROS2_JAZZY)


def _frame_name(name: str, what: str) -> str:
    if not isinstance(name, str) or not name or name.startswith("/") or any(c.isspace() for c in name):
        raise InvalidInputError(
            f"{what} must be a frame name without a leading '/' or spaces, got {show(name)}"
        )
    return name


def _is_bag(path: Path) -> bool:
    entries = list(path.iterdir())
    return any(e.name == "metadata.yaml" for e in entries) and all(
        e.is_file() and (e.name == "metadata.yaml" or e.name.endswith(_BAG_FILES)) for e in entries
    )


def _stamp(ns: int, ts: Any) -> Any:
    return ts.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def _messages(traj: Flight, times: np.ndarray, frame_id: str, child: str, start_ns: int,
              ts: Any) -> tuple[int, list[tuple[str, str, list[tuple[int, Any]]]]]:
    """The bag's topics: (name, type, [(bag time ns, message)])."""
    T = ts.types
    s = traj.sample(times)
    q = yaw_quaternion(tangent_yaw(s.velocity, HOVER_SPEED))
    offsets = [round(t * 1e9) for t in s.time.tolist()]
    zero = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)

    def vec(r: np.ndarray) -> Any:
        return T["geometry_msgs/msg/Vector3"](x=float(r[0]), y=float(r[1]), z=float(r[2]))

    def quat(r: np.ndarray) -> Any:
        return T["geometry_msgs/msg/Quaternion"](x=float(r[0]), y=float(r[1]), z=float(r[2]), w=float(r[3]))

    def header(ns: int) -> Any:
        return T["std_msgs/msg/Header"](stamp=_stamp(ns, ts), frame_id=frame_id)

    points, poses = [], []
    for k, off in enumerate(offsets):
        p, v, a = s.position[k], s.velocity[k], s.acceleration[k]
        points.append(T["trajectory_msgs/msg/MultiDOFJointTrajectoryPoint"](
            transforms=[T["geometry_msgs/msg/Transform"](translation=vec(p), rotation=quat(q[k]))],
            velocities=[T["geometry_msgs/msg/Twist"](linear=vec(v), angular=zero)],
            accelerations=[T["geometry_msgs/msg/Twist"](linear=vec(a), angular=zero)],
            time_from_start=T["builtin_interfaces/msg/Duration"](sec=off // 10**9, nanosec=off % 10**9),
        ))
        position = T["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=float(p[2]))
        pose = T["geometry_msgs/msg/Pose"](position=position, orientation=quat(q[k]))
        poses.append(T["geometry_msgs/msg/PoseStamped"](header=header(start_ns + off), pose=pose))
    trajectory = T["trajectory_msgs/msg/MultiDOFJointTrajectory"](
        header=header(start_ns), joint_names=[child], points=points
    )
    path = T["nav_msgs/msg/Path"](header=header(start_ns), poses=poses)
    stream = [(start_ns + o, m) for o, m in zip(offsets, poses, strict=True)]
    return len(points), [
        (TOPIC_TRAJECTORY, "trajectory_msgs/msg/MultiDOFJointTrajectory", [(start_ns, trajectory)]),
        (TOPIC_PATH, "nav_msgs/msg/Path", [(start_ns, path)]),
        (TOPIC_POSE, "geometry_msgs/msg/PoseStamped", stream),
    ]


def write_rosbag(
    traj: Flight,
    out: PathLike,
    *,
    storage: str = "mcap",
    rate_hz: float | None = None,
    frame_id: str = "map",
    child_frame_id: str = "base_link",
    start_time: float = 0.0,
    force: bool = False,
    inputs: Iterable[PathLike] = (),
) -> BagSummary:
    """Write ``traj`` as a ROS 2 bag directory ``out`` (the module's docstring has the topics).

    Parameters
    ----------
    traj : Flight
        The trajectory, in ENU.
    out : str or os.PathLike
        The bag directory: it must not exist, or be empty, or (with ``force``) be a bag, which is then
        replaced as a whole.
    storage : {"mcap", "sqlite3"}
    rate_hz : float, optional
        Sample at ``k / rate`` and the end (:func:`tofly.io.samples.grid_times`). By default the
        trajectory's own sample times if it has them (a trajectory file: no interpolation), else
        :data:`DEFAULT_RATE`.
    frame_id, child_frame_id : str
        ``header.frame_id`` of every message, and the trajectory's one joint name.
    start_time : float
        Unix time, s, of the trajectory's start: the bag's first timestamp.
    force : bool
        Replace an existing bag.
    inputs : paths
        Files that must not be overwritten (the trajectory file read).

    Raises
    ------
    InvalidInputError
        Bad options, or ``out`` in the way (a file, a non-empty directory that is not a bag, a bag
        without ``force``, or holding an input).
    OutputError
        The bag cannot be written. Nothing is left behind then, and a bag being replaced is kept.
    """
    if storage not in STORAGES:
        raise InvalidInputError(f"storage must be one of {', '.join(STORAGES)}, got {show(storage)}")
    frame = _frame_name(frame_id, "frame_id")
    child = _frame_name(child_frame_id, "child_frame_id")
    start = finite_float("start_time", start_time)
    if start < 0:
        raise InvalidInputError(f"start_time must be >= 0 (Unix time, s), got {show(start)}")
    if rate_hz is None and getattr(traj, "times", None) is not None:
        times = np.asarray(traj.times, dtype=float)  # type: ignore[attr-defined]
    else:
        rate = DEFAULT_RATE if rate_hz is None else positive_float("rate", rate_hz)
        times = grid_times(traj.duration, rate)
    Writer, plugin, ts = _rosbags()
    start_ns = round(start * 1e9)
    count, topics = _messages(traj, times, frame, child, start_ns, ts)

    target = Path(out)
    name = Path(os.path.abspath(target)).name
    old = _set_aside(target, force, inputs)
    try:
        with atomic_dir(target) as tmp:
            bag = tmp / name
            with Writer(bag, version=BAG_VERSION, storage_plugin=plugin[storage]) as writer:
                for topic, msgtype, msgs in topics:
                    conn = writer.add_connection(topic, msgtype, typestore=ts)
                    for stamp, msg in msgs:
                        writer.write(conn, stamp, ts.serialize_cdr(msg, msgtype))
            for f in bag.iterdir():  # the bag's files straight into the directory
                os.replace(f, tmp / f.name)
            bag.rmdir()
    except BaseException:
        if old is not None and not target.exists():
            os.replace(old, target)  # the bag being replaced comes back
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return BagSummary(target, storage, count, {topic: len(msgs) for topic, _, msgs in topics})


def _set_aside(target: Path, force: bool, inputs: Iterable[PathLike]) -> Path | None:
    """Check that ``target`` may become the bag; with ``force``, move an existing bag aside (its path)."""
    for i in inputs:
        with contextlib.suppress(OSError):
            if Path(i).resolve().is_relative_to(target.resolve()):
                raise InvalidInputError(f"the input {os.fspath(i)} is inside the bag directory {target}: "
                                        "choose another directory")
    if not target.exists():
        return None
    if not target.is_dir():
        raise InvalidInputError(f"the bag directory {target} exists and is not a directory")
    if not any(target.iterdir()):
        return None  # an empty directory: the bag goes into it
    if not _is_bag(target):
        raise InvalidInputError(f"{target} exists and holds more than a ROS 2 bag: choose another directory")
    if not force:
        raise InvalidInputError(f"{target} is a ROS 2 bag already: replace it with --force (force=True)")
    old = target.parent / f".{target.name}.{secrets.token_hex(4)}.old"
    try:
        os.replace(target, old)
    except OSError as exc:
        raise OutputError(exc.errno, exc.strerror, os.fspath(target)) from None
    return old
