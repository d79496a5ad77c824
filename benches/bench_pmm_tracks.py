"""The five public pmm_uav_planner tracks, flown by tofly's optimal method (and the paper's methods).

    .venv/bin/python benches/bench_pmm_tracks.py [--shared ../shared] [--runs 20]

Same limits as pmm_uav_planner's published run: accel_max 34.32 m/s², g 9.8066 m/s², at rest at
both ends, no velocity limit, no drag. For the optimal method it prints the flight time, the plan
time of ``tofly.plan`` (median and worst of ``--runs``, including input checks and the verification
of the result) and of its Rust optimiser alone, the Newton iterations and the largest normalised
costate jump; then the NLP (K = 1) and PMP-extension flight times; beside pmm's figures from
shared/benchmarks/README.md.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import tofly
from tofly import _core

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from cases import PMM_TRACKS, load_pmm_track  # noqa: E402  (the track reader lives with the tests)

PMM_PLAN_MS = {"race": 4.15, "slalom": 0.66, "eight": 1.38, "cuboid": 0.78, "hypotrochoid": 5.25}
LIMITS = {"accel_max": 34.32, "gravity": (0.0, 0.0, -9.8066)}


def _timed(fn: Callable[[], Any], runs: int) -> tuple[list[float], Any]:
    out, times = None, []
    for _ in range(runs):
        t0 = time.perf_counter()
        out = fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return times, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", default=str(Path(__file__).resolve().parents[2] / "shared"))
    ap.add_argument("--runs", type=int, default=20)
    args = ap.parse_args()
    tracks = Path(args.shared) / "benchmarks" / "pmm_tracks"
    g = np.array(LIMITS["gravity"])
    print("| track | waypoints | pmm flight (s) | tofly optimal flight (s) | gain | pmm plan (ms) | "
          "tofly plan median / worst (ms) | Rust optimiser median (ms) | Newton its | max jump | "
          "NLP K=1 (s) | PMP (s) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name in sorted(PMM_TRACKS):
        wp = load_pmm_track(tracks / f"{name}.yaml")
        caps = np.full(len(wp), np.inf)
        plan_ms, traj = _timed(lambda wp=wp: tofly.plan(wp, **LIMITS), args.runs)
        core_ms, _ = _timed(
            lambda wp=wp, caps=caps: _core.optimize_velocities(
                wp, np.zeros(3), np.zeros(3), accel_max=LIMITS["accel_max"], gravity=g, speed_caps=caps
            ),
            args.runs,
        )
        pmp = tofly.plan(wp, method="pmp", **LIMITS)
        o = traj.optimizer
        jump = float(np.max(traj.accel_max * np.linalg.norm(traj.costate_jumps, axis=1)))
        print(
            f"| {name} | {len(wp)} | {PMM_TRACKS[name]:.3f} | {traj.duration:.3f} | "
            f"{100 * (1 - traj.duration / PMM_TRACKS[name]):.1f} % | {PMM_PLAN_MS[name]:.2f} | "
            f"{statistics.median(plan_ms):.2f} / {max(plan_ms):.2f} | {statistics.median(core_ms):.2f} | "
            f"{o.iterations} ({o.stop.value}) | {jump:.1e} | {pmp.nlp.total_time:.3f} | {pmp.duration:.3f} |"
        )


if __name__ == "__main__":
    main()
