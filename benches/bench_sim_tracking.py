"""Which thrust margin keeps a plan trackable in rotorpy: the measurement of ``tofly.sim.recommended_limits``.

    .venv/bin/python benches/bench_sim_tracking.py [--vehicle crazyflie] [--margins 0.55 0.6 ...]
        [--planners optimal pmp nlp minsnap] [--cases survey climb flying] [--yaw 0|velocity]
        [--jobs 2] [--json out.json]

For every case, planner and margin it plans with ``accel_max = margin × max_thrust / mass`` of the vehicle
(gravity (0, 0, −9.81), rotorpy's) and flies the plan with :func:`tofly.sim.track`: rotorpy 3.0.0's
``Multirotor`` model of the vehicle and its stock ``SE3Control`` at track's default rate (100 Hz; 300 Hz
for the Crazyflie Brushless), aerodynamics on (``--no-aero`` for off), a fixed yaw of 0 (``--yaw velocity``:
along the velocity, :class:`tofly.flat.YawPolicy`), one second of
hover after the end. It prints one markdown row per flight (flight time, largest and rms tracking error,
fraction of steps with a rotor commanded beyond its range, largest body rate) and, per case and planner,
the largest margin up to which every flight was trackable (max error ≤ 0.5 m, saturation ≤ 5 %) with its
flight time.

Cases: ``survey`` is the paper's 5 × 4 zig-zag (:func:`tofly.survey.zigzag`, 10 m × 8 m cells, from rest to
rest); ``climb`` a two-point steer from rest to rest 4 m east and 3 m up; ``flying`` a steer from 3 m/s east
to rest 4 m north. Planners: tofly's ``optimal``, ``pmp`` and ``nlp`` methods (``tofly.plan``; for the
steers, ``optimal`` is ``tofly.steer`` and the others are skipped) and minimum snap
(``tofly.minsnap.min_snap_plan``, thrust-fitted; for the flying start, whose minimum-snap baseline
starts at rest, skipped). With ``--limits`` it also plans with ``tofly.plan(..., limits=...)`` and
``tofly.steer(..., limits=...)`` (issue 15; method ``optimal``, ``hover_ends=True``) over every combination
of ``--tilts``, ``--thrust-rates``, ``--speeds`` and ``--tracking-bounds`` (``--limits-only``: those alone).

The tables of ``tofly.sim.recommended`` came from these runs (each option list goes on one line)::

    --planners optimal minsnap --jobs 2                                            (every case)
    --planners pmp nlp --cases survey --margins 0.55 0.6 0.65 0.7
    --planners optimal --cases survey --margins 0.53 0.56 0.57 0.58 0.59
    --planners optimal minsnap --cases survey --no-aero
    --cases survey --limits --limits-only --margins 0.6 0.65 0.7 0.75 0.8
        --tilts 0 35 --thrust-rates 5 10 20 --jobs 2
    --cases survey climb flying --limits --limits-only --margins 0.7 0.8 0.9
        --tilts 0 35 --thrust-rates 7.5 12.5 --jobs 2
    --cases survey --limits --limits-only --margins 0.7 0.8 0.9 --tilts 0
        --thrust-rates 10 20 --speeds 10 12 --jobs 2
    --vehicle px4_sihsim_quadx --planners optimal minsnap --cases survey
        --margins 0.55 0.6 0.65 0.7 0.75 0.8 --jobs 2
    --vehicle px4_sihsim_quadx --cases survey --limits --limits-only --margins 0.8
        --tilts 0 35 --thrust-rates 7.5 15 --jobs 2
    --vehicle crazyfliebrushless --planners optimal minsnap --cases survey
        --margins 0.3 0.35 0.4 0.45 0.5 0.6 --jobs 2

The finer sweep of 2026-12-24 behind today's recommendations (each flight ~2.5 s of computing)::

    --planners minsnap --cases survey --margins 0.75 0.76 0.77 0.78 0.79 --jobs 2
    --cases survey --limits --limits-only --margins 0.8 0.9 1.0 --tilts 0
        --thrust-rates 10 15 20 --speeds 10 12 13 14 15 --jobs 2
    --cases survey --limits --limits-only --margins 0.65 0.7 0.72 0.74 0.75 0.8 0.85 0.9 1.0
        --tilts 0 --thrust-rates 6 7 7.5 8 8.5 9 10 11 12 --jobs 2
    --cases survey --limits --limits-only --margins 0.8 0.9 1.0 --tilts 40 42.5 45 47.5 50 55
        --thrust-rates 7 8 8.5 9 10 12 15 --jobs 2
    --cases survey --limits --limits-only --margins 0.9 --tilts 0 45 50
        --thrust-rates 9.5 10 11 --speeds 15 16 --jobs 2
    --cases survey --limits --limits-only --margins 0.9 --tilts 45 47.5 50
        --thrust-rates 11 12 13 15 --speeds 16 16.5 17 --jobs 2
    --cases survey climb flying --limits --limits-only --margins 0.8 0.85 0.9 1.0
        --tilts 47.5 --thrust-rates 11 --speeds 16 --jobs 2                    (the recommendation)
    --cases survey --limits --limits-only --margins 0.85 --tilts 47.5 --thrust-rates 11 --speeds 16 --no-aero

With the tracking model (``--tracking-bounds``: ``max_tracking_error`` with ``tofly.sim.tracking_model``),
the recommendation since 2026-12-24 (each plan ~8 s, each flight ~2.5 s)::

    --cases survey --limits --limits-only --margins 0.8 0.85 0.9 --tilts 50 55 --thrust-rates 15 18
        --tracking-bounds 0.44 0.45 0.46 0.47 --jobs 2
    --cases climb flying survey --limits --limits-only --margins 0.8 0.82 0.85 0.87 --tilts 50
        --thrust-rates 15 --tracking-bounds 0.45 --jobs 2                       (the recommendation)
    --cases survey --limits --limits-only --margins 0.9 --tilts 45 --thrust-rates 8 --yaw velocity
    --cases climb flying --planners optimal minsnap --margins 0.6 0.7 0.8 0.85 0.9 0.95 1.0 --jobs 2
    --vehicle px4_sihsim_quadx --planners minsnap --cases survey climb --margins 0.7 0.72 0.74 0.8 --jobs 2
    --vehicle px4_sihsim_quadx --cases survey --limits --limits-only --margins 0.8
        --tilts 40 42.5 45 47.5 --thrust-rates 8 9 10 11 12 --speeds 0 16 --jobs 2
    --vehicle px4_sihsim_quadx --cases survey climb flying --limits --limits-only --margins 0.75 0.8 0.85 0.9
        --tilts 35 45 47.5 --thrust-rates 5 7.5 8 9 10 11 --speeds 0 16 --jobs 2

With the drag feedforward (``--drag-feedforward on``: :func:`tofly.sim.track`'s ``drag_feedforward``, the
reference acceleration minus rotorpy's modelled drag over the mass; off by default), 2026-12-25, the table
in docs/benchmarks.md, "Flown in simulation"::

    --planners minsnap --cases survey --margins 0.75 0.8 0.85 0.86 0.87 0.88 0.89 0.9 0.95 1.0
        --drag-feedforward on --jobs 2
    --planners optimal --cases survey --margins 0.6 0.65 0.7 --drag-feedforward on --jobs 2
    --cases survey --limits --limits-only --margins 0.8 0.9 --tilts 50 55 60 --thrust-rates 15 20 30
        --speeds 0 17 19 --drag-feedforward on --jobs 2
    --cases survey --limits --limits-only --margins 0.82 0.84 0.86 --tilts 55 --thrust-rates 12.5 15 17.5
        --speeds 0 18 --drag-feedforward on --jobs 2
    --cases survey --limits --limits-only --margins 0.9 0.95 1.0 --tilts 55 --thrust-rates 12.5 15 20
        --speeds 14 16 --drag-feedforward on --jobs 2
    --cases survey --limits --limits-only --margins 0.82 0.84 --tilts 45 50 --thrust-rates 15 17.5
        --drag-feedforward on --jobs 2
    --cases survey --limits --limits-only --margins 0.85 --tilts 47.5 --thrust-rates 11 --speeds 16
        --drag-feedforward on                                          (the recommendation, 0.338 m)

(The sweep was flown as subsets of these grids, with the same planning and flight; the rows of the tables are
reproduced by the lines above.)

A survey flight takes 2-5 s of computing on an idle core (rotorpy integrates each 10 ms step with
solve_ivp), so the first run, 50 flights, takes a few minutes on two cores.
"""

from __future__ import annotations

import argparse
import inspect
import itertools
import json
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
import tofly
from tofly.minsnap import min_snap_plan
from tofly.sim import Vehicle, track, tracking_model
from tofly.sim._rotorpy import load_params
from tofly.sim.track import DEFAULT_DRAG_FEEDFORWARD, default_rate
from tofly.survey import zigzag

GRAVITY = (0.0, 0.0, -9.81)
CASES = ("survey", "climb", "flying")
PLANNERS = ("optimal", "pmp", "nlp", "minsnap")
DEFAULT_MARGINS = (0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0)


def make_plan(
    case: str, planner: str, accel_max: float, limits: dict[str, Any] | None = None,
    vehicle: str = "crazyflie",
) -> Any:
    """The plan of ``case`` by ``planner``, or None where that planner does not apply."""
    kw = {"accel_max": accel_max, "gravity": GRAVITY}
    if limits and limits.get("max_tracking_error"):
        limits = {**limits, "tracking": tracking_model(vehicle)}
    elif limits:
        limits = {k: v for k, v in limits.items() if k != "max_tracking_error"}
    if case == "survey":
        w = zigzag()
        if planner == "minsnap":
            return None if limits else min_snap_plan(w, **kw)[0]
        if limits:
            return tofly.plan(w, method=planner, limits=tofly.Limits(accel_max=accel_max, **limits),
                              gravity=GRAVITY)
        return tofly.plan(w, method=planner, **kw)
    start, v0, end = {"climb": ((0, 0, 0), (0, 0, 0), (4, 0, 3)),
                      "flying": ((0, 0, 0), (3, 0, 0), (0, 4, 0))}[case]
    if planner == "minsnap":
        return None if (limits or any(v0)) else min_snap_plan(np.array([start, end], float), **kw)[0]
    if planner != "optimal":
        return None
    if limits:
        return tofly.steer(start, v0, end, (0, 0, 0), limits=tofly.Limits(accel_max=accel_max, **limits),
                           gravity=GRAVITY)
    return tofly.steer(start, v0, end, (0, 0, 0), **kw)


#: (vehicle, case, planner, margin, limits or None, aerodynamics on, yaw policy, drag feedforward)
Job = tuple[str, str, str, float, "dict[str, Any] | None", bool, Any, bool]


def run_one(job: Job) -> dict[str, Any] | None:
    vehicle, case, planner, margin, limits, aero, yaw, drag_ff = job
    v = Vehicle.preset(vehicle)
    t0 = time.perf_counter()
    try:
        traj = make_plan(case, planner, v.accel_max(margin), limits, vehicle)
    except tofly.ToflyError as exc:  # reported as a row, so that one failed plan does not end the sweep
        print(f"plan failed: {case} {planner} {margin} {limits}: {type(exc).__name__}: {exc}", flush=True)
        return None
    if traj is None:
        return None
    t1 = time.perf_counter()
    r = track(traj, v, aero=aero, yaw=yaw, drag_feedforward=drag_ff)
    return {"aero": aero, "drag_feedforward": r.drag_feedforward,
            "feedforward_thrust_fraction": r.feedforward_thrust_fraction, "vehicle": vehicle, "case": case,
            "planner": planner + (" limited" if limits else ""),
            "limits": limits, "margin": margin, "accel_max": v.accel_max(margin), "flight_time": r.duration,
            "max_error": r.max_error, "rms_error": r.rms_error, "saturation": r.saturation,
            "max_body_rate": r.max_body_rate, "trackable": r.trackable(), "exit": r.exit_status,
            "plan_s": t1 - t0, "sim_s": time.perf_counter() - t1}


def _limits_text(limits: dict[str, float] | None) -> str:
    if not limits:
        return ""
    units = {"max_tilt": "°", "max_thrust_rate": " m/s³", "max_speed": " m/s", "max_tracking_error": " m"}
    return ", ".join(f"{k.replace('max_', '')} {v:g}{units.get(k, '')}" for k, v in limits.items()
                     if v is not None and not isinstance(v, bool))


def _exit_text(status: str) -> str:
    return "" if status == "TIMEOUT" else f" ({status})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="crazyflie")
    ap.add_argument("--margins", type=float, nargs="+", default=DEFAULT_MARGINS)
    ap.add_argument("--planners", nargs="+", default=PLANNERS, choices=PLANNERS)
    ap.add_argument("--cases", nargs="+", default=CASES, choices=CASES)
    ap.add_argument("--limits", action="store_true", help="also plan with tofly.Limits (issue 15)")
    ap.add_argument("--tilts", type=float, nargs="+", default=(0.0, 35.0),
                    help="max_tilt values, deg (0: none)")
    ap.add_argument("--thrust-rates", type=float, nargs="+", default=(10.0, 20.0),
                    help="max_thrust_rate values, m/s³ (with hover_ends)")
    ap.add_argument("--speeds", type=float, nargs="+", default=(0.0,), help="max_speed values, m/s (0: none)")
    ap.add_argument("--tracking-bounds", type=float, nargs="+", default=(0.0,),
                    help="max_tracking_error values with the vehicle's tofly.sim.tracking_model, m (0: none)")
    ap.add_argument("--limits-only", action="store_true", help="only the limited plans")
    ap.add_argument("--no-aero", action="store_true",
                    help="rotorpy's aerodynamic forces off (rotor and frame drag; on by default)")
    ap.add_argument("--drag-feedforward", choices=("on", "off"),
                    default="on" if DEFAULT_DRAG_FEEDFORWARD else "off",
                    help="the reference acceleration with the feedforward that cancels rotorpy's drag "
                         "(tofly.sim.track's drag_feedforward; default: track's)")
    ap.add_argument("--yaw", default="0", help="a fixed yaw, rad, or 'velocity' (default 0)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--json", help="also write the rows to this JSON file")
    args = ap.parse_args()
    aero = not args.no_aero
    yaw: Any = args.yaw if args.yaw == "velocity" else float(args.yaw)
    drag_ff = args.drag_feedforward == "on"
    jobs: list[Job] = [] if args.limits_only else [
        (args.vehicle, c, p, m, None, aero, yaw, drag_ff) for c in args.cases for p in args.planners
        for m in args.margins]
    if args.limits:
        if "limits" not in inspect.signature(tofly.plan).parameters:
            raise SystemExit("tofly.plan has no limits= yet (issue 15)")
        for c in args.cases:
            for p in ("optimal",):
                for m in args.margins:
                    for tilt in args.tilts:
                        for rate in args.thrust_rates:
                            for speed, bound in itertools.product(args.speeds, args.tracking_bounds):
                                lim = {"max_tilt": tilt or None, "max_thrust_rate": rate, "hover_ends": True,
                                       "max_speed": speed or None, "max_tracking_error": bound or None}
                                jobs.append((args.vehicle, c, p, m, lim, aero, yaw, drag_ff))
    v = Vehicle.preset(args.vehicle)
    rate = default_rate(load_params(v))
    print(f"{v.describe()}; margins above {v.hover_margin:.3f} can climb; rotorpy SE3Control, {rate:g} Hz, "
          f"aerodynamics {'on' if aero else 'off'}, drag feedforward {args.drag_feedforward}, "
          f"yaw {args.yaw}\n")
    print("| case | planner | limits | margin | accel_max (m/s²) | flight time (s) | max error (m) "
          "| rms error (m) | saturation | max body rate (rad/s) | peak thrust (ff) | trackable |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    rows = []
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for r in pool.map(run_one, jobs):
            if r is None:
                continue
            rows.append(r)
            lim = _limits_text(r["limits"])
            print(f"| {r['case']} | {r['planner']} | {lim} | {r['margin']:.2f} | {r['accel_max']:.2f} | "
                  f"{r['flight_time']:.2f} | {r['max_error']:.3f} | {r['rms_error']:.3f} | "
                  f"{100 * r['saturation']:.1f} % | {r['max_body_rate']:.1f} | "
                  f"{100 * r['feedforward_thrust_fraction']:.0f} % | "
                  f"{'yes' if r['trackable'] else 'no'}{_exit_text(r['exit'])} |",
                  flush=True)
    print("\nLargest margin up to which every flight was trackable:\n")
    print("| case | planner | limits | margin | flight time (s) |")
    print("|---|---|---|---:|---:|")
    keys = sorted({(r["case"], r["planner"], json.dumps(r["limits"])) for r in rows})
    for case, planner, lim in keys:
        same = [r for r in rows if (r["case"], r["planner"], json.dumps(r["limits"])) == (case, planner, lim)]
        series = sorted(same, key=lambda r: r["margin"])
        best = None
        for r in series:
            if not r["trackable"]:
                break
            best = r
        text = "none" if best is None else f"{best['margin']:.2f} | {best['flight_time']:.2f}"
        print(f"| {case} | {planner} | {lim if lim != 'null' else ''} | {text} |")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
