"""A probe, not a feature: the direct method with a cone on SE3's predicted tracking error (issue 16).

    .venv/bin/python benches/probe_error_cone.py --bound 0.40 --margin 0.85 --tilt 50 --rate 15
    .venv/bin/python benches/probe_error_cone.py --model split --bound 0.45 --margin 0.85 --tilt 50 --rate 15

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

``--model split`` uses the 3D model of ``TAU_ACROSS`` and the rest below instead, linear once the thrust's
direction and the rotor speed are frozen per ramp: frozen at the plan without the cone, searched, frozen at
that programme's thrust, searched again (``--rounds``). Two to three minutes a run.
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
from tofly.sim._rotorpy import load_params
from tofly.sim.adapter import RotorDrag
from tofly.survey import zigzag

#: SE3's horizontal gains (rotorpy 3.0.0) and the fit of benches/bench_sim_error_model.py.
KP, KD, TAU1, TAU2, DRAG = 6.5, 4.0, 0.160, 0.0084, 0.259
#: The split model (``--model split``): 3D, the specific thrust lagging SE3's command first-order, by
#: TAU_ACROSS across the reference's thrust direction and TAU_ALONG along it, rotorpy's rotor drag at the
#: reference's velocity and thrust (times DRAG_GAIN), and a linear drag DRAG_ERROR on the error's rate.
#: Fitted to the same flights by a helper's diagnostic (with the 100 Hz hold): RMS mismatch 0.007-0.034 m,
#: peaks within -0.026..+0.006 m. Frozen per ramp at the previous programme's thrust (``--rounds``).
TAU_ACROSS, TAU_ALONG, DRAG_ERROR, DRAG_GAIN = 0.1712, 0.1165, 0.0316, 1.0038
KP3, KD3 = np.diag([6.5, 6.5, 15.0]), np.diag([4.0, 4.0, 9.0])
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


def _base(grid: direct.Grid, limits: tofly.Limits, gravity: np.ndarray, unit: float) -> tuple:
    """The direct method's own programme and what the appended rows need of it."""
    prog = _ORIGINAL(grid, limits, gravity, unit)
    amax = limits.accel_max
    vs = direct.velocity_unit(grid, amax, unit)
    return prog, amax, prog.k, vs, np.asarray(grid.piece_durations, float)


def _appended(
    prog: Any, rows: list[list[tuple[int, float]]], rhs: list[float], new: int, n_eq: int, cones: list[int]
) -> Any:
    """``prog`` with ``new`` more variables and ``rows`` (``A x + s = b``: the first ``n_eq`` equalities,
    then second-order cones of the sizes ``cones``) appended."""
    r = [i for i, row in enumerate(rows) for _ in row]
    c = [col for row in rows for col, _ in row]
    x = [val for row in rows for _, val in row]
    extra = sp.csc_matrix((x, (r, c)), shape=(len(rows), prog.a.shape[1] + new))
    a = sp.vstack([sp.hstack([prog.a, sp.csc_matrix((prog.a.shape[0], new))]), extra]).tocsc()
    b = np.concatenate([prog.b, np.array(rhs, float)])
    more = [clarabel.ZeroConeT(n_eq)] + [clarabel.SecondOrderConeT(m) for m in cones]
    return direct._Programme(a, b, list(prog.cones) + more, prog.k)


def with_error_cone(bound: float) -> Any:
    """``direct._assemble`` with the error model's equalities and cones appended."""

    def assemble(grid: direct.Grid, limits: tofly.Limits, gravity: np.ndarray, unit: float) -> Any:
        prog, amax, k, vs, h = _base(grid, limits, gravity, unit)
        n, first = k + 1, prog.a.shape[1]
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
        return _appended(prog, rows, [0.0] * len(rows), 8 * n, n_eq, [3] * cones)

    return assemble


def split_step(lam: np.ndarray, drag: np.ndarray, h: float) -> np.ndarray:
    """``expm`` over ``h`` of the split model on ``(e, ė, φ, v_ref, a_ref, j_ref)`` (3 each), ``φ`` the
    specific thrust's error: ``ë = φ − c_e ė + c W v_ref``, ``φ̇ = Λ (−K_p e − K_d ė − φ) − j_ref``."""
    a = np.zeros((18, 18))
    i3 = np.eye(3)
    a[0:3, 3:6] = i3
    a[3:6, 6:9] = i3
    a[3:6, 3:6] = -DRAG_ERROR * i3
    a[3:6, 9:12] = DRAG_GAIN * drag
    a[6:9, 0:3] = -lam @ KP3
    a[6:9, 3:6] = -lam @ KD3
    a[6:9, 6:9] = -lam
    a[6:9, 15:18] = -i3
    a[9:12, 12:15] = i3
    a[12:15, 15:18] = i3
    return expm(a * h)


def frozen(thrust: np.ndarray, rotor: Any) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per ramp, ``Λ`` and the drag's matrix ``W`` (``w = W v``) at its mid thrust, and last at hover."""
    out = []
    mids = list(0.5 * (thrust[:-1] + thrust[1:])) + [-GRAVITY]
    for f in mids:
        nvec = f / np.linalg.norm(f)
        par = np.outer(nvec, nvec)
        lam = (np.eye(3) - par) / TAU_ACROSS + par / TAU_ALONG
        w = rotor.force(np.eye(3), np.tile(rotor.mass * f, (3, 1)), np.zeros(3)).T / rotor.mass
        out.append((lam, w))
    return out


def with_split_cone(bound: float, models: list[tuple[np.ndarray, np.ndarray]]) -> Any:
    """``direct._assemble`` with the split model (frozen per ramp, ``models``) and its cone appended."""

    def assemble(grid: direct.Grid, limits: tofly.Limits, gravity: np.ndarray, unit: float) -> Any:
        prog, amax, k, vs, h = _base(grid, limits, gravity, unit)
        n, first = k + 1, prog.a.shape[1]
        scale = np.repeat([1.0, TAU_ACROSS, 1.0 / amax], 3)  # the state's variables: scale · state

        def xi(s: int, j: int) -> int:
            return first + 9 * j + s

        def w(ax: int, j: int) -> int:
            return 1 + 3 * j + ax

        def v(ax: int, j: int) -> int:
            return 1 + 3 * n + 3 * j + ax

        rows: list[list[tuple[int, float]]] = []
        rhs: list[float] = []

        def affine(m: np.ndarray, r: int, p: int, hp: float) -> tuple[list[tuple[int, float]], float]:
            """Row ``r`` of ``m [ξ_p; v_p; a_p; j_p]`` in the programme's variables, and its constant."""
            e = [(xi(s, p), m[r, s] / scale[s]) for s in range(9)]
            const = 0.0
            if hp > 0:
                for ax in range(3):
                    jm = m[r, 15 + ax] / hp
                    e += [(v(ax, p), m[r, 9 + ax] * vs), (w(ax, p), amax * (m[r, 12 + ax] - jm))]
                    e += [(w(ax, p + 1), amax * jm)]
                    const += m[r, 12 + ax] * gravity[ax]  # a_ref = amax W + g
            return e, const

        for s in range(9):
            rows.append([(xi(s, 0), 1.0)])
            rhs.append(0.0)
        for p in range(k):
            m = split_step(*models[p], float(h[p]))
            for s in range(9):
                e, const = affine(m, s, p, float(h[p]))
                rows.append([(xi(s, p + 1), 1.0)] + [(c, -scale[s] * x) for c, x in e])
                rhs.append(scale[s] * const)
        n_eq = len(rows)
        cones = 0

        def cone(parts: list[tuple[list[tuple[int, float]], float]]) -> None:
            nonlocal cones
            rows.append([(0, -bound)])
            rhs.append(0.0)
            for e, const in parts:
                rows.append([(c, -x) for c, x in e])
                rhs.append(const)
            cones += 1

        for j in range(n):
            cone([([(xi(ax, j), 1.0)], 0.0) for ax in range(3)])
        for p in range(k):
            m = split_step(*models[p], float(h[p]) / 2)
            cone([affine(m, ax, p, float(h[p])) for ax in range(3)])
        for after in SETTLE:
            m = split_step(*models[k], float(after))
            cone([affine(m, ax, k, 0.0) for ax in range(3)])
        return _appended(prog, rows, rhs, 9 * n, n_eq, [4] * cones)

    return assemble


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bound", type=float, default=0.40, help="bound on the predicted error, m")
    ap.add_argument("--margin", type=float, default=0.85, help="accel_max over the Crazyflie's thrust")
    ap.add_argument("--tilt", type=float, default=50.0)
    ap.add_argument("--rate", type=float, default=15.0, help="max_thrust_rate, m/s³")
    ap.add_argument("--sweeps", type=int, default=2)
    ap.add_argument("--model", choices=("lti", "split"), default="lti")
    ap.add_argument("--rounds", type=int, default=2, help="split: searches, each with the model refrozen")
    args = ap.parse_args()
    vehicle = Vehicle.preset("crazyflie")
    amax = vehicle.accel_max(args.margin)
    lim = tofly.Limits(accel_max=amax, max_tilt=args.tilt, max_thrust_rate=args.rate, hover_ends=True)
    wp = zigzag()
    base = tofly.plan(wp, limits=lim, gravity=GRAVITY)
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

    def search(x: np.ndarray) -> np.ndarray:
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
        return x

    if args.model == "lti":
        direct._assemble = with_error_cone(args.bound)
        x = search(x)
        res = direct.least_peak(grid(x), lim, GRAVITY, unit)
    else:
        rotor = RotorDrag.from_params(load_params(vehicle))
        res = direct.least_peak(grid(x), lim, GRAVITY, unit)
        for _ in range(args.rounds):
            direct._assemble = with_split_cone(args.bound, frozen(res.thrust, rotor))
            x = search(x)
            res = direct.least_peak(grid(x), lim, GRAVITY, unit)
    traj = direct.ramp_trajectory(grid(x), res.thrust, lim, GRAVITY, None)
    flown = track(traj, vehicle)
    out = {
        "model": args.model,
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
