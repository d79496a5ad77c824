"""Shared test data: the paper's drone, the public pmm_uav_planner tracks.

Imported by the tests as ``cases`` (``tests/`` is on pytest's ``pythonpath``); ``conftest.py`` offers
the same as fixtures.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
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
