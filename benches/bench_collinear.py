"""Collinear runs of waypoints, rest to rest: plan time, stop and both optimality measures (issue 17).

    .venv/bin/python benches/bench_collinear.py [--runs 9]

Rows of 2 to 51 waypoints 10 m apart across gravity, with pmm_uav_planner's drone (34.32 m/s², g 9.8066)
and without gravity (5 m/s²), and the lawnmower grids of pmm's side-by-side harness (rows of waypoints
10 m apart). For each case it prints ``tofly.plan`` end to end (median and worst of ``--runs``, the
verification included), the start the returned plan came from (``nlp (fallback)`` when the cheap starts
did not converge and IPOPT ran), the stop reason, the projected gradient (the costate jumps of the
segments' own costates) and the stationarity measure that decides convergence (net of the freedom of
segments at full thrust), and the flight time against the closed form ``2 √(L / a)`` with
``a = √(A² − |g|²)`` where that is the optimum (rows with an even number of segments).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import tofly

# The lawnmower of pmm_uav_planner's side-by-side harness, from the harness itself.
sys.path.insert(0, str(Path(__file__).resolve().parents[1].parent / "shared" / "benchmarks" / "pmm"))
from run_side_by_side import grid  # noqa: E402

PMM = {"accel_max": 34.32, "gravity": (0.0, 0.0, -9.8066)}
ZERO_G = {"accel_max": 5.0, "gravity": (0.0, 0.0, 0.0)}


def row(points: int) -> np.ndarray:
    return np.array([[10.0 * i, 0.0, 20.0] for i in range(points)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=9)
    args = ap.parse_args()
    print(
        "| case | drone | waypoints | plan median / worst (ms) | start | stop | projected gradient | "
        "stationarity | flight (s) | − closed form (s) |"
    )
    print("|---|---|---:|---:|---|---|---:|---:|---:|---:|")
    sizes = (2, 3, 5, 10, 11, 21, 50, 51)
    cases = [(f"row {k}", drone, row(k)) for drone in ("pmm", "zero g") for k in sizes]
    cases += [(f"grid {n}", "pmm", grid(n)) for n in (10, 22, 102)]
    for name, drone, wp in cases:
        kw = PMM if drone == "pmm" else ZERO_G
        times = []
        for _ in range(args.runs):
            t0 = time.perf_counter()
            traj = tofly.plan(wp, **kw)
            times.append(time.perf_counter() - t0)
        o = traj.optimizer
        assert o is not None
        closed = ""
        if name.startswith("row") and (len(wp) - 1) % 2 == 0:
            g2 = float(np.dot(kw["gravity"], kw["gravity"]))
            length = 10.0 * (len(wp) - 1)
            closed = f"{traj.duration - 2.0 * math.sqrt(length / math.sqrt(kw['accel_max'] ** 2 - g2)):.1e}"
        ms = f"{statistics.median(times) * 1e3:.2f} / {max(times) * 1e3:.2f}"
        print(
            f"| {name} | {drone} | {len(wp)} | {ms} | "
            f"{o.init} | {o.stop.value} | {o.projected_gradient:.1e} | {o.stationarity:.1e} | "
            f"{traj.duration:.6f} | {closed} |"
        )


if __name__ == "__main__":
    main()
