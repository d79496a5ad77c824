"""Plan time of ``tofly.plan(method="optimal")`` against the number of waypoints, up to 1000.

    .venv/bin/python benches/bench_optimal_scaling.py [--runs 5]

Two families, each rest to rest:

- zig-zag surveys like pmm_uav_planner's published ones: 200 m lines 10 m apart, thrust norm 19.6
  m/s², g 9.81, speed cap 15 m/s (at the waypoints: tofly's caps are per waypoint, pmm's limit is on
  the whole path);
- random 3D paths: legs of up to 20 m per axis, 20 m/s², g 9.81, no cap.

For each size it prints the plan time (median and worst of ``--runs``; ``tofly.plan`` end to end,
including the verification of the result), the Newton iterations and evaluations, the stop reason
and the largest normalised costate jump at a waypoint without an active cap, with pmm's published
plan time where there is one.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import tofly

PMM_SURVEY_MS = {10: 1.8, 22: 5.2, 102: 23.0, 402: 93.0}


def survey(n: int) -> np.ndarray:
    rows = []
    for j in range(n // 2):
        xs = (0.0, 200.0) if j % 2 == 0 else (200.0, 0.0)
        rows += [(x, 10.0 * j, 20.0) for x in xs]
    return np.array(rows)


def random_path(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.uniform(-20.0, 20.0, (n, 3)), axis=0)


def free_jump(traj: tofly.Trajectory, cap: float) -> float:
    speeds = np.linalg.norm(traj.waypoint_velocities[1:-1], axis=1)
    free = speeds < cap * (1 - 1e-9)
    jumps = traj.accel_max * np.linalg.norm(traj.costate_jumps, axis=1)
    return float(np.max(jumps[free])) if np.any(free) else 0.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    print("| family | waypoints | plan median (ms) | plan worst (ms) | pmm plan (ms) | Newton its / evals | "
          "stop | max free jump | flight (s) |")
    print("|---|---:|---:|---:|---:|---:|---|---:|---:|")
    cases = [("survey", n, survey(n), 19.6, 15.0) for n in (10, 22, 52, 102, 202, 402, 1000)]
    cases += [("random 3D", n, random_path(n, n), 20.0, np.inf) for n in (10, 30, 100, 300, 1000)]
    for family, n, wp, accel, cap in cases:
        times, traj = [], None
        for _ in range(args.runs):
            t0 = time.perf_counter()
            traj = tofly.plan(wp, accel_max=accel, gravity=(0.0, 0.0, -9.81),
                              speed_cap=None if np.isinf(cap) else cap)
            times.append((time.perf_counter() - t0) * 1e3)
        o = traj.optimizer
        pmm = f"{PMM_SURVEY_MS[n]:.1f}" if family == "survey" and n in PMM_SURVEY_MS else ""
        print(f"| {family} | {n} | {statistics.median(times):.1f} | {max(times):.1f} | {pmm} | "
              f"{o.iterations} / {o.evaluations} | {o.stop.value} ({o.init}) | {free_jump(traj, cap):.1e} | "
              f"{traj.duration:.3f} |")


if __name__ == "__main__":
    main()
