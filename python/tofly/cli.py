"""The ``tofly`` command line."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import math
import re
import sys
from pathlib import Path
from typing import NoReturn

import numpy as np

from . import steer
from ._validate import show
from .defaults import MAX_SAMPLES
from .errors import InvalidInputError, ToflyError
from .formats import _check_not_inputs, _read_text, _staged_output, write_trajectory_csv
from .planner import plan

#: The demo case: the paper's drone (10.5 m/s² of thrust on 1 kg, g = 9.8) from a hover
#: to a point 30 m east, 20 m north and 5 m up, arriving at 4 m/s eastward.
DEMO = {
    "start_position": (0.0, 0.0, 0.0),
    "start_velocity": (0.0, 0.0, 0.0),
    "end_position": (30.0, 20.0, 5.0),
    "end_velocity": (4.0, 0.0, 0.0),
    "accel_max": 10.5,
    "gravity": (0.0, 0.0, -9.8),
}


#: Rows sampled and written at a time by `tofly plan --csv`: the CSV text of 10^7 rows would take
#: gigabytes if formatted at once.
_CSV_SLICE = 100_000


class _Parser(argparse.ArgumentParser):
    """argparse with usage errors on one line (exit 2), like every other error of the command."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see {self.prog} --help)\n")

def _demo(args: argparse.Namespace) -> int:
    from .report import _require_matplotlib

    _require_matplotlib("tofly demo")  # before anything is computed or written
    case = dict(DEMO)
    seg = steer(
        case["start_position"],
        case["start_velocity"],
        case["end_position"],
        case["end_velocity"],
        accel_max=case["accel_max"],
        gravity=case["gravity"],
    )
    t = np.linspace(0.0, seg.duration, 400)
    s = seg.sample(t)
    out = Path(args.out)
    png = out / "demo.png"
    with _staged_output(out) as tmp:
        _plot_demo(t, s, seg.duration, tmp / png.name)
    summary = {
        "case": case,
        "duration_s": seg.duration,
        "max_thrust_error": float(np.max(np.abs(np.linalg.norm(s.thrust, axis=1) - case["accel_max"]))),
        "end_position_error_m": float(np.linalg.norm(s.position[-1] - case["end_position"])),
        "end_velocity_error_m_s": float(np.linalg.norm(s.velocity[-1] - case["end_velocity"])),
        "plot": str(png),
    }
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print("tofly demo: minimum-time flight of the paper's drone (10.5 m/s², g = 9.8 m/s²)")
        start, end, vel = case["start_position"], case["end_position"], case["end_velocity"]
        print(f"  from {start} at rest to {end} at {vel} m/s")
        print(f"  minimum time        {seg.duration:.9f} s")
        print(f"  end position error  {summary['end_position_error_m']:.2e} m")
        print(f"  end velocity error  {summary['end_velocity_error_m_s']:.2e} m/s")
        print(f"  thrust-norm error   {summary['max_thrust_error']:.2e} m/s²")
        print(f"  plot                {png}")
    return 0


def _plot_demo(t: np.ndarray, s: object, duration: float, png: Path) -> None:
    from .report import _figure

    fig = _figure((11, 4.2))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    speed = np.linalg.norm(s.velocity, axis=1)
    sc = ax.scatter(*s.position.T, c=speed, s=4, cmap="viridis")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_zlabel("up (m)")
    ax.set_title(f"minimum-time path, T = {duration:.3f} s")
    fig.colorbar(sc, ax=ax, label="speed (m/s)", shrink=0.7, pad=0.12)
    ax2 = fig.add_subplot(1, 2, 2)
    for i, name in enumerate("xyz"):
        ax2.plot(t, s.thrust[:, i], label=f"thrust {name}")
    ax2.plot(t, np.linalg.norm(s.thrust, axis=1), "k--", label="‖thrust‖")
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("specific thrust (m/s²)")
    ax2.set_title("thrust: the navigation formula")
    ax2.legend(loc="best", fontsize=8)
    ax2.grid(alpha=0.3)
    fig.savefig(png, dpi=120)


#: A column name in a header row: a letter or underscore first (so ``1O``, a typo of 10, is not one),
#: then letters, digits and ``_.-``, optionally a unit in brackets: ``x``, ``east_m``, ``z (m)``.
_COLUMN_NAME = re.compile(r"[^\W\d][\w.\-]*(?:\s*[\[(][^\]()\[]*[\])])?")


def _fields(line: str) -> list[str]:
    """The fields of a row: comma-separated (as the csv module reads them) if it has a comma, else by
    whitespace; an empty field stays empty (and is then not a number)."""
    if "," in line:
        return [f.strip() for f in next(csv.reader([line]))]
    return line.split()


def _read_rows(path: str, columns: tuple[str, ...]) -> list[list[float]]:
    """Rows of ``len(columns)`` numbers from a CSV or whitespace-separated text file.

    Blank lines and lines starting with ``#`` are skipped, and so is the first row if it is a header:
    as many fields as columns, each a column name (``x,y,z``; see :data:`_COLUMN_NAME`). Any other
    row must hold exactly ``len(columns)`` numbers, else InvalidInputError naming its line; so a first
    row with a typo (``1O,0,10``) is an error, not a header. A UTF-8 byte-order mark is dropped.
    """
    text = _read_text(path, "waypoint" if len(columns) == 3 else "region")
    n = len(columns)
    rows: list[list[float]] = []
    first = True
    for k, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = _fields(line)
        header = first and len(fields) == n and all(_COLUMN_NAME.fullmatch(f) for f in fields)
        first = False
        if header:
            continue
        try:
            values = [float(f) for f in fields]
        except ValueError:
            values = []
        if len(values) != n or len(fields) != n:
            raise InvalidInputError(
                f"{path}, line {k}: expected {n} numbers ({', '.join(columns)}), got {show(line)}"
            )
        rows.append(values)
    if not rows:
        raise InvalidInputError(f"{path}: no rows of {', '.join(columns)} (m)")
    return rows


def _read_waypoints(path: str) -> np.ndarray:
    """An (N, 3) array of ENU waypoints, m.

    From a QGC ``.plan`` or ``QGC WPL 110`` (``.waypoints``) mission, in ENU about its home (as
    written by ``tofly survey``), or else from a CSV or whitespace-separated file of x, y, z rows
    (a header of column names is allowed; see :func:`_read_rows`).
    """
    from . import formats

    suffix = Path(path).suffix.lower()
    if suffix == ".plan":
        return formats.read_qgc_plan(path)[0]
    if suffix in (".waypoints", ".wpl"):
        return formats.read_wpl(path)[0]
    return np.array(_read_rows(path, ("x", "y", "z")), dtype=float)


def _ipopt_progress(iteration: int, objective: float, inf_pr: float) -> None:
    line = f"IPOPT iteration {iteration:4d}  total time {objective:12.6f} s  infeasibility {inf_pr:.1e}"
    sys.stderr.write("\r" + line)
    sys.stderr.flush()


def _plan(args: argparse.Namespace) -> int:
    if not (np.isfinite(args.dt) and args.dt > 0):
        raise InvalidInputError(f"--dt must be a positive number of seconds, got {show(args.dt)}")
    if args.csv:
        _check_not_inputs([args.csv], [args.waypoints])
    wp = _read_waypoints(args.waypoints)
    uses_nlp = args.method != "optimal" or args.init == "nlp"
    progress = None if args.quiet or not uses_nlp else _ipopt_progress
    try:
        traj = plan(
            wp,
            accel_max=args.accel_max,
            gravity=tuple(args.gravity),
            speed_cap=args.speed_cap,
            method=args.method,
            init=args.init,
            switching_points=args.switching_points,
            progress=progress,
        )
    finally:
        if progress is not None:
            sys.stderr.write("\n")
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
    if args.csv:
        # Rows: the multiples of dt below the duration, and the end.
        rows = math.ceil(traj.duration / args.dt) + 1
        if rows > MAX_SAMPLES:
            raise InvalidInputError(
                f"--dt {show(args.dt)} s gives {rows} rows over {show(traj.duration)} s, more than the "
                f"limit of {MAX_SAMPLES}: use --dt {show(traj.duration / (MAX_SAMPLES - 2))} or more"
            )
        t = np.append(np.arange(0.0, traj.duration, args.dt), traj.duration)
        slices = (traj.sample(t[i : i + _CSV_SLICE]) for i in range(0, len(t), _CSV_SLICE))
        write_trajectory_csv(args.csv, slices)
        summary["csv"] = args.csv
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"tofly plan: {len(wp)} waypoints, method {traj.method}")
        nlp = f"   (NLP: {traj.nlp.total_time:.6f} s)" if traj.nlp is not None else ""
        print(f"  flight time   {traj.duration:.6f} s{nlp}")
        if traj.optimizer is not None:
            o = traj.optimizer
            print(f"  optimiser     {o.stop} after {o.iterations} Newton iterations, "
                  f"largest costate jump {o.projected_gradient:.1e}")
        if args.csv:
            print(f"  trajectory    {args.csv}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``tofly`` command."""
    parser = _Parser(prog="tofly", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="solve a two-point case, print it and write a plot")
    demo.add_argument("--out", default="out", help="output directory (default: out)")
    demo.add_argument("--json", action="store_true", help="print a machine-readable summary")
    demo.set_defaults(func=_demo)
    pl = sub.add_parser("plan", help="minimum-time flight through waypoints (paper, section III)")
    pl.add_argument("waypoints", help="file of x, y, z rows in metres (CSV or whitespace)")
    pl.add_argument("--accel-max", type=float, default=10.5, help="thrust bound, m/s² (default 10.5)")
    pl.add_argument("--gravity", type=float, nargs=3, default=(0.0, 0.0, -9.8), metavar=("GX", "GY", "GZ"))
    pl.add_argument("--method", choices=("optimal", "pmp", "nlp"), default="optimal",
                    help="optimal: exact segments, optimal waypoint velocities (default); pmp: exact "
                         "segments, the NLP's velocities; nlp: the paper's NLP")
    pl.add_argument("--init", choices=("heuristic", "nlp"), default="heuristic",
                    help="start of the optimal method (default heuristic)")
    pl.add_argument("--switching-points", type=int, default=1)
    pl.add_argument("--speed-cap", type=float, default=None, help="speed cap at the waypoints, m/s")
    pl.add_argument("--csv", help="write the sampled trajectory to this CSV file")
    pl.add_argument("--dt", type=float, default=0.01, help="CSV sample interval, s (default 0.01)")
    pl.add_argument("--json", action="store_true", help="print a machine-readable summary")
    pl.add_argument("--quiet", action="store_true", help="no IPOPT progress on stderr")
    pl.set_defaults(func=_plan)
    from .survey_cli import add_parser as add_survey

    add_survey(sub)
    from .report import add_parser as add_report

    add_report(sub)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("tofly: interrupted", file=sys.stderr)
        return 130  # 128 + SIGINT, as shells report it
    except (ToflyError, OSError) as e:
        message = " ".join(str(e).splitlines())  # one line, whatever the message holds
        print(f"tofly: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
