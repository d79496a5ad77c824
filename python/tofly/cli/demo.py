"""``tofly demo``: one two-point case of the paper's drone, printed and plotted."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from .._core import steer
from ..defaults import PAPER_DRONE
from ..io.files import atomic_dir
from ..plots import plot_demo, require_matplotlib
from ._common import Subparsers

#: The demo case: the paper's drone (10.5 m/s² of thrust on 1 kg, g = 9.8) from a hover
#: to a point 30 m east, 20 m north and 5 m up, arriving at 4 m/s eastward.
DEMO = {
    "start_position": (0.0, 0.0, 0.0),
    "start_velocity": (0.0, 0.0, 0.0),
    "end_position": (30.0, 20.0, 5.0),
    "end_velocity": (4.0, 0.0, 0.0),
    "accel_max": PAPER_DRONE.accel_max,
    "gravity": PAPER_DRONE.gravity,
}
#: Samples of the demo's plot: a few seconds of flight, smooth at any screen resolution.
PLOT_SAMPLES = 400


def add_parser(sub: Subparsers) -> None:
    """Register ``tofly demo``."""
    p = sub.add_parser("demo", help="solve a two-point case, print it and write a plot")
    p.add_argument("--out", default="out", help="output directory (default: out)")
    p.add_argument("--json", action="store_true", help="print a machine-readable summary")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Solve :data:`DEMO`, write ``demo.png`` into ``--out`` and print the errors of the solution."""
    require_matplotlib("tofly demo")  # before anything is computed or written
    case = dict(DEMO)
    seg = steer(case["start_position"], case["start_velocity"], case["end_position"], case["end_velocity"],
                accel_max=case["accel_max"], gravity=case["gravity"])
    t = np.linspace(0.0, seg.duration, PLOT_SAMPLES)
    s = seg.sample(t)
    out = Path(args.out)
    png = out / "demo.png"
    with atomic_dir(out) as tmp:
        plot_demo(s, seg.duration, tmp / png.name)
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
        return 0
    drone = f"{case['accel_max']:g} m/s², g = {-PAPER_DRONE.gravity[2]:g} m/s²"
    print(f"tofly demo: minimum-time flight of the paper's drone ({drone})")
    start, end, vel = case["start_position"], case["end_position"], case["end_velocity"]
    print(f"  from {start} at rest to {end} at {vel} m/s")
    print(f"  minimum time        {seg.duration:.9f} s")
    print(f"  end position error  {summary['end_position_error_m']:.2e} m")
    print(f"  end velocity error  {summary['end_velocity_error_m_s']:.2e} m/s")
    print(f"  thrust-norm error   {summary['max_thrust_error']:.2e} m/s²")
    print(f"  plot                {png}")
    return 0
