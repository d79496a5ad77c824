"""Solve times under tofly.Limits: two-point steering (the exact path and the direct method) and the
built-in 5 x 4 survey with every limit.

    .venv/bin/python benches/bench_limits.py [--problems 20] [--runs 3] [--seed 7]

Two points: ``--problems`` seeded random moves (start at rest or flying at up to 4 m/s, goals up to
30 m away and 10 m up or down) for the paper's drone (10.5 m/s², g = 9.8), each timed end to end with
``tofly.steer(..., limits=...)`` (input checks, the exact solve, the limit check, the direct method,
its relaxation proof and the verification). "exact path": limits the exact trajectory meets (a top
speed of 100 m/s); the others are the families of the issue. It prints the median and worst time per
family, the median proven gap ``1 − infeasible_at / T`` (the relaxation's proof, when there is one)
and how many solves took the direct method.

Survey: ``tofly.plan`` on :func:`tofly.survey.zigzag` with the limits of the report
(:data:`tofly.report.plans.REPORT_LIMITS`) and with every limit, median and worst of ``--runs``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import tofly
from tofly.defaults import PAPER_DRONE
from tofly.report.plans import REPORT_LIMITS
from tofly.survey import zigzag

A, G = PAPER_DRONE.accel_max, np.array(PAPER_DRONE.gravity)
FAMILIES = {
    "exact path (inactive)": {"max_speed": 100.0},
    "speed 5 m/s": {"max_speed": 5.0},
    "climb 1 / descent 1 m/s": {"max_climb": 1.0, "max_descent": 1.0},
    "tilt 30°": {"max_tilt": 30.0},
    "thrust rate 20 m/s³ + hover ends": {"max_thrust_rate": 20.0, "hover_ends": True},
    "all": {"max_speed": 5.0, "max_climb": 1.0, "max_descent": 1.0, "max_tilt": 30.0, "max_thrust_rate": 20.0,
            "hover_ends": True},
}
ALL = dict(FAMILIES["all"])


def moves(n: int, seed: int) -> list[tuple[np.ndarray, ...]]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        r1 = np.array([*rng.uniform(-30, 30, 2), rng.uniform(-10, 10)])
        v0 = np.zeros(3) if i % 2 == 0 else np.array([*rng.uniform(-2.5, 2.5, 2), rng.uniform(-0.5, 0.5)])
        out.append((np.zeros(3), v0, r1, np.zeros(3)))
    return out


def timed(fn):  # noqa: ANN001, ANN201
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=20)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    cases = moves(args.problems, args.seed)
    tofly.steer(*cases[0], limits=tofly.Limits(accel_max=A, max_speed=5.0), gravity=G)  # imports, caches
    print(f"Two points, {len(cases)} seeded moves (seed {args.seed}), the paper's drone:\n")
    print("| limits | median (ms) | worst (ms) | direct method | median proven gap |")
    print("|---|---:|---:|---:|---:|")
    for name, kw in FAMILIES.items():
        lim = tofly.Limits(accel_max=A, **kw)
        times, gaps, direct = [], [], 0
        for c in cases:
            traj, dt = timed(lambda c=c, lim=lim: tofly.steer(*c, limits=lim, gravity=G))
            times.append(dt)
            if traj.method == "direct":
                direct += 1
                proof = traj.certificate.infeasible_at
                gaps.append(1 - proof / traj.duration if proof is not None else float("nan"))
        gap = f"{statistics.median(gaps):.1e}" if gaps else "0 (exact)"
        print(f"| {name} | {1e3 * statistics.median(times):.2f} | {1e3 * max(times):.2f} | "
              f"{direct}/{len(cases)} | {gap} |")
    print("\nThe 5 x 4 survey (20 waypoints), tofly.plan end to end:\n")
    print("| limits | total (s) | method | IPOPT iterations | median (s) | worst (s) |")
    print("|---|---:|---|---:|---:|---:|")
    wp = zigzag()
    for name, kw in (("the report's", REPORT_LIMITS), ("all", ALL)):
        lim = tofly.Limits(accel_max=A, **kw)
        runs = [timed(lambda lim=lim: tofly.plan(wp, limits=lim, gravity=G)) for _ in range(args.runs)]
        traj = runs[0][0]
        secs = [dt for _, dt in runs]
        print(f"| {name}: {lim.describe()} | {traj.duration:.3f} | {traj.method} | "
              f"{traj.optimizer.iterations} | {statistics.median(secs):.2f} | {max(secs):.2f} |")


if __name__ == "__main__":
    main()
