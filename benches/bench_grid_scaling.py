"""Lawnmower grids of 10 to 1000 waypoints, tofly beside pmm_uav_planner in the same run (issue 17's curve).

    PMM_INSTALL_DEPS=1 ../shared/benchmarks/pmm/build_pmm.sh      # once
    .venv/bin/python benches/bench_grid_scaling.py [--rounds 2] [--runs 5] [--sizes 10 22 ...]

The grids, the drone (34.32 m/s², g 9.8066, pmm's 90 m/s) and the speed cap 90/√3 at every waypoint for tofly
("cap") are those of ``shared/benchmarks/pmm/run_side_by_side.py``, whose helpers this script imports (the
grid, the track and config files, the pmm runner); it adds sizes the harness does not have (52, 202, 1000).
Per size and cap: ``--rounds`` interleaved rounds of [pmm, tofly], each ``--runs`` plannings in one process;
the table shows the best round's median for each, tofly's worst single plan, the ratio, and tofly's stop,
start and optimality measure.
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
from pathlib import Path

HARNESS = Path(__file__).resolve().parents[1].parent / "shared" / "benchmarks" / "pmm"
sys.path.insert(0, str(HARNESS))

import run_side_by_side as h  # noqa: E402  (the shared harness: grid, files, pmm runner)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--sizes", type=int, nargs="+", default=[10, 22, 52, 102, 202, 402, 1000])
    args = ap.parse_args()
    built = subprocess.run([str(HARNESS / "build_pmm.sh")], capture_output=True, text=True)
    if built.returncode != 0:
        sys.exit(f"build_pmm.sh failed:\n{built.stderr}")
    runner = built.stdout.strip().splitlines()[-1]
    (h.CACHE / "tracks").mkdir(parents=True, exist_ok=True)
    cfg = h.CACHE / "config" / "planner_default.yaml"
    h.write_config(cfg, h.CACHE / "config" / "planner_config.yaml", h.DEFAULT)
    print(f"load before: {h.load()}")
    print(
        "| grid | cap | pmm flight (s) | tofly flight (s) | pmm plan (ms) | tofly plan median / worst (ms) "
        "| plan tofly/pmm | tofly stop (start) | measure |"
    )
    print("|--:|---|--:|--:|--:|--:|--:|---|--:|")
    for n in args.sizes:
        path = h.CACHE / "tracks" / f"scaling_grid_{n}.yaml"
        h.write_track(path, h.grid(n))
        wp, v0, vf = h.load_track(path)
        for cap in (None, h.DEFAULT["v_max"] / math.sqrt(3)):
            pmm_meds, tofly_meds, worst, pmm, traj = [], [], 0.0, None, None
            for _ in range(args.rounds):
                pmm = h.run_pmm(runner, cfg, path, args.runs)
                pmm_meds.append(pmm["plan_ms_median"])
                times, traj, _ = h.run_tofly(wp, v0, vf, h.DEFAULT, cap, args.runs, False)
                tofly_meds.append(statistics.median(times))
                worst = max(worst, max(times))
            o = traj.optimizer
            pp, tp = min(pmm_meds), min(tofly_meds)
            capped = "51.96" if cap else ""
            print(
                f"| {n} | {capped} | {pmm['flight_time_s']:.3f} | {traj.duration:.3f} | {pp:.2f} | "
                f"{tp:.2f} / {worst:.2f} | {tp / pp:.2f} | {o.stop.value} ({o.init}) "
                f"| {o.stationarity:.0e} |",
                flush=True,
            )
    print(f"load after: {h.load()}")


if __name__ == "__main__":
    main()
