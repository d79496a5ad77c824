"""``tofly fly``: a trajectory file flown in rotorpy's simulator, with a plot of the reference against the
flown path and a JSON summary of the tracking.

The library half is :func:`tofly.sim.track`; this module reads the ``trajectory.json`` (written by
``tofly plan --trajectory`` and ``tofly survey``), checks rotorpy and matplotlib before any work, flies it
and writes :data:`OUTPUTS` into ``--out`` through one staging directory (all of them or none).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..io.files import atomic_dir, check_not_inputs, check_out_dir
from ..io.samples import read_trajectory_json
from ..plots import figure, require_matplotlib
from ..sim import PRESETS, TRACKABLE_ERROR, TRACKABLE_SATURATION, TrackResult, Vehicle, track
from ..sim._rotorpy import require_rotorpy
from ..sim.track import DEFAULT_SETTLE
from ._common import Subparsers

#: The files that ``tofly fly`` writes into ``--out``.
OUTPUTS = ("fly.png", "summary.json")


def add_parser(sub: Subparsers) -> None:
    """Register ``tofly fly``."""
    p = sub.add_parser(
        "fly",
        help="fly a trajectory.json in rotorpy's simulator and measure the tracking",
        description="Fly a trajectory.json (tofly plan --trajectory, tofly survey) on a rotorpy vehicle with "
        "its stock SE3 controller, and write a plot of the reference against the flown path "
        f"and summary.json. Trackable: max error <= {TRACKABLE_ERROR:g} m and rotor saturation "
        f"<= {100 * TRACKABLE_SATURATION:g} %. Needs rotorpy: pip install 'tofly[sim]'.",
    )
    p.add_argument("trajectory", help="a trajectory.json, planned with gravity 0 0 -9.81 (rotorpy's)")
    p.add_argument(
        "--vehicle", choices=tuple(PRESETS), default="crazyflie", help="rotorpy vehicle (default crazyflie)"
    )
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--yaw", type=float, default=0.0, help="fixed yaw, rad (default 0: body x east)")
    p.add_argument("--rate", type=float, default=None,
                   help="simulator and controller rate, Hz (default 100, or what the vehicle's attitude gain "
                        "needs: 300 for crazyfliebrushless)")
    p.add_argument(
        "--settle",
        type=float,
        default=DEFAULT_SETTLE,
        help=f"seconds flown after the end, holding the final state (default {DEFAULT_SETTLE:g})",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Read, fly, plot and summarise; nothing is written unless every output is made."""
    require_rotorpy()  # both before any work, so that nothing is written without them
    require_matplotlib("tofly fly")
    out = Path(args.out)
    check_out_dir(out, files=OUTPUTS)
    check_not_inputs([out / name for name in OUTPUTS], [args.trajectory])
    traj = read_trajectory_json(args.trajectory)
    vehicle = Vehicle.preset(args.vehicle)
    result = track(traj, vehicle, yaw=args.yaw, rate_hz=args.rate, settle=args.settle)
    summary = {
        "trajectory": str(args.trajectory),
        "vehicle_description": vehicle.describe(),
        **result.as_dict(),
        "yaw_rad": args.yaw,
        "plot": str(out / "fly.png"),
    }
    with atomic_dir(out, inputs=[args.trajectory]) as d:
        plot_flight(result, d / "fly.png")
        (d / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    if args.json:
        print(json.dumps(summary, indent=2, allow_nan=False))
        return 0
    verdict = "trackable" if result.trackable() else "NOT trackable"
    print(f"tofly fly: {args.trajectory} on {vehicle.describe()}, rotorpy {result.controller}")
    print(f"  flight time        {result.duration:.3f} s (+{result.settle:g} s holding the end)")
    print(f"  peak thrust        {100 * result.thrust_fraction:.1f} % of the vehicle's")
    print(
        f"  max error          {result.max_error:.3f} m at t = {result.max_error_time:.2f} s "
        f"(rms {result.rms_error:.3f} m)"
    )
    print(f"  rotor saturation   {100 * result.saturation:.1f} % of the time")
    print(f"  max body rate      {result.max_body_rate:.2f} rad/s")
    print(f"  rotorpy            {result.exit_status}{'' if result.completed else ' (stopped early)'}")
    print(
        f"  verdict            {verdict} (max error <= {TRACKABLE_ERROR:g} m, saturation <= "
        f"{100 * TRACKABLE_SATURATION:g} %)"
    )
    print(f"  written to         {out}/")
    return 0


def plot_flight(r: TrackResult, png: Path) -> None:
    """The reference and the flown path from above and in 3-D, and the error and rotor speeds in time."""
    fig = figure((13, 8))
    top = fig.add_subplot(2, 2, 1)
    top.plot(*r.reference_position[:, :2].T, "k--", lw=1, label="reference")
    top.plot(*r.position[:, :2].T, color="tab:blue", lw=1.2, label="flown")
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("east (m)")
    top.set_ylabel("north (m)")
    top.set_title("from above")
    top.legend(loc="best", fontsize=8)
    ax3: Any = fig.add_subplot(2, 2, 2, projection="3d")
    ax3.plot(*r.reference_position.T, "k--", lw=1, label="reference")
    ax3.plot(*r.position.T, color="tab:blue", lw=1.2, label="flown")
    ax3.set_xlabel("east (m)")
    ax3.set_ylabel("north (m)")
    ax3.set_zlabel("up (m)")
    ax3.set_title(f"{r.vehicle}, rotorpy {r.controller}")
    err = fig.add_subplot(2, 2, 3)
    err.plot(r.time, r.error, color="tab:red", lw=1)
    err.axhline(TRACKABLE_ERROR, color="gray", ls=":", lw=1, label=f"{TRACKABLE_ERROR:g} m")
    err.axvline(r.duration, color="gray", ls="--", lw=0.8, label="end of the plan")
    err.set_xlabel("time (s)")
    err.set_ylabel("tracking error (m)")
    err.set_title(f"max {r.max_error:.3f} m, rms {r.rms_error:.3f} m")
    err.legend(loc="best", fontsize=8)
    err.grid(alpha=0.3)
    rot = fig.add_subplot(2, 2, 4)
    for i in range(r.rotor_speeds.shape[1]):
        rot.plot(r.time, r.rotor_speeds[:, i], lw=0.8, label=f"rotor {i + 1}")
    lo, hi = r.rotor_speed_range
    commanded = np.clip(r.commanded_rotor_speeds, lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo))
    rot.plot(r.time, commanded.max(axis=1), color="gray", lw=0.5, alpha=0.6, label="highest commanded")
    rot.axhline(hi, color="k", ls=":", lw=0.8, label="rotor limit")
    rot.set_xlabel("time (s)")
    rot.set_ylabel("rotor speed (rad/s)")
    rot.set_title(
        f"saturated {100 * r.saturation:.1f} % of the time, max body rate {r.max_body_rate:.1f} rad/s"
    )
    rot.legend(loc="best", fontsize=7)
    rot.grid(alpha=0.3)
    fig.savefig(png, dpi=110)
