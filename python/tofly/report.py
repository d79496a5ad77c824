"""``tofly report``: the project's main job (issue #7), a report comparing four planners on one survey.

On the paper's drone (1 kg, 10.5 N of thrust, so ``accel_max = 10.5`` m/s², g = 9.8 m/s²) over a 5 × 4
zig-zag survey, or over the user's own waypoints, it plans with

- the minimum-snap baseline (:func:`tofly.minsnap.min_snap_plan`),
- the paper's NLP with direct interpolation (``tofly.plan(method="nlp")``),
- the PMP extension (``tofly.plan(method="pmp")``: exact segments with the NLP's waypoint velocities),
- tofly's optimal method (``tofly.plan(method="optimal")``),

and writes ``report.md``, ``summary.json`` and eight PNG figures into one directory. Everything is
built in a temporary directory next to the output and moved into place only when complete, so a
failure never leaves a partial report.

Use it as a library through :func:`build_report`, or :func:`plan_methods` and :func:`write_report`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._validate import waypoint_problem
from .errors import ToflyError
from .formats import _check_not_inputs, _staged_output
from .minsnap import MinSnapTrajectory, min_snap_plan
from .nlp import check_nlp_size
from .planner import plan
from .trajectory import Trajectory

__all__ = [
    "DEFAULT_ACCEL_MAX",
    "DEFAULT_GRAVITY",
    "FIGURES",
    "PlotUnavailableError",
    "ReportPlans",
    "add_parser",
    "build_report",
    "default_waypoints",
    "plan_methods",
    "write_report",
]

#: The paper's drone: 10.5 N of thrust on 1 kg.
DEFAULT_ACCEL_MAX = 10.5
#: The paper's gravity, m/s².
DEFAULT_GRAVITY = (0.0, 0.0, -9.8)
#: Switching points of the NLP swept in figure 6.
SWITCHING_POINTS = (1, 2, 3, 4, 5, 6)
#: Floor for the costate jumps on the log axis of figure 8 (an exact zero has no logarithm).
JUMP_FLOOR = 1e-16
#: NLP pieces shorter than this are not drawn in figure 5, s (their thrust is arbitrary: with 10.5 m/s²
#: for 1 µs the velocity changes by 1e-5 m/s at most, invisible at the figure's scale).
MIN_PIECE = 1e-6
#: Samples per trajectory in the figures.
SAMPLES = 3000
#: The paper's headline penalty of minimum snap against minimum time, %.
PAPER_PENALTY = 20.0

#: File name and caption of every figure, in the order of the report.
FIGURES: dict[str, str] = {
    "paths.png": "Paths of the NLP (direct interpolation, K = 1) and of the PMP extension: top view "
                 "with the waypoints, and altitude against time.",
    "velocity.png": "Velocity components against time for the NLP (K = 1), the PMP extension and the "
                    "optimal method.",
    "hamiltonian.png": "Each segment's constant Hamiltonian (paper normalisation, ‖q(0)‖ = 1 on every "
                       "segment) as a step function, PMP extension and optimal method (symmetric log "
                       "axis). The normalisation is applied anew on each segment, so H differs between "
                       "segments even for the optimal method, whose costate is continuous (figure 8).",
    "segment_times.png": "Time per segment: NLP (K = 1), PMP extension and optimal method.",
    "thrust_switching.png": "The NLP's piecewise-constant thrust components with K = 1 and K = 4 switching "
                            "points (steps), with the PMP extension's continuous thrust for the same K "
                            "(thin dashed lines); NLP pieces shorter than 1 µs (unused switching "
                            "points) are not drawn.",
    "switching_sweep.png": "Total time against the number of switching points K for the NLP and the PMP "
                           "extension; the optimal method's total is the horizontal line.",
    "minsnap.png": "Minimum snap against tofly's optimal method: top-view paths, thrust norm against time "
                   "with the bound dashed, and the thrust components of each.",
    "costate_jumps.png": f"Normalised costate jump accel_max·‖Δq‖ at each interior waypoint, PMP extension "
                         f"and optimal method (log axis; exact zeros are drawn at {JUMP_FLOOR:g}).",
}


class PlotUnavailableError(ToflyError):
    """matplotlib, needed for the report's figures, is not installed (``pip install tofly[plot]``)."""


def default_waypoints(
    nx: int = 5, ny: int = 4, dx: float = 10.0, dy: float = 8.0, z: float = 10.0
) -> np.ndarray:
    """The built-in survey: ``nx`` columns × ``ny`` rows, ``dx`` and ``dy`` apart (m), at height ``z``.

    Rows alternate direction (a zig-zag, or boustrophedon), as ``tests/test_plan.py``'s ``zigzag``.

    Returns
    -------
    numpy.ndarray
        (nx · ny, 3) waypoints, m.
    """
    pts: list[tuple[float, float, float]] = []
    for j in range(ny):
        xs = np.arange(nx) * dx
        pts += [(float(x), j * dy, z) for x in (xs if j % 2 == 0 else xs[::-1])]
    return np.array(pts)


@dataclass(frozen=True)
class ReportPlans:
    """Every plan the report shows, with the compute time of each main one.

    Attributes
    ----------
    waypoints : numpy.ndarray
        (N, 3) waypoints, m.
    accel_max : float
        Thrust bound, m/s².
    gravity : tuple of float
        Gravity, m/s².
    speed_cap : float or None
        Speed cap at the waypoints, m/s (not applied by minimum snap, which has no such constraint).
    minsnap : MinSnapTrajectory
        The minimum-snap baseline.
    minsnap_note : str
        How its segment times were allocated.
    nlp, pmp : dict of int to Trajectory
        NLP and PMP-extension plans by number of switching points K.
    optimal : Trajectory
        tofly's optimal method.
    compute_seconds : dict of str to float
        Wall-clock time (``time.perf_counter``) of the calls for ``"minsnap"``, ``"nlp"`` (K = 1),
        ``"pmp"`` (K = 1, including its own NLP solve) and ``"optimal"``.
    """

    waypoints: np.ndarray
    accel_max: float
    gravity: tuple[float, float, float]
    speed_cap: float | None
    minsnap: MinSnapTrajectory
    minsnap_note: str
    nlp: dict[int, Trajectory]
    pmp: dict[int, Trajectory]
    optimal: Trajectory
    compute_seconds: dict[str, float]


def _timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def plan_methods(
    waypoints: ArrayLike | None = None,
    *,
    accel_max: float = DEFAULT_ACCEL_MAX,
    gravity: ArrayLike = DEFAULT_GRAVITY,
    speed_cap: float | None = None,
    switching_points: tuple[int, ...] = SWITCHING_POINTS,
) -> ReportPlans:
    """Plan the waypoints with minimum snap, the NLP, the PMP extension and the optimal method.

    Parameters
    ----------
    waypoints : array_like, shape (N, 3), optional
        Waypoints, m, flown from rest to rest (default: :func:`default_waypoints`).
    accel_max : float
        Thrust bound, m/s².
    gravity : array_like, shape (3,)
        Gravity, m/s².
    speed_cap : float, optional
        Speed cap at every waypoint, m/s (for the tofly methods; minimum snap has none).
    switching_points : tuple of int
        The K of the NLP and the PMP extension to plan; must contain 1 and 4 (figure 5).

    Raises
    ------
    InvalidInputError
        Malformed input.
    SolverError
        A planner failed.
    """
    wp_in = default_waypoints() if waypoints is None else waypoints
    # Validate once, up front, with the same rules as tofly.plan.
    wp, amax, g, *_ = waypoint_problem(wp_in, accel_max, gravity, (0, 0, 0), (0, 0, 0), speed_cap)
    ks = tuple(sorted(set(switching_points) | {1, 4}))
    # The comparison needs the NLP at every K: refuse up front, before minutes of the other planners.
    check_nlp_size(len(wp), max(ks))
    common: dict[str, Any] = {"accel_max": amax, "gravity": tuple(g)}
    seconds: dict[str, float] = {}
    (ms, note), seconds["minsnap"] = _timed(lambda: min_snap_plan(wp, speed_cap=speed_cap, **common))
    nlp1, seconds["nlp"] = _timed(lambda: plan(wp, method="nlp", speed_cap=speed_cap, **common))
    pmp1, seconds["pmp"] = _timed(lambda: plan(wp, method="pmp", speed_cap=speed_cap, **common))
    opt, seconds["optimal"] = _timed(lambda: plan(wp, method="optimal", speed_cap=speed_cap, **common))
    nlp, pmp = {1: nlp1}, {1: pmp1}
    for k in ks:
        if k != 1:
            nlp[k] = plan(wp, method="nlp", switching_points=k, speed_cap=speed_cap, **common)
            pmp[k] = plan(wp, method="pmp", switching_points=k, speed_cap=speed_cap, **common)
    return ReportPlans(
        waypoints=wp, accel_max=amax, gravity=(float(g[0]), float(g[1]), float(g[2])),
        speed_cap=None if speed_cap is None else float(speed_cap), minsnap=ms, minsnap_note=note,
        nlp=nlp, pmp=pmp, optimal=opt, compute_seconds=seconds,
    )


# --------------------------------------------------------------------------------------------------
# Numbers


def _num(x: float) -> float | None:
    """A JSON-safe float: NaN and inf become None."""
    x = float(x)
    return x if np.isfinite(x) else None


def _jumps(traj: Trajectory) -> np.ndarray:
    """Normalised costate jumps ``accel_max ‖Δq‖`` at the interior waypoints (dimensionless)."""
    return traj.accel_max * np.linalg.norm(traj.costate_jumps, axis=1)


def _times(duration: float, extra: ArrayLike = ()) -> np.ndarray:
    return np.unique(np.concatenate([np.linspace(0.0, duration, SAMPLES), np.asarray(extra, dtype=float)]))


def _summary(p: ReportPlans) -> dict[str, Any]:
    t_ms, t_nlp, t_pmp, t_opt = p.minsnap.duration, p.nlp[1].duration, p.pmp[1].duration, p.optimal.duration
    ms_thrust = np.linalg.norm(p.minsnap.sample(_times(t_ms, p.minsnap.knot_times)).thrust, axis=1)
    o = p.optimal.optimizer
    jumps_opt, jumps_pmp = _jumps(p.optimal), _jumps(p.pmp[1])
    return {
        "setup": {
            "accel_max_m_s2": p.accel_max,
            "gravity_m_s2": list(p.gravity),
            "speed_cap_m_s": p.speed_cap,
            "waypoints": len(p.waypoints),
            "waypoints_m": p.waypoints.tolist(),
        },
        "total_time_s": {"minsnap": t_ms, "nlp": t_nlp, "pmp": t_pmp, "optimal": t_opt},
        "compute_time_s": dict(p.compute_seconds),
        "minsnap_penalty_percent": (t_ms / t_opt - 1.0) * 100.0,
        "minsnap_note": p.minsnap_note,
        "minsnap_max_thrust_m_s2": float(np.max(ms_thrust)),
        "optimal": {
            "init": o.init,
            "stop": o.stop,
            "converged": o.converged,
            "newton_iterations": o.iterations,
            "evaluations": o.evaluations,
            "projected_gradient": o.projected_gradient,
            "largest_costate_jump": _num(np.max(jumps_opt)) if jumps_opt.size else 0.0,
        },
        "pmp_largest_costate_jump": _num(np.max(jumps_pmp)) if jumps_pmp.size else 0.0,
        "segment_durations_s": {
            "nlp": p.nlp[1].segment_durations.tolist(),
            "pmp": p.pmp[1].segment_durations.tolist(),
            "optimal": p.optimal.segment_durations.tolist(),
            "minsnap": p.minsnap.segment_times.tolist(),
        },
        "hamiltonians": {
            "pmp": [_num(h) for h in p.pmp[1].hamiltonians],
            "optimal": [_num(h) for h in p.optimal.hamiltonians],
        },
        "switching_sweep_s": {
            str(k): {"nlp": p.nlp[k].duration, "pmp": p.pmp[k].duration} for k in sorted(p.nlp)
        },
        "checks": {
            "optimal_le_pmp": bool(t_opt <= t_pmp),
            "pmp_le_nlp": bool(t_pmp <= t_nlp),
            "minsnap_penalty_at_least_paper": bool((t_ms / t_opt - 1.0) * 100.0 >= PAPER_PENALTY),
        },
        "figures": list(FIGURES),
    }


# --------------------------------------------------------------------------------------------------
# Figures


def _require_matplotlib(what: str = "the report") -> None:
    """PlotUnavailableError (a ToflyError: the CLI exits 2) unless matplotlib can be imported.

    ``tofly report``, ``survey`` and ``demo`` call it before any work, so that nothing is written.
    """
    try:
        import matplotlib.backends.backend_agg  # noqa: F401
        import matplotlib.figure  # noqa: F401
    except ImportError:  # depends on the environment; tests block the import in a subprocess
        raise PlotUnavailableError(f"{what} needs matplotlib: pip install 'tofly[plot]'") from None


def _figure(figsize: tuple[float, float]) -> Any:
    """A matplotlib Figure on its own Agg canvas (no pyplot state, no global backend switch)."""
    _require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Any, path: Path) -> None:
    fig.savefig(path, dpi=120)


def _sample(traj: Trajectory | MinSnapTrajectory) -> Any:
    knots = traj.knot_times if isinstance(traj, MinSnapTrajectory) else traj.waypoint_times
    return traj.sample(_times(traj.duration, knots))


def _waypoints_top(ax: Any, wp: np.ndarray) -> None:
    ax.plot(wp[:, 0], wp[:, 1], "o", ms=5, mfc="none", color="k", label="waypoints")
    ax.plot(wp[0, 0], wp[0, 1], "^", ms=8, color="tab:green", label="start", ls="none")
    ax.plot(wp[-1, 0], wp[-1, 1], "s", ms=7, color="tab:red", label="end", ls="none")


def _fig_paths(p: ReportPlans, s: dict[str, Any], path: Path) -> None:
    fig = _figure((12, 5))
    ax, az = fig.subplots(1, 2, width_ratios=(1.2, 1))
    ax.plot(s["nlp"].position[:, 0], s["nlp"].position[:, 1], lw=2.2, color="tab:orange",
            label="NLP, direct interpolation (K = 1)")
    ax.plot(s["pmp"].position[:, 0], s["pmp"].position[:, 1], lw=1.1, ls="--", color="tab:blue",
            label="PMP extension (K = 1)")
    _waypoints_top(ax, p.waypoints)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("top view")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    for key, label, style, colour in (("nlp", "NLP (K = 1)", "-", "tab:orange"),
                                      ("pmp", "PMP extension (K = 1)", "--", "tab:blue")):
        az.plot(s[key].time, s[key].position[:, 2], ls=style, color=colour, label=label)
    az.plot(p.pmp[1].waypoint_times, p.waypoints[:, 2], "o", ms=4, mfc="none", color="k",
            label="waypoints (PMP times)")
    az.set_xlabel("time (s)")
    az.set_ylabel("altitude z (m)")
    az.set_title("altitude against time")
    az.legend(loc="best", fontsize=8)
    az.grid(alpha=0.3)
    fig.suptitle("Paths: NLP direct interpolation vs PMP extension")
    _save(fig, path)


def _fig_velocity(s: dict[str, Any], path: Path) -> None:
    fig = _figure((11, 8))
    axes = fig.subplots(3, 1, sharex=True)
    styles = (("nlp", "NLP (K = 1)", "-", 2.0), ("pmp", "PMP extension (K = 1)", "--", 1.3),
              ("optimal", "optimal", ":", 1.6))
    for d, ax in enumerate(axes):
        for key, label, ls, lw in styles:
            ax.plot(s[key].time, s[key].velocity[:, d], ls=ls, lw=lw, label=label)
        ax.set_ylabel(f"v{'xyz'[d]} (m/s)")
        ax.grid(alpha=0.3)
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", fontsize=9, ncols=3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Velocity components against time")
    _save(fig, path)


def _fig_hamiltonian(p: ReportPlans, path: Path) -> None:
    fig = _figure((11, 4.8))
    ax = fig.subplots()
    for traj, label, ls in ((p.pmp[1], "PMP extension (K = 1)", "-"), (p.optimal, "optimal", "--")):
        ax.stairs(traj.hamiltonians, traj.waypoint_times, baseline=None, ls=ls, lw=1.6, label=label)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("Hamiltonian H (dimensionless)")
    ax.set_title("Hamiltonian per segment (paper normalisation: ‖q(0)‖ = 1 on each segment)")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3, which="both")
    _save(fig, path)


def _fig_segment_times(p: ReportPlans, path: Path) -> None:
    fig = _figure((12, 4.8))
    ax = fig.subplots()
    idx = np.arange(len(p.optimal.segment_durations))
    width = 0.27
    for j, (traj, label) in enumerate(((p.nlp[1], "NLP (K = 1)"), (p.pmp[1], "PMP extension (K = 1)"),
                                       (p.optimal, "optimal"))):
        ax.bar(idx + (j - 1) * width, traj.segment_durations, width, label=label)
    ax.set_xticks(idx)
    ax.set_xlabel("segment index")
    ax.set_ylabel("segment time (s)")
    ax.set_title("Time per segment")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    _save(fig, path)


def _nlp_steps(traj: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Edges (P + 1,) and thrust (P, 3) of the constant-thrust pieces of an NLP plan, in flight time.

    Pieces shorter than :data:`MIN_PIECE` are left out: there the NLP leaves a switching point unused,
    and the thrust of a piece that short is arbitrary and does not move the drone.
    """
    res = traj.nlp
    starts = traj.waypoint_times[:-1, None] + np.cumsum(res.piece_durations, axis=1) - res.piece_durations
    keep = res.piece_durations.ravel() >= MIN_PIECE
    edges = np.append(starts.ravel()[keep], traj.duration)
    return edges, res.thrust.reshape(-1, 3)[keep]


def _fig_thrust_switching(p: ReportPlans, path: Path) -> None:
    fig = _figure((12, 8))
    axes = fig.subplots(2, 1, sharex=True)
    colours = ("tab:blue", "tab:orange", "tab:green")
    for ax, k in zip(axes, (1, 4), strict=True):
        edges, u = _nlp_steps(p.nlp[k])
        sp = _sample(p.pmp[k])
        for d in range(3):
            ax.stairs(u[:, d], edges, baseline=None, color=colours[d], lw=1.8, label=f"NLP u{'xyz'[d]}")
            ax.plot(sp.time, sp.thrust[:, d], color=colours[d], lw=0.8, ls="--",
                    label=f"PMP u{'xyz'[d]}")
        ax.set_ylabel("specific thrust (m/s²)")
        ax.set_title(f"K = {k} switching point{'s' if k > 1 else ''} "
                     f"(NLP {p.nlp[k].duration:.3f} s, PMP extension {p.pmp[k].duration:.3f} s)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Thrust input functions: NLP pieces against the PMP extension's continuous thrust")
    _save(fig, path)


def _fig_switching_sweep(p: ReportPlans, path: Path) -> None:
    fig = _figure((8, 4.8))
    ax = fig.subplots()
    ks = sorted(p.nlp)
    ax.plot(ks, [p.nlp[k].duration for k in ks], "o-", label="NLP, direct interpolation")
    ax.plot(ks, [p.pmp[k].duration for k in ks], "s-", label="PMP extension")
    ax.axhline(p.optimal.duration, color="k", ls="--", lw=1.2, label=f"optimal ({p.optimal.duration:.3f} s)")
    ax.set_xticks(ks)
    ax.set_xlabel("switching points per segment K")
    ax.set_ylabel("total time (s)")
    ax.set_title("Total time against the number of switching points")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    _save(fig, path)


def _fig_minsnap(p: ReportPlans, s: dict[str, Any], path: Path) -> None:
    fig = _figure((13, 9))
    (ax, an), (am, ao) = fig.subplots(2, 2)
    sm, so = s["minsnap"], s["optimal"]
    ax.plot(sm.position[:, 0], sm.position[:, 1], lw=1.5, color="tab:purple",
            label=f"minimum snap ({p.minsnap.duration:.3f} s)")
    ax.plot(so.position[:, 0], so.position[:, 1], lw=1.5, ls="--", color="tab:blue",
            label=f"tofly optimal ({p.optimal.duration:.3f} s)")
    _waypoints_top(ax, p.waypoints)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("top view")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    an.plot(sm.time, np.linalg.norm(sm.thrust, axis=1), color="tab:purple", label="minimum snap")
    # Drawn wide and pale: tofly's thrust norm lies on the bound, which is drawn over it.
    an.plot(so.time, np.linalg.norm(so.thrust, axis=1), color="tab:blue", lw=4, alpha=0.45,
            label="tofly optimal")
    an.axhline(p.accel_max, color="k", ls="--", lw=1.2, label=f"bound accel_max = {p.accel_max:g} m/s²")
    low = min(float(np.min(np.linalg.norm(x.thrust, axis=1))) for x in (sm, so))
    an.set_ylim(bottom=0.9 * low, top=p.accel_max + 0.15 * (p.accel_max - 0.9 * low))
    an.set_xlabel("time (s)")
    an.set_ylabel("‖thrust‖ (m/s²)")
    an.set_title("thrust norm")
    an.legend(loc="lower right", fontsize=8)
    an.grid(alpha=0.3)
    for axc, smp, title in ((am, sm, "minimum snap"), (ao, so, "tofly optimal")):
        for d in range(3):
            axc.plot(smp.time, smp.thrust[:, d], label=f"u{'xyz'[d]}")
        axc.axhline(p.accel_max, color="k", ls="--", lw=1.0, label="±accel_max")
        axc.axhline(-p.accel_max, color="k", ls="--", lw=1.0)
        axc.set_xlabel("time (s)")
        axc.set_ylabel("specific thrust (m/s²)")
        axc.set_title(f"thrust components, {title}")
        axc.legend(loc="lower right", fontsize=8, ncols=4)
        axc.grid(alpha=0.3)
    fig.suptitle("Minimum snap against tofly's optimal method")
    _save(fig, path)


def _fig_costate_jumps(p: ReportPlans, path: Path) -> None:
    fig = _figure((10, 4.8))
    ax = fig.subplots()
    idx = np.arange(1, len(p.waypoints) - 1)
    for traj, label, marker in ((p.pmp[1], "PMP extension (K = 1)", "o"), (p.optimal, "optimal", "s")):
        ax.plot(idx, np.maximum(_jumps(traj), JUMP_FLOOR), marker=marker, ls="-", lw=0.8, label=label)
    ax.axhline(p.optimal.optimizer.tolerance, color="k", ls=":", lw=1.0,
               label=f"optimal's tolerance {p.optimal.optimizer.tolerance:g}")
    if idx.size == 0:
        ax.text(0.5, 0.5, "no interior waypoints: nothing to join", transform=ax.transAxes, ha="center")
    ax.set_yscale("log")
    ax.set_xticks(idx)
    ax.set_xlabel("interior waypoint index")
    ax.set_ylabel("accel_max·‖Δq‖ (dimensionless)")
    ax.set_title(f"Costate continuity at the waypoints (zeros drawn at {JUMP_FLOOR:g})")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3, which="both")
    _save(fig, path)


def _figures(p: ReportPlans, d: Path) -> None:
    s = {"nlp": _sample(p.nlp[1]), "pmp": _sample(p.pmp[1]), "optimal": _sample(p.optimal),
         "minsnap": _sample(p.minsnap)}
    _fig_paths(p, s, d / "paths.png")
    _fig_velocity(s, d / "velocity.png")
    _fig_hamiltonian(p, d / "hamiltonian.png")
    _fig_segment_times(p, d / "segment_times.png")
    _fig_thrust_switching(p, d / "thrust_switching.png")
    _fig_switching_sweep(p, d / "switching_sweep.png")
    _fig_minsnap(p, s, d / "minsnap.png")
    _fig_costate_jumps(p, d / "costate_jumps.png")


# --------------------------------------------------------------------------------------------------
# The markdown


def _holds(ok: bool) -> str:
    return "holds" if ok else "**fails**"


def _markdown(p: ReportPlans, s: dict[str, Any], default: bool) -> str:
    tot, sec = s["total_time_s"], s["compute_time_s"]
    g = p.gravity
    n = len(p.waypoints)
    if default:
        grid = ("the built-in survey: a zig-zag over 5 columns × 4 rows of waypoints, 10 m apart in x and "
                "8 m apart in y, at z = 10 m, rows alternating direction")
    else:
        lo, hi = p.waypoints.min(axis=0), p.waypoints.max(axis=0)
        grid = (f"the user's waypoints, spanning x {lo[0]:g}…{hi[0]:g} m, y {lo[1]:g}…{hi[1]:g} m, "
                f"z {lo[2]:g}…{hi[2]:g} m")
    cap = "none"
    if p.speed_cap is not None:
        cap = (f"{p.speed_cap:g} m/s at every waypoint, for every method (minimum snap meets it by "
               "slowing down uniformly)")
    pen = s["minsnap_penalty_percent"]
    if pen >= PAPER_PENALTY:
        cmp = f"at least the paper's headline of ≈{PAPER_PENALTY:g} % slower"
    elif pen >= PAPER_PENALTY - 1.0:
        cmp = (f"just below the paper's headline of ≈{PAPER_PENALTY:g} % slower (it agrees to the "
               "headline's rounding, but does not reach 20 %)")
    else:
        cmp = (f"below the paper's headline of ≈{PAPER_PENALTY:g} % slower; the baseline here is the "
               "fastest iterate of the Mellinger–Kumar descent, its best shot (see the allocation below)")
    o = s["optimal"]
    ck = s["checks"]
    lines = [
        "# tofly report: minimum-time survey flight against minimum snap",
        "",
        "## Setup",
        "",
        f"- Drone: point mass with specific thrust ‖u‖ ≤ accel_max = {p.accel_max:g} m/s² "
        + ("(the paper's drone: 1 kg, 10.5 N)." if p.accel_max == DEFAULT_ACCEL_MAX else "."),
        f"- Gravity: ({g[0]:g}, {g[1]:g}, {g[2]:g}) m/s².",
        f"- Waypoints: {n}, {grid}; at rest at both ends.",
        f"- Speed cap: {cap}.",
        "",
        "## Total survey time",
        "",
        "| method | total time (s) | compute time (s) |",
        "|---|---:|---:|",
        f"| minimum snap (Mellinger & Kumar) | {tot['minsnap']:.4f} | {sec['minsnap']:.3f} |",
        f"| NLP, direct interpolation, K = 1 | {tot['nlp']:.4f} | {sec['nlp']:.3f} |",
        f"| PMP extension, K = 1 | {tot['pmp']:.4f} | {sec['pmp']:.3f} |",
        f"| tofly optimal | {tot['optimal']:.4f} | {sec['optimal']:.3f} |",
        "",
        "Compute times are wall-clock (`time.perf_counter`) around each planning call, in this order; the "
        "PMP extension's includes its own NLP solve, and the first NLP call may include building the "
        "NLP.",
        "",
        f"Minimum snap is **{pen:.2f} %** slower than tofly's optimal method "
        f"((T_minsnap / T_optimal − 1)·100), {cmp}.",
        "",
        f"Minimum-snap time allocation: {p.minsnap_note}.",
        "",
        "## Convergence of the optimal method",
        "",
        f"- Stop reason: `{o['stop']}` after {o['newton_iterations']} Newton iterations "
        f"({o['evaluations']} evaluations of the total time), started from the `{o['init']}` guess.",
        f"- Largest normalised costate jump accel_max·‖Δq‖ at an interior waypoint: "
        f"{_fmt(o['largest_costate_jump'])} (projected gradient {o['projected_gradient']:.2e}); "
        f"the PMP extension's is {_fmt(s['pmp_largest_costate_jump'])}.",
        "",
        "## Checks",
        "",
        f"- optimal ≤ PMP: {_holds(ck['optimal_le_pmp'])} ({tot['optimal']:.6f} s against "
        f"{tot['pmp']:.6f} s).",
        f"- PMP ≤ NLP: {_holds(ck['pmp_le_nlp'])} ({tot['pmp']:.6f} s against {tot['nlp']:.6f} s).",
        f"- Minimum snap respects the thrust bound: largest sampled ‖thrust‖ "
        f"{s['minsnap_max_thrust_m_s2']:.9f} m/s² against {p.accel_max:g} m/s².",
        "",
        "## Figures",
        "",
    ]
    for k, (name, caption) in enumerate(FIGURES.items(), start=1):
        lines += [f"### {k}. {name[:-4].replace('_', ' ')}", "", f"![{caption}]({name})", "", caption, ""]
    return "\n".join(lines)


def _fmt(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.2e}"


# --------------------------------------------------------------------------------------------------
# Writing


def write_report(plans: ReportPlans, out: str | os.PathLike[str] = "report", *, default: bool = False
                 ) -> dict[str, Any]:
    """Write ``report.md``, ``summary.json`` and the figures of ``plans`` into ``out``; return the summary.

    ``default`` says that the waypoints are the built-in survey (for the report's wording). Nothing is
    written to ``out`` unless every file has been made; then the report's files replace their
    namesakes in ``out`` and other files are left alone (``formats._staged_output``).
    """
    summary = _summary(plans)
    with _staged_output(out) as tmp:
        _figures(plans, tmp)
        (tmp / "report.md").write_text(_markdown(plans, summary, default), encoding="utf-8")
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False), encoding="utf-8")
    return summary


def build_report(
    waypoints: ArrayLike | None = None,
    *,
    accel_max: float = DEFAULT_ACCEL_MAX,
    gravity: ArrayLike = DEFAULT_GRAVITY,
    speed_cap: float | None = None,
    out: str | os.PathLike[str] = "report",
) -> dict[str, Any]:
    """Plan with the four methods and write the report into ``out``; return the summary (as summary.json).

    Parameters
    ----------
    waypoints : array_like, shape (N, 3), optional
        Waypoints, m (default: the built-in 5 × 4 zig-zag survey, :func:`default_waypoints`).
    accel_max : float
        Thrust bound, m/s² (default 10.5, the paper's drone).
    gravity : array_like, shape (3,)
        Gravity, m/s² (default (0, 0, −9.8)).
    speed_cap : float, optional
        Speed cap at every waypoint, m/s, for tofly's methods.
    out : path
        Output directory (default ``report``).

    Raises
    ------
    InvalidInputError
        Malformed input.
    SolverError
        A planner failed.
    PlotUnavailableError
        matplotlib is not installed.
    """
    _require_matplotlib()  # fail before planning if matplotlib is missing
    plans = plan_methods(waypoints, accel_max=accel_max, gravity=gravity, speed_cap=speed_cap)
    return write_report(plans, out, default=waypoints is None)


# --------------------------------------------------------------------------------------------------
# CLI


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``tofly report`` on the CLI's subparsers."""
    p = sub.add_parser("report", help="compare minimum snap, the NLP, the PMP extension and tofly's optimum")
    p.add_argument("--out", default="report", help="output directory (default: report)")
    p.add_argument("--waypoints", default=None,
                   help="your waypoints: x, y, z rows in metres (CSV or whitespace), or a QGC .plan or "
                        ".waypoints mission such as `tofly survey` writes (default: the built-in 5 x 4 "
                        "zig-zag survey)")
    p.add_argument("--accel-max", type=float, default=DEFAULT_ACCEL_MAX,
                   help=f"thrust bound, m/s² (default {DEFAULT_ACCEL_MAX})")
    p.add_argument("--gravity", type=float, nargs=3, default=DEFAULT_GRAVITY, metavar=("GX", "GY", "GZ"),
                   help="gravity, m/s² (default 0 0 -9.8)")
    p.add_argument("--speed-cap", type=float, default=None, help="speed cap at the waypoints, m/s")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``tofly report``: build the report and print a short summary."""
    from .cli import _read_waypoints

    if args.waypoints is not None:
        names = ("report.md", "summary.json", *FIGURES)
        _check_not_inputs([Path(args.out) / name for name in names], [args.waypoints])
    wp = None if args.waypoints is None else _read_waypoints(args.waypoints)
    summary = build_report(wp, accel_max=args.accel_max, gravity=tuple(args.gravity),
                           speed_cap=args.speed_cap, out=args.out)
    if args.json:
        print(json.dumps(summary, indent=2, allow_nan=False))
        return 0
    tot, sec = summary["total_time_s"], summary["compute_time_s"]
    print(f"tofly report: {summary['setup']['waypoints']} waypoints")
    for key, name in (("minsnap", "minimum snap"), ("nlp", "NLP, K = 1"), ("pmp", "PMP extension, K = 1"),
                      ("optimal", "optimal")):
        print(f"  {name:22s} {tot[key]:10.4f} s   (computed in {sec[key]:.3f} s)")
    print(f"  minimum snap is {summary['minsnap_penalty_percent']:.2f} % slower than optimal")
    ck = summary["checks"]
    print(f"  optimal <= PMP: {ck['optimal_le_pmp']}   PMP <= NLP: {ck['pmp_le_nlp']}")
    print(f"  written to {Path(args.out)}/report.md", file=sys.stdout)
    return 0
