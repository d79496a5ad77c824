"""600 seeded random plans: how many converge, how many fail, and their totals (a before/after check).

    .venv/bin/python benches/bench_random_plans.py [OUT.json]
    PYTHONPATH=/tmp/oldpkg .venv/bin/python benches/bench_random_plans.py OLD.json   # an older build

Each plan draws 3-39 waypoints of one of three kinds (a random 3D walk, a lawnmower of 2-4 rows 10 m by 8 m,
a straight row climbing at -80 to 80 degrees), accel_max among 5, 10.5, 20 and 34.32 m/s², gravity 0 or
9.8 m/s² (accel_max lifted to 1.07 g where it would not hover), a speed cap of 3-30 m/s in 40 % of them
and a random start velocity in 30 %. It prints how many converged, how many did not, and every error by
type; with OUT.json it writes the totals, for comparing two builds plan by plan.
"""

from __future__ import annotations

import collections
import json
import sys
import time

import numpy as np
import tofly


def problem(rng: np.random.Generator) -> tuple[np.ndarray, dict]:
    n = int(rng.integers(3, 40))
    a = float(rng.choice([5.0, 10.5, 20.0, 34.32]))
    gz = float(rng.choice([0.0, 9.8]))
    if a <= gz:
        a = gz * 1.07
    kind = rng.integers(3)
    if kind == 0:
        wp = np.cumsum(rng.uniform(-15, 15, (n, 3)), axis=0)
    elif kind == 1:
        rows = int(rng.integers(2, 5))
        per = max(2, n // rows)
        pts = []
        for j in range(rows):
            xs = range(per) if j % 2 == 0 else range(per - 1, -1, -1)
            pts += [(10.0 * i, 8.0 * j, 20.0) for i in xs]
        wp = np.array(pts)
    else:
        ang = np.radians(rng.uniform(-80, 80))
        d = np.array([np.cos(ang), 0.0, np.sin(ang)])
        wp = np.array([d * 10.0 * i for i in range(n)]) + np.array([0.0, 0.0, 50.0])
    cap = None if rng.random() < 0.6 else float(rng.uniform(3, 30))
    v0 = np.zeros(3) if rng.random() < 0.7 else rng.normal(size=3)
    if cap is not None and np.linalg.norm(v0) > cap:
        v0 = v0 / np.linalg.norm(v0) * cap * 0.5
    return wp, {"accel_max": a, "gravity": (0.0, 0.0, -gz), "speed_cap": cap, "start_velocity": v0}


def main() -> None:
    rng = np.random.default_rng(2412)
    counts: collections.Counter[str] = collections.Counter()
    totals: dict[int, float] = {}
    errors = []
    t0 = time.perf_counter()
    for k in range(600):
        wp, kw = problem(rng)
        try:
            traj = tofly.plan(wp, **kw)
        except tofly.ToflyError as e:
            counts[type(e).__name__] += 1
            errors.append((k, len(wp), str(e)[:120]))
            continue
        counts["converged" if traj.optimizer.converged else "not converged"] += 1
        totals[k] = traj.duration
    print(dict(counts), f"{time.perf_counter() - t0:.1f} s")
    for e in errors:
        print(*e)
    if len(sys.argv) > 1:
        with open(sys.argv[1], "w") as f:
            json.dump(totals, f)


if __name__ == "__main__":
    main()
