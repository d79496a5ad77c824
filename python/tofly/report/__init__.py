"""The report comparing four planners on one survey: ``tofly report``'s library half.

On the paper's drone (1 kg, 10.5 N of thrust, so ``accel_max = 10.5`` m/s², g = 9.8 m/s²;
:data:`tofly.defaults.PAPER_DRONE`) over the 5 × 4 zig-zag survey (:func:`tofly.survey.zigzag`), or
over the user's own waypoints, it plans with

- the minimum-snap baseline (:func:`tofly.minsnap.min_snap_plan`),
- the paper's NLP with direct interpolation (``tofly.plan(method="nlp")``),
- the PMP extension (``tofly.plan(method="pmp")``: exact segments with the NLP's waypoint velocities),
- tofly's optimal method (``tofly.plan(method="optimal")``),

and tofly's limited plan (``tofly.plan(..., limits=...)``); it flies minimum snap against tofly's limited
plan in rotorpy on a Crazyflie, with plans of their own made for that vehicle (section "Flown in
simulation", :mod:`tofly.report.simulation`; a one-line note instead without the extra ``tofly[sim]``), and
writes ``report.md``, ``summary.json`` and eight PNG figures into one directory. Everything is
built in a staging directory next to the output and moved into place only when complete
(:func:`tofly.io.files.atomic_dir`), so a failure never leaves a partial report.

Use :func:`build_report`, or :func:`plan_methods`, :func:`fly_plans` and :func:`write_report`. The pieces:
:mod:`tofly.report.plans` (the plans), :mod:`tofly.report.simulation` (the flights),
:mod:`tofly.report.figures` (the figures) and :mod:`tofly.report.markdown` (``summary.json`` and
``report.md``).
"""

from __future__ import annotations

import json
import os
from typing import Any

from numpy.typing import ArrayLike

from ..defaults import PAPER_DRONE
from ..errors import PlotUnavailableError
from ..io.files import atomic_dir
from ..plots import require_matplotlib
from .figures import FIGURES, draw_figures
from .markdown import markdown, summary
from .plans import ReportPlans, plan_methods
from .simulation import Flown, fly_plans

__all__ = [
    "FIGURES",
    "Flown",
    "PlotUnavailableError",
    "ReportPlans",
    "build_report",
    "fly_plans",
    "plan_methods",
    "write_report",
]


def write_report(plans: ReportPlans, out: str | os.PathLike[str] = "report", *, default: bool = False,
                 flown: Flown | None = None) -> dict[str, Any]:
    """Write ``report.md``, ``summary.json`` and the figures of ``plans`` into ``out``; return the summary.

    ``default`` says that the waypoints are the built-in survey (for the report's wording). ``flown`` is the
    section "Flown in simulation" (:func:`tofly.report.simulation.fly_plans`); without it the section says
    that nothing was flown. Nothing is written to ``out`` unless every file has been made; then the
    report's files replace their namesakes in ``out`` and other files are left alone
    (:func:`tofly.io.files.atomic_dir`).
    """
    numbers = summary(plans, flown)
    with atomic_dir(out) as tmp:
        draw_figures(plans, tmp)
        (tmp / "report.md").write_text(markdown(plans, numbers, default), encoding="utf-8")
        (tmp / "summary.json").write_text(json.dumps(numbers, indent=2, allow_nan=False), encoding="utf-8")
    return numbers


def build_report(
    waypoints: ArrayLike | None = None,
    *,
    accel_max: float = PAPER_DRONE.accel_max,
    gravity: ArrayLike = PAPER_DRONE.gravity,
    speed_cap: float | None = None,
    out: str | os.PathLike[str] = "report",
    simulate: bool = True,
) -> dict[str, Any]:
    """Plan with the four methods, fly the section "Flown in simulation" and write the report into ``out``;
    return the summary (as summary.json).

    Parameters
    ----------
    waypoints : array_like, shape (N, 3), optional
        Waypoints, m (default: the built-in 5 × 4 zig-zag survey, :func:`tofly.survey.zigzag`).
    accel_max : float
        Thrust bound, m/s² (default 10.5, the paper's drone).
    gravity : array_like, shape (3,)
        Gravity, m/s² (default (0, 0, −9.8), the paper's).
    speed_cap : float, optional
        Speed cap at every waypoint, m/s, for tofly's methods.
    out : path
        Output directory (default ``report``).
    simulate : bool
        Fly minimum snap and tofly's limited plan in rotorpy for the section "Flown in simulation"
        (:func:`tofly.report.simulation.fly_plans`; a one-line note instead when rotorpy is not installed).

    Raises
    ------
    InvalidInputError
        Malformed input.
    SolverError
        A planner failed.
    PlotUnavailableError
        matplotlib is not installed.
    """
    require_matplotlib()  # fail before planning if matplotlib is missing
    plans = plan_methods(waypoints, accel_max=accel_max, gravity=gravity, speed_cap=speed_cap)
    flown = fly_plans(plans.waypoints, plans.gravity) if simulate else None
    return write_report(plans, out, default=waypoints is None, flown=flown)
