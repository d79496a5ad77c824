"""How well a three-parameter linear model predicts the tracking error of rotorpy's SE3 on the Crazyflie.

    .venv/bin/python benches/bench_sim_error_model.py [--jobs 1] [--json out.json] [--train NAME ...]

It plans twelve references of the paper's 5 × 4 survey (:func:`tofly.survey.zigzag`, gravity (0, 0, −9.81)):
eight with ``tofly.plan(..., method="optimal", limits=tofly.Limits(...))`` (``hover_ends=True``; named
``L{tilt}_{thrust rate}_{speed}_{margin}``, ``none``: no speed cap) and four minimum-snap plans
(``tofly.minsnap.min_snap_plan``, ``MS_{margin}``), with ``accel_max = margin × max_thrust / mass``, by
``make_plan`` of ``benches/bench_sim_tracking.py``. It flies each once with :func:`tofly.sim.track` on the
Crazyflie exactly as that bench does: rotorpy 3.0.0's ``Multirotor``, its stock ``SE3Control`` at 100 Hz,
aerodynamics on, no drag feedforward, a fixed yaw of 0, one second of hover after the end. Each flight takes
3-7 s of computing (planning and simulation) and the fit a few seconds: the whole run takes about a minute
on one core (50-55 s on 2026-12-24, load 0.8-2.2). Results: docs/benchmarks.md, "Flown in simulation".

The model, per horizontal axis (x and y share the parameters), driven by the reference's position,
velocity and acceleration only (:class:`tofly.sim.RotorpyTrajectory`'s flat outputs):

    u_k   = a_ref,k + kp (x_ref,k − x_k) + kd (v_ref,k − v_k)     SE3's position loop, kp 6.5, kd 4 (read
                                                                  from rotorpy's SE3Control), sampled at
                                                                  the flight's 100 Hz, u held over a step
    a_act = u / ((τ1 s + 1)(τ2 s + 1))                            attitude loop and rotor lag
    ẍ     = a_act − D ẋ                                           rotor drag, linear in the speed
    e     = x − x_ref                                             from rest on the reference (e = 0)

discretised exactly (zero-order hold) and linear time-invariant in the reference. τ1, τ2 and D are fitted
with ``scipy.optimize.least_squares`` to the flown error trajectories (e_x and e_y at every step) of the
training flights (``--train``; by default six of the twelve, both planners, slow to fast, including the one
flight that saturates its rotors), and the other six are held out.

The table has one row per flight: the planned flight time, the flown largest tracking error ``max ‖e‖``
(track's ``max_error``, in 3D), the fraction of steps with a rotor saturated, the model's largest horizontal
error ``max ‖e_pred‖``, "pred − flown" (the model's error on that peak, the figure a planner would
constrain), the RMS over the flight of ``‖e_pred − e_xy‖`` (how well the whole error trajectory is
reproduced), and whether the flight was fitted (train) or held out (test). The model ignores z: on the
unsaturated flights ``|e_z|`` stays below about 0.055 m and the 3D peak equals the horizontal one to about
a millimetre. Below the table: the fitted parameters, the range of "pred − flown" on the unsaturated
flights, train and test, and the hover rotor drag ``4 ω_hover k_d / m`` to compare D with.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import numpy as np
from scipy.linalg import expm
from scipy.optimize import least_squares
from scipy.signal import lfilter, ss2tf
from tofly.sim import RotorpyTrajectory, Vehicle, track
from tofly.sim._rotorpy import load_params

sys.dont_write_bytecode = True  # no __pycache__ in benches/
sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_sim_tracking import make_plan  # noqa: E402  (the plans of the tracking bench, by import)

VEHICLE = "crazyflie"


def _limited(
    tilt: float, rate: float, speed: float | None, margin: float
) -> tuple[str, float, dict[str, Any]]:
    return (
        "optimal",
        margin,
        {"max_tilt": tilt, "max_thrust_rate": rate, "max_speed": speed, "hover_ends": True},
    )


#: name: (planner, margin, limits for tofly.Limits or None)
#: L{tilt}_{thrust rate}_{speed}_{margin}: limited plans; MS_{margin}: minimum snap
FLIGHTS: dict[str, tuple[str, float, dict[str, Any] | None]] = {
    "L475_11_16_085": _limited(47.5, 11.0, 16.0, 0.85),  # tofly.sim.recommended_limits
    "L40_8_none_080": _limited(40.0, 8.0, None, 0.80),
    "L45_10_14_090": _limited(45.0, 10.0, 14.0, 0.90),
    "L50_12_none_085": _limited(50.0, 12.0, None, 0.85),
    "L55_15_18_090": _limited(55.0, 15.0, 18.0, 0.90),
    "L50_9_16_080": _limited(50.0, 9.0, 16.0, 0.80),
    "L425_13_15_085": _limited(42.5, 13.0, 15.0, 0.85),
    "L55_8_none_090": _limited(55.0, 8.0, None, 0.90),
    "MS_060": ("minsnap", 0.60, None),
    "MS_070": ("minsnap", 0.70, None),
    "MS_075": ("minsnap", 0.75, None),
    "MS_080": ("minsnap", 0.80, None),
}

DEFAULT_TRAIN = ("L475_11_16_085", "L40_8_none_080", "L50_12_none_085", "L55_15_18_090", "MS_060", "MS_075")
#: least_squares' start and bounds for (τ1 s, τ2 s, D 1/s)
START = (0.17, 0.07, 0.25)
BOUNDS = ((1e-3, 1e-4, 0.0), (2.0, 2.0, 5.0))


def fly(name: str) -> dict[str, Any]:
    """Plan and fly one reference; the flown and reference series (t, x, x_ref, v_ref, a_ref) and figures."""
    planner, margin, limits = FLIGHTS[name]
    v = Vehicle.preset(VEHICLE)
    t0 = time.perf_counter()
    traj = make_plan("survey", planner, v.accel_max(margin), limits)
    t1 = time.perf_counter()
    r = track(traj, v, yaw=0.0, aero=True, drag_feedforward=False)
    ref = RotorpyTrajectory(traj, yaw=0.0, rate_hz=r.rate_hz).flat(r.time)
    if not np.allclose(ref["x"], r.reference_position, atol=1e-9):
        raise RuntimeError(f"{name}: the reference's flat outputs do not match track's reference")
    return {
        "name": name,
        "rate_hz": r.rate_hz,
        "t": r.time,
        "x": r.position,
        "xr": ref["x"],
        "vr": ref["x_dot"],
        "ar": ref["x_ddot"],
        "duration": r.duration,
        "max_error": r.max_error,
        "saturation": r.saturation,
        "completed": r.completed,
        "plan_s": t1 - t0,
        "sim_s": time.perf_counter() - t1,
    }


def se3_gains() -> tuple[float, float]:
    """The horizontal position gains (kp, kd) of rotorpy's stock SE3Control on the vehicle."""
    from rotorpy.controllers.quadrotor_control import SE3Control

    ctrl = SE3Control(load_params(Vehicle.preset(VEHICLE)))
    kp, kd = float(ctrl.kp_pos[0]), float(ctrl.kd_pos[0])
    if kp != float(ctrl.kp_pos[1]) or kd != float(ctrl.kd_pos[1]):
        raise RuntimeError("SE3Control's x and y gains differ; the model shares them")
    return kp, kd


def hover_rotor_drag() -> float:
    """rotorpy's rotor drag per unit airspeed at hover, ``n ω_hover k_d / m``, 1/s."""
    p = load_params(Vehicle.preset(VEHICLE))
    w_hover = np.sqrt(p["mass"] * 9.81 / (p["num_rotors"] * p["k_eta"]))
    return float(p["num_rotors"] * w_hover * p["k_d"] / p["mass"])


def closed_loop(params: np.ndarray, kp: float, kd: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The discrete transfer function (num, den) from ``r = a_ref + kp x_ref + kd v_ref`` to x, per axis.

    Continuous states [x, v, a1, a_act]: ẋ = v, v̇ = a_act − D v, τ1 ȧ1 = u − a1, τ2 ȧ_act = a1 − a_act;
    zero-order hold of u over dt, then u_k = r_k − kp x_k − kd v_k."""
    tau1, tau2, drag = params
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [0.0, -drag, 0.0, 1.0],
            [0.0, 0.0, -1.0 / tau1, 0.0],
            [0.0, 0.0, 1.0 / tau2, -1.0 / tau2],
        ]
    )
    b = np.array([0.0, 0.0, 1.0 / tau1, 0.0])
    m = expm(np.block([[a, b[:, None]], [np.zeros((1, 5))]]) * dt)
    ad, bd = m[:4, :4], m[:4, 4]
    acl = ad - np.outer(bd, [kp, kd, 0.0, 0.0])
    num, den = ss2tf(acl, bd[:, None], np.array([[1.0, 0.0, 0.0, 0.0]]), np.zeros((1, 1)))
    return num[0], den


def predict(params: np.ndarray, flight: dict[str, Any], kp: float, kd: float) -> np.ndarray:
    """The model's horizontal error e_pred (N, 2), m, of one flight (from rest on the reference)."""
    num, den = closed_loop(params, kp, kd, 1.0 / flight["rate_hz"])
    x0 = flight["xr"][0, :2]
    xr = flight["xr"][:, :2] - x0
    r = flight["ar"][:, :2] + kp * xr + kd * flight["vr"][:, :2]
    return lfilter(num, den, r, axis=0) - xr


def flown_error(flight: dict[str, Any]) -> np.ndarray:
    """The flown horizontal error e_xy (N, 2), m."""
    return flight["x"][:, :2] - flight["xr"][:, :2]


def fit(flights: list[dict[str, Any]], kp: float, kd: float) -> Any:
    """least_squares of (τ1, τ2, D) on the error trajectories (both axes, every step) of ``flights``."""

    def residual(p: np.ndarray) -> np.ndarray:
        return np.concatenate([(predict(p, f, kp, kd) - flown_error(f)).ravel() for f in flights])

    return least_squares(residual, START, bounds=BOUNDS, x_scale="jac")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=1, help="flights in parallel (default 1)")
    ap.add_argument("--json", help="also write the parameters and rows to this JSON file")
    ap.add_argument(
        "--train",
        nargs="+",
        default=DEFAULT_TRAIN,
        choices=tuple(FLIGHTS),
        metavar="NAME",
        help="the flights to fit on (default: the six of the report); the rest are held out",
    )
    args = ap.parse_args()
    started = time.perf_counter()
    load = os.getloadavg()[0]
    kp, kd = se3_gains()
    print(
        f"{Vehicle.preset(VEHICLE).describe()}; rotorpy SE3Control (kp {kp:g}, kd {kd:g}), aerodynamics on, "
        f"no drag feedforward, yaw 0; {len(FLIGHTS)} survey flights, --jobs {args.jobs}; "
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load {load:.2f}\n",
        flush=True,
    )
    names = list(FLIGHTS)
    flights: dict[str, dict[str, Any]] = {}
    with ProcessPoolExecutor(max_workers=args.jobs) if args.jobs > 1 else nullcontext() as pool:
        for f in (pool.map if pool else map)(fly, names):
            flights[f["name"]] = f
            print(
                f"flown {f['name']}: {f['duration']:.2f} s, max error {f['max_error']:.3f} m "
                f"(plan {f['plan_s']:.1f} s, simulation {f['sim_s']:.1f} s)",
                flush=True,
            )
    flown_s = time.perf_counter() - started
    train = [n for n in names if n in args.train]
    t0 = time.perf_counter()
    result = fit([flights[n] for n in train], kp, kd)
    fit_s = time.perf_counter() - t0
    tau1, tau2 = sorted(result.x[:2], reverse=True)
    drag = float(result.x[2])
    params = np.array([tau1, tau2, drag])

    print(
        "\n| flight | T (s) | flown max ‖e‖ (m) | saturation | predicted max ‖e‖ (m) | pred − flown (m) "
        "| RMS ‖e_pred − e‖ (m) | set |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    rows = []
    for n in train + [n for n in names if n not in train]:
        f = flights[n]
        e_pred, e = predict(params, f, kp, kd), flown_error(f)
        row = {
            "flight": n,
            "planner": FLIGHTS[n][0],
            "margin": FLIGHTS[n][1],
            "limits": FLIGHTS[n][2],
            "duration": f["duration"],
            "flown_max_error": f["max_error"],
            "flown_max_error_xy": float(np.linalg.norm(e, axis=1).max()),
            "saturation": f["saturation"],
            "completed": f["completed"],
            "predicted_max_error": float(np.linalg.norm(e_pred, axis=1).max()),
            "rms_mismatch": float(np.sqrt(np.mean(np.sum((e_pred - e) ** 2, axis=1)))),
            "set": "train" if n in train else "test",
            "plan_s": f["plan_s"],
            "sim_s": f["sim_s"],
        }
        row["difference"] = row["predicted_max_error"] - row["flown_max_error"]
        rows.append(row)
        print(
            f"| {n} | {row['duration']:.2f} | {row['flown_max_error']:.3f} | "
            f"{100 * row['saturation']:.1f} % | "
            f"{row['predicted_max_error']:.3f} | {row['difference']:+.3f} | {row['rms_mismatch']:.3f} | "
            f"{row['set']} |"
        )

    def spread(sel: list[dict[str, Any]]) -> str:
        d = [r["difference"] for r in sel]
        return f"{min(d):+.3f} … {max(d):+.3f} m ({len(d)} flights)" if d else "none"

    unsat = [r for r in rows if r["saturation"] == 0]
    print(
        f"\nFitted on {len(train)} flights ({result.nfev} evaluations, {fit_s:.1f} s): "
        f"τ1 = {tau1:.4f} s, τ2 = {tau2:.4f} s, D = {drag:.4f} 1/s "
        f"(hover rotor drag n ω_hover k_d / m = {hover_rotor_drag():.4f} 1/s)."
    )
    print(
        f"pred − flown, unsaturated flights: {spread(unsat)}; held out: "
        f"{spread([r for r in unsat if r['set'] == 'test'])}; trained: "
        f"{spread([r for r in unsat if r['set'] == 'train'])}."
    )
    rms = [r["rms_mismatch"] for r in unsat]
    total_s = time.perf_counter() - started
    print(
        f"RMS mismatch, unsaturated flights: {min(rms):.3f} … {max(rms):.3f} m. "
        f"Flights {flown_s:.0f} s, total {total_s:.0f} s, load {os.getloadavg()[0]:.2f}."
    )
    if args.json:
        out = {
            "vehicle": VEHICLE,
            "kp": kp,
            "kd": kd,
            "tau1": tau1,
            "tau2": tau2,
            "drag": drag,
            "hover_rotor_drag": hover_rotor_drag(),
            "train": train,
            "rows": rows,
            "fit_s": fit_s,
            "total_s": total_s,
            "load": load,
        }
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)


if __name__ == "__main__":
    main()
