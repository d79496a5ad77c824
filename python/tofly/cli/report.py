"""``tofly report``: the comparison of the four planners (:mod:`tofly.report`), and a short summary."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..io.files import check_not_inputs
from ..io.readers import read_waypoints
from ..report import FIGURES, build_report
from ._common import Subparsers, add_vehicle_args, gravity_of


def add_parser(sub: Subparsers) -> None:
    """Register ``tofly report``."""
    p = sub.add_parser("report", help="compare minimum snap, the NLP, the PMP extension and tofly's optimum")
    p.add_argument("--out", default="report", help="output directory (default: report)")
    p.add_argument("--waypoints", default=None,
                   help="your waypoints: x, y, z rows in metres (CSV or whitespace), or a QGC .plan or "
                        ".waypoints mission such as `tofly survey` writes (default: the built-in 5 x 4 "
                        "zig-zag survey)")
    add_vehicle_args(p)
    p.add_argument("--speed-cap", type=float, default=None, help="speed cap at the waypoints, m/s")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the report and print a short summary."""
    if args.waypoints is not None:
        names = ("report.md", "summary.json", *FIGURES)
        check_not_inputs([Path(args.out) / name for name in names], [args.waypoints])
    wp = None if args.waypoints is None else read_waypoints(args.waypoints)
    summary = build_report(wp, accel_max=args.accel_max, gravity=gravity_of(args), speed_cap=args.speed_cap,
                           out=args.out)
    if args.json:
        print(json.dumps(summary, indent=2, allow_nan=False))
        return 0
    tot, sec = summary["total_time_s"], summary["compute_time_s"]
    print(f"tofly report: {summary['setup']['waypoints']} waypoints")
    for key, name in (("minsnap", "minimum snap"), ("nlp", "NLP, K = 1"), ("pmp", "PMP extension, K = 1"),
                      ("optimal", "optimal")):
        print(f"  {name:22s} {tot[key]:10.4f} s   (computed in {sec[key]:.3f} s)")
    print(f"  minimum snap is {summary['minsnap_penalty_percent']:.2f} % slower than optimal")
    ck = summary["checks"]
    print(f"  optimal <= PMP: {ck['optimal_le_pmp']}   PMP <= NLP: {ck['pmp_le_nlp']}")
    print(f"  written to {Path(args.out)}/report.md", file=sys.stdout)
    return 0
