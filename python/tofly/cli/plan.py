"""``tofly plan``: the minimum-time flight through a waypoint file, optionally sampled into a CSV
(``--csv``) and a ``trajectory.json`` (``--trajectory``, the input of ``tofly stream`` and ``tofly
export``), both on the same ``--dt`` grid and written together: both files or neither."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math

import numpy as np

from .._validate import show
from ..defaults import MAX_SAMPLES
from ..errors import InvalidInputError
from ..io.files import check_not_inputs
from ..io.readers import read_waypoints
from ..io.samples import TIME_EPS, write_trajectory_csv, write_trajectory_json
from ..planner import plan
from ._common import (
    Subparsers,
    add_limit_args,
    add_vehicle_args,
    gravity_of,
    ipopt_progress,
    limits_of,
    write_together,
)

#: Default ``--dt`` of the CSV, s: 100 samples a second, a usual rate for streaming setpoints to a
#: flight controller; a 30 s flight is then 3,001 rows, far below MAX_SAMPLES.
DEFAULT_DT = 0.01
#: Rows sampled and written at a time by ``--csv``: the CSV text of 10^7 rows would take gigabytes if
#: formatted at once.
CSV_SLICE = 100_000


def add_parser(sub: Subparsers) -> None:
    """Register ``tofly plan``."""
    p = sub.add_parser("plan", help="minimum-time flight through waypoints (paper, section III)")
    p.add_argument("waypoints", help="file of x, y, z rows in metres (CSV or whitespace)")
    add_vehicle_args(p)
    add_limit_args(p)
    p.add_argument("--method", choices=("optimal", "pmp", "nlp"), default="optimal",
                   help="optimal: exact segments, optimal waypoint velocities (default); pmp: exact "
                        "segments, the NLP's velocities; nlp: the paper's NLP")
    p.add_argument("--init", choices=("heuristic", "nlp"), default="heuristic",
                   help="start of the optimal method (default heuristic)")
    p.add_argument("--switching-points", type=int, default=1)
    p.add_argument("--speed-cap", type=float, default=None, help="speed cap at the waypoints, m/s")
    p.add_argument("--csv", help="write the sampled trajectory to this CSV file")
    p.add_argument("--trajectory", metavar="PATH",
                   help="write the sampled trajectory as trajectory.json (with the waypoints and segment "
                        "times) to this file, the input of tofly stream and tofly export")
    p.add_argument("--dt", type=float, default=DEFAULT_DT,
                   help=f"sample interval of --csv and --trajectory, s (default {DEFAULT_DT:g})")
    p.add_argument("--json", action="store_true", help="print a machine-readable summary")
    p.add_argument("--quiet", action="store_true", help="no IPOPT progress on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Plan the waypoints, write the CSV and the trajectory.json if asked, and print a summary."""
    if not (np.isfinite(args.dt) and args.dt > 0):
        raise InvalidInputError(f"--dt must be a positive number of seconds, got {show(args.dt)}")
    outputs = [p for p in (args.csv, args.trajectory) if p]
    check_not_inputs(outputs, [args.waypoints])
    wp = read_waypoints(args.waypoints)
    uses_nlp = args.method != "optimal" or args.init == "nlp"
    with ipopt_progress(not args.quiet and uses_nlp) as progress:
        traj = plan(wp, accel_max=args.accel_max, gravity=gravity_of(args), speed_cap=args.speed_cap,
                    method=args.method, init=args.init, switching_points=args.switching_points,
                    progress=progress, limits=limits_of(args))
    summary: dict[str, object] = {
        "method": traj.method,
        "waypoints": len(wp),
        "duration_s": traj.duration,
        "segment_durations_s": traj.segment_durations.tolist(),
    }
    if traj.nlp is not None:
        summary["nlp_duration_s"] = traj.nlp.total_time
        summary["nlp_iterations"] = traj.nlp.iterations
    if traj.optimizer is not None:
        summary["optimizer"] = dataclasses.asdict(traj.optimizer)
    if traj.limits is not None:
        summary["limits"] = traj.limits.as_dict()
    if traj.certificate is not None:
        summary["lower_bound_s"] = traj.certificate.lower_bound
    if outputs:
        # Rows: the multiples of dt below the duration, and the end.
        rows = math.ceil(traj.duration / args.dt) + 1
        if rows > MAX_SAMPLES:
            raise InvalidInputError(
                f"--dt {show(args.dt)} s gives {rows} rows over {show(traj.duration)} s, more than the "
                f"limit of {MAX_SAMPLES}: use --dt {show(traj.duration / (MAX_SAMPLES - 2))} or more"
            )
        grid = np.arange(0.0, traj.duration, args.dt)
        # arange can round a last multiple onto the end (or past it): the end is the duration itself.
        t = np.append(grid[grid < traj.duration - TIME_EPS], traj.duration)
        writers = []
        if args.csv:
            slices = (traj.sample(t[i : i + CSV_SLICE]) for i in range(0, len(t), CSV_SLICE))
            writers.append((args.csv, lambda path: write_trajectory_csv(path, slices)))
            summary["csv"] = args.csv
        if args.trajectory:
            writers.append((args.trajectory,
                            lambda path: write_trajectory_json(path, traj.sample(t), flight=traj)))
            summary["trajectory"] = args.trajectory
        write_together(writers)
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"tofly plan: {len(wp)} waypoints, method {traj.method}")
    nlp = f"   (NLP: {traj.nlp.total_time:.6f} s)" if traj.nlp is not None else ""
    print(f"  flight time   {traj.duration:.6f} s{nlp}")
    if traj.limits is not None:
        print(f"  limits        {traj.limits.describe()}")
    if traj.certificate is not None:
        print(f"  lower bound   {traj.certificate.lower_bound:.6f} s (proven)")
    if traj.optimizer is not None:
        o = traj.optimizer
        what = ("IPOPT iterations, dual infeasibility" if traj.method == "direct"
                else "Newton iterations, optimality measure")
        print(f"  optimiser     {o.stop} after {o.iterations} {what} {o.stationarity:.1e}")
    if args.csv:
        print(f"  trajectory    {args.csv}")
    if args.trajectory:
        print(f"  json          {args.trajectory}")
    return 0
