"""Warm replanning on the pmm tracks: ``plan(..., hint=previous)`` against a cold plan, same state.

    .venv/bin/python benches/bench_warm_replan.py [--runs 50] [--at 0.01]

For each track: plan it, take the state ``--at`` seconds along the plan, and replan from there through
the remaining waypoints, cold and warm (the previous plan as the hint), alternating. It prints the plan
times (``tofly.plan`` end to end: input checks, the optimiser and the verification; median and worst
of ``--runs``), their ratio, and both totals against the previous plan's remaining time (Bellman: the
same optimum).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import tofly

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from cases import PMM_TRACK_DIR, PMM_TRACKS, load_pmm_track  # noqa: E402  (the track reader)

LIMITS = {"accel_max": 34.32, "gravity": (0.0, 0.0, -9.8066)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--at", type=float, default=0.01, help="replan from the state this many seconds along")
    args = ap.parse_args()
    print("| track | cold median / worst (µs) | warm median / worst (µs) | warm / cold "
          "| cold total − rest (s) | warm total − rest (s) | warm iterations |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name in sorted(PMM_TRACKS):
        prev = tofly.plan(load_pmm_track(PMM_TRACK_DIR / f"{name}.yaml"), **LIMITS)
        s = prev.sample(args.at)
        k = int(np.searchsorted(prev.waypoint_times, args.at, side="right"))
        wp = np.vstack([s.position, prev.waypoints[k:]])
        kw = dict(start_velocity=s.velocity[0], **LIMITS)
        cold_us, warm_us = [], []
        for _ in range(args.runs):
            t0 = time.perf_counter()
            cold = tofly.plan(wp, **kw)
            t1 = time.perf_counter()
            warm = tofly.plan(wp, hint=prev, **kw)
            t2 = time.perf_counter()
            cold_us.append((t1 - t0) * 1e6)
            warm_us.append((t2 - t1) * 1e6)
        rest = prev.duration - args.at
        c, w = statistics.median(cold_us), statistics.median(warm_us)
        print(f"| {name} | {c:.0f} / {max(cold_us):.0f} | {w:.1f} / {max(warm_us):.0f} | {w / c:.3f} | "
              f"{cold.duration - rest:.1e} | {warm.duration - rest:.1e} | {warm.optimizer.iterations} |")


if __name__ == "__main__":
    main()
