"""A probe, not a feature: the direct method with a cone on SE3's predicted tracking error (issue 16).

    .venv/bin/python benches/probe_error_cone.py --bound 0.40 --margin 0.85 --tilt 50 --rate 15

Can a planner that knows the controller's tracking error fly the 5 × 4 survey trackably faster than the
limits of ``tofly.sim.recommended_limits``? This adds the linear model of
``benches/bench_sim_error_model.py`` (per horizontal axis: SE3's position loop, kp 6.5 and kd 4, around an
acceleration that lags the commanded one by ``1/((τ1 s + 1)(τ2 s + 1))``, τ1 = 0.160 s, τ2 = 0.0084 s, and
rotor drag ``−D v``, D = 0.259 1/s; continuous time, the 100 Hz hold ignored) to the least-peak cone
programme of :mod:`tofly.direct`, by wrapping its private ``_assemble``:

- the model's state (error, its rate, the lagged acceleration and its rate) per axis and node, from zero at
  the start, propagated over each thrust ramp exactly (the matrix exponential of the model augmented with the
  reference's velocity, acceleration and constant jerk), as equalities;
- ``‖(e_x, e_y)‖ ≤ bound · t`` (scaled like the programme's other limits) at every node, at the middle of
  every ramp and over one second of hover after the end (``tofly.sim.track`` counts it).

The durations are then searched by coordinates (each segment shortened by 30, 15, 7, 3 or 1 % while the
programme stays feasible, ``--sweeps`` passes) from the plan within the same limits but without the cone,
stretched until the cone holds; the thrust of the last feasible programme is flown with
:func:`tofly.sim.track` on the Crazyflie. It prints one JSON line: the bound, the limits, the flight time,
the flown largest error and saturation. About a minute a run.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp
import tofly
from scipy.linalg import expm
from tofly import direct
from tofly.sim import Vehicle, track
from tofly.survey import zigzag

#: SE3's horizontal gains (rotorpy 3.0.0) and the fit of benches/bench_sim_error_model.py.
KP, KD, TAU1, TAU2, DRAG = 6.5, 4.0, 0.160, 0.0084, 0.259
#: Times after the end at which the error is bounded too, s.
SETTLE = np.arange(0.05, 1.0001, 0.05)
GRAVITY = np.array([0.0, 0.0, -9.81])
_ORIGINAL = direct._assemble


def augmented() -> np.ndarray:
    """The model on ``(e, ė, a_act, ȧ_act, v_ref, a_ref, j_ref)``, with ``j̇_ref = 0``."""
    a = np.zeros((7, 7))
    c = 1.0 / (TAU1 * TAU2)
    a[0, 1] = 1.0  # ė
    a[1, 1], a[1, 2], a[1, 4], a[1, 5] = -DRAG, 1.0, -DRAG, -1.0  # ë = a_act − D (v_ref + ė) − a_ref
    a[2, 3] = 1.0
    # τ1τ2 ä_act + (τ1 + τ2) ȧ_act + a_act = u = a_ref − kp e − kd ė
    a[3, 0], a[3, 1], a[3, 2], a[3, 3], a[3, 5] = -KP * c, -KD * c, -c, -(TAU1 + TAU2) * c, c
    a[4, 5] = 1.0
    a[5, 6] = 1.0
    return a


_AUG = augmented()
_STEPS: dict[float, np.ndarray] = {}


def step(h: float) -> np.ndarray:
    """``expm(A h)`` of the augmented model (cached: a plan's ramps share a few durations)."""
    if h not in _STEPS:
        _STEPS[h] = expm(_AUG * h)
    return _STEPS[h]


def with_error_cone(bound: float) -> Any:
    """``direct._assemble`` with the error model's equalities and cones appended."""

    def assemble(grid: direct.Grid, limits: tofly.Limits, gravity: np.ndarray, unit: float) -> Any:
        prog = _ORIGINAL(grid, limits, gravity, unit)
        amax, k = limits.accel_max, prog.k
        n = k + 1
        vs = direct.velocity_unit(grid, amax, unit)
        h = np.asarray(grid.piece_durations, float)
        first = prog.a.shape[1]
        scale = np.array([1.0, TAU1, 1.0 / amax, TAU1 / amax])  # the state's variables: scale · state

        def xi(ax: int, s: int, j: int) -> int:
            return first + (j * 2 + ax) * 4 + s

        def w(ax: int, j: int) -> int:  # direct's columns: t, W (3n), Ṽ (3n), R̃ (3n)
            return 1 + 3 * j + ax

        def v(ax: int, j: int) -> int:
            return 1 + 3 * n + 3 * j + ax

        rows: list[list[tuple[int, float]]] = []

        def error_at(m: np.ndarray, ax: int, p: int, hp: float) -> list[tuple[int, float]]:
            """e after a time with propagator ``m`` from node ``p`` on ramp ``p`` (of duration ``hp``)."""
            e = [(xi(ax, s, p), m[0, s] / scale[s]) for s in range(4)]
            if hp > 0:
                jm = m[0, 6] / hp
                e += [(v(ax, p), m[0, 4] * vs), (w(ax, p), amax * (m[0, 5] - jm)), (w(ax, p + 1), amax * jm)]
            return e

        rows += [[(xi(ax, s, 0), 1.0)] for ax in range(2) for s in range(4)]
        for p in range(k):
            m = step(float(h[p]))
            for ax in range(2):
                for s in range(4):
                    row = [(xi(ax, s, p + 1), 1.0)]
                    row += [(xi(ax, s2, p), -scale[s] * m[s, s2] / scale[s2]) for s2 in range(4)]
                    jm = m[s, 6] / h[p]
                    row += [
                        (v(ax, p), -scale[s] * m[s, 4] * vs),
                        (w(ax, p), -scale[s] * amax * (m[s, 5] - jm)),
                        (w(ax, p + 1), -scale[s] * amax * jm),
                    ]
                    rows.append(row)
        n_eq = len(rows)
        cones = 0
        for j in range(n):
            rows += [[(0, -bound)], [(xi(0, 0, j), -1.0)], [(xi(1, 0, j), -1.0)]]
            cones += 1
        for p in range(k):
            m = step(float(h[p]) / 2)
            ex, ey = (error_at(m, ax, p, float(h[p])) for ax in range(2))
            rows += [[(0, -bound)], [(c, -x) for c, x in ex], [(c, -x) for c, x in ey]]
            cones += 1
        for after in SETTLE:
            m = step(float(after))
            ex, ey = (error_at(m, ax, k, 0.0) for ax in range(2))
            rows += [[(0, -bound)], [(c, -x) for c, x in ex], [(c, -x) for c, x in ey]]
            cones += 1
        r = [i for i, row in enumerate(rows) for _ in row]
        c = [col for row in rows for col, _ in row]
        x = [val for row in rows for _, val in row]
        extra = sp.csc_matrix((x, (r, c)), shape=(len(rows), first + 8 * n))
        a = sp.vstack([sp.hstack([prog.a, sp.csc_matrix((prog.a.shape[0], 8 * n))]), extra]).tocsc()
        b = np.concatenate([prog.b, np.zeros(len(rows))])
        more = [clarabel.ZeroConeT(n_eq)] + [clarabel.SecondOrderConeT(3) for _ in range(cones)]
        return direct._Programme(a, b, list(prog.cones) + more, k)

    return assemble


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bound", type=float, default=0.40, help="bound on the predicted error, m")
    ap.add_argument("--margin", type=float, default=0.85, help="accel_max over the Crazyflie's thrust")
    ap.add_argument("--tilt", type=float, default=50.0)
    ap.add_argument("--rate", type=float, default=15.0, help="max_thrust_rate, m/s³")
    ap.add_argument("--sweeps", type=int, default=2)
    args = ap.parse_args()
    vehicle = Vehicle.preset("crazyflie")
    amax = vehicle.accel_max(args.margin)
    lim = tofly.Limits(accel_max=amax, max_tilt=args.tilt, max_thrust_rate=args.rate, hover_ends=True)
    wp = zigzag()
    base = tofly.plan(wp, limits=lim, gravity=GRAVITY)
    direct._assemble = with_error_cone(args.bound)
    ns, segs = 12, len(wp) - 1
    x = np.asarray(base.segment_durations, float).copy()
    unit = float(np.mean(x))
    caps = np.full(len(wp), np.inf)

    def grid(d: np.ndarray) -> direct.Grid:
        nodes = ns * np.arange(1, segs + 1)
        return direct.Grid(np.repeat(d / ns, ns), nodes, wp, np.zeros(3), np.zeros(3), caps)

    def feasible(d: np.ndarray) -> bool:
        peak = direct.least_peak(grid(d), lim, GRAVITY, unit).peak
        return math.isfinite(peak) and peak <= 1 - direct.PEAK_MARGIN

    while not feasible(x):
        x = x * 1.05
    for _ in range(args.sweeps):
        for i in range(segs):
            for f in (0.7, 0.85, 0.93, 0.97, 0.99):
                y = x.copy()
                y[i] *= f
                if feasible(y):
                    x = y
                    break
    res = direct.least_peak(grid(x), lim, GRAVITY, unit)
    traj = direct.ramp_trajectory(grid(x), res.thrust, lim, GRAVITY, None)
    flown = track(traj, vehicle)
    out = {
        "bound": args.bound,
        "margin": args.margin,
        "tilt": args.tilt,
        "rate": args.rate,
        "without_cone_s": float(base.duration),
        "flight_s": float(traj.duration),
        "max_error": flown.max_error,
        "saturation": flown.saturation,
        "completed": flown.completed,
    }
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
