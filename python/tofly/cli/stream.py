"""``tofly stream``: a trajectory file streamed to a flight controller as MAVLink offboard setpoints.

The library half is :func:`tofly.io.mavlink.stream` (what is sent, when, and the OFFBOARD request);
this module reads the file, passes the options and prints what was sent. Progress goes to stderr once
the link is open (``--quiet`` silences it). Ctrl-C stops the stream at once (exit 130); every other
failure exits 2 with one line, and bad input (file, rate, URL) is refused before anything is sent.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

from ..io.mavlink import stream
from ..io.samples import read_trajectory_json
from ._common import Subparsers

#: Default ``--rate``, Hz: PX4's offboard examples stream at 20–50 Hz, and 50 Hz is the rate at which
#: ``tofly survey`` samples its files.
DEFAULT_RATE = 50.0


def add_parser(sub: Subparsers) -> None:
    """Register ``tofly stream``."""
    p = sub.add_parser(
        "stream", help="stream a trajectory.json to PX4 as MAVLink offboard setpoints",
        description="Send SET_POSITION_TARGET_LOCAL_NED (position, velocity, acceleration, yaw; NED) at "
                    "--rate along the trajectory, with a 1 Hz HEARTBEAT, and stop at its end.",
    )
    p.add_argument("trajectory", help="a trajectory.json (tofly survey, tofly plan --trajectory)")
    p.add_argument("--url", required=True,
                   help="pymavlink link: udpout:HOST:PORT sends to the vehicle; udp:HOST:PORT or "
                        "udpin:HOST:PORT listen for it (with --wait-heartbeat); tcp:HOST:PORT. PX4 SITL: "
                        "udp:127.0.0.1:14540 --wait-heartbeat")
    p.add_argument("--rate", type=float, default=DEFAULT_RATE,
                   help=f"setpoints a second (default {DEFAULT_RATE:g}; PX4 needs more than 2)")
    p.add_argument("--wait-heartbeat", action="store_true",
                   help="first wait for the vehicle's heartbeat and address it")
    p.add_argument("--offboard", action="store_true",
                   help="switch the vehicle to OFFBOARD (after --warmup s of setpoints; implies "
                        "--wait-heartbeat). tofly never arms it")
    p.add_argument("--heartbeat-timeout", type=float, default=10.0,
                   help="seconds to wait for the vehicle (default 10)")
    p.add_argument("--warmup", type=float, default=1.0,
                   help="seconds of the first setpoint before the OFFBOARD request (default 1)")
    p.add_argument("--target-system", type=int, default=None, help="MAVLink system to address")
    p.add_argument("--target-component", type=int, default=None, help="MAVLink component to address")
    p.add_argument("--json", action="store_true", help="print a machine-readable summary")
    p.add_argument("--quiet", action="store_true", help="nothing on stderr while streaming")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Read the trajectory, stream it and print what was sent."""
    traj = read_trajectory_json(args.trajectory)

    def say(line: str) -> None:
        if not args.quiet:
            print(f"tofly: {line}", file=sys.stderr)

    report = stream(traj, args.url, args.rate, wait_heartbeat=args.wait_heartbeat,
                    request_offboard=args.offboard, heartbeat_timeout=args.heartbeat_timeout,
                    warmup_s=args.warmup, target_system=args.target_system,
                    target_component=args.target_component, progress=say)
    summary = {"trajectory": args.trajectory, "url": args.url, "rate_hz": args.rate,
               "duration_s": traj.duration, **dataclasses.asdict(report)}
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"tofly stream: {report.setpoints} setpoints over {traj.duration:.3f} s at {args.rate:g} Hz "
          f"to {args.url}")
    print(f"  addressed     system {report.target_system}, component {report.target_component}")
    if report.offboard:
        print(f"  offboard      accepted after {report.warmup_setpoints} warm-up setpoints")
    print(f"  heartbeats    {report.heartbeats}")
    print(f"  latest        {1000 * report.max_late_s:.1f} ms behind schedule")
    return 0
