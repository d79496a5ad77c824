"""MAVLink offboard streaming of a trajectory (PX4): :func:`stream`, and ``tofly stream`` on top of it.

What is sent
------------
- ``SET_POSITION_TARGET_LOCAL_NED`` in ``MAV_FRAME_LOCAL_NED`` with position, velocity, acceleration
  and yaw (``type_mask`` :data:`TYPE_MASK`: only the yaw rate is ignored; the acceleration is an
  acceleration, not a force), converted from tofly's ENU (:mod:`tofly.io.frames`:
  ``(x, y, z) → (y, x, −z)``). ``time_boot_ms`` carries the setpoint's time along the trajectory, ms.
  The yaw is the heading along the horizontal velocity, held while the drone hovers
  (:func:`tofly.io.frames.tangent_yaw`, below :data:`~tofly.io.frames.HOVER_SPEED`), in NED: from
  north, clockwise. The positions are tofly's local frame as is: its origin must be PX4's local origin.
- ``HEARTBEAT`` at 1 Hz from the start of the stream, as ``MAV_TYPE_ONBOARD_CONTROLLER`` (autopilot
  ``MAV_AUTOPILOT_INVALID``) from component ``MAV_COMP_ID_ONBOARD_COMPUTER`` (191) of system 255. Not
  ``MAV_TYPE_GCS``: PX4 counts GCS heartbeats for its data-link-loss failsafe, so a GCS that stops with
  the stream would trigger it, and tofly would pose as the user's ground station.

When
----
Setpoint ``k`` is due at ``t_k`` of the trajectory: the times of :func:`tofly.io.samples.grid_times`,
``k / rate`` and then the duration, so the last message is the final state and there are
``floor(duration · rate) + 1`` messages, one more when the duration is not a multiple of the period.
Each is sent when a monotonic clock reaches ``start + t_k``, the start measured once: waiting never adds
up, so the stream does not drift; a late message goes out at once (none is skipped). Everything is
sampled and converted before the first message. After the last one the stream stops (PX4 then keeps
the last setpoint until its offboard-loss timeout, ``COM_OF_LOSS_T``, and its failsafe takes over); on
Ctrl-C it stops at once, sending nothing more.

Offboard
--------
With ``wait_heartbeat`` the stream first waits for a vehicle's heartbeat (anything but a GCS or an
onboard controller) and addresses that system and component. ``request_offboard`` (which waits too)
then streams the first setpoint for ``warmup_s`` (PX4 accepts OFFBOARD only while setpoints arrive,
faster than 2 Hz), sends ``MAV_CMD_DO_SET_MODE`` with ``MAV_MODE_FLAG_CUSTOM_MODE_ENABLED`` and PX4's
custom main mode OFFBOARD (6), repeated every second until a ``COMMAND_ACK``, keeps streaming that
setpoint meanwhile, and starts the trajectory once the mode is accepted. tofly never arms the vehicle.

pymavlink (``pip install 'tofly[mavlink]'``) is imported when a stream starts, not with this module.
"""

from __future__ import annotations

import math
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import non_negative_float, positive_float, show
from ..errors import InvalidInputError, OutputError, ToflyError
from ..trajectory import Flight
from .frames import HOVER_SPEED, enu_to_ned, tangent_yaw, yaw_enu_to_ned
from .samples import grid_times

__all__ = [
    "HEARTBEAT_PERIOD",
    "PX4_OFFBOARD",
    "TYPE_MASK",
    "Setpoints",
    "StreamReport",
    "check_url",
    "open_connection",
    "setpoints",
    "stream",
]

#: ``POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE``: position, velocity, acceleration and yaw are used.
TYPE_MASK = 2048
#: ``MAV_FRAME_LOCAL_NED``.
FRAME_LOCAL_NED = 1
#: Seconds between heartbeats: MAVLink's 1 Hz.
HEARTBEAT_PERIOD = 1.0
#: PX4's custom main mode OFFBOARD (``PX4_CUSTOM_MAIN_MODE_OFFBOARD``), param 2 of DO_SET_MODE.
PX4_OFFBOARD = 6
#: PX4 leaves offboard when setpoints come slower than 2 Hz; a stream asking for OFFBOARD must be faster.
PX4_MIN_RATE = 2.0
#: Longest wait, s, between two looks at the incoming messages while waiting for a heartbeat or an ACK.
POLL = 0.01
#: URL schemes of pymavlink's network links; the others (logs, serial devices) are not offered.
SCHEMES = ("udpout", "udpin", "udp", "udpbcast", "tcp", "tcpin")
#: The schemes that listen: they learn the vehicle's address from its first message.
LISTENING = ("udpin", "udp", "tcpin")

# MAVLink constants (common.xml), so that the module does not import pymavlink to define them.
_MAV_TYPE_GCS = 6
_MAV_TYPE_ONBOARD_CONTROLLER = 18
_MAV_AUTOPILOT_INVALID = 8
_MAV_STATE_ACTIVE = 4
_MAV_COMP_ID_ONBOARD_COMPUTER = 191
_MAV_CMD_DO_SET_MODE = 176
_MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
_MAV_RESULT_ACCEPTED = 0
_MAV_RESULT_IN_PROGRESS = 5


@dataclass(frozen=True)
class Setpoints:
    """The messages of a stream, in NED: ``time`` (N,) s along the trajectory; ``position``,
    ``velocity``, ``acceleration`` (N, 3); ``yaw`` (N,) rad from north, clockwise, in ``[−π, π)``."""

    time: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    yaw: np.ndarray


@dataclass(frozen=True)
class StreamReport:
    """What :func:`stream` sent.

    Attributes
    ----------
    setpoints : int
        Trajectory setpoints (the warm-up's not counted).
    warmup_setpoints : int
        Copies of the first setpoint sent before the OFFBOARD request was accepted.
    heartbeats : int
    target_system, target_component : int
        Whom the setpoints were addressed to.
    offboard : bool
        Whether OFFBOARD mode was requested and accepted.
    max_late_s : float
        The largest delay of a setpoint behind its due time, s (monotonic clock).
    """

    setpoints: int
    warmup_setpoints: int
    heartbeats: int
    target_system: int
    target_component: int
    offboard: bool
    max_late_s: float


def setpoints(traj: Flight, rate_hz: float = 50.0, *, hover_speed: float = HOVER_SPEED) -> Setpoints:
    """The setpoints that :func:`stream` sends for ``traj`` at ``rate_hz``: sampled at
    :func:`~tofly.io.samples.grid_times` and converted to NED, with the tangent yaw."""
    t = grid_times(traj.duration, rate_hz)
    s = traj.sample(t)
    yaw = yaw_enu_to_ned(tangent_yaw(s.velocity, hover_speed))
    return Setpoints(t, enu_to_ned(s.position), enu_to_ned(s.velocity), enu_to_ned(s.acceleration), yaw)


def _mavutil() -> Any:
    try:
        from pymavlink import mavutil
    except ImportError:
        raise ToflyError("MAVLink streaming needs pymavlink: pip install 'tofly[mavlink]'") from None
    return mavutil


def check_url(url: str, *, listening_ok: bool = True) -> tuple[str, str, int]:
    """``url`` split into (scheme, host, port), or InvalidInputError saying why it will not do.

    Accepted: ``udpout:HOST:PORT``, ``udpin:``/``udp:HOST:PORT`` (listen), ``udpbcast:``, ``tcp:HOST:PORT``
    and ``tcpin:``. The host is resolved here: pymavlink would drop every packet to an unknown host
    silently. A listening URL sends only once the vehicle has spoken, so it needs ``listening_ok``
    (that is, waiting for the heartbeat).
    """
    if not isinstance(url, str):
        raise InvalidInputError(f"the MAVLink URL must be text, got {show(url)}")
    scheme, _, rest = url.partition(":")
    if scheme not in SCHEMES:
        raise InvalidInputError(
            f"unsupported MAVLink URL {url!r}: give udpout:HOST:PORT (send to the vehicle), udpin:HOST:PORT "
            "or udp:HOST:PORT (listen for it), tcp:HOST:PORT or tcpin:HOST:PORT"
        )
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise InvalidInputError(f"MAVLink URL {url!r}: give HOST:PORT with a port in 1..65535")
    try:
        socket.getaddrinfo(host, int(port))
    except OSError as exc:
        why = exc.strerror or exc
        raise InvalidInputError(f"MAVLink URL {url!r}: cannot resolve {host!r}: {why}") from None
    if scheme in LISTENING and not listening_ok:
        raise InvalidInputError(
            f"{url!r} listens for the vehicle and can send only once it has heard from it: wait for its "
            "heartbeat (--wait-heartbeat), or send to it with udpout:HOST:PORT"
        )
    return scheme, host, int(port)


def open_connection(url: str, *, source_system: int = 255,
                    source_component: int = _MAV_COMP_ID_ONBOARD_COMPUTER) -> Any:
    """A pymavlink connection for ``url`` (checked by :func:`check_url`), or InvalidInputError."""
    check_url(url)
    mavutil = _mavutil()
    try:
        return mavutil.mavlink_connection(url, source_system=source_system, source_component=source_component)
    except (ValueError, OSError) as exc:
        raise InvalidInputError(f"cannot open the MAVLink connection {url!r}: {exc}") from None


class _Pacer:
    """Stream time on a monotonic clock since the start, with the 1 Hz heartbeat sent when due."""

    def __init__(self, conn: Any, clock: Callable[[], float], sleep: Callable[[float], None]) -> None:
        self.conn, self.clock, self.sleep = conn, clock, sleep
        self.start = clock()
        self.heartbeats = 0
        self.next_beat = 0  # heartbeat j is due at j · HEARTBEAT_PERIOD

    def now(self) -> float:
        return self.clock() - self.start

    def until(self, t: float) -> float:
        """Wait until stream time ``t``, sending the heartbeats due before it; return the lateness, s.

        A heartbeat is due at a whole number of periods from the start; after a stall the missed ones
        are dropped, not sent in a burst.
        """
        while True:
            now = self.now()
            due = self.next_beat * HEARTBEAT_PERIOD
            if due <= min(now, t):
                self.conn.mav.heartbeat_send(_MAV_TYPE_ONBOARD_CONTROLLER, _MAV_AUTOPILOT_INVALID, 0, 0,
                                             _MAV_STATE_ACTIVE)
                self.heartbeats += 1
                self.next_beat = max(self.next_beat + 1, math.floor(now / HEARTBEAT_PERIOD) + 1)
                continue
            if now >= t:
                return now - t
            self.sleep(min(t, due) - now)


def _send_setpoint(conn: Any, sp: Setpoints, k: int, target: tuple[int, int], t_ms: int) -> None:
    p, v, a = sp.position[k], sp.velocity[k], sp.acceleration[k]
    conn.mav.set_position_target_local_ned_send(
        t_ms, target[0], target[1], FRAME_LOCAL_NED, TYPE_MASK,
        p[0], p[1], p[2], v[0], v[1], v[2], a[0], a[1], a[2], sp.yaw[k], 0.0,
    )


def _wait_vehicle(conn: Any, url: str, pacer: _Pacer, timeout: float, system: int | None) -> tuple[int, int]:
    """Poll for a vehicle's HEARTBEAT (heartbeats going out meanwhile): its (system, component)."""
    end = pacer.now() + timeout
    while True:
        m = conn.recv_match(type="HEARTBEAT", blocking=False)
        if m is not None and m.type not in (_MAV_TYPE_GCS, _MAV_TYPE_ONBOARD_CONTROLLER) \
                and m.autopilot != _MAV_AUTOPILOT_INVALID \
                and (system is None or m.get_srcSystem() == system):
            return m.get_srcSystem(), m.get_srcComponent()
        if m is not None:
            continue
        if pacer.now() >= end:
            raise OutputError(f"no vehicle HEARTBEAT on {url} within {show(timeout)} s")
        pacer.until(min(pacer.now() + POLL, end))


def stream(
    traj: Flight,
    url: str,
    rate_hz: float = 50.0,
    *,
    wait_heartbeat: bool = False,
    request_offboard: bool = False,
    heartbeat_timeout: float = 10.0,
    warmup_s: float = 1.0,
    ack_timeout: float = 5.0,
    target_system: int | None = None,
    target_component: int | None = None,
    source_system: int = 255,
    source_component: int = _MAV_COMP_ID_ONBOARD_COMPUTER,
    hover_speed: float = HOVER_SPEED,
    progress: Callable[[str], None] | None = None,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> StreamReport:
    """Stream ``traj`` to a flight controller as MAVLink offboard setpoints (the module's docstring).

    Parameters
    ----------
    traj : Flight
        The trajectory, in tofly's ENU (for example :func:`tofly.io.read_trajectory_json` of a file).
    url : str
        pymavlink link: ``udpout:HOST:PORT`` sends to the vehicle; ``udpin:``/``udp:HOST:PORT`` listen
        and learn the vehicle's address from its first message (so they need ``wait_heartbeat``);
        ``tcp:HOST:PORT``. PX4 SITL's offboard link: ``udp:127.0.0.1:14540`` with ``wait_heartbeat``, or
        ``udpout:127.0.0.1:14580``.
    rate_hz : float
        Setpoints a second (50 by default; PX4 needs more than 2).
    wait_heartbeat : bool
        First wait up to ``heartbeat_timeout`` s for a vehicle's heartbeat, and address it.
    request_offboard : bool
        Also switch the vehicle to OFFBOARD after ``warmup_s`` s of setpoints; waits for the
        ``COMMAND_ACK`` up to ``ack_timeout`` s.
    target_system, target_component : int, optional
        Whom to address (default: the heartbeat's sender, or 1 and 1 without waiting).
    source_system, source_component : int
        This end's MAVLink ids (default 255 and 191, an onboard computer).
    hover_speed : float
        Horizontal speed, m/s, below which the yaw is held.
    progress : callable, optional
        Called with a line of text at each stage once the link is open: waiting for the vehicle, the
        vehicle found, OFFBOARD accepted, the trajectory starting.
    clock, sleep : callables
        The monotonic clock (s) and the sleep; tests pass a faster clock and the matching sleep.

    Returns
    -------
    StreamReport

    Raises
    ------
    InvalidInputError
        A bad URL or rate, too many setpoints (:data:`~tofly.defaults.MAX_SAMPLES`), or a listening
        URL without ``wait_heartbeat``. Nothing is sent then.
    OutputError
        No vehicle heartbeat in time, or the vehicle refused or did not answer the OFFBOARD request.
    KeyboardInterrupt
        Ctrl-C: the stream stops at once and the link is closed.
    """
    rate = positive_float("rate", rate_hz)
    wait = bool(wait_heartbeat or request_offboard)
    if request_offboard and rate <= PX4_MIN_RATE:
        raise InvalidInputError(
            f"OFFBOARD needs setpoints faster than {PX4_MIN_RATE:g} Hz (PX4), got {show(rate)} Hz"
        )
    timeout = positive_float("heartbeat_timeout", heartbeat_timeout)
    warmup = non_negative_float("warmup_s", warmup_s)
    ack_wait = positive_float("ack_timeout", ack_timeout)
    check_url(url, listening_ok=wait)
    sp = setpoints(traj, rate, hover_speed=hover_speed)  # everything computed before anything is sent
    say = progress if progress is not None else (lambda _: None)
    conn = open_connection(url, source_system=source_system, source_component=source_component)
    try:
        pacer = _Pacer(conn, clock, sleep)
        target = (1 if target_system is None else target_system,
                  1 if target_component is None else target_component)
        if wait:
            say(f"waiting up to {show(timeout)} s for a vehicle's heartbeat on {url}")
            found = _wait_vehicle(conn, url, pacer, timeout, target_system)
            target = (found[0] if target_system is None else target_system,
                      found[1] if target_component is None else target_component)
            say(f"vehicle: system {found[0]}, component {found[1]}")
        warm = 0
        if request_offboard:
            warm = _request_offboard(conn, pacer, sp, target, rate, warmup, ack_wait)
            say(f"OFFBOARD accepted after {warm} warm-up setpoints")
        say(f"streaming {len(sp.time)} setpoints over {sp.time[-1]:.3f} s at {show(rate)} Hz to {url} "
            "(Ctrl-C stops)")
        t0 = pacer.now()
        late = 0.0
        for k, t in enumerate(sp.time.tolist()):
            late = max(late, pacer.until(t0 + t))
            _send_setpoint(conn, sp, k, target, round(t * 1000.0))
        return StreamReport(len(sp.time), warm, pacer.heartbeats, target[0], target[1], request_offboard,
                            late)
    finally:
        conn.close()


def _request_offboard(conn: Any, pacer: _Pacer, sp: Setpoints, target: tuple[int, int], rate: float,
                      warmup: float, ack_wait: float) -> int:
    """Stream the first setpoint for ``warmup`` s, then request OFFBOARD until it is acknowledged;
    return the number of warm-up setpoints sent."""
    t0 = pacer.now()
    sent = 0

    def tick() -> None:
        nonlocal sent
        pacer.until(t0 + sent / rate)
        _send_setpoint(conn, sp, 0, target, 0)
        sent += 1

    while sent < max(1, math.ceil(warmup * rate)):
        tick()
    asked_at = -math.inf
    deadline = pacer.now() + ack_wait
    while True:
        if pacer.now() - asked_at >= 1.0:
            conn.mav.command_long_send(target[0], target[1], _MAV_CMD_DO_SET_MODE, 0,
                                       _MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_OFFBOARD, 0, 0, 0, 0, 0)
            asked_at = pacer.now()
        while (m := conn.recv_match(type="COMMAND_ACK", blocking=False)) is not None:
            if m.command != _MAV_CMD_DO_SET_MODE or m.get_srcSystem() != target[0]:
                continue
            if m.result == _MAV_RESULT_ACCEPTED:
                return sent
            if m.result != _MAV_RESULT_IN_PROGRESS:
                name = _mavutil().mavlink.enums["MAV_RESULT"].get(m.result)
                raise OutputError(f"the vehicle refused OFFBOARD mode: {name.name if name else m.result}")
        if pacer.now() >= deadline:
            raise OutputError(f"no COMMAND_ACK to the OFFBOARD request within {show(ack_wait)} s")
        tick()
