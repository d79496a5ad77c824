"""Figures: one Agg canvas helper (:func:`figure`) and the plots of ``tofly demo`` and ``tofly survey``.

matplotlib is optional (``pip install 'tofly[plot]'``): without it :func:`figure` and
:func:`require_matplotlib` raise :class:`~tofly.errors.PlotUnavailableError`. Figures are drawn on their
own Agg canvas (``matplotlib.figure.Figure`` + ``FigureCanvasAgg``): no pyplot state, no global backend
switch. The report's figures are :mod:`tofly.report.figures`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ._core import Sample
from .errors import PlotUnavailableError
from .survey.regions import Region

__all__ = ["figure", "plot_demo", "plot_survey", "require_matplotlib"]


def require_matplotlib(what: str = "the report") -> None:
    """PlotUnavailableError (a ToflyError: the CLI exits 2) unless matplotlib can be imported.

    ``tofly report``, ``survey`` and ``demo`` call it before any work, so that nothing is written.
    """
    try:
        import matplotlib.backends.backend_agg  # noqa: F401
        import matplotlib.figure  # noqa: F401
    except ImportError:  # depends on the environment; tests block the import in a subprocess
        raise PlotUnavailableError(f"{what} needs matplotlib: pip install 'tofly[plot]'") from None


def figure(figsize: tuple[float, float]) -> Any:
    """A matplotlib Figure (constrained layout) on its own Agg canvas."""
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _speed_path(fig: Any, subplot: tuple[int, int, int], sample: Sample, size: float, title: str) -> Any:
    """The sampled path in 3-D (ENU metres), each sample coloured by its speed; returns the axes."""
    ax = fig.add_subplot(*subplot, projection="3d")
    speed = np.linalg.norm(sample.velocity, axis=1)
    sc = ax.scatter(*sample.position.T, c=speed, s=size, cmap="viridis")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_zlabel("up (m)")
    ax.set_title(title)
    fig.colorbar(sc, ax=ax, label="speed (m/s)", shrink=0.7, pad=0.12)
    return ax


def plot_demo(sample: Sample, duration: float, png: Path) -> None:
    """``tofly demo``'s figure: the speed-coloured path and the thrust components against time."""
    fig = figure((11, 4.2))
    _speed_path(fig, (1, 2, 1), sample, 4, f"minimum-time path, T = {duration:.3f} s")
    ax2 = fig.add_subplot(1, 2, 2)
    t = sample.time
    for i, name in enumerate("xyz"):
        ax2.plot(t, sample.thrust[:, i], label=f"thrust {name}")
    ax2.plot(t, np.linalg.norm(sample.thrust, axis=1), "k--", label="‖thrust‖")
    ax2.set_xlabel("time (s)")
    ax2.set_ylabel("specific thrust (m/s²)")
    ax2.set_title("thrust: the navigation formula")
    ax2.legend(loc="best", fontsize=8)
    ax2.grid(alpha=0.3)
    fig.savefig(png, dpi=120)


def plot_survey(region: Region, points: np.ndarray, sample: Sample, png: Path) -> None:
    """``tofly survey``'s figure: region, capture points and path from above, and the path in 3-D."""
    fig = figure((12, 5))
    ax = fig.add_subplot(1, 2, 1)
    geoms = region.geometry.geoms if hasattr(region.geometry, "geoms") else [region.geometry]
    for g in geoms:
        x, y = g.exterior.xy
        ax.fill(x, y, alpha=0.15, color="tab:green", label="region")
        for hole in g.interiors:
            hx, hy = hole.xy
            ax.fill(hx, hy, color="white")
    ax.plot(points[:, 0], points[:, 1], "o", ms=3, color="tab:red", label="capture points")
    ax.plot(sample.position[:, 0], sample.position[:, 1], lw=1, color="tab:blue", label="minimum-time path")
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title("survey, top down")
    handles, labels = ax.get_legend_handles_labels()
    ax.legend(dict(zip(labels, handles, strict=True)).values(), dict.fromkeys(labels), loc="best", fontsize=8)
    ax3 = _speed_path(fig, (1, 2, 2), sample, 2, "path coloured by speed")
    # Metres on every axis alike, so that height changes are not exaggerated.
    span = float(np.ptp(sample.position[:, :2], axis=0).max())
    zmid = float(np.mean(sample.position[:, 2]))
    ax3.set_zlim(zmid - 0.25 * span, zmid + 0.25 * span)
    fig.savefig(png, dpi=110)
