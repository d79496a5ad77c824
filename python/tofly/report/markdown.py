"""The report's numbers (:func:`summary`, written as ``summary.json``) and its text (:func:`markdown`,
``report.md``): one section function per heading of the report."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..defaults import PAPER_DRONE
from .figures import FIGURES
from .plans import ReportPlans, costate_jumps, sample
from .simulation import Flown, flown_summary
from .simulation import section as flown_section

__all__ = ["PAPER_PENALTY", "markdown", "summary"]

#: The paper's headline penalty of minimum snap against minimum time, %.
PAPER_PENALTY = 20.0


def _num(x: float) -> float | None:
    """A JSON-safe float: NaN and inf become None."""
    x = float(x)
    return x if np.isfinite(x) else None


def summary(p: ReportPlans, flown: Flown | None = None) -> dict[str, Any]:
    """Every number of the report, as ``summary.json`` holds it (JSON-safe: no NaN or inf); ``flown``: the
    flights of the section "Flown in simulation" (:func:`tofly.report.simulation.fly_plans`), if any."""
    t_ms, t_nlp, t_pmp, t_opt = p.minsnap.duration, p.nlp[1].duration, p.pmp[1].duration, p.optimal.duration
    ms_thrust = np.linalg.norm(sample(p.minsnap).thrust, axis=1)
    o = p.optimal.optimizer
    jumps_opt, jumps_pmp = costate_jumps(p.optimal), costate_jumps(p.pmp[1])
    return {
        "setup": {
            "accel_max_m_s2": p.accel_max,
            "gravity_m_s2": list(p.gravity),
            "speed_cap_m_s": p.speed_cap,
            "waypoints": len(p.waypoints),
            "waypoints_m": p.waypoints.tolist(),
        },
        "total_time_s": {"minsnap": t_ms, "nlp": t_nlp, "pmp": t_pmp, "optimal": t_opt,
                         "limited": p.limited.duration},
        "limited": {
            "limits": p.limited.limits.as_dict() if p.limited.limits is not None else None,
            "method": p.limited.method,
            "lower_bound_s": p.limited.certificate.lower_bound if p.limited.certificate else None,
            "cost_percent": (p.limited.duration / t_opt - 1.0) * 100.0,
        },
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
            "stationarity": o.stationarity,
            "largest_costate_jump": _num(np.max(jumps_opt)) if jumps_opt.size else 0.0,
        },
        "pmp_largest_costate_jump": _num(np.max(jumps_pmp)) if jumps_pmp.size else 0.0,
        "segment_durations_s": {
            "nlp": p.nlp[1].segment_durations.tolist(),
            "pmp": p.pmp[1].segment_durations.tolist(),
            "optimal": p.optimal.segment_durations.tolist(),
            "minsnap": p.minsnap.segment_durations.tolist(),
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
        "flown_in_simulation": flown_summary(flown),
        "figures": list(FIGURES),
    }


def _holds(ok: bool) -> str:
    return "holds" if ok else "**fails**"


def _fmt(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.2e}"


def _setup(p: ReportPlans, default: bool) -> list[str]:
    g = p.gravity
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
    return [
        "## Setup",
        "",
        f"- Drone: point mass with specific thrust ‖u‖ ≤ accel_max = {p.accel_max:g} m/s² "
        + ("(the paper's drone: 1 kg, 10.5 N)." if p.accel_max == PAPER_DRONE.accel_max else "."),
        f"- Gravity: ({g[0]:g}, {g[1]:g}, {g[2]:g}) m/s².",
        f"- Waypoints: {len(p.waypoints)}, {grid}; at rest at both ends.",
        f"- Speed cap: {cap}.",
        "",
    ]


def _penalty_against_paper(pen: float) -> str:
    if pen >= PAPER_PENALTY:
        return f"at least the paper's headline of ≈{PAPER_PENALTY:g} % slower"
    if pen >= PAPER_PENALTY - 1.0:
        return (f"just below the paper's headline of ≈{PAPER_PENALTY:g} % slower (it agrees to the "
                "headline's rounding, but does not reach 20 %)")
    return (f"below the paper's headline of ≈{PAPER_PENALTY:g} % slower; the baseline here is the "
            "fastest iterate of the Mellinger–Kumar descent, its best shot (see the allocation below)")


def _total_times(p: ReportPlans, s: dict[str, Any]) -> list[str]:
    tot, sec = s["total_time_s"], s["compute_time_s"]
    pen = s["minsnap_penalty_percent"]
    return [
        "## Total survey time",
        "",
        "| method | total time (s) | compute time (s) |",
        "|---|---:|---:|",
        f"| minimum snap (Mellinger & Kumar) | {tot['minsnap']:.4f} | {sec['minsnap']:.3f} |",
        f"| NLP, direct interpolation, K = 1 | {tot['nlp']:.4f} | {sec['nlp']:.3f} |",
        f"| PMP extension, K = 1 | {tot['pmp']:.4f} | {sec['pmp']:.3f} |",
        f"| tofly optimal | {tot['optimal']:.4f} | {sec['optimal']:.3f} |",
        f"| tofly within limits ({p.limited.limits.describe() if p.limited.limits else 'none'}) | "
        f"{tot['limited']:.4f} | {sec['limited']:.3f} |",
        "",
        f"The limited plan ({p.limited.method} method) is what a quadrotor's attitude loop can follow: "
        f"its limits cost {s['limited']['cost_percent']:.1f} % over the unlimited optimum, and every limit "
        "was verified on it before it was returned.",
        "",
        "Compute times are wall-clock (`time.perf_counter`) around each planning call, in this order; the "
        "PMP extension's includes its own NLP solve, and the first NLP call may include building the "
        "NLP.",
        "",
        f"Minimum snap is **{pen:.2f} %** slower than tofly's optimal method "
        f"((T_minsnap / T_optimal − 1)·100), {_penalty_against_paper(pen)}.",
        "",
        f"Minimum-snap time allocation: {p.minsnap_note}.",
        "",
    ]


def _convergence(s: dict[str, Any]) -> list[str]:
    o = s["optimal"]
    return [
        "## Convergence of the optimal method",
        "",
        f"- Stop reason: `{o['stop']}` after {o['newton_iterations']} Newton iterations "
        f"({o['evaluations']} evaluations of the total time), started from the `{o['init']}` guess.",
        f"- Largest normalised costate jump accel_max·‖Δq‖ at an interior waypoint: "
        f"{_fmt(o['largest_costate_jump'])} (projected gradient {o['projected_gradient']:.2e}, optimality "
        f"measure {o['stationarity']:.2e}); "
        f"the PMP extension's is {_fmt(s['pmp_largest_costate_jump'])}.",
        "",
    ]


def _checks(p: ReportPlans, s: dict[str, Any]) -> list[str]:
    tot, ck = s["total_time_s"], s["checks"]
    return [
        "## Checks",
        "",
        f"- optimal ≤ PMP: {_holds(ck['optimal_le_pmp'])} ({tot['optimal']:.6f} s against "
        f"{tot['pmp']:.6f} s).",
        f"- PMP ≤ NLP: {_holds(ck['pmp_le_nlp'])} ({tot['pmp']:.6f} s against {tot['nlp']:.6f} s).",
        f"- Minimum snap respects the thrust bound: largest sampled ‖thrust‖ "
        f"{s['minsnap_max_thrust_m_s2']:.9f} m/s² against {p.accel_max:g} m/s².",
        "",
    ]


def _figures() -> list[str]:
    lines = ["## Figures", ""]
    for k, (name, caption) in enumerate(FIGURES.items(), start=1):
        lines += [f"### {k}. {name[:-4].replace('_', ' ')}", "", f"![{caption}]({name})", "", caption, ""]
    return lines


def markdown(p: ReportPlans, s: dict[str, Any], default: bool) -> str:
    """``report.md``: the plans ``p`` and their :func:`summary` ``s``; ``default`` says that the
    waypoints are the built-in survey (for the wording of the setup)."""
    lines = ["# tofly report: minimum-time survey flight against minimum snap", ""]
    for section in (_setup(p, default), _total_times(p, s), _convergence(s), _checks(p, s),
                    flown_section(s["flown_in_simulation"], default), _figures()):
        lines += section
    return "\n".join(lines)
