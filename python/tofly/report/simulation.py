"""The report's section "Flown in simulation" (issue 16, part 5): minimum snap against tofly's limited plan,
each flown in rotorpy on one vehicle (:func:`fly_plans`, :class:`Flown`).

The rest of the report plans for the paper's drone (10.5 m/s² on 1 kg, g = 9.8). rotorpy flies in
g = 9.81 with its own vehicles, so this section makes plans of its own, for the vehicle
(:data:`SIM_VEHICLE`, rotorpy's Crazyflie) through the report's waypoints:

- minimum snap (:func:`tofly.minsnap.min_snap_plan`) with ``accel_max`` at its fastest trackable margin of
  the vehicle's thrust, as measured on the built-in survey (``Measurement.minsnap_margin`` of
  :data:`tofly.sim.MEASURED`);
- tofly within :func:`tofly.sim.recommended_limits` of the vehicle (``tofly.plan(..., limits=...)``),

both with the vehicle's gravity ``(0, 0, −9.81)``, and flies each with :func:`tofly.sim.track` (rotorpy's
multirotor model and stock SE3 controller, aerodynamics on, a fixed yaw of 0, one second of hover after
the end). The section compares their flight times and tracking errors.

It is not flown, and the report says why in one line (:attr:`Flown.note`), when rotorpy (the optional extra
``tofly[sim]``) is not installed, when the report's gravity does not point along −z (its waypoints are then
in a frame other than rotorpy's z-up one), when a plan for the vehicle fails, or when a flight would last
longer than :data:`MAX_FLIGHT` (rotorpy takes about 0.12 s of computing per second flown, at 100 Hz).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ToflyError
from ..limits import Limits
from ..minsnap import min_snap_plan
from ..planner import plan
from ..sim import (
    MEASURED,
    PRESETS,
    ROTORPY_VERSION,
    TRACKABLE_ERROR,
    TRACKABLE_SATURATION,
    SimUnavailableError,
    TrackResult,
    Vehicle,
    recommended_limits,
    track,
)
from ..sim._rotorpy import require_rotorpy
from ..sim.adapter import GRAVITY_RTOL

__all__ = [
    "MAX_FLIGHT",
    "NOT_ASKED",
    "SIM_VEHICLE",
    "TARGET_PERCENT",
    "Flown",
    "FlownPlan",
    "flown_summary",
    "fly_plans",
    "section",
]

#: The rotorpy vehicle the section flies (a key of :data:`tofly.sim.MEASURED`).
SIM_VEHICLE = "crazyflie"
#: Longest reference flown, s: 300 s of flight take about 40 s of computing per plan.
MAX_FLIGHT = 300.0
#: Issue 16's target: tofly's plan at least this much faster than minimum snap at equal tracking, %.
TARGET_PERCENT = 10.0
#: The note of a report made without flying (``write_report`` without ``flown``).
NOT_ASKED = "Not flown: no simulation was asked for (build_report(simulate=True) flies it)."


@dataclass(frozen=True, eq=False)
class FlownPlan:
    """One plan for the vehicle and its flight.

    Attributes
    ----------
    key : str
        ``"minsnap"`` or ``"limited"``.
    label : str
        The plan, as the report names it.
    margin : float
        ``accel_max`` over the vehicle's ``max_thrust / mass``.
    accel_max : float
        m/s².
    limits : Limits or None
        The limits of tofly's plan (None for minimum snap).
    trajectory : Flight
        The plan flown.
    result : TrackResult
        The flight.
    plan_seconds, sim_seconds : float
        Wall-clock time of planning and of flying, s.
    """

    key: str
    label: str
    margin: float
    accel_max: float
    limits: Limits | None
    trajectory: Any
    result: TrackResult
    plan_seconds: float
    sim_seconds: float


@dataclass(frozen=True, eq=False)
class Flown:
    """The section's flights, or why there are none.

    Attributes
    ----------
    vehicle : Vehicle
    note : str
        Empty when flown; else one line saying why not.
    flights : tuple of FlownPlan
        Minimum snap, then tofly within limits; empty when not flown.
    """

    vehicle: Vehicle
    note: str = ""
    flights: tuple[FlownPlan, ...] = ()

    @property
    def flown(self) -> bool:
        return not self.note

    def flight(self, key: str) -> FlownPlan:
        """The flight of ``key`` (``"minsnap"`` or ``"limited"``)."""
        return next(f for f in self.flights if f.key == key)


def _along_down(gravity: ArrayLike) -> bool:
    """``gravity`` points along −z within :data:`tofly.sim.adapter.GRAVITY_RTOL` rad (rotorpy's frame)."""
    g = np.asarray(gravity, float).reshape(3)
    n = float(np.linalg.norm(g))
    return n > 0 and math.atan2(math.hypot(g[0], g[1]), -g[2]) <= GRAVITY_RTOL


def fly_plans(
    waypoints: ArrayLike,
    gravity: ArrayLike,
    *,
    vehicle: str = SIM_VEHICLE,
    max_flight: float = MAX_FLIGHT,
) -> Flown:
    """Plan ``waypoints`` for ``vehicle`` with minimum snap and within its recommended limits, and fly both
    (see the module). ``gravity`` is the report's: it only tells whether the waypoints are in a z-up frame.

    Never raises for a missing rotorpy, a failed plan or a long flight: the :class:`Flown` says why it was
    not flown.
    """
    v = Vehicle.preset(vehicle)
    if not _along_down(gravity):
        g = np.asarray(gravity, float).reshape(3)
        return Flown(
            v,
            f"Not flown: the waypoints are in a frame whose gravity is ({g[0]:g}, {g[1]:g}, "
            f"{g[2]:g}) m/s², and rotorpy flies z up.",
        )
    try:
        require_rotorpy()
    except SimUnavailableError:
        return Flown(
            v,
            f"Not flown: rotorpy, the optional extra tofly[sim], is not installed (pip install "
            f"'tofly[sim]', rotorpy {ROTORPY_VERSION}).",
        )
    m = MEASURED[vehicle]
    wp = np.asarray(waypoints, float)
    planned: list[tuple[str, str, float, Limits | None, Any, float]] = []
    try:
        t0 = time.perf_counter()
        ms_margin = m.minsnap_margin if m.minsnap_margin is not None else m.margin
        ms, _ = min_snap_plan(wp, accel_max=v.accel_max(ms_margin), gravity=v.gravity)
        planned.append(
            (
                "minsnap",
                f"minimum snap at {ms_margin:g} of the thrust",
                ms_margin,
                None,
                ms,
                time.perf_counter() - t0,
            )
        )
        t0 = time.perf_counter()
        lim = recommended_limits(v)
        lp = plan(wp, limits=lim, gravity=v.gravity)
        planned.append(
            (
                "limited",
                f"tofly within recommended_limits at {m.margin:g} of the thrust",
                m.margin,
                lim,
                lp,
                time.perf_counter() - t0,
            )
        )
    except ToflyError as exc:
        return Flown(v, f"Not flown: planning for the {vehicle} failed ({type(exc).__name__}: {exc}).")
    longest = max(p[4].duration for p in planned)
    if longest > max_flight:
        return Flown(
            v,
            f"Not flown: a flight would last {longest:.1f} s, more than the {max_flight:g} s the "
            f"report flies (about {0.12 * longest:.0f} s of computing each).",
        )
    flights = []
    for key, label, margin, limits, traj, plan_s in planned:
        t0 = time.perf_counter()
        r = track(traj, v)
        flights.append(
            FlownPlan(
                key, label, margin, v.accel_max(margin), limits, traj, r, plan_s, time.perf_counter() - t0
            )
        )
    return Flown(v, "", tuple(flights))


def _limits_text(limits: Limits | None) -> str | None:
    """The limits beside ``accel_max`` (which the report gives in its own column), as one line."""
    if limits is None:
        return None
    return ", ".join(p for p in limits.describe().split(", ") if not p.startswith("accel_max "))


def _finite(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def flown_summary(flown: Flown | None) -> dict[str, Any]:
    """The section's numbers, as ``summary.json`` holds them under ``"flown_in_simulation"`` (JSON-safe)."""
    if flown is None:
        return {"flown": False, "note": NOT_ASKED}
    out: dict[str, Any] = {"flown": flown.flown, "note": flown.note, "vehicle": flown.vehicle.name}
    if not flown.flown:
        return out
    v = flown.vehicle
    first = flown.flights[0].result
    out.update(
        vehicle_description=f"{PRESETS[v.name].description}, {v.max_thrust:.3g} N of thrust, thrust to "
        f"weight {v.thrust_to_weight:.2f}",
        rotorpy=ROTORPY_VERSION,
        controller=first.controller,
        rate_hz=first.rate_hz,
        aero=True,
        settle_s=first.settle,
        gravity_m_s2=list(v.gravity),
        criterion={"max_error_m": TRACKABLE_ERROR, "saturation": TRACKABLE_SATURATION},
        flights={},
    )
    for f in flown.flights:
        r = f.result
        out["flights"][f.key] = {
            "label": f.label,
            "margin": f.margin,
            "accel_max_m_s2": f.accel_max,
            "limits": f.limits.as_dict() if f.limits is not None else None,
            "limits_text": _limits_text(f.limits),
            "flight_time_s": f.trajectory.duration,
            "max_error_m": _finite(r.max_error),
            "max_error_time_s": r.max_error_time,
            "rms_error_m": _finite(r.rms_error),
            "saturation": r.saturation,
            "max_body_rate_rad_s": _finite(r.max_body_rate),
            "final_error_m": _finite(r.error[-1]),
            "exit_status": r.exit_status,
            "trackable": r.trackable(),
            "plan_compute_s": f.plan_seconds,
            "sim_compute_s": f.sim_seconds,
        }
    ms, lim = out["flights"]["minsnap"], out["flights"]["limited"]
    faster = (1.0 - lim["flight_time_s"] / ms["flight_time_s"]) * 100.0
    out["limited_faster_percent"] = faster
    out["target_percent"] = TARGET_PERCENT
    out["target_met"] = bool(ms["trackable"] and lim["trackable"] and faster >= TARGET_PERCENT)
    return out


def _yes(row: dict[str, Any]) -> str:
    if row["trackable"]:
        return "yes"
    return "no" if row["exit_status"] == "TIMEOUT" else f"no ({row['exit_status']})"


def _err(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.3f}"


def section(s: dict[str, Any], default: bool) -> list[str]:
    """``report.md``'s section from its :func:`flown_summary` ``s``; ``default``: the built-in survey."""
    lines = ["## Flown in simulation", ""]
    if not s["flown"]:
        return [*lines, s["note"], ""]
    ms, lim = s["flights"]["minsnap"], s["flights"]["limited"]
    crit = s["criterion"]
    lines += [
        f"Minimum snap against tofly within the limits measured for the vehicle, each flown in rotorpy "
        f"{s['rotorpy']} on its vehicle `{s['vehicle']}` ({s['vehicle_description']}) with its stock SE3 "
        f"controller at {s['rate_hz']:g} Hz, aerodynamics on, a fixed yaw and {s['settle_s']:g} s of hover "
        "after the end. "
        f"Both plans are made for that vehicle, not for the drone above: gravity "
        f"({', '.join(f'{x:g}' for x in s['gravity_m_s2'])}) m/s² as rotorpy has it, and the thrust of its "
        f"rotors. A flight is trackable when its largest error is at most {crit['max_error_m']:g} m and a "
        f"rotor is at its limit at most {100 * crit['saturation']:g} % of the time.",
        "",
        "| plan | accel_max (m/s²) | flight time (s) | max error (m) | rms error (m) | rotor saturation "
        "| trackable |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    for row, name in ((ms, ms["label"]), (lim, f"{lim['label']} ({lim['limits_text']})")):
        lines.append(
            f"| {name} | {row['accel_max_m_s2']:.2f} | {row['flight_time_s']:.2f} "
            f"| {_err(row['max_error_m'])} | {_err(row['rms_error_m'])} | {100 * row['saturation']:.1f} % "
            f"| {_yes(row)} |"
        )
    faster = s["limited_faster_percent"]
    where = (
        "the built-in survey"
        if default
        else "the built-in survey, not on these waypoints, where a larger margin may track as well"
    )
    verdict = "met" if s["target_met"] else "**not met**"
    lines += [
        "",
        f"tofly's plan is {abs(faster):.1f} % {'faster' if faster >= 0 else 'slower'} than minimum snap's "
        f"((1 − T_tofly / T_minsnap)·100). Issue 16's target, both trackable and tofly at least "
        f"{s['target_percent']:g} % faster, is {verdict}. Minimum snap's margin is its fastest trackable one "
        f"and the limits are `tofly.sim.recommended_limits`, both as measured on {where} "
        '(docs/benchmarks.md, "Flown in simulation").',
        "",
        f"Computing: planning {ms['plan_compute_s']:.2f} s and {lim['plan_compute_s']:.2f} s, flying "
        f"{ms['sim_compute_s']:.2f} s and {lim['sim_compute_s']:.2f} s (minimum snap, then tofly).",
        "",
    ]
    return lines
