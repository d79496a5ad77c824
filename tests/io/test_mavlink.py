"""MAVLink offboard streaming (``tofly.io.mavlink.stream``), received by real pymavlink on 127.0.0.1.

The stream runs in a thread on a clock :data:`SPEED` times faster than real time (the ``clock`` and
``sleep`` it takes), or on a simulated clock where the timing itself is under test; the test end is a
pymavlink connection on a port the system chose, read with bounded loops (:data:`DEADLINE`). What it
decodes is compared with the trajectory sampled at the message times and converted to NED here, by
``(x, y, z) → (y, x, −z)`` and the compass yaw ``atan2(v_east, v_north)``, not by tofly's functions.

Float32: MAVLink carries positions, velocities, accelerations and the yaw as float32, which rounds to
nearest: the error is at most half a unit in the last place, ``|x| · 2⁻²⁴``, below 1e-6 for these
metre-sized values and below 1e-3 for any coordinate up to 16 km (2¹⁴ m). The tests check both the
1e-3 of the issue and that float32 rounding bound (1 ulp, to absorb a float64 rounding unit).
"""

from __future__ import annotations

import math
import socket
import threading
import time
from typing import Any

import numpy as np
import pytest
import tofly
from cases import PAPER
from pymavlink import mavutil
from tofly.errors import InvalidInputError, OutputError
from tofly.io.mavlink import TYPE_MASK, stream

L = mavutil.mavlink
#: The test clock runs this much faster than real time: a 5.5 s trajectory streams in 0.55 s.
SPEED = 10.0
#: Longest a test waits for the stream, s of real time.
DEADLINE = 5.0
#: The issue's tolerance on the decoded fields (see the module docstring for float32).
FIELD_TOL = 1e-3
#: A climbing turn, at rest at both ends: it starts and ends in a hover, so the yaw is held there.
WAYPOINTS = np.array([[0.0, 0.0, 10.0], [10.0, 0.0, 12.0], [10.0, 8.0, 12.0]])


@pytest.fixture(scope="module")
def traj() -> tofly.Trajectory:
    return tofly.plan(WAYPOINTS, **PAPER)


class FastClock:
    """A monotonic clock running SPEED times faster than real time, and the sleep that goes with it."""

    def clock(self) -> float:
        return time.monotonic() * SPEED

    def sleep(self, s: float) -> None:
        time.sleep(max(s, 0.0) / SPEED)


def receiver() -> tuple[Any, int]:
    """A listening pymavlink connection on a free port of 127.0.0.1, and the port."""
    rx = mavutil.mavlink_connection("udpin:127.0.0.1:0")
    # Room for a whole accelerated stream, should the reader fall behind (capped by the system).
    rx.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    return rx, rx.port.getsockname()[1]


class Streamer(threading.Thread):
    """``stream(*args, **kwargs)`` in a thread, keeping its result or its exception."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(daemon=True)
        self.args, self.kwargs = args, kwargs
        self.result: Any = None
        self.error: BaseException | None = None

    def run(self) -> None:
        try:
            self.result = stream(*self.args, **self.kwargs)
        except BaseException as e:  # noqa: BLE001 - handed to the test
            self.error = e


def collect(rx: Any, thread: threading.Thread, react=None) -> list[Any]:
    """Every message until the thread has ended and the socket is drained, within DEADLINE."""
    msgs = []
    end = time.monotonic() + DEADLINE
    while time.monotonic() < end:
        m = rx.recv_match(blocking=True, timeout=0.05)
        if m is None:
            if not thread.is_alive():
                break
            continue
        if m.get_type() == "BAD_DATA":
            continue
        msgs.append(m)
        if react is not None:
            react(m)
    thread.join(timeout=DEADLINE)
    assert not thread.is_alive(), "the stream did not end"
    return msgs


def expected_count(duration: float, rate: float) -> int:
    """floor(duration · rate) + 1 grid times k / rate, and the end if it is not one of them (1 ns)."""
    k = math.floor(duration * rate)
    return k + 1 + (1 if duration - k / rate > 1e-9 else 0)


def message_times(duration: float, rate: float) -> np.ndarray:
    n = expected_count(duration, rate)
    return np.append(np.arange(n - 1) / rate, duration)


def compass_yaw(v_enu: np.ndarray, hover: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """NED yaw from north, clockwise, of the horizontal velocity, and where the drone moves."""
    return np.arctan2(v_enu[:, 0], v_enu[:, 1]), np.hypot(v_enu[:, 0], v_enu[:, 1]) >= hover


def check_fields(sp: list[Any], traj: tofly.Trajectory, t: np.ndarray) -> None:
    """The decoded setpoints are the trajectory at ``t``, in NED."""
    s = traj.sample(t)
    ned = {name: np.column_stack([getattr(s, name)[:, 1], getattr(s, name)[:, 0], -getattr(s, name)[:, 2]])
           for name in ("position", "velocity", "acceleration")}
    got = {
        "position": np.array([[m.x, m.y, m.z] for m in sp]),
        "velocity": np.array([[m.vx, m.vy, m.vz] for m in sp]),
        "acceleration": np.array([[m.afx, m.afy, m.afz] for m in sp]),
    }
    for name, want in ned.items():
        err = np.abs(got[name] - want)
        assert err.max() <= FIELD_TOL, name
        assert np.all(err <= np.abs(want) * 2.0**-23 + 1e-30), name  # float32 rounding, 1 ulp
    yaw, moving = compass_yaw(s.velocity)
    got_yaw = np.array([m.yaw for m in sp])
    assert np.all((got_yaw >= -math.pi - 1e-6) & (got_yaw <= math.pi + 1e-6))
    d = np.abs(np.remainder(got_yaw - yaw + math.pi, 2 * math.pi) - math.pi)
    assert d[moving].max() <= 1e-6  # float32 of an angle below π: 2e-7
    # Hovering (the start and the end here): the heading of the nearest moving message before, or for
    # the start, the first one that moves.
    first = int(np.argmax(moving))
    for k in np.flatnonzero(~moving):
        ref = max([j for j in range(k) if moving[j]], default=first)
        assert got_yaw[k] == got_yaw[ref], k
    assert not moving[0] and not moving[-1]  # both ends hover, so the hold was exercised


def test_the_stream_is_the_trajectory_in_ned_at_the_rate_with_heartbeats(traj):
    rx, port = receiver()
    rate = 50.0
    fast = FastClock()
    th = Streamer(traj, f"udpout:127.0.0.1:{port}", rate, clock=fast.clock, sleep=fast.sleep)
    th.start()
    msgs = collect(rx, th)
    assert th.error is None, th.error
    sp = [m for m in msgs if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    hb = [m for m in msgs if m.get_type() == "HEARTBEAT"]
    n = expected_count(traj.duration, rate)
    assert len(sp) == n == th.result.setpoints
    assert {m.coordinate_frame for m in sp} == {L.MAV_FRAME_LOCAL_NED}
    # Position, velocity, acceleration and yaw used; the yaw rate ignored; an acceleration, not a force.
    assert TYPE_MASK == L.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
    assert {m.type_mask for m in sp} == {TYPE_MASK}
    assert {(m.target_system, m.target_component) for m in sp} == {(1, 1)}
    t = message_times(traj.duration, rate)
    assert [m.time_boot_ms for m in sp] == [round(x * 1000) for x in t]
    check_fields(sp, traj, t)
    # The last message is the final state: the last waypoint, at rest.
    assert np.allclose([sp[-1].y, sp[-1].x, -sp[-1].z], WAYPOINTS[-1], rtol=0, atol=FIELD_TOL)
    # Heartbeats at 1 Hz from the start: heartbeat j before the first setpoint due at j s or later.
    assert len(hb) == math.floor(traj.duration) + 1 == th.result.heartbeats
    assert {(m.type, m.autopilot) for m in hb} == {(L.MAV_TYPE_ONBOARD_CONTROLLER, L.MAV_AUTOPILOT_INVALID)}
    sources = {(m.get_srcSystem(), m.get_srcComponent()) for m in msgs}
    assert sources == {(255, L.MAV_COMP_ID_ONBOARD_COMPUTER)}
    order = [m.get_type() for m in msgs]
    for j in range(len(hb)):
        first_due = int(np.argmax(t >= j))
        before = [i for i, name in enumerate(order) if name == "HEARTBEAT"][j]
        assert order[:before].count("SET_POSITION_TARGET_LOCAL_NED") == first_due, j
    rx.close()


class SimClock:
    """A simulated monotonic clock: ``sleep`` moves it on by the time asked plus ``oversleep`` (a real
    sleep always wakes late), and once by ``stall`` s at the ``stall_at``-th sleep."""

    def __init__(self, oversleep: float, stall: float = 0.0, stall_at: int = -1) -> None:
        self.now = 1000.0
        self.oversleep, self.stall, self.stall_at = oversleep, stall, stall_at
        self.sleeps = 0

    def clock(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.now += max(s, 0.0) + self.oversleep + (self.stall if self.sleeps == self.stall_at else 0.0)
        self.sleeps += 1
        time.sleep(0.0005)  # let the receiver run; the simulated clock does not see it


def test_waking_late_never_adds_up(traj):
    """Each setpoint waits for start + t_k, so 0.7 ms of oversleep per wait delays every message by
    0.7 ms, not the last by n · 0.7 ms; a 0.5 s stall delays the messages due during it, which then go
    out at once, and the stream is back on time after it."""
    rate = 20.0
    n = expected_count(traj.duration, rate)
    for oversleep, stall in ((7e-4, 0.0), (7e-4, 0.5)):
        rx, port = receiver()
        sim = SimClock(oversleep, stall, stall_at=40)
        start = sim.now
        th = Streamer(traj, f"udpout:127.0.0.1:{port}", rate, clock=sim.clock, sleep=sim.sleep)
        th.start()
        msgs = collect(rx, th)
        assert th.error is None, th.error
        sp = [m for m in msgs if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
        assert len(sp) == n
        assert th.result.max_late_s == pytest.approx(oversleep + stall, abs=1e-9)
        # The stream ends one oversleep after the last due time, whatever the stall.
        assert sim.now - start == pytest.approx(traj.duration + oversleep, abs=1e-9)
        check_fields(sp, traj, message_times(traj.duration, rate))
        rx.close()


class Vehicle:
    """The test end as a PX4 vehicle (system 42): it answers the stream's heartbeats with its own, and
    DO_SET_MODE with ``result``."""

    def __init__(self, rx: Any, result: int) -> None:
        self.rx, self.result = rx, result
        self.beat_at = -math.inf
        self.commands: list[Any] = []
        self.rx.mav.srcSystem, self.rx.mav.srcComponent = 42, 1

    def beat(self) -> None:
        if time.monotonic() - self.beat_at > 0.05:
            self.rx.mav.heartbeat_send(L.MAV_TYPE_QUADROTOR, L.MAV_AUTOPILOT_PX4, 0, 0, L.MAV_STATE_STANDBY)
            self.beat_at = time.monotonic()

    def react(self, m: Any) -> None:
        self.beat()
        if m.get_type() == "COMMAND_LONG":
            self.commands.append(m)
            self.rx.mav.command_ack_send(m.command, self.result)


def test_offboard_is_requested_after_a_warmup_and_the_vehicle_is_addressed(traj):
    rx, port = receiver()
    rate = 50.0
    fast = FastClock()
    vehicle = Vehicle(rx, L.MAV_RESULT_ACCEPTED)
    th = Streamer(traj, f"udpout:127.0.0.1:{port}", rate, request_offboard=True, warmup_s=0.5,
                  clock=fast.clock, sleep=fast.sleep)
    th.start()
    msgs = collect(rx, th, vehicle.react)
    assert th.error is None, th.error
    report = th.result
    assert report.offboard and (report.target_system, report.target_component) == (42, 1)
    [cmd] = vehicle.commands
    assert cmd.command == L.MAV_CMD_DO_SET_MODE and (cmd.target_system, cmd.target_component) == (42, 1)
    assert cmd.param1 == L.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and cmd.param2 == 6  # PX4's OFFBOARD
    order = [m.get_type() for m in msgs]
    sp = [m for m in msgs if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    # Before the request: 0.5 s of the first setpoint (at least, as PX4 asks), stamped 0.
    warm = order[: order.index("COMMAND_LONG")].count("SET_POSITION_TARGET_LOCAL_NED")
    assert warm >= math.ceil(0.5 * rate)
    assert report.warmup_setpoints >= warm
    assert len(sp) == report.warmup_setpoints + expected_count(traj.duration, rate)
    first = sp[: report.warmup_setpoints]
    assert {(m.time_boot_ms, m.x, m.y, m.z) for m in first} == {(0, sp[0].x, sp[0].y, sp[0].z)}
    assert {(m.target_system, m.target_component) for m in sp} == {(42, 1)}
    check_fields(sp[report.warmup_setpoints:], traj, message_times(traj.duration, rate))
    rx.close()


def test_a_listening_url_streams_to_the_vehicle_that_spoke_first(traj):
    """``udp:HOST:PORT`` (PX4 SITL's ``udp:127.0.0.1:14540``) binds and learns the vehicle's address
    from its heartbeat."""
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    fast = FastClock()
    th = Streamer(traj, f"udp:127.0.0.1:{port}", 20.0, wait_heartbeat=True, clock=fast.clock,
                  sleep=fast.sleep)
    th.start()
    tx = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=7, source_component=1)
    vehicle = Vehicle(tx, L.MAV_RESULT_ACCEPTED)
    vehicle.rx.mav.srcSystem = 7
    end = time.monotonic() + DEADLINE
    msgs = []
    while th.is_alive() and time.monotonic() < end:
        vehicle.beat()  # until the stream answers
        m = tx.recv_match(blocking=True, timeout=0.02)
        if m is not None:
            msgs.append(m)
    msgs += collect(tx, th)
    assert th.error is None, th.error
    sp = [m for m in msgs if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    assert len(sp) == expected_count(traj.duration, 20.0)
    assert {(m.target_system, m.target_component) for m in sp} == {(7, 1)}
    tx.close()


def test_a_refused_offboard_request_stops_before_the_trajectory(traj):
    rx, port = receiver()
    fast = FastClock()
    vehicle = Vehicle(rx, L.MAV_RESULT_DENIED)
    th = Streamer(traj, f"udpout:127.0.0.1:{port}", 50.0, request_offboard=True, warmup_s=0.2,
                  clock=fast.clock, sleep=fast.sleep)
    th.start()
    msgs = collect(rx, th, vehicle.react)
    assert isinstance(th.error, OutputError) and "MAV_RESULT_DENIED" in str(th.error)
    sp = [m for m in msgs if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    assert sp and {m.time_boot_ms for m in sp} == {0}  # the warm-up only
    rx.close()


def test_no_vehicle_heartbeat_is_an_error_after_the_timeout(traj):
    rx, port = receiver()
    fast = FastClock()
    th = Streamer(traj, f"udpout:127.0.0.1:{port}", 50.0, wait_heartbeat=True, heartbeat_timeout=2.5,
                  clock=fast.clock, sleep=fast.sleep)
    th.start()
    msgs = collect(rx, th)  # our heartbeats only: a GCS-like end that never answers
    assert isinstance(th.error, OutputError) and "no vehicle HEARTBEAT" in str(th.error)
    assert {m.get_type() for m in msgs} == {"HEARTBEAT"} and len(msgs) == 3  # at 0, 1 and 2 s of 2.5
    rx.close()


def test_ctrl_c_stops_the_stream_at_once(traj):
    rx, port = receiver()
    fast = FastClock()
    calls = 0

    def sleep(s: float) -> None:
        nonlocal calls
        calls += 1
        if calls == 60:
            raise KeyboardInterrupt
        fast.sleep(s)

    th = Streamer(traj, f"udpout:127.0.0.1:{port}", 50.0, clock=fast.clock, sleep=sleep)
    th.start()
    msgs = collect(rx, th)
    assert isinstance(th.error, KeyboardInterrupt)
    sp = [m for m in msgs if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    assert 0 < len(sp) < expected_count(traj.duration, 50.0)
    # The setpoints sent are the first ones, in order, and nothing came after the interrupt.
    assert [m.time_boot_ms for m in sp] == [round(1000 * k / 50.0) for k in range(len(sp))]
    assert rx.recv_match(blocking=True, timeout=0.2) is None
    rx.close()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"url": "udpout:127.0.0.1:{port}", "rate_hz": -50.0}, "rate"),
        ({"url": "udpout:127.0.0.1:{port}", "rate_hz": math.nan}, "rate"),
        ({"url": "udpout:127.0.0.1:{port}", "rate_hz": 1.5, "request_offboard": True}, "faster than 2 Hz"),
        ({"url": "serial:/dev/ttyS0"}, "unsupported MAVLink URL"),
        ({"url": "udpout:127.0.0.1"}, "HOST:PORT"),
        ({"url": "udpout:127.0.0.1:70000"}, "HOST:PORT"),
        ({"url": "udpout:no-such-host.invalid:14550"}, "cannot resolve"),
        ({"url": "udp:127.0.0.1:{port}"}, "listens for the vehicle"),
        # pymavlink's own refusal: it cannot bind an address that is not this machine's (TEST-NET-1).
        ({"url": "udpin:192.0.2.1:14550", "wait_heartbeat": True}, "cannot open the MAVLink connection"),
    ],
)
def test_bad_options_are_refused_before_anything_is_sent(traj, kwargs, message):
    rx, port = receiver()
    kwargs = dict(kwargs)
    url = kwargs.pop("url").format(port=port)
    with pytest.raises(InvalidInputError, match=message):
        stream(traj, url, **kwargs)
    assert rx.recv_match(blocking=True, timeout=0.1) is None
    rx.close()
