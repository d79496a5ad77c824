"""The report's eight figures (:data:`FIGURES`), each drawn by one ``_fig_*`` function."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..plots import figure
from ..trajectory import Trajectory
from .plans import ReportPlans, costate_jumps, sample

__all__ = ["FIGURES", "JUMP_FLOOR", "MIN_PIECE", "draw_figures"]

#: Floor for the costate jumps on the log axis of figure 8 (an exact zero has no logarithm).
JUMP_FLOOR = 1e-16
#: NLP pieces shorter than this are not drawn in figure 5, s (their thrust is arbitrary: with 10.5 m/s²
#: for 1 µs the velocity changes by 1e-5 m/s at most, invisible at the figure's scale).
MIN_PIECE = 1e-6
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


def _save(fig: Any, path: Path) -> None:
    fig.savefig(path, dpi=120)


def _waypoints_top(ax: Any, wp: np.ndarray) -> None:
    ax.plot(wp[:, 0], wp[:, 1], "o", ms=5, mfc="none", color="k", label="waypoints")
    ax.plot(wp[0, 0], wp[0, 1], "^", ms=8, color="tab:green", label="start", ls="none")
    ax.plot(wp[-1, 0], wp[-1, 1], "s", ms=7, color="tab:red", label="end", ls="none")


def _fig_paths(p: ReportPlans, s: dict[str, Any], path: Path) -> None:
    fig = figure((12, 5))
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
    fig = figure((11, 8))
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
    fig = figure((11, 4.8))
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
    fig = figure((12, 4.8))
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
    fig = figure((12, 8))
    axes = fig.subplots(2, 1, sharex=True)
    colours = ("tab:blue", "tab:orange", "tab:green")
    for ax, k in zip(axes, (1, 4), strict=True):
        edges, u = _nlp_steps(p.nlp[k])
        sp = sample(p.pmp[k])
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
    fig = figure((8, 4.8))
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
    fig = figure((13, 9))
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
    fig = figure((10, 4.8))
    ax = fig.subplots()
    idx = np.arange(1, len(p.waypoints) - 1)
    for traj, label, marker in ((p.pmp[1], "PMP extension (K = 1)", "o"), (p.optimal, "optimal", "s")):
        ax.plot(idx, np.maximum(costate_jumps(traj), JUMP_FLOOR), marker=marker, ls="-", lw=0.8, label=label)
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


def draw_figures(p: ReportPlans, d: Path) -> None:
    """Draw every figure of :data:`FIGURES` into the directory ``d``."""
    s = {"nlp": sample(p.nlp[1]), "pmp": sample(p.pmp[1]), "optimal": sample(p.optimal),
         "minsnap": sample(p.minsnap)}
    _fig_paths(p, s, d / "paths.png")
    _fig_velocity(s, d / "velocity.png")
    _fig_hamiltonian(p, d / "hamiltonian.png")
    _fig_segment_times(p, d / "segment_times.png")
    _fig_thrust_switching(p, d / "thrust_switching.png")
    _fig_switching_sweep(p, d / "switching_sweep.png")
    _fig_minsnap(p, s, d / "minsnap.png")
    _fig_costate_jumps(p, d / "costate_jumps.png")
