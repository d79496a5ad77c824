"""Shared test data: the paper's drone, the public pmm_uav_planner tracks.

Imported by the tests as ``cases`` (``tests/`` is on pytest's ``pythonpath``); ``conftest.py`` offers
the same as fixtures.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
from tofly import _core
from tofly.defaults import PAPER_DRONE

#: The paper's drone as keyword arguments of ``steer``/``plan``: 10.5 m/s², g = 9.8 m/s².
PAPER = PAPER_DRONE.kwargs

#: The repository's root (this file is ``tests/cases.py``).
ROOT = Path(__file__).resolve().parents[1]
#: pmm_uav_planner's public tracks, in the shared benchmark folder beside the repository.
PMM_TRACK_DIR = ROOT.parent / "shared" / "benchmarks" / "pmm_tracks"

PMM_TRACKS = {  # flight times of pmm_uav_planner (shared/benchmarks/pmm_tracks/README.md)
    "race": 16.571,
    "slalom": 11.186,
    "eight": 8.945,
    "cuboid": 4.830,
    "hypotrochoid": 15.717,
}


def load_pmm_track(path: Path) -> np.ndarray:
    """Start, waypoints and end of a pmm_uav_planner track file (flow-style YAML lists, no PyYAML)."""
    text = re.sub(r"#[^\n]*", "", path.read_text())

    def bracketed(at: int) -> list:
        i = text.index("[", at)
        depth = 0
        for j in range(i, len(text)):
            depth += {"[": 1, "]": -1}.get(text[j], 0)
            if depth == 0:
                return json.loads(re.sub(r",\s*]", "]", text[i : j + 1]))
        raise ValueError(f"unbalanced brackets in {path}")

    start = bracketed(text.index("position", text.index("start:")))
    end = bracketed(text.index("position", text.index("end:")))
    return np.array([start, *bracketed(text.index("waypoints:")), end], dtype=float)


#: pmm_uav_planner's drone as keyword arguments of ``steer``/``plan``: 34.32 m/s², g = 9.8066 m/s².
PMM = {"accel_max": 34.32, "gravity": (0.0, 0.0, -9.8066)}


def grid(n: int) -> np.ndarray:
    """The side-by-side harness's lawnmower (``shared/benchmarks/pmm``): R rows of P points 10 m apart,
    R the largest divisor of ``n`` up to √n, rows 10 m apart, flown boustrophedon at 20 m."""
    rows = max(d for d in range(1, math.isqrt(n) + 1) if n % d == 0)
    per_row = n // rows
    pts = []
    for j in range(rows):
        xs = range(per_row) if j % 2 == 0 else range(per_row - 1, -1, -1)
        pts += [(10.0 * i, 10.0 * j, 20.0) for i in xs]
    return np.array(pts)


def total_time(wp: np.ndarray, v: np.ndarray, accel_max: float, gravity) -> float:
    """Σ T of the exact segments at waypoint velocities ``v``, each solved afresh by the certified solver."""
    return sum(
        _core.steer(wp[i], v[i], wp[i + 1], v[i + 1], accel_max=accel_max, gravity=gravity).duration
        for i in range(len(wp) - 1)
    )


def steepest_one_sided_decrease(wp: np.ndarray, v: np.ndarray, kw: dict, seed: int, h: float = 1e-6) -> float:
    """The largest one-sided decrease rate ``−(F(v + h d) − F(v)) / h`` of :func:`total_time` over 100
    random unit directions ``d`` of the interior velocities (seeded)."""
    f0 = total_time(wp, v, **kw)
    rng = np.random.default_rng(seed)
    worst = -np.inf
    for _ in range(100):
        d = rng.normal(size=v.shape)
        d[0] = d[-1] = 0.0
        d /= np.linalg.norm(d)
        worst = max(worst, -(total_time(wp, v + h * d, **kw) - f0) / h)
    return worst


def assert_no_slower_than_nlp_and_pmp(wp: np.ndarray, kw: dict) -> None:
    """``tofly.plan`` (the optimal method) is no slower than the NLP with five switching points and than the
    PMP extension on ``wp``. 1e-12 relative is the rounding of the certified sum; the NLP flies 1e-6 below
    the thrust bound (``NLP_MARGIN``), which only slows it."""
    import tofly

    optimal = tofly.plan(wp, **kw)
    nlp = tofly.plan(wp, method="nlp", switching_points=5, **kw)
    pmp = tofly.plan(wp, method="pmp", **kw)
    assert optimal.duration <= nlp.duration * (1 + 1e-12), (optimal.duration, nlp.duration)
    assert optimal.duration <= pmp.duration * (1 + 1e-12), (optimal.duration, pmp.duration)
