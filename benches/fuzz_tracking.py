"""Random plans under a tracking bound: each planned and within it, or refused with a typed error.

    .venv/bin/python benches/fuzz_tracking.py [--count 10] [--seed 7]

Each case: 2–5 waypoints of a random walk, the Crazyflie's tracking model (``tofly.sim.tracking_model``),
``accel_max`` 12–18 m/s², a thrust rate of 5–30 m/s³, hover ends or not, a tilt limit of 30–80° and a
speed limit of 2–10 m/s each half the time, a bound of 0.05–0.6 m and a flying start half the time. It
prints the plan's time, its own-thrust predicted error over the bound
(:meth:`tofly.TrackingModel.largest_error`), the plan time and the optimizer report's start, or the error.
Anything but a :class:`tofly.ToflyError` ends the run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import tofly
from tofly.sim import tracking_model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    model = tracking_model("crazyflie")
    rng = np.random.default_rng(args.seed)
    print("| case | waypoints | result | flight (s) | error / bound | plan (s) | how |")
    print("|---:|---:|---|---:|---:|---:|---|")
    for i in range(args.count):
        n = int(rng.integers(2, 6))
        wp = np.cumsum(rng.normal(size=(n, 3)) * rng.uniform(0.5, 8), axis=0)
        kw = dict(
            accel_max=float(rng.uniform(12, 18)),
            max_thrust_rate=float(rng.uniform(5, 30)),
            hover_ends=bool(rng.integers(0, 2)),
            tracking=model,
            max_tracking_error=float(rng.uniform(0.05, 0.6)),
        )
        if rng.integers(0, 2):
            kw["max_tilt"] = float(rng.uniform(30, 80))
        if rng.integers(0, 2):
            kw["max_speed"] = float(rng.uniform(2, 10))
        v0 = rng.normal(size=3) if rng.integers(0, 2) else np.zeros(3)
        t0 = time.perf_counter()
        try:
            traj = tofly.plan(wp, limits=tofly.Limits(**kw), gravity=(0, 0, -9.81), start_velocity=0.5 * v0)
        except tofly.ToflyError as exc:
            print(f"| {i} | {n} | {type(exc).__name__}: {exc} | | | {time.perf_counter() - t0:.1f} | |")
            continue
        ratio = model.largest_error(traj) / kw["max_tracking_error"]
        how = traj.optimizer.init if traj.optimizer is not None else ""
        took = time.perf_counter() - t0
        print(f"| {i} | {n} | planned | {traj.duration:.3f} | {ratio:.4f} | {took:.1f} | {how} |")


if __name__ == "__main__":
    main()
