"""Rows of waypoints 10 m apart, level and climbing: how many converge, from which start.

    .venv/bin/python benches/bench_rows.py
    PYTHONPATH=/tmp/oldpkg .venv/bin/python benches/bench_rows.py      # an older build

- level rows of 2 to 50 waypoints at 20 m, rest to rest, for three drones: pmm_uav_planner's (34.32 m/s²,
  g 9.8066), the paper's (20, g 9.81) and the paper's weak one (10.5, g 9.8), which barely hovers;
- rows of 5, 8, 11, 16, 21 and 30 waypoints climbing at 0 to 60°, for pmm's drone and the weak one.

Each plan is `tofly.plan` with its defaults. It prints, per family, how many converged from the cheap start
(`init == "heuristic"`), how many converged only after the NLP fallback, and which did not converge (with
their measure, `optimizer.stationarity`).
"""

from __future__ import annotations

import collections

import numpy as np
import tofly

DRONES = {
    "pmm": {"accel_max": 34.32, "gravity": (0.0, 0.0, -9.8066)},
    "paper": {"accel_max": 20.0, "gravity": (0.0, 0.0, -9.81)},
    "weak": {"accel_max": 10.5, "gravity": (0.0, 0.0, -9.8)},
}


def row(n: int, degrees: float) -> np.ndarray:
    a = np.radians(degrees)
    return np.array([[10.0 * i * np.cos(a), 0.0, 20.0 + 10.0 * i * np.sin(a)] for i in range(n)])


def tally(family: str, cases: list[tuple[str, int, float]]) -> None:
    counts: collections.Counter[str] = collections.Counter()
    stalled = []
    for drone, n, degrees in cases:
        o = tofly.plan(row(n, degrees), **DRONES[drone]).optimizer
        if not o.converged:
            counts["not converged"] += 1
            stalled.append(f"{drone} {n} wp at {degrees:g}° ({o.init}, measure {o.stationarity:.1e})")
        else:
            counts["cheap start" if o.init == "heuristic" else "after the NLP fallback"] += 1
    print(f"{family}: {len(cases)} rows, {dict(counts)}")
    for s in stalled:
        print("  not converged:", s)


def main() -> None:
    tally("level rows", [(d, n, 0.0) for d in DRONES for n in range(2, 51)])
    tally(
        "climbing rows",
        [(d, n, a) for d in ("pmm", "weak") for n in (5, 8, 11, 16, 21, 30) for a in (0, 10, 20, 30, 45, 60)],
    )


if __name__ == "__main__":
    main()
