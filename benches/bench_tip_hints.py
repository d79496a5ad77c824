"""Goals on and beside the tip of the reachable set, cold and hinted: is any answer slower than need be?

    .venv/bin/python benches/bench_tip_hints.py [--goals 20000] [--seed 7]
    PYTHONPATH=/tmp/oldpkg .venv/bin/python benches/bench_tip_hints.py      # an older build

Two seeded sweeps, each goal solved cold and then hinted with its own cold answer (what a replanning loop
and the optimiser's polish pass):
- "tip": one constant full thrust d reaches the goal in T (so T* <= T), then moved off the tip by 0, 1e-9,
  1e-7 or 1e-5 of the leg in a random direction; it counts cold answers slower than T (exact tips only),
  hinted answers slower than the cold ones (a verified trajectory that reaches the goal sooner proves
  the slower one no minimum, to the verification's tolerance) and hinted answers faster than the cold ones
  (the same, the other way);
- "turning": the extremal thrust A (b + a (T − t)) / ‖…‖ with a small costate a (1e-8 to 1e-2), integrated
  by DOP853, reaches a goal just inside the tip in T; it counts cold and hinted answers slower than T.
Speeds of 1 to 100 m/s, T of 0.05 to 2 s, accel_max 10.5, 20 or 34.32 m/s², gravity 9.8 m/s².
"""

from __future__ import annotations

import argparse

import numpy as np
import tofly
from scipy.integrate import solve_ivp

G = np.array([0.0, 0.0, -9.8])
#: A slower answer beyond rounding: the solver stops within about 1e-12 of T*.
SLOWER = 1e-6


def _direction(rng: np.random.Generator, a: float) -> np.ndarray:
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    if a + d @ G <= 0.5 * a:  # thrust that leaves some climb
        d[2] = abs(d[2])
    return d


def _solve(r0: np.ndarray, v0: np.ndarray, r1: np.ndarray, v1: np.ndarray, a: float) -> tuple:
    cold = tofly.steer(r0, v0, r1, v1, accel_max=a, gravity=G)
    return cold, tofly.steer(r0, v0, r1, v1, accel_max=a, gravity=G, hint=cold)


def tip(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    cold_slow = hinted_slow = hinted_fast = errors = 0
    worst = 0.0
    for _ in range(n):
        a = float(rng.choice([10.5, 20.0, 34.32]))
        d = _direction(rng, a)
        v0, t = rng.normal(size=3) * rng.choice([1, 10, 60]), rng.uniform(0.05, 2)
        r0 = rng.normal(size=3) * 100
        acc = a * d + G
        r1, v1 = r0 + v0 * t + 0.5 * acc * t * t, v0 + acc * t
        off = float(rng.choice([0.0, 1e-9, 1e-7, 1e-5]))
        r1 = r1 + rng.normal(size=3) * off * np.linalg.norm(r1 - r0)
        try:
            cold, warm = _solve(r0, v0, r1, v1, a)
        except tofly.ToflyError:
            errors += 1
            continue
        cold_slow += off == 0.0 and cold.duration > t * (1 + SLOWER)
        if warm.duration > cold.duration * (1 + SLOWER):
            hinted_slow += 1
            worst = max(worst, warm.duration / cold.duration)
        # The other way: within the verification's tolerance of the tip, the hinted answer can be the
        # tip's constant thrust (ending within 1e-9 of the goal's scales) where the cold one loops.
        hinted_fast += warm.duration < cold.duration * (1 - SLOWER)
    print(
        f"tip: {n} goals, cold slower than T {cold_slow}, hinted slower than cold {hinted_slow} "
        f"(worst by {max(worst - 1.0, 0.0):.2g} of T), hinted faster than cold {hinted_fast}, "
        f"typed errors {errors}"
    )


def _turning_flight(
    s: float, y: np.ndarray, b: np.ndarray, turn: np.ndarray, t: float, a: float
) -> np.ndarray:
    w = b + turn * (t - s)
    return np.r_[y[3:], a * w / np.linalg.norm(w) + G]


def turning(n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    cold_slow = hinted_slow = errors = 0
    worst = 0.0
    for _ in range(n):
        a = float(rng.choice([10.5, 20.0, 34.32]))
        b = _direction(rng, a)
        turn = rng.normal(size=3) * float(rng.choice([1e-8, 1e-6, 1e-4, 1e-2]))
        v0, t = rng.normal(size=3) * rng.choice([1, 10, 60, 100]), rng.uniform(0.05, 2)
        r0 = rng.normal(size=3) * 100

        sol = solve_ivp(
            _turning_flight,
            (0.0, t),
            np.r_[r0, v0],
            args=(b, turn, t, a),
            method="DOP853",
            rtol=1e-13,
            atol=1e-13,
        )
        r1, v1 = sol.y[:3, -1], sol.y[3:, -1]
        try:
            cold, warm = _solve(r0, v0, r1, v1, a)
        except tofly.ToflyError:
            errors += 1
            continue
        cold_slow += cold.duration > t * (1 + SLOWER)
        if warm.duration > t * (1 + SLOWER):
            hinted_slow += 1
            worst = max(worst, warm.duration / t)
    print(
        f"turning: {n} goals, cold slower than T {cold_slow}, hinted slower than T {hinted_slow} "
        f"(worst by {max(worst - 1.0, 0.0):.2g} of T), typed errors {errors}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goals", type=int, default=20000)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    tip(args.goals, args.seed)
    turning(args.goals // 2, args.seed + 1)


if __name__ == "__main__":
    main()
