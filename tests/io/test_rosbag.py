"""ROS 2 bags (``tofly.io.rosbag.write_rosbag``), read back with rosbags' own reader and deserialiser.

Both storages are written into ``tmp_path`` and read with ``rosbags.rosbag2.Reader`` and the Jazzy
typestore: the poses, velocities and accelerations are the trajectory's samples (CDR stores float64,
so they come back exactly; the issue's 1e-6 is checked too), ``time_from_start`` is each sample time in
whole nanoseconds (rounded: 0.5 ns), and the headers carry the frame. The MCAP file is also walked
record by record, as a viewer such as Foxglove reads it: the ``ros2`` profile, ``ros2msg`` schemas with
the message definitions, ``cdr`` channels, and the summary and footer that let it seek.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
import pytest
import tofly
from cases import PAPER
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from tofly.errors import InvalidInputError, OutputError
from tofly.io.rosbag import TOPIC_PATH, TOPIC_POSE, TOPIC_TRAJECTORY, write_rosbag
from tofly.io.samples import grid_times, read_trajectory_json, write_trajectory_json

WAYPOINTS = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 12.0], [10.0, 8.0, 12.0]])
#: The issue's tolerance on the poses; float64 in CDR gives them back exactly.
POSE_TOL = 1e-6
#: time_from_start holds whole nanoseconds: the sample time rounded, 0.5 ns at most (plus the rounding
#: of t · 1e9, far smaller).
TIME_TOL = 0.6e-9
TYPES = {
    TOPIC_TRAJECTORY: "trajectory_msgs/msg/MultiDOFJointTrajectory",
    TOPIC_PATH: "nav_msgs/msg/Path",
    TOPIC_POSE: "geometry_msgs/msg/PoseStamped",
}


@pytest.fixture(scope="module")
def flight(tmp_path_factory) -> tofly.io.SampledTrajectory:
    """The plan written as trajectory.json at 50 Hz and read back, as ``tofly export`` reads it."""
    traj = tofly.plan(WAYPOINTS, **PAPER)
    path = tmp_path_factory.mktemp("traj") / "trajectory.json"
    write_trajectory_json(path, traj.sample(grid_times(traj.duration, 50.0)), flight=traj)
    return read_trajectory_json(path)


def read_bag(path: Path) -> dict[str, list[tuple[int, object]]]:
    """Topic → [(bag time ns, message)], through rosbags' reader and the Jazzy typestore."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    out: dict[str, list[tuple[int, object]]] = {}
    with Reader(path) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TYPES
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append((stamp, ts.deserialize_cdr(raw, conn.msgtype)))
    return out


def _vec(v) -> list[float]:
    return [v.x, v.y, v.z]


def _ns(t) -> int:
    return t.sec * 10**9 + t.nanosec


def heading(v: np.ndarray) -> np.ndarray:
    """ENU yaw along the horizontal velocity, held below 0.1 m/s (the first moving one before that)."""
    yaw = np.arctan2(v[:, 1], v[:, 0])
    moving = np.hypot(v[:, 0], v[:, 1]) >= 0.1
    out, last = np.empty(len(v)), yaw[int(np.argmax(moving))]
    for k in range(len(v)):
        last = yaw[k] if moving[k] else last
        out[k] = last
    return out


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_the_bag_reads_back_as_the_samples(tmp_path, flight, storage):
    out = tmp_path / "bag"
    start = 1_700_000_000.25
    summary = write_rosbag(flight, out, storage=storage, frame_id="odom", child_frame_id="uav",
                           start_time=start)
    s = flight.samples
    n = len(s.time)
    assert summary.points == n and summary.messages == {TOPIC_TRAJECTORY: 1, TOPIC_PATH: 1, TOPIC_POSE: n}
    suffix = {"mcap": ".mcap", "sqlite3": ".db3"}[storage]
    assert sorted(p.name for p in out.iterdir()) == sorted(["metadata.yaml", f"bag{suffix}"])
    assert [p.name for p in tmp_path.iterdir()] == ["bag"]  # no staging left behind
    topics = read_bag(out)
    start_ns = round(start * 1e9)

    [(stamp, traj)] = topics[TOPIC_TRAJECTORY]
    assert stamp == start_ns and _ns(traj.header.stamp) == start_ns and traj.header.frame_id == "odom"
    assert list(traj.joint_names) == ["uav"] and len(traj.points) == n
    pos = np.array([_vec(p.transforms[0].translation) for p in traj.points])
    vel = np.array([_vec(p.velocities[0].linear) for p in traj.points])
    acc = np.array([_vec(p.accelerations[0].linear) for p in traj.points])
    assert np.array_equal(pos, s.position) and np.abs(pos - s.position).max() <= POSE_TOL
    assert np.array_equal(vel, s.velocity) and np.array_equal(acc, s.acceleration)
    assert all(len(p.transforms) == len(p.velocities) == len(p.accelerations) == 1 for p in traj.points)
    assert {tuple(_vec(p.velocities[0].angular)) for p in traj.points} == {(0.0, 0.0, 0.0)}
    tfs = np.array([_ns(p.time_from_start) for p in traj.points]) * 1e-9
    assert np.abs(tfs - s.time).max() <= TIME_TOL
    # The heading as a rotation about up: (0, 0, sin ψ/2, cos ψ/2).
    q = np.array([[p.transforms[0].rotation.x, p.transforms[0].rotation.y, p.transforms[0].rotation.z,
                   p.transforms[0].rotation.w] for p in traj.points])
    psi = heading(s.velocity)
    assert np.allclose(q, np.column_stack([0 * psi, 0 * psi, np.sin(psi / 2), np.cos(psi / 2)]), atol=1e-15)

    [(stamp, path)] = topics[TOPIC_PATH]
    assert stamp == start_ns and path.header.frame_id == "odom" and len(path.poses) == n
    assert np.array_equal(np.array([_vec(p.pose.position) for p in path.poses]), s.position)
    stamps = np.array([_ns(p.header.stamp) for p in path.poses])
    assert np.array_equal(stamps, [start_ns + _ns(p.time_from_start) for p in traj.points])
    assert {p.header.frame_id for p in path.poses} == {"odom"}

    poses = topics[TOPIC_POSE]
    assert [t for t, _ in poses] == stamps.tolist()  # each at its own time: a player moves along
    assert np.array_equal(np.array([_vec(m.pose.position) for _, m in poses]), s.position)


def test_a_rate_resamples_on_the_grid(tmp_path, flight):
    write_rosbag(flight, tmp_path / "bag", rate_hz=10.0)
    [(_, traj)] = read_bag(tmp_path / "bag")[TOPIC_TRAJECTORY]
    t = grid_times(flight.duration, 10.0)
    assert len(traj.points) == math.floor(flight.duration * 10) + 2  # the duration is off the grid
    tfs = np.array([_ns(p.time_from_start) for p in traj.points]) * 1e-9
    assert np.abs(tfs - t).max() <= TIME_TOL
    pos = np.array([_vec(p.transforms[0].translation) for p in traj.points])
    assert np.abs(pos - flight.sample(t).position).max() <= POSE_TOL


def _records(data: bytes, start: int, end: int) -> list[tuple[int, bytes]]:
    out, i = [], start
    while i < end:
        op, n = struct.unpack_from("<BQ", data, i)
        out.append((op, data[i + 9 : i + 9 + n]))
        i += 9 + n
    return out


def _string(buf: bytes, i: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, i)
    return buf[i + 4 : i + 4 + n].decode(), i + 4 + n


def test_the_mcap_file_is_what_foxglove_reads(tmp_path, flight):
    """The MCAP spec's records, read here without rosbags: the ros2 profile; a ros2msg schema per
    message type holding its definition; cdr channels on our topics; chunks, a summary and a footer."""
    write_rosbag(flight, tmp_path / "bag")
    data = (tmp_path / "bag" / "bag.mcap").read_bytes()
    magic = b"\x89MCAP0\r\n"
    assert data[:8] == magic and data[-8:] == magic
    recs = _records(data, 8, len(data) - 8)
    ops = [op for op, _ in recs]
    header = recs[0][1]
    assert ops[0] == 0x01 and _string(header, 0)[0] == "ros2"
    assert ops[-1] == 0x02  # footer
    assert 0x06 in ops and 0x08 in ops and 0x0F in ops  # chunks, chunk indexes, data end
    schemas, channels = {}, {}
    for op, body in recs:
        if op == 0x03:  # Schema: id, name, encoding, data
            sid = struct.unpack_from("<H", body)[0]
            name, i = _string(body, 2)
            encoding, i = _string(body, i)
            text, _ = _string(body, i)
            schemas[sid] = (name, encoding, text)
        elif op == 0x04:  # Channel: id, schema id, topic, message encoding
            _, sid = struct.unpack_from("<HH", body)
            topic, i = _string(body, 4)
            encoding, _ = _string(body, i)
            channels[topic] = (sid, encoding)
    assert set(channels) == set(TYPES)
    for topic, (sid, encoding) in channels.items():
        name, schema_encoding, text = schemas[sid]
        assert encoding == "cdr" and schema_encoding == "ros2msg" and name == TYPES[topic]
    path_def = schemas[channels[TOPIC_PATH][0]][2]
    assert "geometry_msgs/PoseStamped[] poses" in path_def and "MSG: geometry_msgs/Pose" in path_def


def test_an_existing_bag_is_replaced_only_with_force(tmp_path, flight):
    out = tmp_path / "bag"
    write_rosbag(flight, out, storage="sqlite3")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(InvalidInputError, match="is a ROS 2 bag already"):
        write_rosbag(flight, out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    write_rosbag(flight, out, storage="mcap", force=True)
    # Replaced as a whole: the old .db3 is gone, not left beside the new .mcap.
    assert sorted(p.name for p in out.iterdir()) == ["bag.mcap", "metadata.yaml"]
    assert [p.name for p in tmp_path.iterdir()] == ["bag"]
    assert len(read_bag(out)[TOPIC_POSE]) == len(flight.times)


def test_an_empty_directory_takes_the_bag_and_other_directories_are_refused(tmp_path, flight):
    empty = tmp_path / "empty"
    empty.mkdir()
    write_rosbag(flight, empty)
    assert sorted(p.name for p in empty.iterdir()) == ["empty.mcap", "metadata.yaml"]
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    for force in (False, True):
        with pytest.raises(InvalidInputError, match="holds more than a ROS 2 bag"):
            write_rosbag(flight, mine, force=force)
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"storage": "rosbag1"}, InvalidInputError, "storage"),
        ({"rate_hz": -10.0}, InvalidInputError, "rate"),
        ({"rate_hz": 0.0}, InvalidInputError, "rate"),
        ({"frame_id": "/map"}, InvalidInputError, "frame_id"),
        ({"frame_id": ""}, InvalidInputError, "frame_id"),
        ({"start_time": math.inf}, InvalidInputError, "start_time"),
    ],
)
def test_bad_options_write_nothing(tmp_path, flight, kwargs, error, message):
    with pytest.raises(error, match=message):
        write_rosbag(flight, tmp_path / "bag", **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_place_is_an_output_error_and_leaves_nothing(tmp_path, flight):
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError):
        write_rosbag(flight, tmp_path / "file" / "bag")
    with pytest.raises(InvalidInputError, match="not a directory"):
        write_rosbag(flight, tmp_path / "file")
    assert [p.name for p in tmp_path.iterdir()] == ["file"] and (tmp_path / "file").read_text() == "x"
