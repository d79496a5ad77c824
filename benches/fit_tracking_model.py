"""Fit the split tracking model (:class:`tofly.tracking.TrackingModel`) of rotorpy's stock SE3 to a vehicle.

    .venv/bin/python benches/fit_tracking_model.py [--vehicle crazyflie] [--jobs 2] [--json out.json]

It plans twelve references of the paper's 5 × 4 survey (:func:`tofly.survey.zigzag`, gravity (0, 0, −9.81))
with ``tofly.plan(..., limits=tofly.Limits(accel_max=margin × max_thrust / mass, max_tilt, max_thrust_rate,
max_speed, hover_ends=True))``, named ``L{tilt}_{thrust rate}_{speed}_{margin}`` (``none``: no speed cap),
from gentle and saturation-free to beyond trackable, and flies each once with :func:`tofly.sim.track` on the
vehicle as ``benches/bench_sim_tracking.py`` does (rotorpy 3.0.0's ``Multirotor``, its stock ``SE3Control`` at
track's default rate, aerodynamics on, no drag feedforward, yaw 0, one second of hover after the end). The
flown error is the flown position minus the plan's position at the flown times (``traj.sample``, the last
waypoint after the end), in 3D at every step.

The model is :class:`tofly.tracking.TrackingModel` with SE3's position gains read from rotorpy's
``SE3Control`` built on the vehicle's ``quad_params`` (rotorpy 3.0.0 fixes them at kp (6.5, 6.5, 15), kd
(4, 4, 9) for every vehicle) and the rotor constants of ``tofly.sim._rotorpy.load_params`` (mass,
num_rotors, k_eta, k_d, k_z, rotor speed range); ``tau_across``, ``tau_along``, ``drag_error`` and
``drag_gain`` are fitted with ``scipy.optimize.least_squares`` of ``TrackingModel.predicted_error`` (the
continuous-time model, no 100 Hz hold) against the flown error, every step and axis, of the training half:
every other flight, in the order of the table (gentle to fast), of those that completed with at most
``--train-saturation`` of their steps saturated (10 %: the model is linear, rotors at their limits are not);
the other half is held out, and the more saturated flights are only reported. A vehicle whose
rotors have no drag (``k_d = k_z = 0``: the model's drag term vanishes) keeps ``drag_gain`` at 1, unfitted.
The residuals are computed in ``--jobs`` worker processes (``predicted_error`` takes about a second a flight).

It prints one markdown row per flight (planned flight time, flown largest ‖e‖ and saturation, the model's
largest ‖e‖, "pred − flown", the RMS over the flight of ‖e_pred − e‖, train or test), the fitted
parameters, the ranges over the held-out and the unsaturated flights, and a ``MEASURED_TRACKING`` entry
(``tofly.sim.tracking``). ``--json`` writes the same.

Results, 2026-12-24, ``--jobs 2`` on a shared two-core machine (3.5-4 minutes a run):

- ``--vehicle crazyflie`` (run with this fit on a slightly different flight set: ``L60_20_none_100``, which
  crashes, in place of ``L30_4_none_050`` and ``L40_6_none_075``, and the lags bounded below by 1 ms):
  tau_across 0.1743 s, tau_along 0.1035 s, drag_error 0.0000 1/s, drag_gain 0.9950, against the fit in
  ``tofly.sim.tracking`` (0.1712, 0.1165, 0.0316, 1.0038, on the flights of
  ``benches/bench_sim_error_model.py``, with the 100 Hz hold). On the ten unsaturated flights the RMS
  mismatch is 0.008-0.030 m and pred − flown on the peak −0.018..+0.001 m.
- ``--vehicle px4_sihsim_quadx``: tau_across 0.0700 s, tau_along 0.0200 s (its lower bound), drag_error 0
  (its lower bound), drag_gain 1 (not fitted: no rotor drag); a poor fit: held-out RMS mismatch
  0.128-0.226 m, the predicted peaks a third of the flown ones (0.05-0.11 m against 0.19-0.36 m). rotorpy's
  PX4 SIH has a quadratic frame drag (``c_D = 0.01`` N/(m/s)², 1 kg: 1-2 m/s² at survey speeds, an error of
  about 0.2 m against kp 6.5) that the model lacks; the lags go to their bounds to make up for it. That
  fit is not in ``tofly.sim.tracking``: a model that predicts a third of the error would mislead a plan.
  Planning against it (``bench_sim_tracking.py --vehicle px4_sihsim_quadx --tracking-bounds 0.08 0.1 0.12``
  with the entry added by hand) did not beat minimum snap there (docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import nullcontext
from typing import Any

import numpy as np
import tofly
from scipy.optimize import least_squares
from tofly.sim import Vehicle, track
from tofly.sim._rotorpy import load_params
from tofly.sim.tracking import MEASURED_TRACKING
from tofly.survey import zigzag
from tofly.tracking import TrackingModel

sys.dont_write_bytecode = True  # no __pycache__ in benches/

GRAVITY = (0.0, 0.0, -9.81)


def _limited(tilt: float, rate: float, speed: float | None, margin: float) -> tuple[float, dict[str, Any]]:
    return margin, {"max_tilt": tilt, "max_thrust_rate": rate, "max_speed": speed, "hover_ends": True}


#: name: (margin, limits for tofly.Limits), gentle to fast; the margin is the vehicle's, so the same set
#: spans saturation-free to untrackable flights on each vehicle.
FLIGHTS: dict[str, tuple[float, dict[str, Any]]] = {
    "L30_4_none_050": _limited(30.0, 4.0, None, 0.50),
    "L35_5_none_060": _limited(35.0, 5.0, None, 0.60),
    "L35_75_none_070": _limited(35.0, 7.5, None, 0.70),
    "L40_6_none_075": _limited(40.0, 6.0, None, 0.75),
    "L40_8_none_080": _limited(40.0, 8.0, None, 0.80),
    "L45_8_none_080": _limited(45.0, 8.0, None, 0.80),
    "L45_10_14_090": _limited(45.0, 10.0, 14.0, 0.90),
    "L50_9_16_080": _limited(50.0, 9.0, 16.0, 0.80),
    "L475_11_16_085": _limited(47.5, 11.0, 16.0, 0.85),
    "L55_8_none_090": _limited(55.0, 8.0, None, 0.90),
    "L425_13_15_085": _limited(42.5, 13.0, 15.0, 0.85),
    "L50_12_none_085": _limited(50.0, 12.0, None, 0.85),
}
#: The fitted parameters: least_squares' start and bounds.
NAMES = ("tau_across", "tau_along", "drag_error", "drag_gain")
START = (0.17, 0.12, 0.03, 1.0)
#: The lags stay above two 10 ms steps: below, the ODE of ``predicted_error`` turns stiff and slow.
LOWER, UPPER = (0.02, 0.02, 0.0, 0.0), (1.0, 1.0, 2.0, 5.0)


def fly(job: tuple[str, str]) -> dict[str, Any]:
    """Plan and fly one reference: the plan, the flown times and error, and the figures."""
    vehicle, name = job
    margin, limits = FLIGHTS[name]
    v = Vehicle.preset(vehicle)
    t0 = time.perf_counter()
    traj = tofly.plan(zigzag(), limits=tofly.Limits(accel_max=v.accel_max(margin), **limits), gravity=GRAVITY)
    t1 = time.perf_counter()
    r = track(traj, v, yaw=0.0, aero=True, drag_feedforward=False)
    planned = traj.sample(np.minimum(r.time, traj.duration)).position
    return {
        "name": name,
        "traj": traj,
        "t": r.time,
        "error": r.position - planned,
        "duration": r.duration,
        "max_error": r.max_error,
        "saturation": r.saturation,
        "completed": r.completed,
        "plan_s": t1 - t0,
        "sim_s": time.perf_counter() - t1,
    }


def base_model(vehicle: str) -> dict[str, Any]:
    """SE3's gains (from rotorpy's SE3Control on the vehicle) and the vehicle's rotor constants."""
    from rotorpy.controllers.quadrotor_control import SE3Control

    p = load_params(Vehicle.preset(vehicle))
    ctrl = SE3Control(p)
    return {
        "kp": tuple(float(x) for x in ctrl.kp_pos),
        "kd": tuple(float(x) for x in ctrl.kd_pos),
        "mass": float(p["mass"]),
        "num_rotors": int(p["num_rotors"]),
        "k_eta": float(p["k_eta"]),
        "k_d": float(p["k_d"]),
        "k_z": float(p["k_z"]),
        "rotor_speed_range": (float(p["rotor_speed_min"]), float(p["rotor_speed_max"])),
    }


def model_of(base: dict[str, Any], params: Any) -> TrackingModel:
    return TrackingModel(**base, **dict(zip(NAMES, (float(x) for x in params), strict=True)))


def predict(job: tuple[dict[str, Any], tuple[float, ...], Any, np.ndarray]) -> np.ndarray:
    """``predicted_error`` (N, 3) of one flight's plan at its flown times under the parameters."""
    base, params, traj, times = job
    return model_of(base, params).predicted_error(traj, times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="crazyflie", help="a rotorpy preset (tofly.sim.PRESETS)")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes for flights and residuals")
    ap.add_argument("--json", help="also write the parameters and rows to this JSON file")
    ap.add_argument(
        "--train-saturation",
        type=float,
        default=0.10,
        help="fit only on flights with at most this fraction of steps saturated (default 0.10; the model "
        "is linear, a saturated flight is not)",
    )
    args = ap.parse_args()
    started = time.perf_counter()
    load = os.getloadavg()[0]
    base = base_model(args.vehicle)
    no_rotor_drag = base["k_d"] == 0 and base["k_z"] == 0
    free = [i for i, n in enumerate(NAMES) if not (no_rotor_drag and n == "drag_gain")]
    names = list(FLIGHTS)
    print(
        f"{Vehicle.preset(args.vehicle).describe()}; rotorpy SE3Control (kp {base['kp']}, kd {base['kd']}), "
        f"aerodynamics on, no drag feedforward, yaw 0; {len(names)} survey flights, --jobs {args.jobs}; "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load {load:.2f}\n",
        flush=True,
    )
    pool_cm = ProcessPoolExecutor(max_workers=args.jobs) if args.jobs > 1 else nullcontext()
    with pool_cm as pool:
        mapper = pool.map if isinstance(pool, Executor) else map
        flights: dict[str, dict[str, Any]] = {}
        for f in mapper(fly, [(args.vehicle, n) for n in names]):
            flights[f["name"]] = f
            print(
                f"flown {f['name']}: {f['duration']:.2f} s, max error {f['max_error']:.3f} m, saturation "
                f"{100 * f['saturation']:.1f} % (plan {f['plan_s']:.1f} s, simulation {f['sim_s']:.1f} s)",
                flush=True,
            )
        flown_s = time.perf_counter() - started
        eligible = [
            n for n in names if flights[n]["completed"] and flights[n]["saturation"] <= args.train_saturation
        ]
        train = eligible[0::2]

        def predictions(params: Any, which: list[str]) -> list[np.ndarray]:
            p = tuple(float(x) for x in params)
            jobs = [(base, p, flights[n]["traj"], flights[n]["t"]) for n in which]
            return list(mapper(predict, jobs))

        def full(x: np.ndarray) -> np.ndarray:
            p = np.array(START, float)
            p[free] = x
            return p

        evaluations = 0

        def residual(x: np.ndarray) -> np.ndarray:
            nonlocal evaluations
            t = time.perf_counter()
            preds = predictions(full(x), train)
            pairs = zip(train, preds, strict=True)
            r = np.concatenate([(e - flights[n]["error"]).ravel() for n, e in pairs])
            evaluations += 1
            print(
                f"  residual {evaluations}: "
                + ", ".join(f"{v:.4f}" for v in full(x))
                + f"; RMS {np.sqrt(np.mean(r**2)):.4f} m ({time.perf_counter() - t:.1f} s)",
                flush=True,
            )
            return r

        t0 = time.perf_counter()
        lo, hi = np.array(LOWER)[free], np.array(UPPER)[free]
        x0 = np.array(START)[free]
        result = least_squares(residual, x0, bounds=(lo, hi), x_scale="jac", ftol=1e-4, xtol=1e-4)
        fit_s = time.perf_counter() - t0
        params = full(result.x)
        preds = dict(zip(names, predictions(params, names), strict=True))
        measured = MEASURED_TRACKING.get(Vehicle.preset(args.vehicle).rotorpy_preset)
        if measured is not None:  # the model of tofly.sim.tracking on the same flights, for comparison
            old = [measured[k] for k in NAMES]
            old_preds = dict(zip(names, predictions(old, names), strict=True))

    print(
        "\n| flight | T (s) | flown max ‖e‖ (m) | saturation | predicted max ‖e‖ (m) | pred − flown (m) "
        "| RMS ‖e_pred − e‖ (m) | set |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    rows = []
    for n in names:
        f, e_pred = flights[n], preds[n]
        row = {
            "flight": n,
            "margin": FLIGHTS[n][0],
            "limits": FLIGHTS[n][1],
            "duration": f["duration"],
            "flown_max_error": float(np.linalg.norm(f["error"], axis=1).max()),
            "track_max_error": f["max_error"],
            "saturation": f["saturation"],
            "completed": f["completed"],
            "predicted_max_error": float(np.linalg.norm(e_pred, axis=1).max()),
            "rms_mismatch": float(np.sqrt(np.mean(np.sum((e_pred - f["error"]) ** 2, axis=1)))),
            "set": "train" if n in train else "test" if n in eligible else "saturated",
        }
        row["difference"] = row["predicted_max_error"] - row["flown_max_error"]
        if measured is not None:
            e_old = old_preds[n]
            row["measured_difference"] = float(np.linalg.norm(e_old, axis=1).max()) - row["flown_max_error"]
            row["measured_rms_mismatch"] = float(np.sqrt(np.mean(np.sum((e_old - f["error"]) ** 2, axis=1))))
        rows.append(row)
        print(
            f"| {n} | {row['duration']:.2f} | {row['flown_max_error']:.3f} | "
            f"{100 * row['saturation']:.1f} % | {row['predicted_max_error']:.3f} | "
            f"{row['difference']:+.3f} | {row['rms_mismatch']:.3f} | {row['set']} |"
        )

    def spread(sel: list[dict[str, Any]], key: str) -> str:
        d = [r[key] for r in sel]
        fmt = "{:+.3f}" if key.endswith("difference") else "{:.3f}"
        return f"{fmt.format(min(d))} … {fmt.format(max(d))} m ({len(d)} flights)" if d else "none"

    fitted = dict(zip(NAMES, (float(x) for x in params), strict=True))
    test = [r for r in rows if r["set"] == "test"]
    unsat = [r for r in rows if r["saturation"] == 0]
    print(
        f"\nFitted on {len(train)} flights ({result.nfev} evaluations, {fit_s:.0f} s, {result.message}): "
        + ", ".join(f"{k} = {v:.4f}" for k, v in fitted.items())
        + (" (drag_gain not fitted: no rotor drag)" if no_rotor_drag else "")
        + "."
    )
    print(
        f"Held out: RMS mismatch {spread(test, 'rms_mismatch')}, pred − flown {spread(test, 'difference')}."
    )
    sat = [r for r in rows if r["set"] == "saturated"]
    if sat:
        print(f"Saturated beyond --train-saturation (not fitted): pred − flown {spread(sat, 'difference')}.")
    print(
        f"Unsaturated flights: RMS mismatch {spread(unsat, 'rms_mismatch')}, "
        f"pred − flown {spread(unsat, 'difference')}."
    )
    if measured is not None:
        print(
            "tofly.sim.tracking's model ("
            + ", ".join(f"{k} {measured[k]:g}" for k in NAMES)
            + f"), held out: RMS mismatch {spread(test, 'measured_rms_mismatch')}, pred − flown "
            f"{spread(test, 'measured_difference')}; unsaturated: RMS mismatch "
            f"{spread(unsat, 'measured_rms_mismatch')}, pred − flown {spread(unsat, 'measured_difference')}."
        )
    entry = {**base, **{k: round(v, 4) for k, v in fitted.items()}}
    print(f"MEASURED_TRACKING entry: {json.dumps({args.vehicle: entry})}")
    total_s = time.perf_counter() - started
    print(f"Flights {flown_s:.0f} s, total {total_s:.0f} s, load {os.getloadavg()[0]:.2f}.")
    if args.json:
        out = {
            "vehicle": args.vehicle,
            "model": entry,
            "fitted": fitted,
            "drag_gain_fitted": not no_rotor_drag,
            "train": train,
            "rows": rows,
            "nfev": result.nfev,
            "fit_s": fit_s,
            "total_s": total_s,
            "load": load,
        }
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
