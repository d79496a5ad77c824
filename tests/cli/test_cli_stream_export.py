"""``tofly stream`` and ``tofly export`` end to end, from the trajectory.json that ``tofly plan`` writes.

The stream is received by real pymavlink on 127.0.0.1 at real time (a short flight, under a second),
and interrupted in a child process with SIGINT, as Ctrl-C does; the bag is read back with rosbags.
Bad input exits 2 with one line ``tofly: error: ...``, sends nothing and writes nothing.
"""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil
from rosbags.rosbag2 import Reader
from tofly.cli import main

#: A short hop (1 m east, at rest at both ends): about 0.6 s of flight, streamed at real time.
SHORT = np.array([[0.0, 0.0, 10.0], [1.0, 0.0, 10.0]])
#: A longer flight (about 5.5 s), for the interrupt.
LONG = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 12.0], [10.0, 8.0, 12.0]])
DEADLINE = 10.0


def _error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("tofly: error: "), err
    return lines[0]


def _trajectory(tmp_path: Path, rows: np.ndarray, name: str = "trajectory.json") -> Path:
    wp = tmp_path / "wp.csv"
    wp.write_text("".join(",".join(f"{v:g}" for v in r) + "\n" for r in rows))
    out = tmp_path / name
    assert main(["plan", str(wp), "--trajectory", str(out), "--dt", "0.02", "--quiet", "--json"]) == 0
    wp.unlink()
    return out


def _receiver():
    rx = mavutil.mavlink_connection("udpin:127.0.0.1:0")
    rx.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    return rx, rx.port.getsockname()[1]


def test_stream_sends_the_planned_flight(tmp_path, capsys):
    traj = _trajectory(tmp_path, SHORT)
    capsys.readouterr()
    duration = json.loads(traj.read_text())["t"][-1]
    rx, port = _receiver()
    rc: list[int] = []
    th = threading.Thread(target=lambda: rc.append(main(
        ["stream", str(traj), "--url", f"udpout:127.0.0.1:{port}", "--rate", "40", "--json"])))
    th.start()
    msgs, end = [], time.monotonic() + DEADLINE
    while time.monotonic() < end:
        m = rx.recv_match(blocking=True, timeout=0.05)
        if m is None and not th.is_alive():
            break
        if m is not None:
            msgs.append(m)
    th.join(DEADLINE)
    out = capsys.readouterr()
    assert rc == [0], out.err
    summary = json.loads(out.out)
    sp = [m for m in msgs if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    k = math.floor(duration * 40)
    assert len(sp) == summary["setpoints"] == k + 1 + (duration - k / 40 > 1e-9)
    # From the first waypoint to the last, in NED (north, east, down): 1 m east at 10 m up.
    assert np.allclose([sp[0].x, sp[0].y, sp[0].z], [0, 0, -10], atol=1e-6)
    assert np.allclose([sp[-1].x, sp[-1].y, sp[-1].z], [0, 1, -10], atol=1e-6)
    assert summary["heartbeats"] == sum(m.get_type() == "HEARTBEAT" for m in msgs) >= 1
    assert "streaming" in out.err  # progress on stderr, the summary alone on stdout
    rx.close()


def test_ctrl_c_exits_130_and_sends_nothing_more(tmp_path):
    traj = _trajectory(tmp_path, LONG)
    rx, port = _receiver()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    argv = ["stream", str(traj), "--url", f"udpout:127.0.0.1:{port}", "--quiet"]
    proc = subprocess.Popen([sys.executable, "-m", "tofly.cli", *argv], stderr=subprocess.PIPE, text=True,
                            env=env)
    try:
        first = None
        end = time.monotonic() + DEADLINE
        while first is None and time.monotonic() < end:
            first = rx.recv_match(type="SET_POSITION_TARGET_LOCAL_NED", blocking=True, timeout=0.1)
        assert first is not None, "no setpoint arrived"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=DEADLINE)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130
    assert err.strip().splitlines()[-1] == "tofly: interrupted"
    got = []
    while (m := rx.recv_match(type="SET_POSITION_TARGET_LOCAL_NED", blocking=True, timeout=0.2)) is not None:
        got.append(m)
    # Stopped well before the end of the 5.5 s flight (275 setpoints at 50 Hz).
    assert len(got) + 1 < 200
    rx.close()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["missing.json"], "cannot read trajectory file"),
        (["bad.json"], "cannot parse trajectory JSON"),
        (["trajectory.json", "--rate", "-50"], "rate must be finite and > 0"),
        (["trajectory.json", "--url", "bogus:1"], "unsupported MAVLink URL"),
        (["trajectory.json", "--url", "udpout:no-such-host.invalid:14550"], "cannot resolve"),
        (["trajectory.json", "--url", "udp:127.0.0.1:{port}"], "listens for the vehicle"),
        (["trajectory.json", "--url", "udpin:192.0.2.1:14550", "--wait-heartbeat"],
         "cannot open the MAVLink connection"),
    ],
)
def test_stream_bad_input_exits_2_with_one_line_and_sends_nothing(tmp_path, capsys, args, message):
    _trajectory(tmp_path, SHORT)
    (tmp_path / "bad.json").write_text('{"t": [0, 1], "position": ')
    rx, port = _receiver()
    argv = ["stream", str(tmp_path / args[0]), *[a.format(port=port) for a in args[1:]]]
    if "--url" not in argv:
        argv += ["--url", f"udpout:127.0.0.1:{port}"]
    capsys.readouterr()
    assert main(argv) == 2
    assert message in _error_line(capsys.readouterr().err)
    assert rx.recv_match(blocking=True, timeout=0.1) is None
    rx.close()


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_export_writes_a_bag_of_the_planned_flight(tmp_path, capsys, storage):
    traj = _trajectory(tmp_path, SHORT)
    capsys.readouterr()
    bag = tmp_path / "bag"
    assert main(["export", str(traj), "--rosbag", str(bag), "--storage", storage, "--frame-id", "odom",
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    n = len(json.loads(traj.read_text())["t"])
    assert summary["path"] == str(bag) and summary["storage"] == storage and summary["points"] == n
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts == {"/tofly/trajectory": 1, "/tofly/path": 1, "/tofly/pose": n}
    # Again without --force: refused, the bag kept; with it: replaced.
    assert main(["export", str(traj), "--rosbag", str(bag)]) == 2
    assert "--force" in _error_line(capsys.readouterr().err)
    assert main(["export", str(traj), "--rosbag", str(bag), "--force"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag", "trajectory.json"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["missing.json", "--rosbag", "bag"], "cannot read trajectory file"),
        (["bad.json", "--rosbag", "bag"], "cannot parse trajectory JSON"),
        (["trajectory.json", "--rosbag", "bag", "--rate", "-5"], "rate must be finite and > 0"),
        (["trajectory.json", "--rosbag", "file/bag"], "Not a directory"),
        (["trajectory.json", "--rosbag", "file"], "not a directory"),
        (["trajectory.json", "--rosbag", "bag", "--frame-id", "/map"], "frame_id"),
        (["trajectory.json", "--rosbag", "bag", "--storage", "bag1"], "invalid choice"),
    ],
)
def test_export_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, args, message):
    _trajectory(tmp_path, SHORT)
    (tmp_path / "bad.json").write_text("[")
    (tmp_path / "file").write_text("x")
    before = sorted(p.name for p in tmp_path.iterdir())
    capsys.readouterr()
    argv = ["export", *[str(tmp_path / a) if i in (0, 2) else a for i, a in enumerate(args)]]
    rc = None
    try:
        rc = main(argv)
    except SystemExit as e:  # argparse's usage errors
        rc = e.code
    assert rc == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == before
